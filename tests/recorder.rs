//! The recorder against the running stack, each test in its own network namespace:
//! a bag of the stack read back with rosbag2-mcap and decoded with cpr-msgs (and by the
//! Python `mcap` reader), kill -9 and recovery, a full disk, replay with `cpr-bag play`
//! (which runs `cpr-play`; with `--clock`, the bag's time on /clock), and
//! `cpr-launch sim --record DIR`.

use cpr_integration_tests::{binary, mcap_read, repo_root, wait_for_bag, ChildGuard, NetNs, Stack};
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::{CprStatus, RosMessage};
use rosbag2_mcap::{BagMessage, BagReader};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

const JOINT_STATES: &str = "/cpr/joint_states";

/// A scratch directory under /tmp, removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(label: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("cpr-rec-{label}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        Scratch(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// The recorder in `ns` writing to `bag`, with extra `-p` arguments.
fn recorder(ns: &NetNs, bag: &Path, extra: &[&str]) -> ChildGuard {
    let mut c = ns.command(binary("cpr-recorder"));
    c.args(["--ros-args", "-p", &format!("output:={}", bag.display())])
        .args(extra);
    ChildGuard::spawn("cpr-recorder", c)
}

/// The trajectory node of the stack (compressions on the simulated chest), so /cpr/status
/// and the setpoint streams run too.
fn trajectory(stack: &Stack) -> ChildGuard {
    let params = repo_root().join("params/sim.yaml");
    let mut c = stack.ns.command(binary("cpr-trajectory"));
    c.args(["--ros-args", "--params-file"]).arg(&params).args([
        "-p",
        "mode:=continuous",
        "-p",
        "auto_start:=true",
    ]);
    ChildGuard::spawn("trajectory", c)
}

/// Ends the recorder with SIGINT and returns (exit code, stderr).
fn stop(recorder: ChildGuard) -> (i32, String) {
    recorder.signal(2);
    let out = recorder
        .wait_with_timeout(Duration::from_secs(15))
        .expect("the recorder ends within 15 s of SIGINT");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `/cpr/joint_states 5077 (lost 7, dropped 0)` of the recorder's final line.
fn final_counts(stderr: &str, topic: &str) -> (u64, u64, u64) {
    let line = stderr
        .lines()
        .rev()
        .find(|l| l.contains("messages received on"))
        .unwrap_or_else(|| panic!("no final summary line in:\n{stderr}"));
    let at = line
        .find(&format!("{topic} "))
        .unwrap_or_else(|| panic!("{topic} not in the summary: {line}"));
    let rest = &line[at + topic.len() + 1..];
    let numbers: Vec<u64> = rest
        .split(|c: char| !c.is_ascii_digit())
        .filter(|s| !s.is_empty())
        .take(3)
        .map(|s| s.parse().unwrap())
        .collect();
    (numbers[0], numbers[1], numbers[2])
}

/// Every message of a bag, grouped by topic.
fn read_bag(bag: &Path) -> (BagReader, BTreeMap<String, Vec<BagMessage>>) {
    let mut reader = BagReader::open(bag).unwrap_or_else(|e| panic!("open {}: {e}", bag.display()));
    let mut topics: BTreeMap<String, Vec<BagMessage>> = BTreeMap::new();
    for m in reader.by_ref() {
        topics.entry(m.topic.name.clone()).or_default().push(m);
    }
    (reader, topics)
}

/// The recorder's statuses on /diagnostics seen within `timeout`.
fn recorder_diagnostics(stack_ns: &Stack, count: usize, timeout: f64) -> Vec<serde_json::Value> {
    stack_ns
        .echo(
            "/diagnostics",
            "diagnostic_msgs/msg/DiagnosticArray",
            count,
            timeout,
        )
        .into_iter()
        .flat_map(|m| m["msg"]["status"].as_array().cloned().unwrap_or_default())
        .filter(|s| s["name"].as_str() == Some("cpr_recorder: recording"))
        .collect()
}

fn diagnostic_value(status: &serde_json::Value, key: &str) -> Option<String> {
    status["values"]
        .as_array()?
        .iter()
        .find(|kv| kv["key"].as_str() == Some(key))
        .and_then(|kv| kv["value"].as_str().map(String::from))
}

fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or_default();
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks: f64 = fields
        .get(11..13)
        .map(|f| f.iter().filter_map(|v| v.parse::<f64>().ok()).sum())
        .unwrap_or(0.0);
    ticks / 100.0
}

/// `cpr-probe pub` in the stack's namespace.
fn probe_pub(
    stack: &Stack,
    topic: &str,
    kind: &str,
    json: &str,
    rate: f64,
    count: u32,
) -> ChildGuard {
    let mut c = stack.ns.command(binary("cpr-probe"));
    c.args([
        "pub",
        topic,
        kind,
        json,
        "--rate",
        &rate.to_string(),
        "--count",
        &count.to_string(),
    ]);
    ChildGuard::spawn("cpr-probe pub", c)
}

#[test]
fn records_the_running_stack_into_a_readable_bag() {
    let scratch = Scratch::new("stack");
    let bag = scratch.0.join("bag");
    let mut stack = Stack::start("rec-stack", &["--chest-height", "-0.128"], &[]);
    stack.processes.push(trajectory(&stack));
    // A latched e-stop value published before the recorder starts (and not again for 10 s).
    let estop = probe_pub(
        &stack,
        "/cpr/estop",
        "std_msgs/msg/Bool",
        r#"{"data":false}"#,
        0.1,
        2,
    );
    std::thread::sleep(Duration::from_secs(2));
    let rec = recorder(&stack.ns, &bag, &[]);
    wait_for_bag(&bag, Duration::from_secs(10));
    let recorder_start_ns = now_ns();
    // Topics that appear while recording: one that matches `/cpr/**`, one that does not.
    let extra = probe_pub(
        &stack,
        "/cpr/extra/flag",
        "std_msgs/msg/Bool",
        r#"{"data":true}"#,
        20.0,
        60,
    );
    let other = probe_pub(
        &stack,
        "/other/flag",
        "std_msgs/msg/Bool",
        r#"{"data":true}"#,
        20.0,
        60,
    );
    let cpu_start = (Instant::now(), cpu_seconds(rec.pid()));
    // While recording: the recorder reports itself on /diagnostics.
    let statuses = recorder_diagnostics(&stack, 60, 4.0);
    let cpu = (cpu_seconds(rec.pid()) - cpu_start.1) / cpu_start.0.elapsed().as_secs_f64();
    assert!(!statuses.is_empty(), "no recorder status on /diagnostics");
    for s in &statuses {
        assert!(s["level"].as_u64().unwrap_or(9) <= 1, "recorder status {s}");
        assert!(diagnostic_value(s, "output").is_some_and(|o| o.ends_with("bag")));
    }
    std::thread::sleep(Duration::from_secs(1));
    let (code, stderr) = stop(rec);
    assert_eq!(code, 0, "recorder exit code; stderr:\n{stderr}");
    let (received, lost, dropped) = final_counts(&stderr, JOINT_STATES);
    drop((estop, extra, other));

    let (reader, topics) = read_bag(&bag);
    assert!(reader.damage().is_none(), "{:?}", reader.damage());
    let info: BTreeMap<_, _> = reader
        .topics()
        .into_iter()
        .map(|t| (t.name.clone(), t))
        .collect();
    let js_info = &info[JOINT_STATES];
    assert_eq!(js_info.type_name, "sensor_msgs/msg/JointState");
    assert_eq!(js_info.definition, JointState::definition());
    assert_eq!(info["/cpr/status"].type_name, CprStatus::ROS_NAME);
    assert_eq!(info["/cpr/status"].definition, CprStatus::definition());
    for name in [
        "/cpr/effort_command",
        "/cpr/controller_state",
        "/diagnostics",
        "/rosout",
    ] {
        assert!(
            topics.get(name).is_some_and(|m| !m.is_empty()),
            "{name} not recorded"
        );
    }

    // Latched: the e-stop value published before the recorder started is in the bag.
    let estops = topics.get("/cpr/estop").expect("/cpr/estop recorded");
    assert!(
        estops[0].publish_time_ns + 500_000_000 < recorder_start_ns,
        "the first /cpr/estop was published {:.2} s before the recorder was up",
        (recorder_start_ns as f64 - estops[0].publish_time_ns as f64) * 1e-9
    );
    let flag: cpr_msgs::std_msgs::Bool = cpr_msgs::cdr::from_payload(&estops[0].data).unwrap();
    assert!(!flag.data);
    // Discovered while running: recorded if it matches `include`.
    let extras = topics
        .get("/cpr/extra/flag")
        .expect("/cpr/extra/flag picked up");
    assert!(extras.len() >= 20, "{} of 60 /cpr/extra/flag", extras.len());
    assert_eq!(info["/cpr/extra/flag"].type_name, "std_msgs/msg/Bool");
    assert!(
        !topics.contains_key("/other/flag"),
        "/other/flag is not included"
    );

    let js = &topics[JOINT_STATES];
    assert_eq!(
        js.len() as u64,
        received,
        "bag holds what the recorder counted"
    );
    let mut span_first = u32::MAX;
    let mut span_last = 0;
    for pair in js.windows(2) {
        assert!(
            pair[1].log_time_ns >= pair[0].log_time_ns,
            "log times go back"
        );
    }
    for m in js {
        let state: JointState = cpr_msgs::cdr::from_payload(&m.data).expect("JointState decodes");
        assert_eq!(state.name, ["screw_1", "screw_2", "screw_3"]);
        assert!(state
            .position
            .iter()
            .chain(&state.effort)
            .all(|v| v.is_finite()));
        // Publish time is the bridge's DDS source time: before reception, by < 0.5 s.
        assert!(m.publish_time_ns <= m.log_time_ns + 1_000_000);
        assert!(m.log_time_ns - m.publish_time_ns.min(m.log_time_ns) < 500_000_000);
        span_first = span_first.min(m.sequence);
        span_last = span_last.max(m.sequence);
    }
    for (name, messages) in &topics {
        assert!(
            messages
                .windows(2)
                .all(|p| p[1].log_time_ns >= p[0].log_time_ns),
            "{name}: log times are not monotonic"
        );
    }
    let seconds = (js.last().unwrap().log_time_ns - js[0].log_time_ns) as f64 * 1e-9;
    let rate = js.len() as f64 / seconds;
    // The gap count is the sequence numbers' own: recorded + lost = every sample sent.
    let sent = u64::from(span_last - span_first) + 1;
    assert_eq!(
        received + lost,
        sent,
        "lost samples counted from the sequence numbers"
    );
    assert_eq!(dropped, 0, "the writer queue never overflowed");
    eprintln!(
        "recorded {JOINT_STATES}: {} messages in {seconds:.2} s = {rate:.0} /s, lost {lost} of {sent} \
         ({:.2} %) in transport, dropped 0; total {} messages on {} topics; recorder CPU {:.0} %",
        js.len(),
        100.0 * lost as f64 / sent as f64,
        topics.values().map(Vec::len).sum::<usize>(),
        topics.len(),
        cpu * 100.0
    );
    // The bridge's 1 kHz, less the cycles a loaded machine misses (README: up to ≈ 7 %, and
    // far more while parallel builds run in a debug build).
    assert!(
        rate > 300.0 && rate < 1050.0,
        "joint states at {rate:.0} /s, want ~1 kHz"
    );
    // Losses belong to the publishers (keep-last-1 writers whose sending thread falls behind
    // on a loaded machine: every subscriber misses the same samples), not to the recorder.
    assert!(
        (lost as f64) < 0.1 * sent as f64,
        "{lost} of {sent} joint states lost"
    );

    // The IK publishes one platform position per joint state it receives, with that joint
    // state's stamp: over the stamps the recorder's joint states span, the recorder (another
    // subscriber of the same stream) got a joint state for every position, or counted it lost.
    // (Outside that span the two readers matched their writers at different moments.)
    let ns = |t: &cpr_msgs::builtin_interfaces::Time| {
        i64::from(t.sec) * 1_000_000_000 + i64::from(t.nanosec)
    };
    let js_stamps: Vec<i64> = js
        .iter()
        .map(|m| {
            ns(&cpr_msgs::cdr::from_payload::<JointState>(&m.data)
                .unwrap()
                .header
                .stamp)
        })
        .collect();
    let (first, last) = (
        js_stamps.iter().min().unwrap(),
        js_stamps.iter().max().unwrap(),
    );
    let ik = topics["/cpr/platform_position"]
        .iter()
        .map(|m| {
            let p: cpr_msgs::geometry_msgs::PointStamped =
                cpr_msgs::cdr::from_payload(&m.data).expect("PointStamped decodes");
            ns(&p.header.stamp)
        })
        .filter(|t| (first..=last).contains(&t))
        .count() as u64;
    assert!(
        js.len() as u64 + lost >= ik,
        "recorder got {} joint states (lost {lost}), the IK {ik} over the same stamps",
        js.len()
    );

    // A decoder the project did not write reads the bag too.
    let read = mcap_read(&bag, &[]);
    assert!(
        read["topics"][JOINT_STATES]["count"].as_u64() > Some(0),
        "{read}"
    );
}

#[test]
fn a_killed_recorder_loses_at_most_the_last_second() {
    let scratch = Scratch::new("kill");
    let bag = scratch.0.join("bag");
    let stack = Stack::start("rec-kill", &[], &[]);
    std::thread::sleep(Duration::from_secs(1));
    let rec = recorder(&stack.ns, &bag, &[]);
    wait_for_bag(&bag, Duration::from_secs(10));
    std::thread::sleep(Duration::from_secs(4));
    rec.signal(9);
    let killed_ns = now_ns();
    let out = rec
        .wait_with_timeout(Duration::from_secs(5))
        .expect("killed");
    assert!(!out.status.success());

    // The user's way: `cpr-bag recover DIR` (no DDS).
    let recovered = std::process::Command::new(binary("cpr-bag"))
        .args(["recover", "--json"])
        .arg(&bag)
        .output()
        .expect("cpr-bag runs");
    assert!(
        recovered.status.success(),
        "cpr-bag recover: {}",
        String::from_utf8_lossy(&recovered.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&recovered.stdout).expect("recover --json is JSON");
    eprintln!("recover: {report}");
    assert!(report["rewritten"].as_u64() >= Some(1), "{report}");
    let (reader, topics) = read_bag(&bag);
    assert!(
        reader.damage().is_none(),
        "after recovery: {:?}",
        reader.damage()
    );
    let js = topics.get(JOINT_STATES).expect("joint states survived");
    for m in js {
        let _: JointState = cpr_msgs::cdr::from_payload(&m.data).expect("decodes");
    }
    let last = js.last().unwrap().log_time_ns;
    let lost_s = killed_ns.saturating_sub(last) as f64 * 1e-9;
    eprintln!(
        "kill -9 after ~4 s: {} joint states kept, the last {lost_s:.2} s lost",
        js.len()
    );
    assert!(
        lost_s < 1.6,
        "lost the last {lost_s:.2} s (flush every 1 s)"
    );
    assert!(js.len() > 1500, "only {} joint states kept", js.len());
}

#[test]
fn a_full_disk_is_a_fault_not_a_stop() {
    let scratch = Scratch::new("full");
    // Start-up: an output directory that cannot be created is refused in one line, exit 2.
    let ns = NetNs::new("rec-bad");
    let out = recorder(&ns, Path::new("/proc/cpr_bag"), &[])
        .wait_with_timeout(Duration::from_secs(10))
        .expect("exits");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("/proc/cpr_bag"), "{stderr}");
    let out = recorder(&ns, &scratch.0.join("x"), &["-p", "include:=[cpr]"])
        .wait_with_timeout(Duration::from_secs(10))
        .expect("exits");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("include"));
    drop(ns);

    // Run time: a 160 KiB tmpfs in a private mount namespace fills within seconds.
    let stack = Stack::start("rec-full", &[], &[]);
    let mount = scratch.0.join("mnt");
    std::fs::create_dir_all(&mount).unwrap();
    let mut c = stack.ns.command("unshare");
    c.args(["-m", "sh", "-c"]).arg(format!(
        "mount -t tmpfs -o size=160k cpr-rec-full {m} && exec {rec} --ros-args -p output:={m}/bag",
        m = mount.display(),
        rec = binary("cpr-recorder").display()
    ));
    let mut rec = ChildGuard::spawn("cpr-recorder", c);
    let deadline = Instant::now() + Duration::from_secs(20);
    let error = loop {
        let statuses = recorder_diagnostics(&stack, 40, 2.0);
        if let Some(s) = statuses.iter().find(|s| s["level"].as_u64() == Some(2)) {
            break s.clone();
        }
        assert!(Instant::now() < deadline, "no ERROR from the recorder");
    };
    let message = error["message"].as_str().unwrap_or_default().to_string();
    assert!(message.contains("bag writing failed"), "{message}");
    assert!(
        message.to_lowercase().contains("space"),
        "names the cause: {message}"
    );
    // The recorder is alive, the stack keeps publishing.
    let child = rec.child.as_mut().unwrap();
    assert!(child.try_wait().unwrap().is_none(), "recorder died");
    let states = stack.echo(JOINT_STATES, "sensor_msgs/msg/JointState", 200, 3.0);
    assert_eq!(states.len(), 200, "the stack stopped publishing");
    let (code, stderr) = stop(rec);
    assert_eq!(code, 1, "an incomplete bag is exit 1: {stderr}");
    assert!(
        stderr.contains("[ERROR]") && stderr.contains("bag writing stopped"),
        "{stderr}"
    );
}

#[test]
fn play_republishes_at_the_recorded_timing() {
    let scratch = Scratch::new("play");
    let bag = scratch.0.join("bag");
    {
        let stack = Stack::start("rec-play", &[], &[]);
        std::thread::sleep(Duration::from_secs(1));
        let rec = recorder(
            &stack.ns,
            &bag,
            &[
                "-p",
                "include:=[/cpr/joint_states, /cpr/effort_command]",
                "-p",
                "split_max_duration_s:=1.0",
            ],
        );
        wait_for_bag(&bag, Duration::from_secs(10));
        std::thread::sleep(Duration::from_secs(3));
        assert_eq!(stop(rec).0, 0);
    }
    // Split every second of log time: a 3 s recording is several files, read as one bag.
    let files = std::fs::read_dir(&bag)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.path().extension().is_some_and(|x| x == "mcap"))
        .count();
    assert!(files >= 3, "{files} .mcap files for 3 s split at 1 s");
    let (_, topics) = read_bag(&bag);
    assert_eq!(
        topics.keys().collect::<Vec<_>>(),
        ["/cpr/effort_command", JOINT_STATES]
    );
    let recorded = &topics[JOINT_STATES];
    let by_stamp: BTreeMap<(i32, u32), (u64, JointState)> = recorded
        .iter()
        .map(|m| {
            let s: JointState = cpr_msgs::cdr::from_payload(&m.data).unwrap();
            (
                (s.header.stamp.sec, s.header.stamp.nanosec),
                (m.log_time_ns, s),
            )
        })
        .collect();
    let total: usize = topics.values().map(Vec::len).sum();
    let span_s = (recorded.last().unwrap().log_time_ns - recorded[0].log_time_ns) as f64 * 1e-9;

    // Replay at twice the speed into a fresh namespace, where a probe listens.
    let ns = NetNs::new("rec-play2");
    let mut probe = ns.command(binary("cpr-probe"));
    probe.args([
        "echo",
        JOINT_STATES,
        "sensor_msgs/msg/JointState",
        "--count",
        "300",
        "--timeout",
        "12",
    ]);
    let probe = ChildGuard::spawn("cpr-probe", probe);
    let mut play = ns.command(binary("cpr-bag"));
    play.arg("play")
        .arg(&bag)
        .args(["--rate", "2", "--delay", "2"]);
    let play = ChildGuard::spawn("cpr-bag-play", play);
    let played = play
        .wait_with_timeout(Duration::from_secs(20))
        .expect("cpr-bag play ends");
    assert!(
        played.status.success(),
        "{}",
        String::from_utf8_lossy(&played.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&played.stdout).trim()).expect("JSON report");
    let echoed = probe
        .wait_with_timeout(Duration::from_secs(15))
        .expect("probe ends");
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&echoed.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();

    assert_eq!(report["published"].as_u64(), Some(total as u64), "{report}");
    assert_eq!(
        report["topics"][JOINT_STATES].as_u64(),
        Some(recorded.len() as u64)
    );
    let elapsed = report["elapsed_s"].as_f64().unwrap();
    assert!(
        (elapsed - span_s / 2.0).abs() < 0.1 * span_s / 2.0 + 0.05,
        "replayed {span_s:.2} s of bag in {elapsed:.2} s at rate 2"
    );
    assert!(
        lines.len() >= 250,
        "probe heard {} joint states",
        lines.len()
    );
    // Same values as recorded, spaced at half the recorded intervals.
    let mut matched = Vec::new();
    for line in &lines {
        let m: JointState = serde_json::from_value(line["msg"].clone()).unwrap();
        let key = (m.header.stamp.sec, m.header.stamp.nanosec);
        let (log_ns, original) = by_stamp.get(&key).expect("an echoed message was recorded");
        // JSON carries the doubles, not always to the last bit.
        assert_eq!(m.header, original.header);
        assert_eq!(m.name, original.name);
        for (a, b) in [
            (&m.position, &original.position),
            (&m.velocity, &original.velocity),
            (&m.effort, &original.effort),
        ] {
            assert_eq!(a.len(), b.len());
            assert!(
                a.iter()
                    .zip(b)
                    .all(|(x, y)| (x - y).abs() <= 1e-12 * y.abs().max(1e-300)),
                "{a:?} vs {b:?}"
            );
        }
        matched.push((line["t"].as_f64().unwrap(), *log_ns as f64 * 1e-9));
    }
    let (first, last) = (matched[0], matched[matched.len() - 1]);
    let heard = last.0 - first.0;
    let recorded_span = last.1 - first.1;
    eprintln!(
        "play at rate 2: {} messages in {elapsed:.3} s (bag {span_s:.3} s); probe heard {} joint \
         states over {heard:.3} s for {recorded_span:.3} s recorded",
        report["published"],
        lines.len()
    );
    assert!(
        (heard - recorded_span / 2.0).abs() < 0.1 * recorded_span / 2.0 + 0.03,
        "heard {heard:.3} s for {recorded_span:.3} s recorded at rate 2"
    );
}

/// A bag of /cpr/joint_states at 100 Hz for 3 s, logged from `t0_ns` on (written with
/// rosbag2-mcap, no stack); the log times of its messages.
fn joint_states_bag(bag: &Path, t0_ns: u64) -> Vec<u64> {
    let mut writer = rosbag2_mcap::BagWriter::create(bag, Default::default()).expect("bag");
    let topic = writer
        .add_topic(&rosbag2_mcap::TopicInfo {
            name: JOINT_STATES.into(),
            type_name: JointState::ROS_NAME.into(),
            definition: JointState::definition(),
            type_description_hash: JointState::type_hash(),
            offered_qos_profiles: String::new(),
        })
        .expect("topic");
    let times: Vec<u64> = (0..300).map(|k| t0_ns + k * 10_000_000).collect();
    for (k, &t) in times.iter().enumerate() {
        let state = JointState {
            header: cpr_msgs::std_msgs::Header {
                stamp: cpr_msgs::builtin_interfaces::Time::from_nanos(t as i64),
                frame_id: String::new(),
            },
            name: vec!["screw_1".into(), "screw_2".into(), "screw_3".into()],
            position: vec![0.01 * k as f64; 3],
            velocity: vec![0.0; 3],
            effort: vec![0.0; 3],
        };
        let payload = cpr_msgs::cdr::to_payload(&state).expect("CDR");
        writer
            .write(topic, k as u32 + 1, t, t, &payload)
            .expect("write");
    }
    writer.finish().expect("finish");
    times
}

#[test]
fn play_with_clock_publishes_the_bag_time_at_the_playback_rate() {
    let scratch = Scratch::new("play-clock");
    let bag = scratch.0.join("bag");
    // 2023-11-14: far from today, so a clock taken from the wall would be out of bounds.
    let t0_ns = 1_700_000_000_250_000_000;
    let times = joint_states_bag(&bag, t0_ns);
    let (first, last) = (times[0], times[times.len() - 1]);
    let span_s = (last - first) as f64 * 1e-9;

    let ns = NetNs::new("play-clock");
    let mut probe = ns.command(binary("cpr-probe"));
    probe.args([
        "echo",
        "/clock",
        "rosgraph_msgs/msg/Clock",
        "--count",
        "100000",
        "--timeout",
        "6",
    ]);
    let probe = ChildGuard::spawn("cpr-probe", probe);
    // The user's command: cpr-bag play runs cpr-play; --clock without HZ is 40 Hz.
    let mut play = ns.command(binary("cpr-bag"));
    play.arg("play")
        .arg(&bag)
        .args(["--rate", "2", "--delay", "2", "--clock"]);
    let played = ChildGuard::spawn("cpr-bag-play", play)
        .wait_with_timeout(Duration::from_secs(15))
        .expect("cpr-bag play ends");
    assert!(
        played.status.success(),
        "{}",
        String::from_utf8_lossy(&played.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&played.stdout).trim()).expect("JSON report");
    assert_eq!(
        report["published"].as_u64(),
        Some(times.len() as u64),
        "{report}"
    );
    let echoed = probe
        .wait_with_timeout(Duration::from_secs(12))
        .expect("probe ends");
    // (receive time s, clock ns)
    let heard: Vec<(f64, u64)> = String::from_utf8_lossy(&echoed.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .map(|v| {
            let c: cpr_msgs::rosgraph_msgs::Clock =
                serde_json::from_value(v["msg"].clone()).expect("a Clock");
            (v["t"].as_f64().unwrap(), c.clock.to_nanos() as u64)
        })
        .collect();
    let published = report["clock_published"].as_u64().unwrap_or(0);
    assert!(
        heard.len() >= 20,
        "probe heard {} /clock messages of {published} published: {}",
        heard.len(),
        String::from_utf8_lossy(&echoed.stderr)
    );
    let clocks: Vec<u64> = heard.iter().map(|h| h.1).collect();
    // The bag's time, not the wall's: within the recorded log times, never going back.
    assert!(
        clocks.iter().all(|&c| (first..=last).contains(&c)),
        "clock outside the bag's [{first}, {last}] ns: {clocks:?}"
    );
    assert!(
        clocks.windows(2).all(|w| w[0] <= w[1]),
        "clock went back: {clocks:?}"
    );
    // The whole bag is covered: from its first log time to its last (2 ticks of slack:
    // at 40 Hz and rate 2 a tick is 50 ms of bag time).
    let (c0, c1) = (clocks[0], clocks[clocks.len() - 1]);
    assert!(
        c0 - first <= 100_000_000 && last - c1 <= 100_000_000,
        "clock heard from {:.3} s to {:.3} s of a {span_s:.3} s bag",
        (c0 - first) as f64 * 1e-9,
        (c1 - first) as f64 * 1e-9
    );
    // Loose wall checks: the clock runs at twice the wall rate (least squares over all
    // samples) and steps by rate / 40 Hz = 50 ms of bag time (median).
    let n = heard.len() as f64;
    let (mt, mc) = heard.iter().fold((0.0, 0.0), |(a, b), &(t, c)| {
        (a + t / n, b + (c - first) as f64 * 1e-9 / n)
    });
    let (sxy, sxx) = heard.iter().fold((0.0, 0.0), |(a, b), &(t, c)| {
        let (dt, dc) = (t - mt, (c - first) as f64 * 1e-9 - mc);
        (a + dt * dc, b + dt * dt)
    });
    let slope = sxy / sxx;
    let mut steps: Vec<u64> = clocks.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_unstable();
    let median_step_s = steps[steps.len() / 2] as f64 * 1e-9;
    eprintln!(
        "play --rate 2 --clock: {} of {published} /clock heard, bag time {:.3}..{:.3} s of \
         {span_s:.3} s, {slope:.3} bag s per wall s, median step {:.1} ms",
        heard.len(),
        (c0 - first) as f64 * 1e-9,
        (c1 - first) as f64 * 1e-9,
        median_step_s * 1e3
    );
    assert!(
        (1.7..=2.3).contains(&slope),
        "clock ran at {slope:.3}× the wall clock at rate 2"
    );
    assert!(
        (0.040..=0.060).contains(&median_step_s),
        "median /clock step {:.1} ms of bag time (40 Hz at rate 2: 50 ms)",
        median_step_s * 1e3
    );
}

#[test]
fn launch_sim_with_record_writes_a_bag() {
    let scratch = Scratch::new("launch");
    let bag = scratch.0.join("bag");
    let ns = NetNs::new("rec-launch");
    let mut c = ns.command(binary("cpr-launch"));
    c.args(["sim", "--mode", "cpr", "--duration", "8", "--record"])
        .arg(&bag);
    let out = ChildGuard::spawn("cpr-launch", c)
        .wait_with_timeout(Duration::from_secs(45))
        .expect("cpr-launch ends");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "cpr-launch: {stdout}\n{stderr}");
    let (reader, topics) = read_bag(&bag);
    assert!(reader.damage().is_none());
    assert!(bag.join("metadata.yaml").exists(), "the bag was finished");
    let status = topics.get("/cpr/status").expect("/cpr/status recorded");
    let last: CprStatus = cpr_msgs::cdr::from_payload(&status.last().unwrap().data).unwrap();
    let js = topics.get(JOINT_STATES).expect("joint states recorded");
    let js_rate =
        js.len() as f64 / ((js.last().unwrap().log_time_ns - js[0].log_time_ns) as f64 * 1e-9);
    eprintln!(
        "cpr-launch --record: {} joint states ({js_rate:.0} /s), {} statuses (last: phase {}, {} compressions)",
        js.len(),
        status.len(),
        last.phase,
        last.compressions_done
    );
    assert!(js_rate > 300.0, "joint states recorded at {js_rate:.0} /s");
    assert!(
        status.len() > 40,
        "{} statuses in 8 s at 10 Hz",
        status.len()
    );
    // The recorder started first and stopped last: the stack's shutdown is in the bag.
    assert!(stdout.contains("recorder") || stderr.contains("recorder"));
}

/// The newest /cpr/status in `ns` by stamp among what arrives in 1.5 s (a late joiner of the
/// latched topic gets the writer's history first).
fn latest_status(ns: &NetNs) -> Option<serde_json::Value> {
    let mut c = ns.command(binary("cpr-probe"));
    c.args([
        "echo",
        "status",
        "cpr_msgs/msg/CprStatus",
        "--count",
        "100000",
        "--timeout",
        "1.5",
    ]);
    let out = ChildGuard::spawn("echo status", c).wait_with_timeout(Duration::from_secs(8))?;
    let stamp = |m: &serde_json::Value| {
        let s = &m["msg"]["header"]["stamp"];
        s["sec"].as_f64().unwrap_or(0.0) + s["nanosec"].as_f64().unwrap_or(0.0) * 1e-9
    };
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .max_by(|a, b| stamp(a).total_cmp(&stamp(b)))
        .map(|m| m["msg"].clone())
}

/// The pid of the `cpr-recorder` process writing to `bag` (its command line names the bag,
/// so only the recorder this test started matches).
fn recorder_pid(bag: &Path) -> Option<u32> {
    let wanted = format!("output:={}", bag.display());
    std::fs::read_dir("/proc")
        .ok()?
        .filter_map(Result::ok)
        .find_map(|e| {
            let pid: u32 = e.file_name().to_str()?.parse().ok()?;
            let cmdline = std::fs::read(e.path().join("cmdline")).ok()?;
            let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
            let is_recorder = args.first().is_some_and(|a| a.ends_with(b"cpr-recorder"));
            (is_recorder && args.contains(&wanted.as_bytes())).then_some(pid)
        })
}

#[test]
fn a_recorder_killed_under_cpr_launch_is_restarted_and_cpr_goes_on() {
    // The README's main command with a bag; SIGKILL of the recorder during compressions.
    let scratch = Scratch::new("launch-kill");
    let bag = scratch.0.join("bag");
    let ns = NetNs::new("rec-launch-kill");
    let mut c = ns.command(binary("cpr-launch"));
    c.args(["sim", "--mode", "cpr", "--duration", "32", "--record"])
        .arg(&bag);
    let launcher = ChildGuard::spawn("cpr-launch", c);
    let deadline = Instant::now() + Duration::from_secs(40);
    let before = loop {
        let s = latest_status(&ns);
        if let Some(s) = s
            .filter(|s| s["phase"] == "ACTIVE" && s["compressions_done"].as_u64().unwrap_or(0) >= 6)
        {
            break s;
        }
        assert!(
            Instant::now() < deadline,
            "no compressions under cpr-launch"
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    let pid = recorder_pid(&bag).expect("the launcher's recorder");
    let killed_at_ns = now_ns();
    let status = Command::new("kill").args(["-9", &pid.to_string()]).status();
    assert!(status.is_ok_and(|s| s.success()), "kill -9 {pid}");
    // CPR goes on at the same rate and depth (the trajectory's measured values).
    std::thread::sleep(Duration::from_secs(8));
    let after = latest_status(&ns).expect("status after the kill");
    let done = |s: &serde_json::Value| s["compressions_done"].as_u64().unwrap_or(0);
    let f = |s: &serde_json::Value, k: &str| s[k].as_f64().unwrap_or(f64::NAN);
    eprintln!(
        "recorder killed: before {} compressions at {:.2} /min, {:.2} mm; 8 s later {} at {:.2} /min, {:.2} mm",
        done(&before),
        f(&before, "rate_per_min"),
        f(&before, "depth_m") * 1e3,
        done(&after),
        f(&after, "rate_per_min"),
        f(&after, "depth_m") * 1e3
    );
    assert_eq!(after["phase"], "ACTIVE", "{after}");
    assert!(done(&after) >= done(&before) + 12, "{before} → {after}");
    assert!((f(&after, "rate_per_min") - 102.0).abs() <= 1.0, "{after}");
    assert!((f(&after, "depth_m") - 0.053).abs() <= 1e-3, "{after}");
    let restarted = recorder_pid(&bag).expect("a recorder runs again");
    assert_ne!(restarted, pid, "a new recorder process");
    let out = launcher
        .wait_with_timeout(Duration::from_secs(60))
        .expect("cpr-launch ends at --duration");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "cpr-launch after a recorder death: {stdout}"
    );
    assert!(
        stdout.contains("recorder died") && stdout.contains("recorder restarted"),
        "{stdout}"
    );
    assert!(
        stdout.contains("WARN recorder restarted x1"),
        "the status line shows it: {stdout}"
    );

    // One bag: the dead recorder's file (recovered) and the new one's.
    let (reader, topics) = read_bag(&bag);
    assert!(reader.damage().is_none(), "{:?}", reader.damage());
    assert!(reader.files().len() >= 2, "{:?}", reader.files());
    let js = &topics[JOINT_STATES];
    let last_before = js
        .iter()
        .map(|m| m.log_time_ns)
        .filter(|t| *t <= killed_at_ns)
        .max()
        .expect("joint states before the kill");
    let first_after = js
        .iter()
        .map(|m| m.log_time_ns)
        .filter(|t| *t > killed_at_ns)
        .min()
        .expect("joint states after the restart");
    let lost = (killed_at_ns - last_before) as f64 * 1e-9;
    let gap = (first_after - killed_at_ns) as f64 * 1e-9;
    eprintln!("recorder kill: the bag lost the last {lost:.3} s before the kill; recording resumed {gap:.3} s after it");
    // The recorder flushes its chunk every second (flush_period_s): about that is lost. Its
    // writer runs on the normal scheduler beside the SCHED_FIFO loop, so on a loaded host a
    // flush comes late by a fraction of a period (1.34 s lost seen in CI at load 5): the same
    // bound as `a_killed_recorder_loses_at_most_the_last_second`.
    assert!(
        lost < 1.6,
        "lost {lost:.3} s before the kill (flush every 1 s)"
    );
    assert!(
        gap < 10.0,
        "recording resumed only {gap:.1} s after the kill"
    );
    // The launcher's WARN about the restart is in the bag (recorded by the new recorder).
    let warned = topics["/diagnostics"].iter().any(|m| {
        let a: cpr_msgs::diagnostic_msgs::DiagnosticArray =
            cpr_msgs::cdr::from_payload(&m.data).unwrap();
        a.status
            .iter()
            .any(|s| s.name == "cpr_launch: recorder" && s.level == 1)
    });
    assert!(
        warned,
        "no WARN from cpr_launch about the recorder on /diagnostics"
    );
    // A decoder the project did not write reads the whole bag, summaries included.
    let _ = mcap_read(&bag, &[]);
}
