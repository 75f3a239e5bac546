//! The recorder's live view for Foxglove: its WebSocket protocol v1 (subprotocol
//! `foxglove.websocket.v1`), the part a viewer needs. Every topic the recorder records is a
//! channel (encoding `cdr`, schema the type's ros2msg definition, as in the bag), and every
//! message goes out as received — the CDR bytes with their encapsulation header — stamped
//! with its receive time. A subscriber of a latched topic (transient local: /robot_description,
//! /tf_static, /cpr/status, …) gets its last message at once, as a late DDS reader would.
//!
//! Server → client: `serverInfo`, `advertise` (on connection and for each new topic),
//! `status` (a request it cannot serve), message data (opcode 0x01, little-endian). Client →
//! server: `subscribe`, `unsubscribe`; other requests are answered with a `status` warning.
//!
//! The recorder never waits on a viewer: messages reach the hub through a bounded queue
//! (full: the message is not shown, and counted), and a viewer whose socket does not take a
//! message within [`WRITE_TIMEOUT`] is disconnected.

use super::websocket::{self, opcode};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{channel, sync_channel, Receiver, RecvTimeoutError, Sender, SyncSender};
use std::sync::Arc;
use std::time::Duration;

/// The subprotocol of the Foxglove WebSocket protocol v1.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// A viewer's socket must take each message within this time.
pub const WRITE_TIMEOUT: Duration = Duration::from_millis(200);
/// Opcode of a message-data frame.
const MESSAGE_DATA: u8 = 0x01;

/// A recorded topic, announced to viewers as a channel.
#[derive(Debug, Clone)]
pub struct LiveTopic {
    /// The recorder's topic index; also the channel id.
    pub index: u16,
    pub name: String,
    /// e.g. `sensor_msgs/msg/JointState`.
    pub type_name: String,
    /// The ros2msg definition (with its dependencies, as in the bag's schema).
    pub schema: String,
    /// Transient local: a new subscriber gets the last message.
    pub latched: bool,
}

enum Control {
    Topic(LiveTopic),
    Connected(u64, TcpStream),
    Request(u64, Value),
    Pong(u64, Vec<u8>),
    Gone(u64),
}

struct Message {
    index: u16,
    log_time_ns: u64,
    data: Vec<u8>,
}

/// The live view's handle on the recorder's side.
pub struct LiveServer {
    control: Sender<Control>,
    messages: SyncSender<Message>,
    address: SocketAddr,
    dropped: Arc<AtomicU64>,
}

impl LiveServer {
    /// Binds `address` and starts the accepting and the serving threads; `queue` messages
    /// may wait for the hub.
    pub fn start(address: SocketAddr, queue: usize) -> io::Result<LiveServer> {
        let listener = TcpListener::bind(address)?;
        let address = listener.local_addr()?;
        let (control, control_rx) = channel();
        let (messages, messages_rx) = sync_channel(queue);
        let accepting = control.clone();
        std::thread::Builder::new()
            .name("foxglove-accept".into())
            .spawn(move || accept_loop(listener, accepting))?;
        std::thread::Builder::new()
            .name("foxglove-hub".into())
            .spawn(move || Hub::default().run(control_rx, messages_rx))?;
        Ok(LiveServer {
            control,
            messages,
            address,
            dropped: Arc::new(AtomicU64::new(0)),
        })
    }

    /// Where it listens.
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// A new recorded topic.
    pub fn topic(&self, topic: LiveTopic) {
        let _ = self.control.send(Control::Topic(topic));
    }

    /// A received message of topic `index` (never waits).
    pub fn message(&self, index: u16, log_time_ns: u64, data: &[u8]) {
        let message = Message {
            index,
            log_time_ns,
            data: data.to_vec(),
        };
        if self.messages.try_send(message).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Messages not shown because the hub was behind.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

fn accept_loop(listener: TcpListener, control: Sender<Control>) {
    let mut next_id = 0u64;
    for stream in listener.incoming() {
        let Ok(mut stream) = stream else { continue };
        let _ = stream.set_nodelay(true);
        let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
        if websocket::accept(&mut stream, SUBPROTOCOL).is_err() {
            continue;
        }
        let _ = stream.set_read_timeout(None);
        let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
        next_id += 1;
        let id = next_id;
        let Ok(reading) = stream.try_clone() else {
            continue;
        };
        if control.send(Control::Connected(id, stream)).is_err() {
            return;
        }
        let requests = control.clone();
        let _ = std::thread::Builder::new()
            .name(format!("foxglove-client-{id}"))
            .spawn(move || read_loop(id, reading, requests));
    }
}

/// Reads one viewer's requests until it closes or breaks the protocol.
fn read_loop(id: u64, mut stream: TcpStream, control: Sender<Control>) {
    let mut messages = websocket::MessageReader::default();
    while let Ok(m) = messages.read(&mut stream) {
        let sent = match m.opcode {
            opcode::TEXT => match serde_json::from_slice::<Value>(&m.payload) {
                Ok(request) => control.send(Control::Request(id, request)),
                Err(_) => control.send(Control::Request(id, json!({"op": "invalid JSON"}))),
            },
            opcode::PING => control.send(Control::Pong(id, m.payload)),
            opcode::CLOSE => break,
            _ => Ok(()),
        };
        if sent.is_err() {
            return;
        }
    }
    let _ = control.send(Control::Gone(id));
}

struct Channel {
    topic: LiveTopic,
    last: Option<(u64, Vec<u8>)>,
}

struct Client {
    stream: TcpStream,
    /// channel id → subscription id.
    subscriptions: BTreeMap<u32, u32>,
}

#[derive(Default)]
struct Hub {
    channels: BTreeMap<u32, Channel>,
    clients: BTreeMap<u64, Client>,
}

fn advertisement(topic: &LiveTopic) -> Value {
    json!({
        "id": u32::from(topic.index),
        "topic": topic.name,
        "encoding": "cdr",
        "schemaName": topic.type_name,
        "schema": topic.schema,
        "schemaEncoding": "ros2msg",
    })
}

fn data_frame(subscription: u32, log_time_ns: u64, data: &[u8]) -> Vec<u8> {
    let mut payload = Vec::with_capacity(13 + data.len());
    payload.push(MESSAGE_DATA);
    payload.extend_from_slice(&subscription.to_le_bytes());
    payload.extend_from_slice(&log_time_ns.to_le_bytes());
    payload.extend_from_slice(data);
    websocket::frame(opcode::BINARY, &payload)
}

impl Hub {
    /// Serves until the recorder's [`LiveServer`] is gone.
    fn run(mut self, control: Receiver<Control>, messages: Receiver<Message>) {
        loop {
            while let Ok(c) = control.try_recv() {
                self.control(c);
            }
            match messages.recv_timeout(Duration::from_millis(20)) {
                Ok(m) => self.message(m),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return,
            }
        }
    }

    /// Sends `frame` to client `id`; a client that fails is dropped.
    fn send(&mut self, id: u64, frame: &[u8]) {
        use std::io::Write;
        let failed = match self.clients.get_mut(&id) {
            Some(c) => c.stream.write_all(frame).is_err(),
            None => false,
        };
        if failed {
            if let Some(c) = self.clients.remove(&id) {
                let _ = c.stream.shutdown(std::net::Shutdown::Both);
            }
        }
    }

    fn send_json(&mut self, id: u64, value: &Value) {
        let frame = websocket::frame(opcode::TEXT, value.to_string().as_bytes());
        self.send(id, &frame);
    }

    fn warn(&mut self, id: u64, message: String) {
        self.send_json(id, &json!({"op": "status", "level": 1, "message": message}));
    }

    fn control(&mut self, c: Control) {
        match c {
            Control::Topic(topic) => {
                let ad = json!({"op": "advertise", "channels": [advertisement(&topic)]});
                self.channels
                    .insert(u32::from(topic.index), Channel { topic, last: None });
                let ids: Vec<u64> = self.clients.keys().copied().collect();
                for id in ids {
                    self.send_json(id, &ad);
                }
            }
            Control::Connected(id, stream) => {
                self.clients.insert(
                    id,
                    Client {
                        stream,
                        subscriptions: BTreeMap::new(),
                    },
                );
                self.send_json(
                    id,
                    &json!({
                        "op": "serverInfo",
                        "name": "cpr-recorder",
                        "capabilities": [],
                        "metadata": {"source": "cpr-recorder live view"},
                        "sessionId": format!("{}", std::process::id()),
                    }),
                );
                let channels: Vec<Value> = self
                    .channels
                    .values()
                    .map(|c| advertisement(&c.topic))
                    .collect();
                self.send_json(id, &json!({"op": "advertise", "channels": channels}));
            }
            Control::Request(id, request) => self.request(id, &request),
            Control::Pong(id, payload) => {
                let frame = websocket::frame(opcode::PONG, &payload);
                self.send(id, &frame);
            }
            Control::Gone(id) => {
                self.clients.remove(&id);
            }
        }
    }

    fn request(&mut self, id: u64, request: &Value) {
        match request["op"].as_str() {
            Some("subscribe") => {
                let wanted: Vec<(u32, u32)> = request["subscriptions"]
                    .as_array()
                    .map(|a| {
                        a.iter()
                            .filter_map(|s| {
                                Some((s["id"].as_u64()? as u32, s["channelId"].as_u64()? as u32))
                            })
                            .collect()
                    })
                    .unwrap_or_default();
                for (subscription, channel) in wanted {
                    let Some(c) = self.channels.get(&channel) else {
                        self.warn(id, format!("subscribe: no channel {channel}"));
                        continue;
                    };
                    let latched = c
                        .last
                        .as_ref()
                        .filter(|_| c.topic.latched)
                        .map(|(t, data)| data_frame(subscription, *t, data));
                    if let Some(client) = self.clients.get_mut(&id) {
                        client.subscriptions.insert(channel, subscription);
                    }
                    if let Some(frame) = latched {
                        self.send(id, &frame);
                    }
                }
            }
            Some("unsubscribe") => {
                let ids: Vec<u32> = request["subscriptionIds"]
                    .as_array()
                    .map(|a| {
                        a.iter()
                            .filter_map(|v| v.as_u64())
                            .map(|v| v as u32)
                            .collect()
                    })
                    .unwrap_or_default();
                if let Some(client) = self.clients.get_mut(&id) {
                    client.subscriptions.retain(|_, s| !ids.contains(s));
                }
            }
            other => self.warn(
                id,
                format!("{other:?}: not served (this server streams the recorded topics only)"),
            ),
        }
    }

    fn message(&mut self, m: Message) {
        let channel = u32::from(m.index);
        let targets: Vec<(u64, u32)> = self
            .clients
            .iter()
            .filter_map(|(id, c)| c.subscriptions.get(&channel).map(|s| (*id, *s)))
            .collect();
        for (id, subscription) in targets {
            let frame = data_frame(subscription, m.log_time_ns, &m.data);
            self.send(id, &frame);
        }
        if let Some(c) = self.channels.get_mut(&channel) {
            c.last = Some((m.log_time_ns, m.data));
        }
    }
}
