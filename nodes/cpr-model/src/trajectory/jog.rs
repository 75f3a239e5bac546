//! Teleoperation (ADJUST and IDLE): jogging by velocity commands and moving to targets,
//! speed/acceleration/jerk-limited and confined to the usable cylinder (eq 18).

use super::profile::{MotionSample, Move, MoveLimits};
use crate::workspace::UsableCylinder;
use nalgebra::Vector3;

/// Clamps a point into the cylinder (radius about the z axis, then height).
pub fn clamp_to_cylinder(p: &Vector3<f64>, cylinder: &UsableCylinder) -> Vector3<f64> {
    let r = (p.x * p.x + p.y * p.y).sqrt();
    let scale = if r > cylinder.radius && r > 0.0 {
        cylinder.radius / r
    } else {
        1.0
    };
    Vector3::new(
        p.x * scale,
        p.y * scale,
        p.z.clamp(cylinder.z_bottom, cylinder.z_top),
    )
}

/// True when p is inside the cylinder (within `tolerance`).
pub fn in_cylinder(p: &Vector3<f64>, cylinder: &UsableCylinder, tolerance: f64) -> bool {
    (p.x * p.x + p.y * p.y).sqrt() <= cylinder.radius + tolerance
        && p.z <= cylinder.z_top + tolerance
        && p.z >= cylinder.z_bottom - tolerance
}

fn clamp_norm(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max && n > 0.0 {
        v * (max / n)
    } else {
        v
    }
}

/// Velocity jogging: the commanded velocity is followed with bounded acceleration and jerk;
/// near the cylinder wall the velocity toward it is limited to what can still stop in time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jog {
    state: MotionSample,
    target_velocity: Vector3<f64>,
    limits: MoveLimits,
    cylinder: UsableCylinder,
}

impl Jog {
    /// Natural frequency of the velocity follower (rad/s): a 10 mm/s step needs 4 m/s³ and
    /// 74 mm/s², and settles to 0.1 % in 0.46 s.
    pub const OMEGA: f64 = 20.0;

    /// From the current motion state.
    pub fn new(state: MotionSample, limits: MoveLimits, cylinder: UsableCylinder) -> Self {
        Jog {
            state,
            target_velocity: Vector3::zeros(),
            limits,
            cylinder,
        }
    }

    /// Sets the commanded velocity (clamped to the speed limit). Non-finite input is refused.
    pub fn command(&mut self, velocity: Vector3<f64>) -> Result<(), String> {
        if !velocity.iter().all(|c| c.is_finite()) {
            return Err("teleop velocity is NaN or infinite".into());
        }
        self.target_velocity = clamp_norm(velocity, self.limits.speed);
        Ok(())
    }

    /// Commands zero velocity (stale command).
    pub fn halt(&mut self) {
        self.target_velocity = Vector3::zeros();
    }

    pub fn state(&self) -> MotionSample {
        self.state
    }

    /// True when at rest with a zero command.
    pub fn is_idle(&self) -> bool {
        self.target_velocity == Vector3::zeros() && self.state.velocity.norm() < 1e-6
    }

    /// Advances by `dt` seconds.
    pub fn step(&mut self, dt: f64) -> MotionSample {
        if !(dt > 0.0 && dt.is_finite()) {
            return self.state;
        }
        let mut target = self.target_velocity;
        // Braking envelope toward the walls: the speed from which the follower still stops in
        // `distance` at half the acceleration limit, allowing for a lag τ = a/j + 8/ω
        // (which keeps the approach to the wall overdamped): v²/a + v τ ≤ distance.
        let p = self.state.position;
        let a = self.limits.acceleration;
        let lag = a / self.limits.jerk + 8.0 / Self::OMEGA;
        let envelope = |distance: f64| {
            let d = distance.max(0.0);
            let half = a / 2.0;
            (-lag * half + ((lag * half).powi(2) + 2.0 * half * d).sqrt()).max(0.0)
        };
        let c = &self.cylinder;
        if target.z > 0.0 {
            target.z = target.z.min(envelope(c.z_top - p.z));
        } else {
            target.z = target.z.max(-envelope(p.z - c.z_bottom));
        }
        let r = (p.x * p.x + p.y * p.y).sqrt();
        if r > 1e-9 {
            let radial = Vector3::new(p.x / r, p.y / r, 0.0);
            let outward = target.dot(&radial);
            let max_out = envelope(c.radius - r);
            if outward > max_out {
                target -= (outward - max_out) * radial;
            }
        }
        // Critically damped second-order follower of the velocity (natural frequency ω):
        // j = ω²(v* − v) − 2ω a, then the jerk and acceleration limits.
        let w = Self::OMEGA;
        let jerk = clamp_norm(
            (target - self.state.velocity) * (w * w) - self.state.acceleration * (2.0 * w),
            self.limits.jerk,
        );
        let mut acc = clamp_norm(self.state.acceleration + jerk * dt, a);
        let jerk = (acc - self.state.acceleration) / dt;
        if target == Vector3::zeros() && self.state.velocity.norm() < 1e-7 && acc.norm() < 1e-6 {
            // Settled: come to rest exactly (steps below 0.1 µm/s).
            acc = Vector3::zeros();
            self.state.velocity = Vector3::zeros();
        }
        let vel = self.state.velocity + acc * dt;
        let unclamped = p + vel * dt;
        let pos = clamp_to_cylinder(&unclamped, c);
        // At a wall (the envelope makes this a creep), the motion into it is dropped.
        let velocity = if pos == unclamped {
            vel
        } else {
            (pos - p) / dt
        };
        self.state = MotionSample {
            position: pos,
            velocity,
            acceleration: acc,
            jerk,
        };
        self.state
    }
}

/// A move to a teleop target (clamped into the cylinder) from the current motion state.
/// Returns the move and whether the target was clamped; non-finite targets are refused.
pub fn move_to_target(
    from: &MotionSample,
    target: &Vector3<f64>,
    t0: f64,
    limits: &MoveLimits,
    cylinder: &UsableCylinder,
) -> Result<(Move, bool), String> {
    if !target.iter().all(|c| c.is_finite()) {
        return Err("teleop target is NaN or infinite".into());
    }
    let goal = clamp_to_cylinder(target, cylinder);
    let clamped = (goal - target).norm() > 1e-12;
    let distance = (goal - from.position).norm();
    // Extra time to absorb a non-zero initial velocity without overshooting much.
    let duration =
        limits.rest_to_rest_duration(distance) + 2.0 * from.velocity.norm() / limits.acceleration;
    Ok((
        Move::between(from, &MotionSample::at_rest(goal), t0, duration),
        clamped,
    ))
}
