//! The MCAP sink of one recording ([`McapSink`]), the [`Sink`] trait every sink implements,
//! its options, and the [`Tap`] through which the live view sees what is written.

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::time::{Duration, Instant};

use crate::{Error, Result};
use hydrobench_can::decode::{Decoder, Sample, SampleStatus};
use hydrobench_can::frame::{Frame, FrameKind};
use hydrobench_can::stand::Role;

use super::counters::Counters;
use super::json::{DecodedText, decoded_json};
use super::mcap_writer::{self, McapWriter};
use super::wire;
use super::wire::*;

/// Where the pipeline puts a source's events, one method per kind of event. A sink
/// that has no place for a kind (a candump log for notices, a bus for drop reports)
/// accepts it and leaves it out: the provided methods do that.
pub trait Sink {
    /// Frames with interface index `iface` come from `name` (announced before the first
    /// of them; indexes count from 0 in the order announced).
    fn interface(&mut self, iface: u16, name: &str) -> Result<()>;
    /// A frame.
    fn frame(&mut self, frame: &Frame) -> Result<()>;
    /// The kernel dropped `dropped` frames on `iface` (`total` so far on that socket).
    fn drop_report(&mut self, t_ns: u64, iface: u16, dropped: u32, total: u32) -> Result<()> {
        let _ = (t_ns, iface, dropped, total);
        Ok(())
    }
    /// Something worth logging that is not a frame (e.g. an interface went down).
    fn notice(&mut self, t_ns: u64, iface: u16, message: &str) -> Result<()> {
        let _ = (t_ns, iface, message);
        Ok(())
    }
    /// A malformed input line was skipped.
    fn bad_line(&mut self) -> Result<()> {
        Ok(())
    }
    /// Nothing arrived for a while: a chance to write out what is due.
    fn idle(&mut self) -> Result<()> {
        Ok(())
    }
}

/// A channel of a recording as a live viewer needs it (the Foxglove WebSocket protocol's
/// `advertise` carries these fields).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// The MCAP channel id (also the live channel id).
    pub id: u16,
    /// `/decoded/PressuresBoom`, `/can/can0`, `/events`.
    pub topic: String,
    /// Message encoding (`json`, [`RAW_ENCODING`]).
    pub encoding: String,
    /// Schema name.
    pub schema_name: String,
    /// Schema encoding (`jsonschema`, or the raw layout's encoding).
    pub schema_encoding: String,
    /// The schema's text.
    pub schema: String,
}

/// Listens to a recording's messages as they are written, the bytes the file gets (the
/// live view, `hydrobench_acquire::live`). The sink asks [`Tap::wants`] before each message, so that
/// a channel nobody watches costs one atomic load.
pub trait Tap: Send {
    /// A channel of the recording (all of them, before their first message).
    fn channel(&mut self, channel: &ChannelInfo);
    /// Whether a viewer listens on `channel` now.
    fn wants(&self, channel: u16) -> bool;
    /// A message as written into the file.
    fn message(&mut self, channel: u16, log_time: u64, data: &[u8]);
    /// Operator marks to write on `/events` (asked every 64 frames and when idle).
    fn take_marks(&mut self) -> Vec<String>;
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
    /// [`super::FileSink`] only: `fsync` the file at every chunk flush, so that a power loss
    /// loses at most `flush_ns` (the recorder sets it; imports do not need it).
    pub fsync: bool,
    /// [`super::FileSink`] only: overwrite a file that exists (`--force`); without it an existing
    /// `out` or rotation file is refused ([`crate::Error::Exists`]) and left as it was.
    pub overwrite: bool,
}

impl Default for SinkOptions {
    fn default() -> Self {
        SinkOptions {
            flush_ns: 500_000_000,
            zstd_level: 1,
            fsync: false,
            overwrite: false,
        }
    }
}

/// Writes one MCAP recording. Create with [`McapSink::new`], feed frames, [`McapSink::finish`].
/// Chunks are compressed and written on a writer thread (see `mcap_writer`).
pub struct McapSink<W: Write + Seek + Send + 'static> {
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
    /// The decoded messages' keys and number texts.
    text: DecodedText,
    last_flush_t: Option<u64>,
    last_flush_wall: Instant,
    /// Frames since the wall clock was last read (it is read every 32 frames).
    since_clock: u32,
    counters: Counters,
    latest: [Option<f64>; Role::COUNT],
    /// Every channel, for a tap set later.
    channel_infos: Vec<ChannelInfo>,
    tap: Option<Box<dyn Tap>>,
    /// Frames since the tap was last asked for marks.
    since_marks: u32,
    /// Time of the latest frame \[ns\] (a mark's time).
    last_t_ns: Option<u64>,
    /// Keys the source adds to the `acquisition` record (its own counters).
    acquisition_extra: BTreeMap<String, String>,
}

impl<W: Write + Seek + Send + 'static> McapSink<W> {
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
        let mut channel_infos = Vec::new();
        let mut json_channel = |writer: &mut McapWriter<W>,
                                topic: String,
                                schema_name: &str,
                                schema: &str,
                                meta: &BTreeMap<String, String>|
         -> Result<u16> {
            let sid = writer.add_schema(schema_name, "jsonschema", schema.as_bytes())?;
            let id = writer.add_channel(sid, &topic, "json", meta)?;
            channel_infos.push(ChannelInfo {
                id,
                topic,
                encoding: "json".into(),
                schema_name: schema_name.into(),
                schema_encoding: "jsonschema".into(),
                schema: schema.into(),
            });
            Ok(id)
        };
        for m in decoder.messages() {
            let (schema, meta) = wire::decoded_channel(m);
            decoded_channels.push(json_channel(
                &mut writer,
                format!("{DECODED_TOPIC_PREFIX}{}", m.name),
                &m.name,
                &schema,
                &meta,
            )?);
        }
        let events_channel = json_channel(
            &mut writer,
            EVENTS_TOPIC.into(),
            wire::EVENTS_SCHEMA_NAME,
            wire::EVENTS_SCHEMA,
            &BTreeMap::new(),
        )?;
        let text = DecodedText::new(decoder.messages());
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
            text,
            last_flush_t: None,
            last_flush_wall: Instant::now(),
            since_clock: 0,
            counters: Counters::default(),
            latest: [None; Role::COUNT],
            channel_infos,
            tap: None,
            since_marks: 0,
            last_t_ns: None,
            acquisition_extra: BTreeMap::new(),
        })
    }

    /// Sends every message written from now on to `tap` too (its channels first).
    pub fn set_tap(&mut self, mut tap: Box<dyn Tap>) {
        for c in &self.channel_infos {
            tap.channel(c);
        }
        self.tap = Some(tap);
    }

    /// The tap, taken out (for the next file of a rotation).
    pub fn take_tap(&mut self) -> Option<Box<dyn Tap>> {
        self.tap.take()
    }

    /// Writes the marks the tap holds on `/events`.
    fn write_marks(&mut self) -> Result<()> {
        let Some(tap) = self.tap.as_mut() else {
            return Ok(());
        };
        let marks = tap.take_marks();
        for text in marks {
            let t_ns = self.last_t_ns.unwrap_or_else(|| {
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_nanos() as u64)
            });
            self.write_event(
                t_ns,
                &serde_json::json!({"kind": "mark", "text": text, "source": "live"}),
            )?;
        }
        Ok(())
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
        self.counters.add_interface();
        let info = ChannelInfo {
            id: ch,
            topic: format!("{RAW_TOPIC_PREFIX}{name}"),
            encoding: RAW_ENCODING.into(),
            schema_name: RAW_SCHEMA_NAME.into(),
            schema_encoding: RAW_ENCODING.into(),
            schema: RAW_LAYOUT.into(),
        };
        if let Some(tap) = self.tap.as_mut() {
            tap.channel(&info);
        }
        self.channel_infos.push(info);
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
        let Some(&channel_id) = self.raw_channels.get(usize::from(frame.iface)) else {
            return Err(Error::Recording(format!(
                "frame at {} ns names interface index {} but only {} are registered",
                frame.t_ns,
                frame.iface,
                self.raw_channels.len()
            )));
        };
        self.maybe_flush(frame.t_ns)?;
        self.last_t_ns = Some(frame.t_ns);
        if self.tap.is_some() {
            self.since_marks += 1;
            if self.since_marks >= 64 {
                self.since_marks = 0;
                self.write_marks()?;
            }
        }
        let sequence = self.next_seq();
        let data = self
            .writer
            .write_message_with(channel_id, sequence, frame.t_ns, |b| encode_raw(frame, b))?;
        if let Some(tap) = self.tap.as_mut()
            && tap.wants(channel_id)
        {
            tap.message(channel_id, frame.t_ns, data);
        }
        let key = self.counters.count_frame(frame);
        self.samples.clear();
        if matches!(frame.kind, FrameKind::Error | FrameKind::Remote) {
            return Ok(());
        }
        let samples = &mut self.samples;
        let msg = self.decoder.decode(frame, &mut |s| samples.push(s));
        if frame.extended
            && let Some(claim) = self.decoder.address_claim(frame)
        {
            self.write_event(
                frame.t_ns,
                &serde_json::json!({"kind": "address_claim", "iface_index": frame.iface, "source_address": claim.source_address, "name": format!("{:016X}", claim.name)}),
            )?;
        }
        let Some(msg) = msg else {
            self.counters.count_unknown(key);
            return Ok(());
        };
        for s in &self.samples {
            self.counters.count_value(s.status);
            if s.status == SampleStatus::Valid
                && let Some(r) = s.role
            {
                self.latest[r.index()] = Some(s.value);
            }
        }
        let sequence = self.next_seq();
        let (samples, text) = (&self.samples, &mut self.text);
        let source_address = self.decoder.source_address(msg, frame);
        let channel_id = self.decoded_channels[usize::from(msg)];
        let data = self
            .writer
            .write_message_with(channel_id, sequence, frame.t_ns, |b| {
                decoded_json(b, samples, msg, source_address, text)
            })?;
        if let Some(tap) = self.tap.as_mut()
            && tap.wants(channel_id)
        {
            tap.message(channel_id, frame.t_ns, data);
        }
        Ok(())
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
    pub fn write_event(&mut self, t_ns: u64, event: &serde_json::Value) -> Result<()> {
        let sequence = self.next_seq();
        let text = event.to_string();
        self.writer
            .write_message(self.events_channel, sequence, t_ns, text.as_bytes())?;
        if let Some(tap) = self.tap.as_mut()
            && tap.wants(self.events_channel)
        {
            tap.message(self.events_channel, t_ns, text.as_bytes());
        }
        Ok(())
    }

    /// Adds `extra` to the `acquisition` record written at [`McapSink::finish`] (a
    /// source's own counters, e.g. the CANopen nodes lost and restarted).
    pub fn add_acquisition(&mut self, extra: BTreeMap<String, String>) {
        self.acquisition_extra.extend(extra);
    }

    /// Counts an input line that was skipped as malformed.
    pub fn count_bad_line(&mut self) {
        self.counters.bad_lines += 1;
    }

    /// Closes the open chunk if `flush_ns` of wall time passed (call when idle).
    pub fn tick(&mut self) -> Result<()> {
        self.write_marks()?;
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

    /// The samples of the last frame written (empty for a frame the DBC does not know).
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Writes a metadata record now (after the `run` record: e.g. the `tare` record when
    /// its window closes; an MCAP file may hold several, the summary indexes them all).
    pub fn write_metadata(
        &mut self,
        name: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<()> {
        self.writer.write_metadata(name, metadata)
    }

    /// What was counted so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The latest valid value of `role` (column unit), for live display.
    pub fn latest(&self, role: Role) -> Option<f64> {
        self.latest[role.index()]
    }

    /// Writes the `acquisition` record (the counters, and `writer_queue_high_water`: the
    /// deepest the writer thread's queue of closed chunks was, of
    /// `writer_queue_capacity`) and the summary, and returns the writer.
    pub fn finish(mut self) -> Result<W> {
        self.write_marks()?;
        let mut meta = self.counters.to_metadata(&self.interfaces);
        meta.append(&mut self.acquisition_extra);
        meta.insert(
            "writer_queue_high_water".into(),
            self.writer.queue_high_water().to_string(),
        );
        meta.insert(
            "writer_queue_capacity".into(),
            mcap_writer::QUEUE_JOBS.to_string(),
        );
        self.writer.write_metadata("acquisition", &meta)?;
        self.writer.finish()?;
        self.writer.into_inner()
    }
}

/// The recorder's own JSON channels (the live cycle watch's `/cycles`): one hook, apart
/// from the stand's channels above.
impl<W: Write + Seek + Send + 'static> McapSink<W> {
    /// Adds a JSON channel `topic` whose messages follow `schema` (a jsonschema named
    /// `schema_name`): written into the file now and told to the tap, as every channel is.
    /// Its messages go through [`McapSink::write_json`].
    pub fn add_json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
    ) -> Result<u16> {
        let sid = self
            .writer
            .add_schema(schema_name, "jsonschema", schema.as_bytes())?;
        let id = self
            .writer
            .add_channel(sid, topic, "json", &BTreeMap::new())?;
        let info = ChannelInfo {
            id,
            topic: topic.into(),
            encoding: "json".into(),
            schema_name: schema_name.into(),
            schema_encoding: "jsonschema".into(),
            schema: schema.into(),
        };
        if let Some(tap) = self.tap.as_mut() {
            tap.channel(&info);
        }
        self.channel_infos.push(info);
        Ok(id)
    }

    /// Writes `data` (one JSON object) at `t_ns` on `channel`, a channel of
    /// [`McapSink::add_json_channel`], into the file and to the tap.
    pub fn write_json(&mut self, channel: u16, t_ns: u64, data: &[u8]) -> Result<()> {
        if !self
            .channel_infos
            .iter()
            .any(|c| c.id == channel && c.encoding == "json")
        {
            return Err(Error::Recording(format!(
                "JSON message at {t_ns} ns for channel {channel}, which is no JSON channel"
            )));
        }
        let sequence = self.next_seq();
        self.writer.write_message(channel, sequence, t_ns, data)?;
        if let Some(tap) = self.tap.as_mut()
            && tap.wants(channel)
        {
            tap.message(channel, t_ns, data);
        }
        Ok(())
    }
}

impl<W: Write + Seek + Send + 'static> Sink for McapSink<W> {
    /// Registers the interface; its index must be the next one.
    fn interface(&mut self, iface: u16, name: &str) -> Result<()> {
        let got = self.add_interface(name)?;
        if got != iface {
            return Err(Error::Recording(format!(
                "interface {name}: source index {iface}, sink index {got}"
            )));
        }
        Ok(())
    }

    fn frame(&mut self, frame: &Frame) -> Result<()> {
        self.write_frame(frame)
    }

    fn drop_report(&mut self, t_ns: u64, iface: u16, dropped: u32, total: u32) -> Result<()> {
        self.write_drop(t_ns, iface, dropped, total)
    }

    fn notice(&mut self, t_ns: u64, iface: u16, message: &str) -> Result<()> {
        self.write_notice(t_ns, iface, message)
    }

    fn bad_line(&mut self) -> Result<()> {
        self.count_bad_line();
        Ok(())
    }

    fn idle(&mut self) -> Result<()> {
        self.tick()
    }
}
