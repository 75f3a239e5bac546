//! The lock-step simulation of the whole CPR loop (`cpr-sim`): the simulated DCT0040 and
//! robot (`dct0040-sim`'s pure plant and drive), the serial line at its baud rate, the
//! bridge's drive session and the controller, IK, trajectory and supervisor cores — the same
//! code the node processes run — in one thread on a simulated clock, with DDS replaced by
//! delayed deliveries (one hop each). Deterministic: the same options and seed give the same
//! run and a bit-identical bag, which is the rosbag2 bag the recorder writes of the real
//! stack (same topics, types and QoS; stamps in simulated time; /clock recorded), so
//! `cpr-bag` and outside readers work on it unchanged.
//!
//! - [`options`]: what a run is (mode, duration, parameters, faults, seed, delays);
//! - [`world`]: the event loop and the trace a run leaves;
//! - [`bag`]: the bag of a run;
//! - [`strokes`]: compression strokes read off a run's true plant state;
//! - [`population`]: many patients (`dct0040_sim::chest::population`), one run each.

pub mod bag;
pub mod options;
pub mod population;
pub mod strokes;
pub mod world;

pub use options::{Faults, Node, ScriptedEvent, SimOptions};
pub use world::{run, Trace, TraceSample, World};
