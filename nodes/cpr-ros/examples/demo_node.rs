//! The shape of every node's main loop, in miniature: parameters from `--ros-args`, a timer
//! publishing JointState and a latched CprStatus, a PointStamped subscription, live
//! parameter changes, and a clean exit on SIGINT/SIGTERM. The DDS interop test uses it.
//!
//! `cargo run -p cpr-ros --example demo_node -- --ros-args -p amplitude:=0.25`

use cpr_msgs::geometry_msgs::PointStamped;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::Header;
use cpr_msgs::CprStatus;
use cpr_params::{ParamValue, ParameterDeclaration, UndeclaredPolicy};
use cpr_ros::{exit_bad_input, shutdown_signal, time, NodeSpec, RosNode, TopicRole};
use futures::StreamExt;
use std::time::Duration;

const PROGRAM: &str = "demo_node";

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let spec = NodeSpec {
        default_name: "cpr_demo",
        default_namespace: "/cpr",
        parameters: vec![
            ParameterDeclaration::new("rate_hz", 50.0)
                .description("publish rate (Hz)")
                .float_range(1.0, 1000.0, 0.0)
                .read_only(),
            ParameterDeclaration::new("amplitude", 0.5)
                .description("joint position scale (rad); changeable at run time")
                .float_range(0.0, 10.0, 0.0),
        ],
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    };
    let mut node = RosNode::start(spec).unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    if let Err(e) = run(&mut node).await {
        node.logger().error(&e.to_string());
        node.shutdown();
        std::process::exit(1);
    }
    node.shutdown();
}

async fn run(node: &mut RosNode) -> Result<(), cpr_ros::StartupError> {
    let log = node.logger();
    let joint_states = node.publisher::<JointState>("joint_states", TopicRole::Sensor)?;
    let status = node.publisher::<CprStatus>("status", TopicRole::Latched)?;
    let points = node.subscription::<PointStamped>("platform_position", TopicRole::Stream)?;
    let mut changes = node.take_parameter_changes().expect("taken once");
    let rate = node.parameter_f64("rate_hz").unwrap_or(50.0);
    let mut amplitude = node.parameter_f64("amplitude").unwrap_or(0.5);
    log.info(&format!(
        "{} up: rate {rate} Hz, amplitude {amplitude}",
        node.fully_qualified_name()
    ));

    let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / rate));
    let point_stream = points.async_stream();
    tokio::pin!(point_stream);
    let shutdown = shutdown_signal();
    tokio::pin!(shutdown);
    let mut published: u32 = 0;
    loop {
        tokio::select! {
            _ = ticker.tick() => {
                let header = Header { stamp: time::now(), frame_id: String::new() };
                let message = JointState {
                    header: header.clone(),
                    name: vec!["screw_1".into(), "screw_2".into(), "screw_3".into()],
                    position: vec![amplitude, 2.0 * amplitude, 3.0 * amplitude],
                    velocity: vec![-1.0, 0.0, 1.0],
                    effort: vec![0.01, 0.02, 0.03],
                };
                let _ = joint_states.publish(message);
                published += 1;
                let _ = status.publish(CprStatus {
                    header,
                    mode: "continuous".into(),
                    phase: "IDLE".into(),
                    compressions_done: published,
                    rate_per_min: 102.0,
                    depth_m: 0.053,
                    set_rate_per_min: 102.0,
                    set_depth_m: 0.053,
                    next_pause_in_s: 17.5,
                    compressions_until_pause: 30,
                    estop: false,
                });
            }
            Some(received) = point_stream.next() => match received {
                Ok((p, _)) => println!(
                    "received PointStamped frame={} x={} y={} z={} stamp={}.{:09}",
                    p.header.frame_id, p.point.x, p.point.y, p.point.z, p.header.stamp.sec, p.header.stamp.nanosec
                ),
                Err(e) => log.warn(&format!("bad PointStamped: {e:?}")),
            },
            Some(change) = changes.recv() => {
                if let ("amplitude", ParamValue::Double(v)) = (change.name.as_str(), &change.value) {
                    amplitude = *v;
                    cpr_ros::log_info!(log, "amplitude now {amplitude}");
                }
            }
            _ = &mut shutdown => {
                log.info("shutting down");
                return Ok(());
            }
        }
    }
}
