//! Prints the paper's workspace numbers for the prototype (Table I): reachable height,
//! usable cylinder by eq 18 and by direct search. `cargo run --release --example prototype_numbers`
use cpr_model::workspace::{
    reachable_workspace, usable_cylinder_closed_form, usable_cylinder_search, CylinderSearch,
};
use cpr_model::RobotModel;
use std::time::Instant;

fn main() {
    let model = RobotModel::prototype();
    let t = Instant::now();
    let eq18 = usable_cylinder_closed_form(model.geometry());
    println!("eq 18: {eq18:?} ({:?})", t.elapsed());
    let t = Instant::now();
    let reach = reachable_workspace(&model, 60);
    println!(
        "reachable: height {:.2} mm, volume {:.1} cm³, z [{:.2}, {:.2}] mm ({:?})",
        reach.height * 1e3,
        reach.volume * 1e6,
        reach.z_min * 1e3,
        reach.z_max * 1e3,
        t.elapsed()
    );
    let t = Instant::now();
    let search = usable_cylinder_search(&model, &CylinderSearch::default());
    println!("search: {search:?} ({:?})", t.elapsed());
}
