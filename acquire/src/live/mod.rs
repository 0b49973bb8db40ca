//! Watching a recording live: one TCP port serves the Foxglove WebSocket protocol
//! (`foxglove.websocket.v1`, for Foxglove and Lichtblick) and a self-contained live page
//! (`GET /`), from a [`Hub`] that the recording's sink feeds through a [`LiveTap`].
//!
//! The file path never waits on the live path: the sink hands each message that some
//! viewer subscribed to (one atomic load per message when none did) to every such
//! viewer's bounded queue ([`CLIENT_QUEUE`] messages); a viewer that falls behind loses
//! its oldest messages, counted and reported to it (a Foxglove `status` message, the
//! page shows it), never the recorder. Each connection has its own thread; at most
//! [`MAX_CONNECTIONS`] are served at once, more are answered `503` and closed.
//!
//! The only request that writes is `POST /mark?token=T` (the operator's text in the
//! body): the mark goes on `/events` in the MCAP file, written by the sink on its own
//! thread. The token is printed at start (or given with `--live-token`).
//!
//! ```no_run
//! # fn main() -> hydrobench_acquire::Result<()> {
//! use hydrobench_acquire::live::{Hub, Server};
//! let server = Server::bind("127.0.0.1:0".parse().expect("address"))?;
//! let hub = Hub::new(Default::default(), Vec::new(), "secret".into());
//! println!("live on http://{}/", server.addr());
//! server.serve(hub.clone())?;
//! // sink.set_tap(Box::new(hydrobench_acquire::live::LiveTap::new(hub)));
//! # Ok(()) }
//! ```

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Duration;

use crate::{Error, Result};
use hydrobench_can::decode::Decoder;
use hydrobench_store::sink::{ChannelInfo, Counters, Tap};

mod client;
mod http;

/// Messages one viewer's queue holds (4 s of the stand's ~1,100 decoded messages/s).
pub const CLIENT_QUEUE: usize = 4096;
/// Connections (pages, WebSocket viewers, requests) served at once.
pub const MAX_CONNECTIONS: usize = 64;
/// Channel ids that can be streamed (the recording's ids count from 1; the stand has ~10).
const MAX_CHANNEL_ID: usize = 1024;
/// Longest operator mark text \[bytes\].
pub const MAX_MARK_BYTES: usize = 1024;
/// The last cycles the live page is given (`GET /cycles`).
pub const CYCLES_KEPT: usize = 100;

/// One signal of the stand as the page shows it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SignalView {
    /// The decoded topic it is in.
    pub topic: String,
    /// DBC signal name (the key in the message's JSON).
    pub name: String,
    /// Unit of the value.
    pub unit: String,
    /// Role key (`p_piston`, `phi`), if any.
    pub role: Option<String>,
}

impl SignalView {
    /// The signals of every DBC message of `decoder`.
    pub fn of(decoder: &Decoder) -> Vec<SignalView> {
        decoder
            .messages()
            .iter()
            .flat_map(|m| {
                m.signals.iter().map(move |s| SignalView {
                    topic: format!("{}{}", hydrobench_store::sink::DECODED_TOPIC_PREFIX, m.name),
                    name: s.name.clone(),
                    unit: s.unit.clone(),
                    role: s.role.map(|r| r.key().to_owned()),
                })
            })
            .collect()
    }
}

/// A queued item for one viewer.
enum Item {
    /// Message data of subscription `sub` at `log_time`.
    Data {
        sub: u32,
        log_time: u64,
        data: Arc<[u8]>,
    },
}

/// One viewer's state, shared between the sink (producer) and its connection thread.
#[derive(Default)]
struct Queue {
    items: VecDeque<Item>,
    /// Messages dropped because the viewer fell behind.
    dropped: u64,
    /// Subscription ids per channel id.
    subs: HashMap<u16, Vec<u32>>,
    /// Channels added since the connection thread last looked (to advertise).
    new_channels: Vec<ChannelInfo>,
    closed: bool,
}

struct Viewer {
    queue: Mutex<Queue>,
    ready: Condvar,
}

/// The live cycles for the page: the last [`CYCLES_KEPT`] `/cycles` messages as written.
#[derive(Default)]
struct CycleBoard {
    /// A cycle watch runs (the stand maps the roles it needs).
    watching: bool,
    seal_wear_decrement: f64,
    relief_mpa: f64,
    /// Cycles published so far.
    total: usize,
    /// The last messages (JSON text), oldest first.
    messages: VecDeque<String>,
}

/// The live state the sink feeds and the server reads: channels, viewers, the latest
/// status, the last cycles, the marks waiting to be written.
pub struct Hub {
    channels: Mutex<Vec<ChannelInfo>>,
    /// Subscriptions per channel id (over all viewers).
    subscribed: Vec<AtomicU32>,
    viewers: Mutex<Vec<Arc<Viewer>>>,
    marks: Mutex<Vec<String>>,
    status: Mutex<String>,
    cycles: Mutex<CycleBoard>,
    run: BTreeMap<String, String>,
    signals: Vec<SignalView>,
    token: String,
    connections: AtomicUsize,
    /// Messages dropped for slow viewers, all viewers.
    dropped: AtomicU64,
}

/// Locks `m`, also when a thread panicked holding it (the data is counters and queues).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Hub {
    /// A hub for a run with metadata `run`, the stand's `signals`, the mark `token`.
    pub fn new(run: BTreeMap<String, String>, signals: Vec<SignalView>, token: String) -> Arc<Hub> {
        Arc::new(Hub {
            channels: Mutex::new(Vec::new()),
            subscribed: (0..=MAX_CHANNEL_ID).map(|_| AtomicU32::new(0)).collect(),
            viewers: Mutex::new(Vec::new()),
            marks: Mutex::new(Vec::new()),
            status: Mutex::new("{}".into()),
            cycles: Mutex::new(CycleBoard::default()),
            run,
            signals,
            token,
            connections: AtomicUsize::new(0),
            dropped: AtomicU64::new(0),
        })
    }

    /// The run metadata shown to viewers.
    pub fn run(&self) -> &BTreeMap<String, String> {
        &self.run
    }

    /// Publishes the recorder's state for `GET /status` (about every 200 ms).
    pub fn publish_status(&self, frames: u64, rate: f64, counters: Option<&Counters>) {
        let c = counters.cloned().unwrap_or_default();
        let unknown: Vec<String> = c
            .unknown_ids
            .iter()
            .map(|&k| {
                if k & 1 << 31 != 0 {
                    format!("{:08X}", k & 0x1FFF_FFFF)
                } else {
                    format!("{k:03X}")
                }
            })
            .collect();
        let status = serde_json::json!({
            "frames": frames,
            "rate_hz": if rate.is_finite() { rate } else { 0.0 },
            "kernel_drops": c.kernel_drops.iter().sum::<u64>(),
            "error_frames": c.error_frames,
            "bus_off": c.bus_off,
            "unknown_id_frames": c.unknown_id_frames,
            "unknown_ids": unknown,
            "values": {"valid": c.values[0], "error": c.values[1], "not_available": c.values[2], "out_of_range": c.values[3]},
            "viewers": lock(&self.viewers).len(),
            "live_dropped": self.dropped.load(Ordering::Relaxed),
        });
        *lock(&self.status) = status.to_string();
    }

    fn status_json(&self) -> String {
        lock(&self.status).clone()
    }

    /// A cycle watch runs with these limits (the seal-wear log decrement, the relief
    /// setting \[MPa\]), for `GET /cycles`.
    pub fn set_cycle_limits(&self, seal_wear_decrement: f64, relief_mpa: f64) {
        let mut b = lock(&self.cycles);
        b.watching = true;
        b.seal_wear_decrement = seal_wear_decrement;
        b.relief_mpa = relief_mpa;
    }

    /// A cycle as written on `/cycles` (one JSON object), for `GET /cycles`.
    pub fn publish_cycle(&self, message: &str) {
        let mut b = lock(&self.cycles);
        b.total += 1;
        if b.messages.len() >= CYCLES_KEPT {
            b.messages.pop_front();
        }
        b.messages.push_back(message.to_owned());
    }

    /// `GET /cycles`: `{"watching", "seal_wear_decrement", "relief_mpa", "total",
    /// "cycles": [the last /cycles messages, oldest first]}`.
    fn cycles_json(&self) -> String {
        let b = lock(&self.cycles);
        let head = serde_json::json!({
            "watching": b.watching,
            "seal_wear_decrement": b.seal_wear_decrement,
            "relief_mpa": b.relief_mpa,
            "total": b.total,
        })
        .to_string();
        let list: Vec<&str> = b.messages.iter().map(String::as_str).collect();
        // the messages are JSON objects already: spliced in, not parsed again
        format!(
            "{},\"cycles\":[{}]}}",
            head.trim_end_matches('}'),
            list.join(",")
        )
    }

    /// `GET /info`: the run metadata as people read it (long decimals rounded as in the
    /// report, [`hydrobench_model::bench::metadata_for_people`]; serverInfo keeps the exact
    /// text) and the signals.
    fn info_json(&self) -> String {
        let run: BTreeMap<&str, String> = self
            .run
            .iter()
            .map(|(k, v)| (k.as_str(), hydrobench_model::bench::metadata_for_people(v)))
            .collect();
        serde_json::json!({"run": run, "signals": self.signals}).to_string()
    }

    /// Queues an operator mark (the sink writes it on `/events`); `false` when the token
    /// is wrong.
    fn mark(&self, token: &str, text: &str) -> bool {
        if token != self.token {
            return false;
        }
        lock(&self.marks).push(text.to_owned());
        true
    }

    fn add_channel(&self, c: &ChannelInfo) {
        let mut channels = lock(&self.channels);
        if channels.iter().any(|x| x.id == c.id) {
            return;
        }
        channels.push(c.clone());
        for v in lock(&self.viewers).iter() {
            lock(&v.queue).new_channels.push(c.clone());
            v.ready.notify_one();
        }
    }

    fn channel(&self, id: u16) -> Option<ChannelInfo> {
        lock(&self.channels).iter().find(|c| c.id == id).cloned()
    }

    fn wants(&self, channel: u16) -> bool {
        self.subscribed
            .get(usize::from(channel))
            .is_some_and(|n| n.load(Ordering::Relaxed) > 0)
    }

    /// Hands a message to every viewer subscribed to its channel.
    fn publish(&self, channel: u16, log_time: u64, data: &[u8]) {
        let data: Arc<[u8]> = Arc::from(data);
        for v in lock(&self.viewers).iter() {
            let mut q = lock(&v.queue);
            let Some(subs) = q.subs.get(&channel) else {
                continue;
            };
            let subs = subs.clone();
            for sub in subs {
                if q.items.len() >= CLIENT_QUEUE {
                    q.items.pop_front();
                    q.dropped += 1;
                    self.dropped.fetch_add(1, Ordering::Relaxed);
                }
                q.items.push_back(Item::Data {
                    sub,
                    log_time,
                    data: Arc::clone(&data),
                });
            }
            drop(q);
            v.ready.notify_one();
        }
    }

    fn add_viewer(&self) -> Arc<Viewer> {
        let v = Arc::new(Viewer {
            queue: Mutex::new(Queue::default()),
            ready: Condvar::new(),
        });
        lock(&self.viewers).push(Arc::clone(&v));
        v
    }

    fn remove_viewer(&self, v: &Arc<Viewer>) {
        lock(&self.viewers).retain(|x| !Arc::ptr_eq(x, v));
        let mut q = lock(&v.queue);
        for (ch, subs) in q.subs.drain() {
            if let Some(n) = self.subscribed.get(usize::from(ch)) {
                n.fetch_sub(subs.len() as u32, Ordering::Relaxed);
            }
        }
        q.closed = true;
    }

    /// Subscribes `sub` of viewer `v` to `channel`.
    fn subscribe(&self, v: &Viewer, sub: u32, channel: u16) {
        lock(&v.queue).subs.entry(channel).or_default().push(sub);
        if let Some(n) = self.subscribed.get(usize::from(channel)) {
            n.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Ends subscription `sub` of viewer `v`; `false` when it has none of that id.
    fn unsubscribe(&self, v: &Viewer, sub: u32) -> bool {
        let mut q = lock(&v.queue);
        let mut found = None;
        for (ch, subs) in q.subs.iter_mut() {
            if let Some(i) = subs.iter().position(|&s| s == sub) {
                subs.remove(i);
                found = Some(*ch);
                break;
            }
        }
        let Some(ch) = found else {
            return false;
        };
        if q.subs.get(&ch).is_some_and(|s| s.is_empty()) {
            q.subs.remove(&ch);
        }
        q.items.retain(|Item::Data { sub: s, .. }| *s != sub);
        if let Some(n) = self.subscribed.get(usize::from(ch)) {
            n.fetch_sub(1, Ordering::Relaxed);
        }
        true
    }
}

/// The sink's side of a [`Hub`] (see [`hydrobench_store::sink::McapSink::set_tap`]).
pub struct LiveTap {
    hub: Arc<Hub>,
}

impl LiveTap {
    /// A tap feeding `hub`.
    pub fn new(hub: Arc<Hub>) -> LiveTap {
        LiveTap { hub }
    }
}

impl Tap for LiveTap {
    fn channel(&mut self, channel: &ChannelInfo) {
        self.hub.add_channel(channel);
    }
    fn wants(&self, channel: u16) -> bool {
        self.hub.wants(channel)
    }
    fn message(&mut self, channel: u16, log_time: u64, data: &[u8]) {
        self.hub.publish(channel, log_time, data);
    }
    fn take_marks(&mut self) -> Vec<String> {
        std::mem::take(&mut *lock(&self.hub.marks))
    }
}

/// `--live PORT` or `--live ADDR:PORT`: the address to listen on (`PORT` alone binds
/// 127.0.0.1).
pub fn parse_addr(text: &str) -> Result<SocketAddr> {
    let t = text.trim();
    if let Ok(port) = t.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    t.parse::<SocketAddr>().map_err(|_| {
        Error::Live(format!(
            "--live {text:?}: expected PORT or ADDR:PORT, e.g. 8765 or 127.0.0.1:8765"
        ))
    })
}

/// The live server: a listening port ([`Server::bind`], before the recording starts, so
/// that a port in use fails at once), then an accept thread and a thread per connection
/// ([`Server::serve`]).
pub struct Server {
    listener: TcpListener,
    addr: SocketAddr,
}

impl Server {
    /// Listens on `addr`.
    pub fn bind(addr: SocketAddr) -> Result<Server> {
        let listener = TcpListener::bind(addr).map_err(|e| Error::LiveIo {
            context: format!("--live {addr}: cannot listen"),
            source: e,
        })?;
        let addr = listener.local_addr().map_err(|e| Error::LiveIo {
            context: format!("--live {addr}: local address"),
            source: e,
        })?;
        Ok(Server { listener, addr })
    }

    /// The address it listens on (the port the OS chose for port 0).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serves `hub` until the process ends.
    pub fn serve(self, hub: Arc<Hub>) -> Result<()> {
        let listener = self.listener;
        std::thread::Builder::new()
            .name("live-accept".into())
            .spawn(move || accept_loop(&listener, &hub))
            .map_err(|e| Error::LiveIo {
                context: "starting the live server thread".into(),
                source: e,
            })?;
        Ok(())
    }
}

fn accept_loop(listener: &TcpListener, hub: &Arc<Hub>) {
    for stream in listener.incoming() {
        let Ok(stream) = stream else {
            // EMFILE and the like: wait instead of spinning
            std::thread::sleep(Duration::from_millis(20));
            continue;
        };
        if hub.connections.fetch_add(1, Ordering::AcqRel) >= MAX_CONNECTIONS {
            hub.connections.fetch_sub(1, Ordering::AcqRel);
            http::refuse(stream);
            continue;
        }
        let conn_hub = Arc::clone(hub);
        let spawned = std::thread::Builder::new()
            .name("live-conn".into())
            .spawn(move || {
                serve(stream, &conn_hub);
                conn_hub.connections.fetch_sub(1, Ordering::AcqRel);
            });
        if spawned.is_err() {
            // the thread never ran (its stream was closed with the closure)
            hub.connections.fetch_sub(1, Ordering::AcqRel);
        }
    }
}

/// One connection: an HTTP request, or a WebSocket upgrade to the Foxglove protocol.
fn serve(stream: TcpStream, hub: &Arc<Hub>) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
    let _ = stream.set_write_timeout(Some(Duration::from_secs(5)));
    let mut stream = stream;
    let Some(req) = http::read_request(&mut stream) else {
        return;
    };
    if req.is_websocket() {
        client::run(stream, &req, hub);
    } else {
        http::respond(stream, &req, hub);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_port_alone_binds_loopback_only() {
        let a = parse_addr("8765").expect("port");
        assert_eq!(a, SocketAddr::from(([127, 0, 0, 1], 8765)));
        let a = parse_addr("0.0.0.0:9000").expect("addr");
        assert!(!a.ip().is_loopback());
        assert_eq!(parse_addr("[::1]:5").expect("v6").port(), 5);
        for bad in ["", "localhost:port", "70000", "1.2.3:4"] {
            let e = parse_addr(bad).expect_err(bad).to_string();
            assert!(e.contains("expected PORT or ADDR:PORT"), "{bad}: {e}");
        }
    }

    #[test]
    fn a_full_viewer_queue_drops_its_oldest_messages_and_counts_them() {
        let hub = Hub::new(BTreeMap::new(), Vec::new(), "t".into());
        hub.add_channel(&ChannelInfo {
            id: 1,
            topic: "/decoded/X".into(),
            encoding: "json".into(),
            schema_name: "X".into(),
            schema_encoding: "jsonschema".into(),
            schema: "{}".into(),
        });
        let v = hub.add_viewer();
        assert!(!hub.wants(1));
        hub.subscribe(&v, 7, 1);
        assert!(hub.wants(1));
        let n = CLIENT_QUEUE as u64 + 10;
        for t in 0..n {
            hub.publish(1, t, b"{}");
        }
        {
            let q = lock(&v.queue);
            assert_eq!(q.items.len(), CLIENT_QUEUE);
            assert_eq!(q.dropped, 10);
            let Some(Item::Data { log_time, sub, .. }) = q.items.front() else {
                panic!("empty queue");
            };
            assert_eq!((*log_time, *sub), (10, 7), "the oldest 10 went");
        }
        assert!(hub.unsubscribe(&v, 7));
        assert!(!hub.wants(1));
        assert!(lock(&v.queue).items.is_empty());
        assert!(!hub.unsubscribe(&v, 7));
        hub.remove_viewer(&v);
        assert!(lock(&hub.viewers).is_empty());
    }
}
