//! Starting a node the way `ros2 run` / `ros2 launch` expect: environment, `--ros-args`,
//! parameter files, declared parameters with ROS 2 parameter services, named topics.

use crate::clock::{NodeClock, SimTime};
use crate::environment::{DdsEnvironment, EnvironmentError};
use crate::logging::Logger;
use crate::qos::{service_profile, RoleProfile, TopicRole};
use crate::qos_audit::{self, Endpoint, EndpointKind, Incompatibility};
use cpr_msgs::rosgraph_msgs::Clock;
use cpr_msgs::{RosMessage, RosService};
use cpr_params::{
    configure_node, NodeIdentity, ParamValue, ParameterDeclaration, ParameterStore, RosArgs,
    SetupError, UndeclaredPolicy,
};
use futures::StreamExt;
use ros2_client::dds::rustdds::{DomainParticipant, QosPolicies};
use ros2_client::{
    Context, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Server, ServiceMapping,
    ServiceTypeName, Subscription,
};
use serde::{de::DeserializeOwned, Serialize};
use std::fmt;
use std::net::{IpAddr, Ipv4Addr};
use std::sync::{Arc, Mutex};
use tokio::sync::mpsc;

/// What a node declares about itself before it starts.
pub struct NodeSpec {
    /// Default node name (`-r __node:=` overrides it).
    pub default_name: &'static str,
    /// Default namespace (`-r __ns:=` overrides it).
    pub default_namespace: &'static str,
    /// Every parameter the node reads, with type, default, range and mutability.
    pub parameters: Vec<ParameterDeclaration>,
    /// What to do with parameters of a params file that the node does not declare.
    pub undeclared: UndeclaredPolicy,
}

/// Why a node could not start. Displays as one line; nodes exit with code 2 on it.
#[derive(Debug)]
pub enum StartupError {
    Environment(EnvironmentError),
    Setup(SetupError),
    Dds(String),
    Name(String),
}

impl fmt::Display for StartupError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StartupError::Environment(e) => e.fmt(f),
            StartupError::Setup(e) => e.fmt(f),
            StartupError::Dds(e) => write!(f, "DDS: {e}"),
            StartupError::Name(e) => write!(f, "name: {e}"),
        }
    }
}

impl std::error::Error for StartupError {}

impl From<EnvironmentError> for StartupError {
    fn from(e: EnvironmentError) -> Self {
        StartupError::Environment(e)
    }
}

impl From<SetupError> for StartupError {
    fn from(e: SetupError) -> Self {
        StartupError::Setup(e)
    }
}

/// A service server for service type `S`.
pub type ServiceServer<S> =
    Server<crate::Wire<<S as RosService>::Request>, crate::Wire<<S as RosService>::Response>>;
/// A service client for service type `S`.
pub type ServiceClient<S> = ros2_client::Client<
    crate::Wire<<S as RosService>::Request>,
    crate::Wire<<S as RosService>::Response>,
>;

/// A parameter change accepted through the parameter services (`ros2 param set`).
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterChange {
    pub name: String,
    pub value: ParamValue,
}

/// A running ROS 2 node: the ros2-client node, its identity, parameters and logger.
pub struct RosNode {
    node: Node,
    // Kept so the DDS participant lives as long as the node and is dropped after it.
    _context: Context,
    pub identity: NodeIdentity,
    pub args: RosArgs,
    pub environment: DdsEnvironment,
    parameters: Arc<Mutex<ParameterStore>>,
    changes: Option<mpsc::UnboundedReceiver<ParameterChange>>,
    logger: Logger,
    spinner: Option<std::thread::JoinHandle<()>>,
    /// `use_sim_time`: the /clock the node's clocks follow.
    sim_time: Option<Arc<SimTime>>,
    /// Every reader and writer this node created through [`RosNode::publisher`] and
    /// [`RosNode::subscription`], for the QoS audit.
    endpoints: Arc<Mutex<Vec<Endpoint>>>,
    /// What the QoS audit found last (see [`crate::qos_audit`]).
    incompatibilities: Arc<Mutex<Vec<Incompatibility>>>,
    audit_stop: Arc<std::sync::atomic::AtomicBool>,
    audit: Option<std::thread::JoinHandle<()>>,
}

impl RosNode {
    /// Starts a node from the process's command line and environment.
    pub fn start(spec: NodeSpec) -> Result<RosNode, StartupError> {
        let argv: Vec<String> = std::env::args().collect();
        Self::start_with(spec, &argv, DdsEnvironment::from_process()?)
    }

    /// Starts a node from explicit arguments (argv[0] first) and environment.
    pub fn start_with(
        spec: NodeSpec,
        argv: &[String],
        environment: DdsEnvironment,
    ) -> Result<RosNode, StartupError> {
        let configured = Self::configure(spec, argv)?;
        let mut builder =
            ros2_client::dds::rustdds::DomainParticipantBuilder::new(environment.domain_id);
        if environment.loopback_only() {
            builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        let participant = builder
            .build()
            .map_err(|e| StartupError::Dds(format!("{e:?}")))?;
        let context = Context::from_domain_participant(participant)
            .map_err(|e| StartupError::Dds(format!("{e:?}")))?;
        Self::on_context(context, configured, environment)
    }

    /// A second node in this node's process and DDS participant (ros2-client's `Context`
    /// holds several nodes, as an rclcpp component container does): its own name,
    /// parameters (from `argv`), parameter services, logger and /rosout, the same
    /// participant and environment.
    pub fn start_beside(&self, spec: NodeSpec, argv: &[String]) -> Result<RosNode, StartupError> {
        let configured = Self::configure(spec, argv)?;
        Self::on_context(self._context.clone(), configured, self.environment)
    }

    /// The node's name, namespace and parameters from its command line (`--ros-args`).
    fn configure(
        mut spec: NodeSpec,
        argv: &[String],
    ) -> Result<cpr_params::ConfiguredNode, StartupError> {
        if !spec.parameters.iter().any(|d| d.name == "use_sim_time") {
            spec.parameters
                .push(crate::param_services::use_sim_time_declaration());
        }
        Ok(configure_node(
            argv,
            spec.default_name,
            spec.default_namespace,
            spec.parameters,
            spec.undeclared,
        )?)
    }

    fn on_context(
        context: Context,
        configured: cpr_params::ConfiguredNode,
        environment: DdsEnvironment,
    ) -> Result<RosNode, StartupError> {
        let mut store = configured.store;
        if !store.is_declared("use_sim_time") {
            store
                .declare(crate::param_services::use_sim_time_declaration())
                .map_err(|e| StartupError::Dds(e.to_string()))?;
        }
        let store = Arc::new(Mutex::new(store));
        let (change_tx, change_rx) = mpsc::unbounded_channel();
        // The parameter services and /rosout are ours (crate::param_services, crate::rosout):
        // ros2-client's services serve no descriptors, its /rosout writer keeps only one line.
        let options = NodeOptions::new()
            .enable_rosout(false)
            .start_parameter_services(false);

        let node_name = NodeName::new(&configured.identity.namespace, &configured.identity.name)
            .map_err(|e| StartupError::Name(format!("{e:?}")))?;
        let mut node = context
            .new_node(node_name, options)
            .map_err(|e| StartupError::Dds(format!("{e:?}")))?;
        let services = crate::param_services::ParameterServices::create(
            &mut node,
            &context.get_parameter_events_topic(),
            service_profile(),
            Arc::clone(&store),
            change_tx,
        )
        .map_err(StartupError::Dds)?;
        let rosout = crate::rosout::publisher(&mut node)
            .map_err(|e| StartupError::Dds(format!("/rosout: {e:?}")))?;
        let sim_time = match store.lock().ok().and_then(|s| s.get_bool("use_sim_time")) {
            Some(true) => Some(SimTime::new()),
            _ => None,
        };
        let clock_reader = match &sim_time {
            Some(sim) => Some((
                clock_subscription(&mut node, &context.domain_participant())?,
                Arc::clone(sim),
            )),
            None => None,
        };
        let spinner = node
            .spinner()
            .map_err(|e| StartupError::Dds(format!("{e:?}")))?;
        let spinner_thread = std::thread::Builder::new()
            .name("ros-spinner".into())
            .spawn(move || {
                // The parameter services and the /clock reader stop with the spinner
                // (RosNode::shutdown).
                let follow_clock = async move {
                    match clock_reader {
                        Some((subscription, sim)) => {
                            let mut clocks = Box::pin(subscription.async_stream());
                            while let Some(m) = clocks.next().await {
                                if let Ok((m, _)) = m {
                                    sim.set(&m.clock);
                                }
                            }
                        }
                        None => futures::future::pending::<()>().await,
                    }
                };
                futures::executor::block_on(futures::future::select(
                    Box::pin(spinner.spin()),
                    futures::future::select(Box::pin(services.serve()), Box::pin(follow_clock)),
                ));
            })
            .map_err(|e| StartupError::Dds(format!("spinner thread: {e}")))?;
        let level = configured.args.log_level;
        let logger = Logger::new(Some(rosout), &configured.identity, level);
        crate::logging::forward_dds_log(&logger);
        let endpoints = Arc::new(Mutex::new(Vec::new()));
        let incompatibilities = Arc::new(Mutex::new(Vec::new()));
        let audit_stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let audit = spawn_qos_audit(
            context.domain_participant(),
            Arc::clone(&endpoints),
            Arc::clone(&incompatibilities),
            Arc::clone(&audit_stop),
            logger.clone(),
        )
        .map_err(|e| StartupError::Dds(format!("QoS audit thread: {e}")))?;
        Ok(RosNode {
            node,
            sim_time,
            _context: context,
            identity: configured.identity,
            args: configured.args,
            environment,
            parameters: store,
            changes: Some(change_rx),
            logger,
            spinner: Some(spinner_thread),
            endpoints,
            incompatibilities,
            audit_stop,
            audit: Some(audit),
        })
    }

    /// The node's clock: from now, or following /clock with `use_sim_time` true.
    pub fn clock(&self) -> NodeClock {
        match &self.sim_time {
            Some(sim) => NodeClock::following(Arc::clone(sim)),
            None => NodeClock::start(),
        }
    }

    /// The node's logger (stderr and /rosout).
    pub fn logger(&self) -> Logger {
        self.logger.clone()
    }

    /// Fully qualified node name, e.g. `/cpr/cpr_controller`.
    pub fn fully_qualified_name(&self) -> String {
        self.node.fully_qualified_name()
    }

    /// Current value of a declared parameter.
    pub fn parameter(&self, name: &str) -> Option<ParamValue> {
        self.parameters
            .lock()
            .ok()
            .and_then(|s| s.get(name).cloned())
    }

    /// A declared double parameter (integers converted).
    pub fn parameter_f64(&self, name: &str) -> Option<f64> {
        self.parameter(name).and_then(|v| v.as_f64())
    }

    /// All current parameter values.
    pub fn parameter_values(&self) -> std::collections::BTreeMap<String, ParamValue> {
        self.parameters
            .lock()
            .map(|s| s.values())
            .unwrap_or_default()
    }

    /// Parameter changes accepted at run time; take it once and poll it in the main loop.
    pub fn take_parameter_changes(&mut self) -> Option<mpsc::UnboundedReceiver<ParameterChange>> {
        self.changes.take()
    }

    /// Resolves a topic or service name against namespace, node name and `-r` remaps.
    pub fn resolve_name(&self, name: &str) -> Result<Name, StartupError> {
        let full = self
            .args
            .resolve_topic(name, &self.identity)
            .map_err(|e| StartupError::Name(e.to_string()))?;
        Name::parse(&full).map_err(|e| StartupError::Name(format!("'{full}': {e:?}")))
    }

    fn topic<M: RosMessage>(
        &self,
        name: &str,
        role: TopicRole,
    ) -> Result<ros2_client::dds::rustdds::Topic, StartupError> {
        let resolved = self.resolve_name(name)?;
        self.topic_of_type(&resolved.to_string(), M::ROS_NAME, &role.profile())
    }

    /// A publisher on `name` (relative names land in the node's namespace) with the role's QoS.
    pub fn publisher<M: RosMessage + Serialize>(
        &mut self,
        name: &str,
        role: TopicRole,
    ) -> Result<Publisher<M>, StartupError> {
        let topic = self.topic::<M>(name, role)?;
        let publisher = self
            .node
            .create_publisher(&topic, Some(role.profile()))
            .map_err(|e| StartupError::Dds(format!("publisher {name}: {e:?}")))?;
        self.remember(
            publisher.guid(),
            &topic,
            EndpointKind::Writer,
            &role.profile(),
        );
        Ok(publisher)
    }

    /// A subscription on `name` with the role's QoS.
    pub fn subscription<M: RosMessage + DeserializeOwned>(
        &mut self,
        name: &str,
        role: TopicRole,
    ) -> Result<Subscription<M>, StartupError> {
        self.subscription_with_qos(name, role, role.profile())
    }

    /// A subscription on `name` with an explicit reader QoS (the topic itself is created
    /// with the role's profile).
    pub fn subscription_with_qos<M: RosMessage + DeserializeOwned>(
        &mut self,
        name: &str,
        role: TopicRole,
        qos: QosProfile,
    ) -> Result<Subscription<M>, StartupError> {
        let topic = self.topic::<M>(name, role)?;
        let subscription = self
            .node
            .create_subscription(&topic, Some(qos.clone()))
            .map_err(|e| StartupError::Dds(format!("subscription {name}: {e:?}")))?;
        self.remember(subscription.guid(), &topic, EndpointKind::Reader, &qos);
        Ok(subscription)
    }

    fn remember(
        &self,
        guid: ros2_client::dds::rustdds::GUID,
        topic: &ros2_client::dds::rustdds::Topic,
        kind: EndpointKind,
        qos: &QosProfile,
    ) {
        use ros2_client::dds::rustdds::TopicDescription;
        if let Ok(mut endpoints) = self.endpoints.lock() {
            endpoints.push(Endpoint {
                guid: guid.to_bytes(),
                dds_topic: topic.name(),
                kind,
                qos: QosPolicies::from(qos),
            });
        }
    }

    /// A DDS topic for the absolute ROS topic `name` (e.g. `/cpr/compress/_action/feedback`)
    /// of any ROS type by its full name, under the DDS type name rmw gives it
    /// (`cpr_msgs/action/Compress_FeedbackMessage` →
    /// `cpr_msgs::action::dds_::Compress_FeedbackMessage_`). ros2-client's `MessageTypeName`
    /// can only say `msg`, and DDS implementations other than RustDDS match readers and
    /// writers by type name: the recorder and the player, which carry types they know by name
    /// only, create their topics here.
    pub fn topic_of_type(
        &self,
        name: &str,
        ros_type: &str,
        qos: &QosProfile,
    ) -> Result<ros2_client::dds::rustdds::Topic, StartupError> {
        typed_topic(&self._context.domain_participant(), name, ros_type, qos)
    }

    /// This node's DDS participant (a handle to it), e.g. for what discovery reports.
    pub fn domain_participant(&self) -> DomainParticipant {
        self._context.domain_participant()
    }

    /// The writers discovery reports on a topic (ROS name, e.g. `/cpr/estop`), other
    /// participants' only.
    pub fn remote_writers(&self, topic: &str) -> Vec<Endpoint> {
        let dds = dds_topic_name(topic);
        remote_endpoints(&self._context.domain_participant())
            .into_iter()
            .filter(|e| e.kind == EndpointKind::Writer && e.dds_topic == dds)
            .collect()
    }

    /// The first 12 bytes of this node's participant GUID (its GUID prefix): the prefix of
    /// every endpoint of this process's participant.
    pub fn participant_prefix(&self) -> [u8; 12] {
        use ros2_client::dds::rustdds::RTPSEntity;
        let bytes = self._context.domain_participant().guid().to_bytes();
        let mut prefix = [0u8; 12];
        prefix.copy_from_slice(&bytes[..12]);
        prefix
    }

    /// The incompatible QoS matches found by the last audit (see [`crate::qos_audit`]).
    pub fn qos_incompatibilities(&self) -> Vec<Incompatibility> {
        self.incompatibilities
            .lock()
            .map(|v| v.clone())
            .unwrap_or_default()
    }

    /// A handle on the audit's findings, for the diagnostics publisher.
    pub(crate) fn incompatibility_slot(&self) -> Arc<Mutex<Vec<Incompatibility>>> {
        Arc::clone(&self.incompatibilities)
    }

    /// A service server on `name` for service type `S`.
    pub fn service<S: RosService>(&mut self, name: &str) -> Result<ServiceServer<S>, StartupError> {
        let resolved = self.resolve_name(name)?;
        let (package, kind) = split_ros_name(S::ROS_NAME);
        self.node
            .create_server(
                ServiceMapping::Enhanced,
                &resolved,
                &ServiceTypeName::new(package, kind),
                service_profile(),
                service_profile(),
            )
            .map_err(|e| StartupError::Dds(format!("service {name}: {e:?}")))
    }

    /// A service client on `name` for service type `S`.
    pub fn client<S: RosService>(&mut self, name: &str) -> Result<ServiceClient<S>, StartupError> {
        let resolved = self.resolve_name(name)?;
        let (package, kind) = split_ros_name(S::ROS_NAME);
        self.node
            .create_client(
                ServiceMapping::Enhanced,
                &resolved,
                &ServiceTypeName::new(package, kind),
                service_profile(),
                service_profile(),
            )
            .map_err(|e| StartupError::Dds(format!("client {name}: {e:?}")))
    }

    /// The underlying ros2-client node, for what this wrapper does not cover.
    pub fn inner(&mut self) -> &mut Node {
        &mut self.node
    }

    /// Stops the spinner and drops the node and its DDS participant, so that RustDDS
    /// announces the departure to the other participants.
    pub fn shutdown(mut self) {
        crate::logging::stop_forwarding();
        self.audit_stop
            .store(true, std::sync::atomic::Ordering::Release);
        if let Some(handle) = self.audit.take() {
            handle.thread().unpark();
            let _ = handle.join();
        }
        self.node.stop_spinner();
        if let Some(handle) = self.spinner.take() {
            let _ = handle.join();
        }
    }
}

/// `/cpr/estop` → `rt/cpr/estop`.
fn dds_topic_name(ros_topic: &str) -> String {
    format!("rt/{}", ros_topic.trim_start_matches('/'))
}

/// Every reader and writer discovery knows of other participants.
fn remote_endpoints(participant: &DomainParticipant) -> Vec<Endpoint> {
    let readers = participant
        .discovered_readers()
        .into_iter()
        .map(|r| Endpoint {
            guid: r.reader_proxy.remote_reader_guid.to_bytes(),
            dds_topic: r.subscription_topic_data.topic_name().clone(),
            kind: EndpointKind::Reader,
            qos: r.subscription_topic_data.qos(),
        });
    let writers = participant
        .discovered_writers()
        .into_iter()
        .map(|w| Endpoint {
            guid: w.writer_proxy.remote_writer_guid.to_bytes(),
            dds_topic: w.publication_topic_data.topic_name.clone(),
            kind: EndpointKind::Writer,
            qos: w.publication_topic_data.qos(),
        });
    readers.chain(writers).collect()
}

/// The QoS audit: once a second, our endpoints against discovery; new findings logged once.
fn spawn_qos_audit(
    participant: DomainParticipant,
    endpoints: Arc<Mutex<Vec<Endpoint>>>,
    found: Arc<Mutex<Vec<Incompatibility>>>,
    stop: Arc<std::sync::atomic::AtomicBool>,
    logger: Logger,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name("qos-audit".into())
        .spawn(move || {
            let mut reported: Vec<Incompatibility> = Vec::new();
            while !stop.load(std::sync::atomic::Ordering::Acquire) {
                std::thread::park_timeout(std::time::Duration::from_secs(1));
                if stop.load(std::sync::atomic::Ordering::Acquire) {
                    break;
                }
                let ours = endpoints.lock().map(|e| e.clone()).unwrap_or_default();
                let now = qos_audit::incompatibilities(&ours, &remote_endpoints(&participant));
                for finding in now.iter().filter(|f| !reported.contains(f)) {
                    logger.warn(&finding.describe());
                }
                for gone in reported.iter().filter(|f| !now.contains(f)) {
                    logger.info(&format!("resolved: {}", gone.describe()));
                }
                reported.clone_from(&now);
                if let Ok(mut slot) = found.lock() {
                    *slot = now;
                }
            }
        })
}

/// `sensor_msgs/msg/JointState` → (`sensor_msgs`, `JointState`).
fn split_ros_name(ros_name: &str) -> (&str, &str) {
    let mut parts = ros_name.split('/');
    let package = parts.next().unwrap_or_default();
    let kind = parts.next_back().unwrap_or_default();
    (package, kind)
}

/// The DDS topic of every topic a node opens ([`RosNode::topic_of_type`]): the absolute ROS
/// topic `name` with the DDS type name rmw gives the full ROS type name.
fn typed_topic(
    participant: &DomainParticipant,
    name: &str,
    ros_type: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, StartupError> {
    if !name.starts_with('/') {
        return Err(StartupError::Name(format!(
            "'{name}': an absolute topic name is needed"
        )));
    }
    participant
        .create_topic(
            dds_topic_name(name),
            cpr_msgs::definition::dds_type_name(ros_type),
            &QosPolicies::from(qos),
            ros2_client::dds::rustdds::TopicKind::NoKey,
        )
        .map_err(|e| StartupError::Dds(format!("topic {name}: {e:?}")))
}

/// The reader of `/clock` of a node with `use_sim_time`: best effort, keep last 1, as rclcpp's
/// time source (`ClockQoS`).
fn clock_subscription(
    node: &mut Node,
    participant: &DomainParticipant,
) -> Result<Subscription<Clock>, StartupError> {
    let qos = TopicRole::Sensor.profile();
    let topic = typed_topic(participant, "/clock", Clock::ROS_NAME, &qos)?;
    node.create_subscription(&topic, Some(qos))
        .map_err(|e| StartupError::Dds(format!("subscription /clock: {e:?}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ros_names_split_into_package_and_type() {
        assert_eq!(
            split_ros_name("sensor_msgs/msg/JointState"),
            ("sensor_msgs", "JointState")
        );
        assert_eq!(
            split_ros_name("std_srvs/srv/Trigger"),
            ("std_srvs", "Trigger")
        );
    }
}
