//! Compression strokes read off the true plant state of a run (the lock-step tests and
//! `cpr-sim population` judge CPR by them).

use crate::world::{Trace, TraceSample};

/// A stroke: the time of its bottom and its depth below the start height (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    pub bottom_time: f64,
    pub depth: f64,
}

/// Strokes of the true platform z: a bottom is the lowest point between two returns to
/// within 5 mm of the start height (the platform rests there between strokes).
pub fn strokes(samples: &[TraceSample], start_z: f64) -> Vec<Stroke> {
    let mut out = Vec::new();
    let mut lowest: Option<(f64, f64)> = None;
    for s in samples {
        let depth = start_z - s.position.z;
        match lowest {
            None if depth > 0.02 => lowest = Some((s.t, s.position.z)),
            Some((_, z)) if s.position.z < z => lowest = Some((s.t, s.position.z)),
            Some((t, z)) if depth < 0.005 => {
                out.push(Stroke {
                    bottom_time: t,
                    depth: start_z - z,
                });
                lowest = None;
            }
            _ => {}
        }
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
