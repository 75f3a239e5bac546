//! The safety supervisor's pure core (issue 7): the force estimate and the tracking error
//! through the model ([`estimate`]), the limit checks and the latched trip ([`monitor`]),
//! and the aggregation of /diagnostics into one status per node ([`aggregate`]).
//! `src/main.rs` is the thin node around it.

pub mod aggregate;
pub mod estimate;
pub mod monitor;
