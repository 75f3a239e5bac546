//! `cpr-bag`: offline analysis of CPR robot bags (see the crate documentation of `cpr_bag`
//! for the JSON keys and the exit codes).

use clap::{Parser, Subcommand};
use cpr_bag::analysis::Report;
use cpr_bag::bag::{self, DamageReport, Failure};
use cpr_bag::{export, player, plot, BagReport, EXIT_BAD_INPUT, EXIT_DAMAGED, EXIT_OUTPUT};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const PROGRAM: &str = "cpr-bag";

#[derive(Parser)]
#[command(
    name = "cpr-bag",
    about = "Offline analysis of rosbag2 MCAP bags of the CPR robot (no DDS; play runs cpr-play)",
    after_help = "Exit codes: 0 done; 1 the output could not be written; 2 bad input (missing path, \
not a bag, bad arguments); 3 the bag is damaged or truncated: the output covers what could be \
read and a line on stderr says where reading stopped.\n\nJSON keys (report --json): see the crate \
documentation of cpr_bag (cargo doc -p cpr-bag) or nodes/cpr-bag/src/lib.rs."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Files, duration, start and end, topics with types and message counts, sizes.
    Info {
        /// Bag directory or .mcap file.
        bag: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// CPR quality review (rate, depth, duty cycle, recoil, pauses, CCF) and control view
    /// (tracking errors, settling, saturation, the bridge's loop latency, recorder lag, gaps,
    /// faults).
    Report {
        /// Bag directory or .mcap file.
        bag: PathBuf,
        /// JSON on stdout (keys: bag, duration_s, messages, topics, cpr, control).
        #[arg(long)]
        json: bool,
    },
    /// PNG and SVG figures: tracking_error, depth, rate, latency, depth_per_stroke,
    /// rate_per_stroke, stroke_overlay, latency_log, robot.
    Plot {
        /// Bag directory or .mcap file.
        bag: PathBuf,
        /// Output directory (created if missing).
        #[arg(long, default_value = "cpr-bag-plots")]
        out: PathBuf,
        /// ROS 2 parameter file with the robot's geometry.* and dynamics.* (its `/**` block,
        /// as cpr-description reads it) for the figure of the robot; default: the prototype
        /// (paper Tables I–II).
        #[arg(long, value_name = "FILE")]
        params: Option<PathBuf>,
    },
    /// One CSV file per topic.
    Export {
        /// Bag directory or .mcap file.
        bag: PathBuf,
        /// Output directory (created if missing).
        #[arg(long, default_value = "cpr-bag-csv")]
        out: PathBuf,
        /// Export only this topic (repeatable).
        #[arg(long = "topic")]
        topics: Vec<String>,
    },
    /// Rewrites a bag whose recorder died (kill -9, power loss): every complete chunk is
    /// kept, each file gets its summary, the directory its metadata.yaml. Prints what was
    /// kept and where the loss started (JSON with --json).
    Recover {
        /// Bag directory.
        bag: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Republishes the bag onto DDS at the recorded timing: runs the player cpr-play (crate
    /// cpr-recorder; next to cpr-bag, else on PATH) with these arguments: BAG [--rate R]
    /// [--loop] [--topic PATTERN]... [--delay S] [--clock [HZ]] [--ros-args ...]. Its
    /// output and exit code are the command's (see cpr-bag play --help).
    #[command(disable_help_flag = true)]
    Play {
        /// cpr-play's arguments.
        #[arg(
            trailing_var_arg = true,
            allow_hyphen_values = true,
            value_name = "ARGS"
        )]
        args: Vec<String>,
    },
}

fn main() -> ExitCode {
    let mut args: Vec<String> = std::env::args().collect();
    // Everything after `play` is the player's, verbatim (its own options and --ros-args).
    if args.get(1).map(String::as_str) == Some("play") {
        return play(&args[2..]);
    }
    let ros_args = match args.iter().position(|a| a == "--ros-args") {
        Some(i) => args.split_off(i),
        None => Vec::new(),
    };
    let cli = match Cli::try_parse_from(&args) {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            let line = cpr_params::cli::usage_error_line(&e.to_string());
            eprintln!("{PROGRAM}: {line} (see cpr-bag --help)");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    if !ros_args.is_empty() && !matches!(cli.command, Command::Play { .. }) {
        eprintln!("{PROGRAM}: --ros-args only go with `play` (see cpr-bag --help)");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let result = match cli.command {
        Command::Info { bag, json } => info(&bag, json),
        Command::Report { bag, json } => report(&bag, json),
        Command::Plot { bag, out, params } => match robot_model(params.as_deref()) {
            Ok(robot) => plot_cmd(&bag, &out, robot),
            Err(e) => {
                eprintln!("{PROGRAM}: {e}");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        },
        Command::Export { bag, out, topics } => export_cmd(&bag, &out, &topics),
        Command::Recover { bag, json } => recover(&bag, json),
        // Not reached: `play` as the first argument goes to the player before clap parses
        // (verbatim); this arm would do the same.
        Command::Play { args } => return play(&[args, ros_args].concat()),
    };
    match result {
        Ok(None) => ExitCode::SUCCESS,
        Ok(Some(d)) => {
            eprintln!("{PROGRAM}: damaged bag: {d}; the output covers what was read before");
            ExitCode::from(EXIT_DAMAGED)
        }
        Err(Failure::BadInput(m)) => {
            eprintln!("{PROGRAM}: {m}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
        Err(Failure::Output(m)) => {
            eprintln!("{PROGRAM}: {m}");
            ExitCode::from(EXIT_OUTPUT)
        }
    }
}

type Outcome = Result<Option<DamageReport>, Failure>;

#[derive(Serialize)]
struct RecoveredJson {
    path: String,
    rewritten: bool,
    messages_kept: u64,
    bytes_before: u64,
    bytes_after: u64,
    /// Where the readable data ended and why (absent for a complete file).
    damage: Option<String>,
    /// Not an MCAP file: left untouched and not listed.
    skipped: Option<String>,
}

/// `cpr-bag recover`: [`rosbag2_mcap::recover`], then a line per file (or JSON).
fn recover(bag: &Path, json: bool) -> Outcome {
    if !bag.is_dir() {
        return Err(Failure::BadInput(format!(
            "{}: not a bag directory",
            bag.display()
        )));
    }
    let report = rosbag2_mcap::recover(bag).map_err(|e| Failure::BadInput(e.to_string()))?;
    let files: Vec<RecoveredJson> = report
        .files
        .iter()
        .map(|f| RecoveredJson {
            path: f.path.display().to_string(),
            rewritten: f.rewritten,
            messages_kept: f.messages_kept,
            bytes_before: f.bytes_before,
            bytes_after: f.bytes_after,
            damage: f.damage.as_ref().map(|d| d.to_string()),
            skipped: f.skipped.clone(),
        })
        .collect();
    if json {
        print_json(&serde_json::json!({
            "bag": report.dir.display().to_string(),
            "messages": report.message_count,
            "rewritten": report.rewritten(),
            "metadata_yaml": report.metadata_yaml.display().to_string(),
            "files": files,
        }))?;
    } else {
        for f in &files {
            let what = match (&f.skipped, f.rewritten) {
                (Some(why), _) => format!("skipped ({why})"),
                (None, true) => format!(
                    "rewritten: {} messages kept, {} → {} bytes{}",
                    f.messages_kept,
                    f.bytes_before,
                    f.bytes_after,
                    f.damage
                        .as_ref()
                        .map(|d| format!("; lost from {d}"))
                        .unwrap_or_default()
                ),
                (None, false) => format!("complete, {} messages", f.messages_kept),
            };
            println!("{}: {what}", f.path);
        }
        println!(
            "{}: {} messages, {} file(s) rewritten, {} written",
            report.dir.display(),
            report.message_count,
            report.rewritten(),
            report.metadata_yaml.display()
        );
    }
    Ok(None)
}

/// `cpr-bag play ARGS...`: becomes `cpr-play ARGS...` (exec), found next to this program,
/// else on PATH ([`player::locate`]); not found: one line, exit 2.
fn play(args: &[String]) -> ExitCode {
    let exe_dir = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf));
    let path = std::env::var_os("PATH");
    let Some(program) = player::locate(player::PLAYER, exe_dir.as_deref(), path.as_deref()) else {
        eprintln!("{PROGRAM}: {}", player::not_found_line(exe_dir.as_deref()));
        return ExitCode::from(EXIT_BAD_INPUT);
    };
    let mut command = std::process::Command::new(&program);
    command.args(args);
    #[cfg(unix)]
    let error = {
        use std::os::unix::process::CommandExt;
        // Only returns if the exec failed.
        command.exec()
    };
    #[cfg(not(unix))]
    let error = match command.status() {
        Ok(status) => return ExitCode::from(status.code().unwrap_or(1).clamp(0, 255) as u8),
        Err(e) => e,
    };
    eprintln!("{PROGRAM}: cannot run {}: {error}", program.display());
    ExitCode::from(EXIT_BAD_INPUT)
}

fn print_json<T: Serialize>(v: &T) -> Result<(), Failure> {
    let s = serde_json::to_string_pretty(v).map_err(|e| Failure::Output(e.to_string()))?;
    println!("{s}");
    Ok(())
}

#[derive(Serialize)]
struct InfoJson {
    path: String,
    files: Vec<FileJson>,
    bytes: u64,
    compression: String,
    start_time_s: f64,
    end_time_s: f64,
    duration_s: f64,
    messages: u64,
    topics: Vec<TopicJson>,
    damage: Option<DamageReport>,
}

#[derive(Serialize)]
struct FileJson {
    path: String,
    bytes: u64,
    messages: u64,
}

#[derive(Serialize)]
struct TopicJson {
    name: String,
    #[serde(rename = "type")]
    type_name: String,
    count: u64,
    serialization_format: &'static str,
}

fn info(path: &Path, json: bool) -> Outcome {
    bag::open(path)?;
    let i = rosbag2_mcap::bag_info(path).map_err(|e| Failure::BadInput(e.to_string()))?;
    let damage = i.damage.as_ref().map(DamageReport::from);
    if let (0, Some(d), true) = (i.message_count, &damage, i.topics.is_empty()) {
        return Err(Failure::BadInput(format!("not a readable bag: {d}")));
    }
    let ns = |t: u64| t as f64 * 1e-9;
    let out = InfoJson {
        path: path.display().to_string(),
        files: i
            .files
            .iter()
            .map(|f| FileJson {
                path: f.path.display().to_string(),
                bytes: f.bytes,
                messages: f.message_count,
            })
            .collect(),
        bytes: i.bytes,
        compression: i.compression.clone(),
        start_time_s: ns(i.start_ns),
        end_time_s: ns(i.end_ns),
        duration_s: ns(i.end_ns.saturating_sub(i.start_ns)),
        messages: i.message_count,
        topics: i
            .topics
            .iter()
            .map(|(t, n)| TopicJson {
                name: t.name.clone(),
                type_name: t.type_name.clone(),
                count: *n,
                serialization_format: "cdr",
            })
            .collect(),
        damage: damage.clone(),
    };
    if json {
        print_json(&out)?;
    } else {
        let files: Vec<String> = out
            .files
            .iter()
            .map(|f| format!("{} ({})", f.path, human_bytes(f.bytes)))
            .collect();
        println!("Files:             {}", files.join("\n                   "));
        println!("Bag size:          {}", human_bytes(out.bytes));
        println!("Storage id:        mcap ({} chunks)", out.compression);
        println!("Duration:          {:.3}s", out.duration_s);
        println!(
            "Start:             {} ({:.9})",
            utc(i.start_ns),
            out.start_time_s
        );
        println!(
            "End:               {} ({:.9})",
            utc(i.end_ns),
            out.end_time_s
        );
        println!("Messages:          {}", out.messages);
        let w = out.topics.iter().map(|t| t.name.len()).max().unwrap_or(0);
        let tw = out
            .topics
            .iter()
            .map(|t| t.type_name.len())
            .max()
            .unwrap_or(0);
        for (k, t) in out.topics.iter().enumerate() {
            println!(
                "{}Topic: {:w$} | Type: {:tw$} | Count: {} | Serialization Format: cdr",
                if k == 0 {
                    "Topic information: "
                } else {
                    "                   "
                },
                t.name,
                t.type_name,
                t.count,
            );
        }
    }
    Ok(damage)
}

fn report(path: &Path, json: bool) -> Outcome {
    let (a, pass) = bag::analyse(path)?;
    let r = a.report();
    let out = BagReport::new(path, &pass, r);
    if json {
        print_json(&out)?;
    } else {
        print_text(&out);
    }
    Ok(pass.damage)
}

/// The robot of `--params FILE` (the prototype without it).
fn robot_model(params: Option<&Path>) -> Result<cpr_model::RobotModel, String> {
    let Some(path) = params else {
        return Ok(cpr_model::RobotModel::prototype());
    };
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("--params {}: {e}", path.display()))?;
    let source = format!("--params {}", path.display());
    let params = cpr_description::params_from_yaml(&text, &source)?;
    cpr_model::RobotModel::new(params).map_err(|e| format!("{source}: {e}"))
}

fn plot_cmd(path: &Path, dir: &Path, robot: cpr_model::RobotModel) -> Outcome {
    let (a, pass) = bag::analyse_with(path, cpr_bag::analysis::Analyzer::for_plots_of(robot))?;
    let files = plot::write_all(dir, &a.plot_data()).map_err(Failure::Output)?;
    for f in files {
        println!("{}", f.display());
    }
    Ok(pass.damage)
}

fn export_cmd(path: &Path, dir: &Path, topics: &[String]) -> Outcome {
    let (done, pass) = export::export(path, dir, topics)?;
    for t in &topics.to_vec() {
        if !done.iter().any(|d| &d.topic == t) {
            eprintln!("{PROGRAM}: topic {t} has no messages in this bag");
        }
    }
    for d in done {
        let errs = if d.decode_errors > 0 {
            format!(" ({} messages could not be decoded)", d.decode_errors)
        } else {
            String::new()
        };
        println!("{}: {} rows -> {}{errs}", d.topic, d.rows, d.path.display());
    }
    Ok(pass.damage)
}

fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b >= 1024.0 * 1024.0 * 1024.0 {
        format!("{:.2} GiB", b / (1024.0 * 1024.0 * 1024.0))
    } else if b >= 1024.0 * 1024.0 {
        format!("{:.1} MiB", b / (1024.0 * 1024.0))
    } else if b >= 1024.0 {
        format!("{:.1} KiB", b / 1024.0)
    } else {
        format!("{b} B")
    }
}

/// `YYYY-MM-DD hh:mm:ss.sss UTC` of nanoseconds since the epoch.
fn utc(ns: u64) -> String {
    let secs = (ns / 1_000_000_000) as i64;
    let ms = (ns % 1_000_000_000) / 1_000_000;
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    // Civil from days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}.{ms:03} UTC",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

fn opt(v: Option<f64>, scale: f64, digits: usize) -> String {
    v.map(|x| format!("{:.digits$}", x * scale))
        .unwrap_or_else(|| "-".into())
}

fn print_text(b: &BagReport) {
    let r: &Report = &b.report;
    println!("Bag:            {}", b.bag.path);
    println!(
        "Read:           {} messages, {:.3} s{}",
        r.messages,
        r.duration_s,
        if b.bag.complete {
            ""
        } else {
            " (DAMAGED: see the last line)"
        }
    );
    let c = &r.cpr;
    println!();
    println!("CPR");
    println!(
        "  compressions:     {} in {} session(s)",
        c.compressions,
        c.sessions.len()
    );
    println!(
        "  rate:             mean {} /min, sd {}, {} % of strokes in 100-120 /min; delivered {} /min",
        opt(c.rate_per_min.mean, 1.0, 1),
        opt(c.rate_per_min.sd, 1.0, 2),
        opt(c.rate_per_min.in_guideline_percent, 1.0, 1),
        opt(c.rate_per_min.delivered_per_min, 1.0, 1),
    );
    println!(
        "  depth:            mean {} mm, sd {} mm, {} % in 50-60 mm (min {}, max {})",
        opt(c.depth_m.mean, 1e3, 1),
        opt(c.depth_m.sd, 1e3, 2),
        opt(c.depth_m.in_guideline_percent, 1.0, 1),
        opt(c.depth_m.min, 1e3, 1),
        opt(c.depth_m.max, 1e3, 1),
    );
    println!("  duty cycle:       {} %", opt(c.duty_cycle.mean, 100.0, 1));
    println!(
        "  recoil:           {} % full (residual <= 1 mm); mean residual {} mm, max {} mm",
        opt(c.recoil.full_recoil_percent, 1.0, 1),
        opt(c.recoil.mean_residual_m, 1e3, 2),
        opt(c.recoil.max_residual_m, 1e3, 2),
    );
    println!(
        "  CCF:              {} % of {} s of CPR",
        opt(c.chest_compression_fraction, 100.0, 1),
        opt(c.cpr_time_s, 1.0, 1)
    );
    println!(
        "  pauses:           {} ({} ventilation, mean {} s; {} over 10 s)",
        c.pauses.len(),
        c.ventilation_pauses.count,
        opt(c.ventilation_pauses.mean_s, 1.0, 2),
        c.pauses_over_10s.len()
    );
    for p in &c.pauses {
        println!(
            "    at {:9.3} s  {:7.3} s  {:<12} after compression {}{}",
            p.t_s,
            p.duration_s,
            p.kind,
            p.after_compression,
            if p.duration_s > cpr_bag::analysis::MAX_PAUSE_S {
                "  > 10 s"
            } else {
                ""
            }
        );
    }
    let k = &r.control;
    println!();
    println!("Control");
    println!(
        "  cycles:           {} at {} Hz",
        k.controller_cycles,
        opt(k.loop_rate_hz, 1.0, 1)
    );
    for j in &k.joints {
        println!(
            "  {:<8}          tracking error RMS {} mrad, max {} mrad; saturated {:.3} s",
            j.name,
            opt(j.rms_error_rad, 1e3, 3),
            opt(j.max_abs_error_rad, 1e3, 3),
            j.saturation_time_s
        );
    }
    for s in &k.settling {
        let v: Vec<String> = s.settling_time_s.iter().map(|x| opt(*x, 1.0, 3)).collect();
        println!(
            "  settling after start at {:.3} s: {} s",
            s.t_s,
            v.join(" / ")
        );
    }
    println!(
        "  saturation:       {:.3} s (any joint)",
        k.saturation_time_s
    );
    let l = &k.loop_latency_s;
    let from = match l.source.as_str() {
        "bridge_summary" => format!(
            "{} samples, the bridge's shutdown line",
            l.count.unwrap_or(0)
        ),
        "bridge_diagnostics" => format!(
            "{} windows of the bridge's /diagnostics; p50: median of the windows",
            l.windows
        ),
        _ => "not in the bag: no bridge /diagnostics or shutdown line".to_string(),
    };
    println!(
        "  loop latency:     p50 {} µs, p99 {} µs, max {} µs ({from}; joint state published -> effort command received by the bridge)",
        opt(l.p50, 1e6, 0),
        opt(l.p99, 1e6, 0),
        opt(l.max, 1e6, 0),
    );
    println!(
        "  recorder lag:     mean {} ms, p50 {} ms, p99 {} ms, max {} ms ({} cycles; joint state stamp -> controller_state at the recorder)",
        opt(k.recorder_lag_s.mean, 1e3, 3),
        opt(k.recorder_lag_s.p50, 1e3, 3),
        opt(k.recorder_lag_s.p99, 1e3, 3),
        opt(k.recorder_lag_s.max, 1e3, 3),
        k.recorder_lag_s.count
    );
    println!(
        "  gaps:             {}",
        k.gaps.len() as u64 + k.gaps_not_listed
    );
    for g in k.gaps.iter().take(20) {
        println!(
            "    {} at {:.3} s: {:.1} ms",
            g.topic,
            g.t_s,
            g.duration_s * 1e3
        );
    }
    println!("  faults:           {}", k.faults.len());
    for f in k.faults.iter().take(20) {
        println!(
            "    at {:.3} s [{}] {}: {}{}",
            f.t_s,
            f.level,
            f.source,
            f.message,
            f.duration_s
                .map(|d| format!(" ({d:.3} s)"))
                .unwrap_or_default()
        );
    }
    println!("  warnings:         {}", k.warnings.len());
    println!("  info events:      {}", k.info.len());
    for f in k.info.iter().take(20) {
        println!(
            "    at {:.3} s {}: {} ({})",
            f.t_s,
            f.source,
            f.message,
            f.note.as_deref().unwrap_or("")
        );
    }
    println!();
    println!("Topics");
    for t in &r.topics {
        println!(
            "  {:<28} {:<36} {:>9} msgs {:>10} {} Hz{}",
            t.name,
            t.type_name,
            t.count,
            human_bytes(t.bytes),
            opt(t.rate_hz, 1.0, 1),
            if t.decode_errors > 0 {
                format!("  {} undecodable", t.decode_errors)
            } else {
                String::new()
            }
        );
    }
    if let Some(d) = &b.bag.damage {
        println!();
        println!(
            "DAMAGED: {d}; the report covers the first {:.3} s",
            r.duration_s
        );
    }
}
