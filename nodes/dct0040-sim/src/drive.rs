//! The drive's behaviour (PROTOCOL.md §3–§5) around a [`Plant`], with no I/O and no clock:
//! [`Device::advance_to`] moves simulated time on, [`Device::handle_frame`] answers a frame.
//!
//! - Enable / Disable (disabled → zero torque; the screws lock).
//! - SetTorques: clamped to ±`torque_limit_nm` (TORQUE_LIMITED set while the last command
//!   was clamped), feeds the command watchdog, answered with the State sampled after the
//!   torques were applied. NaN/∞ on the wire → `Nack INVALID_ARGUMENT` and zero torque.
//! - Command watchdog (default 10 ms): while enabled, no SetTorques for longer than the
//!   timeout → zero torque, power stage off, WATCHDOG_TRIPPED + FAULT + fault bit WATCHDOG
//!   latched until ClearFaults. Enabling arms it (the first SetTorques must follow within
//!   the timeout).
//! - E-stop input (set by the simulator's control socket): live ESTOP bit, torque zero,
//!   power stage off, fault ESTOP latched; Enable and ClearFaults refused with ESTOP_ACTIVE.
//! - Address: frames to `address` are answered, broadcast (0) is executed silently, others
//!   and reply-type frames on the bus are ignored.

use crate::plant::Plant;
use dct0040_protocol::{
    AxisState, Command, DriveState, FaultBits, FaultReport, Frame, MessageError, NackCode, Reply,
    Request, StatusBits, AXES, BROADCAST_ADDRESS, WATCHDOG_DEFAULT_US,
};
use nalgebra::Vector3;
use std::f64::consts::TAU;

/// Drive settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveConfig {
    /// RS485 address, 1..=247.
    pub address: u8,
    /// Torque limit per axis, N·m.
    pub torque_limit_nm: f64,
    /// Encoder counts per screw revolution.
    pub counts_per_rev: u32,
}

impl Default for DriveConfig {
    fn default() -> Self {
        DriveConfig {
            address: 1,
            torque_limit_nm: 1.0,
            counts_per_rev: 16_384,
        }
    }
}

/// Counters of the drive's request handling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DriveCounters {
    /// Requests addressed to this drive (or broadcast) and executed.
    pub requests: u64,
    /// Replies produced.
    pub replies: u64,
    /// Nacks among them.
    pub nacks: u64,
    /// Frames for other addresses or reply frames seen on the bus.
    pub ignored: u64,
}

/// The simulated DCT0040: drive logic plus the robot.
#[derive(Debug, Clone)]
pub struct Device {
    plant: Plant,
    config: DriveConfig,
    enabled: bool,
    commanded: Vector3<f64>,
    torque_limited: bool,
    watchdog_timeout_us: u32,
    last_command_s: f64,
    watchdog_tripped: bool,
    latched: FaultBits,
    fault_count: u16,
    estop: bool,
    counters: DriveCounters,
}

impl Device {
    /// A powered-up drive: disabled, watchdog at its default, no faults.
    pub fn new(plant: Plant, config: DriveConfig) -> Self {
        Device {
            plant,
            config,
            enabled: false,
            commanded: Vector3::zeros(),
            torque_limited: false,
            watchdog_timeout_us: WATCHDOG_DEFAULT_US,
            last_command_s: 0.0,
            watchdog_tripped: false,
            latched: FaultBits::EMPTY,
            fault_count: 0,
            estop: false,
            counters: DriveCounters::default(),
        }
    }

    /// The robot.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The robot, mutably (tests, control socket).
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// The drive settings.
    pub fn config(&self) -> &DriveConfig {
        &self.config
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.plant.time()
    }

    /// Whether the power stage is on.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Whether the watchdog has tripped (latched).
    pub fn watchdog_tripped(&self) -> bool {
        self.watchdog_tripped
    }

    /// Whether the e-stop input is active.
    pub fn estop(&self) -> bool {
        self.estop
    }

    /// Current watchdog timeout, µs.
    pub fn watchdog_timeout_us(&self) -> u32 {
        self.watchdog_timeout_us
    }

    /// Counters.
    pub fn counters(&self) -> DriveCounters {
        self.counters
    }

    /// Sets the e-stop input.
    pub fn set_estop(&mut self, active: bool) {
        self.estop = active;
        if active {
            self.latch(FaultBits::ESTOP);
            self.power_off();
        }
    }

    fn power_off(&mut self) {
        self.enabled = false;
        self.commanded = Vector3::zeros();
        self.plant.set_torque(Vector3::zeros());
    }

    fn latch(&mut self, bits: FaultBits) {
        if !self.latched.contains(bits) {
            self.fault_count = self.fault_count.saturating_add(1);
        }
        self.latched.insert(bits);
    }

    /// Fault conditions present now.
    pub fn active_faults(&self) -> FaultBits {
        let mut f = FaultBits::EMPTY;
        if self.estop {
            f.insert(FaultBits::ESTOP);
        }
        let stops = self.plant.at_end_stop();
        let axis_bits = [FaultBits::AXIS0, FaultBits::AXIS1, FaultBits::AXIS2];
        if stops.iter().any(|s| *s) {
            f.insert(FaultBits::LIMIT_SWITCH);
            for (s, b) in stops.iter().zip(axis_bits) {
                if *s {
                    f.insert(b);
                }
            }
        }
        if self.plant.fault().is_some() {
            f.insert(FaultBits::INTERNAL);
        }
        f
    }

    /// The status word now.
    pub fn status(&self) -> StatusBits {
        let mut s = StatusBits::EMPTY;
        if self.enabled {
            s.insert(StatusBits::ENABLED);
        }
        if self.watchdog_tripped {
            s.insert(StatusBits::WATCHDOG_TRIPPED);
        }
        if !self.latched.is_empty() {
            s.insert(StatusBits::FAULT);
        }
        if self.estop {
            s.insert(StatusBits::ESTOP);
        }
        if self.torque_limited {
            s.insert(StatusBits::TORQUE_LIMITED);
        }
        if self.plant.at_end_stop().iter().any(|a| *a) {
            s.insert(StatusBits::LIMIT_SWITCH);
        }
        if self.plant.fault().is_some() {
            s.insert(StatusBits::ENCODER_ERROR);
        }
        s
    }

    /// Encoder counts of a screw angle (rounded, wrapping like a 32-bit counter).
    pub fn counts(&self, angle_rad: f64) -> i32 {
        let c = (angle_rad / TAU * f64::from(self.config.counts_per_rev)).round();
        if !c.is_finite() {
            return 0;
        }
        // Saturate to i64 first (f64 → i64 `as` saturates), then wrap like the hardware.
        (c as i64).rem_euclid(1 << 32) as u32 as i32
    }

    /// The `State` payload now.
    pub fn drive_state(&self) -> DriveState {
        let th = self.plant.screw_angles();
        let w = self.plant.screw_rates();
        let tau = self.plant.torque();
        let mut axes = [AxisState::default(); AXES];
        for (i, a) in axes.iter_mut().enumerate() {
            let finite = |x: f64| if x.is_finite() { x as f32 } else { 0.0 };
            *a = AxisState {
                position_counts: self.counts(th[i]),
                velocity_rad_s: finite(w[i]),
                torque_nm: finite(tau[i]),
            };
        }
        DriveState {
            status: self.status(),
            timestamp_us: ((self.plant.time() * 1e6).round() as u64 % (1u64 << 32)) as u32,
            axes,
        }
    }

    fn check_watchdog(&mut self) {
        if self.enabled {
            let limit = f64::from(self.watchdog_timeout_us) * 1e-6;
            if self.plant.time() - self.last_command_s > limit + 1e-9 {
                self.watchdog_tripped = true;
                self.latch(FaultBits::WATCHDOG);
                self.power_off();
            }
        }
    }

    /// Integrates the robot up to simulated time `t` (s), checking the watchdog every step.
    pub fn advance_to(&mut self, t: f64) {
        while self.plant.time() + 0.5 * crate::plant::PLANT_DT < t {
            self.check_watchdog();
            self.plant.step();
        }
        self.check_watchdog();
    }

    /// Handles one frame from the bus at the current simulated time. Returns the reply to
    /// send, if any.
    pub fn handle_frame(&mut self, frame: &Frame) -> Option<Reply> {
        let address = frame.address();
        let broadcast = address == BROADCAST_ADDRESS;
        if (!broadcast && address != self.config.address) || frame.command().is_reply() {
            self.counters.ignored += 1;
            return None;
        }
        self.counters.requests += 1;
        let reply = self.execute(frame.command(), Request::decode(frame));
        if broadcast {
            return None;
        }
        self.counters.replies += 1;
        if matches!(reply, Reply::Nack { .. }) {
            self.counters.nacks += 1;
        }
        Some(reply)
    }

    fn nack(&self, command: Command, code: NackCode) -> Reply {
        Reply::Nack {
            command: command.as_u8(),
            code,
            status: self.status(),
        }
    }

    fn ack(&self, command: Command) -> Reply {
        Reply::Ack {
            command,
            status: self.status(),
        }
    }

    /// Executes a decoded request (or a decoding failure of a request frame).
    pub fn execute(&mut self, command: Command, request: Result<Request, MessageError>) -> Reply {
        let request = match request {
            Ok(r) => r,
            Err(MessageError::NonFiniteTorque { .. }) => {
                self.commanded = Vector3::zeros();
                self.plant.set_torque(Vector3::zeros());
                return self.nack(command, NackCode::INVALID_ARGUMENT);
            }
            Err(MessageError::WatchdogTimeoutOutOfRange { .. }) => {
                return self.nack(command, NackCode::INVALID_ARGUMENT)
            }
            Err(_) => return self.nack(command, NackCode::BAD_PAYLOAD),
        };
        match request {
            Request::Enable => {
                if self.estop {
                    self.nack(command, NackCode::ESTOP_ACTIVE)
                } else if !self.latched.is_empty() {
                    self.nack(command, NackCode::FAULT_LATCHED)
                } else {
                    if !self.enabled {
                        self.enabled = true;
                        self.commanded = Vector3::zeros();
                        self.plant.set_torque(Vector3::zeros());
                        self.last_command_s = self.plant.time();
                    }
                    self.ack(command)
                }
            }
            Request::Disable => {
                self.power_off();
                self.ack(command)
            }
            Request::SetTorques { torques_nm } => {
                if !self.enabled {
                    return self.nack(command, NackCode::NOT_ENABLED);
                }
                let limit = self.config.torque_limit_nm;
                let mut limited = false;
                for (i, t) in torques_nm.iter().enumerate() {
                    let t = f64::from(*t);
                    let c = t.clamp(-limit, limit);
                    limited |= c != t;
                    self.commanded[i] = c;
                }
                self.torque_limited = limited;
                self.last_command_s = self.plant.time();
                self.plant.set_torque(self.commanded);
                Reply::State(self.drive_state())
            }
            Request::ReadState => Reply::State(self.drive_state()),
            Request::ConfigureWatchdog { timeout_us } => {
                self.watchdog_timeout_us = timeout_us;
                self.ack(command)
            }
            Request::ReadFaults => Reply::FaultReport(FaultReport {
                active: self.active_faults(),
                latched: self.latched,
                fault_count: self.fault_count,
            }),
            Request::ClearFaults => {
                if self.estop {
                    self.nack(command, NackCode::ESTOP_ACTIVE)
                } else if self.plant.fault().is_some() {
                    self.nack(command, NackCode::FAULT_PERSISTS)
                } else {
                    self.latched = FaultBits::EMPTY;
                    self.watchdog_tripped = false;
                    self.ack(command)
                }
            }
            Request::Heartbeat => self.ack(command),
        }
    }
}
