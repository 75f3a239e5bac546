//! Replaying a bag onto DDS at the recorded timing (scaled by a rate factor, optionally in
//! a loop), byte for byte as recorded, each topic with the QoS its publishers offered; with
//! `clock_hz`, the bag's time on /clock as it plays (`ros2 bag play --clock`). The program
//! is `cpr-play` (`src/bin/cpr-play.rs`, options: [`parse_args`]); `cpr-bag play` runs it.

use crate::raw::{RawAdapter, RawPayload};
use crate::topics::{design_topics, TopicFilter, TopicQos};
use clap::Parser;
use cpr_msgs::builtin_interfaces::Time;
use cpr_msgs::rosgraph_msgs::Clock;
use cpr_params::UndeclaredPolicy;
use cpr_ros::{DdsEnvironment, NodeSpec, RosNode, TopicRole};
use ros2_client::dds::rustdds::no_key::DataWriter;
use ros2_client::dds::rustdds::{QosPolicies, Timestamp, TopicDescription};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Publisher, QosProfile};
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
    /// Publish the bag's time on /clock at this rate (Hz, > 0); `None`: no /clock.
    pub clock_hz: Option<f64>,
}

impl PlayOptions {
    /// Defaults: rate 1, no loop, every topic, no ROS arguments, 1 s delay, no /clock.
    pub fn new(bag: impl Into<PathBuf>) -> PlayOptions {
        PlayOptions {
            bag: bag.into(),
            rate: 1.0,
            loop_playback: false,
            topics: Vec::new(),
            ros_args: Vec::new(),
            delay: Duration::from_secs(1),
            clock_hz: None,
        }
    }
}

/// `--clock` without a value: 40 Hz, the default of `ros2 bag play --clock`.
pub const DEFAULT_CLOCK_HZ: f64 = 40.0;

/// The command line of `cpr-play` (and so of `cpr-bag play`).
#[derive(Parser, Debug)]
#[command(
    name = "cpr-play",
    about = "Republishes a rosbag2 MCAP bag onto DDS at the recorded timing (as ros2 bag play)",
    after_help = "`--ros-args ...` at the end go to the player's ROS node (remaps, namespace, \
log level). Prints one JSON line with what was published. Exit codes: 0 done (also after \
SIGINT/SIGTERM, and for a damaged bag: the JSON's `damage` says where reading stopped); \
2 bad input (bad arguments, not a bag, no DDS), one line on stderr."
)]
struct PlayCli {
    /// Bag directory or .mcap file.
    bag: PathBuf,
    /// Playback speed factor (2 = twice as fast), > 0.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    rate: f64,
    /// Start again at the end, until interrupted.
    #[arg(long = "loop")]
    loop_playback: bool,
    /// Topic patterns to replay (`*` within a name segment, `**` across; repeatable).
    #[arg(long = "topic")]
    topics: Vec<String>,
    /// Seconds to wait after creating the publishers, for subscribers to discover them.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    delay: f64,
    /// Publish rosgraph_msgs/msg/Clock on /clock at HZ (default 40) with the bag's time as
    /// it plays (recorded log time, advancing at --rate), best effort keep last 1 as rosbag2.
    #[arg(
        long,
        value_name = "HZ",
        num_args = 0..=1,
        default_missing_value = "40",
        allow_negative_numbers = true
    )]
    clock: Option<f64>,
}

/// What a `cpr-play` command line asks for.
#[derive(Debug)]
pub enum Invocation {
    /// Replay with these options.
    Play(PlayOptions),
    /// Print this text (`--help`) and exit 0.
    Help(String),
}

/// Parses `argv` (program name first): the options before `--ros-args`, everything from
/// `--ros-args` on for the player's node. A bad argument is one line (`Err`).
pub fn parse_args(mut argv: Vec<String>) -> Result<Invocation, String> {
    let ros_args = match argv.iter().position(|a| a == "--ros-args") {
        Some(i) => argv.split_off(i),
        None => Vec::new(),
    };
    let cli = match PlayCli::try_parse_from(&argv) {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                return Ok(Invocation::Help(e.render().to_string()));
            }
            return Err(cpr_params::cli::usage_error_line(&e.to_string()));
        }
    };
    if !(cli.rate.is_finite() && cli.rate > 0.0) {
        return Err(format!("--rate {}: must be > 0", cli.rate));
    }
    if !(cli.delay.is_finite() && cli.delay >= 0.0) {
        return Err(format!("--delay {}: must be ≥ 0 s", cli.delay));
    }
    if let Some(hz) = cli.clock {
        if !(hz.is_finite() && hz > 0.0) {
            return Err(format!("--clock {hz}: must be > 0 Hz"));
        }
    }
    let mut options = PlayOptions::new(cli.bag);
    options.rate = cli.rate;
    options.loop_playback = cli.loop_playback;
    options.topics = cli.topics;
    options.delay = Duration::from_secs_f64(cli.delay);
    options.clock_hz = cli.clock;
    options.ros_args = ros_args;
    Ok(Invocation::Play(options))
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
    /// /clock messages published.
    pub clock_published: u64,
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
            "{{\"published\":{},\"skipped\":{},\"clock_published\":{},\"passes\":{},\"interrupted\":{},\"elapsed_s\":{:.6},\"damage\":{},\"topics\":{{{topics}}}}}",
            self.published,
            self.skipped,
            self.clock_published,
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
/// QoS of the topic in [`design_topics`], else best effort.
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
        .topic_of_type(&name.to_string(), &topic.type_name, &profile)
        .map_err(|e| e.to_string())?;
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

/// Ticks on the grid `start + k·period` of the monotonic clock. A tick missed because the
/// process stalled is dropped, not made up in a burst: the next one is the first grid
/// instant after the stall.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ticker {
    period: Duration,
    next: Instant,
}

impl Ticker {
    /// First tick at `start`.
    pub fn new(start: Instant, period: Duration) -> Ticker {
        Ticker {
            period: period.max(Duration::from_nanos(1)),
            next: start,
        }
    }

    /// When the next tick is due.
    pub fn next(&self) -> Instant {
        self.next
    }

    /// Whether a tick is due at `now`; if so, moves on to the first grid instant after `now`.
    pub fn take(&mut self, now: Instant) -> bool {
        if now < self.next {
            return false;
        }
        let missed = (now - self.next).as_nanos() / self.period.as_nanos();
        let steps = u32::try_from(missed + 1).unwrap_or(u32::MAX);
        self.next += self.period * steps;
        true
    }
}

/// The bag's time (ns since the epoch) `elapsed` into a pass that started at the bag time
/// `first_ns` and plays at `rate`: `first_ns + rate·elapsed`, but never past `cap_ns`, the
/// log time of the next message not yet published (after a stall the clock does not run
/// ahead of the messages still to come).
pub fn bag_time_ns(first_ns: u64, elapsed: Duration, rate: f64, cap_ns: u64) -> u64 {
    // `as` saturates (a NaN rate gives 0); elapsed·rate stays exact to the ns for days.
    let advance = (elapsed.as_nanos() as f64 * rate).round() as u64;
    first_ns.saturating_add(advance).min(cap_ns)
}

/// The topics `options` replays: `--topic` patterns (every topic without), and with
/// `--clock` not a /clock the bag recorded (a sim-time run): the player is then the one
/// source of time.
fn replayed_topics(options: &PlayOptions) -> Result<TopicFilter, String> {
    let include = if options.topics.is_empty() {
        vec!["/**".into()]
    } else {
        options.topics.clone()
    };
    let exclude = match options.clock_hz {
        Some(_) => vec!["/clock".to_string()],
        None => Vec::new(),
    };
    TopicFilter::new(include, exclude)
}

/// /clock during one pass through the bag: rosbag2's player clock, which starts at the
/// bag's first log time when the pass starts and advances at `rate` times the wall clock
/// (`ros2 bag play --clock`). Within a pass it never goes back.
#[derive(Debug, Clone, Copy)]
pub struct BagClock {
    ticker: Ticker,
    start: Instant,
    first_ns: u64,
    rate: f64,
    last_ns: u64,
}

impl BagClock {
    /// A pass that starts (wall) at `start` with the message logged at `first_ns`; ticks at
    /// `hz`, the first one at `start`.
    pub fn new(start: Instant, hz: f64, first_ns: u64, rate: f64) -> BagClock {
        BagClock {
            ticker: Ticker::new(start, Duration::from_secs_f64(1.0 / hz)),
            start,
            first_ns,
            rate,
            last_ns: first_ns,
        }
    }

    /// The value to publish if a tick is due at `now`, the next unpublished message being
    /// logged at `cap_ns`.
    pub fn poll(&mut self, now: Instant, cap_ns: u64) -> Option<u64> {
        if !self.ticker.take(now) {
            return None;
        }
        let t = bag_time_ns(
            self.first_ns,
            now.saturating_duration_since(self.start),
            self.rate,
            cap_ns,
        );
        self.last_ns = self.last_ns.max(t);
        Some(self.last_ns)
    }

    /// The value at the pass's end, once the last message (logged at `last_ns`) is out.
    pub fn end(&mut self, last_ns: u64) -> u64 {
        self.last_ns = self.last_ns.max(last_ns);
        self.last_ns
    }

    /// When the next tick is due.
    pub fn next_tick(&self) -> Instant {
        self.ticker.next()
    }
}

/// The /clock publisher and the clock of the pass being played.
struct ClockOut {
    publisher: Publisher<Clock>,
    hz: f64,
    pass: Option<BagClock>,
    published: u64,
}

impl ClockOut {
    fn start_pass(&mut self, start: Instant, first_ns: u64, rate: f64) {
        self.pass = Some(BagClock::new(start, self.hz, first_ns, rate));
    }

    fn poll(&mut self, now: Instant, cap_ns: u64) {
        if let Some(ns) = self.pass.as_mut().and_then(|p| p.poll(now, cap_ns)) {
            self.send(ns);
        }
    }

    fn end_pass(&mut self, last_ns: Option<u64>) {
        if let (Some(mut pass), Some(last)) = (self.pass.take(), last_ns) {
            let ns = pass.end(last);
            self.send(ns);
        }
    }

    fn next_tick(&self) -> Option<Instant> {
        self.pass.as_ref().map(BagClock::next_tick)
    }

    fn send(&mut self, ns: u64) {
        let message = Clock {
            clock: Time::from_nanos(i64::try_from(ns).unwrap_or(i64::MAX)),
        };
        if self.publisher.publish(message).is_ok() {
            self.published += 1;
        }
    }
}

/// Sleeps until `due`, in short steps so that an interrupt is honoured, publishing the
/// /clock ticks due meanwhile (the next message is logged at `cap_ns`); false if interrupted.
fn sleep_until(
    due: Instant,
    stop: &AtomicBool,
    mut clock: Option<&mut ClockOut>,
    cap_ns: u64,
) -> bool {
    loop {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        let now = Instant::now();
        let mut wake = due.min(now + Duration::from_millis(50));
        if let Some(c) = clock.as_deref_mut() {
            c.poll(now, cap_ns);
            if let Some(t) = c.next_tick() {
                wake = wake.min(t);
            }
        }
        if now >= due {
            return true;
        }
        std::thread::sleep(wake.saturating_duration_since(now));
    }
}

/// Replays `options.bag` onto DDS; returns what was published. Errors (bad options, an
/// unreadable bag, no DDS) are one line.
pub fn run_play(options: PlayOptions) -> Result<PlayReport, String> {
    if !(options.rate.is_finite() && options.rate > 0.0) {
        return Err(format!("rate {}: must be a number > 0", options.rate));
    }
    if let Some(hz) = options.clock_hz.filter(|hz| !(hz.is_finite() && *hz > 0.0)) {
        return Err(format!("clock rate {hz} Hz: must be a number > 0"));
    }
    let filter = replayed_topics(&options)?;
    let reader = BagReader::open(&options.bag).map_err(|e| e.to_string())?;
    let spec = NodeSpec {
        default_name: "cpr_bag_play",
        default_namespace: "/",
        parameters: Vec::new(),
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    };
    let mut argv = vec!["cpr-play".to_string()];
    argv.extend(options.ros_args.iter().cloned());
    let environment = DdsEnvironment::from_process().map_err(|e| e.to_string())?;
    let mut node = RosNode::start_with(spec, &argv, environment).map_err(|e| e.to_string())?;
    let log = node.logger();
    // rclcpp::ClockQoS, which rosbag2's player uses for /clock: best effort, volatile,
    // keep last 1 (the sensor-data profile with depth 1) = TopicRole::Sensor.
    let mut clock = match options.clock_hz {
        Some(hz) => Some(ClockOut {
            publisher: node
                .publisher::<Clock>("/clock", TopicRole::Sensor)
                .map_err(|e| e.to_string())?,
            hz,
            pass: None,
            published: 0,
        }),
        None => None,
    };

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
                    rt.block_on(async { cpr_ros::shutdown_signal().await });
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
        if topic.name == "/clock" && options.clock_hz.is_some() {
            log.info("the bag's own /clock is not replayed: --clock publishes the player's");
        }
        open(&mut node, &topic, &mut writers);
    }
    let replayed = writers.values().filter(|w| w.is_some()).count();
    log.info(&format!(
        "replaying {} of {} topics from {} at rate {}{}{}",
        replayed,
        writers.len(),
        options.bag.display(),
        options.rate,
        if options.loop_playback {
            ", looping"
        } else {
            ""
        },
        options
            .clock_hz
            .map(|hz| format!(", /clock at {hz} Hz"))
            .unwrap_or_default()
    ));
    let mut report = PlayReport::default();
    if !sleep_until(Instant::now() + options.delay, &stop, None, 0) {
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
        let mut last_ns: Option<u64> = None;
        for message in bag.by_ref() {
            let first = match first_ns {
                Some(f) => f,
                None => {
                    first_ns = Some(message.log_time_ns);
                    if let Some(c) = clock.as_mut() {
                        c.start_pass(pass_start, message.log_time_ns, options.rate);
                    }
                    message.log_time_ns
                }
            };
            let offset = message.log_time_ns.saturating_sub(first) as f64 / 1e9 / options.rate;
            let due = pass_start + Duration::from_secs_f64(offset);
            if !sleep_until(due, &stop, clock.as_mut(), message.log_time_ns) {
                report.interrupted = true;
                break 'passes;
            }
            last_ns = Some(message.log_time_ns);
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
        if let Some(c) = clock.as_mut() {
            c.end_pass(last_ns);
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
    report.clock_published = clock.as_ref().map_or(0, |c| c.published);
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

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);
    /// A bag that starts at 1.7e9 s (2023), far from any wall time these tests run at.
    const T0: u64 = 1_700_000_000_250_000_000;

    fn args(line: &str) -> Vec<String> {
        std::iter::once("cpr-play")
            .chain(line.split_whitespace())
            .map(String::from)
            .collect()
    }

    fn options(line: &str) -> PlayOptions {
        match parse_args(args(line)) {
            Ok(Invocation::Play(o)) => o,
            other => panic!("{line}: {other:?}"),
        }
    }

    #[test]
    fn with_clock_the_bags_own_clock_is_not_replayed() {
        let plain = replayed_topics(&options("bag")).unwrap();
        assert!(plain.matches("/clock") && plain.matches("/cpr/joint_states"));
        let clocked = replayed_topics(&options("bag --clock")).unwrap();
        assert!(!clocked.matches("/clock") && clocked.matches("/cpr/joint_states"));
        let some = replayed_topics(&options("bag --topic /cpr/** --clock 100")).unwrap();
        assert!(!some.matches("/clock") && !some.matches("/rosout"));
        assert!(some.matches("/cpr/status"));
    }

    #[test]
    fn clock_without_a_rate_is_40_hz_as_ros2_bag_play() {
        assert_eq!(options("bag").clock_hz, None);
        assert_eq!(options("bag --clock").clock_hz, Some(DEFAULT_CLOCK_HZ));
        assert_eq!(DEFAULT_CLOCK_HZ, 40.0);
        assert_eq!(options("bag --clock 100").clock_hz, Some(100.0));
        // A flag after a bare --clock is not its value.
        let o = options("bag --clock --rate 2");
        assert_eq!((o.clock_hz, o.rate), (Some(40.0), 2.0));
    }

    #[test]
    fn play_options_and_ros_args_reach_the_player() {
        let o = options(
            "/data/run --rate 2.5 --loop --topic /cpr/** --topic /rosout --delay 0 --ros-args -r __node:=replay",
        );
        assert_eq!(o.bag, PathBuf::from("/data/run"));
        assert_eq!(o.rate, 2.5);
        assert!(o.loop_playback);
        assert_eq!(o.topics, ["/cpr/**", "/rosout"]);
        assert_eq!(o.delay, Duration::ZERO);
        assert_eq!(o.ros_args, ["--ros-args", "-r", "__node:=replay"]);
        let d = options("bag");
        assert_eq!(
            (d.rate, d.loop_playback, d.delay),
            (1.0, false, Duration::from_secs(1))
        );
    }

    #[test]
    fn bad_play_arguments_are_one_line_naming_the_option() {
        for (line, names) in [
            ("bag --clock 0", "--clock"),
            ("bag --clock -5", "--clock"),
            ("bag --clock nan", "--clock"),
            ("bag --clock fast", "--clock"),
            ("bag --rate 0", "--rate"),
            ("bag --rate inf", "--rate"),
            ("bag --rate -2", "--rate"),
            ("bag --delay -1", "--delay"),
            ("", "BAG"),
            ("bag --speed 2", "--speed"),
        ] {
            match parse_args(args(line)) {
                Err(e) => {
                    assert!(e.contains(names), "{line}: {e}");
                    assert_eq!(e.lines().count(), 1, "{line}: {e}");
                }
                Ok(o) => panic!("{line} accepted: {o:?}"),
            }
        }
        assert!(matches!(
            parse_args(args("--help")),
            Ok(Invocation::Help(h)) if h.contains("--clock")
        ));
    }

    #[test]
    fn clock_starts_at_the_first_log_time_and_advances_at_the_rate() {
        let start = Instant::now();
        let mut clock = BagClock::new(start, 40.0, T0, 2.0);
        let far = u64::MAX;
        assert_eq!(clock.poll(start, far), Some(T0));
        // 40 Hz: nothing before 25 ms, then 2 × 25 ms of bag time.
        assert_eq!(clock.poll(start + 10 * MS, far), None);
        assert_eq!(clock.poll(start + 25 * MS, far), Some(T0 + 50_000_000));
        assert_eq!(
            clock.poll(start + Duration::from_secs(1), far),
            Some(T0 + 2_000_000_000)
        );
        // Rate 0.5: half the wall time.
        let mut slow = BagClock::new(start, 40.0, T0, 0.5);
        slow.poll(start, far);
        assert_eq!(
            slow.poll(start + Duration::from_secs(3), far),
            Some(T0 + 1_500_000_000)
        );
    }

    #[test]
    fn clock_never_passes_the_next_message_nor_goes_back() {
        let start = Instant::now();
        let mut clock = BagClock::new(start, 40.0, T0, 1.0);
        // Stalled: wall time says T0 + 2 s, but the message of T0 + 1.5 s is not out yet.
        let cap = T0 + 1_500_000_000;
        assert_eq!(clock.poll(start + Duration::from_secs(2), cap), Some(cap));
        // A later message with an earlier log time cannot pull the clock back.
        assert_eq!(
            clock.poll(start + Duration::from_secs(3), T0 + 1_000_000_000),
            Some(cap)
        );
        // At the pass's end the clock stands at the last message.
        assert_eq!(clock.end(T0 + 4_000_000_000), T0 + 4_000_000_000);
    }

    #[test]
    fn ticks_missed_in_a_stall_are_dropped_not_burst() {
        let start = Instant::now();
        let mut ticker = Ticker::new(start, 25 * MS);
        assert!(ticker.take(start));
        assert!(!ticker.take(start + 24 * MS));
        // A 1 s stall: one tick, then the grid goes on after it (1025 ms), no catch-up burst.
        assert!(ticker.take(start + 1000 * MS + 3 * MS));
        assert!(!ticker.take(start + 1010 * MS));
        assert_eq!(ticker.next(), start + 1025 * MS);
        assert!(ticker.take(start + 1025 * MS));
    }

    #[test]
    fn bag_time_is_exact_to_the_nanosecond_over_a_day() {
        let day = Duration::from_secs(86_400) + Duration::from_nanos(7);
        assert_eq!(bag_time_ns(T0, day, 1.0, u64::MAX), T0 + 86_400_000_000_007);
        assert_eq!(
            bag_time_ns(T0, day, 2.0, u64::MAX),
            T0 + 172_800_000_000_014
        );
    }
}
