//! Screw-theory analysis (eq 6–16): reciprocity of J_c and J_a with the limb joint screws,
//! the overall Jacobian, μ ∈ [0, 1], and μ → 0 at constructed singularities of each kind.

mod common;

use common::{direction, prototype, reachable_point};
use cpr_model::jacobian::velocity_jacobian;
use cpr_model::singularity::{
    actuation_jacobian, classify, conditioning_index, constraint_jacobian,
    homogeneous_overall_jacobian, limb_joint_twists, overall_jacobian,
};
use cpr_model::{inverse_kinematics, RobotModel, RobotParams};
use nalgebra::{SMatrix, Vector3, Vector6};
use proptest::prelude::*;

fn translation(v: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn constraint_and_actuation_wrenches_are_reciprocal_to_the_joint_screws(p in reachable_point()) {
        let model = prototype();
        let c = inverse_kinematics(model, &p).unwrap();
        let jc = constraint_jacobian(model, &c);
        let ja = actuation_jacobian(model, &c);
        for limb in 0..3 {
            let twists = limb_joint_twists(model, &c, limb);
            let jq = c.leg_directions[limb].dot(&model.limbs[limb].rail_direction);
            for (j, t) in twists.iter().enumerate() {
                // eq 7–8: the couple r_i does no work on any joint of limb i.
                prop_assert!((jc.row(limb) * t)[0].abs() < 1e-12);
                // eq 10–11: the leg force does no work on the passive joints, and l_i0·d_i0 on the actuated one.
                let expected = if j == 0 { jq } else { 0.0 };
                prop_assert!(((ja.row(limb) * t)[0] - expected).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn every_limb_generates_the_platform_translation(p in reachable_point(), v in direction()) {
        // eq 6: T = [v; 0] is a combination of the five joint twists of each limb, whose
        // prismatic rate is the Jacobian's ḋ_i (eq 5).
        let model = prototype();
        let c = inverse_kinematics(model, &p).unwrap();
        let qdot = velocity_jacobian(model, &c).unwrap() * v;
        for limb in 0..3 {
            let twists = limb_joint_twists(model, &c, limb);
            let a = SMatrix::<f64, 6, 5>::from_columns(&twists);
            let rates = (a.transpose() * a).cholesky().unwrap().solve(&(a.transpose() * translation(&v)));
            prop_assert!((a * rates - translation(&v)).norm() < 1e-9);
            prop_assert!((rates[0] - qdot[limb]).abs() < 1e-9 * (1.0 + qdot[limb].abs()));
        }
    }

    #[test]
    fn overall_jacobian_maps_twists_to_expanded_joint_rates(p in reachable_point(), v in direction(), w in direction()) {
        let model = prototype();
        let c = inverse_kinematics(model, &p).unwrap();
        let jo = overall_jacobian(model, &c).unwrap();
        let qdot = velocity_jacobian(model, &c).unwrap() * v;
        // eq 13: J_o [v; 0] = [q̇; 0].
        let out = jo * translation(&v);
        prop_assert!((out.fixed_rows::<3>(0) - qdot).norm() < 1e-9);
        prop_assert!(out.fixed_rows::<3>(3).norm() < 1e-12);
        // eq 8: a rotation is not a feasible twist: J_c reacts to it.
        let rotation = Vector6::new(0.0, 0.0, 0.0, w.x, w.y, w.z);
        let report = classify(model, &c, 1e-6);
        prop_assert!((constraint_jacobian(model, &c) * rotation).norm() >= 0.5 * report.constraint_margin);
    }

    #[test]
    fn conditioning_index_lies_in_unit_interval(p in reachable_point()) {
        let model = prototype();
        let c = inverse_kinematics(model, &p).unwrap();
        let report = classify(model, &c, 1e-6);
        prop_assert!(report.conditioning_index > 0.0 && report.conditioning_index <= 1.0);
        // μ = σ_min/σ_max, cross-checked with an SVD of J_oh.
        let joh = homogeneous_overall_jacobian(model, &c).unwrap();
        let sv = joh.singular_values();
        let mu = sv.min() / sv.max();
        prop_assert!((mu - report.conditioning_index).abs() < 1e-8, "{mu} vs {}", report.conditioning_index);
        prop_assert!(report.kinds.is_regular());
        for m in [report.inverse_margin, report.architecture_margin, report.constraint_margin] {
            prop_assert!(m > 0.0 && m <= 1.0 + 1e-12);
        }
    }
}

#[test]
fn inverse_singularity_at_the_edge_of_reach() {
    // Walk out from home (joint limits ignored) to where eq 1 loses its root: there a leg
    // is ⟂ its rail, det J_q → 0 and μ → 0.
    let model = prototype();
    let home = model.home_position();
    for direction in [
        Vector3::new(1.0, 0.0, 0.3),
        Vector3::new(-0.2, 1.0, -0.5),
        Vector3::new(0.0, 0.0, -1.0),
    ] {
        let (mut inside, mut outside) = (0.0, 1.0);
        for _ in 0..200 {
            let mid = 0.5 * (inside + outside);
            if inverse_kinematics(model, &(home + direction * mid)).is_ok() {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        let edge = inverse_kinematics(model, &(home + direction * inside)).unwrap();
        let report = classify(model, &edge, 1e-6);
        assert!(report.kinds.inverse, "{report:?}");
        assert!(report.conditioning_index < 1e-4, "{report:?}");
        assert!(velocity_jacobian(model, &edge)
            .map(|j| j.norm() > 1e5)
            .unwrap_or(true));
        let regular = inverse_kinematics(model, &(home + direction * inside * 0.5)).unwrap();
        assert!(conditioning_index(model, &regular) > 100.0 * report.conditioning_index);
    }
}

#[test]
fn architecture_singularity_with_parallel_legs() {
    // a = b: at home the three legs are vertical and parallel; the leg forces cannot resist
    // a horizontal push.
    let mut params = RobotParams::prototype();
    params.geometry.platform_radius = params.geometry.base_radius;
    let model = RobotModel::new(params).unwrap();
    let home = inverse_kinematics(&model, &model.home_position()).unwrap();
    let report = classify(&model, &home, 1e-9);
    assert!(
        report.kinds.architecture && !report.kinds.inverse,
        "{report:?}"
    );
    assert!(report.conditioning_index < 1e-9, "{report:?}");
    // Close to it, μ is small and grows with the distance.
    let mu = |b: f64| {
        let mut p = RobotParams::prototype();
        p.geometry.platform_radius = b;
        let m = RobotModel::new(p).unwrap();
        conditioning_index(&m, &inverse_kinematics(&m, &m.home_position()).unwrap())
    };
    assert!(mu(0.149) < mu(0.14) && mu(0.14) < mu(0.10));
    assert!(mu(0.1499) < 1e-2);
}

#[test]
fn constraint_singularity_with_vertical_or_horizontal_rails() {
    // α = 90°: all constraint couples r_i are vertical (parallel); α = 0: all horizontal
    // (coplanar). Either way the platform gains a rotation.
    for alpha in [std::f64::consts::FRAC_PI_2, 0.0] {
        let mut params = RobotParams::prototype();
        params.geometry.rail_angle = alpha;
        let model = RobotModel::new(params).unwrap();
        let home = inverse_kinematics(&model, &model.home_position()).unwrap();
        let report = classify(&model, &home, 1e-9);
        assert!(report.kinds.constraint, "α = {alpha}: {report:?}");
        assert!(report.conditioning_index < 1e-9, "α = {alpha}: {report:?}");
    }
    let mu = |degrees: f64| {
        let mut p = RobotParams::prototype();
        p.geometry.rail_angle = degrees.to_radians();
        let m = RobotModel::new(p).unwrap();
        conditioning_index(&m, &inverse_kinematics(&m, &m.home_position()).unwrap())
    };
    assert!(mu(89.9) < mu(80.0) && mu(80.0) < mu(60.0));
    assert!(mu(0.1) < mu(10.0));
    assert!(mu(89.99) < 1e-3 && mu(0.01) < 1e-3);
}
