//! Simulated DynaCity DCT0040 motion controller with the 3-PUU CPR robot behind it.
//!
//! - [`plant`]: the robot (three motors, self-locking lead screws, platform) integrated
//!   at 20 kHz with `cpr_model`'s dynamics; optional chest contact ([`chest`]) and
//!   plant/model mismatch. Pure: step it from a test with no I/O.
//! - [`drive`]: the drive's protocol behaviour (enable, torques, watchdog, faults) around
//!   the plant, still pure: frames in, replies out, simulated time passed in.
//! - [`faults`]: fault-injection specs (`drop=0.01`, `stall-for=300ms@5s`, ...) and the
//!   deterministic random source.
//! - [`server`]: the device loop on a pseudo-terminal with the serial timing of the baud
//!   rate, the fault injection and `--speed`; [`control`] is its Unix control socket.
//! - [`client`]: a small blocking PC-side client over the pty (tests, measurements).
//! - [`pty`]: the POSIX calls (the crate's only `unsafe`).

pub mod chest;
pub mod client;
pub mod control;
pub mod drive;
pub mod faults;
pub mod plant;
pub mod pty;
pub mod server;

pub use chest::ChestModel;
pub use drive::{Device, DriveConfig};
pub use plant::{LockingMode, Mismatch, Plant, PlantConfig, PLANT_DT, PLANT_RATE_HZ};
