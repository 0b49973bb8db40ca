//! The MCAP sink: raw frames, decoded signals, run metadata and the stand files.
//!
//! Layout of a recording (all times are frame timestamps, ns since the Unix epoch):
//!
//! | topic              | encoding                 | content                                   |
//! |--------------------|--------------------------|-------------------------------------------|
//! | `/can/<iface>`     | `hydrobench-can-frame`   | one raw frame per message, layout below   |
//! | `/decoded/<Msg>`   | `json` + `jsonschema`    | one object per frame: `{"Sig": value|null, "invalid": {"Sig": "error"}}` |
//! | `/events`          | `json` + `jsonschema`    | kernel drop reports `{"kind":"drop",...}` |
//!
//! Raw frame layout ([`RAW_LAYOUT`], little-endian): `u32 id` (11/29 bits, no flags),
//! `u8 flags` (bit 0 extended, 1 remote, 2 FD, 3 BRS, 4 ESI, 5 error frame, 6 FDF),
//! `u8 len`, `u8 raw_dlc`, `u8 reserved`, then the payload (`len` bytes; none for
//! remote frames). Channel metadata `iface` and `iface_index` name the interface.
//!
//! Metadata records: `run` (operator, stand, accumulator, load_kg, t_oil_c, notes and
//! any `--meta` keys) first, `acquisition` (counters, see [`Counters::to_metadata`])
//! last. Attachments `stand.dbc` and `stand.toml`. Chunks are zstd-compressed and
//! closed and flushed at least every `flush_ns` of frame time or wall time.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use crate::decode::{Decoder, Mux, Sample, SampleStatus, SignalInfo};
use crate::frame::{Frame, FrameKind};
use crate::stand::Role;
use crate::{Error, Result};

mod mcap_writer;
use mcap_writer::McapWriter;

/// Schema name of the raw frame channels.
pub const RAW_SCHEMA_NAME: &str = "hydrobench.CanFrame";
/// Schema and message encoding of the raw frame channels.
pub const RAW_ENCODING: &str = "hydrobench-can-frame";
/// The raw frame layout, stored as the schema's data.
pub const RAW_LAYOUT: &str = "hydrobench.CanFrame v1, little-endian: u32 id (11 or 29 bits, no flag bits); \
u8 flags (bit0 extended id, bit1 remote request, bit2 CAN FD, bit3 BRS, bit4 ESI, bit5 error frame (id = CAN_ERR class bits), bit6 FDF); \
u8 len (payload bytes; requested length for remote frames); u8 raw_dlc (classic 8-byte frames: DLC 9..15, else 0); u8 reserved = 0; \
then len payload bytes (none for remote frames). log_time = receive time [ns since the Unix epoch].";
/// Topic prefix of the raw frame channels.
pub const RAW_TOPIC_PREFIX: &str = "/can/";
/// Topic prefix of the decoded channels.
pub const DECODED_TOPIC_PREFIX: &str = "/decoded/";
/// Topic of the event channel.
pub const EVENTS_TOPIC: &str = "/events";

/// Encodes a frame in the raw layout (without timestamp and interface).
pub fn encode_raw(frame: &Frame, out: &mut Vec<u8>) {
    let mut flags = u8::from(frame.extended);
    match frame.kind {
        FrameKind::Data => {}
        FrameKind::Remote => flags |= 2,
        FrameKind::Fd { brs, esi, fdf } => {
            flags |= 4 | u8::from(brs) << 3 | u8::from(esi) << 4 | u8::from(fdf) << 6;
        }
        FrameKind::Error => flags |= 32,
    }
    out.extend_from_slice(&frame.id.to_le_bytes());
    out.extend_from_slice(&[flags, frame.len, frame.raw_dlc, 0]);
    out.extend_from_slice(frame.payload());
}

/// Decodes the raw layout; `None` when `bytes` is not a valid encoding.
pub fn decode_raw(t_ns: u64, iface: u16, bytes: &[u8]) -> Option<Frame> {
    let head = bytes.get(..8)?;
    let id = u32::from_le_bytes([head[0], head[1], head[2], head[3]]);
    let (flags, len, raw_dlc) = (head[4], head[5], head[6]);
    let kind = if flags & 32 != 0 {
        FrameKind::Error
    } else if flags & 4 != 0 {
        FrameKind::Fd {
            brs: flags & 8 != 0,
            esi: flags & 16 != 0,
            fdf: flags & 64 != 0,
        }
    } else if flags & 2 != 0 {
        FrameKind::Remote
    } else {
        FrameKind::Data
    };
    let payload = &bytes[8..];
    let expected = if kind == FrameKind::Remote {
        0
    } else {
        usize::from(len)
    };
    if payload.len() != expected || len > 64 || id > 0x1FFF_FFFF {
        return None;
    }
    let mut frame = Frame::data(t_ns, iface, id, &[]);
    frame.extended = flags & 1 != 0;
    frame.kind = kind;
    frame.len = len;
    frame.raw_dlc = raw_dlc;
    frame.data[..payload.len()].copy_from_slice(payload);
    Some(frame)
}

/// How often chunks are closed, how they are compressed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SinkOptions {
    /// Close and flush the open chunk after this much frame time or wall time \[ns\].
    pub flush_ns: u64,
    /// zstd level. The default, 1, compresses the stand's traffic as well as 3 does
    /// (ratio 5.07 vs 5.05 on the chunks of 1 M frames of `sim` traffic) in 80 % of the
    /// CPU time (0.23 s vs 0.29 s per 1 M frames); higher levels gain < 1 %.
    pub zstd_level: u32,
    /// [`FileSink`] only: `fsync` the file at every chunk flush, so that a power loss
    /// loses at most `flush_ns` (the recorder sets it; imports do not need it).
    pub fsync: bool,
}

impl Default for SinkOptions {
    fn default() -> Self {
        SinkOptions {
            flush_ns: 500_000_000,
            zstd_level: 1,
            fsync: false,
        }
    }
}

/// What the sink has seen; written as the `acquisition` metadata record.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Counters {
    /// Frames per interface index.
    pub frames_per_iface: Vec<u64>,
    /// Frames per (interface, id | extended << 31; error frames: class bits | 1 << 30).
    pub frames_per_id: BTreeMap<(u16, u32), u64>,
    /// Kernel drops per interface index (sum of DROPCOUNT / SO_RXQ_OVFL deltas).
    pub kernel_drops: Vec<u64>,
    /// Error frames.
    pub error_frames: u64,
    /// Error frames that reported bus-off.
    pub bus_off: u64,
    /// Remote request frames.
    pub remote_frames: u64,
    /// Data frames whose id the DBC does not know (kept raw).
    pub unknown_id_frames: u64,
    /// The unknown ids (id | extended << 31).
    pub unknown_ids: BTreeSet<u32>,
    /// Decoded values per status: valid, error, not available, out of range.
    pub values: [u64; 4],
    /// Input lines skipped as malformed (`--skip-bad`).
    pub bad_lines: u64,
    /// First and last frame timestamp \[ns\].
    pub span_ns: Option<(u64, u64)>,
}

/// Bit 30 of a counter key marks an error frame (its id holds error class bits).
const ERROR_KEY: u32 = 1 << 30;

fn id_text(key: u32) -> String {
    if key & ERROR_KEY != 0 {
        format!("ERR{:08X}", key & 0x1FFF_FFFF)
    } else if key & 1 << 31 != 0 {
        format!("{:08X}", key & 0x1FFF_FFFF)
    } else {
        format!("{key:03X}")
    }
}

impl Counters {
    /// Total frames.
    pub fn frames(&self) -> u64 {
        self.frames_per_iface.iter().sum()
    }

    /// The counters as metadata: `frames`, `frames.<iface>`, `frames.<iface>.<id>` (id as
    /// candump writes it; error frames as `ERR<class bits>`), `kernel_drops[.<iface>]`, `error_frames`, `bus_off`,
    /// `remote_frames`, `unknown_id_frames`, `unknown_ids`, `values.<status>`,
    /// `bad_lines_skipped`, `first_frame_ns`, `last_frame_ns`.
    pub fn to_metadata(&self, interfaces: &[String]) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        let name = |i: usize| {
            interfaces
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("iface{i}"))
        };
        m.insert("frames".into(), self.frames().to_string());
        for (i, n) in self.frames_per_iface.iter().enumerate() {
            m.insert(format!("frames.{}", name(i)), n.to_string());
        }
        for (&(i, key), n) in &self.frames_per_id {
            m.insert(
                format!("frames.{}.{}", name(usize::from(i)), id_text(key)),
                n.to_string(),
            );
        }
        m.insert(
            "kernel_drops".into(),
            self.kernel_drops.iter().sum::<u64>().to_string(),
        );
        for (i, n) in self.kernel_drops.iter().enumerate() {
            m.insert(format!("kernel_drops.{}", name(i)), n.to_string());
        }
        m.insert("error_frames".into(), self.error_frames.to_string());
        m.insert("bus_off".into(), self.bus_off.to_string());
        m.insert("remote_frames".into(), self.remote_frames.to_string());
        m.insert(
            "unknown_id_frames".into(),
            self.unknown_id_frames.to_string(),
        );
        let ids: Vec<String> = self.unknown_ids.iter().map(|&k| id_text(k)).collect();
        m.insert("unknown_ids".into(), ids.join(","));
        for (s, n) in [
            SampleStatus::Valid,
            SampleStatus::Error,
            SampleStatus::NotAvailable,
            SampleStatus::OutOfRange,
        ]
        .iter()
        .zip(self.values)
        {
            m.insert(format!("values.{}", s.as_str()), n.to_string());
        }
        m.insert("bad_lines_skipped".into(), self.bad_lines.to_string());
        if let Some((a, b)) = self.span_ns {
            m.insert("first_frame_ns".into(), a.to_string());
            m.insert("last_frame_ns".into(), b.to_string());
        }
        m
    }
}

/// The JSON text of decoded values: ryu's shortest round-trip text (valid JSON because
/// only finite values are Valid), with two shortcuts that give the same bytes:
/// integral values (counters, status bytes) are written as `<integer>.0` without ryu, and
/// the last text of each signal is kept per low byte of its raw value (a value is a
/// function of the signal's raw bits), so that a pressure that hovers around a level is
/// formatted once. (The profile of `import` had ryu at 18 % before.)
struct NumberText {
    floats: ryu::Buffer,
    /// [`SLOTS_PER_SIGNAL`] entries per signal: raw value, text length (0 = empty), text.
    cache: Vec<(u64, u8, [u8; 24])>,
}

const SLOTS_PER_SIGNAL: usize = 256;

impl NumberText {
    fn new(signals: usize) -> Self {
        NumberText {
            floats: ryu::Buffer::new(),
            cache: vec![(0, 0, [0; 24]); signals * SLOTS_PER_SIGNAL],
        }
    }

    /// Appends `value`, decoded from `raw` by signal `slot`.
    fn push(&mut self, b: &mut Vec<u8>, slot: usize, raw: u64, value: f64) {
        // below 1e15 ryu writes an integral value as its digits and ".0"; -0.0 goes to ryu
        // (the cast, not f64::trunc, which is a libm call on baseline x86-64)
        if value.abs() < 1e15
            && (value as i64) as f64 == value
            && (value != 0.0 || value.is_sign_positive())
        {
            let mut digits = [0u8; 20];
            let mut n = value.abs() as u64;
            let mut k = digits.len();
            loop {
                k -= 1;
                digits[k] = b'0' + (n % 10) as u8;
                n /= 10;
                if n == 0 {
                    break;
                }
            }
            if value < 0.0 {
                b.push(b'-');
            }
            b.extend_from_slice(&digits[k..]);
            b.extend_from_slice(b".0");
            return;
        }
        let Some(entry) = self
            .cache
            .get_mut(slot * SLOTS_PER_SIGNAL + (raw as usize % SLOTS_PER_SIGNAL))
        else {
            b.extend_from_slice(self.floats.format_finite(value).as_bytes());
            return;
        };
        if entry.1 == 0 || entry.0 != raw {
            let text = self.floats.format_finite(value).as_bytes();
            entry.0 = raw;
            entry.1 = text.len() as u8;
            entry.2[..text.len()].copy_from_slice(text);
        }
        b.extend_from_slice(&entry.2[..usize::from(entry.1)]);
    }
}

/// Appends the decoded message of one frame: `{"Sig":value,...}` with `null` for a
/// signal that is not a measurement, then `"invalid":{"Sig":"why"}` when there is one.
fn decoded_json(
    b: &mut Vec<u8>,
    samples: &[Sample],
    signals: &[SignalInfo],
    numbers: &mut NumberText,
    first_slot: usize,
) {
    b.push(b'{');
    for (k, s) in samples.iter().enumerate() {
        if k > 0 {
            b.push(b',');
        }
        b.push(b'"');
        b.extend_from_slice(signals[usize::from(s.signal)].name.as_bytes());
        if s.status == SampleStatus::Valid {
            b.extend_from_slice(b"\":");
            numbers.push(b, first_slot + usize::from(s.signal), s.raw, s.value);
        } else {
            b.extend_from_slice(b"\":null");
        }
    }
    if samples.iter().any(|s| s.status != SampleStatus::Valid) {
        b.extend_from_slice(b",\"invalid\":{");
        let mut first = true;
        for s in samples.iter().filter(|s| s.status != SampleStatus::Valid) {
            if !first {
                b.push(b',');
            }
            first = false;
            b.push(b'"');
            b.extend_from_slice(signals[usize::from(s.signal)].name.as_bytes());
            b.extend_from_slice(b"\":\"");
            b.extend_from_slice(s.status.as_str().as_bytes());
            b.push(b'"');
        }
        b.push(b'}');
    }
    b.push(b'}');
}

fn status_index(s: SampleStatus) -> usize {
    match s {
        SampleStatus::Valid => 0,
        SampleStatus::Error => 1,
        SampleStatus::NotAvailable => 2,
        SampleStatus::OutOfRange => 3,
    }
}

/// A `Write + Seek` that counts the bytes it was given (for rotation by size); the
/// count is shared so that it can be read while the MCAP writer owns the writer.
#[derive(Debug)]
pub struct Counting<W> {
    inner: W,
    written: Arc<AtomicU64>,
}

impl<W> Counting<W> {
    /// Wraps `inner`.
    pub fn new(inner: W) -> Self {
        Counting {
            inner,
            written: Arc::new(AtomicU64::new(0)),
        }
    }
    /// A handle on the count of bytes written so far.
    pub fn written(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.written)
    }
    /// The wrapped writer.
    pub fn into_inner(self) -> W {
        self.inner
    }
}

impl<W: Write> Write for Counting<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.written.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl<W: Seek> Seek for Counting<W> {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.inner.seek(pos)
    }
}

/// Writes one MCAP recording. Create with [`McapSink::new`], feed frames, [`McapSink::finish`].
pub struct McapSink<W: Write + Seek> {
    writer: McapWriter<W>,
    decoder: Decoder,
    opts: SinkOptions,
    interfaces: Vec<String>,
    raw_channels: Vec<u16>,
    raw_schema: u16,
    decoded_channels: Vec<u16>,
    events_channel: u16,
    seq: u32,
    samples: Vec<Sample>,
    numbers: NumberText,
    /// Per message: the index of its first signal in `numbers`' cache.
    first_slot: Vec<usize>,
    last_flush_t: Option<u64>,
    last_flush_wall: Instant,
    /// Frames since the wall clock was last read (it is read every 32 frames).
    since_clock: u32,
    counters: Counters,
    latest: [Option<f64>; 7],
}

const EVENTS_SCHEMA: &str = r#"{"type":"object","title":"hydrobench event","properties":{"kind":{"type":"string","enum":["drop","notice"]},"message":{"type":"string"},"iface":{"type":"string"},"iface_index":{"type":"integer"},"dropped":{"type":"integer"},"total":{"type":"integer"}},"required":["kind","iface","iface_index"]}"#;

impl<W: Write + Seek> McapSink<W> {
    /// Starts a recording: writes the `run` metadata and the `stand.dbc`/`stand.toml`
    /// attachments, and one decoded channel per DBC message.
    pub fn new(
        w: W,
        decoder: Decoder,
        dbc_text: &str,
        stand_toml: &str,
        run: &BTreeMap<String, String>,
        opts: SinkOptions,
    ) -> Result<Self> {
        let level = i32::try_from(opts.zstd_level)
            .map_err(|_| Error::Recording(format!("zstd level {}", opts.zstd_level)))?;
        let mut writer = McapWriter::new(
            w,
            concat!("hydrobench-acquire ", env!("CARGO_PKG_VERSION")),
            level,
            // chunks are closed by time (flush_ns); size only bounds memory
            4 << 20,
        )?;
        writer.write_metadata("run", run)?;
        for (name, media_type, text) in [
            ("stand.dbc", "text/x-dbc", dbc_text),
            ("stand.toml", "application/toml", stand_toml),
        ] {
            writer.attach(0, 0, name, media_type, text.as_bytes())?;
        }
        let raw_schema = writer.add_schema(RAW_SCHEMA_NAME, RAW_ENCODING, RAW_LAYOUT.as_bytes())?;
        let mut decoded_channels = Vec::new();
        for m in decoder.messages() {
            let mut props = String::new();
            let mut meta = BTreeMap::new();
            meta.insert(
                "can_id".to_owned(),
                id_text(m.id | u32::from(m.extended) << 31),
            );
            for s in &m.signals {
                if !props.is_empty() {
                    props.push(',');
                }
                props.push_str(&format!(
                    r#""{}":{{"type":["number","null"],"description":"[{}]{}"}}"#,
                    s.name,
                    s.unit.replace('"', "'"),
                    s.role
                        .map(|r| format!(" role {} -> column {}", r.key(), r.column()))
                        .unwrap_or_default()
                ));
                meta.insert(format!("unit.{}", s.name), s.unit.clone());
                if let Some(r) = s.role {
                    meta.insert(format!("role.{}", s.name), r.key().to_owned());
                }
                if let Mux::Multiplexed(v) = s.mux {
                    meta.insert(format!("mux.{}", s.name), v.to_string());
                }
            }
            let schema = format!(
                r#"{{"type":"object","title":"{}","properties":{{{props},"invalid":{{"type":"object","description":"signals whose value is not a measurement, with why","additionalProperties":{{"type":"string","enum":["error","not_available","out_of_range"]}}}}}}}}"#,
                m.name
            );
            let sid = writer.add_schema(&m.name, "jsonschema", schema.as_bytes())?;
            decoded_channels.push(writer.add_channel(
                sid,
                &format!("{DECODED_TOPIC_PREFIX}{}", m.name),
                "json",
                &meta,
            )?);
        }
        let sid = writer.add_schema("hydrobench.Event", "jsonschema", EVENTS_SCHEMA.as_bytes())?;
        let events_channel = writer.add_channel(sid, EVENTS_TOPIC, "json", &BTreeMap::new())?;
        let first_slot: Vec<usize> = decoder
            .messages()
            .iter()
            .scan(0, |n, m| {
                let first = *n;
                *n += m.signals.len();
                Some(first)
            })
            .collect();
        let signals = decoder.messages().iter().map(|m| m.signals.len()).sum();
        Ok(McapSink {
            writer,
            decoder,
            opts,
            interfaces: Vec::new(),
            raw_channels: Vec::new(),
            raw_schema,
            decoded_channels,
            events_channel,
            seq: 0,
            samples: Vec::with_capacity(64),
            numbers: NumberText::new(signals),
            first_slot,
            last_flush_t: None,
            last_flush_wall: Instant::now(),
            since_clock: 0,
            counters: Counters::default(),
            latest: [None; 7],
        })
    }

    /// Registers the next interface (index = number of interfaces so far).
    pub fn add_interface(&mut self, name: &str) -> Result<u16> {
        let index = u16::try_from(self.interfaces.len())
            .map_err(|_| Error::Recording("more than 65535 interfaces".into()))?;
        let mut meta = BTreeMap::new();
        meta.insert("iface".to_owned(), name.to_owned());
        meta.insert("iface_index".to_owned(), index.to_string());
        let ch = self.writer.add_channel(
            self.raw_schema,
            &format!("{RAW_TOPIC_PREFIX}{name}"),
            RAW_ENCODING,
            &meta,
        )?;
        self.interfaces.push(name.to_owned());
        self.raw_channels.push(ch);
        self.counters.frames_per_iface.push(0);
        self.counters.kernel_drops.push(0);
        Ok(index)
    }

    /// The interfaces registered so far.
    pub fn interfaces(&self) -> &[String] {
        &self.interfaces
    }

    fn next_seq(&mut self) -> u32 {
        self.seq = self.seq.wrapping_add(1);
        self.seq
    }

    /// Writes a frame raw, decodes it and writes its decoded message; counts it.
    pub fn write_frame(&mut self, frame: &Frame) -> Result<()> {
        let iface = usize::from(frame.iface);
        let Some(&channel_id) = self.raw_channels.get(iface) else {
            return Err(Error::Recording(format!(
                "frame at {} ns names interface index {} but only {} are registered",
                frame.t_ns,
                frame.iface,
                self.raw_channels.len()
            )));
        };
        self.maybe_flush(frame.t_ns)?;
        let sequence = self.next_seq();
        self.writer
            .write_message_with(channel_id, sequence, frame.t_ns, |b| encode_raw(frame, b))?;
        let c = &mut self.counters;
        c.frames_per_iface[iface] += 1;
        let key = if frame.kind == FrameKind::Error {
            frame.id | ERROR_KEY
        } else {
            frame.id | u32::from(frame.extended) << 31
        };
        *c.frames_per_id.entry((frame.iface, key)).or_insert(0) += 1;
        c.span_ns = Some(match c.span_ns {
            None => (frame.t_ns, frame.t_ns),
            Some((a, b)) => (a.min(frame.t_ns), b.max(frame.t_ns)),
        });
        match frame.kind {
            FrameKind::Error => {
                c.error_frames += 1;
                c.bus_off += u64::from(frame.is_bus_off());
                return Ok(());
            }
            FrameKind::Remote => {
                c.remote_frames += 1;
                return Ok(());
            }
            _ => {}
        }
        self.samples.clear();
        let samples = &mut self.samples;
        let Some(msg) = self.decoder.decode(frame, &mut |s| samples.push(s)) else {
            c.unknown_id_frames += 1;
            c.unknown_ids.insert(key);
            return Ok(());
        };
        for s in &self.samples {
            c.values[status_index(s.status)] += 1;
            if s.status == SampleStatus::Valid
                && let Some(r) = s.role
                && let Some(i) = Role::ALL.iter().position(|x| *x == r)
            {
                self.latest[i] = Some(s.value);
            }
        }
        let sequence = self.next_seq();
        let signals = &self.decoder.messages()[usize::from(msg)].signals;
        let (samples, numbers) = (&self.samples, &mut self.numbers);
        let first_slot = self.first_slot[usize::from(msg)];
        self.writer.write_message_with(
            self.decoded_channels[usize::from(msg)],
            sequence,
            frame.t_ns,
            |b| decoded_json(b, samples, signals, numbers, first_slot),
        )
    }

    /// Records a kernel drop report for interface `iface`.
    pub fn write_drop(&mut self, t_ns: u64, iface: u16, dropped: u32, total: u32) -> Result<()> {
        let name = self
            .interfaces
            .get(usize::from(iface))
            .ok_or_else(|| {
                Error::Recording(format!(
                    "drop report names unregistered interface index {iface}"
                ))
            })?
            .clone();
        self.counters.kernel_drops[usize::from(iface)] += u64::from(dropped);
        self.write_event(
            t_ns,
            &serde_json::json!({"kind": "drop", "iface": name, "iface_index": iface, "dropped": dropped, "total": total}),
        )
    }

    /// Records a notice (e.g. an interface went down) on `/events`.
    pub fn write_notice(&mut self, t_ns: u64, iface: u16, message: &str) -> Result<()> {
        let name = self
            .interfaces
            .get(usize::from(iface))
            .cloned()
            .unwrap_or_default();
        self.write_event(
            t_ns,
            &serde_json::json!({"kind": "notice", "iface": name, "iface_index": iface, "message": message}),
        )
    }

    /// One JSON message on `/events` (serde_json escapes interface names and messages).
    fn write_event(&mut self, t_ns: u64, event: &serde_json::Value) -> Result<()> {
        let sequence = self.next_seq();
        self.writer.write_message(
            self.events_channel,
            sequence,
            t_ns,
            event.to_string().as_bytes(),
        )
    }

    /// Counts an input line that was skipped as malformed.
    pub fn count_bad_line(&mut self) {
        self.counters.bad_lines += 1;
    }

    /// Closes the open chunk if `flush_ns` of wall time passed (call when idle).
    pub fn tick(&mut self) -> Result<()> {
        if self.last_flush_wall.elapsed() >= Duration::from_nanos(self.opts.flush_ns) {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the open chunk and flushes it to the underlying writer.
    pub fn flush(&mut self) -> Result<()> {
        self.writer.flush()?;
        self.last_flush_wall = Instant::now();
        self.last_flush_t = None;
        Ok(())
    }

    fn maybe_flush(&mut self, t_ns: u64) -> Result<()> {
        match self.last_flush_t {
            None => self.last_flush_t = Some(t_ns),
            Some(t0) if t_ns.saturating_sub(t0) >= self.opts.flush_ns => {
                self.flush()?;
                self.last_flush_t = Some(t_ns);
            }
            Some(_) => {
                // the clock costs more than the frame-time test; 32 frames are a few ms
                // even on a quiet bus
                self.since_clock += 1;
                if self.since_clock >= 32 {
                    self.since_clock = 0;
                    if self.last_flush_wall.elapsed() >= Duration::from_nanos(self.opts.flush_ns) {
                        self.flush()?;
                        self.last_flush_t = Some(t_ns);
                    }
                }
            }
        }
        Ok(())
    }

    /// What was counted so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The latest valid value of `role` (column unit), for live display.
    pub fn latest(&self, role: Role) -> Option<f64> {
        Role::ALL
            .iter()
            .position(|r| *r == role)
            .and_then(|i| self.latest[i])
    }

    /// Writes the `acquisition` record and the summary, and returns the writer.
    pub fn finish(mut self) -> Result<W> {
        let meta = self.counters.to_metadata(&self.interfaces);
        self.writer.write_metadata("acquisition", &meta)?;
        self.writer.finish()?;
        self.writer.into_inner()
    }
}

/// A file whose `flush` also syncs its data to the disk when `sync` is set.
#[derive(Debug)]
pub struct SyncFile {
    file: File,
    sync: bool,
}

impl Write for SyncFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        if self.sync {
            self.file.sync_data()
        } else {
            Ok(())
        }
    }
}

impl Seek for SyncFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.file.seek(pos)
    }
}

/// When to start a new file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rotation {
    /// After this many bytes.
    pub size_bytes: Option<u64>,
    /// After this much frame time \[ns\].
    pub duration_ns: Option<u64>,
}

/// A file sink that starts a new file when [`Rotation`] says so. Without rotation it
/// writes `out` itself; with rotation `stem-000.mcap`, `stem-001.mcap`, ... each a
/// complete recording (run metadata, attachments, its own counters).
pub struct FileSink {
    sink: Option<McapSink<Counting<BufWriter<SyncFile>>>>,
    decoder: Decoder,
    dbc: String,
    stand: String,
    run: BTreeMap<String, String>,
    opts: SinkOptions,
    rotation: Rotation,
    out: PathBuf,
    files: Vec<PathBuf>,
    file_start_ns: Option<u64>,
    written: Arc<AtomicU64>,
    totals: Counters,
}

impl FileSink {
    /// Creates the first file.
    pub fn create(
        out: &Path,
        decoder: Decoder,
        dbc: &str,
        stand: &str,
        run: &BTreeMap<String, String>,
        opts: SinkOptions,
        rotation: Rotation,
    ) -> Result<FileSink> {
        let mut s = FileSink {
            sink: None,
            decoder,
            dbc: dbc.to_owned(),
            stand: stand.to_owned(),
            run: run.clone(),
            opts,
            rotation,
            out: out.to_owned(),
            files: Vec::new(),
            file_start_ns: None,
            written: Arc::new(AtomicU64::new(0)),
            totals: Counters::default(),
        };
        s.open_next(&[])?;
        Ok(s)
    }

    fn path_for(&self, n: usize) -> PathBuf {
        if self.rotation == Rotation::default() {
            return self.out.clone();
        }
        let stem = self
            .out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "run".into());
        self.out.with_file_name(format!("{stem}-{n:03}.mcap"))
    }

    fn open_next(&mut self, interfaces: &[String]) -> Result<()> {
        let path = self.path_for(self.files.len());
        let file = File::create(&path)
            .map_err(|e| io::Error::new(e.kind(), format!("creating {}: {e}", path.display())))?;
        let counting = Counting::new(BufWriter::new(SyncFile {
            file,
            sync: self.opts.fsync,
        }));
        self.written = counting.written();
        let mut sink = McapSink::new(
            counting,
            self.decoder.clone(),
            &self.dbc,
            &self.stand,
            &self.run,
            self.opts,
        )?;
        for name in interfaces {
            sink.add_interface(name)?;
        }
        self.sink = Some(sink);
        self.files.push(path);
        self.file_start_ns = None;
        Ok(())
    }

    fn sink(&mut self) -> Result<&mut McapSink<Counting<BufWriter<SyncFile>>>> {
        self.sink
            .as_mut()
            .ok_or_else(|| Error::Recording("sink used after an error closed it".into()))
    }

    /// Registers an interface.
    pub fn add_interface(&mut self, name: &str) -> Result<u16> {
        self.sink()?.add_interface(name)
    }

    /// Writes a frame, rotating first when due.
    pub fn write_frame(&mut self, frame: &Frame) -> Result<()> {
        let start = *self.file_start_ns.get_or_insert(frame.t_ns);
        let rotate_time = self
            .rotation
            .duration_ns
            .is_some_and(|d| frame.t_ns.saturating_sub(start) >= d);
        let size = self.written.load(Ordering::Relaxed);
        let rotate_size = self.rotation.size_bytes.is_some_and(|b| size >= b);
        if rotate_time || rotate_size {
            let interfaces = self.sink()?.interfaces().to_vec();
            self.close_current()?;
            self.open_next(&interfaces)?;
            self.file_start_ns = Some(frame.t_ns);
        }
        self.sink()?.write_frame(frame)
    }

    /// Records a kernel drop report.
    pub fn write_drop(&mut self, t_ns: u64, iface: u16, dropped: u32, total: u32) -> Result<()> {
        self.sink()?.write_drop(t_ns, iface, dropped, total)
    }

    /// Records a notice.
    pub fn write_notice(&mut self, t_ns: u64, iface: u16, message: &str) -> Result<()> {
        self.sink()?.write_notice(t_ns, iface, message)
    }

    /// Counts a skipped input line.
    pub fn count_bad_line(&mut self) -> Result<()> {
        self.sink()?.count_bad_line();
        Ok(())
    }

    /// Wall-time flush check.
    pub fn tick(&mut self) -> Result<()> {
        self.sink()?.tick()
    }

    /// Counters of the current file.
    pub fn counters(&self) -> Option<&Counters> {
        self.sink.as_ref().map(|s| s.counters())
    }

    /// The latest valid value of a role.
    pub fn latest(&self, role: Role) -> Option<f64> {
        self.sink.as_ref().and_then(|s| s.latest(role))
    }

    fn close_current(&mut self) -> Result<()> {
        if let Some(sink) = self.sink.take() {
            merge(&mut self.totals, sink.counters());
            let w = sink.finish()?;
            let file = w.into_inner().into_inner().map_err(|e| e.into_error())?;
            file.file.sync_all()?;
        }
        Ok(())
    }

    /// Finishes the current file; returns the files written and the summed counters.
    pub fn finish(mut self) -> Result<(Vec<PathBuf>, Counters)> {
        self.close_current()?;
        Ok((self.files, self.totals))
    }
}

fn merge(total: &mut Counters, c: &Counters) {
    if total.frames_per_iface.len() < c.frames_per_iface.len() {
        total.frames_per_iface.resize(c.frames_per_iface.len(), 0);
        total.kernel_drops.resize(c.kernel_drops.len(), 0);
    }
    for (i, n) in c.frames_per_iface.iter().enumerate() {
        total.frames_per_iface[i] += n;
    }
    for (i, n) in c.kernel_drops.iter().enumerate() {
        total.kernel_drops[i] += n;
    }
    for (k, n) in &c.frames_per_id {
        *total.frames_per_id.entry(*k).or_insert(0) += n;
    }
    total.error_frames += c.error_frames;
    total.bus_off += c.bus_off;
    total.remote_frames += c.remote_frames;
    total.unknown_id_frames += c.unknown_id_frames;
    total.unknown_ids.extend(c.unknown_ids.iter().copied());
    for i in 0..4 {
        total.values[i] += c.values[i];
    }
    total.bad_lines += c.bad_lines;
    total.span_ns = match (total.span_ns, c.span_ns) {
        (Some((a, b)), Some((x, y))) => Some((a.min(x), b.max(y))),
        (a, b) => a.or(b),
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_text_writes_what_ryu_writes() {
        let mut numbers = NumberText::new(3);
        let mut ryu = ryu::Buffer::new();
        let mut values: Vec<(u64, f64)> = Vec::new();
        for raw in 0..70_000u64 {
            // the stand's scalings: 0.001 MPa, 0.01 deg - 180, 1/32 degC - 273, counters
            values.push((raw, raw as f64 * 0.001));
            values.push((
                raw,
                (raw as f64 * 0.01 - 180.0) * (std::f64::consts::PI / 180.0),
            ));
            values.push((raw, raw as f64 * 0.03125 - 273.0));
            values.push((raw, raw as f64));
            values.push((raw, -(raw as f64)));
        }
        for v in [
            0.0,
            -0.0,
            1e15 - 1.0,
            1e15,
            1e16,
            9_007_199_254_740_993.0,
            -1e300,
            5e-324,
        ] {
            values.push((10_000_000 + values.len() as u64, v));
        }
        // twice: the second pass reads the texts back from the cache
        for (k, (raw, v)) in values.iter().enumerate().chain(values.iter().enumerate()) {
            let mut b = Vec::new();
            // the same raw on the same slot must always carry the same value: slot by kind
            numbers.push(&mut b, k % 3, *raw + (k as u64 % 5) * 1_000_000, *v);
            assert_eq!(
                std::str::from_utf8(&b).expect("ascii"),
                ryu.format_finite(*v),
                "value {v:e}"
            );
        }
    }
}
