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
//! [`sensor_msgs`], [`geometry_msgs`], [`tf2_msgs`], [`rosgraph_msgs`],
//! [`unique_identifier_msgs`], [`service_msgs`], [`diagnostic_msgs`],
//! [`rcl_interfaces`], [`action_msgs`], [`lifecycle_msgs`], [`std_srvs`], and [`cpr`]
//! for this project's package `cpr_msgs`.
//!
//! Each message type implements [`RosMessage`]: its ROS 2 name, its DDS type name, its
//! full definition text for MCAP schemas (encoding `ros2msg`) and its RIHS01 type hash
//! ([`type_hash`]). Each service implements [`RosService`], each action [`RosAction`].
//!
//! Feature `cdr` adds the module `cdr`: whole CDR payloads (encapsulation
//! header and body) through `cdr-encoding`. Without it the crate depends on serde and
//! sha2 (for the type hashes) only.

pub mod action_msgs;
pub mod builtin_interfaces;
#[cfg(feature = "cdr")]
pub mod cdr;
pub mod cpr;
pub mod definition;
pub mod diagnostic_msgs;
pub mod diagnostics;
pub mod geometry_msgs;
pub mod lifecycle_msgs;
pub mod qos;
pub mod rcl_interfaces;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod service_msgs;
pub mod std_msgs;
pub mod std_srvs;
pub mod tf2_msgs;
pub mod type_hash;
pub mod unique_identifier_msgs;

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

    /// RIHS01 type hash (REP 2011) as ROS 2 Jazzy computes it, e.g.
    /// `RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18` for
    /// `std_msgs/msg/String`; see [`type_hash`].
    fn type_hash() -> String {
        type_hash::type_hash(Self::ROS_NAME).unwrap_or_default()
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
    /// The `.srv` text (empty for the services rosidl derives from an action).
    fn srv_text() -> &'static str {
        definition::srv_text(Self::ROS_NAME).unwrap_or_default()
    }
    /// RIHS01 hash of the service type (`pkg/srv/Type`): the one `ros2 service info -v`
    /// shows and rmw_zenoh puts in the service's key expression (see [`type_hash`]).
    fn type_hash() -> String {
        type_hash::type_hash(Self::ROS_NAME).unwrap_or_default()
    }
    /// The service's event message (`pkg/srv/Type_Event`), published by service
    /// introspection on `<service>/_service_event`.
    fn event_type_name() -> String {
        format!("{}_Event", Self::ROS_NAME)
    }
    /// RIHS01 hash of [`Self::event_type_name`].
    fn event_type_hash() -> String {
        type_hash::type_hash(&Self::event_type_name()).unwrap_or_default()
    }
}

/// A ROS 2 action type: its three parts and what rosidl derives from them. An action
/// `pkg/action/Name` runs over the services `<action>/_action/send_goal`
/// (`Name_SendGoal`), `<action>/_action/get_result` (`Name_GetResult`) and
/// `<action>/_action/cancel_goal` (`action_msgs/srv/CancelGoal`), and the topics
/// `<action>/_action/feedback` (`Name_FeedbackMessage`) and `<action>/_action/status`
/// (`action_msgs/msg/GoalStatusArray`).
pub trait RosAction: 'static {
    /// ROS 2 action type name, e.g. `cpr_msgs/action/Compress`.
    const ROS_NAME: &'static str;
    /// Goal (`pkg/action/Name_Goal`).
    type Goal: RosMessage;
    /// Result (`pkg/action/Name_Result`).
    type Result: RosMessage;
    /// Feedback (`pkg/action/Name_Feedback`).
    type Feedback: RosMessage;
    /// The goal service (`pkg/action/Name_SendGoal`): goal id and goal → accepted, stamp.
    type SendGoal: RosService;
    /// The result service (`pkg/action/Name_GetResult`): goal id → status, result.
    type GetResult: RosService;
    /// Feedback with its goal id (`pkg/action/Name_FeedbackMessage`).
    type FeedbackMessage: RosMessage;

    /// The `.action` text.
    fn action_text() -> &'static str {
        definition::action_text(Self::ROS_NAME).unwrap_or_default()
    }
    /// RIHS01 hash of the action type (`pkg/action/Name`).
    fn type_hash() -> String {
        type_hash::type_hash(Self::ROS_NAME).unwrap_or_default()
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

/// Implements [`RosAction`] for a marker type.
macro_rules! ros_action {
    ($t:ty, $name:literal, $goal:ty, $result:ty, $feedback:ty, $send:ty, $get:ty, $fm:ty) => {
        impl $crate::RosAction for $t {
            const ROS_NAME: &'static str = $name;
            type Goal = $goal;
            type Result = $result;
            type Feedback = $feedback;
            type SendGoal = $send;
            type GetResult = $get;
            type FeedbackMessage = $fm;
        }
    };
}

pub(crate) use ros_action;
pub(crate) use ros_message;
pub(crate) use ros_service;

pub use cpr::{Compress, ControllerState, CprStatus, JointSetpoint, SetMode, TaskSetpoint};
