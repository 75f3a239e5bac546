//! The fault matrix's rows that are logic, lock-step during compressions: the time from the
//! fault to the safe state (zero torque on every screw or the drive disabled, the platform at
//! rest for 1 s; for a lost setpoint stream an active hold at rest) and how far the platform
//! went, judged from the true plant state. Deterministic: the bounds are the design's (the
//! 10-cycle command staleness and the 20 ms drive watchdog of params/sim.yaml), not margins
//! for a loaded host.

mod common;
use common::*;

const FAULT_AT: f64 = 6.0;

fn row(
    label: &str,
    faults: &[&str],
    torque_free: bool,
    within: f64,
    max_move: f64,
) -> cpr_sim::Trace {
    row_in("separate", label, faults, torque_free, within, max_move)
}

/// [`row`] with the controller in `form` (`--controller`).
fn row_in(
    form: &str,
    label: &str,
    faults: &[&str],
    torque_free: bool,
    within: f64,
    max_move: f64,
) -> cpr_sim::Trace {
    let trace = run_in(form, "cpr", 10.0, faults, None);
    let (after, moved) = safe_state(&trace, FAULT_AT, 1.0, torque_free)
        .unwrap_or_else(|| panic!("{label}: no safe state"));
    eprintln!(
        "FAULT-TIME {label} {:.1} ms, moved {:.2} mm",
        after * 1e3,
        moved * 1e3
    );
    assert!(
        after <= within,
        "{label}: safe state after {:.1} ms (bound {:.0} ms)",
        after * 1e3,
        within * 1e3
    );
    assert!(moved <= max_move, "{label}: moved {:.2} mm", moved * 1e3);
    trace
}

/// After an outage of the loop the trajectory stops and never resumes on its own.
fn no_resumption(label: &str, trace: &cpr_sim::Trace) {
    let last = trace.last_status().expect("status");
    assert_eq!(last.phase, "STOPPED", "{label}: {last:?}");
    let stopped_at = trace
        .statuses
        .iter()
        .find(|(t, s)| *t > FAULT_AT && s.phase == "STOPPED")
        .map(|(t, _)| *t)
        .expect("stopped");
    let done_then = trace
        .statuses
        .iter()
        .find(|(t, _)| *t >= stopped_at)
        .map(|(_, s)| s.compressions_done)
        .unwrap();
    assert_eq!(
        last.compressions_done, done_then,
        "{label}: compressions resumed"
    );
}

#[test]
fn an_outside_estop_stops_at_once_and_latches() {
    let trace = row("e-stop", &["estop@6s"], true, 0.005, 1e-3);
    let last = trace.last_status().unwrap();
    assert_eq!((last.phase.as_str(), last.estop), ("STOPPED", true));
}

#[test]
fn a_dead_controller_leaves_zero_torque_within_the_staleness_limit() {
    // The bridge's commands go stale after 10 cycles (10 ms) → zero torque.
    row(
        "kill controller",
        &["kill=controller@6s"],
        true,
        0.015,
        5e-3,
    );
}

#[test]
fn a_dead_bridge_leaves_zero_torque_by_the_drive_watchdog() {
    // No more SetTorques: the drive's 20 ms watchdog zeroes the torque.
    row("kill bridge", &["kill=bridge@6s"], true, 0.025, 10e-3);
}

#[test]
fn a_dead_trajectory_is_held_at_rest_after_the_setpoint_timeout() {
    // The controller extrapolates the last setpoints for its 50 ms setpoint timeout, then holds
    // the platform where it is (an active hold; the supervisor trips on the lost /status).
    row(
        "kill trajectory",
        &["kill=trajectory@6s"],
        false,
        0.2,
        35e-3,
    );
}

#[test]
fn a_dead_ik_is_held_at_rest_after_the_setpoint_timeout() {
    row("kill ik", &["kill=ik@6s"], false, 0.2, 35e-3);
}

#[test]
fn a_cut_serial_link_leaves_zero_torque_and_no_resumption() {
    let trace = row("serial link cut", &["disconnect=2s@6s"], true, 0.025, 10e-3);
    no_resumption("serial link cut", &trace);
}

#[test]
fn a_stalled_serial_line_leaves_zero_torque_and_no_resumption() {
    // The drive ignores the line for 2 s: no replies, no commands executed, its watchdog.
    let trace = row(
        "serial line stalled",
        &["stall-for=2s@6s"],
        true,
        0.025,
        10e-3,
    );
    no_resumption("serial line stalled", &trace);
}

#[test]
fn a_corrupted_serial_line_leaves_zero_torque_and_no_resumption() {
    // From the fault on, half the bytes both ways get a bit flipped: CRC errors, no valid
    // replies, no valid commands for the drive, its watchdog.
    let trace = row(
        "serial line corrupted",
        &["corrupt-from=0.5@6s,rx-corrupt-from=0.5@6s"],
        true,
        0.025,
        10e-3,
    );
    no_resumption("serial line corrupted", &trace);
}

#[test]
fn delayed_serial_replies_leave_zero_torque_and_no_resumption() {
    // Replies 50 ms late: each exchange times out (2 ms), no joint states, the controller's
    // commands go stale at the bridge, which sends zero torque.
    let trace = row(
        "serial replies delayed 50 ms",
        &["latency-from=50ms@6s"],
        true,
        0.025,
        10e-3,
    );
    no_resumption("serial replies delayed", &trace);
}

// The rows with the controller composed into the bridge (`--controller composed`): the e-stop
// zeroes the torque in the cycle it arrives; a dead bridge process (and its controller) is
// the drive watchdog's; lost setpoints are held; a lost line is the core's stale-state rule
// and the drive watchdog.

#[test]
fn composed_an_outside_estop_stops_at_once_and_latches() {
    let trace = row_in(
        "composed",
        "composed e-stop",
        &["estop@6s"],
        true,
        0.005,
        1e-3,
    );
    let last = trace.last_status().unwrap();
    assert_eq!((last.phase.as_str(), last.estop), ("STOPPED", true));
}

#[test]
fn composed_a_dead_bridge_leaves_zero_torque_by_the_drive_watchdog() {
    row_in(
        "composed",
        "composed kill bridge",
        &["kill=bridge@6s"],
        true,
        0.025,
        10e-3,
    );
}

#[test]
fn composed_a_dead_trajectory_is_held_at_rest_after_the_setpoint_timeout() {
    row_in(
        "composed",
        "composed kill trajectory",
        &["kill=trajectory@6s"],
        false,
        0.2,
        35e-3,
    );
}

#[test]
fn composed_a_cut_serial_link_leaves_zero_torque_and_no_resumption() {
    let trace = row_in(
        "composed",
        "composed serial link cut",
        &["disconnect=2s@6s"],
        true,
        0.025,
        10e-3,
    );
    no_resumption("composed serial link cut", &trace);
}

#[test]
fn composed_the_controller_cannot_be_killed_apart_from_the_bridge() {
    let o = cpr_sim::SimOptions::new("cpr", 1.0)
        .and_then(|o| o.with_controller("composed"))
        .and_then(|o| o.with_faults("kill=controller@0.5s"))
        .unwrap();
    let e = cpr_sim::World::new(o).err().expect("refused");
    assert!(e.contains("kill=bridge"), "{e}");
}

#[test]
fn composed_the_same_options_give_the_same_run() {
    let a = run_in("composed", "cpr", 5.0, &["drop=0.001,corrupt=0.001"], None);
    let b = run_in("composed", "cpr", 5.0, &["drop=0.001,corrupt=0.001"], None);
    assert_eq!(a.samples, b.samples);
    assert_eq!(a.statuses, b.statuses);
}

#[test]
fn the_same_options_give_the_same_run() {
    let a = run("cpr", 5.0, &["drop=0.001,corrupt=0.001"], None);
    let b = run("cpr", 5.0, &["drop=0.001,corrupt=0.001"], None);
    assert_eq!(a.samples, b.samples);
    assert_eq!(a.statuses, b.statuses);
}
