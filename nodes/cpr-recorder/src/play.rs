//! Replaying a bag onto DDS at the recorded timing (scaled by a rate factor, optionally in
//! a loop), byte for byte as recorded, each topic with the QoS its publishers offered.

use crate::raw::{RawAdapter, RawPayload};
use crate::topics::{design_topics, TopicFilter, TopicQos};
use cpr_params::UndeclaredPolicy;
use cpr_ros::{DdsEnvironment, NodeSpec, RosNode};
use ros2_client::dds::rustdds::no_key::DataWriter;
use ros2_client::dds::rustdds::{QosPolicies, Timestamp, TopicDescription};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::QosProfile;
use rosbag2_mcap::{BagReader, TopicInfo};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What to replay and how.
#[derive(Debug, Clone)]
pub struct PlayOptions {
    /// Bag directory or single .mcap file.
    pub bag: PathBuf,
    /// Playback speed: 2.0 plays twice as fast (> 0).
    pub rate: f64,
    /// Start again from the beginning at the end, until interrupted.
    pub loop_playback: bool,
    /// Topic patterns to replay (`*`, `**` as the recorder's `include`); empty: all.
    pub topics: Vec<String>,
    /// `--ros-args ...` for the player's node (remaps, namespace, log level).
    pub ros_args: Vec<String>,
    /// Wait this long after creating the publishers before the first message, so that
    /// subscribers discover them.
    pub delay: Duration,
}

impl PlayOptions {
    /// Defaults: rate 1, no loop, every topic, no ROS arguments, 1 s delay.
    pub fn new(bag: impl Into<PathBuf>) -> PlayOptions {
        PlayOptions {
            bag: bag.into(),
            rate: 1.0,
            loop_playback: false,
            topics: Vec::new(),
            ros_args: Vec::new(),
            delay: Duration::from_secs(1),
        }
    }
}

/// What was replayed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlayReport {
    /// Messages published, all passes together.
    pub published: u64,
    /// Per topic.
    pub per_topic: BTreeMap<String, u64>,
    /// Messages not published (unsupported encoding or a failed write).
    pub skipped: u64,
    /// Complete passes through the bag.
    pub passes: u32,
    /// Stopped by SIGINT/SIGTERM.
    pub interrupted: bool,
    /// Wall time of the replay itself (after the delay), s.
    pub elapsed_s: f64,
    /// Where the bag was unreadable, if it was (replay stops there).
    pub damage: Option<String>,
}

impl PlayReport {
    /// One JSON object (for scripts and tests).
    pub fn to_json(&self) -> String {
        let topics = self
            .per_topic
            .iter()
            .map(|(k, v)| format!("{}:{v}", json_string(k)))
            .collect::<Vec<_>>()
            .join(",");
        format!(
            "{{\"published\":{},\"skipped\":{},\"passes\":{},\"interrupted\":{},\"elapsed_s\":{:.6},\"damage\":{},\"topics\":{{{topics}}}}}",
            self.published,
            self.skipped,
            self.passes,
            self.interrupted,
            self.elapsed_s,
            self.damage.as_deref().map(json_string).unwrap_or_else(|| "null".into()),
        )
    }
}

fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

type Writer = DataWriter<RawPayload, RawAdapter>;

/// The QoS a topic is replayed with: what the bag says its publishers offered, else the
/// DESIGN.md §5 QoS of the topic, else best effort.
fn replay_qos(topic: &TopicInfo) -> TopicQos {
    TopicQos::from_yaml(&topic.offered_qos_profiles)
        .or_else(|| {
            design_topics()
                .into_iter()
                .find(|(n, _, _)| *n == topic.name)
                .map(|(_, _, q)| q)
        })
        .unwrap_or(TopicQos::BEST_EFFORT)
}

fn writer_profile(qos: TopicQos) -> QosProfile {
    let base = QosProfile::publisher_default();
    let base = if qos.reliable {
        base.reliability_reliable(WhenFull::Wait(Duration::from_millis(5)))
    } else {
        base.reliability_best_effort()
    };
    let (durability, depth) = if qos.transient_local {
        (Durability::TransientLocal, 1)
    } else {
        (Durability::Volatile, 100)
    };
    base.durability(durability)
        .history(History::KeepLast { depth })
}

fn create_writer(node: &mut RosNode, topic: &TopicInfo) -> Result<Writer, String> {
    let name = node
        .resolve_name(&topic.name)
        .map_err(|e| format!("topic {}: {e}", topic.name))?;
    if topic.type_name.split('/').count() != 3 {
        return Err(format!(
            "topic {}: type '{}' is not a ROS 2 message name",
            topic.name, topic.type_name
        ));
    }
    let profile = writer_profile(replay_qos(topic));
    let dds_topic = node
        .inner()
        .create_topic(
            &name,
            cpr_ros::node::message_type_name(&topic.type_name),
            &profile,
        )
        .map_err(|e| format!("topic {}: {e:?}", topic.name))?;
    let participant = dds_topic
        .participant()
        .ok_or_else(|| "the DDS participant is gone".to_string())?;
    let publisher = participant
        .create_publisher(&QosPolicies::from(&profile))
        .map_err(|e| format!("DDS publisher: {e:?}"))?;
    publisher
        .create_datawriter_no_key::<RawPayload, RawAdapter>(
            &dds_topic,
            Some(QosPolicies::from(&profile)),
        )
        .map_err(|e| format!("topic {}: writer: {e:?}", topic.name))
}

/// Sleeps until `due`, in short steps so that an interrupt is honoured; false if interrupted.
fn sleep_until(due: Instant, stop: &AtomicBool) -> bool {
    loop {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        let now = Instant::now();
        if now >= due {
            return true;
        }
        std::thread::sleep((due - now).min(Duration::from_millis(50)));
    }
}

/// Replays `options.bag` onto DDS; returns what was published. Errors (bad options, an
/// unreadable bag, no DDS) are one line.
pub fn run_play(options: PlayOptions) -> Result<PlayReport, String> {
    if !(options.rate.is_finite() && options.rate > 0.0) {
        return Err(format!("rate {}: must be a number > 0", options.rate));
    }
    let filter = if options.topics.is_empty() {
        TopicFilter::new(vec!["/**".into()], Vec::new())?
    } else {
        TopicFilter::new(options.topics.clone(), Vec::new())?
    };
    let reader = BagReader::open(&options.bag).map_err(|e| e.to_string())?;
    let spec = NodeSpec {
        default_name: "cpr_bag_play",
        default_namespace: "/",
        parameters: Vec::new(),
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    };
    let mut argv = vec!["cpr-bag".to_string()];
    argv.extend(options.ros_args.iter().cloned());
    let environment = DdsEnvironment::from_process().map_err(|e| e.to_string())?;
    let mut node = RosNode::start_with(spec, &argv, environment).map_err(|e| e.to_string())?;
    let log = node.logger();

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        let _ = std::thread::Builder::new()
            .name("play-signals".into())
            .spawn(move || {
                if let Ok(rt) = tokio::runtime::Builder::new_current_thread()
                    .enable_all()
                    .build()
                {
                    rt.block_on(cpr_ros::shutdown_signal());
                    stop.store(true, Ordering::Relaxed);
                }
            });
    }

    let mut writers: BTreeMap<String, Option<Writer>> = BTreeMap::new();
    let open =
        |node: &mut RosNode, topic: &TopicInfo, writers: &mut BTreeMap<String, Option<Writer>>| {
            if writers.contains_key(&topic.name) {
                return;
            }
            let writer = if filter.matches(&topic.name) {
                match create_writer(node, topic) {
                    Ok(w) => Some(w),
                    Err(e) => {
                        log.warn(&format!("not replaying: {e}"));
                        None
                    }
                }
            } else {
                None
            };
            writers.insert(topic.name.clone(), writer);
        };
    for topic in reader.topics() {
        open(&mut node, &topic, &mut writers);
    }
    let replayed = writers.values().filter(|w| w.is_some()).count();
    log.info(&format!(
        "replaying {} of {} topics from {} at rate {}{}",
        replayed,
        writers.len(),
        options.bag.display(),
        options.rate,
        if options.loop_playback {
            ", looping"
        } else {
            ""
        }
    ));
    let mut report = PlayReport::default();
    if !sleep_until(Instant::now() + options.delay, &stop) {
        report.interrupted = true;
        node.shutdown();
        return Ok(report);
    }
    let started = Instant::now();
    let mut reader = Some(reader);
    'passes: loop {
        let mut bag = match reader.take() {
            Some(r) => r,
            None => BagReader::open(&options.bag).map_err(|e| e.to_string())?,
        };
        let pass_start = Instant::now();
        let mut first_ns: Option<u64> = None;
        for message in bag.by_ref() {
            let first = *first_ns.get_or_insert(message.log_time_ns);
            let offset = message.log_time_ns.saturating_sub(first) as f64 / 1e9 / options.rate;
            if !sleep_until(pass_start + Duration::from_secs_f64(offset), &stop) {
                report.interrupted = true;
                break 'passes;
            }
            if !writers.contains_key(&message.topic.name) {
                open(&mut node, &message.topic, &mut writers);
            }
            let Some(Some(writer)) = writers.get(&message.topic.name) else {
                continue;
            };
            let payload = RawPayload(message.data);
            if !payload.is_little_endian_cdr() {
                report.skipped += 1;
                continue;
            }
            match writer.write(payload, Some(Timestamp::now())) {
                Ok(()) => {
                    report.published += 1;
                    *report
                        .per_topic
                        .entry(message.topic.name.clone())
                        .or_default() += 1;
                }
                Err(_) => report.skipped += 1,
            }
        }
        if let Some(d) = bag.damage() {
            report.damage = Some(format!(
                "{} at byte {}: {}",
                d.file.display(),
                d.offset,
                d.reason
            ));
        }
        report.passes += 1;
        if !options.loop_playback || report.published == 0 {
            break;
        }
    }
    report.elapsed_s = started.elapsed().as_secs_f64();
    log.info(&format!(
        "replayed {} messages in {:.3} s ({} passes{}{})",
        report.published,
        report.elapsed_s,
        report.passes,
        if report.skipped > 0 {
            format!(", {} skipped", report.skipped)
        } else {
            String::new()
        },
        if report.interrupted {
            ", interrupted"
        } else {
            ""
        }
    ));
    // Give reliable subscribers a moment to fetch the last samples before the writers go.
    std::thread::sleep(Duration::from_millis(200));
    drop(writers);
    node.shutdown();
    Ok(report)
}
