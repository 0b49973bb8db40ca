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

/// Decompresses and checks chunks, reusing its zstd context from one chunk to the next (a
/// fresh context per chunk cost 3 % of reading a one-hour recording).
struct Unpacker {
    zstd: zstd::zstd_safe::DCtx<'static>,
}

impl Unpacker {
    fn new() -> Result<Unpacker> {
        Ok(Unpacker {
            zstd: zstd::zstd_safe::DCtx::try_create().ok_or_else(|| {
                Error::Recording("cannot create a zstd decompression context".into())
            })?,
        })
    }

    /// The records of a chunk into `out` (cleared first): decompressed, CRC-checked.
    fn unpack(
        &mut self,
        header: &mcap::records::ChunkHeader,
        data: &[u8],
        out: &mut Vec<u8>,
    ) -> std::result::Result<(), String> {
        match header.compression.as_str() {
            "" => {
                out.clear();
                out.extend_from_slice(data);
            }
            "zstd" => unzstd(data, header.uncompressed_size, &mut self.zstd, out)?,
            other => return Err(format!("compression \"{other}\" is not supported")),
        }
        if header.uncompressed_crc != 0 && crc32fast::hash(out) != header.uncompressed_crc {
            return Err("CRC mismatch".to_owned());
        }
        Ok(())
    }
}

/// A chunk unpacked ahead: its record's offset in the file, its records, why it could not
/// be unpacked.
type Unpacked = (usize, Vec<u8>, std::result::Result<(), String>);

/// Files from this size on have their chunks unpacked on a second thread, ahead of the walk
/// (decompression was a third of reading a one-hour recording); smaller ones are not worth
/// a thread.
const UNPACK_AHEAD_FROM_BYTES: usize = 8 << 20;

/// Chunks to unpack ahead of the walk at most (about 150 kB each for the recorder's files).
const UNPACK_AHEAD_CHUNKS: usize = 16;

/// How the walk gets the records of a top-level chunk: unpacked here, or by the thread of
/// [`unpack_ahead`] (falling back to here for a chunk that thread did not unpack).
struct Chunks {
    unpacker: Unpacker,
    /// The buffer of the chunk unpacked here, reused.
    data: Vec<u8>,
    ahead: Option<Ahead>,
}

/// The receiving end of [`unpack_ahead`].
struct Ahead {
    unpacked: std::sync::mpsc::Receiver<Unpacked>,
    /// Buffers walked, handed back for reuse.
    spare: std::sync::mpsc::Sender<Vec<u8>>,
    /// A chunk received for a later offset than the walk asked for.
    pending: Option<Unpacked>,
}

impl Chunks {
    /// Unpacks the chunk whose record starts at byte `at` and calls `walk` on its records.
    fn with_chunk<T>(
        &mut self,
        at: usize,
        header: &mcap::records::ChunkHeader,
        data: &[u8],
        walk: impl FnOnce(&[u8]) -> T,
    ) -> std::result::Result<T, String> {
        if let Some(ahead) = &mut self.ahead
            && let Some((_, buf, unpacked)) = ahead.take(at)
        {
            let walked = unpacked.map(|()| walk(&buf));
            // The thread may have finished: then the buffer is simply freed.
            let _ = ahead.spare.send(buf);
            return walked;
        }
        // Taken out for the walk over it, put back for the next chunk.
        let mut buf = std::mem::take(&mut self.data);
        let walked = self
            .unpacker
            .unpack(header, data, &mut buf)
            .map(|()| walk(&buf));
        self.data = buf;
        walked
    }
}

impl Ahead {
    /// The chunk at byte `at`, if the thread unpacked it.
    fn take(&mut self, at: usize) -> Option<Unpacked> {
        loop {
            let next = match self.pending.take() {
                Some(p) => p,
                None => self.unpacked.recv().ok()?,
            };
            match next.0.cmp(&at) {
                std::cmp::Ordering::Equal => return Some(next),
                std::cmp::Ordering::Greater => {
                    self.pending = Some(next);
                    return None;
                }
                std::cmp::Ordering::Less => {
                    let _ = self.spare.send(next.1);
                }
            }
        }
    }
}

/// Runs on its own thread: unpacks the top-level chunks of `buf` (the file after the magic,
/// starting at byte `base`) in file order and sends them, at most [`UNPACK_AHEAD_CHUNKS`]
/// ahead of the walk. It stops at the first record it cannot frame or parse (the walk
/// reports it), at the data end record, or when the walk has hung up.
fn unpack_ahead(
    buf: &[u8],
    base: usize,
    out: std::sync::mpsc::SyncSender<Unpacked>,
    spare: std::sync::mpsc::Receiver<Vec<u8>>,
) {
    if let Ok(mut unpacker) = Unpacker::new() {
        unpack_piece(buf, base, &mut unpacker, &out, &spare);
    }
}

/// [`unpack_ahead`] for a file read piece by piece (see [`Pieces`]).
fn unpack_ahead_file(
    path: &Path,
    piece: usize,
    out: std::sync::mpsc::SyncSender<Unpacked>,
    spare: std::sync::mpsc::Receiver<Vec<u8>>,
) {
    let (Ok(file), Ok(mut unpacker)) = (std::fs::File::open(path), Unpacker::new()) else {
        return;
    };
    let Ok(mut pieces) = Pieces::new(file, piece) else {
        return;
    };
    while let Some(pos) = unpack_piece(&pieces.buf, pieces.base, &mut unpacker, &out, &spare) {
        if pieces.eof || pieces.advance(pos).is_err() {
            return;
        }
    }
}

/// Unpacks the chunks of `buf` (see [`unpack_ahead`]); `Some(position)` of the first record
/// that does not fit in `buf` (the rest of the file may hold it), `None` when it stopped.
fn unpack_piece(
    buf: &[u8],
    base: usize,
    unpacker: &mut Unpacker,
    out: &std::sync::mpsc::SyncSender<Unpacked>,
    spare: &std::sync::mpsc::Receiver<Vec<u8>>,
) -> Option<usize> {
    let mut pos = 0usize;
    loop {
        let Some(head) = buf.get(pos..pos + 9) else {
            return Some(pos);
        };
        let op = head[0];
        let len = u64::from_le_bytes([
            head[1], head[2], head[3], head[4], head[5], head[6], head[7], head[8],
        ]);
        let Some(body) = usize::try_from(len)
            .ok()
            .and_then(|len| buf.get(pos + 9..(pos + 9).checked_add(len)?))
        else {
            return Some(pos);
        };
        let at = base + pos;
        pos += 9 + body.len();
        match op {
            0x0F => return None,
            0x06 => {
                fields_fit(op, body)?;
                let Ok(Record::Chunk { header, data }) = mcap::parse_record(op, body) else {
                    return None;
                };
                let mut records = spare.try_recv().unwrap_or_default();
                let unpacked = unpacker.unpack(&header, &data, &mut records);
                if out.send((at, records, unpacked)).is_err() {
                    return None;
                }
            }
            _ => {}
        }
    }
}

/// Pieces of a file read for a file-order walk: [`Pieces::buf`] holds the file's bytes
/// from [`Pieces::base`] on. Reading an hour's 470 MB recording whole cost page faults and
/// memory (a tenth of its analysis, and 470 MB of peak RSS); a piece is reused.
struct Pieces {
    file: std::fs::File,
    /// The bytes read and not yet walked.
    buf: Vec<u8>,
    /// The file offset of `buf[0]`.
    base: usize,
    /// Bytes to hold at least (more when one record is longer).
    piece: usize,
    /// True when `buf` reaches the end of the file.
    eof: bool,
}

impl Pieces {
    /// The file from after its magic, first piece read.
    fn new(file: std::fs::File, piece: usize) -> std::io::Result<Pieces> {
        use std::io::{Seek, SeekFrom};
        let mut file = file;
        file.seek(SeekFrom::Start(mcap::MAGIC.len() as u64))?;
        let mut pieces = Pieces {
            file,
            buf: Vec::with_capacity(piece),
            base: mcap::MAGIC.len(),
            piece,
            eof: false,
        };
        pieces.fill(piece)?;
        Ok(pieces)
    }

    /// Reads on until `buf` holds `want` bytes or the file ends.
    fn fill(&mut self, want: usize) -> std::io::Result<()> {
        use std::io::Read;
        let missing = want.saturating_sub(self.buf.len());
        let got = (&mut self.file)
            .take(missing as u64)
            .read_to_end(&mut self.buf)?;
        self.eof = got < missing;
        Ok(())
    }

    /// Drops the walked bytes before `pos` and reads on: a piece, and at least the whole
    /// record that starts at `pos` (as far as the file goes).
    fn advance(&mut self, pos: usize) -> std::io::Result<()> {
        self.buf.drain(..pos);
        self.base += pos;
        let record = match self.buf.get(..9) {
            Some(head) => {
                let len = u64::from_le_bytes(head[1..9].try_into().unwrap_or_default());
                usize::try_from(len).map_or(usize::MAX, |l| l.saturating_add(9))
            }
            None => 9,
        };
        self.fill(record.max(self.piece))
    }
}

/// Size of a message record's header: channel id u16, sequence u32, log and publish time u64.
const MESSAGE_HEADER_LEN: usize = 22;

/// A message record's header and data, parsed here rather than by `mcap::parse_record`: half
/// the records of a recording are messages, and the crate's generic parser was 10 % of
/// reading one. Same rule as the crate: the body holds at least the header.
fn parse_message(body: &[u8]) -> Option<(mcap::records::MessageHeader, &[u8])> {
    let (head, data) = body.split_at_checked(MESSAGE_HEADER_LEN)?;
    let u64_at = |i: usize| {
        u64::from_le_bytes([
            head[i],
            head[i + 1],
            head[i + 2],
            head[i + 3],
            head[i + 4],
            head[i + 5],
            head[i + 6],
            head[i + 7],
        ])
    };
    let header = mcap::records::MessageHeader {
        channel_id: u16::from_le_bytes([head[0], head[1]]),
        sequence: u32::from_le_bytes([head[2], head[3], head[4], head[5]]),
        log_time: u64_at(6),
        publish_time: u64_at(14),
    };
    Some((header, data))
}

/// True when a message index record parses (channel id u16, then a u32 byte length and
/// 16-byte entries read while fewer than that many bytes were consumed, as the mcap crate
/// reads it). The scan does not use message indexes, so it checks them without building
/// their entries (one per message: a vector of 16 M entries for a one-hour recording).
fn message_index_fits(body: &[u8]) -> bool {
    let Some(n) = body.get(2..6) else {
        return false;
    };
    let byte_len = u64::from(u32::from_le_bytes([n[0], n[1], n[2], n[3]]));
    byte_len.div_ceil(16) * 16 <= (body.len() - 6) as u64
}

/// Walks the records in `buf` (no magic; its first byte is byte `base` of the file), calling
/// `f`; returns where it stopped, the damage found and whether it met the data end record.
/// `unpack` unpacks the chunks (`None` inside a chunk, where no chunk may be). With `more`,
/// the file goes on after `buf`: a record cut at its end is not damage, the walk stops at
/// that record's start for the caller to read on.
fn walk<'a>(
    buf: &'a [u8],
    base: usize,
    unpack: Option<&mut Chunks>,
    f: &mut dyn FnMut(Item<'_>) -> Result<()>,
    chunks: &mut u64,
    more: bool,
) -> Result<(usize, Option<String>, bool)> {
    let in_chunk = unpack.is_none();
    let mut unpack = unpack;
    let mut pos = 0usize;
    while pos < buf.len() {
        let at = base + pos;
        let Some(head) = buf.get(pos..pos + 9) else {
            if more {
                return Ok((pos, None, false));
            }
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
            if more {
                return Ok((pos, None, false));
            }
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
        if op == 0x05 {
            let Some((header, data)) = parse_message(body) else {
                return Ok((
                    pos,
                    Some(format!(
                        "message record at byte {at} is corrupt: {len} bytes, shorter than the {MESSAGE_HEADER_LEN}-byte message header"
                    )),
                    false,
                ));
            };
            f(Item::Message { header, data })?;
            continue;
        }
        if op == 0x07 {
            if !message_index_fits(body) {
                return Ok((
                    pos,
                    Some(format!(
                        "message index record at byte {at} is corrupt: its entries exceed its {len} bytes"
                    )),
                    false,
                ));
            }
            continue;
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
            Record::Attachment { header, data, .. } => f(Item::Attachment {
                log_time: header.log_time,
                create_time: header.create_time,
                name: &header.name,
                media_type: &header.media_type,
                data: &data,
            })?,
            Record::Metadata(m) => f(Item::Metadata(&m))?,
            Record::Chunk { header, data } if !in_chunk => {
                let Some(unpack) = unpack.as_deref_mut() else {
                    continue;
                };
                let walked = unpack.with_chunk(at, &header, &data, |inner| {
                    walk(inner, 0, None, f, chunks, false)
                });
                match walked {
                    Ok(walked) => {
                        let (_, damage, _) = walked?;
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
    let end = if in_chunk || more {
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
            // entries of u16 channel id + u64 offset: the crate reads whole entries while
            // it is inside the byte length, so a length that is no multiple of 10 makes it
            // read the next field (the compression string's length) from the wrong place
            let n = len(b, 4)?;
            (n % 10 == 0).then_some(())?;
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

/// Record kinds of a summary section (MCAP spec): schema, channel, chunk index,
/// attachment index, statistics, metadata index, summary offset; 0x80 and up are
/// user-defined and skipped by the mcap crate.
fn in_summary(op: u8) -> bool {
    matches!(op, 0x03 | 0x04 | 0x08 | 0x0A | 0x0B | 0x0D | 0x0E | 0x80..)
}

/// True when every record of the summary section is a summary record ([`in_summary`])
/// and passes [`fields_fit`], so that `mcap::Summary::read` cannot be made to allocate by
/// a hostile summary. The crate's summary reader unpacks a chunk it meets there and parses
/// its records unchecked: a footer pointing the summary start at chunks (fuzz/mcap_read)
/// must not get that far.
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
        if !in_summary(head[0]) || fields_fit(head[0], body).is_none() {
            return false;
        }
        pos += 9 + body.len();
    }
    pos == footer_at
}

/// Chunks that claim at most this many bytes (the recorder's hold 4 MiB at most) are
/// decompressed in one call; larger claims go through the stream, which allocates only what
/// the data really holds.
const ONE_CALL_MAX_BYTES: u64 = 16 << 20;

/// Decompresses a zstd chunk that claims `size` bytes into `out` (cleared first) with the
/// context `zstd`. Memory grows with the data actually decompressed (past
/// [`ONE_CALL_MAX_BYTES`]), so a corrupt size field cannot demand a huge allocation.
fn unzstd(
    data: &[u8],
    size: u64,
    zstd: &mut zstd::zstd_safe::DCtx<'static>,
    out: &mut Vec<u8>,
) -> std::result::Result<(), String> {
    use std::io::Read;
    out.clear();
    if size <= ONE_CALL_MAX_BYTES {
        // Into the buffer's spare room: no zeroing, no copy through zstd's stream buffers
        // (4 % of unpacking). Anything but exactly `size` bytes goes the stream's way below,
        // which says what is wrong.
        out.reserve(size as usize);
        if zstd.decompress(out, data).is_ok() && out.len() as u64 == size {
            return Ok(());
        }
        out.clear();
    }
    out.reserve(usize::try_from(size.min(ONE_CALL_MAX_BYTES)).unwrap_or(0));
    zstd::stream::read::Decoder::with_context(data, zstd)
        .take(size)
        .read_to_end(out)
        .map_err(|e| e.to_string())?;
    if out.len() as u64 != size {
        return Err(format!(
            "decompresses to {} bytes, the header says {size}",
            out.len()
        ));
    }
    Ok(())
}

/// Scans an MCAP file's data section; returns the damage (None when intact).
pub(crate) fn scan(
    bytes: &[u8],
    f: &mut dyn FnMut(Item<'_>) -> Result<()>,
) -> Result<Option<String>> {
    scan_with(bytes, bytes.len() >= UNPACK_AHEAD_FROM_BYTES, f)
}

/// [`scan`], with the chunks unpacked on a second thread when `ahead` is true.
fn scan_with(
    bytes: &[u8],
    ahead: bool,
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
    let data = &bytes[magic.len()..];
    let mut chunks = 0;
    let mut unpack = Chunks {
        unpacker: Unpacker::new()?,
        data: Vec::new(),
        ahead: None,
    };
    let (_, damage, data_end) = std::thread::scope(|threads| {
        if ahead {
            let (out, unpacked) = std::sync::mpsc::sync_channel(UNPACK_AHEAD_CHUNKS);
            let (spare, spares) = std::sync::mpsc::channel();
            threads.spawn(move || unpack_ahead(data, magic.len(), out, spares));
            unpack.ahead = Some(Ahead {
                unpacked,
                spare,
                pending: None,
            });
        }
        let walked = walk(data, magic.len(), Some(&mut unpack), f, &mut chunks, false);
        // Hang up, so that the thread stops even when the walk stopped early.
        unpack.ahead = None;
        walked
    })?;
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

/// [`scan_with`] of a file read in pieces of `piece` bytes, never whole.
fn scan_file(
    path: &Path,
    piece: usize,
    ahead: bool,
    f: &mut dyn FnMut(Item<'_>) -> Result<()>,
) -> Result<Option<String>> {
    use std::io::{Read, Seek, SeekFrom};
    let magic = mcap::MAGIC;
    let mut file = std::fs::File::open(path).map_err(|e| reading(path, e))?;
    let mut head = Vec::new();
    (&mut file)
        .take(magic.len() as u64)
        .read_to_end(&mut head)
        .map_err(|e| reading(path, e))?;
    if head.len() < magic.len() || head != magic {
        // Not an MCAP file, or shorter than its magic: the same answer as for the bytes.
        return scan_with(&head, false, f);
    }
    let mut pieces = Pieces::new(file, piece).map_err(|e| reading(path, e))?;
    let mut chunks = 0;
    let mut unpack = Chunks {
        unpacker: Unpacker::new()?,
        data: Vec::new(),
        ahead: None,
    };
    let (damage, data_end) = std::thread::scope(|threads| -> Result<(Option<String>, bool)> {
        if ahead {
            let (out, unpacked) = std::sync::mpsc::sync_channel(UNPACK_AHEAD_CHUNKS);
            let (spare, spares) = std::sync::mpsc::channel();
            threads.spawn(move || unpack_ahead_file(path, piece, out, spares));
            unpack.ahead = Some(Ahead {
                unpacked,
                spare,
                pending: None,
            });
        }
        let walked = loop {
            let more = !pieces.eof;
            let (pos, damage, data_end) = walk(
                &pieces.buf,
                pieces.base,
                Some(&mut unpack),
                f,
                &mut chunks,
                more,
            )?;
            if damage.is_some() || data_end || !more {
                break (damage, data_end);
            }
            pieces.advance(pos).map_err(|e| reading(path, e))?;
        };
        // Hang up, so that the thread stops even when the walk stopped early.
        unpack.ahead = None;
        Ok(walked)
    })?;
    if damage.is_some() {
        return Ok(damage);
    }
    if data_end {
        let mut file = pieces.file;
        let len = file.seek(SeekFrom::End(0)).map_err(|e| reading(path, e))?;
        let mut tail = Vec::new();
        file.seek(SeekFrom::Start(len.saturating_sub(magic.len() as u64)))
            .and_then(|_| file.read_to_end(&mut tail))
            .map_err(|e| reading(path, e))?;
        if len < 2 * magic.len() as u64 || tail != magic {
            return Ok(Some(
                "the summary section after the data end record is cut (no closing magic)".into(),
            ));
        }
    }
    Ok(None)
}

/// The message count of the summary's statistics record of `bytes` (a whole file, or one
/// whose bytes before the summary section are zeros), when the summary reads.
fn summary_message_count(bytes: &[u8]) -> Option<u64> {
    if !summary_fits(bytes) {
        return None;
    }
    mcap::Summary::read(bytes)
        .ok()??
        .stats
        .map(|s| s.message_count)
}

/// [`summary_message_count`] of a file, reading only its summary section and footer: the
/// data section stays zeros (a zeroed allocation is not touched, so it costs no memory).
fn summary_message_count_of_file(path: &Path) -> Result<Option<u64>> {
    use std::io::{Read, Seek, SeekFrom};
    let mut file = std::fs::File::open(path).map_err(|e| reading(path, e))?;
    let len = file.metadata().map_err(|e| reading(path, e))?.len();
    let Ok(len) = usize::try_from(len) else {
        return Ok(None);
    };
    let Some(footer_at) = len.checked_sub(mcap::MAGIC.len() + 29) else {
        return Ok(None);
    };
    let mut bytes = vec![0u8; len];
    let mut fill = |from: usize, bytes: &mut [u8]| -> std::io::Result<()> {
        file.seek(SeekFrom::Start(from as u64))?;
        file.read_exact(&mut bytes[from..])
    };
    fill(footer_at, &mut bytes).map_err(|e| reading(path, e))?;
    let start = u64::from_le_bytes(
        bytes[footer_at + 9..footer_at + 17]
            .try_into()
            .unwrap_or_default(),
    );
    if let Ok(start) = usize::try_from(start)
        && start > 0
        && start < footer_at
    {
        fill(start, &mut bytes).map_err(|e| reading(path, e))?;
    }
    Ok(summary_message_count(&bytes))
}

fn reading(path: &Path, e: std::io::Error) -> Error {
    Error::Io(std::io::Error::new(
        e.kind(),
        format!("reading {}: {e}", path.display()),
    ))
}

/// Pieces of this size hold the file being read by [`Recording::open_with`].
const PIECE_BYTES: usize = 8 << 20;

impl Recording {
    /// Reads a recording from a file (see [`read_recording`]). Its errors name the file.
    pub fn open(path: impl AsRef<Path>) -> Result<Recording> {
        let path = path.as_ref();
        let bytes = read_file(path)?;
        read_recording(&bytes).map_err(|e| with_path(e, path))
    }

    /// Reads a recording from a file, handing its frames to `on_frame` instead of keeping
    /// them (see [`read_recording_with`]). The file is read in pieces, never whole. Its
    /// errors name the file.
    pub fn open_with(
        path: impl AsRef<Path>,
        on_frame: &mut dyn FnMut(&Recording, &Frame),
    ) -> Result<Recording> {
        let path = path.as_ref();
        let ahead = std::fs::metadata(path).map_err(|e| reading(path, e))?.len()
            >= UNPACK_AHEAD_FROM_BYTES as u64;
        read_file_in_pieces(path, PIECE_BYTES, ahead, on_frame).map_err(|e| with_path(e, path))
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

fn read_file(path: &Path) -> Result<Vec<u8>> {
    Ok(std::fs::read(path)
        .map_err(|e| std::io::Error::new(e.kind(), format!("reading {}: {e}", path.display())))?)
}

/// Names the file in an error of reading it, once: I/O errors already say `reading PATH`.
fn with_path(e: Error, path: &Path) -> Error {
    match e {
        Error::Recording(m) => Error::Recording(format!("{}: {m}", path.display())),
        Error::Mcap(m) => Error::Recording(format!("{}: {}", path.display(), Error::Mcap(m))),
        e => e,
    }
}

/// Reads a recording written by this crate from memory.
pub fn read_recording(bytes: &[u8]) -> Result<Recording> {
    let mut frames = Vec::new();
    let mut rec = read_recording_with(bytes, &mut |_, frame| frames.push(*frame))?;
    frames.sort_by_key(|f| f.t_ns);
    rec.frames = frames;
    Ok(rec)
}

/// Reads a recording like [`read_recording`], but hands every raw frame to `on_frame`, in
/// file order, instead of keeping it: the returned [`Recording::frames`] is empty. With each
/// frame comes the recording as read so far (the attachments and metadata before that
/// frame; the recorder writes them first). One pass over a long recording without holding
/// its frames (88 bytes each, 700 MB for an hour of the stand) in memory.
pub fn read_recording_with(
    bytes: &[u8],
    on_frame: &mut dyn FnMut(&Recording, &Frame),
) -> Result<Recording> {
    read(bytes, bytes.len() >= UNPACK_AHEAD_FROM_BYTES, on_frame)
}

/// [`read_recording_with`], the chunks unpacked on a second thread when `ahead` is true.
fn read(
    bytes: &[u8],
    ahead: bool,
    on_frame: &mut dyn FnMut(&Recording, &Frame),
) -> Result<Recording> {
    collect(
        &mut |f| scan_with(bytes, ahead, f),
        &mut || Ok(summary_message_count(bytes)),
        on_frame,
    )
}

/// [`read`] of a file in pieces of `piece` bytes.
fn read_file_in_pieces(
    path: &Path,
    piece: usize,
    ahead: bool,
    on_frame: &mut dyn FnMut(&Recording, &Frame),
) -> Result<Recording> {
    collect(
        &mut |f| scan_file(path, piece, ahead, f),
        &mut || summary_message_count_of_file(path),
        on_frame,
    )
}

/// The recording that `scan` walks; `summary_count` is the message count of the summary
/// (asked only of a file whose data section is intact).
#[allow(clippy::type_complexity)]
fn collect(
    scan: &mut dyn FnMut(&mut dyn FnMut(Item<'_>) -> Result<()>) -> Result<Option<String>>,
    summary_count: &mut dyn FnMut() -> Result<Option<u64>>,
    on_frame: &mut dyn FnMut(&Recording, &Frame),
) -> Result<Recording> {
    struct Chan {
        topic: String,
        encoding: String,
        schema: u16,
        iface: Option<u16>,
        /// The `/events` channel.
        events: bool,
        messages: u64,
    }
    let mut rec = Recording::default();
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    // Channels in file order, and where each id is in that list (`NONE` for no channel): a
    // lookup per message, 16 M of them for a one-hour recording.
    const NONE: u32 = u32::MAX;
    let mut chans: Vec<(u16, Chan)> = Vec::new();
    let mut slot_of: Vec<u32> = Vec::new();
    let mut bad = None;
    let mut damage = scan(&mut |item| {
        match item {
            Item::Schema { id, name, .. } => {
                schemas.insert(id, name.to_owned());
            }
            Item::Channel(c) => {
                let index = c.metadata.get("iface_index").and_then(|v| v.parse().ok());
                let iface = if c.message_encoding != RAW_ENCODING {
                    None
                } else if let Some(index) = index {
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
                    // A damaged channel record: the other channels are still read.
                    bad.get_or_insert_with(|| {
                        format!(
                            "raw channel {} has no valid iface_index metadata: its messages are not read",
                            c.topic
                        )
                    });
                    None
                };
                let id = usize::from(c.id);
                if slot_of.len() <= id {
                    slot_of.resize(id + 1, NONE);
                }
                if slot_of[id] == NONE {
                    slot_of[id] = chans.len() as u32;
                    chans.push((
                        c.id,
                        Chan {
                            topic: c.topic.clone(),
                            encoding: c.message_encoding.clone(),
                            schema: c.schema_id,
                            iface,
                            events: c.topic == EVENTS_TOPIC,
                            messages: 0,
                        },
                    ));
                }
            }
            Item::Message { header, data } => {
                rec.message_count += 1;
                let slot = slot_of.get(usize::from(header.channel_id)).copied();
                let Some((_, ch)) = slot.and_then(|i| chans.get_mut(i as usize)) else {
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
                        Some(frame) => on_frame(&rec, &frame),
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
                } else if ch.events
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
        && let Some(count) = summary_count()?
        && count != rec.message_count
    {
        damage = Some(format!(
            "the summary counts {count} messages, the data section has {}",
            rec.message_count
        ));
    }
    rec.damage = match (damage, bad) {
        (Some(d), Some(b)) => Some(format!("{d}; {b}")),
        (d, b) => d.or(b),
    };
    rec.events.sort_by_key(|e| e.t_ns);
    chans.sort_by_key(|(id, _)| *id);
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

#[cfg(test)]
mod tests {
    use std::io::Cursor;

    use super::*;
    use crate::sink::{McapSink, SinkOptions};

    /// 2000 PressuresBoom frames 1 ms apart, chunks closed every 20 ms of frame time
    /// (100 chunks).
    fn recording() -> Result<Vec<u8>> {
        let stand = StandConfig::from_toml_str(crate::STAND_TOML)?;
        let decoder = Decoder::new(crate::STAND_DBC, &stand)?;
        let opts = SinkOptions {
            flush_ns: 20_000_000,
            ..SinkOptions::default()
        };
        let mut sink = McapSink::new(
            Cursor::new(Vec::new()),
            decoder,
            crate::STAND_DBC,
            crate::STAND_TOML,
            &Default::default(),
            opts,
        )?;
        sink.add_interface("can0")?;
        for k in 0..2000u64 {
            let raw = (k * 37 % 40_000) as u16;
            sink.write_frame(&Frame::data(
                1_000_000_000 + k * 1_000_000,
                0,
                0x101,
                &[raw as u8, (raw >> 8) as u8, 0, 0, 0, 0, 0, 0],
            ))?;
        }
        Ok(sink.finish()?.into_inner())
    }

    fn read_both(bytes: &[u8]) -> (Result<Recording>, Result<Recording>) {
        let with = |ahead| {
            let mut frames = Vec::new();
            read(bytes, ahead, &mut |_, f| frames.push(*f)).map(|mut r| {
                r.frames = frames;
                r
            })
        };
        (with(true), with(false))
    }

    /// The chunks unpacked on the second thread read exactly as those unpacked in line:
    /// intact, cut anywhere, with a flipped byte.
    #[test]
    fn chunks_unpacked_ahead_read_as_unpacked_in_line() -> Result<()> {
        let bytes = recording()?;
        let (ahead, in_line) = read_both(&bytes);
        let ahead = ahead?;
        assert_eq!(ahead.frames.len(), 2000);
        assert_eq!(ahead.damage, None);
        assert_eq!(Some(&ahead), in_line.as_ref().ok());
        for cut in (0..bytes.len()).step_by(331) {
            let (a, b) = read_both(&bytes[..cut]);
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "cut at byte {cut}");
        }
        for at in (0..bytes.len()).step_by(509) {
            let mut bad = bytes.clone();
            bad[at] ^= 0x5A;
            let (a, b) = read_both(&bad);
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "byte {at} flipped");
        }
        Ok(())
    }

    /// A file read in pieces (of 1000 bytes here, so that records straddle them) reads as
    /// its bytes do: intact, cut anywhere, with a flipped byte, unpacked ahead or in line.
    #[test]
    fn file_read_in_pieces_reads_as_its_bytes() -> Result<()> {
        let bytes = recording()?;
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("r.mcap");
        let check = |bytes: &[u8], what: &str| -> Result<()> {
            std::fs::write(&path, bytes)?;
            let (whole, _) = read_both(bytes);
            for ahead in [true, false] {
                let mut frames = Vec::new();
                let pieces = read_file_in_pieces(&path, 1000, ahead, &mut |_, f| frames.push(*f))
                    .map(|mut r| {
                        r.frames = frames;
                        r
                    });
                assert_eq!(
                    format!("{whole:?}"),
                    format!("{pieces:?}"),
                    "{what}, ahead {ahead}"
                );
            }
            Ok(())
        };
        check(&bytes, "intact")?;
        for cut in (0..bytes.len()).step_by(977) {
            check(&bytes[..cut], &format!("cut at byte {cut}"))?;
        }
        for at in (0..bytes.len()).step_by(1361) {
            let mut bad = bytes.clone();
            bad[at] ^= 0x5A;
            check(&bad, &format!("byte {at} flipped"))?;
        }
        Ok(())
    }

    /// Hand-made message records: the header is 22 bytes, the rest is the data; a shorter
    /// body is corrupt (as the mcap crate reads it).
    #[test]
    fn message_header_is_parsed_by_hand_as_the_mcap_crate_does() {
        let mut body = vec![7, 0, 1, 0, 0, 0];
        body.extend_from_slice(&5u64.to_le_bytes());
        body.extend_from_slice(&6u64.to_le_bytes());
        body.extend_from_slice(b"xyz");
        let (h, data) = parse_message(&body).expect("22-byte header");
        let Ok(Record::Message { header, data: d }) = mcap::parse_record(0x05, &body) else {
            panic!("the mcap crate reads it");
        };
        assert_eq!((h, data), (header, &d[..]));
        assert_eq!(
            (h.channel_id, h.sequence, h.log_time, h.publish_time),
            (7, 1, 5, 6)
        );
        assert!(parse_message(&body[..21]).is_none());
        assert!(mcap::parse_record(0x05, &body[..21]).is_err());
    }

    /// Message index bodies that the mcap crate accepts are those `message_index_fits`
    /// accepts: byte lengths 0..=40 over bodies of 6..=46 bytes.
    #[test]
    fn message_index_check_agrees_with_the_mcap_crate() {
        for byte_len in 0u32..=40 {
            for body_len in 6usize..=46 {
                let mut body = vec![0u8; body_len];
                body[2..6].copy_from_slice(&byte_len.to_le_bytes());
                assert_eq!(
                    message_index_fits(&body),
                    mcap::parse_record(0x07, &body).is_ok(),
                    "byte length {byte_len}, body {body_len} bytes"
                );
            }
        }
        assert!(!message_index_fits(&[0, 0, 1]));
    }
}
