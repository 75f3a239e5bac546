//! ROS names, DDS type names and `ros2msg` full definitions (MCAP schemas).

use cpr_msgs::definition::{dependencies, full_definition, msg_text, split_srv, SEPARATOR};
use cpr_msgs::std_srvs::{SetBool, SetBoolRequest, Trigger, TriggerRequest, TriggerResponse};
use cpr_msgs::{cpr, diagnostic_msgs, geometry_msgs, rcl_interfaces, sensor_msgs, std_msgs};
use cpr_msgs::{RosMessage, RosService};

fn section(name: &str) -> String {
    format!("\n{SEPARATOR}\nMSG: {name}\n{}", msg_text(name).unwrap())
}

#[test]
fn separator_is_80_equals_signs() {
    assert_eq!(SEPARATOR.len(), 80);
    assert!(SEPARATOR.chars().all(|c| c == '='));
}

#[test]
fn dds_type_names() {
    assert_eq!(
        sensor_msgs::JointState::dds_type_name(),
        "sensor_msgs::msg::dds_::JointState_"
    );
    assert_eq!(
        std_msgs::Float64MultiArray::dds_type_name(),
        "std_msgs::msg::dds_::Float64MultiArray_"
    );
    assert_eq!(
        cpr::TaskSetpoint::dds_type_name(),
        "cpr_msgs::msg::dds_::TaskSetpoint_"
    );
    assert_eq!(
        rcl_interfaces::Log::dds_type_name(),
        "rcl_interfaces::msg::dds_::Log_"
    );
    assert_eq!(Trigger::ROS_NAME, "std_srvs/srv/Trigger");
    assert_eq!(
        Trigger::request_type_name(),
        "std_srvs::srv::dds_::Trigger_Request_"
    );
    assert_eq!(
        Trigger::response_type_name(),
        "std_srvs::srv::dds_::Trigger_Response_"
    );
    assert_eq!(
        cpr::SetMode::request_type_name(),
        "cpr_msgs::srv::dds_::SetMode_Request_"
    );
    assert_eq!(SetBool::ROS_NAME, "std_srvs/srv/SetBool");
}

#[test]
fn joint_state_definition_is_rosbag2_style() {
    let expected = format!(
        "{}{}{}",
        msg_text("sensor_msgs/msg/JointState").unwrap(),
        section("std_msgs/msg/Header"),
        section("builtin_interfaces/msg/Time"),
    );
    assert_eq!(sensor_msgs::JointState::definition(), expected);
    assert!(expected.starts_with("# This is a message that holds data"));
    assert!(expected.contains(
        "\n\n================================================================================\n\
         MSG: std_msgs/msg/Header\n# Standard metadata"
    ));
}

#[test]
fn dependencies_are_sorted_depth_first_and_once_each() {
    assert_eq!(
        std_msgs::Float64MultiArray::definition(),
        format!(
            "{}{}{}",
            msg_text("std_msgs/msg/Float64MultiArray").unwrap(),
            section("std_msgs/msg/MultiArrayLayout"),
            section("std_msgs/msg/MultiArrayDimension"),
        )
    );
    assert_eq!(
        diagnostic_msgs::DiagnosticArray::definition(),
        format!(
            "{}{}{}{}{}",
            msg_text("diagnostic_msgs/msg/DiagnosticArray").unwrap(),
            section("diagnostic_msgs/msg/DiagnosticStatus"),
            section("diagnostic_msgs/msg/KeyValue"),
            section("std_msgs/msg/Header"),
            section("builtin_interfaces/msg/Time"),
        )
    );
    // Point and Vector3 once each although TaskSetpoint uses Vector3 twice.
    assert_eq!(
        cpr::TaskSetpoint::definition(),
        format!(
            "{}{}{}{}{}",
            msg_text("cpr_msgs/msg/TaskSetpoint").unwrap(),
            section("geometry_msgs/msg/Point"),
            section("geometry_msgs/msg/Vector3"),
            section("std_msgs/msg/Header"),
            section("builtin_interfaces/msg/Time"),
        )
    );
    assert_eq!(
        geometry_msgs::Twist::definition(),
        format!(
            "{}{}",
            msg_text("geometry_msgs/msg/Twist").unwrap(),
            section("geometry_msgs/msg/Vector3"),
        )
    );
    assert_eq!(
        geometry_msgs::Point::definition(),
        msg_text("geometry_msgs/msg/Point").unwrap()
    );
}

#[test]
fn dependency_parser() {
    let text = "# Header header\nbyte OK=0\nHeader header\nstd_msgs/Header h2\n\
                geometry_msgs/msg/Point[] p\nfloat64[3] f\nstring<=8 s\nstring MODE=\"a b\"\n";
    assert_eq!(
        dependencies(text, "pkg"),
        vec![
            "geometry_msgs/msg/Point".to_string(),
            "pkg/msg/Header".to_string(),
            "std_msgs/msg/Header".to_string(),
        ]
    );
}

#[test]
fn every_definition_resolves() {
    fn check<T: RosMessage>() {
        let def = full_definition(T::ROS_NAME)
            .unwrap_or_else(|| panic!("{}: unresolved definition", T::ROS_NAME));
        assert_eq!(def, T::definition());
        assert!(def.starts_with(T::msg_text()));
        let mut seen = Vec::new();
        for line in def.lines() {
            if let Some(name) = line.strip_prefix("MSG: ") {
                assert!(msg_text(name).is_some(), "{name}");
                assert!(!seen.contains(&name), "{}: {name} twice", T::ROS_NAME);
                seen.push(name);
            }
        }
    }
    check::<cpr_msgs::builtin_interfaces::Time>();
    check::<std_msgs::Header>();
    check::<std_msgs::Bool>();
    check::<std_msgs::Float64MultiArray>();
    check::<sensor_msgs::JointState>();
    check::<geometry_msgs::PointStamped>();
    check::<geometry_msgs::Twist>();
    check::<diagnostic_msgs::DiagnosticArray>();
    check::<rcl_interfaces::Log>();
    check::<TriggerRequest>();
    check::<TriggerResponse>();
    check::<SetBoolRequest>();
    check::<cpr::TaskSetpoint>();
    check::<cpr::JointSetpoint>();
    check::<cpr::ControllerState>();
    check::<cpr::CprStatus>();
    check::<cpr::SetModeRequest>();
    check::<cpr::SetModeResponse>();
    check::<std_msgs::String>();
    check::<cpr_msgs::rosgraph_msgs::Clock>();
    check::<cpr_msgs::tf2_msgs::TFMessage>();
    check::<cpr_msgs::service_msgs::ServiceEventInfo>();
    check::<cpr_msgs::action_msgs::GoalStatusArray>();
    check::<cpr_msgs::action_msgs::CancelGoalRequest>();
    check::<cpr_msgs::action_msgs::CancelGoalResponse>();
    check::<cpr_msgs::lifecycle_msgs::TransitionEvent>();
    check::<cpr_msgs::lifecycle_msgs::GetStateRequest>();
    check::<cpr_msgs::lifecycle_msgs::GetAvailableTransitionsResponse>();
    check::<cpr::CompressGoal>();
    check::<cpr::CompressResult>();
    check::<cpr::CompressFeedback>();
    check::<cpr::CompressSendGoalRequest>();
    check::<cpr::CompressSendGoalResponse>();
    check::<cpr::CompressGetResultRequest>();
    check::<cpr::CompressGetResultResponse>();
    check::<cpr::CompressFeedbackMessage>();
}

#[test]
fn tf_message_definition_expands_transform_stamped() {
    assert_eq!(
        cpr_msgs::tf2_msgs::TFMessage::definition(),
        format!(
            "{}{}{}{}{}{}{}",
            msg_text("tf2_msgs/msg/TFMessage").unwrap(),
            section("geometry_msgs/msg/TransformStamped"),
            section("geometry_msgs/msg/Transform"),
            section("geometry_msgs/msg/Quaternion"),
            section("geometry_msgs/msg/Vector3"),
            section("std_msgs/msg/Header"),
            section("builtin_interfaces/msg/Time"),
        )
    );
}

#[test]
fn action_parts_are_the_action_sections_and_rosidls_derived_messages() {
    use cpr_msgs::definition::{action_text, split_action};
    use cpr_msgs::RosAction;
    let text = cpr::Compress::action_text();
    assert_eq!(Some(text), action_text("cpr_msgs/action/Compress"));
    let (goal, result, feedback) = split_action(text).unwrap();
    assert_eq!(cpr::CompressGoal::msg_text(), goal);
    assert_eq!(cpr::CompressResult::msg_text(), result);
    assert_eq!(cpr::CompressFeedback::msg_text(), feedback);
    assert!(goal.contains("uint32 compressions ") && !goal.contains("---"));
    assert!(feedback.contains("uint32 compressions_until_pause"));
    // The feedback topic's type carries the goal id and the feedback part, which its
    // definition names as an action part.
    assert_eq!(
        cpr::CompressFeedbackMessage::definition(),
        format!(
            "{}{}{}",
            "unique_identifier_msgs/UUID goal_id\nCompress_Feedback feedback\n",
            section("cpr_msgs/action/Compress_Feedback"),
            section("unique_identifier_msgs/msg/UUID"),
        )
    );
    assert_eq!(
        cpr::CompressSendGoalResponse::definition(),
        format!(
            "bool accepted\nbuiltin_interfaces/Time stamp\n{}",
            section("builtin_interfaces/msg/Time")
        )
    );
    assert_eq!(
        cpr::CompressSendGoalRequest::dds_type_name(),
        "cpr_msgs::action::dds_::Compress_SendGoal_Request_"
    );
    assert_eq!(
        <cpr::Compress as RosAction>::SendGoal::request_type_name(),
        "cpr_msgs::action::dds_::Compress_SendGoal_Request_"
    );
    assert_eq!(
        cpr::CompressFeedbackMessage::dds_type_name(),
        "cpr_msgs::action::dds_::Compress_FeedbackMessage_"
    );
    assert_eq!(cpr::Compress::ROS_NAME, "cpr_msgs/action/Compress");
    assert!(msg_text("cpr_msgs/action/Compress").is_none());
    assert!(msg_text("cpr_msgs/action/Nothing_Goal").is_none());
}

#[test]
fn compress_action_is_built_by_the_ros_package() {
    let cmake = include_str!("../CMakeLists.txt");
    let package = include_str!("../package.xml");
    assert!(cmake.contains("\"action/Compress.action\""));
    assert!(cmake.contains("find_package(action_msgs REQUIRED)"));
    assert!(cmake.contains("DEPENDENCIES action_msgs builtin_interfaces"));
    assert!(package.contains("<depend>action_msgs</depend>"));
}

#[test]
fn service_texts_split_at_the_dashes() {
    assert_eq!(TriggerRequest::msg_text(), "");
    assert!(TriggerResponse::msg_text().starts_with("bool success"));
    assert!(SetBoolRequest::msg_text().starts_with("bool data"));
    assert!(!SetBoolRequest::msg_text().contains("---"));
    let (req, resp) = split_srv(cpr::SetMode::srv_text()).unwrap();
    assert!(req.contains("string mode"));
    assert!(resp.contains("bool success") && resp.contains("string message"));
    assert!(msg_text("std_srvs/srv/Trigger").is_none());
    // An empty request is the empty text (rosidl gives it one uint8 member).
    assert_eq!(cpr_msgs::lifecycle_msgs::GetStateRequest::msg_text(), "");
    assert!(cpr_msgs::lifecycle_msgs::ChangeStateResponse::msg_text().contains("bool success"));
}

#[test]
fn constants_match_msg_files() {
    let status = msg_text("cpr_msgs/msg/CprStatus").unwrap();
    for (name, value) in [
        ("MODE_CONTINUOUS", cpr::CprStatus::MODE_CONTINUOUS),
        ("MODE_30_2", cpr::CprStatus::MODE_30_2),
        ("MODE_15_2", cpr::CprStatus::MODE_15_2),
        ("PHASE_IDLE", cpr::CprStatus::PHASE_IDLE),
        ("PHASE_ADJUST", cpr::CprStatus::PHASE_ADJUST),
        ("PHASE_ACTIVE", cpr::CprStatus::PHASE_ACTIVE),
        ("PHASE_PAUSED", cpr::CprStatus::PHASE_PAUSED),
        ("PHASE_STOPPED", cpr::CprStatus::PHASE_STOPPED),
    ] {
        assert!(
            status.contains(&format!("\nstring {name}=\"{value}\"\n")),
            "{name}"
        );
    }
    let diag = msg_text("diagnostic_msgs/msg/DiagnosticStatus").unwrap();
    for (name, value) in [
        ("OK", diagnostic_msgs::DiagnosticStatus::OK),
        ("WARN", diagnostic_msgs::DiagnosticStatus::WARN),
        ("ERROR", diagnostic_msgs::DiagnosticStatus::ERROR),
        ("STALE", diagnostic_msgs::DiagnosticStatus::STALE),
    ] {
        assert!(diag.contains(&format!("\nbyte {name}={value}\n")), "{name}");
    }
    let goal_status = msg_text("action_msgs/msg/GoalStatus").unwrap();
    use cpr_msgs::action_msgs::GoalStatus;
    for (name, value) in [
        ("STATUS_UNKNOWN", GoalStatus::STATUS_UNKNOWN),
        ("STATUS_ACCEPTED", GoalStatus::STATUS_ACCEPTED),
        ("STATUS_EXECUTING", GoalStatus::STATUS_EXECUTING),
        ("STATUS_CANCELING", GoalStatus::STATUS_CANCELING),
        ("STATUS_SUCCEEDED", GoalStatus::STATUS_SUCCEEDED),
        ("STATUS_CANCELED", GoalStatus::STATUS_CANCELED),
        ("STATUS_ABORTED", GoalStatus::STATUS_ABORTED),
    ] {
        let line = goal_status
            .lines()
            .find(|l| l.starts_with(&format!("int8 {name} ")))
            .unwrap_or_else(|| panic!("{name}"));
        assert_eq!(line.split('=').nth(1).unwrap().trim(), value.to_string());
    }
    let cancel = cpr_msgs::action_msgs::CancelGoalResponse::msg_text();
    use cpr_msgs::action_msgs::CancelGoalResponse as C;
    for (name, value) in [
        ("ERROR_NONE", C::ERROR_NONE),
        ("ERROR_REJECTED", C::ERROR_REJECTED),
        ("ERROR_UNKNOWN_GOAL_ID", C::ERROR_UNKNOWN_GOAL_ID),
        ("ERROR_GOAL_TERMINATED", C::ERROR_GOAL_TERMINATED),
    ] {
        assert!(
            cancel.contains(&format!("\nint8 {name}={value}\n")),
            "{name}"
        );
    }
    // Every constant of lifecycle_msgs State and Transition, by name and value.
    use cpr_msgs::lifecycle_msgs::{State, Transition};
    let lifecycle_consts = |ros_name: &str| -> Vec<(String, u8)> {
        msg_text(ros_name)
            .unwrap()
            .lines()
            .filter_map(|l| l.strip_prefix("uint8 "))
            .filter_map(|l| l.split_once('='))
            .map(|(n, v)| (n.trim().to_string(), v.trim().parse().unwrap()))
            .collect()
    };
    let state: Vec<(String, u8)> = [
        ("PRIMARY_STATE_UNKNOWN", State::PRIMARY_STATE_UNKNOWN),
        (
            "PRIMARY_STATE_UNCONFIGURED",
            State::PRIMARY_STATE_UNCONFIGURED,
        ),
        ("PRIMARY_STATE_INACTIVE", State::PRIMARY_STATE_INACTIVE),
        ("PRIMARY_STATE_ACTIVE", State::PRIMARY_STATE_ACTIVE),
        ("PRIMARY_STATE_FINALIZED", State::PRIMARY_STATE_FINALIZED),
        (
            "TRANSITION_STATE_CONFIGURING",
            State::TRANSITION_STATE_CONFIGURING,
        ),
        (
            "TRANSITION_STATE_CLEANINGUP",
            State::TRANSITION_STATE_CLEANINGUP,
        ),
        (
            "TRANSITION_STATE_SHUTTINGDOWN",
            State::TRANSITION_STATE_SHUTTINGDOWN,
        ),
        (
            "TRANSITION_STATE_ACTIVATING",
            State::TRANSITION_STATE_ACTIVATING,
        ),
        (
            "TRANSITION_STATE_DEACTIVATING",
            State::TRANSITION_STATE_DEACTIVATING,
        ),
        (
            "TRANSITION_STATE_ERRORPROCESSING",
            State::TRANSITION_STATE_ERRORPROCESSING,
        ),
    ]
    .into_iter()
    .map(|(n, v)| (n.to_string(), v))
    .collect();
    assert_eq!(lifecycle_consts("lifecycle_msgs/msg/State"), state);
    let transition: Vec<(String, u8)> = [
        ("TRANSITION_CREATE", Transition::TRANSITION_CREATE),
        ("TRANSITION_CONFIGURE", Transition::TRANSITION_CONFIGURE),
        ("TRANSITION_CLEANUP", Transition::TRANSITION_CLEANUP),
        ("TRANSITION_ACTIVATE", Transition::TRANSITION_ACTIVATE),
        ("TRANSITION_DEACTIVATE", Transition::TRANSITION_DEACTIVATE),
        (
            "TRANSITION_UNCONFIGURED_SHUTDOWN",
            Transition::TRANSITION_UNCONFIGURED_SHUTDOWN,
        ),
        (
            "TRANSITION_INACTIVE_SHUTDOWN",
            Transition::TRANSITION_INACTIVE_SHUTDOWN,
        ),
        (
            "TRANSITION_ACTIVE_SHUTDOWN",
            Transition::TRANSITION_ACTIVE_SHUTDOWN,
        ),
        ("TRANSITION_DESTROY", Transition::TRANSITION_DESTROY),
        (
            "TRANSITION_ON_CONFIGURE_SUCCESS",
            Transition::TRANSITION_ON_CONFIGURE_SUCCESS,
        ),
        (
            "TRANSITION_ON_CONFIGURE_FAILURE",
            Transition::TRANSITION_ON_CONFIGURE_FAILURE,
        ),
        (
            "TRANSITION_ON_CONFIGURE_ERROR",
            Transition::TRANSITION_ON_CONFIGURE_ERROR,
        ),
        (
            "TRANSITION_ON_CLEANUP_SUCCESS",
            Transition::TRANSITION_ON_CLEANUP_SUCCESS,
        ),
        (
            "TRANSITION_ON_CLEANUP_FAILURE",
            Transition::TRANSITION_ON_CLEANUP_FAILURE,
        ),
        (
            "TRANSITION_ON_CLEANUP_ERROR",
            Transition::TRANSITION_ON_CLEANUP_ERROR,
        ),
        (
            "TRANSITION_ON_ACTIVATE_SUCCESS",
            Transition::TRANSITION_ON_ACTIVATE_SUCCESS,
        ),
        (
            "TRANSITION_ON_ACTIVATE_FAILURE",
            Transition::TRANSITION_ON_ACTIVATE_FAILURE,
        ),
        (
            "TRANSITION_ON_ACTIVATE_ERROR",
            Transition::TRANSITION_ON_ACTIVATE_ERROR,
        ),
        (
            "TRANSITION_ON_DEACTIVATE_SUCCESS",
            Transition::TRANSITION_ON_DEACTIVATE_SUCCESS,
        ),
        (
            "TRANSITION_ON_DEACTIVATE_FAILURE",
            Transition::TRANSITION_ON_DEACTIVATE_FAILURE,
        ),
        (
            "TRANSITION_ON_DEACTIVATE_ERROR",
            Transition::TRANSITION_ON_DEACTIVATE_ERROR,
        ),
        (
            "TRANSITION_ON_SHUTDOWN_SUCCESS",
            Transition::TRANSITION_ON_SHUTDOWN_SUCCESS,
        ),
        (
            "TRANSITION_ON_SHUTDOWN_FAILURE",
            Transition::TRANSITION_ON_SHUTDOWN_FAILURE,
        ),
        (
            "TRANSITION_ON_SHUTDOWN_ERROR",
            Transition::TRANSITION_ON_SHUTDOWN_ERROR,
        ),
        (
            "TRANSITION_ON_ERROR_SUCCESS",
            Transition::TRANSITION_ON_ERROR_SUCCESS,
        ),
        (
            "TRANSITION_ON_ERROR_FAILURE",
            Transition::TRANSITION_ON_ERROR_FAILURE,
        ),
        (
            "TRANSITION_ON_ERROR_ERROR",
            Transition::TRANSITION_ON_ERROR_ERROR,
        ),
        (
            "TRANSITION_CALLBACK_SUCCESS",
            Transition::TRANSITION_CALLBACK_SUCCESS,
        ),
        (
            "TRANSITION_CALLBACK_FAILURE",
            Transition::TRANSITION_CALLBACK_FAILURE,
        ),
        (
            "TRANSITION_CALLBACK_ERROR",
            Transition::TRANSITION_CALLBACK_ERROR,
        ),
    ]
    .into_iter()
    .map(|(n, v)| (n.to_string(), v))
    .collect();
    assert_eq!(
        lifecycle_consts("lifecycle_msgs/msg/Transition"),
        transition
    );
    let info = msg_text("service_msgs/msg/ServiceEventInfo").unwrap();
    use cpr_msgs::service_msgs::ServiceEventInfo as I;
    for (name, value) in [
        ("REQUEST_SENT", I::REQUEST_SENT),
        ("REQUEST_RECEIVED", I::REQUEST_RECEIVED),
        ("RESPONSE_SENT", I::RESPONSE_SENT),
        ("RESPONSE_RECEIVED", I::RESPONSE_RECEIVED),
    ] {
        assert!(
            info.contains(&format!("uint8 {name} = {value}\n")),
            "{name}"
        );
    }
    let log = msg_text("rcl_interfaces/msg/Log").unwrap();
    for (name, value) in [
        ("DEBUG", rcl_interfaces::Log::DEBUG),
        ("INFO", rcl_interfaces::Log::INFO),
        ("WARN", rcl_interfaces::Log::WARN),
        ("ERROR", rcl_interfaces::Log::ERROR),
        ("FATAL", rcl_interfaces::Log::FATAL),
    ] {
        assert!(log.contains(&format!("\nuint8 {name}={value}\n")), "{name}");
    }
}

#[test]
fn time_conversions() {
    use cpr_msgs::builtin_interfaces::Time;
    assert_eq!(Time::from_secs_f64(-1.7), Time::new(-2, 300_000_000));
    assert_eq!(Time::from_secs_f64(1.7), Time::new(1, 700_000_000));
    assert_eq!(Time::new(-2, 300_000_000).to_nanos(), -1_700_000_000);
    assert_eq!(Time::from_nanos(i64::MAX), Time::new(i32::MAX, 999_999_999));
    assert_eq!(Time::from_nanos(i64::MIN), Time::new(i32::MIN, 0));
    assert!((Time::new(3, 250_000_000).as_secs_f64() - 3.25).abs() < 1e-12);
    assert!(Time::now().sec > 1_600_000_000);
}
