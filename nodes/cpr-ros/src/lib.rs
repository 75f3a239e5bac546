//! ROS 2 plumbing shared by every CPR node: the DDS context from the ROS
//! environment (`ROS_DOMAIN_ID`, `ROS_LOCALHOST_ONLY`, `ROS_AUTOMATIC_DISCOVERY_RANGE`),
//! `--ros-args` and parameter files (through `cpr-params`), declared parameters served by
//! the ROS 2 parameter services, named QoS profiles, logging to stderr and /rosout, and
//! graceful shutdown. Transport is ros2-client over RustDDS.
//!
//! A node's main loop is a tokio task that selects over its subscriptions, timers, parameter
//! changes and [`shutdown_signal`]; see `examples/minimal_node.rs`.

pub mod clock;
pub mod diagnostics;
pub mod environment;
pub mod estop;
pub mod log_macros;
pub mod logging;
pub mod node;
pub mod param_services;
pub mod params_bridge;
pub mod qos;
pub mod qos_audit;
pub mod rosout;
pub mod shell;
pub mod shutdown;
pub mod time;

pub use clock::{NodeClock, SimTime};
pub use diagnostics::{Diagnostics, Level, Status};
pub use environment::{DdsEnvironment, DiscoveryRange};
pub use estop::{EstopInput, EstopSample, EstopVotes};
pub use logging::{Logger, Severity};
pub use node::{NodeSpec, ParameterChange, RosNode, StartupError};
pub use qos::{RoleProfile, TopicRole};
/// A DDS reader of one topic, as [`RosNode::subscription`] makes it.
pub use ros2_client::Subscription;
pub use shell::{NodeShell, RateLimitedLog};
pub use shutdown::{exit_bad_input, shutdown_signal, EXIT_BAD_INPUT};

use serde::{Deserialize, Serialize};

/// A message on the wire of a service: ros2-client wants its `Message` marker trait, which
/// the serde types of `cpr-msgs` do not carry. Transparent for (de)serialisation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Wire<T>(pub T);

impl<T: Serialize + serde::de::DeserializeOwned> ros2_client::Message for Wire<T> {}
