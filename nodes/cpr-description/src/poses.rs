//! The link transforms of the closed chain, from the model: what a /tf publisher sends.
//!
//! robot_state_publisher cannot compute these from the screw angles, because the URDF tree
//! (see [`crate::tree`]) cuts the three loops: the platform's x, y, z and the U-joint angles are
//! not measured. They follow from the model instead: forward kinematics (three spheres,
//! `nodes/cpr-model/src/kinematics.rs`) gives p and the leg directions, the U-joint angles
//! come from `cpr_model::limits::ujoint_angles`, and every joint's transform is then the URDF
//! formula of [`crate::tree::JointSpec::child_pose`].

use crate::tree::{JointSpec, Tree, MOVING_JOINT_COUNT, MOVING_JOINT_NAMES};
use cpr_model::kinematics::{forward_kinematics_from_screw_angles, Configuration};
use cpr_model::limits::ujoint_angles;
use cpr_model::{ModelError, RobotModel};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

/// One transform of the tree: the pose of `child` in `parent` (a geometry_msgs/Transform with
/// its header.frame_id and child_frame_id).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    pub parent: &'static str,
    pub child: &'static str,
    /// Origin of the child frame in the parent frame (m).
    pub translation: Vector3<f64>,
    /// Orientation of the child frame in the parent frame (unit quaternion).
    pub rotation: UnitQuaternion<f64>,
}

impl Transform {
    fn of(joint: &JointSpec, q: f64) -> Transform {
        let pose = joint.child_pose(q);
        Transform {
            parent: joint.parent,
            child: joint.child,
            translation: pose.translation.vector,
            rotation: pose.rotation,
        }
    }

    /// As an isometry (rotation then translation).
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(self.translation.into(), self.rotation)
    }

    /// The quaternion in geometry_msgs/Quaternion order: x, y, z, w.
    pub fn quaternion_xyzw(&self) -> [f64; 4] {
        let q = self.rotation.quaternion();
        [q.i, q.j, q.k, q.w]
    }
}

/// Everything /tf and a joint-state view of the description need for one measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkPoses {
    /// The configuration the poses were computed from (FK of the measured screw angles).
    pub configuration: Configuration,
    /// The pose of each moving link in its URDF parent, one per moving joint in the order of
    /// [`MOVING_JOINT_NAMES`] (`transforms[k].child` is that joint's child link).
    pub transforms: [Transform; MOVING_JOINT_COUNT],
    /// The URDF joint values that produce these poses, (name, value) in the same order: d_i
    /// (m), ψ_1 and ψ_2 of each limb (rad), p − p_home (m).
    pub joint_values: [(&'static str, f64); MOVING_JOINT_COUNT],
}

/// The robot description of one model: the URDF ([`Description::urdf`]), the fixed transforms
/// for /tf_static and, per joint-state sample, the moving ones ([`Description::link_poses`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Description {
    model: RobotModel,
    tree: Tree,
}

impl Description {
    /// Builds the description of a model (computes the platform slides' limits from the
    /// reachable workspace, some tens of milliseconds; do it once).
    pub fn new(model: RobotModel) -> Result<Description, ModelError> {
        let tree = Tree::new(&model)?;
        Ok(Description { model, tree })
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The joints: fixed ones and moving ones.
    pub fn tree(&self) -> &Tree {
        &self.tree
    }

    /// The URDF of this robot (see [`crate::urdf::write_urdf`]).
    pub fn urdf(&self) -> String {
        crate::urdf::write_urdf(&self.model, &self.tree)
    }

    /// The transforms of the fixed joints (`cpr_base` → `rail_i`), for /tf_static.
    pub fn static_transforms(&self) -> [Transform; 3] {
        self.tree.fixed.map(|j| Transform::of(&j, 0.0))
    }

    /// The URDF joint values of a configuration, in the order of [`MOVING_JOINT_NAMES`].
    pub fn joint_values(&self, configuration: &Configuration) -> [f64; MOVING_JOINT_COUNT] {
        let d = configuration.nut_displacements;
        let psi = ujoint_angles(&self.model, configuration);
        let offset = configuration.platform_position - self.model.home_position();
        [
            d[0], d[1], d[2], psi[0][0], psi[0][1], psi[1][0], psi[1][1], psi[2][0], psi[2][1],
            offset.x, offset.y, offset.z,
        ]
    }

    /// The moving transforms of a configuration.
    pub fn link_poses_at(&self, configuration: &Configuration) -> LinkPoses {
        let values = self.joint_values(configuration);
        let mut transforms = [Transform::of(&self.tree.moving[0], 0.0); MOVING_JOINT_COUNT];
        for ((slot, joint), q) in transforms.iter_mut().zip(&self.tree.moving).zip(values) {
            *slot = Transform::of(joint, q);
        }
        let mut joint_values = [("", 0.0); MOVING_JOINT_COUNT];
        for ((slot, name), q) in joint_values.iter_mut().zip(MOVING_JOINT_NAMES).zip(values) {
            *slot = (name, q);
        }
        LinkPoses {
            configuration: *configuration,
            transforms,
            joint_values,
        }
    }

    /// What the /tf publisher calls per joint-state sample: the measured screw angles θ_i
    /// (rad, `screw_1..3` of /cpr/joint_states) → FK (eq 2, three spheres) → the moving
    /// transforms. Fails when θ is NaN/infinite or out of reach of the legs.
    pub fn link_poses(&self, screw_angles: &Vector3<f64>) -> Result<LinkPoses, ModelError> {
        let configuration = forward_kinematics_from_screw_angles(&self.model, screw_angles)?;
        Ok(self.link_poses_at(&configuration))
    }
}

/// The points of the robot's skeleton in `cpr_base` (m), for plots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Skeleton {
    /// A_i = a·u_i, where rail i crosses the base plane.
    pub rail_points: [Vector3<f64>; 3],
    /// C_i = A_i + d_i·d_i0, the nut U joints.
    pub nut_joints: [Vector3<f64>; 3],
    /// B_i = p + b_i, the platform U joints.
    pub platform_joints: [Vector3<f64>; 3],
    /// p, the platform centre.
    pub platform: Vector3<f64>,
}

/// The skeleton of a configuration.
pub fn skeleton_at(model: &RobotModel, configuration: &Configuration) -> Skeleton {
    let d = configuration.nut_displacements;
    let p = configuration.platform_position;
    Skeleton {
        rail_points: model.limbs.map(|l| l.rail_origin),
        nut_joints: [0, 1, 2]
            .map(|i| model.limbs[i].rail_origin + d[i] * model.limbs[i].rail_direction),
        platform_joints: model.limbs.map(|l| p + l.platform_offset),
        platform: p,
    }
}

/// The skeleton for measured screw angles (FK of eq 2 and the three spheres).
pub fn skeleton(model: &RobotModel, screw_angles: &Vector3<f64>) -> Result<Skeleton, ModelError> {
    forward_kinematics_from_screw_angles(model, screw_angles).map(|c| skeleton_at(model, &c))
}
