//! ROS 2 message types of the CPR robot, as plain serde types.
//!
//! Every struct is laid out exactly as its `.msg` file: same field names, same order,
//! and Rust types that serialize to the OMG CDR the ROS 2 middleware puts on the wire
//! (`float64` → `f64`, `uint32` → `u32`, `byte`/`uint8` → `u8`, `string` → `String`,
//! `T[]` → `Vec<T>`, `T[N]` → `[T; N]`, a nested message → its struct). Serialize
//! them with any CDR serde serializer (RustDDS / ros2-client use `cdr-encoding`).
//! A test parses each `.msg` text and holds the Rust fields against it.
//!
//! Modules follow the ROS packages: [`builtin_interfaces`], [`std_msgs`],
//! [`sensor_msgs`], [`geometry_msgs`], [`diagnostic_msgs`], [`rcl_interfaces`],
//! [`std_srvs`], and [`cpr`] for this project's package `cpr_msgs`.
//!
//! Each message type implements [`RosMessage`]: its ROS 2 name, its DDS type name and
//! its full definition text for MCAP schemas (encoding `ros2msg`). Each service
//! implements [`RosService`].
//!
//! Feature `cdr` adds the module `cdr`: whole CDR payloads (encapsulation
//! header and body) through `cdr-encoding`. Without it the crate depends on serde only.

pub mod builtin_interfaces;
#[cfg(feature = "cdr")]
pub mod cdr;
pub mod cpr;
pub mod definition;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod rcl_interfaces;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod std_srvs;

use serde::{de::DeserializeOwned, Serialize};

/// A ROS 2 message type.
pub trait RosMessage:
    Serialize + DeserializeOwned + Clone + Default + PartialEq + std::fmt::Debug + Send + Sync + 'static
{
    /// ROS 2 type name, e.g. `sensor_msgs/msg/JointState`. Service parts are
    /// `std_srvs/srv/Trigger_Request` and `std_srvs/srv/Trigger_Response`.
    const ROS_NAME: &'static str;

    /// DDS type name on the wire, e.g. `sensor_msgs::msg::dds_::JointState_`.
    fn dds_type_name() -> String {
        definition::dds_type_name(Self::ROS_NAME)
    }

    /// The type's own `.msg` text (for a service part: its half of the `.srv`).
    fn msg_text() -> &'static str {
        definition::msg_text(Self::ROS_NAME).unwrap_or_default()
    }

    /// Full definition in the `ros2msg` encoding rosbag2 stores in MCAP schemas: the
    /// `.msg` text, then each dependency (recursively, once each) after a line of 80
    /// `=` and a line `MSG: pkg/msg/Type`.
    fn definition() -> String {
        definition::full_definition(Self::ROS_NAME).unwrap_or_default()
    }
}

/// A ROS 2 service type.
pub trait RosService: 'static {
    /// ROS 2 service type name, e.g. `std_srvs/srv/Trigger`.
    const ROS_NAME: &'static str;
    /// Request message.
    type Request: RosMessage;
    /// Response message.
    type Response: RosMessage;

    /// DDS type name of the request, e.g. `std_srvs::srv::dds_::Trigger_Request_`.
    fn request_type_name() -> String {
        Self::Request::dds_type_name()
    }
    /// DDS type name of the response, e.g. `std_srvs::srv::dds_::Trigger_Response_`.
    fn response_type_name() -> String {
        Self::Response::dds_type_name()
    }
    /// The `.srv` text.
    fn srv_text() -> &'static str {
        definition::srv_text(Self::ROS_NAME).unwrap_or_default()
    }
}

/// Implements [`RosMessage`] for a type.
macro_rules! ros_message {
    ($t:ty, $name:literal) => {
        impl $crate::RosMessage for $t {
            const ROS_NAME: &'static str = $name;
        }
    };
}

/// Implements [`RosService`] for a marker type.
macro_rules! ros_service {
    ($t:ty, $name:literal, $req:ty, $resp:ty) => {
        impl $crate::RosService for $t {
            const ROS_NAME: &'static str = $name;
            type Request = $req;
            type Response = $resp;
        }
    };
}

pub(crate) use ros_message;
pub(crate) use ros_service;

pub use cpr::{ControllerState, CprStatus, JointSetpoint, SetMode, TaskSetpoint};
