//! The launch file: which executables to start, with which arguments, how to tell each is up,
//! and in which order to stop them. YAML, documented in the README (section cpr-launch).

use std::collections::BTreeMap;
use std::fmt;
use std::time::Duration;
use yaml_rust2::{Yaml, YamlLoader};

/// How to tell that a started node is up.
#[derive(Debug, Clone, PartialEq)]
pub enum Readiness {
    /// A line of its output (stdout or stderr) contains this text.
    LogContains(String),
    /// This path exists (e.g. the simulator's serial link).
    FileExists(String),
    /// Up as soon as started.
    Started,
}

/// One entry of the launch file.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeEntry {
    pub name: String,
    pub executable: String,
    pub args: Vec<String>,
    pub ready: Readiness,
    pub ready_timeout: Duration,
    /// Critical to the control loop (the default): when it dies the set is stopped in the safe
    /// order. A node that is not (`critical: false`: the recorder, anything that only
    /// observes) is restarted with backoff instead, and CPR goes on.
    pub critical: bool,
    /// Restart a non-critical node when it dies (default true for them; a critical node is
    /// never restarted: losing it stops the set).
    pub restart: bool,
    /// How long to wait for it to exit after SIGINT before SIGKILL.
    pub stop_timeout: Duration,
    /// SCHED_FIFO priority (1..=99) for the whole process, all its threads included; 0 keeps
    /// the normal scheduler. Refused (no CAP_SYS_NICE) → a warning, and the node runs anyway.
    pub realtime_priority: u8,
    /// A managed node (`lifecycle: /ns/name`, its fully qualified name): once up, the
    /// launcher takes it through configure and activate (the set stops if either fails), and
    /// deactivates it before its stop signal.
    pub lifecycle: Option<String>,
}

/// A parsed launch file.
#[derive(Debug, Clone, PartialEq)]
pub struct LaunchFile {
    pub nodes: Vec<NodeEntry>,
    /// Names in the order they are stopped; nodes not listed stop after these, last started first.
    pub stop_order: Vec<String>,
}

/// A launch-file error: one line naming the file, the entry and why.
#[derive(Debug, Clone, PartialEq)]
pub struct LaunchError {
    pub source: String,
    pub key: String,
    pub reason: String,
}

impl fmt::Display for LaunchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}: {}", self.source, self.key, self.reason)
    }
}

impl std::error::Error for LaunchError {}

/// Replaces `${name}` by its value; an unknown variable is an error.
pub fn substitute(text: &str, variables: &BTreeMap<String, String>) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = text;
    while let Some(start) = rest.find("${") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let end = after
            .find('}')
            .ok_or_else(|| format!("unclosed '${{' in '{text}'"))?;
        let name = &after[..end];
        let value = variables
            .get(name)
            .ok_or_else(|| format!("unknown variable '${{{name}}}'"))?;
        out.push_str(value);
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

fn seconds(value: &Yaml) -> Option<Duration> {
    let s = match value {
        Yaml::Real(r) => r.parse::<f64>().ok()?,
        Yaml::Integer(i) => *i as f64,
        _ => return None,
    };
    (s.is_finite() && s >= 0.0).then(|| Duration::from_secs_f64(s))
}

fn scalar(value: &Yaml) -> Option<String> {
    match value {
        Yaml::String(s) => Some(s.clone()),
        Yaml::Integer(i) => Some(i.to_string()),
        Yaml::Real(r) => Some(r.clone()),
        Yaml::Boolean(b) => Some(b.to_string()),
        _ => None,
    }
}

impl LaunchFile {
    /// Parses launch-file text, substituting `${variables}` in every string.
    pub fn parse(
        text: &str,
        source: &str,
        variables: &BTreeMap<String, String>,
    ) -> Result<LaunchFile, LaunchError> {
        let err = |key: &str, reason: String| LaunchError {
            source: source.to_string(),
            key: key.to_string(),
            reason,
        };
        let docs = YamlLoader::load_from_str(text).map_err(|e| err("yaml", e.to_string()))?;
        let root = docs
            .first()
            .ok_or_else(|| err("yaml", "empty file".into()))?;
        let sub = |key: &str, s: &str| substitute(s, variables).map_err(|r| err(key, r));
        let nodes_yaml = root["nodes"]
            .as_vec()
            .ok_or_else(|| err("nodes", "missing list of nodes".into()))?;
        let mut nodes = Vec::new();
        let mut disabled = Vec::new();
        for (i, entry) in nodes_yaml.iter().enumerate() {
            let key = format!("nodes[{i}]");
            let name = scalar(&entry["name"]).ok_or_else(|| err(&key, "missing 'name'".into()))?;
            let key = format!("nodes[{i}] ({name})");
            // `enabled: "${record}"`: the entry is skipped when the value is empty or false.
            match &entry["enabled"] {
                Yaml::BadValue => {}
                Yaml::Boolean(true) => {}
                Yaml::Boolean(false) => {
                    disabled.push(name);
                    continue;
                }
                Yaml::String(text) => {
                    let value = sub(&key, text)?;
                    if value.is_empty() || value == "false" {
                        disabled.push(name);
                        continue;
                    }
                }
                _ => return Err(err(&key, "enabled must be true, false or a string".into())),
            }
            let executable = scalar(&entry["executable"])
                .ok_or_else(|| err(&key, "missing 'executable'".into()))?;
            let args = match &entry["args"] {
                Yaml::BadValue | Yaml::Null => Vec::new(),
                Yaml::Array(items) => items
                    .iter()
                    .map(|a| {
                        scalar(a).ok_or_else(|| err(&key, "args must be strings or numbers".into()))
                    })
                    .map(|a| a.and_then(|a| sub(&key, &a)))
                    .collect::<Result<Vec<_>, _>>()?,
                _ => return Err(err(&key, "args must be a list".into())),
            };
            let ready_yaml = &entry["ready"];
            let ready = if let Some(text) = scalar(&ready_yaml["log"]) {
                Readiness::LogContains(sub(&key, &text)?)
            } else if let Some(path) = scalar(&ready_yaml["file"]) {
                Readiness::FileExists(sub(&key, &path)?)
            } else if matches!(ready_yaml, Yaml::BadValue | Yaml::Null) {
                Readiness::Started
            } else {
                return Err(err(
                    &key,
                    "ready must be {log: TEXT} or {file: PATH}".into(),
                ));
            };
            let ready_timeout = match &ready_yaml["timeout"] {
                Yaml::BadValue => Duration::from_secs(20),
                v => seconds(v)
                    .ok_or_else(|| err(&key, "ready.timeout must be seconds ≥ 0".into()))?,
            };
            let critical = match &entry["critical"] {
                Yaml::BadValue => true,
                Yaml::Boolean(b) => *b,
                _ => return Err(err(&key, "critical must be true or false".into())),
            };
            let restart = match &entry["restart"] {
                Yaml::BadValue => !critical,
                Yaml::Boolean(true) if critical => {
                    return Err(err(
                        &key,
                        "a critical node is not restarted (its death stops the set in the safe order); set critical: false for a node that may be restarted".into(),
                    ))
                }
                Yaml::Boolean(b) => *b,
                _ => return Err(err(&key, "restart must be true or false".into())),
            };
            let stop_timeout = match &entry["stop_timeout"] {
                Yaml::BadValue => Duration::from_secs(3),
                v => seconds(v)
                    .ok_or_else(|| err(&key, "stop_timeout must be seconds ≥ 0".into()))?,
            };
            let realtime_priority = match &entry["realtime_priority"] {
                Yaml::BadValue => 0,
                Yaml::Integer(p) if (0..=99).contains(p) => *p as u8,
                Yaml::String(text) => {
                    let value = sub(&key, text)?;
                    match value.trim().parse::<u8>() {
                        Ok(p) if p <= 99 => p,
                        _ => {
                            return Err(err(
                                &key,
                                format!("realtime_priority '{value}' must be 0..=99"),
                            ))
                        }
                    }
                }
                _ => return Err(err(&key, "realtime_priority must be 0..=99".into())),
            };
            let lifecycle = match &entry["lifecycle"] {
                Yaml::BadValue | Yaml::Null => None,
                Yaml::String(text) if text.starts_with('/') && text.len() > 1 => {
                    Some(sub(&key, text)?)
                }
                _ => {
                    return Err(err(
                        &key,
                        "lifecycle must be the node's fully qualified name (e.g. /cpr/cpr_dct0040_bridge)".into(),
                    ))
                }
            };
            if nodes.iter().any(|n: &NodeEntry| n.name == name) {
                return Err(err(&key, "duplicate node name".into()));
            }
            nodes.push(NodeEntry {
                name,
                executable: sub(&key, &executable)?,
                args,
                ready,
                ready_timeout,
                critical,
                restart,
                stop_timeout,
                realtime_priority,
                lifecycle,
            });
        }
        if nodes.is_empty() {
            return Err(err("nodes", "no nodes to launch".into()));
        }
        let stop_order = match &root["stop_order"] {
            Yaml::BadValue | Yaml::Null => Vec::new(),
            Yaml::Array(items) => items
                .iter()
                .map(|n| {
                    let n = scalar(n)
                        .ok_or_else(|| err("stop_order", "names must be strings".into()))?;
                    if nodes.iter().any(|e| e.name == n) || disabled.contains(&n) {
                        Ok(n)
                    } else {
                        Err(err("stop_order", format!("unknown node '{n}'")))
                    }
                })
                .collect::<Result<Vec<_>, _>>()?
                .into_iter()
                .filter(|n| !disabled.contains(n))
                .collect(),
            _ => return Err(err("stop_order", "must be a list of node names".into())),
        };
        Ok(LaunchFile { nodes, stop_order })
    }

    /// Node names in stopping order: `stop_order` first, then the rest, last started first.
    pub fn stopping_sequence(&self) -> Vec<String> {
        let mut order = self.stop_order.clone();
        for node in self.nodes.iter().rev() {
            if !order.contains(&node.name) {
                order.push(node.name.clone());
            }
        }
        order
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_can_be_enabled_by_a_variable() {
        let text = r#"
nodes:
  - name: recorder
    executable: cpr-recorder
    enabled: "${record}"
    args: [--ros-args, -p, "output:=${record}"]
  - name: sim
    executable: dct0040-sim
stop_order: [sim, recorder]
"#;
        let mut v = vars();
        v.insert("record".into(), String::new());
        let off = LaunchFile::parse(text, "t.yaml", &v).unwrap();
        assert_eq!(off.nodes.len(), 1);
        assert_eq!(off.stop_order, ["sim"]);
        v.insert("record".into(), "/tmp/bag".into());
        let on = LaunchFile::parse(text, "t.yaml", &v).unwrap();
        assert_eq!(on.nodes[0].args, ["--ros-args", "-p", "output:=/tmp/bag"]);
        assert_eq!(on.stop_order, ["sim", "recorder"]);
        let bad = text.replace("\"${record}\"", "[1]");
        assert!(LaunchFile::parse(&bad, "t.yaml", &v).is_err());
    }

    fn vars() -> BTreeMap<String, String> {
        BTreeMap::from([
            ("run_dir".to_string(), "/tmp/r".to_string()),
            ("mode".to_string(), "cpr".to_string()),
        ])
    }

    #[test]
    fn parses_nodes_readiness_and_stop_order() {
        let text = r#"
nodes:
  - name: sim
    executable: dct0040-sim
    args: [--link, "${run_dir}/link", --speed, 1]
    ready: {file: "${run_dir}/link", timeout: 5}
  - name: trajectory
    executable: cpr-trajectory
    args: [--mode, "${mode}"]
    ready: {log: " up"}
    realtime_priority: 20
  - name: recorder
    executable: cpr-recorder
    critical: false
  - name: viewer
    executable: viewer
    critical: false
    restart: false
    lifecycle: /cpr/viewer
stop_order: [trajectory]
"#;
        let f = LaunchFile::parse(text, "t.yaml", &vars()).unwrap();
        assert_eq!(f.nodes[3].lifecycle.as_deref(), Some("/cpr/viewer"));
        assert_eq!(f.nodes[0].lifecycle, None);
        let bad = text.replace("lifecycle: /cpr/viewer", "lifecycle: viewer");
        let e = LaunchFile::parse(&bad, "t.yaml", &vars()).unwrap_err();
        assert!(e.to_string().contains("lifecycle must be"), "{e}");
        assert_eq!(f.nodes[0].args, ["--link", "/tmp/r/link", "--speed", "1"]);
        assert_eq!(
            f.nodes[0].ready,
            Readiness::FileExists("/tmp/r/link".into())
        );
        assert_eq!(f.nodes[0].ready_timeout, Duration::from_secs(5));
        assert_eq!(f.nodes[1].ready, Readiness::LogContains(" up".into()));
        // Critical by default and never restarted; non-critical ones restart unless told not.
        assert!(f.nodes[0].critical && !f.nodes[0].restart);
        assert!(!f.nodes[2].critical && f.nodes[2].restart);
        assert!(!f.nodes[3].critical && !f.nodes[3].restart);
        assert_eq!(
            (f.nodes[0].realtime_priority, f.nodes[1].realtime_priority),
            (0, 20)
        );
        assert_eq!(
            f.stopping_sequence(),
            ["trajectory", "viewer", "recorder", "sim"]
        );
    }

    #[test]
    fn errors_name_the_file_entry_and_reason() {
        let cases = [
            ("nodes: []", "no nodes"),
            ("nodes:\n  - executable: x", "missing 'name'"),
            (
                "nodes:\n  - name: a\n    executable: x\n    args: [\"${nope}\"]",
                "unknown variable",
            ),
            (
                "nodes:\n  - name: a\n    executable: x\nstop_order: [b]",
                "unknown node 'b'",
            ),
            (
                "nodes:\n  - name: a\n    executable: x\n  - name: a\n    executable: y",
                "duplicate",
            ),
            ("nodes: [", "yaml"),
            (
                "nodes:\n  - name: a\n    executable: x\n    realtime_priority: 100",
                "realtime_priority",
            ),
            (
                "nodes:\n  - name: a\n    executable: x\n    restart: true",
                "a critical node is not restarted",
            ),
        ];
        for (text, expected) in cases {
            let e = LaunchFile::parse(text, "bad.yaml", &vars())
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("bad.yaml: ") && e.contains(expected),
                "{text}: {e}"
            );
        }
    }

    #[test]
    fn substitution() {
        assert_eq!(
            substitute("${run_dir}/x-${mode}", &vars()).unwrap(),
            "/tmp/r/x-cpr"
        );
        assert!(substitute("${run_dir", &vars()).is_err());
    }
}
