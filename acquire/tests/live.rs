//! `--live`: a run watched while it records, checked against the file it writes.
//!
//! The Foxglove-protocol client is Python's `websockets` (pinned in
//! tests/requirements.txt), the file is read back by the official Python `mcap` reader:
//! neither shares code with the server. Every test runs `sim --realtime --out ... --live
//! 127.0.0.1:0` (the OS picks the port; the recorder prints it) for a few seconds and
//! stops it with SIGTERM, as an operator ends a run.

mod common;

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use hydrobench_acquire::candump::{Line, parse_line};
use hydrobench_acquire::frame::Frame;
use hydrobench_acquire::reader::read_recording;
use serde_json::Value;

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The run's fixed start and seed: the same frames in the realtime run and in the log.
const START: &str = "1700000000";
const SEED: &str = "7";
/// Bench cycles of the run: 3 x 11.4 s, longer than any test watches (they stop it).
const CYCLES: &str = "3";

/// The Foxglove-protocol client: connects with the subprotocol, sends the hostile
/// messages of docs/bad-input.md first, subscribes to `/decoded/PressuresBoom` (three
/// times, as subscriptions 7, 8 and 9) and records what arrives for `seconds` into `out`
/// (JSON).
const CLIENT: &str = r#"
import json, struct, sys, time
from websockets.sync.client import connect
url, out, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
res = {"statuses": [], "messages": [], "advertised": []}
with connect(url, subprotocols=["foxglove.websocket.v1"], max_size=None, open_timeout=10) as ws:
    res["subprotocol"] = ws.subprotocol
    res["serverInfo"] = json.loads(ws.recv(timeout=5))
    adv = json.loads(ws.recv(timeout=5))
    res["advertised"] += adv["channels"]
    boom = next(c["id"] for c in adv["channels"] if c["topic"] == "/decoded/PressuresBoom")
    ws.send("{not json")
    ws.send(json.dumps({"op": "frobnicate"}))
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 9, "channelId": 60000}]}))
    ws.send(b"\x01\x02\x03")
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": boom}]}))
    # the same channel again, alone and in a list: both ignored with a warning
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 8, "channelId": boom}]}))
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 9, "channelId": boom}]}))
    end = time.time() + seconds
    while time.time() < end:
        try:
            m = ws.recv(timeout=0.2)
        except TimeoutError:
            continue
        if isinstance(m, str):
            j = json.loads(m)
            if j["op"] == "status":
                res["statuses"].append(j)
            elif j["op"] == "advertise":
                res["advertised"] += j["channels"]
            continue
        op, sub, t = struct.unpack_from("<BIQ", m)
        res["messages"].append([op, sub, t, m[13:].hex()])
json.dump(res, open(out, "w"))
"#;

/// A client that subscribes to each of the 9 channels and then reads nothing for
/// `seconds` (a raw socket with a 4 KiB receive buffer: the server's queue for it fills
/// within seconds).
const SLOW_CLIENT: &str = r#"
import base64, json, os, socket, struct, sys, time
host, port, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
s = socket.socket()
s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
s.connect((host, port))
key = base64.b64encode(os.urandom(16)).decode()
s.sendall(("GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
           "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\n"
           "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n" % key).encode())
buf = b""
while buf.count(b"\r\n\r\n") < 1:
    buf += s.recv(1)
assert b" 101 " in buf.split(b"\r\n")[0], buf
subs = [{"id": ch, "channelId": ch} for ch in range(1, 10)]
payload = json.dumps({"op": "subscribe", "subscriptions": subs}).encode()
mask = os.urandom(4)
head = bytes([0x81, 0x80 | 127]) + struct.pack(">Q", len(payload)) + mask
s.sendall(head + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))
time.sleep(seconds)
print("slept")
"#;

/// The file's channels and the messages of one topic, from the official reader.
const FILE: &str = r#"
import json, sys
from mcap.reader import make_reader
topic = sys.argv[2]
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    s = r.get_summary()
    channels = [{"id": c.id, "topic": c.topic, "encoding": c.message_encoding,
                 "schemaName": s.schemas[c.schema_id].name, "schemaEncoding": s.schemas[c.schema_id].encoding,
                 "schema": s.schemas[c.schema_id].data.decode()} for c in s.channels.values()]
    messages = {}
    events = []
    for schema, channel, message in r.iter_messages():
        if channel.topic == topic:
            messages.setdefault(str(message.log_time), []).append(message.data.hex())
        if channel.topic == "/events":
            events.append(json.loads(message.data))
    meta = {m.name: dict(m.metadata) for m in r.iter_metadata()}
print(json.dumps({"channels": channels, "messages": messages, "events": events, "metadata": meta}))
"#;

/// A realtime `sim` with `--live` on a port the OS picks; its address and mark token.
struct LiveRun {
    child: Child,
    addr: String,
    token: String,
    stderr: mpsc::Receiver<String>,
}

impl LiveRun {
    fn start(out: &Path, extra: &[&str]) -> Result<LiveRun, Box<dyn std::error::Error>> {
        let mut child = common::bin()
            .args([
                "sim",
                "--realtime",
                "--cycles",
                CYCLES,
                "--start",
                START,
                "--seed",
                SEED,
            ])
            .arg("--out")
            .arg(out)
            .args(["--live", "127.0.0.1:0", "--operator", "ana"])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()?;
        let stderr = child.stderr.take().ok_or("stderr")?;
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let line = rx
                .recv_timeout(deadline.saturating_duration_since(Instant::now()))
                .map_err(|_| "sim printed no live address within 60 s")?;
            if let Some(rest) = line.strip_prefix("live: http://") {
                let (addr, rest) = rest.split_once("/?token=").ok_or("live line")?;
                let token = rest.split(' ').next().ok_or("token")?.to_owned();
                return Ok(LiveRun {
                    child,
                    addr: addr.to_owned(),
                    token,
                    stderr: rx,
                });
            }
        }
    }

    fn port(&self) -> &str {
        self.addr.rsplit(':').next().unwrap_or("")
    }

    /// SIGTERM, then waits (30 s at most) for the finished file; the rest of stderr.
    fn stop(mut self) -> Result<String, Box<dyn std::error::Error>> {
        let ok = Command::new("kill")
            .args(["-s", "TERM", &self.child.id().to_string()])
            .status()?
            .success();
        assert!(ok, "kill -s TERM failed");
        let deadline = Instant::now() + Duration::from_secs(30);
        let status = loop {
            if let Some(s) = self.child.try_wait()? {
                break s;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                return Err("sim still running 30 s after SIGTERM".into());
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let text: Vec<String> = self.stderr.try_iter().collect();
        let text = text.join("\n");
        assert!(status.success(), "sim: {status}: {text}");
        Ok(text)
    }
}

/// One HTTP/1.1 request; (status code, body).
fn http(
    addr: &str,
    method: &str,
    target: &str,
    body: &str,
) -> Result<(u16, String), Box<dyn std::error::Error>> {
    let mut s = TcpStream::connect(addr)?;
    s.set_read_timeout(Some(Duration::from_secs(10)))?;
    write!(
        s,
        "{method} {target} HTTP/1.1\r\nHost: {addr}\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )?;
    let mut text = String::new();
    s.read_to_string(&mut text)?;
    let code = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .ok_or_else(|| format!("no status line: {text:?}"))?;
    let body = text
        .split_once("\r\n\r\n")
        .map_or("", |(_, b)| b)
        .to_owned();
    Ok((code, body))
}

fn python(script: &str, args: &[&str]) -> Result<String, Box<dyn std::error::Error>> {
    let out = Command::new(common::python())
        .arg("-c")
        .arg(script)
        .args(args)
        .output()?;
    assert!(
        out.status.success(),
        "python: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(String::from_utf8(out.stdout)?)
}

#[test]
fn foxglove_client_receives_the_messages_the_file_holds() -> TestResult {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("run.mcap");
    let run = LiveRun::start(&out, &[])?;
    let dump = dir.path().join("client.json");
    let url = format!("ws://{}", run.addr);
    python(CLIENT, &[&url, dump.to_str().ok_or("utf8")?, "3"])?;
    let err = run.stop()?;
    let client: Value = serde_json::from_str(&std::fs::read_to_string(&dump)?)?;
    let file: Value = serde_json::from_str(&python(
        FILE,
        &[out.to_str().ok_or("utf8")?, "/decoded/PressuresBoom"],
    )?)?;

    assert_eq!(client["subprotocol"], "foxglove.websocket.v1");
    assert_eq!(client["serverInfo"]["op"], "serverInfo");
    assert_eq!(client["serverInfo"]["metadata"]["operator"], "ana");
    // the spec: `supportedEncodings` only with the clientPublish or services capability
    assert_eq!(client["serverInfo"]["capabilities"], serde_json::json!([]));
    assert!(
        client["serverInfo"].get("supportedEncodings").is_none(),
        "{}",
        client["serverInfo"]
    );
    // advertise: the file's channels, with the same topics, encodings and schemas
    let mut advertised: Vec<Value> = client["advertised"].as_array().ok_or("advertised")?.clone();
    let mut in_file: Vec<Value> = file["channels"].as_array().ok_or("channels")?.clone();
    let key = |v: &Value| v["id"].as_u64().unwrap_or(0);
    advertised.sort_by_key(key);
    in_file.sort_by_key(key);
    assert_eq!(
        advertised, in_file,
        "advertised channels differ from the file's"
    );

    // each hostile message was answered with an error status, and the session went on
    let statuses: Vec<String> = client["statuses"]
        .as_array()
        .ok_or("statuses")?
        .iter()
        .map(|s| format!("{} {}", s["level"], s["message"].as_str().unwrap_or("")))
        .collect();
    for needle in [
        "not JSON",
        "unsupported op \\\"frobnicate\\\"",
        "unknown channel 60000",
        "no client-published",
    ] {
        let needle = needle.replace("\\\"", "\"");
        assert!(
            statuses
                .iter()
                .any(|s| s.starts_with("2 ") && s.contains(&needle)),
            "no error status with {needle:?}: {statuses:?}"
        );
    }

    // the second and third subscription of the channel: a warning each, and ignored
    for id in [8, 9] {
        let tail = format!("subscription {id} ignored");
        assert!(
            statuses.iter().any(
                |s| s.starts_with("1 subscribe: already subscribed to channel")
                    && s.ends_with(&tail)
            ),
            "no warning for subscription {id}: {statuses:?}"
        );
    }

    // every message: opcode 1, subscription 7, and byte for byte the file's message at
    // that log time, as often as the file has it there (once: not once per subscription);
    // at least 500 per second of run time (PressuresBoom is sent at 1 kHz)
    let messages = client["messages"].as_array().ok_or("messages")?;
    let by_time = file["messages"].as_object().ok_or("file messages")?;
    let mut per_time: BTreeMap<u64, usize> = BTreeMap::new();
    let mut first = u64::MAX;
    let mut last = 0;
    for m in messages {
        assert_eq!(m[0], 1, "opcode");
        assert_eq!(m[1], 7, "subscription id");
        let t = m[2].as_u64().ok_or("log time")?;
        *per_time.entry(t).or_default() += 1;
        first = first.min(t);
        last = last.max(t);
        let want = by_time
            .get(&t.to_string())
            .ok_or_else(|| format!("log time {t} is not in the file"))?;
        assert!(
            want.as_array().is_some_and(|w| w.contains(&m[3])),
            "message at {t}: {} vs the file's {want:?}",
            m[3]
        );
    }
    for (t, n) in &per_time {
        let in_file = by_time[&t.to_string()].as_array().map_or(0, Vec::len);
        assert_eq!(*n, in_file, "messages at log time {t}");
    }
    let span_s = (last.saturating_sub(first)) as f64 / 1e9;
    assert!(span_s > 2.0, "messages span only {span_s} s: {err}");
    let rate = messages.len() as f64 / span_s;
    assert!(
        rate >= 500.0,
        "{} messages in {span_s:.2} s: {rate:.0}/s",
        messages.len()
    );
    Ok(())
}

/// The key and accept value of RFC 6455 1.3's example handshake.
const KEY: &str = "dGhlIHNhbXBsZSBub25jZQ==";
const ACCEPT: &str = "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=";

/// A response head's status code and headers (names lower-cased), and the open socket.
type Response = (u16, Vec<(String, String)>, TcpStream);

/// An opening handshake written byte for byte on a raw socket: `request` is the request
/// line and header lines (without the blank line).
fn handshake(addr: &str, request: &str) -> Result<Response, Box<dyn std::error::Error>> {
    let mut s = TcpStream::connect(addr)?;
    s.set_read_timeout(Some(Duration::from_secs(10)))?;
    s.write_all(format!("{request}\r\n\r\n").as_bytes())?;
    let mut head = Vec::new();
    let mut byte = [0u8; 1];
    while !head.ends_with(b"\r\n\r\n") {
        if s.read(&mut byte)? == 0 {
            return Err(format!(
                "closed within the head: {:?}",
                String::from_utf8_lossy(&head)
            )
            .into());
        }
        head.push(byte[0]);
    }
    let head = String::from_utf8(head)?;
    let mut lines = head.trim_end().split("\r\n");
    let code = lines
        .next()
        .and_then(|l| l.split(' ').nth(1))
        .and_then(|c| c.parse().ok())
        .ok_or_else(|| format!("no status line: {head:?}"))?;
    let headers = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_owned()))
        .collect();
    Ok((code, headers, s))
}

fn header<'a>(headers: &'a [(String, String)], name: &str) -> Option<&'a str> {
    headers
        .iter()
        .find(|(k, _)| k == name)
        .map(|(_, v)| v.as_str())
}

/// One WebSocket frame from the server (RFC 6455 5.2: a server's frames are not masked):
/// (opcode, payload).
fn read_frame(s: &mut TcpStream) -> Result<(u8, Vec<u8>), Box<dyn std::error::Error>> {
    let mut h = [0u8; 2];
    s.read_exact(&mut h)?;
    assert_eq!(h[1] & 0x80, 0, "a server frame is masked");
    let len = match h[1] & 0x7f {
        126 => {
            let mut b = [0u8; 2];
            s.read_exact(&mut b)?;
            u64::from(u16::from_be_bytes(b))
        }
        127 => {
            let mut b = [0u8; 8];
            s.read_exact(&mut b)?;
            u64::from_be_bytes(b)
        }
        n => u64::from(n),
    };
    let mut payload = vec![0u8; usize::try_from(len)?];
    s.read_exact(&mut payload)?;
    Ok((h[0] & 0x0f, payload))
}

#[test]
fn handshakes_are_answered_per_rfc_6455() -> TestResult {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("run.mcap");
    let run = LiveRun::start(&out, &[])?;
    let a = run.addr.clone();
    let line = "GET / HTTP/1.1";
    let host = format!("Host: {a}");
    let upgrade = "Upgrade: websocket";
    let conn = "Connection: Upgrade";
    let key = format!("Sec-WebSocket-Key: {KEY}");
    let v13 = "Sec-WebSocket-Version: 13";
    let proto = "Sec-WebSocket-Protocol: foxglove.websocket.v1";
    let req = |lines: &[&str]| lines.join("\r\n");

    // refused: (what is wrong, the request, the status; RFC 6455 4.2.1 lists what a
    // client's handshake has, 4.2.2 item 4 answers another version with 426 and the
    // versions the server speaks)
    let cases: Vec<(&str, String, u16)> = vec![
        (
            "version 8",
            req(&[
                line,
                &host,
                upgrade,
                conn,
                &key,
                "Sec-WebSocket-Version: 8",
                proto,
            ]),
            426,
        ),
        (
            "no Connection",
            req(&[line, &host, upgrade, &key, v13, proto]),
            400,
        ),
        (
            "Connection: keep-alive",
            req(&[
                line,
                &host,
                upgrade,
                "Connection: keep-alive",
                &key,
                v13,
                proto,
            ]),
            400,
        ),
        (
            "no version",
            req(&[line, &host, upgrade, conn, &key, proto]),
            400,
        ),
        (
            "no key",
            req(&[line, &host, upgrade, conn, v13, proto]),
            400,
        ),
        (
            "a key of 15 bytes",
            req(&[
                line,
                &host,
                upgrade,
                conn,
                "Sec-WebSocket-Key: AAAAAAAAAAAAAAAAAAAA",
                v13,
                proto,
            ]),
            400,
        ),
        (
            "no Host",
            req(&[line, upgrade, conn, &key, v13, proto]),
            400,
        ),
        (
            "a POST",
            req(&["POST / HTTP/1.1", &host, upgrade, conn, &key, v13, proto]),
            400,
        ),
        (
            "HTTP/1.0",
            req(&["GET / HTTP/1.0", &host, upgrade, conn, &key, v13, proto]),
            400,
        ),
        (
            "no subprotocol",
            req(&[line, &host, upgrade, conn, &key, v13]),
            400,
        ),
    ];
    for (what, request, want) in &cases {
        let (code, headers, _) = handshake(&a, request)?;
        assert_eq!(code, *want, "{what}: {headers:?}");
        if *want == 426 {
            assert_eq!(
                header(&headers, "sec-websocket-version"),
                Some("13"),
                "{what}"
            );
        }
    }

    // accepted: `Connection` a list (as Firefox sends it), the subprotocols on two lines
    // (one list, RFC 6455 11.3.4); the accept value of RFC 6455 1.3's example
    let request = req(&[
        line,
        &host,
        "Upgrade: WebSocket",
        "Connection: keep-alive, Upgrade",
        &key,
        v13,
        "Sec-WebSocket-Protocol: x.other",
        proto,
    ]);
    let (code, headers, mut s) = handshake(&a, &request)?;
    assert_eq!(code, 101, "{headers:?}");
    assert_eq!(header(&headers, "sec-websocket-accept"), Some(ACCEPT));
    assert_eq!(
        header(&headers, "sec-websocket-protocol"),
        Some("foxglove.websocket.v1")
    );
    let (op, info) = read_frame(&mut s)?;
    assert_eq!(op, 1, "serverInfo is a text frame");
    let info: Value = serde_json::from_slice(&info)?;
    assert_eq!(info["op"], "serverInfo");

    // a masked frame (RFC 6455 5.3) announcing 1 MiB, over the server's 64 KiB: closed
    // with 1009 Message Too Big (RFC 6455 7.4.1); sent: the header and 1 KiB
    let mut frame = vec![0x82, 0x80 | 127];
    frame.extend_from_slice(&(1u64 << 20).to_be_bytes());
    frame.extend_from_slice(&[1, 2, 3, 4]);
    frame.extend_from_slice(&[0u8; 1024]);
    s.write_all(&frame)?;
    let close = loop {
        let (op, payload) = read_frame(&mut s)?;
        if op == 8 {
            break payload;
        }
    };
    assert!(close.len() >= 2, "close frame without a code");
    assert_eq!(
        u16::from_be_bytes([close[0], close[1]]),
        1009,
        "{:?}",
        String::from_utf8_lossy(&close[2..])
    );
    run.stop()?;
    Ok(())
}

#[test]
fn live_page_serves_and_mark_lands_in_the_file() -> TestResult {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("run.mcap");
    let run = LiveRun::start(&out, &[])?;
    let (code, page) = http(&run.addr, "GET", "/", "")?;
    assert_eq!(code, 200);
    assert!(
        page.contains("\"canvas\"") && page.contains("getContext(\"2d\")"),
        "no canvas drawing"
    );
    assert!(
        page.contains("foxglove.websocket.v1"),
        "the page speaks the protocol"
    );
    // self-contained: nothing loaded from elsewhere
    for external in ["<script src", "<link", "http://", "https://"] {
        assert!(!page.contains(external), "the page loads {external:?}");
    }
    let (code, info) = http(&run.addr, "GET", "/info", "")?;
    assert_eq!(code, 200);
    let info: Value = serde_json::from_str(&info)?;
    assert_eq!(info["run"]["operator"], "ana");
    let roles: Vec<&str> = info["signals"]
        .as_array()
        .ok_or("signals")?
        .iter()
        .filter_map(|s| s["role"].as_str())
        .collect();
    for r in ["p_piston", "p_rod", "p_accumulator", "p_pump", "phi"] {
        assert!(roles.contains(&r), "no signal of role {r}: {roles:?}");
    }
    std::thread::sleep(Duration::from_millis(1500));
    let (code, status) = http(&run.addr, "GET", "/status", "")?;
    assert_eq!(code, 200);
    let status: Value = serde_json::from_str(&status)?;
    // PressuresBoom + PressuresSupply at 1 kHz, BoomAngle and ValveCommand at 100 Hz, ...
    let rate = status["rate_hz"].as_f64().ok_or("rate")?;
    assert!(
        (1500.0..3000.0).contains(&rate),
        "frame rate {rate}: {status}"
    );
    assert!(
        status["frames"].as_u64().ok_or("frames")? > 1000,
        "{status}"
    );

    let (code, _) = http(&run.addr, "POST", "/mark?token=wrong", "nope")?;
    assert_eq!(code, 403, "a wrong token must not mark");
    let (code, _) = http(&run.addr, "GET", "/nowhere", "")?;
    assert_eq!(code, 404);
    let (code, _) = http(&run.addr, "POST", "/mark?token=x", &"x".repeat(5000))?;
    assert_eq!(code, 413);
    let target = format!("/mark?token={}", run.token);
    let (code, _) = http(&run.addr, "POST", &target, "valve opened \"fully\"")?;
    assert_eq!(code, 200);
    std::thread::sleep(Duration::from_millis(500));
    run.stop()?;
    let file: Value = serde_json::from_str(&python(FILE, &[out.to_str().ok_or("utf8")?, "-"])?)?;
    let marks: Vec<&Value> = file["events"]
        .as_array()
        .ok_or("events")?
        .iter()
        .filter(|e| e["kind"] == "mark")
        .collect();
    assert_eq!(marks.len(), 1, "{:?}", file["events"]);
    assert_eq!(marks[0]["text"], "valve opened \"fully\"");
    let acq = &file["metadata"]["acquisition"];
    let hw: usize = acq["writer_queue_high_water"]
        .as_str()
        .ok_or("writer_queue_high_water")?
        .parse()?;
    assert!((1..=16).contains(&hw), "high-water mark {hw}");
    Ok(())
}

/// The frames of the same run, written as a candump log without real-time pacing.
fn reference_frames(dir: &Path) -> Result<Vec<Frame>, Box<dyn std::error::Error>> {
    let log = dir.join("ref.log");
    let st = common::bin()
        .args(["sim", "--cycles", CYCLES, "--start", START, "--seed", SEED])
        .arg("--candump")
        .arg(&log)
        .output()?;
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    Ok(std::fs::read_to_string(&log)?
        .lines()
        .filter_map(|l| match parse_line(l.as_bytes()) {
            Ok(Line::Frame { frame, .. }) => Some(frame),
            _ => None,
        })
        .collect())
}

#[test]
fn a_client_that_reads_nothing_costs_the_file_no_frame() -> TestResult {
    let dir = tempfile::tempdir()?;
    let reference = reference_frames(dir.path())?;
    let out = dir.path().join("run.mcap");
    let run = LiveRun::start(&out, &[])?;
    let port = run.port().to_owned();
    let slow = Command::new(common::python())
        .arg("-c")
        .arg(SLOW_CLIENT)
        .args(["127.0.0.1", &port, "20"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()?;
    // the status is published every 200 ms; the queue (4096 messages) fills in seconds
    let mut status = Value::Null;
    for _ in 0..30 {
        std::thread::sleep(Duration::from_millis(500));
        let (_, text) = http(&run.addr, "GET", "/status", "")?;
        status = serde_json::from_str(&text)?;
        if status["live_dropped"].as_u64().is_some_and(|n| n > 0) {
            break;
        }
    }
    let dropped = status["live_dropped"].as_u64().ok_or("live_dropped")?;
    assert!(
        dropped > 0,
        "the slow client lost nothing in 15 s, so it was not slow: {status}"
    );
    run.stop()?;
    let slow = slow.wait_with_output()?;
    let rec = read_recording(&std::fs::read(&out)?)?;
    assert_eq!(rec.damage, None);
    assert!(rec.frames.len() > 4000, "{} frames", rec.frames.len());
    // the run up to SIGTERM, every frame of it: a prefix of the reference run
    let n = rec.frames.len();
    assert!(n <= reference.len());
    if let Some(i) = (0..n).find(|&i| rec.frames[i] != reference[i]) {
        panic!(
            "frame {i} differs: {:?} vs {:?}",
            rec.frames[i], reference[i]
        );
    }
    let acq: &BTreeMap<String, String> = rec.metadata.get("acquisition").ok_or("acquisition")?;
    assert_eq!(
        acq.get("frames").map(String::as_str),
        Some(n.to_string().as_str())
    );
    drop(slow);
    Ok(())
}

#[test]
fn bad_live_addresses_fail_clearly() -> TestResult {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("x.mcap");
    let o = common::bin()
        .args([
            "sim",
            "--realtime",
            "--cycles",
            "1",
            "--live",
            "localhost:port",
        ])
        .arg("--out")
        .arg(&out)
        .output()?;
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--live \"localhost:port\": expected PORT or ADDR:PORT"),
        "{err}"
    );
    // a port in use
    let taken = std::net::TcpListener::bind("127.0.0.1:0")?;
    let addr = taken.local_addr()?.to_string();
    let o = common::bin()
        .args(["sim", "--realtime", "--cycles", "1", "--live", &addr])
        .arg("--out")
        .arg(&out)
        .output()?;
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("--live {addr}: cannot listen")) && err.contains("in use"),
        "{err}"
    );
    // --live without real time
    let o = common::bin()
        .args(["sim", "--cycles", "1", "--live", "0"])
        .arg("--out")
        .arg(&out)
        .output()?;
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--live needs --out and --realtime"), "{err}");
    Ok(())
}

/// Opens the live page in Debian's headless Chromium (Selenium + chromedriver, as the
/// report's browser test): reads the values and the frame count, again 3 s later,
/// presses "mark" with a text; prints JSON. Argument 3, if given, saves a screenshot.
const BROWSER: &str = r#"
import json, os, sys, tempfile, time
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
os.environ.setdefault("SE_OFFLINE", "true")
url, text = sys.argv[1], sys.argv[2]
chromium = os.environ.get("HYDROBENCH_CHROMIUM", "/usr/bin/chromium")
driver_path = os.environ.get("HYDROBENCH_CHROMEDRIVER", "/usr/bin/chromedriver")
READ = """return {values: Array.from(document.querySelectorAll('.tile .value')).map(e => e.textContent),
  health: Array.from(document.querySelectorAll('#health tr')).map(r => r.textContent),
  conn: document.getElementById('conn').textContent};"""
with tempfile.TemporaryDirectory(prefix="hb-live-") as profile:
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for arg in ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                "--disable-background-networking", "--disable-component-update",
                "--disable-dev-shm-usage", "--window-size=1400,900", f"--user-data-dir={profile}"):
        opts.add_argument(arg)
    d = webdriver.Chrome(service=Service(executable_path=driver_path), options=opts)
    try:
        d.get(url)
        time.sleep(1.5)
        first = d.execute_script(READ)
        time.sleep(3)
        second = d.execute_script(READ)
        if len(sys.argv) > 3:
            d.save_screenshot(sys.argv[3])
        d.find_element(By.ID, "marktext").send_keys(text)
        d.find_element(By.ID, "mark").click()
        time.sleep(1)
        log = d.find_element(By.ID, "marklog").text
    finally:
        d.quit()
print(json.dumps({"first": first, "second": second, "marklog": log}))
"#;

#[test]
fn live_page_in_chromium_shows_changing_values_and_marks() -> TestResult {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("run.mcap");
    let run = LiveRun::start(&out, &[])?;
    let url = format!("http://{}/?token={}", run.addr, run.token);
    let shot = std::env::var("HYDROBENCH_LIVE_SCREENSHOT").unwrap_or_default();
    let mut args = vec![url.as_str(), "operator: load changed"];
    if !shot.is_empty() {
        args.push(&shot);
    }
    let seen: Value = serde_json::from_str(&python(BROWSER, &args)?)?;
    std::thread::sleep(Duration::from_millis(500));
    run.stop()?;
    assert_eq!(seen["second"]["conn"], "connected", "{seen}");
    let values = |k: &str| -> Vec<String> {
        seen[k]["values"]
            .as_array()
            .map(|v| {
                v.iter()
                    .filter_map(|x| x.as_str().map(str::to_owned))
                    .collect()
            })
            .unwrap_or_default()
    };
    let (a, b) = (values("first"), values("second"));
    assert_eq!(
        a.len(),
        5,
        "five tiles (four pressures, boom angle): {seen}"
    );
    assert!(
        a.iter().all(|v| v.parse::<f64>().is_ok()),
        "numbers shown: {a:?}"
    );
    assert_ne!(a, b, "the values did not change in 3 s");
    let frames = |k: &str| -> Option<u64> {
        seen[k]["health"]
            .as_array()?
            .iter()
            .find_map(|r| r.as_str()?.strip_prefix("frames")?.trim().parse().ok())
    };
    let (f1, f2) = (
        frames("first").ok_or("frames")?,
        frames("second").ok_or("frames")?,
    );
    // 3 s at the stand's ~2,200 frames/s
    assert!(f2 > f1 + 5000, "frames {f1} -> {f2}");
    assert!(
        seen["marklog"]
            .as_str()
            .unwrap_or("")
            .starts_with("marked:"),
        "{seen}"
    );
    let file: Value = serde_json::from_str(&python(FILE, &[out.to_str().ok_or("utf8")?, "-"])?)?;
    let marks: Vec<&Value> = file["events"]
        .as_array()
        .ok_or("events")?
        .iter()
        .filter(|e| e["kind"] == "mark")
        .collect();
    assert_eq!(marks.len(), 1, "{:?}", file["events"]);
    assert_eq!(marks[0]["text"], "operator: load changed");
    Ok(())
}

#[test]
fn a_thousand_idle_connections_cost_the_file_no_frame() -> TestResult {
    let dir = tempfile::tempdir()?;
    let reference = reference_frames(dir.path())?;
    let out = dir.path().join("run.mcap");
    let run = LiveRun::start(&out, &[])?;
    // 1000 connections that send nothing: 64 are served (and time out after 5 s), the
    // rest get 503 at once
    let mut idle = Vec::new();
    for _ in 0..1000 {
        match TcpStream::connect(&run.addr) {
            Ok(s) => idle.push(s),
            Err(e) => return Err(format!("connect {}: {e}", idle.len()).into()),
        }
    }
    // refused: a 503, or (when the request arrives after the refusal closed the socket)
    // a reset
    match http(&run.addr, "GET", "/status", "") {
        Ok((code, body)) => {
            assert_eq!(code, 503, "{body}");
            assert!(body.contains("too many live connections"), "{body}");
        }
        Err(e) => assert!(e.to_string().contains("reset"), "{e}"),
    }
    std::thread::sleep(Duration::from_secs(2));
    drop(idle);
    // the served ones end at their 5 s read timeout at the latest
    std::thread::sleep(Duration::from_secs(6));
    let (code, status) = http(&run.addr, "GET", "/status", "")?;
    assert_eq!(code, 200, "{status}");
    run.stop()?;
    let rec = read_recording(&std::fs::read(&out)?)?;
    assert_eq!(rec.damage, None);
    let n = rec.frames.len();
    assert!(n > 8 * 2000, "{n} frames in ~9 s");
    assert!(
        rec.frames[..] == reference[..n],
        "the file is not the reference run's prefix"
    );
    Ok(())
}

/// Opens the live page in headless Chromium at each width of argv[2..] (px) and prints,
/// per width, the document's scroll and client widths and the run table's rows.
const LAYOUT: &str = r#"
import json, os, sys, tempfile, time
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
os.environ.setdefault("SE_OFFLINE", "true")
url, widths = sys.argv[1], [int(w) for w in sys.argv[2:]]
chromium = os.environ.get("HYDROBENCH_CHROMIUM", "/usr/bin/chromium")
driver_path = os.environ.get("HYDROBENCH_CHROMEDRIVER", "/usr/bin/chromedriver")
READ = """const d = document.documentElement;
return {scrollWidth: d.scrollWidth, clientWidth: d.clientWidth, innerWidth: window.innerWidth,
  tiles: document.querySelectorAll('.tile').length,
  run: Array.from(document.querySelectorAll('#run tr')).map(r => Array.from(r.cells).map(c => c.textContent))};"""
res = {}
with tempfile.TemporaryDirectory(prefix="hb-live-") as profile:
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for arg in ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                "--disable-background-networking", "--disable-component-update",
                "--disable-dev-shm-usage", f"--user-data-dir={profile}"):
        opts.add_argument(arg)
    d = webdriver.Chrome(service=Service(executable_path=driver_path), options=opts)
    try:
        d.get(url)
        for w in widths:
            d.set_window_size(w, 900)
            time.sleep(2)
            res[str(w)] = d.execute_script(READ)
    finally:
        d.quit()
print(json.dumps(res))
"#;

#[test]
fn live_page_fits_the_width_and_rounds_the_run_metadata() -> TestResult {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("run.mcap");
    let run = LiveRun::start(&out, &[])?;
    let url = format!("http://{}/", run.addr);
    let seen: Value = serde_json::from_str(&python(LAYOUT, &[&url, "1280", "1400", "1920"])?)?;
    run.stop()?;
    for w in ["1280", "1400", "1920"] {
        let v = &seen[w];
        let (scroll, client) = (
            v["scrollWidth"].as_u64().ok_or("scrollWidth")?,
            v["clientWidth"].as_u64().ok_or("clientWidth")?,
        );
        // the window is that wide (less a scroll bar at most)
        let inner = v["innerWidth"].as_u64().ok_or("innerWidth")?;
        assert_eq!(inner.to_string(), w, "{v}");
        assert_eq!(v["tiles"], 5, "the page was not filled in: {v}");
        assert!(
            scroll <= client,
            "{w} px: scrolls sideways ({scroll} > {client})"
        );
        let rows = v["run"].as_array().ok_or("run rows")?;
        let value = |k: &str| {
            rows.iter()
                .find(|r| r[0] == k)
                .and_then(|r| r[1].as_str())
                .map(str::to_owned)
        };
        // 0.05 degree of angle noise in rad, 0.05 * pi / 180 = 0.000872664..., to 4
        // significant digits as the report shows it
        assert_eq!(value("noise.phi").as_deref(), Some("0.0008727"), "{v}");
        assert_eq!(value("operator").as_deref(), Some("ana"), "{v}");
    }
    Ok(())
}
