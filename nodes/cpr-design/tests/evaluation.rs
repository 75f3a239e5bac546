//! The mixed index of eq 19 for single designs: the paper's numbers, invariances, and μ
//! against cpr-model.

use cpr_design::design::{
    evaluate, evaluate_with, model_of, sample_positions, Design, Infeasible, Sampling,
};
use cpr_design::optimize::canonical;
use cpr_model::singularity::conditioning_index;
use cpr_model::{inverse_kinematics, workspace::usable_cylinder_closed_form};

#[test]
fn paper_design_has_the_papers_usable_cylinder() {
    // Section IV-C: a/S = 4.5, b/S = 0.5, l/S = 5.0, α = 30° gives R = 0.83 S, H = 1.10 S.
    let e = evaluate(&Design::PAPER, 0.05).unwrap();
    assert!(
        (e.radius_over_s() - 0.83).abs() <= 0.01,
        "R/S = {}",
        e.radius_over_s()
    );
    assert!(
        (e.height_over_s() - 1.10).abs() <= 0.01,
        "H/S = {}",
        e.height_over_s()
    );
    // The same as cpr-model's eq 18.
    let c = usable_cylinder_closed_form(&Design::PAPER.geometry(0.05)).unwrap();
    assert_eq!(c, e.cylinder);
    assert_eq!(e.samples, 62);
    assert!(e.min_mu > 0.0 && e.min_mu <= e.gdi && e.gdi <= 1.0);
}

#[test]
fn objective_is_invariant_under_scaling_of_s() {
    for design in [
        Design::PAPER,
        Design::new(3.0, 0.4, 3.6, 45.0),
        Design::new(4.67, 0.5, 5.0, 34.2),
    ] {
        let small = evaluate(&design, 0.05).unwrap();
        let large = evaluate(&design, 0.2).unwrap();
        for wc in [0.0, 0.5, 1.0] {
            assert!(
                (small.objective(wc) - large.objective(wc)).abs() < 1e-9,
                "{design}: {} vs {}",
                small.objective(wc),
                large.objective(wc)
            );
        }
        assert!((small.radius_over_s() - large.radius_over_s()).abs() < 1e-9);
        assert!((small.height_over_s() - large.height_over_s()).abs() < 1e-9);
    }
}

#[test]
fn mu_statistics_are_cpr_models_mu_at_the_62_samples() {
    let s = 0.05;
    let design = Design::PAPER;
    let e = evaluate(&design, s).unwrap();
    let model = model_of(design.geometry(s)).unwrap();
    let mus: Vec<f64> = sample_positions(&e.cylinder)
        .iter()
        .map(|p| conditioning_index(&model, &inverse_kinematics(&model, p).unwrap()))
        .collect();
    assert_eq!(mus.len(), 62);
    let min = mus.iter().copied().fold(f64::INFINITY, f64::min);
    let mean = mus.iter().sum::<f64>() / 62.0;
    assert!((e.min_mu - min).abs() < 1e-12, "{} vs {min}", e.min_mu);
    assert!((e.gdi - mean).abs() < 1e-12, "{} vs {mean}", e.gdi);
}

#[test]
fn symmetric_fast_path_equals_full_sampling() {
    for design in [
        Design::PAPER,
        Design::new(3.0, 0.4, 3.6, 45.0),
        Design::new(2.5, 1.0, 4.0, 15.0),
        Design::new(4.67, 0.5, 5.0, 34.2),
    ] {
        let fast = evaluate_with(&design, 0.05, Sampling::PAPER);
        let full = evaluate_with(&design, 0.05, Sampling::PAPER_FULL);
        match (fast, full) {
            (Ok(a), Ok(b)) => {
                assert!((a.min_mu - b.min_mu).abs() < 1e-12, "{design}");
                assert!((a.gdi - b.gdi).abs() < 1e-12, "{design}");
                assert_eq!(a.samples, b.samples);
            }
            (Err(a), Err(b)) => assert_eq!(a, b, "{design}"),
            (a, b) => panic!("{design}: {a:?} vs {b:?}"),
        }
    }
}

#[test]
fn objective_depends_on_a_minus_b_only() {
    // The paper's design and (5.0, 1.0, 5.0, 30°) are the same robot for eq 19.
    let paper = evaluate(&Design::PAPER, 0.05).unwrap();
    let shifted = evaluate(&Design::new(5.0, 1.0, 5.0, 30.0), 0.05).unwrap();
    assert!((paper.objective(0.5) - shifted.objective(0.5)).abs() < 1e-9);
    assert!((paper.radius_over_s() - shifted.radius_over_s()).abs() < 1e-9);
    let c = canonical(&Design::new(5.0, 1.0, 5.0, 30.0));
    assert!((c.a_over_s - 4.5).abs() < 1e-12 && (c.b_over_s - 0.5).abs() < 1e-12);
}

#[test]
fn infeasible_designs_get_no_objective() {
    // l ≤ |a − b|: cannot hang below the base.
    assert!(matches!(
        evaluate(&Design::new(5.0, 0.5, 4.0, 30.0), 0.05),
        Err(Infeasible::Geometry(_))
    ));
    // Eq 18 gives no cylinder.
    assert_eq!(
        evaluate(&Design::new(0.5, 0.5, 1.0, 0.0), 0.05).unwrap_err(),
        Infeasible::NoUsableCylinder
    );
    // Eq 18 assumes the nuts at ±S bind where they do for the paper's designs; here they do
    // not, and a sample lies beyond the prismatic limit.
    assert_eq!(
        evaluate(&Design::new(0.5, 0.5, 1.0, 45.0), 0.05).unwrap_err(),
        Infeasible::PrismaticLimit
    );
    // U joints beyond ±22° at a sample.
    assert_eq!(
        evaluate(&Design::new(3.5, 2.0, 3.0, 45.0), 0.05).unwrap_err(),
        Infeasible::UJointLimit
    );
}
