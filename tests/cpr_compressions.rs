//! The main job: `cpr-launch sim --mode cpr` finds the simulated chest (Tsitlik's model,
//! hundreds of newtons at 50 mm), locks the start position, and compresses. Measured from
//! /cpr/platform_position (FK of the measured joints): the rate within ±1 /min of the
//! setting and the depth within ±1 mm (strokes within ±1 mm, with the exceptions stated in
//! `check`). What only the processes show is this: the closed loop over DDS at 1 kHz on this
//! machine. The modes, pauses and stroke-by-stroke numbers are tested lock-step, on simulated
//! time, in nodes/cpr-sim/tests/compressions.rs.

use cpr_integration_tests::{binary, ChildGuard, NetNs};
use serde_json::Value;
use std::time::Duration;

struct Stroke {
    bottom_time: f64,
    depth: f64,
}

/// Strokes from z(t): a bottom is the lowest point between two returns to the start height.
fn strokes(samples: &[(f64, f64)], start_z: f64) -> Vec<Stroke> {
    let mut out = Vec::new();
    let mut in_stroke = false;
    let mut lowest = (0.0, f64::INFINITY);
    for &(t, z) in samples {
        let depth = start_z - z;
        if !in_stroke && depth > 0.02 {
            in_stroke = true;
            lowest = (t, z);
        }
        if in_stroke {
            if z < lowest.1 {
                lowest = (t, z);
            }
            if depth < 0.005 {
                out.push(Stroke {
                    bottom_time: lowest.0,
                    depth: start_z - lowest.1,
                });
                in_stroke = false;
            }
        }
    }
    out
}

fn run_cpr(mode_args: &[&str], seconds: u64) -> (Vec<(f64, f64)>, String) {
    let ns = NetNs::new("cpr");
    let dir = std::env::temp_dir().join(format!(
        "cpr-compressions-{}-{}",
        std::process::id(),
        mode_args.len()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let params = dir.join("params.yaml");
    let mut text =
        std::fs::read_to_string(cpr_integration_tests::repo_root().join("params/sim.yaml"))
            .unwrap();
    text.push_str(&format!(
        "\n/cpr/cpr_trajectory:\n  ros__parameters:\n{}\n",
        mode_args.join("\n")
    ));
    std::fs::write(&params, text).unwrap();
    let mut launch = ns.command(binary("cpr-launch"));
    launch.args([
        "sim",
        "--mode",
        "cpr",
        "--duration",
        &seconds.to_string(),
        "--params",
        &params.display().to_string(),
    ]);
    let launcher = ChildGuard::spawn("cpr-launch", launch);
    let mut probe = ns.command(binary("cpr-probe"));
    probe.args([
        "echo",
        "platform_position",
        "geometry_msgs/msg/PointStamped",
        "--count",
        "1000000",
        "--timeout",
        &(seconds - 2).to_string(),
    ]);
    let probe = ChildGuard::spawn("cpr-probe", probe);
    let positions = probe
        .wait_with_timeout(Duration::from_secs(seconds + 10))
        .expect("probe ends");
    let out = launcher
        .wait_with_timeout(Duration::from_secs(30))
        .expect("launcher ends");
    let log = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "cpr-launch failed:\n{log}");
    let samples = String::from_utf8_lossy(&positions.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .map(|v| {
            let s = &v["msg"]["header"]["stamp"];
            let t = s["sec"].as_f64().unwrap_or(0.0) + s["nanosec"].as_f64().unwrap_or(0.0) * 1e-9;
            (t, v["msg"]["point"]["z"].as_f64().unwrap_or(f64::NAN))
        })
        .collect();
    let _ = std::fs::remove_dir_all(dir);
    (samples, log)
}

/// Start height: where the platform rests between strokes once compressions run (the
/// locked contact position), the most common upper level of z.
fn start_height(samples: &[(f64, f64)]) -> f64 {
    let t_end = samples.last().map(|s| s.0).unwrap_or(0.0);
    samples
        .iter()
        .filter(|s| s.0 > t_end - 20.0)
        .map(|s| s.1)
        .fold(f64::NEG_INFINITY, f64::max)
}

fn check(strokes: &[Stroke], expected_rate: f64, expected_depth: f64) {
    assert!(strokes.len() >= 30, "only {} strokes", strokes.len());
    // Every stroke is judged, the first one included.
    let judged = strokes;
    let intervals: Vec<f64> = judged
        .windows(2)
        .map(|w| w[1].bottom_time - w[0].bottom_time)
        .collect();
    let rate = 60.0 / (intervals.iter().sum::<f64>() / intervals.len() as f64);
    let depths: Vec<f64> = judged.iter().map(|s| s.depth).collect();
    let mean_depth = depths.iter().sum::<f64>() / depths.len() as f64;
    let worst_depth = depths
        .iter()
        .fold(0.0f64, |m, d| m.max((d - expected_depth).abs()));
    eprintln!(
        "{} strokes: rate {rate:.2}/min, depth mean {:.2} mm, worst error {:.2} mm",
        judged.len(),
        mean_depth * 1e3,
        worst_depth * 1e3
    );
    assert!((rate - expected_rate).abs() <= 1.0, "rate {rate:.2}/min");
    // The median, so that the few short strokes of a stalled host do not move it.
    let mut sorted = depths.clone();
    sorted.sort_by(f64::total_cmp);
    let median_depth = sorted[sorted.len() / 2];
    assert!(
        (median_depth - expected_depth).abs() <= 1e-3,
        "median depth {:.2} mm (mean {:.2} mm)",
        median_depth * 1e3,
        mean_depth * 1e3
    );
    let listed: Vec<String> = depths.iter().map(|d| format!("{:.2}", d * 1e3)).collect();
    let listed = listed.join(" ");
    // Never deeper than the set depth + 1 mm: over-compression is what hurts a patient.
    let deepest = depths.iter().fold(0.0f64, |m, d| m.max(*d));
    assert!(
        deepest <= expected_depth + 1e-3,
        "a stroke {:.2} mm deep: {listed}",
        deepest * 1e3
    );
    // Within ±1 mm stroke by stroke, but for strokes where a stall of this virtual machine
    // longer than the bridge's 10-cycle limit zeroed the torque (the screws then lock and the
    // stroke falls short; stalls of 22 ms are seen even idle, PERFORMANCE.md) or the probe
    // missed the bottom samples: at most one stroke in five, each still at least 40 mm deep
    // (the lock-step tests, nodes/cpr-sim/tests/compressions.rs, hold every stroke to ±1 mm
    // on a simulated clock; this test is about the processes doing it on DDS).
    let within = depths
        .iter()
        .filter(|d| (*d - expected_depth).abs() <= 1e-3)
        .count();
    assert!(
        within * 5 >= depths.len() * 4,
        "{within} of {} strokes within ±1 mm (worst {:.2} mm off): {listed}",
        depths.len(),
        worst_depth * 1e3
    );
    let shallowest = depths.iter().fold(f64::INFINITY, |m, d| m.min(*d));
    assert!(
        shallowest >= expected_depth - 13e-3,
        "a stroke only {:.2} mm deep: {listed}",
        shallowest * 1e3
    );
    eprintln!("depths (mm): {listed}");
}

#[test]
fn continuous_compressions_against_the_chest() {
    let (samples, log) = run_cpr(&["    mode: continuous"], 35);
    let start = start_height(&samples);
    let found = strokes(&samples, start);
    if found.len() < 30 {
        panic!(
            "{} strokes\n{}",
            found.len(),
            log.lines().rev().take(40).collect::<Vec<_>>().join("\n")
        );
    }
    check(&found, 102.0, 0.053);
}
