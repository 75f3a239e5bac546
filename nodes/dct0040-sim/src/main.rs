//! `dct0040-sim`: the simulated DCT0040 with the robot behind it, on a pseudo-terminal.
//!
//! Bad arguments: one line on stderr naming the argument and why, exit code 2.

use clap::Parser;
use cpr_model::params::PARAMETER_NAMES;
use cpr_model::{RobotModel, RobotParams};
use cpr_params::cli::{usage_error_line, EXIT_BAD_INPUT};
use cpr_params::ParameterFile;
use dct0040_sim::faults::LineFaults;
use dct0040_sim::server::{Server, ServerConfig};
use dct0040_sim::{ChestModel, Device, DriveConfig, LockingMode, Mismatch, Plant, PlantConfig};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;

/// Node name whose parameters are read from --params.
const NODE_NAME: &str = "/dct0040_sim";

#[derive(Parser, Debug)]
#[command(
    name = "dct0040-sim",
    version,
    about = "Simulated DynaCity DCT0040 motion controller with the 3-PUU CPR robot behind it, on a pseudo-terminal"
)]
struct Cli {
    /// Symlink to create, pointing at the pty slave (the bridge's `port`).
    #[arg(long, value_name = "PATH")]
    link: PathBuf,
    /// ROS 2 parameter YAML (node /dct0040_sim; geometry.*, dynamics.*, drive.*). Default: the prototype.
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// Baud rate of the modelled line.
    #[arg(long, value_name = "B", default_value_t = 1_000_000)]
    baud: u32,
    /// Parity: none (8N1, 10 bits/byte), even or odd (8E1/8O1, 11 bits/byte).
    #[arg(long, value_name = "P", default_value = "none")]
    parity: String,
    /// RS485 address of the drive, 1..=247.
    #[arg(long, value_name = "A")]
    address: Option<u32>,
    /// Simulated seconds per wall second.
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    speed: f64,
    /// Publish the simulated time on /clock (rosgraph_msgs/Clock, best effort, keep last 1 as rclcpp's ClockQoS) for nodes with use_sim_time; a DDS participant (node /dct0040_sim) in the ROS 2 environment of every node.
    #[arg(long, value_name = "BOOL", num_args = 0..=1, default_value_t = false, default_missing_value = "true", action = clap::ArgAction::Set)]
    clock: bool,
    /// How often /clock is published, per wall second (with --clock); nodes run on between two at its rate.
    #[arg(long, value_name = "HZ", default_value_t = 100.0)]
    clock_hz: f64,
    /// Fault injection, e.g. drop=0.01,corrupt=0.001,latency=2ms,stall-for=300ms@5s,disconnect=500ms@3s (repeatable).
    #[arg(long, value_name = "SPEC")]
    fault: Vec<String>,
    /// Seed of the fault injection.
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,
    /// Unix control socket (one-line commands: state, fault SPEC, disconnect DUR, estop on|off, chest Z|off, quit).
    #[arg(long, value_name = "PATH")]
    control: Option<PathBuf>,
    /// Human-chest contact height, m in cpr_base (e.g. -0.135), or `off`. Default: no chest.
    #[arg(long, value_name = "Z|off", allow_hyphen_values = true)]
    chest_height: Option<String>,
    /// The chest's law at that height: soft, average (Tsitlik's mean, the default), stiff, softening, viscous; each optionally +mattress.
    #[arg(long, value_name = "PRESET", default_value = "average")]
    chest: String,
    /// Plant − model mismatch: platform_mass=F,nut_mass=F,leg_mass=F (factors), payload_kg=KG, viscous_friction=N·m·s/rad, coulomb_friction=N·m, stiction=N·m, stribeck_speed=rad/s, current_lag_s=S, torque_ripple=F, ripple_per_rev=N, or `realistic` (dct0040_sim::Mismatch::realistic).
    #[arg(long, value_name = "SPEC")]
    mismatch: Vec<String>,
    /// Self-locking model of the screws: hold (default), hold:DEADBAND_NM, power, off.
    #[arg(long, value_name = "MODE", default_value = "hold")]
    locking: String,
    /// Motor torque limit per axis, N·m (default: drive.torque_limit_nm or 1.0).
    #[arg(long, value_name = "NM")]
    torque_limit: Option<f64>,
    /// Encoder counts per screw revolution (default: drive.counts_per_rev or 16384).
    #[arg(long, value_name = "N")]
    counts_per_rev: Option<u32>,
    /// Drive response latency (turnaround), e.g. 20us.
    #[arg(long, value_name = "DUR", default_value = "20us")]
    turnaround: String,
    /// Spin (instead of sleeping) when a reply is due within this wall time, e.g. 100us;
    /// trades CPU for timing precision on a busy machine.
    #[arg(long, value_name = "DUR", default_value = "0us")]
    spin: String,
    /// Exit after this much simulated time, e.g. 10s (default: run until SIGINT/SIGTERM or `quit`).
    #[arg(long, value_name = "DUR")]
    duration: Option<String>,
}

fn fail(message: String) -> ExitCode {
    eprintln!("dct0040-sim: {message}");
    ExitCode::from(EXIT_BAD_INPUT)
}

struct Settings {
    params: RobotParams,
    torque_limit: Option<f64>,
    counts_per_rev: Option<u32>,
    address: Option<u32>,
}

fn load_params(path: &Option<PathBuf>) -> Result<Settings, String> {
    let Some(path) = path else {
        return Ok(Settings {
            params: RobotParams::prototype(),
            torque_limit: None,
            counts_per_rev: None,
            address: None,
        });
    };
    let file = ParameterFile::load(path).map_err(|e| format!("--params: {e}"))?;
    let values = file.parameters_for(NODE_NAME);
    let src = path.display();
    for name in PARAMETER_NAMES {
        if let Some(v) = values.get(name) {
            if v.as_f64().is_none() {
                return Err(format!("--params {src}: {name} = {v} is not a number"));
            }
        }
    }
    let params = RobotParams::from_lookup(|name| values.get(name).and_then(|v| v.as_f64()))
        .map_err(|e| format!("--params {src}: {e}"))?;
    let number = |name: &str| -> Result<Option<f64>, String> {
        match values.get(name) {
            None => Ok(None),
            Some(v) => v
                .as_f64()
                .map(Some)
                .ok_or_else(|| format!("--params {src}: {name} = {v} is not a number")),
        }
    };
    let integer = |name: &str| -> Result<Option<u32>, String> {
        match values.get(name) {
            None => Ok(None),
            Some(v) => match v.as_i64().map(u32::try_from) {
                Some(Ok(n)) => Ok(Some(n)),
                _ => Err(format!(
                    "--params {src}: {name} = {v} is not a positive integer"
                )),
            },
        }
    };
    Ok(Settings {
        params,
        torque_limit: number("drive.torque_limit_nm")?,
        counts_per_rev: integer("drive.counts_per_rev")?,
        address: integer("drive.address")?,
    })
}

fn build(cli: &Cli) -> Result<(Server, Option<dct0040_sim::control::ControlSocket>), String> {
    let settings = load_params(&cli.params)?;
    if cli.baud == 0 {
        return Err("--baud 0: must be > 0".into());
    }
    let bits_per_byte = match cli.parity.as_str() {
        "none" => dct0040_protocol::BITS_PER_BYTE_8N1,
        "even" | "odd" => dct0040_protocol::BITS_PER_BYTE_8E1,
        other => return Err(format!("--parity {other}: must be none, even or odd")),
    };
    let address = cli.address.or(settings.address).unwrap_or(1);
    if !(1..=247).contains(&address) {
        return Err(format!(
            "--address {address}: must be in 1..=247 (0 is broadcast)"
        ));
    }
    if !(cli.speed.is_finite() && cli.speed > 0.0 && cli.speed <= 1000.0) {
        return Err(format!("--speed {}: must be > 0 and <= 1000", cli.speed));
    }
    if !(cli.clock_hz.is_finite() && cli.clock_hz >= 1.0 && cli.clock_hz <= 10_000.0) {
        return Err(format!(
            "--clock-hz {}: must be in [1, 10000] Hz",
            cli.clock_hz
        ));
    }
    let mut faults = LineFaults::default();
    for spec in &cli.fault {
        faults
            .merge(spec, 0.0)
            .map_err(|e| format!("--fault {spec}: {e}"))?;
    }
    let mut mismatch = Mismatch::default();
    for spec in &cli.mismatch {
        mismatch
            .merge(spec)
            .map_err(|e| format!("--mismatch {spec}: {e}"))?;
    }
    let locking = LockingMode::parse(&cli.locking).map_err(|e| format!("--locking: {e}"))?;
    let torque_limit = cli.torque_limit.or(settings.torque_limit).unwrap_or(1.0);
    if !(torque_limit.is_finite() && torque_limit > 0.0) {
        return Err(format!(
            "--torque-limit {torque_limit}: must be finite and > 0 N·m"
        ));
    }
    let counts_per_rev = cli
        .counts_per_rev
        .or(settings.counts_per_rev)
        .unwrap_or(16_384);
    if counts_per_rev == 0 {
        return Err("--counts-per-rev 0: must be > 0".into());
    }
    let turnaround_s = dct0040_sim::faults::parse_duration(&cli.turnaround)
        .map_err(|e| format!("--turnaround: {e}"))?;
    let spin_s =
        dct0040_sim::faults::parse_duration(&cli.spin).map_err(|e| format!("--spin: {e}"))?;
    let duration_s = match &cli.duration {
        Some(d) => {
            Some(dct0040_sim::faults::parse_duration(d).map_err(|e| format!("--duration: {e}"))?)
        }
        None => None,
    };
    let model = RobotModel::new(settings.params).map_err(|e| format!("--params: {e}"))?;
    let chest_height = match cli.chest_height.as_deref() {
        None | Some("off") => None,
        Some(text) => Some(
            text.trim()
                .parse::<f64>()
                .map_err(|_| format!("--chest-height {text}: not a number (m) or 'off'"))?,
        ),
    };
    let chest_law = ChestModel::preset(&cli.chest, 0.0).map_err(|e| format!("--chest: {e}"))?;
    let chest = match chest_height {
        Some(z) if !z.is_finite() => return Err(format!("--chest-height {z}: not finite")),
        Some(z) if z >= 0.0 || z < -model.params.geometry.leg_length * 2.0 => {
            return Err(format!(
                "--chest-height {z}: must be below the base (z < 0, cpr_base frame, e.g. -0.135)"
            ))
        }
        Some(z) => Some(ChestModel {
            contact_height_m: z,
            ..chest_law
        }),
        None => None,
    };
    let plant = Plant::new(PlantConfig {
        params: settings.params,
        mismatch,
        locking,
        chest,
        ..PlantConfig::default()
    })
    .map_err(|e| format!("--mismatch/--params: {e}"))?;
    let device = Device::new(
        plant,
        DriveConfig {
            address: address as u8,
            torque_limit_nm: torque_limit,
            counts_per_rev,
        },
    );
    let link_dir_ok = match cli.link.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.is_dir(),
        _ => true,
    };
    if !link_dir_ok {
        return Err(format!(
            "--link {}: the directory does not exist",
            cli.link.display()
        ));
    }
    let control = match &cli.control {
        Some(path) => Some(
            dct0040_sim::control::start(path)
                .map_err(|e| format!("--control {}: {e}", path.display()))?,
        ),
        None => None,
    };
    let mut server = Server::new(
        device,
        ServerConfig {
            link: cli.link.clone(),
            baud: cli.baud,
            bits_per_byte,
            speed: cli.speed,
            turnaround_s,
            faults,
            seed: cli.seed,
            duration_s,
            spin_s,
        },
    )
    .map_err(|e| format!("--link {}: {e}", cli.link.display()))?;
    let guard = match control {
        Some((guard, rx)) => {
            server.set_control(rx);
            Some(guard)
        }
        None => None,
    };
    Ok((server, guard))
}

/// `--clock`: a thread publishing the plant's time on /clock at `hz` (wall), stopped and its
/// DDS participant closed on drop.
struct ClockPublisher {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl ClockPublisher {
    fn start(slot: Arc<AtomicI64>, hz: f64) -> Result<ClockPublisher, String> {
        use cpr_msgs::rosgraph_msgs::Clock;
        use cpr_ros::{DdsEnvironment, NodeSpec, RosNode, TopicRole};
        let spec = NodeSpec {
            default_name: "dct0040_sim",
            default_namespace: "/",
            parameters: Vec::new(),
            undeclared: cpr_params::UndeclaredPolicy::IgnoreFromWildcardBlocks,
        };
        let environment = DdsEnvironment::from_process().map_err(|e| e.to_string())?;
        let mut node = RosNode::start_with(spec, &["dct0040-sim".to_string()], environment)
            .map_err(|e| e.to_string())?;
        // rclcpp::ClockQoS: best effort, volatile, keep last 1 = TopicRole::Sensor.
        let publisher = node
            .publisher::<Clock>("/clock", TopicRole::Sensor)
            .map_err(|e| e.to_string())?;
        let stop = Arc::new(AtomicBool::new(false));
        let stopping = Arc::clone(&stop);
        let period = std::time::Duration::from_secs_f64(1.0 / hz);
        let thread = std::thread::Builder::new()
            .name("clock".into())
            .spawn(move || {
                let mut last = -1;
                let mut next = std::time::Instant::now();
                while !stopping.load(Ordering::Acquire) {
                    let nanos = slot.load(Ordering::Acquire);
                    if nanos != last {
                        last = nanos;
                        let clock = Clock {
                            clock: cpr_msgs::builtin_interfaces::Time::new(
                                (nanos / 1_000_000_000) as i32,
                                (nanos % 1_000_000_000) as u32,
                            ),
                        };
                        let _ = publisher.publish(clock);
                    }
                    next += period;
                    let now = std::time::Instant::now();
                    if next > now {
                        std::thread::sleep(next - now);
                    } else {
                        next = now;
                    }
                }
                drop(publisher);
                node.shutdown();
            })
            .map_err(|e| format!("clock thread: {e}"))?;
        Ok(ClockPublisher {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for ClockPublisher {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            return fail(usage_error_line(&e.to_string()));
        }
    };
    dct0040_sim::pty::install_stop_signals();
    let (mut server, _control) = match build(&cli) {
        Ok(s) => s,
        Err(e) => return fail(e),
    };
    let _clock = if cli.clock {
        let slot = Arc::new(AtomicI64::new(0));
        server.publish_time_to(Arc::clone(&slot));
        match ClockPublisher::start(slot, cli.clock_hz) {
            Ok(p) => Some(p),
            Err(e) => return fail(format!("--clock: {e}")),
        }
    } else {
        None
    };
    eprintln!(
        "dct0040-sim: link {} -> pty, address {}, {} baud, speed {}",
        cli.link.display(),
        server.device().config().address,
        cli.baud,
        cli.speed
    );
    match server.run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("dct0040-sim: {e}");
            ExitCode::from(1)
        }
    }
}
