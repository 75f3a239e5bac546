//! The binary over a real pseudo-terminal, spoken to with the codec like the bridge does.

use cpr_model::dynamics::dynamics_at_screw_state;
use dct0040_protocol::{Command, FaultBits, Frame, NackCode, Reply, Request, StatusBits};
use dct0040_sim::client::{ClientError, PtyClient};
use dct0040_sim::{Plant, PlantConfig};
use nalgebra::Vector3;
use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Proc, Stdio};
use std::time::{Duration, Instant};

const TIMEOUT: Duration = Duration::from_millis(500);
const COUNTS_PER_REV: u32 = 16_384;

/// The simulator process; killed (and reaped) when dropped, even if the test fails.
struct Sim {
    child: Child,
    dir: tempfile::TempDir,
}

impl Sim {
    fn start(extra: &[&str]) -> Sim {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("ttyDCT");
        let control = dir.path().join("control.sock");
        let child = Proc::new(env!("CARGO_BIN_EXE_dct0040-sim"))
            .arg("--link")
            .arg(&link)
            .arg("--control")
            .arg(&control)
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let sim = Sim { child, dir };
        let deadline = Instant::now() + Duration::from_secs(10);
        while !(sim.link().exists() && sim.control_path().exists()) {
            assert!(
                Instant::now() < deadline,
                "the simulator did not create its link"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        sim
    }

    fn link(&self) -> PathBuf {
        self.dir.path().join("ttyDCT")
    }

    fn control_path(&self) -> PathBuf {
        self.dir.path().join("control.sock")
    }

    fn client(&self) -> PtyClient {
        PtyClient::open(&self.link(), 1).unwrap()
    }

    fn control(&self, line: &str) -> String {
        let mut s = UnixStream::connect(self.control_path()).unwrap();
        writeln!(s, "{line}").unwrap();
        let mut answer = String::new();
        BufReader::new(s).read_line(&mut answer).unwrap();
        answer.trim().to_string()
    }

    fn state(&self) -> serde_json::Value {
        serde_json::from_str(&self.control("state")).unwrap()
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn state(reply: Reply) -> dct0040_protocol::DriveState {
    match reply {
        Reply::State(s) => s,
        other => panic!("expected State, got {other:?}"),
    }
}

fn ack(reply: Reply, command: Command) {
    match reply {
        Reply::Ack { command: c, .. } if c == command => {}
        other => panic!("expected Ack of {command:?}, got {other:?}"),
    }
}

fn nack(reply: Reply, code: NackCode) {
    match reply {
        Reply::Nack { code: c, .. } if c == code => {}
        other => panic!("expected Nack {code:?}, got {other:?}"),
    }
}

fn angles(s: &dct0040_protocol::DriveState) -> Vector3<f64> {
    Vector3::from_fn(|i, _| s.axes[i].screw_angle_rad(COUNTS_PER_REV).unwrap())
}

#[test]
fn enable_set_torques_read_state_and_the_motion_the_model_predicts() {
    let sim = Sim::start(&[]);
    let mut c = sim.client();
    ack(
        c.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );
    let s0 = state(c.exchange(&Request::ReadState, TIMEOUT).unwrap());
    assert!(!s0.status.contains(StatusBits::ENABLED));
    assert_eq!(angles(&s0), Vector3::zeros());
    nack(
        c.exchange(
            &Request::SetTorques {
                torques_nm: [0.01; 3],
            },
            TIMEOUT,
        )
        .unwrap(),
        NackCode::NOT_ENABLED,
    );
    ack(
        c.exchange(
            &Request::ConfigureWatchdog {
                timeout_us: 500_000,
            },
            TIMEOUT,
        )
        .unwrap(),
        Command::ConfigureWatchdog,
    );
    ack(
        c.exchange(&Request::Enable, TIMEOUT).unwrap(),
        Command::Enable,
    );

    // A constant torque 30 % above the holding torque lifts the platform.
    let model = cpr_model::RobotModel::prototype();
    let g = dynamics_at_screw_state(&model, &Vector3::zeros(), &Vector3::zeros())
        .unwrap()
        .gravity;
    let tau = g * 1.3;
    let torques_nm = [tau.x as f32, tau.y as f32, tau.z as f32];
    let first = state(
        c.exchange(&Request::SetTorques { torques_nm }, TIMEOUT)
            .unwrap(),
    );
    assert!(first.status.contains(StatusBits::ENABLED));
    assert_eq!(first.axes[0].torque_nm, torques_nm[0]);
    let mut last = first;
    let t_start = Instant::now();
    while t_start.elapsed() < Duration::from_millis(150) {
        last = state(
            c.exchange(&Request::SetTorques { torques_nm }, TIMEOUT)
                .unwrap(),
        );
    }
    let elapsed = (last.timestamp_us - first.timestamp_us) as f64 * 1e-6;
    assert!(elapsed > 0.14, "{elapsed}");

    // The pure plant with the same torque for the same drive time.
    let mut plant = Plant::new(PlantConfig::default()).unwrap();
    plant.set_torque(Vector3::new(
        f64::from(torques_nm[0]),
        f64::from(torques_nm[1]),
        f64::from(torques_nm[2]),
    ));
    plant.advance_to(elapsed);
    let predicted = plant.screw_angles();
    let measured = angles(&last) - angles(&first);
    println!("moved {measured} rad in {elapsed} s; model {predicted}");
    assert!(
        predicted.x > 5.0,
        "the test torque should move the screws: {predicted}"
    );
    // Timestamps are sampled on the 50 µs grid and the encoder has 16384 counts/rev.
    let tol = 0.01 * predicted.norm() + 3.0 * std::f64::consts::TAU / f64::from(COUNTS_PER_REV);
    assert!(
        (measured - predicted).norm() < tol,
        "{measured} vs {predicted}"
    );
    // Velocity readback too.
    let w = Vector3::from_fn(|i, _| f64::from(last.axes[i].velocity_rad_s));
    assert!((w - plant.screw_rates()).norm() < 0.02 * plant.screw_rates().norm());

    // The true state over the control socket agrees.
    let js = sim.state();
    assert_eq!(js["enabled"], true);
    assert!(js["platform_position_m"][2].as_f64().unwrap() > model.home_position().z);

    // Disable: torque zero, the screws hold.
    ack(
        c.exchange(&Request::Disable, TIMEOUT).unwrap(),
        Command::Disable,
    );
    let a = state(c.exchange(&Request::ReadState, TIMEOUT).unwrap());
    std::thread::sleep(Duration::from_millis(50));
    let b = state(c.exchange(&Request::ReadState, TIMEOUT).unwrap());
    assert_eq!(a.axes[0].torque_nm, 0.0);
    assert_eq!(angles(&a), angles(&b));
    assert_eq!(b.axes[1].velocity_rad_s, 0.0);
}

#[test]
fn the_watchdog_zeroes_torque_after_the_timeout() {
    let sim = Sim::start(&[]);
    let mut c = sim.client();
    ack(
        c.exchange(&Request::ConfigureWatchdog { timeout_us: 20_000 }, TIMEOUT)
            .unwrap(),
        Command::ConfigureWatchdog,
    );
    // A timeout of 0 (the codec refuses to encode it; send the raw frame).
    let bad = Frame::new(1, Command::ConfigureWatchdog, 200, &0u32.to_le_bytes()).unwrap();
    c.write_raw(bad.to_bytes().as_slice()).unwrap();
    nack(c.receive(200, TIMEOUT).unwrap(), NackCode::INVALID_ARGUMENT);
    // A NaN torque: Nack INVALID_ARGUMENT.
    let mut payload = [0u8; 12];
    payload[4..8].copy_from_slice(&f32::NAN.to_le_bytes());
    let nan = Frame::new(1, Command::SetTorques, 201, &payload).unwrap();
    c.write_raw(nan.to_bytes().as_slice()).unwrap();
    nack(c.receive(201, TIMEOUT).unwrap(), NackCode::INVALID_ARGUMENT);
    ack(
        c.exchange(&Request::Enable, TIMEOUT).unwrap(),
        Command::Enable,
    );
    let s = state(
        c.exchange(
            &Request::SetTorques {
                torques_nm: [0.004; 3],
            },
            TIMEOUT,
        )
        .unwrap(),
    );
    assert!(s.status.contains(StatusBits::ENABLED));
    std::thread::sleep(Duration::from_millis(60));
    let a = state(c.exchange(&Request::ReadState, TIMEOUT).unwrap());
    assert!(a.status.contains(StatusBits::WATCHDOG_TRIPPED));
    assert!(a.status.contains(StatusBits::FAULT));
    assert!(!a.status.contains(StatusBits::ENABLED));
    assert_eq!(a.axes.map(|x| x.torque_nm), [0.0; 3]);
    // Held by the self-locking screws.
    std::thread::sleep(Duration::from_millis(30));
    let b = state(c.exchange(&Request::ReadState, TIMEOUT).unwrap());
    assert_eq!(angles(&a), angles(&b));
    nack(
        c.exchange(
            &Request::SetTorques {
                torques_nm: [0.0; 3],
            },
            TIMEOUT,
        )
        .unwrap(),
        NackCode::NOT_ENABLED,
    );
    nack(
        c.exchange(&Request::Enable, TIMEOUT).unwrap(),
        NackCode::FAULT_LATCHED,
    );
    match c.exchange(&Request::ReadFaults, TIMEOUT).unwrap() {
        Reply::FaultReport(f) => {
            assert!(f.latched.contains(FaultBits::WATCHDOG));
            assert_eq!(f.fault_count, 1);
        }
        other => panic!("{other:?}"),
    }
    ack(
        c.exchange(&Request::ClearFaults, TIMEOUT).unwrap(),
        Command::ClearFaults,
    );
    ack(
        c.exchange(&Request::Enable, TIMEOUT).unwrap(),
        Command::Enable,
    );
    let s = state(
        c.exchange(
            &Request::SetTorques {
                torques_nm: [0.0; 3],
            },
            TIMEOUT,
        )
        .unwrap(),
    );
    assert!(!s.status.contains(StatusBits::WATCHDOG_TRIPPED));
    // E-stop from the control socket.
    assert_eq!(sim.control("estop on"), "ok");
    let e = state(c.exchange(&Request::ReadState, TIMEOUT).unwrap());
    assert!(e.status.contains(StatusBits::ESTOP) && !e.status.contains(StatusBits::ENABLED));
    nack(
        c.exchange(&Request::Enable, TIMEOUT).unwrap(),
        NackCode::ESTOP_ACTIVE,
    );
    assert_eq!(sim.control("estop off"), "ok");
    ack(
        c.exchange(&Request::ClearFaults, TIMEOUT).unwrap(),
        Command::ClearFaults,
    );
}

#[test]
fn addresses_broadcast_and_garbage() {
    let sim = Sim::start(&["--address", "3"]);
    let mut c = PtyClient::open(&sim.link(), 3).unwrap();
    ack(
        c.exchange(&Request::Enable, TIMEOUT).unwrap(),
        Command::Enable,
    );
    // Another drive's address: no reply.
    let seq = c.send_to(4, &Request::Heartbeat).unwrap();
    assert!(matches!(
        c.receive(seq, Duration::from_millis(50)),
        Err(ClientError::Timeout)
    ));
    // Broadcast Disable: executed, not answered.
    let seq = c.send_to(0, &Request::Disable).unwrap();
    assert!(matches!(
        c.receive(seq, Duration::from_millis(50)),
        Err(ClientError::Timeout)
    ));
    let s = state(c.exchange(&Request::ReadState, TIMEOUT).unwrap());
    assert!(!s.status.contains(StatusBits::ENABLED));
    // Garbage (a false sync and noise) is dropped; the next exchange works.
    c.write_raw(&[0xA5, 0x5A, 3, 0x03, 1, 12, 0xFF, 0x00, 0x13])
        .unwrap();
    c.write_raw(&[0x42; 100]).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    ack(
        c.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );
    let js = sim.state();
    assert!(js["rx_garbage_bytes"].as_u64().unwrap() > 0);
    assert_eq!(js["ignored_frames"], 1);
    // 32 KiB of random bytes, sync pairs sprinkled in: no panic, the link still works.
    let mut rng = dct0040_sim::faults::Rng::new(3);
    for _ in 0..32 {
        let mut chunk: Vec<u8> = (0..1024).map(|_| rng.next_u64() as u8).collect();
        for k in (0..1024).step_by(97) {
            chunk[k] = 0xA5;
            if k + 1 < 1024 {
                chunk[k + 1] = 0x5A;
            }
        }
        c.write_raw(&chunk).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    std::thread::sleep(Duration::from_millis(50));
    ack(
        c.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );
}

#[test]
fn dropped_and_corrupted_bytes_are_counted_by_the_pc_decoder_and_the_link_recovers() {
    let sim = Sim::start(&["--seed", "42"]);
    let mut c = sim.client();
    ack(
        c.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );
    let before = c.decoder_stats();

    // Every reply byte with a bit flipped: nothing decodes, the decoder counts it.
    assert_eq!(sim.control("fault corrupt=1"), "ok");
    assert!(matches!(
        c.exchange(&Request::ReadState, Duration::from_millis(100)),
        Err(ClientError::Timeout)
    ));
    c.discard_partial();
    let after = c.decoder_stats();
    assert!(
        after.garbage_bytes_skipped > before.garbage_bytes_skipped,
        "{before:?} -> {after:?}"
    );
    assert_eq!(sim.control("fault clear"), "ok");
    ack(
        c.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );

    // 2 % of the bytes lost: some exchanges time out, the rest work, errors are counted.
    assert_eq!(sim.control("fault drop=0.02"), "ok");
    let (mut ok, mut lost) = (0, 0);
    for _ in 0..100 {
        match c.exchange(&Request::ReadState, Duration::from_millis(60)) {
            Ok(Reply::State(_)) => ok += 1,
            Ok(other) => panic!("{other:?}"),
            Err(ClientError::Timeout) => {
                lost += 1;
                c.discard_partial();
            }
            Err(e) => panic!("{e}"),
        }
    }
    assert_eq!(sim.control("fault clear"), "ok");
    let stats = c.decoder_stats();
    println!("drop=0.02: {ok} ok, {lost} lost, PC decoder {stats:?}");
    // P(a 50-byte reply intact) = 0.98^50 = 36 %.
    assert!(lost > 20 && ok > 15, "{ok} ok, {lost} lost");
    assert!(stats.garbage_bytes_skipped > after.garbage_bytes_skipped);
    let js = sim.state();
    assert!(js["injected"]["tx_dropped"].as_u64().unwrap() > 0);
    ack(
        c.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );

    // Latency: a reply takes its wire time plus the injected latency.
    assert_eq!(sim.control("fault latency=20ms"), "ok");
    let t = Instant::now();
    ack(
        c.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );
    assert!(t.elapsed() >= Duration::from_millis(20));
    assert_eq!(sim.control("fault clear"), "ok");

    // Stall: no reply for 200 ms, then the drive answers again.
    assert_eq!(sim.control("fault stall-for=200ms"), "ok");
    assert!(matches!(
        c.exchange(&Request::Heartbeat, Duration::from_millis(50)),
        Err(ClientError::Timeout)
    ));
    std::thread::sleep(Duration::from_millis(200));
    ack(
        c.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );
}

#[test]
fn disconnect_makes_the_link_vanish_and_come_back() {
    let sim = Sim::start(&[]);
    let mut c = sim.client();
    ack(
        c.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );
    assert_eq!(sim.control("disconnect 300ms"), "ok");
    let t = Instant::now();
    assert!(
        std::fs::symlink_metadata(sim.link()).is_err(),
        "link still there"
    );
    // The old pty is gone: the exchange fails (EIO / closed / timeout), without a panic.
    assert!(c
        .exchange(&Request::Heartbeat, Duration::from_millis(50))
        .is_err());
    drop(c);
    let deadline = Instant::now() + Duration::from_secs(5);
    while std::fs::symlink_metadata(sim.link()).is_err() {
        assert!(Instant::now() < deadline, "link did not come back");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        t.elapsed() >= Duration::from_millis(250),
        "{:?}",
        t.elapsed()
    );
    let mut c = sim.client();
    ack(
        c.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );
    assert_eq!(sim.state()["reconnects"], 1);
}

#[test]
fn scheduled_disconnect_from_the_command_line() {
    let sim = Sim::start(&["--fault", "disconnect=200ms@300ms"]);
    let mut c = sim.client();
    ack(
        c.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );
    let deadline = Instant::now() + Duration::from_secs(5);
    while std::fs::symlink_metadata(sim.link()).is_ok() {
        assert!(Instant::now() < deadline, "link did not vanish");
        std::thread::sleep(Duration::from_millis(5));
    }
    while std::fs::symlink_metadata(sim.link()).is_err() {
        assert!(Instant::now() < deadline, "link did not come back");
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut c2 = sim.client();
    ack(
        c2.exchange(&Request::Heartbeat, TIMEOUT).unwrap(),
        Command::Heartbeat,
    );
    let _ = c.exchange(&Request::Heartbeat, Duration::from_millis(10));
}

#[test]
fn speed_runs_the_drive_clock_faster_than_wall_time() {
    let sim = Sim::start(&["--speed", "5"]);
    let mut c = sim.client();
    let a = state(c.exchange(&Request::ReadState, TIMEOUT).unwrap());
    let t = Instant::now();
    std::thread::sleep(Duration::from_millis(200));
    let b = state(c.exchange(&Request::ReadState, TIMEOUT).unwrap());
    let wall = t.elapsed().as_secs_f64();
    let sim_dt = f64::from(b.timestamp_us - a.timestamp_us) * 1e-6;
    println!("wall {wall:.3} s, drive {sim_dt:.3} s");
    // Never ahead of 5× (upper bound); behind it when the 2-core machine is busy with the
    // other tests' simulators (the 20 kHz plant then gets less CPU than 5× needs), so the
    // lower bound only asks for a clear speed-up.
    assert!(
        sim_dt > 2.0 * wall && sim_dt < 5.5 * wall,
        "{sim_dt} vs {wall}"
    );
    // --duration stops it (simulated seconds).
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("tty");
    let t = Instant::now();
    let status = Proc::new(env!("CARGO_BIN_EXE_dct0040-sim"))
        .args(["--speed", "10", "--duration", "2s", "--link"])
        .arg(&link)
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    assert!(t.elapsed() < Duration::from_secs(2), "{:?}", t.elapsed());
    assert!(std::fs::symlink_metadata(&link).is_err());
}

fn run_expecting_exit_2(args: &[&str]) -> String {
    let out = Proc::new(env!("CARGO_BIN_EXE_dct0040-sim"))
        .args(args)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(!err.contains("panicked"));
    err
}

#[test]
fn bad_arguments_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("tty");
    let l = link.to_str().unwrap();
    assert!(run_expecting_exit_2(&[]).contains("--link"));
    assert!(run_expecting_exit_2(&["--link", l, "--speed", "0"]).contains("--speed"));
    assert!(run_expecting_exit_2(&["--link", l, "--baud", "fast"]).contains("--baud"));
    assert!(run_expecting_exit_2(&["--link", l, "--address", "0"]).contains("--address"));
    assert!(run_expecting_exit_2(&["--link", l, "--fault", "bogus=1"]).contains("--fault"));
    assert!(run_expecting_exit_2(&["--link", l, "--fault", "drop=2"]).contains("--fault"));
    assert!(
        run_expecting_exit_2(&["--link", l, "--mismatch", "nut_mass=x"]).contains("--mismatch")
    );
    assert!(
        run_expecting_exit_2(&["--link", l, "--params", "/nonexistent.yaml"]).contains("--params")
    );
    assert!(
        run_expecting_exit_2(&["--link", l, "--chest-height", "0.1"]).contains("--chest-height")
    );
    assert!(run_expecting_exit_2(&["--link", l, "--locking", "sticky"]).contains("--locking"));
    assert!(run_expecting_exit_2(&["--link", l, "--chest", "squishy"]).contains("--chest"));
    assert!(run_expecting_exit_2(&["--link", "/nonexistent/dir/tty"]).contains("--link"));
    let yaml = dir.path().join("bad.yaml");
    std::fs::write(
        &yaml,
        "/**:\n  ros__parameters:\n    geometry:\n      leg_length: -1.0\n",
    )
    .unwrap();
    assert!(
        run_expecting_exit_2(&["--link", l, "--params", yaml.to_str().unwrap()])
            .contains("leg_length")
    );
    assert!(!link.exists());
}

#[test]
fn params_file_and_sigterm_removes_the_link() {
    let params = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/prototype.yaml");
    let mut sim = Sim::start(&[
        "--params",
        params.to_str().unwrap(),
        "--chest-height",
        "-0.135",
    ]);
    let js = sim.state();
    assert!(js["chest_depth_m"].as_f64().is_some());
    // Signal the child through the `kill` utility.
    let status = Proc::new("kill")
        .arg("-TERM")
        .arg(sim.child.id().to_string())
        .status()
        .unwrap();
    assert!(status.success());
    let deadline = Instant::now() + Duration::from_secs(5);
    while std::fs::symlink_metadata(sim.link()).is_ok() {
        assert!(Instant::now() < deadline, "link not removed on SIGTERM");
        std::thread::sleep(Duration::from_millis(5));
    }
    let code = sim.child.wait().unwrap();
    assert!(code.success(), "{code:?}");
    assert!(!sim.control_path().exists());
}

/// Exchange rate over the pty at the default 1 Mbaud: SetTorques + State per exchange.
/// Measurement, not an assertion (`cargo test -- --ignored --nocapture`).
#[test]
#[ignore]
fn exchange_rate_at_1_mbaud() {
    let baud = std::env::var("SIM_BAUD").unwrap_or_else(|_| "1000000".into());
    let spin = std::env::var("SIM_SPIN").unwrap_or_else(|_| "0us".into());
    let sim = Sim::start(&["--baud", &baud, "--turnaround", "0us", "--spin", &spin]);
    println!("spin {spin}");
    println!("baud {baud}");
    let mut c = sim.client();
    ack(
        c.exchange(
            &Request::ConfigureWatchdog {
                timeout_us: 1_000_000,
            },
            TIMEOUT,
        )
        .unwrap(),
        Command::ConfigureWatchdog,
    );
    ack(
        c.exchange(&Request::Enable, TIMEOUT).unwrap(),
        Command::Enable,
    );
    let g = dynamics_at_screw_state(
        &cpr_model::RobotModel::prototype(),
        &Vector3::zeros(),
        &Vector3::zeros(),
    )
    .unwrap()
    .gravity;
    let torques_nm = [g.x as f32, g.y as f32, g.z as f32];
    // Back to back, as fast as the line allows.
    let n = 2000;
    let t = Instant::now();
    let mut worst = Duration::ZERO;
    for _ in 0..n {
        let t0 = Instant::now();
        state(
            c.exchange(&Request::SetTorques { torques_nm }, TIMEOUT)
                .unwrap(),
        );
        worst = worst.max(t0.elapsed());
    }
    let rate = n as f64 / t.elapsed().as_secs_f64();
    println!("back-to-back: {rate:.0} exchanges/s, worst round trip {worst:?}");
    // Paced at 1 kHz: how many cycles miss their 1 ms slot?
    let mut missed = 0;
    let start = Instant::now();
    for k in 1..=2000u32 {
        let t0 = Instant::now();
        state(
            c.exchange(&Request::SetTorques { torques_nm }, TIMEOUT)
                .unwrap(),
        );
        if t0.elapsed() > Duration::from_millis(1) {
            missed += 1;
        }
        let next = start + Duration::from_millis(u64::from(k));
        if let Some(d) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    println!("paced 1 kHz: {missed} of 2000 round trips over 1 ms");
}
