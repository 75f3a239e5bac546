//! What the serial I/O thread and the DDS side share: latest-value slots and atomics, no
//! queues that could grow. The DDS side writes the command slot and the control flags;
//! the I/O thread writes the state slot and the link report.

use crate::safety::AXES;
use crate::stats::Percentiles;
use cpr_cores::bridge::lifecycle::{DriveDemand, State as LifecycleState};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicU8, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Instant, SystemTime};
use tokio::sync::Notify;

/// The latest effort command (written by the DDS side).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandSlot {
    /// Torques, N·m (zero for a rejected command).
    pub torques: [f64; AXES],
    /// When it arrived; `None` before the first command.
    pub received: Option<Instant>,
    /// The last command was rejected (wrong length, NaN, ∞): zero torque.
    pub rejected: bool,
}

impl Default for CommandSlot {
    fn default() -> Self {
        CommandSlot {
            torques: [0.0; AXES],
            received: None,
            rejected: false,
        }
    }
}

/// One joint-state sample read from the drive (written by the I/O thread).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateSample {
    /// Wall-clock time the drive sampled the State: the request's last byte on the wire.
    pub stamp: SystemTime,
    /// Screw angles, rad.
    pub position: [f64; AXES],
    /// Screw velocities, rad/s.
    pub velocity: [f64; AXES],
    /// Measured torques, N·m.
    pub effort: [f64; AXES],
    /// Drive status bits.
    pub status: u16,
    /// Torques sent in this cycle, N·m.
    pub commanded: [f64; AXES],
    /// Number of the cycle.
    pub cycle: u64,
}

/// Counters and state of the link, refreshed by the I/O thread every few ms.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LinkReport {
    pub connected: bool,
    /// Drive set up (watchdog configured) since the last connect.
    pub configured: bool,
    pub frames_ok: u64,
    pub crc_errors: u64,
    pub garbage_bytes: u64,
    /// Length, unknown-command and payload-length rejections of the decoder.
    pub framing_errors: u64,
    pub timeouts: u64,
    pub reconnects: u64,
    pub disconnects: u64,
    /// Replies with an old sequence number (arrived after their timeout).
    pub late_replies: u64,
    pub nacks: u64,
    /// Frames that decoded but were not valid replies.
    pub bad_replies: u64,
    pub cycles: u64,
    pub overruns: u64,
    /// Cycles that sent an older torque because the controller's answer to the state two
    /// cycles back had not arrived (missed control cycles).
    pub late_commands: u64,
    /// Cycles whose torque was saturated.
    pub saturated_cycles: u64,
    pub stale_episodes: u64,
    /// Stale episodes whose last command asked for torque (a lost controller).
    pub stale_lost_episodes: u64,
    pub stale_now: bool,
    /// Last known drive status bits (`None`: unknown, e.g. link down).
    pub drive_status: Option<u16>,
    /// Last Nack (command, code).
    pub last_nack: Option<(u8, u8)>,
    /// Serial round trip (request written → reply decoded), last 1 s window.
    pub round_trip: Percentiles,
    /// Time between cycle starts, last 1 s window.
    pub period: Percentiles,
    /// State replies per second, last window.
    pub state_rate_hz: f64,
    /// Cycles that sent `Disable` while the e-stop was active.
    pub estop_reaction_cycles: u64,
    /// The composed form: State reply decoded → torque computed, last 1 s window and since
    /// the start (µs).
    pub control_latency: Percentiles,
    pub control_latency_total: Percentiles,
    /// The latest [`Control::torque_generation`] whose cycle has gone out: from then on
    /// no commanded torque was sent unless torque is allowed again.
    pub torque_generation_sent: u64,
}

/// Flags the DDS side sets and the I/O thread reads at the start of every cycle.
#[derive(Debug, Default)]
pub struct Control {
    pub enable_requested: AtomicBool,
    /// Last value on /cpr/estop.
    pub estop_active: AtomicBool,
    /// Set by estop true; cleared only by ~/enable true once estop is false.
    pub estop_latched: AtomicBool,
    /// Bumped by every ~/enable true: the I/O thread clears faults and enables again.
    pub reset_generation: AtomicU64,
    torque_limit_bits: AtomicU64,
    pub stop: AtomicBool,
    /// The lifecycle's demand ([`DriveDemand`]): keep the port open, let the drive be
    /// enabled, send the commanded torques (zero torque otherwise).
    pub port_wanted: AtomicBool,
    pub lifecycle_enable: AtomicBool,
    pub torque_allowed: AtomicBool,
    /// Bumped whenever torque is withdrawn (see [`LinkReport::torque_generation_sent`]).
    pub torque_generation: AtomicU64,
    /// The lifecycle state's id (`lifecycle_msgs/msg/State`), for the diagnostics.
    lifecycle_state: AtomicU8,
}

impl Control {
    pub fn torque_limit(&self) -> f64 {
        f64::from_bits(self.torque_limit_bits.load(Ordering::Relaxed))
    }
    pub fn set_torque_limit(&self, limit: f64) {
        self.torque_limit_bits
            .store(limit.to_bits(), Ordering::Relaxed)
    }
    /// Whether the drive should be enabled now.
    pub fn want_enabled(&self) -> bool {
        self.enable_requested.load(Ordering::Acquire)
            && !self.estop_active.load(Ordering::Acquire)
            && !self.estop_latched.load(Ordering::Acquire)
    }
    pub fn estop(&self) -> bool {
        self.estop_active.load(Ordering::Acquire) || self.estop_latched.load(Ordering::Acquire)
    }

    /// Applies the lifecycle's demand; returns the torque generation in force (a new one
    /// when torque was just withdrawn).
    pub fn apply_demand(&self, demand: DriveDemand) -> u64 {
        let was = self.torque_allowed.swap(demand.torque, Ordering::AcqRel);
        if was && !demand.torque {
            self.torque_generation.fetch_add(1, Ordering::AcqRel);
        }
        self.lifecycle_enable
            .store(demand.enable, Ordering::Release);
        self.port_wanted.store(demand.port_open, Ordering::Release);
        self.torque_generation.load(Ordering::Acquire)
    }

    /// The lifecycle state, as the node last set it.
    pub fn lifecycle_state(&self) -> LifecycleState {
        LifecycleState::from_id(self.lifecycle_state.load(Ordering::Acquire))
            .unwrap_or(LifecycleState::Unknown)
    }

    pub fn set_lifecycle_state(&self, state: LifecycleState) {
        self.lifecycle_state.store(state.id(), Ordering::Release);
    }
}

/// Everything shared between the two sides.
#[derive(Debug, Default)]
pub struct Shared {
    pub command: Mutex<CommandSlot>,
    pub control: Control,
    pub state: Mutex<Option<StateSample>>,
    /// Signalled when a new state sample is in `state`.
    pub state_ready: Notify,
    pub report: Mutex<LinkReport>,
    /// The last link error (written only when one happens).
    pub last_error: Mutex<String>,
    /// Signalled on a transition worth an immediate diagnostics message.
    pub event: Notify,
}

/// Locks a mutex, ignoring poisoning (the data are plain values).
pub fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Shared {
    /// The unmanaged bridge's start: active (port open, enable as `auto_enable`, torque).
    pub fn new(torque_limit: f64, auto_enable: bool) -> Shared {
        let s = Shared::default();
        s.control.set_torque_limit(torque_limit);
        s.control
            .enable_requested
            .store(auto_enable, Ordering::Release);
        s.control.apply_demand(DriveDemand::RUNNING);
        s.control.set_lifecycle_state(LifecycleState::Active);
        s
    }

    /// The managed bridge's start: unconfigured (port closed, nothing commanded).
    pub fn unconfigured(torque_limit: f64) -> Shared {
        let s = Shared::default();
        s.control.set_torque_limit(torque_limit);
        s.control.apply_demand(DriveDemand::CLOSED);
        s.control.set_lifecycle_state(LifecycleState::Unconfigured);
        s
    }
}
