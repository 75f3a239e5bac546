//! Reachable workspace: symmetry, cross-sections (grid against polygon / Green's theorem),
//! and the usable cylinder inside them.

mod common;

use common::{prototype, prototype_bounds, reachable_point};
use cpr_model::workspace::{
    column_intervals, cross_section_grid, cross_section_polygon, is_reachable, polygon_area,
    usable_cylinder_closed_form,
};
use nalgebra::{Rotation3, Vector3};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn workspace_has_the_120_degree_symmetry_of_the_limbs(x in -0.1f64..0.1, y in -0.1f64..0.1, z in -0.2f64..-0.03) {
        let model = prototype();
        let p = Vector3::new(x, y, z);
        let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), 2.0 * std::f64::consts::PI / 3.0);
        prop_assert_eq!(is_reachable(model, &p), is_reachable(model, &(turn * p)));
    }

    #[test]
    fn reachable_points_lie_in_their_column_intervals(p in reachable_point()) {
        let b = prototype_bounds();
        let intervals = column_intervals(prototype(), p.x, p.y, b.min.z, b.max.z, 200);
        prop_assert!(intervals.iter().any(|(lo, hi)| *lo <= p.z + 1e-9 && p.z <= *hi + 1e-9), "{p:?} {intervals:?}");
    }
}

#[test]
fn cross_section_grid_and_polygon_agree() {
    let model = prototype();
    let u = usable_cylinder_closed_form(model.geometry()).unwrap();
    let bounds = prototype_bounds();
    for z in [u.z_top, 0.5 * (u.z_top + u.z_bottom), u.z_bottom] {
        let grid = cross_section_grid(model, z, 200, bounds);
        let polygon = cross_section_polygon(model, z, 720, 0.3).unwrap();
        let green = polygon_area(&polygon);
        assert!(
            (grid.area - green).abs() < 0.02 * green,
            "z = {z}: grid {} vs polygon {green}",
            grid.area
        );
        // The usable cylinder's disk fits in every section of its height range.
        let inner = polygon
            .iter()
            .map(|(x, y)| x.hypot(*y))
            .fold(f64::INFINITY, f64::min);
        assert!(
            inner >= u.radius - 1e-6,
            "z = {z}: section inradius {inner} < R = {}",
            u.radius
        );
        assert!(green > std::f64::consts::PI * u.radius * u.radius);
    }
}

#[test]
fn sections_above_and_below_the_workspace_are_empty() {
    let model = prototype();
    let bounds = prototype_bounds();
    for z in [bounds.max.z + 0.01, bounds.min.z - 0.01] {
        assert!(cross_section_polygon(model, z, 36, 0.3).is_none());
        assert_eq!(cross_section_grid(model, z, 50, bounds).area, 0.0);
    }
}
