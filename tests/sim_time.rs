//! `use_sim_time` as a ROS 2 simulation launch uses it: `cpr-launch sim --speed 0.5` runs the
//! simulator at half speed, the simulator publishes /clock, and every node follows it.
//! Checked from outside: a Cyclone DDS participant (tests/support/cyclone_peer.py `sim-time`)
//! sees /clock advance at half the wall rate and the joint states stamped in its time; the
//! bag the run records spans the simulated seconds, and `cpr-bag report` finds the
//! compressions at the set rate and depth in simulated time (102 /min, 53 mm: at half speed,
//! 51 a wall minute).

use cpr_integration_tests::{bag_report, binary, mcap_read, python_peer, ChildGuard, NetNs};
use serde_json::Value;
use std::time::Duration;

const WALL_SECONDS: f64 = 30.0;
const SPEED: f64 = 0.5;

#[test]
fn at_half_speed_the_nodes_follow_clock_and_compress_at_the_rate_in_simulated_time() {
    let ns = NetNs::new("sim-time");
    let dir = std::env::temp_dir().join(format!("cpr-sim-time-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let bag = dir.join("bag");
    let mut launch = ns.command(binary("cpr-launch"));
    launch
        .args(["sim", "--mode", "cpr", "--speed", "0.5", "--duration"])
        .arg(WALL_SECONDS.to_string())
        .arg("--record")
        .arg(&bag);
    let launcher = ChildGuard::spawn("cpr-launch", launch);
    // Mid-run: what an outside participant sees.
    std::thread::sleep(Duration::from_secs(12));
    let mut peer = python_peer(&ns, "cyclone_peer.py");
    peer.args(["sim-time", "--duration", "4"]);
    let seen = ChildGuard::spawn("cyclone_peer sim-time", peer)
        .wait_with_timeout(Duration::from_secs(60))
        .expect("cyclone_peer.py sim-time finished");
    let out = launcher
        .wait_with_timeout(Duration::from_secs(WALL_SECONDS as u64 + 40))
        .expect("launcher ends");
    let log = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "cpr-launch failed:\n{log}");
    let text = String::from_utf8_lossy(&seen.stdout).to_string();
    let seen: Value = serde_json::from_str(text.lines().last().unwrap_or("null"))
        .unwrap_or_else(|e| panic!("sim-time: {e}: {text}"));
    eprintln!("seen from Cyclone DDS: {seen}");

    // /clock at half the wall rate, from near zero (the simulation's start), not the epoch.
    let rate = seen["clock_rate"].as_f64().unwrap_or(0.0);
    assert!((rate - SPEED).abs() < 0.05, "/clock rate {rate}: {seen}");
    let clock = seen["last_clock_s"].as_f64().unwrap_or(f64::NAN);
    assert!(clock > 3.0 && clock < 20.0, "/clock at {clock} s: {seen}");
    // Joint states stamped in /clock's time: within 50 ms of it (wall stamps would be
    // 1.8e9 s off).
    let lag = &seen["lag_s"];
    assert!(seen["joint_states"].as_u64().unwrap_or(0) > 500, "{seen}");
    assert!(
        lag["median"].as_f64().unwrap_or(f64::NAN).abs() < 0.01
            && lag["min"].as_f64().unwrap_or(f64::NAN) > -0.05
            && lag["max"].as_f64().unwrap_or(f64::NAN) < 0.05,
        "joint state stamp vs /clock: {lag}"
    );

    let report = bag_report(&bag);
    eprintln!("bag: {} s; cpr {}", report["duration_s"], report["cpr"]);
    // The bag spans the simulated time of the run: about half the wall time.
    let span = report["duration_s"].as_f64().unwrap_or(0.0);
    assert!(
        span > 0.4 * WALL_SECONDS && span < 0.6 * WALL_SECONDS,
        "bag spans {span} s of a {WALL_SECONDS} s run at speed {SPEED}"
    );
    let cpr = &report["cpr"];
    let compressions = cpr["compressions"].as_u64().unwrap_or(0);
    assert!(compressions >= 10, "{cpr}");
    let rate = cpr["rate_per_min"]["mean"].as_f64().unwrap_or(0.0);
    assert!(
        (rate - 102.0).abs() <= 1.5,
        "rate {rate} /min in simulated time: {cpr}"
    );
    let depth = cpr["depth_m"]["median"]
        .as_f64()
        .or(cpr["depth_m"]["mean"].as_f64())
        .unwrap_or(0.0);
    assert!((depth - 0.053).abs() <= 1.5e-3, "depth {depth}: {cpr}");

    // /clock is in the bag, as `ros2 bag record` keeps it, and mcap-ros2-support decodes
    // it: logged at the simulated time of its reception, so never before the time it
    // carries (less 20 ms: the recorder's own /clock reader may be a message behind; the
    // first, 100 ms: it may be logged at 0, before that reader had one), the last within
    // 50 ms of it (the first may wait for the new topic's set-up, as long as 0.5 s).
    let read = mcap_read(&bag, &["/clock"]);
    let clock = &read["topics"]["/clock"];
    assert_eq!(clock["type"], "rosgraph_msgs/msg/Clock", "{clock}");
    assert!(clock["count"].as_u64().unwrap_or(0) > 100, "{clock}");
    let seconds = |t: &Value| {
        t["sec"].as_f64().unwrap_or(f64::NAN) + t["nanosec"].as_f64().unwrap_or(f64::NAN) * 1e-9
    };
    for (value, logged, least, most) in [
        ("first", "first_log_time", -0.1, 0.5),
        ("last", "last_log_time", -0.02, 0.05),
    ] {
        let late =
            clock[logged].as_f64().unwrap_or(f64::NAN) * 1e-9 - seconds(&clock[value]["clock"]);
        assert!(
            late > least && late < most,
            "{value} /clock logged {late} s after the time it carries: {clock}"
        );
    }
    // Recorded from the start (the recorder starts first; its reader matches within a few
    // wall seconds) to the end (the bag starts at 0 or later, so its end is at `span` or
    // later).
    let first = seconds(&clock["first"]["clock"]);
    let last_logged = clock["last_log_time"].as_f64().unwrap_or(f64::NAN) * 1e-9;
    assert!(
        first < 5.0 && last_logged > span - 0.5,
        "/clock recorded from {first} s to {last_logged} s of the bag's {span} s: {clock}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
