//! DDS interoperability against Eclipse Cyclone DDS (Python binding), and domain isolation.
//! Each test runs its processes in a private network namespace.

use cpr_integration_tests::{binary, python_peer, ChildGuard, NetNs};
use std::time::Duration;

const SIGINT: i32 = 2;

fn demo_node(ns: &NetNs, domain: &str, amplitude: &str) -> ChildGuard {
    let mut c = ns.command(binary("demo_node"));
    c.env("ROS_DOMAIN_ID", domain)
        .args(["--ros-args", "-p", &format!("amplitude:={amplitude}")]);
    ChildGuard::spawn("demo_node", c)
}

fn peer(ns: &NetNs, domain: &str, amplitude: &str, timeout_s: &str) -> ChildGuard {
    let mut c = python_peer(ns, "cyclone_peer.py");
    c.env("ROS_DOMAIN_ID", domain).args([
        "joint-interop",
        "--amplitude",
        amplitude,
        "--timeout",
        timeout_s,
    ]);
    ChildGuard::spawn("cyclone_peer", c)
}

#[test]
fn cyclone_dds_and_our_node_exchange_messages_field_by_field() {
    let ns = NetNs::new("interop");
    let node = demo_node(&ns, "17", "0.25");
    let peer = peer(&ns, "17", "0.25", "10");
    let peer_out = peer
        .wait_with_timeout(Duration::from_secs(15))
        .expect("peer finished");
    let report = String::from_utf8_lossy(&peer_out.stdout).to_string();
    node.signal(SIGINT);
    let node_out = node
        .wait_with_timeout(Duration::from_secs(5))
        .expect("node exits on SIGINT");
    let node_stdout = String::from_utf8_lossy(&node_out.stdout).to_string();

    // Cyclone received our JointState and CprStatus with every field as sent.
    let json: serde_json::Value =
        serde_json::from_str(report.trim()).unwrap_or_else(|e| panic!("{e}: {report}"));
    assert_eq!(json["ok"], true, "{report}");
    assert_eq!(
        json["seen"]["joint_state"]["position"],
        serde_json::json!([0.25, 0.5, 0.75])
    );
    // We received Cyclone's PointStamped with every field as sent.
    let line = node_stdout
        .lines()
        .find(|l| l.starts_with("received PointStamped"))
        .unwrap_or_else(|| {
            panic!(
                "no PointStamped received; node stderr: {}",
                String::from_utf8_lossy(&node_out.stderr)
            )
        });
    assert!(
        line.contains("frame=cpr_base x=0.0125 y=-0.025 z=-0.11875"),
        "{line}"
    );
    // SIGINT ends the node cleanly.
    assert!(node_out.status.success(), "{:?}", node_out.status);
}

#[test]
fn nodes_in_different_domains_do_not_hear_each_other() {
    let ns = NetNs::new("domains");
    let node = demo_node(&ns, "21", "0.5");
    let peer = peer(&ns, "22", "0.5", "4");
    let peer_out = peer
        .wait_with_timeout(Duration::from_secs(10))
        .expect("peer finished");
    node.signal(SIGINT);
    let node_out = node
        .wait_with_timeout(Duration::from_secs(5))
        .expect("node exits");
    let report = String::from_utf8_lossy(&peer_out.stdout).to_string();
    let json: serde_json::Value =
        serde_json::from_str(report.trim()).unwrap_or_else(|e| panic!("{e}: {report}"));
    assert_eq!(json["ok"], false, "{report}");
    assert!(
        json["seen"]["joint_state"].is_null() && json["seen"]["status"].is_null(),
        "{report}"
    );
    assert!(!String::from_utf8_lossy(&node_out.stdout).contains("received PointStamped"));
}

#[test]
fn bad_parameters_are_one_line_and_exit_code_2() {
    let ns = NetNs::new("badparams");
    let dir = std::env::temp_dir().join(format!("cpr-badparams-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad_yaml = dir.join("bad.yaml");
    std::fs::write(
        &bad_yaml,
        "cpr_demo:\n  ros__parameters:\n    amplitude: [1, 2.5]\n",
    )
    .unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["-p".into(), "amplitude:=50.0".into()], "amplitude"),
        (vec!["-p".into(), "amplitude:=abc".into()], "amplitude"),
        (vec!["-p".into(), "no_such:=1".into()], "no_such"),
        (
            vec!["--params-file".into(), "/nonexistent/params.yaml".into()],
            "/nonexistent/params.yaml",
        ),
        (
            vec!["--params-file".into(), bad_yaml.display().to_string()],
            "bad.yaml",
        ),
        (vec!["--bogus".into()], "--bogus"),
    ];
    for (args, named) in cases {
        let mut c = ns.command(binary("demo_node"));
        c.arg("--ros-args").args(&args);
        let out = ChildGuard::spawn("demo_node", c)
            .wait_with_timeout(Duration::from_secs(10))
            .expect("exits");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains(named), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let mut env_bad = ns.command(binary("demo_node"));
    env_bad.env("ROS_DOMAIN_ID", "999");
    let out = ChildGuard::spawn("demo_node", env_bad)
        .wait_with_timeout(Duration::from_secs(10))
        .expect("exits");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("ROS_DOMAIN_ID"));
    let _ = std::fs::remove_dir_all(dir);
}

/// `ros2 param set/get` through the ROS 2 parameter services of our node runtime: a live
/// change reaches the node, a value out of range and a read-only parameter are refused with
/// a reason.
#[test]
fn parameter_services_set_get_and_refuse() {
    let ns = NetNs::new("params");
    let node = demo_node(&ns, "0", "0.25");
    let probe = |args: &[&str]| -> serde_json::Value {
        let mut c = ns.command(binary("cpr-probe"));
        c.args(args);
        let out = ChildGuard::spawn("cpr-probe", c)
            .wait_with_timeout(Duration::from_secs(20))
            .expect("probe ends");
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        serde_json::from_str(text.lines().last().unwrap_or("null"))
            .unwrap_or(serde_json::Value::Null)
    };
    let set = probe(&["param-set", "/cpr/cpr_demo", "amplitude", "0.75"]);
    assert_eq!(set["results"][0]["successful"], true, "{set}");
    let get = probe(&["param-get", "/cpr/cpr_demo", "amplitude"]);
    assert!(
        get["values"][0]
            .as_str()
            .unwrap_or_default()
            .contains("0.75"),
        "{get}"
    );
    // The node applied it live: its joint states now carry 0.75, 1.5, 2.25.
    let states = probe(&[
        "echo",
        "joint_states",
        "sensor_msgs/msg/JointState",
        "--count",
        "1",
    ]);
    assert_eq!(
        states["msg"]["position"],
        serde_json::json!([0.75, 1.5, 2.25]),
        "{states}"
    );
    let out_of_range = probe(&["param-set", "/cpr/cpr_demo", "amplitude", "50.0"]);
    assert_eq!(
        out_of_range["results"][0]["successful"], false,
        "{out_of_range}"
    );
    assert!(out_of_range["results"][0]["reason"]
        .as_str()
        .unwrap_or_default()
        .contains("amplitude"));
    let read_only = probe(&["param-set", "/cpr/cpr_demo", "rate_hz", "20.0"]);
    assert_eq!(read_only["results"][0]["successful"], false, "{read_only}");
    assert!(
        read_only["results"][0]["reason"]
            .as_str()
            .unwrap_or_default()
            .contains("read-only"),
        "{read_only}"
    );
    node.signal(SIGINT);
    let _ = node.wait_with_timeout(Duration::from_secs(5));
}

/// Waits until the file `path` exists (a peer creates it at a moment of interest).
fn await_mark(path: &std::path::Path, timeout: Duration, what: &str) {
    let deadline = std::time::Instant::now() + timeout;
    while !path.exists() {
        assert!(std::time::Instant::now() < deadline, "{what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// `params/sim.yaml`, which the nodes of these tests read.
fn sim_params() -> String {
    cpr_integration_tests::repo_root()
        .join("params/sim.yaml")
        .display()
        .to_string()
}

/// Echoes `topic` of `kind` in the namespace for `seconds` (cpr-probe), in a thread.
fn echo_in_background(
    ns: &NetNs,
    topic: &str,
    kind: &str,
    seconds: f64,
) -> std::thread::JoinHandle<Vec<serde_json::Value>> {
    let mut c = ns.command(binary("cpr-probe"));
    c.args(["echo", topic, kind, "--count", "1000000", "--timeout"])
        .arg(seconds.to_string());
    let probe = ChildGuard::spawn(&format!("echo {topic}"), c);
    std::thread::spawn(move || {
        probe
            .wait_with_timeout(Duration::from_secs_f64(seconds + 10.0))
            .map(|o| {
                String::from_utf8_lossy(&o.stdout)
                    .lines()
                    .filter_map(|l| serde_json::from_str(l).ok())
                    .collect()
            })
            .unwrap_or_default()
    })
}

#[test]
fn a_node_started_after_a_latched_estop_comes_up_stopped() {
    // An outside e-stop button (Cyclone DDS) latched true before any of our nodes runs.
    let ns = NetNs::new("late-estop");
    let dir = std::env::temp_dir().join(format!("cpr-late-estop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let mark = dir.join("written");
    let mut peer = python_peer(&ns, "cyclone_peer.py");
    peer.args([
        "estop", "true", "--qos", "latched", "--hold", "30", "--mark",
    ])
    .arg(&mark);
    let _peer = ChildGuard::spawn("cyclone estop", peer);
    await_mark(
        &mark,
        Duration::from_secs(20),
        "the Cyclone DDS peer never published",
    );
    std::thread::sleep(Duration::from_millis(300));
    // Then the trajectory and the controller start: both must come up stopped.
    let params = sim_params();
    let mut trajectory = ns.command(binary("cpr-trajectory"));
    trajectory.args(["--ros-args", "--params-file", &params, "-p", "mode:=idle"]);
    let _trajectory = ChildGuard::spawn("trajectory", trajectory);
    let mut controller = ns.command(binary("cpr-controller"));
    controller.args(["--ros-args", "--params-file", &params]);
    let _controller = ChildGuard::spawn("controller", controller);
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    let (mut status_estop, mut controller_latched) = (false, false);
    while !(status_estop && controller_latched) {
        assert!(
            std::time::Instant::now() < deadline,
            "late joiners did not latch the e-stop: /cpr/status estop {status_estop}, controller \
             estop_latched {controller_latched}"
        );
        // The newest status by stamp of what arrives in 1.5 s: a late joiner of the latched
        // topic may get older samples of the writer's history first.
        let mut c = ns.command(binary("cpr-probe"));
        c.args(["echo", "status", "cpr_msgs/msg/CprStatus"]).args([
            "--count",
            "100000",
            "--timeout",
            "1.5",
        ]);
        let out = ChildGuard::spawn("echo status", c).wait_with_timeout(Duration::from_secs(8));
        let text = out
            .map(|o| String::from_utf8_lossy(&o.stdout).to_string())
            .unwrap_or_default();
        let stamp = |m: &serde_json::Value| {
            let s = &m["msg"]["header"]["stamp"];
            s["sec"].as_f64().unwrap_or(0.0) + s["nanosec"].as_f64().unwrap_or(0.0) * 1e-9
        };
        if let Some(m) = text
            .lines()
            .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
            .max_by(|a, b| stamp(a).total_cmp(&stamp(b)))
        {
            status_estop = m["msg"]["estop"] == true;
            assert!(
                !status_estop || m["msg"]["phase"] == "STOPPED",
                "an e-stopped trajectory must be STOPPED: {m}"
            );
        }
        let mut c = ns.command(binary("cpr-probe"));
        c.args([
            "echo",
            "/diagnostics",
            "diagnostic_msgs/msg/DiagnosticArray",
            "--count",
            "20",
            "--timeout",
            "3",
        ]);
        let out =
            ChildGuard::spawn("echo diagnostics", c).wait_with_timeout(Duration::from_secs(8));
        let text = out
            .map(|o| String::from_utf8_lossy(&o.stdout).to_string())
            .unwrap_or_default();
        controller_latched |= text
            .lines()
            .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
            .any(|m| {
                m["msg"]["status"].as_array().is_some_and(|statuses| {
                    statuses.iter().any(|s| {
                        s["name"] == "cpr_controller: control"
                            && s["values"].as_array().is_some_and(|v| {
                                v.iter()
                                    .any(|kv| kv["key"] == "estop_latched" && kv["value"] == "true")
                            })
                    })
                })
            });
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_best_effort_teleop_target_publisher_is_reported_as_an_incompatible_qos_match() {
    // /cpr/teleop/target is read reliable; a best-effort writer is never matched. The
    // trajectory must say so by name: /diagnostics (its `qos` status, WARN) and /rosout.
    let ns = NetNs::new("qos-audit");
    let mut trajectory = ns.command(binary("cpr-trajectory"));
    trajectory.args([
        "--ros-args",
        "--params-file",
        &sim_params(),
        "-p",
        "mode:=idle",
    ]);
    let _trajectory = ChildGuard::spawn("trajectory", trajectory);
    std::thread::sleep(Duration::from_secs(2));
    let diagnostics = echo_in_background(
        &ns,
        "/diagnostics",
        "diagnostic_msgs/msg/DiagnosticArray",
        10.0,
    );
    let rosout = echo_in_background(&ns, "/rosout", "rcl_interfaces/msg/Log", 10.0);
    std::thread::sleep(Duration::from_secs(1));
    let mut peer = python_peer(&ns, "cyclone_peer.py");
    peer.args(["teleop-targets", "0,0,-0.13", "0,0,-0.12", "0,0,-0.13"])
        .args(["--qos", "best-effort", "--interval", "1", "--delay", "0.5"]);
    let peer = ChildGuard::spawn("cyclone targets", peer);
    let peer_out = peer
        .wait_with_timeout(Duration::from_secs(20))
        .expect("peer finished");
    assert!(
        peer_out.status.success(),
        "{}",
        String::from_utf8_lossy(&peer_out.stderr)
    );
    let diagnostics = diagnostics.join().expect("echo");
    let warning = diagnostics
        .iter()
        .flat_map(|m| m["msg"]["status"].as_array().cloned().unwrap_or_default())
        .find(|s| s["name"] == "cpr_trajectory: qos" && s["level"] == 1)
        .unwrap_or_else(|| {
            panic!(
                "no WARN qos status from the trajectory in {} arrays",
                diagnostics.len()
            )
        });
    let message = warning["message"].as_str().unwrap_or_default();
    assert!(message.contains("/cpr/teleop/target"), "{warning}");
    assert!(message.contains("Reliability"), "{warning}");
    let values = warning["values"].as_array().cloned().unwrap_or_default();
    let value = |key: &str| {
        values
            .iter()
            .find(|kv| kv["key"] == key)
            .and_then(|kv| kv["value"].as_str())
            .unwrap_or_default()
            .to_string()
    };
    assert_eq!(value("0.topic"), "/cpr/teleop/target", "{warning}");
    assert_eq!(value("0.other_kind"), "writer", "{warning}");
    assert_eq!(value("0.other_guid").split('.').count(), 16, "{warning}");
    let logs = rosout.join().expect("echo");
    assert!(
        logs.iter().any(|m| m["msg"]["level"] == 30
            && m["msg"]["msg"]
                .as_str()
                .is_some_and(|t| t.contains("incompatible QoS on /cpr/teleop/target"))),
        "no WARN on /rosout naming the topic in {} log messages",
        logs.len()
    );
}
