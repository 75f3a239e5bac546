//! The chest probe: before the first stroke of a CPR session, a slow press below the locked
//! start position and back, which measures the chest and decides whether the set depth is
//! within the robot's limits — the size check of a mechanical CPR device, done by force.
//!
//! The press descends at constant speed (a [`Descent`] with its smooth speed-up and stop),
//! then returns to the start position. While it moves at its constant speed, the contact
//! force (controller_state.external_force.z) is fitted against the depth x below the start
//! position by least squares, F(x) = c₀ + c₁ x + c₂ x² ([`ChestFit`]): Tsitlik's βD + γD²
//! shifted to the start position (where the chest already carries the contact force). At
//! constant speed the friction of the drive train and the chest's damping (which grows with
//! depth, Gruben) add a constant and a term linear in x, both upward while pressing down,
//! so the fit errs high; a press whose speed varied would confound the chest's curvature with
//! them (over 18 mm the curvature γx² is about as large as the friction). A negative c₂
//! (noise, or a chest that is not quadratic) is not trusted for extrapolation: the fit is
//! made again with c₂ = 0.
//!
//! The force a stroke to depth d needs is `force_margin ·` the fit's largest F along the
//! stroke ([`ChestFit::stroke_peak`]): the margin covers what the fit leaves out (the
//! chest's damping at the stroke's speed near the bottom, the platform's inertia, a chest
//! stiffer deeper than the press reached). A depth is within the limits when that force is
//! at most `max_force` (the supervisor's force limit) and the screw torques that hold it
//! statically at d (eq 23 at rest, [`cpr_model::dynamics::static_torque`]) are at most
//! `torque_limit`. The verdict:
//! - the set depth is within the limits → compress at it;
//! - it is not, but a depth inside the guideline range ([`DEPTH_RANGE_M`]) is → compress at
//!   the deepest such depth (rounded down to 0.1 mm) and say so;
//! - no guideline depth is → refuse, naming the force the set depth needs and the depth the
//!   robot can deliver.

use super::measure::Descent;
use super::profile::{MotionSample, Move};
use crate::vocabulary::DEPTH_RANGE_M;
use cpr_model::dynamics::static_torque;
use cpr_model::RobotModel;
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// The least-squares fit F(x) = c₀ + c₁ x + c₂ x² of force against depth, as running sums
/// (no storage of samples).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChestFit {
    /// Σ xᵏ, k = 0..4.
    x_powers: [f64; 5],
    /// Σ xᵏ F, k = 0..2.
    xf: [f64; 3],
}

impl ChestFit {
    pub fn add(&mut self, depth: f64, force: f64) {
        if !(depth.is_finite() && force.is_finite()) {
            return;
        }
        let mut p = 1.0;
        for k in 0..5 {
            self.x_powers[k] += p;
            if k < 3 {
                self.xf[k] += p * force;
            }
            p *= depth;
        }
    }

    pub fn samples(&self) -> usize {
        self.x_powers[0] as usize
    }

    /// (c₀, c₁, c₂); c₂ = 0 when the quadratic fit curves down (see the module doc). `None`
    /// with fewer than 20 samples or depths that do not spread.
    pub fn coefficients(&self) -> Option<[f64; 3]> {
        let s = &self.x_powers;
        if self.samples() < 20 {
            return None;
        }
        let quadratic = Matrix3::new(s[0], s[1], s[2], s[1], s[2], s[3], s[2], s[3], s[4])
            .cholesky()
            .map(|c| c.solve(&Vector3::new(self.xf[0], self.xf[1], self.xf[2])));
        match quadratic {
            Some(c) if c[2] >= 0.0 && c.iter().all(|v| v.is_finite()) => Some([c[0], c[1], c[2]]),
            _ => {
                let c = Matrix2::new(s[0], s[1], s[1], s[2])
                    .cholesky()?
                    .solve(&Vector2::new(self.xf[0], self.xf[1]));
                c.iter().all(|v| v.is_finite()).then_some([c[0], c[1], 0.0])
            }
        }
    }

    /// F(x) of the fit (N).
    pub fn predict(&self, depth: f64) -> Option<f64> {
        self.coefficients()
            .map(|c| c[0] + depth * (c[1] + depth * c[2]))
    }

    /// The largest force of the fit over a stroke to `depth` (m), the depths 0 to `depth`
    /// it passes (N): at one of the two ends, since the fit is never concave (c₂ ≥ 0).
    pub fn stroke_peak(&self, depth: f64) -> Option<f64> {
        let [c0, c1, c2] = self.coefficients()?;
        Some(c0.max(c0 + depth * (c1 + depth * c2)))
    }
}

/// The limits a stroke must stay within.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeLimits {
    /// The largest contact force (N): the supervisor's `max_force`.
    pub max_force: f64,
    /// The largest screw torque (N·m): the controller's and the bridge's `torque_limit`.
    pub torque_limit: f64,
    /// A stroke needs this many times the static force of the fit.
    pub force_margin: f64,
}

/// What the probe decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ProbeVerdict {
    /// The set depth is within the limits; `force` is what it needs (N, with the margin).
    Full { force: f64 },
    /// Compress at `depth` (m) instead of the set depth, which needs `needed` (N) and
    /// `needed_torque` (N·m on the most loaded screw).
    Reduced {
        depth: f64,
        needed: f64,
        needed_torque: f64,
        force: f64,
    },
    /// No guideline depth is within the limits: the set depth needs `needed` (N) and
    /// `needed_torque` (N·m); the robot can deliver `deliverable` (m).
    Refused {
        needed: f64,
        needed_torque: f64,
        deliverable: f64,
    },
    /// Too few force measurements during the press to predict anything.
    NoMeasurement,
}

impl ProbeVerdict {
    /// The log line of the verdict for a set depth `set_depth` (m).
    pub fn describe(&self, set_depth: f64, limits: &ProbeLimits) -> String {
        let mm = |d: f64| d * 1e3;
        match *self {
            ProbeVerdict::Full { force } => format!(
                "chest probe: {:.1} mm needs about {force:.0} N (limit {:.0} N): compressing at the set depth",
                mm(set_depth),
                limits.max_force
            ),
            ProbeVerdict::Reduced {
                depth,
                needed,
                needed_torque,
                force,
            } => format!(
                "chest probe: {:.1} mm would need about {needed:.0} N and {needed_torque:.2} N·m per screw, beyond the robot's limits ({:.0} N, {} N·m): \
                 reducing the depth to {:.1} mm (about {force:.0} N)",
                mm(set_depth),
                limits.max_force,
                limits.torque_limit,
                mm(depth)
            ),
            ProbeVerdict::Refused {
                needed,
                needed_torque,
                deliverable,
            } => format!(
                "chest probe: {:.1} mm would need about {needed:.0} N and {needed_torque:.2} N·m per screw, beyond the robot's limits ({:.0} N, {} N·m); \
                 it can deliver {:.1} mm, below the guidelines' {:.0} mm: compressions refused",
                mm(set_depth),
                limits.max_force,
                limits.torque_limit,
                mm(deliverable),
                mm(DEPTH_RANGE_M.0)
            ),
            ProbeVerdict::NoMeasurement => {
                "chest probe: no force measurement during the press (is controller_state arriving?): compressions refused"
                    .to_string()
            }
        }
    }
}

/// The force (N, with the margin) and screw torque (N·m) a stroke to `depth` below `start`
/// needs, if they are within `limits`; Err(both) when they are not.
fn within_limits(
    model: &RobotModel,
    start: &Vector3<f64>,
    fit: &ChestFit,
    limits: &ProbeLimits,
    depth: f64,
) -> Result<(f64, f64), (f64, f64)> {
    let peak = fit.stroke_peak(depth).unwrap_or(f64::INFINITY);
    let force = limits.force_margin * peak.max(0.0);
    let bottom = start - Vector3::new(0.0, 0.0, depth);
    let torque = static_torque(model, &bottom, &Vector3::new(0.0, 0.0, force))
        .map_or(f64::INFINITY, |tau| tau.amax());
    if force <= limits.max_force && torque <= limits.torque_limit {
        Ok((force, torque))
    } else {
        Err((force, torque))
    }
}

/// The verdict for compressing to `set_depth` (m) below `start` with the chest `fit`.
pub fn judge(
    model: &RobotModel,
    start: &Vector3<f64>,
    fit: &ChestFit,
    set_depth: f64,
    limits: &ProbeLimits,
) -> ProbeVerdict {
    if fit.coefficients().is_none() {
        return ProbeVerdict::NoMeasurement;
    }
    let ok = |d: f64| within_limits(model, start, fit, limits, d);
    let (needed, needed_torque) = match ok(set_depth) {
        Ok((force, _)) => return ProbeVerdict::Full { force },
        Err(need) => need,
    };
    // The deepest depth within the limits: force and torque grow with depth.
    let (mut within, mut beyond) = (0.0, set_depth);
    for _ in 0..40 {
        let mid = 0.5 * (within + beyond);
        if ok(mid).is_ok() {
            within = mid;
        } else {
            beyond = mid;
        }
    }
    let deliverable = (within * 1e4).floor() / 1e4;
    if deliverable >= DEPTH_RANGE_M.0 - 1e-12 {
        let depth = deliverable.max(DEPTH_RANGE_M.0);
        let force = ok(depth).map_or(f64::NAN, |(force, _)| force);
        ProbeVerdict::Reduced {
            depth,
            needed,
            needed_torque,
            force,
        }
    } else {
        ProbeVerdict::Refused {
            needed,
            needed_torque,
            deliverable,
        }
    }
}

/// Samples of the press enter the fit only while it moves at this fraction of its speed or
/// more (its constant-speed part; see the module doc) ...
pub const FIT_MIN_SPEED: f64 = 0.98;
/// ... and once it is this fraction of its depth below the start position: the start may be
/// a little above the chest's surface (friction in the force estimate can reach the contact
/// threshold early), and the fit's parabola does not bend at the surface.
pub const FIT_MIN_DEPTH: f64 = 0.25;

/// The press: down `depth` below the start position at `speed` and back in `depth / speed`
/// seconds (rest to rest), collecting the fit on the way down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChestProbe {
    start: Vector3<f64>,
    depth: f64,
    speed: f64,
    down: Descent,
    up: Move,
    fit: ChestFit,
}

impl ChestProbe {
    pub fn new(start: Vector3<f64>, depth: f64, speed: f64, t: f64) -> Self {
        let mut down = Descent::new(start, speed, t);
        // A descent travels speed × (stop time − start) in all: stopped exactly at `depth`.
        let stop = t + depth / speed;
        down.stop(stop);
        let bottom = start - Vector3::new(0.0, 0.0, depth);
        let up = Move::between(
            &MotionSample::at_rest(bottom),
            &MotionSample::at_rest(start),
            stop + Descent::RAMP,
            depth / speed,
        );
        ChestProbe {
            start,
            depth,
            speed,
            down,
            up,
            fit: ChestFit::default(),
        }
    }

    pub fn start(&self) -> Vector3<f64> {
        self.start
    }

    pub fn fit(&self) -> &ChestFit {
        &self.fit
    }

    /// The verdict of this press's fit for compressing to `set_depth` ([`judge`]).
    pub fn verdict(
        &self,
        model: &RobotModel,
        set_depth: f64,
        limits: &ProbeLimits,
    ) -> ProbeVerdict {
        judge(model, &self.start, &self.fit, set_depth, limits)
    }

    pub fn sample(&self, t: f64) -> MotionSample {
        if t < self.up.start_time() {
            self.down.sample(t)
        } else {
            self.up.sample(t)
        }
    }

    /// A force measurement at t with the platform measured at height `z` (m): fitted while
    /// the press goes down at its constant speed.
    pub fn measure(&mut self, t: f64, z: f64, force: f64) {
        if t >= self.up.start_time() {
            return;
        }
        let speed = -self.down.sample(t).velocity.z;
        let depth = self.start.z - z;
        if speed >= FIT_MIN_SPEED * self.speed && depth >= FIT_MIN_DEPTH * self.depth {
            self.fit.add(depth, force);
        }
    }

    /// Back at the start position, at rest.
    pub fn is_done(&self, t: f64) -> bool {
        self.up.is_done(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::profile::smoothstep7;
    use cpr_model::RobotParams;

    fn model() -> RobotModel {
        RobotModel::new(RobotParams::prototype()).unwrap()
    }

    const LIMITS: ProbeLimits = ProbeLimits {
        max_force: 1000.0,
        torque_limit: 0.5,
        force_margin: 1.1,
    };
    /// The press of the node's defaults: 18 mm at 30 mm/s.
    const PRESS: (f64, f64) = (0.018, 0.03);

    /// A chest: Tsitlik's βD + γD² and a damping c (1 + g D) on compression (the simulator's
    /// average: c = 260 N·s/m, g = 20 /m), D below its surface, the start position 0.5 mm
    /// below the surface.
    #[derive(Clone, Copy)]
    struct Chest {
        beta: f64,
        gamma: f64,
    }

    impl Chest {
        const DAMPING: f64 = 260.0;
        const GROWTH: f64 = 20.0;
        const OFFSET: f64 = 0.0005;

        fn force(&self, x: f64, v: f64) -> f64 {
            let d = x + Self::OFFSET;
            self.beta * d
                + self.gamma * d * d
                + Self::DAMPING * (1.0 + Self::GROWTH * d) * v.max(0.0)
        }

        /// The fit of the probe's press over this chest, the platform where the probe says.
        fn probed(&self) -> ChestFit {
            let mut probe = ChestProbe::new(start(), PRESS.0, PRESS.1, 0.0);
            let mut t = 0.0;
            while !probe.is_done(t) {
                let m = probe.sample(t);
                let x = start().z - m.position.z;
                probe.measure(t, m.position.z, self.force(x, -m.velocity.z));
                t += 0.001;
            }
            *probe.fit()
        }

        /// The true peak force of a septic stroke to `depth` at 102 /min.
        fn stroke_peak(&self, depth: f64) -> f64 {
            let h = 30.0 / 102.0;
            (0..=1000)
                .map(|k| {
                    let [s, ds, ..] = smoothstep7(k as f64 / 1000.0);
                    self.force(depth * s, depth * ds / h)
                })
                .fold(0.0, f64::max)
        }
    }

    const AVERAGE: Chest = Chest {
        beta: 5490.0,
        gamma: 108_000.0,
    };

    fn start() -> Vector3<f64> {
        Vector3::new(0.0, 0.0, -0.1285)
    }

    #[test]
    fn the_press_descends_at_constant_speed_to_its_depth_and_returns_to_rest() {
        let probe = ChestProbe::new(start(), PRESS.0, PRESS.1, 1.0);
        let (depth, speed) = PRESS;
        let bottom_at = 1.0 + depth / speed + Descent::RAMP;
        assert!((probe.sample(bottom_at).position.z - (start().z - depth)).abs() < 1e-12);
        assert!((probe.sample(1.0 + 0.5 * depth / speed).velocity.z + speed).abs() < 1e-12);
        let back = bottom_at + depth / speed;
        assert!(!probe.is_done(back - 1e-3));
        assert!(probe.is_done(back));
        assert_eq!(probe.sample(back), MotionSample::at_rest(start()));
    }

    #[test]
    fn only_the_constant_speed_part_of_the_press_below_a_quarter_of_its_depth_is_fitted() {
        let mut probe = ChestProbe::new(start(), PRESS.0, PRESS.1, 0.0);
        let (early, middle, stopping, up) = (0.05, 0.5, 0.75, 1.0);
        for t in [early, middle, stopping, up] {
            let z = probe.sample(t).position.z;
            probe.measure(t, z, 100.0);
        }
        assert_eq!(probe.fit().samples(), 1, "the middle one only");
    }

    #[test]
    fn the_fit_of_a_damped_chest_predicts_the_stroke_peak_within_5_percent_and_the_margin_covers_it(
    ) {
        let fit = AVERAGE.probed();
        assert!(fit.coefficients().unwrap()[2] > 0.0);
        for depth in [0.050, 0.053, 0.060] {
            let (truth, predicted) = (AVERAGE.stroke_peak(depth), fit.stroke_peak(depth).unwrap());
            // Within 5 %: the press's damping (at 30 mm/s) in the fit makes up for most of the
            // stroke's near its bottom; the margin covers the rest.
            assert!(
                predicted >= 0.95 * truth && predicted <= LIMITS.force_margin * truth,
                "{depth}: {predicted} vs {truth}"
            );
            assert!(LIMITS.force_margin * predicted >= truth);
        }
    }

    #[test]
    fn a_fit_that_curves_down_is_not_extrapolated_as_a_parabola() {
        let mut fit = ChestFit::default();
        for k in 0..=100 {
            let x = 0.015 * k as f64 / 100.0;
            fit.add(x, 30.0 + 8000.0 * x - 100_000.0 * x * x);
        }
        let c = fit.coefficients().unwrap();
        assert_eq!(c[2], 0.0);
        let parabola = 30.0 + 8000.0 * 0.053 - 100_000.0 * 0.053 * 0.053;
        assert!(fit.predict(0.053).unwrap() > parabola);
    }

    #[test]
    fn the_average_chest_is_compressed_at_the_set_depth() {
        let fit = AVERAGE.probed();
        match judge(&model(), &start(), &fit, 0.053, &LIMITS) {
            ProbeVerdict::Full { force } => {
                let predicted = LIMITS.force_margin * fit.stroke_peak(0.053).unwrap();
                assert!((force - predicted).abs() < 1e-9, "{force} vs {predicted}");
                assert!(force > AVERAGE.stroke_peak(0.053));
            }
            v => panic!("{v:?}"),
        }
    }

    #[test]
    fn a_chest_slightly_too_stiff_for_the_set_depth_gets_the_deepest_depth_within_the_limits() {
        let chest = Chest {
            beta: 8000.0,
            gamma: 170_000.0,
        };
        let fit = chest.probed();
        let f = |d: f64| LIMITS.force_margin * fit.stroke_peak(d).unwrap();
        assert!(
            f(0.053) > 1000.0 && f(0.050) < 1000.0,
            "{} {}",
            f(0.053),
            f(0.050)
        );
        let verdict = judge(&model(), &start(), &fit, 0.053, &LIMITS);
        let ProbeVerdict::Reduced {
            depth,
            needed,
            force,
            ..
        } = verdict
        else {
            panic!("{verdict:?}")
        };
        assert!((needed - f(0.053)).abs() < 1e-9);
        assert!(force <= 1000.0, "{force}");
        assert!((DEPTH_RANGE_M.0..0.053).contains(&depth), "{depth}");
        // The deepest, to the 0.1 mm it is rounded to.
        assert!(f(depth + 1e-4) > 1000.0 && f(depth) <= 1000.0, "{depth}");
        let line = verdict.describe(0.053, &LIMITS);
        assert!(
            line.contains("53.0 mm") && line.contains(&format!("{:.1} mm", depth * 1e3)),
            "{line}"
        );
    }

    #[test]
    fn a_chest_too_stiff_for_the_guidelines_is_refused_naming_the_force_and_the_depth_it_can_have()
    {
        let chest = Chest {
            beta: 15_000.0,
            gamma: 200_000.0,
        };
        let fit = chest.probed();
        let v = judge(&model(), &start(), &fit, 0.053, &LIMITS);
        let ProbeVerdict::Refused {
            needed,
            deliverable,
            ..
        } = v
        else {
            panic!("{v:?}")
        };
        let f = |d: f64| LIMITS.force_margin * fit.stroke_peak(d).unwrap();
        assert!((needed - f(0.053)).abs() < 1e-9, "{needed}");
        assert!(needed > chest.stroke_peak(0.053));
        assert!(deliverable < DEPTH_RANGE_M.0);
        assert!(
            f(deliverable) <= 1000.0 && f(deliverable + 1e-4) > 1000.0,
            "{deliverable}"
        );
        let line = v.describe(0.053, &LIMITS);
        assert!(
            line.contains(&format!("{needed:.0} N")) && line.contains("refused"),
            "{line}"
        );
    }

    #[test]
    fn the_screw_torque_limit_also_bounds_the_depth() {
        // A force limit that never binds: only the 0.5 N·m of the screws does.
        let limits = ProbeLimits {
            max_force: 1e9,
            ..LIMITS
        };
        let chest = Chest {
            beta: 20_000.0,
            gamma: 400_000.0,
        };
        let fit = chest.probed();
        let v = judge(&model(), &start(), &fit, 0.053, &limits);
        let ProbeVerdict::Refused {
            deliverable,
            needed_torque,
            ..
        } = v
        else {
            panic!("{v:?}")
        };
        assert!(needed_torque > 0.5, "{needed_torque}");
        let torque_at = |d: f64| {
            let f = LIMITS.force_margin * fit.stroke_peak(d).unwrap();
            static_torque(
                &model(),
                &(start() - Vector3::new(0.0, 0.0, d)),
                &Vector3::new(0.0, 0.0, f),
            )
            .unwrap()
            .amax()
        };
        assert!(torque_at(deliverable) <= 0.5 && torque_at(deliverable + 1e-4) > 0.5);
    }

    #[test]
    fn no_force_measurement_refuses() {
        let v = judge(&model(), &start(), &ChestFit::default(), 0.053, &LIMITS);
        assert_eq!(v, ProbeVerdict::NoMeasurement);
    }
}
