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
//! | [`feasibility`] | stroke check against joint limits and conditioning; maximum depth |
//! | [`measure`] | measured rate/depth from platform positions, contact detection, descent |
//! | [`jog`] | teleoperation: jerk-bounded velocity following, clamping to the usable cylinder |
//!
//! Frame `cpr_base`, z up, SI units: compressing moves the platform DOWN (−z) from the start
//! (contact) position and the recoil brings it back exactly to it.

pub mod compression;
pub mod feasibility;
pub mod jog;
pub mod measure;
pub mod paper;
pub mod phase;
pub mod profile;

pub use compression::{
    CompressionMode, CompressionPlan, CompressionSample, CompressionSettings, Segment,
};
pub use feasibility::{check_path, check_stroke, max_stroke_depth, Infeasibility, StrokeRefusal};
pub use paper::{paper_trajectory, PaperTrajectory};
pub use phase::{Phase, PhaseMachine, Refusal, Request};
pub use profile::{MotionSample, Move};
