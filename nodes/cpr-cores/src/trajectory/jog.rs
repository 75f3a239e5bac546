//! Teleoperation (ADJUST and IDLE): jogging by velocity commands and moving to targets,
//! speed/acceleration/jerk-limited and confined to the usable cylinder (eq 18).

use super::profile::{MotionSample, Move, MoveLimits};
use cpr_model::workspace::UsableCylinder;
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

/// A teleoperation path: one move, or two in a row (the first ends at rest where the second
/// starts). Every path [`plan_to_target`] returns has all its samples in the usable cylinder
/// and within the limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetPath {
    first: Move,
    then: Option<Move>,
}

impl TargetPath {
    /// A path of one move.
    pub fn single(mv: Move) -> Self {
        TargetPath {
            first: mv,
            then: None,
        }
    }

    fn segment_at(&self, t: f64) -> &Move {
        match &self.then {
            Some(then) if t >= self.first.end_time() => then,
            _ => &self.first,
        }
    }

    /// The motion at t (held at the end).
    pub fn sample(&self, t: f64) -> MotionSample {
        self.segment_at(t).sample(t)
    }

    pub fn start_time(&self) -> f64 {
        self.first.start_time()
    }

    pub fn end_time(&self) -> f64 {
        self.then.as_ref().unwrap_or(&self.first).end_time()
    }

    pub fn is_done(&self, t: f64) -> bool {
        t >= self.end_time()
    }

    /// The final state (at rest for every path this module plans).
    pub fn end(&self) -> MotionSample {
        self.then.as_ref().unwrap_or(&self.first).end()
    }

    /// Samples from `from` to the end, `step` apart, the end included.
    pub fn samples_from(&self, from: f64, step: f64) -> impl Iterator<Item = MotionSample> + '_ {
        let span = (self.end_time() - from).max(0.0);
        let n = (span / step).ceil() as usize;
        (0..=n).map(move |k| self.sample((from + k as f64 * step).min(self.end_time())))
    }
}

/// The time step at which planned paths are checked (s): the setpoint period.
pub const CHECK_STEP: f64 = 1e-3;

/// Relative slack on the limits when a planned path is checked (rounding only).
const LIMIT_SLACK: f64 = 1e-6;

/// True when `s` is within the speed, acceleration and jerk limits.
pub fn within_limits(s: &MotionSample, limits: &MoveLimits) -> bool {
    let ok = |value: f64, limit: f64| value <= limit * (1.0 + LIMIT_SLACK) + 1e-12;
    ok(s.velocity.norm(), limits.speed)
        && ok(s.acceleration.norm(), limits.acceleration)
        && ok(s.jerk.norm(), limits.jerk)
}

/// Every sample of `mv` from `from` on is in the cylinder and within the limits.
fn admissible(mv: &Move, from: f64, limits: &MoveLimits, cylinder: &UsableCylinder) -> bool {
    TargetPath::single(*mv)
        .samples_from(from, CHECK_STEP)
        .all(|s| in_cylinder(&s.position, cylinder, 0.0) && within_limits(&s, limits))
}

/// What [`plan_to_target`] decided (a rare, per-target value: its size does not matter).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TargetPlan {
    /// Follow this path (it starts at `t0` from the given state, or continues the current
    /// path first).
    Path(TargetPath),
    /// No admissible path from this motion state: bring the current motion (a jog) to rest
    /// first, then plan from rest.
    StopFirst,
}

/// Plans the teleop move to `target` (clamped into the usable cylinder) from the motion state
/// `from` at `t0`. `current` is the path being followed, if any (its remainder is inside).
///
/// From rest: the straight rest-to-rest septic move, inside because the cylinder is convex
/// (and within the limits by [`MoveLimits::rest_to_rest_duration`]). While moving (a new
/// target mid-move), the first admissible of:
/// 1. a stop (a smooth move to rest from the current state), then the straight move from
///    where it stopped;
/// 2. one smooth move from the current state to rest at the goal;
/// 3. the current path to the end of its segment (every segment ends at rest), then the
///    straight move to the goal;
///
/// and [`TargetPlan::StopFirst`] when none applies (a jog with no current path).
/// "Admissible": every sample at [`CHECK_STEP`] of the new curved move inside the cylinder
/// and within `limits` (the straight moves are by construction). Returns the plan and whether
/// the target was clamped; non-finite targets are refused.
pub fn plan_to_target(
    from: &MotionSample,
    current: Option<&TargetPath>,
    target: &Vector3<f64>,
    t0: f64,
    limits: &MoveLimits,
    cylinder: &UsableCylinder,
) -> Result<(TargetPlan, bool), String> {
    if !target.iter().all(|c| c.is_finite()) {
        return Err("teleop target is NaN or infinite".into());
    }
    let goal = clamp_to_cylinder(target, cylinder);
    let clamped = (goal - target).norm() > 1e-12;
    let rest_to_rest = |start: Vector3<f64>, t: f64| Move::rest_to_rest(start, goal, t, limits);
    if from.is_at_rest() {
        return Ok((
            TargetPlan::Path(TargetPath::single(rest_to_rest(from.position, t0))),
            clamped,
        ));
    }
    let speed = from.velocity.norm();
    // 1. Stop, then go straight. A septic stop over T from speed v at zero acceleration
    // covers exactly vT/2; the terms in a and j place the stop where the Taylor series of the
    // motion would.
    let minimum = (2.0 * speed / limits.acceleration)
        .max((from.acceleration.norm() / limits.jerk) * 4.0)
        .max(0.05);
    for k in [1.0, 1.3, 1.7, 2.2, 3.0, 4.0] {
        let duration = minimum * k;
        let stop_at = from.position
            + from.velocity * (duration / 2.0)
            + from.acceleration * (duration * duration / 12.0)
            + from.jerk * (duration.powi(3) / 120.0);
        if !in_cylinder(&stop_at, cylinder, 0.0) {
            continue;
        }
        let stop = Move::between(from, &MotionSample::at_rest(stop_at), t0, duration);
        if admissible(&stop, t0, limits, cylinder) {
            return Ok((
                TargetPlan::Path(TargetPath {
                    first: stop,
                    then: Some(rest_to_rest(stop_at, t0 + duration)),
                }),
                clamped,
            ));
        }
    }
    // 2. One smooth move to the goal, slower than rest to rest by the time to absorb v.
    let base = limits.rest_to_rest_duration((goal - from.position).norm());
    for k in [2.0, 4.0, 8.0] {
        let mv = Move::between(
            from,
            &MotionSample::at_rest(goal),
            t0,
            base + k * speed / limits.acceleration,
        );
        if admissible(&mv, t0, limits, cylinder) {
            return Ok((TargetPlan::Path(TargetPath::single(mv)), clamped));
        }
    }
    // 3. Finish the current segment (inside: it was planned so), then go straight.
    match current {
        Some(path) if !path.is_done(t0) => {
            let active = *path.segment_at(t0);
            Ok((
                TargetPlan::Path(TargetPath {
                    first: active,
                    then: Some(rest_to_rest(active.end().position, active.end_time())),
                }),
                clamped,
            ))
        }
        _ => Ok((TargetPlan::StopFirst, clamped)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cylinder() -> UsableCylinder {
        let (radius, z_top, z_bottom) = (0.0457, -0.0991, -0.1481);
        UsableCylinder {
            radius,
            height: z_top - z_bottom,
            z_top,
            z_bottom,
            volume: std::f64::consts::PI * radius * radius * (z_top - z_bottom),
        }
    }

    #[test]
    fn from_rest_the_move_is_straight_and_clamped_into_the_cylinder() {
        let c = cylinder();
        let from = MotionSample::at_rest(Vector3::new(0.0, 0.0, -0.12));
        let limits = MoveLimits::default();
        let (plan, clamped) =
            plan_to_target(&from, None, &Vector3::new(1.0, 1.0, 1.0), 0.0, &limits, &c).unwrap();
        assert!(clamped);
        let TargetPlan::Path(path) = plan else {
            panic!("{plan:?}")
        };
        let goal = path.end().position;
        assert!(in_cylinder(&goal, &c, 1e-12));
        // Straight: every sample on the segment from the start to the goal.
        for s in path.samples_from(0.0, CHECK_STEP) {
            let along = (s.position - from.position)
                .cross(&(goal - from.position))
                .norm();
            assert!(along < 1e-12, "{s:?}");
            assert!(within_limits(&s, &limits), "{s:?}");
        }
    }

    #[test]
    fn a_new_target_mid_move_toward_the_bottom_does_not_overshoot_it() {
        // The README's case: heading down to the bottom of the cylinder at full speed, a new
        // target arrives; the path must not dip below z_bottom while braking.
        let c = cylinder();
        let limits = MoveLimits::default();
        let start = MotionSample::at_rest(Vector3::new(0.0, 0.0, -0.12));
        let (TargetPlan::Path(first), _) = plan_to_target(
            &start,
            None,
            &Vector3::new(0.0, 0.0, -0.5),
            0.0,
            &limits,
            &c,
        )
        .unwrap() else {
            panic!()
        };
        for t_new in [0.6, 0.9, 1.1, 1.3, 1.45] {
            let from = first.sample(t_new);
            let (plan, _) = plan_to_target(
                &from,
                Some(&first),
                &Vector3::new(0.2, 0.0, -0.12),
                t_new,
                &limits,
                &c,
            )
            .unwrap();
            let TargetPlan::Path(path) = plan else {
                panic!("{plan:?}")
            };
            for s in path.samples_from(t_new, CHECK_STEP) {
                assert!(in_cylinder(&s.position, &c, 0.0), "at {t_new}: {s:?}");
                assert!(within_limits(&s, &limits), "at {t_new}: {s:?}");
            }
            assert!((path.end().position - Vector3::new(c.radius, 0.0, -0.12)).norm() < 1e-12);
        }
    }
}
