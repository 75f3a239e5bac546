//! Support for the cross-process tests: private network namespaces, child processes that are
//! killed when the test ends (also when it fails), and the paths of the built binaries.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The repository root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// A binary (or example) built by `cargo test --workspace` in the same target directory.
///
/// `CPR_BIN_DIR` overrides the directory (e.g. `target/release` for timing-sensitive runs).
pub fn binary(name: &str) -> PathBuf {
    if let Some(dir) = std::env::var_os("CPR_BIN_DIR") {
        let candidate = PathBuf::from(dir).join(name);
        if candidate.exists() {
            return candidate;
        }
    }
    let exe = std::env::current_exe().unwrap_or_default();
    // target/<profile>/deps/<test> → target/<profile>
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_default();
    for candidate in [
        profile_dir.join(name),
        profile_dir.join("examples").join(name),
    ] {
        if candidate.exists() {
            return candidate;
        }
    }
    panic!(
        "{name} is not built in {}: run `cargo build --workspace --bins --examples` first (as .ci/run does)",
        profile_dir.display()
    );
}

fn netns_script() -> PathBuf {
    repo_root().join("tests/support/netns")
}

/// A named network namespace with only loopback (multicast routed on it); deleted on drop.
pub struct NetNs {
    pub name: String,
}

impl NetNs {
    pub fn new(label: &str) -> NetNs {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let name = format!(
            "cpr-{label}-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::SeqCst)
        );
        let status = Command::new(netns_script())
            .args(["create", &name])
            .status()
            .expect("run tests/support/netns");
        assert!(
            status.success(),
            "could not create network namespace {name} (the tests need root)"
        );
        NetNs { name }
    }

    /// A command that runs `program` inside this namespace.
    pub fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new(netns_script());
        c.arg("exec").arg(&self.name).arg(program);
        c
    }
}

impl Drop for NetNs {
    fn drop(&mut self) {
        let _ = Command::new(netns_script())
            .args(["delete", &self.name])
            .status();
    }
}

/// A child process killed (SIGKILL) and reaped when dropped. Its stdout and stderr are read
/// from the start by threads of their own, so no child ever blocks on a full pipe.
pub struct ChildGuard {
    pub child: Option<Child>,
    pub label: String,
    readers: Vec<std::thread::JoinHandle<Vec<u8>>>,
}

fn collect(
    stream: Option<impl std::io::Read + Send + 'static>,
) -> std::thread::JoinHandle<Vec<u8>> {
    std::thread::spawn(move || {
        let mut bytes = Vec::new();
        if let Some(mut s) = stream {
            let _ = s.read_to_end(&mut bytes);
        }
        bytes
    })
}

impl ChildGuard {
    pub fn spawn(label: &str, mut command: Command) -> ChildGuard {
        let mut child = command
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {label}: {e}"));
        let readers = vec![collect(child.stdout.take()), collect(child.stderr.take())];
        ChildGuard {
            child: Some(child),
            label: label.into(),
            readers,
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.as_ref().map(|c| c.id()).unwrap_or(0)
    }

    /// Sends a signal (by number) to the child.
    pub fn signal(&self, signal: i32) {
        let _ = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(self.pid().to_string())
            .status();
    }

    /// Waits up to `timeout` for the child to exit; returns its output, or kills it.
    pub fn wait_with_timeout(mut self, timeout: Duration) -> Option<Output> {
        let mut child = self.child.take()?;
        let start = Instant::now();
        let status = loop {
            match child.try_wait() {
                Ok(Some(status)) => break Some(status),
                Ok(None) if start.elapsed() < timeout => {
                    std::thread::sleep(Duration::from_millis(20))
                }
                _ => {
                    let _ = child.kill();
                    let _ = child.wait();
                    break None;
                }
            }
        };
        let mut outputs = std::mem::take(&mut self.readers)
            .into_iter()
            .map(|r| r.join().unwrap_or_default());
        let stdout = outputs.next().unwrap_or_default();
        let stderr = outputs.next().unwrap_or_default();
        match status {
            Some(status) => Some(Output {
                status,
                stdout,
                stderr,
            }),
            None => {
                eprintln!(
                    "{} timed out; stdout:\n{}\nstderr:\n{}",
                    self.label,
                    String::from_utf8_lossy(&stdout),
                    String::from_utf8_lossy(&stderr)
                );
                None
            }
        }
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// `cpr-bag report --json BAG`: the review of a bag as JSON (panics with cpr-bag's stderr if
/// it fails).
pub fn bag_report(bag: &Path) -> serde_json::Value {
    let out = Command::new(binary("cpr-bag"))
        .args(["report", "--json"])
        .arg(bag)
        .output()
        .expect("cpr-bag runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("report --json")
}

/// Waits until the bag's first file exists (the recorder is up a moment later).
pub fn wait_for_bag(bag: &Path, timeout: Duration) {
    let deadline = Instant::now() + timeout;
    loop {
        let has_file = std::fs::read_dir(bag)
            .map(|d| {
                d.filter_map(Result::ok)
                    .any(|e| e.path().extension().is_some_and(|x| x == "mcap"))
            })
            .unwrap_or(false);
        if has_file {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "no .mcap file in {} after {timeout:?}",
            bag.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The bag as a decoder the project did not write reads it: `tests/support/mcap_interop.py
/// read BAG [TOPIC...]` (mcap + mcap-ros2-support decode every message, of `topics` only
/// if any are given, and check the rosbag2 conventions); its JSON summary.
pub fn mcap_read(bag: &Path, topics: &[&str]) -> serde_json::Value {
    outside_reader("tests/support/mcap_interop.py", &["read"], bag, topics)
}

/// rosbags' check of the bag (`nodes/rosbag2-mcap/tests/rosbags_check.py BAG [TOPIC...]`):
/// every message decoded and every topic's RIHS01 type hash as rosbags computes it from the
/// bag's definition (it exits 0 only then), and the first and last message of `topics`.
pub fn rosbags_check(bag: &Path, topics: &[&str]) -> serde_json::Value {
    outside_reader(
        "nodes/rosbag2-mcap/tests/rosbags_check.py",
        &[],
        bag,
        topics,
    )
}

/// Runs `python3 SCRIPT ARGS BAG TOPICS` (`script` from the repository's root) and parses
/// the JSON it prints (panics with its output if it fails).
fn outside_reader(script: &str, args: &[&str], bag: &Path, topics: &[&str]) -> serde_json::Value {
    let script = repo_root().join(script);
    let out = Command::new("python3")
        .arg(&script)
        .args(args)
        .arg(bag)
        .args(topics)
        .output()
        .expect("run python3");
    assert!(
        out.status.success(),
        "{} {}: {}{}",
        script.display(),
        bag.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the reader prints JSON")
}

/// `python3` with the repository's peers; `tests/support/<script>`.
pub fn python_peer(ns: &NetNs, script: &str) -> Command {
    let mut c = ns.command("python3");
    c.arg(repo_root().join("tests/support").join(script));
    c
}

/// The robot stack's processes in one namespace: simulator, bridge, IK, controller (and the
/// trajectory when asked), started in order like `cpr-launch sim`, each killed on drop.
pub struct Stack {
    pub ns: NetNs,
    pub run_dir: PathBuf,
    pub processes: Vec<ChildGuard>,
    /// The simulator's and bridge's own namespace on two hosts (see `start_two_hosts`).
    pub drive_host: Option<NetNs>,
}

impl Stack {
    /// Starts simulator → bridge → IK → controller with `params/sim.yaml` plus `extra` `-p`
    /// overrides per node (node label → arguments after --ros-args).
    pub fn start(label: &str, sim_args: &[&str], extra: &[(&str, &[&str])]) -> Stack {
        Stack::start_on(label, sim_args, extra, false, false)
    }

    /// As [`Stack::start`] in the composed form: the bridge runs the controller in its
    /// serial thread (`-p controller:=composed`) and serves /cpr/cpr_controller; no
    /// cpr-controller process. The `extra` arguments of the label `controller` go to the
    /// bridge with the node prefix (`-p kp:=…` becomes `-p cpr_controller:kp:=…`).
    pub fn start_composed(label: &str, sim_args: &[&str], extra: &[(&str, &[&str])]) -> Stack {
        Stack::start_on(label, sim_args, extra, false, true)
    }

    /// As [`Stack::start`], but on two "hosts" (ARCHITECTURE.md §9): the simulator and the bridge
    /// in the namespace [`Stack::drive_host`], IK and controller (and whatever is started
    /// later, probes included) in [`Stack::ns`]; the two are joined by a veth pair
    /// (drive host 10.231.0.1, node host 10.231.0.2), which [`Stack::set_link`] takes down and up.
    pub fn start_two_hosts(label: &str, sim_args: &[&str], extra: &[(&str, &[&str])]) -> Stack {
        Stack::start_on(label, sim_args, extra, true, false)
    }

    /// SIGKILL of the process started under `label`; returns the time and the platform's
    /// true position then.
    pub fn kill(&mut self, label: &str) -> (Instant, [f64; 3]) {
        let at = self.plant().position;
        let t = Instant::now();
        let child = self
            .process(label)
            .and_then(|p| p.child.as_mut())
            .unwrap_or_else(|| panic!("no process {label}"));
        child.kill().expect("kill -9");
        (t, at)
    }

    /// The stack compressing as `cpr-launch sim --mode cpr` does: the simulated chest, the
    /// contact gains, auto start (find the chest, lock, start); returns once two compressions
    /// are done.
    pub fn compressing(label: &str, form: ControllerForm) -> Stack {
        let extra: &[(&str, &[&str])] = &[("controller", CONTACT_GAINS)];
        let mut stack = match form {
            ControllerForm::Separate => Stack::start(label, SIM_CHEST, extra),
            ControllerForm::Composed => Stack::start_composed(label, SIM_CHEST, extra),
        };
        stack.start_node(
            "trajectory",
            "cpr-trajectory",
            &["-p", "mode:=continuous", "-p", "auto_start:=true"],
        );
        stack.wait_for_phase("ACTIVE", 2, Duration::from_secs(40));
        stack
    }

    fn start_on(
        label: &str,
        sim_args: &[&str],
        extra: &[(&str, &[&str])],
        two_hosts: bool,
        composed: bool,
    ) -> Stack {
        let ns = NetNs::new(label);
        let drive_host = two_hosts.then(|| {
            let host = NetNs::new(&format!("{label}-drive"));
            let status = Command::new(netns_script())
                .args(["link", &host.name, &ns.name, "10.231.0.1", "10.231.0.2"])
                .status()
                .expect("run tests/support/netns link");
            assert!(
                status.success(),
                "could not link {} and {}",
                host.name,
                ns.name
            );
            host
        });
        let run_dir =
            std::env::temp_dir().join(format!("cpr-stack-{}-{}", label, std::process::id()));
        let _ = std::fs::remove_dir_all(&run_dir);
        std::fs::create_dir_all(&run_dir).expect("run dir");
        let params = repo_root().join("params/sim.yaml").display().to_string();
        let link = run_dir.join("dct0040");
        let mut stack = Stack {
            ns,
            run_dir: run_dir.clone(),
            processes: Vec::new(),
            drive_host,
        };
        let mut sim = stack.drive_ns().command(binary("dct0040-sim"));
        // The line rate of params/sim.yaml's bridge (and launch-scripts/sim.yaml's simulator).
        sim.args([
            "--link",
            &link.display().to_string(),
            "--baud",
            "2000000",
            "--params",
            &params,
            "--control",
        ])
        .arg(run_dir.join("control.sock"))
        .args(sim_args);
        stack.processes.push(ChildGuard::spawn("dct0040-sim", sim));
        let deadline = Instant::now() + Duration::from_secs(10);
        while !link.exists() {
            assert!(
                Instant::now() < deadline,
                "simulator link {} did not appear",
                link.display()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        for (name, node_label) in [
            ("cpr-dct0040-bridge", "bridge"),
            ("cpr-ik", "ik"),
            ("cpr-controller", "controller"),
        ] {
            if composed && node_label == "controller" {
                continue;
            }
            let mut c = if node_label == "bridge" {
                stack.drive_ns().command(binary(name))
            } else {
                stack.ns.command(binary(name))
            };
            c.args(["--ros-args", "--params-file", &params]);
            if node_label == "bridge" {
                c.args(["-p", &format!("port:={}", link.display())]);
            }
            for (who, args) in extra {
                if *who == node_label {
                    c.args(*args);
                }
            }
            if composed && node_label == "bridge" {
                c.args(["-p", "controller:=composed"]);
                for (who, args) in extra {
                    if *who == "controller" {
                        c.args(args.iter().map(|a| match a.split_once(":=") {
                            Some((name, _)) if !name.contains(':') => {
                                format!("cpr_controller:{a}")
                            }
                            _ => a.to_string(),
                        }));
                    }
                }
            }
            stack.processes.push(ChildGuard::spawn(node_label, c));
        }
        // As launch-scripts/sim.yaml runs them: the loop's processes SCHED_FIFO 20, so the
        // test harness, probes and the rest of a loaded host cannot delay a cycle (as root,
        // as CI runs; the normal scheduler otherwise).
        let loop_processes: &[&str] = if composed {
            &["dct0040-sim", "bridge"]
        } else {
            &["dct0040-sim", "bridge", "controller"]
        };
        stack.make_realtime(loop_processes, 20);
        stack.make_realtime(&["ik"], SETPOINT_CHAIN_PRIORITY);
        stack
    }

    /// Stops every process (SIGINT, then SIGKILL after 2 s; last started first) and returns
    /// their stderr, each under its label (for the message of a failed test).
    pub fn stop_and_collect_logs(&mut self) -> String {
        let mut text = String::new();
        while let Some(p) = self.processes.pop() {
            let label = p.label.clone();
            p.signal(2);
            if let Some(out) = p.wait_with_timeout(Duration::from_secs(2)) {
                text.push_str(&format!(
                    "--- {label} ({})\n{}\n",
                    out.status,
                    String::from_utf8_lossy(&out.stderr)
                ));
            }
        }
        text
    }

    /// The namespace of the simulator and the bridge (the drive host).
    pub fn drive_ns(&self) -> &NetNs {
        self.drive_host.as_ref().unwrap_or(&self.ns)
    }

    /// Starts one more node (`program`, e.g. `cpr-trajectory`) under `label` in the node
    /// host, with `params/sim.yaml` and then `args` after `--ros-args`.
    pub fn start_node(&mut self, label: &str, program: &str, args: &[&str]) {
        let params = repo_root().join("params/sim.yaml").display().to_string();
        let mut c = self.ns.command(binary(program));
        c.args(["--ros-args", "--params-file", &params]).args(args);
        self.processes.push(ChildGuard::spawn(label, c));
        if program == "cpr-trajectory" {
            self.make_realtime(&[label], SETPOINT_CHAIN_PRIORITY);
        }
    }

    /// Takes the veth link between the two hosts down (`false`) or up again (`true`).
    pub fn set_link(&self, up: bool) {
        let host = self
            .drive_host
            .as_ref()
            .expect("set_link needs a stack from start_two_hosts");
        for ns in [host, &self.ns] {
            let status = Command::new(netns_script())
                .args([if up { "restore" } else { "cut" }, &ns.name])
                .status()
                .expect("run tests/support/netns");
            assert!(status.success(), "netns cut/restore {} failed", ns.name);
        }
    }

    /// Gives the processes under `labels` SCHED_FIFO `priority` on all their threads (as
    /// `realtime_priority` in a launch file does), when the tests run as root; false otherwise.
    pub fn make_realtime(&mut self, labels: &[&str], priority: u8) -> bool {
        let pids: Vec<u32> = labels
            .iter()
            .filter_map(|l| self.process(l).map(|p| p.pid()))
            .collect();
        pids.len() == labels.len() && pids.iter().all(|pid| make_realtime(*pid, priority))
    }

    /// The process started under `label`.
    pub fn process(&mut self, label: &str) -> Option<&mut ChildGuard> {
        self.processes.iter_mut().find(|p| p.label == label)
    }

    /// Runs `cpr-probe` with `args` inside the stack's namespace and returns its JSON lines.
    pub fn probe(&self, args: &[&str], timeout: Duration) -> Vec<serde_json::Value> {
        let mut c = self.ns.command(binary("cpr-probe"));
        c.args(args);
        let out =
            ChildGuard::spawn("cpr-probe", c).wait_with_timeout(timeout + Duration::from_secs(5));
        out.map(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .filter_map(|l| serde_json::from_str(l).ok())
                .collect()
        })
        .unwrap_or_default()
    }

    /// Echoes `count` messages of `topic`.
    pub fn echo(
        &self,
        topic: &str,
        kind: &str,
        count: usize,
        timeout_s: f64,
    ) -> Vec<serde_json::Value> {
        self.probe(
            &[
                "echo",
                topic,
                kind,
                "--count",
                &count.to_string(),
                "--timeout",
                &timeout_s.to_string(),
            ],
            Duration::from_secs_f64(timeout_s),
        )
    }

    /// One line of the simulator's control socket (`state` gives the true plant state).
    pub fn sim_command(&self, command: &str) -> Option<serde_json::Value> {
        use std::io::{BufRead, BufReader, Write};
        let mut stream =
            std::os::unix::net::UnixStream::connect(self.run_dir.join("control.sock")).ok()?;
        stream.set_read_timeout(Some(Duration::from_secs(2))).ok()?;
        writeln!(stream, "{command}").ok()?;
        let mut line = String::new();
        BufReader::new(stream).read_line(&mut line).ok()?;
        serde_json::from_str(&line).ok()
    }
}

/// The simulator's true plant and drive state, as far as the safe state is concerned.
#[derive(Debug, Clone, Copy)]
pub struct Plant {
    /// Platform position, m (cpr_base).
    pub position: [f64; 3],
    /// Platform velocity, m/s.
    pub velocity: [f64; 3],
    /// Torque applied to each screw, N·m.
    pub torques: [f64; 3],
    /// Whether the drive is enabled.
    pub enabled: bool,
    /// Depth of the simulated chest's compression, m.
    pub chest_depth: f64,
    /// Screw angles θ_i, rad (the nut displacement is θ_i p / 2π).
    pub screw_angles: [f64; 3],
}

impl Plant {
    /// From the JSON of the simulator's `state` command.
    pub fn from_state(state: &serde_json::Value) -> Plant {
        let v3 = |key: &str| {
            let a = &state[key];
            [0, 1, 2].map(|i| a[i].as_f64().unwrap_or(f64::NAN))
        };
        Plant {
            position: v3("platform_position_m"),
            velocity: v3("platform_velocity_m_s"),
            torques: v3("torques_nm"),
            enabled: state["enabled"].as_bool().unwrap_or(true),
            chest_depth: state["chest_depth_m"].as_f64().unwrap_or(0.0),
            screw_angles: v3("screw_angles_rad"),
        }
    }

    /// No torque on any screw (zero command, or the drive disabled).
    pub fn torque_free(&self) -> bool {
        !self.enabled || self.torques.iter().all(|t| *t == 0.0)
    }

    /// Speed of the platform, m/s.
    pub fn speed(&self) -> f64 {
        norm(self.velocity)
    }

    /// Largest nut displacement between this state and `other` (m), for a screw lead of
    /// `lead` m per revolution.
    pub fn nut_travel_since(&self, other: &Plant, lead: f64) -> f64 {
        (0..3)
            .map(|i| {
                (self.screw_angles[i] - other.screw_angles[i]).abs() * lead / std::f64::consts::TAU
            })
            .fold(0.0, f64::max)
    }

    /// Distance from `to`, m.
    pub fn distance(&self, to: [f64; 3]) -> f64 {
        norm([0, 1, 2].map(|i| self.position[i] - to[i]))
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// How a fault ended: the time from the fault to the safe state and how far the platform
/// went from where it was when the fault hit.
#[derive(Debug, Clone, Copy)]
pub struct SafeStateReport {
    /// Fault → torque-free (or held at rest, see [`Stack::await_safe_state`]).
    pub after: Duration,
    /// Largest distance from the position at the fault, m.
    pub moved_m: f64,
}

impl SafeStateReport {
    /// The line the README's fault table is made from: `FAULT-TIME <row> <ms> ms, moved <mm> mm`.
    pub fn print(&self, row: &str) {
        eprintln!(
            "FAULT-TIME {row} {:.1} ms, moved {:.2} mm",
            self.after.as_secs_f64() * 1e3,
            self.moved_m * 1e3
        );
    }
}

/// What counts as the safe state of one fault row.
#[derive(Debug, Clone, Copy)]
pub struct SafeStateBound {
    /// The safe state must be reached within this time of the fault.
    pub within: Duration,
    /// The platform may end at most this far from where it was when the fault hit (m).
    pub max_move_m: f64,
    /// The safe state must last at least this long.
    pub hold: Duration,
    /// Zero torque required (true), or an active hold at rest is also safe (false).
    pub torque_free: bool,
}

impl SafeStateBound {
    /// Zero torque within `ms`, ending within `mm` of the position at the fault, for 1 s.
    pub fn torque_free(ms: u64, mm: f64) -> Self {
        SafeStateBound {
            within: Duration::from_millis(ms),
            max_move_m: mm * 1e-3,
            hold: Duration::from_secs(1),
            torque_free: true,
        }
    }

    /// At rest within `ms`, within `mm` of the position at the fault, for 1 s, zero torque
    /// or an active hold (the controller holding on stale setpoints).
    pub fn held(ms: u64, mm: f64) -> Self {
        SafeStateBound {
            torque_free: false,
            ..SafeStateBound::torque_free(ms, mm)
        }
    }
}

/// The contact gains `cpr-launch sim --mode cpr` gives the controller.
pub const CONTACT_GAINS: &[&str] = &["-p", "kp:=10000.0", "-p", "kd:=200.0"];
/// The simulated chest (as in launch-scripts/sim.yaml).
pub const SIM_CHEST: &[&str] = &["--chest-height", "-0.128"];

/// Where the controller runs in a [`Stack`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerForm {
    /// Its own process, `cpr-controller`.
    Separate,
    /// In the bridge's serial thread (`-p controller:=composed`).
    Composed,
}

impl Stack {
    /// The simulator's true plant state (panics when the simulator does not answer).
    pub fn plant(&self) -> Plant {
        Plant::from_state(&self.sim_command("state").expect("simulator state"))
    }

    /// Waits for the safe state after a fault at `fault_at` (the platform then at `at_fault`):
    /// from some moment within `bound.within` on, for `bound.hold`, every sample of the plant
    /// shows zero torque on every screw or the drive disabled (unless `!bound.torque_free`:
    /// then an active hold is safe too) and the platform at rest (within 0.1 mm of where it
    /// was at that moment, slower than 1 mm/s), never farther than `bound.max_move_m` from
    /// `at_fault`. The time to the safe state is that moment. Prints the report (if `print`,
    /// see [`SafeStateReport::print`]); panics naming what was violated.
    pub fn await_safe_state(
        &self,
        row: &str,
        fault_at: Instant,
        at_fault: [f64; 3],
        bound: SafeStateBound,
        print: bool,
    ) -> SafeStateReport {
        let mut moved: f64 = 0.0;
        // The start of the current safe, at-rest stretch: (elapsed since the fault, position).
        let mut stretch: Option<(Duration, [f64; 3])> = None;
        let reached = loop {
            let p = self.plant();
            let now = fault_at.elapsed();
            moved = moved.max(p.distance(at_fault));
            let safe = (p.torque_free() || !bound.torque_free) && p.speed() < 1e-3;
            stretch = match stretch {
                Some((t, r)) if safe && p.distance(r) < 1e-4 => Some((t, r)),
                _ if safe => Some((now, p.position)),
                _ => None,
            };
            if let Some((t, _)) = stretch {
                if now - t >= bound.hold {
                    break t;
                }
            }
            assert!(
                now < bound.within + bound.hold + Duration::from_secs(1),
                "{row}: no safe state (zero torque{}, at rest) lasting {:?} within {:?} of the \
                 fault; last: {p:?}",
                if bound.torque_free { "" } else { " or held" },
                bound.hold,
                bound.within
            );
            std::thread::sleep(Duration::from_millis(2));
        };
        let report = SafeStateReport {
            after: reached,
            moved_m: moved,
        };
        if print {
            report.print(row);
        }
        assert!(
            reached <= bound.within,
            "{row}: safe state after {reached:?}, bound {:?}",
            bound.within
        );
        assert!(
            moved <= bound.max_move_m,
            "{row}: moved {:.2} mm from the position at the fault (bound {:.2} mm)",
            moved * 1e3,
            bound.max_move_m * 1e3
        );
        report
    }

    /// Calls a service (`std_srvs/srv/Trigger` or `SetBool` with `json`) by cpr-probe.
    pub fn call(&self, service: &str, kind: &str, json: Option<&str>) -> serde_json::Value {
        let mut args = vec!["call", service, kind];
        args.extend(json);
        args.extend(["--timeout", "8"]);
        self.probe(&args, Duration::from_secs(8))
            .into_iter()
            .next()
            .unwrap_or(serde_json::Value::Null)
    }

    /// The latest /cpr/status: the newest by stamp of what arrives in 1.5 s (a late joiner of
    /// the latched topic gets the writer's history first).
    pub fn status(&self) -> Option<serde_json::Value> {
        let stamp = |m: &serde_json::Value| {
            let s = &m["msg"]["header"]["stamp"];
            s["sec"].as_f64().unwrap_or(0.0) + s["nanosec"].as_f64().unwrap_or(0.0) * 1e-9
        };
        // Latched: a reader gets the last status as soon as it has matched the writer. On a
        // loaded host a fresh probe's discovery can take longer than one window: try again.
        (0..3).find_map(|_| {
            self.echo("status", "cpr_msgs/msg/CprStatus", 100_000, 1.5)
                .into_iter()
                .max_by(|a, b| stamp(a).total_cmp(&stamp(b)))
                .map(|m| m["msg"].clone())
        })
    }

    /// Waits until /cpr/status reports `phase` with at least `compressions` done.
    pub fn wait_for_phase(
        &self,
        phase: &str,
        compressions: u64,
        timeout: Duration,
    ) -> serde_json::Value {
        let deadline = Instant::now() + timeout;
        loop {
            let status = self.status();
            if let Some(s) = &status {
                if s["phase"] == phase
                    && s["compressions_done"].as_u64().unwrap_or(0) >= compressions
                {
                    return s.clone();
                }
            }
            assert!(
                Instant::now() < deadline,
                "no {phase} with {compressions} compressions within {timeout:?}: {status:?}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Stack {
    fn drop(&mut self) {
        // Stop in the safe order of the launcher: last started first.
        while let Some(p) = self.processes.pop() {
            drop(p);
        }
        let _ = std::fs::remove_dir_all(&self.run_dir);
    }
}

/// The SCHED_FIFO priority of trajectory and IK in the launch files (below the serial link
/// and the controller's 20).
pub const SETPOINT_CHAIN_PRIORITY: u8 = 10;

/// Gives process `pid` SCHED_FIFO `priority` on all its threads (threads it starts later
/// inherit it), as `realtime_priority` in a launch file does; false without root (or
/// CAP_SYS_NICE) or without `chrt`.
pub fn make_realtime(pid: u32, priority: u8) -> bool {
    Command::new("chrt")
        .args(["-f", "-a", "-p", &priority.to_string(), &pid.to_string()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Strokes measured from the platform's height z(t) (FK of the measured joints,
/// /cpr/platform_position), and the checks of `cpr-launch sim --mode cpr`'s compressions
/// (rate, depth), shared by the stack tests of both controller forms.
pub mod compressions {
    /// One stroke: when its bottom was reached (s) and how deep it went below the start (m).
    pub struct Stroke {
        pub bottom_time: f64,
        pub depth: f64,
    }
    /// Strokes from z(t): a bottom is the lowest point between two returns to the start height.
    pub fn strokes(samples: &[(f64, f64)], start_z: f64) -> Vec<Stroke> {
        let mut out = Vec::new();
        let mut in_stroke = false;
        let mut lowest = (0.0, f64::INFINITY);
        for &(t, z) in samples {
            let depth = start_z - z;
            if !in_stroke && depth > 0.02 {
                in_stroke = true;
                lowest = (t, z);
            }
            if in_stroke {
                if z < lowest.1 {
                    lowest = (t, z);
                }
                if depth < 0.005 {
                    out.push(Stroke {
                        bottom_time: lowest.0,
                        depth: start_z - lowest.1,
                    });
                    in_stroke = false;
                }
            }
        }
        out
    }

    /// Start height: where the platform rests between strokes once compressions run (the
    /// locked contact position), the most common upper level of z.
    pub fn start_height(samples: &[(f64, f64)]) -> f64 {
        let t_end = samples.last().map(|s| s.0).unwrap_or(0.0);
        samples
            .iter()
            .filter(|s| s.0 > t_end - 20.0)
            .map(|s| s.1)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// At least `min_strokes` strokes; see the comments for what each bound allows.
    pub fn check(strokes: &[Stroke], expected_rate: f64, expected_depth: f64, min_strokes: usize) {
        assert!(
            strokes.len() >= min_strokes,
            "only {} strokes",
            strokes.len()
        );
        // Every stroke is judged, the first one included.
        let judged = strokes;
        let intervals: Vec<f64> = judged
            .windows(2)
            .map(|w| w[1].bottom_time - w[0].bottom_time)
            .collect();
        let rate = 60.0 / (intervals.iter().sum::<f64>() / intervals.len() as f64);
        let depths: Vec<f64> = judged.iter().map(|s| s.depth).collect();
        let mean_depth = depths.iter().sum::<f64>() / depths.len() as f64;
        let worst_depth = depths
            .iter()
            .fold(0.0f64, |m, d| m.max((d - expected_depth).abs()));
        eprintln!(
            "{} strokes: rate {rate:.2}/min, depth mean {:.2} mm, worst error {:.2} mm",
            judged.len(),
            mean_depth * 1e3,
            worst_depth * 1e3
        );
        assert!((rate - expected_rate).abs() <= 1.0, "rate {rate:.2}/min");
        // The median, so that the few short strokes of a stalled host do not move it.
        let mut sorted = depths.clone();
        sorted.sort_by(f64::total_cmp);
        let median_depth = sorted[sorted.len() / 2];
        assert!(
            (median_depth - expected_depth).abs() <= 1e-3,
            "median depth {:.2} mm (mean {:.2} mm)",
            median_depth * 1e3,
            mean_depth * 1e3
        );
        let listed: Vec<String> = depths.iter().map(|d| format!("{:.2}", d * 1e3)).collect();
        let listed = listed.join(" ");
        // Never deeper than the set depth + 1 mm: over-compression is what hurts a patient.
        let deepest = depths.iter().fold(0.0f64, |m, d| m.max(*d));
        assert!(
            deepest <= expected_depth + 1e-3,
            "a stroke {:.2} mm deep: {listed}",
            deepest * 1e3
        );
        // Within ±1 mm stroke by stroke, but for strokes where a stall of this virtual machine
        // longer than the bridge's 10-cycle limit zeroed the torque (the screws then lock and the
        // stroke falls short; stalls of 22 ms are seen even idle, PERFORMANCE.md) or the probe
        // missed the bottom samples: at most one stroke in five, each still at least 40 mm deep
        // (the lock-step tests, nodes/cpr-sim/tests/compressions.rs, hold every stroke to ±1 mm
        // on a simulated clock; this test is about the processes doing it on DDS).
        let within = depths
            .iter()
            .filter(|d| (*d - expected_depth).abs() <= 1e-3)
            .count();
        assert!(
            within * 5 >= depths.len() * 4,
            "{within} of {} strokes within ±1 mm (worst {:.2} mm off): {listed}",
            depths.len(),
            worst_depth * 1e3
        );
        let shallowest = depths.iter().fold(f64::INFINITY, |m, d| m.min(*d));
        assert!(
            shallowest >= expected_depth - 13e-3,
            "a stroke only {:.2} mm deep: {listed}",
            shallowest * 1e3
        );
        eprintln!("depths (mm): {listed}");
    }
}
