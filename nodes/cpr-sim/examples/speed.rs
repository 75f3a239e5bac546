//! How much faster than real time the lock-step simulation runs: the whole 1 kHz loop with the
//! 20 kHz plant, on one core.
//!
//! `cargo run --release -p cpr-sim --example speed [-- --mode cpr --duration 60 --runs 3]`
//!
//! Each run is timed twice: by wall clock and by the thread's own CPU time
//! (`CLOCK_THREAD_CPUTIME_ID`), which is what one core gives the simulation whatever else the
//! machine does; runs without and with the bag (written to a temporary directory). Prints one
//! line per run and the median speed of each kind.

use cpr_sim::SimOptions;
use std::time::Instant;

fn thread_cpu_seconds() -> f64 {
    // /proc/thread-self/stat fields 14 and 15: utime and stime in clock ticks (100 Hz is too
    // coarse for short runs), so read schedstat instead: the first field is the time on the
    // CPU in ns.
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut mode = "cpr".to_string();
    let mut duration = 60.0;
    let mut runs = 3usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let value = args.next();
        let bad = |what: &str| -> ! {
            eprintln!("speed: {a} needs {what}");
            std::process::exit(2)
        };
        match a.as_str() {
            "--mode" => mode = value.unwrap_or_else(|| bad("a mode")),
            "--duration" => {
                duration = value
                    .and_then(|v| v.parse().ok())
                    .unwrap_or_else(|| bad("simulated seconds"))
            }
            "--runs" => {
                runs = value
                    .and_then(|v| v.parse().ok())
                    .filter(|n| *n > 0)
                    .unwrap_or_else(|| bad("a count > 0"))
            }
            _ => {
                eprintln!("speed: unknown argument {a}");
                std::process::exit(2)
            }
        }
    }
    for with_bag in [false, true] {
        let (mut wall_speeds, mut cpu_speeds) = (Vec::new(), Vec::new());
        for run in 0..runs {
            let mut o = SimOptions::new(&mode, duration).unwrap_or_else(|e| {
                eprintln!("speed: {e}");
                std::process::exit(2)
            });
            let dir =
                std::env::temp_dir().join(format!("cpr-sim-speed-{}-{run}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            if with_bag {
                o.record = Some(dir.clone());
            }
            let (wall0, cpu0) = (Instant::now(), thread_cpu_seconds());
            let trace = cpr_sim::run(o).expect("run");
            let (wall, cpu) = (wall0.elapsed().as_secs_f64(), thread_cpu_seconds() - cpu0);
            let _ = std::fs::remove_dir_all(&dir);
            println!(
                "{mode} {duration} s{}: wall {wall:.2} s ({:.1}x), cpu {cpu:.2} s ({:.1}x), {} bag messages",
                if with_bag { " with bag" } else { "" },
                duration / wall,
                duration / cpu,
                trace.bag_messages
            );
            wall_speeds.push(duration / wall);
            cpu_speeds.push(duration / cpu);
        }
        println!(
            "median{}: {:.1}x real time by wall clock, {:.1}x by CPU time of its one thread",
            if with_bag { " with bag" } else { "" },
            median(wall_speeds),
            median(cpu_speeds)
        );
    }
}
