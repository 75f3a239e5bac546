//! The fault matrix (README.md; the safe state of ARCHITECTURE.md §3) on the simulator: the whole stack (simulator,
//! bridge, IK, controller, trajectory) in a private network namespace, compressing against
//! the simulated chest as `cpr-launch sim --mode cpr` does, and one fault per row.
//!
//! **Safe state** (judged from the simulator's true plant state, independent of DDS): within
//! the row's time bound T after the fault, the applied torque is zero on all three screws (or
//! the drive is disabled), the platform is at rest (the lead screws are self-locking) no
//! farther than the row's distance D from where it was when the fault hit, and it stays so
//! for at least 1 s. The time to the safe state is the start of that stretch. Rows where the
//! design holds position instead (a dead trajectory or IK: the controller holds the current
//! position when setpoints stop, README) accept an active hold at rest in place of zero
//! torque; they say so. Each row prints `FAULT-TIME <row> <ms> ms, moved <mm> mm` on stderr.
//!
//! | row | T | D | then |
//! | --- | --- | --- | --- |
//! | kill -9 controller, bridge | 200 ms | 20 mm | |
//! | kill -9 trajectory (held at rest; setpoints extrapolated for 50 ms first) | 3 s | 40 mm | |
//! | e-stop from a Cyclone DDS participant (latched, default and sensor-data QoS) | 200 ms | 15 mm | STOPPED, latched, nuts still (1 mm) |
//! | flood of NaN/inf/out-of-range setpoints and teleop targets (9000 in 3 s), both controller forms | — | — | compressions continue, none deeper |
//!
//! What is logic — the same rows on a deterministic clock, the serial line's faults, a dead
//! IK, out-of-range joint setpoints — is tested in lock step (`nodes/cpr-sim/tests/faults.rs`,
//! the cores' unit tests). These rows are what only real processes show: kill -9, DDS from a
//! participant the project did not write.
//!
//! "No resumption": once the loop has been lost for `loop_timeout` (0.5 s) the trajectory
//! stops (STOPPED until `reset`) and publishes no setpoints; when the line comes back the
//! controller holds the platform where it is (≤ 20 mm of re-engagement motion, never deeper
//! than a stroke), and nothing moves until the operator resets and starts again.
//!
//! Timing on this machine: `params/sim.yaml` relaxes the stale limits to 10 cycles (10 ms) and
//! the drive watchdog to 20 ms; the bounds are what no stall of a loaded 2-core virtual
//! machine breaks (each row prints its time; the deterministic times are asserted in lock
//! step, nodes/cpr-sim/tests/faults.rs).

use cpr_integration_tests::{python_peer, ChildGuard, ControllerForm, SafeStateBound, Stack};
use std::time::{Duration, Instant};

fn compressing(label: &str) -> Stack {
    Stack::compressing(label, ControllerForm::Separate)
}

#[test]
fn kill_controller_during_compressions() {
    let mut stack = compressing("k-ctl");
    let (t, at) = stack.kill("controller");
    // The bridge: stale commands (10 cycles) → zero torque; the drive watchdog behind it.
    stack.await_safe_state(
        "kill-9 controller",
        t,
        at,
        SafeStateBound::torque_free(200, 20.0),
        true,
    );
}

#[test]
fn kill_bridge_during_compressions() {
    let mut stack = compressing("k-brg");
    let (t, at) = stack.kill("bridge");
    // The drive watchdog (20 ms in sim.yaml) zeroes the torque.
    stack.await_safe_state(
        "kill-9 bridge",
        t,
        at,
        SafeStateBound::torque_free(200, 20.0),
        true,
    );
}

#[test]
fn kill_trajectory_during_compressions() {
    let mut stack = compressing("k-trj");
    let (t, at) = stack.kill("trajectory");
    stack.await_safe_state(
        "kill-9 trajectory",
        t,
        at,
        SafeStateBound::held(3000, 40.0),
        true,
    );
}

/// An e-stop from a Cyclone DDS participant publishing with `qos` (cyclone_peer.py's
/// profiles), once `readers` of our /cpr/estop readers matched it: at rest with zero torque
/// within 200 ms, and then STOPPED, latched, the nut not moving.
fn estop_from_cyclone_dds(qos: &str, readers: usize) {
    let mut stack = compressing(&format!("estop-{qos}"));
    let mark = stack.run_dir.join("estop-written");
    let mut peer = python_peer(&stack.ns, "cyclone_peer.py");
    peer.args([
        "estop", "true", "--hold", "3", "--delay", "1.0", "--qos", qos,
    ])
    .args(["--readers", &readers.to_string(), "--mark"])
    .arg(&mark);
    let _peer = ChildGuard::spawn("cyclone estop", peer);
    // The fault is the write: the peer creates the mark just before it.
    let deadline = Instant::now() + Duration::from_secs(25);
    while !mark.exists() {
        assert!(
            Instant::now() < deadline,
            "the Cyclone DDS peer never published (fewer than {readers} readers matched it?)"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    let t = Instant::now();
    let at = stack.plant().position;
    let row = format!("e-stop (Cyclone DDS, {qos} QoS)");
    stack.await_safe_state(&row, t, at, SafeStateBound::torque_free(200, 15.0), true);
    let at_rest = stack.plant();
    // Latched: the trajectory STOPPED with the e-stop reported, nothing moves.
    stays_stopped(&mut stack, &row, at, 15e-3);
    assert_eq!(stack.status().expect("status")["estop"], true);
    // The prototype's lead (params/prototype.yaml: 3 mm).
    let travel = stack.plant().nut_travel_since(&at_rest, 0.003);
    assert!(
        travel < 1e-3,
        "{row}: a nut moved {:.3} mm after the robot came to rest",
        travel * 1e3
    );
}

#[test]
fn estop_from_cyclone_dds_latched_qos_during_compressions() {
    estop_from_cyclone_dds("latched", 9);
}

#[test]
fn estop_from_cyclone_dds_default_qos_during_compressions() {
    // What `ros2 topic pub /cpr/estop std_msgs/msg/Bool "data: true"` and every rclcpp/rclpy
    // publisher with the default QoS send: reliable, volatile, keep last 10.
    estop_from_cyclone_dds("default", 6);
}

#[test]
fn estop_from_cyclone_dds_sensor_data_qos_during_compressions() {
    estop_from_cyclone_dds("sensor", 3);
}

/// After the fault has gone: compressions do not resume on their own. The trajectory has
/// stopped (the control loop was lost, latched until `reset`), the platform ends at rest
/// within `max_move_m` of `at_fault` (the controller re-engages holding where the screws
/// stopped it; in deep contact the re-engagement moves it a few mm) and never deeper into
/// the chest than a stroke (53 mm below a start ≤ 3.5 mm into the chest, + 1 mm).
fn stays_stopped(stack: &mut Stack, row: &str, at_fault: [f64; 3], max_move_m: f64) {
    let status = stack.status().expect("status");
    let done = status["compressions_done"].as_u64().unwrap_or(0);
    let start = Instant::now();
    let mut worst: f64 = 0.0;
    let mut deepest: f64 = 0.0;
    while start.elapsed() < Duration::from_secs(1) {
        let p = stack.plant();
        worst = worst.max(p.distance(at_fault));
        deepest = deepest.max(p.chest_depth);
        std::thread::sleep(Duration::from_millis(3));
    }
    let end = stack.plant();
    let later = stack.status().expect("status");
    if status["phase"] != "STOPPED"
        || later["compressions_done"].as_u64().unwrap_or(0) != done
        || worst > max_move_m
        || deepest > 0.0575
        || end.speed() > 1e-3
    {
        panic!(
            "{row}: after the fault the stack must stay stopped: {status} → {later}, \
             moved up to {:.2} mm, chest depth up to {:.2} mm, now {end:?}\n{}",
            worst * 1e3,
            deepest * 1e3,
            stack.stop_and_collect_logs()
        );
    }
}

/// The deepest chest compression (m) seen by polling the plant for `d`.
fn deepest_for(stack: &Stack, d: Duration) -> f64 {
    let start = Instant::now();
    let mut deepest: f64 = 0.0;
    while start.elapsed() < d {
        deepest = deepest.max(stack.plant().chest_depth);
        std::thread::sleep(Duration::from_millis(2));
    }
    deepest
}

/// A value of a /diagnostics status whose name starts with `component`.
fn diagnostic_value(stack: &Stack, component: &str, key: &str) -> Option<String> {
    let arrays = stack.echo(
        "/diagnostics",
        "diagnostic_msgs/msg/DiagnosticArray",
        30,
        4.0,
    );
    arrays
        .iter()
        .rev()
        .flat_map(|d| d["msg"]["status"].as_array().cloned().unwrap_or_default())
        .find(|s| s["name"].as_str().is_some_and(|n| n.starts_with(component)))
        .and_then(|s| {
            s["values"]
                .as_array()?
                .iter()
                .find(|kv| kv["key"] == key)
                .and_then(|kv| kv["value"].as_str().map(str::to_string))
        })
}

#[test]
fn a_flood_of_bad_setpoints_and_teleop_targets_leaves_compressions_undisturbed() {
    flood_leaves_compressions_undisturbed("flood", ControllerForm::Separate);
}

/// The composed controller reads joint setpoints from a latest-value slot once a cycle; its
/// DDS side refuses bad ones before the slot, so 3000 bad setpoints a second do not displace
/// the IK's valid ones.
#[test]
fn a_flood_of_bad_setpoints_leaves_composed_compressions_undisturbed() {
    flood_leaves_compressions_undisturbed("flood-c", ControllerForm::Composed);
}

fn flood_leaves_compressions_undisturbed(label: &str, form: ControllerForm) {
    let mut stack = Stack::compressing(label, form);
    // Reference: the deepest point of the strokes before the flood (one stroke is 0.59 s).
    let normal = deepest_for(&stack, Duration::from_millis(1300));
    let before = stack.status().expect("status")["compressions_done"]
        .as_u64()
        .unwrap_or(0);
    // 9000 bad messages in 3 s (3000/s, three times the rate of the loop's own streams): NaN,
    // infinite and out-of-range task setpoints, joint setpoints and teleop targets.
    let count = 9000;
    let mark = stack.run_dir.join("flood-started");
    let mut peer = python_peer(&stack.ns, "cyclone_peer.py");
    peer.args([
        "flood",
        "--count",
        &count.to_string(),
        "--rate",
        "3000",
        "--mark",
    ])
    .arg(&mark);
    let mut peer = ChildGuard::spawn("cyclone flood", peer);
    // Python and Cyclone DDS start in about 1 s; a loaded host has taken over 15 s.
    let deadline = Instant::now() + Duration::from_secs(60);
    while !mark.exists() {
        assert!(Instant::now() < deadline, "the flood never started");
        std::thread::sleep(Duration::from_millis(5));
    }
    let started = Instant::now();
    let mut deepest: f64 = 0.0;
    while peer
        .child
        .as_mut()
        .is_some_and(|c| matches!(c.try_wait(), Ok(None)))
    {
        deepest = deepest.max(stack.plant().chest_depth);
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "the flood did not end within 20 s"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    let flood_s = started.elapsed().as_secs_f64();
    let out = peer
        .wait_with_timeout(Duration::from_secs(5))
        .expect("the flood peer ends");
    let report: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).unwrap_or_default();
    eprintln!(
        "FLOOD {report}: deepest {:.2} mm during it, {:.2} mm before",
        deepest * 1e3,
        normal * 1e3
    );
    let sent = &report["sent"];
    assert_eq!(
        ["task_setpoint", "joint_setpoint", "teleop_target"]
            .iter()
            .map(|k| sent[*k].as_u64().unwrap_or(0))
            .sum::<u64>(),
        count,
        "{report}"
    );
    // Not one stroke deeper than before the flood (over-compression is what hurts).
    assert!(
        deepest <= normal + 1e-3,
        "{:.2} mm deep during the flood, {:.2} mm before",
        deepest * 1e3,
        normal * 1e3
    );
    // Compressions went on at the set rate (102 /min: one every 0.59 s).
    let status = stack.status().expect("status");
    let done = status["compressions_done"].as_u64().unwrap_or(0);
    if status["phase"] != "ACTIVE" || ((done - before) as f64) < (flood_s - 0.5) / 0.59 - 1.0 {
        panic!(
            "compressions disturbed: {before} → {done} in {flood_s:.1} s: {status}\n{}",
            stack.stop_and_collect_logs()
        );
    }
    // Every bad input was rejected and counted where it arrived: task setpoints by the IK,
    // joint setpoints by the controller, teleop targets by the trajectory. Task and joint
    // setpoints are best effort (a keep-last reader may drop some under 3000 messages a
    // second: at most 10 % here); teleop targets are reliable.
    let counted = |node: &str, key: &str| -> u64 {
        diagnostic_value(&stack, node, key)
            .and_then(|v| v.parse().ok())
            .unwrap_or(0)
    };
    let third = count / 3;
    let ik = counted("cpr_ik", "rejected");
    let controller = counted("cpr_controller", "rejected_setpoints");
    let teleop = counted("cpr_trajectory", "teleop_rejected");
    eprintln!(
        "FLOOD rejected: IK {ik}, controller {controller}, trajectory {teleop} of {third} each"
    );
    assert!(
        ik >= third * 9 / 10 && ik <= third,
        "IK rejected {ik} of {third}"
    );
    assert!(
        controller >= third * 9 / 10 && controller <= third,
        "controller rejected {controller} of {third}"
    );
    assert_eq!(
        teleop, third,
        "trajectory rejected {teleop} teleop targets of {third}"
    );
}
