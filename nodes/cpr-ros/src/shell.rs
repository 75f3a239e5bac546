//! What every node binary does around its core, in one place: the command line and parameter
//! files, the typed parameters (declared from the core's parameter struct, served by the ROS 2
//! parameter services, run-time changes applied through the struct), the DDS context, the
//! node clock, the logger, /diagnostics, and the end: one line and exit 2 for bad input,
//! exit 1 after a failure, the DDS participant dropped cleanly either way.
//!
//! A shell's `main` is: start the shell, build the core from `shell.params`, run the select
//! loop (its inputs into the core, the core's outputs onto topics), and `finish`. The safe
//! stop on SIGINT/SIGTERM is the node's own branch of that loop ([`crate::shutdown_signal`]).

use crate::clock::NodeClock;
use crate::diagnostics::Diagnostics;
use crate::logging::Logger;
use crate::node::{NodeSpec, ParameterChange, RosNode, StartupError};
use crate::shutdown::exit_bad_input;
use cpr_params::{ParamValue, ParameterDeclaration, Parameters, UndeclaredPolicy};
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// A running node with its typed parameters `P`.
pub struct NodeShell<P: Parameters> {
    pub node: RosNode,
    /// The node's parameters as they are now (run-time changes applied).
    pub params: P,
    pub log: Logger,
    pub diagnostics: Diagnostics,
    pub clock: NodeClock,
    /// Run-time parameter changes accepted by the parameter services; pass each to
    /// [`NodeShell::apply`].
    pub changes: mpsc::UnboundedReceiver<ParameterChange>,
    program: &'static str,
}

impl<P: Parameters> NodeShell<P> {
    /// Starts node `name` (namespace `/cpr`) from the process's command line, with the
    /// parameters of `P` and the `extra` declarations (e.g. the robot model's). Bad input
    /// (arguments, files, values, environment): one line naming it, exit 2.
    pub fn start(
        program: &'static str,
        name: &'static str,
        extra: Vec<ParameterDeclaration>,
    ) -> Self {
        let argv: Vec<String> = std::env::args().collect();
        Self::start_with(program, name, extra, &argv)
    }

    /// As [`NodeShell::start`] with explicit arguments (argv[0] first).
    pub fn start_with(
        program: &'static str,
        name: &'static str,
        extra: Vec<ParameterDeclaration>,
        argv: &[String],
    ) -> Self {
        let environment =
            crate::DdsEnvironment::from_process().unwrap_or_else(|e| exit_bad_input(program, e));
        Self::start_from(program, name, extra, |spec| {
            RosNode::start_with(spec, argv, environment)
        })
    }

    /// As [`NodeShell::start_with`], the node in the process and DDS participant of `beside`
    /// ([`RosNode::start_beside`]): two nodes of one process, as a component container.
    pub fn start_beside(
        program: &'static str,
        name: &'static str,
        extra: Vec<ParameterDeclaration>,
        argv: &[String],
        beside: &RosNode,
    ) -> Self {
        Self::start_from(program, name, extra, |spec| beside.start_beside(spec, argv))
    }

    fn start_from(
        program: &'static str,
        name: &'static str,
        extra: Vec<ParameterDeclaration>,
        start: impl FnOnce(NodeSpec) -> Result<RosNode, crate::node::StartupError>,
    ) -> Self {
        let mut parameters = P::declarations();
        parameters.extend(extra);
        let spec = NodeSpec {
            default_name: name,
            default_namespace: "/cpr",
            parameters,
            undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
        };
        let mut node = start(spec).unwrap_or_else(|e| exit_bad_input(program, e));
        let params = P::from_lookup(&|n| node.parameter(n));
        let params = match params {
            Ok(p) => p,
            Err(e) => {
                node.shutdown();
                exit_bad_input(program, e)
            }
        };
        let diagnostics = match Diagnostics::new(&mut node) {
            Ok(d) => d,
            Err(e) => {
                node.shutdown();
                exit_bad_input(program, e)
            }
        };
        let changes = node
            .take_parameter_changes()
            .unwrap_or_else(|| mpsc::unbounded_channel().1);
        NodeShell {
            log: node.logger(),
            clock: node.clock(),
            node,
            params,
            diagnostics,
            program,
            changes,
        }
    }

    /// A declared parameter as a double (the `extra` ones, e.g. `geometry.*`).
    pub fn value_f64(&self, name: &str) -> Option<f64> {
        self.node.parameter_f64(name)
    }

    /// Bad configuration found after start (e.g. an impossible geometry): the DDS participant
    /// is dropped, one line, exit 2.
    pub fn bad_input(self, error: impl std::fmt::Display) -> ! {
        let program = self.program;
        self.node.shutdown();
        exit_bad_input(program, error)
    }

    /// Applies an accepted run-time change (`ros2 param set`) to [`NodeShell::params`]; true
    /// when it is one of `P`'s (then pass the new parameters to the core).
    pub fn apply(&mut self, change: &ParameterChange) -> bool {
        match self.params.apply(&change.name, &change.value) {
            Ok(applied) => applied,
            Err(e) => {
                self.log.warn(&format!("parameter {}: {e}", change.name));
                false
            }
        }
    }

    /// Logs `change` as applied.
    pub fn log_change(&self, change: &ParameterChange, effect: &str) {
        self.log.info(&format!(
            "parameter {} = {}{effect}",
            change.name, change.value
        ));
    }

    /// Ends the process: after `result` (an error is logged, exit 1), the DDS participant
    /// dropped so the others see it leave.
    pub fn finish(self, result: Result<(), StartupError>) -> ! {
        let code = match result {
            Ok(()) => 0,
            Err(e) => {
                self.log.error(&e.to_string());
                1
            }
        };
        self.node.shutdown();
        std::process::exit(code)
    }
}

/// Logs a kind of event at most once per period, counting the ones in between, so a flood
/// (a fault that flaps, bad input at 1 kHz) cannot become a flood of log lines.
#[derive(Debug, Default)]
pub struct RateLimitedLog {
    last: Option<Instant>,
    suppressed: u64,
}

impl RateLimitedLog {
    /// Once a second.
    pub const PERIOD: Duration = Duration::from_secs(1);

    /// Logs `text` at ERROR unless one was logged within the period.
    pub fn error(&mut self, log: &Logger, text: &str) {
        if let Some(line) = self.admit(Instant::now(), text) {
            log.error(&line);
        }
    }

    /// Logs `text` at WARN unless one was logged within the period.
    pub fn warn(&mut self, log: &Logger, text: &str) {
        if let Some(line) = self.admit(Instant::now(), text) {
            log.warn(&line);
        }
    }

    /// The line to log at `now`, or None (suppressed and counted).
    pub fn admit(&mut self, now: Instant, text: &str) -> Option<String> {
        if self
            .last
            .is_some_and(|t| now.duration_since(t) < Self::PERIOD)
        {
            self.suppressed += 1;
            return None;
        }
        let line = if self.suppressed > 0 {
            format!("{text} (and {} more in the last second)", self.suppressed)
        } else {
            text.to_string()
        };
        self.last = Some(now);
        self.suppressed = 0;
        Some(line)
    }
}

/// A parameter value as text for log lines.
pub fn value_text(value: &ParamValue) -> String {
    value.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flood_is_logged_once_a_second_with_the_count() {
        let mut gate = RateLimitedLog::default();
        let t0 = Instant::now();
        assert_eq!(gate.admit(t0, "fault").as_deref(), Some("fault"));
        for k in 1..=9 {
            assert!(gate
                .admit(t0 + Duration::from_millis(100 * k), "fault")
                .is_none());
        }
        let line = gate.admit(t0 + Duration::from_millis(1000), "fault");
        assert_eq!(
            line.as_deref(),
            Some("fault (and 9 more in the last second)")
        );
    }
}
