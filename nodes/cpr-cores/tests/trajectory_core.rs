//! The trajectory node's core around the driver: the loop-lost rule, the lookahead of the
//! setpoints, the status and diagnostic cadence, teleop rejections, run-time parameters.

use cpr_cores::trajectory::{Request, TrajectoryCore, TrajectoryParams};
use cpr_model::RobotModel;
use cpr_params::ParamValue;
use nalgebra::Vector3;

/// A core compressing from a start position, the loop closed (fault-free controller states)
/// up to `t`; returns it and the time.
fn compressing() -> (TrajectoryCore, f64) {
    let mut core =
        TrajectoryCore::new(RobotModel::prototype(), TrajectoryParams::default()).unwrap();
    let start = Vector3::new(0.0, 0.0, -0.100);
    core.platform_position(0.0, start);
    let mut t = 0.0;
    for _ in 0..10 {
        core.controller_state(t, 0.0, false);
        core.step(t);
        t += 0.001;
    }
    core.request(t, Request::Adjust).unwrap();
    core.request(t, Request::LockStart).unwrap();
    core.request(t, Request::Start).unwrap();
    (core, t)
}

#[test]
fn without_a_fault_free_controller_state_for_the_loop_timeout_compressions_stop_for_good() {
    let (mut core, mut t) = compressing();
    // The controller reports faults from now on (zero torque): the loop is open.
    let lost_from = t;
    let mut stopped_at = None;
    while t < lost_from + 1.0 {
        core.controller_state(t, 0.0, true);
        let step = core.step(t);
        if stopped_at.is_none() && core.driver().phase().name() == "STOPPED" {
            stopped_at = Some(t);
            assert!(
                step.setpoint.is_none(),
                "no setpoints once the loop is lost"
            );
        }
        t += 0.001;
    }
    let stopped_at = stopped_at.expect("stopped");
    assert!(
        (stopped_at - lost_from - 0.5).abs() < 0.002,
        "after {:.3} s",
        stopped_at - lost_from
    );
    // The loop comes back: still STOPPED, no setpoints, until reset.
    for _ in 0..500 {
        core.controller_state(t, 0.0, false);
        assert!(core.step(t).setpoint.is_none());
        t += 0.001;
    }
    assert_eq!(core.driver().phase().name(), "STOPPED");
}

#[test]
fn setpoints_are_for_now_plus_the_lookahead_and_numbered() {
    let (mut core, t) = compressing();
    core.controller_state(t, 0.0, false);
    let a = core.step(t).setpoint.unwrap();
    let b = core.step(t + 0.001).setpoint.unwrap();
    assert!((a.stamp - (t + 0.002)).abs() < 1e-12);
    assert_eq!(b.seq, a.seq.wrapping_add(1));
}

#[test]
fn the_status_comes_on_every_change_and_at_least_at_10_hz() {
    let mut core =
        TrajectoryCore::new(RobotModel::prototype(), TrajectoryParams::default()).unwrap();
    core.platform_position(0.0, Vector3::new(0.0, 0.0, -0.1));
    let mut times = Vec::new();
    for k in 0..1000 {
        let t = k as f64 * 0.001;
        if k == 500 {
            core.request(t, Request::Adjust).unwrap();
        }
        if core.step(t).status.is_some() {
            times.push(t);
        }
    }
    assert!(
        times.iter().any(|t| (*t - 0.5).abs() < 1e-9),
        "the change to ADJUST at once"
    );
    // Every 0.1 s, on the first tick at or after it (1 ms ticks here).
    assert!(
        times.windows(2).all(|w| w[1] - w[0] <= 0.101 + 1e-9),
        "{times:?}"
    );
    assert!(
        times.len() <= 12,
        "not on every tick: {} {times:?}",
        times.len()
    );
}

#[test]
fn rejected_teleop_input_is_counted_and_reported_at_most_once_a_second() {
    let mut core =
        TrajectoryCore::new(RobotModel::prototype(), TrajectoryParams::default()).unwrap();
    core.platform_position(0.0, Vector3::new(0.0, 0.0, -0.12));
    let mut warnings = 0;
    for k in 0..3000 {
        let t = k as f64 * 0.001;
        let _ = core.teleop_target(t, Vector3::new(f64::NAN, 0.0, -0.12));
        warnings += core.step(t).events.len();
    }
    assert_eq!(warnings, 3, "one line a second over 3 s");
}

#[test]
fn a_depth_change_applies_through_the_parameters_and_a_refused_one_is_kept_out() {
    let (mut core, t) = compressing();
    assert!(core
        .parameter(t, "depth", &ParamValue::Double(0.058))
        .is_ok());
    assert_eq!(core.params().depth, 0.058);
    assert!(core.parameter(t, "nope", &ParamValue::Double(1.0)).is_err());
    assert!(core.parameter(t, "depth", &ParamValue::Bool(true)).is_err());
    assert_eq!(core.params().depth, 0.058, "unchanged by a wrong type");
}
