//! ROS 2 parameter files (`<node>: ros__parameters: ...`) as rcl reads them.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use crate::names::is_name_token;
use crate::one_line;
use crate::value::ParamValue;
use crate::yaml::{alias_reason, node_to_value, parse_documents, Node, NodeKind};

/// The key rcl looks for under a node name.
pub const PARAMS_KEY: &str = "ros__parameters";

/// Why a parameter file (or override) could not be used.
///
/// Displays as one line: `SOURCE[:LINE]: key 'KEY': REASON` (the key part is left
/// out when the problem is not tied to one key, e.g. a YAML syntax error).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    /// File path, or e.g. `"command line"` for `-p` overrides.
    pub source: String,
    /// 1-based line in `source`, when known.
    pub line: Option<usize>,
    /// Dotted parameter name, or the node key for node-level problems; may be empty.
    pub key: String,
    /// What is wrong, in words.
    pub reason: String,
}

impl ParamError {
    pub(crate) fn new(
        source: &str,
        line: Option<usize>,
        key: impl Into<String>,
        reason: impl Into<String>,
    ) -> ParamError {
        ParamError {
            source: source.to_owned(),
            line,
            key: key.into(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", one_line(&self.source))?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": key '{}'", one_line(&self.key))?;
        }
        write!(f, ": {}", one_line(&self.reason))
    }
}

impl std::error::Error for ParamError {}

/// One token of a node-name pattern.
#[derive(Debug, Clone, PartialEq, Eq)]
enum PatternToken {
    Literal(String),
    /// `*`: exactly one token.
    One,
    /// `**`: zero or more tokens.
    Many,
}

/// A node-name key of a parameter file, e.g. `/cpr/cpr_controller`, `/**`,
/// `/**/cpr_controller` or `/cpr/*`.
///
/// Keys without a leading `/` are made absolute (`node` means `/node`, as in
/// rclcpp). `*` matches exactly one name token and `**` any number of tokens (the
/// regular expressions rclcpp builds: `/*` becomes `(/\w+)` and `/**` becomes `(/\w+)*`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodePattern {
    text: String,
    tokens: Vec<PatternToken>,
}

impl NodePattern {
    /// Parses a node key; `Err` holds the reason it is not a valid node name or pattern.
    pub fn parse(key: &str) -> Result<NodePattern, String> {
        let text = if key.starts_with('/') {
            key.to_owned()
        } else {
            format!("/{key}")
        };
        if text == "/" {
            return Err("'/' is a namespace, not a node name".to_owned());
        }
        let mut tokens = Vec::new();
        for token in text[1..].split('/') {
            tokens.push(match token {
                "" => {
                    return Err(format!(
                        "invalid node name '{text}': empty name token (double or trailing '/')"
                    ))
                }
                "*" => PatternToken::One,
                "**" => PatternToken::Many,
                t if is_name_token(t) => PatternToken::Literal(t.to_owned()),
                t => {
                    return Err(format!(
                        "invalid node name '{text}': token '{t}' must be letters, digits and '_', \
                         not starting with a digit, or a '*' / '**' wildcard"
                    ))
                }
            });
        }
        Ok(NodePattern { text, tokens })
    }

    /// The pattern as written, made absolute.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// `true` if the pattern contains `*` or `**`.
    pub fn is_wildcard(&self) -> bool {
        self.tokens
            .iter()
            .any(|t| !matches!(t, PatternToken::Literal(_)))
    }

    /// 0 for catch-all patterns (`/**`, `/**/*`), 1 for other wildcard patterns,
    /// 2 for an exact node name.
    pub fn specificity(&self) -> u8 {
        if !self.is_wildcard() {
            2
        } else if self
            .tokens
            .iter()
            .any(|t| matches!(t, PatternToken::Literal(_)))
        {
            1
        } else {
            0
        }
    }

    /// Does the pattern match the fully qualified node name (e.g. `/cpr/cpr_controller`)?
    /// A name without a leading `/` is taken as absolute.
    pub fn matches(&self, fully_qualified_node_name: &str) -> bool {
        let names: Vec<&str> = fully_qualified_node_name
            .split('/')
            .filter(|t| !t.is_empty())
            .collect();
        // reachable[j]: the pattern prefix seen so far can consume exactly names[..j].
        let mut reachable = vec![false; names.len() + 1];
        reachable[0] = true;
        for token in &self.tokens {
            let mut next = vec![false; names.len() + 1];
            match token {
                PatternToken::Many => {
                    let mut any = false;
                    for j in 0..=names.len() {
                        any |= reachable[j];
                        next[j] = any;
                    }
                }
                PatternToken::One => {
                    next[1..].copy_from_slice(&reachable[..names.len()]);
                }
                PatternToken::Literal(lit) => {
                    for j in 0..names.len() {
                        next[j + 1] = reachable[j] && names[j] == lit;
                    }
                }
            }
            reachable = next;
        }
        reachable[names.len()]
    }
}

impl fmt::Display for NodePattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// One parameter assignment read from a file, with where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterEntry {
    /// Dotted parameter name (`geometry.base_radius`).
    pub name: String,
    /// Typed value.
    pub value: ParamValue,
    /// 1-based line of the value.
    pub line: usize,
}

/// One `<node key>: ros__parameters: {...}` block.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeBlock {
    /// The node key (nested namespace keys joined with `/`), made absolute.
    pub pattern: NodePattern,
    /// 1-based line of the `ros__parameters` key.
    pub line: usize,
    /// Flattened parameters in file order (a repeated name: the later one wins).
    pub parameters: Vec<ParameterEntry>,
}

/// A parameter assignment that applies to one node, with its origin.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedParameter {
    /// Dotted parameter name.
    pub name: String,
    /// Typed value.
    pub value: ParamValue,
    /// 1-based line in the file.
    pub line: usize,
    /// The node key of the block it came from.
    pub node_key: String,
    /// `true` if that block's key was a wildcard pattern (`/**`, `/cpr/*`, ...).
    pub from_wildcard: bool,
}

/// A parsed ROS 2 parameter file.
///
/// # Precedence
///
/// For one node, [`ParameterFile::parameters_for`] applies the matching blocks from
/// the least to the most specific (catch-all `/**` first, then other wildcard
/// patterns such as `/**/name` or `/ns/*`, then the exact node name), and, among
/// blocks of equal specificity, in file order, so that the later block wins. rcl itself
/// is purely positional (a wildcard block written after an exact one overrides it,
/// see ros2/rclcpp#953); the ROS 2 design article on command-line arguments states
/// that assignments targeting a specific node prevail over wildcards, which is
/// what is implemented here. Across files, the later file wins (see
/// [`crate::resolve_parameters`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterFile {
    source: String,
    blocks: Vec<NodeBlock>,
}

impl ParameterFile {
    /// Parses parameter YAML. `source` (normally the file path) is only used in messages.
    ///
    /// Several YAML documents in one text are read in order. Errors: malformed
    /// YAML (with its line), a node key without a `ros__parameters` map, an
    /// invalid node name, keys next to `ros__parameters`, null/empty values,
    /// nested lists, maps or mixed types inside arrays, empty arrays, non-finite
    /// doubles, out-of-range integers and YAML aliases.
    pub fn parse(yaml_text: &str, source: &str) -> Result<ParameterFile, ParamError> {
        let documents = parse_documents(yaml_text).map_err(|e| {
            ParamError::new(
                source,
                Some(e.line),
                "",
                format!("malformed YAML: {}", e.message),
            )
        })?;
        let mut file = ParameterFile {
            source: source.to_owned(),
            blocks: Vec::new(),
        };
        for document in &documents {
            match &document.kind {
                NodeKind::Mapping(entries) => file.read_node_level(entries, &[])?,
                _ if document.is_null() => {}
                _ => {
                    return Err(ParamError::new(
                        source,
                        Some(document.line),
                        "",
                        "the top level must be a map of node names (`/**:` or `/ns/node:`) \
                         to `ros__parameters:` maps",
                    ))
                }
            }
        }
        Ok(file)
    }

    /// Reads and parses the file at `path` (the only function of this type that does I/O).
    pub fn load(path: &Path) -> Result<ParameterFile, ParamError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ParamError::new(&source, None, "", format!("cannot read file: {e}")))?;
        ParameterFile::parse(&text, &source)
    }

    /// The source name given to [`ParameterFile::parse`] (the path for [`ParameterFile::load`]).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// All node blocks in file order.
    pub fn blocks(&self) -> &[NodeBlock] {
        &self.blocks
    }

    /// The assignments that apply to `fully_qualified_node_name`, in the order they
    /// should be applied (later ones win); see the type-level docs for precedence.
    pub fn resolved_for(&self, fully_qualified_node_name: &str) -> Vec<ResolvedParameter> {
        let mut matching: Vec<&NodeBlock> = self
            .blocks
            .iter()
            .filter(|b| b.pattern.matches(fully_qualified_node_name))
            .collect();
        // Stable: equal specificity keeps file order.
        matching.sort_by_key(|b| b.pattern.specificity());
        matching
            .into_iter()
            .flat_map(|block| {
                block.parameters.iter().map(move |p| ResolvedParameter {
                    name: p.name.clone(),
                    value: p.value.clone(),
                    line: p.line,
                    node_key: block.pattern.as_str().to_owned(),
                    from_wildcard: block.pattern.is_wildcard(),
                })
            })
            .collect()
    }

    /// Parameters that apply to node `fully_qualified_node_name` (e.g.
    /// `"/cpr/cpr_controller"`), flattened to dotted names.
    pub fn parameters_for(&self, fully_qualified_node_name: &str) -> BTreeMap<String, ParamValue> {
        self.resolved_for(fully_qualified_node_name)
            .into_iter()
            .map(|p| (p.name, p.value))
            .collect()
    }

    fn error(&self, line: usize, key: &str, reason: impl Into<String>) -> ParamError {
        ParamError::new(&self.source, Some(line), key, reason)
    }

    fn key_of<'n>(&self, key: &'n Node, context: &str) -> Result<&'n str, ParamError> {
        match key.key_text() {
            Some("") => Err(self.error(key.line, context, "empty key")),
            Some(text) => Ok(text),
            None => Err(self.error(
                key.line,
                context,
                "keys must be plain names, not lists, maps or aliases",
            )),
        }
    }

    /// Walks node-name keys (possibly nested namespaces) down to `ros__parameters`.
    fn read_node_level(
        &mut self,
        entries: &[(Node, Node)],
        namespace: &[&str],
    ) -> Result<(), ParamError> {
        let context = namespace.join("/");
        let has_params = entries
            .iter()
            .any(|(k, _)| k.key_text() == Some(PARAMS_KEY));
        for (key_node, value) in entries {
            let key = self.key_of(key_node, &context)?;
            if key == PARAMS_KEY {
                self.read_block(&context, key_node, value)?;
                continue;
            }
            let path: Vec<&str> = namespace.iter().copied().chain([key]).collect();
            let joined = path.join("/");
            if has_params {
                return Err(self.error(
                    key_node.line,
                    &joined,
                    format!(
                        "unexpected key '{key}' next to '{PARAMS_KEY}' of node '{context}' \
                         (parameters belong inside '{PARAMS_KEY}')"
                    ),
                ));
            }
            match &value.kind {
                NodeKind::Mapping(children) if !children.is_empty() => {
                    self.read_node_level(children, &path)?
                }
                NodeKind::Alias => return Err(self.error(value.line, &joined, alias_reason())),
                _ => {
                    return Err(self.error(
                        key_node.line,
                        &joined,
                        format!(
                            "missing '{PARAMS_KEY}': expected `{joined}: {PARAMS_KEY}: {{name: value}}`"
                        ),
                    ))
                }
            }
        }
        Ok(())
    }

    fn read_block(&mut self, node_key: &str, key: &Node, value: &Node) -> Result<(), ParamError> {
        if node_key.is_empty() {
            return Err(self.error(
                key.line,
                PARAMS_KEY,
                format!("'{PARAMS_KEY}' must be under a node name such as `/**:`"),
            ));
        }
        let pattern = NodePattern::parse(node_key)
            .map_err(|reason| self.error(key.line, node_key, reason))?;
        let NodeKind::Mapping(entries) = &value.kind else {
            return Err(self.error(
                key.line,
                node_key,
                format!("'{PARAMS_KEY}' of node '{node_key}' must be a map of parameter names to values"),
            ));
        };
        let mut parameters = Vec::new();
        self.flatten(entries, "", &mut parameters)?;
        self.blocks.push(NodeBlock {
            pattern,
            line: key.line,
            parameters,
        });
        Ok(())
    }

    fn flatten(
        &self,
        entries: &[(Node, Node)],
        prefix: &str,
        out: &mut Vec<ParameterEntry>,
    ) -> Result<(), ParamError> {
        for (key_node, value) in entries {
            let key = self.key_of(key_node, prefix)?;
            let name = if prefix.is_empty() {
                key.to_owned()
            } else {
                format!("{prefix}.{key}")
            };
            match &value.kind {
                NodeKind::Mapping(children) => self.flatten(children, &name, out)?,
                _ => {
                    let typed = node_to_value(value)
                        .map_err(|reason| self.error(key_node.line, &name, reason))?;
                    out.push(ParameterEntry {
                        name,
                        value: typed,
                        line: key_node.line,
                    });
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_match_like_rclcpp_regexes() {
        let all = NodePattern::parse("/**").unwrap();
        assert!(all.matches("/cpr/cpr_controller"));
        assert!(all.matches("/node"));
        let any_ns = NodePattern::parse("/**/cpr_controller").unwrap();
        assert!(any_ns.matches("/cpr/cpr_controller"));
        assert!(any_ns.matches("/cpr_controller"));
        assert!(!any_ns.matches("/cpr/other"));
        let one = NodePattern::parse("/cpr/*").unwrap();
        assert!(one.matches("/cpr/x"));
        assert!(!one.matches("/cpr/a/b"));
        assert!(!one.matches("/other/x"));
        let relative = NodePattern::parse("cpr/cpr_controller").unwrap();
        assert!(relative.matches("/cpr/cpr_controller"));
        let plain = NodePattern::parse("cpr_controller").unwrap();
        assert!(plain.matches("/cpr_controller"));
        assert!(!plain.matches("/cpr/cpr_controller"));
        assert_eq!(all.specificity(), 0);
        assert_eq!(any_ns.specificity(), 1);
        assert_eq!(relative.specificity(), 2);
        assert!(NodePattern::parse("/cpr//x").is_err());
        assert!(NodePattern::parse("/cpr/9x").is_err());
        assert!(NodePattern::parse("/cpr/x*").is_err());
    }
}
