//! The motion profile of a half stroke, and smooth point-to-point moves.
//!
//! # Why a septic (7th-order) smoothstep
//! Each half stroke (compression, then recoil) follows
//! s(u) = 35u⁴ − 84u⁵ + 70u⁶ − 20u⁷, u ∈ [0, 1], the lowest-order polynomial whose first three
//! derivatives vanish at both ends. So:
//! - position, velocity, acceleration **and jerk** are continuous everywhere: at the bottom
//!   turnaround, at full recoil, from stroke to stroke, into and out of ventilation pauses
//!   and holds (only the snap jumps) — the lead screws and the computed-torque feed-forward
//!   (which uses the acceleration) never see a step;
//! - depth, rate and the 50 % duty cycle are exact by construction (each half lasts exactly
//!   T/2 and ends exactly at the set depth / the start position), with no tuning of segment
//!   times as a jerk-limited S-curve would need for a given rate and depth;
//! - the peaks are closed-form in depth D and rate f (1/min); with h = T/2 = 30/f seconds:
//!
//! | peak | value | D = 53 mm, f = 102/min |
//! | --- | --- | --- |
//! | velocity | (35/16) D/h = 2.1875 D f/30 | 0.394 m/s |
//! | acceleration | (84√5/25) D/h² ≈ 7.5132 D (f/30)² | 4.60 m/s² |
//! | jerk | (105/2) D/h³ = 52.5 D (f/30)³ | 109 m/s³ |
//!
//! (s′ = 140u³(1−u)³ peaks at u = ½; s″ = 420u²(1−u)²(1−2u) peaks at u = (5 ∓ √5)/10 where
//! u(1−u) = 1/5; s‴ = 840u(1−u)(5u² − 5u + 1) peaks in magnitude at u = ½.)
//! A jerk-limited S-curve (piecewise-constant jerk) can trade a somewhat lower peak
//! acceleration for a discontinuous jerk, and needs its phase times solved for each (D, f);
//! the septic profile is one closed-form expression with closed-form peaks.

use nalgebra::{Matrix4, Vector3, Vector4};

/// Peak of s′: v_peak = this · D / h.
pub const PEAK_VELOCITY_FACTOR: f64 = 35.0 / 16.0;
/// Peak of |s″| = 84√5/25: a_peak = this · D / h².
pub const PEAK_ACCELERATION_FACTOR: f64 = 7.513_188_404_399_293;
/// Peak of |s‴| = 105/2: j_peak = this · D / h³.
pub const PEAK_JERK_FACTOR: f64 = 52.5;

/// s(u) and its first three derivatives with respect to u; u is clamped to [0, 1] (flat outside).
pub fn smoothstep7(u: f64) -> [f64; 4] {
    if u <= 0.0 {
        return [0.0, 0.0, 0.0, 0.0];
    }
    if u >= 1.0 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let w = 1.0 - u;
    let s = u.powi(4) * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)));
    let ds = 140.0 * (u * w).powi(3);
    let dds = 420.0 * (u * w).powi(2) * (1.0 - 2.0 * u);
    let ddds = 840.0 * u * w * (5.0 * u * u - 5.0 * u + 1.0);
    [s, ds, dds, ddds]
}

/// Peak |velocity| (m/s) of a stroke of depth `depth` (m) at `rate_per_min` strokes per minute.
pub fn peak_velocity(depth: f64, rate_per_min: f64) -> f64 {
    PEAK_VELOCITY_FACTOR * depth / half_period(rate_per_min)
}

/// Peak |acceleration| (m/s²) of a stroke.
pub fn peak_acceleration(depth: f64, rate_per_min: f64) -> f64 {
    PEAK_ACCELERATION_FACTOR * depth / half_period(rate_per_min).powi(2)
}

/// Peak |jerk| (m/s³) of a stroke.
pub fn peak_jerk(depth: f64, rate_per_min: f64) -> f64 {
    PEAK_JERK_FACTOR * depth / half_period(rate_per_min).powi(3)
}

/// h = T/2 = 30/f seconds: the duration of a compression (and of a recoil).
pub fn half_period(rate_per_min: f64) -> f64 {
    30.0 / rate_per_min
}

pub use cpr_model::motion::MotionSample;

/// Limits of a point-to-point move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveLimits {
    /// m/s
    pub speed: f64,
    /// m/s²
    pub acceleration: f64,
    /// m/s³
    pub jerk: f64,
    /// Shortest move (s).
    pub min_duration: f64,
}

impl Default for MoveLimits {
    /// Gentle repositioning: 20 mm/s, 0.2 m/s², 5 m/s³, at least 0.5 s.
    fn default() -> Self {
        MoveLimits {
            speed: 0.02,
            acceleration: 0.2,
            jerk: 5.0,
            min_duration: 0.5,
        }
    }
}

impl MoveLimits {
    /// Duration of a rest-to-rest septic move over `distance` that respects the limits.
    pub fn rest_to_rest_duration(&self, distance: f64) -> f64 {
        let d = distance.abs();
        self.min_duration
            .max(PEAK_VELOCITY_FACTOR * d / self.speed)
            .max((PEAK_ACCELERATION_FACTOR * d / self.acceleration).sqrt())
            .max((PEAK_JERK_FACTOR * d / self.jerk).cbrt())
    }
}

/// A 7th-order Hermite polynomial on [0, T] matching position, velocity, acceleration and
/// jerk at both ends (one axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hermite7 {
    /// Coefficients in normalised time u = t/T: x(u) = Σ c_k u^k.
    c: [f64; 8],
    duration: f64,
}

impl Hermite7 {
    /// `start` and `end` are [p, v, a, j]; `duration` > 0.
    pub fn new(start: [f64; 4], end: [f64; 4], duration: f64) -> Self {
        let t = duration;
        let c0 = start[0];
        let c1 = start[1] * t;
        let c2 = start[2] * t * t / 2.0;
        let c3 = start[3] * t * t * t / 6.0;
        // Conditions at u = 1 on x, x', x'', x''' for the coefficients c4..c7.
        let m = Matrix4::new(
            1.0, 1.0, 1.0, 1.0, //
            4.0, 5.0, 6.0, 7.0, //
            12.0, 20.0, 30.0, 42.0, //
            24.0, 60.0, 120.0, 210.0,
        );
        let rhs = Vector4::new(
            end[0] - (c0 + c1 + c2 + c3),
            end[1] * t - (c1 + 2.0 * c2 + 3.0 * c3),
            end[2] * t * t - (2.0 * c2 + 6.0 * c3),
            end[3] * t * t * t - 6.0 * c3,
        );
        let high = m.lu().solve(&rhs).unwrap_or_else(Vector4::zeros);
        Hermite7 {
            c: [c0, c1, c2, c3, high[0], high[1], high[2], high[3]],
            duration: t,
        }
    }

    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// [p, v, a, j] at time t ∈ [0, T] (clamped).
    pub fn eval(&self, t: f64) -> [f64; 4] {
        let tt = self.duration;
        let u = (t / tt).clamp(0.0, 1.0);
        let c = &self.c;
        // Horner's scheme for x(u) and its first three derivatives in u.
        let mut out = [0.0; 4];
        for (order, slot) in out.iter_mut().enumerate() {
            let mut acc = 0.0;
            for k in (order..8).rev() {
                let falling: f64 = (0..order).map(|i| (k - i) as f64).product();
                acc = acc * u + c[k] * falling;
            }
            *slot = acc;
        }
        [
            out[0],
            out[1] / tt,
            out[2] / (tt * tt),
            out[3] / (tt * tt * tt),
        ]
    }
}

/// A smooth 3-D move from one motion state to another over a common duration, starting at
/// time `t0` (each axis a [`Hermite7`]); rest-to-rest moves stay on the straight segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    axes: [Hermite7; 3],
    t0: f64,
    end: MotionSample,
}

impl Move {
    /// From `from` (at t0) to `to` (at t0 + duration).
    pub fn between(from: &MotionSample, to: &MotionSample, t0: f64, duration: f64) -> Self {
        let state = |s: &MotionSample, i: usize| {
            [s.position[i], s.velocity[i], s.acceleration[i], s.jerk[i]]
        };
        let axes = [0, 1, 2].map(|i| Hermite7::new(state(from, i), state(to, i), duration));
        Move { axes, t0, end: *to }
    }

    /// Rest-to-rest from `from` to `to` with a duration that respects `limits`.
    pub fn rest_to_rest(
        from: Vector3<f64>,
        to: Vector3<f64>,
        t0: f64,
        limits: &MoveLimits,
    ) -> Self {
        let duration = limits.rest_to_rest_duration((to - from).norm());
        Move::between(
            &MotionSample::at_rest(from),
            &MotionSample::at_rest(to),
            t0,
            duration,
        )
    }

    pub fn start_time(&self) -> f64 {
        self.t0
    }

    pub fn end_time(&self) -> f64 {
        self.t0 + self.axes[0].duration()
    }

    pub fn is_done(&self, t: f64) -> bool {
        t >= self.end_time()
    }

    /// The target state.
    pub fn end(&self) -> MotionSample {
        self.end
    }

    /// The motion at t (held at the ends).
    pub fn sample(&self, t: f64) -> MotionSample {
        if t >= self.end_time() {
            return self.end;
        }
        let e = self.axes.map(|a| a.eval(t - self.t0));
        MotionSample {
            position: Vector3::new(e[0][0], e[1][0], e[2][0]),
            velocity: Vector3::new(e[0][1], e[1][1], e[2][1]),
            acceleration: Vector3::new(e[0][2], e[1][2], e[2][2]),
            jerk: Vector3::new(e[0][3], e[1][3], e[2][3]),
        }
    }
}
