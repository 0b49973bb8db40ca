//! Reading recordings back: finished (indexed) files and unfinished ones alike.
//!
//! The data section is scanned record by record, so a file whose writer died (no
//! summary, a chunk cut in half) still yields every message of every closed chunk;
//! [`Recording::damage`] then says what was cut and where. A finished file's
//! summary is cross-checked against what the scan found.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::records::Record;

use crate::decode::Decoder;
use crate::frame::Frame;
use crate::sink::{EVENTS_TOPIC, RAW_ENCODING, decode_raw};
use crate::stand::StandConfig;
use crate::{Error, Result};

/// An attachment (the recording's `stand.dbc` and `stand.toml`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Attachment {
    /// File name.
    pub name: String,
    /// Media type.
    pub media_type: String,
    /// Content.
    pub data: Vec<u8>,
}

/// What happened besides frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// The kernel dropped `dropped` frames (`total` so far on that socket).
    Drop {
        /// Frames dropped since the previous report.
        dropped: u32,
        /// Total on this socket.
        total: u32,
    },
}

/// An event of the `/events` channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Event {
    /// Time \[ns\].
    pub t_ns: u64,
    /// Interface index.
    pub iface: u16,
    /// What happened.
    pub kind: EventKind,
}

/// One channel of the file and how many messages it had.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSummary {
    /// Channel id.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding.
    pub message_encoding: String,
    /// Schema name ("" without schema).
    pub schema_name: String,
    /// Messages read.
    pub messages: u64,
}

/// A recording read back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    /// Interface names; [`Frame::iface`] indexes this.
    pub interfaces: Vec<String>,
    /// Raw frames in log-time order (ties in file order).
    pub frames: Vec<Frame>,
    /// Kernel drop reports in log-time order.
    pub events: Vec<Event>,
    /// Metadata records by name (`run`, `acquisition`).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Attachments in file order.
    pub attachments: Vec<Attachment>,
    /// Every channel with its message count.
    pub channels: Vec<ChannelSummary>,
    /// Messages read (all channels).
    pub message_count: u64,
    /// `None` for an intact file, else what was cut or corrupt.
    pub damage: Option<String>,
}

/// One record of the data section, as [`scan`] hands it out.
pub(crate) enum Item<'a> {
    Schema {
        id: u16,
        name: &'a str,
        encoding: &'a str,
        data: &'a [u8],
    },
    Channel(&'a mcap::records::Channel),
    Message {
        header: mcap::records::MessageHeader,
        data: &'a [u8],
    },
    Attachment {
        log_time: u64,
        create_time: u64,
        name: &'a str,
        media_type: &'a str,
        data: &'a [u8],
    },
    Metadata(&'a mcap::records::Metadata),
}

fn op_name(op: u8) -> &'static str {
    match op {
        0x01 => "header",
        0x02 => "footer",
        0x03 => "schema",
        0x04 => "channel",
        0x05 => "message",
        0x06 => "chunk",
        0x07 => "message index",
        0x08 => "chunk index",
        0x09 => "attachment",
        0x0A => "attachment index",
        0x0B => "statistics",
        0x0C => "metadata",
        0x0D => "metadata index",
        0x0E => "summary offset",
        0x0F => "data end",
        _ => "unknown",
    }
}

/// Walks the records in `buf` (no magic), calling `f`; returns the damage found.
fn walk<'a>(
    buf: &'a [u8],
    base: usize,
    in_chunk: bool,
    f: &mut dyn FnMut(Item<'_>) -> Result<()>,
    chunks: &mut u64,
) -> Result<(usize, Option<String>, bool)> {
    let mut pos = 0usize;
    while pos < buf.len() {
        let at = base + pos;
        let Some(head) = buf.get(pos..pos + 9) else {
            return Ok((
                pos,
                Some(format!(
                    "file ends at byte {} inside a record header at byte {at}",
                    base + buf.len()
                )),
                false,
            ));
        };
        let op = head[0];
        let len = u64::from_le_bytes([
            head[1], head[2], head[3], head[4], head[5], head[6], head[7], head[8],
        ]);
        let body_start = pos + 9;
        let available = (buf.len() - body_start) as u64;
        if len > available {
            let what = if in_chunk { "inside a chunk" } else { "" };
            return Ok((
                pos,
                Some(format!(
                    "{} record{what} at byte {at} needs {len} bytes but the file ends after {available} ({} closed chunks read)",
                    op_name(op),
                    chunks
                )),
                false,
            ));
        }
        let body = &buf[body_start..body_start + len as usize];
        pos = body_start + len as usize;
        if op == 0x0F {
            return Ok((pos, None, true));
        }
        if fields_fit(op, body).is_none() {
            return Ok((
                pos,
                Some(format!(
                    "{} record at byte {at} is corrupt: a length inside it exceeds its {len} bytes",
                    op_name(op)
                )),
                false,
            ));
        }
        let record = match mcap::parse_record(op, body) {
            Ok(r) => r,
            Err(e) => {
                return Ok((
                    pos,
                    Some(format!(
                        "{} record at byte {at} is corrupt: {e}",
                        op_name(op)
                    )),
                    false,
                ));
            }
        };
        match record {
            Record::Schema { header, data } => {
                f(Item::Schema {
                    id: header.id,
                    name: &header.name,
                    encoding: &header.encoding,
                    data: &data,
                })?;
            }
            Record::Channel(c) => f(Item::Channel(&c))?,
            Record::Message { header, data } => f(Item::Message {
                header,
                data: &data,
            })?,
            Record::Attachment { header, data, .. } => f(Item::Attachment {
                log_time: header.log_time,
                create_time: header.create_time,
                name: &header.name,
                media_type: &header.media_type,
                data: &data,
            })?,
            Record::Metadata(m) => f(Item::Metadata(&m))?,
            Record::Chunk { header, data } if !in_chunk => {
                let inner = match header.compression.as_str() {
                    "" => Ok(data.into_owned()),
                    "zstd" => unzstd(&data, header.uncompressed_size),
                    other => Err(format!("compression \"{other}\" is not supported")),
                };
                let inner = match inner {
                    Ok(b)
                        if header.uncompressed_crc != 0
                            && crc32fast::hash(&b) != header.uncompressed_crc =>
                    {
                        Err("CRC mismatch".to_owned())
                    }
                    other => other,
                };
                match inner {
                    Ok(b) => {
                        let (_, damage, _) = walk(&b, 0, true, f, chunks)?;
                        if let Some(d) = damage {
                            return Ok((pos, Some(format!("chunk at byte {at}: {d}")), false));
                        }
                        *chunks += 1;
                    }
                    Err(e) => {
                        return Ok((
                            pos,
                            Some(format!("chunk at byte {at} is corrupt: {e}")),
                            false,
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    let end = if in_chunk {
        None
    } else {
        Some(format!(
            "file ends at byte {} without a data end record: the recording was not finished",
            base + buf.len()
        ))
    };
    Ok((pos, end, false))
}

/// The mcap crate trusts the length fields inside a record: a string's u32 length is
/// allocated before it is read (a 4 GiB `malloc` from a 20-byte record, found by
/// fuzz/mcap_read), and an attachment shorter than its header plus CRC panics. This
/// checks those fields against the record's real size before the crate parses it.
fn fields_fit(op: u8, body: &[u8]) -> Option<()> {
    fn take<'a>(b: &mut &'a [u8], n: u64) -> Option<&'a [u8]> {
        let (head, rest) = b.split_at_checked(usize::try_from(n).ok()?)?;
        *b = rest;
        Some(head)
    }
    /// A little-endian integer of `bytes` bytes.
    fn len(b: &mut &[u8], bytes: u64) -> Option<u64> {
        Some(
            take(b, bytes)?
                .iter()
                .rev()
                .fold(0, |v, &x| v << 8 | u64::from(x)),
        )
    }
    fn string(b: &mut &[u8]) -> Option<()> {
        let n = len(b, 4)?;
        take(b, n).map(|_| ())
    }
    fn map(b: &mut &[u8]) -> Option<()> {
        let n = len(b, 4)?;
        let mut m = take(b, n)?;
        while !m.is_empty() {
            string(&mut m)?;
            string(&mut m)?;
        }
        Some(())
    }
    let b = &mut &body[..];
    match op {
        // header: profile, library
        0x01 => {
            string(b)?;
            string(b)?;
        }
        // schema: id, name, encoding (the crate checks the data length)
        0x03 => {
            take(b, 2)?;
            string(b)?;
            string(b)?;
        }
        // channel: id, schema id, topic, message encoding, metadata
        0x04 => {
            take(b, 4)?;
            string(b)?;
            string(b)?;
            map(b)?;
        }
        // chunk: times, uncompressed size and crc, compression (the crate checks the rest)
        0x06 => {
            take(b, 28)?;
            string(b)?;
        }
        // chunk index: times, offset, length, message index offsets, index length,
        // compression
        0x08 => {
            take(b, 32)?;
            let n = len(b, 4)?;
            take(b, n)?;
            take(b, 8)?;
            string(b)?;
        }
        // attachment: times, name, media type, data, crc
        0x09 => {
            take(b, 16)?;
            string(b)?;
            string(b)?;
            let n = len(b, 8)?;
            take(b, n)?;
            take(b, 4)?;
        }
        // attachment index: offset, length, times, size, name, media type
        0x0A => {
            take(b, 40)?;
            string(b)?;
            string(b)?;
        }
        // metadata: name, map
        0x0C => {
            string(b)?;
            map(b)?;
        }
        // metadata index: offset, length, name
        0x0D => {
            take(b, 16)?;
            string(b)?;
        }
        _ => {}
    }
    Some(())
}

/// True when every record of the summary section passes [`fields_fit`], so that
/// `mcap::Summary::read` cannot be made to allocate by a hostile summary.
fn summary_fits(bytes: &[u8]) -> bool {
    let magic = mcap::MAGIC.len();
    // footer record: opcode, u64 length 20, summary start, summary offset start, crc
    let Some(footer_at) = bytes.len().checked_sub(magic + 29) else {
        return false;
    };
    let Some(start) = bytes.get(footer_at + 9..footer_at + 17) else {
        return false;
    };
    let start = u64::from_le_bytes(start.try_into().unwrap_or_default());
    let Ok(mut pos) = usize::try_from(start) else {
        return false;
    };
    if start == 0 {
        return true; // no summary section: the crate reads nothing
    }
    while pos < footer_at {
        let Some(head) = bytes.get(pos..pos + 9) else {
            return false;
        };
        let n = u64::from_le_bytes(head[1..9].try_into().unwrap_or_default());
        let Some(body) = usize::try_from(n)
            .ok()
            .and_then(|n| bytes.get(pos + 9..(pos + 9).checked_add(n)?))
        else {
            return false;
        };
        if fields_fit(head[0], body).is_none() {
            return false;
        }
        pos += 9 + body.len();
    }
    pos == footer_at
}

/// Decompresses a zstd chunk that claims `size` bytes. Memory grows with the data
/// actually decompressed, so a corrupt size field cannot demand a huge allocation.
fn unzstd(data: &[u8], size: u64) -> std::result::Result<Vec<u8>, String> {
    use std::io::Read;
    let mut out = Vec::with_capacity(usize::try_from(size.min(16 << 20)).unwrap_or(0));
    zstd::stream::read::Decoder::new(data)
        .and_then(|d| d.take(size).read_to_end(&mut out))
        .map_err(|e| e.to_string())?;
    if out.len() as u64 != size {
        return Err(format!(
            "decompresses to {} bytes, the header says {size}",
            out.len()
        ));
    }
    Ok(out)
}

/// Scans an MCAP file's data section; returns the damage (None when intact).
pub(crate) fn scan(
    bytes: &[u8],
    f: &mut dyn FnMut(Item<'_>) -> Result<()>,
) -> Result<Option<String>> {
    let magic = mcap::MAGIC;
    if bytes.len() < magic.len() {
        if magic.starts_with(bytes) {
            return Ok(Some(format!(
                "file ends at byte {} inside the MCAP magic",
                bytes.len()
            )));
        }
        return Err(Error::Recording(format!(
            "not an MCAP file: {} bytes, no magic",
            bytes.len()
        )));
    }
    if &bytes[..magic.len()] != magic {
        return Err(Error::Recording(format!(
            "not an MCAP file: starts with {:02X?}, expected {:02X?}",
            &bytes[..magic.len()],
            magic
        )));
    }
    let mut chunks = 0;
    let (_, damage, data_end) = walk(&bytes[magic.len()..], magic.len(), false, f, &mut chunks)?;
    if damage.is_some() {
        return Ok(damage);
    }
    if data_end && !bytes.ends_with(magic) {
        return Ok(Some(
            "the summary section after the data end record is cut (no closing magic)".into(),
        ));
    }
    Ok(None)
}

impl Recording {
    /// Reads a recording from a file (see [`read_recording`]).
    pub fn open(path: impl AsRef<Path>) -> Result<Recording> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| {
            std::io::Error::new(e.kind(), format!("reading {}: {e}", path.display()))
        })?;
        read_recording(&bytes).map_err(|e| match e {
            Error::Recording(m) => Error::Recording(format!("{}: {m}", path.display())),
            e => e,
        })
    }

    /// The attachment called `name`.
    pub fn attachment(&self, name: &str) -> Option<&Attachment> {
        self.attachments.iter().find(|a| a.name == name)
    }

    /// A decoder built from the recording's own `stand.dbc` and `stand.toml`.
    pub fn decoder(&self) -> Result<Decoder> {
        let text = |name: &str| -> Result<&str> {
            let a = self
                .attachment(name)
                .ok_or_else(|| Error::Recording(format!("no attachment named {name}")))?;
            std::str::from_utf8(&a.data)
                .map_err(|e| Error::Recording(format!("attachment {name} is not UTF-8: {e}")))
        };
        let stand = StandConfig::from_toml_str(text("stand.toml")?)?;
        Decoder::new(text("stand.dbc")?, &stand)
    }
}

/// Reads a recording written by this crate from memory.
pub fn read_recording(bytes: &[u8]) -> Result<Recording> {
    struct Chan {
        topic: String,
        encoding: String,
        schema: u16,
        iface: Option<u16>,
        messages: u64,
    }
    let mut rec = Recording::default();
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut chans: BTreeMap<u16, Chan> = BTreeMap::new();
    let mut bad = None;
    let mut damage = scan(bytes, &mut |item| {
        match item {
            Item::Schema { id, name, .. } => {
                schemas.insert(id, name.to_owned());
            }
            Item::Channel(c) => {
                let iface = if c.message_encoding == RAW_ENCODING {
                    let index: u16 = c
                        .metadata
                        .get("iface_index")
                        .and_then(|v| v.parse().ok())
                        .ok_or_else(|| {
                            Error::Recording(format!(
                                "raw channel {} has no iface_index metadata",
                                c.topic
                            ))
                        })?;
                    let name = c
                        .metadata
                        .get("iface")
                        .cloned()
                        .unwrap_or_else(|| c.topic.trim_start_matches("/can/").to_owned());
                    let i = usize::from(index);
                    if rec.interfaces.len() <= i {
                        rec.interfaces.resize(i + 1, String::new());
                    }
                    rec.interfaces[i] = name;
                    Some(index)
                } else {
                    None
                };
                chans.entry(c.id).or_insert(Chan {
                    topic: c.topic.clone(),
                    encoding: c.message_encoding.clone(),
                    schema: c.schema_id,
                    iface,
                    messages: 0,
                });
            }
            Item::Message { header, data } => {
                rec.message_count += 1;
                let Some(ch) = chans.get_mut(&header.channel_id) else {
                    bad.get_or_insert_with(|| {
                        format!(
                            "message on unknown channel {} at {} ns",
                            header.channel_id, header.log_time
                        )
                    });
                    return Ok(());
                };
                ch.messages += 1;
                if let Some(iface) = ch.iface {
                    match decode_raw(header.log_time, iface, data) {
                        Some(frame) => rec.frames.push(frame),
                        None => {
                            bad.get_or_insert_with(|| {
                                format!(
                                    "message {} on {} is not a valid raw frame ({} bytes)",
                                    header.sequence,
                                    ch.topic,
                                    data.len()
                                )
                            });
                        }
                    }
                } else if ch.topic == EVENTS_TOPIC
                    && let Some(e) = parse_event(header.log_time, data)
                {
                    rec.events.push(e);
                }
            }
            Item::Attachment {
                name,
                media_type,
                data,
                ..
            } => rec.attachments.push(Attachment {
                name: name.to_owned(),
                media_type: media_type.to_owned(),
                data: data.to_vec(),
            }),
            Item::Metadata(m) => {
                rec.metadata.insert(m.name.clone(), m.metadata.clone());
            }
        }
        Ok(())
    })?;
    if damage.is_none()
        && summary_fits(bytes)
        && let Ok(Some(summary)) = mcap::Summary::read(bytes)
        && let Some(stats) = summary.stats
        && stats.message_count != rec.message_count
    {
        damage = Some(format!(
            "the summary counts {} messages, the data section has {}",
            stats.message_count, rec.message_count
        ));
    }
    rec.damage = match (damage, bad) {
        (Some(d), Some(b)) => Some(format!("{d}; {b}")),
        (d, b) => d.or(b),
    };
    rec.frames.sort_by_key(|f| f.t_ns);
    rec.events.sort_by_key(|e| e.t_ns);
    rec.channels = chans
        .into_iter()
        .map(|(id, c)| ChannelSummary {
            id,
            schema_name: schemas.get(&c.schema).cloned().unwrap_or_default(),
            topic: c.topic,
            message_encoding: c.encoding,
            messages: c.messages,
        })
        .collect();
    Ok(rec)
}

fn parse_event(t_ns: u64, data: &[u8]) -> Option<Event> {
    let v: serde_json::Value = serde_json::from_slice(data).ok()?;
    let iface = u16::try_from(v.get("iface_index")?.as_u64()?).ok()?;
    match v.get("kind")?.as_str()? {
        "drop" => Some(Event {
            t_ns,
            iface,
            kind: EventKind::Drop {
                dropped: u32::try_from(v.get("dropped")?.as_u64()?).ok()?,
                total: u32::try_from(v.get("total")?.as_u64()?).ok()?,
            },
        }),
        _ => None,
    }
}
