//! The device loop: the [`Device`] on a pseudo-terminal, with the serial timing of the
//! configured baud rate, the fault injection and the simulation speed.
//!
//! # Timing (all in simulated time; wall time = simulated time / speed)
//! A pty moves bytes at once, so the loop models the line: a request whose bytes were
//! read at t is complete on a real line at t_rx = max(t, line free) + wire(request); the
//! drive executes it then (the plant is integrated up to t_rx first, so the State reply is
//! sampled after the torques were applied), and the reply is written to the pty in one
//! piece at t_rx + turnaround + wire(reply) + latency fault, i.e. not before its last byte
//! would have arrived. wire(n) = `dct0040_protocol::wire_time_s(n, baud, bits_per_byte)`.
//! The turnaround (drive response latency) defaults to 20 µs (PROTOCOL.md §7 allows 50).
//! Between requests the plant runs on its own clock (20 kHz steps, integrated in chunks
//! each time the loop wakes, at least every 0.5 ms of wall time).

use crate::control::{ControlCommand, ControlRequest};
use crate::drive::Device;
use crate::faults::{mangle, InjectionCounters, LineFaults, Rng};
use crate::pty::{self, Pty};
use dct0040_protocol::{wire_time_s, Decoder, Frame, MAX_FRAME_LEN};
use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::os::fd::AsRawFd;
use std::path::PathBuf;
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Most simulated time integrated per loop turn, s.
const MAX_CHUNK_S: f64 = 0.02;

/// Line and loop settings.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    /// Where the symlink to the pty slave goes.
    pub link: PathBuf,
    /// Baud rate.
    pub baud: u32,
    /// Bits per byte on the wire (10 for 8N1, 11 for 8E1/8O1).
    pub bits_per_byte: u32,
    /// Simulated seconds per wall second.
    pub speed: f64,
    /// Drive response latency, s.
    pub turnaround_s: f64,
    /// Faults from the command line.
    pub faults: LineFaults,
    /// Seed of the fault injection.
    pub seed: u64,
    /// Stop after this much simulated time (None: run until told).
    pub duration_s: Option<f64>,
    /// Wall time before a due event within which the loop spins instead of sleeping, s.
    pub spin_s: f64,
}

/// What happened on the line.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LineCounters {
    /// Bytes read from the pty.
    pub rx_bytes: u64,
    /// Bytes written to the pty.
    pub tx_bytes: u64,
    /// Bytes that could not be written (pty buffer full: nobody reading).
    pub tx_overflow: u64,
    /// Replies written.
    pub replies_sent: u64,
    /// Reconnects after a disconnect.
    pub reconnects: u64,
}

/// The running simulator.
pub struct Server {
    device: Device,
    config: ServerConfig,
    faults: LineFaults,
    rng: Rng,
    pty: Option<Pty>,
    decoder: Decoder,
    requests: VecDeque<(f64, Frame)>,
    replies: VecDeque<(f64, Vec<u8>)>,
    rx_line_free: f64,
    tx_line_free: f64,
    last_rx: f64,
    reconnect_at: Option<f64>,
    start: Instant,
    injected: InjectionCounters,
    line: LineCounters,
    max_loop_wall_s: f64,
    slip_s: f64,
    control: Option<Receiver<ControlRequest>>,
    quit: bool,
    /// The plant's time (ns), for the /clock publisher of `--clock`.
    time_out: Option<Arc<AtomicI64>>,
}

impl Server {
    /// Opens the pty and the link. Fails if the link path is taken by a non-symlink.
    pub fn new(device: Device, config: ServerConfig) -> io::Result<Self> {
        let mut s = Server {
            device,
            faults: config.faults.clone(),
            rng: Rng::new(config.seed),
            config,
            pty: None,
            decoder: Decoder::new(),
            requests: VecDeque::new(),
            replies: VecDeque::new(),
            rx_line_free: 0.0,
            tx_line_free: 0.0,
            last_rx: 0.0,
            reconnect_at: None,
            start: Instant::now(),
            injected: InjectionCounters::default(),
            line: LineCounters::default(),
            max_loop_wall_s: 0.0,
            slip_s: 0.0,
            control: None,
            quit: false,
            time_out: None,
        };
        s.connect()?;
        s.start = Instant::now();
        Ok(s)
    }

    /// Keep `slot` at the plant's simulated time (ns) after every advance.
    pub fn publish_time_to(&mut self, slot: Arc<AtomicI64>) {
        self.time_out = Some(slot);
    }

    /// Serve control-socket requests from this channel.
    pub fn set_control(&mut self, rx: Receiver<ControlRequest>) {
        self.control = Some(rx);
    }

    /// The device.
    pub fn device(&self) -> &Device {
        &self.device
    }

    fn wire(&self, bytes: usize) -> f64 {
        wire_time_s(bytes, self.config.baud, self.config.bits_per_byte)
    }

    /// Simulated time now: speed × wall time since the start, less the time the physics
    /// could not keep up with (`slip_s`, when --speed asks for more than the CPU gives).
    pub fn sim_now(&self) -> f64 {
        self.start.elapsed().as_secs_f64() * self.config.speed - self.slip_s
    }

    fn connect(&mut self) -> io::Result<()> {
        let pty = pty::open_pty()?;
        pty::replace_symlink(&pty.slave_path, &self.config.link)?;
        self.pty = Some(pty);
        self.decoder = Decoder::new();
        Ok(())
    }

    fn disconnect(&mut self, until: f64) {
        pty::remove_symlink(&self.config.link);
        self.pty = None;
        self.requests.clear();
        self.replies.clear();
        self.decoder = Decoder::new();
        self.reconnect_at = Some(until);
        self.injected.disconnects += 1;
    }

    /// Runs until SIGINT/SIGTERM, `quit` on the control socket or the duration; removes
    /// the link on the way out.
    pub fn run(&mut self) -> io::Result<()> {
        let result = self.run_inner();
        pty::remove_symlink(&self.config.link);
        result
    }

    fn run_inner(&mut self) -> io::Result<()> {
        pty::tighten_timer_slack();
        let mut buf = [0u8; 4096];
        loop {
            let loop_start = Instant::now();
            if pty::stop_requested() || self.quit {
                return Ok(());
            }
            let mut now = self.sim_now();
            // Integrate at most 20 ms of simulated time per turn; if the physics is behind
            // by more, the simulated clock slips (it never runs ahead of the plant).
            let limit = self.device.time() + MAX_CHUNK_S;
            if now > limit {
                self.slip_s += now - limit;
                now = limit;
            }
            if let Some(d) = self.config.duration_s {
                if now >= d {
                    return Ok(());
                }
            }
            self.link_schedule(now)?;
            self.process_requests(now);
            self.device.advance_to(now);
            if let Some(slot) = &self.time_out {
                slot.store((self.device.time() * 1e9) as i64, Ordering::Release);
            }
            self.write_replies(now);
            self.serve_control();

            // Sleep until the next event, at most 0.5 ms of wall time.
            let next = self
                .requests
                .front()
                .map(|r| r.0)
                .into_iter()
                .chain(self.replies.front().map(|r| r.0))
                .fold(f64::INFINITY, f64::min);
            let wait_sim = (next - self.sim_now()).max(0.0);
            let mut wait = (wait_sim / self.config.speed).min(0.5e-3);
            if wait > 0.0 && wait <= self.config.spin_s {
                // An event is due very soon: spin (yielding) instead of sleeping, since a
                // timed wake-up can be late by tens of µs.
                let until = Instant::now() + Duration::from_secs_f64(wait);
                while Instant::now() < until {
                    std::thread::yield_now();
                }
                wait = 0.0;
            }
            self.max_loop_wall_s = self.max_loop_wall_s.max(loop_start.elapsed().as_secs_f64());
            let readable = match &self.pty {
                Some(p) => pty::wait_readable(p.master.as_raw_fd(), Duration::from_secs_f64(wait))?,
                None => {
                    std::thread::sleep(Duration::from_secs_f64(wait));
                    false
                }
            };
            if readable {
                self.read_line(&mut buf);
            } else if self.decoder.buffered_len() > 0
                && self.sim_now() - self.last_rx > 2.0 * self.wire(MAX_FRAME_LEN)
            {
                // A partial frame on a quiet line will never complete.
                self.decoder.discard_partial();
            }
        }
    }

    fn link_schedule(&mut self, now: f64) -> io::Result<()> {
        if let Some(at) = self.reconnect_at {
            if now >= at && self.faults.disconnected(now).is_none() {
                self.reconnect_at = None;
                self.connect()?;
                self.line.reconnects += 1;
            }
            return Ok(());
        }
        if let Some(w) = self.faults.disconnected(now) {
            self.disconnect(w.end_s.unwrap_or(f64::INFINITY));
        }
        Ok(())
    }

    fn read_line(&mut self, buf: &mut [u8]) {
        let Some(p) = self.pty.as_mut() else { return };
        let n = match p.master.read(buf) {
            Ok(n) => n,
            // WouldBlock, or EIO (no slave open: cannot happen while we hold one).
            Err(_) => return,
        };
        if n == 0 {
            return;
        }
        let now = self.sim_now();
        self.last_rx = now;
        self.line.rx_bytes += n as u64;
        let bytes = mangle(
            buf.get(..n).unwrap_or(&[]),
            self.faults.rx_drop,
            self.faults.rx_corrupt,
            &mut self.rng,
            &mut self.injected.rx_dropped,
            &mut self.injected.rx_corrupted,
        );
        let mut frames = Vec::new();
        // Rejected candidates are counted by the decoder and otherwise ignored (the PC
        // sees a reply timeout), as PROTOCOL.md §1 says.
        frames.extend(self.decoder.decode(&bytes).flatten());
        for frame in frames {
            let start = now.max(self.rx_line_free);
            let done = start + self.wire(frame.wire_len());
            self.rx_line_free = done;
            self.requests.push_back((done, frame));
        }
    }

    fn process_requests(&mut self, now: f64) {
        while let Some(&(due, _)) = self.requests.front() {
            if due > now {
                break;
            }
            let Some((due, frame)) = self.requests.pop_front() else {
                break;
            };
            if self.faults.stalled(due) {
                self.injected.stalled_requests += 1;
                continue;
            }
            self.device.advance_to(due);
            if let Some(reply) = self.device.handle_frame(&frame) {
                let mut out = [0u8; MAX_FRAME_LEN];
                if let Ok(n) = reply.encode(self.device.config().address, frame.seq(), &mut out) {
                    let start = (due + self.config.turnaround_s).max(self.tx_line_free);
                    let done = start + self.wire(n) + self.faults.latency_s;
                    self.tx_line_free = start + self.wire(n);
                    self.replies
                        .push_back((done, out.get(..n).unwrap_or(&[]).to_vec()));
                }
            }
        }
    }

    fn write_replies(&mut self, now: f64) {
        while let Some((due, _)) = self.replies.front() {
            if *due > now {
                break;
            }
            let Some((_, bytes)) = self.replies.pop_front() else {
                break;
            };
            let out = mangle(
                &bytes,
                self.faults.tx_drop,
                self.faults.tx_corrupt,
                &mut self.rng,
                &mut self.injected.tx_dropped,
                &mut self.injected.tx_corrupted,
            );
            let Some(p) = self.pty.as_mut() else { return };
            match p.master.write(&out) {
                Ok(n) => {
                    self.line.tx_bytes += n as u64;
                    self.line.tx_overflow += (out.len() - n) as u64;
                    self.line.replies_sent += 1;
                }
                Err(_) => self.line.tx_overflow += out.len() as u64,
            }
        }
    }

    fn serve_control(&mut self) {
        let mut pending = Vec::new();
        if let Some(rx) = &self.control {
            while let Ok(req) = rx.try_recv() {
                pending.push(req);
            }
        }
        for req in pending {
            let answer = self.control_command(req.command);
            let _ = req.reply.send(answer);
        }
    }

    fn control_command(&mut self, cmd: ControlCommand) -> String {
        let now = self.sim_now();
        match cmd {
            ControlCommand::State => self.state_json().to_string(),
            ControlCommand::Fault(spec) => match self.faults.merge(&spec, now) {
                Ok(()) => "ok".into(),
                Err(e) => format!("error: {e}"),
            },
            ControlCommand::Disconnect(d) => {
                if self.pty.is_some() {
                    self.disconnect(now + d);
                    "ok".into()
                } else {
                    "error: already disconnected".into()
                }
            }
            ControlCommand::Estop(on) => {
                self.device.set_estop(on);
                "ok".into()
            }
            ControlCommand::Chest(c) => {
                self.device
                    .plant_mut()
                    .set_chest(c.map(crate::chest::ChestModel::tsitlik));
                "ok".into()
            }
            ControlCommand::Quit => {
                self.quit = true;
                "ok".into()
            }
            ControlCommand::Invalid(e) => format!("error: {e}"),
        }
    }

    /// The true plant and drive state as JSON (the control socket's `state`).
    pub fn state_json(&self) -> serde_json::Value {
        let d = &self.device;
        let p = d.plant();
        let v3 = |v: nalgebra::Vector3<f64>| [v.x, v.y, v.z];
        let pos = p.platform_position().map(v3);
        let dec = self.decoder.stats();
        serde_json::json!({
            "time_s": p.time(),
            "wall_s": self.start.elapsed().as_secs_f64(),
            "screw_angles_rad": v3(p.screw_angles()),
            "screw_rates_rad_s": v3(p.screw_rates()),
            "torques_nm": v3(p.torque()),
            "platform_position_m": pos,
            "platform_velocity_m_s": p.platform_velocity().map(v3),
            "chest_force_n": p.chest_force(),
            "chest_depth_m": p.chest_depth(),
            "locked": p.locked(),
            "at_end_stop": p.at_end_stop(),
            "enabled": d.enabled(),
            "watchdog": d.watchdog_tripped(),
            "watchdog_timeout_us": d.watchdog_timeout_us(),
            "estop": d.estop(),
            "status_bits": d.status().bits(),
            "plant_fault": p.fault().map(|e| e.to_string()),
            "link_connected": self.pty.is_some(),
            "stalled": self.faults.stalled(p.time()),
            "requests": d.counters().requests,
            "replies": d.counters().replies,
            "nacks": d.counters().nacks,
            "ignored_frames": d.counters().ignored,
            "rx_bytes": self.line.rx_bytes,
            "tx_bytes": self.line.tx_bytes,
            "tx_overflow_bytes": self.line.tx_overflow,
            "replies_sent": self.line.replies_sent,
            "reconnects": self.line.reconnects,
            "rx_frames_ok": dec.frames_ok,
            "rx_decode_errors": dec.errors(),
            "rx_garbage_bytes": dec.garbage_bytes_skipped,
            "injected": {
                "tx_dropped": self.injected.tx_dropped,
                "tx_corrupted": self.injected.tx_corrupted,
                "rx_dropped": self.injected.rx_dropped,
                "rx_corrupted": self.injected.rx_corrupted,
                "stalled_requests": self.injected.stalled_requests,
                "disconnects": self.injected.disconnects,
            },
            "max_loop_wall_s": self.max_loop_wall_s,
            "slip_s": self.slip_s,
            "speed": self.config.speed,
        })
    }
}
