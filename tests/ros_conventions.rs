//! Three ROS 2 conventions an integrator relies on, checked from outside with Eclipse Cyclone
//! DDS's Python binding (tests/support/cyclone_peer.py), rosbags and mcap, each test in a
//! private network namespace:
//! - the parameter services serve the declared descriptors (`ros2 param describe`);
//! - /rosout keeps rcl's history for late joiners, with the call site of each line;
//! - type hashes (RIHS01): in bags as rosbag2 writes them, and (not possible with RustDDS
//!   0.15, see the last test) in the USER_DATA of each endpoint as rmw announces it.

use cpr_integration_tests::{binary, python_peer, repo_root, ChildGuard, NetNs};
use cpr_msgs::RosMessage;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const SIGINT: i32 = 2;

/// Runs the Cyclone DDS peer with `args` in `ns` and returns its JSON line.
fn peer(ns: &NetNs, args: &[&str], timeout: Duration) -> Value {
    let mut c = python_peer(ns, "cyclone_peer.py");
    c.args(args);
    let out = ChildGuard::spawn("cyclone_peer", c)
        .wait_with_timeout(timeout)
        .expect("cyclone_peer.py finished");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    serde_json::from_str(text.lines().last().unwrap_or("null")).unwrap_or_else(|e| {
        panic!(
            "cyclone_peer.py {args:?}: {e}: {text}{}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// Stops a node with SIGINT; its stderr (for messages of failed assertions).
fn stop(node: ChildGuard) -> String {
    node.signal(SIGINT);
    node.wait_with_timeout(Duration::from_secs(5))
        .map(|o| String::from_utf8_lossy(&o.stderr).into_owned())
        .unwrap_or_default()
}

fn descriptor<'a>(described: &'a Value, name: &str) -> &'a Value {
    described
        .as_array()
        .and_then(|a| a.iter().find(|d| d["name"] == name))
        .unwrap_or_else(|| panic!("no descriptor of {name} in {described}"))
}

/// `ros2 param describe /cpr/cpr_controller ...` as a Cyclone DDS client asks it:
/// DescribeParameters gives the controller's declarations (README "Controller parameters"),
/// and GetParameters, GetParameterTypes, ListParameters and SetParameters answer from the
/// same store (a read-only parameter refused with the reason, a change taken and published
/// on /parameter_events).
#[test]
fn a_cyclone_client_gets_the_declared_descriptions_ranges_and_read_only_flags() {
    let ns = NetNs::new("describe");
    let params = repo_root().join("params/sim.yaml");
    let mut c = ns.command(binary("cpr-controller"));
    c.args(["--ros-args", "--params-file"]).arg(&params);
    let controller = ChildGuard::spawn("cpr-controller", c);
    let r = peer(
        &ns,
        &[
            "params",
            "/cpr/cpr_controller",
            "--describe",
            "kp",
            "rate_hz",
            "torque_limit",
            "load_compensation",
            "geometry.leg_length",
            "use_sim_time",
            "no_such",
            "--types",
            "kp",
            "load_compensation",
            "no_such",
            "--get",
            "kp",
            "rate_hz",
            "--list",
            "--set",
            "rate_hz=500.0",
            "kp=600.0",
        ],
        Duration::from_secs(40),
    );
    let logs = stop(controller);
    assert_eq!(r["ok"], true, "{r}\n{logs}");
    let d = &r["describe"];
    // rcl_interfaces/msg/ParameterType: 1 bool, 3 double, 0 not set.
    let kp = descriptor(d, "kp");
    assert_eq!(kp["type"], 3, "{kp}");
    assert_eq!(kp["description"], "K_P of eq 31 (1/s²), the paper's 625");
    assert_eq!(kp["read_only"], false);
    assert_eq!(kp["dynamic_typing"], false);
    assert_eq!(
        kp["floating_point_range"],
        json!([{"from_value": 0.0, "to_value": 1e7, "step": 0.0}])
    );
    assert_eq!(kp["integer_range"], json!([]));
    let rate = descriptor(d, "rate_hz");
    assert_eq!(rate["read_only"], true, "{rate}");
    assert_eq!(
        rate["description"],
        "nominal control rate (Hz): the joint-state rate"
    );
    assert_eq!(
        rate["floating_point_range"],
        json!([{"from_value": 10.0, "to_value": 20000.0, "step": 0.0}])
    );
    let limit = descriptor(d, "torque_limit");
    assert_eq!(limit["description"], "per-axis torque saturation (N·m)");
    assert_eq!(
        limit["floating_point_range"],
        json!([{"from_value": 1e-4, "to_value": 100.0, "step": 0.0}])
    );
    let comp = descriptor(d, "load_compensation");
    assert_eq!(comp["type"], 1, "{comp}");
    assert_eq!(comp["floating_point_range"], json!([]));
    let leg = descriptor(d, "geometry.leg_length");
    assert_eq!(leg["read_only"], true, "{leg}");
    assert_eq!(
        leg["description"],
        "robot model (SI units; see params/prototype.yaml)"
    );
    let sim_time = descriptor(d, "use_sim_time");
    assert_eq!(sim_time["type"], 1, "{sim_time}");
    assert_eq!(sim_time["read_only"], true, "{sim_time}");
    assert_eq!(descriptor(d, "no_such")["type"], 0);

    assert_eq!(r["types"], json!([3, 1, 0]), "{r}");
    assert_eq!(
        r["get"],
        json!([{"type": 3, "value": 625.0}, {"type": 3, "value": 1000.0}]),
        "{r}"
    );
    let names: Vec<&str> = r["list"]["names"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(Value::as_str)
        .collect();
    for name in ["kp", "kd", "rate_hz", "geometry.leg_length", "use_sim_time"] {
        assert!(names.contains(&name), "{name} not listed: {names:?}");
    }
    assert!(
        r["list"]["prefixes"]
            .as_array()
            .unwrap()
            .contains(&json!("geometry")),
        "{r}"
    );
    // The read-only rate is refused with the reason; the gain is taken.
    assert_eq!(r["set"][0]["successful"], false, "{r}");
    let reason = r["set"][0]["reason"].as_str().unwrap_or_default();
    assert!(
        reason.contains("rate_hz") && reason.contains("read-only"),
        "{reason}"
    );
    assert_eq!(
        r["set"][1],
        json!({"successful": true, "reason": ""}),
        "{r}"
    );
    // And announced on /parameter_events, as rclcpp does; the refused one is not.
    assert_eq!(
        r["events"],
        json!([{"changed": {"kp": {"type": 3, "value": 600.0}}, "new": 0, "deleted": 0}]),
        "{r}"
    );
}

/// The line number of the logging call that logs `text` in `file` (the line of the call
/// itself, also when the text is on a line of its own below it).
fn call_line(file: &Path, text: &str) -> u32 {
    let source = std::fs::read_to_string(file).unwrap();
    let lines: Vec<&str> = source.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.contains(text))
        .unwrap_or_else(|| panic!("{text} not in {}", file.display()));
    let call = (0..=at)
        .rev()
        .find(|&i| lines[i].contains("log.info(") || lines[i].contains("log_info!("))
        .unwrap_or_else(|| panic!("no logging call above {text}"));
    call as u32 + 1
}

/// A node logs a few lines while one tool reads /rosout (as a recorder or rqt_console
/// would); a second reader that joins only later, with rcl's QoS (reliable, transient local,
/// keep last 1000, lifespan 10 s), still receives every one of them, each with the file and
/// line of its call and, for the `log_info!` macro, its function; and the writer offers
/// rcl's QoS. RustDDS trims a writer's history to its depth once every reader has
/// acknowledged it (every 6 s, rtps/writer.rs `handle_cache_cleaning`): ros2-client's own
/// keep-last-1 writer then keeps only the newest line for the late joiner.
#[test]
fn a_late_rosout_reader_gets_every_earlier_line_with_its_call_site() {
    let ns = NetNs::new("rosout");
    let node = ChildGuard::spawn("demo_node", ns.command(binary("demo_node")));
    let mut early = python_peer(&ns, "cyclone_peer.py");
    early.args(["rosout", "--duration", "16", "--node", "cpr.cpr_demo"]);
    let early = ChildGuard::spawn("early rosout reader", early);
    // Two run-time changes: two lines ("amplitude now ..."), read by the early reader.
    let set = peer(
        &ns,
        &[
            "params",
            "/cpr/cpr_demo",
            "--set",
            "amplitude=0.75",
            "amplitude=1.25",
        ],
        Duration::from_secs(30),
    );
    assert_eq!(set["set"][1]["successful"], true, "{set}");
    // Past a cleaning of the writer's history, yet within the 10 s lifespan of the lines.
    std::thread::sleep(Duration::from_millis(7500));
    let r = peer(
        &ns,
        &["rosout", "--duration", "2", "--node", "cpr.cpr_demo"],
        Duration::from_secs(20),
    );
    let early = early
        .wait_with_timeout(Duration::from_secs(30))
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    let logs = stop(node);
    assert!(early.contains("amplitude now 1.25"), "{early}\n{logs}");
    assert_eq!(r["ok"], true, "{r}\n{logs}");
    let joined_at = r["joined_at"].as_f64().unwrap();
    let records = r["records"].as_array().unwrap();
    let source = repo_root().join("nodes/cpr-ros/examples/demo_node.rs");
    let find = |text: &str| {
        records
            .iter()
            .find(|m| m["msg"].as_str().is_some_and(|s| s.contains(text)))
            .unwrap_or_else(|| panic!("no /rosout line with {text:?}: {r}\n{logs}"))
    };
    let first = find("amplitude now 0.75");
    let second = find("amplitude now 1.25");
    let macro_line = call_line(&source, "amplitude now {amplitude}");
    for m in [first, second] {
        assert_eq!(m["file"], "nodes/cpr-ros/examples/demo_node.rs", "{m}");
        assert_eq!(m["line"], macro_line, "{m}");
        assert_eq!(m["function"], "demo_node::run", "{m}");
        assert_eq!(m["level"], 20, "{m}");
        assert_eq!(m["name"], "cpr.cpr_demo", "{m}");
        // Logged seconds before the reader existed: delivered from the writer's history.
        assert!(
            m["stamp"].as_f64().unwrap() < joined_at - 5.0,
            "{m} {joined_at}"
        );
    }
    // In the order logged.
    let index = |m: &Value| records.iter().position(|x| x == m).unwrap();
    assert!(index(first) < index(second));
    // A method call (no macro) has file and line, no function. The start-up line may have
    // outlived its 10 s lifespan by now; the early reader saw it.
    let early: Value = serde_json::from_str(early.trim()).unwrap_or(Value::Null);
    let up = early["records"]
        .as_array()
        .and_then(|a| {
            a.iter().find(|m| {
                m["msg"]
                    .as_str()
                    .is_some_and(|s| s.contains("up: rate 50 Hz"))
            })
        })
        .unwrap_or_else(|| panic!("no start-up line: {early}"));
    assert_eq!(up["file"], "nodes/cpr-ros/examples/demo_node.rs", "{up}");
    assert_eq!(up["line"], call_line(&source, "up: rate"), "{up}");
    assert_eq!(up["function"], "", "{up}");

    // The writer as discovery shows it: rcl's reliability, durability and lifespan (the
    // history depth is not part of the DDS publication data).
    let writers = r["writers"].as_array().unwrap();
    assert_eq!(writers.len(), 1, "one /rosout writer per node: {r}");
    let qos = &writers[0]["qos"];
    assert_eq!(qos["Reliability"]["kind"], "Reliable", "{qos}");
    assert_eq!(qos["Durability"]["kind"], "TransientLocal", "{qos}");
    assert_eq!(qos["Lifespan"]["lifespan"], 10_000_000_000_u64, "{qos}");
}

/// Runs `script` (a Python checker of bags) on `bag`; its JSON line.
fn python_check(script: &Path, args: &[&str], bag: &Path) -> (bool, Value) {
    let out = Command::new("python3")
        .arg(script)
        .args(args)
        .arg(bag)
        .output()
        .expect("run python3");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let json = serde_json::from_str(text.trim()).unwrap_or(Value::Null);
    assert!(
        !json.is_null(),
        "{} {args:?}: {text}{}",
        script.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), json)
}

/// A recorded bag holds the RIHS01 hash of every topic's type where rosbag2 (Jazzy) keeps
/// it (metadata.yaml `type_description_hash`, MCAP channel `topic_type_hash`), equal to the
/// hash rosbags computes from the definition in the bag; rosbags and mcap read the bag.
#[test]
fn a_recorded_bag_carries_each_topics_type_hash_where_rosbag2_keeps_it() {
    let ns = NetNs::new("baghash");
    let dir = std::env::temp_dir().join(format!("cpr-baghash-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let bag: PathBuf = dir.join("bag");
    let node = ChildGuard::spawn("demo_node", ns.command(binary("demo_node")));
    let mut c = ns.command(binary("cpr-recorder"));
    c.args(["--ros-args", "-p", &format!("output:={}", bag.display())]);
    let recorder = ChildGuard::spawn("cpr-recorder", c);
    std::thread::sleep(Duration::from_secs(4));
    let recorder_log = stop(recorder);
    let node_log = stop(node);

    let (ok, report) = python_check(
        &repo_root().join("nodes/rosbag2-mcap/tests/rosbags_check.py"),
        &[],
        &bag,
    );
    assert!(ok, "{report}\n{recorder_log}\n{node_log}");
    let topics = report["topics"].as_array().unwrap();
    let hash_of = |topic: &str| {
        topics
            .iter()
            .find(|t| t["topic"] == topic)
            .unwrap_or_else(|| panic!("{topic} not recorded: {report}"))
    };
    for (topic, hash) in [
        (
            "/cpr/joint_states",
            cpr_msgs::sensor_msgs::JointState::type_hash(),
        ),
        ("/cpr/status", cpr_msgs::CprStatus::type_hash()),
        ("/rosout", cpr_msgs::rcl_interfaces::Log::type_hash()),
    ] {
        let t = hash_of(topic);
        assert_eq!(t["digest"], hash.as_str(), "{t}");
        assert_eq!(t["computed"], hash.as_str(), "{t}");
        assert!(t["decoded"].as_u64().unwrap() > 0, "{t}");
    }
    // The existing mcap checker (mcap + mcap-ros2-support) still reads every message.
    let (ok, read) = python_check(
        &repo_root().join("tests/support/mcap_interop.py"),
        &["read"],
        &bag,
    );
    assert!(ok, "{read}");
    assert!(read["topics"]["/cpr/joint_states"]["count"].as_u64() > Some(0));
    let _ = std::fs::remove_dir_all(&dir);
}

/// rmw_fastrtps and rmw_cyclonedds announce each reader and writer with
/// `typehash=RIHS01_<hash>;` in its USER_DATA QoS (rmw_dds_common's
/// `encode_type_hash_for_user_data_qos`), which `ros2 topic info -v` shows as the type hash.
///
/// Not possible with RustDDS 0.15.1 without changing it: its `QosPolicies` has no user
/// data (src/dds/qos.rs: `UserData` is commented out at line 38 and in the `policy` module
/// at line 797), and the discovery data of local endpoints is built with empty user data
/// (src/discovery/sedp_messages.rs:813 for writers, src/discovery/discovery_db.rs:673 for
/// readers) and serialized without it (`user_data: _` at sedp_messages.rs:959 and :501).
/// Remove the `ignore` when RustDDS can carry it and `RosNode` sets it.
#[test]
#[ignore = "RustDDS 0.15.1 cannot send USER_DATA (see the doc comment)"]
fn our_joint_states_writer_announces_its_type_hash_in_user_data() {
    let ns = NetNs::new("typehash");
    let node = ChildGuard::spawn("demo_node", ns.command(binary("demo_node")));
    let r = peer(
        &ns,
        &["endpoints", "rt/cpr/joint_states", "--timeout", "10"],
        Duration::from_secs(20),
    );
    let logs = stop(node);
    assert_eq!(r["ok"], true, "{r}\n{logs}");
    let writer = &r["writers"][0];
    assert_eq!(writer["type_name"], "sensor_msgs::msg::dds_::JointState_");
    let expected = format!(
        "typehash={};",
        cpr_msgs::sensor_msgs::JointState::type_hash()
    );
    assert!(
        writer["user_data"]
            .as_str()
            .is_some_and(|u| u.contains(&expected)),
        "{writer}"
    );
}
