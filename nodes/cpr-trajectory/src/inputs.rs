//! What the trajectory node hears, handed to its core once per tick: the measured platform
//! position, the controller's force estimate and fault, the e-stop votes, teleop targets and
//! jogs.

use cpr_cores::trajectory::TrajectoryCore;
use cpr_msgs::geometry_msgs::{PointStamped, Twist};
use cpr_msgs::ControllerState;
use cpr_ros::node::RosNode;
use cpr_ros::{EstopInput, EstopVotes, NodeClock, StartupError, Subscription, TopicRole};
use nalgebra::Vector3;

pub struct Inputs {
    positions: Subscription<PointStamped>,
    controller: Subscription<ControllerState>,
    estop: EstopInput,
    votes: EstopVotes,
    pruned_at: f64,
    targets: Subscription<PointStamped>,
    velocities: Subscription<Twist>,
}

impl Inputs {
    pub fn new(node: &mut RosNode) -> Result<Inputs, StartupError> {
        Ok(Inputs {
            positions: node.subscription("platform_position", TopicRole::Stream)?,
            controller: node.subscription("controller_state", TopicRole::Stream)?,
            estop: EstopInput::new(node, "estop")?,
            votes: EstopVotes::default(),
            pruned_at: f64::NEG_INFINITY,
            targets: node.subscription("teleop/target", TopicRole::Event)?,
            velocities: node.subscription("teleop/cmd_vel", TopicRole::Stream)?,
        })
    }

    /// Everything that arrived since the last tick, into `core` at `now` (a position keeps
    /// its measurement's stamp; an unstamped one counts as `now`). Once a second the e-stop
    /// votes of writers that left are dropped.
    pub fn take_into(
        &mut self,
        core: &mut TrajectoryCore,
        now: f64,
        clock: &NodeClock,
        node: &RosNode,
    ) {
        while let Ok(Some((m, _))) = self.positions.take() {
            let unstamped = m.header.stamp.sec == 0 && m.header.stamp.nanosec == 0;
            let stamp = if unstamped {
                now
            } else {
                clock.time_of(&m.header.stamp)
            };
            core.platform_position(stamp, Vector3::new(m.point.x, m.point.y, m.point.z));
        }
        while let Ok(Some((m, _))) = self.controller.take() {
            core.controller_state(now, m.external_force.z, m.fault);
        }
        for sample in self.estop.take_all() {
            if self.votes.observe(sample) {
                core.estop(now, self.votes.asserted());
            }
        }
        if now - self.pruned_at >= 1.0 {
            self.pruned_at = now;
            if !self.estop.prune(node, &mut self.votes).is_empty() {
                core.estop(now, self.votes.asserted());
            }
        }
        while let Ok(Some((m, _))) = self.targets.take() {
            let _ = core.teleop_target(now, Vector3::new(m.point.x, m.point.y, m.point.z));
        }
        while let Ok(Some((m, _))) = self.velocities.take() {
            let _ = core.teleop_velocity(now, Vector3::new(m.linear.x, m.linear.y, m.linear.z));
        }
    }
}
