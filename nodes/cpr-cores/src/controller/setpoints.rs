//! Setpoints evaluated at the measurement's own time: transport delays between trajectory,
//! IK and controller then do not become tracking lag.

use cpr_model::control::ScrewSetpoint;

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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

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
}
