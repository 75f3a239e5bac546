//! CPR by current guidelines, lock-step on the simulated chest (Tsitlik's average adult): the
//! stack finds the chest, locks the start position and compresses. Judged from the true plant
//! state: every stroke 53 ± 1 mm below the start position, the rate 102 ± 1 /min between
//! every two strokes, and the ventilation pauses of 30:2 and 15:2 as set (3 s); continuous
//! CPR also with the controller composed into the bridge.

mod common;
use common::*;

/// Checks every stroke from the start of compressions on; returns the strokes.
fn check_strokes(label: &str, trace: &cpr_sim::Trace, per_cycle: Option<usize>) -> Vec<Stroke> {
    let (t_start, start_z) = compressions_start(trace);
    let samples: Vec<_> = trace
        .samples
        .iter()
        .filter(|s| s.t >= t_start)
        .copied()
        .collect();
    let strokes = strokes(&samples, start_z);
    assert!(strokes.len() >= 20, "{label}: {} strokes", strokes.len());
    let period = 60.0 / 102.0;
    let depths: Vec<f64> = strokes.iter().map(|s| s.depth).collect();
    let (min, max) = depths.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), d| {
        (lo.min(*d), hi.max(*d))
    });
    let mut pauses = Vec::new();
    let mut worst_rate: f64 = 0.0;
    for (k, pair) in strokes.windows(2).enumerate() {
        let interval = pair[1].descent_time - pair[0].descent_time;
        if interval > 1.5 * period {
            pauses.push((k + 1, interval - period));
        } else {
            worst_rate = worst_rate.max((60.0 / interval - 102.0).abs());
        }
    }
    eprintln!(
        "{label}: {} strokes from {t_start:.2} s (start z {:.2} mm): depth {:.3} … {:.3} mm, rate within {:.3} /min, pauses {:?}",
        strokes.len(),
        start_z * 1e3,
        min * 1e3,
        max * 1e3,
        worst_rate,
        pauses
    );
    for (k, s) in strokes.iter().enumerate() {
        assert!(
            (s.depth - 0.053).abs() <= 1e-3,
            "{label}: stroke {k} at {:.2} s is {:.3} mm deep",
            s.bottom_time,
            s.depth * 1e3
        );
    }
    assert!(
        worst_rate <= 1.0,
        "{label}: a rate {worst_rate:.3} /min off 102"
    );
    match per_cycle {
        None => assert!(
            pauses.is_empty(),
            "{label}: pauses in continuous mode: {pauses:?}"
        ),
        Some(n) => {
            assert!(pauses.len() >= 2, "{label}: {} pauses", pauses.len());
            for (i, (after, pause)) in pauses.iter().enumerate() {
                // The first cycle may start with strokes before the first status (none here).
                assert_eq!(
                    *after,
                    n * (i + 1),
                    "{label}: pause {i} after stroke {after}"
                );
                assert!(
                    (pause - 3.0).abs() < 0.05,
                    "{label}: pause {i} of {pause:.3} s, set 3 s"
                );
            }
        }
    }
    strokes
}

#[test]
fn continuous_compressions_are_53mm_deep_at_102_per_minute() {
    let trace = run("cpr", 40.0, &[], None);
    check_strokes("continuous", &trace, None);
    assert!(trace.trips.is_empty(), "{:?}", trace.trips);
}

#[test]
fn composed_continuous_compressions_are_53mm_deep_at_102_per_minute() {
    // The controller in the bridge's cycle (`--controller composed`): the same strokes.
    let trace = run_in("composed", "cpr", 40.0, &[], None);
    check_strokes("composed continuous", &trace, None);
    assert!(trace.trips.is_empty(), "{:?}", trace.trips);
    assert!(
        !trace.controller_states.is_empty(),
        "the composed controller publishes /cpr/controller_state"
    );
}

#[test]
fn thirty_to_two_pauses_3s_for_ventilation_after_every_30_strokes() {
    let trace = run(
        "cpr",
        60.0,
        &[],
        Some("/cpr/cpr_trajectory:\n  ros__parameters:\n    mode: \"30:2\""),
    );
    check_strokes("30:2", &trace, Some(30));
}

#[test]
fn fifteen_to_two_pauses_3s_for_ventilation_after_every_15_strokes() {
    let trace = run(
        "cpr",
        40.0,
        &[],
        Some("/cpr/cpr_trajectory:\n  ros__parameters:\n    mode: \"15:2\""),
    );
    check_strokes("15:2", &trace, Some(15));
}
