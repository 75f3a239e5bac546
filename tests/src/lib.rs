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
                    "{} timed out; stderr:\n{}",
                    self.label,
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
}

impl Stack {
    /// Starts simulator → bridge → IK → controller with `params/sim.yaml` plus `extra` `-p`
    /// overrides per node (node label → arguments after --ros-args).
    pub fn start(label: &str, sim_args: &[&str], extra: &[(&str, &[&str])]) -> Stack {
        let ns = NetNs::new(label);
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
        };
        let mut sim = stack.ns.command(binary("dct0040-sim"));
        sim.args([
            "--link",
            &link.display().to_string(),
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
            let mut c = stack.ns.command(binary(name));
            c.args(["--ros-args", "--params-file", &params]);
            if node_label == "bridge" {
                c.args(["-p", &format!("port:={}", link.display())]);
            }
            for (who, args) in extra {
                if *who == node_label {
                    c.args(*args);
                }
            }
            stack.processes.push(ChildGuard::spawn(node_label, c));
        }
        stack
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

impl Drop for Stack {
    fn drop(&mut self) {
        // Stop in the safe order of the launcher: last started first.
        while let Some(p) = self.processes.pop() {
            drop(p);
        }
        let _ = std::fs::remove_dir_all(&self.run_dir);
    }
}
