//! The logic of the `cpr-trajectory` node without its I/O: a [`Driver`] that takes the
//! node's inputs (platform position, force estimate, e-stop, service requests, teleop,
//! parameter changes) with their times and produces the setpoint for a given time and the
//! status. The node binary only moves messages in and out.
//!
//! Times are seconds on the node's monotonic clock; the setpoint for time t is what the
//! platform should do at t (the node evaluates at now + lookahead).

use super::compression::{CompressionPlan, CompressionSample, CompressionSettings, SegmentKind};
use super::jog::{in_cylinder, plan_to_target, Jog, TargetPath, TargetPlan};
use super::measure::{ContactDetector, Descent, StrokeMeter};
use super::paper::{PaperTrajectory, PERIOD};
use super::phase::{Phase, PhaseMachine, Request};
use super::probe::{ChestProbe, ProbeLimits, ProbeVerdict};
use super::profile::{MotionSample, Move, MoveLimits};
use cpr_model::feasibility::{check_compression, check_path, check_position};
use cpr_model::workspace::{usable_cylinder_closed_form, UsableCylinder};
use cpr_model::RobotModel;
use nalgebra::Vector3;

pub use crate::vocabulary::{Mode, MODE_NAMES};

/// Node configuration (parameters that are not compression settings).
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Automatic start (ADJUST by descending to contact, lock, start).
    pub auto_start: bool,
    /// Descent speed of the automatic ADJUST (m/s).
    pub approach_speed: f64,
    /// Contact threshold on external_force.z (N).
    pub contact_force: f64,
    /// How long the force must stay above the threshold (s).
    pub contact_hold: f64,
    /// Where STOPPED retracts to (`None`: the home position).
    pub park_position: Option<Vector3<f64>>,
    pub min_conditioning_index: f64,
    /// Duration of the approach to eq 33's p(0) (s).
    pub paper_approach: f64,
    /// Limits of repositioning moves (retract to park).
    pub move_limits: MoveLimits,
    /// Limits of teleoperation.
    pub teleop_limits: MoveLimits,
    /// A jog stops when its last cmd_vel is older than this (s).
    pub jog_timeout: f64,
    /// The chest probe before the first stroke ([`super::probe`]); `None`: none, the set
    /// depth is not checked against the chest.
    pub chest_probe: Option<ChestProbeConfig>,
}

/// How the chest probe presses and what it judges against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChestProbeConfig {
    /// How far below the start position it presses (m).
    pub depth: f64,
    /// Speed of the press down, constant (m/s); the return takes depth / speed.
    pub speed: f64,
    pub limits: ProbeLimits,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            auto_start: false,
            approach_speed: 0.01,
            contact_force: 10.0,
            contact_hold: 0.020,
            park_position: None,
            min_conditioning_index: 0.05,
            paper_approach: PaperTrajectory::APPROACH,
            move_limits: MoveLimits::default(),
            teleop_limits: MoveLimits::default(),
            jog_timeout: 0.2,
            chest_probe: None,
        }
    }
}

// One value held in the driver, replaced on events: boxing the larger variants would only add
// allocations.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
enum Motion {
    /// Nothing commanded yet (the platform position is unknown).
    Nothing,
    Hold(Vector3<f64>),
    /// A teleop path or a repositioning move.
    Move(TargetPath),
    Jog {
        jog: Jog,
        last_command: f64,
    },
    Descent(Descent),
    /// The chest probe before the first stroke.
    Probe(ChestProbe),
    Cpr(CompressionPlan),
    Paper(PaperTrajectory),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Auto {
    Off,
    Waiting,
    Descending { limit_reached: bool },
    Done,
}

/// Severity of a driver event (for the log and /diagnostics).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventLevel {
    Info,
    Warn,
    Error,
}

/// The status fields of cpr_msgs/CprStatus.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    pub mode: String,
    pub phase: &'static str,
    pub compressions_done: u32,
    pub rate_per_min: f64,
    pub depth_m: f64,
    pub set_rate_per_min: f64,
    pub set_depth_m: f64,
    pub next_pause_in_s: f64,
    pub compressions_until_pause: u32,
    pub estop: bool,
    /// Why the session is STOPPED (not in CprStatus: logged and on /diagnostics).
    pub stop_reason: Option<String>,
}

impl Status {
    /// True when a field other than the running countdown differs.
    pub fn differs(&self, other: &Status) -> bool {
        self.mode != other.mode
            || self.phase != other.phase
            || self.compressions_done != other.compressions_done
            || self.rate_per_min != other.rate_per_min
            || self.depth_m != other.depth_m
            || self.set_rate_per_min != other.set_rate_per_min
            || self.set_depth_m != other.set_depth_m
            || self.compressions_until_pause != other.compressions_until_pause
            || self.estop != other.estop
    }
}

/// The trajectory generator and its session.
pub struct Driver {
    model: RobotModel,
    cylinder: Option<UsableCylinder>,
    config: Config,
    machine: PhaseMachine,
    mode: Mode,
    settings: CompressionSettings,
    motion: Motion,
    last: Option<MotionSample>,
    last_time: Option<f64>,
    last_cpr: Option<CompressionSample>,
    measured: Option<Vector3<f64>>,
    meter: Option<StrokeMeter>,
    contact: ContactDetector,
    in_contact: bool,
    auto: Auto,
    retract_pending: bool,
    /// A teleop target that waits for the jog in progress to come to rest.
    pending_target: Option<Vector3<f64>>,
    /// The last chest probe of this session (its start position and fit): deeper settings
    /// are judged against it.
    probed: Option<ChestProbe>,
    events: Vec<(EventLevel, String)>,
}

fn sample_move(mv: &Move, step: f64) -> impl Iterator<Item = Vector3<f64>> + '_ {
    let n = ((mv.end_time() - mv.start_time()) / step).ceil().max(1.0) as usize;
    (0..=n).map(move |k| {
        mv.sample(mv.start_time() + (mv.end_time() - mv.start_time()) * k as f64 / n as f64)
            .position
    })
}

impl Driver {
    /// A driver in IDLE. `settings` must be valid (see [`CompressionSettings::validate`]).
    pub fn new(
        model: RobotModel,
        config: Config,
        mode: Mode,
        settings: CompressionSettings,
    ) -> Self {
        let cylinder = usable_cylinder_closed_form(model.geometry()).ok();
        let auto = if config.auto_start && mode != Mode::Idle {
            Auto::Waiting
        } else {
            Auto::Off
        };
        Driver {
            contact: ContactDetector::new(config.contact_force, config.contact_hold),
            model,
            cylinder,
            config,
            machine: PhaseMachine::new(),
            mode,
            settings: CompressionSettings {
                mode: match mode {
                    Mode::Cpr(m) => m,
                    _ => settings.mode,
                },
                ..settings
            },
            motion: Motion::Nothing,
            last: None,
            last_time: None,
            last_cpr: None,
            measured: None,
            meter: None,
            in_contact: false,
            auto,
            retract_pending: false,
            pending_target: None,
            probed: None,
            events: Vec::new(),
        }
    }

    pub fn config(&self) -> &Config {
        &self.config
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    pub fn phase(&self) -> Phase {
        self.machine.phase()
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// True once `lock_start` has fixed the start position (until STOPPED ends the session).
    pub fn start_locked(&self) -> bool {
        self.machine.start_locked()
    }

    /// True when the platform is commanded to rest: no stroke, path, descent or retract under
    /// way (after a stop: retracted, or holding where a retract was not possible).
    pub fn at_rest(&self) -> bool {
        if self.retract_pending {
            return false;
        }
        match &self.motion {
            Motion::Move(path) => self.last_time.is_some_and(|t| t >= path.end_time()),
            _ => self.at_rest_position().is_some(),
        }
    }

    pub fn settings(&self) -> CompressionSettings {
        self.settings
    }

    /// Events (log lines) since the last call.
    pub fn take_events(&mut self) -> Vec<(EventLevel, String)> {
        std::mem::take(&mut self.events)
    }

    fn event(&mut self, level: EventLevel, text: impl Into<String>) {
        self.events.push((level, text.into()));
    }

    /// The park position (parameter, or home).
    pub fn park_position(&self) -> Vector3<f64> {
        self.config
            .park_position
            .unwrap_or_else(|| self.model.home_position())
    }

    /// The usable cylinder (eq 18) of the geometry, if it has one.
    pub fn usable_cylinder(&self) -> Option<UsableCylinder> {
        self.cylinder
    }

    /// Where the platform is commanded to be now (last setpoint), else where it was measured.
    fn current(&self) -> Option<MotionSample> {
        self.last
            .or_else(|| self.measured.map(MotionSample::at_rest))
    }

    // ----- inputs -----------------------------------------------------------------------

    /// A measured platform position (FK of the measured joints); `stamp` is its time (any
    /// timebase, used for the measured rate).
    pub fn platform_position(&mut self, stamp: f64, p: Vector3<f64>) {
        if !p.iter().all(|c| c.is_finite()) {
            self.event(
                EventLevel::Warn,
                "ignored a non-finite /cpr/platform_position",
            );
            return;
        }
        self.measured = Some(p);
        if let Some(meter) = &mut self.meter {
            meter.update(stamp, p.z);
        }
        if self.motion == Motion::Nothing && self.machine.phase() != Phase::Stopped {
            self.motion = Motion::Hold(p);
        }
    }

    /// The external force estimate on the platform (N, +z up) from controller_state.
    pub fn force(&mut self, t: f64, force_z: f64) {
        self.in_contact = self.contact.update(t, force_z);
        if let (Motion::Probe(probe), Some(p)) = (&mut self.motion, self.measured) {
            probe.measure(t, p.z, force_z);
        }
    }

    /// The e-stop input: true stops at once (holding the current setpoint) and latches.
    pub fn estop(&mut self, _t: f64, asserted: bool) {
        let was_latched = self.machine.estop_latched();
        self.machine.estop(asserted);
        if asserted && !was_latched {
            let hold = self.current().map(|s| s.position);
            self.motion = hold.map_or(Motion::Nothing, Motion::Hold);
            self.retract_pending = false;
            self.pending_target = None;
            self.auto = if self.auto == Auto::Off {
                Auto::Off
            } else {
                Auto::Done
            };
            self.event(
                EventLevel::Error,
                "e-stop: stopped, holding the current position; latched until reset",
            );
        }
    }

    /// The control loop is lost (no fault-free /cpr/controller_state for too long; the
    /// controller or the drive has zeroed the torque): while compressing (ACTIVE, PAUSED),
    /// stop and publish no setpoints at all, so when the loop comes back the controller holds
    /// the platform where the self-locking screws stopped it (its own hold on setpoint
    /// timeout) instead of pulling it to a setpoint of before the outage; no retract (no
    /// motion without the loop); STOPPED until `reset`, which then holds the freshly measured
    /// position. Compressions never resume on their own. Returns whether it stopped.
    pub fn loop_lost(&mut self, _t: f64, reason: &str) -> bool {
        if !matches!(self.machine.phase(), Phase::Active | Phase::Paused) {
            return false;
        }
        self.machine.fault(reason.to_string());
        self.motion = Motion::Nothing;
        self.last = None;
        self.retract_pending = false;
        self.pending_target = None;
        self.event(
            EventLevel::Error,
            format!("stopped: {reason}; no setpoints until reset (the controller holds)"),
        );
        true
    }

    // ----- requests ---------------------------------------------------------------------

    /// A service request; Ok(message) or Err(refusal message).
    pub fn request(&mut self, t: f64, request: Request) -> Result<String, String> {
        let result = match request {
            Request::Adjust => self.adjust(),
            Request::LockStart => self.lock_start(),
            Request::Start => self.start(t),
            Request::Pause => self.pause(t),
            Request::Resume => self.resume(t),
            Request::Stop => self.stop(t, "stop requested"),
            Request::Reset => self.reset(),
        };
        match &result {
            Ok(m) => self.event(EventLevel::Info, format!("{}: {m}", request.name())),
            Err(e) => self.event(EventLevel::Warn, e.clone()),
        }
        result
    }

    fn adjust(&mut self) -> Result<String, String> {
        if self.current().is_none() {
            return Err(
                "adjust refused: the platform position is unknown (nothing on /cpr/platform_position yet)"
                    .into(),
            );
        }
        self.machine.adjust().map_err(|e| e.to_string())?;
        Ok("ADJUST: move the platform to the chest (teleop), then call lock_start".into())
    }

    fn at_rest_position(&self) -> Option<Vector3<f64>> {
        match &self.motion {
            Motion::Hold(p) => Some(*p),
            Motion::Jog { jog, .. } if jog.is_idle() => Some(jog.state().position),
            Motion::Move(_) | Motion::Nothing => {
                self.last.filter(|s| s.is_at_rest()).map(|s| s.position).or(
                    if self.last.is_none() {
                        self.measured
                    } else {
                        None
                    },
                )
            }
            _ => None,
        }
    }

    fn lock_start(&mut self) -> Result<String, String> {
        if self.machine.phase() == Phase::Adjust {
            let Some(p) = self.at_rest_position() else {
                return Err(
                    "lock_start refused in ADJUST: the platform is moving; stop jogging first"
                        .into(),
                );
            };
            self.machine.lock_start().map_err(|e| e.to_string())?;
            self.motion = Motion::Hold(p);
            return Ok(format!(
                "start position locked at ({:.1}, {:.1}, {:.1}) mm",
                p.x * 1e3,
                p.y * 1e3,
                p.z * 1e3
            ));
        }
        self.machine
            .lock_start()
            .map(|_| String::new())
            .map_err(|e| e.to_string())
    }

    fn start(&mut self, t: f64) -> Result<String, String> {
        match self.mode {
            Mode::Idle => Err(format!(
                "start refused in {}: mode is idle; select a mode with set_mode first",
                self.machine.phase()
            )),
            Mode::Cpr(_) => {
                let start = self.at_rest_position();
                let (model, depth, min_ci) = (
                    self.model,
                    self.settings.depth,
                    self.config.min_conditioning_index,
                );
                self.machine
                    .start(true, || {
                        let p = start.ok_or("the platform is moving".to_string())?;
                        check_compression(&model, &p, depth, min_ci).map_err(|e| e.to_string())
                    })
                    .map_err(|e| e.to_string())?;
                let p = start.unwrap_or_default();
                self.probed = None;
                if let Some(probe) = self.config.chest_probe {
                    self.motion = Motion::Probe(ChestProbe::new(p, probe.depth, probe.speed, t));
                    return Ok(format!(
                        "chest probe: pressing {:.1} mm to measure the chest, then {} at {} /min, {:.1} mm if the robot's limits allow",
                        probe.depth * 1e3,
                        self.settings.mode,
                        self.settings.rate_per_min,
                        self.settings.depth * 1e3
                    ));
                }
                self.motion = Motion::Cpr(CompressionPlan::new(p, self.settings, t));
                self.meter = Some(StrokeMeter::new(p.z));
                Ok(format!(
                    "compressions started: {} at {} /min, {:.1} mm",
                    self.settings.mode,
                    self.settings.rate_per_min,
                    self.settings.depth * 1e3
                ))
            }
            Mode::Paper => {
                let from = self.at_rest_position();
                let (model, min_ci, approach) = (
                    self.model,
                    self.config.min_conditioning_index,
                    self.config.paper_approach,
                );
                let mut trajectory = None;
                self.machine
                    .start(false, || {
                        let p = from.ok_or(
                            "the platform is moving or its position is unknown".to_string(),
                        )?;
                        let traj = PaperTrajectory::new(p, t, approach);
                        let mut probe = traj.clone();
                        let t_end = t + approach + PERIOD;
                        let n = ((t_end - t) / 0.002) as usize;
                        let path: Vec<_> = (0..=n)
                            .map(|k| probe.sample(t + k as f64 * 0.002).position)
                            .collect();
                        check_path(&model, path, min_ci)
                            .map_err(|e| format!("the paper trajectory is not feasible: {e}"))?;
                        trajectory = Some(traj);
                        Ok(())
                    })
                    .map_err(|e| e.to_string())?;
                if let Some(traj) = trajectory {
                    self.motion = Motion::Paper(traj);
                }
                self.meter = None;
                Ok(format!(
                    "paper trajectory (eq 33) started: {:.1} s approach, then eq 33",
                    approach
                ))
            }
        }
    }

    /// The end of the chest probe: compress at the set depth, at a reduced one, or refuse.
    fn finish_probe(&mut self, t: f64) {
        let (Motion::Probe(probe), Some(config)) = (&self.motion, self.config.chest_probe) else {
            return;
        };
        let probe = *probe;
        let verdict = probe.verdict(&self.model, self.settings.depth, &config.limits);
        let line = verdict.describe(self.settings.depth, &config.limits);
        match verdict {
            ProbeVerdict::Full { .. } => self.event(EventLevel::Info, line),
            ProbeVerdict::Reduced { depth, .. } => {
                self.event(EventLevel::Warn, line);
                self.settings.depth = depth;
            }
            ProbeVerdict::Refused { .. } | ProbeVerdict::NoMeasurement => {
                self.motion = Motion::Hold(probe.start());
                self.fault(t, line);
                return;
            }
        }
        self.probed = Some(probe);
        let mut plan = CompressionPlan::new(probe.start(), self.settings, t);
        if self.machine.phase() == Phase::Paused {
            plan.request_hold();
        }
        self.motion = Motion::Cpr(plan);
        self.meter = Some(StrokeMeter::new(probe.start().z));
    }

    fn pause(&mut self, t: f64) -> Result<String, String> {
        self.machine.pause().map_err(|e| e.to_string())?;
        match &mut self.motion {
            Motion::Cpr(plan) => plan.request_hold(),
            Motion::Paper(traj) => traj.pause(t),
            _ => {}
        }
        Ok("pausing (the current stroke finishes with full recoil)".into())
    }

    fn resume(&mut self, t: f64) -> Result<String, String> {
        self.machine.resume().map_err(|e| e.to_string())?;
        match &mut self.motion {
            Motion::Cpr(plan) => plan.resume(t),
            Motion::Paper(traj) => traj.resume(t),
            _ => {}
        }
        Ok("resumed".into())
    }

    fn stop(&mut self, t: f64, reason: &str) -> Result<String, String> {
        self.machine.stop(reason).map_err(|e| e.to_string())?;
        self.begin_retract(t);
        Ok("stopping: retracting to the park position".into())
    }

    fn fault(&mut self, t: f64, reason: String) {
        self.event(EventLevel::Error, format!("stopped: {reason}"));
        self.machine.fault(reason);
        self.begin_retract(t);
    }

    fn reset(&mut self) -> Result<String, String> {
        let was = self.machine.phase();
        self.machine.reset().map_err(|e| e.to_string())?;
        if was == Phase::Stopped {
            self.retract_pending = false;
            let hold = self.current().map(|s| s.position);
            if !matches!(self.motion, Motion::Move(_)) {
                self.motion = hold.map_or(Motion::Nothing, Motion::Hold);
            }
            self.meter = None;
            self.last_cpr = None;
            Ok("reset: IDLE".into())
        } else {
            Ok(format!("nothing to reset in {was}"))
        }
    }

    /// Brings the motion to rest (stroke finished, path slowed down, descent stopped), then
    /// retracts to the park position.
    fn begin_retract(&mut self, t: f64) {
        self.retract_pending = true;
        match &mut self.motion {
            Motion::Cpr(plan) => plan.request_hold(),
            Motion::Paper(traj) => traj.stop(t),
            Motion::Descent(d) => d.stop(t),
            Motion::Jog { jog, .. } => jog.halt(),
            _ => self.retract_now(t),
        }
    }

    fn retract_now(&mut self, t: f64) {
        self.retract_pending = false;
        let Some(from) = self.current() else {
            return;
        };
        let park = self.park_position();
        let limits = self.config.move_limits;
        let distance = (park - from.position).norm();
        let duration = limits.rest_to_rest_duration(distance)
            + 2.0 * from.velocity.norm() / limits.acceleration;
        let mv = Move::between(&from, &MotionSample::at_rest(park), t, duration);
        match check_path(
            &self.model,
            sample_move(&mv, 0.005),
            self.config.min_conditioning_index,
        ) {
            Ok(()) => self.motion = Motion::Move(TargetPath::single(mv)),
            Err(e) => {
                self.motion = Motion::Hold(from.position);
                self.event(
                    EventLevel::Error,
                    format!("cannot retract to the park position ({e}): holding"),
                );
            }
        }
    }

    /// `set_mode`: applies at the next stroke during compressions; switching between
    /// compressions and the paper trajectory (or idle) needs IDLE, ADJUST or STOPPED.
    pub fn set_mode(&mut self, _t: f64, name: &str) -> Result<String, String> {
        let Some(mode) = Mode::parse(name) else {
            return Err(format!(
                "unknown mode '{name}': expected one of {}",
                MODE_NAMES.join(", ")
            ));
        };
        let running = matches!(self.machine.phase(), Phase::Active | Phase::Paused);
        match (self.mode, mode) {
            (Mode::Cpr(_), Mode::Cpr(m)) => {
                self.settings.mode = m;
                self.mode = mode;
                if let Motion::Cpr(plan) = &mut self.motion {
                    plan.set_settings(self.settings);
                    return Ok(format!("mode {m} from the next stroke"));
                }
                Ok(format!("mode {m}"))
            }
            (old, new) if old == new => Ok(format!("mode {}", new.name())),
            (_, new) if running => Err(format!(
                "set_mode refused in {}: cannot switch from {} to {} while running; call stop first",
                self.machine.phase(),
                self.mode.name(),
                new.name()
            )),
            (_, new) => {
                self.mode = new;
                if let Mode::Cpr(m) = new {
                    self.settings.mode = m;
                }
                Ok(format!("mode {}", new.name()))
            }
        }
    }

    /// New rate/depth/pause (already range-checked). A depth that is not feasible from the
    /// locked start position is refused. Takes effect at the next stroke.
    pub fn set_settings(&mut self, settings: CompressionSettings) -> Result<String, String> {
        settings.validate()?;
        if let Motion::Cpr(plan) = &self.motion {
            if settings.depth != self.settings.depth {
                check_compression(
                    &self.model,
                    &plan.start_position(),
                    settings.depth,
                    self.config.min_conditioning_index,
                )
                .map_err(|e| e.to_string())?;
            }
        }
        if let (Some(probe), Some(config)) = (&self.probed, self.config.chest_probe) {
            if settings.depth > self.settings.depth {
                let verdict = probe.verdict(&self.model, settings.depth, &config.limits);
                if !matches!(verdict, ProbeVerdict::Full { .. }) {
                    return Err(format!(
                        "depth {:.1} mm refused: {}",
                        settings.depth * 1e3,
                        verdict.describe(settings.depth, &config.limits)
                    ));
                }
            }
        }
        self.settings = CompressionSettings {
            mode: self.settings.mode,
            ..settings
        };
        if let Motion::Cpr(plan) = &mut self.motion {
            plan.set_settings(self.settings);
            return Ok("from the next stroke".into());
        }
        Ok("set".into())
    }

    /// The chest probe of the next start (`None`: no probe).
    pub fn set_chest_probe(&mut self, probe: Option<ChestProbeConfig>) {
        self.config.chest_probe = probe;
    }

    pub fn set_min_conditioning_index(&mut self, v: f64) {
        self.config.min_conditioning_index = v;
    }

    pub fn set_approach(&mut self, speed: f64, contact_force: f64) {
        self.config.approach_speed = speed;
        self.config.contact_force = contact_force;
        self.contact = ContactDetector::new(contact_force, self.config.contact_hold);
    }

    // ----- teleop ----------------------------------------------------------------------

    fn teleop_allowed(&self) -> Result<(), String> {
        match self.machine.phase() {
            Phase::Idle | Phase::Adjust => {}
            other => {
                return Err(format!(
                    "teleop ignored in {other}: accepted in IDLE and ADJUST only"
                ))
            }
        }
        if matches!(self.motion, Motion::Descent(_)) {
            return Err("teleop ignored: the automatic descent is running".into());
        }
        if self.current().is_none() {
            return Err("teleop ignored: the platform position is unknown".into());
        }
        if self.cylinder.is_none() {
            return Err("teleop ignored: this geometry has no usable cylinder (eq 18)".into());
        }
        Ok(())
    }

    /// /cpr/teleop/target: move there (clamped into the usable cylinder), on a path whose
    /// every sample stays in the cylinder, also when the target arrives mid-move
    /// ([`plan_to_target`]). Ok(clamped).
    pub fn teleop_target(&mut self, t: f64, target: Vector3<f64>) -> Result<bool, String> {
        if !target.iter().all(|c| c.is_finite()) {
            return Err("teleop target rejected: NaN or infinite coordinate".into());
        }
        self.teleop_allowed()?;
        let (Some(last), Some(cylinder)) = (self.current(), self.cylinder) else {
            return Err("teleop ignored".into());
        };
        let (from, current) = match &self.motion {
            Motion::Move(path) => (path.sample(t), Some(*path)),
            _ => (last, None),
        };
        let limits = self.config.teleop_limits;
        let (plan, clamped) =
            plan_to_target(&from, current.as_ref(), &target, t, &limits, &cylinder)?;
        match plan {
            TargetPlan::Path(path) => {
                self.motion = Motion::Move(path);
                self.pending_target = None;
            }
            TargetPlan::StopFirst => {
                if let Motion::Jog { jog, .. } = &mut self.motion {
                    jog.halt();
                }
                self.pending_target = Some(target);
            }
        }
        self.machine_unlock();
        Ok(clamped)
    }

    /// /cpr/teleop/cmd_vel: jog at this velocity (m/s) until the next command or 200 ms.
    pub fn teleop_velocity(&mut self, t: f64, velocity: Vector3<f64>) -> Result<(), String> {
        if !velocity.iter().all(|c| c.is_finite()) {
            return Err("teleop cmd_vel rejected: NaN or infinite component".into());
        }
        self.teleop_allowed()?;
        let (Some(from), Some(cylinder)) = (self.current(), self.cylinder) else {
            return Err("teleop ignored".into());
        };
        if !matches!(self.motion, Motion::Jog { .. }) {
            self.motion = Motion::Jog {
                jog: Jog::new(from, self.config.teleop_limits, cylinder),
                last_command: t,
            };
        }
        if let Motion::Jog { jog, last_command } = &mut self.motion {
            jog.command(velocity)?;
            *last_command = t;
        }
        self.pending_target = None;
        self.machine_unlock();
        Ok(())
    }

    /// Moving in ADJUST invalidates a locked start position.
    fn machine_unlock(&mut self) {
        if self.machine.phase() == Phase::Adjust && self.machine.start_locked() {
            let _ = self.machine.adjust();
        }
    }

    // ----- output ----------------------------------------------------------------------

    /// The setpoint for time t (non-decreasing), or `None` while nothing is commanded.
    pub fn tick(&mut self, t: f64) -> Option<MotionSample> {
        self.automatic(t);
        let dt = self.last_time.map_or(0.0, |lt| (t - lt).max(0.0));
        self.last_time = Some(t);
        let jog_timeout = self.config.jog_timeout;
        let sample = match &mut self.motion {
            Motion::Nothing => None,
            Motion::Hold(p) => Some(MotionSample::at_rest(*p)),
            Motion::Move(path) => Some(path.sample(t)),
            Motion::Jog { jog, last_command } => {
                if t - *last_command > jog_timeout {
                    jog.halt();
                }
                Some(jog.step(dt))
            }
            Motion::Descent(d) => Some(d.sample(t)),
            Motion::Probe(probe) => Some(probe.sample(t)),
            Motion::Cpr(plan) => {
                let s = plan.sample(t);
                self.last_cpr = Some(s);
                Some(s.motion)
            }
            Motion::Paper(traj) => Some(traj.sample(t)),
        };
        let sample = sample.filter(|s| s.is_finite());
        if let Some(s) = sample {
            self.last = Some(s);
        }
        if self.retract_pending {
            let at_rest = match &self.motion {
                Motion::Cpr(plan) => plan.is_holding(),
                Motion::Paper(traj) => traj.is_at_rest(t),
                Motion::Descent(d) => d.is_stopped(t),
                Motion::Jog { jog, .. } => jog.is_idle(),
                _ => true,
            };
            if at_rest {
                self.retract_now(t);
            }
        }
        if matches!(&self.motion, Motion::Probe(probe) if probe.is_done(t)) && !self.retract_pending
        {
            self.finish_probe(t);
        }
        if let Motion::Move(path) = &self.motion {
            if path.is_done(t) {
                self.motion = Motion::Hold(path.end().position);
            }
        }
        if let (Some(target), Motion::Jog { jog, .. }) = (self.pending_target, &self.motion) {
            if jog.is_idle() {
                self.pending_target = None;
                let _ = self.teleop_target(t, target);
            }
        }
        sample
    }

    /// The automatic start (auto_start): descend to contact, lock, start.
    fn automatic(&mut self, t: f64) {
        match self.auto {
            Auto::Off | Auto::Done => {}
            Auto::Waiting => {
                if self.machine.phase() != Phase::Idle {
                    self.auto = Auto::Done;
                    return;
                }
                let Some(p) = self.at_rest_position() else {
                    return;
                };
                match self.mode {
                    Mode::Paper => {
                        self.auto = Auto::Done;
                        let _ = self.request(t, Request::Start);
                    }
                    Mode::Cpr(_) => {
                        if self.request(t, Request::Adjust).is_err() {
                            self.auto = Auto::Done;
                            return;
                        }
                        self.contact.reset();
                        self.in_contact = false;
                        self.motion =
                            Motion::Descent(Descent::new(p, self.config.approach_speed, t));
                        self.auto = Auto::Descending {
                            limit_reached: false,
                        };
                        self.event(
                            EventLevel::Info,
                            format!(
                                "auto start: descending at {:.1} mm/s until the contact force exceeds {} N",
                                self.config.approach_speed * 1e3,
                                self.config.contact_force
                            ),
                        );
                    }
                    Mode::Idle => self.auto = Auto::Done,
                }
            }
            Auto::Descending { limit_reached } => {
                if self.machine.phase() != Phase::Adjust {
                    self.auto = Auto::Done;
                    return;
                }
                let Motion::Descent(d) = &mut self.motion else {
                    self.auto = Auto::Done;
                    return;
                };
                let bottom = self
                    .cylinder
                    .map(|c| c.z_bottom)
                    .unwrap_or(self.model.home_position().z - self.model.geometry().half_stroke);
                if !d.is_stopping() {
                    let z = d.sample(t).position.z;
                    if self.in_contact {
                        d.stop(t);
                    } else if z - d.stopping_distance() <= bottom
                        || check_position(
                            &self.model,
                            &d.sample(t).position,
                            self.config.min_conditioning_index,
                        )
                        .is_err()
                    {
                        d.stop(t);
                        self.auto = Auto::Descending {
                            limit_reached: true,
                        };
                    }
                    return;
                }
                if !d.is_stopped(t) {
                    return;
                }
                let end = d.sample(t).position;
                self.auto = Auto::Done;
                self.motion = Motion::Hold(end);
                self.last = Some(MotionSample::at_rest(end));
                if limit_reached {
                    self.fault(
                        t,
                        format!(
                            "auto start: no contact (force > {} N) down to z = {:.1} mm, the bottom of the usable workspace",
                            self.config.contact_force,
                            end.z * 1e3
                        ),
                    );
                    return;
                }
                let locked = self.request(t, Request::LockStart);
                let started = locked.and_then(|_| self.request(t, Request::Start));
                if let Err(reason) = started {
                    self.fault(t, format!("auto start failed: {reason}"));
                }
            }
        }
    }

    /// The phase the setpoints report: the session's, but ADJUST during the chest probe (it
    /// is the end of finding the chest, not a compression: the supervisor, the report and the
    /// analyses see compressions begin after it, at rest on the start position).
    pub fn reported_phase(&self) -> Phase {
        match (self.machine.phase(), &self.motion) {
            (Phase::Active | Phase::Paused, Motion::Probe(_)) => Phase::Adjust,
            (p, _) => p,
        }
    }

    /// The status at t. Its phase is [`Driver::reported_phase`], and PAUSED during a
    /// ventilation pause.
    pub fn status(&self) -> Status {
        let phase = match (self.reported_phase(), &self.last_cpr, &self.motion) {
            (Phase::Active, Some(s), Motion::Cpr(_)) if s.kind == SegmentKind::Ventilation => {
                Phase::Paused
            }
            (p, _, _) => p,
        };
        let running_cpr = matches!(self.motion, Motion::Cpr(_));
        let cpr = self
            .last_cpr
            .filter(|_| running_cpr || self.machine.phase() == Phase::Stopped);
        let measured_depth = self
            .meter
            .as_ref()
            .and_then(|m| m.last())
            .map_or(0.0, |m| m.depth);
        let measured_rate = self
            .meter
            .as_ref()
            .and_then(|m| m.rate_per_min())
            .unwrap_or(0.0);
        let paused = matches!(phase, Phase::Paused | Phase::Stopped);
        Status {
            mode: self.mode.name().to_string(),
            phase: phase.name(),
            compressions_done: cpr.map_or(0, |s| s.compressions_done.min(u32::MAX as u64) as u32),
            rate_per_min: measured_rate,
            depth_m: measured_depth,
            set_rate_per_min: self.settings.rate_per_min,
            set_depth_m: self.settings.depth,
            next_pause_in_s: if paused || !running_cpr {
                0.0
            } else {
                cpr.and_then(|s| s.next_pause_in).unwrap_or(0.0)
            },
            compressions_until_pause: if running_cpr {
                cpr.and_then(|s| s.compressions_until_pause).unwrap_or(0)
            } else {
                0
            },
            estop: self.machine.estop_latched(),
            stop_reason: self.machine.stop_reason().map(str::to_string),
        }
    }

    /// True when the measured platform is inside the usable cylinder (within 1 mm).
    pub fn measured_in_cylinder(&self) -> Option<bool> {
        Some(in_cylinder(&self.measured?, &self.cylinder?, 1e-3))
    }
}
