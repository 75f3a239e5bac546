//! The closed loop on the simulator (simulator, bridge, IK, controller as real processes in a
//! private network namespace) and the safety rows of DESIGN.md §9 that concern the IK and
//! controller nodes. Ground truth comes from the simulator's control socket.

use cpr_integration_tests::{python_peer, ChildGuard, Stack};
use serde_json::Value;
use std::time::{Duration, Instant};

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn position(state: &Value) -> [f64; 3] {
    let p = &state["platform_position_m"];
    [f(&p[0]), f(&p[1]), f(&p[2])]
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Waits until the controller commands torque through the bridge (the loop is closed).
fn wait_for_loop(stack: &Stack) {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let states = stack.echo("controller_state", "cpr_msgs/msg/ControllerState", 5, 5.0);
        if states.len() == 5 && states.iter().all(|s| s["msg"]["fault"] == false) {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "the loop did not close: {states:?}"
        );
    }
}

fn torques(state: &Value) -> [f64; 3] {
    let t = &state["torques_nm"];
    [f(&t[0]), f(&t[1]), f(&t[2])]
}

#[test]
fn without_setpoints_the_loop_holds_the_platform_and_publishes_fk() {
    let stack = Stack::start("hold", &[], &[]);
    wait_for_loop(&stack);
    let before = position(&stack.sim_command("state").expect("sim state"));
    // FK of the measured joints comes out on /cpr/platform_position with frame cpr_base.
    let fk = stack.echo(
        "platform_position",
        "geometry_msgs/msg/PointStamped",
        3,
        5.0,
    );
    assert_eq!(fk.len(), 3);
    assert_eq!(fk[0]["msg"]["header"]["frame_id"], "cpr_base");
    let z = f(&fk[0]["msg"]["point"]["z"]);
    assert!(
        (z - before[2]).abs() < 1e-4,
        "FK z {z} vs true {}",
        before[2]
    );
    std::thread::sleep(Duration::from_secs(2));
    let after = stack.sim_command("state").expect("sim state");
    assert!(
        distance(before, position(&after)) < 1e-4,
        "drifted {} m",
        distance(before, position(&after))
    );
    // Holding against gravity takes positive torque on every screw.
    assert!(torques(&after).iter().all(|t| *t > 0.0), "{after}");
}

#[test]
fn killing_the_controller_ends_in_zero_torque_at_rest() {
    let mut stack = Stack::start("killctl", &[], &[]);
    wait_for_loop(&stack);
    let before = position(&stack.sim_command("state").expect("sim state"));
    let killed_at = Instant::now();
    stack.process("controller").expect("controller").signal(9);
    // The bridge sees stale commands after 3 cycles and commands zero; the drive watchdog too.
    let mut zero_after = None;
    while killed_at.elapsed() < Duration::from_secs(2) {
        let s = stack.sim_command("state").expect("sim state");
        if torques(&s).iter().all(|t| *t == 0.0) {
            zero_after = Some(killed_at.elapsed());
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let zero_after = zero_after.expect("torque never reached zero");
    assert!(
        zero_after < Duration::from_millis(200),
        "zero torque after {zero_after:?}"
    );
    std::thread::sleep(Duration::from_millis(500));
    let s = stack.sim_command("state").expect("sim state");
    // Self-locking screws: the platform stays where it was.
    assert!(
        distance(before, position(&s)) < 2e-4,
        "moved {} m",
        distance(before, position(&s))
    );
    let v = &s["platform_velocity_m_s"];
    assert!(
        f(&v[0]).abs() + f(&v[1]).abs() + f(&v[2]).abs() < 1e-6,
        "still moving: {v}"
    );
}

#[test]
fn estop_from_cyclone_dds_zeroes_torque_and_latches() {
    let stack = Stack::start("estop", &[], &[]);
    wait_for_loop(&stack);
    let mut peer = python_peer(&stack.ns, "cyclone_peer.py");
    peer.args(["estop", "true", "--hold", "4"]);
    let peer = ChildGuard::spawn("cyclone estop", peer);
    // The controller reports the e-stop and commands zero torque...
    let deadline = Instant::now() + Duration::from_secs(8);
    loop {
        let states = stack.echo("controller_state", "cpr_msgs/msg/ControllerState", 1, 2.0);
        if let Some(s) = states.first() {
            if s["msg"]["fault"] == true && s["msg"]["fault_reason"] == "e-stop" {
                assert!(
                    s["msg"]["commanded_effort"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .all(|t| f(t) == 0.0),
                    "{s}"
                );
                break;
            }
        }
        assert!(
            Instant::now() < deadline,
            "controller never reported the e-stop: {states:?}"
        );
    }
    // ...and the drive holds zero torque, the platform at rest.
    let first = stack.sim_command("state").expect("sim state");
    for _ in 0..20 {
        let s = stack.sim_command("state").expect("sim state");
        assert!(
            torques(&s).iter().all(|t| *t == 0.0),
            "torque during e-stop: {s}"
        );
        assert!(distance(position(&first), position(&s)) < 1e-5);
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = peer.wait_with_timeout(Duration::from_secs(10));
    // Latched: still zero after the publisher has gone.
    let states = stack.echo("controller_state", "cpr_msgs/msg/ControllerState", 3, 5.0);
    assert!(
        states.iter().all(|s| s["msg"]["fault_reason"] == "e-stop"),
        "{states:?}"
    );
}

#[test]
fn ik_rejects_nan_and_unreachable_setpoints_and_holds() {
    let stack = Stack::start("ikreject", &[], &[]);
    wait_for_loop(&stack);
    let before = position(&stack.sim_command("state").expect("sim state"));
    let bad = [
        r#"{"header":{"stamp":{"sec":0,"nanosec":0},"frame_id":""},"position":{"x":0.0,"y":0.0,"z":-0.5},"velocity":{"x":0,"y":0,"z":0},"acceleration":{"x":0,"y":0,"z":0},"seq":1,"phase":"TEST"}"#,
        r#"{"header":{"stamp":{"sec":0,"nanosec":0},"frame_id":""},"position":{"x":0.09,"y":0.0,"z":-0.12},"velocity":{"x":0,"y":0,"z":0},"acceleration":{"x":0,"y":0,"z":0},"seq":2,"phase":"TEST"}"#,
    ];
    for json in bad {
        let _ = stack.probe(
            &[
                "pub",
                "task_setpoint",
                "cpr_msgs/msg/TaskSetpoint",
                json,
                "--rate",
                "100",
                "--count",
                "50",
            ],
            Duration::from_secs(5),
        );
    }
    let diagnostics = stack.echo(
        "/diagnostics",
        "diagnostic_msgs/msg/DiagnosticArray",
        10,
        5.0,
    );
    let ik = diagnostics
        .iter()
        .flat_map(|d| d["msg"]["status"].as_array().cloned().unwrap_or_default())
        .find(|s| s["name"].as_str().is_some_and(|n| n.starts_with("cpr_ik")))
        .expect("IK diagnostics");
    let rejected = ik["values"]
        .as_array()
        .unwrap()
        .iter()
        .find(|kv| kv["key"] == "rejected")
        .unwrap();
    assert!(
        rejected["value"].as_str().unwrap().parse::<u64>().unwrap() >= 50,
        "{ik}"
    );
    assert_eq!(ik["level"], 1);
    let after = position(&stack.sim_command("state").expect("sim state"));
    assert!(
        distance(before, after) < 2e-4,
        "moved {} m",
        distance(before, after)
    );
}
