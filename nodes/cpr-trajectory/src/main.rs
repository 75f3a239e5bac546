//! `cpr-trajectory`: the platform trajectory of the CPR robot on /cpr/task_setpoint.
//!
//! `cpr-trajectory [--mode continuous|30:2|15:2|paper-trajectory|idle] [--ros-args ...]`
//! (`--mode M` is `-p mode:=M`; `--mode paper-trajectory` also sets `auto_start` true unless
//! `-p auto_start:=false` is given). See the crate README section for topics, services and
//! parameters.

use cpr_model::trajectory::compression::{
    CompressionSettings, DEPTH_RANGE_M, RATE_RANGE_PER_MIN, VENTILATION_PAUSE_RANGE_S,
};
use cpr_model::trajectory::feasibility::check_position;
use cpr_model::trajectory::phase::Request;
use cpr_model::{RobotModel, RobotParams};
use cpr_msgs::cpr::{SetMode, SetModeResponse};
use cpr_msgs::geometry_msgs::{Point, PointStamped, Twist, Vector3 as MsgVector3};
use cpr_msgs::std_msgs::Header;
use cpr_msgs::std_srvs::{Trigger, TriggerResponse};
use cpr_msgs::{ControllerState, CprStatus, TaskSetpoint};
use cpr_params::{ParamValue, ParameterDeclaration, UndeclaredPolicy};
use cpr_ros::node::ServiceServer;
use cpr_ros::{
    exit_bad_input, shutdown_signal, time, DdsEnvironment, Diagnostics, Level, Logger, NodeSpec,
    RosNode, Status as DiagStatus, TopicRole, Wire,
};
use cpr_trajectory::{Config, Driver, EventLevel, Mode, Status, MODE_NAMES};
use nalgebra::Vector3;
use std::time::{Duration, Instant};

const PROGRAM: &str = "cpr-trajectory";

fn declarations() -> Vec<ParameterDeclaration> {
    let mut v = vec![
        ParameterDeclaration::new("mode", "continuous")
            .description("continuous | 30:2 | 15:2 | paper-trajectory | idle; changeable at run time (next stroke)"),
        ParameterDeclaration::new("rate_per_min", 102.0)
            .description("compression rate (1/min); effective at the next stroke")
            .float_range(RATE_RANGE_PER_MIN.0, RATE_RANGE_PER_MIN.1, 0.0),
        ParameterDeclaration::new("depth", 0.053)
            .description("compression depth below the start position (m); effective at the next stroke")
            .float_range(DEPTH_RANGE_M.0, DEPTH_RANGE_M.1, 0.0),
        ParameterDeclaration::new("ventilation_pause", 3.0)
            .description("ventilation pause of 30:2 / 15:2 (s)")
            .float_range(VENTILATION_PAUSE_RANGE_S.0, VENTILATION_PAUSE_RANGE_S.1, 0.0),
        ParameterDeclaration::new("auto_start", false)
            .description("ADJUST on its own: descend to contact, lock, start (paper-trajectory: start at once)")
            .read_only(),
        ParameterDeclaration::new("approach_speed", 0.01)
            .description("descent speed of the automatic ADJUST (m/s)")
            .float_range(0.001, 0.05, 0.0),
        ParameterDeclaration::new("contact_force", 10.0)
            .description("contact when controller_state.external_force.z exceeds this for 20 ms (N)")
            .float_range(0.5, 200.0, 0.0),
        ParameterDeclaration::new("loop_timeout", 0.5)
            .description("no fault-free controller_state for this long (s) while compressing → STOPPED, holding, until reset")
            .float_range(0.01, 10.0, 0.0)
            .read_only(),
        ParameterDeclaration::new("park_position", ParamValue::DoubleArray(Vec::new()))
            .description("[x, y, z] (m) STOPPED retracts to; empty: the home position")
            .read_only(),
        ParameterDeclaration::new("min_conditioning_index", 0.05)
            .description("strokes below this conditioning index (eq 15) are refused")
            .float_range(0.0, 1.0, 0.0),
        ParameterDeclaration::new("rate_hz", 1000.0)
            .description("setpoint rate (Hz)")
            .float_range(1.0, 5000.0, 0.0)
            .read_only(),
        ParameterDeclaration::new("lookahead", 0.002)
            .description("setpoints are stamped and evaluated for now + lookahead (s)")
            .float_range(0.0, 0.1, 0.0)
            .read_only(),
    ];
    v.extend(cpr_ros::robot_parameter_declarations());
    v
}

/// Turns `--mode M` (before --ros-args) into parameters; other user arguments are errors.
fn rewrite_arguments(argv: Vec<String>) -> Vec<String> {
    let mut out = vec![argv.first().cloned().unwrap_or_else(|| PROGRAM.into())];
    let mut injected: Vec<String> = Vec::new();
    let mut rest = Vec::new();
    let mut i = 1;
    while i < argv.len() {
        let a = &argv[i];
        if a == "--ros-args" {
            rest.extend(argv[i..].iter().cloned());
            break;
        }
        let mode = if a == "--mode" {
            i += 1;
            Some(argv.get(i).cloned().unwrap_or_else(|| {
                exit_bad_input(
                    PROGRAM,
                    "--mode needs a value (one of continuous, 30:2, 15:2, paper-trajectory, idle)",
                )
            }))
        } else {
            a.strip_prefix("--mode=").map(str::to_string)
        };
        match mode {
            Some(m) => {
                if Mode::parse(&m).is_none() {
                    exit_bad_input(
                        PROGRAM,
                        format!("--mode '{m}': expected one of {}", MODE_NAMES.join(", ")),
                    );
                }
                injected.extend(["-p".into(), format!("mode:='{m}'")]);
                if m == "paper-trajectory" {
                    injected.extend(["-p".into(), "auto_start:=true".into()]);
                }
            }
            None => exit_bad_input(
                PROGRAM,
                format!("unknown argument '{a}' (usage: {PROGRAM} [--mode MODE] [--ros-args ...])"),
            ),
        }
        i += 1;
    }
    if !injected.is_empty() {
        out.push("--ros-args".into());
        out.extend(injected);
        out.push("--".into());
    }
    out.extend(rest);
    out
}

fn settings_from(node: &RosNode, mode: Mode) -> CompressionSettings {
    let mut s = CompressionSettings {
        rate_per_min: node.parameter_f64("rate_per_min").unwrap_or(102.0),
        depth: node.parameter_f64("depth").unwrap_or(0.053),
        ventilation_pause: node.parameter_f64("ventilation_pause").unwrap_or(3.0),
        ..CompressionSettings::default()
    };
    if let Mode::Cpr(m) = mode {
        s.mode = m;
    }
    s
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let argv = rewrite_arguments(std::env::args().collect());
    let spec = NodeSpec {
        default_name: "cpr_trajectory",
        default_namespace: "/cpr",
        parameters: declarations(),
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    };
    let environment = DdsEnvironment::from_process().unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let mut node = RosNode::start_with(spec, &argv, environment)
        .unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let driver = build_driver(&node).unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    if let Err(e) = run(&mut node, driver).await {
        node.logger().error(&e.to_string());
        node.shutdown();
        std::process::exit(1);
    }
    node.shutdown();
}

fn build_driver(node: &RosNode) -> Result<Driver, String> {
    let params =
        RobotParams::from_lookup(|name| node.parameter_f64(name)).map_err(|e| e.to_string())?;
    let model = RobotModel::new(params).map_err(|e| e.to_string())?;
    let mode_name = node
        .parameter("mode")
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    let mode = Mode::parse(&mode_name).ok_or_else(|| {
        format!(
            "parameter 'mode' = '{mode_name}': expected one of {}",
            MODE_NAMES.join(", ")
        )
    })?;
    let park = node
        .parameter("park_position")
        .and_then(|v| v.as_f64_array())
        .unwrap_or_default();
    let park_position = match park.as_slice() {
        [] => None,
        [x, y, z] => {
            let p = Vector3::new(*x, *y, *z);
            let min_ci = node.parameter_f64("min_conditioning_index").unwrap_or(0.05);
            check_position(&model, &p, min_ci)
                .map_err(|e| format!("parameter 'park_position' = {park:?}: not reachable: {e}"))?;
            Some(p)
        }
        _ => {
            return Err(format!(
                "parameter 'park_position' = {park:?}: needs 3 values [x, y, z] (m) or none"
            ))
        }
    };
    let config = Config {
        auto_start: node
            .parameter("auto_start")
            .and_then(|v| v.as_bool())
            .unwrap_or(false),
        approach_speed: node.parameter_f64("approach_speed").unwrap_or(0.01),
        contact_force: node.parameter_f64("contact_force").unwrap_or(10.0),
        park_position,
        min_conditioning_index: node.parameter_f64("min_conditioning_index").unwrap_or(0.05),
        ..Config::default()
    };
    let settings = settings_from(node, mode);
    settings.validate()?;
    Ok(Driver::new(model, config, mode, settings))
}

fn log_events(driver: &mut Driver, log: &Logger) {
    for (level, text) in driver.take_events() {
        match level {
            EventLevel::Info => log.info(&text),
            EventLevel::Warn => log.warn(&text),
            EventLevel::Error => log.error(&text),
        }
    }
}

fn status_message(s: &Status) -> CprStatus {
    CprStatus {
        header: Header {
            stamp: time::now(),
            frame_id: "cpr_base".into(),
        },
        mode: s.mode.clone(),
        phase: s.phase.into(),
        compressions_done: s.compressions_done,
        rate_per_min: s.rate_per_min,
        depth_m: s.depth_m,
        set_rate_per_min: s.set_rate_per_min,
        set_depth_m: s.set_depth_m,
        next_pause_in_s: s.next_pause_in_s,
        compressions_until_pause: s.compressions_until_pause,
        estop: s.estop,
    }
}

fn diagnostic(s: &Status, teleop_rejections: u64) -> DiagStatus {
    let (level, message) = match (&s.stop_reason, s.estop) {
        (_, true) => (Level::Error, "e-stop latched".to_string()),
        (Some(reason), false) if s.phase == "STOPPED" => {
            (Level::Warn, format!("stopped: {reason}"))
        }
        _ => (Level::Ok, s.phase.to_string()),
    };
    DiagStatus::new("trajectory", level, message)
        .value("phase", s.phase)
        .value("mode", &s.mode)
        .value("compressions_done", s.compressions_done)
        .value("stop_reason", s.stop_reason.clone().unwrap_or_default())
        .value("teleop_rejected", teleop_rejections)
}

fn trigger_servers(
    node: &mut RosNode,
) -> Result<Vec<(Request, ServiceServer<Trigger>)>, cpr_ros::StartupError> {
    let mut servers = Vec::new();
    for request in [
        Request::Adjust,
        Request::LockStart,
        Request::Start,
        Request::Pause,
        Request::Resume,
        Request::Stop,
        Request::Reset,
    ] {
        servers.push((request, node.service::<Trigger>(request.name())?));
    }
    Ok(servers)
}

fn to_vector(p: &Point) -> Vector3<f64> {
    Vector3::new(p.x, p.y, p.z)
}

async fn run(node: &mut RosNode, mut driver: Driver) -> Result<(), cpr_ros::StartupError> {
    let log = node.logger();
    let rate_hz = node.parameter_f64("rate_hz").unwrap_or(1000.0);
    let lookahead = node.parameter_f64("lookahead").unwrap_or(0.002);
    let setpoints = node.publisher::<TaskSetpoint>("task_setpoint", TopicRole::Stream)?;
    let status_pub = node.publisher::<CprStatus>("status", TopicRole::Latched)?;
    let positions = node.subscription::<PointStamped>("platform_position", TopicRole::Stream)?;
    let controller = node.subscription::<ControllerState>("controller_state", TopicRole::Stream)?;
    let estop = cpr_ros::EstopInput::new(node, "estop")?;
    let mut estop_votes = cpr_ros::EstopVotes::default();
    let mut estop_pruned_at = f64::NEG_INFINITY;
    let teleop_target = node.subscription::<PointStamped>("teleop/target", TopicRole::Event)?;
    let teleop_velocity = node.subscription::<Twist>("teleop/cmd_vel", TopicRole::Stream)?;
    let triggers = trigger_servers(node)?;
    let set_mode = node.service::<SetMode>("set_mode")?;
    let diagnostics = Diagnostics::new(node)?;
    let mut changes = node.take_parameter_changes();
    log.info(&format!(
        "{} up: mode {}, {} /min, {:.1} mm, {} Hz, lookahead {} s",
        node.fully_qualified_name(),
        driver.mode().name(),
        driver.settings().rate_per_min,
        driver.settings().depth * 1e3,
        rate_hz,
        lookahead
    ));

    let epoch = Instant::now();
    let clock = move || epoch.elapsed().as_secs_f64();
    let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / rate_hz));
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let shutdown = shutdown_signal();
    tokio::pin!(shutdown);
    let mut seq: u32 = 0;
    let mut last_status: Option<(Status, f64)> = None;
    let mut last_diagnostic = f64::NEG_INFINITY;
    let mut teleop_rejections: u64 = 0;
    let loop_timeout = node.parameter_f64("loop_timeout").unwrap_or(0.5);
    // The last fault-free controller_state (the control loop is closed), by this clock.
    let mut loop_ok_at: Option<f64> = None;
    let mut teleop_logged_at: Option<f64> = None;
    loop {
        tokio::select! {
            _ = ticker.tick() => {}
            Some(change) = async { match changes.as_mut() { Some(c) => c.recv().await, None => None } } => {
                let t = clock() + lookahead;
                apply_change(&mut driver, t, &change.name, &change.value, &log);
                continue;
            }
            _ = &mut shutdown => {
                log.info("shutting down");
                return Ok(());
            }
        }
        let instant = Instant::now();
        let now = instant.duration_since(epoch).as_secs_f64();
        // The wall-clock time of that same instant: the setpoint's stamp must be the time its
        // sample is for, however long this cycle is preempted (between the clock readings or
        // before publishing).
        let wall_now = time::seconds(&time::from_system_time(time::wall_clock_at(instant)));
        let t = now + lookahead;
        while let Ok(Some((msg, _))) = positions.take() {
            let stamp = time::seconds(&msg.header.stamp);
            let stamp = if stamp > 0.0 { stamp } else { wall_now };
            driver.platform_position(stamp, to_vector(&msg.point));
        }
        while let Ok(Some((msg, _))) = controller.take() {
            driver.force(t, msg.external_force.z);
            if !msg.fault {
                loop_ok_at = Some(now);
            }
        }
        if matches!(driver.status().phase, "ACTIVE" | "PAUSED") {
            let reason = match loop_ok_at {
                None => Some("control loop lost (no fault-free controller_state yet)".to_string()),
                Some(at) if now - at > loop_timeout => Some(format!(
                    "control loop lost (no fault-free controller_state for {:.0} ms)",
                    (now - at) * 1e3
                )),
                Some(_) => None,
            };
            if let Some(reason) = reason {
                driver.loop_lost(t, &reason);
            }
        }
        for sample in estop.take_all() {
            if estop_votes.observe(sample) {
                driver.estop(t, estop_votes.asserted());
            }
        }
        if now - estop_pruned_at >= 1.0 {
            estop_pruned_at = now;
            for (writer, asserted) in estop.prune(node, &mut estop_votes) {
                log.info(&format!(
                    "e-stop writer {} left the graph (it said {asserted})",
                    cpr_ros::qos_audit::guid_text(&writer)
                ));
                driver.estop(t, estop_votes.asserted());
            }
        }
        while let Ok(Some((msg, _))) = teleop_target.take() {
            match driver.teleop_target(t, to_vector(&msg.point)) {
                Ok(true) => log.info("teleop target clamped into the usable cylinder"),
                Ok(false) => {}
                Err(e) => {
                    teleop_rejections += 1;
                    // At most one line a second: a flood of bad targets must not starve the loop.
                    if teleop_logged_at.is_none_or(|at| now - at >= 1.0) {
                        teleop_logged_at = Some(now);
                        log.warn(&e);
                        diagnostics.publish(&[DiagStatus::new("teleop", Level::Warn, e)]);
                    }
                }
            }
        }
        while let Ok(Some((msg, _))) = teleop_velocity.take() {
            let v = Vector3::new(msg.linear.x, msg.linear.y, msg.linear.z);
            if let Err(e) = driver.teleop_velocity(t, v) {
                teleop_rejections += 1;
                if teleop_rejections % 100 == 1 {
                    log.warn(&e);
                    diagnostics.publish(&[DiagStatus::new("teleop", Level::Warn, e)]);
                }
            }
        }
        for (request, server) in &triggers {
            while let Ok(Some((id, _))) = server.receive_request() {
                let (success, message) = match driver.request(t, *request) {
                    Ok(m) => (true, m),
                    Err(m) => (false, m),
                };
                let _ = server.send_response(id, Wire(TriggerResponse { success, message }));
            }
        }
        while let Ok(Some((id, Wire(req)))) = set_mode.receive_request() {
            let (success, message) = match driver.set_mode(t, &req.mode) {
                Ok(m) => (true, m),
                Err(m) => (false, m),
            };
            let _ = set_mode.send_response(id, Wire(SetModeResponse { success, message }));
        }
        if let Some(sample) = driver.tick(t) {
            let stamp = time::from_seconds(wall_now + lookahead);
            let p = sample.position;
            let message = TaskSetpoint {
                header: Header {
                    stamp,
                    frame_id: "cpr_base".into(),
                },
                position: Point::new(p.x, p.y, p.z),
                velocity: MsgVector3::new(sample.velocity.x, sample.velocity.y, sample.velocity.z),
                acceleration: MsgVector3::new(
                    sample.acceleration.x,
                    sample.acceleration.y,
                    sample.acceleration.z,
                ),
                seq,
                phase: driver.status().phase.into(),
            };
            let _ = setpoints.publish(message);
            seq = seq.wrapping_add(1);
        }
        log_events(&mut driver, &log);
        let status = driver.status();
        let due = match &last_status {
            None => true,
            Some((previous, at)) => status.differs(previous) || now - at >= 0.1,
        };
        if due {
            let _ = status_pub.publish(status_message(&status));
            let changed = match &last_status {
                None => true,
                Some((p, _)) => p.phase != status.phase || p.stop_reason != status.stop_reason,
            };
            if changed || now - last_diagnostic >= 1.0 {
                diagnostics.publish(&[diagnostic(&status, teleop_rejections)]);
                last_diagnostic = now;
            }
            last_status = Some((status, now));
        }
    }
}

fn apply_change(driver: &mut Driver, t: f64, name: &str, value: &ParamValue, log: &Logger) {
    let mut settings = driver.settings();
    let result = match (name, value) {
        ("mode", ParamValue::String(m)) => driver.set_mode(t, m),
        ("rate_per_min", v) => {
            settings.rate_per_min = v.as_f64().unwrap_or(settings.rate_per_min);
            driver.set_settings(settings)
        }
        ("depth", v) => {
            settings.depth = v.as_f64().unwrap_or(settings.depth);
            driver.set_settings(settings)
        }
        ("ventilation_pause", v) => {
            settings.ventilation_pause = v.as_f64().unwrap_or(settings.ventilation_pause);
            driver.set_settings(settings)
        }
        ("approach_speed", v) => {
            let force = driver.config().contact_force;
            driver.set_approach(v.as_f64().unwrap_or(0.01), force);
            Ok("set".into())
        }
        ("contact_force", v) => {
            let speed = driver.config().approach_speed;
            driver.set_approach(speed, v.as_f64().unwrap_or(10.0));
            Ok("set".into())
        }
        ("min_conditioning_index", v) => {
            driver.set_min_conditioning_index(v.as_f64().unwrap_or(0.05));
            Ok("set".into())
        }
        _ => Ok("set (applies at the next start)".into()),
    };
    match result {
        Ok(m) => log.info(&format!("parameter {name} = {value:?}: {m}")),
        Err(e) => log.warn(&format!(
            "parameter {name} = {value:?} not applied: {e} (the generator keeps its previous value)"
        )),
    }
    log_events(driver, log);
}
