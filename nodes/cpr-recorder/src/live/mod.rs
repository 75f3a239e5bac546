//! The live view: what the recorder receives, served to viewers while it records
//! ([`foxglove`], over the WebSocket server side of [`websocket`]).

pub mod foxglove;
pub mod websocket;

pub use foxglove::{LiveServer, LiveTopic};
