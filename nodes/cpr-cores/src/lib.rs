//! The behaviour of each node of the CPR stack as a plain type: time and inputs in, outputs
//! out. No I/O, no clock reads, no DDS, no threads; what a node publishes is what its core
//! returns. The same cores run as separate DDS processes (the node binaries are thin shells
//! over them), composed in one real-time thread, or lock-step in the deterministic simulation
//! (`cpr-sim`). ARCHITECTURE.md tells how they fit together.
//!
//! | module | node | core |
//! | --- | --- | --- |
//! | [`trajectory`] | cpr-trajectory | CPR compressions, eq 33, phases, services, teleop |
//! | [`ik`] | cpr-ik | task setpoint → joint setpoint (eq 1–5), FK of the measurements |
//! | [`controller`] | cpr-controller | computed torque (eq 28–31) with the load observer |
//! | [`bridge`] | cpr-dct0040-bridge | the drive session: set-up, e-stop, staleness, saturation; the managed node's state machine |
//! | [`supervisor`] | cpr-supervisor | liveness, force, depth, tracking → latched e-stop |
//! | [`observer`] | (controller, supervisor) | the one load observer |
//! | [`load_model`] | (controller) | the chest identified on line, for the load feed-forward |
//! | [`state_publisher`] | cpr-state-publisher | /robot_description, /tf_static, /tf from the joint states |
//! | [`robot`] | (every node with a model) | the robot-model parameters |
//! | [`vocabulary`] | (all, and the bag analysis) | phases, modes, guideline ranges |
//!
//! The robot's mathematics (kinematics, Jacobians, dynamics, the control law, workspace) is
//! `cpr-model`'s; this crate is what the nodes do with it.

pub mod bridge;
pub mod controller;
pub mod ik;
pub mod load_model;
pub mod messages;
pub mod observer;
pub mod presets;
pub mod robot;
pub mod state_publisher;
pub mod supervisor;
pub mod trajectory;
pub mod vocabulary;
