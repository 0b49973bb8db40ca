//! One WebSocket viewer speaking the Foxglove WebSocket protocol
//! (<https://github.com/foxglove/ws-protocol>, subprotocol `foxglove.websocket.v1`):
//! the server sends `serverInfo` and `advertise` (the recording's channels and JSON
//! schemas, more as interfaces appear), answers `subscribe` / `unsubscribe`, and sends
//! each subscribed message as a binary `Message Data` frame: opcode `0x01`, `u32`
//! subscription id, `u64` log time \[ns\], the message's bytes as the MCAP file holds them
//! (all little-endian).
//!
//! What a viewer sends that the protocol does not allow here (bad JSON, an unknown `op`,
//! an unknown channel, a duplicate subscription id, binary frames) is answered with a
//! `status` message of level error and otherwise ignored; a frame over
//! [`MAX_CLIENT_MESSAGE`] ends the connection. None of it reaches the recorder.

use std::net::TcpStream;
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tungstenite::protocol::{Role, WebSocketConfig};
use tungstenite::{Message, WebSocket};

use super::http::{Request, send};
use super::{Hub, Item, Viewer, lock};
use hydrobench_store::sink::ChannelInfo;

/// The subprotocol.
pub(super) const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// Longest message a viewer may send [bytes] (a subscribe of every channel is < 4 KiB).
pub(super) const MAX_CLIENT_MESSAGE: usize = 64 * 1024;
/// Bytes of frames waiting for a slow socket before messages are dropped instead.
const MAX_WRITE_BUFFER: usize = 1 << 20;
/// Subscriptions one viewer may hold (the stand has ~10 channels): bounds the work a
/// viewer can cause on the recorder's thread.
pub(super) const MAX_SUBSCRIPTIONS: usize = 64;
/// A viewer's messages are sent in batches at most this often: a strip chart needs no
/// lower latency, and one write per batch instead of per message keeps a subscribed
/// viewer's cost to a few system calls per second.
const BATCH: Duration = Duration::from_millis(20);
/// Opcode of a Message Data frame.
const MESSAGE_DATA: u8 = 0x01;

/// Status levels of the protocol.
const INFO: u8 = 0;
const WARNING: u8 = 1;
const ERROR: u8 = 2;

/// Completes the handshake (the subprotocol is required) and serves the viewer until it
/// goes away.
pub(super) fn run(mut stream: TcpStream, req: &Request, hub: &Arc<Hub>) {
    let offered = req
        .header("sec-websocket-protocol")
        .is_some_and(|v| v.split(',').any(|p| p.trim() == SUBPROTOCOL));
    let Some(key) = req.header("sec-websocket-key") else {
        return send(
            &mut stream,
            "400 Bad Request",
            "text/plain",
            b"Sec-WebSocket-Key missing\n",
        );
    };
    if !offered {
        return send(
            &mut stream,
            "400 Bad Request",
            "text/plain",
            format!("this server speaks the WebSocket subprotocol {SUBPROTOCOL} only\n").as_bytes(),
        );
    }
    let accept = tungstenite::handshake::derive_accept_key(key.as_bytes());
    let head = format!(
        "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: {accept}\r\nSec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n"
    );
    if std::io::Write::write_all(&mut stream, head.as_bytes()).is_err()
        || stream.set_nonblocking(true).is_err()
    {
        return;
    }
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_CLIENT_MESSAGE))
        .max_frame_size(Some(MAX_CLIENT_MESSAGE))
        .max_write_buffer_size(MAX_WRITE_BUFFER);
    let ws = WebSocket::from_partially_read(stream, req.rest.clone(), Role::Server, Some(config));
    let viewer = hub.add_viewer();
    let mut session = Session {
        ws,
        hub,
        viewer: &viewer,
        reported_drops: 0,
        last_report: Instant::now(),
        last_batch: Instant::now(),
    };
    session.serve();
    hub.remove_viewer(&viewer);
}

struct Session<'a> {
    ws: WebSocket<TcpStream>,
    hub: &'a Arc<Hub>,
    viewer: &'a Arc<Viewer>,
    reported_drops: u64,
    last_report: Instant,
    last_batch: Instant,
}

/// How a step of the session ended.
enum Flow {
    Go,
    End,
}

fn channel_json(c: &ChannelInfo) -> Value {
    json!({
        "id": c.id,
        "topic": c.topic,
        "encoding": c.encoding,
        "schemaName": c.schema_name,
        "schema": c.schema,
        "schemaEncoding": c.schema_encoding,
    })
}

impl Session<'_> {
    fn serve(&mut self) {
        let info = json!({
            "op": "serverInfo",
            "name": concat!("hydrobench-acquire ", env!("CARGO_PKG_VERSION")),
            "capabilities": [],
            "supportedEncodings": [],
            "metadata": self.hub.run(),
            "sessionId": self.hub.run().get("started_unix_ns").cloned().unwrap_or_default(),
        });
        let channels: Vec<Value> = lock(&self.hub.channels).iter().map(channel_json).collect();
        let advertise = json!({"op": "advertise", "channels": channels});
        if self.text(&info).is_err() || self.text(&advertise).is_err() {
            return;
        }
        loop {
            if matches!(self.read_all(), Flow::End) || matches!(self.write_all(), Flow::End) {
                let _ = self.ws.close(None);
                let _ = self.ws.flush();
                return;
            }
        }
    }

    /// Queues a JSON text message.
    fn text(&mut self, v: &Value) -> Result<(), ()> {
        match self.ws.write(Message::text(v.to_string())) {
            Ok(()) => Ok(()),
            Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => Ok(()),
            Err(_) => Err(()),
        }
    }

    fn status(&mut self, level: u8, message: &str) -> Flow {
        match self.text(&json!({"op": "status", "level": level, "message": message})) {
            Ok(()) => Flow::Go,
            Err(()) => Flow::End,
        }
    }

    /// Handles what the viewer sent.
    fn read_all(&mut self) -> Flow {
        loop {
            match self.ws.read() {
                Ok(Message::Text(t)) => {
                    if matches!(self.handle(t.as_str()), Flow::End) {
                        return Flow::End;
                    }
                }
                Ok(Message::Binary(_)) => {
                    if matches!(
                        self.status(ERROR, "this server accepts no client-published messages"),
                        Flow::End
                    ) {
                        return Flow::End;
                    }
                }
                Ok(Message::Close(_)) => return Flow::End,
                Ok(_) => {}
                Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    return Flow::Go;
                }
                Err(_) => return Flow::End,
            }
        }
    }

    /// One client JSON message.
    fn handle(&mut self, text: &str) -> Flow {
        let v: Value = match serde_json::from_str(text) {
            Ok(v) => v,
            Err(e) => return self.status(ERROR, &format!("not JSON: {e}")),
        };
        match v.get("op").and_then(Value::as_str) {
            Some("subscribe") => {
                let Some(subs) = v.get("subscriptions").and_then(Value::as_array) else {
                    return self.status(ERROR, "subscribe: \"subscriptions\" must be an array");
                };
                for s in subs.clone() {
                    let id = s
                        .get("id")
                        .and_then(Value::as_u64)
                        .and_then(|x| u32::try_from(x).ok());
                    let ch = s
                        .get("channelId")
                        .and_then(Value::as_u64)
                        .and_then(|x| u16::try_from(x).ok());
                    let flow = match (id, ch) {
                        (Some(id), Some(ch)) if self.hub.channel(ch).is_some() => {
                            let (dup, held) = {
                                let q = lock(&self.viewer.queue);
                                (
                                    q.subs.values().any(|v| v.contains(&id)),
                                    q.subs.values().map(Vec::len).sum::<usize>(),
                                )
                            };
                            if dup {
                                self.status(ERROR, &format!("subscribe: subscription id {id} is in use"))
                            } else if held >= MAX_SUBSCRIPTIONS {
                                self.status(
                                    ERROR,
                                    &format!("subscribe: at most {MAX_SUBSCRIPTIONS} subscriptions per connection"),
                                )
                            } else {
                                self.hub.subscribe(self.viewer, id, ch);
                                Flow::Go
                            }
                        }
                        (Some(_), Some(ch)) => {
                            self.status(ERROR, &format!("subscribe: unknown channel {ch}"))
                        }
                        _ => self.status(
                            ERROR,
                            "subscribe: each subscription needs an integer \"id\" and \"channelId\"",
                        ),
                    };
                    if matches!(flow, Flow::End) {
                        return Flow::End;
                    }
                }
                Flow::Go
            }
            Some("unsubscribe") => {
                let Some(ids) = v.get("subscriptionIds").and_then(Value::as_array) else {
                    return self.status(ERROR, "unsubscribe: \"subscriptionIds\" must be an array");
                };
                for id in ids.clone() {
                    let known = id
                        .as_u64()
                        .and_then(|x| u32::try_from(x).ok())
                        .is_some_and(|id| self.hub.unsubscribe(self.viewer, id));
                    if !known
                        && matches!(
                            self.status(WARNING, &format!("unsubscribe: no subscription {id}")),
                            Flow::End
                        )
                    {
                        return Flow::End;
                    }
                }
                Flow::Go
            }
            Some(op) => {
                let op = op.chars().take(64).collect::<String>();
                self.status(ERROR, &format!("unsupported op {op:?} (this server streams a recording: subscribe, unsubscribe)"))
            }
            None => self.status(ERROR, "message without \"op\""),
        }
    }

    /// Sends what is queued for the viewer, or waits a little for it.
    fn write_all(&mut self) -> Flow {
        match self.ws.flush() {
            Ok(()) => {}
            Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => {
                // the socket is full: leave the queue to the hub (it drops the oldest)
                std::thread::sleep(Duration::from_millis(10));
                return Flow::Go;
            }
            Err(_) => return Flow::End,
        }
        if let Some(wait) = BATCH.checked_sub(self.last_batch.elapsed()) {
            std::thread::sleep(wait);
        }
        self.last_batch = Instant::now();
        let (items, channels, dropped) = {
            let mut q = lock(&self.viewer.queue);
            if q.items.is_empty() && q.new_channels.is_empty() {
                q = self
                    .viewer
                    .ready
                    .wait_timeout(q, Duration::from_millis(20))
                    .map_or_else(|e| e.into_inner().0, |(g, _)| g);
            }
            if q.closed {
                return Flow::End;
            }
            (
                std::mem::take(&mut q.items),
                std::mem::take(&mut q.new_channels),
                q.dropped,
            )
        };
        if !channels.is_empty() {
            let channels: Vec<Value> = channels.iter().map(channel_json).collect();
            if self
                .text(&json!({"op": "advertise", "channels": channels}))
                .is_err()
            {
                return Flow::End;
            }
        }
        let mut lost = 0u64;
        for Item::Data {
            sub,
            log_time,
            data,
        } in items
        {
            let mut buf = Vec::with_capacity(13 + data.len());
            buf.push(MESSAGE_DATA);
            buf.extend_from_slice(&sub.to_le_bytes());
            buf.extend_from_slice(&log_time.to_le_bytes());
            buf.extend_from_slice(&data);
            match self.ws.write(Message::binary(buf)) {
                Ok(()) => {}
                Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(tungstenite::Error::WriteBufferFull(_)) => lost += 1,
                Err(_) => return Flow::End,
            }
        }
        if lost > 0 {
            let mut q = lock(&self.viewer.queue);
            q.dropped += lost;
            self.hub
                .dropped
                .fetch_add(lost, std::sync::atomic::Ordering::Relaxed);
        }
        let dropped = dropped + lost;
        if dropped > self.reported_drops && self.last_report.elapsed() >= Duration::from_secs(1) {
            self.reported_drops = dropped;
            self.last_report = Instant::now();
            let level = if dropped > 0 { WARNING } else { INFO };
            return self.status(
                level,
                &format!(
                    "this connection is too slow: {dropped} messages dropped for it so far (the recording is complete)"
                ),
            );
        }
        Flow::Go
    }
}
