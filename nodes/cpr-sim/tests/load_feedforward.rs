//! The load feed-forward (nodes/cpr-cores/src/load_model.rs), lock-step on Tsitlik's average
//! chest: once the chest model is identified and faded in (the first strokes), the joint
//! tracking error during compressions on the `realistic` plant (friction, stiction, current
//! lag, torque ripple) is under 0.2 rad RMS, several times less than with the observer alone.

mod common;
use common::*;

/// RMS and max of the joint tracking error over every screw, from `from` s after the start
/// of compressions on (rad).
fn tracking_error(plant: &str, feedforward: bool, seconds: f64, from: f64) -> (f64, f64) {
    let params = params_with(&format!(
        "/cpr/cpr_controller:\n  ros__parameters:\n    load_feedforward: {feedforward}\n"
    ));
    let mut o = cpr_sim::SimOptions::new("cpr", seconds)
        .unwrap()
        .with_plant(plant)
        .unwrap();
    o.params = (params, "test parameters".into());
    let trace = cpr_sim::run(o).expect("run");
    let (t_start, _) = compressions_start(&trace);
    let errors: Vec<f64> = trace
        .controller_states
        .iter()
        .filter(|(t, _)| *t >= t_start + from)
        .flat_map(|(_, c)| c.position_error.iter().copied())
        .collect();
    assert!(errors.len() > 3000, "{} samples", errors.len());
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    let max = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    (rms, max)
}

#[test]
fn the_chest_model_brings_the_tracking_error_under_0_2_rad_on_the_realistic_plant() {
    // From 4 s of compressions on: about 7 strokes, the model identified and faded in.
    let (with, with_max) = tracking_error("realistic", true, 12.0, 4.0);
    let (without, without_max) = tracking_error("realistic", false, 12.0, 4.0);
    eprintln!(
        "realistic plant: tracking RMS {with:.3} rad (max {with_max:.3}) with the chest model, \
         {without:.3} rad (max {without_max:.3}) with the observer alone"
    );
    assert!(with < 0.2, "RMS {with:.3} rad");
    assert!(without > 5.0 * with, "{without:.3} vs {with:.3} rad");
    assert!(
        with_max < without_max / 3.0,
        "max {with_max:.3} vs {without_max:.3} rad"
    );
}

#[test]
fn on_the_ideal_plant_the_chest_model_leaves_hundredths_of_a_radian() {
    let (rms, max) = tracking_error("ideal", true, 12.0, 4.0);
    eprintln!("ideal plant: tracking RMS {rms:.4} rad, max {max:.3} rad");
    assert!(rms < 0.05, "RMS {rms:.4} rad");
}
