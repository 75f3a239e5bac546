//! The one load observer of the stack: the joint torque the model does not explain,
//! τ_applied = M θ̈ + c θ̇ + G + τ_d (eq 23 with a load), by a first-order low-pass of the
//! residual (a disturbance observer). The controller adds τ_d to its feed-forward and reports
//! the force it means at the platform (F = −Jᵀ τ_d / r, `cpr_model::dynamics::external_force`);
//! the supervisor estimates the contact force the same way from the measured torques.
//!
//! θ̈ comes from differences of the measured rates; with the paper's tiny joint inertia the
//! residual is dominated by τ_applied − G, so rate noise barely enters. A screw at exactly zero
//! torque is locked (drive disabled, e-stop, watchdog): its friction carries the load, the
//! torque says nothing about it, so the estimate is unavailable then and restarts afterwards.
//!
//! With a model of part of the load (the controller's identified chest,
//! [`crate::load_model`]), [`LoadObserver::update_with_known`] filters only what that model
//! does not explain: the filter's lag then costs only the model's error, not the whole load.

use cpr_model::dynamics::JointSpaceDynamics;
use nalgebra::Vector3;

/// Shortest interval over which a rate difference is taken as an acceleration (s): two
/// measurements taken close together would make a tiny dt and a huge θ̈.
pub const MIN_DT: f64 = 5e-4;
/// Longest interval over which it is (s): after a longer gap the difference means nothing.
pub const MAX_DT: f64 = 0.05;

/// The disturbance observer (see the module docs). Fixed size, no allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadObserver {
    /// Filter bandwidth (rad/s).
    pub bandwidth: f64,
    estimate: Option<Vector3<f64>>,
    previous: Option<(f64, Vector3<f64>)>,
    residual: Option<Vector3<f64>>,
}

impl LoadObserver {
    pub fn new(bandwidth: f64) -> Self {
        LoadObserver {
            bandwidth,
            estimate: None,
            previous: None,
            residual: None,
        }
    }

    /// The load torque τ_d (N·m), None while unavailable (locked screws, no rates yet).
    pub fn estimate(&self) -> Option<Vector3<f64>> {
        self.estimate
    }

    /// The whole unfiltered residual τ_applied − (M θ̈ + c θ̇ + G) of the last update (N·m),
    /// the known part included; None when that update gave none.
    pub fn residual(&self) -> Option<Vector3<f64>> {
        self.residual
    }

    /// Forgets the estimate (e-stop, stale measurements).
    pub fn reset(&mut self) {
        self.estimate = None;
        self.previous = None;
        self.residual = None;
    }

    /// A measurement at `time` (s): rates θ̇, the torque applied over the last interval and
    /// the model terms at the measured state. The first residual after a restart is taken as
    /// it is; later ones are filtered.
    pub fn update(
        &mut self,
        time: f64,
        rates: &Vector3<f64>,
        applied_torque: &Vector3<f64>,
        dynamics: &JointSpaceDynamics,
    ) -> Option<Vector3<f64>> {
        self.update_with_known(time, rates, applied_torque, dynamics, &Vector3::zeros())
    }

    /// As [`LoadObserver::update`], with `known` (N·m) the part of the load a model already
    /// predicts at the measured state: the estimate is then of the rest, residual − known.
    pub fn update_with_known(
        &mut self,
        time: f64,
        rates: &Vector3<f64>,
        applied_torque: &Vector3<f64>,
        dynamics: &JointSpaceDynamics,
        known: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        let previous = self.previous.replace((time, *rates));
        self.residual = None;
        if !applied_torque.iter().all(|t| t.is_finite() && *t != 0.0) {
            self.estimate = None;
            return None;
        }
        let (t0, rates0) = previous?;
        let dt = time - t0;
        if !(dt > 1e-6 && dt < MAX_DT) {
            return self.estimate;
        }
        let dt = dt.max(MIN_DT);
        let acceleration = (rates - rates0) / dt;
        let whole = applied_torque - dynamics.torque(rates, &acceleration);
        self.residual = whole.iter().all(|c| c.is_finite()).then_some(whole);
        let residual = whole - known;
        let next = match self.estimate {
            Some(e) => e + (residual - e) * (1.0 - (-self.bandwidth * dt).exp()),
            None => residual,
        };
        self.estimate = next.iter().all(|c| c.is_finite()).then_some(next);
        self.estimate
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpr_model::dynamics::{dynamics_at, external_force, load_torque};
    use cpr_model::kinematics::inverse_kinematics;
    use cpr_model::RobotModel;

    #[test]
    fn observer_recovers_a_constant_load_and_its_force() {
        let model = RobotModel::prototype();
        let c = inverse_kinematics(&model, &Vector3::new(0.0, 0.0, -0.13)).unwrap();
        let d = dynamics_at(&model, &c, &Vector3::zeros()).unwrap();
        // A 400 N push up on the platform (a chest), held still.
        let force = Vector3::new(0.0, 0.0, 400.0);
        let tau_load = load_torque(&model, &d, &force).unwrap();
        let applied = d.gravity + tau_load;
        let mut observer = LoadObserver::new(300.0);
        for k in 0..200 {
            observer.update(k as f64 * 1e-3, &Vector3::zeros(), &applied, &d);
        }
        let estimate = observer.estimate().expect("available");
        assert!((estimate - tau_load).norm() < 1e-9 * tau_load.norm().max(1.0));
        let back = external_force(&model, &d, &estimate).unwrap();
        assert!((back - force).norm() < 1e-6, "{back:?}");
        // The chest pushes the platform, legs and nuts up: holding it takes torques that push
        // the nuts down, opposite to the gravity torques.
        assert!(
            tau_load.iter().all(|t| *t < 0.0) && d.gravity.iter().all(|t| *t > 0.0),
            "{tau_load:?}"
        );
    }
}

#[cfg(test)]
mod rules {
    use super::*;
    use cpr_model::dynamics::dynamics_at;
    use cpr_model::kinematics::inverse_kinematics;
    use cpr_model::RobotModel;

    #[test]
    fn a_locked_screw_makes_the_estimate_unavailable_until_it_moves_again() {
        let model = RobotModel::prototype();
        let c = inverse_kinematics(&model, &Vector3::new(0.0, 0.0, -0.13)).unwrap();
        let d = dynamics_at(&model, &c, &Vector3::zeros()).unwrap();
        let mut o = LoadObserver::new(150.0);
        let held = d.gravity * 1.5;
        assert_eq!(
            o.update(0.0, &Vector3::zeros(), &held, &d),
            None,
            "no rates yet"
        );
        assert!(o.update(0.001, &Vector3::zeros(), &held, &d).is_some());
        let locked = Vector3::new(held.x, 0.0, held.z);
        assert_eq!(o.update(0.002, &Vector3::zeros(), &locked, &d), None);
        assert_eq!(o.estimate(), None);
        assert!(o.update(0.003, &Vector3::zeros(), &held, &d).is_some());
    }

    #[test]
    fn close_measurements_do_not_make_a_huge_acceleration() {
        // Two rates 10 µs apart differing by 1e-3 rad/s: taken over MIN_DT, not 10 µs.
        let model = RobotModel::prototype();
        let c = inverse_kinematics(&model, &Vector3::new(0.0, 0.0, -0.13)).unwrap();
        let d = dynamics_at(&model, &c, &Vector3::zeros()).unwrap();
        let mut o = LoadObserver::new(150.0);
        o.update(0.0, &Vector3::zeros(), &d.gravity, &d);
        let e = o
            .update(1e-5, &Vector3::repeat(1e-3), &d.gravity, &d)
            .unwrap();
        let expected =
            -(d.torque(&Vector3::repeat(1e-3), &(Vector3::repeat(1e-3) / MIN_DT)) - d.gravity);
        assert!((e - expected).norm() < 1e-12, "{e:?} vs {expected:?}");
    }
}
