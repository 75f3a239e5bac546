//! Each of the supervisor's trips, lock-step during compressions: the cause is named, the
//! e-stop latches, and the robot comes to rest with zero torque (the drive disabled).

mod common;
use common::*;

const SUPERVISOR: &str = "/cpr/cpr_supervisor:\n  ros__parameters:\n";

/// Runs compressions with supervisor parameters `limits` (YAML lines) and `faults`; returns
/// the trace and the first trip.
fn tripped(limits: &str, faults: &[&str], seconds: f64) -> (cpr_sim::Trace, (f64, String)) {
    let extra = (!limits.is_empty()).then(|| format!("{SUPERVISOR}{limits}"));
    let trace = run("cpr", seconds, faults, extra.as_deref());
    let trip = trace
        .trips
        .first()
        .cloned()
        .unwrap_or_else(|| panic!("no trip with {limits} {faults:?}"));
    eprintln!("trip at {:.3} s: {}", trip.0, trip.1);
    (trace, trip)
}

/// After a trip at `at`: zero torque at rest within 50 ms, the trajectory STOPPED with the
/// e-stop, and no further trip reported (latched).
fn stops(trace: &cpr_sim::Trace, at: f64) {
    let (after, moved) = safe_state(trace, at, 0.5, true).expect("safe state after the trip");
    eprintln!(
        "  safe {:.1} ms after the trip, moved {:.2} mm",
        after * 1e3,
        moved * 1e3
    );
    assert!(after < 0.05, "safe state {after:.3} s after the trip");
    let last = trace.last_status().expect("status");
    assert_eq!(
        (last.phase.as_str(), last.estop),
        ("STOPPED", true),
        "{last:?}"
    );
    assert_eq!(trace.trips.len(), 1, "latched: {:?}", trace.trips);
}

#[test]
fn a_force_beyond_the_limit_trips() {
    // Tsitlik's chest needs ≈ 544 N at 53 mm; a 300 N limit is crossed in every stroke.
    let (trace, (at, why)) = tripped("    max_force: 300.0\n    force_hold: 0.02\n", &[], 12.0);
    assert!(
        why.contains("force estimate") && why.contains("above the limit 300 N"),
        "{why}"
    );
    stops(&trace, at);
}

#[test]
fn a_depth_beyond_the_maximum_trips() {
    let (trace, (at, why)) = tripped("    max_depth: 0.040\n    depth_margin: 0.005\n", &[], 12.0);
    assert!(why.contains("beyond the maximum 45.00 mm"), "{why}");
    let depth: f64 = why
        .split("depth ")
        .nth(1)
        .and_then(|w| w.split(' ').next())
        .and_then(|d| d.parse().ok())
        .unwrap();
    assert!(
        depth > 45.0 && depth < 46.0,
        "tripped at {depth} mm: within a check period of 45 mm"
    );
    stops(&trace, at);
}

#[test]
fn a_tracking_error_beyond_the_limit_trips() {
    // Against the chest the joint errors of a stroke reach tenths of a millimetre at the
    // platform (the load changes faster than the observer follows): a 0.05 mm limit held for
    // 10 ms is crossed in the first stroke.
    let (trace, (at, why)) = tripped(
        "    max_tracking_error: 0.00005\n    tracking_error_hold: 0.01\n",
        &[],
        12.0,
    );
    assert!(
        why.contains("tracking error") && why.contains("above the limit 0.050 mm"),
        "{why}"
    );
    stops(&trace, at);
}

#[test]
fn a_lost_controller_trips_after_its_timeout() {
    // params/sim.yaml: controller_state_timeout 0.5 s.
    let (trace, (at, why)) = tripped("", &["kill=controller@6s"], 9.0);
    assert!(
        why.contains("no /controller_state") && why.contains("controller gone"),
        "{why}"
    );
    assert!(
        (at - 6.5).abs() < 0.02,
        "tripped {:.3} s after the kill",
        at - 6.0
    );
    // The bridge zeroed the torque long before (its commands went stale).
    let (after, _) = safe_state(&trace, 6.0, 0.4, true).expect("safe state after the kill");
    assert!(after < 0.02, "{after}");
}

#[test]
fn a_persistent_error_on_diagnostics_trips() {
    // The controller dies; with its liveness timeout out of the way, the bridge's ERROR
    // (stale effort commands) persisting 2 s is the cause.
    let (trace, (at, why)) = tripped(
        "    controller_state_timeout: 60.0\n    diagnostic_error_hold: 2.0\n",
        &["kill=controller@6s"],
        12.0,
    );
    assert!(
        why.contains("cpr_dct0040_bridge: effort commands") && why.contains("stale"),
        "{why}"
    );
    assert!(at > 8.0 && at < 9.5, "tripped at {at:.3} s");
    let last = trace.last_status().expect("status");
    assert!(last.estop, "{last:?}");
}
