//! The numbers the paper reports for its prototype (Tables I and II, the workspace of Section III).

use cpr_model::params::PARAMETER_NAMES;
use cpr_model::workspace::{
    reachable_workspace, usable_cylinder_closed_form, usable_cylinder_search, CylinderSearch,
};
use cpr_model::{RobotModel, RobotParams};

const MM: f64 = 1e-3;

#[test]
fn usable_cylinder_of_eq18_is_the_papers() {
    let u = usable_cylinder_closed_form(&cpr_model::Geometry::prototype()).unwrap();
    assert!(
        (u.radius - 45.7 * MM).abs() <= 0.3 * MM,
        "R = {} mm",
        u.radius / MM
    );
    assert!(
        (u.height - 48.9 * MM).abs() <= 0.3 * MM,
        "H = {} mm",
        u.height / MM
    );
    assert!((u.volume - std::f64::consts::PI * u.radius.powi(2) * u.height).abs() < 1e-15);
}

#[test]
fn usable_cylinder_at_the_maximum_of_eq18_volume() {
    // ∂V/∂R = 0: a small step either way lowers π R² H.
    let g = cpr_model::Geometry::prototype();
    let u = usable_cylinder_closed_form(&g).unwrap();
    let volume = |r: f64| {
        let (sa, ca) = g.rail_angle.sin_cos();
        let (a, b, l, s) = (
            g.base_radius,
            g.platform_radius,
            g.leg_length,
            g.half_stroke,
        );
        let z1 = s * sa - (l * l - (r - a - s * ca + b).powi(2)).sqrt();
        let z2 = -s * sa - (l * l - (r + a - s * ca - b).powi(2)).sqrt();
        std::f64::consts::PI * r * r * (z1 - z2)
    };
    assert!(volume(u.radius) > volume(u.radius + 0.5 * MM));
    assert!(volume(u.radius) > volume(u.radius - 0.5 * MM));
}

#[test]
fn direct_search_finds_the_same_cylinder_as_eq18() {
    let model = RobotModel::prototype();
    let closed = usable_cylinder_closed_form(model.geometry()).unwrap();
    let searched = usable_cylinder_search(&model, &CylinderSearch::default()).unwrap();
    assert!(
        (searched.radius - closed.radius).abs() < 0.3 * MM,
        "{searched:?} vs {closed:?}"
    );
    assert!(
        (searched.height - closed.height).abs() < 0.1 * MM,
        "{searched:?} vs {closed:?}"
    );
    assert!((searched.z_top - closed.z_top).abs() < 0.1 * MM);
}

#[test]
fn reachable_height_is_the_papers() {
    let w = reachable_workspace(&RobotModel::prototype(), 40);
    let paper = 152.1 * MM;
    assert!(
        (w.height - paper).abs() <= 0.01 * paper,
        "height {} mm",
        w.height / MM
    );
    // The usable cylinder lies inside the reachable range.
    let u = usable_cylinder_closed_form(&cpr_model::Geometry::prototype()).unwrap();
    assert!(w.z_max > u.z_top && w.z_min < u.z_bottom);
    assert!(w.volume > std::f64::consts::PI * u.radius.powi(2) * u.height);
}

#[test]
fn prototype_yaml_holds_tables_one_and_two() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../params/prototype.yaml");
    let file = cpr_params::ParameterFile::load(std::path::Path::new(path)).unwrap();
    let values = file.parameters_for("/cpr/cpr_controller");
    for name in PARAMETER_NAMES {
        assert!(values.contains_key(name), "{name} missing from {path}");
    }
    let params =
        RobotParams::from_lookup(|name| values.get(name).and_then(|v| v.as_f64())).unwrap();
    let table = RobotParams::prototype();
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    let (g, t) = (params.geometry, table.geometry);
    assert!(close(g.base_radius, 0.150) && close(g.platform_radius, 0.020));
    assert!(close(g.leg_length, 0.180) && close(g.half_stroke, 0.050));
    assert!(close(g.rail_angle, t.rail_angle) && close(g.ujoint_limit, t.ujoint_limit));
    assert_eq!(params.dynamics, table.dynamics);
    // Home: (0, 0, −√(l² − (a−b)²)) = −124.5 mm for Table I.
    let model = RobotModel::new(params).unwrap();
    assert!((model.home_position().z + 124.499 * MM).abs() < 0.01 * MM);
}
