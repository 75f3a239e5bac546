//! Joint-space dynamics of the simplified model (Section V-A, eq 20–26), derived from the
//! principle of virtual work (d'Alembert) and checked by a power balance in the tests.
//!
//! # Model
//! Legs carry no rotational inertia; half of each leg's mass sits on its nut, half on the
//! platform: m̂_s = m_s + m_l/2, m̂_p = m_p + 3m_l/2. Nuts move along their rails (height
//! d_i sin α), the platform translates. With z up and gravity −g ẑ, virtual work on nuts and
//! platform (δp = J⁻¹ δq) gives the nut forces
//!
//! f = M_q q̈ + C_q q̇ + G_q, with
//! M_q = m̂_s I + m̂_p J⁻ᵀ J⁻¹,
//! C_q = m̂_p J⁻ᵀ d(J⁻¹)/dt = −m̂_p J⁻ᵀ J⁻¹ J̇ J⁻¹,
//! G_q = m̂_s g sin α [1 1 1]ᵀ + m̂_p g J⁻ᵀ ẑ,
//!
//! which are eq 22 with eq 21's gravity terms taken with the sign of z up (the printed eq 21
//! subtracts G_s, G_p with G_p = [0 0 m̂_p g]ᵀ, i.e. gravity along +z; here it pulls down).
//!
//! Screw torque: τ = r f with r = μ_c d_s / 2 (eq 20), and q = k θ, k = p/(2π) (eq 2), so
//! τ = M θ̈ + c θ̇ + G with M = r k M_q (eq 24), c = r k C_q (eq 25), G = r G_q.
//!
//! **Deviation from the printed eq 26**: it writes G = −μ_c d_s /(2π) (G_s + J⁻ᵀ G_p). The
//! factor there must be μ_c d_s / 2 (the same eq 20 that gives eq 24's μ_c d_s p / (4π) =
//! r k), and the sign follows from gravity along −z. We follow the derivation.
//!
//! Power: f·q̇ = d/dt (kinetic + potential energy) exactly; τ·θ̇ = (r/k) f·q̇, i.e. eq 20
//! describes a transmission whose efficiency is k / r = p / (π μ_c d_s) (64 % for Table II).

use crate::error::ModelError;
use crate::jacobian::{
    velocity_jacobian, velocity_jacobian_derivative, velocity_jacobian_derivative_along,
};
use crate::kinematics::{forward_kinematics_from_screw_angles, Configuration};
use crate::linalg::inverse3;
use crate::model::RobotModel;
use nalgebra::{Matrix3, Vector3};

/// M(θ), c(θ, θ̇) and G(θ) of eq 23, in screw coordinates (kg·m², N·m·s, N·m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSpaceDynamics {
    /// M(θ): symmetric positive definite inertia (eq 24).
    pub mass: Matrix3<f64>,
    /// c(θ, θ̇): Coriolis/centrifugal matrix (eq 25), multiplied by θ̇.
    pub coriolis: Matrix3<f64>,
    /// G(θ): gravity torques (eq 26, corrected).
    pub gravity: Vector3<f64>,
    /// The configuration the terms were computed at (FK of θ).
    pub configuration: Configuration,
    /// Platform velocity ṗ = J⁻¹ k θ̇.
    pub platform_velocity: Vector3<f64>,
    /// The velocity Jacobian J (ḋ = J ṗ, eq 5) at the configuration.
    pub jacobian: Matrix3<f64>,
    /// J⁻¹.
    pub jacobian_inverse: Matrix3<f64>,
}

impl JointSpaceDynamics {
    /// τ = M θ̈ + c θ̇ + G (eq 23).
    pub fn torque(
        &self,
        screw_rates: &Vector3<f64>,
        screw_accelerations: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.mass * screw_accelerations + self.coriolis * screw_rates + self.gravity
    }

    /// θ̈ = M⁻¹ (τ − c θ̇ − G): forward dynamics, for simulation.
    pub fn acceleration(
        &self,
        screw_rates: &Vector3<f64>,
        torque: &Vector3<f64>,
    ) -> Result<Vector3<f64>, ModelError> {
        let rhs = torque - self.coriolis * screw_rates - self.gravity;
        self.mass
            .cholesky()
            .map(|c| c.solve(&rhs))
            .ok_or(ModelError::Singular)
    }
}

/// Computes M, c and G at a configuration with the given screw rates θ̇.
#[inline]
pub fn dynamics_at(
    model: &RobotModel,
    configuration: &Configuration,
    screw_rates: &Vector3<f64>,
) -> Result<JointSpaceDynamics, ModelError> {
    if !screw_rates.iter().all(|c| c.is_finite()) {
        return Err(ModelError::NonFiniteInput {
            what: "screw rates",
        });
    }
    let j = velocity_jacobian(model, configuration)?;
    let j_inv = inverse3(&j).ok_or(ModelError::Singular)?;
    let k = model.nut_travel_per_radian;
    let r = model.torque_per_nut_force;
    let (ms, mp) = (model.nut_equivalent_mass, model.platform_equivalent_mass);
    let g = model.params.dynamics.gravity;
    // sin α is the z component of every rail direction (d_i0 = (cos α u_i, sin α)).
    let sin_alpha = model.limbs[0].rail_direction.z;

    let platform_velocity = j_inv * (screw_rates * k);
    let jdot = velocity_jacobian_derivative(model, configuration, &j, &platform_velocity);
    let j_inv_t = j_inv.transpose();
    let j_inv_t_j_inv = j_inv_t * j_inv;
    let mass_q = Matrix3::identity() * ms + j_inv_t_j_inv * mp;
    let coriolis_q = -(j_inv_t_j_inv * jdot * j_inv) * mp;
    let gravity_q = Vector3::repeat(ms * g * sin_alpha) + j_inv_t * Vector3::new(0.0, 0.0, mp * g);
    Ok(JointSpaceDynamics {
        mass: mass_q * (r * k),
        coriolis: coriolis_q * (r * k),
        gravity: gravity_q * r,
        configuration: *configuration,
        platform_velocity,
        jacobian: j,
        jacobian_inverse: j_inv,
    })
}

/// What forward dynamics needs at one state, θ̈ = M⁻¹ (τ − c θ̇ − G) (eq 23–26), without the
/// matrices only inverse dynamics reads: c θ̇ comes as one vector, −r m̂_p J⁻ᵀ J⁻¹ (J̇ ṗ), from
/// J⁻¹ θ̇ = ṗ / k, which spares forming J̇ and c (the simulator evaluates this 80 000 times a
/// simulated second). Equal to [`dynamics_at`]'s terms (tested).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardTerms {
    /// M(θ), N·m·s²/rad.
    pub mass: Matrix3<f64>,
    /// c(θ, θ̇) θ̇ + G(θ), N·m.
    pub bias: Vector3<f64>,
    /// FK of θ.
    pub configuration: Configuration,
    /// ṗ = J⁻¹ k θ̇, m/s.
    pub platform_velocity: Vector3<f64>,
    /// J⁻¹ (ṗ = J⁻¹ ḋ).
    pub jacobian_inverse: Matrix3<f64>,
}

/// [`ForwardTerms`] at screw angles θ and rates θ̇.
#[inline]
pub fn forward_terms(
    model: &RobotModel,
    screw_angles: &Vector3<f64>,
    screw_rates: &Vector3<f64>,
) -> Result<ForwardTerms, ModelError> {
    if !screw_rates.iter().all(|c| c.is_finite()) {
        return Err(ModelError::NonFiniteInput {
            what: "screw rates",
        });
    }
    let configuration = forward_kinematics_from_screw_angles(model, screw_angles)?;
    let j = velocity_jacobian(model, &configuration)?;
    let j_inv = inverse3(&j).ok_or(ModelError::Singular)?;
    let k = model.nut_travel_per_radian;
    let r = model.torque_per_nut_force;
    let (ms, mp) = (model.nut_equivalent_mass, model.platform_equivalent_mass);
    let g = model.params.dynamics.gravity;
    let sin_alpha = model.limbs[0].rail_direction.z;
    let platform_velocity = j_inv * (screw_rates * k);
    let jdot_v = velocity_jacobian_derivative_along(model, &configuration, &j, &platform_velocity);
    let j_inv_t = j_inv.transpose();
    let j_inv_t_j_inv = j_inv_t * j_inv;
    let mass = (Matrix3::identity() * ms + j_inv_t_j_inv * mp) * (r * k);
    let coriolis_rates = -(j_inv_t_j_inv * jdot_v) * (mp * r);
    let gravity =
        (Vector3::repeat(ms * g * sin_alpha) + j_inv_t * Vector3::new(0.0, 0.0, mp * g)) * r;
    Ok(ForwardTerms {
        mass,
        bias: coriolis_rates + gravity,
        configuration,
        platform_velocity,
        jacobian_inverse: j_inv,
    })
}

/// M, c, G at screw angles θ (forward kinematics first).
#[inline]
pub fn dynamics_at_screw_state(
    model: &RobotModel,
    screw_angles: &Vector3<f64>,
    screw_rates: &Vector3<f64>,
) -> Result<JointSpaceDynamics, ModelError> {
    let configuration = forward_kinematics_from_screw_angles(model, screw_angles)?;
    dynamics_at(model, &configuration, screw_rates)
}

/// Inverse dynamics τ(θ, θ̇, θ̈) (eq 23).
pub fn inverse_dynamics(
    model: &RobotModel,
    screw_angles: &Vector3<f64>,
    screw_rates: &Vector3<f64>,
    screw_accelerations: &Vector3<f64>,
) -> Result<Vector3<f64>, ModelError> {
    if !screw_accelerations.iter().all(|c| c.is_finite()) {
        return Err(ModelError::NonFiniteInput {
            what: "screw accelerations",
        });
    }
    dynamics_at_screw_state(model, screw_angles, screw_rates)
        .map(|d| d.torque(screw_rates, screw_accelerations))
}

/// Kinetic energy ½ m̂_s |q̇|² + ½ m̂_p |ṗ|² (J).
pub fn kinetic_energy(
    model: &RobotModel,
    nut_rates: &Vector3<f64>,
    platform_velocity: &Vector3<f64>,
) -> f64 {
    0.5 * model.nut_equivalent_mass * nut_rates.norm_squared()
        + 0.5 * model.platform_equivalent_mass * platform_velocity.norm_squared()
}

/// Potential energy m̂_s g sin α Σ d_i + m̂_p g p_z (J), zero at d = 0, z = 0.
pub fn potential_energy(model: &RobotModel, configuration: &Configuration) -> f64 {
    let g = model.params.dynamics.gravity;
    let sin_alpha = model.limbs[0].rail_direction.z;
    model.nut_equivalent_mass * g * sin_alpha * configuration.nut_displacements.sum()
        + model.platform_equivalent_mass * g * configuration.platform_position.z
}

/// The screw torques that hold the platform at rest at `position` against gravity and an
/// external force `force` on it (N, +z up): τ = G − r J⁻ᵀ F (eq 23 with θ̇ = θ̈ = 0, the load
/// torque of [`load_torque`]).
pub fn static_torque(
    model: &RobotModel,
    position: &Vector3<f64>,
    force: &Vector3<f64>,
) -> Result<Vector3<f64>, ModelError> {
    let angles = crate::kinematics::screw_angles_at(model, position)?;
    let terms = forward_terms(model, &angles, &Vector3::zeros())?;
    Ok(terms.bias - terms.jacobian_inverse.transpose() * force * model.torque_per_nut_force)
}

/// The force on the platform that explains a load torque τ_d: from τ = … − r J⁻ᵀ F_ext
/// (virtual work with an external force F on the platform), F_ext = −Jᵀ τ_d / r (N, +z up).
pub fn external_force(
    model: &RobotModel,
    dynamics: &JointSpaceDynamics,
    load_torque: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    Some(-(dynamics.jacobian.transpose() * load_torque) / model.torque_per_nut_force)
}

/// The load torque of an external force on the platform: τ_ext = −r J⁻ᵀ F.
pub fn load_torque(
    model: &RobotModel,
    dynamics: &JointSpaceDynamics,
    force: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    Some(-(dynamics.jacobian_inverse.transpose() * force) * model.torque_per_nut_force)
}
