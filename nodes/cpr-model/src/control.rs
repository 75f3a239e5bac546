//! Computed-torque control with PD feedback (Section V-B, eq 28–31), as a pure function.
//!
//! τ = M̂(θ) u + ĉ(θ, θ̇) θ̇ + Ĝ(θ), u = θ̈_d + K_D (θ̇_d − θ̇) + K_P (θ_d − θ) (eq 28, 31).
//! With a perfect model the joint errors e = θ_d − θ obey ë + K_D ė + K_P e = 0 (eq 32).
//! Each torque is then clamped to ±limit; the clamp is reported per axis.

use crate::dynamics::{dynamics_at_screw_state, JointSpaceDynamics};
use crate::error::ModelError;
use crate::model::RobotModel;
use nalgebra::Vector3;

/// Diagonal PD gains of eq 30–31 (1/s², 1/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGains {
    pub kp: Vector3<f64>,
    pub kd: Vector3<f64>,
}

impl PdGains {
    /// The paper's gains: K_P = 625 I, K_D = 50 I (critically damped, ω_n = 25 rad/s).
    pub fn paper() -> Self {
        PdGains {
            kp: Vector3::repeat(625.0),
            kd: Vector3::repeat(50.0),
        }
    }
}

/// Measured screw state (rad, rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScrewState {
    pub angle: Vector3<f64>,
    pub rate: Vector3<f64>,
}

/// Desired screw motion θ_d, θ̇_d, θ̈_d (rad, rad/s, rad/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScrewSetpoint {
    pub angle: Vector3<f64>,
    pub rate: Vector3<f64>,
    pub acceleration: Vector3<f64>,
}

/// One cycle's result, with the parts a controller-state message reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// Torque to command after saturation (N·m).
    pub torque: Vector3<f64>,
    /// θ_d − θ (rad).
    pub position_error: Vector3<f64>,
    /// θ̇_d − θ̇ (rad/s).
    pub velocity_error: Vector3<f64>,
    /// M̂ θ̈_d + ĉ θ̇ + Ĝ (+ τ_load) (N·m).
    pub feedforward: Vector3<f64>,
    /// M̂ (K_D ė + K_P e) (N·m).
    pub feedback: Vector3<f64>,
    /// Axis i was clamped to ±limit.
    pub saturated: [bool; 3],
}

impl ControlOutput {
    /// No torque, no errors: the output of a cycle that commands nothing.
    pub fn zero() -> Self {
        ControlOutput {
            torque: Vector3::zeros(),
            position_error: Vector3::zeros(),
            velocity_error: Vector3::zeros(),
            feedforward: Vector3::zeros(),
            feedback: Vector3::zeros(),
            saturated: [false; 3],
        }
    }
}

/// Computes one cycle of the computed-torque law; `torque_limit` is per axis (N·m, > 0).
///
/// Errors (non-finite inputs, unreachable or singular measured state) leave the choice of a
/// safe reaction to the caller; a controller commands zero torque then.
pub fn computed_torque(
    model: &RobotModel,
    measured: &ScrewState,
    setpoint: &ScrewSetpoint,
    gains: &PdGains,
    torque_limit: &Vector3<f64>,
) -> Result<ControlOutput, ModelError> {
    computed_torque_with_load(
        model,
        measured,
        setpoint,
        gains,
        torque_limit,
        &Vector3::zeros(),
    )
}

/// [`computed_torque`] plus a load torque the model does not contain (e.g. a disturbance
/// observer's estimate of the chest), added to the feed-forward before saturation:
/// τ = M̂ u + ĉ θ̇ + Ĝ + τ_load.
pub fn computed_torque_with_load(
    model: &RobotModel,
    measured: &ScrewState,
    setpoint: &ScrewSetpoint,
    gains: &PdGains,
    torque_limit: &Vector3<f64>,
    load_torque: &Vector3<f64>,
) -> Result<ControlOutput, ModelError> {
    let all_finite = [
        load_torque,
        &setpoint.angle,
        &setpoint.rate,
        &setpoint.acceleration,
        &gains.kp,
        &gains.kd,
    ]
    .iter()
    .all(|v| v.iter().all(|c| c.is_finite()));
    if !all_finite {
        return Err(ModelError::NonFiniteInput {
            what: "setpoint or gains",
        });
    }
    if !torque_limit.iter().all(|c| c.is_finite() && *c > 0.0) {
        return Err(ModelError::InvalidParameter {
            name: "torque_limit",
            value: torque_limit.min(),
            reason: "each axis limit must be finite and > 0 N·m",
        });
    }
    let dynamics = dynamics_at_screw_state(model, &measured.angle, &measured.rate)?;
    Ok(computed_torque_at(
        &dynamics,
        measured,
        setpoint,
        gains,
        torque_limit,
        load_torque,
    ))
}

/// [`computed_torque_with_load`] with the model terms already evaluated at the measured state
/// (a controller that also needs them for its observer computes them once per cycle). The
/// inputs must be finite and the limits positive (checked by the callers above).
pub fn computed_torque_at(
    dynamics: &JointSpaceDynamics,
    measured: &ScrewState,
    setpoint: &ScrewSetpoint,
    gains: &PdGains,
    torque_limit: &Vector3<f64>,
    load_torque: &Vector3<f64>,
) -> ControlOutput {
    let position_error = setpoint.angle - measured.angle;
    let velocity_error = setpoint.rate - measured.rate;
    let pd = gains.kd.component_mul(&velocity_error) + gains.kp.component_mul(&position_error);
    let feedforward = dynamics.torque(&measured.rate, &setpoint.acceleration) + load_torque;
    let feedback = dynamics.mass * pd;
    let unclamped = feedforward + feedback;
    let mut torque = Vector3::zeros();
    let mut saturated = [false; 3];
    for i in 0..3 {
        let limit = torque_limit[i];
        torque[i] = unclamped[i].clamp(-limit, limit);
        saturated[i] = unclamped[i].abs() > limit;
    }
    ControlOutput {
        torque,
        position_error,
        velocity_error,
        feedforward,
        feedback,
        saturated,
    }
}

/// A desired platform motion in task space (m, m/s, m/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSetpoint {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub acceleration: Vector3<f64>,
}

/// The whole cycle in one call: IK of the task setpoint, θ̇_d and θ̈_d through J and J̇,
/// then [`computed_torque`] at the measured state (FK, M, c, G). This is what the IK and
/// controller nodes compute between them in one control period.
pub fn computed_torque_for_task_setpoint(
    model: &RobotModel,
    measured: &ScrewState,
    setpoint: &TaskSetpoint,
    gains: &PdGains,
    torque_limit: &Vector3<f64>,
) -> Result<ControlOutput, ModelError> {
    let configuration = crate::kinematics::inverse_kinematics(model, &setpoint.position)?;
    let motion = crate::jacobian::screw_motion(
        model,
        &configuration,
        &setpoint.velocity,
        &setpoint.acceleration,
    )?;
    let joint_setpoint = ScrewSetpoint {
        angle: motion.angle,
        rate: motion.rate,
        acceleration: motion.acceleration,
    };
    computed_torque(model, measured, &joint_setpoint, gains, torque_limit)
}
