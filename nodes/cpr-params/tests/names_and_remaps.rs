//! Node identity and topic-name resolution with remaps.

use cpr_params::{parse_ros_args, resolve_topic, NodeIdentity, Remap};

fn argv(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

fn remap(node: Option<&str>, from: &str, to: &str) -> Remap {
    Remap {
        node: node.map(str::to_owned),
        from: from.to_owned(),
        to: to.to_owned(),
    }
}

#[test]
fn relative_absolute_and_private_names() {
    assert_eq!(
        resolve_topic("joint_states", "/cpr", "cpr_controller", &[]).unwrap(),
        "/cpr/joint_states"
    );
    assert_eq!(
        resolve_topic("/clock", "/cpr", "cpr_controller", &[]).unwrap(),
        "/clock"
    );
    assert_eq!(
        resolve_topic("~/status", "/cpr", "cpr_controller", &[]).unwrap(),
        "/cpr/cpr_controller/status"
    );
    assert_eq!(
        resolve_topic("teleop/cmd_vel", "/", "t", &[]).unwrap(),
        "/teleop/cmd_vel"
    );
}

#[test]
fn absolute_and_relative_remaps() {
    let absolute = [remap(None, "/cpr/joint_states", "/robot/js")];
    assert_eq!(
        resolve_topic("joint_states", "/cpr", "ctl", &absolute).unwrap(),
        "/robot/js"
    );
    let relative = [remap(None, "joint_states", "js")];
    assert_eq!(
        resolve_topic("joint_states", "/cpr", "ctl", &relative).unwrap(),
        "/cpr/js"
    );
    // The relative rule matches the absolute use of the same name too.
    assert_eq!(
        resolve_topic("/cpr/joint_states", "/cpr", "ctl", &relative).unwrap(),
        "/cpr/js"
    );
    // Rules are expanded in the node's own namespace, as in rcl...
    assert_eq!(
        resolve_topic("joint_states", "/other", "ctl", &relative).unwrap(),
        "/other/js"
    );
    // ...so a node in /other using /cpr/joint_states is not remapped.
    assert_eq!(
        resolve_topic("/cpr/joint_states", "/other", "ctl", &relative).unwrap(),
        "/cpr/joint_states"
    );
}

#[test]
fn private_remaps() {
    let rules = [remap(None, "~/status", "/status_all")];
    assert_eq!(
        resolve_topic("~/status", "/cpr", "ctl", &rules).unwrap(),
        "/status_all"
    );
    assert_eq!(
        resolve_topic("/cpr/ctl/status", "/cpr", "ctl", &rules).unwrap(),
        "/status_all"
    );
    let to_private = [remap(None, "status", "~/status")];
    assert_eq!(
        resolve_topic("status", "/cpr", "ctl", &to_private).unwrap(),
        "/cpr/ctl/status"
    );
}

#[test]
fn first_matching_rule_wins_and_node_prefix_limits_scope() {
    let rules = [
        remap(Some("bridge"), "cmd", "bridge_cmd"),
        remap(None, "cmd", "first"),
        remap(None, "cmd", "second"),
    ];
    assert_eq!(
        resolve_topic("cmd", "/cpr", "ctl", &rules).unwrap(),
        "/cpr/first"
    );
    assert_eq!(
        resolve_topic("cmd", "/cpr", "bridge", &rules).unwrap(),
        "/cpr/bridge_cmd"
    );
}

#[test]
fn invalid_names_are_rejected_with_reason() {
    let e = resolve_topic("a//b", "/cpr", "ctl", &[]).unwrap_err();
    assert!(e.reason.contains("//"), "{e}");
    let e = resolve_topic("2fast", "/cpr", "ctl", &[]).unwrap_err();
    assert!(e.reason.contains("digit"), "{e}");
    assert!(e.to_string().starts_with("invalid name '2fast': "), "{e}");
    assert!(resolve_topic("a b", "/cpr", "ctl", &[]).is_err());
    assert!(resolve_topic("a-b", "/cpr", "ctl", &[]).is_err());
    assert!(resolve_topic("trailing/", "/cpr", "ctl", &[]).is_err());
    assert!(resolve_topic("", "/cpr", "ctl", &[]).is_err());
    assert!(resolve_topic("~private", "/cpr", "ctl", &[]).is_err());
    assert!(resolve_topic("x", "relative_ns", "ctl", &[]).is_err());
    assert!(resolve_topic("x", "/cpr", "bad-node", &[]).is_err());
    // A remap target is validated too.
    let bad = [remap(None, "x", "9x")];
    assert!(resolve_topic("x", "/cpr", "ctl", &bad).is_err());
}

#[test]
fn node_identity_from_remaps() {
    let a = parse_ros_args(&argv(&[
        "p",
        "--ros-args",
        "-r",
        "__node:=ctl2",
        "-r",
        "__ns:=/robot",
    ]))
    .unwrap();
    let id = a.node_identity("cpr_controller", "/cpr").unwrap();
    assert_eq!(id.name, "ctl2");
    assert_eq!(id.namespace, "/robot");
    assert_eq!(id.fully_qualified_name(), "/robot/ctl2");

    let none = parse_ros_args(&argv(&["p"])).unwrap();
    let id = none.node_identity("cpr_controller", "").unwrap();
    assert_eq!(id.to_string(), "/cpr_controller");
    let id = none.node_identity("cpr_controller", "cpr").unwrap();
    assert_eq!(id.fully_qualified_name(), "/cpr/cpr_controller");
    assert!(none.node_identity("9bad", "/").is_err());
}

#[test]
fn node_prefixed_identity_rules_apply_to_that_node_only() {
    let a = parse_ros_args(&argv(&[
        "p",
        "--ros-args",
        "-r",
        "bridge:__node:=dct_bridge",
        "-r",
        "bridge:__ns:=/hw",
    ]))
    .unwrap();
    assert_eq!(a.node_name, None);
    let bridge = a.node_identity("bridge", "/cpr").unwrap();
    assert_eq!(bridge.fully_qualified_name(), "/hw/dct_bridge");
    let ctl = a.node_identity("cpr_controller", "/cpr").unwrap();
    assert_eq!(ctl.fully_qualified_name(), "/cpr/cpr_controller");
}

#[test]
fn command_line_remaps_through_ros_args() {
    let a = parse_ros_args(&argv(&[
        "p",
        "--ros-args",
        "-r",
        "__ns:=/cpr",
        "-r",
        "/cpr/joint_states:=/robot/js",
        "-r",
        "cpr_controller:cmd:=cmd_ctl",
        "-r",
        "/cpr/cpr_controller:status:=st",
    ]))
    .unwrap();
    let id = a.node_identity("cpr_controller", "/").unwrap();
    assert_eq!(a.resolve_topic("joint_states", &id).unwrap(), "/robot/js");
    assert_eq!(a.resolve_topic("cmd", &id).unwrap(), "/cpr/cmd_ctl");
    assert_eq!(a.resolve_topic("status", &id).unwrap(), "/cpr/st");
    let other = NodeIdentity::new("bridge", "/cpr").unwrap();
    assert_eq!(a.resolve_topic("cmd", &other).unwrap(), "/cpr/cmd");
    assert_eq!(
        a.resolve_topic("joint_states", &other).unwrap(),
        "/robot/js"
    );
}
