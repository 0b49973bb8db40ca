//! The HTTP side of the live port: one request per connection (`Connection: close`).
//!
//! | request | answer |
//! |---|---|
//! | `GET /` | the live page (`page.html`, self-contained) |
//! | `GET /info` | `{"run": {...}, "signals": [{topic, name, unit, role}]}` |
//! | `GET /status` | the recorder's counters, frame rate, viewers, live drops |
//! | `GET /cycles` | the live cycle watch: `watching`, its limits, `total`, and the last cycles as written on `/cycles` |
//! | `POST /mark?token=T` | the body (UTF-8, at most 1 KiB) becomes an `/events` mark; 403 on a wrong token |
//! | a WebSocket upgrade | the Foxglove protocol (`client`) |
//! | anything else | 404, 405, 400 or 413 |

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::Arc;

use super::{Hub, MAX_MARK_BYTES};

/// The live page.
const PAGE: &str = include_str!("page.html");

/// Longest request head [bytes].
const MAX_HEAD: usize = 8 * 1024;

/// A request's line and headers (names lower-cased), and what was read past the head.
pub(super) struct Request {
    pub method: String,
    pub target: String,
    /// `HTTP/1.1` (empty when the request line has no version).
    pub version: String,
    pub headers: Vec<(String, String)>,
    pub rest: Vec<u8>,
}

impl Request {
    /// The value of header `name` (lower case), its first line.
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

    /// The comma-separated elements of list header `name` (lower case) over all its lines:
    /// several lines of one header are one list (RFC 7230 3.2.2; RFC 6455 11.3.4 for
    /// `Sec-WebSocket-Protocol`).
    pub fn list(&self, name: &str) -> impl Iterator<Item = &str> {
        self.headers
            .iter()
            .filter(move |(k, _)| k == name)
            .flat_map(|(_, v)| v.split(','))
            .map(str::trim)
            .filter(|e| !e.is_empty())
    }

    /// A request to upgrade to WebSocket (`Upgrade: websocket`); whether it is a valid
    /// opening handshake is the client's to check.
    pub fn is_websocket(&self) -> bool {
        self.list("upgrade")
            .any(|p| p.eq_ignore_ascii_case("websocket"))
    }

    fn path_and_query(&self) -> (&str, &str) {
        self.target.split_once('?').unwrap_or((&self.target, ""))
    }
}

/// Reads a request head; `None` (the connection is closed) when it is malformed, too
/// long or does not arrive within the read timeout.
pub(super) fn read_request(stream: &mut TcpStream) -> Option<Request> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    let end = loop {
        if let Some(i) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break i;
        }
        if buf.len() > MAX_HEAD {
            send(
                stream,
                "431 Request Header Fields Too Large",
                "text/plain",
                b"request head too long\n",
            );
            return None;
        }
        let n = stream.read(&mut chunk).ok()?;
        if n == 0 {
            return None;
        }
        buf.extend_from_slice(&chunk[..n]);
    };
    let head = std::str::from_utf8(&buf[..end]).ok()?;
    let mut lines = head.split("\r\n");
    let mut first = lines.next()?.split(' ');
    let method = first.next()?.to_owned();
    let target = first.next()?.to_owned();
    let version = first.next().unwrap_or("").to_owned();
    let mut headers = Vec::new();
    for line in lines {
        let (k, v) = line.split_once(':')?;
        headers.push((k.trim().to_ascii_lowercase(), v.trim().to_owned()));
    }
    Some(Request {
        method,
        target,
        version,
        headers,
        rest: buf[end + 4..].to_vec(),
    })
}

/// Writes a complete response and closes the connection (after reading what the client
/// still sends, see [`write_response`]).
pub(super) fn send(stream: &mut TcpStream, status: &str, content_type: &str, body: &[u8]) {
    send_with(stream, status, "", content_type, body);
}

/// [`send`] with `extra` header lines (each ending in `\r\n`).
pub(super) fn send_with(
    stream: &mut TcpStream,
    status: &str,
    extra: &str,
    content_type: &str,
    body: &[u8],
) {
    write_response(stream, status, extra, content_type, body);
    drain(stream);
}

/// Writes a complete response.
fn write_response(
    stream: &mut TcpStream,
    status: &str,
    extra: &str,
    content_type: &str,
    body: &[u8],
) {
    let head = format!(
        "HTTP/1.1 {status}\r\n{extra}Content-Type: {content_type}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let _ = stream.write_all(head.as_bytes());
    let _ = stream.write_all(body);
    let _ = stream.flush();
}

/// Ends our side and reads what is left of the request (64 KiB, 200 ms at most).
pub(super) fn drain(stream: &mut TcpStream) {
    // Closing with unread request bytes (a refused body) resets the connection and the
    // client may lose the answer: end our side, then read what is left (64 KiB, 200 ms).
    let _ = stream.shutdown(std::net::Shutdown::Write);
    let _ = stream.set_read_timeout(Some(std::time::Duration::from_millis(200)));
    let mut sink = [0u8; 4096];
    let mut left: usize = 64 * 1024;
    while left > 0 {
        match stream.read(&mut sink) {
            Ok(0) | Err(_) => break,
            Ok(n) => left = left.saturating_sub(n),
        }
    }
}

/// Over [`super::MAX_CONNECTIONS`]: 503 and close, without reading the request.
pub(super) fn refuse(mut stream: TcpStream) {
    let _ = stream.set_write_timeout(Some(std::time::Duration::from_millis(100)));
    // no waiting drain (the accept thread must not wait on a client): what has arrived is
    // read so that closing does not reset the connection before the answer is read
    let _ = stream.set_nonblocking(true);
    let mut sink = [0u8; 4096];
    while matches!(stream.read(&mut sink), Ok(n) if n > 0) {}
    let _ = stream.set_nonblocking(false);
    write_response(
        &mut stream,
        "503 Service Unavailable",
        "",
        "text/plain",
        b"too many live connections\n",
    );
}

/// The value of `key` in a query string (no percent-decoding: tokens are hex).
fn query_value<'a>(query: &'a str, key: &str) -> Option<&'a str> {
    query
        .split('&')
        .filter_map(|kv| kv.split_once('='))
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v)
}

/// Answers one plain HTTP request.
pub(super) fn respond(mut stream: TcpStream, req: &Request, hub: &Arc<Hub>) {
    let (path, query) = req.path_and_query();
    match (req.method.as_str(), path) {
        ("GET", "/") => send(
            &mut stream,
            "200 OK",
            "text/html; charset=utf-8",
            PAGE.as_bytes(),
        ),
        ("GET", "/info") => send(
            &mut stream,
            "200 OK",
            "application/json",
            hub.info_json().as_bytes(),
        ),
        ("GET", "/status") => send(
            &mut stream,
            "200 OK",
            "application/json",
            hub.status_json().as_bytes(),
        ),
        ("GET", "/cycles") => send(
            &mut stream,
            "200 OK",
            "application/json",
            hub.cycles_json().as_bytes(),
        ),
        ("POST", "/mark") => mark(stream, req, query, hub),
        (_, "/" | "/info" | "/status" | "/cycles" | "/mark") => send(
            &mut stream,
            "405 Method Not Allowed",
            "text/plain",
            b"method not allowed\n",
        ),
        _ => send(&mut stream, "404 Not Found", "text/plain", b"not found\n"),
    }
}

fn mark(mut stream: TcpStream, req: &Request, query: &str, hub: &Arc<Hub>) {
    let Some(len) = req
        .header("content-length")
        .and_then(|v| v.parse::<usize>().ok())
    else {
        return send(
            &mut stream,
            "411 Length Required",
            "text/plain",
            b"Content-Length required\n",
        );
    };
    if len > MAX_MARK_BYTES {
        return send(
            &mut stream,
            "413 Payload Too Large",
            "text/plain",
            format!("a mark is at most {MAX_MARK_BYTES} bytes\n").as_bytes(),
        );
    }
    let mut body = req.rest.clone();
    body.truncate(len);
    let mut chunk = [0u8; 1024];
    while body.len() < len {
        match stream.read(&mut chunk) {
            Ok(0) | Err(_) => return,
            Ok(n) => body.extend_from_slice(&chunk[..n.min(len - body.len())]),
        }
    }
    let Ok(text) = String::from_utf8(body) else {
        return send(
            &mut stream,
            "400 Bad Request",
            "text/plain",
            b"the mark text is not UTF-8\n",
        );
    };
    let token = query_value(query, "token")
        .or_else(|| req.header("x-hydrobench-token"))
        .unwrap_or("");
    if hub.mark(token, text.trim()) {
        send(
            &mut stream,
            "200 OK",
            "application/json",
            br#"{"marked":true}"#,
        );
    } else {
        send(
            &mut stream,
            "403 Forbidden",
            "text/plain",
            b"wrong or missing token (printed when the recorder started)\n",
        );
    }
}
