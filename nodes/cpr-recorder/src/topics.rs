//! What can be recorded: the message types this build knows (name and `ros2msg`
//! definition), the topics of ARCHITECTURE.md §1 with their QoS, include/exclude patterns, and
//! the QoS text rosbag2 stores as `offered_qos_profiles`.

use cpr_msgs::RosMessage;
use cpr_ros::TopicRole;

/// Reader QoS for one topic, as far as matching publishers is concerned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicQos {
    pub reliable: bool,
    pub transient_local: bool,
}

impl TopicQos {
    pub const BEST_EFFORT: TopicQos = TopicQos {
        reliable: false,
        transient_local: false,
    };

    fn of_role(role: TopicRole) -> TopicQos {
        match role {
            TopicRole::Sensor | TopicRole::Command | TopicRole::Stream => TopicQos::BEST_EFFORT,
            TopicRole::Latched => TopicQos {
                reliable: true,
                transient_local: true,
            },
            TopicRole::Event | TopicRole::Transforms => TopicQos {
                reliable: true,
                transient_local: false,
            },
        }
    }

    /// Whether a reader with this QoS receives from a writer offering `writer`.
    pub fn accepts(self, writer: TopicQos) -> bool {
        (!self.reliable || writer.reliable) && (!self.transient_local || writer.transient_local)
    }

    /// The strongest reader QoS every one of `writers` still serves (best effort if none).
    pub fn for_writers(writers: &[TopicQos]) -> TopicQos {
        if writers.is_empty() {
            return TopicQos::BEST_EFFORT;
        }
        TopicQos {
            reliable: writers.iter().all(|w| w.reliable),
            transient_local: writers.iter().all(|w| w.transient_local),
        }
    }

    /// One entry of rosbag2's `offered_qos_profiles` YAML (Jazzy style).
    pub fn yaml_entry(self, depth: usize) -> String {
        format!(
            "- history: keep_last\n  depth: {depth}\n  reliability: {}\n  durability: {}\n  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false\n",
            if self.reliable { "reliable" } else { "best_effort" },
            if self.transient_local { "transient_local" } else { "volatile" },
        )
    }

    /// The QoS to replay with, from `offered_qos_profiles` text (Jazzy names or Humble
    /// numbers); `None` when the text names none. Several profiles: the weakest wins, so
    /// every subscriber that matched one of the recorded publishers matches the replay.
    pub fn from_yaml(text: &str) -> Option<TopicQos> {
        let mut reliable = Vec::new();
        let mut transient = Vec::new();
        for line in text.lines() {
            let line = line.trim().trim_start_matches("- ");
            if let Some(v) = line.strip_prefix("reliability:") {
                match v.trim().trim_matches(|c| c == '\'' || c == '"') {
                    "reliable" | "1" => reliable.push(true),
                    "best_effort" | "2" => reliable.push(false),
                    _ => {}
                }
            } else if let Some(v) = line.strip_prefix("durability:") {
                match v.trim().trim_matches(|c| c == '\'' || c == '"') {
                    "transient_local" | "1" => transient.push(true),
                    "volatile" | "2" => transient.push(false),
                    _ => {}
                }
            }
        }
        if reliable.is_empty() && transient.is_empty() {
            return None;
        }
        Some(TopicQos {
            reliable: !reliable.is_empty() && reliable.iter().all(|r| *r),
            transient_local: !transient.is_empty() && transient.iter().all(|t| *t),
        })
    }
}

/// A message type this build can record and replay.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KnownType {
    /// `sensor_msgs/msg/JointState`.
    pub ros_name: &'static str,
    /// `sensor_msgs::msg::dds_::JointState_`.
    pub dds_name: String,
    /// Full `ros2msg` definition for the MCAP schema.
    pub definition: String,
    /// RIHS01 type hash, stored with the topic in the bag (rosbag2's `type_description_hash`).
    pub type_hash: String,
}

fn known<M: RosMessage>() -> KnownType {
    KnownType {
        ros_name: M::ROS_NAME,
        dds_name: M::dds_type_name(),
        definition: M::definition(),
        type_hash: M::type_hash(),
    }
}

/// Every message type of cpr-msgs that can be published on a topic.
pub fn known_types() -> Vec<KnownType> {
    use cpr_msgs::*;
    vec![
        known::<sensor_msgs::JointState>(),
        known::<std_msgs::Float64MultiArray>(),
        known::<std_msgs::Bool>(),
        known::<std_msgs::Header>(),
        known::<TaskSetpoint>(),
        known::<JointSetpoint>(),
        known::<ControllerState>(),
        known::<CprStatus>(),
        known::<geometry_msgs::PointStamped>(),
        known::<geometry_msgs::Point>(),
        known::<geometry_msgs::Vector3>(),
        known::<geometry_msgs::Twist>(),
        known::<geometry_msgs::Quaternion>(),
        known::<geometry_msgs::Transform>(),
        known::<geometry_msgs::TransformStamped>(),
        known::<tf2_msgs::TFMessage>(),
        known::<std_msgs::String>(),
        known::<diagnostic_msgs::DiagnosticArray>(),
        known::<diagnostic_msgs::DiagnosticStatus>(),
        known::<diagnostic_msgs::KeyValue>(),
        known::<rcl_interfaces::Log>(),
        known::<builtin_interfaces::Time>(),
        // The bridge's `~/transition_event` (a managed node).
        known::<lifecycle_msgs::TransitionEvent>(),
        known::<lifecycle_msgs::Transition>(),
        known::<lifecycle_msgs::State>(),
        // Simulated time (`dct0040-sim --clock`), recorded as `ros2 bag record` does.
        known::<rosgraph_msgs::Clock>(),
        // The `Compress` action's topics `_action/status` and `_action/feedback`.
        known::<action_msgs::GoalStatusArray>(),
        known::<action_msgs::GoalStatus>(),
        known::<action_msgs::GoalInfo>(),
        known::<unique_identifier_msgs::UUID>(),
        known::<cpr::CompressFeedbackMessage>(),
        known::<cpr::CompressFeedback>(),
    ]
}

/// A known type by its ROS name or DDS name.
pub fn find_type<'a>(types: &'a [KnownType], name: &str) -> Option<&'a KnownType> {
    types
        .iter()
        .find(|t| t.ros_name == name || t.dds_name == name)
}

/// The topics of ARCHITECTURE.md §1: name, ROS type and the QoS their publishers offer.
pub fn design_topics() -> Vec<(&'static str, &'static str, TopicQos)> {
    use cpr_msgs::*;
    let t = |name, ros: &'static str, role| (name, ros, TopicQos::of_role(role));
    vec![
        t(
            "/cpr/joint_states",
            sensor_msgs::JointState::ROS_NAME,
            TopicRole::Sensor,
        ),
        t(
            "/cpr/effort_command",
            std_msgs::Float64MultiArray::ROS_NAME,
            TopicRole::Command,
        ),
        t(
            "/cpr/task_setpoint",
            TaskSetpoint::ROS_NAME,
            TopicRole::Stream,
        ),
        t(
            "/cpr/joint_setpoint",
            JointSetpoint::ROS_NAME,
            TopicRole::Stream,
        ),
        t(
            "/cpr/platform_position",
            geometry_msgs::PointStamped::ROS_NAME,
            TopicRole::Stream,
        ),
        t(
            "/cpr/controller_state",
            ControllerState::ROS_NAME,
            TopicRole::Stream,
        ),
        t("/cpr/status", CprStatus::ROS_NAME, TopicRole::Latched),
        t(
            "/cpr/teleop/target",
            geometry_msgs::PointStamped::ROS_NAME,
            TopicRole::Event,
        ),
        t(
            "/cpr/teleop/cmd_vel",
            geometry_msgs::Twist::ROS_NAME,
            TopicRole::Stream,
        ),
        t("/cpr/estop", std_msgs::Bool::ROS_NAME, TopicRole::Latched),
        t(
            "/diagnostics",
            diagnostic_msgs::DiagnosticArray::ROS_NAME,
            TopicRole::Event,
        ),
        // cpr-state-publisher, as robot_state_publisher and tf2's broadcasters: the URDF and
        // the fixed transforms latched (a recorder started later still gets them), /tf
        // reliable and volatile.
        t(
            "/robot_description",
            std_msgs::String::ROS_NAME,
            TopicRole::Latched,
        ),
        t(
            "/tf_static",
            tf2_msgs::TFMessage::ROS_NAME,
            TopicRole::Latched,
        ),
        t("/tf", tf2_msgs::TFMessage::ROS_NAME, TopicRole::Transforms),
        // rcl's /rosout: reliable, transient local (depth 1000); ros2-client's writer too.
        (
            "/rosout",
            rcl_interfaces::Log::ROS_NAME,
            TopicQos {
                reliable: true,
                transient_local: true,
            },
        ),
    ]
}

/// `rt/cpr/joint_states` → `/cpr/joint_states`; `None` for non-topic DDS names (services,
/// DDS built-ins).
pub fn ros_topic_name(dds_topic: &str) -> Option<String> {
    dds_topic.strip_prefix("rt/").map(|rest| format!("/{rest}"))
}

/// Include/exclude patterns over fully qualified topic names: `*` matches within one name
/// segment, `**` across segments; anything else matches itself.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicFilter {
    pub include: Vec<String>,
    pub exclude: Vec<String>,
}

impl TopicFilter {
    /// Checks the patterns: absolute names, no empty ones.
    pub fn new(include: Vec<String>, exclude: Vec<String>) -> Result<TopicFilter, String> {
        for (key, list) in [("include", &include), ("exclude", &exclude)] {
            for p in list {
                if !p.starts_with('/') {
                    return Err(format!(
                        "parameter '{key}': pattern '{p}' must be an absolute topic name (start with '/')"
                    ));
                }
                if p.contains("***") {
                    return Err(format!("parameter '{key}': pattern '{p}': use '*' or '**'"));
                }
            }
        }
        Ok(TopicFilter { include, exclude })
    }

    pub fn matches(&self, topic: &str) -> bool {
        self.include
            .iter()
            .any(|p| glob(p.as_bytes(), topic.as_bytes()))
            && !self
                .exclude
                .iter()
                .any(|p| glob(p.as_bytes(), topic.as_bytes()))
    }
}

fn glob(pattern: &[u8], text: &[u8]) -> bool {
    match pattern {
        [] => text.is_empty(),
        [b'*', b'*', rest @ ..] => (0..=text.len()).any(|i| glob(rest, &text[i..])),
        [b'*', rest @ ..] => {
            let segment = text.iter().position(|c| *c == b'/').unwrap_or(text.len());
            (0..=segment).any(|i| glob(rest, &text[i..]))
        }
        [c, rest @ ..] => text.first() == Some(c) && glob(rest, &text[1..]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_match_segments_and_trees() {
        let f = TopicFilter::new(
            vec!["/cpr/**".into(), "/diagnostics".into(), "/rosout".into()],
            vec!["/cpr/teleop/*".into()],
        )
        .unwrap();
        assert!(f.matches("/cpr/joint_states"));
        assert!(f.matches("/cpr/a/b/c"));
        assert!(f.matches("/diagnostics"));
        assert!(!f.matches("/diagnostics_agg"));
        assert!(!f.matches("/cpr/teleop/cmd_vel"));
        assert!(!f.matches("/other/joint_states"));
        let one = TopicFilter::new(vec!["/cpr/*_states".into()], vec![]).unwrap();
        assert!(one.matches("/cpr/joint_states"));
        assert!(!one.matches("/cpr/x/joint_states"));
        assert!(TopicFilter::new(vec!["cpr/**".into()], vec![]).is_err());
    }

    #[test]
    fn qos_matching_and_yaml() {
        let latched = TopicQos {
            reliable: true,
            transient_local: true,
        };
        assert!(latched.accepts(latched));
        assert!(!latched.accepts(TopicQos::BEST_EFFORT));
        assert!(TopicQos::BEST_EFFORT.accepts(latched));
        assert_eq!(
            TopicQos::for_writers(&[latched, TopicQos::BEST_EFFORT]),
            TopicQos::BEST_EFFORT
        );
        assert_eq!(TopicQos::from_yaml(&latched.yaml_entry(1)), Some(latched));
        assert_eq!(
            TopicQos::from_yaml("- history: 3\n  reliability: 2\n  durability: 2\n"),
            Some(TopicQos::BEST_EFFORT)
        );
        assert_eq!(TopicQos::from_yaml(""), None);
    }

    #[test]
    fn design_topics_have_known_types_with_definitions_and_type_hashes() {
        let types = known_types();
        for (name, ros, _) in design_topics() {
            let t = find_type(&types, ros).unwrap_or_else(|| panic!("{name}: {ros} unknown"));
            assert!(t.definition.len() > 10, "{ros}");
            assert_eq!(t.type_hash.len(), 7 + 64, "{ros}: {}", t.type_hash);
            assert!(t.type_hash.starts_with("RIHS01_"), "{ros}: {}", t.type_hash);
            assert_eq!(find_type(&types, &t.dds_name), Some(t));
        }
        assert_eq!(
            ros_topic_name("rt/cpr/joint_states").as_deref(),
            Some("/cpr/joint_states")
        );
        assert_eq!(ros_topic_name("rq/cpr/x/get_parametersRequest"), None);
    }
}
