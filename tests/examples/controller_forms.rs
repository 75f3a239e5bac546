//! The two controller forms side by side: `cpr-launch sim --mode cpr --controller F` for
//! `separate` and `composed`, each for `--seconds S` (default 30) in its own private network
//! namespace, recorded, then reviewed by `cpr-bag report --json`.
//!
//! ```sh
//! cargo build --release --bins && cargo run --release -p cpr-integration-tests \
//!     --example controller_forms -- --seconds 30
//! ```
//!
//! Per form: the loop latency p50 / p99 / max (separate: joint state published → the effort
//! command computed from it received by the bridge, two DDS hops; composed: State reply
//! decoded → torque computed in the serial thread; either way the torque then waits for the
//! next cycle's `SetTorques`), the cycles that sent a late torque and the reply timeouts
//! (the bridge's `loop over …` line), the joint tracking error RMS and max (the bag's
//! /cpr/controller_state), compressions and their mean depth.

use cpr_integration_tests::{binary, ChildGuard, NetNs};
use serde_json::Value;
use std::time::Duration;

struct FormResult {
    form: &'static str,
    latency_us: [f64; 3],
    late: u64,
    timeouts: u64,
    cycles: u64,
    rms_rad: f64,
    max_rad: f64,
    compressions: u64,
    depth_mm: f64,
}

/// The number before `what` in the bridge's `loop over …` line, e.g. "12 with a late torque".
fn count_before(line: &str, what: &str) -> u64 {
    line.find(what)
        .and_then(|i| line[..i].trim_end().rsplit([' ', ',', ';']).next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

fn run(form: &'static str, seconds: u64) -> Result<FormResult, String> {
    let ns = NetNs::new(&format!("forms-{form}"));
    let bag = std::env::temp_dir().join(format!("cpr-forms-{form}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&bag);
    let mut launch = ns.command(binary("cpr-launch"));
    launch.args([
        "sim",
        "--mode",
        "cpr",
        "--controller",
        form,
        "--duration",
        &seconds.to_string(),
        "--record",
        &bag.display().to_string(),
    ]);
    let out = ChildGuard::spawn("cpr-launch", launch)
        .wait_with_timeout(Duration::from_secs(seconds + 60))
        .ok_or("cpr-launch did not end")?;
    let log = String::from_utf8_lossy(&out.stdout).to_string();
    if !out.status.success() {
        return Err(format!("cpr-launch --controller {form} failed:\n{log}"));
    }
    let summary = log
        .lines()
        .find(|l| l.contains("loop over "))
        .ok_or_else(|| format!("no `loop over` line from the bridge:\n{log}"))?
        .to_string();
    let report = std::process::Command::new(binary("cpr-bag"))
        .args(["report", "--json"])
        .arg(&bag)
        .output()
        .map_err(|e| format!("cpr-bag: {e}"))?;
    let _ = std::fs::remove_dir_all(&bag);
    let r: Value = serde_json::from_slice(&report.stdout)
        .map_err(|e| format!("cpr-bag report --json: {e}"))?;
    let control = &r["control"];
    let joints = control["joints"].as_array().cloned().unwrap_or_default();
    let rms = joints
        .iter()
        .map(|j| j["rms_error_rad"].as_f64().unwrap_or(f64::NAN).powi(2))
        .sum::<f64>()
        / joints.len().max(1) as f64;
    let max = joints
        .iter()
        .map(|j| j["max_abs_error_rad"].as_f64().unwrap_or(f64::NAN))
        .fold(0.0, f64::max);
    let l = &control["loop_latency_s"];
    let us = |k: &str| l[k].as_f64().unwrap_or(f64::NAN) * 1e6;
    Ok(FormResult {
        form,
        latency_us: [us("p50"), us("p99"), us("max")],
        late: count_before(&summary, "with a late torque"),
        timeouts: count_before(&summary, "timeouts"),
        cycles: count_before(&summary, "cycles,"),
        rms_rad: rms.sqrt(),
        max_rad: max,
        compressions: r["cpr"]["compressions"].as_u64().unwrap_or(0),
        depth_mm: r["cpr"]["depth_m"]["mean"].as_f64().unwrap_or(f64::NAN) * 1e3,
    })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seconds = args
        .iter()
        .position(|a| a == "--seconds")
        .and_then(|i| args.get(i + 1))
        .map(|s| {
            s.parse::<u64>().unwrap_or_else(|_| {
                eprintln!("controller_forms: --seconds {s}: not a whole number of seconds");
                std::process::exit(2)
            })
        })
        .unwrap_or(30);
    let mut results = Vec::new();
    for form in ["separate", "composed"] {
        eprintln!("running --controller {form} for {seconds} s ...");
        match run(form, seconds) {
            Ok(r) => results.push(r),
            Err(e) => {
                eprintln!("controller_forms: {e}");
                std::process::exit(1);
            }
        }
    }
    println!(
        "{:<9} | {:>28} | {:>12} | {:>8} | {:>8} | {:>22} | {:>12}",
        "form",
        "state→torque p50/p99/max µs",
        "late torques",
        "timeouts",
        "cycles",
        "tracking RMS / max rad",
        "strokes, mm"
    );
    for r in &results {
        println!(
            "{:<9} | {:>8.0} {:>8.0} {:>10.0} | {:>12} | {:>8} | {:>8} | {:>10.3} / {:>9.3} | {:>5} {:>6.2}",
            r.form,
            r.latency_us[0],
            r.latency_us[1],
            r.latency_us[2],
            r.late,
            r.timeouts,
            r.cycles,
            r.rms_rad,
            r.max_rad,
            r.compressions,
            r.depth_mm
        );
    }
}
