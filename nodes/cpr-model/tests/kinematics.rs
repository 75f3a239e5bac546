//! Inverse and forward kinematics: FK∘IK = identity over the reachable workspace, IK∘FK on
//! joint space, errors instead of NaN, and the validation of impossible geometries.

mod common;

use common::{prototype, reachable_point};
use cpr_model::kinematics::{forward_kinematics_from_screw_angles, screw_angles_at};
use cpr_model::limits::{limit_margins, ujoint_angles};
use cpr_model::{
    forward_kinematics, inverse_kinematics, Geometry, ModelError, RobotModel, RobotParams,
};
use nalgebra::Vector3;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn fk_of_ik_is_identity(p in reachable_point()) {
        let model = prototype();
        let ik = inverse_kinematics(model, &p).unwrap();
        let fk = forward_kinematics(model, &ik.nut_displacements).unwrap();
        prop_assert!((fk.platform_position - p).norm() < 1e-9, "{p:?} -> {fk:?}");
        for i in 0..3 {
            prop_assert!((fk.leg_directions[i] - ik.leg_directions[i]).norm() < 1e-9);
        }
        // The legs have length l and hang below the nuts (the assembly mode).
        for (i, limb) in model.limbs.iter().enumerate() {
            let b = p + limb.platform_offset;
            let c = limb.rail_origin + ik.nut_displacements[i] * limb.rail_direction;
            prop_assert!(((b - c).norm() - model.geometry().leg_length).abs() < 1e-12);
            prop_assert!(b.z < c.z);
            prop_assert!(ik.leg_directions[i].dot(&limb.rail_direction) < 0.0);
        }
    }

    #[test]
    fn ik_of_fk_is_identity_in_screw_angles(d in prop::array::uniform3(-0.05f64..0.05)) {
        let model = prototype();
        let theta = model.screw_angles(&Vector3::from(d));
        let fk = forward_kinematics_from_screw_angles(model, &theta).unwrap();
        // Every nut position within ±S is reachable with the prototype; IK must give it back
        // (the FK assembly mode is the IK root).
        let back = screw_angles_at(model, &fk.platform_position).unwrap();
        prop_assert!((back - theta).norm() < 1e-7 * (1.0 + theta.norm()), "{theta:?} -> {back:?}");
    }

    #[test]
    fn ik_never_yields_nan(x in -1.0f64..1.0, y in -1.0f64..1.0, z in -1.0f64..1.0) {
        match inverse_kinematics(prototype(), &Vector3::new(x, y, z)) {
            Ok(c) => prop_assert!(c.nut_displacements.iter().all(|d| d.is_finite())),
            Err(e) => prop_assert!(matches!(e, ModelError::UnreachablePosition { .. }), "{:?}", e),
        }
    }

    #[test]
    fn fk_never_yields_nan(d in prop::array::uniform3(-1.0f64..1.0)) {
        match forward_kinematics(prototype(), &Vector3::from(d)) {
            Ok(c) => prop_assert!(c.platform_position.iter().all(|v| v.is_finite())),
            Err(e) => prop_assert!(matches!(e, ModelError::UnreachableJoints | ModelError::DegenerateConfiguration), "{:?}", e),
        }
    }
}

#[test]
fn home_is_mid_stroke_with_zero_ujoint_angles() {
    let model = prototype();
    let home = inverse_kinematics(model, &model.home_position()).unwrap();
    assert!(home.nut_displacements.norm() < 1e-12);
    for angles in ujoint_angles(model, &home) {
        assert!(angles[0].abs() < 1e-12 && angles[1].abs() < 1e-12);
    }
    let margins = limit_margins(model, &home);
    assert!((margins.prismatic - 0.05).abs() < 1e-12);
    assert!((margins.ujoint - 22f64.to_radians()).abs() < 1e-12);
}

#[test]
fn raising_all_nuts_raises_the_platform_and_tilts_the_legs_in_their_plane() {
    // On the axis the legs stay in their vertical planes: ψ_1 = 0 and ψ_2 equals the change of
    // the leg's angle in that plane.
    let model = prototype();
    let c = forward_kinematics(model, &Vector3::repeat(0.05)).unwrap();
    assert!(c.platform_position.x.abs() < 1e-12 && c.platform_position.y.abs() < 1e-12);
    assert!(c.platform_position.z > model.home_position().z);
    let g = model.geometry();
    let tilt = |horizontal: f64| (horizontal / g.leg_length).asin();
    let expected = tilt(0.130 + 0.05 * g.rail_angle.cos()) - tilt(0.130);
    for angles in ujoint_angles(model, &c) {
        assert!(angles[0].abs() < 1e-9);
        assert!(
            (angles[1].abs() - expected).abs() < 1e-9,
            "{angles:?} vs {expected}"
        );
    }
}

#[test]
fn unreachable_targets_are_errors() {
    let model = prototype();
    assert!(matches!(
        inverse_kinematics(model, &Vector3::new(0.0, 0.0, -0.5)),
        Err(ModelError::UnreachablePosition { .. })
    ));
    assert!(matches!(
        inverse_kinematics(model, &Vector3::new(f64::NAN, 0.0, -0.1)),
        Err(ModelError::NonFiniteInput { .. })
    ));
    assert!(matches!(
        forward_kinematics(model, &Vector3::new(0.0, f64::INFINITY, 0.0)),
        Err(ModelError::NonFiniteInput { .. })
    ));
    assert!(matches!(
        forward_kinematics(model, &Vector3::new(1.0, -1.0, 1.0)),
        Err(ModelError::UnreachableJoints)
    ));
}

#[test]
fn impossible_geometries_are_rejected_with_the_parameter_named() {
    type Breakage = fn(&mut Geometry);
    let cases: [(&str, Breakage); 8] = [
        ("geometry.leg_length", |g| g.leg_length = 0.12),
        ("geometry.leg_length", |g| g.leg_length = 0.13),
        ("geometry.rail_angle", |g| g.rail_angle = -0.1),
        ("geometry.rail_angle", |g| g.rail_angle = 1.6),
        ("geometry.base_radius", |g| g.base_radius = 0.0),
        ("geometry.platform_radius", |g| g.platform_radius = -0.02),
        ("geometry.half_stroke", |g| g.half_stroke = 0.0),
        ("geometry.leg_length", |g| g.leg_length = f64::NAN),
    ];
    for (name, break_it) in cases {
        let mut params = RobotParams::prototype();
        break_it(&mut params.geometry);
        match RobotModel::new(params) {
            Err(ModelError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("expected {name} rejected, got {other:?}"),
        }
    }
    let mut params = RobotParams::prototype();
    params.dynamics.nut_mass = -1.0;
    assert!(matches!(
        RobotModel::new(params),
        Err(ModelError::InvalidParameter {
            name: "dynamics.nut_mass",
            ..
        })
    ));
    // The boundary values of α are buildable robots (both are constraint-singular).
    for alpha in [0.0, std::f64::consts::FRAC_PI_2] {
        let mut params = RobotParams::prototype();
        params.geometry.rail_angle = alpha;
        assert!(RobotModel::new(params).is_ok());
    }
    let message = RobotModel::new(RobotParams {
        geometry: Geometry {
            leg_length: 0.1,
            ..Geometry::prototype()
        },
        ..RobotParams::prototype()
    })
    .unwrap_err()
    .to_string();
    assert!(
        message.contains("geometry.leg_length") && message.contains("|a − b|"),
        "{message}"
    );
}
