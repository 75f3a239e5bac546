//! The data of the per-stroke figures of `cpr-bag plot` (no drawing here, see [`crate::plot`]):
//! depth and rate per stroke, every stroke's depth over one cycle (overlay), the logarithmic
//! latency histogram's markers, and the robot at the top and the bottom of a typical stroke
//! (forward kinematics of the measured joints, `cpr_model::kinematics`).
//!
//! The overlay and the poses are recorded while the bag streams ([`OverlayRecorder`],
//! [`PoseRecorder`]); memory is O(strokes), a few seconds of samples are buffered.

use crate::strokes::Stroke;
use cpr_model::kinematics::{forward_kinematics_from_screw_angles, Configuration};
use cpr_model::RobotModel;
use nalgebra::Vector3;
use std::collections::VecDeque;

/// One stroke's value: its number (1 = first stroke of the run), onset time (s since the
/// bag start) and value (m for depth, 1/min for rate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokePoint {
    pub number: usize,
    pub t_s: f64,
    pub value: f64,
}

/// Depth of every stroke (m), in order: the report's per-stroke depths.
pub fn depth_per_stroke(strokes: &[Stroke]) -> Vec<StrokePoint> {
    strokes
        .iter()
        .enumerate()
        .map(|(i, s)| StrokePoint {
            number: i + 1,
            t_s: s.onset,
            value: s.depth,
        })
        .collect()
}

/// Rate of every stroke with a period (60 / onset-to-onset interval, 1/min): the report's
/// per-stroke rates (the first stroke of a session and one after a pause have none).
pub fn rate_per_stroke(strokes: &[Stroke]) -> Vec<StrokePoint> {
    strokes
        .iter()
        .enumerate()
        .filter_map(|(i, s)| {
            s.period.filter(|p| *p > 0.0).map(|p| StrokePoint {
                number: i + 1,
                t_s: s.onset,
                value: 60.0 / p,
            })
        })
        .collect()
}

/// One stroke's depth over its cycle: from the stroke's start to the next stroke's start, or
/// at most 1.5 periods (2 s). A stroke without a period (the first of a session, the first
/// after a pause) takes the previous period, the run's first stroke the next one's.
///
/// The start is the report's (`crate::analysis`, pauses): the meter sees a stroke from
/// 10 mm below the start position; for a stroke symmetric in time (the trajectory node's),
/// its onset lags its true start as much as its lift leads its end, so
/// start = onset − (T − (lift − onset)) / 2 with T the stroke's period.
#[derive(Debug, Clone, PartialEq)]
pub struct StrokeTrace {
    /// Index of the stroke in the run's stroke list.
    pub stroke: usize,
    /// Start time (s since the bag start) and depth below the session's start there (m).
    pub t0: f64,
    pub depth0: f64,
    /// (time since the start, depth − depth0) (s, m); the first point is (0, 0).
    pub points: Vec<(f64, f64)>,
}

/// Samples of the last few seconds are kept to find a stroke's start.
const LOOKBACK_S: f64 = 3.0;
/// Points of a trace are at least this far apart (s).
const TRACE_SPACING_S: f64 = 0.002;
/// Longest trace (s), for a stroke followed by a pause.
const MAX_TRACE_S: f64 = 2.0;

/// Records [`StrokeTrace`]s from the depth samples of a session.
#[derive(Debug, Clone, Default)]
pub struct OverlayRecorder {
    ring: VecDeque<(f64, f64)>,
    traces: Vec<StrokeTrace>,
    /// The trace still collecting and how long it may grow (s).
    open: Option<f64>,
    /// The last stroke period seen (for strokes without one: after a pause).
    period: Option<f64>,
    /// The run's first stroke, until a period is known.
    pending: Option<(usize, Stroke)>,
}

impl OverlayRecorder {
    /// A depth sample (s, m below the session's start).
    pub fn push(&mut self, t: f64, depth: f64) {
        if !(t.is_finite() && depth.is_finite()) {
            return;
        }
        self.ring.push_back((t, depth));
        while self.ring.front().is_some_and(|f| f.0 < t - LOOKBACK_S) {
            self.ring.pop_front();
        }
        if let (Some(window), Some(tr)) = (self.open, self.traces.last_mut()) {
            let rel = t - tr.t0;
            if rel > window {
                self.open = None;
            } else if tr
                .points
                .last()
                .is_none_or(|l| rel - l.0 >= TRACE_SPACING_S)
            {
                tr.points.push((rel, depth - tr.depth0));
            }
        }
    }

    /// The stroke `index` was found (after its samples were pushed).
    pub fn stroke_found(&mut self, index: usize, stroke: &Stroke) {
        let own = stroke.period.filter(|p| *p > 0.0);
        let Some(period) = own.or(self.period) else {
            // The run's first stroke: its start waits for the next stroke's period.
            self.pending = Some((index, *stroke));
            return;
        };
        if let Some((i, s)) = self.pending.take() {
            self.start_trace(i, &s, period);
        }
        self.period = Some(period);
        self.start_trace(index, stroke, period);
    }

    fn start_trace(&mut self, index: usize, stroke: &Stroke, period: f64) {
        let lag = stroke
            .lift
            .map(|l| ((period - (l - stroke.onset)) / 2.0).clamp(0.0, period / 2.0))
            .unwrap_or(0.0);
        let t0 = stroke.onset - lag;
        let Some(depth0) = interpolate(&self.ring, t0) else {
            return;
        };
        // The previous trace ends where this stroke starts.
        if let Some(tr) = self.traces.last_mut() {
            tr.points.retain(|p| tr.t0 + p.0 < t0);
        }
        let window = (1.5 * period).min(MAX_TRACE_S);
        let mut points: Vec<(f64, f64)> = vec![(0.0, 0.0)];
        for &(t, d) in self.ring.iter().filter(|s| s.0 > t0) {
            let rel = t - t0;
            if rel <= window && points.last().is_none_or(|l| rel - l.0 >= TRACE_SPACING_S) {
                points.push((rel, d - depth0));
            }
        }
        self.traces.push(StrokeTrace {
            stroke: index,
            t0,
            depth0,
            points,
        });
        self.open = Some(window);
    }

    /// The session ended: no trace grows any more, and the next session's samples are not
    /// searched for its first start.
    pub fn end_session(&mut self) {
        if let Some((i, s)) = self.pending.take() {
            // A session of one stroke: the guideline's middle rate.
            self.start_trace(i, &s, 60.0 / 110.0);
        }
        // The last trace has no next start: it ends at the top before a stroke the meter
        // did not count (one cut short by a stop).
        if let Some(tr) = self.traces.last_mut() {
            cut_at_next_descent(&mut tr.points);
        }
        self.open = None;
        self.ring.clear();
    }

    pub fn traces(&self) -> &[StrokeTrace] {
        &self.traces
    }
}

/// Cuts a trace at its top after the bottom when the depth goes down again by more than the
/// meter's onset depth (10 mm) after it: the start of a stroke that was not counted.
fn cut_at_next_descent(points: &mut Vec<(f64, f64)>) {
    let Some(bottom) = points
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .map(|(i, _)| i)
    else {
        return;
    };
    let mut top = bottom;
    for i in bottom..points.len() {
        if points[i].1 < points[top].1 {
            top = i;
        } else if points[i].1 > points[top].1 + crate::strokes::ONSET_BELOW_START {
            points.truncate(top + 1);
            return;
        }
    }
}

/// Linear interpolation of the samples at `t` (`None` outside them).
fn interpolate(samples: &VecDeque<(f64, f64)>, t: f64) -> Option<f64> {
    let i = samples.iter().position(|s| s.0 >= t)?;
    let b = samples[i];
    if b.0 == t || i == 0 {
        return (b.0 == t).then_some(b.1);
    }
    let a = samples[i - 1];
    Some(a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0))
}

/// Measured joints (screw angles θ_i, rad) at the top and the bottom of one stroke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokePose {
    pub stroke: usize,
    /// (stamp s, screw angles) of the joint state nearest the stroke's start.
    pub top: (f64, [f64; 3]),
    /// The same nearest the stroke's deepest sample.
    pub bottom: (f64, [f64; 3]),
}

/// Keeps the last seconds of joint states to pick those at each stroke's top and bottom.
#[derive(Debug, Clone, Default)]
pub struct PoseRecorder {
    ring: VecDeque<(f64, [f64; 3])>,
    poses: Vec<StrokePose>,
}

impl PoseRecorder {
    /// A joint state (stamp s, screw angles rad).
    pub fn push(&mut self, t: f64, q: [f64; 3]) {
        if !(t.is_finite() && q.iter().all(|x| x.is_finite())) {
            return;
        }
        self.ring.push_back((t, q));
        while self.ring.front().is_some_and(|f| f.0 < t - LOOKBACK_S) {
            self.ring.pop_front();
        }
    }

    fn nearest(&self, t: f64) -> Option<(f64, [f64; 3])> {
        self.ring
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .copied()
    }

    /// The stroke `index` started at `top_t` and was deepest at `bottom_t`.
    pub fn stroke_found(&mut self, index: usize, top_t: f64, bottom_t: f64) {
        if let (Some(top), Some(bottom)) = (self.nearest(top_t), self.nearest(bottom_t)) {
            self.poses.push(StrokePose {
                stroke: index,
                top,
                bottom,
            });
        }
    }

    pub fn poses(&self) -> &[StrokePose] {
        &self.poses
    }
}

/// The pose of the stroke of median depth (a typical stroke), if any stroke has one.
pub fn typical_pose(poses: &[StrokePose], strokes: &[Stroke]) -> Option<StrokePose> {
    let mut with_depth: Vec<(f64, StrokePose)> = poses
        .iter()
        .filter_map(|p| strokes.get(p.stroke).map(|s| (s.depth, *p)))
        .collect();
    with_depth.sort_by(|a, b| a.0.total_cmp(&b.0));
    with_depth
        .get(with_depth.len().saturating_sub(1) / 2)
        .map(|x| x.1)
}

/// The robot's points for a drawing, in `cpr_base` (m).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotDrawing {
    /// A_i: where the rails cross the base plane (the base triangle).
    pub rail_origins: [Vector3<f64>; 3],
    /// Ends of each rail (d = −S and d = +S).
    pub rails: [(Vector3<f64>, Vector3<f64>); 3],
    /// C_i: the nuts.
    pub nuts: [Vector3<f64>; 3],
    /// B_i: the platform joints (the platform triangle); legs run C_i → B_i.
    pub platform_joints: [Vector3<f64>; 3],
    /// P: the platform centre.
    pub platform: Vector3<f64>,
}

/// The robot at the measured screw angles: forward kinematics (the intersection of three
/// spheres, `cpr_model::kinematics::forward_kinematics`, with eq 2 θ → d).
pub fn robot_drawing(model: &RobotModel, screw_angles: &[f64; 3]) -> Result<RobotDrawing, String> {
    let q = Vector3::from(*screw_angles);
    let c: Configuration = forward_kinematics_from_screw_angles(model, &q)
        .map_err(|e| format!("joints {screw_angles:?}: {e}"))?;
    let s = model.geometry().half_stroke;
    let limb = |i: usize| &model.limbs[i];
    Ok(RobotDrawing {
        rail_origins: [0, 1, 2].map(|i| limb(i).rail_origin),
        rails: [0, 1, 2].map(|i| {
            let l = limb(i);
            (
                l.rail_origin - s * l.rail_direction,
                l.rail_origin + s * l.rail_direction,
            )
        }),
        nuts: [0, 1, 2]
            .map(|i| limb(i).rail_origin + c.nut_displacements[i] * limb(i).rail_direction),
        platform_joints: [0, 1, 2].map(|i| c.platform_position + limb(i).platform_offset),
        platform: c.platform_position,
    })
}

/// Markers of the logarithmic latency figure: p50 and p99 (s), as the report gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatencyMarkers {
    pub p50: Option<f64>,
    pub p99: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpr_model::kinematics::screw_angles_at;

    fn stroke(onset: f64, depth: f64, period: Option<f64>) -> Stroke {
        Stroke {
            onset,
            bottom: onset + 0.1,
            lift: Some(onset + 0.2),
            depth,
            period,
            duty_cycle: None,
            recoil_residual: None,
            session: 0,
        }
    }

    #[test]
    fn rate_points_skip_strokes_without_a_period() {
        let s = [
            stroke(1.0, 0.05, None),
            stroke(1.5, 0.051, Some(0.5)),
            stroke(2.1, 0.052, Some(0.6)),
        ];
        let d = depth_per_stroke(&s);
        assert_eq!(d.len(), 3);
        assert_eq!((d[2].number, d[2].value), (3, 0.052));
        let r = rate_per_stroke(&s);
        assert_eq!(r.len(), 2);
        assert_eq!((r[0].number, r[0].value), (2, 120.0));
        assert!((r[1].value - 100.0).abs() < 1e-12);
    }

    #[test]
    fn a_trace_starts_at_the_stroke_start_and_ends_at_the_next_start() {
        // Cosine strokes of 50 mm every 0.5 s from a 4 mm residual, sampled at 1 kHz; each is
        // "found" when it is back up, its onset and lift at 10 mm below the session start.
        let two_pi = 2.0 * std::f64::consts::PI;
        // At rest before t = 0.
        let depth = |t: f64| 0.004 + 0.025 * (1.0 - (two_pi * (t.max(0.0) / 0.5).fract()).cos());
        // Depth 10 mm: 1 − cos(2π φ) = 0.24.
        let phase = 0.76f64.acos() / two_pi;
        let mut o = OverlayRecorder::default();
        let mut strokes: Vec<Stroke> = Vec::new();
        for i in -200..3000 {
            let t = i as f64 * 0.001;
            o.push(t, depth(t));
            if i >= 0 && i % 500 == 400 {
                let k = (i / 500) as f64 * 0.5;
                strokes.push(Stroke {
                    onset: k + 0.5 * phase,
                    bottom: k + 0.25,
                    lift: Some(k + 0.5 - 0.5 * phase),
                    depth: 0.054,
                    period: (k > 0.0).then_some(0.5),
                    duty_cycle: None,
                    recoil_residual: None,
                    session: 0,
                });
                o.stroke_found(strokes.len() - 1, strokes.last().unwrap());
            }
        }
        let tr = o.traces();
        assert_eq!(tr.len(), strokes.len());
        for (k, t) in tr.iter().enumerate() {
            assert_eq!(t.stroke, k);
            assert_eq!(t.points[0], (0.0, 0.0));
            assert!((t.t0 - k as f64 * 0.5).abs() < 1e-9, "{}", t.t0);
            assert!((t.depth0 - 0.004).abs() < 1e-9, "{}", t.depth0);
            let deepest = t.points.iter().map(|p| p.1).fold(0.0, f64::max);
            // Points 2 ms apart miss the bottom by at most 0.025 (2π 0.001 / 0.5)² / 2 = 2 µm.
            assert!((deepest - 0.050).abs() < 3e-6, "{deepest}");
        }
        // Every trace but the last ends where the next stroke starts: one cycle long.
        for w in tr.windows(2) {
            let end = w[0].t0 + w[0].points.last().unwrap().0;
            assert!(
                end < w[1].t0 && end > w[1].t0 - 0.003,
                "{end} vs {}",
                w[1].t0
            );
        }
    }

    #[test]
    fn the_last_trace_ends_at_the_top_before_an_uncounted_stroke() {
        // One counted cosine stroke, then one cut short at 30 mm by a stop.
        let depth = |t: f64| {
            let ph = (t / 0.5).clamp(0.0, 1.6);
            let d = 0.025 * (1.0 - (2.0 * std::f64::consts::PI * ph).cos());
            if ph > 1.0 {
                d.min(0.030)
            } else {
                d
            }
        };
        let mut o = OverlayRecorder::default();
        for i in -100..=400 {
            o.push(i as f64 * 0.001, depth(i as f64 * 0.001));
        }
        let phase = 0.6f64.acos() / (2.0 * std::f64::consts::PI);
        let s = Stroke {
            onset: 0.5 * phase,
            bottom: 0.25,
            lift: Some(0.5 - 0.5 * phase),
            depth: 0.05,
            period: Some(0.5),
            duty_cycle: None,
            recoil_residual: None,
            session: 0,
        };
        o.stroke_found(0, &s);
        for i in 401..800 {
            o.push(i as f64 * 0.001, depth(i as f64 * 0.001));
        }
        o.end_session();
        let t = &o.traces()[0];
        let end = t.points.last().unwrap();
        assert!(
            (end.0 - 0.5).abs() < 0.0025 && end.1.abs() < 1e-4,
            "{end:?}"
        );
    }

    #[test]
    fn the_drawn_platform_is_the_forward_kinematics_of_the_joints() {
        let model = RobotModel::prototype();
        let p = model.home_position() + Vector3::new(0.01, -0.005, -0.03);
        let q = screw_angles_at(&model, &p).unwrap();
        let d = robot_drawing(&model, &[q.x, q.y, q.z]).unwrap();
        assert!((d.platform - p).norm() < 1e-9);
        // Legs keep their length l (eq 1) and the platform triangle its radius b.
        let g = model.geometry();
        for i in 0..3 {
            assert!(((d.platform_joints[i] - d.nuts[i]).norm() - g.leg_length).abs() < 1e-9);
            assert!(((d.platform_joints[i] - d.platform).norm() - g.platform_radius).abs() < 1e-12);
        }
        assert!(robot_drawing(&model, &[f64::NAN, 0.0, 0.0]).is_err());
    }
}
