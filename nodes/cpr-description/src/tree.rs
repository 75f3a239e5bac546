//! The kinematic tree of the description: links, joints, their origins and axes.
//!
//! One table serves both the URDF writer ([`mod@crate::urdf`]) and the transforms
//! ([`crate::poses`]), so the file and /tf cannot disagree on a frame.
//!
//! # Frames (all link frames are the tf frames of the same name)
//! - `cpr_base`: O at the base centre, z up (REP 103; README.md, Conventions).
//! - `rail_i` (fixed): origin A_i = a·u_i, x along the rail d_i0 = (cos α·u_i, sin α),
//!   z along the first U-joint axis s_2i = (−sin α·u_i, cos α), y = z × x (tangential). In URDF
//!   roll-pitch-yaw: (0, −α, 2π(i−1)/3).
//! - `nut_i`: the rail frame moved by d_i along x; its origin is the U-joint centre C_i.
//! - `leg_i_cross`: the U-joint cross, the nut frame turned by ψ_1 about z = s_2i.
//! - `leg_i`: origin C_i, x along the leg toward B_i (so B_i = origin + l·x), z along the
//!   second U-joint axis s_3i, turned by ψ_2 about it. At home x is the home leg direction h_i
//!   and z = (h_i × s_2i)/|h_i × s_2i|, the sign for which +ψ_2 raises the leg toward s_2i as
//!   `nodes/cpr-model/src/limits.rs` defines ψ_2.
//! - `platform_slide_x`, `platform_slide_y` (massless), `platform`: the platform centre P,
//!   axes parallel to `cpr_base` (the platform only translates).

use cpr_model::{ModelError, RobotModel};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::f64::consts::PI;

/// The root link: the base, fixed to the world.
pub const BASE_LINK: &str = "cpr_base";
/// The rails, one per limb (limb i of the model is `rail_{i+1}`, at azimuth 2πi/3).
pub const RAIL_LINKS: [&str; 3] = ["rail_1", "rail_2", "rail_3"];
/// The nuts (carriages) on the rails.
pub const NUT_LINKS: [&str; 3] = ["nut_1", "nut_2", "nut_3"];
/// The massless crosses of the nut U joints.
pub const CROSS_LINKS: [&str; 3] = ["leg_1_cross", "leg_2_cross", "leg_3_cross"];
/// The legs C_i B_i.
pub const LEG_LINKS: [&str; 3] = ["leg_1", "leg_2", "leg_3"];
/// The massless intermediate links of the platform's x and y slides.
pub const PLATFORM_SLIDE_LINKS: [&str; 2] = ["platform_slide_x", "platform_slide_y"];
/// The moving platform, origin at its centre P.
pub const PLATFORM_LINK: &str = "platform";

/// Fixed joints `cpr_base` → `rail_i`.
pub const RAIL_JOINTS: [&str; 3] = ["rail_1_mount", "rail_2_mount", "rail_3_mount"];
/// Prismatic joints `rail_i` → `nut_i`: value d_i (m); the motor's screw angle is
/// screw_i = 2π d_i / p (eq 2).
pub const NUT_JOINTS: [&str; 3] = [
    "nut_1_displacement",
    "nut_2_displacement",
    "nut_3_displacement",
];
/// Revolute joints `nut_i` → `leg_i_cross` about s_2i: value ψ_1 of limb i.
pub const U1_JOINTS: [&str; 3] = ["leg_1_u1", "leg_2_u1", "leg_3_u1"];
/// Revolute joints `leg_i_cross` → `leg_i` about s_3i: value ψ_2 of limb i.
pub const U2_JOINTS: [&str; 3] = ["leg_1_u2", "leg_2_u2", "leg_3_u2"];
/// Prismatic joints `cpr_base` → `platform_slide_x` → `platform_slide_y` → `platform`:
/// values p − p_home (m).
pub const PLATFORM_JOINTS: [&str; 3] = ["platform_x", "platform_y", "platform_z"];

/// Number of moving joints: 3 nuts, 6 U-joint axes, 3 platform slides.
pub const MOVING_JOINT_COUNT: usize = 12;

/// Names of the moving joints in the order of [`crate::LinkPoses::joint_values`] and
/// [`crate::LinkPoses::transforms`].
pub const MOVING_JOINT_NAMES: [&str; MOVING_JOINT_COUNT] = [
    NUT_JOINTS[0],
    NUT_JOINTS[1],
    NUT_JOINTS[2],
    U1_JOINTS[0],
    U2_JOINTS[0],
    U1_JOINTS[1],
    U2_JOINTS[1],
    U1_JOINTS[2],
    U2_JOINTS[2],
    PLATFORM_JOINTS[0],
    PLATFORM_JOINTS[1],
    PLATFORM_JOINTS[2],
];

/// The three URDF joint types used here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Fixed,
    Prismatic,
    Revolute,
}

impl JointKind {
    /// The URDF `type` attribute.
    pub fn urdf_type(self) -> &'static str {
        match self {
            JointKind::Fixed => "fixed",
            JointKind::Prismatic => "prismatic",
            JointKind::Revolute => "revolute",
        }
    }
}

/// One joint as URDF describes it: the child frame is parent · origin · motion(q).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSpec {
    pub name: &'static str,
    pub kind: JointKind,
    pub parent: &'static str,
    pub child: &'static str,
    /// `<origin xyz>`: the joint frame's origin in the parent frame (m).
    pub xyz: Vector3<f64>,
    /// `<origin rpy>`: roll, pitch, yaw (rad), R = Rz(yaw)·Ry(pitch)·Rx(roll).
    pub rpy: [f64; 3],
    /// `<axis>`: unit axis in the joint frame (unused for fixed joints).
    pub axis: Vector3<f64>,
    /// `<limit lower upper>` (m or rad); `None` for fixed joints.
    pub limits: Option<(f64, f64)>,
}

impl JointSpec {
    /// The joint frame in the parent frame (the `<origin>` element).
    pub fn origin(&self) -> Isometry3<f64> {
        let [roll, pitch, yaw] = self.rpy;
        Isometry3::from_parts(
            Translation3::from(self.xyz),
            UnitQuaternion::from_euler_angles(roll, pitch, yaw),
        )
    }

    /// The child link's frame in the parent link's frame at joint value `q` (URDF semantics:
    /// origin, then the translation q·axis or the rotation by q about the axis).
    pub fn child_pose(&self, q: f64) -> Isometry3<f64> {
        let origin = self.origin();
        match self.kind {
            JointKind::Fixed => origin,
            JointKind::Prismatic => origin * Translation3::from(self.axis * q),
            JointKind::Revolute => {
                origin * UnitQuaternion::from_axis_angle(&Unit::new_unchecked(self.axis), q)
            }
        }
    }
}

/// URDF roll-pitch-yaw of a rotation matrix (R = Rz(yaw)·Ry(pitch)·Rx(roll)).
///
/// Yaw comes from the first column; roll and pitch from Rz(−yaw)·R = Ry(pitch)·Rx(roll), whose
/// middle row is (0, cos roll, −sin roll) and first column (cos pitch, 0, −sin pitch): every
/// angle is an atan2 of entries of size ~1, so the result stays accurate at pitch = ±π/2.
pub fn rpy_from_matrix(m: &Matrix3<f64>) -> [f64; 3] {
    let yaw = m[(1, 0)].atan2(m[(0, 0)]);
    let (sy, cy) = yaw.sin_cos();
    // n = Rz(−yaw)·m, only the entries needed.
    let n = |col: usize| {
        (
            cy * m[(0, col)] + sy * m[(1, col)],
            -sy * m[(0, col)] + cy * m[(1, col)],
            m[(2, col)],
        )
    };
    let (n00, _, n20) = n(0);
    let (_, n11, _) = n(1);
    let (_, n12, _) = n(2);
    let roll = (-n12).atan2(n11);
    let pitch = (-n20).atan2(n00);
    [roll, pitch, yaw]
}

/// The joints of the description, built once from a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tree {
    /// `rail_i_mount`, i = 1..3.
    pub fixed: [JointSpec; 3],
    /// In the order of [`MOVING_JOINT_NAMES`].
    pub moving: [JointSpec; MOVING_JOINT_COUNT],
}

/// The azimuth 2πi/3 of limb i (0-based), as `nodes/cpr-model/src/model.rs` computes it.
pub fn limb_azimuth(i: usize) -> f64 {
    2.0 * PI * i as f64 / 3.0
}

impl Tree {
    /// Builds the joints. Fails only if a home leg lies along its first U-joint axis, where the
    /// U joint is in gimbal lock and ψ_1 is undefined.
    pub fn new(model: &RobotModel) -> Result<Tree, ModelError> {
        let g = model.geometry();
        let x = Vector3::x();
        let z = Vector3::z();
        let rail = |i: usize| JointSpec {
            name: RAIL_JOINTS[i],
            kind: JointKind::Fixed,
            parent: BASE_LINK,
            child: RAIL_LINKS[i],
            xyz: model.limbs[i].rail_origin,
            rpy: [0.0, -g.rail_angle, limb_azimuth(i)],
            axis: x,
            limits: None,
        };
        let fixed = [rail(0), rail(1), rail(2)];
        let stroke = Some((-g.half_stroke, g.half_stroke));
        let ujoint = Some((-g.ujoint_limit, g.ujoint_limit));
        let nut = |i: usize| JointSpec {
            name: NUT_JOINTS[i],
            kind: JointKind::Prismatic,
            parent: RAIL_LINKS[i],
            child: NUT_LINKS[i],
            xyz: Vector3::zeros(),
            rpy: [0.0; 3],
            axis: x,
            limits: stroke,
        };
        let u1 = |i: usize| JointSpec {
            name: U1_JOINTS[i],
            kind: JointKind::Revolute,
            parent: NUT_LINKS[i],
            child: CROSS_LINKS[i],
            xyz: Vector3::zeros(),
            rpy: [0.0; 3],
            axis: z,
            limits: ujoint,
        };
        let mut u2 = [u1(0); 3];
        for (i, slot) in u2.iter_mut().enumerate() {
            // The home leg direction in the rail (= nut = cross at ψ_1 = 0) frame.
            let rail_rotation = fixed[i].origin().rotation;
            let h = rail_rotation.inverse() * model.limbs[i].home_leg_direction;
            let across = h.cross(&z);
            if across.norm() < 1e-9 {
                return Err(ModelError::Unsupported {
                    reason: "a home leg lies along its first U-joint axis (gimbal lock): \
                             the U-joint angles are undefined",
                });
            }
            let second_axis = across.normalize();
            let leg_frame = Matrix3::from_columns(&[h, second_axis.cross(&h), second_axis]);
            *slot = JointSpec {
                name: U2_JOINTS[i],
                kind: JointKind::Revolute,
                parent: CROSS_LINKS[i],
                child: LEG_LINKS[i],
                xyz: Vector3::zeros(),
                rpy: rpy_from_matrix(&leg_frame),
                axis: z,
                limits: ujoint,
            };
        }
        let bounds = cpr_model::workspace::workspace_bounds(model);
        let home = model.home_position();
        let slide = |k: usize, parent, child, xyz| JointSpec {
            name: PLATFORM_JOINTS[k],
            kind: JointKind::Prismatic,
            parent,
            child,
            xyz,
            rpy: [0.0; 3],
            axis: Vector3::ith(k, 1.0),
            limits: Some((bounds.min[k] - home[k], bounds.max[k] - home[k])),
        };
        let moving = [
            nut(0),
            nut(1),
            nut(2),
            u1(0),
            u2[0],
            u1(1),
            u2[1],
            u1(2),
            u2[2],
            slide(0, BASE_LINK, PLATFORM_SLIDE_LINKS[0], home),
            slide(
                1,
                PLATFORM_SLIDE_LINKS[0],
                PLATFORM_SLIDE_LINKS[1],
                Vector3::zeros(),
            ),
            slide(2, PLATFORM_SLIDE_LINKS[1], PLATFORM_LINK, Vector3::zeros()),
        ];
        Ok(Tree { fixed, moving })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;
    use proptest::prelude::*;

    fn matrix_of(rpy: [f64; 3]) -> Matrix3<f64> {
        let [r, p, y] = rpy;
        let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), r);
        let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), p);
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), y);
        (rz * ry * rx).into_inner()
    }

    #[test]
    fn origin_rotation_is_urdf_rz_ry_rx() {
        let rpy = [0.3, -1.1, 2.5];
        let joint = JointSpec {
            name: "j",
            kind: JointKind::Fixed,
            parent: "a",
            child: "b",
            xyz: Vector3::zeros(),
            rpy,
            axis: Vector3::x(),
            limits: None,
        };
        let m = joint.origin().rotation.to_rotation_matrix().into_inner();
        assert!((m - matrix_of(rpy)).abs().max() < 1e-15);
    }

    #[test]
    fn rpy_round_trips_at_gimbal_lock() {
        for pitch in [PI / 2.0, -PI / 2.0] {
            let m = matrix_of([0.7, pitch, -0.4]);
            let back = matrix_of(rpy_from_matrix(&m));
            assert!((back - m).abs().max() < 1e-15, "pitch {pitch}");
        }
    }

    proptest! {
        #[test]
        fn rpy_reproduces_any_rotation(
            ax in -1.0f64..1.0, ay in -1.0f64..1.0, az in -1.0f64..1.0, angle in -PI..PI
        ) {
            let axis = Vector3::new(ax, ay, az);
            prop_assume!(axis.norm() > 1e-3);
            let m = Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle).into_inner();
            let rpy = rpy_from_matrix(&m);
            prop_assert!((matrix_of(rpy) - m).abs().max() < 1e-14);
            prop_assert!(rpy[1].abs() <= PI / 2.0);
        }
    }

    #[test]
    fn rail_frame_axes_are_the_rail_and_the_first_ujoint_axis() {
        let model = RobotModel::prototype();
        let tree = Tree::new(&model).unwrap();
        for (i, joint) in tree.fixed.iter().enumerate() {
            let r = joint.origin().rotation;
            let limb = &model.limbs[i];
            assert!((r * Vector3::x() - limb.rail_direction).norm() < 1e-15);
            assert!((r * Vector3::z() - limb.ujoint_axis).norm() < 1e-15);
            assert!((joint.xyz - limb.rail_origin).norm() == 0.0);
        }
    }

    #[test]
    fn second_ujoint_axis_is_perpendicular_to_the_first_and_to_the_leg() {
        let model = RobotModel::prototype();
        let tree = Tree::new(&model).unwrap();
        for (i, limb) in model.limbs.iter().enumerate() {
            let rail = tree.fixed[i].origin();
            let u2 = &tree.moving[4 + 2 * i];
            assert_eq!(u2.name, U2_JOINTS[i]);
            let leg = rail * u2.origin();
            let s3 = leg.rotation * Vector3::z();
            assert!(s3.dot(&limb.ujoint_axis).abs() < 1e-15);
            assert!(s3.dot(&limb.home_leg_direction).abs() < 1e-15);
            assert!((leg.rotation * Vector3::x() - limb.home_leg_direction).norm() < 1e-15);
        }
    }

    #[test]
    fn moving_joints_are_listed_in_the_published_order() {
        let tree = Tree::new(&RobotModel::prototype()).unwrap();
        let names: Vec<_> = tree.moving.iter().map(|j| j.name).collect();
        assert_eq!(names, MOVING_JOINT_NAMES);
    }
}
