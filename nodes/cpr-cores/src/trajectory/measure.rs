//! What the platform actually did, from measured positions (FK of the measured joints), and
//! the pieces of the automatic start: contact detection and a smooth descent.

use super::profile::MotionSample;
use nalgebra::Vector3;

/// One measured compression.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeMeasurement {
    /// start z − min z during the stroke (m).
    pub depth: f64,
    /// Time between this stroke's and the previous stroke's start (s), if both were seen
    /// and no pause lay between them.
    pub period: Option<f64>,
}

/// Detects strokes in measured platform heights and measures their depth and rate.
///
/// A stroke starts when z falls below `start_z − down` and ends when it rises above
/// `start_z − up` (hysteresis, `up` < `down`); crossing times are interpolated between
/// samples. Intervals longer than `max_period` (a pause in between) give no rate.
#[derive(Debug, Clone, PartialEq)]
pub struct StrokeMeter {
    start_z: f64,
    down: f64,
    up: f64,
    max_period: f64,
    previous: Option<(f64, f64)>,
    in_stroke: bool,
    min_z: f64,
    last_start: Option<f64>,
    last: Option<StrokeMeasurement>,
    last_period: Option<f64>,
    count: u64,
}

impl StrokeMeter {
    /// Defaults: stroke detected 10 mm below the start, ended 5 mm below it, rates from
    /// intervals up to 0.75 s (80 /min; longer ones span a pause).
    pub fn new(start_z: f64) -> Self {
        StrokeMeter {
            start_z,
            down: 0.010,
            up: 0.005,
            max_period: 0.75,
            previous: None,
            in_stroke: false,
            min_z: f64::INFINITY,
            last_start: None,
            last: None,
            last_period: None,
            count: 0,
        }
    }

    pub fn start_z(&self) -> f64 {
        self.start_z
    }

    /// Feeds one measured height; returns the stroke that just ended, if any.
    pub fn update(&mut self, t: f64, z: f64) -> Option<StrokeMeasurement> {
        if !(t.is_finite() && z.is_finite()) {
            return None;
        }
        let crossing = |level: f64, prev: Option<(f64, f64)>| match prev {
            Some((t0, z0)) if (z - z0).abs() > 0.0 => t0 + (t - t0) * (level - z0) / (z - z0),
            _ => t,
        };
        let mut ended = None;
        if !self.in_stroke {
            let level = self.start_z - self.down;
            if z < level {
                let ts = crossing(level, self.previous);
                self.in_stroke = true;
                self.min_z = z;
                let period = self.last_start.map(|t0| ts - t0);
                self.last_period = period.filter(|p| *p > 0.0 && *p <= self.max_period);
                self.last_start = Some(ts);
            }
        } else {
            self.min_z = self.min_z.min(z);
            if z > self.start_z - self.up {
                self.in_stroke = false;
                self.count += 1;
                let m = StrokeMeasurement {
                    depth: self.start_z - self.min_z,
                    period: self.last_period,
                };
                self.last = Some(m);
                ended = Some(m);
            }
        }
        self.previous = Some((t, z));
        ended
    }

    /// The last complete stroke.
    pub fn last(&self) -> Option<StrokeMeasurement> {
        self.last
    }

    /// Strokes seen.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Measured rate (1/min) from the last valid stroke interval.
    pub fn rate_per_min(&self) -> Option<f64> {
        self.last
            .and_then(|m| m.period)
            .or(self.last_period)
            .map(|p| 60.0 / p)
    }
}

/// Contact: the upward force on the platform above `threshold` (N) for at least `hold` s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactDetector {
    pub threshold: f64,
    pub hold: f64,
    since: Option<f64>,
}

impl ContactDetector {
    pub fn new(threshold: f64, hold: f64) -> Self {
        ContactDetector {
            threshold,
            hold,
            since: None,
        }
    }

    /// Feeds a force estimate (N, +z up); true once contact is established.
    pub fn update(&mut self, t: f64, force_z: f64) -> bool {
        if force_z.is_finite() && force_z > self.threshold {
            let since = *self.since.get_or_insert(t);
            t - since >= self.hold - 1e-9
        } else {
            self.since = None;
            false
        }
    }

    pub fn reset(&mut self) {
        self.since = None;
    }
}

/// Quintic smoothstep and its derivatives and integral.
fn s5(u: f64) -> [f64; 4] {
    let u = u.clamp(0.0, 1.0);
    [
        u * u * u * (10.0 + u * (-15.0 + 6.0 * u)),
        30.0 * u * u * (1.0 - u) * (1.0 - u),
        60.0 * u * (1.0 - u) * (1.0 - 2.0 * u),
        u.powi(4) * (2.5 + u * (-3.0 + u)),
    ]
}

/// A straight-down search for the chest at constant speed, with smooth (quintic-velocity,
/// hence jerk-continuous) speed-up and stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Descent {
    from: Vector3<f64>,
    speed: f64,
    t0: f64,
    ramp: f64,
    stop: Option<f64>,
}

impl Descent {
    /// Speed-up and stop ramps (s).
    pub const RAMP: f64 = 0.2;

    /// Descends from rest at `from` at `speed` m/s, starting at `t0`.
    pub fn new(from: Vector3<f64>, speed: f64, t0: f64) -> Self {
        Descent {
            from,
            speed: speed.abs(),
            t0,
            ramp: Self::RAMP,
            stop: None,
        }
    }

    /// Distance travelled and speed, acceleration, jerk (downwards positive) at t, ignoring the stop.
    fn travel(&self, t: f64) -> [f64; 4] {
        let dt = (t - self.t0).max(0.0);
        let (v, r) = (self.speed, self.ramp);
        if dt < r {
            let [s, ds, dds, integral] = s5(dt / r);
            [v * r * integral, v * s, v * ds / r, v * dds / (r * r)]
        } else {
            [v * r * s5(1.0)[3] + v * (dt - r), v, 0.0, 0.0]
        }
    }

    /// Begins the smooth stop at t (after the speed-up if it is still running).
    pub fn stop(&mut self, t: f64) {
        if self.stop.is_none() {
            self.stop = Some(t.max(self.t0 + self.ramp));
        }
    }

    /// Distance still travelled after a stop begins.
    pub fn stopping_distance(&self) -> f64 {
        self.speed * self.ramp / 2.0
    }

    pub fn is_stopping(&self) -> bool {
        self.stop.is_some()
    }

    /// True once stopped.
    pub fn is_stopped(&self, t: f64) -> bool {
        self.stop.is_some_and(|ts| t >= ts + self.ramp)
    }

    /// The motion at t.
    pub fn sample(&self, t: f64) -> MotionSample {
        let [d, v, a, j] = match self.stop {
            Some(ts) if t > ts => {
                let [d0, ..] = self.travel(ts);
                let (sp, r) = (self.speed, self.ramp);
                let [s, ds, dds, integral] = s5((t - ts) / r);
                let u = ((t - ts) / r).min(1.0);
                [
                    d0 + sp * r * (u - integral),
                    sp * (1.0 - s),
                    -sp * ds / r,
                    -sp * dds / (r * r),
                ]
            }
            _ => self.travel(t),
        };
        let down = -Vector3::z();
        MotionSample {
            position: self.from + d * down,
            velocity: v * down,
            acceleration: a * down,
            jerk: j * down,
        }
    }
}
