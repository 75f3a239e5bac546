//! The `Compress` action (`/cpr/compress`, `cpr_msgs/action/Compress`) from a client the
//! project did not write: Eclipse Cyclone DDS's Python binding speaking the rcl action
//! protocol (tests/support/cyclone_peer.py `compress`), against the whole simulated stack
//! compressing on the simulated chest.
//!
//! One stack, three goals, as an orchestrator would send them:
//! 1. five compressions at 110 /min and 50 mm, taking over the running session: SUCCEEDED
//!    with five (or six: the stroke under way is finished) compressions near that rate and
//!    depth, feedback meanwhile, the status list EXECUTING then SUCCEEDED;
//! 2. a goal in STOPPED: accepted and ABORTED at once, the reason saying to reset;
//! 3. after reset, adjust and lock_start (Trigger services), a goal of 100 compressions
//!    canceled after 3 s: CANCELED, the cancel answered ERROR_NONE, the platform at rest.

use cpr_integration_tests::{
    binary, python_peer, rosbags_check, wait_for_bag, ChildGuard, ControllerForm, NetNs, Stack,
};
use serde_json::Value;
use std::time::Duration;

/// action_msgs/msg/GoalStatus.
const EXECUTING: i64 = 2;
const CANCELING: i64 = 3;
const SUCCEEDED: i64 = 4;
const CANCELED: i64 = 5;
const ABORTED: i64 = 6;

fn goal(ns: &NetNs, args: &[&str]) -> Value {
    let mut c = python_peer(ns, "cyclone_peer.py");
    c.arg("compress").args(args).args(["--timeout", "40"]);
    let out = ChildGuard::spawn("cyclone_peer compress", c)
        .wait_with_timeout(Duration::from_secs(50))
        .expect("cyclone_peer.py compress finished");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    serde_json::from_str(text.lines().last().unwrap_or("null")).unwrap_or_else(|e| {
        panic!(
            "cyclone_peer.py compress {args:?}: {e}: {text}{}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

fn statuses(v: &Value) -> Vec<i64> {
    v["statuses"]
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_i64).collect())
        .unwrap_or_default()
}

#[test]
fn an_outside_action_client_runs_refuses_and_cancels_cpr_runs() {
    let mut stack = Stack::compressing("compress-action", ControllerForm::Separate);
    // The action's own topics recorded, as `cpr-recorder`'s default (`/cpr/**`) records them.
    let bag = stack.run_dir.join("action-bag");
    let mut record = stack.ns.command(binary("cpr-recorder"));
    record.args([
        "--ros-args",
        "-p",
        &format!("output:={}", bag.display()),
        "-p",
        "include:=[/cpr/compress/**]",
    ]);
    let recorder = ChildGuard::spawn("cpr-recorder", record);
    wait_for_bag(&bag, Duration::from_secs(20));

    // 1. Five compressions at 110 /min, 50 mm.
    let five = goal(
        &stack.ns,
        &["--rate", "110", "--depth", "0.05", "--count", "5"],
    );
    eprintln!("goal 1 (5 compressions): {five}");
    let result = &five["result"];
    assert_eq!(five["accepted"], true, "{five}");
    assert_eq!(result["status"], SUCCEEDED, "{five}");
    assert_eq!(result["success"], true, "{five}");
    assert_eq!(result["reason"], "completed", "{five}");
    let done = result["compressions_done"].as_u64().unwrap_or(0);
    assert!((5..=6).contains(&done), "{five}");
    let rate = result["mean_rate_per_min"].as_f64().unwrap_or(0.0);
    assert!((rate - 110.0).abs() < 6.0, "measured rate {rate}: {five}");
    let depth = result["mean_depth_m"].as_f64().unwrap_or(0.0);
    assert!(
        (depth - 0.05).abs() < 0.006,
        "measured depth {depth}: {five}"
    );
    // Feedback at 10 Hz over the run (about 3 s), counting up to the result's count.
    assert!(five["feedback"].as_u64().unwrap_or(0) >= 10, "{five}");
    assert!(
        five["feedback_max_done"].as_u64().unwrap_or(0) >= 4,
        "{five}"
    );
    let seen = statuses(&five);
    assert!(
        seen.contains(&EXECUTING) && seen.last() == Some(&SUCCEEDED),
        "status list of the goal: {seen:?}"
    );
    let stopped = stack.wait_for_phase("STOPPED", 0, Duration::from_secs(10));
    assert_eq!(stopped["phase"], "STOPPED");

    // The feedback topic under rmw's DDS type name on both ends, the server's writer and
    // the recorder's reader (DDS implementations other than RustDDS match by type name).
    let mut c = python_peer(&stack.ns, "cyclone_peer.py");
    c.args(["endpoints", "rt/cpr/compress/_action/feedback"]);
    let out = ChildGuard::spawn("cyclone_peer endpoints", c)
        .wait_with_timeout(Duration::from_secs(40))
        .expect("cyclone_peer.py endpoints finished");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let found: Value = serde_json::from_str(text.lines().last().unwrap_or("null"))
        .unwrap_or_else(|e| panic!("endpoints: {e}: {text}"));
    let types: Vec<&str> = ["writers", "readers"]
        .iter()
        .flat_map(|k| found[*k].as_array().into_iter().flatten())
        .filter_map(|e| e["type_name"].as_str())
        .collect();
    assert!(
        found["readers"].as_array().is_some_and(|r| !r.is_empty()) && types.len() >= 2,
        "{found}"
    );
    assert!(
        types
            .iter()
            .all(|t| *t == "cpr_msgs::action::dds_::Compress_FeedbackMessage_"),
        "{types:?}"
    );

    // 2. STOPPED: refused with the reason.
    let refused = goal(&stack.ns, &["--count", "5"]);
    eprintln!("goal 2 (in STOPPED): {refused}");
    assert_eq!(refused["accepted"], true, "{refused}");
    assert_eq!(refused["result"]["status"], ABORTED, "{refused}");
    let reason = refused["result"]["reason"].as_str().unwrap_or("");
    assert!(
        reason.starts_with("refused: ") && reason.contains("reset"),
        "{refused}"
    );

    // 3. A new session by the services, then a goal canceled after 3 s.
    for service in ["reset", "adjust", "lock_start"] {
        let answer = stack.call(&format!("/cpr/{service}"), "std_srvs/srv/Trigger", None);
        assert_eq!(answer["success"], true, "{service}: {answer}");
    }
    let canceled = goal(&stack.ns, &["--count", "100", "--cancel-after", "3"]);
    eprintln!("goal 3 (canceled after 3 s): {canceled}");
    assert_eq!(canceled["accepted"], true, "{canceled}");
    assert_eq!(canceled["cancel"]["return_code"], 0, "{canceled}");
    assert_eq!(canceled["cancel"]["goals_canceling"], 1, "{canceled}");
    assert_eq!(canceled["result"]["status"], CANCELED, "{canceled}");
    assert_eq!(canceled["result"]["reason"], "canceled", "{canceled}");
    let done = canceled["result"]["compressions_done"]
        .as_u64()
        .unwrap_or(99);
    assert!(done < 100, "{canceled}");
    let seen = statuses(&canceled);
    assert!(
        seen.contains(&CANCELING) && seen.last() == Some(&CANCELED),
        "status list of the goal: {seen:?}"
    );
    // The result comes once the platform is at rest: it stays where it is.
    let before = stack.plant();
    std::thread::sleep(Duration::from_millis(500));
    let after = stack.plant();
    assert!(
        after.distance(before.position) < 0.5e-3,
        "the platform moved {} m after the result",
        after.distance(before.position)
    );

    // The bag has the action's status and feedback topics, which rosbags decodes with the
    // definitions the recorder wrote, computing the type hashes recorded with them
    // (mcap-ros2-support refuses the derived name `Compress_FeedbackMessage`): the last status list keeps the three goals'
    // ends, the feedback counts the canceled run's compressions.
    recorder.signal(2);
    let stopped = recorder.wait_with_timeout(Duration::from_secs(20));
    assert!(
        stopped.as_ref().is_some_and(|o| o.status.success()),
        "cpr-recorder ends on SIGINT: {stopped:?}"
    );
    let status_topic = "/cpr/compress/_action/status";
    let feedback_topic = "/cpr/compress/_action/feedback";
    let checked = rosbags_check(&bag, &[status_topic, feedback_topic]);
    let topic = |name: &str| {
        checked["topics"]
            .as_array()
            .and_then(|t| t.iter().find(|t| t["topic"] == name))
            .cloned()
            .unwrap_or(Value::Null)
    };
    let status = &topic(status_topic);
    assert_eq!(
        status["type"], "action_msgs/msg/GoalStatusArray",
        "{status}"
    );
    let ends: Vec<i64> = status["last"]["status_list"]
        .as_array()
        .map(|l| l.iter().filter_map(|g| g["status"].as_i64()).collect())
        .unwrap_or_default();
    for end in [SUCCEEDED, ABORTED, CANCELED] {
        assert!(ends.contains(&end), "last status list {ends:?}: {status}");
    }
    let feedback = &topic(feedback_topic);
    assert_eq!(
        feedback["type"], "cpr_msgs/action/Compress_FeedbackMessage",
        "{feedback}"
    );
    assert!(feedback["count"].as_u64().unwrap_or(0) >= 20, "{feedback}");
    eprintln!(
        "recorded: {} feedback messages, the last status list {ends:?}",
        feedback["count"]
    );
    let last = &feedback["last"];
    assert_eq!(
        last["goal_id"]["uuid"].as_array().map(Vec::len),
        Some(16),
        "{last}"
    );
    // The last feedback is at most one stroke behind the result (10 Hz feedback).
    let fed = last["feedback"]["compressions_done"]
        .as_u64()
        .unwrap_or(u64::MAX);
    assert!(
        fed <= done && fed + 1 >= done && fed > 0,
        "the canceled run's last feedback {last}, its result {done}"
    );

    let logs = stack.stop_and_collect_logs();
    assert!(
        logs.contains("Compress goal"),
        "no goal in the logs:\n{logs}"
    );
}
