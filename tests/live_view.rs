//! The recorder's live view for Foxglove, from a client written from the Foxglove WebSocket
//! protocol specification (`tests/support/foxglove_client.py`, not from the server's code):
//! it connects to the recorder of a running stack, lists the channels, subscribes, and
//! decodes each topic's message with the schema its channel advertised (mcap-ros2-support's
//! ros2msg decoder). The latched topics reach a viewer that joins late, and every message
//! path of the repository's Foxglove layout (launch-scripts/foxglove-layout.json) resolves
//! in the messages served.

use cpr_integration_tests::{
    binary, python_peer, repo_root, ChildGuard, ControllerForm, NetNs, Stack,
};
use serde_json::Value;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

const PORT: u16 = 8765;

#[test]
fn a_foxglove_client_lists_the_channels_and_decodes_the_robot_live() {
    // Compressing, so every topic of the layout flows (setpoints, status).
    let mut stack = Stack::compressing("live-view", ControllerForm::Separate);
    stack.start_node("state-publisher", "cpr-state-publisher", &[]);
    let bag = stack.run_dir.join("bag");
    let mut recorder = stack.ns.command(binary("cpr-recorder"));
    recorder.args([
        "--ros-args",
        "-p",
        &format!("output:={}", bag.display()),
        "-p",
        &format!("foxglove_port:={PORT}"),
    ]);
    let recorder = ChildGuard::spawn("cpr-recorder", recorder);
    // Joins after the state publisher sent its latched topics.
    std::thread::sleep(Duration::from_secs(2));
    let mut client = python_peer(&stack.ns, "foxglove_client.py");
    let layout = repo_root().join("launch-scripts/foxglove-layout.json");
    client.args([
        "--layout",
        &layout.display().to_string(),
        &format!("ws://127.0.0.1:{PORT}"),
        "30",
        "/cpr/joint_states",
        "/robot_description",
        "/tf_static",
    ]);
    let out = ChildGuard::spawn("foxglove-client", client)
        .wait_with_timeout(Duration::from_secs(60))
        .expect("the client ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_ne!(
        out.status.code(),
        Some(3),
        "Python packages missing (pip install websockets mcap-ros2-support): {stderr}"
    );
    let result: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("client output is not JSON ({e}): {stderr}"));
    assert!(out.status.success(), "{result:#}\n{stderr}");
    recorder.signal(2);
    let log = recorder
        .wait_with_timeout(Duration::from_secs(10))
        .map(|o| String::from_utf8_lossy(&o.stderr).to_string())
        .unwrap_or_default();
    assert!(
        log.contains(&format!("live view for Foxglove on ws://127.0.0.1:{PORT}")),
        "the live view listens on this host only by default: {log}"
    );

    assert_eq!(result["subprotocol"], "foxglove.websocket.v1");
    assert_eq!(result["server_info"]["op"], "serverInfo");
    for (topic, schema) in [
        ("/cpr/joint_states", "sensor_msgs/msg/JointState"),
        ("/robot_description", "std_msgs/msg/String"),
        ("/tf_static", "tf2_msgs/msg/TFMessage"),
    ] {
        let channel = &result["channels"][topic];
        assert_eq!(channel["schemaName"], schema, "{channel}");
        assert_eq!(channel["encoding"], "cdr");
        assert_eq!(channel["schemaEncoding"], "ros2msg");
    }
    let messages = &result["messages"];
    let joints = &messages["/cpr/joint_states"]["message"];
    assert_eq!(
        joints["name"],
        serde_json::json!(["screw_1", "screw_2", "screw_3"]),
        "{joints}"
    );
    let positions = joints["position"].as_array().expect("positions");
    assert!(
        positions.len() == 3
            && positions
                .iter()
                .all(|p| p.as_f64().is_some_and(f64::is_finite)),
        "{joints}"
    );
    // Stamped with the time the recorder received it (this host's clock).
    let now_ns = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as f64;
    let stamp_ns = messages["/cpr/joint_states"]["timestamp_ns"]
        .as_f64()
        .unwrap();
    assert!(
        (now_ns - stamp_ns).abs() < 60e9,
        "{stamp_ns} vs now {now_ns}"
    );
    // The latched topics, sent at once to this late subscriber.
    let urdf = messages["/robot_description"]["message"]["data"]
        .as_str()
        .unwrap_or_default();
    assert!(
        urdf.contains("<robot") && urdf.contains("cpr_base"),
        "{urdf:.200}"
    );
    let statics = messages["/tf_static"]["message"]["transforms"]
        .as_array()
        .expect("transforms");
    assert!(!statics.is_empty());
    // The layout's panels: each message path resolves to a value of the live messages.
    let paths = result["layout"].as_object().expect("layout paths");
    assert!(paths.len() >= 9, "{paths:?}");
    for (path, value) in paths {
        assert!(
            !value.as_str().is_some_and(|v| v.starts_with("error")),
            "{path}: {value}"
        );
        if path.contains(".z")
            || path.contains('[')
            || path.ends_with("_m")
            || path.ends_with("_min")
        {
            assert!(
                value.as_f64().is_some_and(f64::is_finite),
                "{path}: {value}"
            );
        }
    }
    drop(stack);
}

#[test]
fn a_live_view_address_that_is_not_an_ip_address_is_one_line_and_exit_2() {
    let ns = NetNs::new("live-view-bad");
    let dir = std::env::temp_dir().join(format!("live-bad-{}", std::process::id()));
    let mut recorder = ns.command(binary("cpr-recorder"));
    recorder.args([
        "--ros-args",
        "-p",
        &format!("output:={}", dir.display()),
        "-p",
        "foxglove_port:=8765",
        "-p",
        "foxglove_address:=everywhere",
    ]);
    let out = ChildGuard::spawn("cpr-recorder", recorder)
        .wait_with_timeout(Duration::from_secs(20))
        .expect("exits");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("foxglove_address") && stderr.contains("everywhere"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(dir);
}
