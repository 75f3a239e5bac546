//! `cpr-state-publisher` on the simulated stack (one stack, one network namespace): what a
//! viewer (RViz2, Foxglove) and a recorder that start after it receive. /robot_description
//! and /tf_static reach late joiners (transient local), yourdfpy reads the URDF and finds
//! /tf_static and /tf consistent with its joints (tests/support/tf_urdf_check.py), /tf comes at
//! `publish_frequency` with every moving link, the platform composed from the transforms is
//! where /cpr/platform_position (FK in cpr-ik) puts it at the same stamp, and a recorder started
//! later records /tf, /tf_static and /robot_description in a bag that the Python
//! `mcap-ros2-support` decoder reads (tests/support/mcap_interop.py).

use cpr_integration_tests::{binary, repo_root, ChildGuard, ControllerForm, Stack};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};
use std::process::Command;
use std::time::Duration;

/// Not the default (50 Hz), so the test sees the parameter applied.
const PUBLISH_FREQUENCY: f64 = 40.0;
/// The frames of the moving joints' children (nodes/cpr-description/README.md).
const MOVING_LINKS: [&str; 12] = [
    "nut_1",
    "nut_2",
    "nut_3",
    "leg_1_cross",
    "leg_1",
    "leg_2_cross",
    "leg_2",
    "leg_3_cross",
    "leg_3",
    "platform_slide_x",
    "platform_slide_y",
    "platform",
];
const PIP: &str = "pip install yourdfpy==0.0.60 mcap mcap-ros2-support zstandard";

fn stamp_ns(header: &Value) -> i64 {
    header["stamp"]["sec"].as_i64().unwrap() * 1_000_000_000
        + header["stamp"]["nanosec"].as_i64().unwrap()
}

fn isometry(t: &Value) -> Isometry3<f64> {
    let v = &t["transform"]["translation"];
    let q = &t["transform"]["rotation"];
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap();
    Isometry3::from_parts(
        Translation3::new(f(v, "x"), f(v, "y"), f(v, "z")),
        UnitQuaternion::from_quaternion(Quaternion::new(
            f(q, "w"),
            f(q, "x"),
            f(q, "y"),
            f(q, "z"),
        )),
    )
}

/// The pose of `frame` in `cpr_base`, composed from the transforms as a tf2 listener does.
fn in_base(frame: &str, transforms: &[&Value]) -> Isometry3<f64> {
    let by_child: HashMap<&str, &Value> = transforms
        .iter()
        .map(|t| (t["child_frame_id"].as_str().unwrap(), *t))
        .collect();
    let mut pose = Isometry3::identity();
    let mut frame = frame;
    while frame != "cpr_base" {
        let t = by_child
            .get(frame)
            .unwrap_or_else(|| panic!("no transform to {frame}"));
        pose = isometry(t) * pose;
        frame = t["header"]["frame_id"].as_str().unwrap();
    }
    pose
}

fn python(script: &str, args: &[&std::path::Path]) -> Value {
    let script = repo_root().join("tests/support").join(script);
    let out = Command::new("python3")
        .arg(&script)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run python3 ({e}): install Python 3 and `{PIP}`"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.code() == Some(3) {
        panic!("Python packages missing: `{PIP}`\n{stderr}");
    }
    assert!(
        out.status.success(),
        "{} failed: {stderr}",
        script.display()
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{}: output is not JSON ({e})", script.display()))
}

#[test]
fn viewers_and_recorders_that_join_late_see_the_robot_where_fk_puts_it() {
    // Compressions against the simulated chest, so the platform moves (~0.1 m/s) and a stamp
    // off by one joint state would put it 1e-4 m away. (Without a chest the auto start
    // descends at 10 mm/s and stops at the bottom of the workspace: a loaded machine's late
    // start saw the platform at rest there.)
    let mut stack = Stack::compressing("robot-state", ControllerForm::Separate);
    stack.start_node(
        "state-publisher",
        "cpr-state-publisher",
        &["-p", &format!("publish_frequency:={PUBLISH_FREQUENCY:?}")],
    );
    // Everything below joins after the publisher sent /robot_description and /tf_static (the
    // tests pass as well if it is slower: the two topics are latched either way).
    std::thread::sleep(Duration::from_secs(2));
    let bag = stack.run_dir.join("bag");
    let mut recorder = stack.ns.command(binary("cpr-recorder"));
    recorder.args(["--ros-args", "-p", &format!("output:={}", bag.display())]);
    let recorder = ChildGuard::spawn("cpr-recorder", recorder);

    let (description, statics, tf, positions) = std::thread::scope(|s| {
        let description =
            s.spawn(|| stack.echo("/robot_description", "std_msgs/msg/String", 1, 10.0));
        let statics = s.spawn(|| stack.echo("/tf_static", "tf2_msgs/msg/TFMessage", 1, 10.0));
        let tf = s.spawn(|| stack.echo("/tf", "tf2_msgs/msg/TFMessage", 200, 10.0));
        let positions = s.spawn(|| {
            stack.echo(
                "/cpr/platform_position",
                "geometry_msgs/msg/PointStamped",
                3000,
                5.0,
            )
        });
        (
            description.join().unwrap(),
            statics.join().unwrap(),
            tf.join().unwrap(),
            positions.join().unwrap(),
        )
    });
    recorder.signal(2);
    let recorded = recorder.wait_with_timeout(Duration::from_secs(15));
    let logs = stack.stop_and_collect_logs();

    // Late joiners get the latched URDF and fixed transforms.
    assert_eq!(description.len(), 1, "no /robot_description\n{logs}");
    assert_eq!(statics.len(), 1, "no /tf_static\n{logs}");
    let urdf = description[0]["msg"]["data"].as_str().unwrap();
    let sim_params = repo_root().join("params/sim.yaml");
    let params = cpr_description::params_from_yaml(
        &std::fs::read_to_string(&sim_params).unwrap(),
        "params/sim.yaml",
    )
    .unwrap();
    assert!(
        urdf == cpr_description::urdf(&params).unwrap(),
        "/robot_description is not the URDF of params/sim.yaml's robot"
    );
    let static_transforms: Vec<&Value> = statics[0]["msg"]["transforms"]
        .as_array()
        .unwrap()
        .iter()
        .collect();
    assert_eq!(static_transforms.len(), 3, "{}", statics[0]);

    // /tf: every moving link in each message, at the configured rate (by arrival and by
    // stamp), each message stamped alike.
    assert!(tf.len() >= 160, "{} /tf messages in 10 s\n{logs}", tf.len());
    for m in &tf {
        let frames: Vec<&str> = m["msg"]["transforms"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t["child_frame_id"].as_str().unwrap())
            .collect();
        assert_eq!(frames, MOVING_LINKS, "{m}");
        let stamps: Vec<i64> = m["msg"]["transforms"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| stamp_ns(&t["header"]))
            .collect();
        assert!(stamps.iter().all(|s| *s == stamps[0]));
    }
    // By arrival after the first second: the first messages can come in a burst while the
    // reliable reader catches up on a loaded host.
    let arrivals: Vec<f64> = tf.iter().map(|m| m["t"].as_f64().unwrap()).collect();
    let steady: Vec<f64> = arrivals
        .iter()
        .copied()
        .filter(|t| *t >= arrivals[0] + 1.0)
        .collect();
    let arrival_rate = (steady.len() - 1) as f64 / (steady[steady.len() - 1] - steady[0]);
    let stamp = |m: &Value| stamp_ns(&m["msg"]["transforms"][0]["header"]);
    let stamp_rate =
        (tf.len() - 1) as f64 / ((stamp(tf.last().unwrap()) - stamp(&tf[0])) as f64 * 1e-9);
    println!("/tf: {arrival_rate:.2} Hz by arrival, {stamp_rate:.2} Hz by stamp");
    for rate in [arrival_rate, stamp_rate] {
        assert!(
            (rate - PUBLISH_FREQUENCY).abs() <= 0.2 * PUBLISH_FREQUENCY,
            "/tf at {rate} Hz, configured {PUBLISH_FREQUENCY} Hz"
        );
    }

    // The platform composed from /tf_static + /tf is where cpr-ik's FK put it at that stamp.
    let by_stamp: BTreeMap<i64, Vector3<f64>> = positions
        .iter()
        .map(|m| {
            let p = &m["msg"]["point"];
            (
                stamp_ns(&m["msg"]["header"]),
                Vector3::new(
                    p["x"].as_f64().unwrap(),
                    p["y"].as_f64().unwrap(),
                    p["z"].as_f64().unwrap(),
                ),
            )
        })
        .collect();
    let mut matched = 0;
    let mut worst: f64 = 0.0;
    let mut travel: f64 = 0.0;
    let mut previous: Option<Vector3<f64>> = None;
    for m in &tf {
        let mut transforms = static_transforms.clone();
        transforms.extend(m["msg"]["transforms"].as_array().unwrap());
        let platform = in_base("platform", &transforms).translation.vector;
        if let Some(p) = previous {
            travel = travel.max((platform - p).norm());
        }
        previous = Some(platform);
        if let Some(fk) = by_stamp.get(&stamp(m)) {
            matched += 1;
            worst = worst.max((platform - fk).norm());
        }
    }
    println!(
        "{matched} of {} /tf messages matched a /cpr/platform_position stamp; worst {worst:.3e} m",
        tf.len()
    );
    assert!(
        matched >= 20,
        "only {matched} /tf stamps among {} platform positions",
        positions.len()
    );
    assert!(worst < 1e-6, "platform off FK by {worst} m");
    assert!(
        travel > 1e-4,
        "the platform did not move ({travel} m per /tf)"
    );

    // yourdfpy: the URDF is valid, and /tf_static + /tf are motions of its joints.
    let dir = stack.run_dir.join("urdf-check");
    std::fs::create_dir_all(&dir).unwrap();
    let urdf_file = dir.join("robot.urdf");
    std::fs::write(&urdf_file, urdf).unwrap();
    let transforms_file = dir.join("transforms.json");
    let mut all = static_transforms.clone();
    all.extend(tf.last().unwrap()["msg"]["transforms"].as_array().unwrap());
    std::fs::write(&transforms_file, serde_json::to_string(&all).unwrap()).unwrap();
    let check = python("tf_urdf_check.py", &[&urdf_file, &transforms_file]);
    assert_eq!(check["links"], 16, "{check}");
    assert_eq!(check["transforms"], 15, "{check}");
    assert!(check["max_error"].as_f64().unwrap() < 1e-9, "{check}");

    // A rate out of range: one line naming it, exit 2.
    let mut bad = stack.ns.command(binary("cpr-state-publisher"));
    bad.args(["--ros-args", "-p", "publish_frequency:=0.0"]);
    let bad = ChildGuard::spawn("bad-rate", bad)
        .wait_with_timeout(Duration::from_secs(10))
        .expect("a refused start ends");
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("publish_frequency"), "{stderr}");

    // The late recorder's bag, read by the Python mcap-ros2-support decoder.
    let recorded = recorded.expect("the recorder ends within 15 s of SIGINT");
    assert!(
        recorded.status.success(),
        "recorder: {}",
        String::from_utf8_lossy(&recorded.stderr)
    );
    let read = python("mcap_interop.py", &[std::path::Path::new("read"), &bag]);
    let topics = &read["topics"];
    for (topic, type_name) in [
        ("/robot_description", "std_msgs/msg/String"),
        ("/tf_static", "tf2_msgs/msg/TFMessage"),
        ("/tf", "tf2_msgs/msg/TFMessage"),
    ] {
        assert_eq!(
            topics[topic]["type"], type_name,
            "{topic}: {}",
            topics[topic]
        );
    }
    for latched in ["/robot_description", "/tf_static"] {
        assert_eq!(
            topics[latched]["count"], 1,
            "{latched}: {}",
            topics[latched]
        );
        let qos = topics[latched]["offered_qos_profiles"].as_str().unwrap();
        assert!(qos.contains("transient_local"), "{latched}: {qos}");
    }
    assert_eq!(topics["/robot_description"]["first"]["data"], urdf);
    assert_eq!(
        topics["/tf_static"]["first"]["transforms"],
        statics[0]["msg"]["transforms"]
    );
    let recorded_tf = topics["/tf"]["count"].as_u64().unwrap();
    assert!(recorded_tf >= 80, "{recorded_tf} /tf messages in the bag");
    let last = &topics["/tf"]["last"]["transforms"];
    assert_eq!(last.as_array().unwrap().len(), MOVING_LINKS.len());
    let frames: Vec<&str> = last
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["child_frame_id"].as_str().unwrap())
        .collect();
    assert_eq!(frames, MOVING_LINKS);
}
