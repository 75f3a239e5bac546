//! The QoS of each kind of /cpr topic, as plain data: the node runtime builds its DDS profiles
//! from it and the lock-step simulation records the same `offered_qos_profiles` in its bags.

/// What a topic is for; each role has one QoS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TopicRole {
    /// Measurements at the control rate (/cpr/joint_states): best effort, keep last 1.
    Sensor,
    /// Actuator commands (/cpr/effort_command): best effort, keep last 1.
    Command,
    /// Setpoints and derived streams (/cpr/task_setpoint, /cpr/joint_setpoint,
    /// /cpr/platform_position, /cpr/controller_state, /cpr/teleop/cmd_vel): best effort, keep last 10.
    Stream,
    /// Latched state (/cpr/status, /cpr/estop): reliable, transient local, keep last 1.
    Latched,
    /// Events that must arrive (/cpr/teleop/target, /diagnostics): reliable, volatile, keep last 10.
    Event,
    /// Moving link transforms (/tf): reliable, volatile, keep last 100, as tf2's
    /// TransformBroadcaster (`DynamicBroadcasterQoS`). /tf_static and /robot_description are
    /// [`TopicRole::Latched`], as tf2's StaticTransformBroadcaster and robot_state_publisher.
    Transforms,
}

/// Reliability, durability and history depth of a role.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicQos {
    pub reliable: bool,
    pub transient_local: bool,
    pub depth: u32,
}

impl TopicRole {
    pub fn qos(self) -> TopicQos {
        let (reliable, transient_local, depth) = match self {
            TopicRole::Sensor | TopicRole::Command => (false, false, 1),
            TopicRole::Stream => (false, false, 10),
            TopicRole::Latched => (true, true, 1),
            TopicRole::Event => (true, false, 10),
            TopicRole::Transforms => (true, false, 100),
        };
        TopicQos {
            reliable,
            transient_local,
            depth,
        }
    }
}

/// Every topic of the stack (relative names resolve in `/cpr`), its type and role.
pub const CPR_TOPICS: &[(&str, &str, TopicRole)] = &[
    (
        "/cpr/joint_states",
        "sensor_msgs/msg/JointState",
        TopicRole::Sensor,
    ),
    (
        "/cpr/effort_command",
        "std_msgs/msg/Float64MultiArray",
        TopicRole::Command,
    ),
    (
        "/cpr/task_setpoint",
        "cpr_msgs/msg/TaskSetpoint",
        TopicRole::Stream,
    ),
    (
        "/cpr/joint_setpoint",
        "cpr_msgs/msg/JointSetpoint",
        TopicRole::Stream,
    ),
    (
        "/cpr/platform_position",
        "geometry_msgs/msg/PointStamped",
        TopicRole::Stream,
    ),
    (
        "/cpr/controller_state",
        "cpr_msgs/msg/ControllerState",
        TopicRole::Stream,
    ),
    ("/cpr/status", "cpr_msgs/msg/CprStatus", TopicRole::Latched),
    ("/cpr/estop", "std_msgs/msg/Bool", TopicRole::Latched),
    (
        "/cpr/teleop/target",
        "geometry_msgs/msg/PointStamped",
        TopicRole::Event,
    ),
    (
        "/cpr/teleop/cmd_vel",
        "geometry_msgs/msg/Twist",
        TopicRole::Stream,
    ),
    (
        "/diagnostics",
        "diagnostic_msgs/msg/DiagnosticArray",
        TopicRole::Event,
    ),
    (
        "/diagnostics_agg",
        "diagnostic_msgs/msg/DiagnosticArray",
        TopicRole::Event,
    ),
    // cpr-state-publisher, as robot_state_publisher and tf2's broadcasters.
    (
        "/robot_description",
        "std_msgs/msg/String",
        TopicRole::Latched,
    ),
    ("/tf_static", "tf2_msgs/msg/TFMessage", TopicRole::Latched),
    ("/tf", "tf2_msgs/msg/TFMessage", TopicRole::Transforms),
];
