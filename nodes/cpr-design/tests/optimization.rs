//! The paper's grid end to end through the library (Section IV-C).

use cpr_design::design::{evaluate, Design};
use cpr_design::optimize::{
    grid_search, objective_key, optimize, DeSettings, Grid, GridSpec, Requirement,
};
use indicatif::ProgressBar;

fn hidden(_: &str) -> ProgressBar {
    ProgressBar::hidden()
}

#[test]
fn grid_specs() {
    assert_eq!(GridSpec::PAPER.len(), 10 * 10 * 9 * 7);
    assert_eq!(GridSpec::FINE.len(), 46 * 46 * 41 * 31);
    let custom = GridSpec::parse("0.25, 0.25,0.25,5").unwrap();
    assert_eq!(custom.len(), 19 * 19 * 17 * 19);
    assert_eq!(GridSpec::parse("paper").unwrap(), GridSpec::PAPER);
    for bad in [
        "",
        "coarse",
        "0.5,0.5,0.5",
        "0.5,0.5,0.5,0",
        "0.5,x,0.5,15",
        "1e-6,1e-6,1e-6,1e-6",
        "0.5,0.5,0.5,NaN",
    ] {
        assert!(GridSpec::parse(bad).is_err(), "{bad}");
    }
    let grid = Grid::new(GridSpec::PAPER);
    let paper_index = (0..grid.len())
        .find(|&i| grid.design(i) == Design::PAPER)
        .expect("the paper design is a node of the paper grid");
    assert_eq!(grid.design(paper_index), Design::PAPER);
    assert_eq!(grid.design(0), Design::new(0.5, 0.5, 1.0, 0.0));
    assert_eq!(
        grid.design(grid.len() - 1),
        Design::new(5.0, 5.0, 5.0, 90.0)
    );
}

#[test]
fn paper_grid_wc_half_gives_the_papers_design() {
    let (outcome, optima) = optimize(
        GridSpec::PAPER,
        &[0.5],
        None,
        Some(&DeSettings::default()),
        &hidden,
    );
    assert_eq!(outcome.designs_evaluated, 6300);
    assert!(outcome.feasible > 100 && outcome.feasible < 6300);
    let o = &optima[0];
    let grid_best = o.grid_best.unwrap();
    let paper = o.paper.unwrap();
    // The paper's design is the grid's best (tied with (5.0, 1.0, 5.0, 30°): same a − b).
    assert_eq!(grid_best.evaluation.design, Design::PAPER);
    assert_eq!(o.paper_rank, Some(1));
    assert_eq!(
        objective_key(grid_best.objective),
        objective_key(paper.objective(0.5))
    );
    assert!((paper.radius_over_s() - 0.83).abs() <= 0.01);
    assert!((paper.height_over_s() - 1.10).abs() <= 0.01);
    // The refinement is at least as good as the grid, feasible and within the bounds.
    let (best_objective, best) = o.best().unwrap();
    assert!(best_objective >= grid_best.objective);
    assert!(best.design.within_bounds());
    let again = evaluate(&best.design, 0.1).unwrap();
    assert!((again.objective(0.5) - best_objective).abs() < 1e-9);
}

#[test]
fn optimisation_is_deterministic() {
    let run = || {
        let (_, optima) = optimize(
            GridSpec::PAPER,
            &[0.25],
            None,
            Some(&DeSettings {
                generations: 30,
                ..DeSettings::default()
            }),
            &hidden,
        );
        optima[0].best().unwrap()
    };
    assert_eq!(run(), run());
}

#[test]
fn weight_sweep_in_one_pass_matches_single_runs() {
    let bar = ProgressBar::hidden();
    let sweep = grid_search(GridSpec::PAPER, &[0.0, 1.0], None, &bar);
    for (w, wc) in [0.0, 1.0].into_iter().enumerate() {
        let single = grid_search(GridSpec::PAPER, &[wc], None, &bar);
        assert_eq!(sweep.weights[w].top, single.weights[0].top);
        assert_eq!(
            sweep.weights[w].better_than_paper,
            single.weights[0].better_than_paper
        );
    }
}

#[test]
fn requirement_filters_designs() {
    let bar = ProgressBar::hidden();
    let r = Requirement {
        min_radius_over_s: 0.85,
        min_height_over_s: 1.2,
    };
    let outcome = grid_search(GridSpec::PAPER, &[0.5], Some(&r), &bar);
    for t in &outcome.weights[0].top {
        assert!(t.evaluation.radius_over_s() >= 0.85 && t.evaluation.height_over_s() >= 1.2);
    }
    // The paper design (R = 0.83 S) does not qualify.
    assert!(outcome.paper.is_none());
}
