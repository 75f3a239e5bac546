//! The bridge as a managed node, driven from a participant the project did not write
//! (Cyclone DDS's Python binding, `tests/support/cyclone_peer.py lifecycle`): the
//! lifecycle_msgs services and transition events as rclcpp_lifecycle serves them, and what
//! each state means for the drive, read from the simulator's true drive state (its control
//! socket): disabled and torque-free unless active, a failed activate under an e-stop, zero
//! torque after deactivate, and the e-stop acting in active; the same in the composed form;
//! and `cpr-launch sim` driving configure → activate at start and deactivate at its stop.

use cpr_integration_tests::{binary, python_peer, ChildGuard, NetNs, Plant, Stack};
use serde_json::Value;
use std::time::{Duration, Instant};

const BRIDGE: &str = "/cpr/cpr_dct0040_bridge";

/// Runs `cyclone_peer.py lifecycle BRIDGE ARGS...` and returns its JSON line.
fn lifecycle(stack: &Stack, args: &[&str]) -> Value {
    let mut c = python_peer(&stack.ns, "cyclone_peer.py");
    c.args(["lifecycle", BRIDGE]).args(args);
    let out = ChildGuard::spawn("cyclone lifecycle", c)
        .wait_with_timeout(Duration::from_secs(60))
        .expect("cyclone_peer.py lifecycle answered");
    let stdout = String::from_utf8_lossy(&out.stdout);
    stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| {
            panic!(
                "no JSON from cyclone_peer.py lifecycle {args:?}: {stdout}\n{}",
                String::from_utf8_lossy(&out.stderr)
            )
        })
}

/// One transition by id; asserts the answer and the two events rclcpp publishes for it
/// (the request into the transition state, the callback's result out of it).
fn transition(stack: &Stack, id: u8, success: bool, via: &str, to: &str) -> Value {
    let id_text = id.to_string();
    let out = lifecycle(stack, &["--transition", &id_text, "--get"]);
    assert_eq!(out["ok"], true, "{out}");
    assert_eq!(
        out["results"][0]["success"], success,
        "transition {id}: {out}"
    );
    let events: Vec<(u64, String, String)> = out["events"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|e| {
                    (
                        e["transition"][0].as_u64().unwrap_or(999),
                        e["start"][1].as_str().unwrap_or("").to_string(),
                        e["goal"][1].as_str().unwrap_or("").to_string(),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let from = events.first().map(|e| e.1.clone()).unwrap_or_default();
    let result = u64::from(id) * 10 + if success { 0 } else { 1 };
    assert_eq!(
        events,
        [
            (u64::from(id), from.clone(), via.to_string()),
            (result, via.to_string(), to.to_string())
        ],
        "transition {id}: {out}"
    );
    assert_eq!(out["state"][1], to, "{out}");
    out
}

/// Waits up to `within` for the plant to satisfy `ok`; the last state in the panic.
fn wait_for(stack: &Stack, what: &str, within: Duration, ok: impl Fn(&Plant) -> bool) -> Plant {
    let deadline = Instant::now() + within;
    loop {
        let p = stack.plant();
        if ok(&p) {
            return p;
        }
        assert!(
            Instant::now() < deadline,
            "{what} not within {within:?}: {p:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The drive stays disabled and torque-free over `span` (sampled).
fn stays_off(stack: &Stack, what: &str, span: Duration) {
    let end = Instant::now() + span;
    while Instant::now() < end {
        let p = stack.plant();
        assert!(!p.enabled && p.torque_free(), "{what}: {p:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Publishes /cpr/estop `value` from Cyclone (reliable, transient local) and holds it for
/// `hold_s`; returns once the sample is written.
fn estop(stack: &Stack, value: bool, hold_s: f64) -> ChildGuard {
    let mark = stack.run_dir.join(format!("estop-{value}-written"));
    let _ = std::fs::remove_file(&mark);
    let mut c = python_peer(&stack.ns, "cyclone_peer.py");
    c.args(["estop", if value { "true" } else { "false" }])
        .args(["--hold", &hold_s.to_string(), "--readers", "1", "--mark"])
        .arg(&mark);
    let guard = ChildGuard::spawn("cyclone estop", c);
    let deadline = Instant::now() + Duration::from_secs(30);
    while !mark.exists() {
        assert!(
            Instant::now() < deadline,
            "the e-stop {value} was not written"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    guard
}

/// A constant effort command at 500 Hz in place of the controller (whose torque at rest
/// without setpoints is zero): a torque the bridge must gate. Positive: it lifts the
/// platform to the top of its travel (away from where a patient would be).
const EFFORT: &str = r#"{"layout":{"dim":[],"data_offset":0},"data":[0.01,0.01,0.01]}"#;

/// One command on the simulator's control socket (e.g. `estop on`, the drive's hardware
/// e-stop input); its one-line answer.
fn sim_control(stack: &Stack, command: &str) -> String {
    use std::io::{BufRead, BufReader, Write};
    let mut stream = std::os::unix::net::UnixStream::connect(stack.run_dir.join("control.sock"))
        .expect("the simulator's control socket");
    stream
        .set_read_timeout(Some(Duration::from_secs(5)))
        .expect("timeout");
    writeln!(stream, "{command}").expect("write");
    let mut line = String::new();
    BufReader::new(stream).read_line(&mut line).expect("answer");
    line.trim().to_string()
}

#[test]
fn a_managed_bridge_is_configured_activated_and_deactivated_from_cyclone() {
    // A 1 s transition timeout: the failed activate below waits that long for the drive.
    let mut stack = Stack::start(
        "lifecycle",
        &[],
        &[(
            "bridge",
            &["-p", "managed:=true", "-p", "transition_timeout:=1.0"],
        )],
    );
    stack.kill("controller");
    let mut c = stack.ns.command(binary("cpr-probe"));
    c.args([
        "pub",
        "effort_command",
        "std_msgs/msg/Float64MultiArray",
        EFFORT,
    ])
    .args(["--rate", "500", "--count", "1000000"]);
    stack.processes.push(ChildGuard::spawn("effort", c));

    // Unconfigured: the port is closed, nothing reaches the drive.
    let out = lifecycle(&stack, &["--get", "--available", "--graph"]);
    assert_eq!(
        out["state"],
        serde_json::json!([1, "unconfigured"]),
        "{out}"
    );
    let available: Vec<(u64, String)> = out["get_available_transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| {
            (
                d["transition"][0].as_u64().unwrap(),
                d["transition"][1].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(
        available,
        [(1, "configure".to_string()), (5, "shutdown".to_string())]
    );
    assert_eq!(out["get_transition_graph"].as_array().unwrap().len(), 25);
    stays_off(&stack, "unconfigured", Duration::from_millis(300));

    // configure: the port opens, the watchdog is configured, the drive stays disabled.
    transition(&stack, 1, true, "configuring", "inactive");
    stays_off(&stack, "inactive", Duration::from_millis(500));
    // The commands that keep arriving are not applied, and /diagnostics says so (WARN).
    let effort_status = stack
        .echo(
            "/diagnostics",
            "diagnostic_msgs/msg/DiagnosticArray",
            40,
            4.0,
        )
        .into_iter()
        .flat_map(|m| m["msg"]["status"].as_array().cloned().unwrap_or_default())
        .rfind(|s| {
            s["name"]
                .as_str()
                .is_some_and(|n| n.contains("dct0040_bridge") && n.contains("effort commands"))
        })
        .unwrap_or(Value::Null);
    assert_eq!(effort_status["level"], 1, "{effort_status}");
    assert!(
        effort_status["message"]
            .as_str()
            .is_some_and(|m| m.contains("torque is not allowed")),
        "{effort_status}"
    );

    // activate under an e-stop: refused by the callback (activate_failure), still inactive,
    // the drive never enabled.
    let held = estop(&stack, true, 6.0);
    transition(&stack, 3, false, "activating", "inactive");
    stays_off(
        &stack,
        "inactive after a refused activate",
        Duration::from_millis(300),
    );
    // The e-stop released (its writer gone, then false): activate enables the drive.
    let _ = held.wait_with_timeout(Duration::from_secs(30));
    let _ = estop(&stack, false, 1.0).wait_with_timeout(Duration::from_secs(30));
    let mut activated = None;
    for attempt in 1..=5 {
        eprintln!("activate after the e-stop's release: attempt {attempt}");
        let out = lifecycle(&stack, &["--transition", "3", "--get"]);
        if out["results"][0]["success"] == true {
            activated = Some(out);
            break;
        }
        // The bridge forgets a departed e-stop writer's vote at its next 1 s tick.
        std::thread::sleep(Duration::from_millis(500));
    }
    let out = activated.expect("activate succeeded once the e-stop was released");
    assert_eq!(out["state"][1], "active", "{out}");
    let events = out["events"].as_array().unwrap();
    assert_eq!(events.last().unwrap()["transition"][0], 30, "{out}");
    let p = wait_for(
        &stack,
        "the commanded torque when active",
        Duration::from_secs(3),
        |p| p.enabled && p.torques.iter().all(|t| (t - 0.01).abs() < 1e-6),
    );
    eprintln!("active: {p:?}");

    // deactivate: zero torque, then disabled; inactive.
    transition(&stack, 4, true, "deactivating", "inactive");
    wait_for(
        &stack,
        "torque-free after deactivate",
        Duration::from_secs(2),
        |p| !p.enabled && p.torque_free(),
    );
    stays_off(
        &stack,
        "inactive after deactivate",
        Duration::from_millis(500),
    );

    // A drive that does not enable (its hardware e-stop input): activate fails after the
    // timeout and leaves it disabled; once the input is released, activate clears the
    // drive's latched fault and enables it.
    assert_eq!(sim_control(&stack, "estop on"), "ok");
    transition(&stack, 3, false, "activating", "inactive");
    stays_off(
        &stack,
        "inactive after a failed activate",
        Duration::from_millis(300),
    );
    assert_eq!(sim_control(&stack, "estop off"), "ok");

    // Active again, then an e-stop: the drive is disabled although the node stays active
    // (the bridge's latch holds it until estop false and ~/enable true).
    transition(&stack, 3, true, "activating", "active");
    wait_for(
        &stack,
        "drive enabled when active again",
        Duration::from_secs(3),
        |p| p.enabled,
    );
    let _held = estop(&stack, true, 3.0);
    wait_for(&stack, "e-stop in active", Duration::from_secs(3), |p| {
        !p.enabled && p.torque_free()
    });
    let out = lifecycle(&stack, &["--get"]);
    assert_eq!(out["state"][1], "active", "{out}");
    stays_off(
        &stack,
        "e-stop latched in active",
        Duration::from_millis(500),
    );

    // deactivate and cleanup: the port closed, back to unconfigured.
    let out = lifecycle(&stack, &["--transition", "4", "2", "--get"]);
    assert_eq!(out["results"][0]["success"], true, "{out}");
    assert_eq!(out["results"][1]["success"], true, "{out}");
    assert_eq!(out["state"][1], "unconfigured", "{out}");
    stays_off(
        &stack,
        "unconfigured after cleanup",
        Duration::from_millis(300),
    );
    eprintln!("at the end: {:?}", stack.plant());
    let logs = stack.stop_and_collect_logs();
    assert!(
        logs.contains("lifecycle: Cleanup done"),
        "the bridge logged no cleanup:\n{logs}"
    );
}

#[test]
fn the_composed_form_is_managed_the_same_way() {
    let stack = Stack::start_composed(
        "lifecycle-composed",
        &[],
        &[("bridge", &["-p", "managed:=true"])],
    );
    stays_off(&stack, "unconfigured", Duration::from_millis(300));
    let out = lifecycle(&stack, &["--transition", "1", "3", "--get"]);
    let results: Vec<&Value> = out["results"].as_array().unwrap().iter().collect();
    assert!(
        results.len() == 2 && results.iter().all(|r| r["success"] == true),
        "{out}"
    );
    assert_eq!(out["state"][1], "active", "{out}");
    let ids: Vec<u64> = out["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|e| e["transition"][0].as_u64())
        .collect();
    assert_eq!(ids, [1, 10, 3, 30], "{out}");
    wait_for(
        &stack,
        "drive enabled when active",
        Duration::from_secs(3),
        |p| p.enabled,
    );
    transition(&stack, 4, true, "deactivating", "inactive");
    wait_for(
        &stack,
        "disabled after deactivate",
        Duration::from_secs(2),
        |p| !p.enabled && p.torque_free(),
    );
    stays_off(&stack, "inactive", Duration::from_millis(500));
}

#[test]
fn cpr_launch_configures_activates_and_deactivates_the_bridge() {
    let ns = NetNs::new("lifecycle-launch");
    let mut c = ns.command(binary("cpr-launch"));
    c.args(["sim", "--mode", "idle", "--duration", "3"]);
    let out = ChildGuard::spawn("cpr-launch", c)
        .wait_with_timeout(Duration::from_secs(60))
        .expect("cpr-launch ends");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "cpr-launch: {stdout}");
    let at = |text: &str| {
        stdout
            .find(text)
            .unwrap_or_else(|| panic!("no '{text}' in the launcher's output:\n{stdout}"))
    };
    // Configure and activate before the next node starts; deactivate before the bridge's
    // stop signal, after the controller stopped.
    assert!(at("[cpr-launch] bridge: configure done") < at("[cpr-launch] bridge: activate done"));
    assert!(at("[cpr-launch] bridge: activate done") < at("[cpr-launch] starting state-publisher"));
    assert!(at("[cpr-launch] controller stopped") < at("[cpr-launch] bridge: deactivate done"));
    assert!(at("[cpr-launch] bridge: deactivate done") < at("[cpr-launch] bridge stopped"));
    assert!(stdout.contains("lifecycle: Deactivate done"), "{stdout}");
}

#[test]
fn a_configure_that_cannot_open_the_port_fails_and_stays_unconfigured() {
    let ns = NetNs::new("lifecycle-noport");
    let mut c = ns.command(binary("cpr-dct0040-bridge"));
    c.args([
        "--ros-args",
        "-p",
        "managed:=true",
        "-p",
        "transition_timeout:=1.0",
    ])
    .args(["-p", "port:=/nonexistent/dct0040"]);
    let bridge = ChildGuard::spawn("bridge", c);
    let mut peer = python_peer(&ns, "cyclone_peer.py");
    peer.args(["lifecycle", BRIDGE, "--transition", "1", "--get"]);
    let out = ChildGuard::spawn("cyclone lifecycle", peer)
        .wait_with_timeout(Duration::from_secs(60))
        .expect("cyclone_peer.py lifecycle answered");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let out: Value = stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| panic!("no JSON: {stdout}"));
    assert_eq!(out["results"][0]["success"], false, "{out}");
    let events: Vec<u64> = out["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|e| e["transition"][0].as_u64())
        .collect();
    assert_eq!(events, [1, 11], "configure, then its failure: {out}");
    assert_eq!(
        out["state"],
        serde_json::json!([1, "unconfigured"]),
        "{out}"
    );
    bridge.signal(2);
    let log = bridge
        .wait_with_timeout(Duration::from_secs(10))
        .map(|o| String::from_utf8_lossy(&o.stderr).into_owned())
        .unwrap_or_default();
    assert!(
        log.contains("Configure failed: the port did not open"),
        "the bridge names why:\n{log}"
    );
}
