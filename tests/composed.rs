//! The composed form (`-p controller:=composed`, nodes/cpr-dct0040-bridge/src/composed.rs) on
//! the simulator: the controller runs in the bridge's serial thread, no cpr-controller
//! process. Simulator, bridge, IK and trajectory in a private network namespace, compressing
//! against the simulated chest as `cpr-launch sim --mode cpr --controller composed` does.
//!
//! What these show: the composed bridge serves /cpr/cpr_controller (its controller_state
//! lets the trajectory find the chest, its effort commands are on the topic, its `~/reset`
//! answers), compressions reach depth at the set rate (the checks of tests/cpr_compressions.rs
//! over fewer strokes), an e-stop from a participant the project did not write zeroes the
//! torque, a kill -9 of the bridge (controller and link in one process) leaves the drive
//! to its watchdog, and a kill -9 of the trajectory leaves the composed controller holding
//! (stale setpoints). Bounds as in tests/faults.rs: what no stall of a loaded 2-core
//! virtual machine breaks (safe state within 200 ms, 15 / 20 mm, at rest for 1 s).

use cpr_integration_tests::compressions::{check, start_height, strokes};
use cpr_integration_tests::{python_peer, ChildGuard, ControllerForm, SafeStateBound, Stack};
use serde_json::Value;
use std::time::{Duration, Instant};

/// The composed stack compressing: auto start finds the chest (from the composed
/// controller's contact-force estimate), locks, starts; returns once two compressions are
/// done.
fn compressing(label: &str) -> Stack {
    Stack::compressing(label, ControllerForm::Composed)
}

fn stamp(v: &Value) -> f64 {
    let s = &v["msg"]["header"]["stamp"];
    s["sec"].as_f64().unwrap_or(0.0) + s["nanosec"].as_f64().unwrap_or(0.0) * 1e-9
}

#[test]
fn composed_controller_compresses_to_depth_and_an_estop_zeroes_the_torque() {
    let mut stack = compressing("composed");
    // The controller's outputs are on their topics, from the bridge process.
    let efforts = stack.echo("effort_command", "std_msgs/msg/Float64MultiArray", 50, 5.0);
    assert!(
        efforts.len() >= 50
            && efforts
                .iter()
                .all(|m| m["msg"]["data"].as_array().map(Vec::len) == Some(3)),
        "effort commands of the composed controller: {} messages",
        efforts.len()
    );
    // Eight seconds of strokes (about 13), from the FK of the measured joints.
    let positions = stack.echo(
        "platform_position",
        "geometry_msgs/msg/PointStamped",
        1_000_000,
        8.0,
    );
    let samples: Vec<(f64, f64)> = positions
        .iter()
        .map(|v| {
            (
                stamp(v),
                v["msg"]["point"]["z"].as_f64().unwrap_or(f64::NAN),
            )
        })
        .collect();
    // The window opens at any point of a stroke: its first one is not judged.
    let found: Vec<_> = strokes(&samples, start_height(&samples))
        .into_iter()
        .skip(1)
        .collect();
    if found.len() < 10 {
        panic!(
            "{} strokes in 8 s\n{}",
            found.len(),
            stack.stop_and_collect_logs()
        );
    }
    check(&found, 102.0, 0.053, 10);

    // E-stop from Cyclone DDS (latched QoS), once the 6 /cpr/estop readers matched it (the
    // bridge's three and the trajectory's three; the composed controller reads the bridge's),
    // held to the end of the test (a writer that leaves takes its e-stop with it).
    let mark = stack.run_dir.join("estop-written");
    let mut peer = python_peer(&stack.ns, "cyclone_peer.py");
    peer.args([
        "estop",
        "true",
        "--hold",
        "15",
        "--delay",
        "1.0",
        "--qos",
        "latched",
        "--readers",
        "6",
        "--mark",
    ])
    .arg(&mark);
    let _peer = ChildGuard::spawn("cyclone estop", peer);
    let deadline = Instant::now() + Duration::from_secs(25);
    while !mark.exists() {
        assert!(
            Instant::now() < deadline,
            "the Cyclone DDS peer never published (fewer than 6 readers matched it?)"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    let t = Instant::now();
    let at = stack.plant().position;
    stack.await_safe_state(
        "e-stop (composed, Cyclone DDS latched QoS)",
        t,
        at,
        SafeStateBound::torque_free(200, 15.0),
        true,
    );
    // The controller latched it: its state says so, its commands are zero, and its ~/reset
    // (served from the bridge process) is refused while the e-stop is still asserted.
    let states = stack.echo("controller_state", "cpr_msgs/msg/ControllerState", 20, 3.0);
    assert!(
        !states.is_empty()
            && states.iter().all(|s| s["msg"]["fault"] == true
                && s["msg"]["fault_reason"] == "e-stop"
                && s["msg"]["commanded_effort"]
                    .as_array()
                    .is_some_and(|e| e.iter().all(|t| t.as_f64() == Some(0.0)))),
        "controller states after the e-stop: {states:?}"
    );
    let answer = stack.call("/cpr/cpr_controller/reset", "std_srvs/srv/Trigger", None);
    assert_eq!(answer["success"], false, "{answer}");
    assert!(
        answer["message"]
            .as_str()
            .is_some_and(|m| m.contains("e-stop is still active")),
        "{answer}"
    );
}

#[test]
fn kill_composed_bridge_during_compressions() {
    let mut stack = compressing("composed-kill");
    let (t, at) = stack.kill("bridge");
    // Link and controller die together: the drive watchdog (20 ms in sim.yaml) zeroes the
    // torque.
    stack.await_safe_state(
        "kill-9 composed bridge",
        t,
        at,
        SafeStateBound::torque_free(200, 20.0),
        true,
    );
}

#[test]
fn kill_trajectory_during_composed_compressions_holds() {
    // Stale setpoints: the composed controller extrapolates the last one for its 50 ms
    // setpoint timeout, then holds where the platform is (the same row as the separate
    // form's in tests/faults.rs: an active hold at rest counts as safe).
    let mut stack = compressing("composed-k-trj");
    let (t, at) = stack.kill("trajectory");
    stack.await_safe_state(
        "kill-9 trajectory (composed)",
        t,
        at,
        SafeStateBound::held(3000, 40.0),
        true,
    );
}
