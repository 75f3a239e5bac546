//! Strokes from measured platform heights: detection, depth and period by
//! [`cpr_cores::trajectory::measure::StrokeMeter`] (the same meter the trajectory node
//! reports its status with), plus the timing the report needs (onset, half-depth width,
//! recoil) from the samples since the previous stroke (a bounded buffer).

use cpr_cores::trajectory::measure::StrokeMeter;

/// Level below the start at which the meter sees a stroke begin (m); the meter's default.
pub const ONSET_BELOW_START: f64 = 0.010;
/// At most this many samples are buffered between strokes (a long pause drops older ones,
/// keeping their highest z).
const BUFFER_CAP: usize = 30_000;

/// One measured compression.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    /// Time the platform passed 10 mm below the start going down (s since bag start).
    pub onset: f64,
    /// Time of the deepest sample (s).
    pub bottom: f64,
    /// Time the platform came back up past the onset level (s).
    pub lift: Option<f64>,
    /// start z − min z (m).
    pub depth: f64,
    /// Onset-to-onset interval to the previous stroke when no pause lay between (s).
    pub period: Option<f64>,
    /// Fraction of the period spent below half the stroke's depth (0.5 for a profile
    /// symmetric in time, as the septic stroke of the trajectory node).
    pub duty_cycle: Option<f64>,
    /// start z − highest z between this stroke's bottom and the next stroke's onset (m);
    /// ≤ 0 is full recoil. `None` until the next stroke of the same session.
    pub recoil_residual: Option<f64>,
    /// Index of the session (start position) the stroke belongs to.
    pub session: usize,
}

/// Strokes of one session (one locked start position).
#[derive(Debug, Clone)]
pub struct StrokeTracker {
    meter: StrokeMeter,
    session: usize,
    buf: Vec<(f64, f64)>,
    dropped_max_z: f64,
    /// Index (in the caller's list) of this session's previous stroke, awaiting its recoil.
    pending_recoil: Option<usize>,
    strokes: u64,
}

impl StrokeTracker {
    pub fn new(start_z: f64, session: usize) -> Self {
        StrokeTracker {
            meter: StrokeMeter::new(start_z),
            session,
            buf: Vec::with_capacity(2048),
            dropped_max_z: f64::NEG_INFINITY,
            pending_recoil: None,
            strokes: 0,
        }
    }

    pub fn start_z(&self) -> f64 {
        self.meter.start_z()
    }

    pub fn strokes(&self) -> u64 {
        self.strokes
    }

    /// Feeds a sample; a finished stroke is appended to `out` (and the previous stroke's
    /// recoil filled in).
    pub fn update(&mut self, t: f64, z: f64, out: &mut Vec<Stroke>) {
        if !(t.is_finite() && z.is_finite()) {
            return;
        }
        if self.buf.len() >= BUFFER_CAP {
            let half = BUFFER_CAP / 2;
            let m = self.buf[..half]
                .iter()
                .map(|s| s.1)
                .fold(f64::NEG_INFINITY, f64::max);
            self.dropped_max_z = self.dropped_max_z.max(m);
            self.buf.drain(..half);
        }
        self.buf.push((t, z));
        let Some(m) = self.meter.update(t, z) else {
            return;
        };
        let start = self.meter.start_z();
        let onset_level = start - ONSET_BELOW_START;
        // The onset: the last downward crossing of the onset level before the bottom.
        let (imin, _) = self
            .buf
            .iter()
            .enumerate()
            .fold((0, f64::INFINITY), |(bi, bz), (i, s)| {
                if s.1 < bz {
                    (i, s.1)
                } else {
                    (bi, bz)
                }
            });
        let mut ion = 0;
        for i in (1..=imin).rev() {
            if self.buf[i - 1].1 >= onset_level && self.buf[i].1 < onset_level {
                ion = i;
                break;
            }
        }
        let onset = if ion > 0 {
            cross(self.buf[ion - 1], self.buf[ion], onset_level)
        } else {
            self.buf[0].0
        };
        // Recoil of the previous stroke: the highest point before this onset.
        let before_max = self.buf[..ion.max(1)]
            .iter()
            .map(|s| s.1)
            .fold(self.dropped_max_z, f64::max);
        if let Some(prev) = self.pending_recoil.take() {
            if let Some(p) = out.get_mut(prev) {
                p.recoil_residual = Some(start - before_max);
            }
        }
        // Half-depth width.
        let half = start - m.depth / 2.0;
        let down = (1..=imin)
            .rev()
            .find(|&i| self.buf[i - 1].1 >= half && self.buf[i].1 < half)
            .map(|i| cross(self.buf[i - 1], self.buf[i], half));
        let up = (imin + 1..self.buf.len())
            .find(|&i| self.buf[i - 1].1 <= half && self.buf[i].1 > half)
            .map(|i| cross(self.buf[i - 1], self.buf[i], half));
        let lift = (imin + 1..self.buf.len())
            .find(|&i| self.buf[i - 1].1 <= onset_level && self.buf[i].1 > onset_level)
            .map(|i| cross(self.buf[i - 1], self.buf[i], onset_level));
        let duty_cycle = match (down, up, m.period) {
            (Some(d), Some(u), Some(p)) if p > 0.0 => Some((u - d) / p),
            _ => None,
        };
        out.push(Stroke {
            onset,
            bottom: self.buf[imin].0,
            lift,
            depth: m.depth,
            period: m.period,
            duty_cycle,
            recoil_residual: None,
            session: self.session,
        });
        self.pending_recoil = Some(out.len() - 1);
        self.strokes += 1;
        let last = *self.buf.last().expect("just pushed");
        self.buf.clear();
        self.buf.push(last);
        self.dropped_max_z = f64::NEG_INFINITY;
    }

    /// Ends the session: the last stroke's recoil from the samples seen after it.
    pub fn finish(&mut self, out: &mut [Stroke]) {
        if let Some(prev) = self.pending_recoil.take() {
            let m = self
                .buf
                .iter()
                .map(|s| s.1)
                .fold(self.dropped_max_z, f64::max);
            // Only when the platform came back up past the meter's end level at least.
            if m.is_finite() && m > self.meter.start_z() - ONSET_BELOW_START {
                if let Some(p) = out.get_mut(prev) {
                    p.recoil_residual = Some(self.meter.start_z() - m);
                }
            }
        }
    }
}

/// Time at which the segment a → b crosses `level` (linear).
fn cross(a: (f64, f64), b: (f64, f64), level: f64) -> f64 {
    if (b.1 - a.1).abs() > 0.0 {
        a.0 + (b.0 - a.0) * (level - a.1) / (b.1 - a.1)
    } else {
        b.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpr_cores::trajectory::compression::{
        CompressionMode, CompressionPlan, CompressionSettings,
    };
    use nalgebra::Vector3;

    #[test]
    fn septic_strokes_have_set_depth_rate_duty_and_full_recoil() {
        let start = Vector3::new(0.0, 0.0, -0.128);
        let settings = CompressionSettings {
            rate_per_min: 110.0,
            depth: 0.055,
            mode: CompressionMode::Continuous,
            ventilation_pause: 3.0,
        };
        let mut plan = CompressionPlan::new(start, settings, 1.0);
        let mut tracker = StrokeTracker::new(start.z, 0);
        let mut out = Vec::new();
        let mut t = 0.0;
        while t < 20.0 {
            let z = if t < 1.0 {
                start.z
            } else {
                plan.sample(t).motion.position.z
            };
            tracker.update(t, z, &mut out);
            t += 0.001;
        }
        tracker.finish(&mut out);
        // 19 s at 110 /min = 34.8 strokes: 34 completed.
        assert_eq!(out.len(), 34, "{}", out.len());
        for s in &out {
            assert!((s.depth - 0.055).abs() < 1e-5, "{}", s.depth);
        }
        for s in &out[1..] {
            assert!((60.0 / s.period.unwrap() - 110.0).abs() < 0.05);
            assert!((s.duty_cycle.unwrap() - 0.5).abs() < 0.01);
        }
        for s in &out[..out.len() - 1] {
            assert!(s.recoil_residual.unwrap().abs() < 1e-6);
        }
        // Onsets are one period apart, the first after the plan's start; the stroke is
        // symmetric, so the onset lags the start as much as the lift leads the end.
        let period = 60.0 / 110.0;
        for (k, s) in out.iter().enumerate() {
            let start = 1.0 + k as f64 * period;
            let lag = s.onset - start;
            assert!(lag > 0.0 && lag < period / 2.0);
            assert!((start + period - s.lift.unwrap() - lag).abs() < 1e-5);
        }
    }

    #[test]
    fn incomplete_recoil_is_measured() {
        // Strokes that come back only to 4 mm below the start (leaning).
        let start = -0.128;
        let mut tracker = StrokeTracker::new(start, 0);
        let mut out = Vec::new();
        for i in 0..6000 {
            let t = i as f64 * 0.001;
            let phase = (t / 0.6).fract();
            let depth = 0.004 + 0.048 * 0.5 * (1.0 - (2.0 * std::f64::consts::PI * phase).cos());
            tracker.update(t, start - depth, &mut out);
        }
        assert!(out.len() >= 8);
        for s in &out[..out.len() - 1] {
            assert!((s.recoil_residual.unwrap() - 0.004).abs() < 1e-5);
            assert!((s.depth - 0.052).abs() < 1e-5);
        }
    }
}
