//! `cpr-state-publisher [--ros-args ...]`: robot_state_publisher for the CPR robot, a thin
//! shell over `cpr_cores::state_publisher::StatePublisher` (the rules are documented and tested
//! there). Publishes the URDF on /robot_description and the fixed transforms on /tf_static
//! once (both reliable, transient local, keep last 1, so late joiners get them), and per
//! due /cpr/joint_states sample the moving links on /tf (reliable, volatile, keep last 100,
//! stamped with the joint state's stamp) at `publish_frequency`.

use cpr_cores::robot::{robot_model, robot_parameter_declarations};
use cpr_cores::state_publisher::{
    check_params, static_tf_message, StatePublisher, StatePublisherParams,
};
use cpr_description::Description;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::String as StringMsg;
use cpr_msgs::tf2_msgs::TFMessage;
use cpr_ros::{shutdown_signal, NodeShell, RateLimitedLog, StartupError, TopicRole};
use futures::StreamExt;
use std::time::Duration;

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let mut shell = NodeShell::<StatePublisherParams>::start(
        "cpr-state-publisher",
        "cpr_state_publisher",
        robot_parameter_declarations(),
    );
    if let Err(e) = check_params(&shell.params) {
        shell.bad_input(e);
    }
    let description = match robot_model(|name| shell.value_f64(name)).and_then(Description::new) {
        Ok(d) => d,
        Err(e) => shell.bad_input(e),
    };
    let core = StatePublisher::new(description, &shell.params);
    let result = run(&mut shell, core).await;
    shell.finish(result)
}

async fn run(
    shell: &mut NodeShell<StatePublisherParams>,
    mut core: StatePublisher,
) -> Result<(), StartupError> {
    let node = &mut shell.node;
    let joint_states = node.subscription::<JointState>("joint_states", TopicRole::Sensor)?;
    let description_pub = node.publisher::<StringMsg>("/robot_description", TopicRole::Latched)?;
    let static_pub = node.publisher::<TFMessage>("/tf_static", TopicRole::Latched)?;
    let tf_pub = node.publisher::<TFMessage>("/tf", TopicRole::Transforms)?;
    let _ = description_pub.publish(StringMsg::new(core.description().urdf()));
    let _ = static_pub.publish(static_tf_message(
        core.description(),
        shell.clock.stamp(shell.clock.now()),
    ));
    shell.log.info(&format!(
        "{} up (/tf at {} Hz)",
        shell.node.fully_qualified_name(),
        shell.params.publish_frequency
    ));
    let log = shell.log.clone();
    let mut refusal_log = RateLimitedLog::default();
    let state_stream = joint_states.async_stream();
    let shutdown = shutdown_signal();
    tokio::pin!(state_stream, shutdown);
    let mut report = tokio::time::interval(Duration::from_secs(1));
    loop {
        tokio::select! {
            Some(Ok((state, _))) = state_stream.next() => match core.joint_state(&state) {
                Ok(Some(tf)) => { let _ = tf_pub.publish(tf); }
                Ok(None) => {}
                Err(why) => refusal_log.warn(&log, &format!("no /tf for this sample: {why}")),
            },
            Some(change) = shell.changes.recv() => {
                let previous = shell.params.clone();
                if shell.apply(&change) {
                    match check_params(&shell.params) {
                        Ok(()) => {
                            core.set_params(&shell.params);
                            shell.log_change(&change, "");
                        }
                        Err(e) => {
                            shell.params = previous;
                            shell.log.warn(&e);
                        }
                    }
                }
            }
            _ = report.tick() => shell.diagnostics.publish(&[core.status()]),
            _ = &mut shutdown => return Ok(()),
        }
    }
}
