//! `cpr-trajectory` as a process, driven over DDS by `cpr_trajectory_peer` (an example of the
//! cpr-trajectory crate that plays the rest of the robot and calls the services), each test
//! in its own network namespace. Build first: `cargo build -p cpr-trajectory --all-targets`
//! (or `cargo test --workspace`).

use cpr_integration_tests::{binary, ChildGuard, NetNs};
use serde_json::Value;
use std::time::Duration;

const SIGINT: i32 = 2;

/// Runs the node with `node_args` and the peer with `peer_args`; returns the peer's JSON lines
/// by step name (later steps with the same name overwrite earlier ones, so name them apart
/// with distinct arguments) and in order, plus the node's stderr.
fn scenario(
    label: &str,
    node_args: &[&str],
    peer_args: &[&str],
    timeout_s: u64,
) -> (Vec<Value>, String) {
    let ns = NetNs::new(label);
    let mut node_cmd = ns.command(binary("cpr-trajectory"));
    node_cmd.env("ROS_DOMAIN_ID", "31").args(node_args);
    let node = ChildGuard::spawn("cpr-trajectory", node_cmd);
    let mut peer_cmd = ns.command(binary("cpr_trajectory_peer"));
    peer_cmd.env("ROS_DOMAIN_ID", "31").args(peer_args);
    let peer = ChildGuard::spawn("cpr_trajectory_peer", peer_cmd);
    let out = peer
        .wait_with_timeout(Duration::from_secs(timeout_s))
        .expect("peer finished");
    node.signal(SIGINT);
    let node_out = node
        .wait_with_timeout(Duration::from_secs(10))
        .expect("node exits on SIGINT");
    let stderr = String::from_utf8_lossy(&node_out.stderr).to_string();
    assert!(
        node_out.status.success(),
        "node exit {:?}: {stderr}",
        node_out.status
    );
    let lines: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    assert!(
        lines.last().is_some_and(|l| l["step"] == "done"),
        "peer did not finish: {lines:?}\npeer stderr: {}\nnode stderr: {stderr}",
        String::from_utf8_lossy(&out.stderr)
    );
    (lines, stderr)
}

fn step<'a>(lines: &'a [Value], name: &str) -> &'a Value {
    lines
        .iter()
        .find(|l| l["step"] == name)
        .unwrap_or_else(|| panic!("no step {name} in {lines:#?}"))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

#[test]
fn services_drive_compressions_and_the_status_reports_them() {
    let home = -0.1245;
    let (lines, stderr) = scenario(
        "traj-services",
        // No chest probe: the peer's platform follows the setpoints with no chest under it,
        // and this test times the service flow (the probe: nodes/cpr-cores/tests/chest_probe.rs
        // and the lock-step runs of cpr-sim).
        &[
            "--ros-args",
            "-p",
            "mode:=continuous",
            "-p",
            "chest_probe_depth:=0.0",
        ],
        &[
            "--initial",
            "0,0,-0.1245",
            "collect:0.5",
            "call:start",
            "call:lock_start",
            "call:adjust",
            "call:lock_start",
            "call:start",
            "collect:3",
            "call:pause",
            "wait-phase:PAUSED:5",
            "call:resume",
            "wait-phase:ACTIVE:5",
            "call:stop",
            "wait-phase:STOPPED:5",
            "collect:2",
            "call:reset",
            "wait-phase:IDLE:5",
        ],
        60,
    );
    // IDLE: holding where the platform is.
    let idle = step(&lines, "collect:0.5");
    assert_eq!(idle["phases"], serde_json::json!(["IDLE"]), "{idle}");
    assert!((f(&idle["min_z"]) - home).abs() < 1e-9);
    // Refusals name the reason.
    let refused = step(&lines, "call:start");
    assert_eq!(refused["success"], false);
    assert!(
        refused["message"].as_str().unwrap().contains("adjust"),
        "{refused}"
    );
    let locked = lines
        .iter()
        .filter(|l| l["step"] == "call:lock_start")
        .collect::<Vec<_>>();
    assert_eq!(locked[0]["success"], false, "lock_start in IDLE is refused");
    assert_eq!(locked[1]["success"], true, "{}", locked[1]);
    let started = lines
        .iter()
        .filter(|l| l["step"] == "call:start")
        .nth(1)
        .unwrap();
    assert_eq!(started["success"], true, "{started}");
    // ACTIVE: strokes of 53 mm below the start position, full recoil, at 102 /min.
    let active = step(&lines, "collect:3");
    // (Setpoints queued before the start call may still arrive first, marked ADJUST.)
    let phases = active["phases"].as_array().unwrap();
    assert_eq!(phases.last().unwrap(), "ACTIVE", "{active}");
    assert!(
        phases.iter().all(|p| p == "ADJUST" || p == "ACTIVE"),
        "{active}"
    );
    assert!(
        (f(&active["min_z"]) - (home - 0.053)).abs() < 2e-4,
        "{active}"
    );
    assert!((f(&active["max_z"]) - home).abs() < 1e-6, "{active}");
    assert_eq!(active["frame"], "cpr_base");
    assert_eq!(active["seq_increasing"], true);
    assert!(f(&active["count"]) > 2000.0, "~1000 setpoints/s: {active}");
    let ahead = f(&active["mean_lookahead_s"]);
    assert!(
        ahead > 0.0 && ahead <= 0.0021,
        "stamped now + lookahead: {ahead}"
    );
    assert!(f(&active["max_speed"]) < 0.3942 * 1.001, "{active}");
    let status = &active["status"];
    assert_eq!(status["mode"], "continuous");
    assert!(
        status["compressions_done"].as_u64().unwrap() >= 4,
        "{status}"
    );
    assert!(
        (f(&status["rate_per_min"]) - 102.0).abs() < 1.5,
        "measured rate: {status}"
    );
    assert!(
        (f(&status["depth_m"]) - 0.053).abs() < 1e-3,
        "measured depth: {status}"
    );
    assert_eq!(f(&status["set_rate_per_min"]), 102.0);
    assert_eq!(f(&status["set_depth_m"]), 0.053);
    assert_eq!(status["estop"], false);
    for s in [
        "wait-phase:PAUSED:5",
        "wait-phase:ACTIVE:5",
        "wait-phase:STOPPED:5",
        "wait-phase:IDLE:5",
    ] {
        assert_eq!(step(&lines, s)["ok"], true, "{s}: {lines:#?}");
    }
    // STOPPED: the stroke finishes, then the platform retracts to park (home).
    let stopped = step(&lines, "collect:2");
    assert_eq!(stopped["phases"], serde_json::json!(["STOPPED"]));
    let last = &stopped["last_position"];
    assert!((f(&last[2]) - home).abs() < 1e-5, "{stopped}");
    assert!(stderr.contains("compressions started"), "{stderr}");
}

#[test]
fn command_line_mode_runs_the_paper_trajectory() {
    let (lines, _) = scenario(
        "traj-paper",
        &[
            "--mode",
            "paper-trajectory",
            "--ros-args",
            "--log-level",
            "warn",
        ],
        &[
            "--initial",
            "0,0,-0.1245",
            "wait-phase:ACTIVE:10",
            "sleep:2.2",
            "collect:4",
            "call:stop",
            "wait-phase:STOPPED:3",
        ],
        40,
    );
    let run = step(&lines, "collect:4");
    assert_eq!(run["status"]["mode"], "paper-trajectory");
    // Eq 33: z between −130 and −90 mm over one 4 s period.
    assert!((f(&run["min_z"]) + 0.130).abs() < 1e-3, "{run}");
    assert!((f(&run["max_z"]) + 0.090).abs() < 1e-3, "{run}");
    assert!(f(&run["max_speed"]) < 0.1, "{run}");
    assert_eq!(step(&lines, "call:stop")["success"], true);
    assert_eq!(step(&lines, "wait-phase:STOPPED:3")["ok"], true);
}

#[test]
fn run_time_parameter_changes_apply_at_the_next_stroke() {
    let probe = binary("cpr-probe").display().to_string();
    let (lines, stderr) = scenario(
        "traj-params",
        &["--ros-args", "-p", "chest_probe_depth:=0.0"],
        &[
            "--probe",
            &probe,
            "call:adjust",
            "call:lock_start",
            "call:start",
            "collect:1.5",
            "param:depth:0.058",
            "param:rate_per_min:120.0",
            "param:depth:0.07",
            "sleep:1.2",
            "collect:2",
        ],
        60,
    );
    let before = step(&lines, "collect:1.5");
    let start_z = f(&before["max_z"]);
    assert!(
        (f(&before["min_z"]) - (start_z - 0.053)).abs() < 2e-4,
        "{before}"
    );
    assert_eq!(step(&lines, "param:depth:0.058")["exit"], 0, "{lines:#?}");
    assert_eq!(step(&lines, "param:rate_per_min:120.0")["exit"], 0);
    // Out of the guideline range: refused by the parameter service.
    let refused = step(&lines, "param:depth:0.07");
    assert!(refused.to_string().contains("false"), "{refused}");
    let after = step(&lines, "collect:2");
    assert!(
        (f(&after["min_z"]) - (start_z - 0.058)).abs() < 2e-4,
        "{after}"
    );
    let status = &after["status"];
    assert_eq!(f(&status["set_depth_m"]), 0.058);
    assert_eq!(f(&status["set_rate_per_min"]), 120.0);
    assert!((f(&status["rate_per_min"]) - 120.0).abs() < 2.0, "{status}");
    assert!((f(&status["depth_m"]) - 0.058).abs() < 1e-3, "{status}");
    assert!(stderr.contains("parameter depth"), "{stderr}");
}

#[test]
fn bad_parameters_exit_2_with_one_line() {
    let ns = NetNs::new("traj-badparams");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--ros-args", "-p", "rate_per_min:=130.0"],
            "rate_per_min",
        ),
        (vec!["--ros-args", "-p", "depth:=0.07"], "depth"),
        (vec!["--ros-args", "-p", "mode:=bogus"], "mode"),
        (vec!["--mode", "bogus"], "bogus"),
        (
            vec!["--ros-args", "-p", "park_position:=[0.0, 0.0, 0.0]"],
            "park_position",
        ),
        (
            vec!["--ros-args", "-p", "park_position:=[0.0, 0.0]"],
            "park_position",
        ),
        (
            vec!["--ros-args", "-p", "geometry.leg_length:=0.1"],
            "geometry.leg_length",
        ),
        (vec!["--bogus"], "--bogus"),
    ];
    for (args, named) in cases {
        let mut c = ns.command(binary("cpr-trajectory"));
        c.args(&args);
        let out = ChildGuard::spawn("cpr-trajectory", c)
            .wait_with_timeout(Duration::from_secs(20))
            .expect("exits");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains(named), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}
