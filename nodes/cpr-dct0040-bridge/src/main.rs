//! `cpr-dct0040-bridge [--ros-args ...]`: the ROS 2 node between /cpr/effort_command,
//! /cpr/joint_states and the DCT0040 drive on RS485. See the crate docs.

use cpr_dct0040_bridge::{config, cycle, node, Shared};
use cpr_params::UndeclaredPolicy;
use cpr_ros::{exit_bad_input, shutdown_signal, NodeSpec, RosNode};
use std::sync::atomic::Ordering;
use std::sync::Arc;

const PROGRAM: &str = "cpr-dct0040-bridge";

#[tokio::main(flavor = "current_thread")]
async fn main() {
    // Before the serial thread can enable the drive: a SIGINT from then on ends in the
    // orderly disable, never in the default action's kill (which leaves the drive to its
    // watchdog).
    let shutdown = shutdown_signal();
    let spec = NodeSpec {
        default_name: "cpr_dct0040_bridge",
        default_namespace: "/cpr",
        parameters: config::declarations(),
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    };
    let mut node = RosNode::start(spec).unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let config = match config::from_lookup(|name| node.parameter(name)) {
        Ok(c) => c,
        Err(e) => {
            node.shutdown();
            exit_bad_input(PROGRAM, e)
        }
    };
    let shared = Arc::new(Shared::new(config.torque_limit, config.auto_enable));
    let io = match cycle::spawn(
        config.clone(),
        Arc::clone(&shared),
        config.realtime_priority,
    ) {
        Ok((handle, warning)) => {
            if let Some(w) = warning {
                node.logger().warn(&w);
            }
            handle
        }
        Err(e) => {
            node.logger()
                .error(&format!("cannot start the serial thread: {e}"));
            node.shutdown();
            std::process::exit(1);
        }
    };
    let result = node::run(&mut node, &config, Arc::clone(&shared), shutdown).await;
    shared.control.stop.store(true, Ordering::Release);
    let _ = io.join();
    if let Err(e) = result {
        node.logger().error(&e.to_string());
        node.shutdown();
        std::process::exit(1);
    }
    node.shutdown();
}
