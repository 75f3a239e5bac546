//! `cpr-teleop`: keyboard jogging in a terminal, in the manner of teleop_twist_keyboard.
//! Keys jog the platform on /cpr/teleop/cmd_vel (geometry_msgs/Twist, m/s) at a steady rate
//! while a motion key is held (key repeat), and stop (one zero, then nothing) on a stop key
//! or when no key came for `key_timeout`; others call the trajectory's services (adjust,
//! lock_start, start, pause/resume, stop, reset), select the compression mode (digits:
//! /cpr/set_mode, cpr_msgs/srv/SetMode) or publish /cpr/estop true (`e`) and withdraw that
//! again (`E`). A status line shows the platform position (FK, mm), the phase and the mode.
//!
//! Reads keys from a terminal (raw, no echo; restored on exit, panic, SIGINT/SIGTERM) or
//! from a pipe or file (one key per byte, as a script or a test drives it; EOF quits).

use cpr_msgs::cpr::{SetMode, SetModeRequest};
use cpr_msgs::geometry_msgs::{PointStamped, Twist, Vector3};
use cpr_msgs::std_msgs::Bool;
use cpr_msgs::std_srvs::{Trigger, TriggerRequest};
use cpr_msgs::CprStatus;
use cpr_params::{ParameterDeclaration, UndeclaredPolicy};
use cpr_ros::node::ServiceClient;
use cpr_ros::{exit_bad_input, shutdown_signal, NodeSpec, RosNode, StartupError, TopicRole, Wire};
use cpr_teleop::{
    action_for, pause_or_resume, status_line, Action, JogSettings, Jogger, KeyDecoder, Service,
    Velocity, HELP,
};
use futures::StreamExt;
use std::io::Write;
use std::sync::Mutex;
use std::time::{Duration, Instant};

const PROGRAM: &str = "cpr-teleop";

/// The terminal settings to restore (set while stdin is a terminal in raw mode).
static SAVED_TERMIOS: Mutex<Option<libc::termios>> = Mutex::new(None);

fn restore_terminal() {
    if let Ok(mut saved) = SAVED_TERMIOS.lock() {
        if let Some(t) = saved.take() {
            // SAFETY: tcsetattr on fd 0 with a termios obtained from tcgetattr on it.
            unsafe {
                libc::tcsetattr(libc::STDIN_FILENO, libc::TCSANOW, &t);
            }
        }
    }
}

/// Where keys come from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Input {
    Terminal,
    Pipe,
}

/// A terminal goes to raw mode (no line buffering, no echo; Ctrl-C still signals); a pipe,
/// file or socket is read as it is; anything else (closed, /dev/null) is refused.
fn open_input() -> Result<Input, String> {
    // SAFETY: isatty/fstat on fd 0 with a zeroed stat buffer.
    unsafe {
        if libc::isatty(libc::STDIN_FILENO) == 1 {
            let mut t: libc::termios = std::mem::zeroed();
            if libc::tcgetattr(libc::STDIN_FILENO, &mut t) != 0 {
                return Err("stdin: cannot read the terminal settings".into());
            }
            let mut raw = t;
            raw.c_lflag &= !(libc::ICANON | libc::ECHO);
            raw.c_cc[libc::VMIN] = 1;
            raw.c_cc[libc::VTIME] = 0;
            if let Ok(mut saved) = SAVED_TERMIOS.lock() {
                *saved = Some(t);
            }
            if libc::tcsetattr(libc::STDIN_FILENO, libc::TCSANOW, &raw) != 0 {
                return Err("stdin: cannot set the terminal to raw mode".into());
            }
            return Ok(Input::Terminal);
        }
        let mut st: libc::stat = std::mem::zeroed();
        if libc::fstat(libc::STDIN_FILENO, &mut st) != 0 {
            return Err("stdin is closed: run it in a terminal or pipe keys into it".into());
        }
        match st.st_mode & libc::S_IFMT {
            libc::S_IFIFO | libc::S_IFREG | libc::S_IFSOCK => Ok(Input::Pipe),
            _ => Err(
                "stdin is neither a terminal nor a pipe: run it in a terminal or pipe keys into it"
                    .into(),
            ),
        }
    }
}

fn spec() -> NodeSpec {
    let d = JogSettings::default();
    NodeSpec {
        default_name: "cpr_teleop",
        default_namespace: "/cpr",
        parameters: vec![
            ParameterDeclaration::new("speed", d.speed)
                .description("initial jog speed (m/s)")
                .float_range(0.0001, 0.02, 0.0),
            ParameterDeclaration::new("min_speed", d.min_speed)
                .description("slowest jog speed (m/s)")
                .float_range(0.0001, 0.02, 0.0)
                .read_only(),
            ParameterDeclaration::new("max_speed", d.max_speed)
                .description("fastest jog speed (m/s); the trajectory limits jogs to 0.02")
                .float_range(0.0001, 0.02, 0.0)
                .read_only(),
            ParameterDeclaration::new("speed_step", d.speed_step)
                .description("speed factor per +/- key")
                .float_range(1.01, 10.0, 0.0),
            ParameterDeclaration::new("key_timeout", d.key_timeout)
                .description("motion stops when no motion key came for this long (s)")
                .float_range(0.05, 5.0, 0.0),
            ParameterDeclaration::new("rate_hz", 20.0)
                .description(
                    "cmd_vel rate while jogging (Hz); the trajectory stops a jog after 200 ms",
                )
                .float_range(6.0, 200.0, 0.0)
                .read_only(),
        ],
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    }
}

fn twist(v: Velocity) -> Twist {
    let [x, y, z] = v.0;
    Twist {
        linear: Vector3 { x, y, z },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
    }
}

/// Calls set_mode, waiting up to 3 s (discovery of the service included: a request sent
/// before the server is matched would be lost); the answer as the status text.
async fn call_set_mode(
    graph: &ros2_client::Node,
    client: &ServiceClient<SetMode>,
    mode: &str,
) -> String {
    let attempt = tokio::time::timeout(Duration::from_secs(3), async {
        client.wait_for_service(graph).await;
        let id = client
            .async_send_request(Wire(SetModeRequest { mode: mode.into() }))
            .await
            .ok()?;
        client.async_receive_response(id).await.ok()
    })
    .await;
    match attempt {
        Ok(Some(Wire(r))) => format!(
            "set_mode {mode}: {}{}",
            if r.success { "" } else { "refused: " },
            r.message
        ),
        _ => format!("set_mode {mode}: no answer (is cpr-trajectory running?)"),
    }
}

/// Calls a Trigger service, waiting up to 3 s (discovery of the service included).
async fn call(
    graph: &ros2_client::Node,
    client: &ServiceClient<Trigger>,
    service: Service,
) -> String {
    let attempt = tokio::time::timeout(Duration::from_secs(3), async {
        client.wait_for_service(graph).await;
        let id = client
            .async_send_request(Wire(TriggerRequest::default()))
            .await
            .ok()?;
        client.async_receive_response(id).await.ok()
    })
    .await;
    match attempt {
        Ok(Some(Wire(r))) => format!(
            "{}: {}{}",
            service.name(),
            if r.success { "" } else { "refused: " },
            r.message
        ),
        _ => format!("{}: no answer (is cpr-trajectory running?)", service.name()),
    }
}

/// A service's answer on its own line (the status line repeats it until the next one).
fn print_message(out: &mut std::io::Stdout, terminal: bool, message: &str) {
    if terminal {
        let _ = write!(out, "\r\x1b[K{message}\r\n");
    } else {
        let _ = writeln!(out, "{message}");
    }
    let _ = out.flush();
}

fn main() {
    let input = open_input().unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        restore_terminal();
        default_hook(info);
    }));
    let code = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt.block_on(async_main(input)),
        Err(e) => {
            eprintln!("{PROGRAM}: runtime: {e}");
            1
        }
    };
    restore_terminal();
    std::process::exit(code);
}

async fn async_main(input: Input) -> i32 {
    let mut node = match RosNode::start(spec()) {
        Ok(n) => n,
        Err(e) => {
            restore_terminal();
            exit_bad_input(PROGRAM, e)
        }
    };
    let code = match run(&mut node, input).await {
        Ok(()) => 0,
        Err(e) => {
            node.logger().error(&e.to_string());
            1
        }
    };
    node.shutdown();
    code
}

async fn run(node: &mut RosNode, input: Input) -> Result<(), StartupError> {
    let get = |name: &str, default: f64| node.parameter_f64(name).unwrap_or(default);
    let d = JogSettings::default();
    let settings = JogSettings {
        speed: get("speed", d.speed),
        min_speed: get("min_speed", d.min_speed),
        max_speed: get("max_speed", d.max_speed),
        speed_step: get("speed_step", d.speed_step),
        key_timeout: get("key_timeout", d.key_timeout),
    };
    if settings.min_speed > settings.max_speed {
        restore_terminal();
        exit_bad_input(
            PROGRAM,
            format!(
                "min_speed {} > max_speed {}",
                settings.min_speed, settings.max_speed
            ),
        );
    }
    let rate = get("rate_hz", 20.0);
    let cmd_vel = node.publisher::<Twist>("teleop/cmd_vel", TopicRole::Stream)?;
    let estop = node.publisher::<Bool>("estop", TopicRole::Latched)?;
    let positions = node.subscription::<PointStamped>("platform_position", TopicRole::Stream)?;
    let status = node.subscription::<CprStatus>("status", TopicRole::Latched)?;
    let mut clients = Vec::new();
    for s in [
        Service::Adjust,
        Service::LockStart,
        Service::Start,
        Service::Pause,
        Service::Resume,
        Service::Stop,
        Service::Reset,
    ] {
        clients.push((s, node.client::<Trigger>(s.name())?));
    }
    let set_mode = node.client::<SetMode>("set_mode")?;
    let mut changes = node.take_parameter_changes().expect("taken once");
    // The graph, to wait for a service's server before calling it.
    let graph: &ros2_client::Node = node.inner();

    // Keys: a thread reads stdin (blocking) and forwards the bytes; EOF closes the channel.
    let (key_tx, mut key_rx) = tokio::sync::mpsc::unbounded_channel::<Vec<u8>>();
    std::thread::Builder::new()
        .name("keys".into())
        .spawn(move || {
            let mut buf = [0u8; 64];
            loop {
                // SAFETY: read into a local buffer of the given length.
                let n =
                    unsafe { libc::read(libc::STDIN_FILENO, buf.as_mut_ptr().cast(), buf.len()) };
                if n < 0
                    && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted
                {
                    continue;
                }
                if n <= 0 || key_tx.send(buf[..n as usize].to_vec()).is_err() {
                    return;
                }
            }
        })
        .map_err(|e| StartupError::Dds(format!("key thread: {e}")))?;

    let terminal = input == Input::Terminal;
    let mut out = std::io::stdout();
    if terminal {
        let _ = write!(out, "{}\r\n", HELP.replace('\n', "\r\n"));
    } else {
        let _ = writeln!(out, "{HELP}");
    }
    let _ = out.flush();

    let epoch = Instant::now();
    let clock = move || epoch.elapsed().as_secs_f64();
    let mut jogger = Jogger::new(settings);
    let mut decoder = KeyDecoder::default();
    let mut position: Option<[f64; 3]> = None;
    let mut phase = String::new();
    let mut mode = String::new();
    let mut estop_sent = false;
    let mut status_estop = false;
    let mut message = String::from("ready");
    let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / rate));
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut display =
        tokio::time::interval(Duration::from_millis(if terminal { 200 } else { 1000 }));
    let pos_stream = positions.async_stream();
    let status_stream = status.async_stream();
    tokio::pin!(pos_stream, status_stream);
    let shutdown = shutdown_signal();
    tokio::pin!(shutdown);
    let mut quit = false;
    while !quit {
        tokio::select! {
            _ = &mut shutdown => quit = true,
            bytes = key_rx.recv() => {
                let Some(bytes) = bytes else {
                    message = "end of input".into();
                    quit = true;
                    continue;
                };
                for key in decoder.feed(&bytes) {
                    let Some(action) = action_for(key) else { continue };
                    let t = clock();
                    match action {
                        Action::Jog(direction) => jogger.jog(t, direction),
                        Action::Faster => jogger.faster(),
                        Action::Slower => jogger.slower(),
                        Action::Halt => jogger.halt(),
                        Action::EStop => {
                            jogger.halt();
                            let _ = estop.publish(Bool { data: true });
                            estop_sent = true;
                            message = "E-STOP published on /cpr/estop".into();
                        }
                        Action::ReleaseEStop => {
                            // Only this tool's vote: the e-stop stays asserted while any other
                            // publisher says true, and the nodes stay latched until reset.
                            let _ = estop.publish(Bool { data: false });
                            estop_sent = false;
                            message = "this tool's E-STOP withdrawn; the stack stays stopped until reset".into();
                        }
                        Action::Quit => quit = true,
                        Action::SetMode(name) => {
                            // The mode is the trajectory's business; the jog stops first as
                            // for any service key.
                            jogger.halt();
                            if let Some(v) = jogger.tick(t) {
                                let _ = cmd_vel.publish(twist(v));
                            }
                            message = call_set_mode(graph, &set_mode, name).await;
                            print_message(&mut out, terminal, &message);
                        }
                        Action::Call(_) | Action::PauseResume => {
                            let service = match action {
                                Action::Call(s) => Some(s),
                                _ => pause_or_resume(&phase),
                            };
                            // No jog across a phase change: stop first.
                            jogger.halt();
                            if let Some(v) = jogger.tick(t) {
                                let _ = cmd_vel.publish(twist(v));
                            }
                            message = match service {
                                Some(s) => match clients.iter().find(|(c, _)| *c == s) {
                                    Some((_, client)) => call(graph, client, s).await,
                                    None => format!("{}: no client", s.name()),
                                },
                                None => format!("pause/resume: nothing to do in {phase}"),
                            };
                            print_message(&mut out, terminal, &message);
                        }
                    }
                }
            }
            _ = ticker.tick() => {
                if let Some(v) = jogger.tick(clock()) {
                    let _ = cmd_vel.publish(twist(v));
                }
            }
            Some(received) = pos_stream.next() => {
                if let Ok((p, _)) = received {
                    position = Some([p.point.x, p.point.y, p.point.z]);
                }
            }
            Some(received) = status_stream.next() => {
                if let Ok((s, _)) = received {
                    phase = s.phase;
                    mode = s.mode;
                    status_estop = s.estop;
                }
            }
            Some(change) = changes.recv() => {
                let v = change.value.as_f64();
                match (change.name.as_str(), v) {
                    ("key_timeout", Some(v)) => jogger.settings.key_timeout = v,
                    ("speed_step", Some(v)) => jogger.settings.speed_step = v,
                    _ => {}
                }
            }
            _ = display.tick() => {
                let line = status_line(position, &phase, &mode, &jogger, estop_sent || status_estop, &message);
                if terminal {
                    let _ = write!(out, "\r\x1b[K{line}");
                } else {
                    let _ = writeln!(out, "{line}");
                }
                let _ = out.flush();
            }
        }
    }
    // Leave the platform still.
    jogger.halt();
    if let Some(v) = jogger.tick(clock()) {
        let _ = cmd_vel.publish(twist(v));
    }
    let line = status_line(
        position,
        &phase,
        &mode,
        &jogger,
        estop_sent || status_estop,
        &message,
    );
    if terminal {
        let _ = write!(out, "\r\x1b[K{line}\r\n");
    } else {
        let _ = writeln!(out, "{line}");
    }
    let _ = out.flush();
    if estop_sent {
        // Latched: stay a moment so that the e-stop reaches every subscriber.
        tokio::time::sleep(Duration::from_millis(300)).await;
    }
    Ok(())
}
