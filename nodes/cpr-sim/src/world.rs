//! The lock-step world: the simulated DCT0040 with the robot, the serial line between it and
//! the bridge's drive session, and the node cores, all on one simulated clock in one thread.
//!
//! Time is integer nanoseconds. Everything happens as events in time order (ties in the order
//! they were scheduled), so a run is a pure function of its options and seed:
//!
//! - the bridge cycle (every `1/rate_hz`): the session chooses the request, its bytes cross
//!   the line at the baud rate (with the line faults), the drive executes it when its last
//!   byte arrives (the plant integrated up to then at 20 kHz) and its reply crosses back; the
//!   State reply is the joint state, stamped when the request reached the drive (when the
//!   drive sampled it), published when the reply is decoded;
//! - every message a core publishes is taken by each subscriber one hop later (`hop_delay`)
//!   and recorded as the recorder would take it;
//! - the cores' own timers: trajectory ticks, the controller's watchdog, the supervisor's
//!   checks and reports, and each node's /diagnostics once a second;
//! - scripted events: outside e-stops, node deaths, resets.
//!
//! A killed node publishes nothing more and takes nothing in (the other nodes see it as
//! they see a process killed with -9); a killed bridge stops talking to the drive, whose
//! watchdog then zeroes the torque.
//!
//! The controller runs in either form, as the bridge's `controller` parameter (or
//! `--controller`) says: separate, a node of its own (joint states in and effort commands out,
//! a hop each); or composed, in the bridge's cycle (`cpr_cores::bridge::composed`): the State
//! reply goes through it when decoded and its torque is the next `SetTorques`; joint setpoints
//! reach it through its DDS side (a hop), taken at the next cycle start as from the real
//! bridge's latest-value slot; the e-stop is the bridge's reading. It then publishes
//! /cpr/effort_command and /cpr/controller_state from the bridge, and dies with it.

use crate::bag::BagSink;
use crate::options::{Node, ScriptedEvent, SimOptions};
use cpr_cores::bridge::composed::{ComposedController, Published, PublishedKind, SetpointInput};
use cpr_cores::bridge::config::{self as bridge_config, BridgeConfig, ControllerForm};
use cpr_cores::bridge::{validate_command, CommandInput, CycleInputs, DriveSession};
use cpr_cores::controller::{check_joint_setpoint, ControlCycle, ControllerCore, ControllerParams};
use cpr_cores::ik::{IkCore, IkParams};
use cpr_cores::messages;
use cpr_cores::robot::robot_model;
use cpr_cores::state_publisher::{static_tf_message, StatePublisher, StatePublisherParams};
use cpr_cores::supervisor::{EstopReaction, SupervisorCore, SupervisorParams};
use cpr_cores::trajectory::{EventLevel, Phase, TrajectoryCore, TrajectoryParams};
use cpr_cores::vocabulary::Mode;
use cpr_model::{RobotModel, RobotParams};
use cpr_msgs::builtin_interfaces::Time;
use cpr_msgs::diagnostic_msgs::DiagnosticArray;
use cpr_msgs::diagnostics::{Level, Status};
use cpr_msgs::geometry_msgs::PointStamped;
use cpr_msgs::rcl_interfaces::Log;
use cpr_msgs::rosgraph_msgs::Clock;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::{Bool, Float64MultiArray, Header};
use cpr_msgs::{ControllerState, CprStatus, JointSetpoint, TaskSetpoint};
use cpr_params::{ParamValue, ParameterFile, Parameters};
use dct0040_protocol::{wire_time_s, Decoder, Reply, Request};
use dct0040_sim::faults::{mangle, Rng};
use dct0040_sim::{Device, DriveConfig, Plant, PlantConfig};
use nalgebra::Vector3;
use std::collections::{BTreeMap, BinaryHeap};

/// Simulated time 0 as wall-clock seconds (2026-01-01T00:00:00Z): the stamps of the bag.
pub const EPOCH_S: u64 = 1_767_225_600;

/// Nanoseconds of simulated time.
pub type Nanos = u64;

fn ns(seconds: f64) -> Nanos {
    (seconds.max(0.0) * 1e9).round() as Nanos
}

fn secs(t: Nanos) -> f64 {
    t as f64 * 1e-9
}

/// The stamp of simulated time `t`.
pub fn stamp(t: Nanos) -> Time {
    Time {
        sec: (EPOCH_S + t / 1_000_000_000) as i32,
        nanosec: (t % 1_000_000_000) as u32,
    }
}

/// The simulated time (s) of a stamp.
pub fn time_of(stamp: &Time) -> f64 {
    (stamp.sec as f64 - EPOCH_S as f64) + stamp.nanosec as f64 * 1e-9
}

/// What crosses DDS between the cores.
#[derive(Debug, Clone)]
enum Message {
    JointState(JointState),
    Effort(Float64MultiArray),
    TaskSetpoint(TaskSetpoint),
    JointSetpoint(JointSetpoint),
    PlatformPosition(PointStamped),
    ControllerState(ControllerState),
    Status(CprStatus),
    /// The e-stop from a writer (0 outside, else the node's index + 1) with its sequence.
    Estop {
        writer: u8,
        sequence: i64,
        asserted: bool,
    },
    Diagnostics(DiagnosticArray),
}

#[derive(Debug, Clone)]
enum Event {
    BridgeCycle,
    /// A reply's bytes arrive at the bridge (empty: nothing came back).
    BridgeReply {
        request: Request,
        commanded: [f64; 3],
        bytes: Vec<u8>,
        seq: u8,
        sent: Nanos,
    },
    TrajectoryTick,
    ControllerWatchdog,
    SupervisorCheck,
    SupervisorReport,
    Diagnostics,
    ClockTick,
    Deliver(Node, std::rc::Rc<Message>),
    Scripted(ScriptedEvent),
    /// The supervisor's re-arm chain after an accepted reset.
    Rearm,
}

#[derive(Debug)]
struct Scheduled {
    at: Nanos,
    order: u64,
    event: Event,
}

impl PartialEq for Scheduled {
    fn eq(&self, other: &Self) -> bool {
        (self.at, self.order) == (other.at, other.order)
    }
}
impl Eq for Scheduled {}
impl PartialOrd for Scheduled {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Scheduled {
    // Min-heap on (time, order).
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        (other.at, other.order).cmp(&(self.at, self.order))
    }
}

/// The e-stop votes of one node (`cpr_ros::estop` does the same with DDS writer GUIDs).
#[derive(Debug, Default, Clone)]
struct Votes(BTreeMap<u8, (i64, bool)>);

impl Votes {
    fn observe(&mut self, writer: u8, sequence: i64, asserted: bool) -> bool {
        match self.0.get(&writer) {
            Some((s, _)) if sequence <= *s => false,
            _ => {
                self.0.insert(writer, (sequence, asserted));
                true
            }
        }
    }
    fn asserted(&self) -> bool {
        self.0.values().any(|(_, a)| *a)
    }
}

/// One sample of the run at each bridge cycle: the true plant and what the stack says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceSample {
    /// Simulated time (s).
    pub t: f64,
    /// True platform position (m, cpr_base).
    pub position: Vector3<f64>,
    /// True screw angles (rad).
    pub screw_angles: Vector3<f64>,
    /// Torque applied by the drive (N·m).
    pub torque: Vector3<f64>,
    pub drive_enabled: bool,
    /// Compression of the simulated chest (m).
    pub chest_depth: f64,
    /// The chest's force on the platform (N).
    pub chest_force: f64,
}

/// A task setpoint as published: the time it is for (s) and the position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetpointSample {
    pub t: f64,
    pub position: Vector3<f64>,
}

/// A log line of a core.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine {
    pub t: f64,
    pub node: Node,
    pub level: EventLevel,
    pub text: String,
}

/// What a run leaves for its caller (tests read it; `cpr-sim run` prints a summary).
#[derive(Debug, Default)]
pub struct Trace {
    pub samples: Vec<TraceSample>,
    pub setpoints: Vec<SetpointSample>,
    /// Every /cpr/status published, with its time (s).
    pub statuses: Vec<(f64, CprStatus)>,
    /// Every controller state published, with its time (s).
    pub controller_states: Vec<(f64, ControllerState)>,
    pub logs: Vec<LogLine>,
    /// When the supervisor tripped (s) and why.
    pub trips: Vec<(f64, String)>,
    /// Messages written to the bag.
    pub bag_messages: u64,
}

impl Trace {
    /// The last status published.
    pub fn last_status(&self) -> Option<&CprStatus> {
        self.statuses.last().map(|(_, s)| s)
    }
}

/// Names a node's log lines carry (rcl's logger names).
fn logger_name(node: Node) -> String {
    format!("cpr.{}", node.node_name())
}

/// Parameters of node `name` from the file (flattened, wildcard blocks included).
fn node_values(file: &ParameterFile, name: &str) -> BTreeMap<String, ParamValue> {
    file.parameters_for(&format!("/cpr/{name}"))
}

fn typed<P: Parameters>(file: &ParameterFile, name: &str, source: &str) -> Result<P, String> {
    let values = node_values(file, name);
    P::from_lookup(&|n| values.get(n).cloned()).map_err(|e| format!("{source}: /cpr/{name}: {e}"))
}

/// The bridge's view of the drive link.
struct BridgeSide {
    config: BridgeConfig,
    session: DriveSession,
    command: CommandInput,
    votes: Votes,
    estop_active: bool,
    estop_latched: bool,
    enable_wanted: bool,
    reset_generation: u64,
    connected: bool,
    seq: u8,
    /// The exchange in flight: (sent, answered).
    pending: Option<(Nanos, bool)>,
    decoder: Decoder,
    drive_decoder: Decoder,
    rejected_commands: u64,
}

/// Where the controller runs (module docs).
enum ControllerSide {
    /// `cpr-controller`: a node of its own.
    Separate(ControllerCore),
    /// In the bridge's cycle.
    Composed {
        controller: ComposedController,
        /// The newest valid setpoint its DDS side took since the last cycle start.
        slot: Option<SetpointInput>,
        /// Setpoints its DDS side refused (never written to the slot).
        refused: u64,
    },
}

impl ControllerSide {
    fn core(&self) -> &ControllerCore {
        match self {
            ControllerSide::Separate(core) => core,
            ControllerSide::Composed { controller, .. } => controller.core(),
        }
    }

    fn composed(&self) -> bool {
        matches!(self, ControllerSide::Composed { .. })
    }
}

/// A lock-step run in progress.
pub struct World {
    options: SimOptions,
    model: RobotModel,
    now: Nanos,
    end: Nanos,
    queue: BinaryHeap<Scheduled>,
    order: u64,
    device: Device,
    rng: Rng,
    bridge: BridgeSide,
    controller: ControllerSide,
    ik: IkCore,
    trajectory: TrajectoryCore,
    supervisor: SupervisorCore,
    votes: BTreeMap<Node, Votes>,
    estop_sequence: [i64; 6],
    killed: Vec<Node>,
    hop: Nanos,
    bag: Option<BagSink>,
    /// The state publisher's core: /tf into the bag from the recorded joint states (the
    /// recorder records what `cpr-state-publisher` publishes; nothing in the loop reads it).
    transforms: Option<StatePublisher>,
    trace: Trace,
    trajectory_period: Nanos,
    supervisor_period: Nanos,
    aggregate_period: Nanos,
    bridge_period: Nanos,
    controller_period: Nanos,
}

impl World {
    /// Builds the world of `options` (bad parameters or options: Err naming them).
    pub fn new(options: SimOptions) -> Result<World, String> {
        let (text, source) = &options.params;
        let file = ParameterFile::parse(text, source).map_err(|e| e.to_string())?;
        let robot = node_values(&file, "cpr_controller");
        // As the nodes read them (rcl's rule): a robot parameter is a double; `5` is refused.
        for declaration in cpr_cores::robot::robot_parameter_declarations() {
            if let Some(value) = robot.get(&declaration.name) {
                if value.type_name() != declaration.default.type_name() {
                    return Err(format!(
                        "{source}: parameter '{}' has invalid type: expected [{}] got [{}] {value}",
                        declaration.name,
                        declaration.default.type_name(),
                        value.type_name()
                    ));
                }
            }
        }
        let params = RobotParams::from_lookup(|n| robot.get(n).and_then(|v| v.as_f64()))
            .map_err(|e| format!("{source}: {e}"))?;
        let model = robot_model(|n| robot.get(n).and_then(|v| v.as_f64()))
            .map_err(|e| format!("{source}: {e}"))?;
        let mode = options.mode;
        let mut controller_params: ControllerParams = typed(&file, "cpr_controller", source)?;
        (controller_params.kp, controller_params.kd) = mode.gains;
        let ik_params: IkParams = typed(&file, "cpr_ik", source)?;
        let mut trajectory_params: TrajectoryParams = typed(&file, "cpr_trajectory", source)?;
        trajectory_params.mode = match mode.trajectory_mode {
            Some(m) => m.to_string(),
            None => {
                cpr_cores::presets::compression_mode_of(Some(&trajectory_params.mode)).to_string()
            }
        };
        trajectory_params.auto_start = mode.auto_start;
        let supervisor_params: SupervisorParams = typed(&file, "cpr_supervisor", source)?;
        let bridge_values = node_values(&file, "cpr_dct0040_bridge");
        let config = bridge_config::from_lookup(|n| bridge_values.get(n).cloned())
            .map_err(|e| format!("{source}: /cpr/cpr_dct0040_bridge: {e}"))?;
        let form = options.controller.unwrap_or(config.controller);
        if form == ControllerForm::Composed
            && options
                .faults
                .events
                .iter()
                .any(|e| matches!(e, ScriptedEvent::Kill { node, .. } if *node == Node::Controller))
        {
            return Err(
                "--fault kill=controller: the composed controller runs in the bridge process (kill=bridge)"
                    .into(),
            );
        }
        let core = ControllerCore::new(model, controller_params.clone());
        let controller = match form {
            ControllerForm::Separate => ControllerSide::Separate(core),
            ControllerForm::Composed => ControllerSide::Composed {
                controller: ComposedController::new(core),
                slot: None,
                refused: 0,
            },
        };
        let chest = options.chest_at_height();
        let plant = Plant::new(PlantConfig {
            params,
            mismatch: options.mismatch,
            chest,
            ..PlantConfig::default()
        })
        .map_err(|e| format!("--mismatch/--params: {e}"))?;
        let device = Device::new(
            plant,
            DriveConfig {
                address: config.rs485_address,
                torque_limit_nm: 1.0,
                counts_per_rev: config.counts_per_revolution,
            },
        );
        let trajectory = TrajectoryCore::new(model, trajectory_params.clone())
            .map_err(|e| format!("{source}: /cpr/cpr_trajectory: {e}"))?;
        let period = |hz: f64| ns(1.0 / hz);
        let mut world = World {
            model,
            now: 0,
            end: ns(options.duration),
            queue: BinaryHeap::new(),
            order: 0,
            device,
            rng: Rng::new(options.seed),
            bridge: BridgeSide {
                session: DriveSession::new(config.session_config()),
                enable_wanted: config.auto_enable,
                command: CommandInput::default(),
                votes: Votes::default(),
                estop_active: false,
                estop_latched: false,
                reset_generation: 0,
                connected: true,
                seq: 0,
                pending: None,
                decoder: Decoder::new(),
                drive_decoder: Decoder::new(),
                rejected_commands: 0,
                config: config.clone(),
            },
            controller,
            ik: IkCore::new(model, ik_params),
            trajectory,
            supervisor: SupervisorCore::new(
                model,
                supervisor_params.clone(),
                Node::Supervisor.node_name(),
            ),
            votes: BTreeMap::new(),
            estop_sequence: [0; 6],
            killed: Vec::new(),
            hop: ns(options.hop_delay),
            bag: match &options.record {
                Some(dir) => Some(BagSink::create(dir)?),
                None => None,
            },
            transforms: match &options.record {
                Some(_) => {
                    let description = cpr_description::Description::new(model)
                        .map_err(|e| format!("{source}: the robot description: {e}"))?;
                    let params: StatePublisherParams = typed(&file, "cpr_state_publisher", source)?;
                    Some(StatePublisher::new(description, &params))
                }
                None => None,
            },
            trace: Trace::default(),
            trajectory_period: period(trajectory_params.rate_hz),
            supervisor_period: period(supervisor_params.check_rate_hz),
            aggregate_period: period(supervisor_params.aggregate_rate_hz),
            bridge_period: period(config.rate_hz),
            controller_period: period(controller_params.rate_hz),
            options,
        };
        world.bridge.session.connected();
        // The nodes start as the launcher starts them: the drive link first.
        world.schedule(0, Event::BridgeCycle);
        world.schedule(ns(0.001), Event::ControllerWatchdog);
        world.schedule(ns(0.002), Event::TrajectoryTick);
        world.schedule(ns(0.003), Event::SupervisorCheck);
        world.schedule(ns(0.004), Event::SupervisorReport);
        world.schedule(ns(0.5), Event::Diagnostics);
        world.schedule(0, Event::ClockTick);
        // The state publisher's latched messages, at its start: the URDF and /tf_static.
        if let (Some(bag), Some(transforms)) = (world.bag.as_mut(), world.transforms.as_ref()) {
            let (now, log) = (EPOCH_S * 1_000_000_000, EPOCH_S * 1_000_000_000 + world.hop);
            let urdf = cpr_msgs::std_msgs::String::new(transforms.description().urdf());
            bag.write("/robot_description", &urdf, now, log)?;
            let fixed = static_tf_message(transforms.description(), stamp(0));
            bag.write("/tf_static", &fixed, now, log)?;
        }
        for e in world.options.faults.events.clone() {
            world.schedule(ns(e.at()), Event::Scripted(e));
        }
        Ok(world)
    }

    /// The robot model of the run.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The simulated drive (true plant state).
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Simulated time now (s).
    pub fn time(&self) -> f64 {
        secs(self.now)
    }

    fn schedule(&mut self, at: Nanos, event: Event) {
        self.order += 1;
        self.queue.push(Scheduled {
            at,
            order: self.order,
            event,
        });
    }

    fn alive(&self, node: Node) -> bool {
        // The composed controller lives and dies with the bridge process.
        let process = match node {
            Node::Controller if self.controller.composed() => Node::Bridge,
            _ => node,
        };
        !self.killed.contains(&node) && !self.killed.contains(&process)
    }

    /// Runs to the end of the duration; returns the trace (and finishes the bag).
    pub fn run(mut self) -> Result<Trace, String> {
        while let Some(next) = self.queue.pop() {
            if next.at > self.end {
                break;
            }
            self.now = next.at;
            self.handle(next.event)?;
        }
        self.device.advance_to(secs(self.end));
        if let Some(bag) = self.bag.take() {
            self.trace.bag_messages = bag.finish()?;
        }
        Ok(self.trace)
    }

    /// Publishes `message` from `from` on `topic`: recorded, and delivered one hop later.
    fn publish(&mut self, from: Node, topic: &'static str, message: Message) -> Result<(), String> {
        if !self.alive(from) {
            return Ok(());
        }
        let at = self.now + self.hop;
        self.record(topic, &message, at)?;
        let to: &[Node] = match &message {
            // The composed controller takes the state inside the bridge, not over DDS, and
            // the bridge takes no effort commands.
            Message::JointState(_) if self.controller.composed() => &[Node::Ik, Node::Supervisor],
            Message::JointState(_) => &[Node::Controller, Node::Ik, Node::Supervisor],
            Message::Effort(_) if self.controller.composed() => &[],
            Message::Effort(_) => &[Node::Bridge],
            Message::TaskSetpoint(_) => &[Node::Ik],
            Message::JointSetpoint(_) => &[Node::Controller],
            Message::PlatformPosition(_) => &[Node::Trajectory, Node::Supervisor],
            Message::ControllerState(_) => &[Node::Trajectory, Node::Supervisor],
            Message::Status(_) => &[Node::Supervisor],
            Message::Estop { .. } => &[
                Node::Bridge,
                Node::Controller,
                Node::Trajectory,
                Node::Supervisor,
            ],
            Message::Diagnostics(_) if topic == "/diagnostics" => &[Node::Supervisor],
            Message::Diagnostics(_) => &[],
        };
        let message = std::rc::Rc::new(message);
        for node in to {
            self.schedule(at, Event::Deliver(*node, std::rc::Rc::clone(&message)));
        }
        Ok(())
    }

    fn record(&mut self, topic: &'static str, message: &Message, log: Nanos) -> Result<(), String> {
        let Some(bag) = self.bag.as_mut() else {
            return Ok(());
        };
        let (now, t) = (
            self.now + EPOCH_S * 1_000_000_000,
            log + EPOCH_S * 1_000_000_000,
        );
        if let (Message::JointState(m), Some(transforms)) = (message, self.transforms.as_mut()) {
            // As cpr-state-publisher would: /tf at its publish_frequency of the joint states'
            // stamps, one hop after each.
            if let Ok(Some(tf)) = transforms.joint_state(m) {
                bag.write("/tf", &tf, t, t + self.hop)?;
            }
        }
        match message {
            Message::JointState(m) => bag.write(topic, m, now, t),
            Message::Effort(m) => bag.write(topic, m, now, t),
            Message::TaskSetpoint(m) => bag.write(topic, m, now, t),
            Message::JointSetpoint(m) => bag.write(topic, m, now, t),
            Message::PlatformPosition(m) => bag.write(topic, m, now, t),
            Message::ControllerState(m) => bag.write(topic, m, now, t),
            Message::Status(m) => bag.write(topic, m, now, t),
            Message::Estop { asserted, .. } => bag.write(topic, &Bool { data: *asserted }, now, t),
            Message::Diagnostics(m) => bag.write(topic, m, now, t),
        }
    }

    fn log(&mut self, node: Node, level: EventLevel, text: String) -> Result<(), String> {
        if !self.alive(node) {
            return Ok(());
        }
        let t = secs(self.now);
        if let Some(bag) = self.bag.as_mut() {
            let now = self.now + EPOCH_S * 1_000_000_000;
            let log = Log {
                stamp: stamp(self.now),
                level: match level {
                    EventLevel::Info => Log::INFO,
                    EventLevel::Warn => Log::WARN,
                    EventLevel::Error => Log::ERROR,
                },
                name: logger_name(node),
                msg: text.clone(),
                file: file!().into(),
                function: "lock-step".into(),
                line: line!(),
            };
            bag.write("/rosout", &log, now, now + self.hop)?;
        }
        self.trace.logs.push(LogLine {
            t,
            node,
            level,
            text,
        });
        Ok(())
    }

    fn diagnostics(&mut self, node: Node, statuses: &[Status]) -> Result<(), String> {
        let array = DiagnosticArray {
            header: Header {
                stamp: stamp(self.now),
                frame_id: String::new(),
            },
            status: statuses
                .iter()
                .map(|s| s.to_message(node.node_name(), "cpr"))
                .collect(),
        };
        self.publish(node, "/diagnostics", Message::Diagnostics(array))
    }

    fn publish_estop(&mut self, writer: u8, asserted: bool) -> Result<(), String> {
        self.estop_sequence[writer as usize] += 1;
        let message = Message::Estop {
            writer,
            sequence: self.estop_sequence[writer as usize],
            asserted,
        };
        if writer == 0 {
            // An outside node (not one of ours): recorded and delivered like any writer.
            let at = self.now + self.hop;
            self.record("/cpr/estop", &message, at)?;
            let message = std::rc::Rc::new(message);
            for node in [
                Node::Bridge,
                Node::Controller,
                Node::Trajectory,
                Node::Supervisor,
            ] {
                self.schedule(at, Event::Deliver(node, std::rc::Rc::clone(&message)));
            }
            Ok(())
        } else {
            self.publish(Node::Supervisor, "/cpr/estop", message)
        }
    }

    fn handle(&mut self, event: Event) -> Result<(), String> {
        let now = secs(self.now);
        match event {
            Event::BridgeCycle => self.bridge_cycle()?,
            Event::BridgeReply {
                request,
                commanded,
                bytes,
                seq,
                sent,
            } => self.bridge_reply(request, commanded, &bytes, seq, sent)?,
            Event::TrajectoryTick => {
                self.schedule(self.now + self.trajectory_period, Event::TrajectoryTick);
                if !self.alive(Node::Trajectory) {
                    return Ok(());
                }
                let step = self.trajectory.step(now);
                if let Some(sp) = &step.setpoint {
                    self.trace.setpoints.push(SetpointSample {
                        t: sp.stamp,
                        position: sp.sample.position,
                    });
                    let message = messages::task_setpoint(sp, stamp(ns(sp.stamp)));
                    self.publish(
                        Node::Trajectory,
                        "/cpr/task_setpoint",
                        Message::TaskSetpoint(message),
                    )?;
                }
                for (level, text) in step.events {
                    self.log(Node::Trajectory, level, text)?;
                }
                if let Some(status) = &step.status {
                    let message = messages::cpr_status(status, stamp(self.now));
                    self.trace.statuses.push((now, message.clone()));
                    self.publish(Node::Trajectory, "/cpr/status", Message::Status(message))?;
                }
                if let Some(d) = &step.diagnostic {
                    self.diagnostics(Node::Trajectory, &[messages::trajectory_status(d)])?;
                }
            }
            Event::ControllerWatchdog => {
                self.schedule(self.now + self.controller_period, Event::ControllerWatchdog);
                // (The composed controller's watchdog runs in the bridge's cycle.)
                if let (true, ControllerSide::Separate(core)) =
                    (self.alive(Node::Controller), &mut self.controller)
                {
                    if let Some(cycle) = core.watchdog(now) {
                        self.publish(
                            Node::Controller,
                            "/cpr/effort_command",
                            Message::Effort(messages::effort_command(&cycle.torque)),
                        )?;
                        if let (true, Some(f)) = (cycle.fault_onset, cycle.fault) {
                            self.log(
                                Node::Controller,
                                EventLevel::Error,
                                format!("{f}: commanding zero torque"),
                            )?;
                        }
                    }
                }
            }
            Event::SupervisorCheck => {
                self.schedule(self.now + self.supervisor_period, Event::SupervisorCheck);
                if self.alive(Node::Supervisor) {
                    if let Some(trip) = self.supervisor.step(now) {
                        self.trace.trips.push((now, trip.reason()));
                        self.publish_estop(Node::Supervisor as u8 + 1, true)?;
                        self.log(
                            Node::Supervisor,
                            EventLevel::Error,
                            format!("e-stop tripped: {}; latched until ~/reset", trip.reason()),
                        )?;
                    }
                }
            }
            Event::SupervisorReport => {
                self.schedule(self.now + self.aggregate_period, Event::SupervisorReport);
                if self.alive(Node::Supervisor) {
                    let report = self.supervisor.report(now);
                    self.diagnostics(Node::Supervisor, &[messages::supervisor_status(&report)])?;
                    let aggregate = messages::aggregate(&report, stamp(self.now));
                    self.publish(
                        Node::Supervisor,
                        "/diagnostics_agg",
                        Message::Diagnostics(aggregate),
                    )?;
                }
            }
            Event::Diagnostics => {
                self.schedule(self.now + ns(1.0), Event::Diagnostics);
                let mut core = self.controller.core().clone();
                if let ControllerSide::Composed { refused, .. } = &self.controller {
                    core.add_rejected_setpoints(*refused);
                }
                let controller = messages::controller_status(&core);
                self.diagnostics(Node::Controller, &[controller])?;
                let ik = messages::ik_status(&self.ik);
                self.diagnostics(Node::Ik, &[ik])?;
                let bridge = self.bridge_statuses();
                self.diagnostics(Node::Bridge, &bridge)?;
            }
            Event::ClockTick => {
                self.schedule(
                    self.now + ns(1.0 / self.options.clock_rate_hz),
                    Event::ClockTick,
                );
                if let Some(bag) = self.bag.as_mut() {
                    let t = self.now + EPOCH_S * 1_000_000_000;
                    bag.write(
                        "/clock",
                        &Clock {
                            clock: stamp(self.now),
                        },
                        t,
                        t,
                    )?;
                }
            }
            Event::Deliver(node, message) => {
                if self.alive(node) {
                    self.deliver(node, &message)?;
                }
            }
            Event::Scripted(e) => match e {
                ScriptedEvent::Estop { .. } => self.publish_estop(0, true)?,
                ScriptedEvent::EstopRelease { .. } => self.publish_estop(0, false)?,
                ScriptedEvent::Kill { node, .. } => {
                    if !self.killed.contains(&node) {
                        self.killed.push(node);
                    }
                }
                ScriptedEvent::Line { item, value, .. } => {
                    let line = &mut self.options.faults.line;
                    match item {
                        "drop" => line.tx_drop = value,
                        "corrupt" => line.tx_corrupt = value,
                        "rx-drop" => line.rx_drop = value,
                        "rx-corrupt" => line.rx_corrupt = value,
                        _ => line.latency_s = value,
                    }
                }
                ScriptedEvent::Reset { .. } => {
                    if self.alive(Node::Supervisor) {
                        match self.supervisor.reset(now) {
                            Ok(accepted) => {
                                self.publish_estop(Node::Supervisor as u8 + 1, false)?;
                                self.log(Node::Supervisor, EventLevel::Info, accepted.message)?;
                                if accepted.rearm {
                                    self.schedule(self.now + ns(0.2), Event::Rearm);
                                }
                            }
                            Err(why) => self.log(Node::Supervisor, EventLevel::Warn, why)?,
                        }
                    }
                }
            },
            Event::Rearm => {
                // The controller's ~/reset and the bridge's ~/enable true, as the supervisor's
                // re-arm chain calls them; the trajectory waits for its own reset.
                let controller = match &mut self.controller {
                    ControllerSide::Separate(core) => core.reset(),
                    ControllerSide::Composed { controller, .. } => controller.reset(),
                };
                if self.alive(Node::Bridge) && !self.bridge.estop_active {
                    self.bridge.estop_latched = false;
                    self.bridge.enable_wanted = true;
                    self.bridge.reset_generation += 1;
                }
                let text = format!("re-armed: controller: {}", controller.unwrap_or_else(|e| e));
                self.log(Node::Supervisor, EventLevel::Info, text)?;
            }
        }
        Ok(())
    }

    fn deliver(&mut self, node: Node, message: &Message) -> Result<(), String> {
        let now = secs(self.now);
        match (node, message) {
            (Node::Bridge, Message::Effort(m)) => match validate_command(&m.data) {
                Ok(torques) => {
                    self.bridge.command = CommandInput {
                        torques,
                        received_at: Some(now),
                        rejected: false,
                    }
                }
                Err(why) => {
                    self.bridge.rejected_commands += 1;
                    self.bridge.command = CommandInput {
                        torques: [0.0; 3],
                        received_at: Some(now),
                        rejected: true,
                    };
                    self.log(
                        Node::Bridge,
                        EventLevel::Warn,
                        format!("effort command rejected ({why}): zero torque"),
                    )?;
                }
            },
            (
                Node::Bridge,
                &Message::Estop {
                    writer,
                    sequence,
                    asserted,
                },
            ) if self.bridge.votes.observe(writer, sequence, asserted) => {
                let asserted = self.bridge.votes.asserted();
                let was = self.bridge.estop_active;
                self.bridge.estop_active = asserted;
                if asserted {
                    self.bridge.estop_latched = true;
                    if !was {
                        self.log(Node::Bridge, EventLevel::Error, "e-stop: zero torque, drive disabled (latched until estop false and ~/enable true)".into())?;
                    }
                }
            }
            (Node::Controller, Message::JointState(state)) => {
                let ControllerSide::Separate(core) = &mut self.controller else {
                    return Ok(());
                };
                let m = messages::joint_measurement(state, time_of(&state.header.stamp))?;
                let cycle = core.measurement(now, &m);
                self.publish(
                    Node::Controller,
                    "/cpr/effort_command",
                    Message::Effort(messages::effort_command(&cycle.torque)),
                )?;
                let message = messages::controller_state(&cycle, state.header.stamp);
                self.trace.controller_states.push((now, message.clone()));
                self.publish(
                    Node::Controller,
                    "/cpr/controller_state",
                    Message::ControllerState(message),
                )?;
                if let (true, Some(f)) = (cycle.fault_onset, cycle.fault) {
                    self.log(
                        Node::Controller,
                        EventLevel::Error,
                        format!("fault: {f}; commanding zero torque"),
                    )?;
                }
            }
            (Node::Controller, Message::JointSetpoint(sp)) => {
                let target = messages::joint_target(sp, time_of(&sp.header.stamp));
                let model = self.model;
                let accepted = match (&mut self.controller, target) {
                    (ControllerSide::Separate(core), Some(t)) => core.joint_setpoint(now, &t),
                    // The composed controller's DDS side: the rule before the slot.
                    (ControllerSide::Composed { slot, refused, .. }, Some(t)) => {
                        let checked = check_joint_setpoint(&model, &t);
                        match checked {
                            Ok(()) => {
                                *slot = Some(SetpointInput {
                                    target: t,
                                    arrived: now,
                                })
                            }
                            Err(_) => *refused += 1,
                        }
                        checked
                    }
                    (_, None) => Ok(()),
                };
                if let Err(why) = accepted {
                    self.log(Node::Controller, EventLevel::Warn, why.to_string())?;
                }
            }
            (
                Node::Controller,
                &Message::Estop {
                    writer,
                    sequence,
                    asserted,
                },
            ) => {
                let votes = self.votes.entry(Node::Controller).or_default();
                // (The composed controller has the bridge's reading, at each cycle start.)
                let ControllerSide::Separate(core) = &mut self.controller else {
                    return Ok(());
                };
                if votes.observe(writer, sequence, asserted) && core.estop(votes.asserted()) {
                    self.publish(
                        Node::Controller,
                        "/cpr/effort_command",
                        Message::Effort(messages::effort_command(&Vector3::zeros())),
                    )?;
                    self.log(
                        Node::Controller,
                        EventLevel::Error,
                        "e-stop: zero torque, latched until ~/reset".into(),
                    )?;
                }
            }
            (Node::Ik, Message::TaskSetpoint(task)) => {
                let outcome = self.ik.task_setpoint(&messages::task_target(task));
                if let Some(motion) = outcome.motion() {
                    let message = messages::joint_setpoint(task.header.clone(), motion);
                    self.publish(
                        Node::Ik,
                        "/cpr/joint_setpoint",
                        Message::JointSetpoint(message),
                    )?;
                }
                if let Some(why) = outcome.rejection() {
                    self.log(
                        Node::Ik,
                        EventLevel::Warn,
                        format!("rejected task setpoint: {why}; holding the last valid one"),
                    )?;
                }
            }
            (Node::Ik, Message::JointState(state)) => {
                let angles = messages::screw_values(state, &state.position, "position")
                    .ok()
                    .map(Vector3::from);
                if let Some(p) = angles.and_then(|theta| self.ik.platform_position(&theta)) {
                    let message = messages::platform_position(&p, state.header.stamp);
                    self.publish(
                        Node::Ik,
                        "/cpr/platform_position",
                        Message::PlatformPosition(message),
                    )?;
                }
            }
            (Node::Trajectory, Message::PlatformPosition(p)) => {
                let point = Vector3::new(p.point.x, p.point.y, p.point.z);
                self.trajectory
                    .platform_position(time_of(&p.header.stamp), point);
            }
            (Node::Trajectory, Message::ControllerState(c)) => {
                self.trajectory
                    .controller_state(now, c.external_force.z, c.fault);
            }
            (
                Node::Trajectory,
                &Message::Estop {
                    writer,
                    sequence,
                    asserted,
                },
            ) => {
                let votes = self.votes.entry(Node::Trajectory).or_default();
                if votes.observe(writer, sequence, asserted) {
                    let asserted = votes.asserted();
                    self.trajectory.estop(now, asserted);
                }
            }
            (Node::Supervisor, Message::JointState(state)) => {
                if let Ok(m) = messages::joint_measurement(state, time_of(&state.header.stamp)) {
                    self.supervisor.joint_state(now, &m);
                }
            }
            (Node::Supervisor, Message::ControllerState(c)) => {
                self.supervisor
                    .controller_state(now, messages::position_error(c));
            }
            (Node::Supervisor, Message::PlatformPosition(p)) => {
                self.supervisor.platform_position(now, p.point.z)
            }
            (Node::Supervisor, Message::Status(s)) => {
                self.supervisor
                    .status(now, Phase::parse(&s.phase), Mode::parse(&s.mode));
            }
            (Node::Supervisor, Message::Diagnostics(array)) => {
                for s in &array.status {
                    self.supervisor
                        .diagnostic(now, &s.name, s.level, &s.message);
                }
            }
            (
                Node::Supervisor,
                &Message::Estop {
                    writer,
                    sequence,
                    asserted,
                },
            ) => {
                let votes = self.votes.entry(Node::Supervisor).or_default();
                if votes.observe(writer, sequence, asserted) {
                    let all = votes.asserted();
                    if self.supervisor.estop_heard(all, asserted) == EstopReaction::Reassert {
                        self.publish_estop(Node::Supervisor as u8 + 1, true)?;
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn wire(&self, bytes: usize) -> Nanos {
        let config = &self.bridge.config;
        ns(wire_time_s(
            bytes,
            config.baud_rate,
            config.parity.bits_per_byte(),
        ))
    }

    /// One cycle of the bridge: the previous exchange, if unanswered, timed out; the session
    /// chooses; the request crosses the line and the drive answers.
    fn bridge_cycle(&mut self) -> Result<(), String> {
        let now = secs(self.now);
        self.sample_plant();
        if !self.alive(Node::Bridge) {
            // A dead bridge sends nothing: the drive's watchdog zeroes the torque.
            self.schedule(self.now + self.bridge_period, Event::BridgeCycle);
            return Ok(());
        }
        if let Some((_, false)) = self.bridge.pending.take() {
            self.bridge.session.timeout();
            self.composed_no_state(now)?;
        }
        // The composed controller: the e-stop and the newest setpoint at the cycle start (also
        // while the link is down, as the serial thread's loop does), then its torque
        // (computed from the last State reply) is this cycle's command.
        if let ControllerSide::Composed {
            controller, slot, ..
        } = &mut self.controller
        {
            let setpoint = slot.take();
            let published =
                controller.begin_cycle(now, self.bridge.estop_active, setpoint.as_ref());
            self.bridge.command = controller.command(now);
            if let Some(p) = published {
                self.publish_composed(&p, stamp(self.now))?;
            }
        }
        let faults = self.options.faults.line.clone();
        if faults.disconnected(now).is_some() {
            if self.bridge.connected {
                self.bridge.connected = false;
                self.bridge.session.disconnected();
                self.log(Node::Bridge, EventLevel::Error, "serial link lost: the port vanished; reconnecting (the drive watchdog holds zero torque)".into())?;
            }
            self.composed_no_state(now)?;
            self.schedule(self.now + self.bridge_period, Event::BridgeCycle);
            return Ok(());
        }
        if !self.bridge.connected {
            self.bridge.connected = true;
            self.bridge.session.connected();
            self.bridge.decoder = Decoder::new();
            self.log(
                Node::Bridge,
                EventLevel::Info,
                "serial link: reconnected".into(),
            )?;
        }
        let config = &self.bridge.config;
        let inputs = CycleInputs {
            now,
            enable_wanted: self.bridge.enable_wanted,
            estop: self.bridge.estop_active || self.bridge.estop_latched,
            reset_generation: self.bridge.reset_generation,
            command: self.bridge.command,
            torque_limit: config.torque_limit,
        };
        let choice = self.bridge.session.choose(&inputs);
        self.bridge.seq = self.bridge.seq.wrapping_add(1);
        let seq = self.bridge.seq;
        let address = config.rs485_address;
        let timeout = ns(config.timeout.as_secs_f64());
        let bytes = choice
            .request
            .to_bytes(address, seq)
            .map_err(|e| format!("bridge: cannot encode {:?}: {e:?}", choice.request))?;
        let bytes = bytes.as_slice().to_vec();
        let arrives = self.now + self.wire(bytes.len());
        self.bridge.pending = Some((self.now, false));
        let mut next_cycle = self.now + self.bridge_period;
        let stalled = faults.stalled(now);
        let (mut dropped, mut corrupted) = (0, 0);
        let received = mangle(
            &bytes,
            faults.rx_drop,
            faults.rx_corrupt,
            &mut self.rng,
            &mut dropped,
            &mut corrupted,
        );
        self.device.advance_to(secs(arrives));
        let mut reply = None;
        if !stalled {
            for frame in self.bridge.drive_decoder.decode(&received).flatten() {
                if let Some(r) = self.device.handle_frame(&frame) {
                    reply = Some((r, frame.seq()));
                }
            }
        }
        if let Some((r, reply_seq)) = reply {
            let out = r
                .to_bytes(address, reply_seq)
                .map_err(|e| format!("drive: cannot encode {r:?}: {e:?}"))?;
            let sent = mangle(
                out.as_slice(),
                faults.tx_drop,
                faults.tx_corrupt,
                &mut self.rng,
                &mut dropped,
                &mut corrupted,
            );
            let at = arrives + ns(20e-6 + faults.latency_s) + self.wire(out.as_slice().len());
            if at <= self.now + timeout {
                self.schedule(
                    at,
                    Event::BridgeReply {
                        request: choice.request,
                        commanded: choice.commanded,
                        bytes: sent,
                        seq,
                        sent: arrives,
                    },
                );
                next_cycle = next_cycle.max(at);
            } else {
                // It comes after the timeout: the bridge has given up on it.
                next_cycle = next_cycle.max(self.now + timeout);
            }
        } else {
            next_cycle = next_cycle.max(self.now + timeout);
        }
        self.schedule(next_cycle, Event::BridgeCycle);
        Ok(())
    }

    fn bridge_reply(
        &mut self,
        request: Request,
        commanded: [f64; 3],
        bytes: &[u8],
        seq: u8,
        sampled: Nanos,
    ) -> Result<(), String> {
        let now = secs(self.now);
        let mut decoded = None;
        for frame in self.bridge.decoder.decode(bytes).flatten() {
            if frame.seq() == seq {
                decoded = Reply::decode(&frame).ok();
            }
        }
        let Some(reply) = decoded else {
            return Ok(());
        };
        if let Some(p) = self.bridge.pending.as_mut() {
            p.1 = true;
        }
        let outcome = self.bridge.session.reply(now, &request, reply, commanded);
        if let Some(sample) = outcome.sample {
            let message = messages::joint_state(
                stamp(sampled),
                &sample.position,
                &sample.velocity,
                &sample.effort,
            );
            // The composed controller's torque first (the next cycle's command), as the
            // bridge's serial thread runs it before handing the state to its DDS side.
            if let ControllerSide::Composed { controller, .. } = &mut self.controller {
                let m = messages::joint_measurement(&message, time_of(&message.header.stamp))?;
                let p = controller.state(now, &m);
                self.publish_composed(&p, stamp(sampled))?;
            }
            self.publish(
                Node::Bridge,
                "/cpr/joint_states",
                Message::JointState(message),
            )?;
        }
        Ok(())
    }

    /// A cycle of the composed controller without a State reply: its watchdog.
    fn composed_no_state(&mut self, now: f64) -> Result<(), String> {
        if let ControllerSide::Composed { controller, .. } = &mut self.controller {
            if let Some(p) = controller.no_state(now) {
                self.publish_composed(&p, stamp(self.now))?;
            }
        }
        Ok(())
    }

    /// What the composed controller's cycle hands its DDS side, published as
    /// `cpr-controller` publishes it (from the bridge process).
    fn publish_composed(&mut self, p: &Published, state_stamp: Time) -> Result<(), String> {
        let cycle: &ControlCycle = &p.cycle;
        self.publish(
            Node::Controller,
            "/cpr/effort_command",
            Message::Effort(messages::effort_command(&cycle.torque)),
        )?;
        match p.kind {
            PublishedKind::Measurement => {
                let message = messages::controller_state(cycle, state_stamp);
                self.trace
                    .controller_states
                    .push((secs(self.now), message.clone()));
                self.publish(
                    Node::Controller,
                    "/cpr/controller_state",
                    Message::ControllerState(message),
                )?;
            }
            PublishedKind::Estop => {
                self.log(
                    Node::Controller,
                    EventLevel::Error,
                    "e-stop: zero torque, latched until ~/reset".into(),
                )?;
                return Ok(());
            }
            PublishedKind::Watchdog => {}
        }
        if let (true, Some(f)) = (cycle.fault_onset, cycle.fault) {
            self.log(
                Node::Controller,
                EventLevel::Error,
                format!("fault: {f}; commanding zero torque"),
            )?;
        }
        Ok(())
    }

    fn sample_plant(&mut self) {
        self.device.advance_to(secs(self.now));
        let plant = self.device.plant();
        let sample = TraceSample {
            t: secs(self.now),
            position: plant
                .platform_position()
                .unwrap_or_else(|| Vector3::repeat(f64::NAN)),
            screw_angles: plant.screw_angles(),
            torque: plant.torque(),
            drive_enabled: self.device.enabled(),
            chest_depth: plant.chest_depth().unwrap_or(0.0),
            chest_force: plant.chest_force(),
        };
        self.trace.samples.push(sample);
    }

    /// The bridge's statuses on /diagnostics, as its node reports them.
    fn bridge_statuses(&self) -> Vec<Status> {
        let c = self.bridge.session.counters();
        let now = secs(self.now);
        let link = if self.bridge.connected {
            Status::new(
                "serial link",
                Level::Ok,
                format!("simulated line at {} baud", self.bridge.config.baud_rate),
            )
        } else {
            Status::new("serial link", Level::Error, "the port vanished")
        };
        let age = self.bridge.command.received_at.map(|t| now - t);
        let limit = self.bridge.session.config().staleness_limit_s();
        let commands = match age {
            // As the composed bridge reports it: no effort commands to go stale.
            _ if self.controller.composed() => Status::new(
                "effort commands",
                Level::Ok,
                "composed: torques from /cpr/cpr_controller in the serial thread",
            ),
            None => Status::new(
                "effort commands",
                Level::Warn,
                "no effort command received yet: zero torque",
            ),
            Some(a) if a > limit => Status::new(
                "effort commands",
                Level::Error,
                format!(
                    "effort commands stale (older than {} cycles): zero torque",
                    self.bridge.config.command_timeout_cycles
                ),
            ),
            Some(_) => Status::new("effort commands", Level::Ok, "fresh effort commands"),
        }
        .value("late_torque_cycles", c.late_commands)
        .value("stale_episodes", c.stale_episodes)
        .value("rejected", self.bridge.rejected_commands);
        let enabled = self.device.enabled();
        let drive = if self.bridge.estop_active || self.bridge.estop_latched {
            Status::new("drive", Level::Error, "e-stop: zero torque, drive disabled")
        } else if enabled {
            Status::new("drive", Level::Ok, "enabled")
        } else {
            Status::new("drive", Level::Warn, "not enabled yet")
        }
        .value("enabled", enabled)
        .value("estop_latched", self.bridge.estop_latched);
        vec![link, commands, drive]
    }

    /// The controller core (tests read its state).
    pub fn controller(&self) -> &ControllerCore {
        self.controller.core()
    }

    /// Advances the run until simulated time `t` (s) or its end; false when it ended.
    pub fn run_until(&mut self, t: f64) -> Result<bool, String> {
        let until = ns(t).min(self.end);
        while let Some(next) = self.queue.peek() {
            if next.at > until {
                break;
            }
            let next = self.queue.pop().expect("peeked");
            self.now = next.at;
            self.handle(next.event)?;
        }
        self.now = until;
        Ok(until < self.end)
    }

    /// The trace so far.
    pub fn trace(&self) -> &Trace {
        &self.trace
    }

    /// Ends the run at the current time: finishes the bag, returns the trace.
    pub fn finish(mut self) -> Result<Trace, String> {
        if let Some(bag) = self.bag.take() {
            self.trace.bag_messages = bag.finish()?;
        }
        Ok(self.trace)
    }

    /// The trajectory's compressions so far (from its last status).
    pub fn compressions(&self) -> u32 {
        self.trace.last_status().map_or(0, |s| s.compressions_done)
    }

    /// The time (s) a node was killed, none for the others.
    pub fn killed(&self) -> &[Node] {
        &self.killed
    }

    /// The model's platform position for screw angles (m).
    pub fn fk(&self, angles: &Vector3<f64>) -> Option<Vector3<f64>> {
        cpr_model::kinematics::forward_kinematics_from_screw_angles(&self.model, angles)
            .ok()
            .map(|c| c.platform_position)
    }

    /// The chest's model force at a depth (N), if the run has a chest.
    pub fn chest_force(&self, depth: f64) -> Option<f64> {
        self.options
            .chest_at_height()
            .map(|c| c.elastic_force(depth))
    }

    /// Drive time (s) of the device.
    pub fn drive_time(&self) -> f64 {
        self.device.time()
    }

    /// The run's options.
    pub fn options(&self) -> &SimOptions {
        &self.options
    }
}

/// Runs `options` to the end.
pub fn run(options: SimOptions) -> Result<Trace, String> {
    World::new(options)?.run()
}
