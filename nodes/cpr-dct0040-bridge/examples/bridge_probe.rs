//! A small test node for the bridge: publishes effort commands and e-stops on a schedule,
//! calls `~/enable`, and prints what it receives (joint states, /diagnostics) as JSON lines.
//! The bridge ↔ simulator tests use it; it is also handy by hand:
//!
//! `bridge_probe --duration 3 --effort 0.2,0.2,0.2 --print-states`
//!
//! Options (times in s from the probe's start):
//! `--duration S` · `--effort A,B,C` (published at `--effort-rate HZ`, default 1000, from
//! `--effort-start S` to `--effort-stop S`) · `--bad-effort-at S` (publishes `[NaN, 0, 0]`, and 50 ms
//! later a 2-element array) · `--estop-at S` · `--estop-release-at S` · `--enable-at S[,S...]` ·
//! `--disable-at S` · `--out FILE` (instead of stdout) · `--print-states` (one line per joint state) · `--bridge NAME`
//! (default /cpr/cpr_dct0040_bridge).
//!
//! Lines: `{"kind":"js",...}`, `{"kind":"diag",...}`, `{"kind":"event",...}` and a final
//! `{"kind":"summary",...}` with the joint-state rate over the last 2 s.

use cpr_msgs::diagnostic_msgs::DiagnosticArray;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::{Bool, Float64MultiArray};
use cpr_msgs::std_srvs::{SetBool, SetBoolRequest};
use cpr_params::UndeclaredPolicy;
use cpr_ros::{exit_bad_input, time, NodeSpec, RosNode, TopicRole, Wire};
use futures::StreamExt;
use serde_json::json;
use std::cell::RefCell;
use std::io::Write;
use std::time::{Duration, Instant};

#[derive(Default)]
struct Options {
    duration: f64,
    effort: Option<[f64; 3]>,
    effort_rate: f64,
    effort_start: f64,
    effort_stop: f64,
    bad_effort_at: Option<f64>,
    estop_at: Option<f64>,
    estop_release_at: Option<f64>,
    enable_at: Vec<f64>,
    disable_at: Option<f64>,
    print_states: bool,
    bridge: String,
    out: Option<String>,
}

fn parse_options() -> Result<Options, String> {
    let mut o = Options {
        duration: 3.0,
        effort_rate: 1000.0,
        effort_stop: f64::INFINITY,
        bridge: "/cpr/cpr_dct0040_bridge".into(),
        ..Options::default()
    };
    let mut args = std::env::args().skip(1).take_while(|a| a != "--ros-args");
    while let Some(flag) = args.next() {
        if flag == "--print-states" {
            o.print_states = true;
            continue;
        }
        let value = args
            .next()
            .ok_or_else(|| format!("{flag}: missing value"))?;
        let num = |v: &str| {
            v.parse::<f64>()
                .map_err(|_| format!("{flag} {v}: not a number"))
        };
        match flag.as_str() {
            "--duration" => o.duration = num(&value)?,
            "--effort" => {
                let parts: Vec<f64> = value.split(',').map(num).collect::<Result<_, _>>()?;
                o.effort = Some(
                    parts
                        .try_into()
                        .map_err(|_| format!("--effort {value}: need 3 torques"))?,
                );
            }
            "--effort-rate" => o.effort_rate = num(&value)?,
            "--effort-start" => o.effort_start = num(&value)?,
            "--effort-stop" => o.effort_stop = num(&value)?,
            "--bad-effort-at" => o.bad_effort_at = Some(num(&value)?),
            "--estop-at" => o.estop_at = Some(num(&value)?),
            "--estop-release-at" => o.estop_release_at = Some(num(&value)?),
            "--enable-at" => o.enable_at = value.split(',').map(num).collect::<Result<_, _>>()?,
            "--disable-at" => o.disable_at = Some(num(&value)?),
            "--bridge" => o.bridge = value,
            "--out" => o.out = Some(value),
            other => return Err(format!("{other}: unknown option")),
        }
    }
    Ok(o)
}

fn wall_now() -> f64 {
    time::seconds(&time::now())
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let options = parse_options().unwrap_or_else(|e| exit_bad_input("bridge_probe", e));
    let spec = NodeSpec {
        default_name: "bridge_probe",
        default_namespace: "/cpr",
        parameters: vec![],
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    };
    let mut node = RosNode::start(spec).unwrap_or_else(|e| exit_bad_input("bridge_probe", e));
    if let Err(e) = run(&mut node, options).await {
        eprintln!("bridge_probe: {e}");
        node.shutdown();
        std::process::exit(1);
    }
    node.shutdown();
}

async fn run(node: &mut RosNode, o: Options) -> Result<(), cpr_ros::StartupError> {
    let sink: Box<dyn Write> = match &o.out {
        Some(path) => match std::fs::File::create(path) {
            Ok(f) => Box::new(std::io::BufWriter::new(f)),
            Err(e) => exit_bad_input("bridge_probe", format!("--out {path}: {e}")),
        },
        None => Box::new(std::io::stdout()),
    };
    let sink = RefCell::new(sink);
    let emit = |v: serde_json::Value| {
        let _ = writeln!(sink.borrow_mut(), "{v}");
    };
    let states = node.subscription::<JointState>("joint_states", TopicRole::Sensor)?;
    let diags = node.subscription::<DiagnosticArray>("/diagnostics", TopicRole::Event)?;
    let efforts = node.publisher::<Float64MultiArray>("effort_command", TopicRole::Command)?;
    let estop = node.publisher::<Bool>("estop", TopicRole::Latched)?;
    let enable = node.client::<SetBool>(&format!("{}/enable", o.bridge))?;
    let state_stream = states.async_stream();
    tokio::pin!(state_stream);
    let diag_stream = diags.async_stream();
    tokio::pin!(diag_stream);
    let start = Instant::now();
    let t = || start.elapsed().as_secs_f64();
    let mut effort_tick =
        tokio::time::interval(Duration::from_secs_f64(1.0 / o.effort_rate.max(1.0)));
    effort_tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut schedule_tick = tokio::time::interval(Duration::from_millis(1));
    let end = tokio::time::sleep(Duration::from_secs_f64(o.duration));
    tokio::pin!(end);
    let mut stamps: Vec<f64> = Vec::new();
    let mut received: Vec<f64> = Vec::new();
    let mut bad_sent = 0u8;
    let mut estop_sent = false;
    let mut release_sent = false;
    let mut enable_sent = vec![false; o.enable_at.len()];
    let mut disable_sent = false;
    loop {
        tokio::select! {
            Some(Ok((js, _))) = state_stream.next() => {
                let now = t();
                received.push(now);
                stamps.push(time::seconds(&js.header.stamp));
                if o.print_states {
                    emit(json!({"kind": "js", "t": now, "wall": wall_now(),
                        "stamp": time::seconds(&js.header.stamp), "frame_id": js.header.frame_id,
                        "name": js.name, "position": js.position, "velocity": js.velocity, "effort": js.effort}));
                }
            }
            Some(Ok((d, _))) = diag_stream.next() => {
                for s in d.status {
                    let values: serde_json::Map<String, serde_json::Value> = s.values.iter()
                        .map(|kv| (kv.key.clone(), json!(kv.value))).collect();
                    emit(json!({"kind": "diag", "t": t(), "wall": wall_now(), "name": s.name,
                        "level": s.level, "message": s.message, "values": values}));
                }
            }
            _ = effort_tick.tick() => {
                let now = t();
                if let Some(e) = o.effort {
                    if now >= o.effort_start && now < o.effort_stop {
                        let _ = efforts.publish(Float64MultiArray::from_data(e.to_vec()));
                    }
                }
            }
            _ = schedule_tick.tick() => {
                let now = t();
                if let Some(at) = o.bad_effort_at {
                    // Two bad commands 50 ms apart (keep-last-1 QoS: one at a time).
                    if now >= at && bad_sent == 0 {
                        bad_sent = 1;
                        let _ = efforts.publish(Float64MultiArray::from_data(vec![f64::NAN, 0.0, 0.0]));
                        emit(json!({"kind": "event", "t": now, "wall": wall_now(), "what": "bad effort"}));
                    }
                    if now >= at + 0.05 && bad_sent == 1 {
                        bad_sent = 2;
                        let _ = efforts.publish(Float64MultiArray::from_data(vec![0.1, 0.1]));
                        emit(json!({"kind": "event", "t": now, "wall": wall_now(), "what": "bad effort"}));
                    }
                }
                if let Some(at) = o.estop_at {
                    if now >= at && !estop_sent {
                        estop_sent = true;
                        let wall = wall_now();
                        let _ = estop.publish(Bool { data: true });
                        emit(json!({"kind": "event", "t": now, "wall": wall, "what": "estop true"}));
                    }
                }
                if let Some(at) = o.estop_release_at {
                    if now >= at && !release_sent {
                        release_sent = true;
                        let _ = estop.publish(Bool { data: false });
                        emit(json!({"kind": "event", "t": now, "wall": wall_now(), "what": "estop false"}));
                    }
                }
                let mut calls: Vec<bool> = Vec::new();
                for (at, sent) in o.enable_at.iter().zip(enable_sent.iter_mut()) {
                    if now >= *at && !*sent {
                        *sent = true;
                        calls.push(true);
                    }
                }
                if let Some(at) = o.disable_at {
                    if now >= at && !disable_sent {
                        disable_sent = true;
                        calls.push(false);
                    }
                }
                for want in calls {
                    let result = tokio::time::timeout(Duration::from_secs(3),
                        enable.async_call_service(Wire(SetBoolRequest { data: want }))).await;
                    let (success, message) = match result {
                        Ok(Ok(Wire(r))) => (r.success, r.message),
                        Ok(Err(e)) => (false, format!("call failed: {e:?}")),
                        Err(_) => (false, "no response within 3 s".to_string()),
                    };
                    emit(json!({"kind": "event", "t": t(), "wall": wall_now(),
                        "what": if want { "enable" } else { "disable" }, "success": success, "message": message}));
                }
            }
            _ = &mut end => break,
        }
    }
    let total = t();
    let window_start = (total - 2.0).max(0.0);
    let in_window = received.iter().filter(|r| **r >= window_start).count();
    let window = total - window_start;
    let mut gaps: Vec<f64> = stamps.windows(2).map(|w| w[1] - w[0]).collect();
    gaps.sort_by(f64::total_cmp);
    let max_gap = gaps.last().copied().unwrap_or(0.0);
    emit(json!({"kind": "summary", "js_count": received.len(),
        "rate_hz_last2s": if window > 0.0 { in_window as f64 / window } else { 0.0 },
        "max_stamp_gap_s": max_gap}));
    let _ = sink.borrow_mut().flush();
    Ok(())
}
