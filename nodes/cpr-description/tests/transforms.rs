//! The transforms close the chain: composed along the URDF tree they put the platform where
//! forward kinematics does, every leg from its nut's U joint C_i to its platform joint B_i,
//! over random reachable configurations of the prototype and of the 60 mm guideline design.

#[path = "../examples/support/cases.rs"]
mod cases;

use cpr_description::tree::{LEG_LINKS, NUT_LINKS, PLATFORM_LINK, RAIL_LINKS};
use cpr_description::{params_from_yaml, skeleton, Description, MOVING_JOINT_NAMES};
use cpr_model::kinematics::inverse_kinematics;
use cpr_model::workspace::{is_reachable, workspace_bounds, WorkspaceBounds};
use cpr_model::{ModelError, RobotModel, RobotParams};
use nalgebra::Vector3;
use proptest::prelude::*;
use std::f64::consts::PI;
use std::sync::OnceLock;

const METRE_TOLERANCE: f64 = 1e-9;

struct Robot {
    description: Description,
    bounds: WorkspaceBounds,
}

fn robot(params: RobotParams) -> Robot {
    let model = RobotModel::new(params).unwrap();
    Robot {
        description: Description::new(model).unwrap(),
        bounds: workspace_bounds(&model),
    }
}

fn prototype() -> &'static Robot {
    static ROBOT: OnceLock<Robot> = OnceLock::new();
    ROBOT.get_or_init(|| robot(RobotParams::prototype()))
}

fn guideline() -> &'static Robot {
    static ROBOT: OnceLock<Robot> = OnceLock::new();
    ROBOT.get_or_init(|| {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../params/guideline.yaml");
        let text = std::fs::read_to_string(path).unwrap();
        robot(params_from_yaml(&text, path).unwrap())
    })
}

/// A reachable platform position from three fractions of the workspace's bounding box.
fn position(robot: &Robot, f: [f64; 3]) -> Vector3<f64> {
    let b = &robot.bounds;
    b.min + (b.max - b.min).component_mul(&Vector3::from(f))
}

/// Checks one configuration, given by its platform position, as the /tf publisher sees it:
/// IK to screw angles, then `link_poses` of those angles.
fn check_configuration(robot: &Robot, p: &Vector3<f64>) -> Result<(), TestCaseError> {
    let d = &robot.description;
    let model = d.model();
    let theta = model.screw_angles(&inverse_kinematics(model, p).unwrap().nut_displacements);
    let poses = d.link_poses(&theta).unwrap();
    let world = cases::world_poses(d, &poses);
    let fk = poses.configuration;
    prop_assert!((fk.platform_position - p).norm() < METRE_TOLERANCE);

    let platform = world[PLATFORM_LINK];
    prop_assert!((platform.translation.vector - fk.platform_position).norm() < METRE_TOLERANCE);
    prop_assert!(
        platform.rotation.angle() < 1e-12,
        "the platform must not turn"
    );
    let l = model.geometry().leg_length;
    for i in 0..3 {
        let limb = &model.limbs[i];
        let c = limb.rail_origin + fk.nut_displacements[i] * limb.rail_direction;
        let b = fk.platform_position + limb.platform_offset;
        let nut = world[NUT_LINKS[i]];
        prop_assert!((nut.translation.vector - c).norm() < METRE_TOLERANCE);
        let leg = world[LEG_LINKS[i]];
        prop_assert!((leg.translation.vector - c).norm() < METRE_TOLERANCE);
        let far_end = leg * nalgebra::Point3::new(l, 0.0, 0.0);
        prop_assert!(
            (far_end.coords - b).norm() < METRE_TOLERANCE,
            "leg {} ends {:e} m from B_i",
            i + 1,
            (far_end.coords - b).norm()
        );
    }
    for t in &poses.transforms {
        prop_assert!((t.rotation.quaternion().norm() - 1.0).abs() < 1e-12);
        let [x, y, z, w] = t.quaternion_xyzw();
        prop_assert!(((x * x + y * y + z * z + w * w).sqrt() - 1.0).abs() < 1e-12);
    }
    // A reachable configuration lies within every URDF joint limit.
    for (joint, (name, q)) in d.tree().moving.iter().zip(poses.joint_values) {
        prop_assert_eq!(joint.name, name);
        let (lower, upper) = joint.limits.unwrap();
        prop_assert!(
            lower <= q && q <= upper,
            "{} = {} outside [{}, {}]",
            name,
            q,
            lower,
            upper
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, max_global_rejects: 4000, ..ProptestConfig::default() })]

    #[test]
    fn tree_closes_every_loop_of_the_prototype(f in prop::array::uniform3(0.0f64..1.0)) {
        let robot = prototype();
        let p = position(robot, f);
        prop_assume!(is_reachable(robot.description.model(), &p));
        check_configuration(robot, &p)?;
    }

    #[test]
    fn tree_closes_every_loop_of_the_guideline_design(f in prop::array::uniform3(0.0f64..1.0)) {
        let robot = guideline();
        let p = position(robot, f);
        prop_assume!(is_reachable(robot.description.model(), &p));
        check_configuration(robot, &p)?;
    }

    #[test]
    fn nut_joint_values_are_the_screw_angles_times_lead_over_two_pi(
        f in prop::array::uniform3(0.0f64..1.0)
    ) {
        let robot = prototype();
        let p = position(robot, f);
        prop_assume!(is_reachable(robot.description.model(), &p));
        let model = robot.description.model();
        let theta = model.screw_angles(&inverse_kinematics(model, &p).unwrap().nut_displacements);
        let poses = robot.description.link_poses(&theta).unwrap();
        let lead = model.params.dynamics.screw_lead;
        for i in 0..3 {
            prop_assert_eq!(poses.joint_values[i].0, format!("nut_{}_displacement", i + 1));
            prop_assert!((poses.joint_values[i].1 - lead * theta[i] / (2.0 * PI)).abs() < 1e-15);
        }
    }
}

#[test]
fn every_joint_is_zero_at_home() {
    for robot in [prototype(), guideline()] {
        let d = &robot.description;
        let poses = d.link_poses(&Vector3::zeros()).unwrap();
        for (name, q) in poses.joint_values {
            assert!(q.abs() < 1e-12, "{name} = {q} at home");
        }
        let names: Vec<_> = poses.joint_values.iter().map(|(n, _)| *n).collect();
        assert_eq!(names, MOVING_JOINT_NAMES);
        let world = cases::world_poses(d, &poses);
        let home = d.model().home_position();
        assert!((world[PLATFORM_LINK].translation.vector - home).norm() < 1e-12);
    }
}

#[test]
fn rails_start_at_a_i_and_run_along_d_i0_in_tf_static() {
    let d = &prototype().description;
    let model = d.model();
    let statics = d.static_transforms();
    for i in 0..3 {
        let t = &statics[i];
        assert_eq!((t.parent, t.child), ("cpr_base", RAIL_LINKS[i]));
        let limb = &model.limbs[i];
        assert!((t.translation - limb.rail_origin).norm() < 1e-15);
        assert!((t.rotation * Vector3::x() - limb.rail_direction).norm() < 1e-15);
        // Limb i at azimuth 2πi/3 (README.md, Conventions), rail origin on the circle of radius a.
        let azimuth = t.translation.y.atan2(t.translation.x);
        let expected = 2.0 * PI * i as f64 / 3.0;
        assert!((azimuth - expected).sin().abs() < 1e-15 && (azimuth - expected).cos() > 0.0);
        assert!((t.translation.norm() - model.geometry().base_radius).abs() < 1e-15);
    }
}

#[test]
fn sixteen_links_hang_from_cpr_base_each_by_one_joint() {
    let d = &prototype().description;
    let poses = d.link_poses(&Vector3::new(1.0, -2.0, 3.0)).unwrap();
    let world = cases::world_poses(d, &poses);
    assert_eq!(world.len(), 16);
    assert_eq!(d.static_transforms().len() + poses.transforms.len(), 15);
}

#[test]
fn non_finite_or_unreachable_screw_angles_are_refused() {
    let d = &prototype().description;
    assert_eq!(
        d.link_poses(&Vector3::new(f64::NAN, 0.0, 0.0)).unwrap_err(),
        ModelError::NonFiniteInput {
            what: "screw angles"
        }
    );
    // Nuts 10 m apart along their rails: the leg spheres cannot meet.
    let far = d.model().screw_angles(&Vector3::new(10.0, -10.0, 0.0));
    assert!(d.link_poses(&far).is_err());
    assert!(skeleton(d.model(), &far).is_err());
}

#[test]
fn skeleton_legs_have_length_l_and_nuts_lie_on_their_rails() {
    let model = prototype().description.model();
    let theta = Vector3::new(5.0, -3.0, 1.0);
    let s = skeleton(model, &theta).unwrap();
    let d = model.nut_displacements(&theta);
    let l = model.geometry().leg_length;
    for i in 0..3 {
        assert!(((s.platform_joints[i] - s.nut_joints[i]).norm() - l).abs() < 1e-12);
        let along = s.nut_joints[i] - s.rail_points[i];
        assert!((along - d[i] * model.limbs[i].rail_direction).norm() < 1e-15);
        assert!(
            (s.platform_joints[i] - s.platform - model.limbs[i].platform_offset).norm() < 1e-15
        );
    }
}

#[test]
fn a_home_leg_along_its_first_ujoint_axis_is_refused() {
    // b − a = l sin α and depth = l cos α: the home leg is antiparallel to s_2i (gimbal lock).
    let mut params = RobotParams::prototype();
    let g = &mut params.geometry;
    g.base_radius = 0.05;
    g.platform_radius = 0.15;
    g.leg_length = 0.2;
    g.rail_angle = 30f64.to_radians();
    let model = RobotModel::new(params).unwrap();
    let e = Description::new(model).unwrap_err();
    assert!(matches!(e, ModelError::Unsupported { .. }), "{e}");
}
