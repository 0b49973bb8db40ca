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
//! `status` message of level error and otherwise ignored; a second subscription of a
//! channel gets a warning and is ignored (as the reference server does); a frame over
//! [`MAX_CLIENT_MESSAGE`] closes the connection with 1009 (Message Too Big). None of it
//! reaches the recorder. A handshake that is not RFC 6455's is refused: 426 with
//! `Sec-WebSocket-Version: 13` for another version, 400 for anything else.

use std::net::TcpStream;
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tungstenite::protocol::frame::CloseFrame;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::{Role, WebSocketConfig};
use tungstenite::{Message, WebSocket};

use super::http::{Request, drain, send_with};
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

/// Why a server refuses an opening handshake: status line, extra header lines, text.
#[derive(Debug, PartialEq)]
struct Refusal {
    status: &'static str,
    extra: &'static str,
    text: String,
}

fn bad_request<T>(text: String) -> Result<T, Refusal> {
    Err(Refusal {
        status: "400 Bad Request",
        extra: "",
        text,
    })
}

/// `HTTP/1.1` or a later version.
fn http_1_1_or_later(version: &str) -> bool {
    let Some((major, minor)) = version
        .strip_prefix("HTTP/")
        .and_then(|v| v.split_once('.').or(Some((v, "0"))))
    else {
        return false;
    };
    match (major.parse::<u32>(), minor.parse::<u32>()) {
        (Ok(major), Ok(minor)) => (major, minor) >= (1, 1),
        _ => false,
    }
}

/// A `Sec-WebSocket-Key`: base64 of 16 bytes, so 22 base64 characters and `==`.
fn is_key(key: &str) -> bool {
    key.len() == 24
        && key.ends_with("==")
        && key[..22]
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'+' || b == b'/')
}

/// The `Sec-WebSocket-Key` of `req` if it is an opening handshake this server completes;
/// else why not (RFC 6455 4.2.1, the client's handshake; 4.2.2 item 4, a version it does
/// not speak).
fn handshake_key(req: &Request) -> Result<&str, Refusal> {
    if req.method != "GET" || !http_1_1_or_later(&req.version) {
        return bad_request(
            "a WebSocket opening handshake is a GET of HTTP/1.1 or later (RFC 6455 4.2.1)\n".into(),
        );
    }
    if req.header("host").is_none() {
        return bad_request("Host missing (RFC 6455 4.2.1)\n".into());
    }
    if !req
        .list("connection")
        .any(|t| t.eq_ignore_ascii_case("upgrade"))
    {
        return bad_request(
            "the upgrade to WebSocket needs \"Connection: Upgrade\" (RFC 6455 4.2.1)\n".into(),
        );
    }
    let keys: Vec<&str> = req.list("sec-websocket-key").collect();
    let [key] = keys[..] else {
        return bad_request("Sec-WebSocket-Key must be given once (RFC 6455 4.2.1)\n".into());
    };
    if !is_key(key) {
        return bad_request(
            "Sec-WebSocket-Key must be a base64-encoded 16-byte value (RFC 6455 4.2.1)\n".into(),
        );
    }
    let versions: Vec<&str> = req.list("sec-websocket-version").collect();
    if versions.is_empty() {
        return bad_request("Sec-WebSocket-Version missing (RFC 6455 4.2.1)\n".into());
    }
    if versions != ["13"] {
        return Err(Refusal {
            status: "426 Upgrade Required",
            extra: "Sec-WebSocket-Version: 13\r\n",
            text: "this server speaks WebSocket version 13 only (RFC 6455 4.2.2)\n".into(),
        });
    }
    if !req.list("sec-websocket-protocol").any(|p| p == SUBPROTOCOL) {
        return bad_request(format!(
            "this server speaks the WebSocket subprotocol {SUBPROTOCOL} only\n"
        ));
    }
    Ok(key)
}

/// Completes the handshake (the subprotocol is required) and serves the viewer until it
/// goes away.
pub(super) fn run(mut stream: TcpStream, req: &Request, hub: &Arc<Hub>) {
    let key = match handshake_key(req) {
        Ok(key) => key,
        Err(r) => {
            return send_with(
                &mut stream,
                r.status,
                r.extra,
                "text/plain",
                r.text.as_bytes(),
            );
        }
    };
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
            // no `supportedEncodings`: the spec sets it only with the `clientPublish` or
            // `services` capabilities, and this server has neither
            "capabilities": [],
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
                Err(tungstenite::Error::Capacity(_)) => {
                    self.close_too_big();
                    return Flow::End;
                }
                Err(_) => return Flow::End,
            }
        }
    }

    /// Closes with 1009 (Message Too Big, RFC 6455 7.4.1) a connection whose viewer sent a
    /// frame or message over [`MAX_CLIENT_MESSAGE`], then reads what is left of it, so
    /// that closing the socket does not reset the connection before the close frame is read.
    fn close_too_big(&mut self) {
        // the reason fits a control frame (RFC 6455 5.5: 125 bytes of payload at most)
        let frame = CloseFrame {
            code: CloseCode::Size,
            reason: format!("a message is at most {MAX_CLIENT_MESSAGE} bytes").into(),
        };
        let _ = self.ws.close(Some(frame));
        let stream = self.ws.get_mut();
        let _ = stream.set_nonblocking(false);
        let _ = stream.set_write_timeout(Some(Duration::from_secs(1)));
        let _ = self.ws.flush();
        drain(self.ws.get_mut());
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
                            let (dup, subscribed, held) = {
                                let q = lock(&self.viewer.queue);
                                (
                                    q.subs.values().any(|v| v.contains(&id)),
                                    q.subs.get(&ch).is_some_and(|v| !v.is_empty()),
                                    q.subs.values().map(Vec::len).sum::<usize>(),
                                )
                            };
                            if dup {
                                self.status(ERROR, &format!("subscribe: subscription id {id} is in use"))
                            } else if subscribed {
                                // as the reference server (foxglove/ws-protocol): one
                                // subscription per channel, a second one would send every
                                // message twice
                                self.status(
                                    WARNING,
                                    &format!("subscribe: already subscribed to channel {ch}; subscription {id} ignored"),
                                )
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

#[cfg(test)]
mod tests {
    use super::*;

    fn request(version: &str, headers: &[(&str, &str)]) -> Request {
        Request {
            method: "GET".into(),
            target: "/".into(),
            version: version.into(),
            headers: headers
                .iter()
                .map(|(k, v)| (k.to_ascii_lowercase(), (*v).to_owned()))
                .collect(),
            rest: Vec::new(),
        }
    }

    #[test]
    fn the_handshake_of_rfc_6455_section_1_3_is_accepted_with_lists_over_lines() {
        let ok = [
            ("Host", "server.example.com"),
            ("Upgrade", "websocket"),
            ("Connection", "keep-alive"),
            ("Connection", "Upgrade"),
            ("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="),
            ("Sec-WebSocket-Protocol", "chat"),
            ("Sec-WebSocket-Protocol", "superchat, foxglove.websocket.v1"),
            ("Sec-WebSocket-Version", "13"),
        ];
        assert_eq!(
            handshake_key(&request("HTTP/1.1", &ok)),
            Ok("dGhlIHNhbXBsZSBub25jZQ==")
        );
        let mut v8 = ok;
        v8[7].1 = "8";
        let r = handshake_key(&request("HTTP/1.1", &v8)).expect_err("version 8");
        assert_eq!(
            (r.status, r.extra),
            ("426 Upgrade Required", "Sec-WebSocket-Version: 13\r\n")
        );
        let r = handshake_key(&request("HTTP/1.0", &ok)).expect_err("HTTP/1.0");
        assert_eq!(r.status, "400 Bad Request");
        assert!(http_1_1_or_later("HTTP/2") && !http_1_1_or_later("HTTP/x"));
        assert!(!is_key("dGhlIHNhbXBsZSBub25jZQ") && !is_key("dGhlIHNhbXBsZSBub25jZ?=="));
    }
}
