//! What the lock-step tests share: running a mode, reading strokes and eq 33 off the trace,
//! and the safe state after a fault.
#![allow(dead_code)]

use cpr_model::eq33::paper_trajectory;
use cpr_sim::{SimOptions, Trace, TraceSample};
use std::f64::consts::PI;

/// The built-in sim parameters with extra YAML appended (later blocks win).
pub fn params_with(extra: &str) -> String {
    format!("{}\n{extra}\n", cpr_sim::options::SIM_PARAMS)
}

/// Runs `mode` for `seconds` with the fault specs and, when given, extra parameter YAML.
pub fn run(mode: &str, seconds: f64, faults: &[&str], extra_params: Option<&str>) -> Trace {
    run_in("separate", mode, seconds, faults, extra_params)
}

/// As [`run`], with the controller in `form` (`separate` | `composed`, `--controller`).
pub fn run_in(
    form: &str,
    mode: &str,
    seconds: f64,
    faults: &[&str],
    extra_params: Option<&str>,
) -> Trace {
    let mut o = SimOptions::new(mode, seconds)
        .and_then(|o| o.with_controller(form))
        .expect("options");
    for f in faults {
        o = o.with_faults(f).expect("fault spec");
    }
    if let Some(extra) = extra_params {
        o.params = (params_with(extra), "test parameters".into());
    }
    cpr_sim::run(o).expect("run")
}

#[allow(unused_imports)] // not every test file reads strokes
pub use cpr_sim::strokes::{strokes, Stroke};

/// When the first ACTIVE status came, and the start height then (panics if never).
pub fn compressions_start(trace: &Trace) -> (f64, f64) {
    cpr_sim::strokes::compressions_start(trace).expect("compressions started")
}

/// Eq 33's t = 0 in simulated time, from the phase of the setpoints (πt = atan2(−x, y)),
/// after checking that they are eq 33 itself from then on (to 1e-9 m).
pub fn eq33_start(trace: &Trace) -> f64 {
    let candidate = trace
        .setpoints
        .iter()
        .find(|s| (s.position - paper_trajectory(0.0).position).norm() < 1e-6)
        .map(|s| s.t)
        .expect("eq 33 never started");
    let mut offsets: Vec<f64> = trace
        .setpoints
        .iter()
        .filter(|s| (candidate + 0.5..candidate + 1.5).contains(&s.t))
        .map(|s| {
            let approx = s.t - candidate;
            let phase = (-s.position.x).atan2(s.position.y) / PI;
            s.t - (phase + 2.0 * ((approx - phase) / 2.0).round())
        })
        .collect();
    offsets.sort_by(f64::total_cmp);
    let t0 = offsets[offsets.len() / 2];
    for s in trace.setpoints.iter().filter(|s| s.t > t0 + 1e-3) {
        let off = (s.position - paper_trajectory(s.t - t0).position).norm();
        assert!(
            off < 1e-9,
            "setpoint at {:.3} s is {off:e} m off eq 33",
            s.t - t0
        );
    }
    t0
}

/// The platform's distance from eq 33 at each sample from eq 33's `from` s on: (t, m).
pub fn eq33_errors(trace: &Trace, t0: f64, from: f64) -> Vec<(f64, f64)> {
    trace
        .samples
        .iter()
        .filter(|s| s.t >= t0 + from)
        .map(|s| {
            (
                s.t - t0,
                (s.position - paper_trajectory(s.t - t0).position).norm(),
            )
        })
        .collect()
}

/// The largest error of the samples and where.
pub fn worst(errors: &[(f64, f64)]) -> (f64, f64) {
    errors
        .iter()
        .copied()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("samples")
}

/// The safe state after a fault at `fault_at`: the first moment from which, for `hold` s,
/// every sample has zero torque on all screws or the drive disabled (unless `torque_free`
/// is false: then an active hold is safe too) and the platform at rest (moving < 0.1 mm
/// from that moment). Returns (seconds after the fault, largest distance moved from where
/// the platform was at the fault until then); None when it never comes.
pub fn safe_state(
    trace: &Trace,
    fault_at: f64,
    hold: f64,
    torque_free: bool,
) -> Option<(f64, f64)> {
    let after: Vec<&TraceSample> = trace.samples.iter().filter(|s| s.t >= fault_at).collect();
    let at_fault = after.first()?.position;
    let safe = |s: &TraceSample| {
        !torque_free || !s.drive_enabled || s.torque == nalgebra::Vector3::zeros()
    };
    for (i, start) in after.iter().enumerate() {
        if !safe(start) {
            continue;
        }
        let stretch: Vec<&&TraceSample> = after[i..]
            .iter()
            .take_while(|s| s.t <= start.t + hold)
            .collect();
        let rest = stretch
            .iter()
            .all(|s| safe(s) && (s.position - start.position).norm() < 1e-4);
        if rest && stretch.last().is_some_and(|s| s.t >= start.t + hold - 2e-3) {
            let moved = after[..=i]
                .iter()
                .map(|s| (s.position - at_fault).norm())
                .fold(0.0, f64::max);
            return Some((start.t - fault_at, moved));
        }
    }
    None
}
