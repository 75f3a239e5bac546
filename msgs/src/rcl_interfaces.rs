//! `rcl_interfaces` (the parts the stack uses).

use crate::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};

/// `rcl_interfaces/msg/Log`, published on `/rosout`. `level` is one of the
/// associated constants (`uint8`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Log {
    pub stamp: Time,
    pub level: u8,
    pub name: String,
    pub msg: String,
    pub file: String,
    pub function: String,
    pub line: u32,
}
crate::ros_message!(Log, "rcl_interfaces/msg/Log");

impl Log {
    pub const DEBUG: u8 = 10;
    pub const INFO: u8 = 20;
    pub const WARN: u8 = 30;
    pub const ERROR: u8 = 40;
    pub const FATAL: u8 = 50;
}
