//! /diagnostics → one status per node and an overall one, as ROS's diagnostic_aggregator
//! does: a node's level is its worst component's, a component not heard from for
//! `stale_after` seconds is STALE, and the supervisor's own view (a lost topic, a trip) is
//! merged in. Nodes named non-critical (the recorder) are capped at WARN.

use std::collections::BTreeMap;

pub const OK: u8 = 0;
pub const WARN: u8 = 1;
pub const ERROR: u8 = 2;
pub const STALE: u8 = 3;

/// The node part of a status name `node: component` (diagnostic_updater's convention).
pub fn node_of(name: &str) -> &str {
    name.split_once(": ").map_or(name, |(node, _)| node)
}

/// Severity order for a node's level and message: ERROR above STALE above WARN above OK.
fn rank(level: u8) -> u8 {
    match level {
        OK => 0,
        WARN => 1,
        STALE => 2,
        _ => 3,
    }
}

/// Keeps the more severe of (level, message) and (l, m); the first one always.
fn consider(l: u8, m: String, level: &mut u8, message: &mut String) {
    if message.is_empty() || rank(l) > rank(*level) {
        *level = l;
        *message = m;
    }
}

pub fn level_name(level: u8) -> &'static str {
    match level {
        OK => "OK",
        WARN => "WARN",
        ERROR => "ERROR",
        _ => "STALE",
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Component {
    level: u8,
    message: String,
    received: f64,
}

/// One node's summary.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSummary {
    pub node: String,
    pub level: u8,
    pub message: String,
    /// (component, level) of each component heard from.
    pub components: Vec<(String, u8)>,
}

/// The aggregate: per node, and overall.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub overall: u8,
    pub overall_message: String,
    pub nodes: Vec<NodeSummary>,
}

/// The latest status of every component heard on /diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct Aggregator {
    pub stale_after: f64,
    pub non_critical: Vec<String>,
    /// Nodes listed even before anything was heard from them.
    pub expected: Vec<String>,
    components: BTreeMap<String, BTreeMap<String, Component>>,
}

impl Aggregator {
    pub fn new(stale_after: f64, expected: Vec<String>, non_critical: Vec<String>) -> Self {
        Aggregator {
            stale_after,
            non_critical,
            expected,
            components: BTreeMap::new(),
        }
    }

    /// One status of a /diagnostics array.
    pub fn update(&mut self, t: f64, name: &str, level: u8, message: &str) {
        let (node, component) = name.split_once(": ").unwrap_or((name, ""));
        self.components.entry(node.to_string()).or_default().insert(
            component.to_string(),
            Component {
                level: level.min(STALE),
                message: message.into(),
                received: t,
            },
        );
    }

    /// The summary at time t, with the supervisor's own findings per node
    /// (`extra`: node, level, message), e.g. a lost topic or the trip.
    pub fn summary(&self, t: f64, extra: &[(String, u8, String)]) -> Summary {
        let mut names: Vec<String> = self.expected.clone();
        for n in self.components.keys().chain(extra.iter().map(|e| &e.0)) {
            if !names.contains(n) {
                names.push(n.clone());
            }
        }
        let mut nodes = Vec::new();
        for node in names {
            let mut level = OK;
            let mut message = String::new();
            let mut components = Vec::new();
            match self.components.get(&node) {
                Some(map) => {
                    for (component, c) in map {
                        let stale = t - c.received > self.stale_after;
                        let l = if stale { STALE } else { c.level };
                        components.push((component.clone(), l));
                        let m = if stale {
                            format!("{component}: no report for {:.0} s", t - c.received)
                        } else {
                            format!("{component}: {}", c.message)
                        };
                        consider(l, m, &mut level, &mut message);
                    }
                }
                None => {
                    level = STALE;
                    message = "no diagnostics heard".into();
                }
            }
            for (n, l, m) in extra {
                if *n == node {
                    consider(*l, m.clone(), &mut level, &mut message);
                }
            }
            if self.non_critical.contains(&node) && level > WARN {
                level = WARN;
                message = format!("{message} (non-critical: does not stop compressions)");
            }
            nodes.push(NodeSummary {
                node,
                level,
                message,
                components,
            });
        }
        // Overall: the worst node; a STALE critical node counts as ERROR.
        let worst = nodes.iter().max_by_key(|n| rank(n.level)).cloned();
        let (overall, overall_message) = match worst {
            Some(n) if n.level > OK => (
                if n.level == WARN { WARN } else { ERROR },
                format!("{}: {}", n.node, n.message),
            ),
            Some(_) => (OK, "all nodes OK".into()),
            None => (STALE, "no nodes".into()),
        };
        Summary {
            overall,
            overall_message,
            nodes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_node_level_is_the_worst_component_and_overall_the_worst_node() {
        let mut a = Aggregator::new(
            5.0,
            vec!["cpr_controller".into(), "cpr_ik".into()],
            vec!["cpr_recorder".into()],
        );
        a.update(
            0.0,
            "cpr_dct0040_bridge: serial link",
            OK,
            "at 1000000 baud",
        );
        a.update(
            0.0,
            "cpr_dct0040_bridge: effort commands",
            WARN,
            "saturated",
        );
        a.update(0.0, "cpr_controller: control", OK, "tracking");
        a.update(0.0, "cpr_recorder: bag", ERROR, "disk full");
        let s = a.summary(1.0, &[]);
        let level = |n: &str| s.nodes.iter().find(|x| x.node == n).unwrap().level;
        assert_eq!(level("cpr_dct0040_bridge"), WARN);
        assert_eq!(level("cpr_controller"), OK);
        assert_eq!(level("cpr_recorder"), WARN, "capped");
        assert_eq!(level("cpr_ik"), STALE, "expected, never heard");
        assert_eq!(
            s.overall, ERROR,
            "a stale critical node is an error overall"
        );
        assert!(
            s.overall_message.starts_with("cpr_ik"),
            "{}",
            s.overall_message
        );
        let bridge = s
            .nodes
            .iter()
            .find(|x| x.node == "cpr_dct0040_bridge")
            .unwrap();
        assert_eq!(bridge.message, "effort commands: saturated");
        assert_eq!(bridge.components.len(), 2);

        // The supervisor's own finding (a lost topic) raises a node that still said OK.
        a.update(1.0, "cpr_ik: ik", OK, "ok");
        let s = a.summary(
            2.0,
            &[(
                "cpr_controller".into(),
                ERROR,
                "no /controller_state".into(),
            )],
        );
        let c = s.nodes.iter().find(|x| x.node == "cpr_controller").unwrap();
        assert_eq!(
            (c.level, c.message.as_str()),
            (ERROR, "no /controller_state")
        );
        // Components go stale.
        let s = a.summary(5.5, &[]);
        let c = s.nodes.iter().find(|x| x.node == "cpr_controller").unwrap();
        assert_eq!(c.level, STALE);
        assert_eq!(
            s.nodes.iter().find(|x| x.node == "cpr_ik").unwrap().level,
            OK
        );
    }

    #[test]
    fn all_ok_is_ok() {
        let mut a = Aggregator::new(5.0, vec![], vec![]);
        a.update(0.0, "cpr_ik: ik", OK, "ok");
        let s = a.summary(0.5, &[]);
        assert_eq!(
            (s.overall, s.overall_message.as_str()),
            (OK, "all nodes OK")
        );
        assert_eq!(node_of("cpr_ik: ik"), "cpr_ik");
        assert_eq!(node_of("plain"), "plain");
    }
}
