//! Velocity Jacobian J = J_q⁻¹ J_x (eq 3–5) and its time derivative.

use crate::error::ModelError;
use crate::kinematics::Configuration;
use crate::model::RobotModel;
use nalgebra::{Matrix3, Vector3};

/// J_q = diag(l_i0 · d_i0) (eq 4). Negative in the assembly mode of this crate.
pub fn actuation_diagonal(model: &RobotModel, configuration: &Configuration) -> Vector3<f64> {
    Vector3::from_fn(|i, _| configuration.leg_directions[i].dot(&model.limbs[i].rail_direction))
}

/// J_x: rows l_i0ᵀ (eq 4).
pub fn leg_direction_matrix(configuration: &Configuration) -> Matrix3<f64> {
    let [l0, l1, l2] = configuration.leg_directions;
    Matrix3::from_rows(&[l0.transpose(), l1.transpose(), l2.transpose()])
}

/// J = J_q⁻¹ J_x: ḋ = J ṗ (eq 5). Row i is l_i0ᵀ / (l_i0 · d_i0).
///
/// Fails with [`ModelError::Singular`] at an inverse singularity (some l_i0 ⟂ d_i0).
#[inline]
pub fn velocity_jacobian(
    model: &RobotModel,
    configuration: &Configuration,
) -> Result<Matrix3<f64>, ModelError> {
    let jq = actuation_diagonal(model, configuration);
    if jq.iter().any(|c| c.abs() < 1e-12) {
        return Err(ModelError::Singular);
    }
    let mut j = leg_direction_matrix(configuration);
    for i in 0..3 {
        let mut row = j.row_mut(i);
        row *= 1.0 / jq[i];
    }
    Ok(j)
}

/// dJ/dt along a platform velocity ṗ.
///
/// With l̇_i0 = (ṗ − ḋ_i d_i0) / l and ḋ_i = J_i ṗ, row i of J is l_i0ᵀ / (l_i0·d_i0), so
/// d/dt row_i = l̇_i0ᵀ / (l_i0·d_i0) − l_i0ᵀ (l̇_i0·d_i0) / (l_i0·d_i0)².
/// Needed for the Coriolis term of eq 25 and for θ̈_d = (J p̈ + J̇ ṗ) / k.
#[inline]
pub fn velocity_jacobian_derivative(
    model: &RobotModel,
    configuration: &Configuration,
    jacobian: &Matrix3<f64>,
    platform_velocity: &Vector3<f64>,
) -> Matrix3<f64> {
    let l = model.params.geometry.leg_length;
    let nut_rates = jacobian * platform_velocity;
    let mut jdot = Matrix3::zeros();
    for i in 0..3 {
        let d0 = model.limbs[i].rail_direction;
        let leg = configuration.leg_directions[i];
        let leg_rate = (platform_velocity - nut_rates[i] * d0) / l;
        let c = leg.dot(&d0);
        let row = leg_rate / c - leg * (leg_rate.dot(&d0) / (c * c));
        jdot.set_row(i, &row.transpose());
    }
    jdot
}

/// J̇ ṗ along the same ṗ, as a vector: row i of [`velocity_jacobian_derivative`] times ṗ,
/// without forming the matrix.
#[inline]
pub fn velocity_jacobian_derivative_along(
    model: &RobotModel,
    configuration: &Configuration,
    jacobian: &Matrix3<f64>,
    platform_velocity: &Vector3<f64>,
) -> Vector3<f64> {
    let inv_l = 1.0 / model.params.geometry.leg_length;
    let nut_rates = jacobian * platform_velocity;
    Vector3::from_fn(|i, _| {
        let d0 = model.limbs[i].rail_direction;
        let leg = configuration.leg_directions[i];
        let leg_rate = (platform_velocity - nut_rates[i] * d0) * inv_l;
        let inv_c = 1.0 / leg.dot(&d0);
        inv_c
            * (leg_rate.dot(platform_velocity)
                - leg.dot(platform_velocity) * leg_rate.dot(&d0) * inv_c)
    })
}

/// Joint-space motion of the screws for a platform motion: (θ, θ̇, θ̈) from (p, ṗ, p̈):
/// θ = 2π d/p, θ̇ = J ṗ / k, θ̈ = (J p̈ + J̇ ṗ) / k with k = p/(2π) (eq 2, 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScrewMotion {
    pub angle: Vector3<f64>,
    pub rate: Vector3<f64>,
    pub acceleration: Vector3<f64>,
}

/// Maps a task-space setpoint (position, velocity, acceleration) into screw space.
pub fn screw_motion(
    model: &RobotModel,
    configuration: &Configuration,
    platform_velocity: &Vector3<f64>,
    platform_acceleration: &Vector3<f64>,
) -> Result<ScrewMotion, ModelError> {
    if !platform_velocity
        .iter()
        .chain(platform_acceleration.iter())
        .all(|c| c.is_finite())
    {
        return Err(ModelError::NonFiniteInput {
            what: "platform velocity or acceleration",
        });
    }
    let j = velocity_jacobian(model, configuration)?;
    let jdot = velocity_jacobian_derivative(model, configuration, &j, platform_velocity);
    let k = model.nut_travel_per_radian;
    Ok(ScrewMotion {
        angle: configuration.nut_displacements / k,
        rate: j * platform_velocity / k,
        acceleration: (j * platform_acceleration + jdot * platform_velocity) / k,
    })
}
