//! `cpr-sim run --mode cpr|paper-trajectory|idle --duration S [--record DIR] [--params F]
//! [--fault SPEC] [--seed N] [--mismatch SPEC] [--chest PRESET|patient:K@SEED]
//! [--chest-height Z|off] [--hop-delay DUR] [--controller separate|composed]`:
//! the whole loop lock-step on a simulated clock (see the crate docs). Prints one JSON line
//! with what happened; exit 0 when the run completes (injected faults included), 2 on bad
//! input, 1 when the bag cannot be written.
//!
//! `cpr-sim population --patients N --seconds S [--seed N] [--plant ideal|realistic]
//! [--out DIR] [--json]`: N patients drawn with the seed (`dct0040_sim::chest::population`),
//! each run as `run --mode cpr` for S simulated seconds (`cpr_sim::population`). Prints the
//! summary (one JSON object with `--json`, else one line per figure); `--out DIR` writes
//! `DIR/patients.csv`.

use clap::{Parser, Subcommand};
use cpr_params::cli::{usage_error_line, EXIT_BAD_INPUT};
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
        /// The chest: soft, average (default), stiff, softening, viscous (each optionally
        /// +mattress), or patient:K@SEED (patient K of `population --seed SEED`).
        #[arg(long, value_name = "PRESET")]
        chest: Option<String>,
        /// The simulated chest's height (m, cpr_base) or `off`; default: the mode's.
        #[arg(long, value_name = "Z|off", allow_hyphen_values = true)]
        chest_height: Option<String>,
        /// One DDS hop (e.g. 100us).
        #[arg(long, value_name = "DUR")]
        hop_delay: Option<String>,
        /// Where the controller runs: separate (its own node) or composed (in the bridge's
        /// cycle); default: the bridge's `controller` parameter (separate in params/sim.yaml).
        #[arg(long, value_name = "FORM")]
        controller: Option<String>,
    },
    /// Many patients, one continuous-CPR run each.
    Population {
        /// How many patients to draw.
        #[arg(long, value_name = "N")]
        patients: usize,
        /// Simulated seconds per patient.
        #[arg(long, value_name = "S", allow_hyphen_values = true)]
        seconds: f64,
        /// Seed of the population.
        #[arg(long, value_name = "N", default_value_t = 0)]
        seed: u64,
        /// The plant behind the drive: ideal (the controller's model) or realistic.
        #[arg(long, value_name = "ideal|realistic", default_value = "ideal")]
        plant: String,
        /// Write the per-patient table DIR/patients.csv.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
    },
}

fn bad_input(message: impl std::fmt::Display) -> ExitCode {
    eprintln!("cpr-sim: {message}");
    ExitCode::from(EXIT_BAD_INPUT)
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
    chest: Option<String>,
    chest_height: Option<String>,
    hop_delay: Option<String>,
    controller: Option<String>,
) -> Result<SimOptions, String> {
    let mut o = SimOptions::new(mode, duration)?;
    if let Some(form) = controller {
        o = o.with_controller(&form)?;
    }
    if let Some(p) = params {
        o = o.with_params_file(&p)?;
    }
    for spec in fault {
        o = o.with_faults(spec)?;
    }
    for spec in mismatch {
        o = o.with_mismatch(spec)?;
    }
    if let Some(c) = chest {
        o = o.with_chest(&c)?;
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
            return bad_input(usage_error_line(&e.to_string()));
        }
    };
    let (
        mode,
        duration,
        record,
        params,
        fault,
        seed,
        mismatch,
        chest,
        chest_height,
        hop_delay,
        controller,
    ) = match cli.command {
        Command::Run {
            mode,
            duration,
            record,
            params,
            fault,
            seed,
            mismatch,
            chest,
            chest_height,
            hop_delay,
            controller,
        } => (
            mode,
            duration,
            record,
            params,
            fault,
            seed,
            mismatch,
            chest,
            chest_height,
            hop_delay,
            controller,
        ),
        Command::Population {
            patients,
            seconds,
            seed,
            plant,
            out,
            json,
        } => return population(patients, seconds, seed, &plant, out, json),
    };
    let options = match options(
        &mode,
        duration,
        record,
        params,
        &fault,
        seed,
        &mismatch,
        chest,
        chest_height,
        hop_delay,
        controller,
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

fn population(
    patients: usize,
    seconds: f64,
    seed: u64,
    plant: &str,
    out: Option<PathBuf>,
    json: bool,
) -> ExitCode {
    if patients == 0 || patients > 100_000 {
        return bad_input(format!("--patients {patients}: must be 1 to 100000"));
    }
    let base = match SimOptions::new("cpr", seconds) {
        Ok(o) => o,
        Err(e) => return bad_input(e.replace("--duration", "--seconds")),
    };
    let base = match base.with_plant(plant) {
        Ok(o) => o,
        Err(e) => return bad_input(e),
    };
    if let Some(dir) = &out {
        if dir.exists() && !dir.is_dir() {
            return bad_input(format!("--out {}: not a directory", dir.display()));
        }
    }
    let height = base.chest().unwrap_or(0.0);
    let chests = dct0040_sim::chest::population(patients, seed, height);
    let started = std::time::Instant::now();
    let mut results = Vec::with_capacity(patients);
    for (k, chest) in chests.into_iter().enumerate() {
        match cpr_sim::population::run_patient(&base, k, chest) {
            Ok(r) => results.push(r),
            Err(e) => {
                eprintln!("cpr-sim: patient {k}: {e}");
                return ExitCode::from(1);
            }
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    if let Some(dir) = &out {
        let written = std::fs::create_dir_all(dir).and_then(|_| {
            std::fs::write(dir.join("patients.csv"), cpr_sim::population::csv(&results))
        });
        if let Err(e) = written {
            eprintln!("cpr-sim: --out {}: {e}", dir.display());
            return ExitCode::from(1);
        }
    }
    let mut summary = cpr_sim::population::summary(&results);
    summary["seconds_per_patient"] = serde_json::json!(seconds);
    summary["seed"] = serde_json::json!(seed);
    summary["plant"] = serde_json::json!(plant);
    summary["wall_s"] = serde_json::json!(wall_s);
    if json {
        println!("{summary}");
    } else if let Some(map) = summary.as_object() {
        for (key, value) in map {
            println!("{key}: {value}");
        }
    }
    ExitCode::SUCCESS
}
