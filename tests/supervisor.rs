//! `cpr-supervisor` on the whole simulated stack (simulator with Tsitlik's chest, bridge, IK,
//! controller at the contact gains, trajectory compressing on its own as `cpr-launch sim
//! --mode cpr` does): it trips the latched /cpr/estop when the tracking error exceeds its
//! limit; its reset, called over DDS, is refused while the cause persists and accepted once
//! it is gone; /diagnostics_agg has a level per node. Every other trip (force, depth, lost
//! node) is tested lock-step in nodes/cpr-sim/tests/supervisor.rs.

use cpr_integration_tests::{binary, repo_root, ChildGuard, Stack, SIM_CHEST};
use serde_json::Value;
use std::sync::Mutex;
use std::time::{Duration, Instant};

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// The stack with the trajectory compressing (auto start on the chest at z = −128 mm) and
/// the supervisor, both with params/sim.yaml plus `supervisor_args`.
fn compressing_stack(label: &str, supervisor_args: &[&str]) -> Stack {
    let mut stack = Stack::start(
        label,
        SIM_CHEST,
        &[("controller", &["-p", "kp:=10000.0", "-p", "kd:=200.0"])],
    );
    let params = repo_root().join("params/sim.yaml").display().to_string();
    let mut trajectory = stack.ns.command(binary("cpr-trajectory"));
    trajectory.args([
        "--ros-args",
        "--params-file",
        &params,
        "-p",
        "mode:=continuous",
        "-p",
        "auto_start:=true",
    ]);
    stack
        .processes
        .push(ChildGuard::spawn("trajectory", trajectory));
    let mut supervisor = stack.ns.command(binary("cpr-supervisor"));
    supervisor
        .args(["--ros-args", "--params-file", &params])
        .args(supervisor_args);
    stack
        .processes
        .push(ChildGuard::spawn("supervisor", supervisor));
    // Wait for compressions: the status says ACTIVE and the platform is below the chest.
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let status = stack.echo("status", "cpr_msgs/msg/CprStatus", 1, 5.0);
        if status.first().is_some_and(|s| {
            s["msg"]["phase"] == "ACTIVE" && s["msg"]["compressions_done"].as_u64() >= Some(1)
        }) {
            return stack;
        }
        if Instant::now() > deadline {
            let log = stop_and_log(&mut stack, "supervisor");
            panic!("compressions did not start: {status:?}\nsupervisor: {log}");
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// The newest message of `topic` within a window of `window_s` (a late subscriber of a
/// reliable transient-local topic may first get older samples the writer still holds).
fn latest(stack: &Stack, topic: &str, kind: &str, window_s: f64) -> Value {
    let all = stack.probe(
        &[
            "echo",
            topic,
            kind,
            "--count",
            "100000",
            "--timeout",
            &window_s.to_string(),
        ],
        Duration::from_secs_f64(window_s),
    );
    all.last()
        .cloned()
        .unwrap_or_else(|| panic!("nothing on {topic} in {window_s} s"))
}

/// Stops a process of the stack (SIGINT) and returns its stderr.
fn stop_and_log(stack: &mut Stack, label: &str) -> String {
    let Some(i) = stack.processes.iter().position(|p| p.label == label) else {
        return String::new();
    };
    let process = stack.processes.remove(i);
    process.signal(2);
    process
        .wait_with_timeout(Duration::from_secs(5))
        .map(|o| String::from_utf8_lossy(&o.stderr).to_string())
        .unwrap_or_default()
}

/// Waits until the newest /cpr/estop is `value`; true when it is.
fn wait_estop(stack: &Stack, value: bool, timeout_s: f64) -> bool {
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s);
    while Instant::now() < deadline {
        let m = stack.probe(
            &[
                "echo",
                "estop",
                "std_msgs/msg/Bool",
                "--count",
                "100",
                "--timeout",
                "1.0",
            ],
            Duration::from_secs(1),
        );
        if m.last().is_some_and(|m| m["msg"]["data"] == value) {
            return true;
        }
    }
    false
}

fn call(stack: &Stack, service: &str) -> Value {
    stack
        .probe(
            &["call", service, "std_srvs/srv/Trigger", "--timeout", "10"],
            Duration::from_secs(10),
        )
        .into_iter()
        .next()
        .unwrap_or_else(|| panic!("no reply from {service}"))
}

fn param_set(stack: &Stack, name: &str, value: &str) {
    let r = stack.probe(
        &["param-set", "/cpr/cpr_supervisor", name, value],
        Duration::from_secs(10),
    );
    assert_eq!(
        r.first().map(|r| r["results"][0]["successful"].clone()),
        Some(Value::Bool(true)),
        "param-set {name}: {r:?}"
    );
}

/// The newest /diagnostics_agg.
fn aggregate(stack: &Stack) -> Value {
    let a = stack.echo(
        "/diagnostics_agg",
        "diagnostic_msgs/msg/DiagnosticArray",
        2,
        5.0,
    );
    a.last().cloned().expect("/diagnostics_agg")["msg"].clone()
}

fn agg_level(agg: &Value, name: &str) -> Option<u64> {
    agg["status"]
        .as_array()?
        .iter()
        .find(|s| s["name"] == name)
        .and_then(|s| s["level"].as_u64())
}

fn supervisor_message(agg: &Value) -> String {
    agg["status"]
        .as_array()
        .and_then(|a| a.iter().find(|s| s["name"] == "/cpr/cpr_supervisor"))
        .map(|s| s["message"].as_str().unwrap_or_default().to_string())
        .unwrap_or_default()
}

fn position(state: &Value) -> [f64; 3] {
    let p = &state["platform_position_m"];
    [f(&p[0]), f(&p[1]), f(&p[2])]
}

#[test]
fn tracking_error_limit_trips_and_reset_waits_for_the_cause_to_go() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let stack = compressing_stack("sup-track", &[]);
    assert!(
        stack.echo("estop", "std_msgs/msg/Bool", 1, 1.5).is_empty(),
        "no e-stop while compressing within the limits"
    );
    // A limit below the running error (µm while compressing), judged sample by sample: with
    // the load feed-forward the error crosses zero within each stroke and rests near zero
    // at the top, so no 50 ms stretch above 0.1 µm is guaranteed.
    param_set(&stack, "tracking_error_hold", "0.0");
    param_set(&stack, "max_tracking_error", "1.0e-7");
    assert!(
        wait_estop(&stack, true, 5.0),
        "e-stop on the tracking error"
    );
    let agg = aggregate(&stack);
    assert!(supervisor_message(&agg).contains("tracking error"), "{agg}");
    // The error stays above 0.1 µm at rest (screws locked where the e-stop caught them, the
    // setpoint held): refused, with the reason.
    let refused = call(&stack, "/cpr/cpr_supervisor/reset");
    assert_eq!(refused["success"], false, "{refused}");
    assert!(
        refused["message"]
            .as_str()
            .unwrap()
            .contains("tracking error"),
        "{refused}"
    );
    // The cause gone (limit back to 10 mm): accepted, /cpr/estop false.
    param_set(&stack, "max_tracking_error", "0.01");
    let accepted = call(&stack, "/cpr/cpr_supervisor/reset");
    assert_eq!(accepted["success"], true, "{accepted}");
    assert!(wait_estop(&stack, false, 5.0), "e-stop released");
    let agg = aggregate(&stack);
    assert_eq!(agg_level(&agg, "/cpr/cpr_supervisor"), Some(0), "{agg}");
    // Re-armed by the same reset: the controller's latch cleared and the drive enabled
    // again; the trajectory stays STOPPED, holding, until its own reset.
    let deadline = Instant::now() + Duration::from_secs(8);
    loop {
        let c = stack.echo("controller_state", "cpr_msgs/msg/ControllerState", 3, 3.0);
        let sim = stack.sim_command("state");
        if c.len() == 3
            && c.iter().all(|c| c["msg"]["fault"] == false)
            && sim.as_ref().is_some_and(|s| s["enabled"] == true)
        {
            break;
        }
        assert!(Instant::now() < deadline, "not re-armed: {c:?} {sim:?}");
    }
    let status = latest(&stack, "status", "cpr_msgs/msg/CprStatus", 1.5);
    assert_eq!(status["msg"]["phase"], "STOPPED", "{status}");
    // Held under control now (torque on, so not locked): it does not sink (0.01 mm on a quiet
    // host; 0.55 mm seen while the host was overloaded; a drive left disabled or a controller
    // left latched would let it drift or lock, and no stroke may start).
    let a = position(&stack.sim_command("state").expect("sim state"));
    std::thread::sleep(Duration::from_millis(500));
    let b = position(&stack.sim_command("state").expect("sim state"));
    assert!((a[2] - b[2]).abs() < 2e-3, "{a:?} → {b:?}");
}
