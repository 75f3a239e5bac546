//! The DDS side of the bridge: /cpr/effort_command and /cpr/estop in, /cpr/joint_states and
//! /diagnostics out, the `~/enable` service. It never touches the serial port; it reads
//! and writes the latest-value slots of [`Shared`]. In the composed form (`composed.rs`) it
//! does not subscribe to /cpr/effort_command: the torques come from the controller in the
//! serial thread.

use crate::config::{BridgeConfig, ControllerForm};
use crate::lifecycle_node::{self, LifecycleEndpoints, LifecycleShell};
use crate::log_gate::LevelLogGate;
use crate::safety::{staleness_limit, validate_command, Rejection};
use crate::session::report::{waiting_for_drive, CommandEnd};
use crate::shared::{lock, CommandSlot, LinkReport, Shared, StateSample};
use crate::stats::{LoopLatency, Percentiles};
use cpr_cores::bridge::lifecycle::State as LifecycleState;
use cpr_cores::messages::SCREW_JOINTS;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::{Float64MultiArray, Header};
use cpr_msgs::std_srvs::{SetBool, SetBoolResponse};
use cpr_params::ParamValue;
use cpr_ros::{
    time, Diagnostics, EstopInput, EstopVotes, Level, RosNode, StartupError, Status, TopicRole,
    Wire,
};
use dct0040_protocol::{NackCode, StatusBits};
use futures::StreamExt;
use ros2_client::RmwRequestId;
use std::future::Future;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long `~/enable` waits for the drive to reach the requested state.
const ENABLE_WAIT: Duration = Duration::from_millis(1000);

/// The JointState message of a sample.
pub fn joint_state(sample: &StateSample) -> JointState {
    JointState {
        header: Header {
            stamp: time::from_system_time(sample.stamp),
            frame_id: String::new(),
        },
        name: SCREW_JOINTS.iter().map(|n| n.to_string()).collect(),
        position: sample.position.to_vec(),
        velocity: sample.velocity.to_vec(),
        effort: sample.effort.to_vec(),
    }
}

struct PendingEnable {
    id: RmwRequestId,
    want: bool,
    deadline: Instant,
}

/// What the DDS side counts itself.
#[derive(Default)]
struct CommandCounters {
    received: u64,
    rejected: u64,
    last_rejection: Option<Rejection>,
}

/// Runs the DDS side until `shutdown` resolves (SIGINT/SIGTERM: [`cpr_ros::shutdown_signal`],
/// installed by `main` before the serial thread starts).
pub async fn run(
    node: &mut RosNode,
    config: &BridgeConfig,
    shared: Arc<Shared>,
    shutdown: impl Future<Output = ()>,
) -> Result<(), StartupError> {
    let log = node.logger();
    let joint_states = node.publisher::<JointState>("joint_states", TopicRole::Sensor)?;
    let composed = config.controller == ControllerForm::Composed;
    let efforts = if composed {
        None
    } else {
        Some(node.subscription::<Float64MultiArray>("effort_command", TopicRole::Command)?)
    };
    let estop = EstopInput::new(node, "estop")?;
    let mut estop_votes = EstopVotes::default();
    let enable = node.service::<SetBool>("~/enable")?;
    let lifecycle_endpoints = LifecycleEndpoints::new(node)?;
    let mut lifecycle = LifecycleShell::start(
        config.managed,
        config.transition_timeout,
        &shared,
        &lifecycle_endpoints,
        node.logger(),
    );
    let diagnostics = Diagnostics::new(node)?;
    let mut changes = node
        .take_parameter_changes()
        .ok_or_else(|| StartupError::Dds("parameter changes already taken".into()))?;
    log.info(&format!(
        "{} up ({}): port {} at {} baud, {} Hz, torque limit {} N m, drive watchdog {} ms, auto_enable {}, controller {}",
        node.fully_qualified_name(),
        if config.managed { "managed, unconfigured: waiting for change_state" } else { "active" },
        config.port.display(),
        config.baud_rate,
        config.rate_hz,
        config.torque_limit,
        f64::from(config.drive_watchdog_us) / 1000.0,
        config.auto_enable,
        config.controller.name()
    ));

    // No subscription in the composed form: a stream that never yields.
    let effort_stream = futures::stream::iter(efforts.as_ref())
        .map(|e| e.async_stream())
        .flatten()
        .chain(futures::stream::pending());
    tokio::pin!(effort_stream);
    let estop_stream = estop.stream();
    tokio::pin!(estop_stream);
    let enable_stream = enable.receive_request_stream();
    tokio::pin!(enable_stream);
    let change_stream = lifecycle_endpoints.change_state.receive_request_stream();
    tokio::pin!(change_stream);
    let get_state_stream = lifecycle_endpoints.get_state.receive_request_stream();
    tokio::pin!(get_state_stream);
    let states_stream = lifecycle_endpoints
        .get_available_states
        .receive_request_stream();
    tokio::pin!(states_stream);
    let transitions_stream = lifecycle_endpoints
        .get_available_transitions
        .receive_request_stream();
    tokio::pin!(transitions_stream);
    let graph_stream = lifecycle_endpoints
        .get_transition_graph
        .receive_request_stream();
    tokio::pin!(graph_stream);
    tokio::pin!(shutdown);
    let mut diag_tick = tokio::time::interval(Duration::from_secs(1));
    let mut poll_tick = tokio::time::interval(Duration::from_millis(10));
    poll_tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);

    let mut counters = CommandCounters::default();
    let mut latency = LoopLatency::default();
    let started = Instant::now();
    let mut pending: Vec<PendingEnable> = Vec::new();
    let mut reporter = Reporter::new(config.clone());
    let mut last_event_publish = Instant::now()
        .checked_sub(Duration::from_secs(1))
        .unwrap_or_else(Instant::now);
    let mut event_due = false;
    let control = &shared.control;

    loop {
        tokio::select! {
            _ = shared.state_ready.notified() => {
                let sample = *lock(&shared.state);
                if let Some(sample) = sample {
                    let message = joint_state(&sample);
                    latency.state_published(Instant::now());
                    let _ = joint_states.publish(message);
                }
            }
            Some(received) = effort_stream.next() => {
                if let Ok((msg, _)) = received {
                    let now = Instant::now();
                    latency.command_arrived(now);
                    match validate_command(&msg.data) {
                        Ok(torques) => {
                            *lock(&shared.command) = CommandSlot { torques, received: Some(now), rejected: false };
                            counters.received += 1;
                        }
                        Err(why) => {
                            *lock(&shared.command) = CommandSlot { torques: [0.0; 3], received: Some(now), rejected: true };
                            if counters.rejected == 0 || counters.last_rejection != Some(why) {
                                log.warn(&format!("effort command rejected ({why}): zero torque"));
                            }
                            counters.rejected += 1;
                            counters.last_rejection = Some(why);
                            event_due = true;
                        }
                    }
                }
            }
            Some(sample) = estop_stream.next() => {
                if estop_votes.observe(sample) {
                    apply_estop(control, estop_votes.asserted(), &log);
                    event_due = true;
                }
            }
            Some(request) = enable_stream.next() => {
                if let Ok((id, Wire(req))) = request {
                    if req.data && lifecycle.state() != LifecycleState::Active {
                        let _ = enable.send_response(id, Wire(SetBoolResponse {
                            success: false,
                            message: format!("lifecycle state {}: activate first (change_state activate)", lifecycle.state().label()),
                        }));
                    } else if req.data && control.estop_active.load(Ordering::Acquire) {
                        let _ = enable.send_response(id, Wire(SetBoolResponse {
                            success: false,
                            message: "e-stop active: publish false on estop first".into(),
                        }));
                    } else {
                        if req.data {
                            control.estop_latched.store(false, Ordering::Release);
                            control.reset_generation.fetch_add(1, Ordering::AcqRel);
                        }
                        control.enable_requested.store(req.data, Ordering::Release);
                        log.info(if req.data { "enable requested" } else { "disable requested" });
                        pending.push(PendingEnable { id, want: req.data, deadline: Instant::now() + ENABLE_WAIT });
                    }
                }
            }
            Some(request) = change_stream.next() => {
                if let Ok((id, Wire(req))) = request {
                    lifecycle.change_state(id, &req, &shared, &lifecycle_endpoints);
                    lifecycle.poll(&shared, &lifecycle_endpoints);
                    event_due = true;
                }
            }
            Some(request) = get_state_stream.next() => {
                if let Ok((id, _)) = request {
                    let _ = lifecycle_endpoints.get_state.send_response(id, Wire(lifecycle_node::get_state(lifecycle.state())));
                }
            }
            Some(request) = states_stream.next() => {
                if let Ok((id, _)) = request {
                    let _ = lifecycle_endpoints.get_available_states.send_response(id, Wire(lifecycle_node::available_states()));
                }
            }
            Some(request) = transitions_stream.next() => {
                if let Ok((id, _)) = request {
                    let _ = lifecycle_endpoints.get_available_transitions.send_response(id, Wire(lifecycle_node::available_transitions(lifecycle.state())));
                }
            }
            Some(request) = graph_stream.next() => {
                if let Ok((id, _)) = request {
                    let _ = lifecycle_endpoints.get_transition_graph.send_response(id, Wire(lifecycle_node::transition_graph()));
                }
            }
            _ = poll_tick.tick() => {
                let before = lifecycle.state();
                lifecycle.poll(&shared, &lifecycle_endpoints);
                if lifecycle.state() != before {
                    event_due = true;
                }
                if !pending.is_empty() {
                    let report = *lock(&shared.report);
                    let enabled = report.drive_status.map(|s| StatusBits(s).contains(StatusBits::ENABLED));
                    let now = Instant::now();
                    pending.retain(|p| {
                        let reached = enabled == Some(p.want);
                        if !reached && now < p.deadline {
                            return true;
                        }
                        let message = if reached {
                            if p.want { "drive enabled".to_string() } else { "drive disabled".to_string() }
                        } else {
                            format!("drive not {} yet: {}", if p.want { "enabled" } else { "disabled" }, drive_summary(&report, &lock(&shared.last_error)))
                        };
                        let _ = enable.send_response(p.id, Wire(SetBoolResponse { success: reached, message }));
                        false
                    });
                }
                if event_due && last_event_publish.elapsed() >= Duration::from_millis(100) {
                    event_due = false;
                    last_event_publish = Instant::now();
                    let statuses = reporter.statuses(&shared, &counters);
                    reporter.log_changes(&log, &statuses);
                    diagnostics.publish(&statuses);
                }
            }
            _ = shared.event.notified() => {
                event_due = true;
            }
            _ = diag_tick.tick() => {
                for (writer, asserted) in estop.prune(node, &mut estop_votes) {
                    log.info(&format!("e-stop writer {} left the graph (it said {asserted})", cpr_ros::qos_audit::guid_text(&writer)));
                    apply_estop(control, estop_votes.asserted(), &log);
                }
                last_event_publish = Instant::now();
                event_due = false;
                reporter.loop_latency = latency.take_window();
                reporter.loop_latency_total = latency.total();
                let statuses = reporter.statuses(&shared, &counters);
                reporter.log_changes(&log, &statuses);
                diagnostics.publish(&statuses);
            }
            Some(change) = changes.recv() => {
                if let ("torque_limit", ParamValue::Double(v)) = (change.name.as_str(), &change.value) {
                    control.set_torque_limit(*v);
                    log.info(&format!("torque limit now {v} N m"));
                }
            }
            _ = &mut shutdown => {
                let r = *lock(&shared.report);
                // The composed form's loop latency: State reply decoded → torque computed.
                let total = if composed { r.control_latency_total } else { latency.total() };
                log.info(&loop_summary(started.elapsed(), &total, &r));
                log.info("shutting down: zero torque, drive disabled");
                return Ok(());
            }
        }
    }
}

/// The e-stop as all its writers say it now: true sets the latch (zero torque, drive
/// disabled); false only clears the active flag (the latch waits for `~/enable` true).
fn apply_estop(control: &crate::shared::Control, asserted: bool, log: &cpr_ros::Logger) {
    let was = control.estop_active.swap(asserted, Ordering::AcqRel);
    if asserted {
        control.estop_latched.store(true, Ordering::Release);
        if !was {
            log.error(
                "e-stop: zero torque, drive disabled (latched until estop false and ~/enable true)",
            );
        }
    } else if was {
        log.warn("e-stop released; the drive stays disabled until ~/enable true");
    }
}

/// One line on the loop over the run: the latency from publishing a joint state to the
/// arrival of the torque computed from it, the missed cycles (late torques, overruns), and
/// the serial exchange (request written → reply decoded) of the last second, which bounds
/// the cycle rate.
fn loop_summary(run: Duration, latency: &Percentiles, r: &LinkReport) -> String {
    format!(
        "loop over {:.1} s: latency joint state → effort command p50 {} µs, p99 {} µs, max {} µs ({} samples); {} cycles, {} with a late torque, {} overruns, {} timeouts; serial exchange in the last second p50 {} µs, p99 {} µs, max {} µs",
        run.as_secs_f64(),
        latency.p50_us,
        latency.p99_us,
        latency.max_us,
        latency.count,
        r.cycles,
        r.late_commands,
        r.overruns,
        r.timeouts,
        r.round_trip.p50_us,
        r.round_trip.p99_us,
        r.round_trip.max_us
    )
}

fn drive_summary(report: &LinkReport, last_error: &str) -> String {
    if !report.connected {
        return if last_error.is_empty() {
            "link down".into()
        } else {
            last_error.to_string()
        };
    }
    match report.drive_status {
        None => "no reply from the drive".into(),
        Some(s) => {
            let mut text = format!("status {:?}", StatusBits(s));
            if let Some((cmd, code)) = report.last_nack {
                text.push_str(&format!(
                    ", last refusal of command 0x{cmd:02X}: {:?}",
                    NackCode(code)
                ));
            }
            text
        }
    }
}

/// Builds the /diagnostics statuses from the shared report and remembers what it said.
struct Reporter {
    config: BridgeConfig,
    /// Loop latency over the last diagnostics period and since the start.
    loop_latency: Percentiles,
    loop_latency_total: Percentiles,
    previous: LinkReport,
    previous_rejected: u64,
    log_gate: LevelLogGate<3>,
    /// When the bridge started (the start-up grace counts from here).
    started: Instant,
    /// Per component: the INFO message this status carries (start-up wait, orderly end),
    /// and whether it has been logged. Reported as OK on /diagnostics.
    info: [Option<String>; 3],
    info_logged: [bool; 3],
    /// The lifecycle wanted the port open at the last report.
    port_was_wanted: bool,
}

impl Reporter {
    fn new(config: BridgeConfig) -> Self {
        Reporter {
            config,
            loop_latency: Percentiles::default(),
            loop_latency_total: Percentiles::default(),
            previous: LinkReport::default(),
            previous_rejected: 0,
            log_gate: LevelLogGate::new(Duration::from_secs(1)),
            started: Instant::now(),
            info: [None, None, None],
            info_logged: [false; 3],
            port_was_wanted: true,
        }
    }

    fn statuses(&mut self, shared: &Shared, counters: &CommandCounters) -> Vec<Status> {
        let r = *lock(&shared.report);
        let last_error = lock(&shared.last_error).clone();
        let slot = *lock(&shared.command);
        let control = &shared.control;
        let p = self.previous;

        // Serial link.
        let new_timeouts = r.timeouts.saturating_sub(p.timeouts);
        let new_crc = r.crc_errors.saturating_sub(p.crc_errors);
        let new_garbage = r.garbage_bytes.saturating_sub(p.garbage_bytes);
        let new_framing = r.framing_errors.saturating_sub(p.framing_errors);
        // Start-up: a drive (or simulator) that has not answered yet is coming up, for
        // `startup_grace`; one that answered and then went silent is a fault at once.
        // The start-up grace counts from the port's opening on demand (lifecycle configure).
        let wanted_now = control.port_wanted.load(Ordering::Acquire);
        if wanted_now && !self.port_was_wanted {
            self.started = Instant::now();
        }
        self.port_was_wanted = wanted_now;
        let waiting = waiting_for_drive(
            self.started.elapsed().as_secs_f64(),
            self.config.startup_grace.as_secs_f64(),
            r.frames_ok > 0,
            r.drive_status.is_some(),
        );
        let grace_text = format!(
            "waiting for the drive (start-up grace {} s)",
            self.config.startup_grace.as_secs_f64()
        );
        let mut info: [Option<String>; 3] = [None, None, None];
        let state = control.lifecycle_state();
        let port_wanted = control.port_wanted.load(Ordering::Acquire);
        let (level, message) = if !port_wanted && !r.connected {
            (
                Level::Ok,
                format!(
                    "{} closed (lifecycle state {})",
                    self.config.port.display(),
                    state.label()
                ),
            )
        } else if waiting && (!r.connected || r.drive_status.is_none()) {
            let why = if r.connected {
                "no reply yet".to_string()
            } else {
                format!("{} not open yet", self.config.port.display())
            };
            let text = format!("{grace_text}: {why}");
            info[0] = Some(text.clone());
            (Level::Ok, text)
        } else if !r.connected {
            (
                Level::Error,
                if last_error.is_empty() {
                    format!("{} not open yet", self.config.port.display())
                } else {
                    last_error.clone()
                },
            )
        } else if r.drive_status.is_none() && new_timeouts > 0 {
            (
                Level::Error,
                format!(
                    "no reply from drive {} ({} timeouts)",
                    self.config.rs485_address, new_timeouts
                ),
            )
        } else if new_timeouts + new_crc + new_garbage + new_framing > 0 {
            (Level::Warn, format!("since last report: {new_timeouts} timeouts, {new_crc} CRC errors, {new_framing} framing errors, {new_garbage} garbage bytes"))
        } else {
            (
                Level::Ok,
                format!(
                    "{} at {} baud",
                    self.config.port.display(),
                    self.config.baud_rate
                ),
            )
        };
        let link = Status::new("serial link", level, message)
            .value("port", self.config.port.display())
            .value("baud_rate", self.config.baud_rate)
            .value("connected", r.connected)
            .value("frames_ok", r.frames_ok)
            .value("crc_errors", r.crc_errors)
            .value("garbage_bytes", r.garbage_bytes)
            .value("framing_errors", r.framing_errors)
            .value("timeouts", r.timeouts)
            .value("late_replies", r.late_replies)
            .value("bad_replies", r.bad_replies)
            .value("nacks", r.nacks)
            .value("reconnects", r.reconnects)
            .value("disconnects", r.disconnects)
            .value("cycles", r.cycles)
            .value("overruns", r.overruns)
            .value("state_rate_hz", format!("{:.1}", r.state_rate_hz))
            .value("cycle_time_us_p50", r.round_trip.p50_us)
            .value("cycle_time_us_p99", r.round_trip.p99_us)
            .value("cycle_time_us_max", r.round_trip.max_us)
            .value("period_us_p50", r.period.p50_us)
            .value("period_us_max", r.period.max_us);

        // Effort commands.
        let limit = staleness_limit(self.config.command_timeout_cycles, self.config.rate_hz);
        let age = slot.received.map(|t| t.elapsed());
        let new_rejected = counters.rejected.saturating_sub(self.previous_rejected);
        let new_stale = r.stale_episodes.saturating_sub(p.stale_episodes);
        let new_lost = r.stale_lost_episodes.saturating_sub(p.stale_lost_episodes);
        let stale_now = r.stale_now || age.is_some_and(|a| a > limit);
        let composed = self.config.controller == ControllerForm::Composed;
        let (level, message) = if composed {
            if r.saturated_cycles > p.saturated_cycles {
                (
                    Level::Warn,
                    format!("torque saturated at {} N m", control.torque_limit()),
                )
            } else {
                (
                    Level::Ok,
                    "composed: torques from /cpr/cpr_controller in the serial thread".to_string(),
                )
            }
        } else if new_rejected > 0 || slot.rejected {
            let why = counters
                .last_rejection
                .map(|w| w.to_string())
                .unwrap_or_default();
            (
                Level::Error,
                format!("{new_rejected} effort commands rejected ({why}): zero torque"),
            )
        } else if !control.torque_allowed.load(Ordering::Acquire) {
            // Something still commands a bridge that may not apply torque: say so, the
            // session that sends them believes it is moving the robot.
            if !stale_now && slot.torques.iter().any(|t| *t != 0.0) {
                (
                    Level::Warn,
                    format!(
                        "lifecycle state {}: effort commands arrive but torque is not allowed \
                         (zero torque; activate the bridge)",
                        state.label()
                    ),
                )
            } else {
                (
                    Level::Ok,
                    format!("lifecycle state {}: zero torque", state.label()),
                )
            }
        } else if (stale_now && CommandEnd::of(slot.torques, slot.rejected) == CommandEnd::Lost)
            || new_lost > 0
        {
            (
                Level::Error,
                format!(
                    "effort commands stale (older than {} cycles): zero torque",
                    self.config.command_timeout_cycles
                ),
            )
        } else if stale_now || new_stale > 0 {
            // The last command was zero torque and then they stopped: the controller's
            // safe stop. Zero torque all the same; INFO, not a fault.
            let text = format!(
                "effort commands ended (last was zero torque): zero torque after {} cycles",
                self.config.command_timeout_cycles
            );
            info[1] = Some(text.clone());
            (Level::Ok, text)
        } else if age.is_none() {
            (
                Level::Warn,
                "no effort command received yet: zero torque".to_string(),
            )
        } else if r.saturated_cycles > p.saturated_cycles {
            (
                Level::Warn,
                format!("torque saturated at {} N m", control.torque_limit()),
            )
        } else {
            (Level::Ok, "fresh effort commands".to_string())
        };
        // The composed form's loop latency: State reply decoded → torque computed.
        let (loop_latency, loop_latency_total) = if composed {
            (r.control_latency, r.control_latency_total)
        } else {
            (self.loop_latency, self.loop_latency_total)
        };
        let commands = Status::new("effort commands", level, message)
            .value(
                "command_age_ms",
                age.map(|a| format!("{:.1}", a.as_secs_f64() * 1e3))
                    .unwrap_or_else(|| "none".into()),
            )
            .value(
                "command_timeout_ms",
                format!("{:.1}", limit.as_secs_f64() * 1e3),
            )
            .value("commands_received", counters.received)
            .value("controller", self.config.controller.name())
            .value("loop_latency_us_p50", loop_latency.p50_us)
            .value("loop_latency_us_p99", loop_latency.p99_us)
            .value("loop_latency_us_max", loop_latency.max_us)
            .value("loop_latency_total_us_p99", loop_latency_total.p99_us)
            .value("late_torque_cycles", r.late_commands)
            .value("rejected", counters.rejected)
            .value("stale_episodes", r.stale_episodes)
            .value("stale", stale_now)
            .value("stale_lost_episodes", r.stale_lost_episodes)
            .value("saturated_cycles", r.saturated_cycles)
            .value("torque_limit", control.torque_limit());

        // Drive.
        let status = r.drive_status.map(StatusBits);
        let enabled = status.is_some_and(|s| s.contains(StatusBits::ENABLED));
        let estop_active = control.estop_active.load(Ordering::Acquire);
        let estop_latched = control.estop_latched.load(Ordering::Acquire);
        let requested = control.enable_requested.load(Ordering::Acquire);
        let (level, message) = if estop_active {
            (
                Level::Error,
                "e-stop active: zero torque, drive disabled".to_string(),
            )
        } else if estop_latched {
            (
                Level::Error,
                "e-stop latched: drive disabled until ~/enable true".to_string(),
            )
        } else if status
            .is_some_and(|s| s.intersects(StatusBits::FAULT | StatusBits::WATCHDOG_TRIPPED))
        {
            (
                Level::Error,
                format!("drive fault: {}", drive_summary(&r, &last_error)),
            )
        } else if !control.lifecycle_enable.load(Ordering::Acquire) {
            (
                Level::Ok,
                format!("disabled (lifecycle state {})", state.label()),
            )
        } else if state == LifecycleState::Activating && !enabled {
            (Level::Ok, "activating: enabling the drive".to_string())
        } else if requested && !enabled && waiting {
            let text = format!("{grace_text}: {}", drive_summary(&r, &last_error));
            info[2] = Some(text.clone());
            (Level::Ok, text)
        } else if requested && !enabled {
            (
                Level::Error,
                format!("drive not enabled: {}", drive_summary(&r, &last_error)),
            )
        } else if !requested {
            (Level::Warn, "disabled (call ~/enable true)".to_string())
        } else {
            (Level::Ok, "enabled".to_string())
        };
        let drive = Status::new("drive", level, message)
            .value("enabled", enabled)
            .value("enable_requested", requested)
            .value("estop", estop_active)
            .value("estop_latched", estop_latched)
            .value("lifecycle_state", state.label())
            .value(
                "status_bits",
                status
                    .map(|s| format!("{s:?}"))
                    .unwrap_or_else(|| "unknown".into()),
            )
            .value("rs485_address", self.config.rs485_address)
            .value(
                "drive_watchdog_ms",
                f64::from(self.config.drive_watchdog_us) / 1000.0,
            )
            .value(
                "last_nack",
                r.last_nack
                    .map(|(c, k)| format!("0x{c:02X}: {:?}", NackCode(k)))
                    .unwrap_or_else(|| "none".into()),
            );

        self.previous = r;
        self.previous_rejected = counters.rejected;
        self.info = info;
        vec![link, commands, drive]
    }

    /// Logs the components whose level changed, as [`LevelLogGate`] allows (a worsening at
    /// once, a recovery at most once a second; the diagnostics carry the details), and
    /// each INFO condition (start-up wait, orderly end of commands) once when it begins and
    /// once when it ends in OK.
    fn log_changes(&mut self, log: &cpr_ros::Logger, statuses: &[Status]) {
        let now = Instant::now();
        for (index, s) in statuses.iter().enumerate().take(3) {
            // An INFO condition is logged once when it begins; its end, when the status is
            // then OK (the drive answered, commands flow again), once too.
            let info = self.info.get(index).and_then(Option::as_ref);
            if let Some(logged) = self.info_logged.get_mut(index) {
                match info {
                    Some(text) if !*logged => {
                        *logged = true;
                        log.info(&format!("{}: {text}", s.component));
                    }
                    None if *logged => {
                        *logged = false;
                        if s.level == Level::Ok {
                            log.info(&format!("{}: {}", s.component, s.message));
                        }
                    }
                    _ => {}
                }
            }
            let recovery = self.log_gate.seen(index);
            if !self.log_gate.should_log(index, s.level, now) {
                continue;
            }
            let text = format!("{}: {}", s.component, s.message);
            match s.level {
                Level::Ok if recovery => log.info(&text),
                Level::Ok => {}
                Level::Warn => log.warn(&text),
                _ => log.error(&text),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, UNIX_EPOCH};

    #[test]
    fn a_sample_becomes_a_joint_state_stamped_at_its_sampling() {
        let stamp = UNIX_EPOCH + Duration::new(1_765_000_000, 123_456_789);
        let sample = StateSample {
            stamp,
            position: [0.1, -0.2, 0.3],
            velocity: [1.0, 2.0, 3.0],
            effort: [0.01, 0.0, -0.02],
            status: 1,
            commanded: [0.0; 3],
            cycle: 7,
        };
        let js = joint_state(&sample);
        assert_eq!(js.header.stamp.sec, 1_765_000_000);
        assert_eq!(js.header.stamp.nanosec, 123_456_789);
        assert_eq!(js.header.frame_id, "");
        assert_eq!(js.name, ["screw_1", "screw_2", "screw_3"]);
        assert_eq!(js.position, [0.1, -0.2, 0.3]);
        assert_eq!(js.velocity, [1.0, 2.0, 3.0]);
        assert_eq!(js.effort, [0.01, 0.0, -0.02]);
    }
}
