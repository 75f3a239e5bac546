//! `std_srvs`.
//!
//! A request with no fields is sent as a struct with the single `uint8` member
//! `structure_needs_at_least_one_member`, as rosidl generates it (IDL structs cannot
//! be empty), so it is one byte of CDR.

use serde::{Deserialize, Serialize};

/// `std_srvs/srv/Trigger` request (no fields; see the module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TriggerRequest {
    pub structure_needs_at_least_one_member: u8,
}
crate::ros_message!(TriggerRequest, "std_srvs/srv/Trigger_Request");

/// `std_srvs/srv/Trigger` response.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// Whether the triggered action succeeded.
    pub success: bool,
    /// Informational, e.g. an error message.
    pub message: String,
}
crate::ros_message!(TriggerResponse, "std_srvs/srv/Trigger_Response");

/// `std_srvs/srv/Trigger`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct Trigger;
crate::ros_service!(
    Trigger,
    "std_srvs/srv/Trigger",
    TriggerRequest,
    TriggerResponse
);

/// `std_srvs/srv/SetBool` request.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct SetBoolRequest {
    pub data: bool,
}
crate::ros_message!(SetBoolRequest, "std_srvs/srv/SetBool_Request");

/// `std_srvs/srv/SetBool` response.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct SetBoolResponse {
    pub success: bool,
    pub message: String,
}
crate::ros_message!(SetBoolResponse, "std_srvs/srv/SetBool_Response");

/// `std_srvs/srv/SetBool`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct SetBool;
crate::ros_service!(
    SetBool,
    "std_srvs/srv/SetBool",
    SetBoolRequest,
    SetBoolResponse
);
