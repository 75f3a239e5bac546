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
    let log = msg_text("rcl_interfaces/msg/Log").unwrap();
    for (name, value) in [
        ("DEBUG", rcl_interfaces::Log::DEBUG),
        ("INFO", rcl_interfaces::Log::INFO),
        ("WARN", rcl_interfaces::Log::WARN),
        ("ERROR", rcl_interfaces::Log::ERROR),
        ("FATAL", rcl_interfaces::Log::FATAL),
    ] {
        assert!(log.contains(&format!("\nbyte {name}={value}\n")), "{name}");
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
