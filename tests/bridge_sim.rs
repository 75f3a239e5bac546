//! cpr-dct0040-bridge against the simulated DCT0040 (dct0040-sim) on a pty, with the
//! bridge's probe node (`bridge_probe` example) publishing commands and recording joint
//! states and /diagnostics. Every DDS process runs in a private network namespace.
//!
//! Build first (same target dir):
//! `cargo build -p cpr-dct0040-bridge --bins --examples -p dct0040-sim`

use cpr_integration_tests::{binary, make_realtime, NetNs};
use serde_json::Value;
use std::fs::File;
use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The tests measure rates and latencies: one at a time.
static SERIAL: Mutex<()> = Mutex::new(());

/// A child process with stdout/stderr in files, killed on drop.
struct Proc {
    child: Child,
    label: String,
    stderr: PathBuf,
}

impl Proc {
    fn spawn(label: &str, mut cmd: Command, dir: &Path) -> Proc {
        let stdout = dir.join(format!("{label}.out"));
        let stderr = dir.join(format!("{label}.err"));
        let child = cmd
            .stdin(Stdio::null())
            .stdout(File::create(&stdout).unwrap())
            .stderr(File::create(&stderr).unwrap())
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {label}: {e}"));
        Proc {
            child,
            label: label.into(),
            stderr,
        }
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    fn wait(&mut self, timeout: Duration) -> Option<std::process::ExitStatus> {
        let start = Instant::now();
        loop {
            if let Ok(Some(s)) = self.child.try_wait() {
                return Some(s);
            }
            if start.elapsed() > timeout {
                eprintln!("{} timed out; stderr:\n{}", self.label, self.stderr());
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

struct Rig {
    ns: NetNs,
    dir: PathBuf,
    sim: Option<Proc>,
    bridge: Option<Proc>,
}

impl Rig {
    fn new(label: &str) -> Rig {
        let dir = std::env::temp_dir().join(format!("bridge-sim-{label}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Rig {
            ns: NetNs::new(label),
            dir,
            sim: None,
            bridge: None,
        }
    }

    fn link(&self) -> PathBuf {
        self.dir.join("ttyDCT")
    }

    fn start_sim(&mut self, extra: &[&str]) {
        let mut c = Command::new(binary("dct0040-sim"));
        c.arg("--link")
            .arg(self.link())
            .arg("--control")
            .arg(self.dir.join("ctl"))
            .args(extra);
        let sim = Proc::spawn("sim", c, &self.dir);
        // SCHED_FIFO 20 as launch-scripts/sim.yaml runs it (as root; normal otherwise).
        make_realtime(sim.child.id(), 20);
        self.sim = Some(sim);
        let start = Instant::now();
        while !self.link().exists() {
            assert!(
                start.elapsed() < Duration::from_secs(5),
                "simulator did not create its link: {}",
                self.sim.as_ref().map(|s| s.stderr()).unwrap_or_default()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    fn start_bridge(&mut self, params: &[&str]) {
        let mut c = self.ns.command(binary("cpr-dct0040-bridge"));
        c.arg("--ros-args")
            .arg("-p")
            .arg(format!("port:={}", self.link().display()));
        for p in params {
            c.arg("-p").arg(p);
        }
        let bridge = Proc::spawn("bridge", c, &self.dir);
        make_realtime(bridge.child.id(), 20);
        self.bridge = Some(bridge);
    }

    /// Starts the probe; `finish` waits for it and parses its lines.
    fn start_probe(&self, args: &[&str]) -> (Proc, PathBuf) {
        let out = self.dir.join("probe.jsonl");
        let mut c = self.ns.command(binary("bridge_probe"));
        c.args(args).arg("--out").arg(&out);
        (Proc::spawn("probe", c, &self.dir), out)
    }

    fn probe(&self, args: &[&str], duration_s: f64) -> Vec<Value> {
        let (probe, out) = self.start_probe(args);
        finish(probe, &out, duration_s)
    }

    /// One command on the simulator's control socket; its one-line answer.
    fn sim_command(&self, command: &str) -> String {
        let mut s = UnixStream::connect(self.dir.join("ctl")).expect("control socket");
        s.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        writeln!(s, "{command}").unwrap();
        let mut line = String::new();
        BufReader::new(s).read_line(&mut line).unwrap();
        line
    }

    fn sim_state(&self) -> Value {
        let line = self.sim_command("state");
        serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: {line}"))
    }

    /// Polls the simulator until `pred` holds on its state (a 5 ms drive watchdog can trip
    /// on a loaded machine; the bridge then recovers within a few hundred ms).
    fn sim_state_until(
        &self,
        what: &str,
        timeout: Duration,
        pred: impl Fn(&Value) -> bool,
    ) -> Value {
        let start = Instant::now();
        loop {
            let state = self.sim_state();
            if pred(&state) {
                return state;
            }
            assert!(
                start.elapsed() < timeout,
                "simulator never {what}: {state}\nbridge:\n{}",
                self.bridge_stderr()
            );
            // Fast enough to act within a few ms of a change (the SIGINT test below signals
            // the bridge the moment it has enabled the drive, while it is still starting).
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    fn bridge_stderr(&self) -> String {
        self.bridge.as_ref().map(|b| b.stderr()).unwrap_or_default()
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        self.bridge.take();
        self.sim.take();
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        } else {
            eprintln!("logs kept in {}", self.dir.display());
        }
    }
}

fn finish(mut probe: Proc, out: &Path, duration_s: f64) -> Vec<Value> {
    let status = probe.wait(Duration::from_secs_f64(duration_s + 20.0));
    assert!(
        status.is_some_and(|s| s.success()),
        "probe failed: {}",
        probe.stderr()
    );
    let text = std::fs::read_to_string(out).unwrap_or_default();
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

fn of_kind<'a>(lines: &'a [Value], kind: &str) -> Vec<&'a Value> {
    lines.iter().filter(|l| l["kind"] == kind).collect()
}

fn diags<'a>(lines: &'a [Value], component: &str) -> Vec<&'a Value> {
    let name = format!("cpr_dct0040_bridge: {component}");
    lines
        .iter()
        .filter(|l| l["kind"] == "diag" && l["name"] == name.as_str())
        .collect()
}

fn num(v: &Value) -> f64 {
    match v {
        Value::Number(n) => n.as_f64().unwrap_or(f64::NAN),
        Value::String(s) => s.parse().unwrap_or(f64::NAN),
        _ => f64::NAN,
    }
}

fn vec3(v: &Value) -> [f64; 3] {
    [num(&v[0]), num(&v[1]), num(&v[2])]
}

fn summary(lines: &[Value]) -> &Value {
    lines
        .iter()
        .rev()
        .find(|l| l["kind"] == "summary")
        .expect("summary line")
}

/// The relaxations of `params/sim.yaml` for a loaded 2-core host: commands stale after 10
/// cycles instead of 3, a 20 ms drive watchdog instead of 5 ms. Tests of other rules use
/// them so that a stall of the machine does not trip a watchdog in the middle of the test.
const LOADED_HOST: &[&str] = &["command_timeout_cycles:=10", "drive_watchdog:=0.02"];

#[test]
fn joint_states_flow_one_per_cycle_at_the_default_baud() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rig = Rig::new("rate");
    rig.start_sim(&[]);
    rig.start_bridge(&[]);
    let lines = rig.probe(&["--duration", "4", "--print-states"], 4.0);
    let s = summary(&lines);
    let rate = num(&s["rate_hz_last2s"]);
    eprintln!("joint_states rate over the last 2 s: {rate:.1} Hz; summary {s}");
    // That states flow, one per cycle: not how close to 1 kHz a loaded 2-core machine keeps
    // the cycle (that is the benchmark's, `cargo run -p cpr-dct0040-bridge --example
    // cycle_bench`); a quarter of the rate would be a broken cycle, not a slow machine.
    assert!(
        rate >= 250.0,
        "joint_states at {rate} Hz; bridge:\n{}",
        rig.bridge_stderr()
    );

    let states = of_kind(&lines, "js");
    let last = states.last().expect("joint states");
    assert_eq!(
        last["name"],
        serde_json::json!(["screw_1", "screw_2", "screw_3"])
    );
    assert_eq!(last["frame_id"], "");
    // Stamped with the time the drive sampled it: close to the receiver's clock, increasing.
    let lag = num(&last["wall"]) - num(&last["stamp"]);
    assert!((0.0..0.05).contains(&lag), "stamp lag {lag}");
    let stamps: Vec<f64> = states.iter().map(|j| num(&j["stamp"])).collect();
    assert!(
        stamps.windows(2).all(|w| w[1] >= w[0]),
        "stamps not monotonic"
    );
    // At rest with zero torque (no controller): the screws stay locked at home.
    assert!(
        vec3(&last["position"]).iter().all(|p| p.abs() < 1e-3),
        "{last}"
    );
    assert!(vec3(&last["effort"]).iter().all(|e| *e == 0.0), "{last}");

    let link = diags(&lines, "serial link");
    let l = link.last().expect("serial link diagnostics");
    for key in [
        "frames_ok",
        "crc_errors",
        "garbage_bytes",
        "timeouts",
        "reconnects",
        "cycle_time_us_p50",
        "cycle_time_us_max",
    ] {
        assert!(l["values"].get(key).is_some(), "no {key} in {l}");
    }
    assert!(num(&l["values"]["frames_ok"]) > 1000.0, "{l}");
    eprintln!(
        "round trip p50 {} us, p99 {} us, max {} us",
        l["values"]["cycle_time_us_p50"],
        l["values"]["cycle_time_us_p99"],
        l["values"]["cycle_time_us_max"]
    );
    let commands = diags(&lines, "effort commands");
    assert!(commands
        .iter()
        .any(|d| d["values"].get("command_age_ms").is_some()));
    let drive = diags(&lines, "drive");
    assert!(
        drive
            .iter()
            .rev()
            .take(5)
            .any(|d| d["values"]["enabled"] == "true"),
        "{:?}",
        drive.last()
    );
    let state = rig.sim_state_until("enabled", Duration::from_secs(2), |s| s["enabled"] == true);
    assert_eq!(
        state["watchdog_timeout_us"], 5000,
        "drive watchdog configured: {state}"
    );
}

/// A reply that arrives late (here every reply 0.8 ms late, by the simulator's fault
/// injection) keeps the time of its measurement: the joint state's stamp is when the drive
/// sampled it (the request on the wire), not when the reply came in, so the controller does
/// not compare an old measurement with a newer setpoint.
#[test]
fn a_late_reply_is_stamped_with_the_time_it_was_sampled() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rig = Rig::new("stamp");
    rig.start_sim(&["--fault", "latency=0.8ms"]);
    rig.start_bridge(&[]);
    let lines = rig.probe(&["--duration", "3", "--print-states"], 3.0);
    let mut lags: Vec<f64> = of_kind(&lines, "js")
        .iter()
        .map(|j| num(&j["wall"]) - num(&j["stamp"]))
        .collect();
    assert!(lags.len() > 500, "{} joint states", lags.len());
    lags.sort_by(f64::total_cmp);
    let median = lags[lags.len() / 2];
    eprintln!("receive time − stamp: median {:.3} ms", median * 1e3);
    // Reply wire time at 1 Mbaud (50 bytes: 0.5 ms) + the 0.8 ms delay + DDS; stamping at
    // the arrival would leave only the DDS hop (≈ 0.1–0.3 ms).
    assert!(
        (1.1e-3..5e-3).contains(&median),
        "median lag {:.3} ms",
        median * 1e3
    );
}

/// Forward dynamics of the prototype from (θ, θ̇) under constant torque, for `t` seconds.
fn predict(theta: [f64; 3], rate: [f64; 3], torque: [f64; 3], t: f64) -> [f64; 3] {
    use cpr_model::dynamics::dynamics_at_screw_state;
    use nalgebra::Vector3;
    let model = cpr_model::RobotModel::prototype();
    let mut q = Vector3::from(theta);
    let mut v = Vector3::from(rate);
    let tau = Vector3::from(torque);
    let steps = 2000;
    let dt = t / steps as f64;
    for _ in 0..steps {
        let a = dynamics_at_screw_state(&model, &q, &v)
            .and_then(|d| d.acceleration(&v, &tau))
            .expect("dynamics");
        v += a * dt;
        q += v * dt;
    }
    [q.x, q.y, q.z]
}

#[test]
fn a_constant_torque_moves_the_robot_as_the_model_predicts_then_stale_commands_stop_it() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rig = Rig::new("torque");
    rig.start_sim(&[]);
    // DDS jitter on a loaded 2-core machine exceeds 3 ms now and then; this test is about
    // the motion, so it tolerates 20 cycles (the staleness rule itself is tested below).
    rig.start_bridge(LOADED_HOST);
    let tau = 0.01;
    let lines = rig.probe(
        &[
            "--duration",
            "3",
            "--effort",
            "0.01,0.01,0.01",
            "--effort-start",
            "1.0",
            "--effort-stop",
            "1.3",
            "--print-states",
        ],
        3.0,
    );
    let states = of_kind(&lines, "js");
    let is_applied = |j: &Value| vec3(&j["effort"]).iter().all(|e| (e - tau).abs() < 1e-6);
    let applied: Vec<&&Value> = states.iter().filter(|j| is_applied(j)).collect();
    assert!(
        applied.len() > 50,
        "torque applied in {} states; bridge:\n{}",
        applied.len(),
        rig.bridge_stderr()
    );
    // The first 100 ms run of states with the torque applied throughout (a watchdog trip
    // on a loaded machine would lock the screws in between).
    let window = 0.1;
    let mut run_start = 0;
    let mut pair = None;
    for i in 0..states.len() {
        if !is_applied(states[i]) {
            run_start = i + 1;
            continue;
        }
        if num(&states[i]["stamp"]) - num(&states[run_start]["stamp"]) >= window {
            pair = Some((states[run_start], states[i]));
            break;
        }
    }
    let (s0, s1) = pair.expect("100 ms of uninterrupted torque");
    let t0 = num(&s0["stamp"]);
    let dt = num(&s1["stamp"]) - t0;
    let (q0, v0, q1) = (
        vec3(&s0["position"]),
        vec3(&s0["velocity"]),
        vec3(&s1["position"]),
    );
    let predicted = predict(q0, v0, [tau; 3], dt);
    eprintln!("over {dt:.4} s: measured {q0:?} → {q1:?}, model predicts {predicted:?}");
    for i in 0..3 {
        let moved = q1[i] - q0[i];
        let expected = predicted[i] - q0[i];
        assert!(
            expected.abs() > 0.05,
            "the model predicts motion: {expected}"
        );
        assert_eq!(moved.signum(), expected.signum(), "axis {i}: direction");
        let ratio = moved / expected;
        assert!(
            (0.8..1.25).contains(&ratio),
            "axis {i}: moved {moved}, model {expected}"
        );
    }

    // Commands stop at 1.3 s: zero torque after 10 cycles (bounded here by what no stall of
    // the host breaks), screws lock, ERROR diagnostic.
    let last_cmd_wall = applied.last().map(|j| num(&j["stamp"])).unwrap();
    let after: Vec<&&Value> = states
        .iter()
        .filter(|j| num(&j["stamp"]) > last_cmd_wall + 0.1)
        .collect();
    assert!(!after.is_empty());
    for j in &after {
        assert!(
            vec3(&j["effort"]).iter().all(|e| *e == 0.0),
            "not zero after stale: {j}"
        );
    }
    let stale_diag = diags(&lines, "effort commands")
        .into_iter()
        .find(|d| num(&d["wall"]) > last_cmd_wall && d["level"] == 2)
        .unwrap_or_else(|| panic!("no ERROR diagnostic for stale commands"));
    assert!(
        stale_diag["message"].as_str().unwrap().contains("stale"),
        "{stale_diag}"
    );
    assert_eq!(stale_diag["values"]["stale"], "true");
    let state = rig.sim_state();
    assert_eq!(
        state["torques_nm"],
        serde_json::json!([0.0, 0.0, 0.0]),
        "{state}"
    );
    assert_eq!(
        state["locked"],
        serde_json::json!([true, true, true]),
        "{state}"
    );
    assert!(
        vec3(&state["screw_angles_rad"]).iter().all(|a| *a > 0.05),
        "moved and held: {state}"
    );
}

#[test]
fn commands_that_end_on_zero_torque_are_reported_as_an_orderly_end_not_an_error() {
    // The controller's safe stop: its last command is zero torque, then nothing. The bridge
    // sends zero torque as for any stale command, but reports INFO (OK on /diagnostics),
    // so that the supervisor does not take an orderly stop for a fault.
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rig = Rig::new("orderly-end");
    rig.start_sim(&[]);
    rig.start_bridge(LOADED_HOST);
    let lines = rig.probe(
        &[
            "--duration",
            "2.5",
            "--effort",
            "0,0,0",
            "--effort-start",
            "0.8",
            "--effort-stop",
            "1.2",
        ],
        2.5,
    );
    let commands = diags(&lines, "effort commands");
    let fresh_wall = commands
        .iter()
        .find(|d| d["message"] == "fresh effort commands")
        .map(|d| num(&d["wall"]))
        .unwrap_or_else(|| panic!("commands never fresh: {commands:?}"));
    let after: Vec<&&Value> = commands
        .iter()
        .filter(|d| num(&d["wall"]) > fresh_wall)
        .collect();
    let ended = after
        .iter()
        .find(|d| d["values"]["stale"] == "true")
        .unwrap_or_else(|| panic!("no stale report after the commands ended: {after:?}"));
    assert_eq!(ended["level"], 0, "{ended}");
    assert!(
        ended["message"]
            .as_str()
            .is_some_and(|m| m.contains("effort commands ended (last was zero torque)")),
        "{ended}"
    );
    assert!(
        after.iter().all(|d| d["level"] != 2),
        "an ERROR after an orderly end: {after:?}"
    );
    assert_eq!(ended["values"]["stale_lost_episodes"], "0", "{ended}");
    let log = rig.bridge_stderr();
    assert!(
        log.lines()
            .any(|l| l.contains("[INFO]") && l.contains("effort commands ended")),
        "{log}"
    );
    assert!(
        !log.lines()
            .any(|l| l.contains("[ERROR]") && l.contains("effort commands")),
        "no ERROR line for an orderly end: {log}"
    );
}

#[test]
fn estop_zeroes_torque_and_stays_latched_until_enable() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rig = Rig::new("estop");
    rig.start_sim(&[]);
    // The e-stop rule, not the staleness rules: those are relaxed as on the simulated stack.
    rig.start_bridge(LOADED_HOST);
    // A small torque; e-stop at 1.5 s, ~/enable refused while it is active (1.8 s), release
    // at 2.2 s (the drive stays disabled: latched), ~/enable at 2.6 s succeeds.
    let (probe, out) = rig.start_probe(&[
        "--duration",
        "4",
        "--effort",
        "0.005,0.005,0.005",
        "--effort-start",
        "0.5",
        "--estop-at",
        "1.5",
        "--enable-at",
        "1.8,2.6",
        "--estop-release-at",
        "2.2",
        "--print-states",
    ]);
    // Between the e-stop (1.5 s of the probe's run) and the successful ~/enable (2.6 s):
    // the drive disabled. Polled, since the probe's own start may lag on a loaded host.
    rig.sim_state_until("enabled", Duration::from_secs(5), |s| s["enabled"] == true);
    let during = rig.sim_state_until("disabled by the e-stop", Duration::from_secs(5), |s| {
        s["enabled"] == false
    });
    let lines = finish(probe, &out, 4.0);
    assert_eq!(
        during["enabled"], false,
        "drive disabled during e-stop: {during}"
    );
    assert_eq!(
        during["torques_nm"],
        serde_json::json!([0.0, 0.0, 0.0]),
        "{during}"
    );

    let event = |what: &str| {
        of_kind(&lines, "event")
            .into_iter()
            .filter(|e| e["what"] == what)
            .cloned()
            .collect::<Vec<Value>>()
    };
    let estop_wall = num(&event("estop true")[0]["wall"]);
    let states = of_kind(&lines, "js");
    let before: Vec<_> = states
        .iter()
        .filter(|j| num(&j["stamp"]) < estop_wall && num(&j["t"]) > 1.0)
        .collect();
    let applied = before
        .iter()
        .filter(|j| vec3(&j["effort"]).iter().all(|e| (e - 0.005).abs() < 1e-6))
        .count();
    assert!(
        applied * 2 >= before.len() && before.len() > 100,
        "torque applied before the e-stop in {applied} of {} states; bridge:\n{}",
        before.len(),
        rig.bridge_stderr()
    );
    let zero_at = states
        .iter()
        .find(|j| num(&j["stamp"]) > estop_wall && vec3(&j["effort"]).iter().all(|e| *e == 0.0))
        .map(|j| num(&j["stamp"]))
        .expect("zero torque after the e-stop");
    let latency = zero_at - estop_wall;
    eprintln!(
        "e-stop published → first zero-torque state: {:.2} ms",
        latency * 1e3
    );
    // DDS delivery + one cycle, a few ms here; the bound is what no stall of a loaded 2-core
    // host breaks (the within-one-cycle rule itself: the bridge core's unit tests and
    // nodes/cpr-sim/tests/faults.rs, on a simulated clock).
    assert!(latency < 0.1, "zero torque {latency} s after the e-stop");
    let enables = event("enable");
    assert_eq!(enables.len(), 2, "{enables:?}");
    let enable_ok_wall = num(&enables[1]["wall"]);
    // Zero torque from the e-stop until the successful ~/enable (release alone is not enough).
    for j in states
        .iter()
        .filter(|j| num(&j["stamp"]) > zero_at && num(&j["stamp"]) < enable_ok_wall - 0.05)
    {
        assert!(
            vec3(&j["effort"]).iter().all(|e| *e == 0.0),
            "torque during e-stop: {j}"
        );
    }
    // Enable while the e-stop is active is refused; after release it succeeds.
    assert_eq!(enables[0]["success"], false, "{:?}", enables[0]);
    assert!(enables[0]["message"].as_str().unwrap().contains("e-stop"));
    assert_eq!(enables[1]["success"], true, "{:?}", enables[1]);
    let resumed = states
        .iter()
        .filter(|j| num(&j["stamp"]) > enable_ok_wall + 0.05)
        .filter(|j| vec3(&j["effort"]).iter().all(|e| (e - 0.005).abs() < 1e-6))
        .count();
    assert!(
        resumed > 50,
        "torque resumed after ~/enable in {resumed} states"
    );
    let drive = diags(&lines, "drive");
    assert!(
        drive
            .iter()
            .any(|d| d["level"] == 2 && d["message"].as_str().unwrap().contains("e-stop")),
        "an ERROR diagnostic names the e-stop"
    );
    assert!(
        drive
            .iter()
            .any(|d| num(&d["wall"]) > enable_ok_wall && d["level"] == 0),
        "drive OK after ~/enable: {:?}",
        drive.last()
    );
}

#[test]
fn line_faults_and_a_disconnect_are_counted_reported_and_recovered() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rig = Rig::new("faults");
    // The bridge starts before the port exists: INFO "waiting for the drive" within the
    // start-up grace (2 s; ERROR after it), retries, no exit.
    rig.start_bridge(&["reconnect_min:=0.05", "reconnect_max:=0.4"]);
    let (probe, out) = rig.start_probe(&["--duration", "6", "--print-states"]);
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        rig.bridge
            .as_mut()
            .unwrap()
            .child
            .try_wait()
            .unwrap()
            .is_none(),
        "bridge exited without its port: {}",
        rig.bridge_stderr()
    );
    rig.start_sim(&["--fault", "corrupt=0.0005,drop=0.0002", "--seed", "7"]);
    std::thread::sleep(Duration::from_millis(1500));
    assert_eq!(rig.sim_command("disconnect 300ms").trim(), "ok");
    let lines = finish(probe, &out, 6.0);

    let link = diags(&lines, "serial link");
    assert!(
        link.iter().any(|d| d["level"] == 0
            && d["values"]["connected"] == "false"
            && d["message"]
                .as_str()
                .is_some_and(|m| m.starts_with("waiting for the drive"))),
        "INFO (OK) while the port is missing at start-up: {link:?}"
    );
    assert!(
        link.iter()
            .any(|d| d["level"] == 2 && d["values"]["connected"] == "false"),
        "ERROR while the port is missing after the link was up"
    );
    let last = link.last().expect("diagnostics");
    let v = &last["values"];
    eprintln!("final link counters: {v}");
    assert!(
        num(&v["crc_errors"]) + num(&v["framing_errors"]) > 0.0,
        "{v}"
    );
    assert!(num(&v["timeouts"]) > 0.0, "{v}");
    assert!(num(&v["reconnects"]) >= 1.0, "{v}");
    assert!(num(&v["garbage_bytes"]) > 0.0, "{v}");
    assert_eq!(v["connected"], "true", "{v}");
    // Recovered: states flow again, drive enabled (watchdog re-configured after reconnect).
    let rate = num(&summary(&lines)["rate_hz_last2s"]);
    assert!(
        rate >= 250.0,
        "rate after recovery {rate}; bridge:\n{}",
        rig.bridge_stderr()
    );
    let drive = diags(&lines, "drive");
    assert!(
        drive
            .iter()
            .rev()
            .take(5)
            .any(|d| d["values"]["enabled"] == "true"),
        "{:?}",
        drive.last()
    );
    let state = rig.sim_state_until("enabled", Duration::from_secs(2), |s| s["enabled"] == true);
    assert_eq!(state["watchdog_timeout_us"], 5000, "{state}");
    assert!(state["injected"]["disconnects"].as_u64().unwrap() >= 1);
    // Reported in the log too: an ERROR of the serial link after it had been up (its
    // message is the link's state when the report went out: "lost", "vanished", or the
    // reconnection's "cannot open" when the report comes after the first retry). Up shows
    // as the INFO "serial link: PORT at BAUD baud", or, while the injected faults go on,
    // as the WARN of the faults counted on the open link.
    let log = rig.bridge_stderr();
    let mut up = false;
    let mut error_after_up = false;
    for line in log.lines() {
        up |= (line.contains("[INFO]") && line.contains("serial link: /"))
            || (line.contains("[WARN]") && line.contains("serial link: since last report"));
        error_after_up |= up && line.contains("[ERROR]") && line.contains("serial link: ");
    }
    assert!(
        error_after_up,
        "no serial link ERROR after the link was up: {log}"
    );
}

#[test]
fn bad_parameters_exit_2_with_one_line_and_rejected_commands_are_reported() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rig = Rig::new("badparam");
    for (param, needle) in [("parity:=mark", "parity"), ("baud_rate:=0", "baud_rate")] {
        let mut c = rig.ns.command(binary("cpr-dct0040-bridge"));
        c.args(["--ros-args", "-p", param]);
        let mut p = Proc::spawn("badparam", c, &rig.dir);
        let status = p.wait(Duration::from_secs(10)).expect("exits");
        let err = p.stderr();
        assert_eq!(status.code(), Some(2), "{param}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{err}");
    }
    rig.start_sim(&[]);
    rig.start_bridge(&[]);
    let lines = rig.probe(
        &[
            "--duration",
            "2.5",
            "--effort",
            "0.005,0.005,0.005",
            "--effort-start",
            "0.5",
            "--effort-stop",
            "0.9",
            "--bad-effort-at",
            "1.0",
        ],
        2.5,
    );
    let commands = diags(&lines, "effort commands");
    assert!(
        commands
            .iter()
            .any(|d| d["level"] == 2 && d["message"].as_str().unwrap().contains("rejected")),
        "{commands:?}"
    );
    assert!(num(&commands.last().unwrap()["values"]["rejected"]) >= 2.0);
    assert!(rig.bridge_stderr().contains("rejected"));
}

/// The bridge parameter for the drive's longest command watchdog (`WATCHDOG_MAX_US`, 1 s).
const LONGEST_DRIVE_WATCHDOG: &str = "drive_watchdog:=1.0";

#[test]
fn a_dead_bridge_ends_in_zero_torque_by_the_drive_watchdog_and_sigint_disables() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rig = Rig::new("dead");
    rig.start_sim(&[]);
    rig.start_bridge(&["command_timeout_cycles:=20"]);
    let (probe, out) = rig.start_probe(&[
        "--duration",
        "3",
        "--effort",
        "0.005,0.005,0.005",
        "--print-states",
    ]);
    let torqued = rig.sim_state_until("applying torque", Duration::from_secs(3), |s| {
        vec3(&s["torques_nm"])
            .iter()
            .all(|t| (t - 0.005).abs() < 1e-9)
    });
    assert_eq!(torqued["watchdog_timeout_us"], 5000);
    // SIGKILL: the bridge sends nothing more; the drive's 5 ms watchdog zeroes the torque.
    rig.bridge.as_mut().unwrap().child.kill().unwrap();
    let _ = rig.bridge.as_mut().unwrap().child.wait();
    std::thread::sleep(Duration::from_millis(30));
    let state = rig.sim_state();
    assert_eq!(state["watchdog"], true, "{state}");
    assert_eq!(state["enabled"], false, "{state}");
    assert_eq!(
        state["torques_nm"],
        serde_json::json!([0.0, 0.0, 0.0]),
        "{state}"
    );
    drop(finish(probe, &out, 3.0));

    // A new bridge clears the trip and enables again; SIGINT then disables the drive cleanly,
    // even when it comes the moment the drive is enabled, while the bridge's DDS side is
    // still starting (the handler is installed before the serial thread starts). These
    // bridges set the drive's longest watchdog (1 s): a drive found disabled right after the
    // exit, its watchdog not tripped, was disabled by the bridge, and a stall of this machine
    // longer than 5 ms (the default; it happens while the DDS side starts) cannot trip it
    // first.
    rig.start_bridge(&[LONGEST_DRIVE_WATCHDOG]);
    let enabled = rig.sim_state_until("re-enabled", Duration::from_secs(5), |s| {
        s["enabled"] == true
    });
    assert_eq!(enabled["watchdog_timeout_us"], 1_000_000, "{enabled}");
    let pid = rig.bridge.as_ref().unwrap().child.id();
    let _ = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status();
    let status = rig.bridge.as_mut().unwrap().wait(Duration::from_secs(10));
    assert!(status.is_some_and(|s| s.success()), "{:?}", status);
    let state = rig.sim_state();
    assert_eq!(state["enabled"], false, "disabled on exit: {state}");
    assert_eq!(
        state["watchdog"], false,
        "not left to the watchdog: {state}"
    );

    // Earlier still: a SIGINT at the bridge's first serial request, before its DDS side runs.
    let before = num(&rig.sim_state()["requests"]);
    rig.start_bridge(&[LONGEST_DRIVE_WATCHDOG]);
    rig.sim_state_until("asked by the new bridge", Duration::from_secs(10), |s| {
        num(&s["requests"]) > before
    });
    let pid = rig.bridge.as_ref().unwrap().child.id();
    let _ = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status();
    let status = rig.bridge.as_mut().unwrap().wait(Duration::from_secs(10));
    assert!(
        status.is_some_and(|s| s.success()),
        "a SIGINT while starting ends in the orderly exit, not the default kill: {status:?}"
    );
    let state = rig.sim_state_until("disabled", Duration::from_secs(2), |s| {
        s["enabled"] == false
    });
    assert_eq!(
        state["watchdog"], false,
        "not left to the watchdog: {state}"
    );
}
