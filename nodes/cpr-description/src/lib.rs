//! The robot description of the 3-PUU CPR robot of Li & Xu: a URDF generated from the model
//! parameters, and the link transforms (/tf) of its closed chain computed from the model.
//!
//! | item | what |
//! | --- | --- |
//! | [`urdf()`], [`Description::urdf`] | the URDF (open tree standing for the closed chain, [`tree`]) |
//! | [`Description::static_transforms`] | `cpr_base` → `rail_i`, for /tf_static |
//! | [`Description::link_poses`] | per joint-state sample: FK of the screw angles → every moving link's pose in its parent, and the URDF joint values |
//! | [`skeleton`] | the points A_i, C_i, B_i, p for plots |
//! | [`params_from_yaml`] | robot parameters from a ROS 2 parameter file |
//!
//! Pure: no I/O, no clocks (the binary `cpr-description` does the file reading).

pub mod params_file;
pub mod poses;
pub mod tree;
pub mod urdf;

pub use params_file::params_from_yaml;
pub use poses::{skeleton, skeleton_at, Description, LinkPoses, Skeleton, Transform};
pub use tree::{JointKind, JointSpec, MOVING_JOINT_COUNT, MOVING_JOINT_NAMES};

use cpr_model::{ModelError, RobotModel, RobotParams};

/// The URDF of a robot with these parameters.
pub fn urdf(params: &RobotParams) -> Result<String, ModelError> {
    Ok(Description::new(RobotModel::new(*params)?)?.urdf())
}
