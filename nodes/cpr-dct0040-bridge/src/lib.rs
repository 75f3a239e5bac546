//! `cpr-dct0040-bridge`: the ROS 2 node between the CPR stack and the DynaCity DCT0040
//! motion controller on RS485 (protocol: `nodes/dct0040-protocol/PROTOCOL.md`).
//!
//! - [`session`] (`cpr_cores::bridge`): the per-cycle drive logic as a pure core (no I/O, no
//!   clock, no locks, no heap): set-up after (re)connect, e-stop and disable, watchdog-trip
//!   recovery, command saturation and staleness, late-torque counting, resync, encoder
//!   unwrapping. It runs the same way in the lock-step simulation.
//! - [`safety`], [`backoff`], [`stats`]: pure rules of the shell and the DDS side (command
//!   validation, staleness limit; reconnect schedule; cycle-time percentiles).
//! - [`link`]: one request/reply exchange over a serial port through the sans-I/O codec.
//! - [`cycle`]: the serial I/O thread around the session (one exchange per control period,
//!   monotonic pacing, reconnect with backoff, shared slots, link report).
//! - [`pacing`]: the cycle deadlines (catch up a late cycle, restart after a stall).
//! - [`shared`]: the latest-value slots between the I/O thread and the DDS side.
//! - [`composed`], [`slots`], [`controller_node`]: the composed form (`controller:
//!   composed`): the controller core in the serial thread, the lock-free slots it shares with
//!   the DDS side, and the node `/cpr/cpr_controller` served from the bridge process.
//! - [`config`] (`cpr_cores::bridge::config`): the parameters (names, defaults, ranges) and
//!   their validation.
//! - [`log_gate`]: which diagnostic level changes reach the log.
//! - [`node`]: the DDS side (topics, `~/enable`, /diagnostics).
//! - [`lifecycle_node`]: the managed-node services and `~/transition_event`
//!   (`cpr_cores::bridge::lifecycle`: the state machine and what each transition asks).

pub mod backoff;
pub mod composed;
pub mod controller_node;
pub mod cycle;
pub mod lifecycle_node;
pub mod link;
pub mod log_gate;
pub mod node;
pub mod pacing;
pub mod safety;
pub mod shared;
pub mod slots;
pub mod stats;

pub use config::{BridgeConfig, Parity};
pub use cpr_cores::bridge as session;
pub use cpr_cores::bridge::config;
pub use shared::Shared;
