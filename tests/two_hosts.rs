//! Two hosts (ARCHITECTURE.md §9): the simulator and the bridge in one network namespace, IK,
//! controller and trajectory in another, joined by a veth pair; the control loop (joint
//! states → controller → effort commands) runs across it. Taking the link down during
//! compressions ends in the safe state (see tests/faults.rs: zero torque on all screws
//! within the bound, at rest, no farther than the bound from the position at the fault, for
//! at least 1 s); the compressions do not resume on their own when the link comes back; the
//! operator resumes them (reset, ADJUST, teleop back to the start, lock_start, start).

use cpr_integration_tests::{SafeStateBound, Stack, SIM_CHEST};
use std::time::{Duration, Instant};

/// Highest and deepest platform z (m) seen by polling the plant for `d`.
fn stroke_range(stack: &Stack, d: Duration) -> (f64, f64) {
    let start = Instant::now();
    let (mut top, mut bottom) = (f64::NEG_INFINITY, f64::INFINITY);
    while start.elapsed() < d {
        let z = stack.plant().position[2];
        top = top.max(z);
        bottom = bottom.min(z);
        std::thread::sleep(Duration::from_millis(2));
    }
    (top, bottom)
}

fn trigger(stack: &Stack, service: &str) -> serde_json::Value {
    let answer = stack.call(service, "std_srvs/srv/Trigger", None);
    assert_eq!(answer["success"], true, "{service}: {answer}");
    answer
}

#[test]
fn link_down_ends_in_the_safe_state_and_the_operator_resumes() {
    let mut stack = Stack::start_two_hosts(
        "2h",
        SIM_CHEST,
        &[("controller", &["-p", "kp:=10000.0", "-p", "kd:=200.0"])],
    );
    stack.start_node(
        "trajectory",
        "cpr-trajectory",
        &["-p", "mode:=continuous", "-p", "auto_start:=true"],
    );
    stack.wait_for_phase("ACTIVE", 2, Duration::from_secs(40));
    // The loop runs across the link: strokes of 53 mm from the locked start.
    let (top, bottom) = stroke_range(&stack, Duration::from_millis(1300));
    assert!(
        (top - bottom - 0.053).abs() < 1.5e-3,
        "strokes across the link: {:.2} mm",
        (top - bottom) * 1e3
    );

    let at = stack.plant().position;
    let t = Instant::now();
    stack.set_link(false);
    // The bridge sees its effort commands go stale (10 cycles) and commands zero torque.
    stack.await_safe_state(
        "two hosts: link down",
        t,
        at,
        SafeStateBound {
            within: Duration::from_millis(200),
            max_move_m: 20e-3,
            hold: Duration::from_secs(1),
            torque_free: true,
        },
        true,
    );
    std::thread::sleep(Duration::from_millis(300));
    stack.set_link(true);

    // Back: the trajectory stopped when the loop was lost; nothing resumes on its own.
    let deadline = Instant::now() + Duration::from_secs(15);
    let status = loop {
        let s = stack.status();
        if s.as_ref().is_some_and(|s| s["phase"] == "STOPPED") {
            break s.unwrap();
        }
        assert!(
            Instant::now() < deadline,
            "no STOPPED status after the link came back: {s:?}"
        );
    };
    let done = status["compressions_done"].as_u64().unwrap_or(0);
    // When torque comes back the disturbance observer starts from zero against the chest's
    // force: a re-engagement transient (0.5 mm on a quiet host, 5 mm seen after a stall of
    // the host), then the controller holds. No stroke resumes: that would be 53 mm, and
    // the bound is the re-engagement bound of tests/faults.rs (20 mm).
    let after = stroke_range(&stack, Duration::from_millis(800));
    assert!(
        after.0 - after.1 < 20e-3
            && (after.0 - at[2]).abs() < 20e-3
            && (after.1 - at[2]).abs() < 20e-3,
        "moved after the link came back: z {:.2}..{:.2} mm (fault at {:.2} mm)",
        after.1 * 1e3,
        after.0 * 1e3,
        at[2] * 1e3
    );
    let still = stack.status().expect("status");
    assert_eq!(still["phase"], "STOPPED", "{still}");
    assert_eq!(still["compressions_done"].as_u64(), Some(done), "{still}");

    // The operator resumes: reset, ADJUST, teleop back to the start, lock, start.
    if !stack.plant().enabled {
        let enabled = stack.call(
            "/cpr/cpr_dct0040_bridge/enable",
            "std_srvs/srv/SetBool",
            Some(r#"{"data": true}"#),
        );
        assert_eq!(enabled["success"], true, "{enabled}");
    }
    trigger(&stack, "/cpr/reset");
    trigger(&stack, "/cpr/adjust");
    let target = format!(
        r#"{{"header":{{"stamp":{{"sec":0,"nanosec":0}},"frame_id":"cpr_base"}},"point":{{"x":0.0,"y":0.0,"z":{top}}}}}"#
    );
    let _ = stack.probe(
        &[
            "pub",
            "teleop/target",
            "geometry_msgs/msg/PointStamped",
            &target,
            "--count",
            "3",
        ],
        Duration::from_secs(5),
    );
    let deadline = Instant::now() + Duration::from_secs(15);
    loop {
        let p = stack.plant();
        if (p.position[2] - top).abs() < 2e-4 && p.speed() < 1e-4 {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "teleop did not bring the platform back to the start ({:.2} mm): {p:?}",
            top * 1e3
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    trigger(&stack, "/cpr/lock_start");
    trigger(&stack, "/cpr/start");
    stack.wait_for_phase("ACTIVE", 2, Duration::from_secs(20));
    let (top2, bottom2) = stroke_range(&stack, Duration::from_millis(1300));
    eprintln!(
        "resumed: strokes {:.2}..{:.2} mm (before the fault {:.2}..{:.2} mm)",
        bottom2 * 1e3,
        top2 * 1e3,
        bottom * 1e3,
        top * 1e3
    );
    assert!(
        (top2 - top).abs() < 1e-3 && (bottom2 - bottom).abs() < 1.5e-3,
        "resumed strokes {:.2}..{:.2} mm, before {:.2}..{:.2} mm",
        bottom2 * 1e3,
        top2 * 1e3,
        bottom * 1e3,
        top * 1e3
    );
}
