//! Combining defaults, parameter files and `-p` overrides for one node, and
//! resolving the node's name.

use std::fmt;

use crate::args::{parse_ros_args, ArgsError, RosArgs};
use crate::file::{ParamError, ParameterFile};
use crate::names::{
    fully_qualified_node_name, resolve_topic, validate_namespace, validate_node_name, NameError,
};
use crate::store::{DeclarationError, Override, ParameterDeclaration, ParameterStore};

/// Source name used in messages about `-p` overrides.
pub const COMMAND_LINE_SOURCE: &str = "command line (-p)";

/// A node's final name and namespace.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    /// Node name, e.g. `cpr_controller`.
    pub name: String,
    /// Absolute namespace, e.g. `/cpr` (or `/`).
    pub namespace: String,
}

impl NodeIdentity {
    /// Validated identity.
    pub fn new(name: &str, namespace: &str) -> Result<NodeIdentity, NameError> {
        let namespace = normalize_namespace(namespace);
        validate_node_name(name)?;
        validate_namespace(&namespace)?;
        Ok(NodeIdentity {
            name: name.to_owned(),
            namespace,
        })
    }

    /// `/namespace/name`.
    pub fn fully_qualified_name(&self) -> String {
        fully_qualified_node_name(&self.namespace, &self.name)
    }

    /// Does a `node:` prefix of a rule refer to this node (by name or fully
    /// qualified name)?
    pub fn is_named(&self, prefix: &str) -> bool {
        prefix == self.name
            || prefix == self.fully_qualified_name()
            || format!("/{prefix}") == self.fully_qualified_name()
    }
}

impl fmt::Display for NodeIdentity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.fully_qualified_name())
    }
}

/// `""` becomes `/` and `cpr` becomes `/cpr`, as rclcpp does for node namespaces.
fn normalize_namespace(namespace: &str) -> String {
    if namespace.is_empty() {
        "/".to_owned()
    } else if namespace.starts_with('/') {
        namespace.to_owned()
    } else {
        format!("/{namespace}")
    }
}

impl RosArgs {
    /// The node's name and namespace: the defaults the node was written with,
    /// changed by the first `__node` / `__ns` rule that applies (a rule with a node
    /// prefix applies when the prefix is the default node name), as rcl does.
    /// (`ROS_NAMESPACE` is a ROS 1 variable and is ignored.)
    pub fn node_identity(
        &self,
        default_name: &str,
        default_namespace: &str,
    ) -> Result<NodeIdentity, NameError> {
        let applies = |node: &Option<String>| node.as_deref().is_none_or(|n| n == default_name);
        let name = self
            .identity_remaps
            .iter()
            .find(|r| r.from == "__node" && applies(&r.node))
            .map_or(default_name, |r| r.to.as_str());
        let namespace = self
            .identity_remaps
            .iter()
            .find(|r| r.from == "__ns" && applies(&r.node))
            .map_or(default_namespace, |r| r.to.as_str());
        NodeIdentity::new(name, namespace)
    }

    /// Resolves a topic/service name for `node` with this command line's remaps
    /// (see [`resolve_topic`]). Remap rules with a node prefix apply when it names
    /// the node (name or fully qualified name).
    pub fn resolve_topic(&self, name: &str, node: &NodeIdentity) -> Result<String, NameError> {
        let rules: Vec<crate::args::Remap> = self
            .remaps
            .iter()
            .filter(|r| r.node.as_deref().is_none_or(|n| node.is_named(n)))
            .map(|r| crate::args::Remap {
                node: None,
                ..r.clone()
            })
            .collect();
        resolve_topic(name, &node.namespace, &node.name, &rules)
    }
}

/// What to do with a file's parameter the node did not declare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UndeclaredPolicy {
    /// Every parameter aimed at the node must be declared ("unknown parameter 'x'
    /// in file F" otherwise). Right when each node has its own block.
    #[default]
    Reject,
    /// Parameters from wildcard blocks (`/**`, `/cpr/*`, ...) that the node does not
    /// declare are ignored (those blocks are shared by several nodes); undeclared
    /// parameters from a block naming the node exactly, or from `-p`, are still errors.
    IgnoreFromWildcardBlocks,
}

/// Reads every `--params-file` of `args`, in order (the I/O step of start-up).
pub fn load_params_files(args: &RosArgs) -> Result<Vec<ParameterFile>, ParamError> {
    args.params_files
        .iter()
        .map(|path| ParameterFile::load(path))
        .collect()
}

/// Applies, over the declared defaults already in `store`: each file in order
/// (a later file wins over an earlier one; within a file, see
/// [`ParameterFile`] for precedence), then the `-p` overrides for every node,
/// then the `-p node:name:=value` overrides naming this node (later wins).
/// Pure: the files must already be loaded ([`load_params_files`]).
pub fn resolve_parameters(
    store: &mut ParameterStore,
    node: &NodeIdentity,
    files: &[ParameterFile],
    args: &RosArgs,
    policy: UndeclaredPolicy,
) -> Result<(), ParamError> {
    let fqn = node.fully_qualified_name();
    for file in files {
        let resolved = file.resolved_for(&fqn);
        let list: Vec<Override<'_>> = resolved
            .iter()
            .map(|p| Override {
                name: &p.name,
                value: &p.value,
                line: Some(p.line),
                ignore_if_undeclared: p.from_wildcard
                    && policy == UndeclaredPolicy::IgnoreFromWildcardBlocks,
            })
            .collect();
        store.apply_override_list(&list, file.source())?;
    }
    let command_line: Vec<Override<'_>> = args
        .params
        .iter()
        .map(|(name, value)| (name, value))
        .chain(
            args.node_params
                .iter()
                .filter(|p| node.is_named(&p.node))
                .map(|p| (&p.name, &p.value)),
        )
        .map(|(name, value)| Override {
            name,
            value,
            line: None,
            ignore_if_undeclared: false,
        })
        .collect();
    store.apply_override_list(&command_line, COMMAND_LINE_SOURCE)
}

/// Any start-up failure of [`configure_node`]. Displays as one line.
#[derive(Debug, Clone, PartialEq)]
pub enum SetupError {
    /// Bad `--ros-args`.
    Args(ArgsError),
    /// Bad node name or namespace (from the code or `__node`/`__ns`).
    Name(NameError),
    /// Bad declaration (a programming error in the node).
    Declaration(DeclarationError),
    /// Unreadable or invalid parameter file, or a rejected override.
    Param(ParamError),
}

impl fmt::Display for SetupError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SetupError::Args(e) => e.fmt(f),
            SetupError::Name(e) => e.fmt(f),
            SetupError::Declaration(e) => e.fmt(f),
            SetupError::Param(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for SetupError {}

impl From<ArgsError> for SetupError {
    fn from(e: ArgsError) -> Self {
        SetupError::Args(e)
    }
}
impl From<NameError> for SetupError {
    fn from(e: NameError) -> Self {
        SetupError::Name(e)
    }
}
impl From<DeclarationError> for SetupError {
    fn from(e: DeclarationError) -> Self {
        SetupError::Declaration(e)
    }
}
impl From<ParamError> for SetupError {
    fn from(e: ParamError) -> Self {
        SetupError::Param(e)
    }
}

/// A node's command line, identity and parameters after start-up.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfiguredNode {
    /// The parsed command line (remaps, log level, user arguments, ...).
    pub args: RosArgs,
    /// Final name and namespace.
    pub identity: NodeIdentity,
    /// Declared parameters with every override applied.
    pub store: ParameterStore,
}

/// The whole start-up sequence: parse `argv`, resolve the node identity, declare
/// the parameters, read the `--params-file`s and apply files then `-p` overrides.
pub fn configure_node(
    argv: &[String],
    default_name: &str,
    default_namespace: &str,
    declarations: impl IntoIterator<Item = ParameterDeclaration>,
    policy: UndeclaredPolicy,
) -> Result<ConfiguredNode, SetupError> {
    let args = parse_ros_args(argv)?;
    let identity = args.node_identity(default_name, default_namespace)?;
    let mut store = ParameterStore::new();
    store.declare_all(declarations)?;
    let files = load_params_files(&args)?;
    resolve_parameters(&mut store, &identity, &files, &args, policy)?;
    Ok(ConfiguredNode {
        args,
        identity,
        store,
    })
}
