//! `action_msgs`: what every action shares (goal status, cancelling).

use crate::builtin_interfaces::Time;
use crate::unique_identifier_msgs::UUID;
use serde::{Deserialize, Serialize};

/// `action_msgs/msg/GoalInfo`: a goal's id and the time it was accepted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct GoalInfo {
    pub goal_id: UUID,
    pub stamp: Time,
}
crate::ros_message!(GoalInfo, "action_msgs/msg/GoalInfo");

/// `action_msgs/msg/GoalStatus`: a goal and its state, one of the associated constants.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct GoalStatus {
    pub goal_info: GoalInfo,
    pub status: i8,
}
crate::ros_message!(GoalStatus, "action_msgs/msg/GoalStatus");

impl GoalStatus {
    pub const STATUS_UNKNOWN: i8 = 0;
    pub const STATUS_ACCEPTED: i8 = 1;
    pub const STATUS_EXECUTING: i8 = 2;
    pub const STATUS_CANCELING: i8 = 3;
    pub const STATUS_SUCCEEDED: i8 = 4;
    pub const STATUS_CANCELED: i8 = 5;
    pub const STATUS_ABORTED: i8 = 6;
}

/// `action_msgs/msg/GoalStatusArray`, published on `<action>/_action/status`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct GoalStatusArray {
    pub status_list: Vec<GoalStatus>,
}
crate::ros_message!(GoalStatusArray, "action_msgs/msg/GoalStatusArray");

/// `action_msgs/srv/CancelGoal` request: which goals to cancel (a zero id and a zero
/// stamp: all).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct CancelGoalRequest {
    pub goal_info: GoalInfo,
}
crate::ros_message!(CancelGoalRequest, "action_msgs/srv/CancelGoal_Request");

/// `action_msgs/srv/CancelGoal` response; `return_code` is one of the associated
/// constants.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct CancelGoalResponse {
    pub return_code: i8,
    pub goals_canceling: Vec<GoalInfo>,
}
crate::ros_message!(CancelGoalResponse, "action_msgs/srv/CancelGoal_Response");

impl CancelGoalResponse {
    pub const ERROR_NONE: i8 = 0;
    pub const ERROR_REJECTED: i8 = 1;
    pub const ERROR_UNKNOWN_GOAL_ID: i8 = 2;
    pub const ERROR_GOAL_TERMINATED: i8 = 3;
}

/// `action_msgs/srv/CancelGoal`, the service `<action>/_action/cancel_goal` of every
/// action.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct CancelGoal;
crate::ros_service!(
    CancelGoal,
    "action_msgs/srv/CancelGoal",
    CancelGoalRequest,
    CancelGoalResponse
);
