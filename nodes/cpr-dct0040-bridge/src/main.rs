//! `cpr-dct0040-bridge [--ros-args ...]`: the ROS 2 node between /cpr/effort_command,
//! /cpr/joint_states and the DCT0040 drive on RS485. See the crate docs. With
//! `-p controller:=composed` it also serves `/cpr/cpr_controller`, the controller running in
//! its serial thread (`composed.rs`).

use cpr_cores::controller::{ControllerCore, ControllerParams};
use cpr_cores::robot::{robot_model, robot_parameter_declarations};
use cpr_dct0040_bridge::composed::{controller_argv, ComposedController, ComposedShared};
use cpr_dct0040_bridge::config::ControllerForm;
use cpr_dct0040_bridge::cycle::ComposedParts;
use cpr_dct0040_bridge::{config, controller_node, cycle, node, Shared};
use cpr_model::RobotModel;
use cpr_params::UndeclaredPolicy;
use cpr_ros::{exit_bad_input, shutdown_signal, NodeShell, NodeSpec, RosNode, StartupError};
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
    // The composed form: the controller node beside the bridge's, its core for the serial
    // thread.
    let mut controller: Option<(NodeShell<ControllerParams>, Arc<ComposedShared>, RobotModel)> =
        None;
    let mut parts = None;
    if config.controller == ControllerForm::Composed {
        let argv: Vec<String> = std::env::args().collect();
        let shell = NodeShell::<ControllerParams>::start_beside(
            PROGRAM,
            "cpr_controller",
            robot_parameter_declarations(),
            &controller_argv(&argv),
            &node,
        );
        let model = match robot_model(|name| shell.value_f64(name)) {
            Ok(m) => m,
            Err(e) => {
                node.shutdown();
                shell.bad_input(e)
            }
        };
        let shared = Arc::new(ComposedShared::default());
        parts = Some(ComposedParts {
            controller: ComposedController::new(ControllerCore::new(model, shell.params.clone())),
            shared: Arc::clone(&shared),
            clock: shell.clock.clone(),
        });
        controller = Some((shell, shared, model));
    }
    // Managed: unconfigured until a lifecycle manager configures it (port closed, nothing
    // commanded); otherwise active from the start.
    let shared = Arc::new(if config.managed {
        Shared::unconfigured(config.torque_limit)
    } else {
        Shared::new(config.torque_limit, config.auto_enable)
    });
    let io = match cycle::spawn(
        config.clone(),
        Arc::clone(&shared),
        config.realtime_priority,
        parts,
        node.clock(),
    ) {
        Ok((handle, warnings)) => {
            for w in warnings {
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
    let bridge = node::run(&mut node, &config, Arc::clone(&shared), shutdown);
    let result: Result<(), StartupError> = match controller.as_mut() {
        None => bridge.await,
        Some((shell, composed, model)) => {
            tokio::select! {
                r = bridge => r,
                r = controller_node::serve(shell, Arc::clone(composed), *model) => r,
            }
        }
    };
    shared.control.stop.store(true, Ordering::Release);
    let _ = io.join();
    if let Some((shell, _, _)) = controller {
        shell.node.shutdown();
    }
    if let Err(e) = result {
        node.logger().error(&e.to_string());
        node.shutdown();
        std::process::exit(1);
    }
    node.shutdown();
}
