//! Writes a long synthetic CPR bag for benchmarking `cpr-bag report`:
//! `cargo run --release -p cpr-bag --example make_long_bag -- OUT [--seconds S]`.
//! Every loop topic (joint_states, effort_command, joint_setpoint, task_setpoint,
//! controller_state, platform_position) at 1 kHz, /cpr/status at 10 Hz, /diagnostics at
//! 1 Hz; 102 /min, 53 mm, 30:2 with 3 s ventilation pauses.

use cpr_bag::synth::{write_bag, Profile};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let mut out: Option<PathBuf> = None;
    let mut seconds = 600.0;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seconds" => {
                seconds = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .filter(|s: &f64| *s > 1.0)
                    .unwrap_or_else(|| bad("--seconds needs a number > 1"));
            }
            other if out.is_none() => out = Some(PathBuf::from(other)),
            other => bad(&format!("unexpected argument {other}")),
        }
    }
    let out = out.unwrap_or_else(|| bad("usage: make_long_bag OUT [--seconds S]"));
    let profile = Profile {
        duration_s: seconds,
        ..Profile::default()
    };
    let began = Instant::now();
    match write_bag(&out, &profile, Default::default()) {
        Ok((truth, s)) => println!(
            "{}: {} messages, {:.1} MiB, {} compressions, {:.1} s to write",
            out.display(),
            s.message_count,
            s.bytes as f64 / (1024.0 * 1024.0),
            truth.compressions,
            began.elapsed().as_secs_f64()
        ),
        Err(e) => {
            eprintln!("make_long_bag: {e}");
            std::process::exit(1);
        }
    }
}

fn bad(m: &str) -> ! {
    eprintln!("make_long_bag: {m}");
    std::process::exit(2)
}
