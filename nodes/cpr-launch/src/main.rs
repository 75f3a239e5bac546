//! `cpr-launch`: starts the node set of a launch file in order, waits until each is up,
//! prefixes every line a node prints with its name, shows a live status line, and stops the
//! set in a safe order (trajectory, controller to zero torque, IK, bridge, simulator) on
//! Ctrl-C, SIGTERM, at `--duration`, or when a node critical to the loop dies; a node that is
//! not (`critical: false`: the recorder) is restarted with backoff while CPR goes on.
//!
//! `cpr-launch sim [--mode cpr|paper-trajectory|idle] [--duration S] [--record DIR [--foxglove PORT]]
//! [--params F] [--controller separate|composed] [--speed X] [--use-sim-time]` runs launch-scripts/sim.yaml (built in) on the
//! simulated DCT0040; `cpr-launch FILE [--duration S] [--record DIR [--foxglove PORT]]
//! [--controller separate|composed] [--speed X] [--use-sim-time]` runs any launch file (`${record}` is DIR,
//! `${foxglove_port}` PORT or 0: the recorder's live view for Foxglove).
//!
//! `--speed X` (the simulator's) and `--use-sim-time` set `${speed}` and `${use_sim_time}`
//! (`true` for sim time, implied by a speed other than 1): the simulator publishes /clock and
//! every node follows it.
//!
//! `--controller` (default `separate`) sets `${controller}` (the bridge's `controller`
//! parameter) and `${controller_process}` (`true` for separate, empty for composed: the
//! launch files start `cpr-controller` only then). Composed: the controller runs in the
//! bridge's serial thread and serves `/cpr/cpr_controller` from the bridge process
//! (nodes/cpr-dct0040-bridge/src/composed.rs).

mod launch_file;
mod lifecycle;
mod restart;
mod supervisor;

use clap::{Parser, Subcommand};
use cpr_params::cli::{usage_error_line, EXIT_BAD_INPUT};
use launch_file::LaunchFile;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

const PROGRAM: &str = "cpr-launch";
/// The launch file of `cpr-launch sim`.
const SIM_LAUNCH: &str = include_str!("../../../launch-scripts/sim.yaml");
/// The parameters `cpr-launch sim` uses when no `--params` is given.
const SIM_PARAMS: &str = include_str!("../../../params/sim.yaml");

#[derive(Parser, Debug)]
#[command(
    name = "cpr-launch",
    version,
    about = "Start, watch and stop the CPR robot node set"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The whole stack on the simulated DCT0040 (dct0040-sim, bridge, IK, controller, trajectory).
    Sim {
        /// cpr: find the chest, lock the start, compress; paper-trajectory: eq 33; idle: wait.
        #[arg(long, default_value = "cpr", value_parser = ["cpr", "paper-trajectory", "idle"])]
        mode: String,
        /// Stop safely after this many seconds and exit 0.
        #[arg(long, value_name = "S", value_parser = parse_duration)]
        duration: Option<Duration>,
        /// Record every topic to a rosbag2 MCAP bag in DIR.
        #[arg(long, value_name = "DIR")]
        record: Option<PathBuf>,
        /// With --record: the recorder also serves what it records live to Foxglove
        /// (WebSocket, ws://127.0.0.1:PORT).
        #[arg(long, value_name = "PORT", value_parser = clap::value_parser!(u16).range(1..))]
        foxglove: Option<u16>,
        /// ROS 2 parameter file for every node (default: params/sim.yaml, built in).
        #[arg(long, value_name = "F")]
        params: Option<PathBuf>,
        /// Where the controller runs: separate (the cpr-controller process) or composed (in
        /// the bridge's serial thread, no DDS hop on the torque path).
        #[arg(long, default_value = "separate", value_parser = CONTROLLER_FORMS)]
        controller: String,
        /// Simulated seconds per wall second (dct0040-sim --speed); other than 1 implies
        /// --use-sim-time.
        #[arg(long, value_name = "X", default_value_t = 1.0, value_parser = parse_speed)]
        speed: f64,
        /// The simulator publishes /clock and every node runs with use_sim_time:=true: node
        /// time and stamps (the bag's too) are the simulation's.
        #[arg(long)]
        use_sim_time: bool,
    },
    /// Any launch file (YAML, see launch-scripts/README.md).
    #[command(external_subcommand)]
    File(Vec<String>),
}

/// The variables every launch file may use, with their values when no option sets them.
/// `${record}` is empty unless `--record DIR` is given (it enables the recorder entry).
fn default_variables(run_dir: &str) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("run_dir".to_string(), run_dir.to_string()),
        ("record".to_string(), String::new()),
        ("foxglove_port".to_string(), "0".to_string()),
        ("speed".to_string(), "1".to_string()),
        ("use_sim_time".to_string(), "false".to_string()),
    ])
}

/// `${speed}` and `${use_sim_time}` from `--speed` and `--use-sim-time`: a speed other than 1
/// is simulated time (the nodes must follow the simulator's /clock); sim time once set stays.
fn sim_time_variables(
    variables: &mut BTreeMap<String, String>,
    speed: Option<f64>,
    use_sim_time: bool,
) {
    if let Some(x) = speed {
        variables.insert("speed".into(), format!("{x:?}"));
    }
    if use_sim_time || speed.is_some_and(|x| x != 1.0) {
        variables.insert("use_sim_time".into(), "true".into());
    }
}

/// The values of `--controller`.
const CONTROLLER_FORMS: [&str; 2] = ["separate", "composed"];

/// `${controller}` and `${controller_process}` of a controller form.
fn controller_variables(variables: &mut BTreeMap<String, String>, form: &str) {
    variables.insert("controller".into(), form.to_string());
    let process = if form == "separate" { "true" } else { "" };
    variables.insert("controller_process".into(), process.into());
}

fn parse_speed(text: &str) -> Result<f64, String> {
    let x: f64 = text
        .parse()
        .map_err(|_| format!("'{text}' is not a number"))?;
    if x.is_finite() && x > 0.0 && x <= 1000.0 {
        Ok(x)
    } else {
        Err(format!("'{text}': must be > 0 and <= 1000"))
    }
}

fn parse_duration(text: &str) -> Result<Duration, String> {
    let s: f64 = text
        .parse()
        .map_err(|_| format!("'{text}' is not a number of seconds"))?;
    if s.is_finite() && s > 0.0 {
        Ok(Duration::from_secs_f64(s))
    } else {
        Err(format!("'{text}': must be > 0 seconds"))
    }
}

fn bad_input(message: impl std::fmt::Display) -> ! {
    eprintln!("{PROGRAM}: {message}");
    std::process::exit(i32::from(EXIT_BAD_INPUT))
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return;
            }
            bad_input(format!(
                "{} (see cpr-launch --help)",
                usage_error_line(&e.to_string())
            ))
        }
    };
    let run_dir = std::env::temp_dir().join(format!("cpr-launch-{}", std::process::id()));
    if let Err(e) = std::fs::create_dir_all(&run_dir) {
        bad_input(format!("cannot create {}: {e}", run_dir.display()));
    }
    let mut variables = default_variables(&run_dir.display().to_string());
    let (text, source, duration, params_path) = match cli.command {
        Command::Sim {
            mode,
            duration,
            record,
            foxglove,
            params,
            controller,
            speed,
            use_sim_time,
        } => {
            controller_variables(&mut variables, &controller);
            sim_time_variables(&mut variables, Some(speed), use_sim_time);
            if let Some(port) = foxglove {
                if record.is_none() {
                    bad_input("--foxglove needs --record DIR (the recorder serves the live view)");
                }
                variables.insert("foxglove_port".into(), port.to_string());
            }
            if let Some(dir) = record {
                variables.insert("record".into(), record_dir(&dir));
            }
            let params_path = match params {
                Some(p) => {
                    if let Err(e) = cpr_params_check(&p) {
                        bad_input(e);
                    }
                    p
                }
                None => {
                    let p = run_dir.join("sim.yaml");
                    if let Err(e) = std::fs::write(&p, SIM_PARAMS) {
                        bad_input(format!("cannot write {}: {e}", p.display()));
                    }
                    p
                }
            };
            // The run modes are cpr_cores::presets' (shared with cpr-sim).
            let preset = cpr_cores::presets::sim_mode(&mode)
                .unwrap_or_else(|| bad_input(format!("--mode {mode}: unknown")));
            let trajectory_mode = preset
                .trajectory_mode
                .unwrap_or_else(|| compression_mode(&params_path));
            let auto_start = if preset.auto_start { "true" } else { "false" };
            let (kp, kd) = (
                format!("{:?}", preset.gains.0),
                format!("{:?}", preset.gains.1),
            );
            let chest_height = preset
                .chest_height
                .map_or_else(|| "off".to_string(), |z| format!("{z:?}"));
            variables.insert("chest_height".into(), chest_height);
            variables.insert("kp".into(), kp);
            variables.insert("kd".into(), kd);
            variables.insert("mode".into(), mode.clone());
            variables.insert("trajectory_mode".into(), trajectory_mode.into());
            variables.insert("auto_start".into(), auto_start.into());
            variables.insert("params".into(), params_path.display().to_string());
            (
                SIM_LAUNCH.to_string(),
                "launch-scripts/sim.yaml".to_string(),
                duration,
                Some(params_path),
            )
        }
        Command::File(args) => {
            let mut iter = args.into_iter();
            let file = iter.next().unwrap_or_default();
            let mut duration = None;
            controller_variables(&mut variables, "separate");
            while let Some(arg) = iter.next() {
                match arg.as_str() {
                    "--controller" => {
                        let value = iter
                            .next()
                            .unwrap_or_else(|| bad_input("--controller needs a value"));
                        if !CONTROLLER_FORMS.contains(&value.as_str()) {
                            bad_input(format!(
                                "--controller {value}: not one of separate, composed"
                            ));
                        }
                        controller_variables(&mut variables, &value);
                    }
                    "--duration" => {
                        let value = iter
                            .next()
                            .unwrap_or_else(|| bad_input("--duration needs a value"));
                        duration = Some(
                            parse_duration(&value)
                                .unwrap_or_else(|e| bad_input(format!("--duration {e}"))),
                        );
                    }
                    "--speed" => {
                        let value = iter
                            .next()
                            .unwrap_or_else(|| bad_input("--speed needs a value"));
                        let speed = parse_speed(&value)
                            .unwrap_or_else(|e| bad_input(format!("--speed {e}")));
                        sim_time_variables(&mut variables, Some(speed), false);
                    }
                    "--use-sim-time" => sim_time_variables(&mut variables, None, true),
                    "--record" => {
                        let value = iter
                            .next()
                            .unwrap_or_else(|| bad_input("--record needs a directory"));
                        variables.insert("record".into(), record_dir(&PathBuf::from(value)));
                    }
                    "--foxglove" => {
                        let value = iter
                            .next()
                            .unwrap_or_else(|| bad_input("--foxglove needs a port"));
                        match value.parse::<u16>() {
                            Ok(port) if port > 0 => {
                                variables.insert("foxglove_port".into(), port.to_string());
                            }
                            _ => bad_input(format!("--foxglove {value}: not a TCP port (1-65535)")),
                        }
                    }
                    other => bad_input(format!(
                        "unexpected argument '{other}' after the launch file"
                    )),
                }
            }
            if variables["foxglove_port"] != "0" && variables["record"].is_empty() {
                bad_input("--foxglove needs --record DIR (the recorder serves the live view)");
            }
            let text = std::fs::read_to_string(&file)
                .unwrap_or_else(|e| bad_input(format!("{file}: {e}")));
            let dir = PathBuf::from(&file)
                .parent()
                .map(PathBuf::from)
                .unwrap_or_default();
            variables.insert("launch_dir".into(), dir.display().to_string());
            (text, file, duration, None)
        }
    };
    let launch = LaunchFile::parse(&text, &source, &variables).unwrap_or_else(|e| bad_input(e));
    let code = supervisor::run(launch, duration, params_path);
    let _ = std::fs::remove_dir_all(&run_dir);
    std::process::exit(code);
}

/// The bag directory of `--record DIR`, absolute; refused (exit 2) if it exists and is not
/// empty, since the recorder would refuse it only after the stack had started.
fn record_dir(dir: &std::path::Path) -> String {
    if let Ok(mut entries) = std::fs::read_dir(dir) {
        if entries.next().is_some() {
            bad_input(format!(
                "--record {}: the directory exists and is not empty",
                dir.display()
            ));
        }
    } else if dir.exists() {
        bad_input(format!("--record {}: not a directory", dir.display()));
    }
    std::path::absolute(dir)
        .unwrap_or_else(|e| bad_input(format!("--record {}: {e}", dir.display())))
        .display()
        .to_string()
}

/// The compression mode (`continuous`, `30:2`, `15:2`) the params file gives the trajectory
/// node, `continuous` when it gives none.
fn compression_mode(params: &std::path::Path) -> &'static str {
    let mode = cpr_params::ParameterFile::load(params).ok().and_then(|f| {
        f.parameters_for("/cpr/cpr_trajectory")
            .get("mode")
            .and_then(|v| v.as_str().map(str::to_owned))
    });
    cpr_cores::presets::compression_mode_of(mode.as_deref())
}

/// A params file must exist and parse before anything starts.
fn cpr_params_check(path: &std::path::Path) -> Result<(), String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("--params {}: {e}", path.display()))?;
    yaml_rust2::YamlLoader::load_from_str(&text)
        .map_err(|e| format!("--params {}: {e}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// launch-scripts/sim.yaml as `cpr-launch sim --controller FORM` reads it.
    fn sim_launch(form: &str) -> LaunchFile {
        sim_launch_with(form, &[])
    }

    fn sim_launch_with(form: &str, more: &[(&str, &str)]) -> LaunchFile {
        let mut variables = default_variables("/tmp/run");
        let sim: BTreeMap<String, String> = [
            ("params", "/tmp/run/sim.yaml"),
            ("trajectory_mode", "continuous"),
            ("auto_start", "true"),
            ("kp", "10000.0"),
            ("kd", "200.0"),
            ("chest_height", "-0.128"),
            ("mode", "cpr"),
        ]
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .into();
        variables.extend(sim);
        variables.extend(more.iter().map(|(k, v)| (k.to_string(), v.to_string())));
        controller_variables(&mut variables, form);
        LaunchFile::parse(SIM_LAUNCH, "launch-scripts/sim.yaml", &variables).unwrap()
    }

    #[test]
    fn the_composed_form_starts_no_controller_process_and_tells_the_bridge() {
        let separate = sim_launch("separate");
        let composed = sim_launch("composed");
        let names = |l: &LaunchFile| l.nodes.iter().map(|n| n.name.clone()).collect::<Vec<_>>();
        assert!(names(&separate).contains(&"controller".to_string()));
        assert!(!names(&composed).contains(&"controller".to_string()));
        let bridge = |l: &LaunchFile| {
            l.nodes
                .iter()
                .find(|n| n.name == "bridge")
                .map(|n| n.args.clone())
                .unwrap()
        };
        assert!(bridge(&composed).contains(&"controller:=composed".to_string()));
        assert!(bridge(&separate).contains(&"controller:=separate".to_string()));
        // The controller's gains reach the composed controller with its node prefix.
        assert!(bridge(&composed).contains(&"cpr_controller:kp:=10000.0".to_string()));
        assert!(!composed.stop_order.contains(&"controller".to_string()));
    }

    #[test]
    fn sim_time_reaches_every_node_and_the_simulator_publishes_clock() {
        for (value, speed) in [("true", "0.5"), ("false", "1")] {
            for form in CONTROLLER_FORMS {
                let launch = sim_launch_with(form, &[("use_sim_time", value), ("speed", speed)]);
                for node in &launch.nodes {
                    if node.name == "dct0040-sim" {
                        let at = |flag: &str| {
                            node.args
                                .iter()
                                .position(|a| a == flag)
                                .map(|i| &node.args[i + 1])
                        };
                        assert_eq!(at("--clock").map(String::as_str), Some(value));
                        assert_eq!(at("--speed").map(String::as_str), Some(speed));
                    } else {
                        let want = format!("use_sim_time:={value}");
                        assert!(node.args.contains(&want), "{}: {:?}", node.name, node.args);
                    }
                }
                // The composed controller is a node of its own in the bridge's process.
                let bridge = launch.nodes.iter().find(|n| n.name == "bridge").unwrap();
                let composed = format!("cpr_controller:use_sim_time:={value}");
                assert!(bridge.args.contains(&composed), "{:?}", bridge.args);
            }
        }
    }

    #[test]
    fn a_speed_other_than_one_is_simulated_time() {
        let run = |speed: Option<f64>, flag: bool| {
            let mut v = default_variables("/tmp/run");
            sim_time_variables(&mut v, speed, flag);
            (v["speed"].clone(), v["use_sim_time"].clone())
        };
        assert_eq!(run(Some(1.0), false), ("1.0".into(), "false".into()));
        assert_eq!(run(Some(0.5), false), ("0.5".into(), "true".into()));
        assert_eq!(run(Some(1.0), true), ("1.0".into(), "true".into()));
        assert_eq!(run(None, true), ("1".into(), "true".into()));
        assert_eq!(run(None, false), ("1".into(), "false".into()));
    }

    #[test]
    fn the_bridge_is_started_managed_and_driven_by_the_launcher() {
        for form in ["separate", "composed"] {
            let launch = sim_launch(form);
            let bridge = launch.nodes.iter().find(|n| n.name == "bridge").unwrap();
            assert!(bridge.args.contains(&"managed:=true".to_string()));
            assert_eq!(bridge.lifecycle.as_deref(), Some("/cpr/cpr_dct0040_bridge"));
            // The only managed node.
            assert_eq!(
                launch
                    .nodes
                    .iter()
                    .filter(|n| n.lifecycle.is_some())
                    .count(),
                1
            );
        }
    }
}
