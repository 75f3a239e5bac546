//! The `.msg` / `.srv` texts of every type in this crate and the assembly of full
//! message definitions in the `ros2msg` schema encoding that rosbag2 writes to MCAP.
//!
//! `ros2msg` (see rosbag2's `docs/message_definition_encoding.md`): the top-level
//! `.msg` text, then for each type it depends on, recursively and each type once, a
//! newline, a line of 80 `=`, a line `MSG: pkg/msg/Type` and that type's text.
//! Dependencies are taken in sorted order and expanded depth first, as rosbag2's
//! `LocalMessageDefinitionSource` does.

/// The separator line between definitions (80 `=`).
pub const SEPARATOR: &str =
    "================================================================================";

/// One `.msg` or `.srv` file: its ROS 2 name (`pkg/msg/Type`, `pkg/srv/Type`) and text.
struct Source {
    name: &'static str,
    text: &'static str,
}

macro_rules! sources {
    ($($name:literal => $path:literal),* $(,)?) => {
        &[$(Source { name: $name, text: include_str!(concat!("../", $path)) }),*]
    };
}

/// Every `.msg` / `.srv` text this crate knows. The cpr_msgs files are the ones the
/// ROS interface package builds; the standard ones are copies of the official
/// ROS 2 (Humble/Jazzy) files under `std/`.
static SOURCES: &[Source] = sources! {
    "builtin_interfaces/msg/Time" => "std/builtin_interfaces/msg/Time.msg",
    "std_msgs/msg/Header" => "std/std_msgs/msg/Header.msg",
    "std_msgs/msg/Bool" => "std/std_msgs/msg/Bool.msg",
    "std_msgs/msg/Float64MultiArray" => "std/std_msgs/msg/Float64MultiArray.msg",
    "std_msgs/msg/MultiArrayLayout" => "std/std_msgs/msg/MultiArrayLayout.msg",
    "std_msgs/msg/MultiArrayDimension" => "std/std_msgs/msg/MultiArrayDimension.msg",
    "sensor_msgs/msg/JointState" => "std/sensor_msgs/msg/JointState.msg",
    "geometry_msgs/msg/Point" => "std/geometry_msgs/msg/Point.msg",
    "geometry_msgs/msg/Vector3" => "std/geometry_msgs/msg/Vector3.msg",
    "geometry_msgs/msg/PointStamped" => "std/geometry_msgs/msg/PointStamped.msg",
    "geometry_msgs/msg/Twist" => "std/geometry_msgs/msg/Twist.msg",
    "diagnostic_msgs/msg/DiagnosticArray" => "std/diagnostic_msgs/msg/DiagnosticArray.msg",
    "diagnostic_msgs/msg/DiagnosticStatus" => "std/diagnostic_msgs/msg/DiagnosticStatus.msg",
    "diagnostic_msgs/msg/KeyValue" => "std/diagnostic_msgs/msg/KeyValue.msg",
    "rcl_interfaces/msg/Log" => "std/rcl_interfaces/msg/Log.msg",
    "std_srvs/srv/Trigger" => "std/std_srvs/srv/Trigger.srv",
    "std_srvs/srv/SetBool" => "std/std_srvs/srv/SetBool.srv",
    "cpr_msgs/msg/TaskSetpoint" => "msg/TaskSetpoint.msg",
    "cpr_msgs/msg/JointSetpoint" => "msg/JointSetpoint.msg",
    "cpr_msgs/msg/ControllerState" => "msg/ControllerState.msg",
    "cpr_msgs/msg/CprStatus" => "msg/CprStatus.msg",
    "cpr_msgs/srv/SetMode" => "srv/SetMode.srv",
};

/// Names (`pkg/msg/Type`, `pkg/srv/Type`) of every `.msg` and `.srv` file known.
pub fn source_names() -> impl Iterator<Item = &'static str> {
    SOURCES.iter().map(|s| s.name)
}

/// Text of a `.srv` file (`pkg/srv/Type`), unsplit.
pub fn srv_text(ros_name: &str) -> Option<&'static str> {
    SOURCES
        .iter()
        .find(|s| s.name == ros_name && s.name.contains("/srv/"))
        .map(|s| s.text)
}

/// Splits a `.srv` text at its `---` line into request and response texts.
pub fn split_srv(text: &'static str) -> Option<(&'static str, &'static str)> {
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        if line.trim() == "---" {
            return Some((&text[..offset], &text[offset + line.len()..]));
        }
        offset += line.len();
    }
    None
}

/// The `.msg` text of one type, without its dependencies. Service parts are named
/// `pkg/srv/Type_Request` and `pkg/srv/Type_Response`, as rosidl names them.
pub fn msg_text(ros_name: &str) -> Option<&'static str> {
    if let Some(s) = SOURCES.iter().find(|s| s.name == ros_name) {
        if s.name.contains("/msg/") {
            return Some(s.text);
        }
        return None;
    }
    let (srv, part) = ros_name
        .strip_suffix("_Request")
        .map(|s| (s, 0))
        .or_else(|| ros_name.strip_suffix("_Response").map(|s| (s, 1)))?;
    let (req, resp) = split_srv(srv_text(srv)?)?;
    Some(if part == 0 { req } else { resp })
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// Normalises a field type as written in a `.msg` (`Header`, `std_msgs/Header`,
/// `std_msgs/msg/Header`) to `pkg/msg/Type`, resolving a bare name in `package`.
pub fn normalize_type_name(type_name: &str, package: &str) -> String {
    let parts: Vec<&str> = type_name.split('/').collect();
    match parts.as_slice() {
        [t] => format!("{package}/msg/{t}"),
        [p, t] => format!("{p}/msg/{t}"),
        _ => type_name.to_string(),
    }
}

/// The package of a ROS name `pkg/kind/Type`.
pub fn package_of(ros_name: &str) -> &str {
    ros_name.split('/').next().unwrap_or(ros_name)
}

/// The non-primitive types a `.msg` text refers to, as `pkg/msg/Type`, sorted.
pub fn dependencies(text: &str, package: &str) -> Vec<String> {
    let mut deps: Vec<String> = Vec::new();
    for line in text.lines() {
        let line = line.trim_start();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let Some((token, rest)) = line.split_once(char::is_whitespace) else {
            continue;
        };
        if rest.trim().is_empty() {
            continue;
        }
        let base = token.split('[').next().unwrap_or(token);
        // Bounded strings (`string<=5`) are primitive.
        let base = base.split("<=").next().unwrap_or(base);
        if base.is_empty()
            || !base
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
            || PRIMITIVES.contains(&base)
        {
            continue;
        }
        let dep = normalize_type_name(base, package);
        if !deps.contains(&dep) {
            deps.push(dep);
        }
    }
    deps.sort();
    deps
}

/// The full `ros2msg` definition of a type (`pkg/msg/Type`, or a service part
/// `pkg/srv/Type_Request`), or `None` if it or one of its dependencies is unknown.
pub fn full_definition(ros_name: &str) -> Option<String> {
    fn append(name: &str, seen: &mut Vec<String>) -> Option<String> {
        let text = msg_text(name)?;
        let mut out = text.to_string();
        for dep in dependencies(text, package_of(name)) {
            if seen.contains(&dep) {
                continue;
            }
            seen.push(dep.clone());
            out.push('\n');
            out.push_str(SEPARATOR);
            out.push_str("\nMSG: ");
            out.push_str(&dep);
            out.push('\n');
            out.push_str(&append(&dep, seen)?);
        }
        Some(out)
    }
    append(ros_name, &mut Vec::new())
}

/// The DDS type name of a ROS 2 type: `sensor_msgs/msg/JointState` →
/// `sensor_msgs::msg::dds_::JointState_` (services: `std_srvs/srv/Trigger_Request`
/// → `std_srvs::srv::dds_::Trigger_Request_`).
pub fn dds_type_name(ros_name: &str) -> String {
    let mut parts: Vec<&str> = ros_name.split('/').collect();
    let last = parts.pop().unwrap_or_default();
    let mut out = String::new();
    for p in parts {
        out.push_str(p);
        out.push_str("::");
    }
    out.push_str("dds_::");
    out.push_str(last);
    out.push('_');
    out
}
