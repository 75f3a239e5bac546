//! The chest probe through the trajectory core, as the node runs it: a patient the robot can
//! compress at the set depth is compressed at it; one slightly too stiff gets the deepest
//! guideline depth within the limits, with a warning naming the force; one too stiff for any
//! guideline depth is refused before the first stroke, never pressed deeper than the probe.
//!
//! The platform follows the setpoints exactly and the force estimate is Tsitlik's
//! F = βD + γD² of the chest under it (D below its surface), as a perfect loop would report.

use cpr_cores::trajectory::{EventLevel, Request, TrajectoryCore, TrajectoryParams};
use cpr_model::RobotModel;
use cpr_params::ParamValue;
use nalgebra::Vector3;

const SURFACE: f64 = -0.128;
const START: f64 = SURFACE - 0.0005;

struct Run {
    core: TrajectoryCore,
    t: f64,
    deepest: f64,
    events: Vec<(EventLevel, String)>,
}

impl Run {
    /// A core compressing from the start position: adjust, lock_start, start.
    fn start(params: TrajectoryParams) -> Run {
        let mut core = TrajectoryCore::new(RobotModel::prototype(), params).unwrap();
        core.platform_position(0.0, Vector3::new(0.0, 0.0, START));
        core.controller_state(0.0, 0.0, false);
        core.step(0.0);
        core.request(0.001, Request::Adjust).unwrap();
        core.request(0.001, Request::LockStart).unwrap();
        core.request(0.001, Request::Start).unwrap();
        Run {
            core,
            t: 0.001,
            deepest: 0.0,
            events: Vec::new(),
        }
    }

    /// Runs to `until` (s) on the chest (β N/m, γ N/m²); `measure` false: no force estimate.
    fn run(&mut self, until: f64, beta: f64, gamma: f64, measure: bool) {
        let mut z = START;
        while self.t < until {
            let d = (SURFACE - z).max(0.0);
            if measure {
                self.core
                    .controller_state(self.t, beta * d + gamma * d * d, false);
            } else {
                self.core.controller_state(self.t, f64::NAN, false);
            }
            let step = self.core.step(self.t);
            self.events.extend(step.events);
            if let Some(s) = step.setpoint {
                z = s.sample.position.z;
                self.core
                    .platform_position(self.t, Vector3::new(0.0, 0.0, z));
                self.deepest = self.deepest.max(START - z);
            }
            self.t += 0.001;
        }
    }

    fn lines(&self, level: EventLevel) -> Vec<&str> {
        self.events
            .iter()
            .filter(|(l, _)| *l == level)
            .map(|(_, m)| m.as_str())
            .collect()
    }
}

/// Tsitlik's mean adult chest (β = 54.9 N/cm, γ = 10.8 N/cm²).
const AVERAGE: (f64, f64) = (5490.0, 108_000.0);

#[test]
fn the_average_patient_is_probed_then_compressed_at_the_set_depth() {
    let mut run = Run::start(TrajectoryParams::default());
    run.run(1.0, AVERAGE.0, AVERAGE.1, true);
    let status = run.core.driver().status();
    // Started, but the status says ADJUST until the probe is done: it is not a compression.
    assert_eq!(run.core.driver().phase().name(), "ACTIVE");
    assert_eq!(status.phase, "ADJUST");
    assert_eq!(
        status.depth_m, 0.0,
        "the stroke meter does not count the probe"
    );
    assert_eq!(
        status.compressions_done, 0,
        "probing for 2 × 18 mm / 30 mm/s"
    );
    let probe = TrajectoryParams::default().chest_probe_depth;
    assert!(
        (run.deepest - probe).abs() < 1e-6,
        "the probe's {probe} m: {}",
        run.deepest
    );
    run.run(3.0, AVERAGE.0, AVERAGE.1, true);
    let status = run.core.driver().status();
    assert!(status.compressions_done >= 2, "{status:?}");
    assert_eq!(status.set_depth_m, 0.053);
    assert!((run.deepest - 0.053).abs() < 1e-6, "{}", run.deepest);
    let info = run.lines(EventLevel::Info).join("\n");
    assert!(info.contains("chest probe: 53.0 mm needs about"), "{info}");
}

#[test]
fn a_patient_slightly_too_stiff_is_compressed_at_the_deepest_guideline_depth_with_a_warning() {
    // With the probe's margin of 1.1: 1.1 F(53.5 mm) = 1022 N > 1000 N; 1.1 F(50.5 mm) = 935 N.
    let (beta, gamma) = (8000.0, 175_000.0);
    let mut run = Run::start(TrajectoryParams::default());
    run.run(4.0, beta, gamma, true);
    let status = run.core.driver().status();
    assert_eq!(status.phase, "ACTIVE");
    assert!(status.compressions_done >= 2, "{status:?}");
    let depth = status.set_depth_m;
    assert!((0.050..0.053).contains(&depth), "{depth}");
    let offset = SURFACE - START;
    let force = |x: f64| 1.1 * (beta * (x + offset) + gamma * (x + offset).powi(2));
    assert!(
        force(depth) <= 1000.0 && force(depth + 2e-4) > 1000.0,
        "{depth}"
    );
    assert!(
        (run.deepest - depth).abs() < 1e-6,
        "strokes go to the reduced depth"
    );
    let warn = run.lines(EventLevel::Warn).join("\n");
    assert!(
        warn.contains("53.0 mm would need about")
            && warn.contains(&format!("reducing the depth to {:.1} mm", depth * 1e3)),
        "{warn}"
    );
    // Asking for the set depth again is refused with the same reason; the rate still changes.
    let refused = run
        .core
        .parameter(run.t, "depth", &ParamValue::Double(0.053))
        .unwrap_err();
    assert!(refused.contains("would need about"), "{refused}");
    assert!(run
        .core
        .parameter(run.t, "rate_per_min", &ParamValue::Double(110.0))
        .is_ok());
    assert_eq!(run.core.driver().settings().depth, depth);
}

#[test]
fn a_patient_too_stiff_for_any_guideline_depth_is_refused_before_the_first_stroke() {
    let (beta, gamma) = (15_000.0, 200_000.0);
    let mut run = Run::start(TrajectoryParams::default());
    run.run(3.0, beta, gamma, true);
    let status = run.core.driver().status();
    assert_eq!(status.phase, "STOPPED");
    assert_eq!(status.compressions_done, 0);
    let probe = TrajectoryParams::default().chest_probe_depth;
    assert!(
        run.deepest <= probe + 1e-9,
        "never below the probe: {}",
        run.deepest
    );
    let reason = status.stop_reason.unwrap();
    assert!(
        reason.contains("53.0 mm would need about") && reason.contains("compressions refused"),
        "{reason}"
    );
    // Retracted to the park position (home), above the chest.
    let home = RobotModel::prototype().home_position();
    let last = run.core.step(run.t).setpoint.unwrap().sample.position;
    assert!((last - home).norm() < 1e-9, "{last:?}");
}

#[test]
fn without_a_force_estimate_compressions_are_refused() {
    let mut run = Run::start(TrajectoryParams::default());
    run.run(2.0, AVERAGE.0, AVERAGE.1, false);
    let status = run.core.driver().status();
    assert_eq!(status.phase, "STOPPED");
    assert!(
        status.stop_reason.unwrap().contains("no force measurement"),
        "refused"
    );
}

#[test]
fn with_the_probe_off_compressions_start_at_once_unchecked() {
    let params = TrajectoryParams {
        chest_probe_depth: 0.0,
        ..TrajectoryParams::default()
    };
    let mut run = Run::start(params);
    run.run(1.0, 15_000.0, 200_000.0, true);
    assert!(run.core.driver().status().compressions_done >= 1);
    assert!((run.deepest - 0.053).abs() < 1e-6);
}
