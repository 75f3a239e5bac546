//! `std_msgs`.

use crate::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};

/// `std_msgs/msg/Header`: time stamp and coordinate frame.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: std::string::String,
}
crate::ros_message!(Header, "std_msgs/msg/Header");

impl Header {
    pub fn new(stamp: Time, frame_id: impl Into<std::string::String>) -> Self {
        Header {
            stamp,
            frame_id: frame_id.into(),
        }
    }
}

/// `std_msgs/msg/Bool`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Bool {
    pub data: bool,
}
crate::ros_message!(Bool, "std_msgs/msg/Bool");

/// `std_msgs/msg/String` (deprecated upstream in favour of meaningful types, still the
/// type of many tool topics).
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct String {
    pub data: std::string::String,
}
crate::ros_message!(String, "std_msgs/msg/String");

impl String {
    pub fn new(data: impl Into<std::string::String>) -> Self {
        String { data: data.into() }
    }
}

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Label of the dimension.
    pub label: std::string::String,
    /// Size of the dimension (in type units).
    pub size: u32,
    /// Stride of the dimension.
    pub stride: u32,
}
crate::ros_message!(MultiArrayDimension, "std_msgs/msg/MultiArrayDimension");

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// Dimensions, outermost first.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front of data.
    pub data_offset: u32,
}
crate::ros_message!(MultiArrayLayout, "std_msgs/msg/MultiArrayLayout");

/// `std_msgs/msg/Float64MultiArray`. The stack sends the three joint torques (N m)
/// on `/cpr/effort_command` this way, as ros2_control's effort controllers do
/// (empty layout, `data` in joint order).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    pub layout: MultiArrayLayout,
    pub data: Vec<f64>,
}
crate::ros_message!(Float64MultiArray, "std_msgs/msg/Float64MultiArray");

impl Float64MultiArray {
    /// A one-dimensional array with an empty layout, as ros2_control's forward
    /// command controllers expect.
    pub fn from_data(data: Vec<f64>) -> Self {
        Float64MultiArray {
            layout: MultiArrayLayout::default(),
            data,
        }
    }
}
