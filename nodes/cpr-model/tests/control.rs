//! The computed-torque law (eq 28–31): with plant = model the joint errors obey eq 32.

mod common;

use common::prototype;
use cpr_model::control::{computed_torque, PdGains, ScrewSetpoint, ScrewState};
use cpr_model::dynamics::dynamics_at_screw_state;
use cpr_model::eq33::paper_trajectory;
use cpr_model::jacobian::screw_motion;
use cpr_model::limits::within_limits;
use cpr_model::{inverse_kinematics, ModelError, RobotModel};
use nalgebra::Vector3;

fn setpoint_at(model: &RobotModel, t: f64) -> ScrewSetpoint {
    let eq = paper_trajectory(t);
    let (p, v, a) = (eq.position, eq.velocity, eq.acceleration);
    let c = inverse_kinematics(model, &p).unwrap();
    assert!(
        within_limits(model, &c),
        "eq 33 leaves the workspace at t = {t}"
    );
    let m = screw_motion(model, &c, &v, &a).unwrap();
    ScrewSetpoint {
        angle: m.angle,
        rate: m.rate,
        acceleration: m.acceleration,
    }
}

/// State derivative of the closed loop: plant = model, controller evaluated continuously.
fn closed_loop(
    model: &RobotModel,
    t: f64,
    x: &ScrewState,
    gains: &PdGains,
) -> (Vector3<f64>, Vector3<f64>) {
    let sp = setpoint_at(model, t);
    let out = computed_torque(model, x, &sp, gains, &Vector3::repeat(1e6)).unwrap();
    assert!(!out.saturated.iter().any(|s| *s));
    let plant = dynamics_at_screw_state(model, &x.angle, &x.rate).unwrap();
    (x.rate, plant.acceleration(&x.rate, &out.torque).unwrap())
}

#[test]
fn closed_loop_error_obeys_eq32() {
    let model = prototype();
    let gains = PdGains::paper();
    let e0 = Vector3::new(3.0, -2.0, 1.5); // rad of screw: ≈ 1.4, 0.95, 0.7 mm of nut
    let sp0 = setpoint_at(model, 0.0);
    let mut x = ScrewState {
        angle: sp0.angle - e0,
        rate: sp0.rate,
    };
    let dt = 1e-4;
    let omega = 25.0; // K_P = ω², K_D = 2ω: critically damped
    let analytic = |t: f64| e0 * ((1.0 + omega * t) * (-omega * t).exp());
    let mut worst = 0.0f64;
    let steps = 20_000; // 2 s
    for n in 0..steps {
        let t = n as f64 * dt;
        // RK4
        let add = |x: &ScrewState, k: &(Vector3<f64>, Vector3<f64>), h: f64| ScrewState {
            angle: x.angle + k.0 * h,
            rate: x.rate + k.1 * h,
        };
        let k1 = closed_loop(model, t, &x, &gains);
        let k2 = closed_loop(model, t + dt / 2.0, &add(&x, &k1, dt / 2.0), &gains);
        let k3 = closed_loop(model, t + dt / 2.0, &add(&x, &k2, dt / 2.0), &gains);
        let k4 = closed_loop(model, t + dt, &add(&x, &k3, dt), &gains);
        x.angle += (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0) * (dt / 6.0);
        x.rate += (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1) * (dt / 6.0);
        let t_next = t + dt;
        let error = setpoint_at(model, t_next).angle - x.angle;
        worst = worst.max((error - analytic(t_next)).norm());
        if (t_next - 0.3).abs() < dt / 2.0 {
            // The paper's Fig. 9: settled after ≈ 0.3 s (here below 1 % of the initial error).
            assert!(error.norm() < 0.01 * e0.norm(), "error at 0.3 s: {error:?}");
        }
    }
    assert!(worst < 1e-6, "largest deviation from eq 32: {worst} rad");
}

#[test]
fn torques_are_clamped_and_flagged() {
    let model = prototype();
    let sp = setpoint_at(model, 0.0);
    let measured = ScrewState {
        angle: sp.angle - Vector3::new(100.0, 0.0, -100.0),
        rate: sp.rate,
    };
    let limit = Vector3::repeat(0.01);
    let out = computed_torque(model, &measured, &sp, &PdGains::paper(), &limit).unwrap();
    let unclamped = out.feedforward + out.feedback;
    assert!(
        unclamped[0] > 0.01 && unclamped[2] < -0.01 && unclamped[1].abs() < 0.01,
        "{unclamped:?}"
    );
    assert_eq!(out.saturated, [true, false, true]);
    assert_eq!(out.torque[0], 0.01);
    assert_eq!(out.torque[2], -0.01);
    // The parts add up to the unclamped torque of the unsaturated axis.
    assert!((out.feedforward[1] + out.feedback[1] - out.torque[1]).abs() < 1e-15);
}

#[test]
fn bad_inputs_are_errors_not_torques() {
    let model = prototype();
    let sp = setpoint_at(model, 0.0);
    let good = ScrewState {
        angle: sp.angle,
        rate: sp.rate,
    };
    let limit = Vector3::repeat(1.0);
    let gains = PdGains::paper();
    let nan_sp = ScrewSetpoint {
        acceleration: Vector3::new(f64::NAN, 0.0, 0.0),
        ..sp
    };
    assert!(matches!(
        computed_torque(model, &good, &nan_sp, &gains, &limit),
        Err(ModelError::NonFiniteInput { .. })
    ));
    let nan_state = ScrewState {
        rate: Vector3::new(0.0, f64::INFINITY, 0.0),
        ..good
    };
    assert!(computed_torque(model, &nan_state, &sp, &gains, &limit).is_err());
    let far = ScrewState {
        angle: Vector3::repeat(1e4),
        ..good
    };
    assert!(computed_torque(model, &far, &sp, &gains, &limit).is_err());
    assert!(matches!(
        computed_torque(model, &good, &sp, &gains, &Vector3::new(1.0, f64::NAN, 1.0)),
        Err(ModelError::InvalidParameter { .. })
    ));
    assert!(computed_torque(model, &good, &sp, &gains, &Vector3::new(1.0, 0.0, 1.0)).is_err());
}
