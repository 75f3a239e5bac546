//! The `Compress` action server on DDS: the rcl action protocol around
//! `cpr_cores::trajectory::CompressAction` (which decides everything). Under the action
//! name `compress` (`/cpr/compress`):
//!
//! | name | kind, type | QoS |
//! | --- | --- | --- |
//! | `_action/send_goal` | service `cpr_msgs/action/Compress_SendGoal` | services |
//! | `_action/cancel_goal` | service `action_msgs/srv/CancelGoal` | services |
//! | `_action/get_result` | service `cpr_msgs/action/Compress_GetResult`, answered when the goal ends | services |
//! | `_action/feedback` | topic `cpr_msgs/action/Compress_FeedbackMessage`, 10 Hz | reliable, volatile, keep last 10 |
//! | `_action/status` | topic `action_msgs/msg/GoalStatusArray`, on change | reliable, transient local, keep last 1 |

use cpr_cores::trajectory::{ActionStep, CompressAction, ResultAnswer, TrajectoryCore};
use cpr_msgs::action_msgs::CancelGoalRequest;
use cpr_msgs::cpr::{
    CompressFeedback, CompressGetResultResponse, CompressGoal, CompressResult,
    CompressSendGoalResponse,
};
use cpr_msgs::unique_identifier_msgs::UUID;
use cpr_ros::node::RosNode;
use cpr_ros::qos::service_profile;
use cpr_ros::{NodeClock, RoleProfile, StartupError, TopicRole, Wire};
use ros2_client::action::{ActionServer, ActionServerQosPolicies};
use ros2_client::{ActionTypeName, RmwRequestId, ServiceMapping};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// The action's name, relative to the node's namespace.
pub const ACTION_NAME: &str = "compress";
/// `get_result` requests kept waiting for running goals; the oldest is dropped beyond this
/// (its client times out).
pub const MAX_WAITING_RESULTS: usize = 64;

type Server = ActionServer<Wire<CompressGoal>, Wire<CompressResult>, Wire<CompressFeedback>>;

/// ros2-client's action types and cpr-msgs' are the same IDL types (action_msgs,
/// unique_identifier_msgs); one is converted into the other through its CDR encoding.
fn transcode<A: Serialize, B: DeserializeOwned>(value: &A) -> Option<B> {
    cpr_msgs::cdr::from_payload(&cpr_msgs::cdr::to_payload(value).ok()?).ok()
}

pub struct CompressServer {
    server: Server,
    /// `get_result` requests of running goals, answered when the goal ends.
    waiting: Vec<(RmwRequestId, UUID)>,
    pub goals: CompressAction,
}

impl CompressServer {
    pub fn new(node: &mut RosNode) -> Result<CompressServer, StartupError> {
        let name = node.resolve_name(ACTION_NAME)?;
        let qos = ActionServerQosPolicies {
            goal_service: service_profile(),
            result_service: service_profile(),
            cancel_service: service_profile(),
            feedback_publisher: TopicRole::Event.profile(),
            status_publisher: TopicRole::Latched.profile(),
        };
        let server = node
            .inner()
            .create_action_server(
                ServiceMapping::Enhanced,
                &name,
                &ActionTypeName::new("cpr_msgs", "Compress"),
                qos,
            )
            .map_err(|e| StartupError::Dds(format!("action {ACTION_NAME}: {e:?}")))?;
        let server = CompressServer {
            server,
            waiting: Vec::new(),
            goals: CompressAction::new(),
        };
        // The empty goal list, latched, as rcl_action publishes it at start.
        server.publish_status(&server.goals.status_list());
        Ok(server)
    }

    fn publish_status(&self, list: &cpr_msgs::action_msgs::GoalStatusArray) {
        if let Some(list) = transcode(list) {
            let _ = self.server.send_goal_statuses(list);
        }
    }

    fn send_result(&self, id: RmwRequestId, status: i8, result: CompressResult) {
        if let Some(response) = transcode(&CompressGetResultResponse { status, result }) {
            let _ = self.server.send_result(id, response);
        }
    }

    /// Takes the requests that arrived (goals, cancels, result requests) at node time `now`.
    pub fn serve(&mut self, now: f64, clock: &NodeClock, core: &mut TrajectoryCore) {
        while let Ok(Some((id, request))) = self.server.receive_goal() {
            let accepted = match transcode::<_, UUID>(&request.goal_id) {
                Some(goal_id) => {
                    self.goals
                        .send_goal(now, clock.stamp(now), goal_id, request.goal.0, core)
                }
                None => false,
            };
            let response = CompressSendGoalResponse {
                accepted,
                stamp: clock.stamp(now),
            };
            if let Some(response) = transcode(&response) {
                let _ = self.server.send_goal_response(id, response);
            }
        }
        while let Ok(Some((id, request))) = self.server.receive_cancel_request() {
            let Some(request) = transcode::<_, CancelGoalRequest>(&request) else {
                continue;
            };
            let response = self.goals.cancel(now, &request, core);
            if let Some(response) = transcode(&response) {
                let _ = self.server.send_cancel_response(id, response);
            }
        }
        while let Ok(Some((id, request))) = self.server.receive_result_request() {
            let Some(goal_id) = transcode::<_, UUID>(&request.goal_id) else {
                continue;
            };
            match self.goals.result(&goal_id) {
                ResultAnswer::Now(status, result) => self.send_result(id, status, result),
                ResultAnswer::Pending => {
                    // Bounded: a client asking again and again must not grow the node.
                    if self.waiting.len() >= MAX_WAITING_RESULTS {
                        self.waiting.remove(0);
                    }
                    self.waiting.push((id, goal_id));
                }
            }
        }
    }

    /// Publishes what a step of the goals produced and answers the result requests of a goal
    /// that ended.
    pub fn publish(&mut self, step: &ActionStep) {
        if let Some(f) = &step.feedback {
            if let Some(goal_id) = transcode(&f.goal_id) {
                let _ = self.server.send_feedback(goal_id, Wire(f.feedback.clone()));
            }
        }
        if let Some(s) = &step.status {
            self.publish_status(s);
        }
        if let Some(goal) = step.finished {
            if let ResultAnswer::Now(status, result) = self.goals.result(&goal) {
                for (id, _) in self.waiting.iter().filter(|(_, g)| *g == goal) {
                    self.send_result(*id, status, result.clone());
                }
            }
            self.waiting.retain(|(_, g)| *g != goal);
        }
    }
}
