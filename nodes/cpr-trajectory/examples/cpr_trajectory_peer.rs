//! Test peer of `cpr-trajectory` (used by tests/trajectory_node.rs): it plays the rest of the
//! robot — the platform follows every /cpr/task_setpoint exactly and is reported back on
//! /cpr/platform_position, a chest below `--chest-z` pushes back on /cpr/controller_state —
//! and runs a script of service calls and checks, printing one JSON line per step.
//!
//! `cpr_trajectory_peer [--initial X,Y,Z] [--chest-z Z] [--chest-stiffness N_PER_M] STEP...`
//! with steps `call:SERVICE`, `mode:MODE` (set_mode), `estop:true|false`, `sleep:S`,
//! `wait-phase:PHASE:TIMEOUT_S`, `collect:S` (setpoint statistics over S seconds),
//! `status` (the last /cpr/status), `target:X,Y,Z` (/cpr/teleop/target) and
//! `jog:VX,VY,VZ:S` (/cpr/teleop/cmd_vel at 50 Hz for S seconds, then silence) and
//! `param:NAME:VALUE` (runs `PROBE param-set /cpr/cpr_trajectory NAME VALUE`, with the
//! parameter client given by `--probe PROBE`, e.g. the tests' `cpr-probe`).

use cpr_msgs::cpr::{SetMode, SetModeRequest};
use cpr_msgs::geometry_msgs::{Point, PointStamped, Twist, Vector3};
use cpr_msgs::std_msgs::{Bool, Header};
use cpr_msgs::std_srvs::{Trigger, TriggerRequest};
use cpr_msgs::{ControllerState, CprStatus, TaskSetpoint};
use cpr_params::UndeclaredPolicy;
use cpr_ros::node::ServiceClient;
use cpr_ros::{time, NodeSpec, RosNode, TopicRole, Wire};
use ros2_client::{Publisher, Subscription};
use serde_json::json;
use std::collections::BTreeMap;
use std::future::Future;
use std::time::{Duration, Instant};

struct Sim {
    setpoints: Subscription<TaskSetpoint>,
    status: Subscription<CprStatus>,
    position: Publisher<PointStamped>,
    controller: Publisher<ControllerState>,
    platform: [f64; 3],
    chest_z: f64,
    stiffness: f64,
    last_status: Option<CprStatus>,
    collecting: Option<Vec<(TaskSetpoint, f64)>>,
    setpoints_seen: u64,
}

impl Sim {
    fn step(&mut self) {
        while let Ok(Some((sp, _))) = self.setpoints.take() {
            self.platform = [sp.position.x, sp.position.y, sp.position.z];
            self.setpoints_seen += 1;
            if let Some(c) = &mut self.collecting {
                let ahead = time::seconds(&sp.header.stamp) - time::seconds(&time::now());
                c.push((sp, ahead));
            }
        }
        while let Ok(Some((st, _))) = self.status.take() {
            self.last_status = Some(st);
        }
        let header = Header {
            stamp: time::now(),
            frame_id: "cpr_base".into(),
        };
        let [x, y, z] = self.platform;
        let _ = self.position.publish(PointStamped {
            header: header.clone(),
            point: Point::new(x, y, z),
        });
        let force = if z < self.chest_z {
            self.stiffness * (self.chest_z - z)
        } else {
            0.0
        };
        let _ = self.controller.publish(ControllerState {
            header,
            external_force: Vector3::new(0.0, 0.0, force),
            ..ControllerState::default()
        });
    }

    async fn pump_for(&mut self, seconds: f64) {
        let end = Instant::now() + Duration::from_secs_f64(seconds);
        let mut tick = tokio::time::interval(Duration::from_millis(1));
        while Instant::now() < end {
            tick.tick().await;
            self.step();
        }
    }

    /// Runs `fut` while the platform keeps following the setpoints.
    async fn pumping<F: Future>(&mut self, fut: F) -> F::Output {
        tokio::pin!(fut);
        let mut tick = tokio::time::interval(Duration::from_millis(1));
        loop {
            tokio::select! {
                out = &mut fut => return out,
                _ = tick.tick() => self.step(),
            }
        }
    }
}

fn status_json(s: &Option<CprStatus>) -> serde_json::Value {
    match s {
        None => serde_json::Value::Null,
        Some(s) => json!({
            "mode": s.mode, "phase": s.phase, "compressions_done": s.compressions_done,
            "rate_per_min": s.rate_per_min, "depth_m": s.depth_m,
            "set_rate_per_min": s.set_rate_per_min, "set_depth_m": s.set_depth_m,
            "next_pause_in_s": s.next_pause_in_s,
            "compressions_until_pause": s.compressions_until_pause, "estop": s.estop,
        }),
    }
}

fn parse_xyz(text: &str) -> [f64; 3] {
    let v: Vec<f64> = text
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    [
        v.first().copied().unwrap_or(0.0),
        v.get(1).copied().unwrap_or(0.0),
        v.get(2).copied().unwrap_or(-0.1245),
    ]
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut initial = [0.0, 0.0, -0.1245];
    let mut chest_z = f64::NEG_INFINITY;
    let mut stiffness = 5490.0;
    let mut probe = String::from("cpr-probe");
    let mut steps = Vec::new();
    let mut i = 1;
    while i < args.len() {
        match args[i].as_str() {
            "--initial" => {
                i += 1;
                initial = parse_xyz(&args[i]);
            }
            "--chest-z" => {
                i += 1;
                chest_z = args[i].parse().unwrap_or(f64::NEG_INFINITY);
            }
            "--chest-stiffness" => {
                i += 1;
                stiffness = args[i].parse().unwrap_or(5490.0);
            }
            "--probe" => {
                i += 1;
                probe = args[i].clone();
            }
            other => steps.push(other.to_string()),
        }
        i += 1;
    }
    let spec = NodeSpec {
        default_name: "cpr_trajectory_peer",
        default_namespace: "/cpr",
        parameters: vec![],
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    };
    let argv = vec![args[0].clone()];
    let env = cpr_ros::DdsEnvironment::from_process().expect("environment");
    let mut node = RosNode::start_with(spec, &argv, env).expect("peer node");
    let mut sim = Sim {
        setpoints: node
            .subscription::<TaskSetpoint>("task_setpoint", TopicRole::Stream)
            .expect("sub"),
        status: node
            .subscription::<CprStatus>("status", TopicRole::Latched)
            .expect("sub"),
        position: node
            .publisher::<PointStamped>("platform_position", TopicRole::Stream)
            .expect("pub"),
        controller: node
            .publisher::<ControllerState>("controller_state", TopicRole::Stream)
            .expect("pub"),
        platform: initial,
        chest_z,
        stiffness,
        last_status: None,
        collecting: None,
        setpoints_seen: 0,
    };
    let estop = node
        .publisher::<Bool>("estop", TopicRole::Latched)
        .expect("pub");
    let teleop_target = node
        .publisher::<PointStamped>("teleop/target", TopicRole::Event)
        .expect("pub");
    let teleop_velocity = node
        .publisher::<Twist>("teleop/cmd_vel", TopicRole::Stream)
        .expect("pub");
    let mut triggers: BTreeMap<String, ServiceClient<Trigger>> = BTreeMap::new();
    for name in [
        "adjust",
        "lock_start",
        "start",
        "pause",
        "resume",
        "stop",
        "reset",
    ] {
        triggers.insert(name.into(), node.client::<Trigger>(name).expect("client"));
    }
    let set_mode = node.client::<SetMode>("set_mode").expect("client");
    // Wait for the node: its status arrives (latched) and the services are matched.
    let started = Instant::now();
    while sim.last_status.is_none() && started.elapsed() < Duration::from_secs(20) {
        sim.pump_for(0.05).await;
    }
    for client in triggers.values() {
        let ready = client.wait_for_service(node.inner());
        let _ = tokio::time::timeout(Duration::from_secs(10), sim.pumping(ready)).await;
    }
    {
        let ready = set_mode.wait_for_service(node.inner());
        let _ = tokio::time::timeout(Duration::from_secs(10), sim.pumping(ready)).await;
    }
    println!(
        "{}",
        json!({"step": "ready", "status": status_json(&sim.last_status)})
    );

    for step in steps {
        let (kind, arg) = step.split_once(':').unwrap_or((step.as_str(), ""));
        let out = match kind {
            "call" => {
                let Some(client) = triggers.get(arg) else {
                    println!("{}", json!({"step": step, "error": "unknown service"}));
                    continue;
                };
                let call = client.async_call_service(Wire(TriggerRequest::default()));
                match tokio::time::timeout(Duration::from_secs(10), sim.pumping(call)).await {
                    Ok(Ok(Wire(r))) => {
                        json!({"step": step, "success": r.success, "message": r.message})
                    }
                    Ok(Err(e)) => json!({"step": step, "error": format!("{e:?}")}),
                    Err(_) => json!({"step": step, "error": "timeout"}),
                }
            }
            "mode" => {
                let call = set_mode.async_call_service(Wire(SetModeRequest { mode: arg.into() }));
                match tokio::time::timeout(Duration::from_secs(10), sim.pumping(call)).await {
                    Ok(Ok(Wire(r))) => {
                        json!({"step": step, "success": r.success, "message": r.message})
                    }
                    Ok(Err(e)) => json!({"step": step, "error": format!("{e:?}")}),
                    Err(_) => json!({"step": step, "error": "timeout"}),
                }
            }
            "estop" => {
                let _ = estop.publish(Bool {
                    data: arg == "true",
                });
                sim.pump_for(0.1).await;
                json!({"step": step})
            }
            "sleep" => {
                sim.pump_for(arg.parse().unwrap_or(0.0)).await;
                json!({"step": step, "status": status_json(&sim.last_status)})
            }
            "wait-phase" => {
                let (phase, timeout) = arg.rsplit_once(':').unwrap_or((arg, "10"));
                let deadline =
                    Instant::now() + Duration::from_secs_f64(timeout.parse().unwrap_or(10.0));
                let mut ok = false;
                while Instant::now() < deadline {
                    if sim.last_status.as_ref().is_some_and(|s| s.phase == phase) {
                        ok = true;
                        break;
                    }
                    sim.pump_for(0.01).await;
                }
                json!({"step": step, "ok": ok, "status": status_json(&sim.last_status)})
            }
            "collect" => {
                sim.collecting = Some(Vec::new());
                sim.pump_for(arg.parse().unwrap_or(1.0)).await;
                let samples = sim.collecting.take().unwrap_or_default();
                let zs: Vec<f64> = samples.iter().map(|(s, _)| s.position.z).collect();
                let seq_ok = samples
                    .windows(2)
                    .all(|w| w[1].0.seq == w[0].0.seq.wrapping_add(1));
                let seq_increasing = samples.windows(2).all(|w| w[1].0.seq > w[0].0.seq);
                let mut phases: Vec<String> =
                    samples.iter().map(|(s, _)| s.phase.clone()).collect();
                phases.dedup();
                let ahead: Vec<f64> = samples.iter().map(|(_, a)| *a).collect();
                let mean_ahead = ahead.iter().sum::<f64>() / ahead.len().max(1) as f64;
                let max_speed = samples
                    .iter()
                    .map(|(s, _)| {
                        (s.velocity.x.powi(2) + s.velocity.y.powi(2) + s.velocity.z.powi(2)).sqrt()
                    })
                    .fold(0.0, f64::max);
                let last = samples
                    .last()
                    .map(|(s, _)| json!([s.position.x, s.position.y, s.position.z]));
                json!({
                    "step": step, "count": samples.len(),
                    "min_z": zs.iter().copied().fold(f64::INFINITY, f64::min),
                    "max_z": zs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    "seq_consecutive": seq_ok, "seq_increasing": seq_increasing,
                    "phases": phases, "mean_lookahead_s": mean_ahead, "max_speed": max_speed,
                    "frame": samples.first().map(|(s, _)| s.header.frame_id.clone()),
                    "last_position": last,
                    "status": status_json(&sim.last_status),
                })
            }
            "status" => json!({"step": step, "status": status_json(&sim.last_status)}),
            "param" => {
                let (name, value) = arg.split_once(':').unwrap_or((arg, ""));
                let child = std::process::Command::new(&probe)
                    .args(["param-set", "/cpr/cpr_trajectory", name, value])
                    .stdout(std::process::Stdio::piped())
                    .stderr(std::process::Stdio::piped())
                    .spawn();
                match child {
                    Err(e) => json!({"step": step, "error": format!("{probe}: {e}")}),
                    Ok(mut child) => {
                        let deadline = Instant::now() + Duration::from_secs(15);
                        let mut code = None;
                        while Instant::now() < deadline {
                            if let Ok(Some(status)) = child.try_wait() {
                                code = status.code();
                                break;
                            }
                            sim.pump_for(0.01).await;
                        }
                        if code.is_none() {
                            let _ = child.kill();
                        }
                        let out = child.wait_with_output().ok();
                        let text = |b: &[u8]| String::from_utf8_lossy(b).trim().to_string();
                        json!({
                            "step": step, "exit": code,
                            "stdout": out.as_ref().map(|o| text(&o.stdout)),
                            "stderr": out.as_ref().map(|o| text(&o.stderr)),
                        })
                    }
                }
            }
            "target" => {
                let [x, y, z] = parse_xyz(arg);
                let _ = teleop_target.publish(PointStamped {
                    header: Header {
                        stamp: time::now(),
                        frame_id: "cpr_base".into(),
                    },
                    point: Point::new(x, y, z),
                });
                sim.pump_for(0.05).await;
                json!({"step": step})
            }
            "jog" => {
                let (v, seconds) = arg.rsplit_once(':').unwrap_or((arg, "1"));
                let [x, y, z] = parse_xyz(v);
                let end = Instant::now() + Duration::from_secs_f64(seconds.parse().unwrap_or(1.0));
                while Instant::now() < end {
                    let _ = teleop_velocity.publish(Twist {
                        linear: Vector3::new(x, y, z),
                        angular: Vector3::new(0.0, 0.0, 0.0),
                    });
                    sim.pump_for(0.02).await;
                }
                json!({"step": step})
            }
            _ => json!({"step": step, "error": "unknown step"}),
        };
        println!("{out}");
    }
    println!(
        "{}",
        json!({"step": "done", "setpoints_seen": sim.setpoints_seen})
    );
    node.shutdown();
}
