//! The paper's test trajectory (eq 33), in SI units:
//! p(t) = (−0.030 sin πt, 0.030 cos πt, −0.110 + 0.020 cos(πt/2)) m, period 4 s.
//! (How the trajectory node approaches, pauses and stops it is node behaviour: the cores
//! crate's `trajectory::paper`.)

use crate::motion::MotionSample;
use nalgebra::Vector3;
use std::f64::consts::PI;

/// Period of eq 33 (s).
pub const PERIOD: f64 = 4.0;

/// Eq 33 and its derivatives at time t ≥ 0 (s): position, velocity, acceleration, jerk.
pub fn paper_trajectory(t: f64) -> MotionSample {
    let w = PI;
    let wz = PI / 2.0;
    let (s, c) = (w * t).sin_cos();
    let (sz, cz) = (wz * t).sin_cos();
    MotionSample {
        position: Vector3::new(-0.030 * s, 0.030 * c, -0.110 + 0.020 * cz),
        velocity: Vector3::new(-0.030 * w * c, -0.030 * w * s, -0.020 * wz * sz),
        acceleration: Vector3::new(0.030 * w * w * s, -0.030 * w * w * c, -0.020 * wz * wz * cz),
        jerk: Vector3::new(
            0.030 * w.powi(3) * c,
            0.030 * w.powi(3) * s,
            0.020 * wz.powi(3) * sz,
        ),
    }
}
