//! Trajectory generation: CPR compressions by current guidelines and the paper's test
//! trajectory (eq 33). Pure: no I/O, no clocks — time is always an argument (seconds on any
//! monotonic timebase the caller chooses), and every generator is evaluated at
//! non-decreasing times.
//!
//! | module | what |
//! | --- | --- |
//! | [`profile`] | the septic smoothstep of each half stroke, rest-to-rest and Hermite moves |
//! | [`compression`] | compression modes (continuous, 30:2, 15:2), the stroke plan, ventilation pauses |
//! | [`paper`] | eq 33 with a smooth approach, and smooth pause/stop by time scaling |
//! | [`phase`] | the IDLE → ADJUST → ACTIVE ↔ PAUSED → STOPPED state machine |
//! | [`probe`] | the chest probe before the first stroke: set depth, reduced depth, or refusal |
//! | [`measure`] | measured rate/depth from platform positions, contact detection, descent |
//! | [`jog`] | teleoperation: jerk-bounded velocity following, paths to targets inside the usable cylinder |
//! | [`driver`] | the session: modes, phases, services, teleop, auto start |
//! | [`core`] | the node's core around the driver: lookahead, loop-lost rule, status cadence, parameters |
//! | [`action`] | the `Compress` action: one CPR run as a goal with feedback, result and cancel |
//!
//! Feasibility of positions, strokes and paths (joint limits, conditioning) is robot math:
//! `cpr_model::feasibility`.
//!
//! Frame `cpr_base`, z up, SI units: compressing moves the platform DOWN (−z) from the start
//! (contact) position and the recoil brings it back exactly to it.

pub mod action;
pub mod compression;
pub mod core;
pub mod driver;
pub mod jog;
pub mod measure;
pub mod paper;
pub mod phase;
pub mod probe;
pub mod profile;

pub use self::core::{Setpoint, TrajectoryCore, TrajectoryParams, TrajectoryStep};
pub use crate::vocabulary::{Mode, Phase, MODE_NAMES};
pub use action::{ActionStep, CompressAction, ResultAnswer};
pub use compression::{
    CompressionMode, CompressionPlan, CompressionSample, CompressionSettings, Segment,
};
pub use cpr_model::feasibility::{
    check_path, check_stroke, max_stroke_depth, Infeasibility, StrokeRefusal,
};
pub use driver::{ChestProbeConfig, Config, Driver, EventLevel, Status};
pub use paper::{paper_trajectory, PaperTrajectory};
pub use phase::{PhaseMachine, Refusal, Request};
pub use probe::{ProbeLimits, ProbeVerdict};
pub use profile::{MotionSample, Move};
