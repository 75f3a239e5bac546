//! The launcher as the lifecycle manager of its managed nodes (`lifecycle:` in a launch
//! file): `lifecycle_msgs/srv/ChangeState` calls to `<node>/change_state` from a DDS
//! participant of its own (`/cpr/cpr_launch_lifecycle`), in a thread of its own, so the
//! start and stop sequences stay plain blocking code.

use cpr_msgs::lifecycle_msgs::{ChangeState, ChangeStateRequest, Transition};
use cpr_ros::{DdsEnvironment, NodeSpec, RosNode, Wire};
use std::collections::BTreeMap;
use std::sync::mpsc;
use std::time::Duration;

/// The transitions that bring a managed node up (configure, activate), in order.
pub const BRING_UP: [(u8, &str); 2] = [
    (Transition::TRANSITION_CONFIGURE, "configure"),
    (Transition::TRANSITION_ACTIVATE, "activate"),
];
/// The transition before a managed node's stop signal (deactivate: the bridge zeroes the
/// torque and disables the drive).
pub const BEFORE_STOP: (u8, &str) = (Transition::TRANSITION_DEACTIVATE, "deactivate");

struct Request {
    node: String,
    transition: u8,
    timeout: Duration,
    answer: mpsc::Sender<Result<bool, String>>,
}

/// A handle on the manager's thread.
pub struct LifecycleManager {
    requests: mpsc::Sender<Request>,
}

impl LifecycleManager {
    /// Starts the manager's participant and thread.
    pub fn start() -> Result<LifecycleManager, String> {
        let (tx, rx) = mpsc::channel::<Request>();
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
        std::thread::Builder::new()
            .name("lifecycle".into())
            .spawn(move || serve(rx, ready_tx))
            .map_err(|e| format!("lifecycle manager thread: {e}"))?;
        ready_rx
            .recv()
            .map_err(|_| "lifecycle manager did not start".to_string())??;
        Ok(LifecycleManager { requests: tx })
    }

    /// Asks `node` (fully qualified) for `transition`; `Ok(success)` of the ChangeState
    /// response, `Err` without an answer within `timeout` (service discovery included).
    pub fn change_state(
        &self,
        node: &str,
        transition: u8,
        timeout: Duration,
    ) -> Result<bool, String> {
        let (answer, result) = mpsc::channel();
        self.requests
            .send(Request {
                node: node.to_string(),
                transition,
                timeout,
                answer,
            })
            .map_err(|_| "lifecycle manager stopped".to_string())?;
        result
            .recv()
            .map_err(|_| "lifecycle manager stopped".to_string())?
    }
}

fn serve(requests: mpsc::Receiver<Request>, ready: mpsc::Sender<Result<(), String>>) {
    let runtime = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => {
            let _ = ready.send(Err(format!("lifecycle manager runtime: {e}")));
            return;
        }
    };
    runtime.block_on(async move {
        let started = DdsEnvironment::from_process()
            .map_err(|e| e.to_string())
            .and_then(|environment| {
                let spec = NodeSpec {
                    default_name: "cpr_launch_lifecycle",
                    default_namespace: "/cpr",
                    parameters: Vec::new(),
                    undeclared: cpr_params::UndeclaredPolicy::IgnoreFromWildcardBlocks,
                };
                RosNode::start_with(spec, &["cpr-launch".to_string()], environment)
                    .map_err(|e| e.to_string())
            });
        let mut node = match started {
            Ok(n) => {
                let _ = ready.send(Ok(()));
                n
            }
            Err(e) => {
                let _ = ready.send(Err(format!("lifecycle manager: {e}")));
                return;
            }
        };
        let mut clients = BTreeMap::new();
        while let Ok(request) = requests.recv() {
            let service = format!("{}/change_state", request.node);
            if !clients.contains_key(&service) {
                match node.client::<ChangeState>(&service) {
                    Ok(c) => {
                        clients.insert(service.clone(), c);
                    }
                    Err(e) => {
                        let _ = request.answer.send(Err(format!("{service}: {e}")));
                        continue;
                    }
                }
            }
            let Some(client) = clients.get(&service) else {
                continue;
            };
            let call = async {
                client.wait_for_service(node.inner()).await;
                let id = client
                    .async_send_request(Wire(ChangeStateRequest {
                        transition: Transition::new(request.transition, ""),
                    }))
                    .await
                    .ok()?;
                client.async_receive_response(id).await.ok()
            };
            let result = match tokio::time::timeout(request.timeout, call).await {
                Ok(Some(Wire(response))) => Ok(response.success),
                _ => Err(format!(
                    "{service}: no answer within {:.1} s",
                    request.timeout.as_secs_f64()
                )),
            };
            let _ = request.answer.send(result);
        }
        drop(clients);
        node.shutdown();
    });
}
