//! The motion state of the platform centre: position and its first three derivatives.

use nalgebra::Vector3;

/// Position, velocity, acceleration and jerk of the platform centre (cpr_base, SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionSample {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub acceleration: Vector3<f64>,
    pub jerk: Vector3<f64>,
}

impl MotionSample {
    /// At rest at `position`.
    pub fn at_rest(position: Vector3<f64>) -> Self {
        MotionSample {
            position,
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            jerk: Vector3::zeros(),
        }
    }

    /// True when velocity and acceleration are (numerically) zero.
    pub fn is_at_rest(&self) -> bool {
        self.velocity.norm() < 1e-9 && self.acceleration.norm() < 1e-7
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        [self.position, self.velocity, self.acceleration, self.jerk]
            .iter()
            .all(|v| v.iter().all(|c| c.is_finite()))
    }
}
