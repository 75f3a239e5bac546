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
        &["--ros-args", "-p", "mode:=continuous"],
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
fn an_infeasible_depth_is_refused_with_the_largest_feasible_depth() {
    let (lines, _) = scenario(
        "traj-infeasible",
        &["--ros-args", "-p", "depth:=0.060"],
        &[
            "--initial",
            "0,0,-0.150",
            "call:adjust",
            "call:lock_start",
            "call:start",
            "status",
        ],
        40,
    );
    let start = step(&lines, "call:start");
    assert_eq!(start["success"], false, "{start}");
    let message = start["message"].as_str().unwrap();
    assert!(message.contains("60.0 mm stroke"), "{message}");
    assert!(
        message.contains("largest feasible depth from this start position is 38."),
        "{message}"
    );
    assert_eq!(step(&lines, "status")["status"]["phase"], "ADJUST");
}

#[test]
fn fifteen_two_pauses_for_ventilation_and_set_mode_validates() {
    let (lines, _) = scenario(
        "traj-15-2",
        &[
            "--ros-args",
            "-p",
            "rate_per_min:=120.0",
            "-p",
            "ventilation_pause:=1.0",
        ],
        &[
            "mode:bogus",
            "mode:15:2",
            "call:adjust",
            "call:lock_start",
            "call:start",
            "sleep:0.3",
            "wait-phase:PAUSED:10",
            "wait-phase:ACTIVE:3",
            "status",
            "mode:paper-trajectory",
        ],
        60,
    );
    assert_eq!(step(&lines, "mode:bogus")["success"], false);
    assert_eq!(step(&lines, "mode:15:2")["success"], true);
    let early = &step(&lines, "sleep:0.3")["status"];
    assert_eq!(early["mode"], "15:2");
    assert_eq!(early["compressions_until_pause"], 15, "{early}");
    assert!((f(&early["next_pause_in_s"]) - 7.2).abs() < 0.15, "{early}");
    let paused = step(&lines, "wait-phase:PAUSED:10");
    assert_eq!(paused["ok"], true, "{paused}");
    assert_eq!(paused["status"]["compressions_done"], 15, "{paused}");
    assert_eq!(step(&lines, "wait-phase:ACTIVE:3")["ok"], true);
    // Switching to the paper trajectory while compressing is refused.
    let switch = step(&lines, "mode:paper-trajectory");
    assert_eq!(switch["success"], false);
    assert!(
        switch["message"].as_str().unwrap().contains("stop first"),
        "{switch}"
    );
}

#[test]
fn estop_stops_at_once_and_latches_until_reset() {
    let (lines, stderr) = scenario(
        "traj-estop",
        &[],
        &[
            "call:adjust",
            "call:lock_start",
            "call:start",
            "sleep:0.5",
            "estop:true",
            "wait-phase:STOPPED:2",
            "collect:0.5",
            "call:reset",
            "estop:false",
            "sleep:0.2",
            "call:start",
            "call:reset",
            "wait-phase:IDLE:3",
        ],
        40,
    );
    let stopped = step(&lines, "wait-phase:STOPPED:2");
    assert_eq!(stopped["ok"], true, "{stopped}");
    assert_eq!(stopped["status"]["estop"], true);
    // Holding: the setpoint does not move after the e-stop.
    let held = step(&lines, "collect:0.5");
    assert!(f(&held["max_z"]) - f(&held["min_z"]) < 1e-12, "{held}");
    assert_eq!(held["max_speed"], 0.0);
    let resets: Vec<_> = lines.iter().filter(|l| l["step"] == "call:reset").collect();
    assert_eq!(resets[0]["success"], false);
    assert!(
        resets[0]["message"]
            .as_str()
            .unwrap()
            .contains("still asserted"),
        "{}",
        resets[0]
    );
    let start = step(&lines, "call:start");
    let starts: Vec<_> = lines.iter().filter(|l| l["step"] == "call:start").collect();
    assert_eq!(starts.len(), 2, "{start}");
    assert_eq!(
        starts[1]["success"], false,
        "latched until reset: {}",
        starts[1]
    );
    assert_eq!(resets[1]["success"], true, "{}", resets[1]);
    let idle = step(&lines, "wait-phase:IDLE:3");
    assert_eq!(idle["ok"], true);
    assert_eq!(idle["status"]["estop"], false);
    assert!(stderr.contains("e-stop"), "{stderr}");
}

#[test]
fn auto_start_descends_to_the_chest_locks_and_compresses() {
    let chest = -0.130;
    let (lines, stderr) = scenario(
        "traj-auto",
        &["--ros-args", "-p", "auto_start:=true"],
        &[
            "--initial",
            "0,0,-0.1245",
            "--chest-z",
            "-0.130",
            "wait-phase:ACTIVE:10",
            "collect:2",
        ],
        40,
    );
    assert_eq!(
        step(&lines, "wait-phase:ACTIVE:10")["ok"],
        true,
        "{lines:#?}\n{stderr}"
    );
    let active = step(&lines, "collect:2");
    let start_z = f(&active["max_z"]);
    // Contact at 10 N on a 5490 N/m chest is ~1.8 mm below its surface (+ the stopping ramp).
    assert!(
        start_z < chest - 0.0015 && start_z > chest - 0.004,
        "start {start_z}"
    );
    assert!(
        (f(&active["min_z"]) - (start_z - 0.053)).abs() < 2e-4,
        "{active}"
    );
}

#[test]
fn auto_start_without_contact_stops_with_a_reason() {
    let (lines, stderr) = scenario(
        "traj-nocontact",
        &[
            "--ros-args",
            "-p",
            "auto_start:=true",
            "-p",
            "approach_speed:=0.02",
        ],
        &["--initial", "0,0,-0.1245", "wait-phase:STOPPED:10"],
        40,
    );
    assert_eq!(
        step(&lines, "wait-phase:STOPPED:10")["ok"],
        true,
        "{lines:#?}"
    );
    assert!(stderr.contains("no contact"), "{stderr}");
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
fn teleop_moves_the_platform_in_adjust_clamped_to_the_usable_cylinder() {
    let (lines, stderr) = scenario(
        "traj-teleop",
        &[],
        &[
            "--initial",
            "0,0,-0.1245",
            "call:adjust",
            "target:0,0,-0.3",
            "sleep:4",
            "target:0,0,-0.110",
            "sleep:5",
            "jog:0,0,-0.01:1",
            "sleep:0.6",
            "collect:0.5",
            "target:nan,0,-0.1",
            "call:lock_start",
            "call:start",
            "jog:0,0,0.01:0.3",
            "collect:1",
        ],
        60,
    );
    // The first target is clamped to the bottom of the usable cylinder (z ≈ −148.0 mm).
    let clamped = &step(&lines, "sleep:4")["status"];
    assert_eq!(clamped["phase"], "ADJUST");
    assert!(stderr.contains("clamped"), "{stderr}");
    // Jogging down at 10 mm/s for 1 s from −110 mm; the jog stops 200 ms after the last
    // command (then decelerates): ≈ 12 mm in all (at most 13.5 mm), then at rest. A stall of
    // the sender or the last commands lost (best effort) stop it up to ≈ 0.1 s earlier, as
    // they should (11.4 mm seen once): at least 11 mm.
    let after_jog = step(&lines, "collect:0.5");
    let z = f(&after_jog["last_position"][2]);
    assert!(z < -0.121 && z > -0.1245, "{after_jog}");
    assert!(f(&after_jog["max_speed"]) < 1e-4, "settling: {after_jog}");
    assert!(stderr.contains("NaN"), "{stderr}");
    assert_eq!(step(&lines, "call:lock_start")["success"], true);
    assert_eq!(step(&lines, "call:start")["success"], true);
    // Teleop is ignored while compressing: strokes from the locked start, undisturbed.
    let active = step(&lines, "collect:1");
    assert!((f(&active["max_z"]) - z).abs() < 1e-6, "{active}");
    assert!((f(&active["min_z"]) - (z - 0.053)).abs() < 2e-4, "{active}");
}

#[test]
fn run_time_parameter_changes_apply_at_the_next_stroke() {
    let probe = binary("cpr-probe").display().to_string();
    let (lines, stderr) = scenario(
        "traj-params",
        &[],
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
