//! The trajectory core: CPR strokes, ventilation pauses, run-time changes, eq 33 with its
//! approach, the phase machine, and the feasibility check with the maximum depth.

use cpr_cores::trajectory::compression::{
    CompressionMode, CompressionPlan, CompressionSettings, SegmentKind,
};
use cpr_cores::trajectory::jog::{clamp_to_cylinder, plan_to_target, Jog, TargetPlan};
use cpr_cores::trajectory::measure::{ContactDetector, Descent, StrokeMeter};
use cpr_cores::trajectory::paper::{paper_trajectory, PaperTrajectory};
use cpr_cores::trajectory::phase::{Phase, PhaseMachine, Request};
use cpr_cores::trajectory::profile::{
    peak_acceleration, peak_jerk, peak_velocity, smoothstep7, MotionSample, Move, MoveLimits,
};
use cpr_model::feasibility::{check_compression, check_stroke, max_stroke_depth, DEPTH_RESOLUTION};
use cpr_model::workspace::usable_cylinder_closed_form;
use cpr_model::RobotModel;
use nalgebra::Vector3;

const START: Vector3<f64> = Vector3::new(0.0, 0.0, -0.095);

fn settings(rate: f64, depth: f64, mode: CompressionMode, pause: f64) -> CompressionSettings {
    CompressionSettings {
        rate_per_min: rate,
        depth,
        mode,
        ventilation_pause: pause,
    }
}

/// Samples a generator every `dt` from t0 to t1.
fn run(
    f: &mut impl FnMut(f64) -> MotionSample,
    t0: f64,
    t1: f64,
    dt: f64,
) -> Vec<(f64, MotionSample)> {
    let n = ((t1 - t0) / dt).round() as usize;
    (0..=n)
        .map(|k| {
            let t = t0 + k as f64 * dt;
            (t, f(t))
        })
        .collect()
}

/// Checks v, a, j against central finite differences of the sampled p, v, a (tolerance
/// relative to each quantity's peak over the samples: a step in p, v or a between samples
/// shows as an error of order step/h, far above it), and returns the peaks.
fn check_derivatives(samples: &[(f64, MotionSample)], tolerance: f64) -> [f64; 3] {
    let mut peaks = [0.0f64; 3];
    for (_, s) in samples {
        peaks[0] = peaks[0].max(s.velocity.norm());
        peaks[1] = peaks[1].max(s.acceleration.norm());
        peaks[2] = peaks[2].max(s.jerk.norm());
    }
    for w in samples.windows(3) {
        let (t0, a) = w[0];
        let (t1, b) = w[1];
        let (t2, c) = w[2];
        let h = t2 - t0;
        let checks = [
            (
                "velocity",
                (c.position - a.position) / h,
                b.velocity,
                peaks[0],
            ),
            (
                "acceleration",
                (c.velocity - a.velocity) / h,
                b.acceleration,
                peaks[1],
            ),
            (
                "jerk",
                (c.acceleration - a.acceleration) / h,
                b.jerk,
                peaks[2],
            ),
        ];
        for (name, fd, value, peak) in checks {
            assert!(
                (fd - value).norm() <= tolerance * peak.max(1e-3),
                "{name} at {t1}: finite difference {fd:?} vs {value:?} (peak {peak})"
            );
        }
    }
    peaks
}

#[test]
fn smoothstep7_has_flat_ends_and_the_documented_peaks() {
    assert_eq!(smoothstep7(0.0), [0.0; 4]);
    assert_eq!(smoothstep7(1.0), [1.0, 0.0, 0.0, 0.0]);
    let (mut v, mut a, mut j) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..=100_000 {
        let [_, ds, dds, ddds] = smoothstep7(k as f64 / 100_000.0);
        v = v.max(ds.abs());
        a = a.max(dds.abs());
        j = j.max(ddds.abs());
    }
    assert!((v - 35.0 / 16.0).abs() < 1e-9);
    assert!((a - 84.0 * 5f64.sqrt() / 25.0).abs() < 1e-6);
    assert!((j - 52.5).abs() < 1e-9);
}

#[test]
fn rate_duty_cycle_depth_and_full_recoil_are_exact() {
    for (rate, depth) in [(102.0, 0.053), (100.0, 0.050), (120.0, 0.060)] {
        let s = settings(rate, depth, CompressionMode::Continuous, 3.0);
        let t0 = 5.0;
        let mut plan = CompressionPlan::new(START, s, t0);
        let period = 60.0 / rate;
        for k in 0..5u64 {
            let begin = t0 + k as f64 * period;
            // Start of the stroke: at the start position, at rest.
            let a = plan.sample(begin);
            assert_eq!(a.stroke_index, k);
            assert!((a.motion.position - START).norm() < 1e-12, "{a:?}");
            assert!(a.motion.velocity.norm() < 1e-12);
            // Exactly half the period compressing: the bottom is at T/2, at the set depth.
            let mid = plan.sample(begin + period / 2.0 + 1e-9);
            assert!((mid.motion.position.z - (START.z - depth)).abs() < 1e-12);
            assert_eq!(mid.kind, SegmentKind::Recoil);
            let before_mid = plan.sample(begin + period / 2.0 - 1e-6);
            assert_eq!(before_mid.kind, SegmentKind::Compression);
            assert!(before_mid.motion.velocity.z < 0.0, "compressing moves down");
            // Recoil ends exactly at the start position (full recoil).
            let end = plan.sample(begin + period - 1e-9);
            assert!((end.motion.position - START).norm() < 1e-9);
            assert!(end.motion.position.z <= START.z + 1e-15);
            assert_eq!(end.compressions_done, k);
        }
        // Duty cycle: the fraction of time spent below the midpoint moving down equals ½.
        let mut down = 0usize;
        let n = 100_000;
        let mut plan = CompressionPlan::new(START, s, 0.0);
        for i in 0..n {
            let x = plan.sample(i as f64 * period / n as f64);
            if x.kind == SegmentKind::Compression {
                down += 1;
            }
        }
        assert_eq!(down, n / 2);
        // Rate: 10 strokes in 10 periods.
        let mut plan = CompressionPlan::new(START, s, 0.0);
        assert_eq!(plan.sample(10.0 * period + 1e-9).compressions_done, 10);
        // Never below the set depth, never above the start.
        let mut plan = CompressionPlan::new(START, s, 0.0);
        for i in 0..20_000 {
            let z = plan.sample(i as f64 * 1e-4).motion.position.z;
            assert!(z <= START.z + 1e-15 && z >= START.z - depth - 1e-15);
        }
    }
}

#[test]
fn velocity_acceleration_and_jerk_are_continuous_and_bounded_by_the_formulas() {
    for (rate, depth) in [(102.0, 0.053), (120.0, 0.060), (100.0, 0.050)] {
        let s = settings(rate, depth, CompressionMode::Continuous, 3.0);
        let mut plan = CompressionPlan::new(START, s, 0.0);
        let samples = run(&mut |t| plan.sample(t).motion, 0.0, 3.0 * 60.0 / rate, 1e-5);
        let peaks = check_derivatives(&samples, 2e-3);
        let expect = [
            peak_velocity(depth, rate),
            peak_acceleration(depth, rate),
            peak_jerk(depth, rate),
        ];
        for (p, e) in peaks.iter().zip(expect) {
            assert!(*p <= e * (1.0 + 1e-9), "peak {p} > formula {e}");
            assert!(*p >= e * 0.999, "peak {p} well below formula {e}");
        }
    }
    // The documented numbers at the defaults.
    assert!((peak_velocity(0.053, 102.0) - 0.394).abs() < 1e-3);
    assert!((peak_acceleration(0.053, 102.0) - 4.60).abs() < 1e-2);
    assert!((peak_jerk(0.053, 102.0) - 109.36).abs() < 0.01);
}

#[test]
fn thirty_two_pauses_for_the_set_time_after_thirty_compressions() {
    for (mode, n) in [
        (CompressionMode::ThirtyTwo, 30u64),
        (CompressionMode::FifteenTwo, 15),
    ] {
        let s = settings(102.0, 0.053, mode, 4.0);
        let period = 60.0 / 102.0;
        let mut plan = CompressionPlan::new(START, s, 0.0);
        let first = plan.sample(0.0);
        assert_eq!(first.compressions_until_pause, Some(n as u32));
        assert!((first.next_pause_in.unwrap() - n as f64 * period).abs() < 1e-9);
        let last_stroke = plan.sample((n as f64 - 0.5) * period);
        assert_eq!(last_stroke.kind, SegmentKind::Recoil);
        assert_eq!(last_stroke.compressions_until_pause, Some(1));
        let pause_start = n as f64 * period;
        let p = plan.sample(pause_start + 1e-9);
        assert_eq!(p.kind, SegmentKind::Ventilation);
        assert_eq!(p.compressions_done, n);
        assert!((p.motion.position - START).norm() < 1e-12);
        assert_eq!(
            plan.sample(pause_start + 4.0 - 1e-6).kind,
            SegmentKind::Ventilation
        );
        let after = plan.sample(pause_start + 4.0 + 1e-9);
        assert_eq!(after.kind, SegmentKind::Compression);
        assert_eq!(after.stroke_index, n);
        assert_eq!(after.compressions_until_pause, Some(n as u32));
        // Second cycle: the next pause after another n strokes.
        let second = plan.sample(pause_start + 4.0 + n as f64 * period + 1e-9);
        assert_eq!(second.kind, SegmentKind::Ventilation);
        assert_eq!(second.compressions_done, 2 * n);
    }
    // Continuous never pauses.
    let mut plan = CompressionPlan::new(START, CompressionSettings::default(), 0.0);
    for i in 0..1000 {
        let x = plan.sample(i as f64 * 0.1);
        assert_ne!(x.kind, SegmentKind::Ventilation);
        assert_eq!(x.compressions_until_pause, None);
    }
}

#[test]
fn run_time_changes_take_effect_at_the_next_stroke() {
    let s = CompressionSettings::default();
    let period = 60.0 / 102.0;
    let mut plan = CompressionPlan::new(START, s, 0.0);
    let _ = plan.sample(0.1);
    plan.set_settings(settings(120.0, 0.060, CompressionMode::ThirtyTwo, 2.0));
    // The current stroke keeps depth 53 mm and 102 /min.
    let bottom = plan.sample(period / 2.0);
    assert!((bottom.motion.position.z - (START.z - 0.053)).abs() < 1e-12);
    assert_eq!(plan.settings().rate_per_min, 102.0);
    // From the boundary on: 120 /min, 60 mm, and a new 30:2 cycle.
    let next = plan.sample(period + 1e-9);
    assert_eq!(next.stroke_index, 1);
    assert_eq!(plan.settings().rate_per_min, 120.0);
    assert_eq!(next.compressions_until_pause, Some(30));
    let new_period = 0.5;
    let bottom2 = plan.sample(period + new_period / 2.0);
    assert!((bottom2.motion.position.z - (START.z - 0.060)).abs() < 1e-12);
    let third = plan.sample(period + new_period + 1e-9);
    assert_eq!(third.stroke_index, 2);
    // The change is smooth across the boundary (both strokes rest at the start position).
    let mut plan = CompressionPlan::new(START, s, 0.0);
    let _ = plan.sample(0.0);
    plan.set_settings(settings(120.0, 0.060, CompressionMode::Continuous, 2.0));
    let samples = run(&mut |t| plan.sample(t).motion, 0.0, 2.0, 1e-5);
    check_derivatives(&samples, 2e-3);
}

#[test]
fn hold_finishes_the_stroke_and_resume_continues() {
    let period = 60.0 / 102.0;
    let mut plan = CompressionPlan::new(START, CompressionSettings::default(), 0.0);
    let _ = plan.sample(0.2);
    plan.request_hold();
    assert!(!plan.is_holding());
    let still = plan.sample(period * 0.75);
    assert_eq!(still.kind, SegmentKind::Recoil);
    let held = plan.sample(period + 1e-6);
    assert_eq!(held.kind, SegmentKind::Hold);
    assert!(plan.is_holding());
    assert!((held.motion.position - START).norm() < 1e-12);
    plan.resume(3.0);
    let again = plan.sample(3.0 + period / 2.0);
    assert_eq!(again.stroke_index, 1);
    assert!((again.motion.position.z - (START.z - 0.053)).abs() < 1e-12);
}

#[test]
fn paper_trajectory_matches_eq_33() {
    use std::f64::consts::PI;
    for t in [0.0, 0.25, 0.5, 1.0, 1.7, 3.0] {
        let p = paper_trajectory(t).position;
        let mm = Vector3::new(
            -30.0 * (PI * t).sin(),
            30.0 * (PI * t).cos(),
            -110.0 + 20.0 * (PI * t / 2.0).cos(),
        ) * 1e-3;
        assert!((p - mm).norm() < 1e-15, "{t}");
    }
    assert!((paper_trajectory(0.0).position - Vector3::new(0.0, 0.030, -0.090)).norm() < 1e-15);
    assert!((paper_trajectory(1.0).position - Vector3::new(0.0, -0.030, -0.110)).norm() < 1e-15);
    let samples = run(&mut paper_trajectory, 0.0, 4.0, 1e-4);
    check_derivatives(&samples, 1e-4);
}

#[test]
fn paper_approach_is_smooth_and_joins_eq_33_at_t0() {
    let from = Vector3::new(0.0, 0.0, -0.1245);
    let mut traj = PaperTrajectory::new(from, 10.0, 2.0);
    let first = traj.sample(10.0);
    assert!((first.position - from).norm() < 1e-12 && first.velocity.norm() < 1e-12);
    // At t = 0 of eq 33 (10 + 2 s) position, velocity, acceleration and jerk match.
    let join = traj.sample(12.0 - 1e-9);
    let eq = paper_trajectory(0.0);
    assert!((join.position - eq.position).norm() < 1e-9);
    assert!((join.velocity - eq.velocity).norm() < 1e-6);
    assert!((join.acceleration - eq.acceleration).norm() < 1e-5);
    assert!((join.jerk - eq.jerk).norm() < 1e-3);
    assert!((traj.path_time(13.0) - 1.0).abs() < 1e-12);
    let samples = run(&mut |t| traj.sample(t), 10.0, 16.0, 1e-4);
    let peaks = check_derivatives(&samples, 1e-3);
    assert!(peaks[2] < 5.0, "bounded jerk: {peaks:?}");
    // And the approach and eq 33 are feasible for the prototype.
    let model = RobotModel::prototype();
    let path: Vec<_> = samples.iter().map(|(_, s)| s.position).collect();
    cpr_cores::trajectory::check_path(&model, path, 0.05).expect("feasible");
}

#[test]
fn paper_pause_resume_and_stop_stay_on_the_path_and_smooth() {
    let from = paper_trajectory(0.0).position;
    let mut traj = PaperTrajectory::new(from, 0.0, 1.0);
    let mut log = Vec::new();
    let dt = 1e-4;
    let mut t: f64 = 0.0;
    while t < 8.0 {
        if (t - 2.0).abs() < dt / 2.0 {
            traj.pause(t);
        }
        if (t - 3.0).abs() < dt / 2.0 {
            assert!(traj.is_at_rest(t));
            traj.resume(t);
        }
        if (t - 5.0).abs() < dt / 2.0 {
            traj.stop(t);
        }
        log.push((t, traj.sample(t)));
        t += dt;
    }
    check_derivatives(&log, 2e-3);
    assert!(traj.is_at_rest(8.0) && traj.stop_requested());
    let rest = traj.sample(8.0);
    assert!(rest.velocity.norm() < 1e-12);
    let tau = traj.path_time(8.0);
    assert!((rest.position - paper_trajectory(tau).position).norm() < 1e-12);
}

#[test]
fn moves_are_smooth_and_respect_their_limits() {
    let limits = MoveLimits::default();
    let a = Vector3::new(0.0, 0.0, -0.1245);
    let b = Vector3::new(0.02, -0.01, -0.100);
    let mv = Move::rest_to_rest(a, b, 1.0, &limits);
    let samples = run(&mut |t| mv.sample(t), 1.0, mv.end_time() + 0.1, 1e-4);
    let peaks = check_derivatives(&samples, 1e-3);
    assert!(peaks[0] <= limits.speed * 1.001);
    assert!(peaks[1] <= limits.acceleration * 1.001);
    assert!(peaks[2] <= limits.jerk * 1.001);
    assert!((mv.sample(mv.end_time()).position - b).norm() < 1e-12);
    // Straight line.
    for (_, s) in &samples {
        let along = (s.position - a).cross(&(b - a)).norm();
        assert!(along < 1e-12);
    }
}

#[test]
fn phase_machine_transitions_and_refusals() {
    let mut m = PhaseMachine::new();
    assert_eq!(m.phase(), Phase::Idle);
    // Illegal from IDLE, each with a reason.
    let e = m.start(true, || Ok(())).unwrap_err();
    assert!(e.reason.contains("adjust"), "{e}");
    assert!(m.lock_start().unwrap_err().reason.contains("ADJUST"));
    assert!(m.pause().is_err());
    assert!(m.resume().is_err());
    assert_eq!(m.adjust(), Ok(Phase::Adjust));
    let e = m.start(true, || Ok(())).unwrap_err();
    assert!(e.reason.contains("lock_start"), "{e}");
    assert_eq!(m.lock_start(), Ok(Phase::Adjust));
    // A failing feasibility check refuses with its message and keeps the phase.
    let e = m.start(true, || Err("too deep".into())).unwrap_err();
    assert_eq!(e.reason, "too deep");
    assert_eq!(m.phase(), Phase::Adjust);
    assert_eq!(m.start(true, || Ok(())), Ok(Phase::Active));
    assert!(m.start(true, || Ok(())).is_err());
    assert!(m.adjust().is_err());
    assert_eq!(m.pause(), Ok(Phase::Paused));
    assert!(m.pause().is_err());
    assert_eq!(m.resume(), Ok(Phase::Active));
    assert_eq!(m.request(Request::Stop), Ok(Phase::Stopped));
    assert_eq!(m.stop_reason(), Some("stop requested"));
    assert!(m.request(Request::Stop).is_err());
    assert!(m.adjust().unwrap_err().reason.contains("reset"));
    assert_eq!(m.reset(), Ok(Phase::Idle));
    // Paper trajectory: start from IDLE without a start position.
    assert_eq!(m.start(false, || Ok(())), Ok(Phase::Active));
    // E-stop: STOPPED at once, latched; reset refused while asserted.
    assert!(m.estop(true));
    assert_eq!(m.phase(), Phase::Stopped);
    assert!(m.estop_latched());
    assert_eq!(m.stop_reason(), Some("e-stop"));
    let e = m.reset().unwrap_err();
    assert!(e.reason.contains("still asserted"), "{e}");
    assert!(m.adjust().unwrap_err().reason.contains("e-stop"));
    assert!(!m.estop(false));
    assert!(m.estop_latched(), "released input does not clear the latch");
    assert_eq!(m.phase(), Phase::Stopped);
    assert_eq!(m.reset(), Ok(Phase::Idle));
    assert!(!m.estop_latched());
    // Faults stop from any phase.
    m.adjust().unwrap();
    assert_eq!(m.fault("no contact"), Phase::Stopped);
    assert_eq!(m.stop_reason(), Some("no contact"));
    let text = m.request(Request::Start).unwrap_err().to_string();
    assert!(text.starts_with("start refused in STOPPED: "), "{text}");
}

#[test]
fn feasibility_refuses_too_deep_a_stroke_with_the_largest_feasible_depth() {
    let model = RobotModel::prototype();
    let cylinder = usable_cylinder_closed_form(model.geometry()).unwrap();
    assert!((cylinder.z_top + 0.0992).abs() < 5e-4);
    assert!((cylinder.height - 0.0489).abs() < 3e-4);
    let min_ci = 0.05;
    // Near the cylinder top on the axis a 53 mm stroke fits (the axis reaches far below the
    // cylinder: the largest depth from z = −95 mm is ≈ 93.5 mm).
    check_compression(&model, &START, 0.053, min_ci).expect("53 mm from z = -95 mm fits");
    let max_axis = max_stroke_depth(&model, &START, min_ci, 0.2);
    assert!(max_axis > 0.09 && max_axis < 0.095, "{max_axis}");
    // Low start (z = −150 mm): 53 mm does not fit; the refusal reports the maximum.
    let low = Vector3::new(0.0, 0.0, -0.150);
    let refusal = check_compression(&model, &low, 0.053, min_ci).unwrap_err();
    assert!(
        refusal.max_depth > 0.030 && refusal.max_depth < 0.053,
        "{refusal}"
    );
    check_stroke(&model, &low, refusal.max_depth, min_ci).expect("the reported maximum fits");
    assert!(check_stroke(
        &model,
        &low,
        refusal.max_depth + 2.0 * DEPTH_RESOLUTION,
        min_ci
    )
    .is_err());
    let text = refusal.to_string();
    assert!(
        text.contains("53.0 mm") && text.contains("largest feasible depth"),
        "{text}"
    );
    assert!(
        text.contains(&format!(
            "{:.1} mm",
            (refusal.max_depth * 1e4).floor() / 10.0
        )),
        "{text}"
    );
    // At the rim of the usable cylinder's top the cylinder's own height is what fits.
    let rim = Vector3::new(cylinder.radius * 0.999, 0.0, cylinder.z_top - 1e-4);
    let max_rim = max_stroke_depth(&model, &rim, 0.0, 0.2);
    assert!(
        max_rim >= cylinder.height - 2e-3,
        "{max_rim} vs {}",
        cylinder.height
    );
    // A high conditioning threshold refuses everything.
    assert!(check_compression(&model, &START, 0.053, 0.999).is_err());
}

#[test]
fn measured_rate_and_depth_from_positions() {
    let s = settings(110.0, 0.055, CompressionMode::Continuous, 3.0);
    let mut plan = CompressionPlan::new(START, s, 0.0);
    let mut meter = StrokeMeter::new(START.z);
    let mut last = None;
    for k in 0..5000 {
        let t = k as f64 * 1e-3;
        // A lagging, shallower platform (2 % short, 5 ms late).
        let z = START.z + 0.98 * (plan.sample((t - 0.005).max(0.0)).motion.position.z - START.z);
        if let Some(m) = meter.update(t, z) {
            last = Some(m);
        }
    }
    let m = last.expect("strokes measured");
    assert!((m.depth - 0.98 * 0.055).abs() < 1e-5, "{m:?}");
    assert!((meter.rate_per_min().unwrap() - 110.0).abs() < 0.05);
    assert!(meter.count() >= 8);
}

#[test]
fn contact_needs_twenty_milliseconds_above_the_threshold() {
    let mut c = ContactDetector::new(10.0, 0.020);
    assert!(!c.update(0.000, 12.0));
    assert!(!c.update(0.010, 12.0));
    assert!(!c.update(0.015, 9.0));
    assert!(!c.update(0.016, 12.0));
    assert!(!c.update(0.035, 12.0));
    assert!(c.update(0.036, 12.0));
    assert!(!c.update(0.037, f64::NAN));
}

#[test]
fn descent_is_smooth_and_stops_within_its_stopping_distance() {
    let from = Vector3::new(0.0, 0.0, -0.1);
    let mut d = Descent::new(from, 0.01, 0.0);
    let mut log = Vec::new();
    let mut t: f64 = 0.0;
    while t < 2.0 {
        if (t - 1.0).abs() < 5e-5 {
            d.stop(t);
        }
        log.push((t, d.sample(t)));
        t += 1e-4;
    }
    // The quintic velocity ramps have a snap step at their ends: finite differences of
    // the acceleration are off by ~snap·h/4 there.
    check_derivatives(&log, 5e-3);
    assert!(d.is_stopped(2.0));
    let at_stop = d.sample(1.0).position.z;
    let end = d.sample(2.0);
    assert!(end.velocity.norm() < 1e-12);
    assert!((at_stop - end.position.z - d.stopping_distance()).abs() < 1e-9);
}

#[test]
fn jog_is_limited_and_stays_in_the_cylinder() {
    let model = RobotModel::prototype();
    let cylinder = usable_cylinder_closed_form(model.geometry()).unwrap();
    let limits = MoveLimits::default();
    let start = MotionSample::at_rest(Vector3::new(0.0, 0.0, -0.120));
    let mut jog = Jog::new(start, limits, cylinder);
    assert!(jog.command(Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    jog.command(Vector3::new(0.0, 0.0, -1.0)).unwrap();
    let mut prev = jog.state();
    for _ in 0..10_000 {
        let s = jog.step(1e-3);
        assert!(s.velocity.norm() <= limits.speed + 1e-9);
        assert!(s.acceleration.norm() <= limits.acceleration + 1e-9);
        assert!(
            (s.acceleration - prev.acceleration).norm() <= limits.jerk * 1e-3 + 1e-9,
            "{prev:?} -> {s:?}"
        );
        assert!(s.position.z >= cylinder.z_bottom - 1e-12);
        prev = s;
    }
    assert!((jog.state().position.z - cylinder.z_bottom).abs() < 1e-3);
    jog.halt();
    for _ in 0..2000 {
        jog.step(1e-3);
    }
    assert!(jog.is_idle());
    // Targets are clamped into the cylinder.
    let far = Vector3::new(0.2, 0.0, 0.0);
    let (plan, clamped) = plan_to_target(&start, None, &far, 0.0, &limits, &cylinder).unwrap();
    assert!(clamped);
    let TargetPlan::Path(path) = plan else {
        panic!("{plan:?}")
    };
    assert_eq!(path.end().position, clamp_to_cylinder(&far, &cylinder));
    assert!(plan_to_target(
        &start,
        None,
        &Vector3::new(0.0, f64::INFINITY, 0.0),
        0.0,
        &limits,
        &cylinder
    )
    .is_err());
}
