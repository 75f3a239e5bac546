//! Timed runs of the optimisation (a bench binary, not criterion: one grid is a whole run).
//!
//! `cargo bench -p cpr-design --bench grid` (add `-- --fine` for the fine grid).
//! Prints the paper grid at w_c = 0.5 (median of 21 runs), optionally the fine grid, and the
//! cost of the pieces of one design evaluation (IK + limits, μ, eq 18).

use cpr_design::design::{evaluate, model_of, Design};
use cpr_design::optimize::{grid_search, GridSpec};
use cpr_model::inverse_kinematics;
use cpr_model::limits::limit_margins;
use cpr_model::singularity::conditioning_index;
use cpr_model::workspace::usable_cylinder_closed_form;
use indicatif::ProgressBar;
use nalgebra::Vector3;
use std::hint::black_box;
use std::time::Instant;

fn per_call(label: &str, n: usize, mut f: impl FnMut()) {
    let start = Instant::now();
    for _ in 0..n {
        f();
    }
    let ns = start.elapsed().as_secs_f64() * 1e9 / n as f64;
    println!("{label:<44} {ns:10.0} ns");
}

fn main() {
    let fine = std::env::args().any(|a| a == "--fine");
    let bar = ProgressBar::hidden();
    println!("threads: {}", rayon::current_num_threads());
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..21 {
        let o = grid_search(GridSpec::PAPER, &[0.5], None, &bar);
        times.push(o.elapsed_s);
        last = Some(o);
    }
    times.sort_by(f64::total_cmp);
    let o = last.unwrap();
    let median = times[times.len() / 2];
    println!(
        "paper grid, wc = 0.5: {} designs ({} feasible), median {:.4} s (min {:.4} s) = {:.0} designs/s",
        o.designs_evaluated,
        o.feasible,
        median,
        times[0],
        o.designs_evaluated as f64 / median
    );
    if fine {
        let o = grid_search(GridSpec::FINE, &[0.5], None, &bar);
        println!(
            "fine grid, wc = 0.5: {} designs ({} feasible), {:.2} s = {:.0} designs/s",
            o.designs_evaluated,
            o.feasible,
            o.elapsed_s,
            o.designs_evaluated as f64 / o.elapsed_s
        );
    }
    // The pieces, single-threaded.
    let design = Design::PAPER;
    let model = model_of(design.geometry(0.05)).unwrap();
    let e = evaluate(&design, 0.05).unwrap();
    let p = Vector3::new(
        0.6 * e.cylinder.radius,
        0.1 * e.cylinder.radius,
        e.cylinder.z_bottom,
    );
    let c = inverse_kinematics(&model, &p).unwrap();
    per_call("inverse kinematics", 1_000_000, || {
        black_box(inverse_kinematics(&model, black_box(&p)).ok());
    });
    per_call("limit margins (prismatic + U joint)", 1_000_000, || {
        black_box(limit_margins(&model, black_box(&c)));
    });
    per_call("conditioning index mu (J_oh, 6x6 eigen)", 200_000, || {
        black_box(conditioning_index(&model, black_box(&c)));
    });
    per_call("usable cylinder, eq 18 closed form", 100_000, || {
        black_box(usable_cylinder_closed_form(black_box(model.geometry())).ok());
    });
    per_call("one feasible design (22 configurations)", 20_000, || {
        black_box(evaluate(black_box(&design), 0.05).ok());
    });
    per_call("one infeasible design (l <= |a - b|)", 1_000_000, || {
        black_box(evaluate(black_box(&Design::new(5.0, 0.5, 1.0, 30.0)), 0.05).ok());
    });
}
