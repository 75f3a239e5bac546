//! The bridge's per-cycle drive logic as a pure core: which request goes out in a control
//! cycle, what a reply does to the drive session, and the joint-state sample it yields.
//!
//! No I/O, no clock, no locks, no atomics, no heap: times are `f64` seconds on any
//! monotonic base, passed in by the caller; the only dependency is the protocol codec
//! (`nodes/dct0040-protocol/PROTOCOL.md`). The serial thread (`cycle.rs`) wraps it with the
//! port, the pacing and the shared slots; a lock-step simulator can drive it directly.
//!
//! Per cycle ([`DriveSession::choose`]):
//! - after every (re)connect, or a resync after [`SessionConfig::resync_after_timeouts`]
//!   consecutive timeouts: `ConfigureWatchdog` → `ClearFaults` → `Enable` (if wanted); a
//!   new reset generation (`~/enable` true) repeats `ClearFaults` → `Enable`;
//! - e-stop or disable wanted while the drive is (or may be) enabled: `Disable` (counted
//!   while the e-stop is active), then `ReadState`;
//! - enable wanted, drive disabled by a recoverable cause (its command watchdog, PROTOCOL.md
//!   §3 "ConfigureWatchdog", or no fault at all): `ClearFaults` then `Enable`, at most every
//!   [`SessionConfig::recovery_interval_s`]; any other latched fault, also one whose live
//!   status bit has gone (a released e-stop input), waits for a new reset generation
//!   ([`auto_recoverable`]);
//! - drive enabled or not known yet: `SetTorques` with the fresh, saturated command, or
//!   zero torque when it is stale, rejected or absent; its `State` reply is the joint state;
//! - otherwise `ReadState`.
//!
//! Which of these states are reported as faults (ERROR) and which as the ordinary start-up
//! or end (INFO) is in [`report`]: the drive coming up within a start-up grace, and effort
//! commands that stop after an all-zero torque (the controller's safe stop).
//!
//! The bridge as a managed node (configure, activate, deactivate, cleanup) is in
//! [`lifecycle`]: which transitions exist and what each asks of the drive.
//!
//! The composed form's controller (the controller core inside the bridge's cycle: State
//! reply in, next `SetTorques` out) is in [`composed`], shared by the bridge's serial thread
//! and the lock-step simulation.

pub mod composed;
pub mod config;
pub mod lifecycle;
pub mod report;

use dct0040_protocol::{NackCode, Reply, Request, StatusBits, AXES};
use std::f64::consts::TAU;

/// Default minimum time between two automatic re-enable attempts, s.
pub const RECOVERY_INTERVAL_S: f64 = 0.2;
/// Default number of consecutive timeouts after which the drive is set up again when it
/// answers (it may have been power-cycled, or its watchdog tripped while the line was dead).
pub const RESYNC_AFTER_TIMEOUTS: u32 = 10;

/// Status bits of faults the bridge must not clear by itself (PROTOCOL.md §4).
pub const HARD_FAULTS: StatusBits = StatusBits(
    StatusBits::OVER_CURRENT.bits()
        | StatusBits::ESTOP.bits()
        | StatusBits::OVER_TEMPERATURE.bits()
        | StatusBits::UNDER_VOLTAGE.bits()
        | StatusBits::OVER_VOLTAGE.bits()
        | StatusBits::ENCODER_ERROR.bits(),
);

/// Whether a disabled drive with this status may be cleared and re-enabled without an
/// operator: no hard-fault bit, and any latched `FAULT` comes with `WATCHDOG_TRIPPED`.
/// A `FAULT` alone is a latched fault whose live bit has gone (PROTOCOL.md §4: `ESTOP` is
/// live; a released e-stop input, a power stage that cooled down): it waits for `~/enable`
/// like the fault itself.
pub fn auto_recoverable(status: StatusBits) -> bool {
    !status.intersects(HARD_FAULTS)
        && (!status.contains(StatusBits::FAULT) || status.contains(StatusBits::WATCHDOG_TRIPPED))
}

/// The fixed settings of a session.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SessionConfig {
    /// Drive command-watchdog timeout sent by `ConfigureWatchdog`, µs (100 ..= 1 000 000).
    pub drive_watchdog_us: u32,
    /// Commands older than this many control periods are replaced by zero torque.
    pub command_timeout_cycles: u32,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Encoder counts per screw revolution.
    pub counts_per_revolution: u32,
    /// Minimum time between two automatic re-enable attempts, s.
    pub recovery_interval_s: f64,
    /// Consecutive timeouts after which the drive is set up again (at least 1).
    pub resync_after_timeouts: u32,
}

impl SessionConfig {
    /// How old a command may become before it is replaced by zero torque, s.
    pub fn staleness_limit_s(&self) -> f64 {
        staleness_limit_s(self.command_timeout_cycles, self.rate_hz)
    }
}

/// The latest effort command, as the caller holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandInput {
    /// Torques, N·m (validated: finite).
    pub torques: [f64; AXES],
    /// When it arrived, s on the session's time base; `None` before the first command.
    pub received_at: Option<f64>,
    /// The last command was refused (wrong length, NaN, ∞): zero torque.
    pub rejected: bool,
}

impl Default for CommandInput {
    fn default() -> Self {
        CommandInput {
            torques: [0.0; AXES],
            received_at: None,
            rejected: false,
        }
    }
}

/// What the session needs to know at the start of a cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleInputs {
    /// Cycle start, s (monotonic).
    pub now: f64,
    /// The operator wants the drive enabled (`auto_enable`, `~/enable`).
    pub enable_wanted: bool,
    /// An e-stop is active or latched: forces `Disable` whatever `enable_wanted` says.
    pub estop: bool,
    /// Bumped by every `~/enable` true: clear faults and enable again. Starts at 0.
    pub reset_generation: u64,
    /// The latest effort command.
    pub command: CommandInput,
    /// Per-axis torque saturation, N·m.
    pub torque_limit: f64,
}

/// The request of a cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    /// What to send.
    pub request: Request,
    /// The torques it commands, N·m (zero unless `SetTorques`).
    pub commanded: [f64; AXES],
    /// This cycle's command went stale after having been fresh (worth a diagnostics event).
    pub stale_began: bool,
}

impl Choice {
    fn without_torque(request: Request) -> Choice {
        Choice {
            request,
            commanded: [0.0; AXES],
            stale_began: false,
        }
    }
}

/// One joint-state sample from a `State` reply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveSample {
    /// When the reply arrived, s (the `now` given to [`DriveSession::reply`]).
    pub arrived: f64,
    /// Screw angles θ_i, rad, with the 32-bit counter wrap undone.
    pub position: [f64; AXES],
    /// Screw angular velocities, rad/s.
    pub velocity: [f64; AXES],
    /// Measured torques, N·m.
    pub effort: [f64; AXES],
    /// Drive status bits.
    pub status: u16,
    /// Torques sent in this cycle, N·m.
    pub commanded: [f64; AXES],
    /// Number of the cycle (1 for the first [`DriveSession::choose`]).
    pub cycle: u64,
}

/// What a reply did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplyOutcome {
    /// The joint-state sample, for a `State` reply.
    pub sample: Option<DriveSample>,
    /// Whether the drive's known enabled state changed (worth a diagnostics event).
    pub enabled_changed: bool,
}

/// Where the set-up sequence stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetupStep {
    ConfigureWatchdog,
    ClearFaults,
    Enable,
    Running,
}

/// Counters and state of a session, for the link report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SessionCounters {
    /// Cycles chosen.
    pub cycles: u64,
    /// Cycles that sent an older torque because the command answering the state two cycles
    /// back had not arrived.
    pub late_commands: u64,
    /// Cycles whose torque was saturated.
    pub saturated_cycles: u64,
    /// Fresh → stale transitions of the command.
    pub stale_episodes: u64,
    /// Those of them whose last command asked for torque ([`report::CommandEnd::Lost`]).
    pub stale_lost_episodes: u64,
    /// The last `SetTorques` cycle used a stale command.
    pub stale_now: bool,
    pub nacks: u64,
    /// Last Nack (command, code).
    pub last_nack: Option<(u8, u8)>,
    /// Cycles that sent `Disable` while the e-stop was active.
    pub estop_reaction_cycles: u64,
    /// Last known drive status (`None`: unknown, e.g. not answered since the (re)connect).
    pub drive_status: Option<StatusBits>,
    pub step: SetupStep,
    pub consecutive_timeouts: u32,
}

impl SessionCounters {
    /// The watchdog is configured (set-up past `ConfigureWatchdog`).
    pub fn configured(&self) -> bool {
        self.step != SetupStep::ConfigureWatchdog
    }
}

/// The drive session: set-up, safety and counters of one bridge ↔ drive link.
#[derive(Debug, Clone)]
pub struct DriveSession {
    config: SessionConfig,
    step: SetupStep,
    drive_status: Option<StatusBits>,
    reset_generation: u64,
    last_recovery: Option<f64>,
    unwrap: [Unwrapper; AXES],
    consecutive_timeouts: u32,
    stale: StaleTracker,
    cycles: u64,
    /// The last two State replies: (cycle, arrival).
    state_replies: [Option<(u64, f64)>; 2],
    late_commands: u64,
    saturated_cycles: u64,
    nacks: u64,
    last_nack: Option<(u8, u8)>,
    estop_reaction_cycles: u64,
}

fn is_enabled(status: Option<StatusBits>) -> Option<bool> {
    status.map(|s| s.contains(StatusBits::ENABLED))
}

impl DriveSession {
    /// A session before the first connect (set-up pending, drive status unknown).
    pub fn new(config: SessionConfig) -> Self {
        DriveSession {
            config,
            step: SetupStep::ConfigureWatchdog,
            drive_status: None,
            reset_generation: 0,
            last_recovery: None,
            unwrap: [Unwrapper::default(); AXES],
            consecutive_timeouts: 0,
            stale: StaleTracker::default(),
            cycles: 0,
            state_replies: [None; 2],
            late_commands: 0,
            saturated_cycles: 0,
            nacks: 0,
            last_nack: None,
            estop_reaction_cycles: 0,
        }
    }

    /// The settings.
    pub fn config(&self) -> &SessionConfig {
        &self.config
    }

    /// After a (re)connect: set the drive up again; it may have been power-cycled, so the
    /// encoder history is forgotten.
    pub fn connected(&mut self) {
        self.step = SetupStep::ConfigureWatchdog;
        self.drive_status = None;
        self.consecutive_timeouts = 0;
        self.unwrap.iter_mut().for_each(Unwrapper::reset);
    }

    /// The link is gone: the drive status is unknown.
    pub fn disconnected(&mut self) {
        self.drive_status = None;
    }

    /// The request of this cycle (counts the cycle).
    pub fn choose(&mut self, inputs: &CycleInputs) -> Choice {
        self.cycles += 1;
        let want = inputs.enable_wanted && !inputs.estop;
        if inputs.reset_generation != self.reset_generation && self.step == SetupStep::Running {
            self.reset_generation = inputs.reset_generation;
            self.step = SetupStep::ClearFaults;
        }
        match self.step {
            SetupStep::ConfigureWatchdog => {
                return Choice::without_torque(Request::ConfigureWatchdog {
                    timeout_us: self.config.drive_watchdog_us,
                })
            }
            SetupStep::ClearFaults => return Choice::without_torque(Request::ClearFaults),
            SetupStep::Enable if want => return Choice::without_torque(Request::Enable),
            SetupStep::Enable => self.step = SetupStep::Running,
            SetupStep::Running => {}
        }
        let enabled = is_enabled(self.drive_status);
        if !want {
            if enabled == Some(false) {
                return Choice::without_torque(Request::ReadState);
            }
            if inputs.estop {
                self.estop_reaction_cycles += 1;
            }
            return Choice::without_torque(Request::Disable);
        }
        if enabled == Some(false) {
            return Choice::without_torque(self.recovery(inputs.now));
        }
        // Enabled (or not known yet): command every cycle, which also feeds the watchdog.
        self.set_torques(inputs)
    }

    /// The disabled drive while enable is wanted: clear and enable if it may be, else read.
    fn recovery(&mut self, now: f64) -> Request {
        let status = self.drive_status.unwrap_or(StatusBits::EMPTY);
        let due = self
            .last_recovery
            .is_none_or(|t| now - t >= self.config.recovery_interval_s);
        if !(auto_recoverable(status) && due) {
            return Request::ReadState;
        }
        self.last_recovery = Some(now);
        if status.intersects(StatusBits::FAULT | StatusBits::WATCHDOG_TRIPPED) {
            self.step = SetupStep::Enable;
            return Request::ClearFaults;
        }
        Request::Enable
    }

    fn set_torques(&mut self, inputs: &CycleInputs) -> Choice {
        let command = inputs.command;
        let two_back = self.cycles.checked_sub(2).and_then(|cycle| {
            self.state_replies
                .iter()
                .flatten()
                .find(|(n, _)| *n == cycle)
                .map(|(_, at)| *at)
        });
        if command_late(two_back, command.received_at) {
            self.late_commands += 1;
        }
        let age = command.received_at.map(|t| {
            let age = inputs.now - t;
            if age < 0.0 {
                0.0
            } else {
                age
            }
        });
        let (used, clamped) = command_use(
            command.torques,
            command.rejected,
            age,
            self.config.staleness_limit_s(),
            inputs.torque_limit,
        );
        let end = report::CommandEnd::of(command.torques, command.rejected);
        let stale_began = self.stale.update(&used, end);
        if clamped {
            self.saturated_cycles += 1;
        }
        let torques = used.torques();
        Choice {
            request: Request::SetTorques {
                torques_nm: torques.map(|t| t as f32),
            },
            commanded: torques,
            stale_began,
        }
    }

    /// The reply to `request` (this cycle's choice, with its `commanded` torques) arrived at
    /// `now`. A `State` gives a sample; Acks and Nacks advance the set-up sequence.
    pub fn reply(
        &mut self,
        now: f64,
        request: &Request,
        reply: Reply,
        commanded: [f64; AXES],
    ) -> ReplyOutcome {
        if self.consecutive_timeouts >= self.config.resync_after_timeouts.max(1) {
            self.step = SetupStep::ConfigureWatchdog;
        }
        self.consecutive_timeouts = 0;
        let before = is_enabled(self.drive_status);
        if let Some(status) = reply.status() {
            self.drive_status = Some(status);
        }
        let mut sample = None;
        match reply {
            Reply::State(state) => {
                let cpr = self.config.counts_per_revolution;
                let mut s = DriveSample {
                    arrived: now,
                    position: [0.0; AXES],
                    velocity: [0.0; AXES],
                    effort: [0.0; AXES],
                    status: state.status.bits(),
                    commanded,
                    cycle: self.cycles,
                };
                for (i, (axis, u)) in state.axes.iter().zip(&mut self.unwrap).enumerate() {
                    if let (Some(p), Some(v), Some(e)) = (
                        s.position.get_mut(i),
                        s.velocity.get_mut(i),
                        s.effort.get_mut(i),
                    ) {
                        *p = counts_to_rad(u.update(axis.position_counts), cpr);
                        *v = f64::from(axis.velocity_rad_s);
                        *e = f64::from(axis.torque_nm);
                    }
                }
                self.state_replies = [Some((self.cycles, now)), self.state_replies[0]];
                sample = Some(s);
            }
            Reply::Ack { .. } => {
                self.step = match (self.step, request) {
                    (SetupStep::ConfigureWatchdog, Request::ConfigureWatchdog { .. }) => {
                        SetupStep::ClearFaults
                    }
                    (SetupStep::ClearFaults, Request::ClearFaults) => SetupStep::Enable,
                    (SetupStep::Enable, Request::Enable) => SetupStep::Running,
                    (s, _) => s,
                };
            }
            Reply::Nack { command, code, .. } => {
                self.nacks += 1;
                self.last_nack = Some((command, code.0));
                self.step = match (self.step, request) {
                    // Refused clear (e-stop input, persisting fault): go on; the status and
                    // the Nack show why, and Enable will be refused too.
                    (SetupStep::ClearFaults, Request::ClearFaults) => SetupStep::Enable,
                    (SetupStep::Enable, Request::Enable) => SetupStep::Running,
                    // A watchdog timeout the drive refuses: it keeps its own; go on.
                    (SetupStep::ConfigureWatchdog, Request::ConfigureWatchdog { .. })
                        if code == NackCode::INVALID_ARGUMENT =>
                    {
                        SetupStep::ClearFaults
                    }
                    (s, _) => s,
                };
            }
            Reply::FaultReport(_) => {}
        }
        ReplyOutcome {
            sample,
            enabled_changed: before != is_enabled(self.drive_status),
        }
    }

    /// This cycle's request got no reply. Returns true when the timeouts reach the resync
    /// threshold: the drive status becomes unknown (worth a diagnostics event), and the
    /// next reply restarts the set-up.
    pub fn timeout(&mut self) -> bool {
        self.consecutive_timeouts = self.consecutive_timeouts.saturating_add(1);
        let lost = self.consecutive_timeouts == self.config.resync_after_timeouts.max(1);
        if lost {
            self.drive_status = None;
        }
        lost
    }

    /// Counters and state for the link report.
    pub fn counters(&self) -> SessionCounters {
        SessionCounters {
            cycles: self.cycles,
            late_commands: self.late_commands,
            saturated_cycles: self.saturated_cycles,
            stale_episodes: self.stale.episodes,
            stale_lost_episodes: self.stale.lost_episodes,
            stale_now: self.stale.is_stale(),
            nacks: self.nacks,
            last_nack: self.last_nack,
            estop_reaction_cycles: self.estop_reaction_cycles,
            drive_status: self.drive_status,
            step: self.step,
            consecutive_timeouts: self.consecutive_timeouts,
        }
    }
}

/// Clamps each torque to ±`limit` (N·m). Returns the clamped torques and whether any was
/// clamped. A non-finite or negative limit gives zero torque.
pub fn saturate(torques: [f64; AXES], limit: f64) -> ([f64; AXES], bool) {
    if !(limit.is_finite() && limit >= 0.0) {
        return ([0.0; AXES], true);
    }
    let mut out = [0.0; AXES];
    let mut clamped = false;
    for (o, t) in out.iter_mut().zip(torques) {
        let c = if t.is_finite() {
            t.clamp(-limit, limit)
        } else {
            0.0
        };
        clamped |= c != t;
        *o = c;
    }
    (out, clamped)
}

/// How old a command may become before it is replaced by zero torque: `timeout_cycles`
/// control periods, s (0 for a rate that is not positive and finite).
pub fn staleness_limit_s(timeout_cycles: u32, rate_hz: f64) -> f64 {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return 0.0;
    }
    f64::from(timeout_cycles) / rate_hz
}

/// What the session does with the latest command in one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CommandUse {
    /// No command has arrived since start-up: zero torque.
    NoneYet,
    /// Fresh and valid: apply these (already saturated) torques.
    Apply([f64; AXES]),
    /// Older than the limit: zero torque.
    Stale,
    /// The last command was rejected (bad length / not finite): zero torque.
    Rejected,
}

impl CommandUse {
    /// Torques to send to the drive.
    pub fn torques(&self) -> [f64; AXES] {
        match self {
            CommandUse::Apply(t) => *t,
            _ => [0.0; AXES],
        }
    }
}

/// Decides the use of the latest command given its age, s (`None` if none ever arrived),
/// and whether its torques were clamped. An age above `limit_s` (or NaN) is stale.
pub fn command_use(
    torques: [f64; AXES],
    rejected: bool,
    age_s: Option<f64>,
    limit_s: f64,
    torque_limit: f64,
) -> (CommandUse, bool) {
    match age_s {
        None => (CommandUse::NoneYet, false),
        Some(a) if a.is_nan() || a > limit_s => (CommandUse::Stale, false),
        Some(_) if rejected => (CommandUse::Rejected, false),
        Some(_) => {
            let (t, clamped) = saturate(torques, torque_limit);
            (CommandUse::Apply(t), clamped)
        }
    }
}

/// Tracks fresh → stale transitions (episodes) for the diagnostics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StaleTracker {
    stale: bool,
    /// Number of times commands went stale after having been fresh.
    pub episodes: u64,
    /// Those of them that ended on a command asking for torque (a lost controller).
    pub lost_episodes: u64,
}

impl StaleTracker {
    /// Feeds the use of this cycle and how the latest command would end the stream
    /// ([`report::CommandEnd::of`]); returns true on a fresh → stale transition.
    pub fn update(&mut self, used: &CommandUse, end: report::CommandEnd) -> bool {
        let stale = matches!(used, CommandUse::Stale);
        let onset = stale && !self.stale;
        if onset {
            self.episodes += 1;
            if end == report::CommandEnd::Lost {
                self.lost_episodes += 1;
            }
        }
        self.stale = stale;
        onset
    }

    /// Whether the last cycle used a stale command.
    pub fn is_stale(&self) -> bool {
        self.stale
    }
}

/// Whether the torque about to be sent is late: the controller's answer to the state read
/// two cycles ago (`state_two_back`, its arrival; the newest state it can have answered in
/// time, since the state of the previous cycle arrives only a wire time before this cycle
/// starts) has not arrived, so an older torque goes out again. `command_received` is the
/// arrival of the latest command; before the first command nothing is late. Commands do not
/// say which state they answer, so arrival order stands for it: exact while the controller
/// answers within about one period (a command arriving after state n−2 can otherwise still
/// answer state n−3).
pub fn command_late(state_two_back: Option<f64>, command_received: Option<f64>) -> bool {
    match (state_two_back, command_received) {
        (Some(state), Some(command)) => command <= state,
        _ => false,
    }
}

/// Screw angle θ = 2π·counts / counts_per_rev (rad) of an (unwrapped) encoder count.
pub fn counts_to_rad(counts: i64, counts_per_rev: u32) -> f64 {
    if counts_per_rev == 0 {
        return 0.0;
    }
    counts as f64 * TAU / f64::from(counts_per_rev)
}

/// Encoder count nearest to a screw angle (rad).
pub fn rad_to_counts(angle: f64, counts_per_rev: u32) -> i64 {
    (angle / TAU * f64::from(counts_per_rev)).round() as i64
}

/// Undoes the wrap of the drive's i32 position counter (PROTOCOL.md §3 "State"): each new
/// raw reading is taken as the previous one plus the shortest wrapping difference.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Unwrapper {
    last_raw: Option<i32>,
    total: i64,
}

impl Unwrapper {
    /// The unwrapped count of a raw reading.
    pub fn update(&mut self, raw: i32) -> i64 {
        match self.last_raw {
            None => self.total = i64::from(raw),
            Some(last) => self.total += i64::from(raw.wrapping_sub(last)),
        }
        self.last_raw = Some(raw);
        self.total
    }

    /// Forgets the history (after a reconnect the drive may have been power-cycled).
    pub fn reset(&mut self) {
        *self = Unwrapper::default();
    }
}

/// Why an effort command was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rejection {
    /// `data` did not hold exactly three torques.
    WrongLength(usize),
    /// A torque was NaN or infinite.
    NonFinite { axis: usize },
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::WrongLength(n) => write!(f, "expected 3 torques, got {n}"),
            Rejection::NonFinite { axis } => write!(f, "torque of axis {axis} is not finite"),
        }
    }
}

/// Checks an effort command (`std_msgs/Float64MultiArray.data`): exactly three finite
/// torques in N·m.
pub fn validate_command(data: &[f64]) -> Result<[f64; AXES], Rejection> {
    let torques: [f64; AXES] = data
        .try_into()
        .map_err(|_| Rejection::WrongLength(data.len()))?;
    match torques.iter().position(|t| !t.is_finite()) {
        Some(axis) => Err(Rejection::NonFinite { axis }),
        None => Ok(torques),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_is_per_axis() {
        assert_eq!(saturate([0.1, -0.2, 0.3], 0.5), ([0.1, -0.2, 0.3], false));
        assert_eq!(saturate([0.7, -0.9, 0.5], 0.5), ([0.5, -0.5, 0.5], true));
        assert_eq!(saturate([0.7, 0.0, 0.0], 0.0), ([0.0, 0.0, 0.0], true));
        assert_eq!(saturate([0.1, 0.0, 0.0], f64::NAN).0, [0.0; 3]);
        assert_eq!(saturate([0.1, 0.0, 0.0], -1.0).0, [0.0; 3]);
    }

    #[test]
    fn staleness_is_counted_in_cycles() {
        let limit = staleness_limit_s(3, 1000.0);
        assert_eq!(limit, 0.003);
        let t = [0.2, 0.0, -0.9];
        assert_eq!(
            command_use(t, false, None, limit, 0.5).0,
            CommandUse::NoneYet
        );
        assert_eq!(
            command_use(t, false, Some(0.001), limit, 0.5),
            (CommandUse::Apply([0.2, 0.0, -0.5]), true)
        );
        assert_eq!(
            command_use(t, false, Some(0.003), limit, 0.5).0,
            CommandUse::Apply([0.2, 0.0, -0.5])
        );
        assert_eq!(
            command_use(t, false, Some(0.003_001), limit, 0.5).0,
            CommandUse::Stale
        );
        assert_eq!(
            command_use(t, false, Some(f64::NAN), limit, 0.5).0,
            CommandUse::Stale
        );
        assert_eq!(
            command_use(t, true, Some(0.001), limit, 0.5).0,
            CommandUse::Rejected
        );
        assert_eq!(CommandUse::Stale.torques(), [0.0; 3]);
        assert_eq!(CommandUse::Rejected.torques(), [0.0; 3]);
        assert_eq!(staleness_limit_s(3, 0.0), 0.0);
    }

    #[test]
    fn stale_episodes_recover_by_themselves() {
        use report::CommandEnd::{Ended, Lost};
        let mut tr = StaleTracker::default();
        assert!(!tr.update(&CommandUse::NoneYet, Ended));
        assert!(!tr.update(&CommandUse::Apply([0.0; 3]), Ended));
        assert!(tr.update(&CommandUse::Stale, Ended));
        assert!(!tr.update(&CommandUse::Stale, Ended));
        assert!(tr.is_stale());
        assert!(!tr.update(&CommandUse::Apply([0.0; 3]), Lost));
        assert!(!tr.is_stale());
        assert!(tr.update(&CommandUse::Stale, Lost));
        // Only the onset's end counts: staying stale adds nothing.
        assert!(!tr.update(&CommandUse::Stale, Lost));
        assert_eq!((tr.episodes, tr.lost_episodes), (2, 1));
    }

    #[test]
    fn a_command_older_than_the_state_two_cycles_back_is_late() {
        assert!(!command_late(None, Some(0.001)));
        assert!(!command_late(Some(0.001), None));
        assert!(!command_late(Some(0.001), Some(0.002)));
        assert!(command_late(Some(0.002), Some(0.001)));
        assert!(command_late(Some(0.002), Some(0.002)));
    }

    #[test]
    fn counts_and_angles_round_trip() {
        assert_eq!(counts_to_rad(16_384, 16_384), TAU);
        assert!((counts_to_rad(-4096, 16_384) + TAU / 4.0).abs() < 1e-15);
        for angle in [-3.0, -0.001, 0.0, 0.5, 12.0] {
            let c = rad_to_counts(angle, 16_384);
            assert!((counts_to_rad(c, 16_384) - angle).abs() <= TAU / 16_384.0 / 2.0 + 1e-12);
        }
        assert_eq!(counts_to_rad(5, 0), 0.0);
    }

    #[test]
    fn the_counter_wrap_is_undone() {
        let mut u = Unwrapper::default();
        assert_eq!(u.update(i32::MAX - 1), i64::from(i32::MAX) - 1);
        assert_eq!(u.update(i32::MIN), i64::from(i32::MAX) + 1);
        assert_eq!(u.update(i32::MIN + 10), i64::from(i32::MAX) + 11);
        assert_eq!(u.update(i32::MAX), i64::from(i32::MAX));
        u.reset();
        assert_eq!(u.update(-5), -5);
    }

    // ---- The session's rules, driven with the protocol's own reply types ----

    use dct0040_protocol::{AxisState, DriveState};

    const CONFIG: SessionConfig = SessionConfig {
        drive_watchdog_us: 5_000,
        command_timeout_cycles: 3,
        rate_hz: 1000.0,
        counts_per_revolution: 16_384,
        recovery_interval_s: 0.2,
        resync_after_timeouts: 10,
    };
    const ON: StatusBits = StatusBits::ENABLED;
    const OFF: StatusBits = StatusBits::EMPTY;
    const PERIOD: f64 = 1e-3;
    const CPR: f64 = 16_384.0;

    fn at(now: f64) -> CycleInputs {
        CycleInputs {
            now,
            enable_wanted: true,
            estop: false,
            reset_generation: 0,
            command: CommandInput::default(),
            torque_limit: 0.5,
        }
    }

    fn ack(request: &Request, status: StatusBits) -> Reply {
        Reply::Ack {
            command: request.command(),
            status,
        }
    }

    fn nack(request: &Request, code: NackCode, status: StatusBits) -> Reply {
        Reply::Nack {
            command: request.command().as_u8(),
            code,
            status,
        }
    }

    fn state(status: StatusBits, counts: [i32; 3]) -> Reply {
        let mut axes = [AxisState::default(); AXES];
        for (a, c) in axes.iter_mut().zip(counts) {
            a.position_counts = c;
        }
        Reply::State(DriveState {
            status,
            timestamp_us: 0,
            axes,
        })
    }

    /// One cycle: choose with `inputs`, answer the request with `answer` 0.7 ms later.
    fn cycle(
        s: &mut DriveSession,
        inputs: &CycleInputs,
        answer: impl FnOnce(&Request) -> Reply,
    ) -> (Choice, ReplyOutcome) {
        let c = s.choose(inputs);
        let r = answer(&c.request);
        let o = s.reply(inputs.now + 0.7 * PERIOD, &c.request, r, c.commanded);
        (c, o)
    }

    /// A session after a connect and an accepted set-up: the drive is enabled and the next
    /// cycle starts at the returned time.
    fn running() -> (DriveSession, f64) {
        let mut s = DriveSession::new(CONFIG);
        s.connected();
        let mut t = 0.0;
        for status in [OFF, OFF, ON] {
            cycle(&mut s, &at(t), |r| ack(r, status));
            t += PERIOD;
        }
        assert_eq!(s.counters().step, SetupStep::Running);
        (s, t)
    }

    /// An enabled drive answering SetTorques with a State.
    fn enabled_drive(r: &Request) -> Reply {
        match r {
            Request::SetTorques { .. } | Request::ReadState => state(ON, [0; 3]),
            _ => ack(r, ON),
        }
    }

    #[test]
    fn after_a_connect_the_watchdog_is_configured_faults_cleared_and_the_drive_enabled() {
        let mut s = DriveSession::new(CONFIG);
        s.connected();
        assert!(!s.counters().configured());
        let mut sent = [Request::Heartbeat; 4];
        for (i, slot) in sent.iter_mut().enumerate() {
            let status = if i >= 2 { ON } else { OFF };
            let (c, _) = cycle(&mut s, &at(i as f64 * PERIOD), |r| match r {
                Request::SetTorques { .. } => state(status, [0; 3]),
                _ => ack(r, status),
            });
            *slot = c.request;
        }
        assert_eq!(
            sent,
            [
                Request::ConfigureWatchdog { timeout_us: 5_000 },
                Request::ClearFaults,
                Request::Enable,
                // No command yet: zero torque, which feeds the drive watchdog.
                Request::SetTorques {
                    torques_nm: [0.0; 3]
                },
            ]
        );
        assert!(s.counters().configured());
        assert_eq!(s.counters().cycles, 4);
    }

    #[test]
    fn without_enable_wanted_the_set_up_stops_before_enable_and_reads_state() {
        let mut s = DriveSession::new(CONFIG);
        s.connected();
        let mut sent = [Request::Heartbeat; 4];
        for (i, slot) in sent.iter_mut().enumerate() {
            let inputs = CycleInputs {
                enable_wanted: false,
                ..at(i as f64 * PERIOD)
            };
            let (c, _) = cycle(&mut s, &inputs, |r| match r {
                Request::ReadState => state(OFF, [0; 3]),
                _ => ack(r, OFF),
            });
            *slot = c.request;
        }
        assert_eq!(
            sent,
            [
                Request::ConfigureWatchdog { timeout_us: 5_000 },
                Request::ClearFaults,
                Request::ReadState,
                Request::ReadState,
            ]
        );
        assert_eq!(s.counters().estop_reaction_cycles, 0);
    }

    #[test]
    fn a_refused_clear_and_enable_end_the_set_up_and_are_counted() {
        let mut s = DriveSession::new(CONFIG);
        s.connected();
        let estop = StatusBits::ESTOP | StatusBits::FAULT;
        let mut sent = [Request::Heartbeat; 4];
        for (i, slot) in sent.iter_mut().enumerate() {
            let (c, _) = cycle(&mut s, &at(i as f64 * PERIOD), |r| match r {
                Request::ConfigureWatchdog { .. } => ack(r, estop),
                Request::ReadState => state(estop, [0; 3]),
                _ => nack(r, NackCode::ESTOP_ACTIVE, estop),
            });
            *slot = c.request;
        }
        // The e-stop input is a hard fault: the session waits, reading the state.
        assert_eq!(
            sent,
            [
                Request::ConfigureWatchdog { timeout_us: 5_000 },
                Request::ClearFaults,
                Request::Enable,
                Request::ReadState,
            ]
        );
        let k = s.counters();
        assert_eq!(k.nacks, 2);
        assert_eq!(k.last_nack, Some((0x01, NackCode::ESTOP_ACTIVE.0)));
        assert_eq!(k.step, SetupStep::Running);
    }

    #[test]
    fn a_refused_watchdog_timeout_goes_on_but_a_busy_or_silent_drive_is_asked_again() {
        let configure = Request::ConfigureWatchdog { timeout_us: 5_000 };
        let mut s = DriveSession::new(CONFIG);
        s.connected();
        let (c, _) = cycle(&mut s, &at(0.0), |r| nack(r, NackCode::BUSY, OFF));
        assert_eq!(c.request, configure);
        assert_eq!(s.choose(&at(PERIOD)).request, configure);
        assert!(!s.timeout());
        let (c, _) = cycle(&mut s, &at(2.0 * PERIOD), |r| {
            nack(r, NackCode::INVALID_ARGUMENT, OFF)
        });
        assert_eq!(c.request, configure);
        assert_eq!(s.choose(&at(3.0 * PERIOD)).request, Request::ClearFaults);
        assert_eq!(s.counters().nacks, 2);
    }

    #[test]
    fn estop_sends_disable_in_the_next_cycle_until_the_drive_reports_disabled() {
        let (mut s, t) = running();
        cycle(&mut s, &at(t), enabled_drive);
        let estop = CycleInputs {
            estop: true,
            ..at(t + PERIOD)
        };
        // The drive misses the first Disable: it is sent again, and counted again.
        let c = s.choose(&estop);
        assert_eq!(c.request, Request::Disable);
        assert_eq!(c.commanded, [0.0; 3]);
        s.timeout();
        let next = CycleInputs {
            now: t + 2.0 * PERIOD,
            ..estop
        };
        let (c, o) = cycle(&mut s, &next, |r| ack(r, OFF));
        assert_eq!(c.request, Request::Disable);
        assert!(o.enabled_changed);
        assert_eq!(s.counters().estop_reaction_cycles, 2);
        // Disabled: state reads only, however long the e-stop lasts.
        for i in 3..100 {
            let inputs = CycleInputs {
                now: t + i as f64 * PERIOD,
                ..estop
            };
            let (c, o) = cycle(&mut s, &inputs, |_| state(OFF, [0; 3]));
            assert_eq!(c.request, Request::ReadState);
            assert!(o.sample.is_some());
        }
        assert_eq!(s.counters().estop_reaction_cycles, 2);
    }

    #[test]
    fn disable_wanted_sends_disable_then_reads_state() {
        let (mut s, t) = running();
        let off = |now| CycleInputs {
            enable_wanted: false,
            ..at(now)
        };
        let (c, o) = cycle(&mut s, &off(t), |r| ack(r, OFF));
        assert_eq!(c.request, Request::Disable);
        assert!(o.enabled_changed);
        let (c, o) = cycle(&mut s, &off(t + PERIOD), |_| state(OFF, [0; 3]));
        assert_eq!(c.request, Request::ReadState);
        assert!(!o.enabled_changed);
        assert_eq!(s.counters().estop_reaction_cycles, 0);
        // Wanted again: the drive is disabled without a fault, so Enable at once.
        let (c, _) = cycle(&mut s, &at(t + 2.0 * PERIOD), |r| ack(r, ON));
        assert_eq!(c.request, Request::Enable);
        let (c, _) = cycle(&mut s, &at(t + 3.0 * PERIOD), enabled_drive);
        assert!(matches!(c.request, Request::SetTorques { .. }));
    }

    #[test]
    fn a_watchdog_trip_is_cleared_and_re_enabled_at_most_every_recovery_interval() {
        let (mut s, t0) = running();
        let tripped = StatusBits::WATCHDOG_TRIPPED | StatusBits::FAULT;
        // The drive tripped (a stalled host): SetTorques is refused.
        let (c, o) = cycle(&mut s, &at(t0), |r| nack(r, NackCode::NOT_ENABLED, tripped));
        assert!(matches!(c.request, Request::SetTorques { .. }));
        assert!(o.enabled_changed);
        // A drive that refuses the clear (fault persists) and the enable.
        let mut attempts = Vec::new();
        let mut t = t0 + PERIOD;
        while t < t0 + 0.5 {
            let (c, _) = cycle(&mut s, &at(t), |r| match r {
                Request::ReadState => state(tripped, [0; 3]),
                Request::ClearFaults => nack(r, NackCode::FAULT_PERSISTS, tripped),
                _ => nack(r, NackCode::FAULT_LATCHED, tripped),
            });
            if c.request != Request::ReadState {
                attempts.push((c.request, t));
            }
            t += PERIOD;
        }
        // Attempts at t0+1 ms, +201 ms, +401 ms: ClearFaults then Enable each time.
        assert_eq!(attempts.len(), 6, "{attempts:?}");
        for pair in attempts.chunks(2) {
            assert_eq!(pair[0].0, Request::ClearFaults);
            assert_eq!(pair[1].0, Request::Enable);
            assert!((pair[1].1 - pair[0].1 - PERIOD).abs() < 1e-9);
        }
        for w in attempts.windows(3).step_by(2) {
            let gap = w[2].1 - w[0].1;
            assert!(
                (0.2 - 1e-9..0.2 + PERIOD + 1e-9).contains(&gap),
                "gap {gap}"
            );
        }
        // Now the drive accepts: the next attempt, one interval after the last, clears it,
        // enables it and commands it again.
        let last = attempts.last().map(|a| a.1).unwrap_or(t0);
        let cleared_at = loop {
            assert!(t < t0 + 1.0, "no further attempt");
            let (c, _) = cycle(&mut s, &at(t), |r| match r {
                Request::ReadState => state(tripped, [0; 3]),
                _ => ack(r, OFF),
            });
            t += PERIOD;
            if c.request == Request::ClearFaults {
                break t - PERIOD;
            }
        };
        let gap = cleared_at - (last - PERIOD);
        assert!(
            (0.2 - 1e-9..0.2 + PERIOD + 1e-9).contains(&gap),
            "gap {gap}"
        );
        let (c, o) = cycle(&mut s, &at(t), |r| ack(r, ON));
        assert_eq!(c.request, Request::Enable);
        assert!(o.enabled_changed);
        let (c, _) = cycle(&mut s, &at(t + PERIOD), enabled_drive);
        assert!(matches!(c.request, Request::SetTorques { .. }));
    }

    #[test]
    fn a_hard_fault_waits_for_a_new_reset_generation() {
        for hard in [
            StatusBits::OVER_CURRENT,
            StatusBits::ESTOP,
            StatusBits::OVER_TEMPERATURE,
            StatusBits::UNDER_VOLTAGE,
            StatusBits::OVER_VOLTAGE,
            StatusBits::ENCODER_ERROR,
        ] {
            let (mut s, t0) = running();
            let faulted = hard | StatusBits::FAULT;
            cycle(&mut s, &at(t0), |r| nack(r, NackCode::NOT_ENABLED, faulted));
            let mut t = t0 + PERIOD;
            while t < t0 + 1.0 {
                let (c, _) = cycle(&mut s, &at(t), |_| state(faulted, [0; 3]));
                assert_eq!(c.request, Request::ReadState, "{hard:?}");
                t += PERIOD;
            }
            // ~/enable true: clear, enable, command.
            let reset = |now| CycleInputs {
                reset_generation: 1,
                ..at(now)
            };
            let (c, _) = cycle(&mut s, &reset(t), |r| ack(r, OFF));
            assert_eq!(c.request, Request::ClearFaults, "{hard:?}");
            let (c, _) = cycle(&mut s, &reset(t + PERIOD), |r| ack(r, ON));
            assert_eq!(c.request, Request::Enable);
            let (c, _) = cycle(&mut s, &reset(t + 2.0 * PERIOD), enabled_drive);
            assert!(matches!(c.request, Request::SetTorques { .. }));
        }
    }

    #[test]
    fn only_a_watchdog_trip_or_a_plain_disable_is_recovered_without_an_operator() {
        let wd = StatusBits::WATCHDOG_TRIPPED | StatusBits::FAULT;
        assert!(auto_recoverable(StatusBits::EMPTY));
        assert!(auto_recoverable(wd));
        assert!(auto_recoverable(wd | StatusBits::LIMIT_SWITCH));
        // A latched fault whose live bit has gone: a released e-stop input.
        assert!(!auto_recoverable(StatusBits::FAULT));
        assert!(!auto_recoverable(StatusBits::FAULT | StatusBits::ESTOP));
        assert!(!auto_recoverable(wd | StatusBits::OVER_CURRENT));
        assert!(!auto_recoverable(StatusBits::ENCODER_ERROR));
    }

    #[test]
    fn a_fault_left_by_a_released_estop_input_waits_for_a_new_reset_generation() {
        let (mut s, t0) = running();
        let pressed = StatusBits::ESTOP | StatusBits::FAULT;
        cycle(&mut s, &at(t0), |r| nack(r, NackCode::NOT_ENABLED, pressed));
        cycle(&mut s, &at(t0 + PERIOD), |_| state(pressed, [0; 3]));
        // Released: the drive reports FAULT alone (ESTOP is a live bit).
        let mut t = t0 + 2.0 * PERIOD;
        while t < t0 + 1.0 {
            let (c, _) = cycle(&mut s, &at(t), |_| state(StatusBits::FAULT, [0; 3]));
            assert_eq!(c.request, Request::ReadState);
            t += PERIOD;
        }
        let reset = CycleInputs {
            reset_generation: 1,
            ..at(t)
        };
        assert_eq!(s.choose(&reset).request, Request::ClearFaults);
    }

    #[test]
    fn a_fresh_command_is_applied_and_a_stale_one_gives_zero_torque_and_one_episode() {
        let (mut s, t) = running();
        let with = |now, received| CycleInputs {
            command: CommandInput {
                torques: [0.1, -0.2, 0.3],
                received_at: Some(received),
                rejected: false,
            },
            ..at(now)
        };
        let (c, _) = cycle(&mut s, &with(t, t - 0.5 * PERIOD), enabled_drive);
        assert_eq!(
            c.request,
            Request::SetTorques {
                torques_nm: [0.1, -0.2, 0.3]
            }
        );
        assert_eq!(c.commanded, [0.1, -0.2, 0.3]);
        // Exactly 3 cycles old: still used; older: zero torque, one episode.
        let (c, _) = cycle(&mut s, &with(t + 3.0 * PERIOD, t), enabled_drive);
        assert_eq!(c.commanded, [0.1, -0.2, 0.3]);
        assert!(!c.stale_began);
        let (c, _) = cycle(&mut s, &with(t + 3.1 * PERIOD, t), enabled_drive);
        assert_eq!(
            c.request,
            Request::SetTorques {
                torques_nm: [0.0; 3]
            }
        );
        assert!(c.stale_began);
        let (c, _) = cycle(&mut s, &with(t + 4.1 * PERIOD, t), enabled_drive);
        assert!(!c.stale_began);
        let k = s.counters();
        assert!(k.stale_now);
        assert_eq!(k.stale_episodes, 1);
        // Fresh again: applied, no longer stale.
        let now = t + 5.0 * PERIOD;
        let (c, _) = cycle(&mut s, &with(now, now - 0.1 * PERIOD), enabled_drive);
        assert_eq!(c.commanded, [0.1, -0.2, 0.3]);
        assert!(!s.counters().stale_now);
        assert_eq!(s.counters().stale_episodes, 1);
        assert_eq!(
            s.counters().stale_lost_episodes,
            1,
            "stale after non-zero torque: a lost controller"
        );
    }

    #[test]
    fn commands_ending_on_zero_torque_go_stale_as_an_orderly_end_not_a_lost_controller() {
        let (mut s, t) = running();
        let with = |now, received, torques| CycleInputs {
            command: CommandInput {
                torques,
                received_at: Some(received),
                rejected: false,
            },
            ..at(now)
        };
        // The controller's last command is zero torque, then nothing (its safe stop).
        cycle(&mut s, &with(t, t, [0.0; 3]), enabled_drive);
        let (c, _) = cycle(&mut s, &with(t + 3.1 * PERIOD, t, [0.0; 3]), enabled_drive);
        assert!(c.stale_began);
        assert_eq!(c.commanded, [0.0; 3]);
        let k = s.counters();
        assert_eq!((k.stale_episodes, k.stale_lost_episodes), (1, 0));
        // A new controller acts, then is lost mid-action: that episode is a lost one, and the
        // torque is zeroed just the same.
        let now = t + 5.0 * PERIOD;
        let (c, _) = cycle(&mut s, &with(now, now, [0.2, 0.0, -0.1]), enabled_drive);
        assert_eq!(c.commanded, [0.2, 0.0, -0.1]);
        let (c, _) = cycle(
            &mut s,
            &with(now + 3.1 * PERIOD, now, [0.2, 0.0, -0.1]),
            enabled_drive,
        );
        assert!(c.stale_began);
        assert_eq!(c.commanded, [0.0; 3]);
        let k = s.counters();
        assert_eq!((k.stale_episodes, k.stale_lost_episodes), (2, 1));
    }

    #[test]
    fn a_rejected_command_gives_zero_torque() {
        let (mut s, t) = running();
        let inputs = CycleInputs {
            command: CommandInput {
                torques: [0.0; 3],
                received_at: Some(t),
                rejected: true,
            },
            ..at(t)
        };
        let (c, _) = cycle(&mut s, &inputs, enabled_drive);
        assert_eq!(
            c.request,
            Request::SetTorques {
                torques_nm: [0.0; 3]
            }
        );
        let k = s.counters();
        assert!(!k.stale_now);
        assert_eq!(k.saturated_cycles, 0);
    }

    #[test]
    fn torques_beyond_the_limit_are_saturated_per_axis_and_counted() {
        let (mut s, t) = running();
        let with = |now, limit| CycleInputs {
            command: CommandInput {
                torques: [0.2, -0.9, 0.7],
                received_at: Some(now),
                rejected: false,
            },
            torque_limit: limit,
            ..at(now)
        };
        let (c, _) = cycle(&mut s, &with(t, 0.5), enabled_drive);
        assert_eq!(
            c.request,
            Request::SetTorques {
                torques_nm: [0.2, -0.5, 0.5]
            }
        );
        assert_eq!(c.commanded, [0.2, -0.5, 0.5]);
        assert_eq!(s.counters().saturated_cycles, 1);
        // The limit changed at run time.
        let (c, _) = cycle(&mut s, &with(t + PERIOD, 0.8), enabled_drive);
        assert_eq!(c.commanded, [0.2, -0.8, 0.7]);
        let (c, _) = cycle(&mut s, &with(t + 2.0 * PERIOD, 1.0), enabled_drive);
        assert_eq!(c.commanded, [0.2, -0.9, 0.7]);
        assert_eq!(s.counters().saturated_cycles, 2);
    }

    #[test]
    fn a_late_torque_is_counted_exactly_when_the_answer_to_the_state_two_cycles_back_is_missing() {
        // A controller that answers each State 0.25 ms after it arrives (0.7 ms after its
        // cycle start), in time for the next cycle, except the states listed in `skipped`.
        let (mut s, t0) = running();
        let skipped = [10u64, 11, 12, 30];
        let first = s.counters().cycles + 1;
        // The latest command: (the state it answers, when it arrived).
        let mut latest: Option<(u64, f64)> = None;
        let mut late_cycles = Vec::new();
        for k in 0..50u64 {
            let now = t0 + k as f64 * PERIOD;
            let inputs = CycleInputs {
                command: CommandInput {
                    torques: [0.0; 3],
                    received_at: latest.map(|(_, at)| at),
                    rejected: false,
                },
                ..at(now)
            };
            let before = s.counters().late_commands;
            let (_, o) = cycle(&mut s, &inputs, enabled_drive);
            let counted = s.counters().late_commands > before;
            // What "late" means: the newest command answers a state older than two back.
            let missing = k >= 2 && latest.is_some_and(|(answers, _)| answers < k - 2);
            assert_eq!(counted, missing, "cycle {k}");
            if counted {
                late_cycles.push(k);
            }
            let sample = o.sample.expect("a State");
            assert_eq!(sample.cycle, first + k);
            if !skipped.contains(&k) {
                latest = Some((k, sample.arrived + 0.25 * PERIOD));
            }
        }
        // One missed answer is made up by the answer to the next state; three in a row make
        // two torques late.
        assert_eq!(late_cycles, [12, 13]);
        assert_eq!(s.counters().late_commands, 2);
    }

    #[test]
    fn ten_consecutive_timeouts_make_the_drive_unknown_and_its_next_answer_restarts_the_set_up() {
        let (mut s, t) = running();
        // Nine timeouts and an answer: nothing to resync.
        for _ in 0..9 {
            s.choose(&at(t));
            assert!(!s.timeout());
        }
        assert_eq!(s.counters().drive_status, Some(ON));
        cycle(&mut s, &at(t), enabled_drive);
        assert!(matches!(
            s.choose(&at(t + PERIOD)).request,
            Request::SetTorques { .. }
        ));
        s.timeout();
        for i in 1..10 {
            assert_eq!(s.timeout(), i == 9);
        }
        assert_eq!(s.counters().drive_status, None);
        // Unknown status: keep commanding (zero torque); the answer restarts the set-up.
        let (c, o) = cycle(&mut s, &at(t + 2.0 * PERIOD), enabled_drive);
        assert!(matches!(c.request, Request::SetTorques { .. }));
        assert!(o.enabled_changed);
        assert_eq!(
            s.choose(&at(t + 3.0 * PERIOD)).request,
            Request::ConfigureWatchdog { timeout_us: 5_000 }
        );
    }

    #[test]
    fn encoder_counts_are_unwrapped_across_the_32_bit_wrap_into_screw_angles() {
        let (mut s, t) = running();
        let raw = [i32::MAX - 100, i32::MIN + 99, i32::MIN + 4_195];
        let mut angles = Vec::new();
        for (i, r) in raw.iter().enumerate() {
            let now = t + i as f64 * PERIOD;
            let (c, o) = cycle(&mut s, &at(now), |_| state(ON, [*r, -*r, 16_384]));
            let sample = o.sample.unwrap();
            assert_eq!(sample.cycle, s.counters().cycles);
            assert_eq!(sample.commanded, c.commanded);
            assert_eq!(sample.arrived, now + 0.7 * PERIOD);
            angles.push(sample.position);
        }
        // +200 counts across the wrap, then +4096 (a quarter turn).
        let step = |a: f64, b: f64| (b - a) * CPR / TAU;
        assert!((step(angles[0][0], angles[1][0]) - 200.0).abs() < 1e-6);
        assert!((step(angles[1][0], angles[2][0]) - 4_096.0).abs() < 1e-6);
        assert!((step(angles[0][1], angles[1][1]) + 200.0).abs() < 1e-6);
        assert!((angles[0][0] - f64::from(i32::MAX - 100) * TAU / CPR).abs() < 1e-9);
        assert_eq!(angles[2][2], TAU);
        // After a reconnect the drive may have been power-cycled: the raw count is taken as is.
        s.connected();
        let mut last = None;
        for i in 0..4 {
            let (_, o) = cycle(&mut s, &at(t + 1.0 + i as f64 * PERIOD), |r| match r {
                Request::SetTorques { .. } | Request::ReadState => state(ON, [i32::MIN, 0, 0]),
                _ => ack(r, ON),
            });
            last = o.sample.or(last);
        }
        let position = last.expect("a State after the set-up").position[0];
        assert_eq!(position, f64::from(i32::MIN) * TAU / CPR);
        s.disconnected();
        assert_eq!(s.counters().drive_status, None);
    }
}
