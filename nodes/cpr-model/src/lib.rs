//! The 3-PUU CPR robot of Li & Xu, "Design and Development of a Medical Parallel Robot for
//! Cardiopulmonary Resuscitation": its mathematics, with no I/O, no clocks and no DDS.
//!
//! | module | paper |
//! | --- | --- |
//! | [`params`] | Tables I, II; validation |
//! | [`model`] | constant limb vectors (conventions: ARCHITECTURE.md §4) |
//! | [`kinematics`] | inverse (eq 1–2) and forward kinematics |
//! | [`jacobian`] | J = J_q⁻¹ J_x (eq 3–5), J̇ |
//! | [`limits`] | prismatic ±S and U-joint ±φ (Section III-C) |
//! | [`singularity`] | J_c, J_a, J_o, J_oh, μ (eq 7–16) |
//! | [`workspace`] | reachable workspace, usable cylinder (eq 18) |
//! | [`dynamics`] | M, c, G, inverse dynamics (eq 20–26) |
//! | [`control`] | computed torque with PD feedback (eq 28–32) |
//! | [`eq33`] | the paper's test trajectory (eq 33) |
//! | [`feasibility`] | positions and paths against the joint limits and the conditioning (eq 15) |
//! | [`motion`] | the motion state of the platform (position … jerk) |
//!
//! Everything on the control path (IK, FK, Jacobians, dynamics, control law) works on
//! fixed-size nalgebra types on the stack and does not allocate.

pub mod control;
pub mod dynamics;
pub mod eq33;
pub mod error;
pub mod feasibility;
pub mod jacobian;
pub mod kinematics;
pub mod limits;
pub mod linalg;
pub mod model;
pub mod motion;
pub mod params;
pub mod singularity;
pub mod workspace;

pub use error::ModelError;
pub use kinematics::{forward_kinematics, inverse_kinematics, Configuration};
pub use model::RobotModel;
pub use params::{DynamicParams, Geometry, RobotParams};
