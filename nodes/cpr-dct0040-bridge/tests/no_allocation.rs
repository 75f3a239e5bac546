//! The serial I/O thread does not allocate per cycle: a counting allocator tallies the
//! allocations made on that thread while it runs against an echo-free fake drive, and on
//! the test's own thread while it drives the pure `DriveSession` through every path.

use cpr_cores::controller::{ControllerCore, ControllerParams, JointTarget};
use cpr_dct0040_bridge::composed::{ComposedController, ComposedShared, SetpointInput};
use cpr_dct0040_bridge::cycle::{ComposedParts, CycleLoop};
use cpr_dct0040_bridge::session::{CommandInput, CycleInputs, DriveSession};
use cpr_dct0040_bridge::shared::{lock, CommandSlot, Shared};
use cpr_dct0040_bridge::BridgeConfig;
use dct0040_protocol::{
    AxisState, Decoder, DriveState, NackCode, Reply, Request, StatusBits, MAX_FRAME_LEN,
};
use serialport::TTYPort;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::io::{Read, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

struct Counting;
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
thread_local! {
    static COUNTED: Cell<bool> = const { Cell::new(false) };
    /// Allocations of this thread while `COUNTED` (the tests run on parallel threads).
    static THREAD_ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.try_with(|c| c.get()).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
            let _ = THREAD_ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn fake_drive(mut port: TTYPort) {
    std::thread::spawn(move || {
        let mut decoder = Decoder::new();
        let mut buf = [0u8; 256];
        let mut out = [0u8; MAX_FRAME_LEN];
        let mut enabled = false;
        let _ = serialport::SerialPort::set_timeout(&mut port, Duration::from_millis(50));
        loop {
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
                let status = if enabled {
                    StatusBits::ENABLED
                } else {
                    StatusBits::EMPTY
                };
                let reply = match request {
                    Request::Enable => {
                        enabled = true;
                        Reply::Ack {
                            command: frame.command(),
                            status: StatusBits::ENABLED,
                        }
                    }
                    Request::SetTorques { .. } | Request::ReadState => {
                        let torques = torques_nm_of(&request);
                        let mut axes = [AxisState::default(); 3];
                        for (a, t) in axes.iter_mut().zip(torques) {
                            a.torque_nm = t;
                        }
                        Reply::State(DriveState {
                            status,
                            timestamp_us: 0,
                            axes,
                        })
                    }
                    _ => Reply::Ack {
                        command: frame.command(),
                        status,
                    },
                };
                let len = reply
                    .encode(frame.address(), frame.seq(), &mut out)
                    .unwrap();
                if port.write_all(&out[..len]).is_err() {
                    return;
                }
            }
        }
    });
}

fn torques_nm_of(r: &Request) -> [f32; 3] {
    match r {
        Request::SetTorques { torques_nm } => *torques_nm,
        _ => [0.0; 3],
    }
}

#[test]
fn the_control_cycle_does_not_allocate() {
    let dir = std::env::temp_dir().join(format!("bridge-noalloc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("port");
    std::fs::write(&path, b"").unwrap();
    let config = BridgeConfig {
        port: path,
        timeout: Duration::from_millis(20),
        ..BridgeConfig::default()
    };
    let shared = Arc::new(Shared::new(config.torque_limit, true));
    let thread = {
        let shared = Arc::clone(&shared);
        std::thread::spawn(move || {
            let mut l: CycleLoop<TTYPort> = CycleLoop::new(config, shared);
            l.run(|_| {
                let (master, slave) = TTYPort::pair().map_err(|e| e.to_string())?;
                fake_drive(slave);
                COUNTED.with(|c| c.set(true));
                Ok(master)
            });
        })
    };
    let start = Instant::now();
    while lock(&shared.state).is_none_or(|s| s.cycle < 100) {
        assert!(start.elapsed() < Duration::from_secs(5), "no states");
        std::thread::sleep(Duration::from_millis(5));
    }
    let (a0, c0) = (
        ALLOCATIONS.load(Ordering::Relaxed),
        lock(&shared.report).cycles,
    );
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(600) {
        *lock(&shared.command) = CommandSlot {
            torques: [0.1, 0.2, 0.3],
            received: Some(Instant::now()),
            rejected: false,
        };
        std::thread::sleep(Duration::from_micros(500));
    }
    let (a1, c1) = (
        ALLOCATIONS.load(Ordering::Relaxed),
        lock(&shared.report).cycles,
    );
    shared.control.stop.store(true, Ordering::Release);
    let _ = thread.join();
    let _ = std::fs::remove_dir_all(&dir);
    let cycles = c1 - c0;
    let allocations = a1 - a0;
    eprintln!("{allocations} allocations in {cycles} cycles");
    assert!(cycles > 300, "only {cycles} cycles");
    // The port-path check (every 50 ms) allocates its C string; nothing else may.
    assert!(
        allocations * 10 < cycles,
        "{allocations} allocations in {cycles} cycles"
    );
}

#[test]
fn the_composed_control_cycle_does_not_allocate() {
    let dir = std::env::temp_dir().join(format!("bridge-noalloc-c-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("port");
    std::fs::write(&path, b"").unwrap();
    let config = BridgeConfig {
        port: path,
        timeout: Duration::from_millis(20),
        ..BridgeConfig::default()
    };
    let shared = Arc::new(Shared::new(config.torque_limit, true));
    let composed = Arc::new(ComposedShared::default());
    let clock = cpr_ros::NodeClock::start();
    let core = ControllerCore::new(
        cpr_model::RobotModel::prototype(),
        ControllerParams::default(),
    );
    let parts = ComposedParts {
        controller: ComposedController::new(core),
        shared: Arc::clone(&composed),
        clock: clock.clone(),
    };
    let thread = {
        let shared = Arc::clone(&shared);
        std::thread::spawn(move || {
            let mut l: CycleLoop<TTYPort> = CycleLoop::new(config, shared).with_controller(parts);
            l.run(|_| {
                let (master, slave) = TTYPort::pair().map_err(|e| e.to_string())?;
                fake_drive(slave);
                COUNTED.with(|c| c.set(true));
                Ok(master)
            });
        })
    };
    let start = Instant::now();
    while lock(&shared.state).is_none_or(|s| s.cycle < 100) {
        assert!(start.elapsed() < Duration::from_secs(5), "no states");
        std::thread::sleep(Duration::from_millis(5));
    }
    let (a0, c0, p0) = (
        ALLOCATIONS.load(Ordering::Relaxed),
        lock(&shared.report).cycles,
        composed.published.version(),
    );
    let t0 = Instant::now();
    // Setpoints at home (θ = 0, where the fake drive's encoders stay) as the trajectory
    // and IK would send them, the e-stop once (zero torque, latched, then a reset).
    let mut k = 0u64;
    while t0.elapsed() < Duration::from_millis(1200) {
        let now = clock.now();
        composed.setpoint.write(&SetpointInput {
            target: JointTarget {
                stamp: now,
                angle: nalgebra::Vector3::zeros(),
                rate: nalgebra::Vector3::zeros(),
                acceleration: nalgebra::Vector3::zeros(),
            },
            arrived: now,
        });
        k += 1;
        let estop = (100..200).contains(&k);
        shared.control.estop_active.store(estop, Ordering::Release);
        if k == 300 {
            composed.reset_requests.fetch_add(1, Ordering::AcqRel);
        }
        std::thread::sleep(Duration::from_micros(500));
    }
    let (a1, c1, p1) = (
        ALLOCATIONS.load(Ordering::Relaxed),
        lock(&shared.report).cycles,
        composed.published.version(),
    );
    shared.control.stop.store(true, Ordering::Release);
    let _ = thread.join();
    let _ = std::fs::remove_dir_all(&dir);
    let cycles = c1 - c0;
    let allocations = a1 - a0;
    eprintln!(
        "{allocations} allocations in {cycles} composed cycles, {} controller cycles published",
        p1 - p0
    );
    assert!(cycles > 300, "only {cycles} cycles");
    assert!(p1 - p0 > 300, "the controller ran {} cycles", p1 - p0);
    // The e-stop and the reset were taken up by the serial thread, and the once-a-second
    // copy of the core for the diagnostics was made within the counted time (the window
    // turns 1 s after the loop started).
    assert!(lock(&composed.reset_answer).is_some());
    assert!(lock(&composed.snapshot).is_some());
    // The port-path check (every 50 ms) allocates its C string; nothing else may.
    assert!(
        allocations * 10 < cycles,
        "{allocations} allocations in {cycles} cycles"
    );
}

/// The drive's answer in the session test: enabled and answering, except a watchdog trip
/// every 500 cycles (refused SetTorques), a few timeouts and an e-stop episode.
fn scripted_reply(cycle: u64, request: &Request) -> Option<Reply> {
    let tripped = StatusBits::WATCHDOG_TRIPPED | StatusBits::FAULT;
    let phase = cycle % 500;
    let status = if phase < 3 {
        tripped
    } else {
        StatusBits::ENABLED
    };
    let mut axes = [AxisState::default(); 3];
    for (i, a) in axes.iter_mut().enumerate() {
        // Fast enough to wrap the i32 counter several times over the run.
        a.position_counts = (cycle as i32)
            .wrapping_mul(3_000_000)
            .wrapping_add(i as i32);
    }
    match request {
        _ if (100..110).contains(&phase) => None,
        Request::SetTorques { .. } if phase < 3 => Some(Reply::Nack {
            command: request.command().as_u8(),
            code: NackCode::NOT_ENABLED,
            status,
        }),
        Request::SetTorques { .. } | Request::ReadState => Some(Reply::State(DriveState {
            status,
            timestamp_us: cycle as u32,
            axes,
        })),
        _ => Some(Reply::Ack {
            command: request.command(),
            status: if matches!(request, Request::Disable) {
                StatusBits::EMPTY
            } else {
                status
            },
        }),
    }
}

#[test]
fn the_drive_session_does_not_allocate() {
    let config = BridgeConfig::default().session_config();
    let mut session = DriveSession::new(config);
    session.connected();
    let mut inputs = CycleInputs {
        now: 0.0,
        enable_wanted: true,
        estop: false,
        reset_generation: 0,
        command: CommandInput::default(),
        torque_limit: 0.5,
    };
    let mut samples = 0u64;
    COUNTED.with(|c| c.set(true));
    let before = THREAD_ALLOCATIONS.with(|n| n.get());
    for cycle in 0..20_000u64 {
        inputs.now = cycle as f64 * 1e-3;
        inputs.estop = (7_000..7_300).contains(&cycle);
        inputs.reset_generation = u64::from(cycle >= 7_400);
        // Commands stop now and then (stale), some are saturated or rejected.
        if cycle % 1_000 < 900 {
            inputs.command = CommandInput {
                torques: [0.3, -0.7, 0.1],
                received_at: Some(inputs.now - 0.4e-3),
                rejected: cycle % 1_000 > 850,
            };
        }
        let choice = session.choose(&inputs);
        match scripted_reply(cycle, &choice.request) {
            Some(reply) => {
                let outcome = session.reply(
                    inputs.now + 0.7e-3,
                    &choice.request,
                    reply,
                    choice.commanded,
                );
                samples += u64::from(outcome.sample.is_some());
            }
            None => {
                session.timeout();
            }
        }
    }
    let allocations = THREAD_ALLOCATIONS.with(|n| n.get()) - before;
    COUNTED.with(|c| c.set(false));
    let k = session.counters();
    eprintln!(
        "{allocations} allocations in {} session cycles: {k:?}",
        k.cycles
    );
    // Every path was taken: set-up, commands, staleness, saturation, Nacks, timeouts, e-stop.
    assert!(samples > 15_000, "{samples} samples");
    assert!(k.stale_episodes > 0 && k.saturated_cycles > 0 && k.nacks > 0);
    assert!(k.estop_reaction_cycles > 0);
    assert_eq!(allocations, 0);
}
