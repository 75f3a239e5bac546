//! What the supervisor derives from the measurements through the model: the force on the
//! platform from the motor torques (quasi-static, through Jᵀ) and the tracking error in
//! platform space. Pure: no I/O, no clocks.

use crate::observer::LoadObserver;
use cpr_model::dynamics::{dynamics_at_screw_state, external_force};
use cpr_model::RobotModel;
use nalgebra::{Matrix3, Vector3};

/// The model terms at one measured screw state that the checks need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linearisation {
    /// Platform position P (FK of the measured screw angles), m.
    pub platform_position: Vector3<f64>,
    /// J⁻¹ k: platform displacement per screw-angle change (m/rad), δp = J⁻¹ k δθ.
    pub platform_per_screw_angle: Matrix3<f64>,
    /// External force on the platform (N, +z up) explained by the measured torques, or
    /// None while any screw torque is exactly zero (a locked screw's friction carries the
    /// load, the torque says nothing about it: drive disabled, e-stop, watchdog).
    pub force: Option<Vector3<f64>>,
}

/// Quasi-static force estimate from the measured joint torques τ at screw angles θ:
/// τ = G − r J⁻ᵀ F (eq 23 at rest with an external force F on the platform), so
/// F = −Jᵀ (τ − G) / r. The inertial terms M θ̈ + c θ̇ are left out: with the paper's joint
/// inertia they are a few newtons at the compression accelerations, against hundreds of
/// newtons of chest force.
pub fn linearise(
    model: &RobotModel,
    angles: &Vector3<f64>,
    torques: Option<&Vector3<f64>>,
) -> Option<Linearisation> {
    let dynamics = dynamics_at_screw_state(model, angles, &Vector3::zeros()).ok()?;
    let j = cpr_model::jacobian::velocity_jacobian(model, &dynamics.configuration).ok()?;
    let j_inv = j.try_inverse()?;
    let force = torques
        .filter(|t| t.iter().all(|x| x.is_finite() && *x != 0.0))
        .and_then(|t| external_force(model, &dynamics, &(t - dynamics.gravity)));
    Some(Linearisation {
        platform_position: dynamics.configuration.platform_position,
        platform_per_screw_angle: j_inv * model.nut_travel_per_radian,
        force,
    })
}

/// The force on the platform with the inertial terms: τ = M θ̈ + c θ̇ + G − r J⁻ᵀ F, so
/// F = −Jᵀ τ_d / r with τ_d from the stack's one load observer ([`crate::observer`], the
/// controller's too), low-pass filtered at `bandwidth` (rad/s). Without the inertial terms a
/// saturated torque in free motion (a controller catching up after late cycles) would read
/// as hundreds of newtons.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceEstimator {
    observer: LoadObserver,
    estimate: Option<Vector3<f64>>,
}

impl ForceEstimator {
    pub fn new(bandwidth: f64) -> Self {
        ForceEstimator {
            observer: LoadObserver::new(bandwidth),
            estimate: None,
        }
    }

    /// Sets the filter bandwidth (rad/s).
    pub fn set_bandwidth(&mut self, bandwidth: f64) {
        self.observer.bandwidth = bandwidth;
    }

    /// The filtered estimate (N), None while unavailable (locked screws, no rates yet).
    pub fn estimate(&self) -> Option<Vector3<f64>> {
        self.estimate
    }

    /// A measurement at `time` (s): screw angles, rates, torques.
    pub fn update(
        &mut self,
        model: &RobotModel,
        time: f64,
        angles: &Vector3<f64>,
        rates: &Vector3<f64>,
        torques: Option<&Vector3<f64>>,
    ) -> Option<Vector3<f64>> {
        let Some(torques) = torques else {
            self.observer.reset();
            self.estimate = None;
            return None;
        };
        let Ok(dynamics) = dynamics_at_screw_state(model, angles, rates) else {
            self.observer.reset();
            self.estimate = None;
            return None;
        };
        self.estimate = self
            .observer
            .update(time, rates, torques, &dynamics)
            .and_then(|load| external_force(model, &dynamics, &load));
        self.estimate
    }
}

/// Tracking error in platform space (m): |J⁻¹ k (θ_d − θ)|.
pub fn tracking_error(lin: &Linearisation, screw_error: &Vector3<f64>) -> f64 {
    (lin.platform_per_screw_angle * screw_error).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpr_model::kinematics::inverse_kinematics;
    use dct0040_sim::chest::ChestModel;
    use dct0040_sim::plant::{Plant, PlantConfig};

    /// A static press on the simulator's chest (Tsitlik's model, the plant of dct0040-sim):
    /// a joint PD with gravity compensation pulls the platform towards a point inside the
    /// chest until the chest's force and damping bring it to rest short of it. The estimate
    /// from the applied motor torques through the model must be the simulator's chest force.
    #[test]
    fn force_estimate_matches_the_simulated_chest_in_a_static_press() {
        let chest_height = -0.128;
        for target_depth in [0.01, 0.03, 0.06] {
            let mut plant = Plant::new(PlantConfig {
                chest: Some(ChestModel::tsitlik(chest_height)),
                ..PlantConfig::default()
            })
            .unwrap();
            let model = *plant.model();
            let angles_at = |p: Vector3<f64>| {
                let c = inverse_kinematics(&model, &p).unwrap();
                model.screw_angles(&c.nut_displacements)
            };
            plant
                .set_state(
                    angles_at(Vector3::new(0.0, 0.0, chest_height + 0.002)),
                    Vector3::zeros(),
                )
                .unwrap();
            let target = angles_at(Vector3::new(0.0, 0.0, chest_height - target_depth));
            let (kp, kd) = (0.01, 2e-4);
            for _ in 0..60_000 {
                let (th, w) = (plant.screw_angles(), plant.screw_rates());
                let g = dynamics_at_screw_state(&model, &th, &w).unwrap().gravity;
                plant.set_torque(g + (target - th) * kp - w * kd);
                plant.step();
            }
            let v = plant.platform_velocity().unwrap();
            assert!(v.norm() < 1e-6, "not at rest: {v:?}");
            let chest = plant.chest_force();
            assert!(chest > 20.0, "pressing: {chest} N towards {target_depth} m");
            let lin = linearise(&model, &plant.screw_angles(), Some(&plant.torque())).unwrap();
            let f = lin.force.unwrap();
            assert!(
                (f.z - chest).abs() < 2e-3 * chest,
                "estimate {f:?} vs chest {chest} N"
            );
            assert!(
                f.x.abs() < 1e-3 * chest && f.y.abs() < 1e-3 * chest,
                "{f:?}"
            );
            // With the inertial terms (the node's estimator): the same at rest.
            let mut estimator = ForceEstimator::new(150.0);
            let (th, w, tau) = (plant.screw_angles(), plant.screw_rates(), plant.torque());
            estimator.update(&model, 0.0, &th, &w, Some(&tau));
            let g = estimator.update(&model, 1e-3, &th, &w, Some(&tau)).unwrap();
            assert!((g - f).norm() < 1e-3 * chest, "{g:?} vs {f:?}");
            // The depth it reached is the chest's: F = βD + γD² at rest.
            let depth = chest_height - lin.platform_position.z;
            let c = ChestModel::tsitlik(chest_height);
            assert!((c.elastic_force(depth) - chest).abs() < 1e-3 * chest);
        }
    }

    /// Free motion under a torque well above the weight-holding one (no chest): the platform
    /// accelerates, and the estimate with the inertial terms stays near zero where the
    /// quasi-static one reads a large force.
    #[test]
    fn accelerating_without_contact_is_not_a_force() {
        let mut plant = Plant::new(PlantConfig::default()).unwrap();
        let model = *plant.model();
        let c = inverse_kinematics(&model, &Vector3::new(0.0, 0.0, -0.13)).unwrap();
        let angles = model.screw_angles(&c.nut_displacements);
        plant.set_state(angles, Vector3::zeros()).unwrap();
        let mut estimator = ForceEstimator::new(150.0);
        let mut worst_static: f64 = 0.0;
        let mut worst: f64 = 0.0;
        for k in 0..40 {
            let (th, w) = (plant.screw_angles(), plant.screw_rates());
            let g = dynamics_at_screw_state(&model, &th, &w).unwrap().gravity;
            // Alternating ±0.2 N·m around the weight: a saturating controller chattering.
            let push = if (k / 5) % 2 == 0 { 0.2 } else { -0.2 };
            let torque = g + Vector3::repeat(push);
            plant.set_torque(torque);
            plant.advance_to((k + 1) as f64 * 1e-3);
            // The drive reports the torque applied over the interval with the state at its end.
            let (th, w) = (plant.screw_angles(), plant.screw_rates());
            if let Some(f) = estimator.update(&model, (k + 1) as f64 * 1e-3, &th, &w, Some(&torque))
            {
                if k > 2 {
                    worst = worst.max(f.norm());
                }
            }
            let quasi = linearise(&model, &th, Some(&torque))
                .unwrap()
                .force
                .unwrap();
            worst_static = worst_static.max(quasi.norm());
        }
        assert!(worst_static > 200.0, "quasi-static {worst_static} N");
        assert!(
            worst < 0.05 * worst_static,
            "with inertia {worst} N vs {worst_static} N"
        );
    }

    #[test]
    fn free_hanging_platform_has_no_external_force_and_locked_screws_give_none() {
        let model = RobotModel::prototype();
        let c = inverse_kinematics(&model, &Vector3::new(0.01, -0.005, -0.14)).unwrap();
        let angles = model.screw_angles(&c.nut_displacements);
        let g = dynamics_at_screw_state(&model, &angles, &Vector3::zeros())
            .unwrap()
            .gravity;
        let lin = linearise(&model, &angles, Some(&g)).unwrap();
        assert!(lin.force.unwrap().norm() < 1e-9);
        assert!((lin.platform_position - Vector3::new(0.01, -0.005, -0.14)).norm() < 1e-9);
        let locked = Vector3::new(g.x, 0.0, g.z);
        assert!(linearise(&model, &angles, Some(&locked))
            .unwrap()
            .force
            .is_none());
        assert!(linearise(&model, &angles, None).unwrap().force.is_none());
    }

    #[test]
    fn tracking_error_is_the_platform_displacement_of_the_screw_error() {
        let model = RobotModel::prototype();
        let p = Vector3::new(0.0, 0.0, -0.15);
        let c = inverse_kinematics(&model, &p).unwrap();
        let angles = model.screw_angles(&c.nut_displacements);
        let lin = linearise(&model, &angles, None).unwrap();
        // The screw angles 1 mm lower minus the measured ones.
        let below = inverse_kinematics(&model, &(p - Vector3::new(0.0, 0.0, 0.001))).unwrap();
        let error = model.screw_angles(&below.nut_displacements) - angles;
        let e = tracking_error(&lin, &error);
        assert!((e - 0.001).abs() < 2e-5, "{e}");
    }
}
