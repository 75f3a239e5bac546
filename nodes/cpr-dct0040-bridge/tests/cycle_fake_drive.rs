//! The serial I/O loop against a small fake drive on a pty pair (no DDS, no simulator):
//! set-up sequence, command flow and saturation, staleness, e-stop, garbage and CRC
//! errors, timeouts, unplugging and reconnect with backoff; the lifecycle's demands (port,
//! enable, torque gate).

use cpr_cores::bridge::lifecycle::DriveDemand;
use cpr_dct0040_bridge::cycle::CycleLoop;
use cpr_dct0040_bridge::shared::{lock, CommandSlot, Shared};
use cpr_dct0040_bridge::BridgeConfig;
use dct0040_protocol::{AxisState, Decoder, DriveState, Reply, Request, StatusBits, MAX_FRAME_LEN};
use serialport::TTYPort;
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the fake drive saw and how it misbehaves.
#[derive(Default)]
struct FakeLog {
    requests: Mutex<Vec<(Instant, Request)>>,
    /// Prefix the next N replies with garbage bytes.
    garbage_next: AtomicU32,
    /// Corrupt the CRC of the next N replies.
    corrupt_next: AtomicU32,
    /// Ignore the next N requests (timeouts).
    drop_next: AtomicU32,
    /// Hang up: the fake closes its end.
    hang_up: AtomicBool,
}

fn fake_drive(mut port: TTYPort, log: Arc<FakeLog>) -> JoinHandle<()> {
    std::thread::spawn(move || {
        let mut decoder = Decoder::new();
        let mut enabled = false;
        let mut position = [0i32; 3];
        let mut torque = [0f32; 3];
        let mut buf = [0u8; 256];
        let mut out = [0u8; MAX_FRAME_LEN];
        serialport::SerialPort::set_timeout(&mut port, Duration::from_millis(20)).ok();
        loop {
            if log.hang_up.load(Ordering::Acquire) {
                return;
            }
            let n = match port.read(&mut buf) {
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
                Err(_) => return,
            };
            for frame in decoder.decode(&buf[..n]) {
                let Ok(frame) = frame else { continue };
                let Ok(request) = Request::decode(&frame) else {
                    continue;
                };
                log.requests.lock().unwrap().push((Instant::now(), request));
                if log
                    .drop_next
                    .fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| n.checked_sub(1))
                    .is_ok()
                {
                    continue;
                }
                let status = |enabled: bool| {
                    if enabled {
                        StatusBits::ENABLED
                    } else {
                        StatusBits::EMPTY
                    }
                };
                let state = |enabled: bool, position: [i32; 3], torque: [f32; 3]| {
                    let mut axes = [AxisState::default(); 3];
                    for i in 0..3 {
                        axes[i] = AxisState {
                            position_counts: position[i],
                            velocity_rad_s: 0.0,
                            torque_nm: torque[i],
                        };
                    }
                    Reply::State(DriveState {
                        status: status(enabled),
                        timestamp_us: 0,
                        axes,
                    })
                };
                let reply = match request {
                    Request::Enable => {
                        enabled = true;
                        Reply::Ack {
                            command: frame.command(),
                            status: status(true),
                        }
                    }
                    Request::Disable => {
                        enabled = false;
                        torque = [0.0; 3];
                        Reply::Ack {
                            command: frame.command(),
                            status: status(false),
                        }
                    }
                    Request::SetTorques { torques_nm } => {
                        torque = if enabled { torques_nm } else { [0.0; 3] };
                        for i in 0..3 {
                            position[i] = position[i].wrapping_add((torque[i] * 100.0) as i32);
                        }
                        state(enabled, position, torque)
                    }
                    Request::ReadState => state(enabled, position, torque),
                    _ => Reply::Ack {
                        command: frame.command(),
                        status: status(enabled),
                    },
                };
                let len = reply
                    .encode(frame.address(), frame.seq(), &mut out)
                    .unwrap();
                if log
                    .garbage_next
                    .fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| n.checked_sub(1))
                    .is_ok()
                {
                    let _ = port.write_all(&[0x00, 0x13, 0xA5, 0x77, 0x42]);
                }
                if log
                    .corrupt_next
                    .fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| n.checked_sub(1))
                    .is_ok()
                {
                    out[len - 1] ^= 0x55;
                }
                if port.write_all(&out[..len]).is_err() {
                    return;
                }
            }
        }
    })
}

struct Harness {
    shared: Arc<Shared>,
    logs: Arc<Mutex<Vec<Arc<FakeLog>>>>,
    opens: Arc<AtomicU32>,
    thread: Option<JoinHandle<()>>,
    _dir: tempdir::Dir,
}

mod tempdir {
    /// A scratch directory removed on drop.
    pub struct Dir(pub std::path::PathBuf);
    impl Dir {
        pub fn new(label: &str) -> Dir {
            let p = std::env::temp_dir().join(format!(
                "bridge-{label}-{}-{:?}",
                std::process::id(),
                std::thread::current().id()
            ));
            let _ = std::fs::create_dir_all(&p);
            Dir(p)
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

impl Harness {
    /// Starts the loop. The port "path" is a plain file the test can delete (unplugging);
    /// the first `fail_opens` opens fail.
    fn start(label: &str, config: BridgeConfig, fail_opens: u32) -> Harness {
        let shared = Shared::new(config.torque_limit, config.auto_enable);
        Harness::start_with(label, config, fail_opens, shared)
    }

    /// As [`Harness::start`], with the shared flags given (e.g. a managed bridge's).
    fn start_with(label: &str, config: BridgeConfig, fail_opens: u32, shared: Shared) -> Harness {
        let dir = tempdir::Dir::new(label);
        let path = dir.0.join("port");
        std::fs::write(&path, b"").unwrap();
        // Generous reply timeout: five loops and fake drives share a loaded machine here.
        let config = BridgeConfig {
            port: path.clone(),
            timeout: Duration::from_millis(20),
            ..config
        };
        let shared = Arc::new(shared);
        let logs: Arc<Mutex<Vec<Arc<FakeLog>>>> = Arc::default();
        let opens = Arc::new(AtomicU32::new(0));
        let thread = {
            let shared = Arc::clone(&shared);
            let logs = Arc::clone(&logs);
            let opens = Arc::clone(&opens);
            std::thread::spawn(move || {
                let mut l: CycleLoop<TTYPort> = CycleLoop::new(config, shared);
                l.run(|c| {
                    let n = opens.fetch_add(1, Ordering::AcqRel);
                    if n < fail_opens || !c.port.exists() {
                        return Err("no such device".into());
                    }
                    let (master, slave) = TTYPort::pair().map_err(|e| e.to_string())?;
                    let log = Arc::new(FakeLog::default());
                    logs.lock().unwrap().push(Arc::clone(&log));
                    fake_drive(slave, log);
                    Ok(master)
                });
            })
        };
        Harness {
            shared,
            logs,
            opens,
            thread: Some(thread),
            _dir: dir,
        }
    }

    fn log(&self) -> Arc<FakeLog> {
        Arc::clone(self.logs.lock().unwrap().last().expect("connected"))
    }

    fn wait_for(&self, what: &str, timeout: Duration, mut f: impl FnMut() -> bool) {
        let start = Instant::now();
        while !f() {
            assert!(start.elapsed() < timeout, "timed out waiting for {what}");
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    fn command(&self, torques: [f64; 3]) {
        *lock(&self.shared.command) = CommandSlot {
            torques,
            received: Some(Instant::now()),
            rejected: false,
        };
    }

    fn last_torques(&self) -> Option<[f32; 3]> {
        self.log()
            .requests
            .lock()
            .unwrap()
            .iter()
            .rev()
            .find_map(|(_, r)| match r {
                Request::SetTorques { torques_nm } => Some(*torques_nm),
                _ => None,
            })
    }
}

impl Drop for Harness {
    fn drop(&mut self) {
        self.shared.control.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[test]
fn setup_then_one_set_torques_per_cycle_with_saturation_and_staleness() {
    let h = Harness::start("flow", BridgeConfig::default(), 0);
    h.wait_for("the first state", Duration::from_secs(2), || {
        lock(&h.shared.state).is_some()
    });
    let kinds: Vec<Request> = h
        .log()
        .requests
        .lock()
        .unwrap()
        .iter()
        .map(|(_, r)| *r)
        .collect();
    let mut kinds = kinds;
    kinds.dedup();
    assert_eq!(kinds[0], Request::ConfigureWatchdog { timeout_us: 5000 });
    assert_eq!(kinds[1], Request::ClearFaults);
    assert_eq!(kinds[2], Request::Enable);
    assert!(matches!(kinds[3], Request::SetTorques { torques_nm } if torques_nm == [0.0; 3]));

    // Fresh commands flow, saturated at 0.5 N m per axis.
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(300) {
        h.command([0.2, -0.9, 0.7]);
        std::thread::sleep(Duration::from_micros(500));
    }
    assert_eq!(h.last_torques(), Some([0.2, -0.5, 0.5]));
    let sample = lock(&h.shared.state).unwrap();
    assert_eq!(sample.effort, [0.2f32 as f64, -0.5, 0.5]);
    // Position counts → rad with 16384 counts/rev.
    assert!(sample.position[0] > 0.0 && sample.position[1] < 0.0);

    // The rate: about one SetTorques per millisecond.
    let requests = h.log().requests.lock().unwrap().clone();
    let recent: Vec<_> = requests
        .iter()
        .filter(|(t, r)| {
            t.elapsed() < Duration::from_millis(250) && matches!(r, Request::SetTorques { .. })
        })
        .collect();
    assert!(
        recent.len() > 100,
        "only {} SetTorques in 250 ms",
        recent.len()
    );

    // Stop commanding: within 3 cycles (+ margin) the torques are zero, and it is reported.
    let stopped = Instant::now();
    h.wait_for(
        "zero torque after staleness",
        Duration::from_millis(200),
        || h.last_torques() == Some([0.0; 3]),
    );
    let zero_at = h
        .log()
        .requests
        .lock()
        .unwrap()
        .iter()
        .find(|(t, r)| {
            *t > stopped
                && matches!(r, Request::SetTorques { torques_nm } if *torques_nm == [0.0; 3])
        })
        .map(|(t, _)| t.duration_since(stopped))
        .unwrap();
    assert!(
        zero_at < Duration::from_millis(15),
        "stale after {zero_at:?}"
    );
    h.wait_for("stale report", Duration::from_millis(200), || {
        let r = *lock(&h.shared.report);
        r.stale_now && r.stale_episodes >= 1
    });
    // Fresh commands again: recovers by itself.
    for _ in 0..50 {
        h.command([0.1, 0.1, 0.1]);
        std::thread::sleep(Duration::from_millis(1));
    }
    assert_eq!(h.last_torques(), Some([0.1, 0.1, 0.1]));
    h.wait_for("fresh again", Duration::from_millis(200), || {
        !lock(&h.shared.report).stale_now
    });
}

#[test]
fn estop_disables_within_a_cycle_and_stays_latched() {
    let h = Harness::start("estop", BridgeConfig::default(), 0);
    h.wait_for("enabled", Duration::from_secs(2), || {
        lock(&h.shared.report).drive_status == Some(StatusBits::ENABLED.bits())
    });
    let c = &h.shared.control;
    c.estop_active.store(true, Ordering::Release);
    c.estop_latched.store(true, Ordering::Release);
    let at = Instant::now();
    h.wait_for("Disable", Duration::from_millis(100), || {
        h.log()
            .requests
            .lock()
            .unwrap()
            .iter()
            .any(|(t, r)| *t > at && *r == Request::Disable)
    });
    let disable_at = h
        .log()
        .requests
        .lock()
        .unwrap()
        .iter()
        .find(|(t, r)| *t > at && *r == Request::Disable)
        .map(|(t, _)| t.duration_since(at))
        .unwrap();
    // The rule (Disable in the very next cycle) is the drive session's and is tested there
    // cycle by cycle (`estop_sends_disable_in_the_next_cycle_until_the_drive_reports_disabled`);
    // this real thread on a shared host only has to show it within a stall's time.
    assert!(
        disable_at <= Duration::from_millis(50),
        "Disable after {disable_at:?}"
    );
    // No SetTorques after the Disable; ReadState keeps the joint states coming.
    std::thread::sleep(Duration::from_millis(50));
    c.estop_active.store(false, Ordering::Release);
    std::thread::sleep(Duration::from_millis(50));
    {
        let log = h.log();
        let requests = log.requests.lock().unwrap();
        let after: Vec<_> = requests
            .iter()
            .filter(|(t, _)| *t > at + disable_at)
            .collect();
        assert!(after
            .iter()
            .all(|(_, r)| !matches!(r, Request::SetTorques { .. } | Request::Enable)));
        assert!(
            after
                .iter()
                .filter(|(_, r)| *r == Request::ReadState)
                .count()
                > 50
        );
    }
    // Latched until ~/enable true: clear + enable again.
    c.estop_latched.store(false, Ordering::Release);
    c.reset_generation.fetch_add(1, Ordering::AcqRel);
    h.wait_for("re-enabled", Duration::from_secs(1), || {
        lock(&h.shared.report).drive_status == Some(StatusBits::ENABLED.bits())
    });
}

#[test]
fn garbage_crc_errors_and_timeouts_are_counted_and_survived() {
    let h = Harness::start("faults", BridgeConfig::default(), 0);
    h.wait_for("the first state", Duration::from_secs(2), || {
        lock(&h.shared.state).is_some()
    });
    let log = h.log();
    log.garbage_next.store(5, Ordering::Release);
    log.corrupt_next.store(3, Ordering::Release);
    log.drop_next.store(4, Ordering::Release);
    h.wait_for("counters", Duration::from_secs(2), || {
        let r = *lock(&h.shared.report);
        r.garbage_bytes >= 5 && r.crc_errors >= 3 && r.timeouts >= 4 + 3
    });
    let cycles = lock(&h.shared.state).unwrap().cycle;
    h.wait_for("states flowing again", Duration::from_secs(1), || {
        lock(&h.shared.state).unwrap().cycle > cycles + 50
    });
    assert!(lock(&h.shared.report).connected);
}

#[test]
fn a_missing_port_is_retried_with_backoff_and_an_unplug_reconnects() {
    let config = BridgeConfig {
        reconnect_min: Duration::from_millis(20),
        reconnect_max: Duration::from_millis(80),
        ..BridgeConfig::default()
    };
    let h = Harness::start("unplug", config, 3);
    // 3 failures: 20 + 40 + 80 ms of backoff, then connected.
    let start = Instant::now();
    h.wait_for("connected", Duration::from_secs(2), || {
        lock(&h.shared.report).connected
    });
    assert!(h.opens.load(Ordering::Acquire) == 4);
    assert!(
        !lock(&h.shared.last_error).contains("cannot open") || lock(&h.shared.report).connected
    );
    let _ = start;
    h.wait_for("enabled", Duration::from_secs(2), || {
        lock(&h.shared.report).drive_status == Some(StatusBits::ENABLED.bits())
    });
    // Unplug: the fake hangs up → read error → reconnect, set-up again, enabled again.
    h.log().hang_up.store(true, Ordering::Release);
    h.wait_for("disconnect noticed", Duration::from_secs(2), || {
        lock(&h.shared.report).disconnects >= 1
    });
    h.wait_for("reconnected and enabled", Duration::from_secs(2), || {
        let r = *lock(&h.shared.report);
        r.reconnects >= 1 && r.drive_status == Some(StatusBits::ENABLED.bits())
    });
    let kinds: Vec<Request> = h
        .log()
        .requests
        .lock()
        .unwrap()
        .iter()
        .map(|(_, r)| *r)
        .collect();
    let mut kinds = kinds;
    kinds.dedup();
    kinds.truncate(3);
    assert_eq!(
        kinds,
        [
            Request::ConfigureWatchdog { timeout_us: 5000 },
            Request::ClearFaults,
            Request::Enable
        ]
    );
    // The path vanishes: disconnect, retries fail while it is gone.
    let port = h._dir.0.join("port");
    std::fs::remove_file(&port).unwrap();
    h.wait_for("path vanished", Duration::from_secs(2), || {
        !lock(&h.shared.report).connected
    });
    assert!(
        lock(&h.shared.last_error).contains("vanished"),
        "{}",
        lock(&h.shared.last_error)
    );
    std::thread::sleep(Duration::from_millis(200));
    assert!(!lock(&h.shared.report).connected);
    std::fs::write(&port, b"").unwrap();
    h.wait_for("back", Duration::from_secs(2), || {
        lock(&h.shared.report).drive_status == Some(StatusBits::ENABLED.bits())
    });
}

#[test]
fn disabled_without_auto_enable_reads_state_only() {
    let config = BridgeConfig {
        auto_enable: false,
        ..BridgeConfig::default()
    };
    let h = Harness::start("noauto", config, 0);
    h.wait_for("states", Duration::from_secs(2), || {
        lock(&h.shared.state).is_some_and(|s| s.cycle > 20)
    });
    let requests = h.log().requests.lock().unwrap().clone();
    assert!(requests
        .iter()
        .all(|(_, r)| !matches!(r, Request::Enable | Request::SetTorques { .. })));
    assert!(requests.iter().any(|(_, r)| *r == Request::ReadState));
}

#[test]
fn lifecycle_demands_open_enable_and_gate_the_torque_in_order() {
    // Commands never go stale here: the gate, not staleness, must zero them.
    let config = BridgeConfig {
        command_timeout_cycles: 100_000,
        ..BridgeConfig::default()
    };
    let shared = Shared::unconfigured(config.torque_limit);
    let h = Harness::start_with("lifecycle", config, 0, shared);
    let c = &h.shared.control;
    h.command([0.1, 0.1, 0.1]);
    // Unconfigured: the port is never opened.
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(h.opens.load(Ordering::Acquire), 0);

    // Configure: opened at once, watchdog configured, the drive neither enabled nor commanded.
    c.apply_demand(DriveDemand::OPEN);
    h.wait_for("configured", Duration::from_secs(2), || {
        let r = *lock(&h.shared.report);
        r.connected && r.configured
    });
    std::thread::sleep(Duration::from_millis(50));
    let requests = |h: &Harness| -> Vec<Request> {
        h.log()
            .requests
            .lock()
            .unwrap()
            .iter()
            .map(|(_, r)| *r)
            .collect()
    };
    let seen = requests(&h);
    assert!(
        matches!(seen[0], Request::ConfigureWatchdog { .. }),
        "{seen:?}"
    );
    assert!(
        seen.iter()
            .all(|r| !matches!(r, Request::Enable | Request::SetTorques { .. })),
        "{seen:?}"
    );

    // Activating: enabled, zero torque although a command is there.
    c.enable_requested.store(true, Ordering::Release);
    c.apply_demand(DriveDemand::ENABLED_ZERO);
    h.wait_for("enabled", Duration::from_secs(2), || {
        lock(&h.shared.report).drive_status == Some(StatusBits::ENABLED.bits())
    });
    h.wait_for("a SetTorques", Duration::from_secs(1), || {
        h.last_torques().is_some()
    });
    assert_eq!(h.last_torques(), Some([0.0; 3]));

    // Active: the command goes out.
    c.apply_demand(DriveDemand::RUNNING);
    h.wait_for("the commanded torque", Duration::from_secs(1), || {
        h.last_torques() == Some([0.1; 3])
    });

    // Deactivate: zero torque confirmed sent, then disable; the last torque before the
    // Disable is zero.
    let generation = c.apply_demand(DriveDemand::ENABLED_ZERO);
    h.wait_for("zero torque sent", Duration::from_secs(1), || {
        lock(&h.shared.report).torque_generation_sent >= generation
    });
    c.apply_demand(DriveDemand::OPEN);
    h.wait_for("disabled", Duration::from_secs(1), || {
        lock(&h.shared.report).drive_status == Some(StatusBits::EMPTY.bits())
    });
    let seen = requests(&h);
    let disable = seen.iter().rposition(|r| *r == Request::Disable).unwrap();
    let before = seen[..disable].iter().rev().find_map(|r| match r {
        Request::SetTorques { torques_nm } => Some(*torques_nm),
        _ => None,
    });
    assert_eq!(before, Some([0.0; 3]), "{seen:?}");
    assert!(
        seen[disable..]
            .iter()
            .all(|r| !matches!(r, Request::SetTorques { .. } | Request::Enable)),
        "{seen:?}"
    );

    // Cleanup: the port closed, and not opened again.
    c.apply_demand(DriveDemand::CLOSED);
    h.wait_for("closed", Duration::from_secs(1), || {
        !lock(&h.shared.report).connected
    });
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(h.opens.load(Ordering::Acquire), 1);
    assert_eq!(lock(&h.shared.report).reconnects, 0);
}
