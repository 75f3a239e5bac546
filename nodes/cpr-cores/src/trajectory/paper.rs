//! The paper's test trajectory (eq 33, `cpr_model::eq33`) as the trajectory node runs it,
//! preceded by a smooth approach from wherever the platform is.
//!
//! The approach is a 7th-order Hermite move over [−T_a, 0] (default T_a = 2 s) from rest at
//! the current position to p(0) **with eq 33's velocity, acceleration and jerk at t = 0**, so
//! position through jerk are continuous where eq 33 takes over (p(0) is not a rest point:
//! ṗ(0) = (−0.03π, 0, 0) m/s).
//!
//! Pause and stop do not leave the path: the trajectory's own time τ is slowed down,
//! τ̇ = 1 − s₅(u) over [`PaperTrajectory::SLOWDOWN`] seconds (s₅ the quintic smoothstep), until
//! the platform rests on the path; resume speeds it up the same way. Only the path points of
//! eq 33 are ever commanded, so the feasibility check of one period covers them.

use super::profile::{MotionSample, Move};
pub use cpr_model::eq33::{paper_trajectory, PERIOD};
use nalgebra::Vector3;

/// Quintic smoothstep 10u³ − 15u⁴ + 6u⁵ with derivatives, and its integral from 0.
fn smoothstep5(u: f64) -> (f64, f64, f64, f64) {
    let u = u.clamp(0.0, 1.0);
    let s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
    let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u);
    let dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u);
    let integral = u.powi(4) * (2.5 + u * (-3.0 + u));
    (s, ds, dds, integral)
}

/// Time scaling of the path: τ(t) with τ̇ ∈ [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
enum Warp {
    /// τ = τ0 + (t − t0).
    Running { t0: f64, tau0: f64 },
    /// τ̇ = 1 − s₅((t − t0)/d), then held.
    Slowing { t0: f64, tau0: f64, duration: f64 },
    /// τ̇ = s₅((t − t0)/d), then running.
    Speeding { t0: f64, tau0: f64, duration: f64 },
}

/// Eq 33 with its approach, pause/resume and stop, evaluated at non-decreasing times.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperTrajectory {
    approach: Move,
    warp: Warp,
    stop_requested: bool,
    slowdown_pending: bool,
    resume_pending: bool,
}

impl PaperTrajectory {
    /// Default approach duration (s).
    pub const APPROACH: f64 = 2.0;
    /// Duration of the slow-down to rest (pause, stop) and of the speed-up (resume), s.
    pub const SLOWDOWN: f64 = 0.5;

    /// Approach from rest at `from`, starting at `t_start`; eq 33's t = 0 is at
    /// `t_start + approach`.
    pub fn new(from: Vector3<f64>, t_start: f64, approach: f64) -> Self {
        let approach = approach.max(0.1);
        let target = paper_trajectory(0.0);
        let mv = Move::between(&MotionSample::at_rest(from), &target, t_start, approach);
        PaperTrajectory {
            approach: mv,
            warp: Warp::Running {
                t0: t_start + approach,
                tau0: 0.0,
            },
            stop_requested: false,
            slowdown_pending: false,
            resume_pending: false,
        }
    }

    /// The approach move (for feasibility checks).
    pub fn approach(&self) -> &Move {
        &self.approach
    }

    /// Eq 33 time τ at t, and τ̇, τ̈, τ⃛.
    fn tau(&self, t: f64) -> (f64, f64, f64, f64) {
        match self.warp {
            Warp::Running { t0, tau0 } => (tau0 + (t - t0), 1.0, 0.0, 0.0),
            Warp::Slowing { t0, tau0, duration } => {
                let u = ((t - t0) / duration).clamp(0.0, 1.0);
                let (s, ds, dds, integral) = smoothstep5(u);
                (
                    tau0 + duration * (u - integral),
                    1.0 - s,
                    -ds / duration,
                    -dds / (duration * duration),
                )
            }
            Warp::Speeding { t0, tau0, duration } => {
                let u = (t - t0) / duration;
                if u >= 1.0 {
                    let (_, _, _, integral) = smoothstep5(1.0);
                    return (
                        tau0 + duration * integral + (t - t0 - duration),
                        1.0,
                        0.0,
                        0.0,
                    );
                }
                let (s, ds, dds, integral) = smoothstep5(u.max(0.0));
                (
                    tau0 + duration * integral,
                    s,
                    ds / duration,
                    dds / (duration * duration),
                )
            }
        }
    }

    /// True while the approach runs at t.
    pub fn in_approach(&self, t: f64) -> bool {
        t < self.approach.end_time()
    }

    /// Eq 33's own time at t (negative during the approach).
    pub fn path_time(&self, t: f64) -> f64 {
        if self.in_approach(t) {
            t - self.approach.end_time()
        } else {
            self.tau(t).0
        }
    }

    /// The motion at t (non-decreasing between calls).
    pub fn sample(&mut self, t: f64) -> MotionSample {
        if self.slowdown_pending {
            if let Warp::Speeding { t0, duration, .. } = self.warp {
                if t >= t0 + duration {
                    self.slowdown_pending = false;
                    self.slow_down(t0 + duration);
                }
            }
        }
        if self.resume_pending {
            if let Warp::Slowing { t0, duration, .. } = self.warp {
                if t >= t0 + duration {
                    self.resume_pending = false;
                    self.resume(t0 + duration);
                }
            }
        }
        if self.in_approach(t) {
            return self.approach.sample(t);
        }
        let (tau, d1, d2, d3) = self.tau(t);
        let p = paper_trajectory(tau);
        // Chain rule for p(τ(t)).
        MotionSample {
            position: p.position,
            velocity: p.velocity * d1,
            acceleration: p.acceleration * d1 * d1 + p.velocity * d2,
            jerk: p.jerk * d1 * d1 * d1 + 3.0 * p.acceleration * d1 * d2 + p.velocity * d3,
        }
    }

    /// Slows down to rest on the path from t (pause or stop). During the approach the
    /// slow-down starts where eq 33 takes over; during a speed-up, when it is complete.
    fn slow_down(&mut self, t: f64) {
        let t = t.max(self.approach.end_time());
        if let Warp::Running { .. } | Warp::Speeding { .. } = self.warp {
            let (tau, rate, _, _) = self.tau(t);
            if rate < 1.0 - 1e-12 {
                self.slowdown_pending = true;
                return;
            }
            self.warp = Warp::Slowing {
                t0: t,
                tau0: tau,
                duration: Self::SLOWDOWN,
            };
        }
    }

    /// Pause: slow down to rest on the path.
    pub fn pause(&mut self, t: f64) {
        self.slow_down(t);
    }

    /// Stop: slow down to rest; [`Self::is_at_rest`] tells when the retract can begin.
    pub fn stop(&mut self, t: f64) {
        self.stop_requested = true;
        self.resume_pending = false;
        self.slow_down(t);
    }

    pub fn stop_requested(&self) -> bool {
        self.stop_requested
    }

    /// Resume after a pause: speed up along the path.
    pub fn resume(&mut self, t: f64) {
        self.slowdown_pending = false;
        if let Warp::Slowing { .. } = self.warp {
            let (tau, rate, _, _) = self.tau(t);
            if rate > 1e-12 {
                self.resume_pending = true;
                return;
            }
            self.warp = Warp::Speeding {
                t0: t,
                tau0: tau,
                duration: Self::SLOWDOWN,
            };
        }
    }

    /// True when the slow-down is complete (the platform rests on the path).
    pub fn is_at_rest(&self, t: f64) -> bool {
        match self.warp {
            Warp::Slowing { t0, duration, .. } => t >= t0 + duration,
            _ => false,
        }
    }
}
