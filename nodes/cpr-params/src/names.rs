//! ROS 2 name validation, expansion and remapping (the rules of `rmw_validate_*`,
//! `rcl_expand_topic_name` and `rcl_remap_topic_name`).

use std::fmt;

use crate::args::Remap;

/// Longest fully qualified topic name rmw accepts (`RMW_TOPIC_MAX_NAME_LENGTH`).
pub const MAX_TOPIC_NAME_LENGTH: usize = 247;
/// Longest node name rmw accepts (`RMW_NODE_NAME_MAX_NAME_LENGTH`).
pub const MAX_NODE_NAME_LENGTH: usize = 255;

/// A name that is not valid, and why. Displays as one line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NameError {
    /// The offending name as given.
    pub name: String,
    /// What is wrong with it.
    pub reason: String,
}

impl NameError {
    fn new(name: &str, reason: impl Into<String>) -> NameError {
        NameError {
            name: name.to_owned(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for NameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "invalid name '{}': {}",
            crate::one_line(&self.name),
            crate::one_line(&self.reason)
        )
    }
}

impl std::error::Error for NameError {}

/// A ROS name token: ASCII letters, digits and `_`, not starting with a digit.
pub fn is_name_token(token: &str) -> bool {
    let mut chars = token.chars();
    match chars.next() {
        Some(c) if c.is_ascii_alphabetic() || c == '_' => {}
        _ => return false,
    }
    chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn check_tokens(whole: &str, path: &str) -> Result<(), NameError> {
    for token in path.split('/') {
        if token.is_empty() {
            return Err(NameError::new(
                whole,
                "must not contain '//' or end with '/'",
            ));
        }
        if let Some(bad) = token
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
        {
            return Err(NameError::new(
                whole,
                format!("character {bad:?} is not allowed (only letters, digits, '_' and '/')"),
            ));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(NameError::new(
                whole,
                format!("token '{token}' must not start with a digit"),
            ));
        }
    }
    Ok(())
}

/// Validates a node name (`cpr_controller`): one token, at most 255 characters.
pub fn validate_node_name(name: &str) -> Result<(), NameError> {
    if name.is_empty() {
        return Err(NameError::new(name, "a node name must not be empty"));
    }
    if name.len() > MAX_NODE_NAME_LENGTH {
        return Err(NameError::new(
            name,
            format!("longer than {MAX_NODE_NAME_LENGTH} characters"),
        ));
    }
    if name.contains('/') {
        return Err(NameError::new(
            name,
            "a node name must not contain '/' (use the namespace)",
        ));
    }
    check_tokens(name, name)
}

/// Validates an absolute namespace (`/` or `/cpr` or `/a/b`, no trailing `/`).
pub fn validate_namespace(namespace: &str) -> Result<(), NameError> {
    if namespace == "/" {
        return Ok(());
    }
    let Some(rest) = namespace.strip_prefix('/') else {
        return Err(NameError::new(namespace, "a namespace must start with '/'"));
    };
    check_tokens(namespace, rest)
}

/// Validates a fully qualified (expanded) topic or service name such as `/cpr/joint_states`.
pub fn validate_full_topic_name(name: &str) -> Result<(), NameError> {
    let Some(rest) = name.strip_prefix('/') else {
        return Err(NameError::new(
            name,
            "a fully qualified name must start with '/'",
        ));
    };
    if rest.is_empty() {
        return Err(NameError::new(name, "'/' alone is not a topic name"));
    }
    if name.len() > MAX_TOPIC_NAME_LENGTH {
        return Err(NameError::new(
            name,
            format!("longer than {MAX_TOPIC_NAME_LENGTH} characters"),
        ));
    }
    check_tokens(name, rest)
}

/// The fully qualified name of node `node_name` in `namespace` (`/cpr` + `ctl` → `/cpr/ctl`).
pub fn fully_qualified_node_name(namespace: &str, node_name: &str) -> String {
    if namespace.ends_with('/') {
        format!("{namespace}{node_name}")
    } else {
        format!("{namespace}/{node_name}")
    }
}

/// Replaces `{node}`, `{ns}` and `{namespace}` substitutions as rcl does.
fn substitute(name: &str, namespace: &str, node_name: &str) -> Result<String, NameError> {
    let mut out = String::with_capacity(name.len());
    let mut rest = name;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        let Some(close) = after.find('}') else {
            return Err(NameError::new(name, "unmatched '{'"));
        };
        match &after[..close] {
            "node" => out.push_str(node_name),
            "ns" | "namespace" => {
                if namespace != "/" {
                    out.push_str(namespace);
                }
            }
            other => {
                return Err(NameError::new(
                    name,
                    format!(
                    "unknown substitution '{{{other}}}' (known: {{node}}, {{ns}}, {{namespace}})"
                ),
                ))
            }
        }
        rest = &after[close + 1..];
    }
    if rest.contains('}') {
        return Err(NameError::new(name, "unmatched '}'"));
    }
    out.push_str(rest);
    Ok(out)
}

/// Expands a topic or service name for a node: absolute names are kept,
/// relative names are put in `namespace`, `~` and `~/x` are the node's private
/// names (`/ns/node`, `/ns/node/x`), `{node}`/`{ns}` are substituted; the result
/// is validated.
pub fn expand_topic_name(
    name: &str,
    namespace: &str,
    node_name: &str,
) -> Result<String, NameError> {
    validate_namespace(namespace)?;
    validate_node_name(node_name)?;
    if name.is_empty() {
        return Err(NameError::new(name, "a topic name must not be empty"));
    }
    let substituted = substitute(name, namespace, node_name)?;
    let expanded = if let Some(private) = substituted.strip_prefix('~') {
        let node = fully_qualified_node_name(namespace, node_name);
        if private.is_empty() {
            node
        } else if private.starts_with('/') {
            format!("{node}{private}")
        } else {
            return Err(NameError::new(name, "'~' must be followed by '/'"));
        }
    } else if substituted.starts_with('/') {
        substituted
    } else {
        fully_qualified_node_name(namespace, &substituted)
    };
    if expanded.contains('~') {
        return Err(NameError::new(name, "'~' is only allowed at the start"));
    }
    validate_full_topic_name(&expanded).map_err(|e| {
        if e.name == name {
            e
        } else {
            NameError::new(name, format!("expands to '{}': {}", e.name, e.reason))
        }
    })?;
    Ok(expanded)
}

/// Resolves a topic or service name used by node `node_name` in `namespace`:
/// expands it (see [`expand_topic_name`]), then applies the first matching
/// remap rule, as rcl does (rules are tried in command-line order, a rule with a
/// node prefix only applies to that node; both sides of a rule are expanded
/// with the same namespace and node name, so `-r joint_states:=js` and
/// `-r /cpr/joint_states:=/robot/js` both work). Rules for `__node`/`__ns` are
/// ignored here.
///
/// ```
/// use cpr_params::{resolve_topic, Remap};
/// let remaps = vec![Remap { node: None, from: "joint_states".into(), to: "/robot/js".into() }];
/// assert_eq!(resolve_topic("joint_states", "/cpr", "ctl", &remaps).unwrap(), "/robot/js");
/// assert_eq!(resolve_topic("~/status", "/cpr", "ctl", &[]).unwrap(), "/cpr/ctl/status");
/// ```
pub fn resolve_topic(
    name: &str,
    namespace: &str,
    node_name: &str,
    remaps: &[Remap],
) -> Result<String, NameError> {
    let expanded = expand_topic_name(name, namespace, node_name)?;
    for rule in remaps {
        if matches!(rule.from.as_str(), "__node" | "__name" | "__ns") {
            continue;
        }
        if let Some(node) = &rule.node {
            if node != node_name {
                continue;
            }
        }
        let from = expand_topic_name(&rule.from, namespace, node_name)?;
        if from == expanded {
            return expand_topic_name(&rule.to, namespace, node_name);
        }
    }
    Ok(expanded)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_rules() {
        assert!(validate_node_name("cpr_controller").is_ok());
        assert!(validate_node_name("_x1").is_ok());
        assert!(validate_node_name("1x").is_err());
        assert!(validate_node_name("a-b").is_err());
        assert!(validate_node_name("").is_err());
        assert!(validate_namespace("/").is_ok());
        assert!(validate_namespace("/cpr/arm").is_ok());
        assert!(validate_namespace("cpr").is_err());
        assert!(validate_namespace("/cpr/").is_err());
        assert!(validate_namespace("/cpr//x").is_err());
        assert!(validate_full_topic_name("/cpr/js").is_ok());
        assert!(validate_full_topic_name("/cpr/2js").is_err());
        assert!(validate_full_topic_name("/").is_err());
        assert!(validate_full_topic_name(&format!("/{}", "a".repeat(300))).is_err());
    }

    #[test]
    fn expansion() {
        assert_eq!(
            expand_topic_name("joint_states", "/cpr", "ctl").unwrap(),
            "/cpr/joint_states"
        );
        assert_eq!(expand_topic_name("js", "/", "ctl").unwrap(), "/js");
        assert_eq!(expand_topic_name("/abs", "/cpr", "ctl").unwrap(), "/abs");
        assert_eq!(expand_topic_name("~", "/cpr", "ctl").unwrap(), "/cpr/ctl");
        assert_eq!(expand_topic_name("~/x", "/", "ctl").unwrap(), "/ctl/x");
        assert_eq!(
            expand_topic_name("{node}/state", "/cpr", "ctl").unwrap(),
            "/cpr/ctl/state"
        );
        assert!(expand_topic_name("~x", "/cpr", "ctl").is_err());
        assert!(expand_topic_name("a//b", "/cpr", "ctl").is_err());
        assert!(expand_topic_name("a/", "/cpr", "ctl").is_err());
        assert!(expand_topic_name("a/~", "/cpr", "ctl").is_err());
        assert!(expand_topic_name("{bad}", "/cpr", "ctl").is_err());
        assert!(expand_topic_name("x", "cpr", "ctl").is_err());
    }
}
