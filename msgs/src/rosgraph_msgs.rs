//! `rosgraph_msgs`.

use crate::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};

/// `rosgraph_msgs/msg/Clock`, the type of `/clock` (simulated time).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}
crate::ros_message!(Clock, "rosgraph_msgs/msg/Clock");
