//! `lifecycle_msgs`: the managed-node state machine (states, transitions and the
//! services `<node>/change_state`, `get_state`, `get_available_states`,
//! `get_available_transitions`; events on `<node>/transition_event`).

use serde::{Deserialize, Serialize};

/// `lifecycle_msgs/msg/State`: a state id (associated constants) and its label.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct State {
    pub id: u8,
    pub label: String,
}
crate::ros_message!(State, "lifecycle_msgs/msg/State");

impl State {
    pub const PRIMARY_STATE_UNKNOWN: u8 = 0;
    pub const PRIMARY_STATE_UNCONFIGURED: u8 = 1;
    pub const PRIMARY_STATE_INACTIVE: u8 = 2;
    pub const PRIMARY_STATE_ACTIVE: u8 = 3;
    pub const PRIMARY_STATE_FINALIZED: u8 = 4;
    pub const TRANSITION_STATE_CONFIGURING: u8 = 10;
    pub const TRANSITION_STATE_CLEANINGUP: u8 = 11;
    pub const TRANSITION_STATE_SHUTTINGDOWN: u8 = 12;
    pub const TRANSITION_STATE_ACTIVATING: u8 = 13;
    pub const TRANSITION_STATE_DEACTIVATING: u8 = 14;
    pub const TRANSITION_STATE_ERRORPROCESSING: u8 = 15;

    pub fn new(id: u8, label: impl Into<String>) -> Self {
        State {
            id,
            label: label.into(),
        }
    }
}

/// `lifecycle_msgs/msg/Transition`: a transition id (associated constants) and its
/// label.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Transition {
    pub id: u8,
    pub label: String,
}
crate::ros_message!(Transition, "lifecycle_msgs/msg/Transition");

impl Transition {
    pub const TRANSITION_CREATE: u8 = 0;
    pub const TRANSITION_CONFIGURE: u8 = 1;
    pub const TRANSITION_CLEANUP: u8 = 2;
    pub const TRANSITION_ACTIVATE: u8 = 3;
    pub const TRANSITION_DEACTIVATE: u8 = 4;
    pub const TRANSITION_UNCONFIGURED_SHUTDOWN: u8 = 5;
    pub const TRANSITION_INACTIVE_SHUTDOWN: u8 = 6;
    pub const TRANSITION_ACTIVE_SHUTDOWN: u8 = 7;
    pub const TRANSITION_DESTROY: u8 = 8;
    pub const TRANSITION_ON_CONFIGURE_SUCCESS: u8 = 10;
    pub const TRANSITION_ON_CONFIGURE_FAILURE: u8 = 11;
    pub const TRANSITION_ON_CONFIGURE_ERROR: u8 = 12;
    pub const TRANSITION_ON_CLEANUP_SUCCESS: u8 = 20;
    pub const TRANSITION_ON_CLEANUP_FAILURE: u8 = 21;
    pub const TRANSITION_ON_CLEANUP_ERROR: u8 = 22;
    pub const TRANSITION_ON_ACTIVATE_SUCCESS: u8 = 30;
    pub const TRANSITION_ON_ACTIVATE_FAILURE: u8 = 31;
    pub const TRANSITION_ON_ACTIVATE_ERROR: u8 = 32;
    pub const TRANSITION_ON_DEACTIVATE_SUCCESS: u8 = 40;
    pub const TRANSITION_ON_DEACTIVATE_FAILURE: u8 = 41;
    pub const TRANSITION_ON_DEACTIVATE_ERROR: u8 = 42;
    pub const TRANSITION_ON_SHUTDOWN_SUCCESS: u8 = 50;
    pub const TRANSITION_ON_SHUTDOWN_FAILURE: u8 = 51;
    pub const TRANSITION_ON_SHUTDOWN_ERROR: u8 = 52;
    pub const TRANSITION_ON_ERROR_SUCCESS: u8 = 60;
    pub const TRANSITION_ON_ERROR_FAILURE: u8 = 61;
    pub const TRANSITION_ON_ERROR_ERROR: u8 = 62;
    pub const TRANSITION_CALLBACK_SUCCESS: u8 = 97;
    pub const TRANSITION_CALLBACK_FAILURE: u8 = 98;
    pub const TRANSITION_CALLBACK_ERROR: u8 = 99;

    pub fn new(id: u8, label: impl Into<String>) -> Self {
        Transition {
            id,
            label: label.into(),
        }
    }
}

/// `lifecycle_msgs/msg/TransitionDescription`: a transition with its start and goal
/// states.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TransitionDescription {
    pub transition: Transition,
    pub start_state: State,
    pub goal_state: State,
}
crate::ros_message!(
    TransitionDescription,
    "lifecycle_msgs/msg/TransitionDescription"
);

/// `lifecycle_msgs/msg/TransitionEvent`, published on `<node>/transition_event`;
/// `timestamp` in nanoseconds.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TransitionEvent {
    pub timestamp: u64,
    pub transition: Transition,
    pub start_state: State,
    pub goal_state: State,
}
crate::ros_message!(TransitionEvent, "lifecycle_msgs/msg/TransitionEvent");

/// `lifecycle_msgs/srv/ChangeState` request: the transition to make (its `id`; the
/// label may be empty).
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ChangeStateRequest {
    pub transition: Transition,
}
crate::ros_message!(ChangeStateRequest, "lifecycle_msgs/srv/ChangeState_Request");

/// `lifecycle_msgs/srv/ChangeState` response.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ChangeStateResponse {
    pub success: bool,
}
crate::ros_message!(
    ChangeStateResponse,
    "lifecycle_msgs/srv/ChangeState_Response"
);

/// `lifecycle_msgs/srv/ChangeState`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct ChangeState;
crate::ros_service!(
    ChangeState,
    "lifecycle_msgs/srv/ChangeState",
    ChangeStateRequest,
    ChangeStateResponse
);

/// `lifecycle_msgs/srv/GetState` request (no fields: rosidl's one `uint8` member).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct GetStateRequest {
    pub structure_needs_at_least_one_member: u8,
}
crate::ros_message!(GetStateRequest, "lifecycle_msgs/srv/GetState_Request");

/// `lifecycle_msgs/srv/GetState` response.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct GetStateResponse {
    pub current_state: State,
}
crate::ros_message!(GetStateResponse, "lifecycle_msgs/srv/GetState_Response");

/// `lifecycle_msgs/srv/GetState`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct GetState;
crate::ros_service!(
    GetState,
    "lifecycle_msgs/srv/GetState",
    GetStateRequest,
    GetStateResponse
);

/// `lifecycle_msgs/srv/GetAvailableStates` request (no fields).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct GetAvailableStatesRequest {
    pub structure_needs_at_least_one_member: u8,
}
crate::ros_message!(
    GetAvailableStatesRequest,
    "lifecycle_msgs/srv/GetAvailableStates_Request"
);

/// `lifecycle_msgs/srv/GetAvailableStates` response.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct GetAvailableStatesResponse {
    pub available_states: Vec<State>,
}
crate::ros_message!(
    GetAvailableStatesResponse,
    "lifecycle_msgs/srv/GetAvailableStates_Response"
);

/// `lifecycle_msgs/srv/GetAvailableStates`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct GetAvailableStates;
crate::ros_service!(
    GetAvailableStates,
    "lifecycle_msgs/srv/GetAvailableStates",
    GetAvailableStatesRequest,
    GetAvailableStatesResponse
);

/// `lifecycle_msgs/srv/GetAvailableTransitions` request (no fields).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct GetAvailableTransitionsRequest {
    pub structure_needs_at_least_one_member: u8,
}
crate::ros_message!(
    GetAvailableTransitionsRequest,
    "lifecycle_msgs/srv/GetAvailableTransitions_Request"
);

/// `lifecycle_msgs/srv/GetAvailableTransitions` response.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct GetAvailableTransitionsResponse {
    pub available_transitions: Vec<TransitionDescription>,
}
crate::ros_message!(
    GetAvailableTransitionsResponse,
    "lifecycle_msgs/srv/GetAvailableTransitions_Response"
);

/// `lifecycle_msgs/srv/GetAvailableTransitions`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct GetAvailableTransitions;
crate::ros_service!(
    GetAvailableTransitions,
    "lifecycle_msgs/srv/GetAvailableTransitions",
    GetAvailableTransitionsRequest,
    GetAvailableTransitionsResponse
);
