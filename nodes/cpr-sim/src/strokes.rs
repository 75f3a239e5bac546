//! Compression strokes read off the true plant state of a run (the lock-step tests and
//! `cpr-sim population` judge CPR by them).

use crate::world::{Trace, TraceSample};

/// A stroke: when it passed [`DESCENT_MARK`] on the way down, the time of its bottom and its
/// depth below the start height (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    /// Time the platform passed [`DESCENT_MARK`] below the start height going down
    /// (interpolated between samples): the stroke's time for its rate. The bottom's time is
    /// not, since the platform dwells at the bottom and the lowest sample of the dwell moves
    /// by tens of ms with micrometres of tracking error.
    pub descent_time: f64,
    pub bottom_time: f64,
    pub depth: f64,
}

/// Depth below the start height that starts a stroke (m).
pub const DESCENT_MARK: f64 = 0.02;

/// Strokes of the true platform z: a bottom is the lowest point between two returns to
/// within 5 mm of the start height (the platform rests there between strokes).
pub fn strokes(samples: &[TraceSample], start_z: f64) -> Vec<Stroke> {
    let mut out = Vec::new();
    let mut lowest: Option<(f64, f64, f64)> = None;
    let mut previous: Option<(f64, f64)> = None;
    for s in samples {
        let depth = start_z - s.position.z;
        match lowest {
            None if depth > DESCENT_MARK => {
                let descent = match previous {
                    Some((t0, d0)) if d0 < DESCENT_MARK => {
                        t0 + (DESCENT_MARK - d0) / (depth - d0) * (s.t - t0)
                    }
                    _ => s.t,
                };
                lowest = Some((descent, s.t, s.position.z));
            }
            Some((descent, _, z)) if s.position.z < z => {
                lowest = Some((descent, s.t, s.position.z))
            }
            Some((descent, t, z)) if depth < 0.005 => {
                out.push(Stroke {
                    descent_time: descent,
                    bottom_time: t,
                    depth: start_z - z,
                });
                lowest = None;
            }
            _ => {}
        }
        previous = Some((s.t, depth));
    }
    out
}

/// When the first ACTIVE status came, and the start height then (the locked start position:
/// the platform rests on it when compressions start); None if compressions never started.
pub fn compressions_start(trace: &Trace) -> Option<(f64, f64)> {
    let t = trace
        .statuses
        .iter()
        .find(|(_, s)| s.phase == "ACTIVE")
        .map(|(t, _)| *t)?;
    let z = trace.samples.iter().find(|s| s.t >= t)?.position.z;
    Some((t, z))
}
