//! Teleoperation paths stay in the usable cylinder (eq 18) — every 1 kHz setpoint, for any
//! sequence of targets and jogs arriving at any times, including new targets mid-move that
//! make the platform brake — and within the teleop speed, acceleration and jerk limits.

use cpr_cores::trajectory::compression::CompressionSettings;
use cpr_cores::trajectory::jog::{in_cylinder, within_limits};
use cpr_cores::trajectory::profile::MotionSample;
use cpr_cores::trajectory::{Config, Driver, Mode};
use cpr_model::RobotModel;
use nalgebra::Vector3;
use proptest::prelude::*;

const DT: f64 = 0.001;

/// One teleop input at a time (s).
#[derive(Debug, Clone)]
enum Input {
    Target(Vector3<f64>),
    Velocity(Vector3<f64>),
}

fn driver() -> Driver {
    let mut d = Driver::new(
        RobotModel::prototype(),
        Config::default(),
        Mode::Idle,
        CompressionSettings::default(),
    );
    d.platform_position(0.0, RobotModel::prototype().home_position());
    d
}

/// Runs the inputs (sorted by time) for `seconds`; returns every setpoint sample.
fn run(d: &mut Driver, inputs: &[(f64, Input)], seconds: f64) -> Vec<MotionSample> {
    let mut samples = Vec::new();
    let mut next = 0;
    let steps = (seconds / DT) as usize;
    for k in 0..=steps {
        let t = k as f64 * DT;
        while next < inputs.len() && inputs[next].0 <= t {
            let _ = match &inputs[next].1 {
                Input::Target(p) => d.teleop_target(t, *p).map(|_| ()),
                Input::Velocity(v) => d.teleop_velocity(t, *v),
            };
            next += 1;
        }
        if let Some(s) = d.tick(t) {
            d.platform_position(t, s.position);
            samples.push(s);
        }
    }
    samples
}

fn point() -> impl Strategy<Value = Vector3<f64>> {
    // A box reaching well beyond the cylinder (R 45.7 mm, z −148.1 … −99.1 mm) on every side.
    (-0.09..0.09f64, -0.09..0.09f64, -0.20..-0.05f64).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

fn input() -> impl Strategy<Value = Input> {
    prop_oneof![
        4 => point().prop_map(Input::Target),
        1 => (-0.03..0.03f64, -0.03..0.03f64, -0.03..0.03f64)
            .prop_map(|(x, y, z)| Input::Velocity(Vector3::new(x, y, z))),
    ]
}

fn check(samples: &[MotionSample], d: &Driver) -> Result<(), String> {
    let cylinder = d
        .usable_cylinder()
        .expect("the prototype has a usable cylinder");
    let limits = d.config().teleop_limits;
    for (k, s) in samples.iter().enumerate() {
        if !in_cylinder(&s.position, &cylinder, 1e-9) {
            return Err(format!("sample {k} outside the cylinder: {s:?}"));
        }
        if !within_limits(s, &limits) {
            return Err(format!("sample {k} beyond the limits {limits:?}: {s:?}"));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn every_setpoint_of_any_teleop_sequence_stays_in_the_cylinder_within_the_limits(
        inputs in proptest::collection::vec((0.0..4.0f64, input()), 1..6)
    ) {
        let mut inputs = inputs;
        inputs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut d = driver();
        let samples = run(&mut d, &inputs, 6.0);
        prop_assert!(!samples.is_empty());
        if let Err(e) = check(&samples, &d) {
            return Err(TestCaseError::fail(format!("{e}\ninputs {inputs:?}")));
        }
    }
}

#[test]
fn the_reported_sequence_stays_inside_and_reaches_its_last_target() {
    // The sequence that left the cylinder by 4.1 mm through the whole stack: one target a
    // second, each clamped, a new one arriving while the platform still brakes.
    let targets = [
        Vector3::new(f64::NAN, 0.0, -0.12),
        Vector3::new(1.0, 1.0, 1.0),
        Vector3::new(0.0, 0.0, -0.5),
        Vector3::new(0.2, 0.0, -0.12),
        Vector3::new(0.01, 0.005, -0.13),
    ];
    let inputs: Vec<(f64, Input)> = targets
        .iter()
        .enumerate()
        .map(|(i, p)| (1.0 + i as f64, Input::Target(*p)))
        .collect();
    let mut d = driver();
    let samples = run(&mut d, &inputs, 8.0);
    check(&samples, &d).unwrap();
    // The last target (inside the cylinder) is reached within 3 s of being sent (at 5 s).
    let reached = samples
        .iter()
        .enumerate()
        .find(|(k, s)| {
            *k as f64 * DT >= 5.0 && (s.position - targets[4]).norm() < 1e-6 && s.is_at_rest()
        })
        .map(|(k, _)| k as f64 * DT)
        .expect("the last target is reached");
    assert!(reached <= 8.0, "reached at {reached} s");
}
