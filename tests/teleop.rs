//! `cpr-teleop` driven through a pipe (as a script would drive it; a terminal works the same
//! in raw mode) on the simulated stack with the trajectory node in idle: held −z / +z keys
//! move the platform down / up (FK on /cpr/platform_position, and the simulator's truth),
//! it stops once the keys stop, a digit key selects the compression mode (/cpr/set_mode,
//! shown on /cpr/status and in the status line), and the e-stop key latches /cpr/estop true.

use cpr_integration_tests::{binary, repo_root, ChildGuard, Stack};
use serde_json::Value;
use std::io::{BufRead, Write};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// The teleop process with its stdin as a pipe; killed on drop.
struct Teleop {
    child: Child,
    stdout: Option<std::thread::JoinHandle<String>>,
    /// Each stdout line as it is printed.
    lines: std::sync::mpsc::Receiver<String>,
}

impl Teleop {
    /// The first line printed from now on that contains `needle`, within `timeout`.
    fn wait_for_line(&self, needle: &str, timeout: Duration) -> Option<String> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.checked_duration_since(Instant::now())?;
            match self.lines.recv_timeout(left) {
                Ok(line) if line.contains(needle) => return Some(line),
                Ok(_) => {}
                Err(_) => return None,
            }
        }
    }

    fn keys(&mut self, keys: &str) {
        let stdin = self.child.stdin.as_mut().expect("stdin");
        stdin.write_all(keys.as_bytes()).expect("write keys");
        stdin.flush().expect("flush keys");
    }

    /// Holds a key for `seconds`: repeats at 20 Hz, as a terminal's key repeat does.
    fn hold(&mut self, key: &str, seconds: f64) {
        let until = Instant::now() + Duration::from_secs_f64(seconds);
        while Instant::now() < until {
            self.keys(key);
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Closes stdin (EOF quits) and returns the exit status and stdout.
    fn finish(mut self) -> (Option<std::process::ExitStatus>, String) {
        drop(self.child.stdin.take());
        let deadline = Instant::now() + Duration::from_secs(10);
        let status = loop {
            match self.child.try_wait() {
                Ok(Some(s)) => break Some(s),
                Ok(None) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(20))
                }
                _ => break None,
            }
        };
        let out = self
            .stdout
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        (status, out)
    }
}

impl Drop for Teleop {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The newest platform position by FK (/cpr/platform_position) within 0.3 s.
fn fk(stack: &Stack) -> [f64; 3] {
    let all = stack.probe(
        &[
            "echo",
            "platform_position",
            "geometry_msgs/msg/PointStamped",
            "--count",
            "100",
            "--timeout",
            "2",
        ],
        Duration::from_secs(2),
    );
    let p = &all.last().expect("platform_position")["msg"]["point"];
    [f(&p["x"]), f(&p["y"]), f(&p["z"])]
}

/// What a fresh subscriber of /cpr/estop receives within 1.5 s (the latched values).
fn estop_samples(stack: &Stack) -> Vec<Value> {
    stack.probe(
        &[
            "echo",
            "estop",
            "std_msgs/msg/Bool",
            "--count",
            "10",
            "--timeout",
            "1.5",
        ],
        Duration::from_secs(2),
    )
}

#[test]
fn keys_jog_the_platform_down_and_up_it_stops_and_the_estop_key_latches() {
    let mut stack = Stack::start("teleop", &[], &[]);
    let params = repo_root().join("params/sim.yaml").display().to_string();
    let mut trajectory = stack.ns.command(binary("cpr-trajectory"));
    trajectory.args(["--ros-args", "--params-file", &params, "-p", "mode:=idle"]);
    stack
        .processes
        .push(ChildGuard::spawn("trajectory", trajectory));
    // The loop is closed and the trajectory holds the platform in IDLE.
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let s = stack.echo("status", "cpr_msgs/msg/CprStatus", 1, 3.0);
        let c = stack.echo("controller_state", "cpr_msgs/msg/ControllerState", 3, 3.0);
        if s.first().is_some_and(|s| s["msg"]["phase"] == "IDLE")
            && c.len() == 3
            && c.iter().all(|c| c["msg"]["fault"] == false)
        {
            break;
        }
        assert!(Instant::now() < deadline, "stack not up: {s:?} {c:?}");
    }

    let mut command = stack.ns.command(binary("cpr-teleop"));
    command
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null());
    let mut child = command.spawn().expect("spawn cpr-teleop");
    let stdout = child.stdout.take().expect("stdout");
    let (line_tx, lines) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        for line in std::io::BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
        {
            let _ = line_tx.send(line.clone());
            s.push_str(&line);
            s.push('\n');
        }
        s
    });
    let mut teleop = Teleop {
        child,
        stdout: Some(reader),
        lines,
    };
    std::thread::sleep(Duration::from_millis(1500)); // discovery

    // Key 2 selects 30:2 (/cpr/set_mode): the tool prints the trajectory's answer, and its
    // status line then shows the mode /cpr/status reports.
    let selected = Instant::now();
    teleop.keys("2");
    let answer = teleop.wait_for_line("set_mode 30:2", Duration::from_secs(5));
    assert!(
        answer.as_deref() == Some("set_mode 30:2: mode 30:2"),
        "set_mode answer: {answer:?}"
    );
    let status = teleop.wait_for_line("| mode 30:2 |", Duration::from_secs(3));
    assert!(
        status.is_some(),
        "no status line with mode 30:2 (from /cpr/status)"
    );
    eprintln!(
        "mode 30:2 in the status line {:.2} s after key 2",
        selected.elapsed().as_secs_f64()
    );

    let start = fk(&stack);
    // Down (−z) for 2 s at the default 5 mm/s; it goes on for the key timeout (0.5 s) after
    // the last key: ≈ 12.5 mm.
    teleop.hold("f", 2.0);
    std::thread::sleep(Duration::from_millis(1200));
    let low = fk(&stack);
    std::thread::sleep(Duration::from_millis(1000));
    let low_later = fk(&stack);
    let down = start[2] - low[2];
    eprintln!("down {:.2} mm", down * 1e3);
    // At most 5 mm/s for 2.5 s; a stall of the host between two repeats longer than the
    // key timeout shortens the move, never lengthens it.
    assert!(down > 0.005 && down < 0.0135, "moved down {down} m");
    assert!(
        (low[0] - start[0]).abs() < 2e-4 && (low[1] - start[1]).abs() < 2e-4,
        "only along z: {start:?} → {low:?}"
    );
    assert!(
        (low_later[2] - low[2]).abs() < 5e-5,
        "stopped after the keys stopped: {low:?} → {low_later:?}"
    );
    // The simulator agrees with the FK.
    let truth = stack.sim_command("state").expect("sim state");
    assert!(
        (f(&truth["platform_position_m"][2]) - low_later[2]).abs() < 1e-4,
        "{truth}"
    );

    // Faster (×1.5 → 7.5 mm/s), up (+z) for 1.5 s (+ 0.5 s): ≈ 15 mm.
    teleop.keys("+");
    teleop.hold("r", 1.5);
    std::thread::sleep(Duration::from_millis(1200));
    let high = fk(&stack);
    let up = high[2] - low_later[2];
    eprintln!("up {:.2} mm", up * 1e3);
    // Faster after +: at the old 5 mm/s, 2 s of motion could not pass 10 mm.
    assert!(up > 0.0105 && up < 0.0165, "moved up {up} m");

    // A stop key stops at once, while the key is still repeating.
    teleop.hold("f", 0.5);
    teleop.keys(" ");
    std::thread::sleep(Duration::from_millis(600));
    let a = fk(&stack);
    std::thread::sleep(Duration::from_millis(500));
    let b = fk(&stack);
    assert!(
        (a[2] - b[2]).abs() < 5e-5,
        "still after the stop key: {a:?} → {b:?}"
    );

    // E-stop key: /cpr/estop true, latched.
    teleop.keys("e");
    std::thread::sleep(Duration::from_millis(500));
    let estop = estop_samples(&stack);
    assert!(
        estop.last().is_some_and(|m| m["msg"]["data"] == true),
        "{estop:?}"
    );
    let states = stack.echo("controller_state", "cpr_msgs/msg/ControllerState", 3, 3.0);
    assert!(
        states.iter().all(|s| s["msg"]["fault_reason"] == "e-stop"),
        "{states:?}"
    );

    // Someone else's false does not release it: the e-stop stays asserted while any
    // publisher's latest value is true.
    let _ = stack.probe(
        &[
            "pub",
            "estop",
            "std_msgs/msg/Bool",
            r#"{"data":false}"#,
            "--count",
            "3",
        ],
        Duration::from_secs(5),
    );
    let refused = stack.probe(
        &[
            "call",
            "/cpr/reset",
            "std_srvs/srv/Trigger",
            "--timeout",
            "8",
        ],
        Duration::from_secs(8),
    );
    assert!(
        refused.first().is_some_and(|r| r["success"] == false
            && r["message"].as_str().is_some_and(|m| m.contains("e-stop"))),
        "reset while the tool's e-stop stands: {refused:?}"
    );
    // The tool withdraws its own (E), then the trajectory's reset is accepted, and a late
    // joiner of /cpr/estop (a fresh probe) ends on false.
    teleop.keys("E");
    std::thread::sleep(Duration::from_millis(500));
    let reset = stack.probe(
        &[
            "call",
            "/cpr/reset",
            "std_srvs/srv/Trigger",
            "--timeout",
            "8",
        ],
        Duration::from_secs(8),
    );
    assert!(
        reset.first().is_some_and(|r| r["success"] == true),
        "trajectory reset: {reset:?}"
    );
    std::thread::sleep(Duration::from_millis(800));
    let late = estop_samples(&stack);
    assert!(
        late.last().is_some_and(|m| m["msg"]["data"] == false),
        "a late joiner of /cpr/estop: {late:?}"
    );

    // EOF quits with exit 0; the status line showed the position (mm) and the phase.
    let (status, out) = teleop.finish();
    assert!(status.is_some_and(|s| s.success()), "{status:?}\n{out}");
    assert!(out.contains("z  -1"), "{out}");
    assert!(out.contains("IDLE") || out.contains("STOPPED"), "{out}");
    assert!(out.contains("E-STOP"), "{out}");
    assert!(out.contains("this tool's E-STOP withdrawn"), "{out}");
    assert!(out.contains("| mode 30:2 |"), "{out}");
    // Refused cleanly without a terminal or a pipe.
    let mut closed = stack.ns.command(binary("cpr-teleop"));
    closed.stdin(Stdio::null());
    let o = closed.output().expect("run cpr-teleop");
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("neither a terminal nor a pipe"));
}

/// The usable cylinder of the prototype (eq 18; cpr-model's closed form): R, z_top, z_bottom (m).
fn usable_cylinder() -> (f64, f64, f64) {
    let model = cpr_model::RobotModel::prototype();
    let c = cpr_model::workspace::usable_cylinder_closed_form(model.geometry())
        .expect("the prototype has a usable cylinder");
    (c.radius, c.z_top, c.z_bottom)
}

#[test]
fn teleop_targets_arriving_mid_move_keep_the_platform_in_the_usable_cylinder() {
    // One target a second from an outside node (Cyclone DDS), each clamped into the cylinder,
    // each arriving while the platform still moves toward the previous one: the whole path,
    // braking included, must stay inside (measured from the simulator's true plant state).
    let mut stack = Stack::start("teleop-path", &["--chest-height", "off"], &[]);
    stack.start_node("trajectory", "cpr-trajectory", &["-p", "mode:=idle"]);
    let _ = stack.wait_for_phase("IDLE", 0, Duration::from_secs(30));
    let mut peer = cpr_integration_tests::python_peer(&stack.ns, "cyclone_peer.py");
    let targets = [
        "nan,0,-0.12",
        "1,1,1",
        "0,0,-0.5",
        "0.2,0,-0.12",
        "0.01,0.005,-0.13",
    ];
    peer.arg("teleop-targets")
        .args(targets)
        .args(["--interval", "1", "--delay", "1.5"]);
    let mut peer = ChildGuard::spawn("cyclone targets", peer);
    let (radius, z_top, z_bottom) = usable_cylinder();
    let tolerance = 0.5e-3;
    let mut worst_outside: f64 = 0.0;
    let mut samples = 0;
    let mut sample = |stack: &Stack| {
        let p = stack.plant().position;
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        worst_outside = worst_outside.max((r - radius).max(p[2] - z_top).max(z_bottom - p[2]));
        samples += 1;
        std::thread::sleep(Duration::from_millis(2));
    };
    // While the peer sends (it exits 1 s after its last target) ...
    let deadline = Instant::now() + Duration::from_secs(30);
    while peer
        .child
        .as_mut()
        .is_some_and(|c| c.try_wait().ok().flatten().is_none())
    {
        assert!(Instant::now() < deadline, "the peer did not finish");
        sample(&stack);
    }
    let out = peer
        .wait_with_timeout(Duration::from_secs(5))
        .expect("peer finished");
    let report: Value = serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim())
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
    assert_eq!(report["ok"], true, "{report}");
    let last_sent = f(&report["sent"][4]["t"]);
    let wall = || {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default()
            .as_secs_f64()
    };
    // ... and until 3 s after the last target.
    while wall() < last_sent + 3.0 {
        sample(&stack);
    }
    let end = stack.plant().position;
    eprintln!(
        "teleop path: {samples} samples, worst {:.3} mm outside the cylinder, end {:?} mm",
        worst_outside * 1e3,
        end.map(|c| c * 1e3),
    );
    assert!(
        worst_outside <= tolerance,
        "the platform left the usable cylinder by {:.3} mm (tolerance {:.1} mm)\n{}",
        worst_outside * 1e3,
        tolerance * 1e3,
        stack.stop_and_collect_logs()
    );
    let last = [0.01, 0.005, -0.13];
    let miss = (0..3)
        .map(|i| (end[i] - last[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        miss < tolerance,
        "the last target was not reached within 3 s: {:.3} mm away",
        miss * 1e3
    );
}
