//! `service_msgs`: what every service's event message (`pkg/srv/Type_Event`) carries
//! besides the request or response.

use crate::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};

/// `service_msgs/msg/ServiceEventInfo`. `client_gid` is `char[16]` in the `.msg`, which
/// rosidl maps to `uint8`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ServiceEventInfo {
    /// One of the associated constants.
    pub event_type: u8,
    pub stamp: Time,
    pub client_gid: [u8; 16],
    pub sequence_number: i64,
}
crate::ros_message!(ServiceEventInfo, "service_msgs/msg/ServiceEventInfo");

impl ServiceEventInfo {
    pub const REQUEST_SENT: u8 = 0;
    pub const REQUEST_RECEIVED: u8 = 1;
    pub const RESPONSE_SENT: u8 = 2;
    pub const RESPONSE_RECEIVED: u8 = 3;
}
