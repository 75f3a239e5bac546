//! The pure part of `cpr-teleop`: bytes from the terminal → keys → actions, and the jog
//! state machine that turns them into /cpr/teleop/cmd_vel commands. No I/O, no clocks:
//! the caller passes the time (s, any monotonic clock).

use std::fmt;

/// A key as the terminal sends it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    Char(char),
    Up,
    Down,
    Left,
    Right,
    PageUp,
    PageDown,
}

/// Splits terminal bytes into keys: printable ASCII and the VT100 arrow / page sequences
/// (`ESC [ A`..`D`, `ESC [ 5 ~`, `ESC [ 6 ~`, also `ESC O A`..`D`). Other bytes are dropped.
#[derive(Debug, Default, Clone)]
pub struct KeyDecoder {
    pending: Vec<u8>,
}

impl KeyDecoder {
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Key> {
        let mut keys = Vec::new();
        for &b in bytes {
            if self.pending.is_empty() {
                if b == 0x1b {
                    self.pending.push(b);
                } else if (0x20..0x7f).contains(&b) || b == 0x03 || b == 0x04 {
                    keys.push(Key::Char(b as char));
                }
                continue;
            }
            self.pending.push(b);
            let key = match self.pending.as_slice() {
                [0x1b, b'[' | b'O'] | [0x1b, b'[', b'5' | b'6'] => continue,
                [0x1b, b'[' | b'O', b'A'] => Some(Key::Up),
                [0x1b, b'[' | b'O', b'B'] => Some(Key::Down),
                [0x1b, b'[' | b'O', b'C'] => Some(Key::Right),
                [0x1b, b'[' | b'O', b'D'] => Some(Key::Left),
                [0x1b, b'[', b'5', b'~'] => Some(Key::PageUp),
                [0x1b, b'[', b'6', b'~'] => Some(Key::PageDown),
                _ => None,
            };
            if let Some(k) = key {
                keys.push(k);
            }
            self.pending.clear();
        }
        keys
    }
}

/// Jog axes and directions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    PlusX,
    MinusX,
    PlusY,
    MinusY,
    /// Up, away from the chest.
    PlusZ,
    /// Down, towards the chest.
    MinusZ,
}

impl Direction {
    pub fn unit(self) -> [f64; 3] {
        match self {
            Direction::PlusX => [1.0, 0.0, 0.0],
            Direction::MinusX => [-1.0, 0.0, 0.0],
            Direction::PlusY => [0.0, 1.0, 0.0],
            Direction::MinusY => [0.0, -1.0, 0.0],
            Direction::PlusZ => [0.0, 0.0, 1.0],
            Direction::MinusZ => [0.0, 0.0, -1.0],
        }
    }
}

/// A trajectory service (std_srvs/Trigger in the node's namespace).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Service {
    Adjust,
    LockStart,
    Start,
    Pause,
    Resume,
    Stop,
    Reset,
}

impl Service {
    pub fn name(self) -> &'static str {
        match self {
            Service::Adjust => "adjust",
            Service::LockStart => "lock_start",
            Service::Start => "start",
            Service::Pause => "pause",
            Service::Resume => "resume",
            Service::Stop => "stop",
            Service::Reset => "reset",
        }
    }
}

/// What a key asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    Jog(Direction),
    Faster,
    Slower,
    /// Stop jogging now.
    Halt,
    Call(Service),
    /// Pause while compressing, resume while paused.
    PauseResume,
    EStop,
    /// Withdraw this tool's own e-stop (publish false); the nodes stay latched until reset.
    ReleaseEStop,
    /// Select a compression mode: /cpr/set_mode (cpr_msgs/srv/SetMode) with this name.
    SetMode(&'static str),
    Quit,
}

/// The mode keys: digit → the `set_mode` name (the names cpr-trajectory accepts; its
/// `mode` parameter and `CprStatus.mode` use the same text).
pub const MODE_KEYS: [(char, &str); 5] = [
    ('1', "continuous"),
    ('2', "30:2"),
    ('3', "15:2"),
    ('4', "paper-trajectory"),
    ('0', "idle"),
];

/// The key map (as teleop_twist_keyboard: letters, plus arrows and page keys).
pub fn action_for(key: Key) -> Option<Action> {
    use Action::*;
    use Direction::*;
    Some(match key {
        Key::Char('d') | Key::Right => Jog(PlusX),
        Key::Char('a') | Key::Left => Jog(MinusX),
        Key::Char('w') | Key::Up => Jog(PlusY),
        Key::Char('s') | Key::Down => Jog(MinusY),
        Key::Char('r') | Key::PageUp => Jog(PlusZ),
        Key::Char('f') | Key::PageDown => Jog(MinusZ),
        Key::Char('+') | Key::Char('=') => Faster,
        Key::Char('-') | Key::Char('_') => Slower,
        Key::Char(' ') | Key::Char('k') => Halt,
        Key::Char('j') => Call(Service::Adjust),
        Key::Char('l') => Call(Service::LockStart),
        Key::Char('g') => Call(Service::Start),
        Key::Char('p') => PauseResume,
        Key::Char('x') => Call(Service::Stop),
        Key::Char('n') => Call(Service::Reset),
        Key::Char('e') => EStop,
        Key::Char('E') => ReleaseEStop,
        Key::Char('q') | Key::Char('\u{3}') | Key::Char('\u{4}') => Quit,
        Key::Char(c) => SetMode(MODE_KEYS.iter().find(|(k, _)| *k == c)?.1),
    })
}

/// The help text shown at start.
pub const HELP: &str = "\
cpr-teleop: jog the CPR platform (trajectory in IDLE or ADJUST)
  d/a or →/←   ±x        w/s or ↑/↓   ±y        r/f or PgUp/PgDn   up/down (z)
  + / -        speed up / down          space or k   stop
  1 continuous   2 30:2   3 15:2   4 paper-trajectory   0 idle   (mode: set_mode)
  j adjust   l lock start position   g start compressions   p pause/resume
  x stop (retract)   n reset   e E-STOP   E withdraw this tool's E-STOP   q quit
  (hold a key: motion stops when no key came for the key timeout)";

/// Jog settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JogSettings {
    /// Initial speed (m/s).
    pub speed: f64,
    /// Speed range (m/s).
    pub min_speed: f64,
    pub max_speed: f64,
    /// Factor per speed step.
    pub speed_step: f64,
    /// Motion stops when no motion key came for this long (s).
    pub key_timeout: f64,
}

impl Default for JogSettings {
    fn default() -> Self {
        JogSettings {
            speed: 0.005,
            min_speed: 0.0005,
            max_speed: 0.02,
            speed_step: 1.5,
            key_timeout: 0.5,
        }
    }
}

/// A velocity to publish on cmd_vel (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Velocity(pub [f64; 3]);

impl Velocity {
    pub const ZERO: Velocity = Velocity([0.0; 3]);
}

impl fmt::Display for Velocity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x, y, z] = self.0;
        write!(f, "({:.1}, {:.1}, {:.1}) mm/s", x * 1e3, y * 1e3, z * 1e3)
    }
}

/// The jog state: which direction is held, since when, at what speed.
#[derive(Debug, Clone, PartialEq)]
pub struct Jogger {
    pub settings: JogSettings,
    speed: f64,
    active: Option<(Direction, f64)>,
    stop_pending: bool,
}

impl Jogger {
    pub fn new(settings: JogSettings) -> Self {
        Jogger {
            speed: settings.speed.clamp(settings.min_speed, settings.max_speed),
            settings,
            active: None,
            stop_pending: false,
        }
    }

    pub fn speed(&self) -> f64 {
        self.speed
    }

    pub fn direction(&self) -> Option<Direction> {
        self.active.map(|(d, _)| d)
    }

    /// A motion key at time t (a repeat of the held key keeps the jog alive).
    pub fn jog(&mut self, t: f64, direction: Direction) {
        self.active = Some((direction, t));
        self.stop_pending = false;
    }

    pub fn faster(&mut self) {
        self.speed = (self.speed * self.settings.speed_step).min(self.settings.max_speed);
    }

    pub fn slower(&mut self) {
        self.speed = (self.speed / self.settings.speed_step).max(self.settings.min_speed);
    }

    /// Stop now: one zero command follows, then nothing.
    pub fn halt(&mut self) {
        if self.active.take().is_some() {
            self.stop_pending = true;
        }
    }

    /// The command due at time t (called at the publish rate): the jog velocity while a
    /// motion key is fresh, one zero after it stops, then None (publish nothing).
    pub fn tick(&mut self, t: f64) -> Option<Velocity> {
        if let Some((_, last)) = self.active {
            if t - last > self.settings.key_timeout {
                self.halt();
            }
        }
        match self.active {
            Some((d, _)) => {
                let u = d.unit();
                Some(Velocity([
                    u[0] * self.speed,
                    u[1] * self.speed,
                    u[2] * self.speed,
                ]))
            }
            None if self.stop_pending => {
                self.stop_pending = false;
                Some(Velocity::ZERO)
            }
            None => None,
        }
    }
}

/// The service for pause/resume given the trajectory's phase.
pub fn pause_or_resume(phase: &str) -> Option<Service> {
    match phase {
        "ACTIVE" => Some(Service::Pause),
        "PAUSED" => Some(Service::Resume),
        _ => None,
    }
}

/// The status line: position (mm), phase, mode, jog state, speed.
pub fn status_line(
    position: Option<[f64; 3]>,
    phase: &str,
    mode: &str,
    jogger: &Jogger,
    estop: bool,
    last_message: &str,
) -> String {
    let pos = match position {
        Some([x, y, z]) => format!(
            "x {:+7.1}  y {:+7.1}  z {:+7.1} mm",
            x * 1e3,
            y * 1e3,
            z * 1e3
        ),
        None => "position unknown".to_string(),
    };
    let jog = match jogger.direction() {
        Some(d) => format!("jog {d:?}"),
        None => "still".to_string(),
    };
    format!(
        "{pos} | {} | mode {} | {jog} | speed {:.1} mm/s{}{}",
        if phase.is_empty() { "phase ?" } else { phase },
        if mode.is_empty() { "?" } else { mode },
        jogger.speed() * 1e3,
        if estop { " | E-STOP" } else { "" },
        if last_message.is_empty() {
            String::new()
        } else {
            format!(" | {last_message}")
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_decode_into_keys_including_arrow_and_page_sequences() {
        let mut d = KeyDecoder::default();
        assert_eq!(
            d.feed(b"r\x1b[A\x1b[5~f\x1b[6~\x1bOD\x01\n "),
            vec![
                Key::Char('r'),
                Key::Up,
                Key::PageUp,
                Key::Char('f'),
                Key::PageDown,
                Key::Left,
                Key::Char(' ')
            ]
        );
        // A sequence split over two reads.
        assert_eq!(d.feed(b"\x1b["), vec![]);
        assert_eq!(d.feed(b"B"), vec![Key::Down]);
        // An unknown sequence is dropped, what follows is not.
        assert_eq!(d.feed(b"\x1b[Zq"), vec![Key::Char('q')]);
    }

    #[test]
    fn keys_map_to_actions() {
        assert_eq!(
            action_for(Key::Char('r')),
            Some(Action::Jog(Direction::PlusZ))
        );
        assert_eq!(
            action_for(Key::PageDown),
            Some(Action::Jog(Direction::MinusZ))
        );
        assert_eq!(action_for(Key::Left), Some(Action::Jog(Direction::MinusX)));
        assert_eq!(
            action_for(Key::Char('w')),
            Some(Action::Jog(Direction::PlusY))
        );
        assert_eq!(action_for(Key::Char(' ')), Some(Action::Halt));
        assert_eq!(
            action_for(Key::Char('l')),
            Some(Action::Call(Service::LockStart))
        );
        assert_eq!(
            action_for(Key::Char('g')),
            Some(Action::Call(Service::Start))
        );
        assert_eq!(action_for(Key::Char('e')), Some(Action::EStop));
        assert_eq!(action_for(Key::Char('E')), Some(Action::ReleaseEStop));
        assert_eq!(action_for(Key::Char('\u{3}')), Some(Action::Quit));
        assert_eq!(action_for(Key::Char('z')), None);
        assert_eq!(pause_or_resume("ACTIVE"), Some(Service::Pause));
        assert_eq!(pause_or_resume("PAUSED"), Some(Service::Resume));
        assert_eq!(pause_or_resume("IDLE"), None);
    }

    #[test]
    fn jog_runs_while_keys_repeat_and_stops_with_one_zero() {
        let mut j = Jogger::new(JogSettings::default());
        assert_eq!(j.tick(0.0), None, "nothing before a key");
        j.jog(0.0, Direction::MinusZ);
        assert_eq!(j.tick(0.05), Some(Velocity([0.0, 0.0, -0.005])));
        // Key repeat every 0.1 s keeps it going past the timeout from the first press.
        for k in 1..10 {
            j.jog(k as f64 * 0.1, Direction::MinusZ);
            assert!(j.tick(k as f64 * 0.1 + 0.05).is_some());
        }
        // Last key at 0.9 s: still moving at 1.35, stopped (one zero) after 1.4, then quiet.
        assert!(j.tick(1.35).is_some_and(|v| v.0[2] < 0.0));
        assert_eq!(j.tick(1.45), Some(Velocity::ZERO));
        assert_eq!(j.tick(1.5), None);
        assert_eq!(j.tick(5.0), None);
        // A stop key stops at once.
        j.jog(6.0, Direction::PlusX);
        j.halt();
        assert_eq!(j.tick(6.01), Some(Velocity::ZERO));
        assert_eq!(j.tick(6.02), None);
        // Halting while still does not publish a zero.
        j.halt();
        assert_eq!(j.tick(6.03), None);
        // Another direction key switches direction.
        j.jog(7.0, Direction::PlusZ);
        j.jog(7.1, Direction::MinusY);
        assert_eq!(j.tick(7.1), Some(Velocity([0.0, -0.005, 0.0])));
    }

    #[test]
    fn speed_steps_are_bounded() {
        let mut j = Jogger::new(JogSettings::default());
        j.faster();
        assert!((j.speed() - 0.0075).abs() < 1e-12);
        for _ in 0..20 {
            j.faster();
        }
        assert_eq!(j.speed(), 0.02, "capped at the trajectory's jog limit");
        for _ in 0..40 {
            j.slower();
        }
        assert_eq!(j.speed(), 0.0005);
        let line = status_line(
            Some([0.0, 0.001, -0.1245]),
            "ADJUST",
            "30:2",
            &j,
            true,
            "locked",
        );
        assert!(
            line.contains("z  -124.5 mm")
                && line.contains("ADJUST")
                && line.contains("mode 30:2")
                && line.contains("E-STOP"),
            "{line}"
        );
        let unknown = status_line(None, "", "", &j, false, "");
        assert!(unknown.contains("phase ? | mode ?"), "{unknown}");
    }

    #[test]
    fn digit_keys_select_the_modes_the_trajectory_accepts() {
        assert_eq!(
            action_for(Key::Char('1')),
            Some(Action::SetMode("continuous"))
        );
        assert_eq!(action_for(Key::Char('2')), Some(Action::SetMode("30:2")));
        assert_eq!(action_for(Key::Char('3')), Some(Action::SetMode("15:2")));
        assert_eq!(
            action_for(Key::Char('4')),
            Some(Action::SetMode("paper-trajectory"))
        );
        assert_eq!(action_for(Key::Char('0')), Some(Action::SetMode("idle")));
        assert_eq!(action_for(Key::Char('5')), None);
        // Every name is one cpr-trajectory's set_mode accepts, and every one it accepts has a key.
        let mut names: Vec<&str> = MODE_KEYS.iter().map(|(_, n)| *n).collect();
        let mut accepted = cpr_cores::vocabulary::MODE_NAMES.to_vec();
        names.sort_unstable();
        accepted.sort_unstable();
        assert_eq!(names, accepted);
        for (_, name) in MODE_KEYS {
            assert!(cpr_cores::vocabulary::Mode::parse(name).is_some(), "{name}");
        }
        // The help text lists each key with its mode.
        for (key, name) in MODE_KEYS {
            assert!(HELP.contains(&format!("{key} {name}")), "{key} {name}");
        }
    }
}
