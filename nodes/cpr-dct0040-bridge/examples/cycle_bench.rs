//! Benchmark of the bridge's control cycle against the simulator, without DDS: the serial
//! round trip (SetTorques written → State decoded) at the control rate, p50/p99/max, the
//! achieved cycle rate and the timeouts, for each baud rate given.
//!
//! `cargo run -p cpr-dct0040-bridge --example cycle_bench -- [--seconds 10] [--rate 1000]
//!  [--baud 1000000,921600,...] [--sim PATH_TO_dct0040-sim]`
//!
//! It spawns `dct0040-sim --baud B` on a pty per baud rate (default: the binary next to this
//! example's target directory) and prints one JSON line per baud rate.

use cpr_dct0040_bridge::link::{open_port, ExchangeError, Exchanger};
use cpr_dct0040_bridge::pacing::next_deadline;
use cpr_dct0040_bridge::stats::Histogram;
use cpr_dct0040_bridge::BridgeConfig;
use dct0040_protocol::{Reply, Request};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn main() {
    let mut seconds = 10.0;
    let mut rate = 1000.0;
    let mut bauds: Vec<u32> = vec![1_000_000];
    let mut sim: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args
            .next()
            .unwrap_or_else(|| fail(&format!("{flag}: missing value")));
        match flag.as_str() {
            "--seconds" => {
                seconds = value
                    .parse()
                    .unwrap_or_else(|_| fail("--seconds: not a number"))
            }
            "--rate" => {
                rate = value
                    .parse()
                    .unwrap_or_else(|_| fail("--rate: not a number"))
            }
            "--baud" => {
                bauds = value
                    .split(',')
                    .map(|b| {
                        b.parse()
                            .unwrap_or_else(|_| fail("--baud: not a list of integers"))
                    })
                    .collect()
            }
            "--sim" => sim = Some(PathBuf::from(value)),
            other => fail(&format!("{other}: unknown option")),
        }
    }
    let sim = sim.unwrap_or_else(|| {
        let exe = std::env::current_exe().unwrap_or_default();
        // target/<profile>/examples/cycle_bench → target/<profile>/dct0040-sim
        exe.parent()
            .and_then(|p| p.parent())
            .map(|p| p.join("dct0040-sim"))
            .unwrap_or_default()
    });
    for baud in bauds {
        match run(&sim, baud, rate, seconds) {
            Ok(line) => println!("{line}"),
            Err(e) => fail(&e),
        }
    }
}

fn fail(message: &str) -> ! {
    eprintln!("cycle_bench: {message}");
    std::process::exit(2)
}

fn run(sim: &PathBuf, baud: u32, rate: f64, seconds: f64) -> Result<String, String> {
    let dir = std::env::temp_dir().join(format!("cycle-bench-{}-{baud}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let link = dir.join("tty");
    let mut child = Command::new(sim)
        .arg("--link")
        .arg(&link)
        .arg("--baud")
        .arg(baud.to_string())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("{}: {e}", sim.display()))?;
    let start = Instant::now();
    while !link.exists() && start.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let config = BridgeConfig {
        port: link.clone(),
        baud_rate: baud,
        // Replies later than two periods (or twice the wire time) count as timeouts.
        timeout: Duration::from_secs_f64(
            (2.0 / rate).max(2.0 * dct0040_protocol::wire_time_s(70, baud, 10) + 1e-3),
        ),
        ..BridgeConfig::default()
    };
    let result = (|| {
        let mut port = open_port(&config).map_err(|e| e.to_string())?;
        let mut ex = Exchanger::new(config.rs485_address, config.timeout, config.turnaround);
        for request in [
            Request::ConfigureWatchdog { timeout_us: 20_000 },
            Request::ClearFaults,
            Request::Enable,
        ] {
            ex.exchange(&mut port, &request)
                .map_err(|e| format!("set-up: {e:?}"))?;
        }
        let period = Duration::from_secs_f64(1.0 / rate);
        let mut round_trip = Histogram::new();
        let mut cycle = Histogram::new();
        let mut states = 0u64;
        let mut overruns = 0u64;
        let mut next = Instant::now();
        let begin = Instant::now();
        let mut last_start: Option<Instant> = None;
        let request = Request::SetTorques {
            torques_nm: [0.0; 3],
        };
        while begin.elapsed().as_secs_f64() < seconds {
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
            let t = Instant::now();
            if let Some(l) = last_start {
                cycle.record(t.duration_since(l).as_micros() as u32);
            }
            last_start = Some(t);
            match ex.exchange(&mut port, &request) {
                Ok((Reply::State(_), at)) => {
                    states += 1;
                    round_trip.record(at.duration_since(t).as_micros() as u32);
                }
                Ok(_) | Err(ExchangeError::Timeout) => {}
                Err(e) => return Err(format!("{e:?}")),
            }
            let (deadline, overrun) = next_deadline(next, period, Instant::now());
            next = deadline;
            overruns += u64::from(overrun);
        }
        let elapsed = begin.elapsed().as_secs_f64();
        let rt = round_trip.percentiles();
        let cy = cycle.percentiles();
        let wire_us = dct0040_protocol::wire_time_s(70, baud, 10) * 1e6;
        Ok(format!(
            "{{\"baud\":{baud},\"rate_hz\":{rate},\"seconds\":{elapsed:.2},\"wire_time_pair_us\":{wire_us:.0},\
\"round_trip_us\":{{\"p50\":{},\"p99\":{},\"max\":{}}},\"cycle_period_us\":{{\"p50\":{},\"p99\":{},\"max\":{}}},\
\"states_per_s\":{:.1},\"timeouts\":{},\"overruns\":{overruns},\"crc_errors\":{}}}",
            rt.p50_us,
            rt.p99_us,
            rt.max_us,
            cy.p50_us,
            cy.p99_us,
            cy.max_us,
            states as f64 / elapsed,
            ex.counters.timeouts,
            ex.decoder().stats().crc_errors
        ))
    })();
    let _ = child.kill();
    let _ = child.wait();
    let _ = std::fs::remove_dir_all(&dir);
    result
}
