//! Chest compressions by current guidelines (ERC/AHA 2021): 100–120 /min, 50–60 mm, 50 %
//! duty cycle, full recoil, continuous or with ventilation pauses (30:2, 15:2).
//!
//! A [`CompressionPlan`] is a sequence of segments, each a stroke (compression half then
//! recoil half of the septic profile of [`crate::trajectory::profile`]), a ventilation pause
//! or a hold at the start position. New settings ([`CompressionPlan::set_settings`]) take
//! effect at the next stroke boundary; a mode change starts a new ventilation cycle there.

use super::profile::{smoothstep7, MotionSample};
use nalgebra::Vector3;

/// Rate, depth, mode and pause of the compressions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressionSettings {
    /// Compressions per minute (100–120).
    pub rate_per_min: f64,
    /// Depth below the start position (m, 0.050–0.060).
    pub depth: f64,
    pub mode: CompressionMode,
    /// Length of the ventilation pause (s, 0–10).
    pub ventilation_pause: f64,
}

pub use crate::vocabulary::{
    CompressionMode, DEPTH_RANGE_M, RATE_RANGE_PER_MIN, VENTILATION_PAUSE_RANGE_S,
};

impl Default for CompressionSettings {
    /// 102 /min (as LUCAS), 53 mm, continuous, 3 s pauses.
    fn default() -> Self {
        CompressionSettings {
            rate_per_min: 102.0,
            depth: 0.053,
            mode: CompressionMode::Continuous,
            ventilation_pause: 3.0,
        }
    }
}

impl CompressionSettings {
    /// Checks the guideline ranges; the message names the field, value and range.
    pub fn validate(&self) -> Result<(), String> {
        let check = |name: &str, v: f64, (lo, hi): (f64, f64), unit: &str| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(format!(
                    "{name} = {v} {unit} is outside [{lo}, {hi}] {unit}"
                ))
            }
        };
        check(
            "rate_per_min",
            self.rate_per_min,
            RATE_RANGE_PER_MIN,
            "1/min",
        )?;
        check("depth", self.depth, DEPTH_RANGE_M, "m")?;
        check(
            "ventilation_pause",
            self.ventilation_pause,
            VENTILATION_PAUSE_RANGE_S,
            "s",
        )
    }

    /// Stroke period T = 60/f (s).
    pub fn period(&self) -> f64 {
        60.0 / self.rate_per_min
    }
}

/// What the plan is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Segment {
    /// Stroke `index` (0-based since the plan started), begun at `t0`.
    Stroke {
        index: u64,
        t0: f64,
        period: f64,
        depth: f64,
    },
    /// Ventilation pause at the start position.
    Ventilation { t0: f64, duration: f64 },
    /// Holding at the start position (pause or stop requested), from `t0`.
    Hold { t0: f64 },
}

/// Which part of the motion a sample is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentKind {
    Compression,
    Recoil,
    Ventilation,
    Hold,
}

/// One evaluation of the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressionSample {
    pub motion: MotionSample,
    pub kind: SegmentKind,
    /// Index of the current stroke (during a pause or hold: of the next stroke).
    pub stroke_index: u64,
    /// Fraction of the stroke period elapsed, [0, 1); < ½ compressing, ≥ ½ recoiling.
    pub stroke_phase: f64,
    /// Strokes completed.
    pub compressions_done: u64,
    /// Compressions left before the next ventilation pause (current one included);
    /// `None` in continuous mode.
    pub compressions_until_pause: Option<u32>,
    /// Time to the start of the next ventilation pause (s); `None` in continuous mode.
    pub next_pause_in: Option<f64>,
}

/// The compression schedule from a locked start position.
#[derive(Debug, Clone, PartialEq)]
pub struct CompressionPlan {
    start: Vector3<f64>,
    settings: CompressionSettings,
    pending: Option<CompressionSettings>,
    segment: Segment,
    done: u64,
    /// Strokes begun in the current ventilation cycle (the current one included).
    cycle: u32,
    hold_requested: bool,
}

impl CompressionPlan {
    /// Compressions from `start` beginning at `t0` (the first stroke starts at once).
    pub fn new(start: Vector3<f64>, settings: CompressionSettings, t0: f64) -> Self {
        CompressionPlan {
            start,
            settings,
            pending: None,
            segment: Segment::Stroke {
                index: 0,
                t0,
                period: settings.period(),
                depth: settings.depth,
            },
            done: 0,
            cycle: 1,
            hold_requested: false,
        }
    }

    pub fn start_position(&self) -> Vector3<f64> {
        self.start
    }

    /// The settings of the current stroke.
    pub fn settings(&self) -> CompressionSettings {
        self.settings
    }

    /// The settings that apply from the next stroke on.
    pub fn next_settings(&self) -> CompressionSettings {
        self.pending.unwrap_or(self.settings)
    }

    /// New settings, effective at the next stroke boundary.
    pub fn set_settings(&mut self, settings: CompressionSettings) {
        self.pending = Some(settings);
    }

    pub fn segment(&self) -> Segment {
        self.segment
    }

    /// Finish the current stroke (full recoil) or pause, then hold at the start position.
    pub fn request_hold(&mut self) {
        self.hold_requested = true;
    }

    /// True once the plan holds at the start position (after [`Self::request_hold`]).
    pub fn is_holding(&self) -> bool {
        matches!(self.segment, Segment::Hold { .. })
    }

    /// Ends a hold: strokes resume at `t` (the ventilation cycle count is kept).
    pub fn resume(&mut self, t: f64) {
        self.hold_requested = false;
        if let Segment::Hold { .. } = self.segment {
            self.segment = self.next_segment(t);
        }
    }

    fn apply_pending(&mut self) {
        if let Some(next) = self.pending.take() {
            if next.mode != self.settings.mode {
                self.cycle = 0;
            }
            self.settings = next;
        }
    }

    /// The segment that follows a boundary at `t`.
    fn next_segment(&mut self, t: f64) -> Segment {
        self.apply_pending();
        if self.hold_requested {
            return Segment::Hold { t0: t };
        }
        if let Some(n) = self.settings.mode.compressions_per_cycle() {
            if self.cycle >= n {
                self.cycle = 0;
                if self.settings.ventilation_pause > 0.0 {
                    return Segment::Ventilation {
                        t0: t,
                        duration: self.settings.ventilation_pause,
                    };
                }
            }
        }
        self.cycle += 1;
        Segment::Stroke {
            index: self.done,
            t0: t,
            period: self.settings.period(),
            depth: self.settings.depth,
        }
    }

    /// Moves through every segment boundary up to `t`.
    fn advance(&mut self, t: f64) {
        loop {
            let end = match self.segment {
                Segment::Stroke { t0, period, .. } => t0 + period,
                Segment::Ventilation { t0, duration } => t0 + duration,
                Segment::Hold { .. } => return,
            };
            if t < end {
                return;
            }
            if let Segment::Stroke { .. } = self.segment {
                self.done += 1;
            }
            self.segment = self.next_segment(end);
        }
    }

    /// The motion at `t` (non-decreasing between calls; earlier times are clamped to the
    /// start of the current segment).
    pub fn sample(&mut self, t: f64) -> CompressionSample {
        self.advance(t);
        let z0 = self.start;
        let (motion, kind, stroke_phase) = match self.segment {
            Segment::Stroke {
                t0, period, depth, ..
            } => {
                let h = period / 2.0;
                let phase = ((t - t0) / period).clamp(0.0, 1.0);
                let (u, sign, kind) = if phase < 0.5 {
                    (2.0 * phase, -1.0, SegmentKind::Compression)
                } else {
                    (2.0 * phase - 1.0, 1.0, SegmentKind::Recoil)
                };
                let [s, ds, dds, ddds] = smoothstep7(u);
                // Compression: z = z0 − D s(u); recoil: z = z0 − D (1 − s(u)).
                let offset = if sign < 0.0 { s } else { 1.0 - s };
                let ez = Vector3::z();
                let motion = MotionSample {
                    position: z0 - depth * offset * ez,
                    velocity: sign * depth * ds / h * ez,
                    acceleration: sign * depth * dds / (h * h) * ez,
                    jerk: sign * depth * ddds / (h * h * h) * ez,
                };
                (motion, kind, phase.min(1.0 - f64::EPSILON))
            }
            Segment::Ventilation { .. } => {
                (MotionSample::at_rest(z0), SegmentKind::Ventilation, 0.0)
            }
            Segment::Hold { .. } => (MotionSample::at_rest(z0), SegmentKind::Hold, 0.0),
        };
        let stroke_index = match self.segment {
            Segment::Stroke { index, .. } => index,
            _ => self.done,
        };
        let (until, next_pause) = self.pause_outlook(t);
        CompressionSample {
            motion,
            kind,
            stroke_index,
            stroke_phase,
            compressions_done: self.done,
            compressions_until_pause: until,
            next_pause_in: next_pause,
        }
    }

    fn pause_outlook(&self, t: f64) -> (Option<u32>, Option<f64>) {
        let n = match self.settings.mode.compressions_per_cycle() {
            Some(n) => n,
            None => return (None, None),
        };
        match self.segment {
            Segment::Stroke { t0, period, .. } => {
                let after = n.saturating_sub(self.cycle);
                let next_period = self.next_settings().period();
                let remaining = (t0 + period - t).max(0.0) + after as f64 * next_period;
                (Some(after + 1), Some(remaining))
            }
            Segment::Ventilation { .. } => (Some(0), Some(0.0)),
            Segment::Hold { .. } => {
                let left = n.saturating_sub(self.cycle);
                (
                    Some(left),
                    Some(left as f64 * self.next_settings().period()),
                )
            }
        }
    }
}
