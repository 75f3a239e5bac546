//! `cpr-supervisor`: the safety supervisor (DESIGN.md §9). Watches the freshness of
//! /cpr/joint_states (bridge), /cpr/controller_state (controller), /cpr/platform_position
//! (IK) and /cpr/status (trajectory); the tracking error; the force on the platform estimated
//! from the measured motor torques through the model (Jᵀ); the compression depth below the
//! start position; and /diagnostics. Any cause trips /cpr/estop true (reliable, transient
//! local: latched), logged on /rosout and reported on /diagnostics; `~/reset`
//! (std_srvs/Trigger) refuses while a cause persists, else publishes false. /diagnostics is
//! aggregated into /diagnostics_agg: one status per node and an overall one.
//!
//! The recorder is not watched for liveness, and its diagnostics never trip (WARN at most in
//! the aggregate): a lost bag must not stop compressions.

use cpr_model::RobotModel;
use cpr_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use cpr_msgs::geometry_msgs::PointStamped;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::{Bool, Header};
use cpr_msgs::std_srvs::{SetBool, SetBoolRequest, Trigger, TriggerRequest, TriggerResponse};
use cpr_msgs::{ControllerState, CprStatus};
use cpr_params::{ParamValue, ParameterDeclaration, UndeclaredPolicy};
use cpr_ros::joints::screw_values;
use cpr_ros::{
    exit_bad_input, robot_model, robot_parameter_declarations, shutdown_signal, time, Diagnostics,
    EstopInput, EstopVotes, Level, NodeSpec, RosNode, StartupError, Status, TopicRole, Wire,
};
use cpr_supervisor::aggregate::{self, Aggregator};
use cpr_supervisor::estimate::{linearise, tracking_error, ForceEstimator, Linearisation};
use cpr_supervisor::monitor::{Limits, Monitor, Watched};
use futures::StreamExt;
use nalgebra::Vector3;
use std::time::{Duration, Instant};

const PROGRAM: &str = "cpr-supervisor";

fn timeout_name(w: Watched) -> String {
    format!("{}_timeout", w.topic())
}

fn spec() -> NodeSpec {
    let d = Limits::default();
    let mut parameters = robot_parameter_declarations();
    for w in Watched::ALL {
        parameters.push(
            ParameterDeclaration::new(timeout_name(w), d.freshness[w as usize])
                .description(format!(
                    "no /{} for this long (s) trips the e-stop ({})",
                    w.topic(),
                    w.meaning()
                ))
                .float_range(0.005, 60.0, 0.0),
        );
    }
    parameters.extend([
        ParameterDeclaration::new("max_force", d.max_force)
            .description("force estimate on the platform above this (N) for force_hold trips")
            .float_range(1.0, 5000.0, 0.0),
        ParameterDeclaration::new("force_filter_bandwidth", 150.0)
            .description("low-pass of the force estimate (rad/s)")
            .float_range(1.0, 5000.0, 0.0),
        ParameterDeclaration::new("force_hold", d.force_hold)
            .description("how long the force must stay above max_force (s)")
            .float_range(0.0, 1.0, 0.0),
        ParameterDeclaration::new("max_depth", d.max_depth)
            .description("maximum compression depth below the start position (m); guideline 0.060")
            .float_range(0.005, 0.1, 0.0),
        ParameterDeclaration::new("depth_margin", d.depth_margin)
            .description("depth beyond max_depth + depth_margin trips (m)")
            .float_range(0.0, 0.05, 0.0),
        ParameterDeclaration::new("max_tracking_error", d.max_tracking_error)
            .description(
                "tracking error of the platform above this (m) for tracking_error_hold trips",
            )
            .float_range(1e-7, 0.1, 0.0),
        ParameterDeclaration::new("tracking_error_hold", d.tracking_error_hold)
            .description("how long the tracking error must stay above its limit (s)")
            .float_range(0.0, 5.0, 0.0),
        ParameterDeclaration::new("trip_on_diagnostics", true).description(
            "a node's ERROR on /diagnostics (other than the e-stop's) trips when it persists",
        ),
        ParameterDeclaration::new(
            "diagnostic_error_hold",
            d.diagnostic_error_hold.unwrap_or(3.0),
        )
        .description("how long a /diagnostics ERROR must persist to trip (s)")
        .float_range(0.0, 600.0, 0.0),
        ParameterDeclaration::new("diagnostic_stale", d.diagnostic_stale)
            .description(
                "a component not reported for this long (s) is STALE; its ERROR no longer counts",
            )
            .float_range(0.5, 600.0, 0.0),
        ParameterDeclaration::new(
            "non_critical_nodes",
            ParamValue::StringArray(vec!["cpr_recorder".into()]),
        )
        .description("nodes whose diagnostics never trip (WARN at most in /diagnostics_agg)")
        .read_only(),
        ParameterDeclaration::new("rearm_on_reset", true).description(
            "after an accepted ~/reset also clear the controller's latch and re-enable the drive",
        ),
        ParameterDeclaration::new("controller_reset_service", "cpr_controller/reset")
            .description("the controller's latch reset (std_srvs/Trigger)")
            .read_only(),
        ParameterDeclaration::new("bridge_enable_service", "cpr_dct0040_bridge/enable")
            .description("the bridge's drive enable (std_srvs/SetBool)")
            .read_only(),
        ParameterDeclaration::new("check_rate_hz", 200.0)
            .description("rate of the checks (Hz)")
            .float_range(10.0, 2000.0, 0.0)
            .read_only(),
        ParameterDeclaration::new("aggregate_rate_hz", 1.0)
            .description("rate of /diagnostics_agg (Hz)")
            .float_range(0.1, 50.0, 0.0)
            .read_only(),
    ]);
    NodeSpec {
        default_name: "cpr_supervisor",
        default_namespace: "/cpr",
        parameters,
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    }
}

fn limits_from(node: &RosNode) -> Limits {
    let d = Limits::default();
    let get = |name: &str, default: f64| node.parameter_f64(name).unwrap_or(default);
    let mut freshness = d.freshness;
    for w in Watched::ALL {
        freshness[w as usize] = get(&timeout_name(w), d.freshness[w as usize]);
    }
    let trip_on_diagnostics = !matches!(
        node.parameter("trip_on_diagnostics"),
        Some(ParamValue::Bool(false))
    );
    Limits {
        freshness,
        max_force: get("max_force", d.max_force),
        force_hold: get("force_hold", d.force_hold),
        max_depth: get("max_depth", d.max_depth),
        depth_margin: get("depth_margin", d.depth_margin),
        max_tracking_error: get("max_tracking_error", d.max_tracking_error),
        tracking_error_hold: get("tracking_error_hold", d.tracking_error_hold),
        diagnostic_error_hold: trip_on_diagnostics.then(|| get("diagnostic_error_hold", 3.0)),
        diagnostic_stale: get("diagnostic_stale", d.diagnostic_stale),
    }
}

/// Screw angles, rates and torques in screw_1..3 order (by name when names are given).
type Screws = (Vector3<f64>, Vector3<f64>, Option<Vector3<f64>>);

fn screws(state: &JointState) -> Option<Screws> {
    let pick = |values: &[f64]| screw_values(state, values, "").ok().map(Vector3::from);
    Some((
        pick(&state.position)?,
        pick(&state.velocity)?,
        pick(&state.effort),
    ))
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

fn estop_message(data: bool) -> Bool {
    Bool { data }
}

async fn run(node: &mut RosNode, model: RobotModel) -> Result<(), StartupError> {
    let log = node.logger();
    let limits = limits_from(node);
    let non_critical = match node.parameter("non_critical_nodes") {
        Some(ParamValue::StringArray(v)) => v,
        _ => vec!["cpr_recorder".into()],
    };
    let own = node.identity.name.clone();
    let check_period = 1.0 / node.parameter_f64("check_rate_hz").unwrap_or(200.0);
    let aggregate_period = 1.0 / node.parameter_f64("aggregate_rate_hz").unwrap_or(1.0);
    let mut monitor = Monitor::new(limits, &own, non_critical.clone());
    let expected: Vec<String> = Watched::ALL.iter().map(|w| w.node().to_string()).collect();
    let mut aggregator = Aggregator::new(limits.diagnostic_stale, expected, non_critical);

    let joint_states = node.subscription::<JointState>("joint_states", TopicRole::Sensor)?;
    let controller = node.subscription::<ControllerState>("controller_state", TopicRole::Stream)?;
    let positions = node.subscription::<PointStamped>("platform_position", TopicRole::Stream)?;
    let status = node.subscription::<CprStatus>("status", TopicRole::Latched)?;
    let diagnostics_in = node.subscription::<DiagnosticArray>("/diagnostics", TopicRole::Event)?;
    let estop_in = EstopInput::new(node, "estop")?;
    let mut estop_votes = EstopVotes::default();
    let estop = node.publisher::<Bool>("estop", TopicRole::Latched)?;
    let aggregate_out = node.publisher::<DiagnosticArray>("/diagnostics_agg", TopicRole::Event)?;
    let reset = node.service::<Trigger>("~/reset")?;
    let text = |name: &str, default: &str| match node.parameter(name) {
        Some(ParamValue::String(v)) => v,
        _ => default.to_string(),
    };
    let controller_reset_name = text("controller_reset_service", "cpr_controller/reset");
    let bridge_enable_name = text("bridge_enable_service", "cpr_dct0040_bridge/enable");
    let controller_reset = std::sync::Arc::new(node.client::<Trigger>(&controller_reset_name)?);
    let bridge_enable = std::sync::Arc::new(node.client::<SetBool>(&bridge_enable_name)?);
    let mut rearm = !matches!(
        node.parameter("rearm_on_reset"),
        Some(ParamValue::Bool(false))
    );
    let diagnostics = Diagnostics::new(node)?;
    let mut changes = node.take_parameter_changes().expect("taken once");
    log.info(&format!(
        "{} up: freshness {:?} s, max force {} N, max depth {} + {} mm, max tracking error {} mm",
        node.fully_qualified_name(),
        limits.freshness,
        limits.max_force,
        limits.max_depth * 1e3,
        limits.depth_margin * 1e3,
        limits.max_tracking_error * 1e3,
    ));

    let epoch = Instant::now();
    let clock = move || epoch.elapsed().as_secs_f64();
    let js_stream = joint_states.async_stream();
    let cs_stream = controller.async_stream();
    let pos_stream = positions.async_stream();
    let status_stream = status.async_stream();
    let diag_stream = diagnostics_in.async_stream();
    let estop_stream = estop_in.stream();
    let reset_stream = reset.receive_request_stream();
    tokio::pin!(
        js_stream,
        cs_stream,
        pos_stream,
        status_stream,
        diag_stream,
        estop_stream,
        reset_stream
    );
    let shutdown = shutdown_signal();
    tokio::pin!(shutdown);
    let mut checks = tokio::time::interval(Duration::from_secs_f64(check_period));
    checks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut report = tokio::time::interval(Duration::from_secs_f64(aggregate_period));
    let mut lin: Option<Linearisation> = None;
    let mut force = ForceEstimator::new(
        node.parameter_f64("force_filter_bandwidth")
            .unwrap_or(150.0),
    );
    // Whether the e-stop on the bus is true (from anyone), as last heard.
    let mut estop_on_bus = false;
    loop {
        let mut publish_report = false;
        tokio::select! {
            biased;
            _ = &mut shutdown => {
                log.info("shutting down");
                return Ok(());
            }
            Some(received) = js_stream.next() => {
                if let Ok((state, _)) = received {
                    let t = clock();
                    monitor.seen(Watched::JointStates, t);
                    if let Some((angles, rates, torques)) = screws(&state) {
                        lin = linearise(&model, &angles, None);
                        let stamp = time::seconds(&state.header.stamp);
                        let f = force.update(&model, stamp, &angles, &rates, torques.as_ref());
                        monitor.force(t, f.map(|f| f.norm()));
                    }
                }
            }
            Some(received) = cs_stream.next() => {
                if let Ok((state, _)) = received {
                    let t = clock();
                    monitor.seen(Watched::ControllerState, t);
                    let e = &state.position_error;
                    if let (Some(l), true) = (lin, e.len() == 3 && e.iter().all(|x| x.is_finite())) {
                        monitor.tracking_error(t, tracking_error(&l, &Vector3::new(e[0], e[1], e[2])));
                    }
                }
            }
            Some(received) = pos_stream.next() => {
                if let Ok((p, _)) = received {
                    let t = clock();
                    monitor.seen(Watched::PlatformPosition, t);
                    if p.point.z.is_finite() {
                        monitor.platform_z(t, p.point.z);
                    }
                }
            }
            Some(received) = status_stream.next() => {
                if let Ok((s, _)) = received {
                    let t = clock();
                    monitor.seen(Watched::Status, t);
                    monitor.status(t, &s.phase, &s.mode);
                }
            }
            Some(received) = diag_stream.next() => {
                if let Ok((array, _)) = received {
                    let t = clock();
                    for s in &array.status {
                        aggregator.update(t, &s.name, s.level, &s.message);
                        monitor.diagnostic(t, &s.name, s.level, &s.message);
                    }
                }
            }
            Some(sample) = estop_stream.next() => {
                if estop_votes.observe(sample) {
                    estop_on_bus = estop_votes.asserted();
                    if !sample.asserted && monitor.trip().is_some() {
                        // Someone else released it while we are tripped: latched means latched.
                        let _ = estop.publish(estop_message(true));
                        log.warn("e-stop released by another node while the supervisor is tripped: asserted again (use ~/reset)");
                    }
                }
            }
            Some(request) = reset_stream.next() => {
                if let Ok((id, _)) = request {
                    let (success, message) = match monitor.reset(clock()) {
                        Ok(m) => {
                            let _ = estop.publish(estop_message(false));
                            if rearm {
                                tokio::spawn(rearm_chain(
                                    std::sync::Arc::clone(&controller_reset),
                                    std::sync::Arc::clone(&bridge_enable),
                                    log.clone(),
                                ));
                                (true, format!("{m}; re-arming the controller and the drive; the trajectory stays STOPPED until its reset"))
                            } else {
                                (true, format!("{m}; now reset the controller (~/reset), enable the bridge (~/enable) and reset the trajectory"))
                            }
                        }
                        Err(m) => (false, m),
                    };
                    if success { log.info(&message) } else { log.warn(&message) }
                    let _ = reset.async_send_response(id, Wire(TriggerResponse { success, message })).await;
                    publish_report = true;
                }
            }
            Some(change) = changes.recv() => {
                let l = &mut monitor.limits;
                let v = change.value.as_f64();
                match (change.name.as_str(), v) {
                    ("max_force", Some(v)) => l.max_force = v,
                    ("force_hold", Some(v)) => l.force_hold = v,
                    ("force_filter_bandwidth", Some(v)) => force.bandwidth = v,
                    ("rearm_on_reset", _) => rearm = matches!(change.value, ParamValue::Bool(true)),
                    ("max_depth", Some(v)) => l.max_depth = v,
                    ("depth_margin", Some(v)) => l.depth_margin = v,
                    ("max_tracking_error", Some(v)) => l.max_tracking_error = v,
                    ("tracking_error_hold", Some(v)) => l.tracking_error_hold = v,
                    ("diagnostic_error_hold", Some(v)) if l.diagnostic_error_hold.is_some() => {
                        l.diagnostic_error_hold = Some(v)
                    }
                    ("trip_on_diagnostics", _) => {
                        l.diagnostic_error_hold = matches!(change.value, ParamValue::Bool(true))
                            .then(|| node.parameter_f64("diagnostic_error_hold").unwrap_or(3.0));
                    }
                    ("diagnostic_stale", Some(v)) => {
                        l.diagnostic_stale = v;
                        aggregator.stale_after = v;
                    }
                    (name, Some(v)) => {
                        if let Some(w) = Watched::ALL.into_iter().find(|w| timeout_name(*w) == name) {
                            l.freshness[w as usize] = v;
                        }
                    }
                    _ => {}
                }
                log.info(&format!("parameter {} = {}", change.name, change.value));
            }
            _ = report.tick() => {
                for (writer, asserted) in estop_in.prune(node, &mut estop_votes) {
                    log.info(&format!("e-stop writer {} left the graph (it said {asserted})", cpr_ros::qos_audit::guid_text(&writer)));
                }
                estop_on_bus = estop_votes.asserted();
                publish_report = true;
            }
            // Last: messages that queued up while this process was not scheduled are taken
            // in before the next check.
            _ = checks.tick() => {
                let t = clock();
                if let Some(trip) = monitor.step(t) {
                    let _ = estop.publish(estop_message(true));
                    log.error(&format!("e-stop tripped: {}; latched until ~/reset", trip.reason()));
                    publish_report = true;
                }
            }
        }
        if publish_report {
            let t = clock();
            publish_reports(
                &mut monitor,
                &aggregator,
                &diagnostics,
                &aggregate_out,
                &own,
                t,
                estop_on_bus,
            );
        }
    }
}

/// After a reset: once /cpr/estop false has reached them, clear the controller's latch and
/// re-enable the drive (each retried for up to 3 s; the outcome is logged).
async fn rearm_chain(
    controller: std::sync::Arc<cpr_ros::node::ServiceClient<Trigger>>,
    bridge: std::sync::Arc<cpr_ros::node::ServiceClient<SetBool>>,
    log: cpr_ros::Logger,
) {
    let deadline = Instant::now() + Duration::from_secs(3);
    let mut outcome = (None, None);
    while Instant::now() < deadline && (outcome.0.is_none() || outcome.1.is_none()) {
        tokio::time::sleep(Duration::from_millis(200)).await;
        if outcome.0.is_none() {
            let reply = tokio::time::timeout(Duration::from_secs(1), async {
                let id = controller
                    .async_send_request(Wire(TriggerRequest::default()))
                    .await
                    .ok()?;
                controller.async_receive_response(id).await.ok()
            })
            .await;
            if let Ok(Some(Wire(r))) = reply {
                if r.success {
                    outcome.0 = Some(r.message);
                }
            }
        }
        if outcome.1.is_none() {
            let reply = tokio::time::timeout(Duration::from_secs(1), async {
                let id = bridge
                    .async_send_request(Wire(SetBoolRequest { data: true }))
                    .await
                    .ok()?;
                bridge.async_receive_response(id).await.ok()
            })
            .await;
            if let Ok(Some(Wire(r))) = reply {
                if r.success {
                    outcome.1 = Some(r.message);
                }
            }
        }
    }
    match outcome {
        (Some(c), Some(b)) => log.info(&format!("re-armed: controller: {c}; drive: {b}")),
        (c, b) => log.warn(&format!(
            "re-arm incomplete: controller: {}; drive: {} (call their services by hand)",
            c.unwrap_or_else(|| "no success".into()),
            b.unwrap_or_else(|| "no success".into())
        )),
    }
}

/// The supervisor's own status on /diagnostics and the aggregate on /diagnostics_agg.
fn publish_reports(
    monitor: &mut Monitor,
    aggregator: &Aggregator,
    diagnostics: &Diagnostics,
    aggregate_out: &ros2_client::Publisher<DiagnosticArray>,
    own: &str,
    t: f64,
    estop_on_bus: bool,
) {
    let causes = monitor.causes(t);
    let (force, tracking, depth) = monitor.readings();
    let (force_peak, tracking_peak) = monitor.take_peaks();
    let (level, message) = match monitor.trip() {
        Some(trip) => (Level::Error, format!("e-stop tripped: {}", trip.reason())),
        None if estop_on_bus => (Level::Error, "e-stop asserted by another node".to_string()),
        None if !causes.is_empty() => (Level::Warn, "cause present".to_string()),
        None => (Level::Ok, "supervising".to_string()),
    };
    let ages = Watched::ALL.map(|w| {
        monitor
            .age(w, t)
            .map(|a| format!("{:.1}", a * 1e3))
            .unwrap_or_else(|| "never".into())
    });
    let own_status = Status::new("supervisor", level, message.clone())
        .value("tripped", monitor.trip().is_some())
        .value(
            "causes_now",
            causes
                .iter()
                .map(|c| c.reason())
                .collect::<Vec<_>>()
                .join("; "),
        )
        .value(
            "force_estimate_n",
            force
                .map(|f| format!("{f:.1}"))
                .unwrap_or_else(|| "n/a".into()),
        )
        .value(
            "force_peak_n",
            force_peak
                .map(|f| format!("{f:.1}"))
                .unwrap_or_else(|| "n/a".into()),
        )
        .value("tracking_error_mm", format!("{:.3}", tracking * 1e3))
        .value(
            "tracking_error_peak_mm",
            format!("{:.3}", tracking_peak * 1e3),
        )
        .value(
            "depth_mm",
            depth
                .map(|d| format!("{:.1}", d * 1e3))
                .unwrap_or_else(|| "n/a".into()),
        )
        .value("joint_states_age_ms", &ages[0])
        .value("controller_state_age_ms", &ages[1])
        .value("platform_position_age_ms", &ages[2])
        .value("status_age_ms", &ages[3]);
    diagnostics.publish(&[own_status]);

    // The supervisor's own findings per node: lost topics, and its own state.
    let mut extra: Vec<(String, u8, String)> = Vec::new();
    for w in Watched::ALL {
        match monitor.age(w, t) {
            None => extra.push((
                w.node().into(),
                aggregate::WARN,
                format!("waiting for /{}", w.topic()),
            )),
            Some(age) if age > monitor.limits.freshness[w as usize] => extra.push((
                w.node().into(),
                aggregate::ERROR,
                format!(
                    "no /{} for {:.0} ms ({})",
                    w.topic(),
                    age * 1e3,
                    w.meaning()
                ),
            )),
            _ => {}
        }
    }
    for c in &causes {
        if let Some(n) = c.node() {
            extra.push((n, aggregate::ERROR, c.reason()));
        }
    }
    extra.push((own.to_string(), level as u8, message));
    let summary = aggregator.summary(t, &extra);
    let header = Header {
        stamp: time::now(),
        frame_id: String::new(),
    };
    let mut status = vec![DiagnosticStatus {
        level: summary.overall,
        name: "/cpr".into(),
        message: summary.overall_message.clone(),
        hardware_id: "cpr".into(),
        values: summary
            .nodes
            .iter()
            .map(|n| KeyValue::new(n.node.clone(), aggregate::level_name(n.level)))
            .collect(),
    }];
    status.extend(summary.nodes.iter().map(|n| {
        DiagnosticStatus {
            level: n.level,
            name: format!("/cpr/{}", n.node),
            message: n.message.clone(),
            hardware_id: "cpr".into(),
            values: n
                .components
                .iter()
                .map(|(c, l)| KeyValue::new(c.clone(), aggregate::level_name(*l)))
                .collect(),
        }
    }));
    let _ = aggregate_out.publish(DiagnosticArray { header, status });
}
