//! `cpr-sim run --mode cpr|paper-trajectory|idle --duration S [--record DIR] [--params F]
//! [--fault SPEC] [--seed N] [--mismatch SPEC] [--chest-height Z|off] [--hop-delay DUR]`:
//! the whole loop lock-step on a simulated clock (see the crate docs). Prints one JSON line
//! with what happened; exit 0 when the run completes (injected faults included), 2 on bad
//! input, 1 when the bag cannot be written.

use clap::{Parser, Subcommand};
use cpr_sim::{SimOptions, Trace};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "cpr-sim",
    version,
    about = "The CPR loop lock-step on a simulated clock"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// One run of the whole loop.
    Run {
        /// cpr: find the chest, lock the start, compress; paper-trajectory: eq 33; idle: wait.
        #[arg(long, default_value = "cpr")]
        mode: String,
        /// Simulated seconds.
        #[arg(long, value_name = "S")]
        duration: f64,
        /// Record a rosbag2 MCAP bag in DIR (must not exist or be empty).
        #[arg(long, value_name = "DIR")]
        record: Option<PathBuf>,
        /// ROS 2 parameter file for every node (default: params/sim.yaml, built in).
        #[arg(long, value_name = "F")]
        params: Option<PathBuf>,
        /// Faults: line faults as dct0040-sim --fault, and estop@T, estop-release@T,
        /// kill=NODE@T, reset@T (repeatable).
        #[arg(long, value_name = "SPEC")]
        fault: Vec<String>,
        /// Seed of the fault injection's random source.
        #[arg(long, value_name = "N", default_value_t = 0)]
        seed: u64,
        /// Plant − model differences, as dct0040-sim --mismatch (repeatable).
        #[arg(long, value_name = "SPEC")]
        mismatch: Vec<String>,
        /// The simulated chest's height (m, cpr_base) or `off`; default: the mode's.
        #[arg(long, value_name = "Z|off", allow_hyphen_values = true)]
        chest_height: Option<String>,
        /// One DDS hop (e.g. 100us).
        #[arg(long, value_name = "DUR")]
        hop_delay: Option<String>,
    },
}

fn bad_input(message: impl std::fmt::Display) -> ExitCode {
    eprintln!("cpr-sim: {message}");
    ExitCode::from(2)
}

#[allow(clippy::too_many_arguments)]
fn options(
    mode: &str,
    duration: f64,
    record: Option<PathBuf>,
    params: Option<PathBuf>,
    fault: &[String],
    seed: u64,
    mismatch: &[String],
    chest_height: Option<String>,
    hop_delay: Option<String>,
) -> Result<SimOptions, String> {
    let mut o = SimOptions::new(mode, duration)?;
    if let Some(p) = params {
        o = o.with_params_file(&p)?;
    }
    for spec in fault {
        o = o.with_faults(spec)?;
    }
    for spec in mismatch {
        o = o.with_mismatch(spec)?;
    }
    o.chest_height = match chest_height.as_deref() {
        None => None,
        Some("off") => Some(None),
        Some(z) => match z.parse::<f64>() {
            Ok(z) if z.is_finite() && z < 0.0 => Some(Some(z)),
            _ => {
                return Err(format!(
                    "--chest-height {z}: a height below the base (m, < 0) or off"
                ))
            }
        },
    };
    if let Some(d) = hop_delay {
        o.hop_delay =
            dct0040_sim::faults::parse_duration(&d).map_err(|e| format!("--hop-delay: {e}"))?;
    }
    if let Some(dir) = &record {
        if std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some()) {
            return Err(format!(
                "--record {}: the directory exists and is not empty",
                dir.display()
            ));
        }
    }
    o.record = record;
    o.seed = seed;
    Ok(o)
}

fn summary(trace: &Trace, wall_s: f64, duration: f64) -> serde_json::Value {
    let status = trace.last_status();
    serde_json::json!({
        "simulated_s": duration,
        "wall_s": wall_s,
        "speed": duration / wall_s.max(1e-9),
        "phase": status.map(|s| s.phase.clone()),
        "mode": status.map(|s| s.mode.clone()),
        "compressions": status.map_or(0, |s| s.compressions_done),
        "rate_per_min": status.map_or(0.0, |s| s.rate_per_min),
        "depth_m": status.map_or(0.0, |s| s.depth_m),
        "estop": status.is_some_and(|s| s.estop),
        "trips": trace.trips.iter().map(|(t, why)| serde_json::json!({"t": t, "reason": why})).collect::<Vec<_>>(),
        "errors_logged": trace.logs.iter().filter(|l| l.level == cpr_cores::trajectory::EventLevel::Error).count(),
        "bag_messages": trace.bag_messages,
    })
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
            let text = e.to_string();
            let line = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect::<Vec<_>>()
                .join(" ");
            return bad_input(line.trim_start_matches("error: "));
        }
    };
    let Command::Run {
        mode,
        duration,
        record,
        params,
        fault,
        seed,
        mismatch,
        chest_height,
        hop_delay,
    } = cli.command;
    let options = match options(
        &mode,
        duration,
        record,
        params,
        &fault,
        seed,
        &mismatch,
        chest_height,
        hop_delay,
    ) {
        Ok(o) => o,
        Err(e) => return bad_input(e),
    };
    let world = match cpr_sim::World::new(options) {
        Ok(w) => w,
        Err(e) => return bad_input(e),
    };
    let started = std::time::Instant::now();
    match world.run() {
        Ok(trace) => {
            println!(
                "{}",
                summary(&trace, started.elapsed().as_secs_f64(), duration)
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("cpr-sim: {e}");
            ExitCode::from(1)
        }
    }
}
