//! `cpr-controller`: computed-torque control with PD feedback (eq 28–31) at the rate the
//! joint states arrive (1 kHz from the bridge), with torque saturation and the safety rows of
//! DESIGN.md §9 that concern it:
//! - joint states older than `joint_state_timeout_cycles` cycles → zero torque and a fault;
//! - no fresh setpoint for `setpoint_timeout` s → hold the current position;
//! - /cpr/estop true → zero torque in the same cycle, latched until `~/reset` with e-stop false.
//!
//! Timing: each joint setpoint carries the time it is for; the controller evaluates the
//! setpoint at the measurement's own stamp ([`SetpointBuffer`]), so transport delay does not
//! become tracking lag.
//!
//! Load: the paper's loop only saw free motion. A chest pushing back with hundreds of newtons
//! is, for eq 31 on the paper's joint inertia (M ≈ 5·10⁻⁷ kg·m²), a disturbance its PD can
//! hardly feel (M K_P ≈ 3·10⁻⁴ N·m/rad, i.e. ≈ 0.8 N/mm per nut). A disturbance observer
//! ([`DisturbanceObserver`], bandwidth `observer_bandwidth`) estimates the load torque from
//! the measured torque and the model and adds it as feed-forward; its estimate through Jᵀ is
//! the contact force reported in /cpr/controller_state.external_force. Gains for work in
//! contact are parameters (`kp`, `kd`).

use cpr_model::control::{
    computed_torque_with_load, ControlOutput, PdGains, ScrewSetpoint, ScrewState,
};
use cpr_model::dynamics::dynamics_at_screw_state;
use cpr_model::tracking::{external_force, DisturbanceObserver, SetpointBuffer, TimedSetpoint};
use cpr_model::RobotModel;
use cpr_msgs::geometry_msgs::Vector3 as RosVector3;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::{Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
use cpr_msgs::std_srvs::{Trigger, TriggerResponse};
use cpr_msgs::{ControllerState, JointSetpoint};
use cpr_params::{ParamValue, ParameterDeclaration, UndeclaredPolicy};
use cpr_ros::joints::screw_values;
use cpr_ros::{
    exit_bad_input, robot_model, robot_parameter_declarations, shutdown_signal, time, Diagnostics,
    EstopInput, EstopVotes, Level, NodeSpec, RosNode, StartupError, Status, TopicRole, Wire,
};
use futures::StreamExt;
use nalgebra::Vector3;
use std::time::{Duration, Instant};

const PROGRAM: &str = "cpr-controller";

fn spec() -> NodeSpec {
    let mut parameters = robot_parameter_declarations();
    parameters.extend([
        ParameterDeclaration::new("kp", 625.0)
            .description("K_P of eq 31 (1/s²), the paper's 625")
            .float_range(0.0, 1e7, 0.0),
        ParameterDeclaration::new("kd", 50.0)
            .description("K_D of eq 31 (1/s), the paper's 50")
            .float_range(0.0, 1e5, 0.0),
        ParameterDeclaration::new("torque_limit", 0.5)
            .description("per-axis torque saturation (N·m)")
            .float_range(1e-4, 100.0, 0.0),
        ParameterDeclaration::new("rate_hz", 1000.0)
            .description("nominal control rate (Hz): the joint-state rate")
            .float_range(10.0, 20000.0, 0.0)
            .read_only(),
        ParameterDeclaration::new("joint_state_timeout_cycles", 3.0)
            .description("joint states older than this many cycles → zero torque and a fault")
            .float_range(1.0, 1000.0, 0.0),
        ParameterDeclaration::new("setpoint_timeout", 0.05)
            .description("no setpoint for this long (s) → hold the current position")
            .float_range(0.001, 10.0, 0.0),
        ParameterDeclaration::new("load_compensation", true)
            .description("add the disturbance observer's load estimate to the feed-forward"),
        ParameterDeclaration::new("observer_bandwidth", 150.0)
            .description("disturbance observer bandwidth (rad/s)")
            .float_range(1.0, 5000.0, 0.0),
    ]);
    NodeSpec {
        default_name: "cpr_controller",
        default_namespace: "/cpr",
        parameters,
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    }
}

/// Settings that may change at run time.
#[derive(Debug, Clone, Copy)]
struct Settings {
    gains: PdGains,
    torque_limit: Vector3<f64>,
    period: f64,
    joint_state_timeout_cycles: f64,
    setpoint_timeout: f64,
    load_compensation: bool,
    observer_bandwidth: f64,
}

impl Settings {
    fn from_node(node: &RosNode) -> Settings {
        let get = |name: &str, default: f64| node.parameter_f64(name).unwrap_or(default);
        Settings {
            gains: PdGains {
                kp: Vector3::repeat(get("kp", 625.0)),
                kd: Vector3::repeat(get("kd", 50.0)),
            },
            torque_limit: Vector3::repeat(get("torque_limit", 0.5)),
            period: 1.0 / get("rate_hz", 1000.0),
            joint_state_timeout_cycles: get("joint_state_timeout_cycles", 3.0),
            setpoint_timeout: get("setpoint_timeout", 0.05),
            load_compensation: !matches!(
                node.parameter("load_compensation"),
                Some(ParamValue::Bool(false))
            ),
            observer_bandwidth: get("observer_bandwidth", 150.0),
        }
    }

    fn apply(&mut self, name: &str, value: &ParamValue) {
        let v = value.as_f64();
        match (name, v) {
            ("kp", Some(v)) => self.gains.kp = Vector3::repeat(v),
            ("kd", Some(v)) => self.gains.kd = Vector3::repeat(v),
            ("torque_limit", Some(v)) => self.torque_limit = Vector3::repeat(v),
            ("joint_state_timeout_cycles", Some(v)) => self.joint_state_timeout_cycles = v,
            ("setpoint_timeout", Some(v)) => self.setpoint_timeout = v,
            ("observer_bandwidth", Some(v)) => self.observer_bandwidth = v,
            ("load_compensation", _) => {
                self.load_compensation = matches!(value, ParamValue::Bool(true))
            }
            _ => {}
        }
    }
}

/// Why the controller commands zero torque.
#[derive(Debug, Clone, PartialEq)]
enum Fault {
    EStop,
    StaleJointStates { age_ms: f64 },
    BadMeasurement(String),
}

impl Fault {
    fn reason(&self) -> String {
        match self {
            Fault::EStop => "e-stop".into(),
            Fault::StaleJointStates { age_ms } => format!("joint states stale ({age_ms:.1} ms)"),
            Fault::BadMeasurement(why) => format!("bad measurement: {why}"),
        }
    }
}

/// The controller's state between cycles (everything but I/O).
struct Controller {
    model: RobotModel,
    settings: Settings,
    setpoints: SetpointBuffer,
    last_setpoint_arrival: Option<Instant>,
    hold: Option<ScrewSetpoint>,
    observer: DisturbanceObserver,
    estop_active: bool,
    estop_latched: bool,
    last_measurement: Option<Instant>,
    cycles: u64,
    faults: u64,
    saturated_cycles: u64,
    holds: u64,
    rejected_setpoints: u64,
}

/// Screw angles, rates and measured torques in screw_1..3 order.
fn measured(state: &JointState) -> Result<(ScrewState, Vector3<f64>), String> {
    let pick = |values: &[f64], what: &str| screw_values(state, values, what).map(Vector3::from);
    let angle = pick(&state.position, "position")?;
    let rate = pick(&state.velocity, "velocity")?;
    let effort = if state.effort.len() >= 3 {
        pick(&state.effort, "effort")?
    } else {
        Vector3::zeros()
    };
    Ok((ScrewState { angle, rate }, effort))
}

impl Controller {
    fn zero_output(
        &self,
        measured: Option<&ScrewState>,
        setpoint: Option<&ScrewSetpoint>,
    ) -> ControlOutput {
        let (pe, ve) = match (measured, setpoint) {
            (Some(m), Some(s)) => (s.angle - m.angle, s.rate - m.rate),
            _ => (Vector3::zeros(), Vector3::zeros()),
        };
        ControlOutput {
            torque: Vector3::zeros(),
            position_error: pe,
            velocity_error: ve,
            feedforward: Vector3::zeros(),
            feedback: Vector3::zeros(),
            saturated: [false; 3],
        }
    }

    /// One cycle for one joint state: the output and the fault, if any.
    fn cycle(
        &mut self,
        state: &JointState,
        now: Instant,
    ) -> (ControlOutput, Option<Fault>, Vector3<f64>, f64) {
        self.cycles += 1;
        self.last_measurement = Some(now);
        let measurement_time = time::seconds(&state.header.stamp);
        let age = time::seconds(&time::now()) - measurement_time;
        let (screw, effort) = match measured(state) {
            Ok(m) => m,
            Err(why) => {
                return (
                    self.zero_output(None, None),
                    Some(Fault::BadMeasurement(why)),
                    Vector3::zeros(),
                    age,
                )
            }
        };
        // Fresh setpoints are evaluated at the measurement time; otherwise hold the position.
        let fresh = self
            .last_setpoint_arrival
            .is_some_and(|t| now.duration_since(t).as_secs_f64() <= self.settings.setpoint_timeout);
        let setpoint = match (fresh, self.setpoints.evaluate_at(measurement_time)) {
            (true, Some(s)) => {
                self.hold = None;
                s
            }
            _ => {
                if self.hold.is_none() {
                    self.holds += 1;
                }
                *self.hold.get_or_insert(ScrewSetpoint {
                    angle: screw.angle,
                    rate: Vector3::zeros(),
                    acceleration: Vector3::zeros(),
                })
            }
        };
        if self.estop_latched {
            self.observer.reset();
            return (
                self.zero_output(Some(&screw), Some(&setpoint)),
                Some(Fault::EStop),
                Vector3::zeros(),
                age,
            );
        }
        let dynamics = match dynamics_at_screw_state(&self.model, &screw.angle, &screw.rate) {
            Ok(d) => d,
            Err(e) => {
                return (
                    self.zero_output(Some(&screw), Some(&setpoint)),
                    Some(Fault::BadMeasurement(e.to_string())),
                    Vector3::zeros(),
                    age,
                )
            }
        };
        self.observer.bandwidth = self.settings.observer_bandwidth;
        // A screw at exactly zero torque is locked (or the drive is off): the lead screw's
        // friction carries the load then, and the model's residual is not a disturbance.
        let load = if effort.iter().any(|t| *t == 0.0) {
            self.observer.reset();
            Vector3::zeros()
        } else {
            let limit = self.settings.torque_limit;
            let estimate = self
                .observer
                .update(measurement_time, &screw.rate, &effort, &dynamics);
            Vector3::from_fn(|i, _| estimate[i].clamp(-limit[i], limit[i]))
        };
        let compensation = if self.settings.load_compensation {
            load
        } else {
            Vector3::zeros()
        };
        let force = external_force(&self.model, &dynamics, &load).unwrap_or_default();
        match computed_torque_with_load(
            &self.model,
            &screw,
            &setpoint,
            &self.settings.gains,
            &self.settings.torque_limit,
            &compensation,
        ) {
            Ok(out) => {
                if out.saturated.iter().any(|s| *s) {
                    self.saturated_cycles += 1;
                }
                (out, None, force, age)
            }
            Err(e) => (
                self.zero_output(Some(&screw), Some(&setpoint)),
                Some(Fault::BadMeasurement(e.to_string())),
                force,
                age,
            ),
        }
    }
}

/// Logs fault onsets at most once a second, counting the ones in between.
#[derive(Default)]
struct RateLimitedLog {
    last: Option<Instant>,
    suppressed: u64,
}

impl RateLimitedLog {
    fn report(&mut self, log: &cpr_ros::Logger, text: &str) {
        let now = Instant::now();
        if self
            .last
            .is_some_and(|t| now.duration_since(t) < Duration::from_secs(1))
        {
            self.suppressed += 1;
            return;
        }
        if self.suppressed > 0 {
            log.error(&format!(
                "{text} (and {} more fault onsets in the last second)",
                self.suppressed
            ));
        } else {
            log.error(text);
        }
        self.last = Some(now);
        self.suppressed = 0;
    }
}

fn effort_message(torque: &Vector3<f64>) -> Float64MultiArray {
    Float64MultiArray {
        layout: MultiArrayLayout {
            dim: vec![MultiArrayDimension {
                label: "screw".into(),
                size: 3,
                stride: 3,
            }],
            data_offset: 0,
        },
        data: torque.iter().copied().collect(),
    }
}

fn state_message(
    stamp: cpr_msgs::builtin_interfaces::Time,
    out: &ControlOutput,
    fault: &Option<Fault>,
    age: f64,
    load: &Vector3<f64>,
    force: &Vector3<f64>,
) -> ControllerState {
    let v = |x: &Vector3<f64>| x.iter().copied().collect::<Vec<f64>>();
    ControllerState {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        position_error: v(&out.position_error),
        velocity_error: v(&out.velocity_error),
        feedforward_effort: v(&out.feedforward),
        feedback_effort: v(&out.feedback),
        commanded_effort: v(&out.torque),
        saturated: out.saturated.to_vec(),
        fault: fault.is_some(),
        fault_reason: fault.as_ref().map(Fault::reason).unwrap_or_default(),
        measurement_age: age,
        disturbance_effort: v(load),
        external_force: RosVector3 {
            x: force.x,
            y: force.y,
            z: force.z,
        },
    }
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let mut node = RosNode::start(spec()).unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let model = robot_model(&node).unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    if let Err(e) = run(&mut node, model).await {
        node.logger().error(&e.to_string());
        node.shutdown();
        std::process::exit(1);
    }
    node.shutdown();
}

async fn run(node: &mut RosNode, model: RobotModel) -> Result<(), StartupError> {
    let log = node.logger();
    let settings = Settings::from_node(node);
    let joint_states = node.subscription::<JointState>("joint_states", TopicRole::Sensor)?;
    let joint_setpoints =
        node.subscription::<JointSetpoint>("joint_setpoint", TopicRole::Stream)?;
    let estop = EstopInput::new(node, "estop")?;
    let mut estop_votes = EstopVotes::default();
    let efforts = node.publisher::<Float64MultiArray>("effort_command", TopicRole::Command)?;
    let states = node.publisher::<ControllerState>("controller_state", TopicRole::Stream)?;
    let reset = node.service::<Trigger>("~/reset")?;
    let diagnostics = Diagnostics::new(node)?;
    let mut changes = node.take_parameter_changes().expect("taken once");
    log.info(&format!(
        "{} up: K_P {}, K_D {}, torque limit {} N·m, load compensation {}",
        node.fully_qualified_name(),
        settings.gains.kp.x,
        settings.gains.kd.x,
        settings.torque_limit.x,
        settings.load_compensation
    ));
    let mut controller = Controller {
        model,
        settings,
        setpoints: SetpointBuffer::default(),
        last_setpoint_arrival: None,
        hold: None,
        observer: DisturbanceObserver::new(settings.observer_bandwidth),
        estop_active: false,
        estop_latched: false,
        last_measurement: None,
        cycles: 0,
        faults: 0,
        saturated_cycles: 0,
        holds: 0,
        rejected_setpoints: 0,
    };

    let state_stream = joint_states.async_stream();
    let setpoint_stream = joint_setpoints.async_stream();
    let estop_stream = estop.stream();
    let reset_stream = reset.receive_request_stream();
    tokio::pin!(state_stream, setpoint_stream, estop_stream, reset_stream);
    let shutdown = shutdown_signal();
    tokio::pin!(shutdown);
    let mut watchdog = tokio::time::interval(Duration::from_secs_f64(settings.period));
    watchdog.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut report = tokio::time::interval(Duration::from_secs(1));
    let mut last_fault: Option<Fault> = None;
    let mut fault_log = RateLimitedLog::default();
    let mut reject_log = RateLimitedLog::default();
    let mut last_force = Vector3::zeros();
    loop {
        tokio::select! {
            biased;
            Some(sample) = estop_stream.next() => {
                if estop_votes.observe(sample) {
                    controller.estop_active = estop_votes.asserted();
                    if controller.estop_active && !controller.estop_latched {
                        controller.estop_latched = true;
                        let _ = efforts.publish(effort_message(&Vector3::zeros()));
                        log.error("e-stop: zero torque, latched until ~/reset");
                    }
                }
            }
            Some(received) = state_stream.next() => {
                let Ok((state, _)) = received else { continue };
                let (out, fault, force, age) = controller.cycle(&state, Instant::now());
                let _ = efforts.publish(effort_message(&out.torque));
                let load = controller.observer.estimate();
                let _ = states.publish(state_message(state.header.stamp, &out, &fault, age, &load, &force));
                last_force = force;
                if fault != last_fault {
                    if let Some(f) = &fault {
                        controller.faults += 1;
                        fault_log.report(&log, &format!("fault: {}; commanding zero torque", f.reason()));
                    }
                    last_fault = fault;
                }
            }
            Some(received) = setpoint_stream.next() => {
                let Ok((sp, _)) = received else { continue };
                let to3 = |v: &[f64]| (v.len() == 3 && v.iter().all(|x| x.is_finite())).then(|| Vector3::new(v[0], v[1], v[2]));
                // Beyond the prismatic limit |d| ≤ S: rejected (DESIGN.md §9), whoever sent it.
                let stroke = controller.model.geometry().half_stroke;
                let within = |a: &Vector3<f64>| controller.model.nut_displacements(a).iter().all(|d| d.abs() <= stroke + 1e-9);
                let parsed = (to3(&sp.position), to3(&sp.velocity), to3(&sp.acceleration));
                if !matches!(parsed, (Some(a), Some(_), Some(_)) if within(&a)) {
                    controller.rejected_setpoints += 1;
                    reject_log.report(&log, "rejected a joint setpoint: not finite or beyond the prismatic limit");
                    continue;
                }
                if let (Some(angle), Some(rate), Some(acceleration)) = parsed {
                    controller.setpoints.push(TimedSetpoint {
                        time: time::seconds(&sp.header.stamp),
                        setpoint: ScrewSetpoint { angle, rate, acceleration },
                    });
                    controller.last_setpoint_arrival = Some(Instant::now());
                }
            }
            _ = watchdog.tick() => {
                let timeout = controller.settings.joint_state_timeout_cycles * controller.settings.period;
                let stale_for = controller.last_measurement.map(|t| t.elapsed().as_secs_f64());
                if let Some(age) = stale_for.filter(|age| *age > timeout) {
                    let fault = Some(Fault::StaleJointStates { age_ms: age * 1e3 });
                    let _ = efforts.publish(effort_message(&Vector3::zeros()));
                    if std::mem::discriminant(&fault) != std::mem::discriminant(&last_fault) || last_fault.is_none() {
                        controller.faults += 1;
                        let reason = fault.as_ref().map(Fault::reason).unwrap_or_default();
                        fault_log.report(&log, &format!("{reason}: commanding zero torque"));
                    }
                    controller.observer.reset();
                    last_fault = fault;
                }
            }
            Some(request) = reset_stream.next() => {
                if let Ok((id, _)) = request {
                    let (success, message) = if controller.estop_active {
                        (false, "e-stop is still active".to_string())
                    } else {
                        controller.estop_latched = false;
                        controller.setpoints.clear();
                        controller.hold = None;
                        (true, "e-stop latch cleared".to_string())
                    };
                    log.info(&format!("reset requested: {message}"));
                    let _ = reset.async_send_response(id, Wire(TriggerResponse { success, message })).await;
                }
            }
            Some(change) = changes.recv() => {
                controller.settings.apply(&change.name, &change.value);
                log.info(&format!("parameter {} = {}", change.name, change.value));
            }
            _ = report.tick() => {
                for (writer, asserted) in estop.prune(node, &mut estop_votes) {
                    log.info(&format!("e-stop writer {} left the graph (it said {asserted})", cpr_ros::qos_audit::guid_text(&writer)));
                }
                controller.estop_active = estop_votes.asserted();
                let (level, message) = match &last_fault {
                    Some(f) => (Level::Error, f.reason()),
                    None if controller.last_measurement.is_none() => (Level::Warn, "waiting for joint states".to_string()),
                    None => (Level::Ok, "tracking".to_string()),
                };
                diagnostics.publish(&[Status::new("control", level, message)
                    .value("cycles", controller.cycles)
                    .value("faults", controller.faults)
                    .value("saturated_cycles", controller.saturated_cycles)
                    .value("holds", controller.holds)
                    .value("rejected_setpoints", controller.rejected_setpoints)
                    .value("estop_latched", controller.estop_latched)
                    .value("external_force_z", format!("{:.1}", last_force.z))]);
            }
            _ = &mut shutdown => {
                let _ = efforts.publish(effort_message(&Vector3::zeros()));
                log.info("shutting down: zero torque sent");
                return Ok(());
            }
        }
    }
}
