//! `cpr-probe`: a small `ros2 topic echo/pub` and `ros2 service call` for the tests (and for
//! a user without a ROS install). Messages are JSON (the serde form of the cpr-msgs types).
//!
//!   cpr-probe echo TOPIC TYPE [--count N] [--timeout S]
//!   cpr-probe pub TOPIC TYPE JSON [--rate HZ] [--count N]
//!   cpr-probe call SERVICE std_srvs/srv/Trigger|std_srvs/srv/SetBool [JSON] [--timeout S]
//!   cpr-probe latency - - [--duration S]
//!   cpr-probe param-set NODE NAME VALUE      (VALUE typed as `-p name:=VALUE`)
//!   cpr-probe param-get NODE NAME
//!
//! The parameter commands call the node's ROS 2 parameter services
//! (rcl_interfaces/srv/SetParameters, GetParameters), as `ros2 param set/get` does.
//!
//! `latency` measures the loop: for each /cpr/controller_state (stamped with the joint state it
//! acted on) the time from that joint state's stamp (taken by the bridge when the drive's reply
//! arrived) to its arrival here, which is when the effort command published with it reaches
//! the bridge, up to one DDS hop; and the gaps between joint-state stamps (missed cycles).
//! Prints one JSON line with p50/p99/max (s) and counts.
//!
//! TYPE is a ROS 2 name, e.g. sensor_msgs/msg/JointState. Echo prints one JSON line per
//! message with the receive time `t` (s since the epoch). Exit 0 when done, 1 on timeout,
//! 2 on bad arguments.

use cpr_msgs::diagnostic_msgs::DiagnosticArray;
use cpr_msgs::geometry_msgs::{PointStamped, Twist};
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::{Bool, Float64MultiArray};
use cpr_msgs::std_srvs::{SetBool, SetBoolRequest, Trigger, TriggerRequest};
use cpr_msgs::{ControllerState, CprStatus, JointSetpoint, RosMessage, TaskSetpoint};
use cpr_ros::{exit_bad_input, time, DdsEnvironment, NodeSpec, RosNode, TopicRole, Wire};
use futures::StreamExt;
use serde::{de::DeserializeOwned, Serialize};
use std::time::Duration;

const PROGRAM: &str = "cpr-probe";

fn role_for(topic: &str) -> TopicRole {
    match topic.rsplit('/').next().unwrap_or_default() {
        "joint_states" => TopicRole::Sensor,
        "effort_command" => TopicRole::Command,
        "status" | "estop" | "tf_static" | "robot_description" => TopicRole::Latched,
        "tf" => TopicRole::Transforms,
        "target" | "diagnostics" | "rosout" => TopicRole::Event,
        _ => TopicRole::Stream,
    }
}

fn option(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn number(args: &[String], name: &str, default: f64) -> f64 {
    match option(args, name) {
        None => default,
        Some(v) => v
            .parse()
            .unwrap_or_else(|_| exit_bad_input(PROGRAM, format!("{name} {v}: not a number"))),
    }
}

async fn echo<M: RosMessage + DeserializeOwned + Serialize>(
    node: &mut RosNode,
    topic: &str,
    args: &[String],
) -> i32 {
    let count = number(args, "--count", 1.0) as usize;
    let timeout = Duration::from_secs_f64(number(args, "--timeout", 10.0));
    let subscription = match node.subscription::<M>(topic, role_for(topic)) {
        Ok(s) => s,
        Err(e) => exit_bad_input(PROGRAM, e),
    };
    let stream = subscription.async_stream();
    tokio::pin!(stream);
    let mut seen = 0;
    let deadline = tokio::time::sleep(timeout);
    tokio::pin!(deadline);
    while seen < count {
        tokio::select! {
            Some(Ok((message, _))) = stream.next() => {
                let t = time::seconds(&time::now());
                let body = serde_json::to_value(&message).unwrap_or_default();
                println!("{}", serde_json::json!({"t": t, "msg": body}));
                seen += 1;
            }
            _ = &mut deadline => return 1,
        }
    }
    0
}

async fn publish<M: RosMessage + DeserializeOwned + Serialize>(
    node: &mut RosNode,
    topic: &str,
    json: &str,
    args: &[String],
) -> i32 {
    let message: M = serde_json::from_str(json)
        .unwrap_or_else(|e| exit_bad_input(PROGRAM, format!("JSON for {}: {e}", M::ROS_NAME)));
    let rate = number(args, "--rate", 10.0);
    let count = number(args, "--count", 1.0) as usize;
    let publisher = node
        .publisher::<M>(topic, role_for(topic))
        .unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    // Give discovery a moment so the first samples are not lost.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / rate));
    for _ in 0..count {
        ticker.tick().await;
        let _ = publisher.publish(message.clone());
    }
    // Latched topics: stay a little so late joiners get it.
    tokio::time::sleep(Duration::from_millis(500)).await;
    0
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let index = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[index.min(sorted.len() - 1)]
}

async fn latency(node: &mut RosNode, args: &[String]) -> i32 {
    let duration = Duration::from_secs_f64(number(args, "--duration", 10.0));
    let period = 1.0 / number(args, "--rate", 1000.0);
    let states = node
        .subscription::<ControllerState>("controller_state", TopicRole::Stream)
        .unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let joints = node
        .subscription::<JointState>("joint_states", TopicRole::Sensor)
        .unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let state_stream = states.async_stream();
    let joint_stream = joints.async_stream();
    tokio::pin!(state_stream, joint_stream);
    let end = tokio::time::sleep(duration);
    tokio::pin!(end);
    let mut latencies = Vec::new();
    let mut stamps = Vec::new();
    loop {
        tokio::select! {
            Some(Ok((s, _))) = state_stream.next() => {
                latencies.push(time::seconds(&time::now()) - time::seconds(&s.header.stamp));
            }
            Some(Ok((j, _))) = joint_stream.next() => stamps.push(time::seconds(&j.header.stamp)),
            _ = &mut end => break,
        }
    }
    latencies.sort_by(f64::total_cmp);
    let missed: usize = stamps
        .windows(2)
        .map(|w| (((w[1] - w[0]) / period).round() as i64 - 1).max(0) as usize)
        .sum();
    let report = serde_json::json!({
        "samples": latencies.len(),
        "latency_p50_s": percentile(&latencies, 0.5),
        "latency_p99_s": percentile(&latencies, 0.99),
        "latency_max_s": latencies.last().copied().unwrap_or(f64::NAN),
        "joint_states": stamps.len(),
        "missed_cycles": missed,
        "duration_s": duration.as_secs_f64(),
    });
    println!("{report}");
    if latencies.is_empty() {
        1
    } else {
        0
    }
}

async fn parameters(
    node: &mut RosNode,
    verb: &str,
    target: &str,
    name: &str,
    value: Option<&str>,
) -> i32 {
    use ros2_client::rcl_interfaces::{
        GetParametersRequest, GetParametersResponse, SetParametersRequest, SetParametersResponse,
    };
    use ros2_client::{Name, Parameter, ServiceMapping, ServiceTypeName};
    let qos = cpr_ros::qos::service_profile();
    let (service, kind) = if verb == "param-set" {
        ("set_parameters", "SetParameters")
    } else {
        ("get_parameters", "GetParameters")
    };
    let service_name = Name::parse(&format!("{target}/{service}"))
        .unwrap_or_else(|e| exit_bad_input(PROGRAM, format!("{target}: {e:?}")));
    let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
    macro_rules! ask {
        ($req:ty, $resp:ty, $request:expr, $print:expr) => {{
            let client = node
                .inner()
                .create_client::<$req, $resp>(
                    ServiceMapping::Enhanced,
                    &service_name,
                    &ServiceTypeName::new("rcl_interfaces", kind),
                    qos.clone(),
                    qos.clone(),
                )
                .unwrap_or_else(|e| exit_bad_input(PROGRAM, format!("{e:?}")));
            loop {
                if tokio::time::Instant::now() > deadline {
                    return 1;
                }
                let attempt = tokio::time::timeout(Duration::from_secs(2), async {
                    let id = client.async_send_request($request).await.ok()?;
                    client.async_receive_response(id).await.ok()
                })
                .await;
                if let Ok(Some(response)) = attempt {
                    println!("{}", $print(response));
                    return 0;
                }
            }
        }};
    }
    if verb == "param-set" {
        let text = value.unwrap_or_else(|| exit_bad_input(PROGRAM, "param-set needs a value"));
        let args = cpr_params::parse_ros_args(&[
            PROGRAM.to_string(),
            "--ros-args".into(),
            "-p".into(),
            format!("{name}:={text}"),
        ])
        .unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
        let parsed = args
            .params
            .first()
            .map(|(_, v)| v.clone())
            .unwrap_or_else(|| exit_bad_input(PROGRAM, "no value"));
        let parameter = Parameter {
            name: name.to_string(),
            value: cpr_ros::params_bridge::to_ros_value(&parsed),
        };
        ask!(
            SetParametersRequest,
            SetParametersResponse,
            SetParametersRequest {
                parameter: vec![parameter.clone().into()]
            },
            |r: SetParametersResponse| {
                let results: Vec<serde_json::Value> = r
                    .results
                    .iter()
                    .map(|x| serde_json::json!({"successful": x.successful, "reason": x.reason}))
                    .collect();
                serde_json::json!({ "results": results })
            }
        )
    } else {
        ask!(
            GetParametersRequest,
            GetParametersResponse,
            GetParametersRequest {
                names: vec![name.to_string()]
            },
            |r: GetParametersResponse| {
                let values: Vec<String> = r
                    .values
                    .into_iter()
                    .map(|v| format!("{:?}", ros2_client::ParameterValue::from(v)))
                    .collect();
                serde_json::json!({ "values": values })
            }
        )
    }
}

async fn call(
    node: &mut RosNode,
    service: &str,
    kind: &str,
    json: Option<&str>,
    args: &[String],
) -> i32 {
    let timeout = Duration::from_secs_f64(number(args, "--timeout", 10.0));
    macro_rules! call_with {
        ($service_type:ty, $request:expr) => {{
            let client = node
                .client::<$service_type>(service)
                .unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
            let deadline = tokio::time::Instant::now() + timeout;
            loop {
                if tokio::time::Instant::now() > deadline {
                    return 1;
                }
                // The server may not be discovered yet: retry until the deadline.
                let attempt = tokio::time::timeout(Duration::from_secs(2), async {
                    let id = client.async_send_request(Wire($request)).await.ok()?;
                    client.async_receive_response(id).await.ok()
                })
                .await;
                if let Ok(Some(Wire(response))) = attempt {
                    println!("{}", serde_json::to_string(&response).unwrap_or_default());
                    return 0;
                }
            }
        }};
    }
    match kind {
        "std_srvs/srv/Trigger" => call_with!(Trigger, TriggerRequest::default()),
        "std_srvs/srv/SetBool" => {
            let request: SetBoolRequest = serde_json::from_str(json.unwrap_or("{\"data\": true}"))
                .unwrap_or_else(|e| exit_bad_input(PROGRAM, format!("JSON for SetBool: {e}")));
            call_with!(SetBool, request)
        }
        other => exit_bad_input(PROGRAM, format!("service type {other} is not supported")),
    }
}

macro_rules! by_type {
    ($kind:expr, $f:ident, $($args:expr),*) => {
        match $kind {
            "sensor_msgs/msg/JointState" => $f::<JointState>($($args),*).await,
            "std_msgs/msg/Float64MultiArray" => $f::<Float64MultiArray>($($args),*).await,
            "std_msgs/msg/Bool" => $f::<Bool>($($args),*).await,
            "geometry_msgs/msg/PointStamped" => $f::<PointStamped>($($args),*).await,
            "geometry_msgs/msg/Twist" => $f::<Twist>($($args),*).await,
            "cpr_msgs/msg/TaskSetpoint" => $f::<TaskSetpoint>($($args),*).await,
            "cpr_msgs/msg/JointSetpoint" => $f::<JointSetpoint>($($args),*).await,
            "cpr_msgs/msg/ControllerState" => $f::<ControllerState>($($args),*).await,
            "cpr_msgs/msg/CprStatus" => $f::<CprStatus>($($args),*).await,
            "diagnostic_msgs/msg/DiagnosticArray" => $f::<DiagnosticArray>($($args),*).await,
            "rcl_interfaces/msg/Log" => $f::<cpr_msgs::rcl_interfaces::Log>($($args),*).await,
            "rosgraph_msgs/msg/Clock" => $f::<cpr_msgs::rosgraph_msgs::Clock>($($args),*).await,
            "tf2_msgs/msg/TFMessage" => $f::<cpr_msgs::tf2_msgs::TFMessage>($($args),*).await,
            "std_msgs/msg/String" => $f::<cpr_msgs::std_msgs::String>($($args),*).await,
            other => exit_bad_input(PROGRAM, format!("message type {other} is not supported")),
        }
    };
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: cpr-probe echo TOPIC TYPE | pub TOPIC TYPE JSON | call SERVICE TYPE [JSON]";
    let (Some(command), Some(name), Some(kind)) = (args.get(1), args.get(2), args.get(3)) else {
        exit_bad_input(PROGRAM, usage);
    };
    let environment = DdsEnvironment::from_process().unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let spec = NodeSpec {
        default_name: "cpr_probe",
        default_namespace: "/cpr",
        parameters: Vec::new(),
        undeclared: cpr_params::UndeclaredPolicy::Reject,
    };
    let argv = vec![
        PROGRAM.to_string(),
        "--ros-args".into(),
        "-r".into(),
        format!("__node:=cpr_probe_{}", std::process::id()),
    ];
    let mut node = RosNode::start_with(spec, &argv, environment)
        .unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let rest = &args[4..];
    let code = match command.as_str() {
        "echo" => by_type!(kind.as_str(), echo, &mut node, name, rest),
        "pub" => {
            let Some(json) = args.get(4) else {
                exit_bad_input(PROGRAM, usage)
            };
            by_type!(kind.as_str(), publish, &mut node, name, json, &args[5..])
        }
        "latency" => latency(&mut node, rest).await,
        "param-set" | "param-get" => {
            parameters(
                &mut node,
                command,
                name,
                kind,
                args.get(4).map(String::as_str),
            )
            .await
        }
        "call" => {
            call(
                &mut node,
                name,
                kind,
                args.get(4)
                    .map(String::as_str)
                    .filter(|a| !a.starts_with("--")),
                rest,
            )
            .await
        }
        other => exit_bad_input(PROGRAM, format!("unknown command '{other}'; {usage}")),
    };
    node.shutdown();
    std::process::exit(code);
}
