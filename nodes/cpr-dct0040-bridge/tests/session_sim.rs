//! The pure drive session in lock step with the simulated drive (`dct0040_sim::Device`,
//! also pure): each cycle the session chooses a request, the device answers it through the
//! codec at the same simulated time, and the device is integrated to the next cycle. No
//! I/O, no clock, deterministic.

use cpr_dct0040_bridge::session::{
    Choice, CommandInput, CycleInputs, DriveSample, DriveSession, SessionConfig,
    RECOVERY_INTERVAL_S, RESYNC_AFTER_TIMEOUTS,
};
use dct0040_protocol::{Reply, Request, StatusBits};
use dct0040_sim::{Device, DriveConfig, Plant, PlantConfig};
use nalgebra::Vector3;
use std::f64::consts::TAU;

const PERIOD: f64 = 1e-3;
/// Request on the wire and the drive's answer back, 1 Mbaud: 20 + 50 bytes.
const ROUND_TRIP: f64 = 0.7e-3;

struct LockStep {
    device: Device,
    session: DriveSession,
    inputs: CycleInputs,
    seq: u8,
    /// Apply a fresh command of these torques every cycle.
    command: Option<[f64; 3]>,
}

impl LockStep {
    fn new(counts_per_rev: u32) -> LockStep {
        let device = Device::new(
            Plant::new(PlantConfig::default()).unwrap(),
            DriveConfig {
                counts_per_rev,
                ..DriveConfig::default()
            },
        );
        let config = SessionConfig {
            drive_watchdog_us: 5_000,
            command_timeout_cycles: 3,
            rate_hz: 1.0 / PERIOD,
            counts_per_revolution: counts_per_rev,
            recovery_interval_s: RECOVERY_INTERVAL_S,
            resync_after_timeouts: RESYNC_AFTER_TIMEOUTS,
        };
        let mut session = DriveSession::new(config);
        session.connected();
        LockStep {
            device,
            session,
            inputs: CycleInputs {
                now: 0.0,
                enable_wanted: true,
                estop: false,
                reset_generation: 0,
                command: CommandInput::default(),
                torque_limit: 0.5,
            },
            seq: 0,
            command: None,
        }
    }

    /// One control cycle; the request sent and the sample of its reply.
    fn cycle(&mut self) -> (Choice, Option<DriveSample>) {
        let now = self.inputs.now;
        self.device.advance_to(now);
        if let Some(torques) = self.command {
            self.inputs.command = CommandInput {
                torques,
                received_at: Some(now - 0.1 * PERIOD),
                rejected: false,
            };
        }
        let choice = self.session.choose(&self.inputs);
        self.seq = self.seq.wrapping_add(1);
        let frame = choice.request.to_frame(1, self.seq).unwrap();
        let sample = match self.device.handle_frame(&frame) {
            Some(reply) => {
                // Through the codec, as on the wire.
                let reply = Reply::decode(&reply.to_frame(1, self.seq).unwrap()).unwrap();
                self.session
                    .reply(now + ROUND_TRIP, &choice.request, reply, choice.commanded)
                    .sample
            }
            None => {
                self.session.timeout();
                None
            }
        };
        self.inputs.now += PERIOD;
        (choice, sample)
    }

    /// Runs for `seconds`; the requests other than SetTorques and ReadState.
    fn run(&mut self, seconds: f64) -> Vec<Request> {
        let end = self.inputs.now + seconds;
        let mut other = Vec::new();
        while self.inputs.now < end - 1e-9 {
            let (c, _) = self.cycle();
            if !matches!(c.request, Request::SetTorques { .. } | Request::ReadState) {
                other.push(c.request);
            }
        }
        other
    }
}

#[test]
fn the_simulated_drive_gets_its_watchdog_configured_enabled_and_the_saturated_torque() {
    let mut l = LockStep::new(16_384);
    l.command = Some([0.2, -0.9, 0.7]);
    let setup = l.run(0.05);
    assert_eq!(
        setup,
        [
            Request::ConfigureWatchdog { timeout_us: 5_000 },
            Request::ClearFaults,
            Request::Enable
        ]
    );
    assert_eq!(l.device.watchdog_timeout_us(), 5_000);
    assert!(l.device.enabled());
    let (_, sample) = l.cycle();
    let sample = sample.unwrap();
    assert_eq!(sample.commanded, [0.2, -0.5, 0.5]);
    let applied = l.device.plant().torque();
    for (i, want) in [0.2f32, -0.5, 0.5].into_iter().enumerate() {
        assert_eq!(applied[i], f64::from(want));
        assert_eq!(sample.effort[i], f64::from(want));
    }
    // The measured screw angles are the plant's, to within one count.
    let angles = l.device.plant().screw_angles();
    for i in 0..3 {
        assert!((sample.position[i] - angles[i]).abs() <= TAU / 16_384.0);
    }
    let k = l.session.counters();
    assert_eq!(k.saturated_cycles, k.cycles - 3);
    assert_eq!(k.late_commands, 0);
    assert_eq!(k.nacks, 0);
}

#[test]
fn a_host_stall_trips_the_drive_watchdog_and_the_session_re_enables_it() {
    let mut l = LockStep::new(16_384);
    l.command = Some([0.01, 0.01, 0.01]);
    l.run(0.1);
    assert!(l.device.enabled());
    // The host stalls for 20 ms (> the 5 ms drive watchdog): no request goes out.
    l.inputs.now += 0.020;
    l.device.advance_to(l.inputs.now);
    assert!(l.device.watchdog_tripped() && !l.device.enabled());
    // SetTorques is refused (Nack NOT_ENABLED), then ClearFaults, Enable, SetTorques.
    let sent: Vec<Request> = (0..4).map(|_| l.cycle().0.request).collect();
    assert!(matches!(sent[0], Request::SetTorques { .. }));
    assert_eq!(sent[1..3], [Request::ClearFaults, Request::Enable]);
    assert!(matches!(sent[3], Request::SetTorques { .. }));
    assert!(l.device.enabled() && !l.device.watchdog_tripped());
    assert_eq!(
        l.device.plant().torque(),
        Vector3::repeat(f64::from(0.01f32))
    );
    assert_eq!(l.session.counters().nacks, 1);
}

#[test]
fn the_software_estop_disables_the_simulated_drive_in_the_next_cycle() {
    let mut l = LockStep::new(16_384);
    l.command = Some([0.01, 0.01, 0.01]);
    l.run(0.1);
    l.inputs.estop = true;
    let (c, _) = l.cycle();
    assert_eq!(c.request, Request::Disable);
    assert!(!l.device.enabled());
    assert_eq!(l.device.plant().torque(), Vector3::zeros());
    assert_eq!(l.session.counters().estop_reaction_cycles, 1);
    // Held off while the e-stop lasts, even with commands flowing.
    assert!(l.run(0.5).is_empty());
    assert!(!l.device.enabled());
    // Released and ~/enable true: a new reset generation enables it again.
    l.inputs.estop = false;
    l.inputs.reset_generation += 1;
    l.run(0.01);
    assert!(l.device.enabled());
}

#[test]
fn a_released_hardware_estop_input_waits_for_a_new_reset_generation() {
    let mut l = LockStep::new(16_384);
    l.command = Some([0.01, 0.01, 0.01]);
    l.run(0.1);
    l.device.set_estop(true);
    assert!(
        l.run(0.3).is_empty(),
        "nothing but state reads while pressed"
    );
    // Released: the drive still holds its latched ESTOP fault (status FAULT alone); the
    // session must not clear it and restart the robot by itself.
    l.device.set_estop(false);
    assert_eq!(l.cycle().0.request, Request::ReadState);
    let status = l.session.counters().drive_status.unwrap();
    assert!(status.contains(StatusBits::FAULT) && !status.contains(StatusBits::ESTOP));
    let sent = l.run(1.0);
    assert!(sent.is_empty(), "sent {sent:?} after the release");
    assert!(!l.device.enabled());
    // ~/enable true: cleared and enabled.
    l.inputs.reset_generation += 1;
    assert_eq!(l.run(0.01), [Request::ClearFaults, Request::Enable]);
    assert!(l.device.enabled());
}

#[test]
fn screw_angles_follow_the_simulated_drive_across_its_32_bit_counter_wrap() {
    // 2^28 counts per revolution: the i32 counter wraps at 8 revolutions (50.3 rad, a
    // screw travel of 24 mm at the prototype's 3 mm lead, inside the 50 mm half stroke).
    let cpr = 1u32 << 28;
    let mut l = LockStep::new(cpr);
    l.run(0.01);
    let wrap = 8.0 * TAU;
    let mut last = f64::NEG_INFINITY;
    for angle in [wrap - 0.2, wrap - 0.05, wrap + 0.05, wrap + 0.2] {
        l.device
            .plant_mut()
            .set_state(Vector3::repeat(angle), Vector3::zeros())
            .unwrap();
        let (_, sample) = l.cycle();
        let sample = sample.unwrap();
        let raw = l.device.drive_state().axes[0].position_counts;
        assert_eq!(raw < 0, angle > wrap, "raw count {raw} at {angle} rad");
        let measured = l.device.plant().screw_angles()[0];
        assert!(
            (sample.position[0] - measured).abs() <= TAU / f64::from(cpr),
            "{} rad for {measured} rad",
            sample.position[0]
        );
        assert!(sample.position[0] > last, "monotonic across the wrap");
        last = sample.position[0];
    }
}
