//! Dynamics of the simplified model (eq 20–26): power balance along random trajectories and
//! a symmetric positive definite M over the workspace.

mod common;

use common::{prototype, reachable_point};
use cpr_model::dynamics::{dynamics_at, inverse_dynamics, kinetic_energy, potential_energy};
use cpr_model::kinematics::forward_kinematics_from_screw_angles;
use cpr_model::{inverse_kinematics, RobotModel, RobotParams};
use nalgebra::Vector3;
use proptest::prelude::*;

/// A smooth joint trajectory d_i(t) = c_i + A_i sin(ω_i t + φ_i) inside ±S.
#[derive(Debug, Clone, Copy)]
struct Sines {
    centre: [f64; 3],
    amplitude: [f64; 3],
    omega: [f64; 3],
    phase: [f64; 3],
}

impl Sines {
    /// Screw angle, rate and acceleration at t.
    fn at(&self, model: &RobotModel, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let k = model.nut_travel_per_radian;
        let f = |g: &dyn Fn(usize) -> f64| Vector3::from_fn(|i, _| g(i) / k);
        let s = |i: usize| (self.omega[i] * t + self.phase[i]).sin();
        let c = |i: usize| (self.omega[i] * t + self.phase[i]).cos();
        (
            f(&|i| self.centre[i] + self.amplitude[i] * s(i)),
            f(&|i| self.amplitude[i] * self.omega[i] * c(i)),
            f(&|i| -self.amplitude[i] * self.omega[i].powi(2) * s(i)),
        )
    }
}

fn sines() -> impl Strategy<Value = Sines> {
    (
        prop::array::uniform3(-0.02f64..0.02),
        prop::array::uniform3(0.0f64..0.025),
        prop::array::uniform3(0.5f64..20.0),
        prop::array::uniform3(0.0f64..std::f64::consts::TAU),
    )
        .prop_map(|(centre, amplitude, omega, phase)| Sines {
            centre,
            amplitude,
            omega,
            phase,
        })
}

/// Total energy of the simplified model at screw state (θ, θ̇).
fn energy(model: &RobotModel, theta: &Vector3<f64>, theta_dot: &Vector3<f64>) -> f64 {
    let c = forward_kinematics_from_screw_angles(model, theta).unwrap();
    let d = dynamics_at(model, &c, theta_dot).unwrap();
    kinetic_energy(
        model,
        &(theta_dot * model.nut_travel_per_radian),
        &d.platform_velocity,
    ) + potential_energy(model, &c)
}

fn check_power_balance(
    model: &RobotModel,
    trajectory: &Sines,
    t: f64,
) -> Result<(), TestCaseError> {
    let (theta, theta_dot, theta_ddot) = trajectory.at(model, t);
    let tau = inverse_dynamics(model, &theta, &theta_dot, &theta_ddot).unwrap();
    // Fourth-order central difference of the energy (error O(h⁴)).
    let h = 1e-4;
    let e = |dt: f64| {
        let (th, thd, _) = trajectory.at(model, t + dt);
        energy(model, &th, &thd)
    };
    let energy_rate = (-e(2.0 * h) + 8.0 * e(h) - 8.0 * e(-h) + e(-2.0 * h)) / (12.0 * h);
    // Virtual work on the nuts: f = τ / r (eq 20), q̇ = k θ̇ (eq 2).
    let nut_force = tau / model.torque_per_nut_force;
    let nut_power = nut_force.dot(&(theta_dot * model.nut_travel_per_radian));
    let scale = 1e-3 + nut_power.abs() + energy_rate.abs();
    prop_assert!(
        (nut_power - energy_rate).abs() < 1e-6 * scale,
        "{nut_power} W vs dE/dt {energy_rate} W"
    );
    // The motor's τ·θ̇ exceeds it by the factor r/k of eq 20's transmission.
    let motor_power = tau.dot(&theta_dot);
    let factor = model.torque_per_nut_force / model.nut_travel_per_radian;
    prop_assert!((motor_power - factor * energy_rate).abs() < 1e-6 * factor * scale);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn power_balance_along_random_trajectories(trajectory in sines(), t in 0.0f64..3.0) {
        check_power_balance(prototype(), &trajectory, t)?;
    }

    #[test]
    fn power_balance_with_a_lossless_screw(trajectory in sines(), t in 0.0f64..3.0) {
        // μ_c d_s / 2 = p / (2π): eq 20 is then a lossless screw, and τ·θ̇ = dE/dt itself.
        let mut params = RobotParams::prototype();
        params.dynamics.screw_friction_coefficient =
            params.dynamics.screw_lead / (std::f64::consts::PI * params.dynamics.screw_pitch_diameter);
        let model = RobotModel::new(params).unwrap();
        check_power_balance(&model, &trajectory, t)?;
        prop_assert!((model.torque_per_nut_force - model.nut_travel_per_radian).abs() < 1e-15);
    }

    #[test]
    fn mass_matrix_is_symmetric_positive_definite(p in reachable_point(), rates in prop::array::uniform3(-50.0f64..50.0)) {
        let model = prototype();
        let c = inverse_kinematics(model, &p).unwrap();
        let d = dynamics_at(model, &c, &Vector3::from(rates)).unwrap();
        prop_assert!((d.mass - d.mass.transpose()).norm() < 1e-12 * d.mass.norm());
        let eigen = d.mass.symmetric_eigen().eigenvalues;
        prop_assert!(eigen.min() > 0.0, "{eigen:?}");
        // Lower bound: the nuts alone, r k m̂_s.
        let floor = model.torque_per_nut_force * model.nut_travel_per_radian * model.nut_equivalent_mass;
        prop_assert!(eigen.min() >= floor * (1.0 - 1e-9));
    }
}

#[test]
fn holding_torque_at_home_carries_the_weight() {
    // Static: G balances gravity. By symmetry each leg carries a third of the platform:
    // f_i = m̂_s g sin α + (m̂_p g / 3) / (J⁻ᵀ)... checked via virtual work: Σ f_i ḋ_i = m̂_p g ż
    // for a vertical velocity.
    let model = prototype();
    let home = model.home_position();
    let c = inverse_kinematics(model, &home).unwrap();
    let d = dynamics_at(model, &c, &Vector3::zeros()).unwrap();
    let f = d.gravity / model.torque_per_nut_force;
    let j = cpr_model::jacobian::velocity_jacobian(model, &c).unwrap();
    let up = Vector3::new(0.0, 0.0, 1.0);
    let qdot = j * up;
    let g = model.params.dynamics.gravity;
    let expected = model.platform_equivalent_mass * g
        + model.nut_equivalent_mass * g * model.geometry().rail_angle.sin() * qdot.sum();
    assert!((f.dot(&qdot) - expected).abs() < 1e-12 * expected);
    assert!(f.iter().all(|fi| *fi > 0.0), "nuts push up: {f:?}");
    // Table II numbers: a few mN·m at the screw.
    assert!(
        d.gravity.iter().all(|t| *t > 1e-3 && *t < 1e-2),
        "{:?}",
        d.gravity
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// The simulator's forward terms (c θ̇ as one vector) are eq 23–26 as `dynamics_at`
    /// gives them: the same M, the same c θ̇ + G, the same FK and ṗ.
    #[test]
    fn forward_terms_equal_the_full_dynamics(
        p in reachable_point(),
        rates in prop::array::uniform3(-300.0f64..300.0),
    ) {
        let model = prototype();
        let theta = model.screw_angles(&inverse_kinematics(model, &p).unwrap().nut_displacements);
        let rates = Vector3::from(rates);
        let full = dynamics_at(
            model,
            &forward_kinematics_from_screw_angles(model, &theta).unwrap(),
            &rates,
        )
        .unwrap();
        let lean = cpr_model::dynamics::forward_terms(model, &theta, &rates).unwrap();
        let bias = full.coriolis * rates + full.gravity;
        prop_assert!((lean.mass - full.mass).norm() <= 1e-12 * full.mass.norm());
        prop_assert!((lean.bias - bias).norm() <= 1e-9 * (1.0 + bias.norm()), "{} vs {}", lean.bias, bias);
        prop_assert!((lean.platform_velocity - full.platform_velocity).norm() <= 1e-12);
        prop_assert!((lean.configuration.platform_position - full.configuration.platform_position).norm() == 0.0);
    }
}
