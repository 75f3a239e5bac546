//! The recorder node: readers for every matching topic (the topics of ARCHITECTURE.md §1 from the
//! start, topics of known types as they are discovered), QoS taken from the publishers
//! (latched topics reliable and transient local, so the latched value is recorded), deep
//! reader history so 1 kHz best-effort streams are not thinned, and the bag written by its
//! own thread behind a bounded queue that is never waited on.

use crate::live::{LiveServer, LiveTopic};
use crate::raw::{RawAdapter, RawPayload};
use crate::stats::{totals, TopicStats};
use crate::topics::{
    design_topics, find_type, known_types, ros_topic_name, KnownType, TopicFilter, TopicQos,
};
use crate::writer::{self, Command, NewTopic, WriterState};
use crate::{default_output_dir, timestamp_ns};
use cpr_params::{ParamValue, ParameterDeclaration, UndeclaredPolicy};
use cpr_ros::{shutdown_signal, Diagnostics, Level, NodeSpec, RosNode, Status};
use futures::StreamExt;
use ros2_client::dds::rustdds::no_key::SimpleDataReader;
use ros2_client::dds::rustdds::policy::{
    Durability as DdsDurability, Reliability as DdsReliability,
};
use ros2_client::dds::rustdds::{DomainParticipant, QosPolicies, Subscriber, Timestamp};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::QosProfile;
use rosbag2_mcap::{BagWriter, TopicInfo, WriterOptions};
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::mpsc::{channel, sync_channel, Sender, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Messages that may wait for the live view's hub before new ones are not shown.
const LIVE_QUEUE: usize = 10_000;

/// The recorder's parameters (all read-only: they shape the bag from its first byte).
pub fn parameter_declarations() -> Vec<ParameterDeclaration> {
    let strings = |v: &[&str]| ParamValue::StringArray(v.iter().map(|s| s.to_string()).collect());
    vec![
        ParameterDeclaration::new("output", "")
            .description("bag directory to create (must not exist or be empty); empty: cpr_bag_<UTC time> in the working directory")
            .read_only(),
        ParameterDeclaration::new("append", false)
            .description("continue the bag in `output` if it exists (after recovering what a recorder that died left there), as a new split; false: `output` must not exist or be empty")
            .read_only(),
        ParameterDeclaration::new("include", strings(&[
                "/cpr/**",
                "/diagnostics",
                "/rosout",
                "/tf",
                "/tf_static",
                "/robot_description",
                "/clock",
            ]))
            .description("topics to record: absolute names, '*' within a name segment, '**' across segments")
            .read_only(),
        ParameterDeclaration::new("exclude", strings(&[]))
            .description("topics not to record even if included (same patterns)")
            .read_only(),
        ParameterDeclaration::new("split_max_bytes", 0i64)
            .description("start a new .mcap file after this many bytes (0: never)")
            .integer_range(0, i64::MAX, 0)
            .read_only(),
        ParameterDeclaration::new("split_max_duration_s", 0.0)
            .description("start a new .mcap file after this much recorded time, s (0: never)")
            .float_range(0.0, 1e9, 0.0)
            .read_only(),
        ParameterDeclaration::new("flush_period_s", 1.0)
            .description("the open chunk is written out this often, s: a crash loses at most this much")
            .float_range(0.05, 60.0, 0.0)
            .read_only(),
        ParameterDeclaration::new("chunk_size", 1_048_576i64)
            .description("uncompressed bytes per MCAP chunk (a chunk also ends at every flush)")
            .integer_range(4096, 256 * 1_048_576, 0)
            .read_only(),
        ParameterDeclaration::new("queue_size", 50_000i64)
            .description("messages the bag writer may lag behind reception before new ones are dropped (and counted)")
            .integer_range(100, 10_000_000, 0)
            .read_only(),
        ParameterDeclaration::new("history_depth", 1000i64)
            .description("samples each DDS reader keeps before the recorder takes them")
            .integer_range(1, 100_000, 0)
            .read_only(),
        ParameterDeclaration::new("foxglove_port", 0i64)
            .description("serve what is recorded live to Foxglove (WebSocket protocol v1) on this TCP port; 0: no live view")
            .integer_range(0, 65535, 0)
            .read_only(),
        ParameterDeclaration::new("foxglove_address", "127.0.0.1")
            .description("the live view's listening address: this host only by default; another address (e.g. 0.0.0.0) serves other hosts")
            .read_only(),
        ParameterDeclaration::new("discovery_period_s", 0.5)
            .description("how often newly discovered topics are looked for, s")
            .float_range(0.05, 60.0, 0.0)
            .read_only(),
    ]
}

/// The node's spec: `/cpr/cpr_recorder`.
pub fn node_spec() -> NodeSpec {
    NodeSpec {
        default_name: "cpr_recorder",
        default_namespace: "/cpr",
        parameters: parameter_declarations(),
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    }
}

/// Validated parameters.
#[derive(Debug, Clone)]
pub struct Settings {
    pub output: PathBuf,
    /// Continue an existing bag (see the `append` parameter).
    pub append: bool,
    pub filter: TopicFilter,
    pub writer: WriterOptions,
    pub flush_period: Duration,
    pub queue_size: usize,
    pub history_depth: usize,
    pub discovery_period: Duration,
    /// Where the live view listens (`foxglove_address`, `foxglove_port`); None: no live view.
    pub live: Option<std::net::SocketAddr>,
}

impl Settings {
    /// Reads the declared parameters; one line naming the bad one on error.
    pub fn from_node(node: &RosNode) -> Result<Settings, String> {
        let strings = |name: &str| match node.parameter(name) {
            Some(ParamValue::StringArray(v)) => Ok(v),
            Some(ParamValue::String(s)) => Ok(vec![s]),
            other => Err(format!(
                "parameter '{name}': expected a list of strings, got {other:?}"
            )),
        };
        let integer = |name: &str| match node.parameter(name) {
            Some(ParamValue::Integer(v)) => Ok(v),
            other => Err(format!(
                "parameter '{name}': expected an integer, got {other:?}"
            )),
        };
        let seconds = |name: &str| {
            node.parameter_f64(name)
                .ok_or_else(|| format!("parameter '{name}': expected seconds"))
        };
        let output = match node.parameter("output") {
            Some(ParamValue::String(s)) if !s.is_empty() => PathBuf::from(s),
            Some(ParamValue::String(_)) => default_output_dir(std::time::SystemTime::now()),
            other => {
                return Err(format!(
                    "parameter 'output': expected a path, got {other:?}"
                ))
            }
        };
        let filter = TopicFilter::new(strings("include")?, strings("exclude")?)?;
        let split_bytes = integer("split_max_bytes")?;
        let split_s = seconds("split_max_duration_s")?;
        let writer = WriterOptions {
            split_max_bytes: (split_bytes > 0).then_some(split_bytes as u64),
            split_max_duration_ns: (split_s > 0.0).then_some((split_s * 1e9) as u64),
            chunk_size: integer("chunk_size")? as u64,
            ..WriterOptions::default()
        };
        let append = matches!(node.parameter("append"), Some(ParamValue::Bool(true)));
        let port = integer("foxglove_port")?;
        let live = if port == 0 {
            None
        } else {
            let address = match node.parameter("foxglove_address") {
                Some(ParamValue::String(s)) => s,
                other => {
                    return Err(format!(
                        "parameter 'foxglove_address': expected an IP address, got {other:?}"
                    ))
                }
            };
            let ip: std::net::IpAddr = address.parse().map_err(|_| {
                format!("parameter 'foxglove_address': '{address}' is not an IP address")
            })?;
            Some(std::net::SocketAddr::new(ip, port as u16))
        };
        Ok(Settings {
            output,
            append,
            filter,
            writer,
            flush_period: Duration::from_secs_f64(seconds("flush_period_s")?),
            queue_size: integer("queue_size")? as usize,
            history_depth: integer("history_depth")? as usize,
            discovery_period: Duration::from_secs_f64(seconds("discovery_period_s")?),
            live,
        })
    }
}

type Reader = SimpleDataReader<RawPayload, RawAdapter>;

/// A recorded topic and the QoS of each of its readers.
struct Recorded {
    index: u16,
    type_name: String,
    readers: Vec<TopicQos>,
}

struct Recorder {
    settings: Settings,
    types: Vec<KnownType>,
    topics: BTreeMap<String, Recorded>,
    stats: Arc<Mutex<Vec<TopicStats>>>,
    commands: SyncSender<Command>,
    new_topics: Sender<NewTopic>,
    subscriber: Option<Subscriber>,
    /// Discovery is read from it, also before any topic is recorded (an `include` that
    /// matches none of the design topics).
    participant: DomainParticipant,
    /// Topics already reported as not recordable.
    reported: BTreeSet<String>,
    live: Option<Arc<LiveServer>>,
}

fn profile(qos: TopicQos, depth: usize) -> QosProfile {
    let base = QosProfile::subscription_default();
    let base = if qos.reliable {
        base.reliability_reliable(WhenFull::DEFAULT)
    } else {
        base.reliability_best_effort()
    };
    base.durability(if qos.transient_local {
        Durability::TransientLocal
    } else {
        Durability::Volatile
    })
    .history(History::KeepLast { depth })
}

impl Recorder {
    /// Opens one more reader on `name` with `qos`, registering the topic with the bag on
    /// the first one, and spawns the task that feeds the writer from it.
    fn subscribe(
        &mut self,
        node: &mut RosNode,
        name: &str,
        type_name: &str,
        qos: TopicQos,
    ) -> Result<(), String> {
        let known = find_type(&self.types, type_name)
            .ok_or_else(|| format!("{name}: type {type_name} is not known to this build"))?
            .clone();
        let qos_profile = profile(qos, self.settings.history_depth);
        let topic = node
            .topic_of_type(name, known.ros_name, &qos_profile)
            .map_err(|e| e.to_string())?;
        if self.subscriber.is_none() {
            let subscriber = self
                .participant
                .create_subscriber(&QosPolicies::from(&qos_profile))
                .map_err(|e| format!("DDS subscriber: {e:?}"))?;
            self.subscriber = Some(subscriber);
        }
        let Some(subscriber) = &self.subscriber else {
            return Err("no DDS subscriber".into());
        };
        let reader: Reader = subscriber
            .create_simple_datareader_no_key::<RawPayload, RawAdapter>(
                &topic,
                Some(QosPolicies::from(&qos_profile)),
            )
            .map_err(|e| format!("{name}: reader: {e:?}"))?;
        let index = match self.topics.get_mut(name) {
            Some(recorded) => {
                recorded.readers.push(qos);
                recorded.index
            }
            None => {
                let mut stats = self.stats.lock().map_err(|_| "stats poisoned")?;
                let index = u16::try_from(stats.len()).map_err(|_| "too many topics")?;
                stats.push(TopicStats::new(name, known.ros_name));
                drop(stats);
                let info = TopicInfo {
                    name: name.to_string(),
                    type_name: known.ros_name.to_string(),
                    definition: known.definition.clone(),
                    offered_qos_profiles: qos.yaml_entry(self.settings.history_depth),
                    type_description_hash: known.type_hash.clone(),
                };
                self.new_topics
                    .send(NewTopic(index, info))
                    .map_err(|_| "the bag writer has stopped".to_string())?;
                if let Some(live) = &self.live {
                    live.topic(LiveTopic {
                        index,
                        name: name.to_string(),
                        type_name: known.ros_name.to_string(),
                        schema: known.definition.clone(),
                        latched: qos.transient_local,
                    });
                }
                self.topics.insert(
                    name.to_string(),
                    Recorded {
                        index,
                        type_name: known.ros_name.to_string(),
                        readers: vec![qos],
                    },
                );
                index
            }
        };
        let stats = Arc::clone(&self.stats);
        let commands = self.commands.clone();
        let live = self.live.clone();
        // `use_sim_time`: the log time is /clock's at reception, as rosbag2 records with
        // --use-sim-time; otherwise DDS's receive time.
        let clock = node.clock();
        let sim_clock = clock.sim_time().is_some().then_some(clock);
        tokio::task::spawn_local(async move {
            let stream = reader.as_async_stream();
            futures::pin_mut!(stream);
            while let Some(sample) = stream.next().await {
                let Ok(change) = sample else { continue };
                let log_time_ns = match &sim_clock {
                    Some(clock) => (clock.now() * 1e9) as u64,
                    None => timestamp_ns(change.receive_instant)
                        .unwrap_or_else(|| timestamp_ns(Timestamp::now()).unwrap_or(0)),
                };
                let publish_time_ns = change
                    .write_options
                    .source_timestamp()
                    .and_then(timestamp_ns)
                    .unwrap_or(log_time_ns);
                let sequence = i64::from(change.sequence_number);
                let Ok(mut stats) = stats.lock() else { return };
                let topic = &mut stats[usize::from(index)];
                if !topic.accept(change.writer_guid.to_bytes(), sequence) {
                    continue;
                }
                let log_time_ns = topic.log_time(log_time_ns);
                if let Some(live) = &live {
                    live.message(index, log_time_ns, &change.sample.0);
                }
                let command = Command::Message {
                    index,
                    sequence: sequence as u32,
                    log_time_ns,
                    publish_time_ns,
                    data: change.sample.0,
                };
                match commands.try_send(command) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                        topic.dropped += 1
                    }
                }
            }
        });
        Ok(())
    }

    /// Subscribes to newly discovered topics and adds a reader where a publisher's QoS
    /// does not match the readers so far (e.g. a best-effort publisher of /cpr/estop).
    fn discover(&mut self, node: &mut RosNode) -> Vec<String> {
        let participant = self.participant.clone();
        let mut writers: BTreeMap<String, (String, Vec<TopicQos>)> = BTreeMap::new();
        for w in participant.discovered_writers() {
            let data = &w.publication_topic_data;
            let Some(name) = ros_topic_name(&data.topic_name) else {
                continue;
            };
            if !self.settings.filter.matches(&name) {
                continue;
            }
            let qos = TopicQos {
                // DDS: a writer that states no reliability is reliable.
                reliable: !matches!(data.reliability, Some(DdsReliability::BestEffort)),
                transient_local: matches!(
                    data.durability,
                    Some(
                        DdsDurability::TransientLocal
                            | DdsDurability::Transient
                            | DdsDurability::Persistent
                    )
                ),
            };
            writers
                .entry(name)
                .or_insert_with(|| (data.type_name.clone(), Vec::new()))
                .1
                .push(qos);
        }
        let mut notes = Vec::new();
        for (name, (dds_type, offered)) in writers {
            let Some(known) = find_type(&self.types, &dds_type).cloned() else {
                if !self.topics.contains_key(&name) && self.reported.insert(name.clone()) {
                    notes.push(format!(
                        "not recording {name}: type {dds_type} is not known to this build"
                    ));
                }
                continue;
            };
            let (unmatched, reason) = match self.topics.get(&name) {
                None => (offered.clone(), "discovered"),
                Some(r) if r.type_name != known.ros_name => {
                    if self.reported.insert(name.clone()) {
                        notes.push(format!(
                            "{name}: a publisher offers {} but {} is recorded; ignored",
                            known.ros_name, r.type_name
                        ));
                    }
                    continue;
                }
                Some(r) => (
                    offered
                        .iter()
                        .copied()
                        .filter(|w| !r.readers.iter().any(|q| q.accepts(*w)))
                        .collect::<Vec<_>>(),
                    "a publisher with other QoS",
                ),
            };
            if unmatched.is_empty() {
                continue;
            }
            let qos = TopicQos::for_writers(&unmatched);
            match self.subscribe(node, &name, known.ros_name, qos) {
                Ok(()) => notes.push(format!(
                    "recording {name} ({}, {}{}): {reason}",
                    known.ros_name,
                    if qos.reliable {
                        "reliable"
                    } else {
                        "best effort"
                    },
                    if qos.transient_local {
                        ", transient local"
                    } else {
                        ""
                    },
                )),
                Err(e) => notes.push(format!("cannot record {name}: {e}")),
            }
        }
        notes
    }
}

/// Records until SIGINT/SIGTERM; returns the exit code (0: the bag is complete, 1: writing
/// failed). Must run inside a `tokio::task::LocalSet`.
pub async fn run(node: &mut RosNode, settings: Settings, bag: BagWriter) -> i32 {
    let log = node.logger();
    let diagnostics = match Diagnostics::new(node) {
        Ok(d) => Some(d),
        Err(e) => {
            log.error(&format!("no /diagnostics: {e}"));
            None
        }
    };
    let (commands, queue) = sync_channel(settings.queue_size);
    let (new_topics, topic_queue) = channel();
    let state = Arc::new(Mutex::new(WriterState::default()));
    let writer_state = Arc::clone(&state);
    let flush = settings.flush_period;
    let writer = std::thread::Builder::new()
        .name("bag-writer".into())
        .spawn(move || writer::run(bag, topic_queue, queue, writer_state, flush));
    let writer = match writer {
        Ok(w) => w,
        Err(e) => {
            log.error(&format!("cannot start the bag writer thread: {e}"));
            return 1;
        }
    };
    let output = settings.output.display().to_string();
    let live = settings.live.and_then(|address| {
        match LiveServer::start(address, LIVE_QUEUE) {
            Ok(server) => {
                log.info(&format!(
                    "live view for Foxglove on ws://{} (open it in Foxglove: Open connection → Foxglove WebSocket)",
                    server.address()
                ));
                Some(Arc::new(server))
            }
            Err(e) => {
                log.error(&format!(
                    "no live view: cannot listen on {address} ({e}); recording goes on"
                ));
                None
            }
        }
    });
    let mut recorder = Recorder {
        settings,
        types: known_types(),
        topics: BTreeMap::new(),
        stats: Arc::new(Mutex::new(Vec::new())),
        commands,
        new_topics,
        subscriber: None,
        participant: node.domain_participant(),
        reported: BTreeSet::new(),
        live,
    };
    for (name, type_name, qos) in design_topics() {
        if recorder.settings.filter.matches(name) {
            if let Err(e) = recorder.subscribe(node, name, type_name, qos) {
                log.error(&format!("cannot record {name}: {e}"));
            }
        }
    }
    for note in recorder.discover(node) {
        log.info(&note);
    }
    log.info(&format!(
        "{} up: recording {} topics to {output}",
        node.fully_qualified_name(),
        recorder.topics.len()
    ));

    let mut discovery = tokio::time::interval(recorder.settings.discovery_period);
    let mut report = tokio::time::interval(Duration::from_secs(1));
    let shutdown = shutdown_signal();
    tokio::pin!(shutdown);
    let mut last = (0u64, 0u64);
    let mut live_dropped = 0u64;
    let mut error_reported = false;
    loop {
        tokio::select! {
            _ = discovery.tick() => {
                for note in recorder.discover(node) {
                    log.info(&note);
                }
            }
            _ = report.tick() => {
                let topics = recorder.stats.lock().map(|s| s.clone()).unwrap_or_default();
                let writer = state.lock().map(|s| s.clone()).unwrap_or_default();
                let t = totals(&topics);
                let (new_lost, new_dropped) = (t.lost - last.0, t.dropped - last.1);
                last = (t.lost, t.dropped);
                if let (Some(e), false) = (&writer.error, error_reported) {
                    error_reported = true;
                    log.error(&format!(
                        "bag writing stopped: {e}; nothing more is recorded to {output} (the other nodes are not affected)"
                    ));
                }
                if let Some(live) = &recorder.live {
                    let dropped = live.dropped();
                    if dropped > live_dropped {
                        log.warn(&format!(
                            "live view: {} messages not shown in the last second (its queue was full; the bag has them)",
                            dropped - live_dropped
                        ));
                        live_dropped = dropped;
                    }
                }
                if new_lost > 0 || new_dropped > 0 {
                    log.warn(&format!(
                        "in the last second: {new_lost} samples lost in transport, {new_dropped} dropped by the full writer queue ({})",
                        per_topic(&topics)
                    ));
                }
                if let Some(d) = &diagnostics {
                    d.publish(&[status(&output, &topics, &writer, new_lost + new_dropped > 0)]);
                }
            }
            _ = &mut shutdown => break,
        }
    }
    let _ = recorder.commands.send(Command::Finish);
    let result = writer
        .join()
        .unwrap_or_else(|_| Err("the bag writer thread panicked".into()));
    let topics = recorder.stats.lock().map(|s| s.clone()).unwrap_or_default();
    let writer = state.lock().map(|s| s.clone()).unwrap_or_default();
    let t = totals(&topics);
    let summary = format!(
        "{} messages received on {} topics, {} written; gaps: {} samples lost in transport, {} dropped by the full writer queue ({})",
        t.received,
        topics.len(),
        writer.written,
        t.lost,
        t.dropped,
        per_topic(&topics)
    );
    match result {
        Ok(_) => {
            log.info(&format!("bag {output} complete: {summary}"));
            0
        }
        Err(e) => {
            log.error(&format!("bag {output} is incomplete ({e}): {summary}"));
            1
        }
    }
}

/// `/cpr/joint_states 5000 (lost 0, dropped 0), ...`
fn per_topic(topics: &[TopicStats]) -> String {
    topics
        .iter()
        .map(|t| {
            format!(
                "{} {} (lost {}, dropped {})",
                t.name, t.received, t.lost, t.dropped
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn status(output: &str, topics: &[TopicStats], writer: &WriterState, new_gaps: bool) -> Status {
    let t = totals(topics);
    let (level, message) = match &writer.error {
        Some(e) => (Level::Error, format!("bag writing failed: {e}")),
        None if new_gaps => (Level::Warn, "samples lost in the last second".to_string()),
        None => (Level::Ok, format!("recording to {output}")),
    };
    let mut s = Status::new("recording", level, message)
        .value("output", output)
        .value("topics", topics.len())
        .value("received", t.received)
        .value("written", writer.written)
        .value("bytes_written", writer.bytes)
        .value("lost", t.lost)
        .value("dropped", t.dropped)
        .value("not_written", writer.discarded);
    for topic in topics {
        s = s.value(
            &topic.name,
            format!(
                "received {} lost {} dropped {}",
                topic.received, topic.lost, topic.dropped
            ),
        );
    }
    s
}
