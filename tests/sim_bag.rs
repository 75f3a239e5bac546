//! The bag of a lock-step run (`cpr-sim run --record DIR`) is the bag the real stack's
//! recorder writes: `cpr-bag report` reviews it unchanged, and readers the project did not
//! write (Python `mcap` + `mcap-ros2-support`, `rosbags` with its RIHS01 type hashes) open
//! it; the same options and seed give a bit-identical bag. No DDS: nothing here opens a
//! participant.

use cpr_integration_tests::{bag_report, binary, mcap_read, rosbags_check};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The bag's simulated duration, s: the descent to the chest takes ≈ 1.5 s, the rest
/// compresses at 102 /min.
const SECONDS: f64 = 16.0;

struct Scratch(PathBuf);

impl Scratch {
    fn new(label: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("cpr-sim-bag-{label}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// One `cpr-sim run` into `bag`; its JSON summary line.
fn simulate(bag: &Path, extra: &[&str]) -> Value {
    let out = Command::new(binary("cpr-sim"))
        .args([
            "run",
            "--mode",
            "cpr",
            "--duration",
            &SECONDS.to_string(),
            "--record",
        ])
        .arg(bag)
        .args(extra)
        .output()
        .expect("cpr-sim runs");
    assert!(
        out.status.success(),
        "cpr-sim: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cpr-sim prints one JSON line")
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn the_same_options_and_seed_give_a_bit_identical_bag() {
    let scratch = Scratch::new("same");
    let faults = ["--fault", "drop=0.002,corrupt=0.001", "--seed", "11"];
    // The same directory name in two places: the file names inside derive from it.
    let (a, b) = (scratch.0.join("a/bag"), scratch.0.join("b/bag"));
    std::fs::create_dir_all(scratch.0.join("a")).unwrap();
    std::fs::create_dir_all(scratch.0.join("b")).unwrap();
    simulate(&a, &faults);
    simulate(&b, &faults);
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(
        fa.iter().map(|f| &f.0).collect::<Vec<_>>(),
        fb.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    assert!(
        fa.iter().any(|f| f.0.ends_with(".mcap")),
        "{:?}",
        fa.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        let first_difference = x.iter().zip(y).position(|(p, q)| p != q);
        assert!(
            x.len() == y.len() && first_difference.is_none(),
            "{name}: {} vs {} bytes, first difference at {first_difference:?}",
            x.len(),
            y.len()
        );
    }
    // Another seed is another run (the faults land elsewhere): the bag is not a constant.
    let c = scratch.0.join("c/bag");
    std::fs::create_dir_all(scratch.0.join("c")).unwrap();
    simulate(&c, &["--fault", "drop=0.002,corrupt=0.001", "--seed", "12"]);
    let mcap =
        |f: &[(String, Vec<u8>)]| f.iter().find(|f| f.0.ends_with(".mcap")).unwrap().1.clone();
    assert_ne!(mcap(&fa), mcap(&files(&c)), "seed 12 wrote seed 11's bag");
}

#[test]
fn cpr_bag_and_outside_readers_take_the_simulated_bag_as_a_recorded_one() {
    let scratch = Scratch::new("readers");
    let bag = scratch.0.join("bag");
    // An outside e-stop near the end: the bag has /cpr/estop too, and the review shows it.
    let summary = simulate(&bag, &["--fault", &format!("estop@{}s", SECONDS - 2.0)]);
    assert_eq!(summary["estop"], true, "{summary}");

    // cpr-bag report: the compressions the run made, at the set rate and depth.
    let report = bag_report(&bag);
    let cpr = &report["cpr"];
    assert_eq!(report["bag"]["complete"], true, "{}", report["bag"]);
    let compressions = cpr["compressions"].as_u64().unwrap();
    assert!(
        compressions.abs_diff(summary["compressions"].as_u64().unwrap()) <= 1 && compressions >= 20,
        "report {compressions}, run {summary}"
    );
    let rate = cpr["rate_per_min"]["mean"].as_f64().unwrap();
    let depth = cpr["depth_m"]["mean"].as_f64().unwrap();
    assert!((rate - 102.0).abs() <= 1.0, "rate {rate}");
    assert!((depth - 0.053).abs() <= 1e-3, "depth {depth}");
    assert!(
        cpr["depth_m"]["max"].as_f64().unwrap() <= 0.054,
        "{}",
        cpr["depth_m"]
    );
    // Stamps in simulated time: the bag spans the simulated seconds, not the wall time the
    // run took.
    let duration = report["duration_s"].as_f64().unwrap();
    assert!((duration - SECONDS).abs() < 0.1, "bag spans {duration} s");
    let loop_rate = report["control"]["loop_rate_hz"].as_f64().unwrap();
    assert!(
        (loop_rate - 1000.0).abs() < 5.0,
        "controller at {loop_rate} Hz"
    );

    // mcap + mcap-ros2-support decode every message; the stack's topics with their types
    // and QoS, and /clock.
    let read = mcap_read(&bag, &[]);
    let topics = &read["topics"];
    for (topic, type_name, _) in cpr_msgs::qos::CPR_TOPICS {
        if topic.starts_with("/cpr/teleop") {
            continue; // nobody teleoperates in this run
        }
        assert_eq!(
            topics[topic]["type"], *type_name,
            "{topic} in the bag: {}",
            topics[topic]
        );
        assert!(
            !topics[topic]["offered_qos_profiles"]
                .as_str()
                .unwrap_or("")
                .is_empty(),
            "{topic}"
        );
    }
    assert_eq!(topics["/clock"]["type"], "rosgraph_msgs/msg/Clock");
    assert_eq!(topics["/rosout"]["type"], "rcl_interfaces/msg/Log");
    let joint_states = topics["/cpr/joint_states"]["count"].as_f64().unwrap();
    assert!(
        (joint_states - 1000.0 * SECONDS).abs() < 0.01 * 1000.0 * SECONDS,
        "{joint_states} joint states in {SECONDS} s"
    );
    let clocks = topics["/clock"]["count"].as_f64().unwrap();
    assert!(
        (clocks - 100.0 * SECONDS).abs() <= 2.0,
        "{clocks} /clock messages"
    );
    // The state publisher's core: the URDF and /tf_static once (latched), /tf at its
    // 50 Hz of the joint states' stamps.
    assert_eq!(
        topics["/robot_description"]["count"], 1,
        "{}",
        topics["/robot_description"]
    );
    assert_eq!(topics["/tf_static"]["count"], 1, "{}", topics["/tf_static"]);
    let transforms = topics["/tf"]["count"].as_f64().unwrap();
    assert!(
        (transforms - 50.0 * SECONDS).abs() <= 2.0,
        "{transforms} /tf messages in {SECONDS} s"
    );

    // rosbags reads it and computes each topic's RIHS01 type hash from the bag's definition:
    // equal to the hash recorded for the topic (the checker exits 0 only then; `computed` is
    // null for types with a `char` field, which rosbags hashes differently from rosidl).
    let hashes = rosbags_check(&bag, &[]);
    let listed = hashes["topics"].as_array().expect("topics");
    assert!(listed.len() >= 10, "{hashes}");
    for t in listed {
        assert!(
            t["computed"].is_null() || t["digest"] == t["computed"],
            "{t}"
        );
        assert!(t["decoded"].as_u64() > Some(0), "{t}");
    }
}
