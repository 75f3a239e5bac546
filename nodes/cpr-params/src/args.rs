//! `--ros-args` command-line parsing with rcl's syntax.

use std::fmt;
use std::path::PathBuf;

use crate::names::{validate_namespace, validate_node_name, NameError};
use crate::value::ParamValue;
use crate::yaml::parse_value_text;

/// A name remapping rule `[node:]from:=to`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Only applies to the node with this name, when set (`-r node:from:=to`).
    pub node: Option<String>,
    /// Name to match (relative, absolute or `~/private`), or `__node` / `__ns`.
    pub from: String,
    /// Replacement name.
    pub to: String,
}

/// Logger severity, as accepted by `--log-level` (case-insensitive).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LogLevel {
    /// `unset`: inherit.
    Unset,
    /// `debug`.
    Debug,
    /// `info`.
    Info,
    /// `warn` (also `warning`).
    Warn,
    /// `error`.
    Error,
    /// `fatal`.
    Fatal,
}

impl LogLevel {
    /// Parses a severity name, case-insensitively.
    pub fn parse(text: &str) -> Option<LogLevel> {
        Some(match text.to_ascii_lowercase().as_str() {
            "unset" => LogLevel::Unset,
            "debug" => LogLevel::Debug,
            "info" => LogLevel::Info,
            "warn" | "warning" => LogLevel::Warn,
            "error" => LogLevel::Error,
            "fatal" => LogLevel::Fatal,
            _ => return None,
        })
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            LogLevel::Unset => "unset",
            LogLevel::Debug => "debug",
            LogLevel::Info => "info",
            LogLevel::Warn => "warn",
            LogLevel::Error => "error",
            LogLevel::Fatal => "fatal",
        }
    }
}

impl fmt::Display for LogLevel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A `-p node:name:=value` override that only applies to one node.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeParam {
    /// Node name (or fully qualified name) the override is for.
    pub node: String,
    /// Dotted parameter name.
    pub name: String,
    /// Typed value.
    pub value: ParamValue,
}

/// Everything found in the `--ros-args` sections of a command line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// Topic/service remaps (`-r from:=to`, `-r node:from:=to`) in command-line order.
    /// The first matching rule wins, as in rcl.
    pub remaps: Vec<Remap>,
    /// First `-r __node:=name` without node prefix.
    pub node_name: Option<String>,
    /// First `-r __ns:=/namespace` without node prefix.
    pub namespace: Option<String>,
    /// Every `__node` / `__ns` rule, with or without node prefix, in order
    /// (`from` is `__node` or `__ns`); used by [`RosArgs::node_identity`].
    pub identity_remaps: Vec<Remap>,
    /// `-p name:=value` overrides for every node, in order (later wins).
    pub params: Vec<(String, ParamValue)>,
    /// `-p node:name:=value` overrides for one node, in order (later wins).
    pub node_params: Vec<NodeParam>,
    /// `--params-file F`, in order (later files win).
    pub params_files: Vec<PathBuf>,
    /// Last `--log-level LEVEL`.
    pub log_level: Option<LogLevel>,
    /// `--log-level logger:=LEVEL`, in order.
    pub logger_levels: Vec<(String, LogLevel)>,
    /// `--enable-rosout-logs` (true) / `--disable-rosout-logs` (false), last one wins.
    pub rosout_logs: Option<bool>,
    /// `--enable-stdout-logs` / `--disable-stdout-logs`, last one wins.
    pub stdout_logs: Option<bool>,
    /// `--enable-external-lib-logs` / `--disable-external-lib-logs`, last one wins.
    pub external_lib_logs: Option<bool>,
    /// Every argument outside the `--ros-args ... [--]` sections (including `argv[0]`
    /// if it was passed), in order.
    pub user_args: Vec<String>,
}

/// A command-line argument that could not be understood. Displays as one line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ArgsError {
    /// The flag or argument at fault (e.g. `--foo` or `-r`).
    pub argument: String,
    /// What is wrong.
    pub reason: String,
}

impl ArgsError {
    fn new(argument: &str, reason: impl Into<String>) -> ArgsError {
        ArgsError {
            argument: argument.to_owned(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for ArgsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "invalid ROS argument '{}': {}",
            crate::one_line(&self.argument),
            crate::one_line(&self.reason)
        )
    }
}

impl std::error::Error for ArgsError {}

const SUPPORTED_FLAGS: &str = "-r/--remap, -p/--param, --params-file, --log-level, \
    --enable-/--disable-rosout-logs, --enable-/--disable-stdout-logs, \
    --enable-/--disable-external-lib-logs";

/// Parses a command line the way `rcl_parse_arguments` does.
///
/// Pass the whole argument list (normally `std::env::args().collect::<Vec<_>>()`);
/// anything outside `--ros-args` sections, `argv[0]` included, ends up in
/// [`RosArgs::user_args`]. A section starts at `--ros-args` and ends at `--` or at
/// the end; several sections are allowed. Inside a section, unknown flags and
/// stray words are errors, as are flags missing their value.
///
/// Supported: `-r/--remap [node:]from:=to` (including `__node:=name`, `__name:=name`
/// and `__ns:=/ns`), `-p/--param [node:]name:=yaml_value`, `--params-file FILE`,
/// `--log-level [logger:=]LEVEL` and the rosout/stdout/external-lib log switches.
/// Rejected as unsupported: `-e/--enclave`, `--log-config-file`, `--log-file-name`
/// and `rostopic://` / `rosservice://` remap prefixes.
pub fn parse_ros_args(args: &[String]) -> Result<RosArgs, ArgsError> {
    let mut out = RosArgs::default();
    let mut in_section = false;
    let mut i = 0;
    while i < args.len() {
        let arg = args[i].as_str();
        i += 1;
        if !in_section {
            if arg == "--ros-args" {
                in_section = true;
            } else {
                out.user_args.push(arg.to_owned());
            }
            continue;
        }
        let mut value = |what: &str| -> Result<&str, ArgsError> {
            match args.get(i).map(String::as_str) {
                Some(v) if v != "--" && v != "--ros-args" => {
                    i += 1;
                    Ok(v)
                }
                _ => Err(ArgsError::new(arg, format!("missing {what} after '{arg}'"))),
            }
        };
        match arg {
            "--ros-args" => {}
            "--" => in_section = false,
            "-r" | "--remap" => {
                let rule = value("a remap rule (from:=to)")?;
                parse_remap(arg, rule, &mut out)?;
            }
            "-p" | "--param" => {
                let rule = value("a parameter assignment (name:=value)")?;
                parse_param(arg, rule, &mut out)?;
            }
            "--params-file" => {
                let path = value("a parameter file path")?;
                if path.is_empty() {
                    return Err(ArgsError::new(arg, "the parameter file path is empty"));
                }
                out.params_files.push(PathBuf::from(path));
            }
            "--log-level" => {
                let level = value("a log level (debug, info, warn, error, fatal)")?;
                parse_log_level(arg, level, &mut out)?;
            }
            "--enable-rosout-logs" => out.rosout_logs = Some(true),
            "--disable-rosout-logs" => out.rosout_logs = Some(false),
            "--enable-stdout-logs" => out.stdout_logs = Some(true),
            "--disable-stdout-logs" => out.stdout_logs = Some(false),
            "--enable-external-lib-logs" => out.external_lib_logs = Some(true),
            "--disable-external-lib-logs" => out.external_lib_logs = Some(false),
            "-e" | "--enclave" => {
                return Err(ArgsError::new(
                    arg,
                    "security enclaves are not supported by these nodes (no SROS2)",
                ))
            }
            "--log-config-file" | "--log-file-name" => {
                return Err(ArgsError::new(
                    arg,
                    "logging configuration files are not supported; use --log-level",
                ))
            }
            other if other.starts_with('-') => {
                return Err(ArgsError::new(
                    other,
                    format!("unknown flag inside --ros-args (supported: {SUPPORTED_FLAGS})"),
                ))
            }
            other => {
                return Err(ArgsError::new(
                    other,
                    "unexpected argument inside --ros-args; end the ROS section with '--' \
                     before program arguments",
                ))
            }
        }
    }
    Ok(out)
}

fn name_error(flag: &str, rule: &str, e: NameError) -> ArgsError {
    ArgsError::new(flag, format!("in '{rule}': {e}"))
}

/// Splits `[node:]lhs:=rhs`.
fn split_rule<'a>(
    flag: &str,
    rule: &'a str,
    shape: &str,
) -> Result<(Option<&'a str>, &'a str, &'a str), ArgsError> {
    let Some((lhs, rhs)) = rule.split_once(":=") else {
        return Err(ArgsError::new(
            flag,
            format!("'{rule}' is not of the form {shape}"),
        ));
    };
    let (node, lhs) = match lhs.split_once(':') {
        Some((node, rest)) => (Some(node), rest),
        None => (None, lhs),
    };
    if let Some(node) = node {
        if node.is_empty() {
            return Err(ArgsError::new(flag, format!("empty node name in '{rule}'")));
        }
        let node_name = node.rsplit('/').next().unwrap_or(node);
        validate_node_name(node_name).map_err(|e| name_error(flag, rule, e))?;
    }
    if lhs.is_empty() {
        return Err(ArgsError::new(
            flag,
            format!("nothing before ':=' in '{rule}'"),
        ));
    }
    Ok((node, lhs, rhs))
}

fn check_remap_name(flag: &str, rule: &str, name: &str) -> Result<(), ArgsError> {
    if name.is_empty() {
        return Err(ArgsError::new(flag, format!("empty name in '{rule}'")));
    }
    // Validate the shape with a neutral namespace/node; real expansion happens later.
    crate::names::expand_topic_name(name, "/n", "n")
        .map(|_| ())
        .map_err(|e| name_error(flag, rule, e))
}

fn parse_remap(flag: &str, rule: &str, out: &mut RosArgs) -> Result<(), ArgsError> {
    if rule.starts_with("rostopic://") || rule.starts_with("rosservice://") {
        return Err(ArgsError::new(
            flag,
            format!("'{rule}': rostopic:// and rosservice:// prefixes are not supported"),
        ));
    }
    let (node, from, to) = split_rule(flag, rule, "[node:]from:=to")?;
    let from = if from == "__name" { "__node" } else { from };
    match from {
        "__node" => validate_node_name(to).map_err(|e| name_error(flag, rule, e))?,
        "__ns" => validate_namespace(to).map_err(|e| name_error(flag, rule, e))?,
        _ => {
            check_remap_name(flag, rule, from)?;
            check_remap_name(flag, rule, to)?;
        }
    }
    let remap = Remap {
        node: node.map(str::to_owned),
        from: from.to_owned(),
        to: to.to_owned(),
    };
    match (from, node) {
        ("__node", None) => {
            out.node_name.get_or_insert_with(|| to.to_owned());
            out.identity_remaps.push(remap);
        }
        ("__ns", None) => {
            out.namespace.get_or_insert_with(|| to.to_owned());
            out.identity_remaps.push(remap);
        }
        ("__node" | "__ns", Some(_)) => out.identity_remaps.push(remap),
        _ => out.remaps.push(remap),
    }
    Ok(())
}

/// Checks a dotted parameter name: tokens of letters, digits, `_` (and `-`, which
/// rcl tolerates), separated by single dots.
pub(crate) fn check_parameter_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("empty parameter name".to_owned());
    }
    for token in name.split('.') {
        if token.is_empty() {
            return Err(format!(
                "parameter name '{name}' has an empty part (leading, trailing or double '.')"
            ));
        }
        if let Some(bad) = token
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
        {
            return Err(format!(
                "parameter name '{name}' contains {bad:?} (only letters, digits, '_', '-' and '.')"
            ));
        }
    }
    Ok(())
}

fn parse_param(flag: &str, rule: &str, out: &mut RosArgs) -> Result<(), ArgsError> {
    let (node, name, value_text) = split_rule(flag, rule, "[node:]name:=value")?;
    check_parameter_name(name).map_err(|e| ArgsError::new(flag, format!("in '{rule}': {e}")))?;
    let value = parse_value_text(value_text).map_err(|e| {
        ArgsError::new(
            flag,
            format!("in '{rule}': bad value for parameter '{name}': {e}"),
        )
    })?;
    match node {
        None => out.params.push((name.to_owned(), value)),
        Some(node) => out.node_params.push(NodeParam {
            node: node.to_owned(),
            name: name.to_owned(),
            value,
        }),
    }
    Ok(())
}

fn parse_log_level(flag: &str, text: &str, out: &mut RosArgs) -> Result<(), ArgsError> {
    let bad_level = |level: &str| {
        ArgsError::new(
            flag,
            format!("unknown log level '{level}' (use debug, info, warn, error, fatal or unset)"),
        )
    };
    match text.split_once(":=") {
        Some((logger, level)) => {
            if logger.is_empty() {
                return Err(ArgsError::new(
                    flag,
                    format!("empty logger name in '{text}'"),
                ));
            }
            let level = LogLevel::parse(level).ok_or_else(|| bad_level(level))?;
            out.logger_levels.push((logger.to_owned(), level));
        }
        None => out.log_level = Some(LogLevel::parse(text).ok_or_else(|| bad_level(text))?),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(args: &[&str]) -> Vec<String> {
        args.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn sections_and_user_args() {
        let args = parse_ros_args(&strings(&[
            "prog",
            "a",
            "--ros-args",
            "-r",
            "__node:=n",
            "--",
            "b",
            "--ros-args",
            "-p",
            "x:=1",
        ]))
        .unwrap();
        assert_eq!(args.user_args, strings(&["prog", "a", "b"]));
        assert_eq!(args.node_name.as_deref(), Some("n"));
        assert_eq!(args.params, vec![("x".to_owned(), ParamValue::Integer(1))]);
    }

    #[test]
    fn parameter_names() {
        assert!(check_parameter_name("geometry.base_radius").is_ok());
        assert!(check_parameter_name("a..b").is_err());
        assert!(check_parameter_name(".a").is_err());
        assert!(check_parameter_name("a b").is_err());
    }
}
