//! The bridge's parameters (declared with ranges; read once at start-up, except
//! `torque_limit`, which can be changed at run time).

use super::{SessionConfig, RECOVERY_INTERVAL_S, RESYNC_AFTER_TIMEOUTS};
use cpr_params::{ParamValue, ParameterDeclaration};
use std::path::PathBuf;
use std::time::Duration;

/// Serial parity (8 data bits, 1 stop bit either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parity {
    None,
    Even,
    Odd,
}

impl Parity {
    /// `none` | `even` | `odd`.
    pub fn parse(text: &str) -> Option<Parity> {
        match text {
            "none" => Some(Parity::None),
            "even" => Some(Parity::Even),
            "odd" => Some(Parity::Odd),
            _ => None,
        }
    }

    /// Bits per byte on the wire (start + 8 + parity + stop).
    pub fn bits_per_byte(self) -> u32 {
        match self {
            Parity::None => dct0040_protocol::BITS_PER_BYTE_8N1,
            _ => dct0040_protocol::BITS_PER_BYTE_8E1,
        }
    }
}

/// Where the computed-torque controller runs (`controller` parameter).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerForm {
    /// In its own process (`cpr-controller`): joint states out and effort commands in over
    /// DDS, two hops per cycle.
    Separate,
    /// In the bridge's serial thread: each State reply goes through the controller core and
    /// its torque is the next `SetTorques`, no DDS hop on the torque path; the node
    /// `/cpr/cpr_controller` is served from the bridge process.
    Composed,
}

impl ControllerForm {
    /// `separate` | `composed`.
    pub fn parse(text: &str) -> Option<ControllerForm> {
        match text {
            "separate" => Some(ControllerForm::Separate),
            "composed" => Some(ControllerForm::Composed),
            _ => None,
        }
    }

    /// The parameter's value.
    pub fn name(self) -> &'static str {
        match self {
            ControllerForm::Separate => "separate",
            ControllerForm::Composed => "composed",
        }
    }
}

/// Everything the bridge needs, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeConfig {
    pub port: PathBuf,
    pub baud_rate: u32,
    pub parity: Parity,
    /// Reply timeout, measured from the end of writing the request.
    pub timeout: Duration,
    pub rs485_address: u8,
    /// Wait after a request is written before reading the reply.
    pub turnaround: Duration,
    pub rate_hz: f64,
    pub counts_per_revolution: u32,
    pub command_timeout_cycles: u32,
    pub torque_limit: f64,
    pub auto_enable: bool,
    pub drive_watchdog_us: u32,
    pub reconnect_min: Duration,
    pub reconnect_max: Duration,
    /// SCHED_FIFO priority of the serial thread (0: normal scheduling).
    pub realtime_priority: i32,
    /// After start, a drive that has not answered yet (or is still being set up) is
    /// reported as INFO "waiting for the drive" for this long, then as ERROR
    /// ([`super::report::waiting_for_drive`]).
    pub startup_grace: Duration,
    /// Where the controller runs.
    pub controller: ControllerForm,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` at start (a warning when not permitted).
    pub lock_memory: bool,
    /// Wait unconfigured for a lifecycle manager (`true`), or take configure and activate
    /// at start without waiting on the drive (`false`, the default).
    pub managed: bool,
    /// How long configure and activate wait for the drive before they fail.
    pub transition_timeout: Duration,
    /// The CPUs the serial thread may run on (`sched_setaffinity`); empty: any.
    pub cpu_affinity: Vec<usize>,
}

impl Default for BridgeConfig {
    fn default() -> Self {
        BridgeConfig {
            port: PathBuf::from("/dev/ttyUSB0"),
            baud_rate: 1_000_000,
            parity: Parity::None,
            timeout: Duration::from_millis(2),
            rs485_address: 1,
            turnaround: Duration::ZERO,
            rate_hz: 1000.0,
            counts_per_revolution: 16_384,
            command_timeout_cycles: 3,
            torque_limit: crate::robot::PROTOTYPE_TORQUE_LIMIT,
            auto_enable: true,
            drive_watchdog_us: 5_000,
            reconnect_min: Duration::from_millis(100),
            reconnect_max: Duration::from_secs(2),
            realtime_priority: 0,
            startup_grace: Duration::from_secs_f64(super::report::STARTUP_GRACE_S),
            controller: ControllerForm::Separate,
            lock_memory: false,
            managed: false,
            transition_timeout: Duration::from_secs(3),
            cpu_affinity: Vec::new(),
        }
    }
}

impl BridgeConfig {
    /// Control period.
    pub fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.rate_hz)
    }

    /// The settings of the per-cycle drive logic ([`DriveSession`]), with the default
    /// recovery interval and resync threshold.
    ///
    /// [`DriveSession`]: super::DriveSession
    pub fn session_config(&self) -> SessionConfig {
        SessionConfig {
            drive_watchdog_us: self.drive_watchdog_us,
            command_timeout_cycles: self.command_timeout_cycles,
            rate_hz: self.rate_hz,
            counts_per_revolution: self.counts_per_revolution,
            recovery_interval_s: RECOVERY_INTERVAL_S,
            resync_after_timeouts: RESYNC_AFTER_TIMEOUTS,
        }
    }
}

/// The parameter declarations (names, defaults, ranges, descriptions).
pub fn declarations() -> Vec<ParameterDeclaration> {
    let d = BridgeConfig::default();
    vec![
        ParameterDeclaration::new("port", "/dev/ttyUSB0")
            .description("serial device of the RS485 adapter (or the simulator's --link path)")
            .read_only(),
        ParameterDeclaration::new("baud_rate", i64::from(d.baud_rate))
            .description("serial baud rate")
            .integer_range(1_200, 12_000_000, 0)
            .read_only(),
        ParameterDeclaration::new("parity", "none")
            .description("serial parity: none | even | odd (8 data bits, 1 stop bit)")
            .read_only(),
        ParameterDeclaration::new("timeout", d.timeout.as_secs_f64())
            .description("reply timeout after a request has been written (s)")
            .float_range(0.0001, 1.0, 0.0)
            .read_only(),
        ParameterDeclaration::new("rs485_address", i64::from(d.rs485_address))
            .description("RS485 address of the drive (1..247)")
            .integer_range(1, 247, 0)
            .read_only(),
        ParameterDeclaration::new("turnaround", 0.0)
            .description("half-duplex turnaround wait after writing a request, before reading (s)")
            .float_range(0.0, 0.01, 0.0)
            .read_only(),
        ParameterDeclaration::new("rate_hz", d.rate_hz)
            .description("control rate: request/reply cycles and joint_states per second (Hz)")
            .float_range(1.0, 5000.0, 0.0)
            .read_only(),
        ParameterDeclaration::new("counts_per_revolution", i64::from(d.counts_per_revolution))
            .description("encoder counts per screw revolution")
            .integer_range(1, i64::from(i32::MAX), 0)
            .read_only(),
        ParameterDeclaration::new(
            "command_timeout_cycles",
            i64::from(d.command_timeout_cycles),
        )
        .description("effort commands older than this many cycles are replaced by zero torque")
        .integer_range(1, 100_000, 0)
        .read_only(),
        ParameterDeclaration::new("torque_limit", d.torque_limit)
            .description("per-axis torque saturation (N m); changeable at run time")
            .float_range(0.0, 100.0, 0.0),
        ParameterDeclaration::new("auto_enable", d.auto_enable)
            .description("enable the drive at start-up (otherwise wait for ~/enable)")
            .read_only(),
        ParameterDeclaration::new("drive_watchdog", 0.005)
            .description("drive-side command watchdog configured at start-up (s, 0.0001..1)")
            .float_range(0.0001, 1.0, 0.0)
            .read_only(),
        ParameterDeclaration::new("reconnect_min", d.reconnect_min.as_secs_f64())
            .description("first reconnect delay after the port vanished (s)")
            .float_range(0.001, 60.0, 0.0)
            .read_only(),
        ParameterDeclaration::new("reconnect_max", d.reconnect_max.as_secs_f64())
            .description("longest reconnect delay of the exponential backoff (s)")
            .float_range(0.001, 600.0, 0.0)
            .read_only(),
        ParameterDeclaration::new("realtime_priority", 0i64)
            .description("SCHED_FIFO priority of the serial thread, 1..99 (0: normal scheduling)")
            .integer_range(0, 99, 0)
            .read_only(),
        ParameterDeclaration::new("startup_grace", d.startup_grace.as_secs_f64())
            .description(
                "after start, a drive that has not answered yet is INFO 'waiting for the drive' \
                 for this long, ERROR after it (s); one that answered and then stopped is ERROR at once",
            )
            .float_range(0.0, 60.0, 0.0)
            .read_only(),
        ParameterDeclaration::new("controller", d.controller.name())
            .description(
                "where the controller runs: separate (the cpr-controller process, over DDS) | \
                 composed (in the serial thread: the torque of each State reply is the next \
                 SetTorques, no DDS hop; serves /cpr/cpr_controller from this process)",
            )
            .read_only(),
        ParameterDeclaration::new("cpu_affinity", Vec::<i64>::new())
            .description(
                "the CPUs the serial thread may run on, e.g. [1] (sched_setaffinity; a warning \
                 when refused); empty: any CPU",
            )
            .read_only(),
        ParameterDeclaration::new("lock_memory", d.lock_memory)
            .description(
                "mlockall(MCL_CURRENT|MCL_FUTURE) at start, so no page fault can stall a cycle \
                 (needs CAP_IPC_LOCK or an unlimited RLIMIT_MEMLOCK; a warning otherwise)",
            )
            .read_only(),
        ParameterDeclaration::new("managed", d.managed)
            .description(
                "managed node: start unconfigured and wait for lifecycle transitions \
                 (<node>/change_state); false: configure and activate at start",
            )
            .read_only(),
        ParameterDeclaration::new("transition_timeout", d.transition_timeout.as_secs_f64())
            .description(
                "how long configure (port open, watchdog acknowledged) and activate (drive \
                 enabled) wait for the drive before they fail (s)",
            )
            .float_range(0.1, 60.0, 0.0)
            .read_only(),
    ]
}

/// Builds the configuration from parameter values; the error is one line naming the
/// parameter, the value and why.
pub fn from_lookup(get: impl Fn(&str) -> Option<ParamValue>) -> Result<BridgeConfig, String> {
    let d = BridgeConfig::default();
    let f = |name: &str, default: f64| -> Result<f64, String> {
        match get(name) {
            None => Ok(default),
            // A double only, as rclcpp: an integer is refused for a double parameter.
            Some(ParamValue::Double(x)) if x.is_finite() => Ok(x),
            Some(ParamValue::Integer(_)) => Err(format!(
                "parameter '{name}' has invalid type: expected [double] got [integer]"
            )),
            Some(v) => Err(format!("parameter '{name}': {v:?} is not a finite number")),
        }
    };
    let i = |name: &str, default: i64| -> Result<i64, String> {
        match get(name) {
            None => Ok(default),
            Some(v) => v
                .as_i64()
                .ok_or_else(|| format!("parameter '{name}': {v:?} is not an integer")),
        }
    };
    let secs = |name: &str, x: f64| -> Result<Duration, String> {
        Duration::try_from_secs_f64(x)
            .map_err(|_| format!("parameter '{name}': {x} is not a duration in seconds"))
    };
    let port = match get("port") {
        None => d.port.clone(),
        Some(v) => match v.as_str() {
            Some(s) if !s.trim().is_empty() => PathBuf::from(s),
            _ => return Err(format!("parameter 'port': {v:?} is not a device path")),
        },
    };
    let parity = match get("parity") {
        None => Parity::None,
        Some(v) => v
            .as_str()
            .and_then(Parity::parse)
            .ok_or_else(|| format!("parameter 'parity': {v:?} is not one of none, even, odd"))?,
    };
    let baud = i("baud_rate", i64::from(d.baud_rate))?;
    let baud_rate = u32::try_from(baud)
        .ok()
        .filter(|b| *b >= 1)
        .ok_or_else(|| format!("parameter 'baud_rate': {baud} is not a baud rate"))?;
    let address = i("rs485_address", 1)?;
    let rs485_address = u8::try_from(address)
        .ok()
        .filter(|a| (1..=247).contains(a))
        .ok_or_else(|| format!("parameter 'rs485_address': {address} is not in 1..247"))?;
    let rate_hz = f("rate_hz", d.rate_hz)?;
    if rate_hz <= 0.0 {
        return Err(format!("parameter 'rate_hz': {rate_hz} must be positive"));
    }
    let cpr = i("counts_per_revolution", i64::from(d.counts_per_revolution))?;
    let counts_per_revolution = u32::try_from(cpr)
        .ok()
        .filter(|c| *c >= 1)
        .ok_or_else(|| format!("parameter 'counts_per_revolution': {cpr} must be positive"))?;
    let cycles = i("command_timeout_cycles", 3)?;
    let command_timeout_cycles = u32::try_from(cycles)
        .ok()
        .filter(|c| *c >= 1)
        .ok_or_else(|| format!("parameter 'command_timeout_cycles': {cycles} must be ≥ 1"))?;
    let torque_limit = f("torque_limit", d.torque_limit)?;
    if torque_limit < 0.0 {
        return Err(format!(
            "parameter 'torque_limit': {torque_limit} must not be negative"
        ));
    }
    let auto_enable = match get("auto_enable") {
        None => d.auto_enable,
        Some(v) => v
            .as_bool()
            .ok_or_else(|| format!("parameter 'auto_enable': {v:?} is not a boolean"))?,
    };
    let watchdog = f("drive_watchdog", 0.005)?;
    let watchdog_us = (watchdog * 1e6).round();
    let range =
        f64::from(dct0040_protocol::WATCHDOG_MIN_US)..=f64::from(dct0040_protocol::WATCHDOG_MAX_US);
    if !range.contains(&watchdog_us) {
        return Err(format!(
            "parameter 'drive_watchdog': {watchdog} s is outside 0.0001..1 s"
        ));
    }
    let timeout = secs("timeout", f("timeout", d.timeout.as_secs_f64())?)?;
    if timeout.is_zero() {
        return Err("parameter 'timeout': must be positive".into());
    }
    let turnaround = secs("turnaround", f("turnaround", 0.0)?)?;
    let reconnect_min = secs("reconnect_min", f("reconnect_min", 0.1)?)?;
    let reconnect_max = secs("reconnect_max", f("reconnect_max", 2.0)?)?;
    if reconnect_min.is_zero() {
        return Err("parameter 'reconnect_min': must be positive".into());
    }
    if reconnect_max < reconnect_min {
        return Err(format!(
            "parameter 'reconnect_max': {} s is below reconnect_min ({} s)",
            reconnect_max.as_secs_f64(),
            reconnect_min.as_secs_f64()
        ));
    }
    let priority = i("realtime_priority", 0)?;
    let realtime_priority = i32::try_from(priority)
        .ok()
        .filter(|p| (0..=99).contains(p))
        .ok_or_else(|| format!("parameter 'realtime_priority': {priority} is not in 0..99"))?;
    let startup_grace = secs(
        "startup_grace",
        f("startup_grace", d.startup_grace.as_secs_f64())?,
    )?;
    let controller = match get("controller") {
        None => d.controller,
        Some(v) => v.as_str().and_then(ControllerForm::parse).ok_or_else(|| {
            format!("parameter 'controller': {v:?} is not one of separate, composed")
        })?,
    };
    let lock_memory = match get("lock_memory") {
        None => d.lock_memory,
        Some(v) => v
            .as_bool()
            .ok_or_else(|| format!("parameter 'lock_memory': {v:?} is not a boolean"))?,
    };
    let managed = match get("managed") {
        None => d.managed,
        Some(v) => v
            .as_bool()
            .ok_or_else(|| format!("parameter 'managed': {v:?} is not a boolean"))?,
    };
    let transition_timeout = secs(
        "transition_timeout",
        f("transition_timeout", d.transition_timeout.as_secs_f64())?,
    )?;
    if transition_timeout.is_zero() {
        return Err("parameter 'transition_timeout': must be positive".into());
    }
    let cpu_affinity = match get("cpu_affinity") {
        None => d.cpu_affinity.clone(),
        Some(ParamValue::IntegerArray(cpus)) => {
            let mut out = Vec::with_capacity(cpus.len());
            for &cpu in &cpus {
                let Some(c) = usize::try_from(cpu).ok().filter(|c| *c < MAX_CPUS) else {
                    return Err(format!(
                        "parameter 'cpu_affinity': CPU {cpu} is not in 0..{MAX_CPUS}"
                    ));
                };
                if out.contains(&c) {
                    return Err(format!(
                        "parameter 'cpu_affinity': CPU {cpu} is listed twice"
                    ));
                }
                out.push(c);
            }
            out
        }
        Some(v) => {
            return Err(format!(
                "parameter 'cpu_affinity': {v:?} is not a list of CPU numbers"
            ))
        }
    };
    Ok(BridgeConfig {
        port,
        baud_rate,
        parity,
        timeout,
        rs485_address,
        turnaround,
        rate_hz,
        counts_per_revolution,
        command_timeout_cycles,
        torque_limit,
        auto_enable,
        drive_watchdog_us: watchdog_us as u32,
        reconnect_min,
        reconnect_max,
        realtime_priority,
        startup_grace,
        controller,
        lock_memory,
        managed,
        transition_timeout,
        cpu_affinity,
    })
}

/// CPU numbers `cpu_affinity` may name (the size of Linux's `cpu_set_t`).
pub const MAX_CPUS: usize = 1024;

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn with(pairs: &[(&str, ParamValue)]) -> Result<BridgeConfig, String> {
        let map: BTreeMap<String, ParamValue> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        from_lookup(|name| map.get(name).cloned())
    }

    #[test]
    fn defaults_match_the_declarations() {
        let from_decls: BTreeMap<String, ParamValue> = declarations()
            .into_iter()
            .map(|d| (d.name, d.default))
            .collect();
        let c = from_lookup(|n| from_decls.get(n).cloned()).unwrap();
        assert_eq!(c, BridgeConfig::default());
        assert_eq!(c.drive_watchdog_us, 5000);
        assert_eq!(c.period(), Duration::from_millis(1));
    }

    #[test]
    fn bad_values_name_the_parameter() {
        let e = with(&[("parity", "mark".into())]).unwrap_err();
        assert!(e.contains("'parity'") && e.contains("mark"), "{e}");
        assert_eq!(
            with(&[("parity", "even".into())]).unwrap().parity,
            Parity::Even
        );
        let e = with(&[("reconnect_min", 3.0.into()), ("reconnect_max", 1.0.into())]).unwrap_err();
        assert!(e.contains("reconnect_max"), "{e}");
        let e = with(&[("port", "".into())]).unwrap_err();
        assert!(e.contains("'port'"), "{e}");
        let e = with(&[("drive_watchdog", 2.0.into())]).unwrap_err();
        assert!(e.contains("drive_watchdog"), "{e}");
        let e = with(&[("rs485_address", 0i64.into())]).unwrap_err();
        assert!(e.contains("rs485_address"), "{e}");
        let e = with(&[("torque_limit", 1i64.into())]).unwrap_err();
        assert!(e.contains("'torque_limit' has invalid type"), "{e}");
        let e = with(&[("startup_grace", (-1.0).into())]).unwrap_err();
        assert!(e.contains("startup_grace"), "{e}");
        assert_eq!(
            with(&[("startup_grace", 0.5.into())])
                .unwrap()
                .startup_grace,
            Duration::from_millis(500)
        );
        assert_eq!(
            with(&[("cpu_affinity", vec![1i64, 0].into())])
                .unwrap()
                .cpu_affinity,
            [1, 0]
        );
        for bad in [vec![-1i64], vec![1024], vec![1, 1]] {
            let e = with(&[("cpu_affinity", bad.clone().into())]).unwrap_err();
            assert!(e.contains("'cpu_affinity'"), "{bad:?}: {e}");
        }
        let e = with(&[("cpu_affinity", 1i64.into())]).unwrap_err();
        assert!(e.contains("not a list of CPU numbers"), "{e}");
    }

    #[test]
    fn the_controller_form_is_separate_unless_composed_is_asked_for() {
        assert_eq!(with(&[]).unwrap().controller, ControllerForm::Separate);
        assert_eq!(
            with(&[("controller", "composed".into())])
                .unwrap()
                .controller,
            ControllerForm::Composed
        );
        let e = with(&[("controller", "inline".into())]).unwrap_err();
        assert!(e.contains("'controller'") && e.contains("inline"), "{e}");
        let e = with(&[("lock_memory", "yes please".into())]).unwrap_err();
        assert!(e.contains("'lock_memory'"), "{e}");
    }

    #[test]
    fn the_bridge_is_unmanaged_unless_asked() {
        assert!(!with(&[]).unwrap().managed);
        assert!(with(&[("managed", true.into())]).unwrap().managed);
        let e = with(&[("managed", "yes".into())]).unwrap_err();
        assert!(e.contains("'managed'"), "{e}");
        let e = with(&[("transition_timeout", 0.0.into())]).unwrap_err();
        assert!(e.contains("'transition_timeout'"), "{e}");
    }
}
