//! The serial I/O thread does not allocate per cycle: a counting allocator tallies the
//! allocations made on that thread while it runs against an echo-free fake drive.

use cpr_dct0040_bridge::cycle::CycleLoop;
use cpr_dct0040_bridge::shared::{lock, CommandSlot, Shared};
use cpr_dct0040_bridge::BridgeConfig;
use dct0040_protocol::{AxisState, Decoder, DriveState, Reply, Request, StatusBits, MAX_FRAME_LEN};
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
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.try_with(|c| c.get()).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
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
