//! The paper's test trajectory (eq 33) tracked by the whole loop in lock step: the platform
//! (true plant state) within 1 mm of eq 33 from 0.3 s on and within 0.1 mm from 1 s on — every
//! sample, not a median (the paper's Fig. 9: the joint errors of the K_P = 625, K_D = 50 loop
//! settle in ≈ 0.3 s). Also with the plant's masses 20 % above and below the model's: the
//! load observer takes up the wrong feed-forward.

mod common;
use common::*;

fn check(label: &str, trace: &cpr_sim::Trace) {
    let t0 = eq33_start(trace);
    let settled = eq33_errors(trace, t0, 0.3);
    let tight = eq33_errors(trace, t0, 1.0);
    assert!(
        tight.len() > 7000,
        "{label}: {} samples after 1 s",
        tight.len()
    );
    let (at1, worst1) = worst(&settled);
    let (at2, worst2) = worst(&tight);
    eprintln!(
        "{label}: eq 33 from {t0:.3} s; max error from 0.3 s {:.4} mm (at {at1:.3} s), from 1 s {:.4} mm (at {at2:.3} s)",
        worst1 * 1e3,
        worst2 * 1e3
    );
    assert!(
        worst1 < 1e-3,
        "{label}: {:.3} mm at {at1:.3} s",
        worst1 * 1e3
    );
    assert!(
        worst2 < 1e-4,
        "{label}: {:.4} mm at {at2:.3} s",
        worst2 * 1e3
    );
}

#[test]
fn eq33_is_tracked_within_1mm_from_0_3s_and_0_1mm_from_1s() {
    check("plant = model", &run("paper-trajectory", 11.0, &[], None));
}

#[test]
fn eq33_with_the_masses_20_percent_above_the_model_stays_within_the_bounds() {
    let trace = {
        let o = cpr_sim::SimOptions::new("paper-trajectory", 11.0)
            .unwrap()
            .with_mismatch("platform_mass=1.2,nut_mass=1.2,leg_mass=1.2")
            .unwrap();
        cpr_sim::run(o).unwrap()
    };
    check("masses x 1.2", &trace);
}

#[test]
fn eq33_with_the_masses_20_percent_below_the_model_stays_within_the_bounds() {
    let trace = {
        let o = cpr_sim::SimOptions::new("paper-trajectory", 11.0)
            .unwrap()
            .with_mismatch("platform_mass=0.8,nut_mass=0.8,leg_mass=0.8")
            .unwrap();
        cpr_sim::run(o).unwrap()
    };
    check("masses x 0.8", &trace);
}
