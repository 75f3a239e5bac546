//! ROS 2 parameters and `--ros-args` for pure-Rust nodes (ros2-client reads
//! neither): parameter YAML as rcl reads it, command-line parsing with rcl's
//! syntax, name resolution and remapping, and a store of declared, typed,
//! validated parameters shaped like `rcl_interfaces` for the parameter services.
//!
//! Everything is pure (text in, values out) except [`ParameterFile::load`], which
//! reads one file, and the helpers built on it ([`load_params_files`],
//! [`configure_node`]).
//!
//! # Parameter files
//!
//! ```yaml
//! /**:                      # every node
//!   ros__parameters:
//!     geometry:
//!       base_radius: 0.150  # -> geometry.base_radius (Double)
//! /cpr/cpr_controller:      # or `cpr/cpr_controller`, or nested `cpr: cpr_controller:`
//!   ros__parameters:
//!     rate: 100             # Integer
//! ```
//!
//! * Node keys: `node` (= `/node`), `ns/node`, `/ns/node`, nested namespace maps,
//!   and patterns where `*` is one name token and `**` any number (`/**`,
//!   `/**/node`, `/ns/*`).
//! * Scalars are typed as rcl does: quoted text is a string; unquoted
//!   `true/false/yes/no/on/off/y/n` (rcl's spellings) are booleans; integers
//!   follow C `strtol(.., 0)` (so `0x1F` is hex and `010` is octal 8, as in rcl);
//!   decimal numbers with `.` or an exponent are doubles; anything else is a string.
//! * Arrays must be non-empty and hold one scalar type (`[1, 2.5]` is an error,
//!   as in rcl; write `[1.0, 2.5]`).
//! * A value must have the declared type, as rclcpp requires: `kp: 5` (or `-p kp:=5`)
//!   for a `Double` parameter is refused with "parameter 'kp' has invalid type:
//!   expected [double] got [integer]" (rclcpp's `InvalidParameterTypeException`);
//!   write `5.0`.
//! * Rejected, each with one line naming the file, line, key and reason: malformed
//!   YAML, a node key without `ros__parameters`, null/empty values, nested lists
//!   or maps inside arrays, aliases, integers beyond 64 bits, and non-finite
//!   doubles (`.inf`, `.nan`, `inf`): parameters here are physical quantities and
//!   a NaN reaching a controller is never intended.
//! * Precedence for one node: within a file, exact node names win over
//!   wildcard patterns, and later blocks win over earlier ones of the same
//!   specificity; later files win over earlier ones; `-p` wins over files.
//!   (rcl is purely positional within its merged files, ros2/rclcpp#953; see
//!   [`ParameterFile`].)
//!
//! # Command line
//!
//! [`parse_ros_args`] reads `--ros-args ... [--]` sections: `-r/--remap
//! [node:]from:=to` (with `__node`, `__name`, `__ns`), `-p/--param
//! [node:]name:=value` (the value is YAML: `102` Integer, `102.0` Double, `true`
//! Bool, `[a, b]` StringArray), `--params-file FILE`, `--log-level
//! [logger:=]level` and the log on/off switches. See its docs for what is rejected.
//!
//! # Differences from rcl (all deliberate)
//!
//! * Exact node keys beat wildcard keys within a file (rcl: purely positional).
//! * Null/empty values, integers beyond 64 bits, overflowing and non-finite
//!   doubles are errors (rcl: string `~`, double, string, NaN/inf).
//! * Node keys may use `*` / `**` in any position (rcl only validates `/**`
//!   as a whole namespace and `*` as the node name; rclcpp's matching is the same).
//! * `-p node:name:=v` and `-r node:from:=to` accept the node's name or its fully
//!   qualified name as prefix.
//! * Not supported, rejected with a message: `-e/--enclave`, `--log-config-file`,
//!   `--log-file-name`, `rostopic://`/`rosservice://` remap prefixes, YAML aliases
//!   (rcl rejects those too), hexadecimal floats (read as strings).
//!
//! # Declared parameters
//!
//! [`ParameterStore`] holds [`ParameterDeclaration`]s and current values; a value
//! must have the declared type exactly, as in rclcpp (see [`ParameterStore`]).
//! The cases rcl resolves and what this crate does with each are listed in
//! `nodes/cpr-params/README.md` and tested in `tests/rcl_cases.rs`.
//!
//! ```
//! use cpr_params::*;
//! let argv: Vec<String> = ["ctl", "--ros-args", "-r", "__ns:=/cpr", "-p", "rate:=200"]
//!     .iter().map(|s| s.to_string()).collect();
//! let args = parse_ros_args(&argv).unwrap();
//! let node = args.node_identity("cpr_controller", "/").unwrap();
//! assert_eq!(node.fully_qualified_name(), "/cpr/cpr_controller");
//!
//! let mut store = ParameterStore::new();
//! store.declare(ParameterDeclaration::new("rate", 100_i64).integer_range(1, 1000, 0)).unwrap();
//! store.declare(ParameterDeclaration::new("geometry.base_radius", 0.1).read_only()).unwrap();
//! let file = ParameterFile::parse(
//!     "/**:\n  ros__parameters:\n    geometry: {base_radius: 0.15}\n", "params.yaml").unwrap();
//! resolve_parameters(&mut store, &node, &[file], &args, UndeclaredPolicy::Reject).unwrap();
//! assert_eq!(store.get_f64("geometry.base_radius"), Some(0.15));
//! assert_eq!(store.get_i64("rate"), Some(200));
//! assert!(store.set("geometry.base_radius", ParamValue::Double(0.2)).is_err());
//! assert_eq!(args.resolve_topic("joint_states", &node).unwrap(), "/cpr/joint_states");
//! ```

#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod args;
pub mod cli;
mod file;
mod names;
mod resolve;
mod store;
pub mod typed;
mod value;
mod yaml;

pub use args::{parse_ros_args, ArgsError, LogLevel, NodeParam, Remap, RosArgs};
pub use file::{
    NodeBlock, NodePattern, ParamError, ParameterEntry, ParameterFile, ResolvedParameter,
    PARAMS_KEY,
};
pub use names::{
    expand_topic_name, fully_qualified_node_name, is_name_token, resolve_topic,
    validate_full_topic_name, validate_namespace, validate_node_name, NameError,
    MAX_NODE_NAME_LENGTH, MAX_TOPIC_NAME_LENGTH,
};
pub use resolve::{
    configure_node, load_params_files, resolve_parameters, ConfiguredNode, NodeIdentity,
    SetupError, UndeclaredPolicy, COMMAND_LINE_SOURCE,
};
pub use store::{
    DeclarationError, FloatRange, IntegerRange, ListParametersResult, ParameterDeclaration,
    ParameterDescriptor, ParameterRange, ParameterStore, SetParametersResult, SetRejected,
};
pub use typed::{ParamType, Parameters};
pub use value::{ParamValue, ParameterType};

/// Messages are one line each: line breaks inside names or values become spaces.
pub(crate) fn one_line(text: &str) -> String {
    text.replace(['\n', '\r'], " ")
}
