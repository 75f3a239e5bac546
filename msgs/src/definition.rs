//! The `.msg` / `.srv` / `.action` texts of every type in this crate and the assembly
//! of full message definitions in the `ros2msg` schema encoding that rosbag2 writes to
//! MCAP.
//!
//! `ros2msg` (see rosbag2's `docs/message_definition_encoding.md`): the top-level
//! `.msg` text, then for each type it depends on, recursively and each type once, a
//! newline, a line of 80 `=`, a line `MSG: pkg/msg/Type` and that type's text.
//! Dependencies are taken in sorted order and expanded depth first, as rosbag2's
//! `LocalMessageDefinitionSource` does.
//!
//! Actions: the goal, result and feedback parts (`pkg/action/Name_Goal`, `_Result`,
//! `_Feedback`) are the three sections of the `.action` file. rosidl derives four more
//! messages from them, which have no file: `Name_SendGoal_Request` (`goal_id`, `goal`),
//! `Name_SendGoal_Response` (`accepted`, `stamp`), `Name_GetResult_Request` (`goal_id`),
//! `Name_GetResult_Response` (`status`, `result`) and `Name_FeedbackMessage` (`goal_id`,
//! `feedback`). Their texts here are written in `.msg` syntax with the part they carry
//! named bare (`Compress_Goal goal`), and a bare name in a text of an action resolves to
//! that action's part when there is one (`MSG: cpr_msgs/action/Compress_Goal`), so
//! readers that key types by package and name decode them: rosbags does
//! (`tests/compress_action.rs`); mcap-ros2-support's parser refuses any type name with an
//! underscore (`Compress_FeedbackMessage`), so it cannot decode these. rosbag2 itself
//! (Jazzy) leaves the definition of action types empty.

/// The separator line between definitions (80 `=`).
pub const SEPARATOR: &str =
    "================================================================================";

/// One `.msg`, `.srv` or `.action` file (`pkg/msg/Type`, `pkg/srv/Type`,
/// `pkg/action/Type`) or a message rosidl derives from an action, and its text.
struct Source {
    name: &'static str,
    text: &'static str,
}

macro_rules! sources {
    ($($name:literal => $path:literal),* $(,)?) => {
        &[$(Source { name: $name, text: include_str!(concat!("../", $path)) }),*]
    };
}

/// Every `.msg` / `.srv` / `.action` text this crate knows. The cpr_msgs files are the
/// ones the ROS interface package builds; the standard ones are copies of the official
/// ROS 2 Jazzy files under `std/`.
static SOURCES: &[Source] = sources! {
    "builtin_interfaces/msg/Time" => "std/builtin_interfaces/msg/Time.msg",
    "std_msgs/msg/Header" => "std/std_msgs/msg/Header.msg",
    "std_msgs/msg/Bool" => "std/std_msgs/msg/Bool.msg",
    "std_msgs/msg/String" => "std/std_msgs/msg/String.msg",
    "std_msgs/msg/Float64MultiArray" => "std/std_msgs/msg/Float64MultiArray.msg",
    "std_msgs/msg/MultiArrayLayout" => "std/std_msgs/msg/MultiArrayLayout.msg",
    "std_msgs/msg/MultiArrayDimension" => "std/std_msgs/msg/MultiArrayDimension.msg",
    "sensor_msgs/msg/JointState" => "std/sensor_msgs/msg/JointState.msg",
    "geometry_msgs/msg/Point" => "std/geometry_msgs/msg/Point.msg",
    "geometry_msgs/msg/Vector3" => "std/geometry_msgs/msg/Vector3.msg",
    "geometry_msgs/msg/PointStamped" => "std/geometry_msgs/msg/PointStamped.msg",
    "geometry_msgs/msg/Twist" => "std/geometry_msgs/msg/Twist.msg",
    "geometry_msgs/msg/Quaternion" => "std/geometry_msgs/msg/Quaternion.msg",
    "geometry_msgs/msg/Transform" => "std/geometry_msgs/msg/Transform.msg",
    "geometry_msgs/msg/TransformStamped" => "std/geometry_msgs/msg/TransformStamped.msg",
    "tf2_msgs/msg/TFMessage" => "std/tf2_msgs/msg/TFMessage.msg",
    "rosgraph_msgs/msg/Clock" => "std/rosgraph_msgs/msg/Clock.msg",
    "unique_identifier_msgs/msg/UUID" => "std/unique_identifier_msgs/msg/UUID.msg",
    "service_msgs/msg/ServiceEventInfo" => "std/service_msgs/msg/ServiceEventInfo.msg",
    "diagnostic_msgs/msg/DiagnosticArray" => "std/diagnostic_msgs/msg/DiagnosticArray.msg",
    "diagnostic_msgs/msg/DiagnosticStatus" => "std/diagnostic_msgs/msg/DiagnosticStatus.msg",
    "diagnostic_msgs/msg/KeyValue" => "std/diagnostic_msgs/msg/KeyValue.msg",
    "rcl_interfaces/msg/Log" => "std/rcl_interfaces/msg/Log.msg",
    "action_msgs/msg/GoalInfo" => "std/action_msgs/msg/GoalInfo.msg",
    "action_msgs/msg/GoalStatus" => "std/action_msgs/msg/GoalStatus.msg",
    "action_msgs/msg/GoalStatusArray" => "std/action_msgs/msg/GoalStatusArray.msg",
    "action_msgs/srv/CancelGoal" => "std/action_msgs/srv/CancelGoal.srv",
    "lifecycle_msgs/msg/State" => "std/lifecycle_msgs/msg/State.msg",
    "lifecycle_msgs/msg/Transition" => "std/lifecycle_msgs/msg/Transition.msg",
    "lifecycle_msgs/msg/TransitionDescription" => "std/lifecycle_msgs/msg/TransitionDescription.msg",
    "lifecycle_msgs/msg/TransitionEvent" => "std/lifecycle_msgs/msg/TransitionEvent.msg",
    "lifecycle_msgs/srv/ChangeState" => "std/lifecycle_msgs/srv/ChangeState.srv",
    "lifecycle_msgs/srv/GetState" => "std/lifecycle_msgs/srv/GetState.srv",
    "lifecycle_msgs/srv/GetAvailableStates" => "std/lifecycle_msgs/srv/GetAvailableStates.srv",
    "lifecycle_msgs/srv/GetAvailableTransitions" => "std/lifecycle_msgs/srv/GetAvailableTransitions.srv",
    "std_srvs/srv/Trigger" => "std/std_srvs/srv/Trigger.srv",
    "std_srvs/srv/SetBool" => "std/std_srvs/srv/SetBool.srv",
    "cpr_msgs/msg/TaskSetpoint" => "msg/TaskSetpoint.msg",
    "cpr_msgs/msg/JointSetpoint" => "msg/JointSetpoint.msg",
    "cpr_msgs/msg/ControllerState" => "msg/ControllerState.msg",
    "cpr_msgs/msg/CprStatus" => "msg/CprStatus.msg",
    "cpr_msgs/srv/SetMode" => "srv/SetMode.srv",
    "cpr_msgs/action/Compress" => "action/Compress.action",
};

/// The texts of the messages rosidl derives from an action (see the module docs).
macro_rules! action_derived {
    ($($pkg:literal / $name:literal),* $(,)?) => {
        &[$(
            Source {
                name: concat!($pkg, "/action/", $name, "_SendGoal_Request"),
                text: concat!("unique_identifier_msgs/UUID goal_id\n", $name, "_Goal goal\n"),
            },
            Source {
                name: concat!($pkg, "/action/", $name, "_SendGoal_Response"),
                text: "bool accepted\nbuiltin_interfaces/Time stamp\n",
            },
            Source {
                name: concat!($pkg, "/action/", $name, "_GetResult_Request"),
                text: "unique_identifier_msgs/UUID goal_id\n",
            },
            Source {
                name: concat!($pkg, "/action/", $name, "_GetResult_Response"),
                text: concat!("int8 status\n", $name, "_Result result\n"),
            },
            Source {
                name: concat!($pkg, "/action/", $name, "_FeedbackMessage"),
                text: concat!("unique_identifier_msgs/UUID goal_id\n", $name, "_Feedback feedback\n"),
            },
        )*]
    };
}

static ACTION_DERIVED: &[Source] = action_derived!("cpr_msgs" / "Compress");

/// Names (`pkg/msg/Type`, `pkg/srv/Type`, `pkg/action/Type`) of every `.msg`, `.srv`
/// and `.action` file known.
pub fn source_names() -> impl Iterator<Item = &'static str> {
    SOURCES.iter().map(|s| s.name)
}

/// Text of a `.msg`, `.srv` or `.action` file by its name (`pkg/msg/Type`,
/// `pkg/srv/Type`, `pkg/action/Type`), unsplit.
pub fn interface_text(name: &str) -> Option<&'static str> {
    SOURCES.iter().find(|s| s.name == name).map(|s| s.text)
}

/// Text of a `.srv` file (`pkg/srv/Type`), unsplit.
pub fn srv_text(ros_name: &str) -> Option<&'static str> {
    interface_text(ros_name).filter(|_| kind_of(ros_name) == "srv")
}

/// Text of an `.action` file (`pkg/action/Type`), unsplit.
pub fn action_text(ros_name: &str) -> Option<&'static str> {
    interface_text(ros_name).filter(|_| kind_of(ros_name) == "action")
}

/// Splits a text at its lines `---` (a `.srv` into 2 parts, an `.action` into 3).
pub fn split_sections(text: &str) -> Vec<&str> {
    let mut parts = Vec::new();
    let mut start = 0;
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        if line.trim() == "---" {
            parts.push(&text[start..offset]);
            start = offset + line.len();
        }
        offset += line.len();
    }
    parts.push(&text[start..]);
    parts
}

/// Splits a `.srv` text at its `---` line into request and response texts.
pub fn split_srv(text: &'static str) -> Option<(&'static str, &'static str)> {
    match split_sections(text).as_slice() {
        [req, resp] => Some((req, resp)),
        _ => None,
    }
}

/// Splits an `.action` text at its `---` lines into goal, result and feedback texts.
pub fn split_action(text: &'static str) -> Option<(&'static str, &'static str, &'static str)> {
    match split_sections(text).as_slice() {
        [goal, result, feedback] => Some((goal, result, feedback)),
        _ => None,
    }
}

/// The `.msg` text of one type, without its dependencies. Service parts are named
/// `pkg/srv/Type_Request` and `pkg/srv/Type_Response`, action parts
/// `pkg/action/Type_Goal`, `_Result`, `_Feedback`, and the messages rosidl derives from
/// an action `pkg/action/Type_SendGoal_Request` etc. (see the module docs), as rosidl
/// names them.
pub fn msg_text(ros_name: &str) -> Option<&'static str> {
    if let Some(s) = SOURCES.iter().find(|s| s.name == ros_name) {
        return (kind_of(s.name) == "msg").then_some(s.text);
    }
    if let Some(s) = ACTION_DERIVED.iter().find(|s| s.name == ros_name) {
        return Some(s.text);
    }
    let suffix_of = |suffix: &str| ros_name.strip_suffix(suffix);
    match kind_of(ros_name) {
        "srv" => {
            if let Some(srv) = suffix_of("_Request") {
                return split_srv(srv_text(srv)?).map(|(req, _)| req);
            }
            let (_, resp) = split_srv(srv_text(suffix_of("_Response")?)?)?;
            Some(resp)
        }
        "action" => {
            for (suffix, index) in [("_Goal", 0), ("_Result", 1), ("_Feedback", 2)] {
                if let Some(action) = suffix_of(suffix) {
                    let (goal, result, feedback) = split_action(action_text(action)?)?;
                    return Some([goal, result, feedback][index]);
                }
            }
            None
        }
        _ => None,
    }
}

/// The kind of a ROS name `pkg/kind/Type` (`msg`, `srv`, `action`).
pub fn kind_of(ros_name: &str) -> &str {
    ros_name.split('/').nth(1).unwrap_or_default()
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

/// The non-primitive field types of a `.msg` text as written (`Header`,
/// `std_msgs/Header`), in order, once each.
fn written_field_types(text: &str) -> Vec<&str> {
    let mut out: Vec<&str> = Vec::new();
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
        if !out.contains(&base) {
            out.push(base);
        }
    }
    out
}

/// The non-primitive types a `.msg` text refers to, as `pkg/msg/Type`, sorted.
pub fn dependencies(text: &str, package: &str) -> Vec<String> {
    let mut deps: Vec<String> = written_field_types(text)
        .into_iter()
        .map(|t| normalize_type_name(t, package))
        .collect();
    deps.sort();
    deps.dedup();
    deps
}

/// The type a field type written in the text of `owner` (`pkg/kind/Type`) refers to, as
/// `pkg/msg/Type`: `Header` and `std_msgs/Header` are resolved as rosidl does (a bare
/// name in the owner's package); in the text of an action part, a bare name that is a
/// part of an action of that package (`Compress_Goal`) is `pkg/action/Compress_Goal`.
pub fn resolve_type_name(type_name: &str, owner: &str) -> String {
    let package = package_of(owner);
    if kind_of(owner) == "action" && !type_name.contains('/') {
        let part = format!("{package}/action/{type_name}");
        if msg_text(&part).is_some() {
            return part;
        }
    }
    normalize_type_name(type_name, package)
}

/// The non-primitive types the text of `owner` refers to (see [`resolve_type_name`]),
/// sorted.
fn dependencies_of(text: &str, owner: &str) -> Vec<String> {
    let mut deps: Vec<String> = written_field_types(text)
        .into_iter()
        .map(|t| resolve_type_name(t, owner))
        .collect();
    deps.sort();
    deps.dedup();
    deps
}

/// The full `ros2msg` definition of a type (`pkg/msg/Type`, a service part
/// `pkg/srv/Type_Request`, an action part `pkg/action/Type_Goal`), or `None` if it or
/// one of its dependencies is unknown.
pub fn full_definition(ros_name: &str) -> Option<String> {
    fn append(name: &str, seen: &mut Vec<String>) -> Option<String> {
        let text = msg_text(name)?;
        let mut out = text.to_string();
        for dep in dependencies_of(text, name) {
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
