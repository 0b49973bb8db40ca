//! The MCAP writer under [`super::McapSink`]: the records the `mcap` crate's `Writer`
//! writes, in the same order, with one difference in how a chunk is compressed.
//!
//! The crate streams every record into its zstd encoder field by field (a message is
//! seven small writes, each one a `ZSTD_compressStream2` call and a CRC update); the
//! profile of `hydrobench-acquire import` put about a quarter of its time in that
//! per-write overhead. Here a chunk's records are appended to one buffer, and the
//! closed chunk is compressed in one call with a reused zstd context and written with
//! its header, CRC and message indexes. The file layout is the crate's (checked record
//! by record against it in the tests below):
//!
//! `magic, Header, [Metadata | Attachment | Chunk(Schema, Channel, Message...) + MessageIndex...]...,
//! DataEnd, Schema..., Channel..., Statistics, ChunkIndex..., AttachmentIndex...,
//! MetadataIndex..., SummaryOffset..., Footer, magic`
//!
//! with every CRC the crate writes (chunk data, attachments, data section, summary).
//! Schemas and channels go into the open chunk (a chunk is opened for them), as the
//! crate does, so that a reader of a truncated file meets them before their messages.

use std::io::Write;

use mcap::MAGIC;
use mcap::records::op;

use crate::{Error, Result};

fn put_u16(b: &mut Vec<u8>, v: u16) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_u64(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_len32(b: &mut Vec<u8>, n: usize) -> Result<()> {
    let n = u32::try_from(n)
        .map_err(|_| Error::Recording(format!("MCAP field of {n} bytes exceeds 4 GiB")))?;
    put_u32(b, n);
    Ok(())
}
fn put_str(b: &mut Vec<u8>, s: &str) -> Result<()> {
    put_len32(b, s.len())?;
    b.extend_from_slice(s.as_bytes());
    Ok(())
}
/// A `Map<string, string>`: byte length, then the pairs (a `BTreeMap` iterates in key order,
/// as the crate writes them).
fn put_str_map(b: &mut Vec<u8>, m: &std::collections::BTreeMap<String, String>) -> Result<()> {
    let len: usize = m.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
    put_len32(b, len)?;
    for (k, v) in m {
        put_str(b, k)?;
        put_str(b, v)?;
    }
    Ok(())
}
/// Starts a record: opcode and a length to be patched by [`end_record`].
fn begin_record(b: &mut Vec<u8>, opcode: u8) -> usize {
    b.push(opcode);
    let at = b.len();
    put_u64(b, 0);
    at
}
fn end_record(b: &mut [u8], at: usize) {
    let len = (b.len() - at - 8) as u64;
    b[at..at + 8].copy_from_slice(&len.to_le_bytes());
}

struct AttachmentIndex {
    offset: u64,
    length: u64,
    log_time: u64,
    create_time: u64,
    data_size: u64,
    name: String,
    media_type: String,
}

/// Writes one MCAP file: zstd chunks, message indexes, the full summary section.
pub(crate) struct McapWriter<W: Write> {
    /// `None` after [`McapWriter::into_inner`].
    out: Option<W>,
    /// Bytes written to `out`.
    pos: u64,
    /// CRC of the data section so far (magic up to the DataEnd record).
    data_crc: crc32fast::Hasher,
    /// A write failed: the file is cut, nothing more is written.
    failed: bool,
    finished: bool,
    zstd: zstd::bulk::Compressor<'static>,
    /// Close a chunk before a message when its records exceed this many bytes.
    chunk_size: usize,
    /// Uncompressed records of the open chunk (`None`: no chunk is open).
    chunk: Option<Vec<u8>>,
    /// Reused buffers: the next chunk's records, compressed data, record scratch.
    spare: Vec<u8>,
    compressed: Vec<u8>,
    scratch: Vec<u8>,
    chunk_bounds: Option<(u64, u64)>,
    /// Per channel id: (log time, offset in the chunk) of this chunk's messages.
    chunk_entries: Vec<Vec<(u64, u64)>>,
    /// Schema and channel records as written (repeated in the summary).
    schemas: Vec<Vec<u8>>,
    channels: Vec<Vec<u8>>,
    /// Messages per channel id.
    counts: Vec<u64>,
    bounds: Option<(u64, u64)>,
    /// The summary's ChunkIndex records, serialized as each chunk closes (~160 bytes per
    /// chunk: the only state that grows with the recording, as the format requires).
    chunk_indexes: Vec<u8>,
    chunk_count: u32,
    attachment_indexes: Vec<AttachmentIndex>,
    metadata_indexes: Vec<(u64, u64, String)>,
}

impl<W: Write> McapWriter<W> {
    /// Writes the magic and the Header record (profile "", `library`).
    pub(crate) fn new(out: W, library: &str, zstd_level: i32, chunk_size: usize) -> Result<Self> {
        let mut w = McapWriter {
            out: Some(out),
            pos: 0,
            data_crc: crc32fast::Hasher::new(),
            failed: false,
            finished: false,
            zstd: zstd::bulk::Compressor::new(zstd_level)?,
            chunk_size,
            chunk: None,
            spare: Vec::new(),
            compressed: Vec::new(),
            scratch: Vec::new(),
            chunk_bounds: None,
            chunk_entries: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            counts: Vec::new(),
            bounds: None,
            chunk_indexes: Vec::new(),
            chunk_count: 0,
            attachment_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
        };
        let mut b = MAGIC.to_vec();
        let at = begin_record(&mut b, op::HEADER);
        put_str(&mut b, "")?;
        put_str(&mut b, library)?;
        end_record(&mut b, at);
        w.emit(&b)?;
        Ok(w)
    }

    /// Writes `bytes` to the file (data section: counted into its CRC).
    fn emit(&mut self, bytes: &[u8]) -> Result<()> {
        if self.failed || self.finished {
            return Err(Error::Recording(
                "the MCAP file was closed by an earlier error or finish".into(),
            ));
        }
        let Some(out) = self.out.as_mut() else {
            return Err(Error::Recording("the MCAP writer was taken apart".into()));
        };
        if let Err(e) = out.write_all(bytes) {
            self.failed = true;
            return Err(e.into());
        }
        self.data_crc.update(bytes);
        self.pos += bytes.len() as u64;
        Ok(())
    }

    fn open_chunk(&mut self) -> &mut Vec<u8> {
        let spare = &mut self.spare;
        self.chunk.get_or_insert_with(|| std::mem::take(spare))
    }

    /// Adds a schema (ids count from 1), written into the open chunk.
    pub(crate) fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> Result<u16> {
        let id = u16::try_from(self.schemas.len() + 1)
            .map_err(|_| Error::Recording("more than 65535 schemas".into()))?;
        let mut b = Vec::new();
        let at = begin_record(&mut b, op::SCHEMA);
        put_u16(&mut b, id);
        put_str(&mut b, name)?;
        put_str(&mut b, encoding)?;
        put_len32(&mut b, data.len())?;
        b.extend_from_slice(data);
        end_record(&mut b, at);
        self.open_chunk().extend_from_slice(&b);
        self.schemas.push(b);
        Ok(id)
    }

    /// Adds a channel (ids count from 1), written into the open chunk.
    pub(crate) fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        encoding: &str,
        metadata: &std::collections::BTreeMap<String, String>,
    ) -> Result<u16> {
        if usize::from(schema_id) > self.schemas.len() {
            return Err(Error::Recording(format!(
                "channel {topic}: unknown schema id {schema_id}"
            )));
        }
        let id = u16::try_from(self.channels.len() + 1)
            .map_err(|_| Error::Recording("more than 65535 channels".into()))?;
        let mut b = Vec::new();
        let at = begin_record(&mut b, op::CHANNEL);
        put_u16(&mut b, id);
        put_u16(&mut b, schema_id);
        put_str(&mut b, topic)?;
        put_str(&mut b, encoding)?;
        put_str_map(&mut b, metadata)?;
        end_record(&mut b, at);
        self.open_chunk().extend_from_slice(&b);
        self.channels.push(b);
        self.counts.push(0);
        self.chunk_entries.push(Vec::new());
        Ok(id)
    }

    /// Writes a message whose data `fill` appends to the buffer it is given (so that JSON
    /// is formatted straight into the chunk).
    pub(crate) fn write_message_with(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        fill: impl FnOnce(&mut Vec<u8>),
    ) -> Result<()> {
        let ch = usize::from(channel_id);
        if ch == 0 || ch > self.channels.len() {
            return Err(Error::Recording(format!(
                "message {sequence} names unknown channel {channel_id}"
            )));
        }
        if self
            .chunk
            .as_ref()
            .is_some_and(|c| c.len() > self.chunk_size)
        {
            self.close_chunk()?;
        }
        self.counts[ch - 1] += 1;
        self.bounds = Some(match self.bounds {
            None => (log_time, log_time),
            Some((a, b)) => (a.min(log_time), b.max(log_time)),
        });
        self.chunk_bounds = Some(match self.chunk_bounds {
            None => (log_time, log_time),
            Some((a, b)) => (a.min(log_time), b.max(log_time)),
        });
        let spare = &mut self.spare;
        let chunk = self.chunk.get_or_insert_with(|| std::mem::take(spare));
        let start = chunk.len();
        self.chunk_entries[ch - 1].push((log_time, start as u64));
        chunk.push(op::MESSAGE);
        put_u64(chunk, 0);
        put_u16(chunk, channel_id);
        put_u32(chunk, sequence);
        put_u64(chunk, log_time);
        put_u64(chunk, log_time);
        fill(chunk);
        end_record(chunk, start + 1);
        Ok(())
    }

    /// Writes a message with the given data.
    pub(crate) fn write_message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        data: &[u8],
    ) -> Result<()> {
        self.write_message_with(channel_id, sequence, log_time, |b| {
            b.extend_from_slice(data)
        })
    }

    /// Compresses and writes the open chunk and its message indexes.
    fn close_chunk(&mut self) -> Result<()> {
        let Some(mut chunk) = self.chunk.take() else {
            return Ok(());
        };
        let result = self.write_chunk(&chunk);
        chunk.clear();
        self.spare = chunk;
        self.chunk_bounds = None;
        for e in &mut self.chunk_entries {
            e.clear();
        }
        result
    }

    fn write_chunk(&mut self, chunk: &[u8]) -> Result<()> {
        let uncompressed_crc = crc32fast::hash(chunk);
        self.compressed.clear();
        self.compressed
            .reserve(zstd::zstd_safe::compress_bound(chunk.len()));
        self.zstd.compress_to_buffer(chunk, &mut self.compressed)?;
        let (start, end) = self.chunk_bounds.unwrap_or((0, 0));
        let offset = self.pos;
        let mut b = std::mem::take(&mut self.scratch);
        b.clear();
        let at = begin_record(&mut b, op::CHUNK);
        put_u64(&mut b, start);
        put_u64(&mut b, end);
        put_u64(&mut b, chunk.len() as u64);
        put_u32(&mut b, uncompressed_crc);
        put_str(&mut b, "zstd")?;
        put_u64(&mut b, self.compressed.len() as u64);
        let len = (b.len() - at - 8 + self.compressed.len()) as u64;
        b[at..at + 8].copy_from_slice(&len.to_le_bytes());
        let compressed = std::mem::take(&mut self.compressed);
        let result = self.emit(&b).and_then(|()| self.emit(&compressed));
        self.compressed = compressed;
        result?;
        let length = self.pos - offset;
        let s = &mut self.chunk_indexes;
        let at = begin_record(s, op::CHUNK_INDEX);
        put_u64(s, start);
        put_u64(s, end);
        put_u64(s, offset);
        put_u64(s, length);
        let used = self.chunk_entries.iter().filter(|e| !e.is_empty()).count();
        put_len32(s, used * 10)?;
        b.clear();
        let index_start = self.pos;
        for (k, entries) in self.chunk_entries.iter().enumerate() {
            if entries.is_empty() {
                continue;
            }
            put_u16(s, (k + 1) as u16);
            put_u64(s, index_start + b.len() as u64);
            let at = begin_record(&mut b, op::MESSAGE_INDEX);
            put_u16(&mut b, (k + 1) as u16);
            put_len32(&mut b, entries.len() * 16)?;
            for &(t, o) in entries {
                put_u64(&mut b, t);
                put_u64(&mut b, o);
            }
            end_record(&mut b, at);
        }
        let s = &mut self.chunk_indexes;
        put_u64(s, b.len() as u64);
        put_str(s, "zstd")?;
        put_u64(s, self.compressed.len() as u64);
        put_u64(s, chunk.len() as u64);
        end_record(s, at);
        self.chunk_count += 1;
        let result = self.emit(&b);
        self.scratch = b;
        result
    }

    /// Closes the open chunk, then writes a Metadata record.
    pub(crate) fn write_metadata(
        &mut self,
        name: &str,
        metadata: &std::collections::BTreeMap<String, String>,
    ) -> Result<()> {
        self.close_chunk()?;
        let mut b = Vec::new();
        let at = begin_record(&mut b, op::METADATA);
        put_str(&mut b, name)?;
        put_str_map(&mut b, metadata)?;
        end_record(&mut b, at);
        let offset = self.pos;
        self.emit(&b)?;
        self.metadata_indexes
            .push((offset, b.len() as u64, name.to_owned()));
        Ok(())
    }

    /// Closes the open chunk, then writes an Attachment record (with its CRC).
    pub(crate) fn attach(
        &mut self,
        log_time: u64,
        create_time: u64,
        name: &str,
        media_type: &str,
        data: &[u8],
    ) -> Result<()> {
        self.close_chunk()?;
        let mut b = Vec::new();
        let at = begin_record(&mut b, op::ATTACHMENT);
        put_u64(&mut b, log_time);
        put_u64(&mut b, create_time);
        put_str(&mut b, name)?;
        put_str(&mut b, media_type)?;
        put_u64(&mut b, data.len() as u64);
        b.extend_from_slice(data);
        // the CRC covers the record's fields from log_time to the data
        let crc = crc32fast::hash(&b[at + 8..]);
        put_u32(&mut b, crc);
        end_record(&mut b, at);
        let offset = self.pos;
        self.emit(&b)?;
        self.attachment_indexes.push(AttachmentIndex {
            offset,
            length: b.len() as u64,
            log_time,
            create_time,
            data_size: data.len() as u64,
            name: name.to_owned(),
            media_type: media_type.to_owned(),
        });
        Ok(())
    }

    /// Closes the open chunk and flushes the file.
    pub(crate) fn flush(&mut self) -> Result<()> {
        self.close_chunk()?;
        if let Some(out) = self.out.as_mut()
            && let Err(e) = out.flush()
        {
            self.failed = true;
            return Err(e.into());
        }
        Ok(())
    }

    /// Closes the open chunk, writes DataEnd, the summary section and the footer.
    pub(crate) fn finish(&mut self) -> Result<()> {
        if self.finished {
            return Ok(());
        }
        self.close_chunk()?;
        let mut b = Vec::new();
        let at = begin_record(&mut b, op::DATA_END);
        put_u32(&mut b, self.data_crc.clone().finalize());
        end_record(&mut b, at);
        self.emit(&b)?;

        // Summary groups in the crate's order; the chunk indexes are written from their
        // buffer, not copied. The footer's CRC covers the summary and the footer up to it.
        let summary_start = self.pos;
        let mut crc = crc32fast::Hasher::new();
        let mut groups: Vec<(u8, u64, u64)> = Vec::new();
        let mut s = Vec::new();
        for (opcode, records) in [(op::SCHEMA, &self.schemas), (op::CHANNEL, &self.channels)] {
            let from = s.len();
            for r in records {
                s.extend_from_slice(r);
            }
            if s.len() > from {
                groups.push((opcode, summary_start + from as u64, (s.len() - from) as u64));
            }
        }
        let from = s.len();
        let at = begin_record(&mut s, op::STATISTICS);
        put_u64(&mut s, self.counts.iter().sum());
        put_u16(&mut s, self.schemas.len() as u16);
        put_u32(&mut s, self.channels.len() as u32);
        put_u32(&mut s, self.attachment_indexes.len() as u32);
        put_u32(&mut s, self.metadata_indexes.len() as u32);
        put_u32(&mut s, self.chunk_count);
        let (first, last) = self.bounds.unwrap_or((0, 0));
        put_u64(&mut s, first);
        put_u64(&mut s, last);
        let with_messages = self.counts.iter().filter(|n| **n > 0).count();
        put_len32(&mut s, with_messages * 10)?;
        for (k, n) in self.counts.iter().enumerate().filter(|(_, n)| **n > 0) {
            put_u16(&mut s, (k + 1) as u16);
            put_u64(&mut s, *n);
        }
        end_record(&mut s, at);
        groups.push((
            op::STATISTICS,
            summary_start + from as u64,
            (s.len() - from) as u64,
        ));
        crc.update(&s);
        self.emit(&s)?;
        if !self.chunk_indexes.is_empty() {
            let indexes = std::mem::take(&mut self.chunk_indexes);
            groups.push((op::CHUNK_INDEX, self.pos, indexes.len() as u64));
            crc.update(&indexes);
            let result = self.emit(&indexes);
            self.chunk_indexes = indexes;
            result?;
        }

        let tail_start = self.pos;
        s.clear();
        let from = s.len();
        for a in &self.attachment_indexes {
            let at = begin_record(&mut s, op::ATTACHMENT_INDEX);
            put_u64(&mut s, a.offset);
            put_u64(&mut s, a.length);
            put_u64(&mut s, a.log_time);
            put_u64(&mut s, a.create_time);
            put_u64(&mut s, a.data_size);
            put_str(&mut s, &a.name)?;
            put_str(&mut s, &a.media_type)?;
            end_record(&mut s, at);
        }
        if s.len() > from {
            groups.push((
                op::ATTACHMENT_INDEX,
                tail_start + from as u64,
                (s.len() - from) as u64,
            ));
        }
        let from = s.len();
        for (offset, length, name) in &self.metadata_indexes {
            let at = begin_record(&mut s, op::METADATA_INDEX);
            put_u64(&mut s, *offset);
            put_u64(&mut s, *length);
            put_str(&mut s, name)?;
            end_record(&mut s, at);
        }
        if s.len() > from {
            groups.push((
                op::METADATA_INDEX,
                tail_start + from as u64,
                (s.len() - from) as u64,
            ));
        }
        let summary_offset_start = tail_start + s.len() as u64;
        for (opcode, start, length) in groups {
            let at = begin_record(&mut s, op::SUMMARY_OFFSET);
            s.push(opcode);
            put_u64(&mut s, start);
            put_u64(&mut s, length);
            end_record(&mut s, at);
        }
        s.push(op::FOOTER);
        put_u64(&mut s, 8 + 8 + 4);
        put_u64(&mut s, summary_start);
        put_u64(&mut s, summary_offset_start);
        crc.update(&s);
        put_u32(&mut s, crc.finalize());
        s.extend_from_slice(MAGIC);
        self.emit(&s)?;
        self.finished = true;
        if let Some(out) = self.out.as_mut()
            && let Err(e) = out.flush()
        {
            self.failed = true;
            return Err(e.into());
        }
        Ok(())
    }

    /// The file (finish it first, or it is cut after the last closed chunk).
    pub(crate) fn into_inner(mut self) -> Result<W> {
        self.out
            .take()
            .ok_or_else(|| Error::Recording("the MCAP writer was taken apart".into()))
    }
}

impl<W: Write> Drop for McapWriter<W> {
    /// Finishes the file, as the `mcap` crate's writer does when dropped (nothing is
    /// written after a failed write).
    fn drop(&mut self) {
        if self.out.is_some() && !self.failed {
            let _ = self.finish();
        }
    }
}

#[cfg(test)]
mod tests;
