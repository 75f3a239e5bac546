//! Write and read N joint-state messages (default 1 000 000, a 1 kHz stream) and print the
//! rates: `cargo run --release -p rosbag2-mcap --example throughput [N] [DIR]`.

use std::time::Instant;

use cpr_msgs::builtin_interfaces::Time;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::Header;
use cpr_msgs::RosMessage;
use rosbag2_mcap::{
    bag_info, offered_qos_yaml, BagReader, BagWriter, QosProfile, TopicInfo, WriterOptions,
};

fn main() {
    let mut args = std::env::args().skip(1);
    let n: u64 = match args.next().map(|s| s.parse()) {
        None => 1_000_000,
        Some(Ok(n)) => n,
        Some(Err(_)) => {
            eprintln!("throughput: N must be a message count");
            std::process::exit(2);
        }
    };
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = args
        .next()
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| tmp.path().join("throughput"));
    let topic = TopicInfo {
        name: "/cpr/joint_states".into(),
        type_name: JointState::ROS_NAME.into(),
        definition: JointState::definition(),
        offered_qos_profiles: offered_qos_yaml(&[QosProfile {
            reliable: true,
            transient_local: false,
            keep_last: Some(10),
        }]),
        type_description_hash: JointState::type_hash(),
    };
    let t0: u64 = 1_767_225_600_000_000_000;
    let mut msg = JointState {
        header: Header {
            stamp: Time::default(),
            frame_id: "base_link".into(),
        },
        name: vec!["q1".into(), "q2".into(), "q3".into()],
        position: vec![0.0; 3],
        velocity: vec![0.0; 3],
        effort: vec![0.0; 3],
    };
    // Payloads are serialized before timing so the numbers are the bag's own cost.
    let payloads: Vec<Vec<u8>> = (0..1000u64)
        .map(|i| {
            // A 2 Hz stroke sampled at 1 kHz.
            let phase = std::f64::consts::TAU * 2.0 * i as f64 * 1e-3;
            for k in 0..3 {
                msg.position[k] = 0.02 * (phase + k as f64).sin();
                msg.velocity[k] = 0.25 * (phase + k as f64).cos();
                msg.effort[k] = 100.0 * (phase / 2.0).sin() + k as f64;
            }
            cpr_msgs::cdr::to_payload(&msg).expect("cdr")
        })
        .collect();
    let payload_bytes: u64 = (0..n)
        .map(|i| payloads[(i % 1000) as usize].len() as u64)
        .sum();

    let start = Instant::now();
    let mut w = BagWriter::create(&dir, WriterOptions::default()).unwrap_or_else(|e| {
        eprintln!("throughput: {e}");
        std::process::exit(2);
    });
    let id = w.add_topic(&topic).expect("topic");
    for i in 0..n {
        let stamp = t0 + i * 1_000_000;
        w.write(
            id,
            i as u32,
            stamp + 100_000,
            stamp,
            &payloads[(i % 1000) as usize],
        )
        .expect("write");
        if i % 1000 == 999 {
            w.flush().expect("flush");
        }
    }
    let summary = w.finish().expect("finish");
    let wt = start.elapsed().as_secs_f64();

    let start = Instant::now();
    let mut r = BagReader::open(&dir).expect("open");
    let mut count = 0u64;
    let mut bytes = 0u64;
    for m in r.by_ref() {
        count += 1;
        bytes += m.data.len() as u64;
    }
    let rt = start.elapsed().as_secs_f64();
    assert!(r.damage().is_none(), "{:?}", r.damage());
    assert_eq!((count, bytes), (n, payload_bytes));

    let start = Instant::now();
    let info = bag_info(&dir).expect("info");
    let it = start.elapsed().as_secs_f64();
    assert_eq!(info.message_count, n);

    let mb = payload_bytes as f64 / 1e6;
    println!(
        "{n} messages, {mb:.1} MB of CDR, {:.1} MB on disk ({} file(s), ratio {:.2})",
        summary.bytes as f64 / 1e6,
        summary.files.len(),
        summary.bytes as f64 / payload_bytes as f64
    );
    println!(
        "write (flush every 1000): {wt:.3} s = {:.2} M msg/s, {:.0} MB/s",
        n as f64 / wt / 1e6,
        mb / wt
    );
    println!(
        "read: {rt:.3} s = {:.2} M msg/s, {:.0} MB/s",
        n as f64 / rt / 1e6,
        mb / rt
    );
    println!("bag_info (summary): {:.1} ms", it * 1e3);
    // The process's peak resident memory over the whole run (write and read), as the kernel
    // counts it.
    if let Some(peak) = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .map(str::to_owned)
        })
    {
        println!(
            "peak resident memory: {}",
            peak.trim_start_matches("VmHWM:").trim()
        );
    }
}
