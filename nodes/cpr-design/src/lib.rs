//! `cpr-design`: geometry design of the 3-PUU CPR robot of Li & Xu (Sections III-C, IV).
//!
//! | module | what |
//! | --- | --- |
//! | [`design`] | one dimensionless design and its mixed index (eq 15–19) |
//! | [`optimize`] | grid search (rayon) and differential evolution |
//! | [`workspace`] | reachable workspace, usable cylinder, μ on planes (`workspace`) |
//! | [`export`] | ROS 2 parameter YAML for a required usable cylinder (`export`) |
//! | [`plot`] | PNG and SVG figures (Fig. 4b/c, 5b, μ maps) |
//! | [`cli`] | the command line |
//!
//! The reading of eq 19 and the feasibility rules are documented in [`design`]; see also
//! `README.md` of this crate.

pub mod cli;
pub mod design;
pub mod export;
pub mod optimize;
pub mod plot;
pub mod workspace;
