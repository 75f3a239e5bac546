//! `unique_identifier_msgs`.

use serde::{Deserialize, Serialize};

/// `unique_identifier_msgs/msg/UUID`: 16 bytes (RFC 4122), e.g. an action goal id.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct UUID {
    pub uuid: [u8; 16],
}
crate::ros_message!(UUID, "unique_identifier_msgs/msg/UUID");

impl UUID {
    pub const fn new(uuid: [u8; 16]) -> Self {
        UUID { uuid }
    }

    /// All zeros: "every goal" in `action_msgs/srv/CancelGoal`.
    pub fn is_zero(&self) -> bool {
        self.uuid == [0; 16]
    }
}
