//! The controller's pure helpers between transport and control law: setpoints evaluated at
//! the measurement's time, a disturbance observer for the load the model does not know
//! (the chest), and the external force that load means at the platform.

use crate::control::ScrewSetpoint;
use crate::dynamics::JointSpaceDynamics;
use crate::jacobian::velocity_jacobian;
use crate::model::RobotModel;
use nalgebra::Vector3;

/// A setpoint stamped with the time it is for (s, any consistent clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedSetpoint {
    pub time: f64,
    pub setpoint: ScrewSetpoint,
}

/// The last few setpoints, so each measurement is met with the setpoint for its own time.
///
/// Transport delays between trajectory, IK and controller then do not become tracking lag:
/// θ_d(t_m) = θ_d(t_s) + θ̇_d Δ + θ̈_d Δ²/2, θ̇_d(t_m) = θ̇_d + θ̈_d Δ, Δ = t_m − t_s, from the
/// latest setpoint with t_s ≤ t_m (or the earliest one if all are later). Fixed capacity,
/// no allocation.
#[derive(Debug, Clone, Default)]
pub struct SetpointBuffer {
    entries: [Option<TimedSetpoint>; 32],
    next: usize,
}

impl SetpointBuffer {
    /// Stores a setpoint; the oldest one is overwritten when full.
    pub fn push(&mut self, entry: TimedSetpoint) {
        self.entries[self.next] = Some(entry);
        self.next = (self.next + 1) % self.entries.len();
    }

    pub fn clear(&mut self) {
        self.entries = [None; 32];
    }

    /// Time of the newest setpoint.
    pub fn newest_time(&self) -> Option<f64> {
        self.entries
            .iter()
            .flatten()
            .map(|e| e.time)
            .reduce(f64::max)
    }

    /// The setpoint for time `t`, by second-order extrapolation from the nearest earlier one.
    pub fn evaluate_at(&self, t: f64) -> Option<ScrewSetpoint> {
        let earlier = self
            .entries
            .iter()
            .flatten()
            .filter(|e| e.time <= t)
            .max_by(|a, b| a.time.total_cmp(&b.time));
        let base = earlier.or_else(|| {
            self.entries
                .iter()
                .flatten()
                .min_by(|a, b| a.time.total_cmp(&b.time))
        })?;
        let dt = t - base.time;
        let s = &base.setpoint;
        Some(ScrewSetpoint {
            angle: s.angle + s.rate * dt + s.acceleration * (0.5 * dt * dt),
            rate: s.rate + s.acceleration * dt,
            acceleration: s.acceleration,
        })
    }
}

/// Estimates the joint torque τ_d that the model does not explain, τ_applied = M θ̈ + c θ̇ +
/// G + τ_d, by a first-order low-pass of the residual (a disturbance observer). θ̈ comes
/// from differences of the measured rates; with the paper's tiny joint inertia the residual
/// is dominated by τ_applied − G, so rate noise barely enters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceObserver {
    /// Filter bandwidth (rad/s).
    pub bandwidth: f64,
    estimate: Vector3<f64>,
    previous: Option<(f64, Vector3<f64>)>,
}

impl DisturbanceObserver {
    pub fn new(bandwidth: f64) -> Self {
        DisturbanceObserver {
            bandwidth,
            estimate: Vector3::zeros(),
            previous: None,
        }
    }

    pub fn estimate(&self) -> Vector3<f64> {
        self.estimate
    }

    pub fn reset(&mut self) {
        self.estimate = Vector3::zeros();
        self.previous = None;
    }

    /// Updates with the measurement at `time` (s): rates θ̇, the torque applied over the last
    /// interval (N·m) and the model terms at the measured state.
    pub fn update(
        &mut self,
        time: f64,
        rates: &Vector3<f64>,
        applied_torque: &Vector3<f64>,
        dynamics: &JointSpaceDynamics,
    ) -> Vector3<f64> {
        if let Some((t0, rates0)) = self.previous {
            let dt = time - t0;
            if dt > 1e-6 && dt < 0.05 {
                let acceleration = (rates - rates0) / dt;
                let residual = applied_torque - dynamics.torque(rates, &acceleration);
                let alpha = 1.0 - (-self.bandwidth * dt).exp();
                self.estimate += (residual - self.estimate) * alpha;
            }
        }
        if !self.estimate.iter().all(|c| c.is_finite()) {
            self.estimate = Vector3::zeros();
        }
        self.previous = Some((time, *rates));
        self.estimate
    }
}

/// The force on the platform that explains a load torque τ_d: from τ = … − r J⁻ᵀ F_ext
/// (virtual work with an external force F on the platform), F_ext = −Jᵀ τ_d / r (N, +z up).
pub fn external_force(
    model: &RobotModel,
    dynamics: &JointSpaceDynamics,
    load_torque: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let j = velocity_jacobian(model, &dynamics.configuration).ok()?;
    Some(-(j.transpose() * load_torque) / model.torque_per_nut_force)
}

/// The load torque of an external force on the platform: τ_ext = −r J⁻ᵀ F.
pub fn load_torque(
    model: &RobotModel,
    dynamics: &JointSpaceDynamics,
    force: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let j = velocity_jacobian(model, &dynamics.configuration).ok()?;
    let j_inv_t = j.try_inverse()?.transpose();
    Some(-(j_inv_t * force) * model.torque_per_nut_force)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::dynamics_at;
    use crate::kinematics::inverse_kinematics;

    fn sp(angle: f64, rate: f64, acceleration: f64) -> ScrewSetpoint {
        ScrewSetpoint {
            angle: Vector3::repeat(angle),
            rate: Vector3::repeat(rate),
            acceleration: Vector3::repeat(acceleration),
        }
    }

    #[test]
    fn setpoints_are_evaluated_at_the_measurement_time() {
        let mut buffer = SetpointBuffer::default();
        assert!(buffer.evaluate_at(0.0).is_none());
        for k in 0..40 {
            let t = k as f64 * 1e-3;
            // θ(t) = 5 t², exactly representable by second-order extrapolation.
            buffer.push(TimedSetpoint {
                time: t,
                setpoint: sp(5.0 * t * t, 10.0 * t, 10.0),
            });
        }
        for t in [0.0305, 0.039, 0.0395, 0.045] {
            let s = buffer.evaluate_at(t).unwrap();
            assert!((s.angle.x - 5.0 * t * t).abs() < 1e-12, "{t}");
            assert!((s.rate.x - 10.0 * t).abs() < 1e-12);
        }
        assert_eq!(buffer.newest_time(), Some(0.039));
    }

    #[test]
    fn observer_recovers_a_constant_load_and_its_force() {
        let model = RobotModel::prototype();
        let c = inverse_kinematics(&model, &Vector3::new(0.0, 0.0, -0.13)).unwrap();
        let d = dynamics_at(&model, &c, &Vector3::zeros()).unwrap();
        // A 400 N push up on the platform (a chest), held still.
        let force = Vector3::new(0.0, 0.0, 400.0);
        let tau_load = load_torque(&model, &d, &force).unwrap();
        let applied = d.gravity + tau_load;
        let mut observer = DisturbanceObserver::new(300.0);
        for k in 0..200 {
            observer.update(k as f64 * 1e-3, &Vector3::zeros(), &applied, &d);
        }
        assert!((observer.estimate() - tau_load).norm() < 1e-9 * tau_load.norm().max(1.0));
        let back = external_force(&model, &d, &observer.estimate()).unwrap();
        assert!((back - force).norm() < 1e-6, "{back:?}");
        // The chest pushes the platform, legs and nuts up: holding it takes torques that push
        // the nuts down, opposite to the gravity torques.
        assert!(
            tau_load.iter().all(|t| *t < 0.0) && d.gravity.iter().all(|t| *t > 0.0),
            "{tau_load:?}"
        );
    }
}
