//! `sensor_msgs`.

use crate::std_msgs::Header;
use serde::{Deserialize, Serialize};

/// `sensor_msgs/msg/JointState`: per joint, position (rad or m), velocity (rad/s or
/// m/s) and effort (N m or N). Arrays are in the order of `name`, or empty.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}
crate::ros_message!(JointState, "sensor_msgs/msg/JointState");
