//! Running the set: start in order and wait for each to be up, watch for deaths, stop in the
//! safe order, and show a one-line live status from /cpr/status and /cpr/controller_state.

use crate::launch_file::{LaunchFile, NodeEntry, Readiness};
use crate::lifecycle::{LifecycleManager, BEFORE_STOP, BRING_UP};
use crate::restart::RestartBackoff;
use cpr_msgs::{ControllerState, CprStatus};
use cpr_ros::{DdsEnvironment, Diagnostics, Level, NodeSpec, RosNode, Status, TopicRole};
use futures::StreamExt;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, IsTerminal, Write};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A line a node printed.
struct Line {
    node: String,
    text: String,
}

struct Running {
    entry: NodeEntry,
    /// `None` while a non-critical node is down, waiting for its restart.
    child: Option<Child>,
    started_at: Instant,
    restart_at: Option<Instant>,
    backoff: RestartBackoff,
}

/// What the launcher reports of one node on /diagnostics (`cpr_launch: <node>`) and in the
/// status line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodeHealth {
    pub critical: bool,
    pub restarts: u32,
    /// Why it last died, while it is down or since it was restarted.
    pub last_death: Option<String>,
    pub down: bool,
}

impl NodeHealth {
    /// The node's diagnostic status: OK while it runs as started, WARN once a non-critical
    /// node died (down or restarted: the bag has a gap, the robot does not care).
    pub fn status(&self, name: &str) -> Status {
        let (level, message) = match (&self.last_death, self.down) {
            (None, _) => (Level::Ok, "running".to_string()),
            (Some(why), true) => (
                Level::Warn,
                format!(
                    "died ({why}); not critical to the loop: restarting (restarts so far: {})",
                    self.restarts
                ),
            ),
            (Some(why), false) => (
                Level::Warn,
                format!(
                    "died ({why}) and was restarted ({} restarts); not critical to the loop",
                    self.restarts
                ),
            ),
        };
        Status::new(name, level, message)
            .value("critical", self.critical)
            .value("restarts", self.restarts)
            .value("running", !self.down)
    }
}

type Health = Arc<Mutex<BTreeMap<String, NodeHealth>>>;

/// What the status line shows.
#[derive(Default, Clone)]
struct Snapshot {
    status: Option<CprStatus>,
    controller: Option<ControllerState>,
}

/// Where an executable of the set is: next to this launcher (a cargo target dir or an
/// install prefix), else on PATH.
fn resolve_executable(name: &str) -> PathBuf {
    if name.contains('/') {
        return PathBuf::from(name);
    }
    if let Some(dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        let candidate = dir.join(name);
        if candidate.exists() {
            return candidate;
        }
    }
    PathBuf::from(name)
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) on our own child's pid.
    unsafe {
        libc::kill(child.id() as i32, sig);
    }
}

fn spawn(entry: &NodeEntry, lines: &mpsc::Sender<Line>) -> Result<Child, String> {
    let mut command = Command::new(resolve_executable(&entry.executable));
    command
        .args(&entry.args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    // If the launcher dies, its nodes get SIGINT and stop in their own safe way. A real-time
    // entry gets SCHED_FIFO before exec, so every thread the node starts inherits it; a
    // refusal is detected after the spawn (below) and only warned about.
    let priority = i32::from(entry.realtime_priority);
    // SAFETY: prctl and sched_setscheduler are async-signal-safe; called between fork and exec
    // on a valid sched_param.
    unsafe {
        command.pre_exec(move || {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGINT);
            if priority > 0 {
                let param = libc::sched_param {
                    sched_priority: priority,
                };
                libc::sched_setscheduler(0, libc::SCHED_FIFO, &param);
            }
            Ok(())
        });
    }
    let mut child = command
        .spawn()
        .map_err(|e| format!("cannot start {} ({}): {e}", entry.name, entry.executable))?;
    if priority > 0 {
        let pid = i32::try_from(child.id()).unwrap_or(0);
        // SAFETY: sched_getscheduler only reads the policy of the given process.
        let policy = unsafe { libc::sched_getscheduler(pid) };
        if policy != libc::SCHED_FIFO {
            let _ = lines.send(Line {
                node: "cpr-launch".into(),
                text: format!(
                    "warning: {}: SCHED_FIFO {priority} refused (needs root or CAP_SYS_NICE); it runs with the normal scheduler",
                    entry.name
                ),
            });
        }
    }
    for (stream, is_err) in [
        (
            child
                .stdout
                .take()
                .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
            false,
        ),
        (
            child
                .stderr
                .take()
                .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
            true,
        ),
    ] {
        let Some(stream) = stream else { continue };
        let name = entry.name.clone();
        let sender = lines.clone();
        std::thread::spawn(move || {
            for text in BufReader::new(stream).lines().map_while(Result::ok) {
                let _ = is_err;
                if sender
                    .send(Line {
                        node: name.clone(),
                        text,
                    })
                    .is_err()
                {
                    break;
                }
            }
        });
    }
    Ok(child)
}

/// Prints a node's line with its name, keeping the live status line at the bottom.
struct Console {
    tty: bool,
    status_shown: bool,
}

impl Console {
    fn line(&mut self, text: &str) {
        let mut out = std::io::stdout().lock();
        if self.tty && self.status_shown {
            let _ = write!(out, "\r\x1b[K");
            self.status_shown = false;
        }
        let _ = writeln!(out, "{text}");
    }

    fn status(&mut self, text: &str) {
        let mut out = std::io::stdout().lock();
        if self.tty {
            let _ = write!(out, "\r\x1b[K{text}");
            self.status_shown = true;
        } else {
            let _ = writeln!(out, "{text}");
        }
        let _ = out.flush();
    }
}

fn status_text(
    snapshot: &Snapshot,
    nut_travel_per_radian: f64,
    health: &BTreeMap<String, NodeHealth>,
) -> String {
    let mut parts = Vec::new();
    match &snapshot.status {
        Some(s) => {
            parts.push(format!("mode {}", s.mode));
            parts.push(format!("phase {}", s.phase));
            parts.push(format!("compressions {}", s.compressions_done));
            parts.push(format!("rate {:.1}/min", s.rate_per_min));
            parts.push(format!("depth {:.1} mm", s.depth_m * 1e3));
            if s.estop {
                parts.push("E-STOP".into());
            }
        }
        None => parts.push("waiting for /cpr/status".into()),
    }
    if let Some(c) = &snapshot.controller {
        let worst = c.position_error.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        parts.push(format!(
            "tracking {:.3} mm",
            worst * nut_travel_per_radian * 1e3
        ));
        parts.push(format!("force {:.0} N", c.external_force.z));
        if c.fault {
            parts.push(format!("FAULT {}", c.fault_reason));
        }
    }
    for (name, h) in health {
        match (&h.last_death, h.down) {
            (Some(_), true) => parts.push(format!("WARN {name} down, restarting")),
            (Some(_), false) => parts.push(format!("WARN {name} restarted x{}", h.restarts)),
            _ => {}
        }
    }
    format!("[cpr-launch] {}", parts.join(" | "))
}

/// Subscribes to the status topics in a thread of its own (a DDS participant of the launcher).
fn start_status_listener(
    snapshot: Arc<Mutex<Snapshot>>,
    health: Health,
    stop: Arc<std::sync::atomic::AtomicBool>,
) {
    std::thread::spawn(move || {
        let Ok(runtime) = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
        else {
            return;
        };
        runtime.block_on(async move {
            let Ok(environment) = DdsEnvironment::from_process() else {
                return;
            };
            let spec = NodeSpec {
                default_name: "cpr_launch",
                default_namespace: "/cpr",
                parameters: Vec::new(),
                undeclared: cpr_params::UndeclaredPolicy::IgnoreFromWildcardBlocks,
            };
            let Ok(mut node) = RosNode::start_with(spec, &["cpr-launch".to_string()], environment)
            else {
                return;
            };
            let (Ok(status), Ok(controller)) = (
                node.subscription::<CprStatus>("status", TopicRole::Latched),
                node.subscription::<ControllerState>("controller_state", TopicRole::Stream),
            ) else {
                return;
            };
            let Ok(diagnostics) = Diagnostics::new(&mut node) else {
                return;
            };
            let status_stream = status.async_stream();
            let controller_stream = controller.async_stream();
            tokio::pin!(status_stream, controller_stream);
            let mut tick = tokio::time::interval(Duration::from_millis(100));
            let mut report = tokio::time::interval(Duration::from_secs(1));
            let mut reported = BTreeMap::new();
            loop {
                tokio::select! {
                    Some(Ok((s, _))) = status_stream.next() => {
                        if let Ok(mut snap) = snapshot.lock() { snap.status = Some(s); }
                    }
                    Some(Ok((c, _))) = controller_stream.next() => {
                        if let Ok(mut snap) = snapshot.lock() { snap.controller = Some(c); }
                    }
                    _ = tick.tick() => {
                        if stop.load(std::sync::atomic::Ordering::SeqCst) { break; }
                        // A change in a node's health is reported at once, the rest at 1 Hz.
                        let now = health.lock().map(|h| h.clone()).unwrap_or_default();
                        if now != reported {
                            reported = now;
                            diagnostics.publish(&health_statuses(&reported));
                        }
                    }
                    _ = report.tick() => diagnostics.publish(&health_statuses(&reported)),
                }
            }
            node.shutdown();
        });
    });
}

fn health_statuses(health: &BTreeMap<String, NodeHealth>) -> Vec<Status> {
    health.iter().map(|(name, h)| h.status(name)).collect()
}

fn is_ready(entry: &NodeEntry, seen_lines: &[String]) -> bool {
    match &entry.ready {
        Readiness::Started => true,
        Readiness::FileExists(path) => Path::new(path).exists(),
        Readiness::LogContains(text) => seen_lines.iter().any(|l| l.contains(text.as_str())),
    }
}

/// How long a lifecycle transition may take, service discovery included.
const TRANSITION_WAIT: Duration = Duration::from_secs(10);

/// Takes the managed node `node` of `entry` through `transitions`; false (with the reason
/// on the console) at the first one refused, failed or unanswered.
fn transitions(
    manager: &LifecycleManager,
    entry: &NodeEntry,
    node: &str,
    transitions: &[(u8, &str)],
    console: &mut Console,
) -> bool {
    for (id, label) in transitions {
        match manager.change_state(node, *id, TRANSITION_WAIT) {
            Ok(true) => console.line(&format!("[cpr-launch] {}: {label} done", entry.name)),
            Ok(false) => {
                console.line(&format!("[cpr-launch] {}: {label} failed", entry.name));
                return false;
            }
            Err(e) => {
                console.line(&format!("[cpr-launch] {}: {label}: {e}", entry.name));
                return false;
            }
        }
    }
    true
}

/// Stops the running nodes in the launch file's order: SIGINT, then SIGKILL after the timeout.
/// A managed node is deactivated first (the bridge: zero torque, drive disabled).
fn stop_all(
    running: &mut Vec<Running>,
    order: &[String],
    console: &mut Console,
    lines: &mpsc::Receiver<Line>,
    manager: Option<&LifecycleManager>,
) {
    for name in order {
        let Some(index) = running.iter().position(|r| &r.entry.name == name) else {
            continue;
        };
        let node = running.remove(index);
        let Some(mut child) = node.child else {
            continue;
        };
        if matches!(child.try_wait(), Ok(Some(_))) {
            continue;
        }
        if let (Some(manager), Some(managed)) = (manager, node.entry.lifecycle.as_deref()) {
            drain(lines, console, &mut Vec::new());
            transitions(manager, &node.entry, managed, &[BEFORE_STOP], console);
        }
        signal(&child, libc::SIGINT);
        let deadline = Instant::now() + node.entry.stop_timeout;
        loop {
            drain(lines, console, &mut Vec::new());
            match child.try_wait() {
                Ok(Some(status)) => {
                    console.line(&format!(
                        "[cpr-launch] {} stopped ({status})",
                        node.entry.name
                    ));
                    break;
                }
                _ if Instant::now() >= deadline => {
                    let _ = child.kill();
                    let _ = child.wait();
                    console.line(&format!(
                        "[cpr-launch] {} did not stop in time: killed",
                        node.entry.name
                    ));
                    break;
                }
                _ => std::thread::sleep(Duration::from_millis(20)),
            }
        }
    }
    drain(lines, console, &mut Vec::new());
}

/// Prints pending lines with their node's name; keeps them for readiness checks.
fn drain(lines: &mpsc::Receiver<Line>, console: &mut Console, seen: &mut Vec<(String, String)>) {
    while let Ok(line) = lines.try_recv() {
        console.line(&format!("[{}] {}", line.node, line.text));
        seen.push((line.node, line.text));
        if seen.len() > 10_000 {
            seen.drain(..5_000);
        }
    }
}

/// Runs the set until a stop; returns the exit code (0 after a requested stop, 1 after a failure).
pub fn run(launch: LaunchFile, duration: Option<Duration>, params: Option<PathBuf>) -> i32 {
    let mut console = Console {
        tty: std::io::stdout().is_terminal(),
        status_shown: false,
    };
    let nut_travel_per_radian = params
        .as_deref()
        .and_then(|p| cpr_params::ParameterFile::load(p).ok())
        .and_then(|f| {
            f.parameters_for("/cpr/cpr_launch")
                .get("dynamics.screw_lead")
                .and_then(|v| v.as_f64())
        })
        .unwrap_or(0.003)
        / (2.0 * std::f64::consts::PI);
    if !install_stop_handlers() {
        console.line("[cpr-launch] warning: cannot install signal handlers");
    }
    let (line_tx, line_rx) = mpsc::channel::<Line>();
    let order = launch.stopping_sequence();
    let mut running: Vec<Running> = Vec::new();
    let health: Health = Arc::new(Mutex::new(BTreeMap::new()));
    let mut seen: Vec<(String, String)> = Vec::new();
    // Started with the first managed node.
    let mut manager: Option<LifecycleManager> = None;

    for entry in &launch.nodes {
        console.line(&format!("[cpr-launch] starting {}", entry.name));
        let child = match spawn(entry, &line_tx) {
            Ok(c) => c,
            Err(e) => {
                console.line(&format!("[cpr-launch] {e}"));
                stop_all(
                    &mut running,
                    &order,
                    &mut console,
                    &line_rx,
                    manager.as_ref(),
                );
                return 1;
            }
        };
        running.push(Running {
            entry: entry.clone(),
            child: Some(child),
            started_at: Instant::now(),
            restart_at: None,
            backoff: RestartBackoff::default(),
        });
        if let Ok(mut h) = health.lock() {
            h.insert(
                entry.name.clone(),
                NodeHealth {
                    critical: entry.critical,
                    ..NodeHealth::default()
                },
            );
        }
        let deadline = Instant::now() + entry.ready_timeout;
        loop {
            drain(&line_rx, &mut console, &mut seen);
            let own: Vec<String> = seen
                .iter()
                .filter(|(n, _)| n == &entry.name)
                .map(|(_, t)| t.clone())
                .collect();
            if is_ready(entry, &own) {
                console.line(&format!("[cpr-launch] {} is up", entry.name));
                break;
            }

            let last = running
                .last_mut()
                .and_then(|r| r.child.as_mut())
                .map(|c| c.try_wait());
            if let Some(Ok(Some(status))) = last {
                console.line(&format!(
                    "[cpr-launch] {} exited while starting ({status}); stopping the set",
                    entry.name
                ));
                running.pop();
                stop_all(
                    &mut running,
                    &order,
                    &mut console,
                    &line_rx,
                    manager.as_ref(),
                );
                return 1;
            }
            if Instant::now() >= deadline || stop_requested() {
                console.line(&format!(
                    "[cpr-launch] {} not up within {:?}; stopping the set",
                    entry.name, entry.ready_timeout
                ));
                stop_all(
                    &mut running,
                    &order,
                    &mut console,
                    &line_rx,
                    manager.as_ref(),
                );
                return 1;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        // A managed node: configure and activate before the next node starts.
        if let Some(managed) = entry.lifecycle.as_deref() {
            if manager.is_none() {
                match LifecycleManager::start() {
                    Ok(m) => manager = Some(m),
                    Err(e) => {
                        console.line(&format!("[cpr-launch] {e}; stopping the set"));
                        stop_all(&mut running, &order, &mut console, &line_rx, None);
                        return 1;
                    }
                }
            }
            let up = manager
                .as_ref()
                .is_some_and(|m| transitions(m, entry, managed, &BRING_UP, &mut console));
            drain(&line_rx, &mut console, &mut seen);
            if !up {
                console.line(&format!(
                    "[cpr-launch] {} did not become active; stopping the set",
                    entry.name
                ));
                stop_all(
                    &mut running,
                    &order,
                    &mut console,
                    &line_rx,
                    manager.as_ref(),
                );
                return 1;
            }
        }
    }

    let snapshot = Arc::new(Mutex::new(Snapshot::default()));
    let listener_stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    start_status_listener(
        Arc::clone(&snapshot),
        Arc::clone(&health),
        Arc::clone(&listener_stop),
    );
    let started = Instant::now();
    let mut last_status = Instant::now();
    let mut code = 0;
    loop {
        drain(&line_rx, &mut console, &mut seen);
        seen.clear();
        if stop_requested() {
            console.line("[cpr-launch] stop requested: stopping the set in safe order");
            break;
        }
        if duration.is_some_and(|d| started.elapsed() >= d) {
            console.line("[cpr-launch] duration reached: stopping the set in safe order");
            break;
        }
        let mut died = None;
        for (i, node) in running.iter_mut().enumerate() {
            if let Some(Ok(Some(status))) = node.child.as_mut().map(|c| c.try_wait()) {
                died = Some((i, status));
                break;
            }
        }
        if let Some((i, status)) = died {
            let node = &mut running[i];
            let name = node.entry.name.clone();
            if node.entry.critical {
                console.line(&format!(
                    "[cpr-launch] {name} died ({status}): stopping the set in safe order"
                ));
                running.remove(i);
                code = 1;
                break;
            }
            node.child = None;
            let why = status.to_string();
            if node.entry.restart {
                let delay = node.backoff.after_death(node.started_at.elapsed());
                node.restart_at = Some(Instant::now() + delay);
                console.line(&format!(
                    "[cpr-launch] warning: {name} died ({why}); it is not critical to the loop, CPR goes on; restarting it in {:.1} s",
                    delay.as_secs_f64()
                ));
            } else {
                console.line(&format!(
                    "[cpr-launch] warning: {name} died ({why}); it is not critical to the loop and not restarted"
                ));
            }
            if let Ok(mut h) = health.lock() {
                let entry = h.entry(name).or_default();
                entry.last_death = Some(why);
                entry.down = true;
            }
        }
        for node in running.iter_mut() {
            if node.restart_at.is_none_or(|at| Instant::now() < at) {
                continue;
            }
            node.restart_at = None;
            let name = node.entry.name.clone();
            match spawn(&node.entry, &line_tx) {
                Ok(child) => {
                    node.child = Some(child);
                    node.started_at = Instant::now();
                    console.line(&format!("[cpr-launch] {name} restarted"));
                    if let Ok(mut h) = health.lock() {
                        let entry = h.entry(name).or_default();
                        entry.restarts += 1;
                        entry.down = false;
                    }
                }
                Err(e) => {
                    let delay = node.backoff.after_failed_start();
                    node.restart_at = Some(Instant::now() + delay);
                    console.line(&format!(
                        "[cpr-launch] warning: {e}; trying again in {:.1} s",
                        delay.as_secs_f64()
                    ));
                }
            }
        }
        if last_status.elapsed() >= Duration::from_millis(if console.tty { 250 } else { 1000 }) {
            last_status = Instant::now();
            let snap = snapshot.lock().map(|s| s.clone()).unwrap_or_default();
            let h = health.lock().map(|h| h.clone()).unwrap_or_default();
            console.status(&status_text(&snap, nut_travel_per_radian, &h));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    listener_stop.store(true, std::sync::atomic::Ordering::SeqCst);
    stop_all(
        &mut running,
        &order,
        &mut console,
        &line_rx,
        manager.as_ref(),
    );
    console.line(&format!("[cpr-launch] all stopped (exit {code})"));
    code
}

/// Set by SIGINT / SIGTERM.
static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

extern "C" fn on_stop_signal(_: i32) {
    STOP.store(true, std::sync::atomic::Ordering::SeqCst);
}

fn install_stop_handlers() -> bool {
    [libc::SIGINT, libc::SIGTERM].iter().all(|sig| {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        let previous =
            unsafe { libc::signal(*sig, on_stop_signal as *const () as libc::sighandler_t) };
        previous != libc::SIG_ERR
    })
}

fn stop_requested() -> bool {
    STOP.load(std::sync::atomic::Ordering::SeqCst)
}
