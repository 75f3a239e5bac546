//! The serial I/O thread: one request/reply per control period, paced by a monotonic
//! clock, talking to the DDS side only through [`Shared`]'s slots and atomics.
//!
//! What to send each cycle and what a reply means is decided by the pure
//! [`DriveSession`] (`session.rs`: set-up, e-stop, recovery, saturation, staleness, late
//! torques, resync, encoder unwrapping). This shell feeds it the shared flags and the
//! command slot (its `Instant`s as seconds since the loop's epoch), does the exchange,
//! stamps the sample with the wall-clock time the drive sampled it, and publishes the
//! counters.
//!
//! A failing or vanished port drops the connection: nothing can be sent, the drive's own
//! watchdog zeroes the torque; reconnects follow an exponential backoff.
//!
//! In the composed form (`composed.rs`) the thread also runs the controller core: the torque
//! of each State reply is computed right after it is decoded and is the next `SetTorques`.
//!
//! Real-time set-up at the thread's start: timer slack 1 ns; SCHED_FIFO
//! (`realtime_priority`); with `lock_memory`, `mlockall(MCL_CURRENT | MCL_FUTURE)`; and
//! [`PREFAULT_STACK_BYTES`] of stack touched, so the first deep call of a cycle does not
//! take page faults. What each costs when it is missing: the crate's README.

use crate::backoff::Backoff;
use crate::composed::{ComposedController, ComposedShared, Published, ResetAnswer, SetpointInput};
use crate::config::BridgeConfig;
use crate::link::{open_port, ExchangeError, Exchanger, Port};
use crate::pacing::next_deadline;
use crate::safety::AXES;
use crate::session::{CommandInput, CycleInputs, DriveSample, DriveSession};
use crate::shared::{lock, Control, Shared, StateSample};
use crate::stats::{Histogram, Percentiles};
use cpr_cores::controller::JointMeasurement;
use cpr_ros::NodeClock;
use dct0040_protocol::{wire_time_s, Request};
use nalgebra::Vector3;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How often the existence of the port path is checked.
const PATH_CHECK_INTERVAL: Duration = Duration::from_millis(50);
/// How often the link report is refreshed.
const REPORT_INTERVAL: Duration = Duration::from_millis(20);

/// Bytes of stack the serial thread touches at its start (its stack is
/// [`SERIAL_THREAD_STACK_BYTES`]).
pub const PREFAULT_STACK_BYTES: usize = 256 * 1024;
/// The serial thread's stack size.
pub const SERIAL_THREAD_STACK_BYTES: usize = 2 * 1024 * 1024;

/// What the serial thread needs to run the controller (the composed form).
pub struct ComposedParts {
    pub controller: ComposedController,
    pub shared: Arc<ComposedShared>,
    /// The controller node's clock (the DDS side converts stamps with the same one).
    pub clock: NodeClock,
}

/// Starts the I/O thread, with the controller when `composed` is given. With
/// `realtime_priority` > 0 it asks for SCHED_FIFO at that priority, with
/// `config.lock_memory` it locks the process's memory; the second value holds one warning
/// line for each of these that was refused (e.g. no permission).
pub fn spawn(
    config: BridgeConfig,
    shared: Arc<Shared>,
    realtime_priority: i32,
    composed: Option<ComposedParts>,
    stamps: NodeClock,
) -> std::io::Result<(std::thread::JoinHandle<()>, Vec<String>)> {
    let (tx, rx) = std::sync::mpsc::channel();
    let handle = std::thread::Builder::new()
        .name("dct0040-io".into())
        .stack_size(SERIAL_THREAD_STACK_BYTES)
        .spawn(move || {
            set_timer_slack();
            let mut warnings: Vec<String> = set_realtime(realtime_priority).into_iter().collect();
            warnings.extend(set_affinity(&config.cpu_affinity));
            if config.lock_memory {
                warnings.extend(lock_memory());
            }
            prefault_stack();
            let _ = tx.send(warnings);
            let mut l = CycleLoop::new(config, shared).with_stamps(stamps);
            if let Some(parts) = composed {
                l = l.with_controller(parts);
            }
            l.run(|c| open_port(c).map_err(|e| e.to_string()));
        })?;
    let warnings = rx.recv().unwrap_or_default();
    Ok((handle, warnings))
}

/// Touches [`PREFAULT_STACK_BYTES`] of this thread's stack, one write per page, so that the
/// pages are mapped before the first cycle (and, with the memory locked, stay so).
#[inline(never)]
fn prefault_stack() {
    let mut block = [0u8; PREFAULT_STACK_BYTES];
    for byte in block.iter_mut().step_by(4096) {
        *byte = 1;
    }
    std::hint::black_box(&mut block);
}

/// `mlockall(MCL_CURRENT | MCL_FUTURE)`; `None` on success, else the warning line.
///
/// Only when nothing limits it (CAP_IPC_LOCK, or an unlimited RLIMIT_MEMLOCK): under a finite
/// limit `MCL_FUTURE` would make allocations fail once the process reaches the limit, which
/// is worse than page faults.
fn lock_memory() -> Option<String> {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes into the rlimit it is given.
    let rc = unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut limit) };
    let unlimited = rc == 0 && limit.rlim_cur == libc::RLIM_INFINITY;
    if !(unlimited || has_ipc_lock()) {
        return Some(format!(
            "lock_memory: not permitted (no CAP_IPC_LOCK, RLIMIT_MEMLOCK {} KiB); memory not \
             locked, a page fault can stall a cycle",
            limit.rlim_cur / 1024
        ));
    }
    // SAFETY: mlockall takes flags only.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    (rc != 0).then(|| {
        format!(
            "lock_memory: mlockall refused ({}); memory not locked, a page fault can stall a cycle",
            std::io::Error::last_os_error()
        )
    })
}

/// Whether the process has CAP_IPC_LOCK in its effective set (/proc/self/status `CapEff`).
fn has_ipc_lock() -> bool {
    const CAP_IPC_LOCK: u32 = 14;
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|text| {
            text.lines()
                .find_map(|l| l.strip_prefix("CapEff:"))
                .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
        })
        .is_some_and(|caps| (caps >> CAP_IPC_LOCK) & 1 == 1)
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

/// Pins the calling thread to `cpus` (`cpu_affinity`; empty: leaves it alone); `None` on
/// success, else the warning line.
fn set_affinity(cpus: &[usize]) -> Option<String> {
    if cpus.is_empty() {
        return None;
    }
    // SAFETY: cpu_set_t is plain data; zeroed is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &cpu in cpus {
        // SAFETY: cpu < MAX_CPUS (config), the bit count of cpu_set_t.
        unsafe { libc::CPU_SET(cpu, &mut set) };
    }
    // SAFETY: pid 0 is the calling thread; set is a valid cpu_set_t of the size given.
    let rc = unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
    (rc != 0).then(|| {
        format!(
            "cpu_affinity {cpus:?}: refused ({}); the serial thread runs on any CPU",
            std::io::Error::last_os_error()
        )
    })
}

/// Precise sleeps: the default 50 µs timer slack is a twentieth of a 1 kHz period.
fn set_timer_slack() {
    // SAFETY: prctl(PR_SET_TIMERSLACK, ns) takes plain integers and affects only this thread.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0);
    }
}

/// The I/O shell around a [`DriveSession`]: the port, its reconnects, the pacing, the
/// shared slots, the histograms and the link report.
pub struct CycleLoop<P: Port> {
    config: BridgeConfig,
    shared: Arc<Shared>,
    session: DriveSession,
    /// Time base of the session's `f64` seconds.
    epoch: Instant,
    port: Option<P>,
    exchanger: Exchanger,
    backoff: Backoff,
    next_connect: Instant,
    round_trip: Histogram,
    period_hist: Histogram,
    window_start: Instant,
    window_states: u64,
    last_cycle_start: Option<Instant>,
    last_report: Instant,
    last_path_check: Instant,
    overruns: u64,
    reconnects: u64,
    disconnects: u64,
    ever_connected: bool,
    state_rate_hz: f64,
    last_round_trip: Option<crate::stats::Percentiles>,
    last_period: Option<crate::stats::Percentiles>,
    composed: Option<ComposedIo>,
    /// Stamps of the joint states.
    stamps: NodeClock,
    /// Whether the lifecycle wanted the port open in the last cycle.
    port_was_wanted: bool,
    /// The torque generation of the last torque-free cycle that went out.
    torque_generation_sent: u64,
    /// The port was closed by the lifecycle (cleanup, shutdown), not lost.
    closed_on_demand: bool,
}

/// The controller in the serial thread (the composed form) and its slots.
struct ComposedIo {
    controller: ComposedController,
    shared: Arc<ComposedShared>,
    clock: NodeClock,
    setpoint_seen: u64,
    reset_seen: u64,
    params_seen: u64,
    /// State reply decoded → torque computed, µs: this window and since the start.
    latency: Histogram,
    latency_total: Histogram,
    last_window: Percentiles,
    last_total: Percentiles,
}

impl ComposedIo {
    fn publish(&self, p: &Published) {
        self.shared.published.write(p);
        self.shared.published_ready.notify_one();
    }

    /// The cycle start: the e-stop and a new setpoint.
    fn begin(&mut self, start: Instant, control: &Control) {
        let setpoint = self
            .shared
            .setpoint
            .read_newer::<SetpointInput>(self.setpoint_seen);
        if let Some(v) = &setpoint {
            self.setpoint_seen = v.version;
        }
        let estop = control.estop_active.load(Ordering::Acquire);
        let now = self.clock.at(start);
        if let Some(p) =
            self.controller
                .begin_cycle(now, estop, setpoint.as_ref().map(|v| &v.value))
        {
            self.publish(&p);
        }
    }

    /// The State reply of this cycle, decoded at `arrived`, sampled by the drive at `sampled`.
    fn state(&mut self, sampled: Instant, arrived: Instant, s: &DriveSample) {
        let m = JointMeasurement {
            stamp: self.clock.at(sampled),
            angle: Vector3::from(s.position),
            rate: Vector3::from(s.velocity),
            effort: Some(Vector3::from(s.effort)),
        };
        let p = self.controller.state(self.clock.at(Instant::now()), &m);
        let us = arrived.elapsed().as_micros();
        let us = u32::try_from(us).unwrap_or(u32::MAX);
        self.latency.record(us);
        self.latency_total.record(us);
        self.publish(&p);
    }

    /// A cycle without a State reply (timeout, link down).
    fn no_state(&mut self, now: Instant) {
        if let Some(p) = self.controller.no_state(self.clock.at(now)) {
            self.publish(&p);
        }
    }

    /// The rare events: `~/reset`, parameter changes, the core's state for the diagnostics
    /// (`window`: once per second). Mailboxes are only tried, never waited for.
    fn housekeeping(&mut self, window: bool) {
        let requests = self.shared.reset_requests.load(Ordering::Acquire);
        if requests != self.reset_seen {
            if let Ok(mut answer) = self.shared.reset_answer.try_lock() {
                *answer = Some(ResetAnswer {
                    request: requests,
                    result: self.controller.reset(),
                });
                self.reset_seen = requests;
            }
        }
        let version = self.shared.params_version.load(Ordering::Acquire);
        if version != self.params_seen {
            if let Ok(params) = self.shared.params.try_lock() {
                if let Some(p) = params.as_ref() {
                    self.controller.set_params(p.clone());
                }
                self.params_seen = version;
            }
        }
        if window {
            self.last_window = self.latency.percentiles();
            self.last_total = self.latency_total.percentiles();
            self.latency.clear();
            if let Ok(mut snapshot) = self.shared.snapshot.try_lock() {
                match snapshot.as_mut() {
                    Some(core) => core.clone_from(self.controller.core()),
                    None => *snapshot = Some(self.controller.core().clone()),
                }
            }
        }
    }
}

impl<P: Port> CycleLoop<P> {
    pub fn new(config: BridgeConfig, shared: Arc<Shared>) -> Self {
        let now = Instant::now();
        CycleLoop {
            exchanger: Exchanger::new(config.rs485_address, config.timeout, config.turnaround),
            backoff: Backoff::new(config.reconnect_min, config.reconnect_max),
            session: DriveSession::new(config.session_config()),
            epoch: now,
            config,
            shared,
            port: None,
            next_connect: now,
            round_trip: Histogram::new(),
            period_hist: Histogram::new(),
            window_start: now,
            window_states: 0,
            last_cycle_start: None,
            last_report: now,
            last_path_check: now,
            overruns: 0,
            reconnects: 0,
            disconnects: 0,
            ever_connected: false,
            state_rate_hz: 0.0,
            last_round_trip: None,
            last_period: None,
            composed: None,
            stamps: NodeClock::start(),
            port_was_wanted: false,
            torque_generation_sent: 0,
            closed_on_demand: false,
        }
    }

    /// The clock the joint states are stamped with (the node's: wall, or /clock with
    /// `use_sim_time`).
    pub fn with_stamps(mut self, clock: NodeClock) -> Self {
        self.stamps = clock;
        self
    }

    /// The composed form: the controller runs in this loop.
    pub fn with_controller(mut self, parts: ComposedParts) -> Self {
        self.composed = Some(ComposedIo {
            controller: parts.controller,
            shared: parts.shared,
            clock: parts.clock,
            setpoint_seen: 0,
            reset_seen: 0,
            params_seen: 0,
            latency: Histogram::new(),
            latency_total: Histogram::new(),
            last_window: Percentiles::default(),
            last_total: Percentiles::default(),
        });
        self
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
            if let Some(c) = self.composed.as_mut() {
                c.begin(start, &self.shared.control);
            }
            let wanted = self.shared.control.port_wanted.load(Ordering::Acquire);
            if wanted && !self.port_was_wanted {
                // Opened on demand (lifecycle configure): at once, not after a backoff.
                self.next_connect = start;
                self.backoff.reset();
            }
            self.port_was_wanted = wanted;
            if !wanted && self.port.is_some() {
                self.close();
            }
            if self.port.is_none() {
                if wanted && start >= self.next_connect {
                    self.connect(&mut open);
                }
                if let Some(c) = self.composed.as_mut() {
                    c.no_state(start);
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

    /// `t` in seconds since the loop's epoch (negative before it).
    fn secs(&self, t: Instant) -> f64 {
        match t.checked_duration_since(self.epoch) {
            Some(d) => d.as_secs_f64(),
            None => -self.epoch.duration_since(t).as_secs_f64(),
        }
    }

    fn connect(&mut self, open: &mut impl FnMut(&BridgeConfig) -> Result<P, String>) {
        match open(&self.config) {
            Ok(port) => {
                self.port = Some(port);
                // An opening after the lifecycle closed the port is no reconnect.
                if self.ever_connected && !self.closed_on_demand {
                    self.reconnects += 1;
                }
                self.closed_on_demand = false;
                self.ever_connected = true;
                self.session.connected();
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
        self.session.disconnected();
        let delay = self.backoff.next_delay();
        self.next_connect = Instant::now() + delay;
        *lock(&self.shared.last_error) = format!(
            "{} lost: {why}; reconnecting in {:.2} s (the drive watchdog holds zero torque)",
            self.config.port.display(),
            delay.as_secs_f64()
        );
        self.publish_report(true);
    }

    /// The session's inputs from the shared flags and the command slot.
    fn inputs(&self, now: Instant) -> CycleInputs {
        let control = &self.shared.control;
        let command = match &self.composed {
            Some(c) => c.controller.command(self.secs(now)),
            None => {
                let slot = *lock(&self.shared.command);
                CommandInput {
                    torques: slot.torques,
                    received_at: slot.received.map(|t| self.secs(t)),
                    rejected: slot.rejected,
                }
            }
        };
        // The lifecycle's demand: no torque unless active, no enable unless activating or
        // active (the e-stop acts as ever, through `estop`).
        let command = if control.torque_allowed.load(Ordering::Acquire) {
            command
        } else {
            CommandInput {
                torques: [0.0; AXES],
                received_at: Some(self.secs(now)),
                rejected: false,
            }
        };
        CycleInputs {
            now: self.secs(now),
            enable_wanted: control.enable_requested.load(Ordering::Acquire)
                && control.lifecycle_enable.load(Ordering::Acquire),
            estop: control.estop(),
            reset_generation: control.reset_generation.load(Ordering::Acquire),
            command,
            torque_limit: control.torque_limit(),
        }
    }

    fn cycle(&mut self, start: Instant) {
        if let Some(last) = self.last_cycle_start {
            let us = start.duration_since(last).as_micros();
            self.period_hist
                .record(u32::try_from(us).unwrap_or(u32::MAX));
        }
        self.last_cycle_start = Some(start);
        if start.duration_since(self.last_path_check) >= PATH_CHECK_INTERVAL {
            self.last_path_check = start;
            if std::fs::metadata(&self.config.port).is_err() {
                self.disconnect("the port path vanished".into());
                return;
            }
        }
        // Read before the inputs: a withdrawal of torque after this read is not claimed.
        let generation = self
            .shared
            .control
            .torque_generation
            .load(Ordering::Acquire);
        let torque_free = !self.shared.control.torque_allowed.load(Ordering::Acquire);
        let inputs = self.inputs(start);
        let choice = self.session.choose(&inputs);
        if choice.stale_began {
            self.shared.event.notify_one();
        }
        let Some(port) = self.port.as_mut() else {
            return;
        };
        let sent = Instant::now();
        let result = self.exchanger.exchange(port, &choice.request);
        if torque_free
            && choice.commanded == [0.0; AXES]
            && !matches!(result, Err(ExchangeError::Link(_)))
        {
            self.torque_generation_sent = generation;
        }
        match result {
            Ok((reply, arrived)) => {
                let us = arrived.duration_since(sent).as_micros();
                self.round_trip
                    .record(u32::try_from(us).unwrap_or(u32::MAX));
                let outcome = self.session.reply(
                    self.secs(arrived),
                    &choice.request,
                    reply,
                    choice.commanded,
                );
                if let Some(s) = outcome.sample {
                    let sampled = self.sampled_at(arrived);
                    // The composed form's torque first: nothing but the core between the
                    // decoded reply and the next command.
                    if let Some(c) = self.composed.as_mut() {
                        c.state(sampled, arrived, &s);
                    }
                    *lock(&self.shared.state) = Some(StateSample {
                        stamp: self.stamps.system_time_at(sampled),
                        position: s.position,
                        velocity: s.velocity,
                        effort: s.effort,
                        status: s.status,
                        commanded: s.commanded,
                        cycle: s.cycle,
                    });
                    self.shared.state_ready.notify_one();
                    self.window_states += 1;
                }
                if outcome.enabled_changed {
                    self.shared.event.notify_one();
                }
            }
            Err(ExchangeError::Timeout) => {
                if self.session.timeout() {
                    self.shared.event.notify_one();
                }
                if let Some(c) = self.composed.as_mut() {
                    c.no_state(Instant::now());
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
    fn sampled_at(&self, arrived: Instant) -> Instant {
        let sampled = self.exchanger.last_written().map(|(written, n)| {
            let wire = wire_time_s(n, self.config.baud_rate, self.config.parity.bits_per_byte());
            written + Duration::from_secs_f64(wire.clamp(0.0, 1.0))
        });
        sampled.filter(|s| *s <= arrived).unwrap_or(arrived)
    }

    fn housekeeping(&mut self, now: Instant) {
        let window = now.duration_since(self.window_start);
        if let Some(c) = self.composed.as_mut() {
            c.housekeeping(window >= Duration::from_secs(1));
        }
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
        let k = self.session.counters();
        {
            let mut r = lock(&self.shared.report);
            r.connected = self.port.is_some();
            r.configured = self.port.is_some() && k.configured();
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
            r.nacks = k.nacks;
            r.last_nack = k.last_nack;
            r.cycles = k.cycles;
            r.overruns = self.overruns;
            r.late_commands = k.late_commands;
            r.saturated_cycles = k.saturated_cycles;
            r.stale_episodes = k.stale_episodes;
            r.stale_lost_episodes = k.stale_lost_episodes;
            r.stale_now = k.stale_now;
            r.drive_status = k.drive_status.map(|s| s.bits());
            r.estop_reaction_cycles = k.estop_reaction_cycles;
            r.state_rate_hz = self.state_rate_hz;
            r.torque_generation_sent = self.torque_generation_sent;
            if let Some(p) = self.last_round_trip {
                r.round_trip = p;
            }
            if let Some(p) = self.last_period {
                r.period = p;
            }
            if let Some(c) = &self.composed {
                r.control_latency = c.last_window;
                r.control_latency_total = c.last_total;
            }
        }
        if notify {
            self.shared.event.notify_one();
        }
    }

    /// Zero torque and disable the drive (best effort), so that neither closing the port
    /// nor stopping the bridge waits for the drive watchdog.
    fn zero_and_disable(&mut self) {
        // A drive known to be disabled refuses SetTorques (a Nack): only Disable then.
        let disabled = self
            .session
            .counters()
            .drive_status
            .is_some_and(|s| !s.contains(dct0040_protocol::StatusBits::ENABLED));
        if let Some(port) = self.port.as_mut() {
            if !disabled {
                let _ = self.exchanger.exchange(
                    port,
                    &Request::SetTorques {
                        torques_nm: [0.0; AXES],
                    },
                );
            }
            let _ = self.exchanger.exchange(port, &Request::Disable);
        }
    }

    /// The lifecycle closes the port (cleanup, shutdown): zero torque, disable, close.
    fn close(&mut self) {
        self.zero_and_disable();
        self.torque_generation_sent = self
            .shared
            .control
            .torque_generation
            .load(Ordering::Acquire);
        self.port = None;
        self.closed_on_demand = true;
        self.session.disconnected();
        *lock(&self.shared.last_error) = String::new();
        self.publish_report(true);
    }

    /// On exit: zero torque and disable the drive.
    fn shutdown(&mut self) {
        self.zero_and_disable();
        self.publish_report(true);
    }
}

#[cfg(test)]
mod tests {
    use super::set_affinity;

    /// The CPUs the calling thread may run on.
    fn allowed() -> Vec<usize> {
        // SAFETY: cpu_set_t is plain data; sched_getaffinity fills it for the calling thread.
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        let rc =
            unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) };
        assert_eq!(rc, 0);
        // SAFETY: cpu < the bit count of cpu_set_t.
        (0..1024)
            .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
            .collect()
    }

    #[test]
    fn cpu_affinity_pins_the_thread_and_a_cpu_the_host_lacks_is_a_warning() {
        std::thread::spawn(|| {
            let before = allowed();
            assert_eq!(set_affinity(&[]), None);
            assert_eq!(allowed(), before);
            let cpu = before[0];
            assert_eq!(set_affinity(&[cpu]), None);
            assert_eq!(allowed(), [cpu]);
            let warning = set_affinity(&[1023]).expect("no such CPU: refused");
            assert!(
                warning.contains("cpu_affinity [1023]: refused"),
                "{warning}"
            );
            assert_eq!(allowed(), [cpu]);
        })
        .join()
        .unwrap();
    }
}
