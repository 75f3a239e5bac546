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
