//! The two controller forms side by side: `cpr-launch sim --mode cpr --controller F` for
//! `separate` and `composed`, each for `--seconds S` (default 30) in its own private network
//! namespace, recorded, then reviewed by `cpr-bag report --json`.
//!
//! ```sh
//! cargo build --release --bins && cargo run --release -p cpr-integration-tests \
//!     --example controller_forms -- --seconds 60 [--rate-hz 2000]
//! ```
//!
//! Per form: the loop latency p50 / p99 / max (separate: joint state published → the effort
//! command computed from it received by the bridge, two DDS hops; composed: State reply
//! decoded → torque computed in the serial thread; either way the torque then waits for the
//! next cycle's `SetTorques`), the cycles that sent a late torque, the cycles the serial
//! thread itself ended late (overruns: it woke late or its exchange ran into the next
//! period) and the reply timeouts (the bridge's `loop over …` line), the joint tracking
//! error RMS and max (the bag's /cpr/controller_state), compressions and their mean depth.
//!
//! The machine's own wake-up latency in the same run: Debian's `cyclictest` (rt-tests), one
//! SCHED_FIFO 20 thread (the loop threads' priority in launch-scripts/sim.yaml) waking every
//! period beside the stack, when it is installed (`apt-get install rt-tests`, root). Its
//! p99, max and the wake-ups later than one period are the floor under the overruns.
//!
//! `--rate-hz R`: the bridge's cycle rate (`rate_hz` in params/sim.yaml, 1000 there). The
//! simulated line runs at 2 Mbaud, where one cycle's exchange (70 bytes) takes 350 µs on the
//! wire, plus the drive's 20 µs turnaround; the bridge's `loop over …` line gives the
//! exchange as measured (request written → reply decoded, its last second), the column
//! `exchange`. A cycle whose exchange does not fit in the period is an overrun.

use cpr_integration_tests::{binary, repo_root, ChildGuard, NetNs};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

struct FormResult {
    form: &'static str,
    latency_us: [f64; 3],
    late: u64,
    overruns: u64,
    exchange_us: [u64; 2],
    timeouts: u64,
    cycles: u64,
    rms_rad: f64,
    max_rad: f64,
    compressions: u64,
    depth_mm: f64,
    wakeup: Option<WakeUps>,
}

/// The machine's wake-up latency over a run, from cyclictest's histogram (1 µs buckets).
struct WakeUps {
    count: u64,
    p99_us: u64,
    max_us: u64,
    over_period: u64,
}

/// cyclictest's `-h` output of one thread: lines `LATENCY_US COUNT`, then `# …` summary
/// lines, of which `# Max Latencies:` and `# Histogram Overflows:` (wake-ups beyond the
/// histogram) are read.
fn wake_ups(output: &str, period_us: u64) -> Option<WakeUps> {
    let mut buckets = Vec::new();
    let mut max_us = None;
    let mut overflows = 0;
    let field = |l: &str| {
        l.split(':')
            .nth(1)
            .and_then(|v| v.trim().parse::<u64>().ok())
    };
    for line in output.lines() {
        if line.starts_with("# Max Latencies") {
            max_us = field(line);
        } else if line.starts_with("# Histogram Overflows") {
            overflows = field(line).unwrap_or(0);
        } else if !line.starts_with('#') {
            let mut f = line.split_whitespace().map(|v| v.parse::<u64>());
            if let (Some(Ok(us)), Some(Ok(n))) = (f.next(), f.next()) {
                buckets.push((us, n));
            }
        }
    }
    let count = buckets.iter().map(|b| b.1).sum::<u64>() + overflows;
    if count == 0 {
        return None;
    }
    let rank = (count as f64 * 0.99).ceil() as u64;
    let mut seen = 0;
    let mut p99_us = max_us?;
    for &(us, n) in &buckets {
        seen += n;
        if seen >= rank {
            p99_us = us;
            break;
        }
    }
    let over_period = buckets
        .iter()
        .filter(|b| b.0 > period_us)
        .map(|b| b.1)
        .sum::<u64>()
        + overflows;
    Some(WakeUps {
        count,
        p99_us,
        max_us: max_us?,
        over_period,
    })
}

/// Starts cyclictest for `seconds` at the cycle's period, if it is installed.
fn start_cyclictest(period_us: u64, seconds: u64) -> Option<ChildGuard> {
    let found = Command::new("cyclictest")
        .arg("--help")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok();
    if !found {
        return None;
    }
    let mut c = Command::new("cyclictest");
    c.args(["-q", "-m", "-p", "20", "-t", "1", "-h", "30000"])
        .arg("-i")
        .arg(period_us.to_string())
        .arg("-D")
        .arg(seconds.to_string());
    Some(ChildGuard::spawn("cyclictest", c))
}

/// The number after `key` in `line`, e.g. after "p50 ".
fn number_after(line: &str, key: &str) -> u64 {
    line.find(key)
        .map(|i| &line[i + key.len()..])
        .and_then(|rest| rest.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

/// params/sim.yaml with the bridge's `rate_hz` set to `rate_hz`, written beside the bag.
fn params_at_rate(rate_hz: f64, dir: &Path) -> Result<PathBuf, String> {
    let path = repo_root().join("params/sim.yaml");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let key = "    rate_hz: 1000.0\n";
    if text.matches(key).count() != 1 {
        return Err(format!(
            "{}: expected one `rate_hz: 1000.0` line",
            path.display()
        ));
    }
    let out = dir.join("params.yaml");
    std::fs::write(
        &out,
        text.replace(key, &format!("    rate_hz: {rate_hz:.1}\n")),
    )
    .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(out)
}

/// The number before `what` in the bridge's `loop over …` line, e.g. "12 with a late torque".
fn count_before(line: &str, what: &str) -> u64 {
    line.find(what)
        .and_then(|i| line[..i].trim_end().rsplit([' ', ',', ';']).next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

fn run(form: &'static str, seconds: u64, rate_hz: f64) -> Result<FormResult, String> {
    let ns = NetNs::new(&format!("forms-{form}"));
    let dir = std::env::temp_dir().join(format!("cpr-forms-{form}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let bag = dir.join("bag");
    let params = params_at_rate(rate_hz, &dir)?;
    let period_us = (1e6 / rate_hz).round() as u64;
    let cyclictest = start_cyclictest(period_us, seconds);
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
        "--params",
        &params.display().to_string(),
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
    let _ = std::fs::remove_dir_all(&dir);
    // The serial exchange (request written → reply decoded), last second of the run.
    let exchange = &summary[summary.find("serial exchange").unwrap_or(summary.len())..];
    let wakeup = cyclictest
        .and_then(|c| c.wait_with_timeout(Duration::from_secs(10)))
        .and_then(|o| wake_ups(&String::from_utf8_lossy(&o.stdout), period_us));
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
        overruns: count_before(&summary, "overruns"),
        exchange_us: [
            number_after(exchange, "p50 "),
            number_after(exchange, "p99 "),
        ],
        timeouts: count_before(&summary, "timeouts"),
        cycles: count_before(&summary, "cycles,"),
        rms_rad: rms.sqrt(),
        max_rad: max,
        compressions: r["cpr"]["compressions"].as_u64().unwrap_or(0),
        depth_mm: r["cpr"]["depth_m"]["mean"].as_f64().unwrap_or(f64::NAN) * 1e3,
        wakeup,
    })
}

/// The value after `flag`, parsed; exit 2 naming the flag when it does not parse.
fn flag<T: std::str::FromStr>(args: &[String], flag: &str, what: &str, default: T) -> T {
    match args.iter().position(|a| a == flag) {
        None => default,
        Some(i) => {
            let v = args.get(i + 1).map(String::as_str).unwrap_or("");
            v.parse().unwrap_or_else(|_| {
                eprintln!("controller_forms: {flag} {v:?}: not {what}");
                std::process::exit(2)
            })
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seconds: u64 = flag(&args, "--seconds", "a whole number of seconds", 30);
    let rate_hz: f64 = flag(&args, "--rate-hz", "a rate in Hz", 1000.0);
    if !(100.0..=10_000.0).contains(&rate_hz) {
        eprintln!("controller_forms: --rate-hz {rate_hz}: outside [100, 10000] Hz");
        std::process::exit(2);
    }
    let mut results = Vec::new();
    for form in ["separate", "composed"] {
        eprintln!("running --controller {form} for {seconds} s at {rate_hz} Hz ...");
        match run(form, seconds, rate_hz) {
            Ok(r) => results.push(r),
            Err(e) => {
                eprintln!("controller_forms: {e}");
                std::process::exit(1);
            }
        }
    }
    println!(
        "{:<9} | {:>28} | {:>12} | {:>8} | {:>18} | {:>8} | {:>8} | {:>22} | {:>12} | {:>32}",
        "form",
        "state→torque p50/p99/max µs",
        "late torques",
        "overruns",
        "exchange p50/p99 µs",
        "timeouts",
        "cycles",
        "tracking RMS / max rad",
        "strokes, mm",
        "machine wake-up p99/max µs, late"
    );
    for r in &results {
        let wakeup = match &r.wakeup {
            Some(w) => format!(
                "{:>6} {:>8} {:>7} of {}",
                w.p99_us, w.max_us, w.over_period, w.count
            ),
            None => "cyclictest not run (rt-tests, root)".into(),
        };
        println!(
            "{:<9} | {:>8.0} {:>8.0} {:>10.0} | {:>12} | {:>8} | {:>8} {:>9} | {:>8} | {:>8} | {:>10.3} / {:>9.3} | {:>5} {:>6.2} | {:>32}",
            r.form,
            r.latency_us[0],
            r.latency_us[1],
            r.latency_us[2],
            r.late,
            r.overruns,
            r.exchange_us[0],
            r.exchange_us[1],
            r.timeouts,
            r.cycles,
            r.rms_rad,
            r.max_rad,
            r.compressions,
            r.depth_mm,
            wakeup
        );
    }
}
