//! What a lock-step run is: the mode, how long, the parameter file, the faults, the seed, the
//! transport delays. Bad input: one line naming it (the command exits 2).

use cpr_cores::bridge::config::ControllerForm;
use cpr_cores::presets::{sim_mode, SimMode};
use dct0040_sim::chest::{population, ChestModel};
use dct0040_sim::faults::{parse_duration, LineFaults};
use dct0040_sim::Mismatch;
use std::path::PathBuf;

/// The parameter file `cpr-launch sim` uses too (built in).
pub const SIM_PARAMS: &str = include_str!("../../../params/sim.yaml");

/// A node whose outputs can be stopped (as kill -9 stops a process).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Node {
    Bridge,
    Controller,
    Ik,
    Trajectory,
    Supervisor,
}

impl Node {
    pub const ALL: [Node; 5] = [
        Node::Bridge,
        Node::Controller,
        Node::Ik,
        Node::Trajectory,
        Node::Supervisor,
    ];

    /// `bridge`, `controller`, `ik`, `trajectory`, `supervisor`.
    pub fn label(self) -> &'static str {
        match self {
            Node::Bridge => "bridge",
            Node::Controller => "controller",
            Node::Ik => "ik",
            Node::Trajectory => "trajectory",
            Node::Supervisor => "supervisor",
        }
    }

    /// The ROS node name.
    pub fn node_name(self) -> &'static str {
        match self {
            Node::Bridge => "cpr_dct0040_bridge",
            Node::Controller => "cpr_controller",
            Node::Ik => "cpr_ik",
            Node::Trajectory => "cpr_trajectory",
            Node::Supervisor => "cpr_supervisor",
        }
    }

    pub fn parse(label: &str) -> Option<Node> {
        Node::ALL.into_iter().find(|n| n.label() == label)
    }
}

/// A scripted event of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScriptedEvent {
    /// An outside node publishes /cpr/estop true (reliable, transient local).
    Estop { at: f64 },
    /// The same outside node publishes false.
    EstopRelease { at: f64 },
    /// The node's outputs stop for good (it died).
    Kill { node: Node, at: f64 },
    /// An operator calls the supervisor's `~/reset` (and, accepted, its re-arm chain).
    Reset { at: f64 },
    /// A line fault from then on (`KEY=VALUE` of the line's syntax), as `dct0040-sim`'s
    /// control socket applies `fault SPEC` at run time.
    Line {
        item: &'static str,
        value: f64,
        at: f64,
    },
}

impl ScriptedEvent {
    pub fn at(&self) -> f64 {
        match *self {
            ScriptedEvent::Estop { at }
            | ScriptedEvent::EstopRelease { at }
            | ScriptedEvent::Kill { at, .. }
            | ScriptedEvent::Reset { at }
            | ScriptedEvent::Line { at, .. } => at,
        }
    }
}

/// Faults: the serial line's (the syntax of `dct0040-sim --fault`: `drop=P`, `corrupt=P`,
/// `rx-drop=P`, `rx-corrupt=P`, `latency=DUR`, `stall=T`, `stall-for=DUR@T`,
/// `disconnect=DUR@T`) and the stack's: `estop@T`, `estop-release@T`, `kill=NODE@T` (NODE:
/// bridge, controller, ik, trajectory, supervisor), `reset@T`, and line faults from a time on:
/// `drop-from=P@T`, `corrupt-from=P@T`, `rx-drop-from=P@T`, `rx-corrupt-from=P@T`,
/// `latency-from=DUR@T`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults {
    pub line: LineFaults,
    pub events: Vec<ScriptedEvent>,
}

impl Faults {
    /// Adds the items of one spec (comma-separated).
    pub fn merge(&mut self, spec: &str) -> Result<(), String> {
        let mut line_items = Vec::new();
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let at = |text: &str| parse_duration(text).map_err(|e| format!("{item}: {e}"));
            if let Some(t) = item.strip_prefix("estop@") {
                self.events.push(ScriptedEvent::Estop { at: at(t)? });
            } else if let Some(t) = item.strip_prefix("estop-release@") {
                self.events.push(ScriptedEvent::EstopRelease { at: at(t)? });
            } else if let Some(t) = item.strip_prefix("reset@") {
                self.events.push(ScriptedEvent::Reset { at: at(t)? });
            } else if let Some((key, rest)) =
                ["drop", "corrupt", "rx-drop", "rx-corrupt", "latency"]
                    .iter()
                    .find_map(|k| item.strip_prefix(&format!("{k}-from=")).map(|r| (*k, r)))
            {
                let (value, t) = rest
                    .split_once('@')
                    .ok_or_else(|| format!("{item}: expected {key}-from=VALUE@T"))?;
                let value = if key == "latency" {
                    parse_duration(value).map_err(|e| format!("{item}: {e}"))?
                } else {
                    match value.parse::<f64>() {
                        Ok(p) if (0.0..=1.0).contains(&p) => p,
                        _ => return Err(format!("{item}: {value} is not a fraction in 0..=1")),
                    }
                };
                self.events.push(ScriptedEvent::Line {
                    item: key,
                    value,
                    at: at(t)?,
                });
            } else if let Some(rest) = item.strip_prefix("kill=") {
                let (label, t) = rest
                    .split_once('@')
                    .ok_or_else(|| format!("{item}: expected kill=NODE@T"))?;
                let node = Node::parse(label).ok_or_else(|| {
                    format!("{item}: unknown node '{label}' (bridge, controller, ik, trajectory, supervisor)")
                })?;
                self.events.push(ScriptedEvent::Kill { node, at: at(t)? });
            } else {
                line_items.push(item);
            }
        }
        if !line_items.is_empty() {
            self.line.merge(&line_items.join(","), 0.0)?;
        }
        self.events.sort_by(|a, b| a.at().total_cmp(&b.at()));
        Ok(())
    }
}

/// One run.
#[derive(Debug, Clone)]
pub struct SimOptions {
    pub mode: SimMode,
    /// Simulated seconds.
    pub duration: f64,
    /// The bag directory; `None`: no bag.
    pub record: Option<PathBuf>,
    /// ROS 2 parameter YAML text and its name (default: params/sim.yaml, built in).
    pub params: (String, String),
    pub faults: Faults,
    pub seed: u64,
    /// One DDS hop (publish → take), s. The real stack's joint state → effort command loop
    /// (two hops) measures p50 ≈ 0.2 ms on this machine (README, Performance); 0.1 ms a hop
    /// makes the torque answering a state reach the bridge before its next cycle, as there.
    pub hop_delay: f64,
    /// The simulated chest: overrides the mode's (`Some(None)`: free motion).
    pub chest_height: Option<Option<f64>>,
    /// The chest's law; its contact height is the run's ([`SimOptions::chest`]).
    pub chest_model: ChestModel,
    /// Plant − model differences (`dct0040-sim --mismatch` syntax).
    pub mismatch: Mismatch,
    /// How often the bag gets a /clock message (Hz).
    pub clock_rate_hz: f64,
    /// Where the controller runs; `None`: the bridge's `controller` parameter.
    pub controller: Option<ControllerForm>,
}

impl SimOptions {
    /// A run of `mode` for `duration` simulated seconds with the built-in parameters.
    pub fn new(mode: &str, duration: f64) -> Result<SimOptions, String> {
        let mode = sim_mode(mode)
            .ok_or_else(|| format!("--mode {mode}: expected one of cpr, paper-trajectory, idle"))?;
        if !(duration.is_finite() && duration > 0.0 && duration <= 24.0 * 3600.0) {
            return Err(format!(
                "--duration {duration}: must be > 0 and at most 86400 s"
            ));
        }
        Ok(SimOptions {
            mode,
            duration,
            record: None,
            params: (
                SIM_PARAMS.to_string(),
                "params/sim.yaml (built in)".to_string(),
            ),
            faults: Faults::default(),
            seed: 0,
            hop_delay: 100e-6,
            chest_height: None,
            chest_model: ChestModel::tsitlik(0.0),
            mismatch: Mismatch::default(),
            clock_rate_hz: 100.0,
            controller: None,
        })
    }

    /// `--controller separate|composed`.
    pub fn with_controller(mut self, form: &str) -> Result<SimOptions, String> {
        self.controller = Some(
            ControllerForm::parse(form)
                .ok_or_else(|| format!("--controller {form}: expected separate or composed"))?,
        );
        Ok(self)
    }

    /// Reads the parameter file `path`.
    pub fn with_params_file(mut self, path: &std::path::Path) -> Result<SimOptions, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("--params {}: {e}", path.display()))?;
        self.params = (text, path.display().to_string());
        Ok(self)
    }

    /// Adds a fault spec.
    pub fn with_faults(mut self, spec: &str) -> Result<SimOptions, String> {
        self.faults
            .merge(spec)
            .map_err(|e| format!("--fault {spec}: {e}"))?;
        Ok(self)
    }

    /// Adds a mismatch spec.
    pub fn with_mismatch(mut self, spec: &str) -> Result<SimOptions, String> {
        self.mismatch
            .merge(spec)
            .map_err(|e| format!("--mismatch {spec}: {e}"))?;
        Ok(self)
    }

    /// The chest: a preset (`soft`, `average`, `stiff`, `softening`, `viscous`, each
    /// optionally `+mattress`; see `dct0040_sim::ChestModel::preset`) or `patient:K@SEED`,
    /// patient K (from 0) of `cpr-sim population --seed SEED`.
    pub fn with_chest(mut self, spec: &str) -> Result<SimOptions, String> {
        self.chest_model = chest_spec(spec).map_err(|e| format!("--chest {spec}: {e}"))?;
        Ok(self)
    }

    /// The plant behind the drive: `ideal` (the controller's model, with any `--mismatch`
    /// given) or `realistic` (`dct0040_sim::Mismatch::realistic`).
    pub fn with_plant(mut self, name: &str) -> Result<SimOptions, String> {
        self.mismatch = match name.trim() {
            "ideal" => Mismatch::default(),
            "realistic" => Mismatch::parse("realistic")?,
            other => return Err(format!("--plant {other}: expected ideal or realistic")),
        };
        Ok(self)
    }

    /// The chest model of this run with its contact height, or `None` for free motion.
    pub fn chest_at_height(&self) -> Option<ChestModel> {
        self.chest().map(|z| ChestModel {
            contact_height_m: z,
            ..self.chest_model
        })
    }

    /// The chest height of this run (m, cpr_base), or `None` for free motion.
    pub fn chest(&self) -> Option<f64> {
        self.chest_height.unwrap_or(self.mode.chest_height)
    }
}

/// Parses a chest spec (see [`SimOptions::with_chest`]); the contact height is left at 0.
pub fn chest_spec(spec: &str) -> Result<ChestModel, String> {
    let spec = spec.trim();
    match spec.strip_prefix("patient:") {
        None => ChestModel::preset(spec, 0.0),
        Some(rest) => {
            let parsed = rest
                .split_once('@')
                .and_then(|(k, seed)| Some((k.parse::<usize>().ok()?, seed.parse::<u64>().ok()?)));
            let (k, seed) =
                parsed.ok_or_else(|| "expected patient:K@SEED (e.g. patient:3@0)".to_string())?;
            if k >= 1_000_000 {
                return Err(format!("patient {k}: at most 999999"));
            }
            Ok(population(k + 1, seed, 0.0)[k])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_drawn_patient_is_the_population_s_patient_at_the_run_s_height() {
        let o = SimOptions::new("cpr", 1.0)
            .unwrap()
            .with_chest("patient:4@9")
            .unwrap();
        let c = o.chest_at_height().expect("cpr mode has a chest");
        assert_eq!(c.contact_height_m, o.mode.chest_height.unwrap());
        let p = population(5, 9, c.contact_height_m)[4];
        assert_eq!(c, p);
        let stiff = SimOptions::new("cpr", 1.0)
            .unwrap()
            .with_chest("stiff")
            .unwrap();
        assert_eq!(stiff.chest_model.linear_n_per_m, 84.3e2);
    }

    #[test]
    fn fault_specs_mix_line_and_stack_events() {
        let o = SimOptions::new("cpr", 10.0)
            .unwrap()
            .with_faults("kill=controller@5s,drop=0.01,estop@7s,disconnect=500ms@3s")
            .unwrap();
        assert_eq!(o.faults.line.tx_drop, 0.01);
        assert!(o.faults.line.disconnected(3.1).is_some());
        assert_eq!(
            o.faults.events,
            vec![
                ScriptedEvent::Kill {
                    node: Node::Controller,
                    at: 5.0
                },
                ScriptedEvent::Estop { at: 7.0 }
            ]
        );
        for bad in ["kill=nobody@1s", "kill=ik", "estop@soon", "drop=7"] {
            let e = SimOptions::new("cpr", 1.0)
                .unwrap()
                .with_faults(bad)
                .unwrap_err();
            assert!(e.starts_with(&format!("--fault {bad}: ")), "{e}");
        }
        assert!(SimOptions::new("dance", 1.0).is_err());
        for bad in ["squishy", "patient:x@1", "patient:3"] {
            let e = SimOptions::new("cpr", 1.0)
                .unwrap()
                .with_chest(bad)
                .unwrap_err();
            assert!(e.starts_with(&format!("--chest {bad}: ")), "{e}");
        }
        assert!(SimOptions::new("cpr", 0.0).is_err());
    }
}
