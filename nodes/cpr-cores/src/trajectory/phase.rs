//! The phases of a CPR session as a pure state machine:
//!
//! ```text
//! IDLE --adjust--> ADJUST --lock_start, start--> ACTIVE <--pause/resume--> PAUSED
//!   any --stop / fault / e-stop--> STOPPED --reset (e-stop released)--> IDLE
//! ```
//!
//! Requests that do not fit the phase are refused with a [`Refusal`] saying why and what to
//! do instead. Motion (what the platform does in each phase) is the caller's; the machine only
//! decides which transitions are legal. Modes without a start position (the paper's
//! trajectory) may start from IDLE or ADJUST without `lock_start`.

use std::fmt;

pub use crate::vocabulary::Phase;

/// A request (service call) to the machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Request {
    Adjust,
    LockStart,
    Start,
    Pause,
    Resume,
    Stop,
    Reset,
}

impl Request {
    pub fn name(self) -> &'static str {
        match self {
            Request::Adjust => "adjust",
            Request::LockStart => "lock_start",
            Request::Start => "start",
            Request::Pause => "pause",
            Request::Resume => "resume",
            Request::Stop => "stop",
            Request::Reset => "reset",
        }
    }
}

/// Why a request was refused (one line).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refusal {
    pub request: Request,
    pub phase: Phase,
    pub reason: String,
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} refused in {}: {}",
            self.request.name(),
            self.phase,
            self.reason
        )
    }
}

impl std::error::Error for Refusal {}

/// The session state machine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PhaseMachine {
    phase: Phase,
    start_locked: bool,
    estop_latched: bool,
    estop_asserted: bool,
    stop_reason: Option<String>,
}

impl Default for PhaseMachine {
    fn default() -> Self {
        PhaseMachine::new()
    }
}

impl PhaseMachine {
    /// IDLE, no start position, no e-stop.
    pub fn new() -> Self {
        PhaseMachine {
            phase: Phase::Idle,
            start_locked: false,
            estop_latched: false,
            estop_asserted: false,
            stop_reason: None,
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    pub fn start_locked(&self) -> bool {
        self.start_locked
    }

    /// True from an e-stop until a successful reset.
    pub fn estop_latched(&self) -> bool {
        self.estop_latched
    }

    /// Why the machine is STOPPED (e-stop, stop request, fault).
    pub fn stop_reason(&self) -> Option<&str> {
        self.stop_reason.as_deref()
    }

    fn refuse(&self, request: Request, reason: impl Into<String>) -> Refusal {
        Refusal {
            request,
            phase: self.phase,
            reason: reason.into(),
        }
    }

    fn stopped_hint(&self) -> String {
        if self.estop_latched {
            "the e-stop is latched: release it and call reset".into()
        } else {
            "stopped: call reset first".into()
        }
    }

    /// IDLE → ADJUST (the start position is to be set anew).
    pub fn adjust(&mut self) -> Result<Phase, Refusal> {
        match self.phase {
            Phase::Idle | Phase::Adjust => {
                self.phase = Phase::Adjust;
                self.start_locked = false;
                Ok(self.phase)
            }
            Phase::Active | Phase::Paused => {
                Err(self.refuse(Request::Adjust, "compressions are running: call stop first"))
            }
            Phase::Stopped => Err(self.refuse(Request::Adjust, self.stopped_hint())),
        }
    }

    /// ADJUST: the current position becomes the start position.
    pub fn lock_start(&mut self) -> Result<Phase, Refusal> {
        match self.phase {
            Phase::Adjust => {
                self.start_locked = true;
                Ok(self.phase)
            }
            Phase::Stopped => Err(self.refuse(Request::LockStart, self.stopped_hint())),
            _ => Err(self.refuse(
                Request::LockStart,
                "the start position can only be locked in ADJUST: call adjust first",
            )),
        }
    }

    /// → ACTIVE. `needs_start_position`: the mode compresses from a locked start position;
    /// `feasibility` runs only when the transition is otherwise legal, and its error is the
    /// refusal reason.
    pub fn start(
        &mut self,
        needs_start_position: bool,
        feasibility: impl FnOnce() -> Result<(), String>,
    ) -> Result<Phase, Refusal> {
        match self.phase {
            Phase::Idle if needs_start_position => Err(self.refuse(
                Request::Start,
                "no start position: call adjust, move to the chest, then lock_start",
            )),
            Phase::Adjust if needs_start_position && !self.start_locked => Err(self.refuse(
                Request::Start,
                "the start position is not locked: call lock_start",
            )),
            Phase::Idle | Phase::Adjust => {
                feasibility().map_err(|reason| self.refuse(Request::Start, reason))?;
                self.phase = Phase::Active;
                Ok(self.phase)
            }
            Phase::Active | Phase::Paused => {
                Err(self.refuse(Request::Start, "already started (use resume after pause)"))
            }
            Phase::Stopped => Err(self.refuse(Request::Start, self.stopped_hint())),
        }
    }

    /// ACTIVE → PAUSED.
    pub fn pause(&mut self) -> Result<Phase, Refusal> {
        match self.phase {
            Phase::Active => {
                self.phase = Phase::Paused;
                Ok(self.phase)
            }
            Phase::Paused => Err(self.refuse(Request::Pause, "already paused")),
            _ => Err(self.refuse(Request::Pause, "nothing to pause: not ACTIVE")),
        }
    }

    /// PAUSED → ACTIVE.
    pub fn resume(&mut self) -> Result<Phase, Refusal> {
        match self.phase {
            Phase::Paused => {
                self.phase = Phase::Active;
                Ok(self.phase)
            }
            Phase::Stopped => Err(self.refuse(Request::Resume, self.stopped_hint())),
            _ => Err(self.refuse(Request::Resume, "not PAUSED")),
        }
    }

    /// Any phase → STOPPED (retract to park). Refused only when already stopped.
    pub fn stop(&mut self, reason: impl Into<String>) -> Result<Phase, Refusal> {
        if self.phase == Phase::Stopped {
            return Err(self.refuse(Request::Stop, "already STOPPED"));
        }
        self.phase = Phase::Stopped;
        self.stop_reason = Some(reason.into());
        Ok(self.phase)
    }

    /// A fault: → STOPPED with the reason, from any phase (keeps an earlier e-stop reason).
    pub fn fault(&mut self, reason: impl Into<String>) -> Phase {
        if self.phase != Phase::Stopped {
            self.phase = Phase::Stopped;
            self.stop_reason = Some(reason.into());
        }
        self.phase
    }

    /// The e-stop input. `true` stops at once and latches; `false` only releases the input
    /// (the latch stays until [`Self::reset`]). Returns true when the phase changed.
    pub fn estop(&mut self, asserted: bool) -> bool {
        self.estop_asserted = asserted;
        if asserted && !self.estop_latched {
            self.estop_latched = true;
            let changed = self.phase != Phase::Stopped;
            self.phase = Phase::Stopped;
            self.stop_reason = Some("e-stop".into());
            return changed;
        }
        false
    }

    /// STOPPED → IDLE, clearing the e-stop latch; refused while the e-stop is asserted.
    /// In any other phase it is a no-op that succeeds (nothing to reset).
    pub fn reset(&mut self) -> Result<Phase, Refusal> {
        if self.estop_asserted {
            return Err(self.refuse(
                Request::Reset,
                "the e-stop is still asserted on /cpr/estop: release it first",
            ));
        }
        if self.phase == Phase::Stopped {
            self.phase = Phase::Idle;
            self.estop_latched = false;
            self.start_locked = false;
            self.stop_reason = None;
        }
        Ok(self.phase)
    }

    /// Dispatches a request (`start` assumes a mode with a start position and no extra check).
    pub fn request(&mut self, request: Request) -> Result<Phase, Refusal> {
        match request {
            Request::Adjust => self.adjust(),
            Request::LockStart => self.lock_start(),
            Request::Start => self.start(true, || Ok(())),
            Request::Pause => self.pause(),
            Request::Resume => self.resume(),
            Request::Stop => self.stop("stop requested"),
            Request::Reset => self.reset(),
        }
    }
}
