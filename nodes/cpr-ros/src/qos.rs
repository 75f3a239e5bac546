//! Named QoS profiles, one per topic role of DESIGN.md §5.

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::QosProfile;

/// What a topic is for; each role has the QoS DESIGN.md §5 fixes.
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
}

impl TopicRole {
    pub fn profile(self) -> QosProfile {
        let best_effort = |depth| {
            QosProfile::subscription_default()
                .reliability_best_effort()
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth })
        };
        let reliable = |durability, depth| {
            QosProfile::publisher_default()
                .reliability_reliable(WhenFull::Wait(std::time::Duration::from_millis(5)))
                .durability(durability)
                .history(History::KeepLast { depth })
        };
        match self {
            TopicRole::Sensor | TopicRole::Command => best_effort(1),
            TopicRole::Stream => best_effort(10),
            TopicRole::Latched => reliable(Durability::TransientLocal, 1),
            TopicRole::Event => reliable(Durability::Volatile, 10),
        }
    }
}

/// QoS of service requests and replies (rmw's default services profile).
pub fn service_profile() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}
