//! `cpr_msgs`: this project's interface package (the `.msg` / `.srv` / `.action` files
//! in `msg/`, `srv/` and `action/` of this folder). SI units; frame `cpr_base` (REP 103,
//! z up).

use crate::builtin_interfaces::Time;
use crate::geometry_msgs::{Point, Vector3};
use crate::std_msgs::Header;
use crate::unique_identifier_msgs::UUID;
use serde::{Deserialize, Serialize};

/// `cpr_msgs/msg/TaskSetpoint` on `/cpr/task_setpoint`: desired platform position
/// (m), velocity (m/s) and acceleration (m/s^2) in `cpr_base`; `header.stamp` is the
/// time the setpoint is for.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TaskSetpoint {
    pub header: Header,
    pub position: Point,
    pub velocity: Vector3,
    pub acceleration: Vector3,
    /// Setpoint counter of the generator, +1 per setpoint.
    pub seq: u32,
    /// Generator phase, one of the `CprStatus::PHASE_*` values.
    pub phase: String,
}
crate::ros_message!(TaskSetpoint, "cpr_msgs/msg/TaskSetpoint");

/// `cpr_msgs/msg/JointSetpoint` on `/cpr/joint_setpoint`: desired screw angles
/// θ_d (rad), rates (rad/s) and accelerations (rad/s^2), in the order of `name`
/// (`screw_1`, `screw_2`, `screw_3`); `header.stamp` is the time the setpoint is for.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointSetpoint {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
}
crate::ros_message!(JointSetpoint, "cpr_msgs/msg/JointSetpoint");

/// `cpr_msgs/msg/ControllerState` on `/cpr/controller_state`: per joint, tracking
/// errors (rad, rad/s), torque terms (N m) and saturation; plus the fault state and
/// the age of the joint measurement used (s).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    pub header: Header,
    /// θ_d − θ (rad).
    pub position_error: Vec<f64>,
    /// θ̇_d − θ̇ (rad/s).
    pub velocity_error: Vec<f64>,
    /// Model (feed-forward) torque (N m).
    pub feedforward_effort: Vec<f64>,
    /// PD (feedback) torque (N m).
    pub feedback_effort: Vec<f64>,
    /// Torque commanded after limiting (N m).
    pub commanded_effort: Vec<f64>,
    /// True where the torque was clipped.
    pub saturated: Vec<bool>,
    pub fault: bool,
    pub fault_reason: String,
    /// Age of the joint measurement used (s).
    pub measurement_age: f64,
    /// Estimated load torque not explained by the model (N m).
    pub disturbance_effort: Vec<f64>,
    /// Estimated external force on the platform (N, cpr_base; +z pushes up).
    pub external_force: Vector3,
}
crate::ros_message!(ControllerState, "cpr_msgs/msg/ControllerState");

/// `cpr_msgs/msg/CprStatus` on `/cpr/status`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CprStatus {
    pub header: Header,
    /// Compression mode, one of `MODE_*` (or another generator's mode name).
    pub mode: String,
    /// One of `PHASE_*`.
    pub phase: String,
    pub compressions_done: u32,
    /// Measured rate (1/min).
    pub rate_per_min: f64,
    /// Measured depth of the last compression (m).
    pub depth_m: f64,
    /// Configured rate (1/min).
    pub set_rate_per_min: f64,
    /// Configured depth (m).
    pub set_depth_m: f64,
    /// Time to the next ventilation pause (s).
    pub next_pause_in_s: f64,
    pub compressions_until_pause: u32,
    pub estop: bool,
}
crate::ros_message!(CprStatus, "cpr_msgs/msg/CprStatus");

impl CprStatus {
    pub const MODE_CONTINUOUS: &'static str = "continuous";
    pub const MODE_30_2: &'static str = "30:2";
    pub const MODE_15_2: &'static str = "15:2";
    pub const PHASE_IDLE: &'static str = "IDLE";
    pub const PHASE_ADJUST: &'static str = "ADJUST";
    pub const PHASE_ACTIVE: &'static str = "ACTIVE";
    pub const PHASE_PAUSED: &'static str = "PAUSED";
    pub const PHASE_STOPPED: &'static str = "STOPPED";
    /// All compression modes.
    pub const MODES: [&'static str; 3] = [Self::MODE_CONTINUOUS, Self::MODE_30_2, Self::MODE_15_2];
    /// All phases.
    pub const PHASES: [&'static str; 5] = [
        Self::PHASE_IDLE,
        Self::PHASE_ADJUST,
        Self::PHASE_ACTIVE,
        Self::PHASE_PAUSED,
        Self::PHASE_STOPPED,
    ];
}

/// `cpr_msgs/srv/SetMode` request.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct SetModeRequest {
    /// One of `CprStatus::MODE_*`.
    pub mode: String,
}
crate::ros_message!(SetModeRequest, "cpr_msgs/srv/SetMode_Request");

/// `cpr_msgs/srv/SetMode` response.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct SetModeResponse {
    pub success: bool,
    pub message: String,
}
crate::ros_message!(SetModeResponse, "cpr_msgs/srv/SetMode_Response");

/// `cpr_msgs/srv/SetMode`: select the compression mode of cpr-trajectory.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct SetMode;
crate::ros_service!(
    SetMode,
    "cpr_msgs/srv/SetMode",
    SetModeRequest,
    SetModeResponse
);

/// `cpr_msgs/action/Compress` goal: one CPR run. Zero rate or depth keeps the current
/// setting; zero duration or count means no such limit.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressGoal {
    /// One of `CprStatus::MODE_*`.
    pub mode: String,
    /// Compressions per minute (1/min).
    pub rate_per_min: f64,
    /// Compression depth (m).
    pub depth_m: f64,
    /// Stop after this long (s).
    pub duration_s: f64,
    /// Stop after this many compressions.
    pub compressions: u32,
}
crate::ros_message!(CompressGoal, "cpr_msgs/action/Compress_Goal");

/// `cpr_msgs/action/Compress` result.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressResult {
    /// True when the run ended as the goal asked (duration or count reached).
    pub success: bool,
    /// Why it ended: one of `REASON_*`, or `REASON_FAULT_PREFIX` / `REASON_REFUSED_PREFIX`
    /// and a description.
    pub reason: String,
    pub compressions_done: u32,
    /// Length of the run (s).
    pub duration_s: f64,
    /// Mean measured rate (1/min).
    pub mean_rate_per_min: f64,
    /// Mean measured depth (m).
    pub mean_depth_m: f64,
}
crate::ros_message!(CompressResult, "cpr_msgs/action/Compress_Result");

impl CompressResult {
    pub const REASON_COMPLETED: &'static str = "completed";
    pub const REASON_CANCELED: &'static str = "canceled";
    pub const REASON_ESTOP: &'static str = "e-stop";
    pub const REASON_FAULT_PREFIX: &'static str = "fault: ";
    pub const REASON_REFUSED_PREFIX: &'static str = "refused: ";
}

/// `cpr_msgs/action/Compress` feedback.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressFeedback {
    /// One of `CprStatus::PHASE_*`.
    pub phase: String,
    pub compressions_done: u32,
    /// Measured rate (1/min).
    pub rate_per_min: f64,
    /// Measured depth of the last compression (m).
    pub depth_m: f64,
    /// Time to the next ventilation pause (s).
    pub next_pause_in_s: f64,
    pub compressions_until_pause: u32,
}
crate::ros_message!(CompressFeedback, "cpr_msgs/action/Compress_Feedback");

/// Request of `<action>/_action/send_goal`: a new goal and the id the client gave it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressSendGoalRequest {
    pub goal_id: UUID,
    pub goal: CompressGoal,
}
crate::ros_message!(
    CompressSendGoalRequest,
    "cpr_msgs/action/Compress_SendGoal_Request"
);

/// Response of `<action>/_action/send_goal`: accepted or not, and when.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct CompressSendGoalResponse {
    pub accepted: bool,
    pub stamp: Time,
}
crate::ros_message!(
    CompressSendGoalResponse,
    "cpr_msgs/action/Compress_SendGoal_Response"
);

/// `cpr_msgs/action/Compress_SendGoal`, the service `<action>/_action/send_goal`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct CompressSendGoal;
crate::ros_service!(
    CompressSendGoal,
    "cpr_msgs/action/Compress_SendGoal",
    CompressSendGoalRequest,
    CompressSendGoalResponse
);

/// Request of `<action>/_action/get_result`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct CompressGetResultRequest {
    pub goal_id: UUID,
}
crate::ros_message!(
    CompressGetResultRequest,
    "cpr_msgs/action/Compress_GetResult_Request"
);

/// Response of `<action>/_action/get_result`: the final `action_msgs::GoalStatus`
/// `STATUS_*` and the result.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressGetResultResponse {
    pub status: i8,
    pub result: CompressResult,
}
crate::ros_message!(
    CompressGetResultResponse,
    "cpr_msgs/action/Compress_GetResult_Response"
);

/// `cpr_msgs/action/Compress_GetResult`, the service `<action>/_action/get_result`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct CompressGetResult;
crate::ros_service!(
    CompressGetResult,
    "cpr_msgs/action/Compress_GetResult",
    CompressGetResultRequest,
    CompressGetResultResponse
);

/// Published on `<action>/_action/feedback`: feedback and its goal's id.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressFeedbackMessage {
    pub goal_id: UUID,
    pub feedback: CompressFeedback,
}
crate::ros_message!(
    CompressFeedbackMessage,
    "cpr_msgs/action/Compress_FeedbackMessage"
);

/// `cpr_msgs/action/Compress`: run CPR compressions until a duration or a count is
/// reached, with feedback of the measured rate and depth.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct Compress;
crate::ros_action!(
    Compress,
    "cpr_msgs/action/Compress",
    CompressGoal,
    CompressResult,
    CompressFeedback,
    CompressSendGoal,
    CompressGetResult,
    CompressFeedbackMessage
);
