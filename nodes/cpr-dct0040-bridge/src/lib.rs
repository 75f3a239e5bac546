//! `cpr-dct0040-bridge`: the ROS 2 node between the CPR stack and the DynaCity DCT0040
//! motion controller on RS485 (DESIGN.md §3, §5, §7, §9).
//!
//! - [`safety`], [`convert`], [`backoff`], [`stats`]: pure rules (command validation,
//!   saturation, staleness; counts ↔ angle; reconnect schedule; cycle-time percentiles).
//! - [`link`]: one request/reply exchange over a serial port through the sans-I/O codec.
//! - [`cycle`]: the serial I/O thread (one exchange per control period, monotonic pacing,
//!   safety, set-up, reconnect with backoff).
//! - [`pacing`]: the cycle deadlines (catch up a late cycle, restart after a stall).
//! - [`shared`]: the latest-value slots between the I/O thread and the DDS side.
//! - [`config`]: the parameters (names, defaults, ranges) and their validation.
//! - [`log_gate`]: which diagnostic level changes reach the log.
//! - [`node`]: the DDS side (topics, `~/enable`, /diagnostics).

pub mod backoff;
pub mod config;
pub mod convert;
pub mod cycle;
pub mod link;
pub mod log_gate;
pub mod node;
pub mod pacing;
pub mod safety;
pub mod shared;
pub mod stats;

pub use config::{BridgeConfig, Parity};
pub use shared::Shared;
