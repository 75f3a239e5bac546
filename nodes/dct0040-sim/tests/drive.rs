//! The drive's protocol behaviour without I/O: frames in, replies out.

use cpr_model::dynamics::dynamics_at_screw_state;
use cpr_model::RobotModel;
use dct0040_protocol::{
    crc16_modbus, Command, Decoder, FaultBits, Frame, NackCode, Reply, Request, StatusBits,
};
use dct0040_sim::faults::Rng;
use dct0040_sim::{ChestModel, Device, DriveConfig, Plant, PlantConfig};
use nalgebra::Vector3;

fn device() -> Device {
    Device::new(
        Plant::new(PlantConfig::default()).unwrap(),
        DriveConfig::default(),
    )
}

fn send(d: &mut Device, request: Request) -> Reply {
    let frame = request.to_frame(1, 7).unwrap();
    d.handle_frame(&frame).expect("a reply")
}

#[test]
fn torques_are_clamped_and_flagged() {
    let mut d = device();
    send(&mut d, Request::Enable);
    let Reply::State(s) = send(
        &mut d,
        Request::SetTorques {
            torques_nm: [5.0, -5.0, 0.5],
        },
    ) else {
        panic!()
    };
    assert!(s
        .status
        .contains(StatusBits::TORQUE_LIMITED | StatusBits::ENABLED));
    assert_eq!(s.axes.map(|a| a.torque_nm), [1.0, -1.0, 0.5]);
    let Reply::State(s) = send(
        &mut d,
        Request::SetTorques {
            torques_nm: [0.1, 0.1, 0.1],
        },
    ) else {
        panic!()
    };
    assert!(!s.status.contains(StatusBits::TORQUE_LIMITED));
}

#[test]
fn watchdog_trips_after_exactly_the_timeout() {
    let mut d = device();
    send(&mut d, Request::ConfigureWatchdog { timeout_us: 5_000 });
    send(&mut d, Request::Enable);
    send(
        &mut d,
        Request::SetTorques {
            torques_nm: [0.01; 3],
        },
    );
    d.advance_to(0.0049);
    assert!(d.enabled() && !d.watchdog_tripped());
    // Feeding it keeps it alive.
    send(
        &mut d,
        Request::SetTorques {
            torques_nm: [0.01; 3],
        },
    );
    d.advance_to(0.0098);
    assert!(d.enabled());
    d.advance_to(0.0102);
    assert!(d.watchdog_tripped() && !d.enabled());
    assert_eq!(d.plant().torque(), Vector3::zeros());
    assert!(d.status().contains(StatusBits::FAULT));
    // Heartbeat and ReadState do not feed it (and nothing resets the latch).
    let Reply::FaultReport(f) = send(&mut d, Request::ReadFaults) else {
        panic!()
    };
    assert_eq!(f.latched, FaultBits::WATCHDOG);
    assert!(matches!(
        send(&mut d, Request::Enable),
        Reply::Nack {
            code: NackCode::FAULT_LATCHED,
            ..
        }
    ));
    send(&mut d, Request::ClearFaults);
    assert!(!d.watchdog_tripped());
    assert!(matches!(send(&mut d, Request::Enable), Reply::Ack { .. }));
}

#[test]
fn broadcast_executes_silently_and_other_addresses_are_ignored() {
    let mut d = device();
    send(&mut d, Request::Enable);
    assert!(d
        .handle_frame(&Request::Heartbeat.to_frame(9, 1).unwrap())
        .is_none());
    assert!(d.enabled());
    assert!(d
        .handle_frame(&Request::Disable.to_frame(0, 1).unwrap())
        .is_none());
    assert!(!d.enabled());
    // A reply frame on the bus (another drive answering) is ignored.
    let other = Reply::Ack {
        command: Command::Heartbeat,
        status: StatusBits::EMPTY,
    }
    .to_frame(1, 3)
    .unwrap();
    assert!(d.handle_frame(&other).is_none());
    assert_eq!(d.counters().ignored, 2);
}

#[test]
fn encoder_counts_quantise_and_wrap() {
    let d = device();
    let cpr = 16_384.0;
    let q = std::f64::consts::TAU / cpr;
    assert_eq!(d.counts(0.49 * q), 0);
    assert_eq!(d.counts(0.51 * q), 1);
    assert_eq!(d.counts(-100.0 * q), -100);
    // 2^31 counts wrap to i32::MIN like a 32-bit hardware counter.
    assert_eq!(d.counts(2f64.powi(31) * q), i32::MIN);
}

/// A random valid frame for a random command with a random payload, or random noise.
fn random_bytes(rng: &mut Rng) -> Vec<u8> {
    if rng.chance(0.3) {
        return (0..rng.below(80)).map(|_| rng.next_u64() as u8).collect();
    }
    let command = Command::ALL[rng.below(Command::ALL.len() as u64) as usize];
    let payload: Vec<u8> = (0..command.payload_len())
        .map(|_| rng.next_u64() as u8)
        .collect();
    let address = if rng.chance(0.8) {
        1
    } else {
        rng.below(3) as u8
    };
    let frame = Frame::new(address, command, rng.next_u64() as u8, &payload).unwrap();
    frame.to_bytes().as_slice().to_vec()
}

/// No input makes the drive panic: random frames (valid CRC, random payloads, NaNs,
/// out-of-range watchdog values) and noise, while the plant runs with a chest.
#[test]
fn no_panic_on_any_serial_input() {
    let mut d = Device::new(
        Plant::new(PlantConfig {
            chest: Some(ChestModel::tsitlik(-0.13)),
            ..PlantConfig::default()
        })
        .unwrap(),
        DriveConfig::default(),
    );
    let mut rng = Rng::new(1);
    let mut decoder = Decoder::new();
    let mut replies = 0;
    for n in 0..20_000 {
        let bytes = random_bytes(&mut rng);
        let frames: Vec<_> = decoder.decode(&bytes).flatten().collect();
        for f in frames {
            if let Some(r) = d.handle_frame(&f) {
                replies += 1;
                let bytes = r.to_bytes(1, f.seq()).unwrap();
                let crc = crc16_modbus(&bytes.as_slice()[2..bytes.len() - 2]);
                assert_eq!(
                    u16::from_le_bytes([
                        bytes.as_slice()[bytes.len() - 2],
                        bytes.as_slice()[bytes.len() - 1]
                    ]),
                    crc
                );
            }
        }
        if n % 100 == 0 {
            d.advance_to(d.time() + 0.001);
        }
    }
    assert!(replies > 5_000, "{replies}");
    // Whatever happened, the state is finite.
    assert!(d.plant().screw_angles().iter().all(|x| x.is_finite()));
}

#[test]
fn the_default_torque_limit_covers_a_60_mm_compression() {
    // Holding the platform 60 mm deep in the chest (718 N) needs well under 1 N·m.
    let m = RobotModel::prototype();
    let home = m.home_position();
    let chest = ChestModel::tsitlik(home.z + 0.06);
    let c = cpr_model::inverse_kinematics(&m, &home).unwrap();
    let j = cpr_model::jacobian::velocity_jacobian(&m, &c).unwrap();
    let f = chest.force(0.06, 0.0);
    let tau_chest =
        j.try_inverse().unwrap().transpose() * Vector3::new(0.0, 0.0, f) * m.torque_per_nut_force;
    let th = m.screw_angles(&c.nut_displacements);
    let g = dynamics_at_screw_state(&m, &th, &Vector3::zeros())
        .unwrap()
        .gravity;
    let hold = g - tau_chest;
    println!("F = {f:.1} N, holding torque {hold} N·m, G = {g}");
    assert!(hold.amax() < 0.5 * DriveConfig::default().torque_limit_nm);
}
