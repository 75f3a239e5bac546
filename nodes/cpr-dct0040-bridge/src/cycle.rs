//! The serial I/O thread: one request/reply per control period, paced by a monotonic
//! clock, talking to the DDS side only through [`Shared`]'s slots and atomics.
//!
//! Per cycle the request is chosen by [`CycleLoop::choose`]:
//! - after a (re)connect: `ConfigureWatchdog` → `ClearFaults` → `Enable` (if wanted);
//! - e-stop or disable wanted while the drive is (or may be) enabled: `Disable`;
//! - enable wanted, drive disabled by a recoverable cause (its watchdog): `ClearFaults`,
//!   `Enable` (rate-limited); a latched hardware fault waits for `~/enable`;
//! - drive enabled: `SetTorques` with the fresh, saturated command or zero torque (stale,
//!   rejected or no command) — answered with a `State`, so this both commands and reads;
//! - otherwise `ReadState`.
//!
//! A failing or vanished port drops the connection: nothing can be sent, the drive's own
//! watchdog zeroes the torque; reconnects follow an exponential backoff.

use crate::backoff::Backoff;
use crate::config::BridgeConfig;
use crate::convert::{counts_to_rad, Unwrapper};
use crate::link::{open_port, ExchangeError, Exchanger, Port};
use crate::pacing::{command_late, next_deadline};
use crate::safety::{command_use, staleness_limit, StaleTracker, AXES};
use crate::shared::{lock, Shared, StateSample};
use crate::stats::Histogram;
use dct0040_protocol::{wire_time_s, NackCode, Reply, Request, StatusBits};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

/// Consecutive timeouts after which the drive is set up again when it answers (it may have
/// been power-cycled, or its watchdog tripped while the line was dead).
const RESYNC_AFTER_TIMEOUTS: u32 = 10;
/// Minimum time between two automatic re-enable attempts.
const RECOVERY_INTERVAL: Duration = Duration::from_millis(200);
/// How often the existence of the port path is checked.
const PATH_CHECK_INTERVAL: Duration = Duration::from_millis(50);
/// How often the link report is refreshed.
const REPORT_INTERVAL: Duration = Duration::from_millis(20);

/// Status bits of latched faults that the bridge must not clear by itself.
const HARD_FAULTS: u16 = StatusBits::OVER_CURRENT.bits()
    | StatusBits::ESTOP.bits()
    | StatusBits::OVER_TEMPERATURE.bits()
    | StatusBits::UNDER_VOLTAGE.bits()
    | StatusBits::OVER_VOLTAGE.bits()
    | StatusBits::ENCODER_ERROR.bits();

/// Set-up steps after a (re)connect or an explicit enable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    ConfigureWatchdog,
    ClearFaults,
    Enable,
    Running,
}

/// Starts the I/O thread. With `realtime_priority` > 0 it asks for SCHED_FIFO at that
/// priority; the second value is a warning when that was refused (e.g. no permission).
pub fn spawn(
    config: BridgeConfig,
    shared: Arc<Shared>,
    realtime_priority: i32,
) -> std::io::Result<(std::thread::JoinHandle<()>, Option<String>)> {
    let (tx, rx) = std::sync::mpsc::channel();
    let handle = std::thread::Builder::new()
        .name("dct0040-io".into())
        .spawn(move || {
            set_timer_slack();
            let _ = tx.send(set_realtime(realtime_priority));
            let mut l = CycleLoop::new(config, shared);
            l.run(|c| open_port(c).map_err(|e| e.to_string()));
        })?;
    let warning = rx.recv().ok().flatten();
    Ok((handle, warning))
}

/// SCHED_FIFO for the calling thread; `None` on success or when not asked for.
fn set_realtime(priority: i32) -> Option<String> {
    if priority <= 0 {
        return None;
    }
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pthread_self() is the calling thread; param is a valid sched_param.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        None
    } else {
        Some(format!(
            "realtime_priority {priority}: SCHED_FIFO refused ({}); the serial thread runs with normal priority",
            std::io::Error::from_raw_os_error(rc)
        ))
    }
}

/// Precise sleeps: the default 50 µs timer slack is a twentieth of a 1 kHz period.
fn set_timer_slack() {
    // SAFETY: prctl(PR_SET_TIMERSLACK, ns) takes plain integers and affects only this thread.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0);
    }
}

/// The control-cycle state machine around a port.
pub struct CycleLoop<P: Port> {
    config: BridgeConfig,
    shared: Arc<Shared>,
    port: Option<P>,
    exchanger: Exchanger,
    backoff: Backoff,
    next_connect: Instant,
    step: Step,
    drive_status: Option<StatusBits>,
    last_reset_generation: u64,
    last_recovery: Option<Instant>,
    unwrap: [Unwrapper; AXES],
    round_trip: Histogram,
    period_hist: Histogram,
    window_start: Instant,
    window_states: u64,
    last_cycle_start: Option<Instant>,
    last_report: Instant,
    last_path_check: Instant,
    consecutive_timeouts: u32,
    stale: StaleTracker,
    cycles: u64,
    overruns: u64,
    /// The last two State replies: (cycle, arrival).
    state_replies: [Option<(u64, Instant)>; 2],
    /// Cycles that sent a torque older than the answer to the state two cycles back.
    late_commands: u64,
    saturated_cycles: u64,
    reconnects: u64,
    disconnects: u64,
    nacks: u64,
    last_nack: Option<(u8, u8)>,
    estop_reaction_cycles: u64,
    ever_connected: bool,
    state_rate_hz: f64,
    last_round_trip: Option<crate::stats::Percentiles>,
    last_period: Option<crate::stats::Percentiles>,
}

impl<P: Port> CycleLoop<P> {
    pub fn new(config: BridgeConfig, shared: Arc<Shared>) -> Self {
        let now = Instant::now();
        CycleLoop {
            exchanger: Exchanger::new(config.rs485_address, config.timeout, config.turnaround),
            backoff: Backoff::new(config.reconnect_min, config.reconnect_max),
            config,
            shared,
            port: None,
            next_connect: now,
            step: Step::ConfigureWatchdog,
            drive_status: None,
            last_reset_generation: 0,
            last_recovery: None,
            unwrap: [Unwrapper::default(); AXES],
            round_trip: Histogram::new(),
            period_hist: Histogram::new(),
            window_start: now,
            window_states: 0,
            last_cycle_start: None,
            last_report: now,
            last_path_check: now,
            consecutive_timeouts: 0,
            stale: StaleTracker::default(),
            cycles: 0,
            overruns: 0,
            state_replies: [None; 2],
            late_commands: 0,
            saturated_cycles: 0,
            reconnects: 0,
            disconnects: 0,
            nacks: 0,
            last_nack: None,
            estop_reaction_cycles: 0,
            ever_connected: false,
            state_rate_hz: 0.0,
            last_round_trip: None,
            last_period: None,
        }
    }

    /// Runs until `shared.control.stop`; `open` opens the port (called with backoff).
    pub fn run(&mut self, mut open: impl FnMut(&BridgeConfig) -> Result<P, String>) {
        let period = self.config.period();
        let mut next = Instant::now();
        while !self.shared.control.stop.load(Ordering::Acquire) {
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
            let start = Instant::now();
            if self.port.is_none() {
                if start >= self.next_connect {
                    self.connect(&mut open);
                }
            } else {
                self.cycle(start);
            }
            self.housekeeping(start);
            let (deadline, overrun) = next_deadline(next, period, Instant::now());
            next = deadline;
            if overrun && self.port.is_some() {
                self.overruns += 1;
            }
        }
        self.shutdown();
    }

    fn connect(&mut self, open: &mut impl FnMut(&BridgeConfig) -> Result<P, String>) {
        match open(&self.config) {
            Ok(port) => {
                self.port = Some(port);
                if self.ever_connected {
                    self.reconnects += 1;
                }
                self.ever_connected = true;
                self.step = Step::ConfigureWatchdog;
                self.drive_status = None;
                self.consecutive_timeouts = 0;
                self.unwrap.iter_mut().for_each(Unwrapper::reset);
                self.backoff.reset();
                *lock(&self.shared.last_error) = String::new();
                self.publish_report(true);
            }
            Err(e) => {
                let delay = self.backoff.next_delay();
                self.next_connect = Instant::now() + delay;
                let text = format!(
                    "cannot open {}: {e}; retrying in {:.2} s",
                    self.config.port.display(),
                    delay.as_secs_f64()
                );
                let changed = {
                    let mut last = lock(&self.shared.last_error);
                    let changed = *last != text;
                    *last = text;
                    changed
                };
                if changed {
                    self.shared.event.notify_one();
                }
            }
        }
    }

    fn disconnect(&mut self, why: String) {
        self.port = None;
        self.disconnects += 1;
        self.drive_status = None;
        let delay = self.backoff.next_delay();
        self.next_connect = Instant::now() + delay;
        *lock(&self.shared.last_error) = format!(
            "{} lost: {why}; reconnecting in {:.2} s (the drive watchdog holds zero torque)",
            self.config.port.display(),
            delay.as_secs_f64()
        );
        self.publish_report(true);
    }

    /// The request for this cycle and, for SetTorques, what was commanded.
    fn choose(&mut self, now: Instant) -> (Request, [f64; AXES]) {
        let control = &self.shared.control;
        let want = control.want_enabled();
        let generation = control.reset_generation.load(Ordering::Acquire);
        if generation != self.last_reset_generation && self.step == Step::Running {
            self.last_reset_generation = generation;
            self.step = Step::ClearFaults;
        }
        let enabled = self.drive_status.map(|s| s.contains(StatusBits::ENABLED));
        match self.step {
            Step::ConfigureWatchdog => {
                return (
                    Request::ConfigureWatchdog {
                        timeout_us: self.config.drive_watchdog_us,
                    },
                    [0.0; AXES],
                )
            }
            Step::ClearFaults => return (Request::ClearFaults, [0.0; AXES]),
            Step::Enable if want => return (Request::Enable, [0.0; AXES]),
            Step::Enable => self.step = Step::Running,
            Step::Running => {}
        }
        if !want {
            if enabled != Some(false) {
                if control.estop() {
                    self.estop_reaction_cycles += 1;
                }
                return (Request::Disable, [0.0; AXES]);
            }
            return (Request::ReadState, [0.0; AXES]);
        }
        if enabled == Some(false) {
            let status = self.drive_status.map(|s| s.bits()).unwrap_or(0);
            let recoverable = status & HARD_FAULTS == 0;
            let due = self
                .last_recovery
                .is_none_or(|t| now.duration_since(t) >= RECOVERY_INTERVAL);
            if recoverable && due {
                self.last_recovery = Some(now);
                let faulted =
                    StatusBits(status).intersects(StatusBits::FAULT | StatusBits::WATCHDOG_TRIPPED);
                if faulted {
                    self.step = Step::Enable;
                    return (Request::ClearFaults, [0.0; AXES]);
                }
                return (Request::Enable, [0.0; AXES]);
            }
            return (Request::ReadState, [0.0; AXES]);
        }
        // Enabled (or not known yet): command every cycle, which also feeds the watchdog.
        let slot = *lock(&self.shared.command);
        let two_back = self.cycles.checked_sub(2).and_then(|cycle| {
            self.state_replies
                .iter()
                .flatten()
                .find(|(n, _)| *n == cycle)
                .map(|(_, at)| *at)
        });
        if command_late(two_back, slot.received) {
            self.late_commands += 1;
        }
        let age = slot.received.map(|t| now.saturating_duration_since(t));
        let limit = staleness_limit(self.config.command_timeout_cycles, self.config.rate_hz);
        let (used, clamped) = command_use(
            slot.torques,
            slot.rejected,
            age,
            limit,
            control.torque_limit(),
        );
        if self.stale.update(&used) {
            self.shared.event.notify_one();
        }
        if clamped {
            self.saturated_cycles += 1;
        }
        let torques = used.torques();
        let torques_f32 = [torques[0] as f32, torques[1] as f32, torques[2] as f32];
        (
            Request::SetTorques {
                torques_nm: torques_f32,
            },
            torques,
        )
    }

    fn cycle(&mut self, start: Instant) {
        if let Some(last) = self.last_cycle_start {
            let us = start.duration_since(last).as_micros();
            self.period_hist
                .record(u32::try_from(us).unwrap_or(u32::MAX));
        }
        self.last_cycle_start = Some(start);
        self.cycles += 1;
        if start.duration_since(self.last_path_check) >= PATH_CHECK_INTERVAL {
            self.last_path_check = start;
            if std::fs::metadata(&self.config.port).is_err() {
                self.disconnect("the port path vanished".into());
                return;
            }
        }
        let (request, commanded) = self.choose(start);
        let Some(port) = self.port.as_mut() else {
            return;
        };
        let sent = Instant::now();
        match self.exchanger.exchange(port, &request) {
            Ok((reply, arrived)) => {
                let us = arrived.duration_since(sent).as_micros();
                self.round_trip
                    .record(u32::try_from(us).unwrap_or(u32::MAX));
                if self.consecutive_timeouts >= RESYNC_AFTER_TIMEOUTS {
                    self.step = Step::ConfigureWatchdog;
                }
                self.consecutive_timeouts = 0;
                let sampled = self.sample_time(arrived);
                self.handle_reply(&request, reply, commanded, sampled);
            }
            Err(ExchangeError::Timeout) => {
                self.consecutive_timeouts = self.consecutive_timeouts.saturating_add(1);
                if self.consecutive_timeouts == RESYNC_AFTER_TIMEOUTS {
                    self.drive_status = None;
                    self.shared.event.notify_one();
                }
            }
            Err(ExchangeError::Link(e)) => self.disconnect(e.to_string()),
            Err(ExchangeError::Encode) => {}
        }
    }

    /// When the drive sampled the State it replies with: the request's last byte on the wire
    /// (handed to the port + its wire time at the configured baud). A reply that comes late
    /// (a stall in the link or the host) keeps the time of its measurement, so the controller
    /// compares it with the setpoint of that time; the arrival would be too late by the stall.
    fn sample_time(&self, arrived: Instant) -> SystemTime {
        let sampled = self.exchanger.last_written().map(|(written, n)| {
            let wire = wire_time_s(n, self.config.baud_rate, self.config.parity.bits_per_byte());
            written + Duration::from_secs_f64(wire.clamp(0.0, 1.0))
        });
        cpr_ros::time::wall_clock_at(sampled.filter(|s| *s <= arrived).unwrap_or(arrived))
    }

    fn handle_reply(
        &mut self,
        request: &Request,
        reply: Reply,
        commanded: [f64; AXES],
        sampled: SystemTime,
    ) {
        let before = self.drive_status;
        if let Some(status) = reply.status() {
            self.drive_status = Some(status);
        }
        match reply {
            Reply::State(state) => {
                let cpr = self.config.counts_per_revolution;
                let mut sample = StateSample {
                    stamp: sampled,
                    position: [0.0; AXES],
                    velocity: [0.0; AXES],
                    effort: [0.0; AXES],
                    status: state.status.bits(),
                    commanded,
                    cycle: self.cycles,
                };
                for (i, axis) in state.axes.iter().enumerate() {
                    if let (Some(p), Some(v), Some(e), Some(u)) = (
                        sample.position.get_mut(i),
                        sample.velocity.get_mut(i),
                        sample.effort.get_mut(i),
                        self.unwrap.get_mut(i),
                    ) {
                        *p = counts_to_rad(u.update(axis.position_counts), cpr);
                        *v = f64::from(axis.velocity_rad_s);
                        *e = f64::from(axis.torque_nm);
                    }
                }
                *lock(&self.shared.state) = Some(sample);
                self.shared.state_ready.notify_one();
                self.state_replies = [Some((self.cycles, Instant::now())), self.state_replies[0]];
                self.window_states += 1;
            }
            Reply::Ack { .. } => {
                self.step = match (self.step, request) {
                    (Step::ConfigureWatchdog, Request::ConfigureWatchdog { .. }) => {
                        Step::ClearFaults
                    }
                    (Step::ClearFaults, Request::ClearFaults) => Step::Enable,
                    (Step::Enable, Request::Enable) => Step::Running,
                    (s, _) => s,
                };
            }
            Reply::Nack { command, code, .. } => {
                self.nacks += 1;
                self.last_nack = Some((command, code.0));
                self.step = match (self.step, request) {
                    // Refused clear (e-stop input, persisting fault): go on; the report shows it.
                    (Step::ClearFaults, Request::ClearFaults) => Step::Enable,
                    (Step::Enable, Request::Enable) => Step::Running,
                    (Step::ConfigureWatchdog, _) if code == NackCode::INVALID_ARGUMENT => {
                        Step::ClearFaults
                    }
                    (s, _) => s,
                };
            }
            Reply::FaultReport(_) => {}
        }
        let enabled = |s: Option<StatusBits>| s.map(|s| s.contains(StatusBits::ENABLED));
        if enabled(before) != enabled(self.drive_status) {
            self.shared.event.notify_one();
        }
    }

    fn housekeeping(&mut self, now: Instant) {
        let window = now.duration_since(self.window_start);
        if window >= Duration::from_secs(1) {
            self.last_round_trip = Some(self.round_trip.percentiles());
            self.last_period = Some(self.period_hist.percentiles());
            self.state_rate_hz = self.window_states as f64 / window.as_secs_f64();
            self.round_trip.clear();
            self.period_hist.clear();
            self.window_states = 0;
            self.window_start = now;
        }
        if now.duration_since(self.last_report) >= REPORT_INTERVAL {
            self.last_report = now;
            self.publish_report(false);
        }
    }

    fn publish_report(&mut self, notify: bool) {
        let stats = *self.exchanger.decoder().stats();
        let c = self.exchanger.counters;
        {
            let mut r = lock(&self.shared.report);
            r.connected = self.port.is_some();
            r.configured = self.port.is_some()
                && matches!(self.step, Step::Running | Step::Enable | Step::ClearFaults);
            r.frames_ok = stats.frames_ok;
            r.crc_errors = stats.crc_errors;
            r.garbage_bytes = stats.garbage_bytes_skipped;
            r.framing_errors =
                stats.length_errors + stats.unknown_commands + stats.payload_length_errors;
            r.timeouts = c.timeouts;
            r.late_replies = c.late_replies;
            r.bad_replies = c.bad_replies;
            r.reconnects = self.reconnects;
            r.disconnects = self.disconnects;
            r.nacks = self.nacks;
            r.last_nack = self.last_nack;
            r.cycles = self.cycles;
            r.overruns = self.overruns;
            r.late_commands = self.late_commands;
            r.saturated_cycles = self.saturated_cycles;
            r.stale_episodes = self.stale.episodes;
            r.stale_now = self.stale.is_stale();
            r.drive_status = self.drive_status.map(|s| s.bits());
            r.estop_reaction_cycles = self.estop_reaction_cycles;
            r.state_rate_hz = self.state_rate_hz;
            if let Some(p) = self.last_round_trip {
                r.round_trip = p;
            }
            if let Some(p) = self.last_period {
                r.period = p;
            }
        }
        if notify {
            self.shared.event.notify_one();
        }
    }

    /// On exit: zero torque and disable the drive (best effort), so that stopping the bridge
    /// does not wait for the drive watchdog.
    fn shutdown(&mut self) {
        if let Some(port) = self.port.as_mut() {
            let _ = self.exchanger.exchange(
                port,
                &Request::SetTorques {
                    torques_nm: [0.0; AXES],
                },
            );
            let _ = self.exchanger.exchange(port, &Request::Disable);
        }
        self.publish_report(true);
    }
}
