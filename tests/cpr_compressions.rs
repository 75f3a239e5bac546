//! The main job: `cpr-launch sim --mode cpr` finds the simulated chest (Tsitlik's model,
//! hundreds of newtons at 50 mm), locks the start position, and compresses. Measured from
//! /cpr/platform_position (FK of the measured joints): the rate within ±1 /min of the
//! setting and the depth within ±1 mm (strokes within ±1 mm, with the exceptions stated in
//! `check`). What only the processes show is this: the closed loop over DDS at 1 kHz on this
//! machine. The modes, pauses and stroke-by-stroke numbers are tested lock-step, on simulated
//! time, in nodes/cpr-sim/tests/compressions.rs.

use cpr_integration_tests::compressions::{check, start_height, strokes};
use cpr_integration_tests::{binary, ChildGuard, NetNs};
use serde_json::Value;
use std::time::Duration;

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
    check(&found, 102.0, 0.053, 30);
}
