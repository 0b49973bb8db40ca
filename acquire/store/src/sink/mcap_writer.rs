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
//!
//! Compression and writing run on a writer thread: [`McapWriter`] (the caller's side)
//! appends records to the open chunk, and a closed chunk goes through a bounded queue
//! ([`QUEUE_JOBS`] jobs) to the thread that owns the file ([`Out`]), so that a slow
//! compression or disk moment never delays the receive loop until the queue is full
//! (then it waits: nothing is dropped). The jobs keep the file's record order; a write
//! error stops the thread and is returned by the next call.

use std::io::Write;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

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

/// Jobs the writer thread's queue holds at most: 16 closed chunks (each at most the chunk
/// size, 4 MiB in the sink, in practice 500 ms of traffic: ~50 kB at 1 kHz).
pub(crate) const QUEUE_JOBS: usize = 16;

struct AttachmentIndex {
    offset: u64,
    length: u64,
    log_time: u64,
    create_time: u64,
    data_size: u64,
    name: String,
    media_type: String,
}

/// What the caller's side hands to the writer thread, in file order.
enum Job {
    /// A closed chunk: its records, (first, last) log time, per channel id - 1 the
    /// (log time, offset in the chunk) of its messages.
    Chunk {
        records: Vec<u8>,
        bounds: (u64, u64),
        entries: Vec<Vec<(u64, u64)>>,
    },
    /// A Metadata record, serialized, and its name for the index.
    Metadata { record: Vec<u8>, name: String },
    /// An Attachment record, serialized, and its index entry (offset filled in there).
    Attachment {
        record: Vec<u8>,
        index: AttachmentIndex,
    },
    /// Flush the file (a `SyncFile` syncs it to the disk).
    Flush,
    /// DataEnd, the summary and the footer, then the thread ends.
    Finish(Summary),
}

/// What the summary needs from the caller's side.
struct Summary {
    schemas: Vec<Vec<u8>>,
    channels: Vec<Vec<u8>>,
    counts: Vec<u64>,
    bounds: Option<(u64, u64)>,
}

/// The writer thread's side: the file, its position and CRC, the compressor and the
/// summary's indexes.
struct Out<W: Write> {
    out: W,
    /// Bytes written to `out`.
    pos: u64,
    /// CRC of the data section so far (magic up to the DataEnd record).
    data_crc: crc32fast::Hasher,
    zstd: zstd::bulk::Compressor<'static>,
    compressed: Vec<u8>,
    scratch: Vec<u8>,
    /// The summary's ChunkIndex records, serialized as each chunk closes (~160 bytes per
    /// chunk: the only state that grows with the recording, as the format requires).
    chunk_indexes: Vec<u8>,
    chunk_count: u32,
    attachment_indexes: Vec<AttachmentIndex>,
    metadata_indexes: Vec<(u64, u64, String)>,
}

/// What both sides share: the queue's depth, its high-water mark and the first error.
#[derive(Default)]
struct Shared {
    in_flight: AtomicUsize,
    failed: AtomicBool,
    error: Mutex<Option<Error>>,
}

/// The writer thread and the two queues (jobs to it, emptied chunk buffers back).
struct Worker<W: Write> {
    jobs: SyncSender<Job>,
    spares: Receiver<Vec<u8>>,
    thread: JoinHandle<Out<W>>,
}

/// Writes one MCAP file: zstd chunks, message indexes, the full summary section.
pub(crate) struct McapWriter<W: Write + Send + 'static> {
    /// `None` after finish or a failure (then `out` holds the file).
    worker: Option<Worker<W>>,
    /// The file after the worker ended; `None` after [`McapWriter::into_inner`].
    out: Option<W>,
    shared: Arc<Shared>,
    /// The deepest the job queue was.
    high_water: usize,
    finished: bool,
    /// Close a chunk before a message when its records exceed this many bytes.
    chunk_size: usize,
    /// Uncompressed records of the open chunk (`None`: no chunk is open).
    chunk: Option<Vec<u8>>,
    /// The largest chunk so far \[bytes\] (a new chunk buffer's capacity).
    chunk_capacity: usize,
    chunk_bounds: Option<(u64, u64)>,
    /// Per channel id: (log time, offset in the chunk) of this chunk's messages.
    chunk_entries: Vec<Vec<(u64, u64)>>,
    /// Schema and channel records as written (repeated in the summary).
    schemas: Vec<Vec<u8>>,
    channels: Vec<Vec<u8>>,
    /// Messages per channel id.
    counts: Vec<u64>,
    bounds: Option<(u64, u64)>,
}

impl<W: Write + Send + 'static> McapWriter<W> {
    /// Writes the magic and the Header record (profile "", `library`), starts the writer
    /// thread.
    pub(crate) fn new(out: W, library: &str, zstd_level: i32, chunk_size: usize) -> Result<Self> {
        let mut o = Out {
            out,
            pos: 0,
            data_crc: crc32fast::Hasher::new(),
            zstd: zstd::bulk::Compressor::new(zstd_level)?,
            compressed: Vec::new(),
            scratch: Vec::new(),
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
        o.emit(&b)?;
        let shared = Arc::new(Shared::default());
        let (jobs, queue) = sync_channel(QUEUE_JOBS);
        let (give_back, spares) = sync_channel(QUEUE_JOBS);
        let thread = {
            let shared = Arc::clone(&shared);
            std::thread::Builder::new()
                .name("mcap-writer".into())
                .spawn(move || o.run(&queue, &give_back, &shared))
                .map_err(|e| Error::file("starting the MCAP writer thread", e))?
        };
        Ok(McapWriter {
            worker: Some(Worker {
                jobs,
                spares,
                thread,
            }),
            out: None,
            shared,
            high_water: 0,
            finished: false,
            chunk_size,
            chunk: None,
            chunk_capacity: 0,
            chunk_bounds: None,
            chunk_entries: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            counts: Vec::new(),
            bounds: None,
        })
    }

    /// The deepest the writer thread's job queue was (of [`QUEUE_JOBS`]).
    pub(crate) fn queue_high_water(&self) -> usize {
        self.high_water
    }

    /// The writer thread's error, once (later calls say the file is closed).
    fn take_error(&mut self) -> Error {
        self.stop_worker();
        self.shared
            .error
            .lock()
            .ok()
            .and_then(|mut e| e.take())
            .unwrap_or_else(|| {
                Error::Recording("the MCAP file was closed by an earlier error or finish".into())
            })
    }

    /// Joins the writer thread (it has ended or ends when its queue closes).
    fn stop_worker(&mut self) {
        if let Some(w) = self.worker.take() {
            drop(w.jobs);
            if let Ok(out) = w.thread.join() {
                self.out = Some(out.out);
            }
        }
    }

    /// Queues `job` for the writer thread (waits while the queue is full).
    fn send(&mut self, job: Job) -> Result<()> {
        if self.finished || self.shared.failed.load(Ordering::Acquire) {
            return Err(self.take_error());
        }
        let Some(w) = self.worker.as_ref() else {
            return Err(self.take_error());
        };
        let depth = self.shared.in_flight.fetch_add(1, Ordering::AcqRel) + 1;
        self.high_water = self.high_water.max(depth);
        if w.jobs.send(job).is_err() {
            return Err(self.take_error());
        }
        Ok(())
    }

    fn open_chunk(&mut self) -> &mut Vec<u8> {
        let (worker, cap) = (&self.worker, self.chunk_capacity);
        self.chunk.get_or_insert_with(|| spare(worker, cap))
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
    /// is formatted straight into the chunk); returns that data.
    pub(crate) fn write_message_with(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        fill: impl FnOnce(&mut Vec<u8>),
    ) -> Result<&[u8]> {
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
        self.bounds = Some(widen(self.bounds, log_time));
        self.chunk_bounds = Some(widen(self.chunk_bounds, log_time));
        let (worker, cap) = (&self.worker, self.chunk_capacity);
        let chunk = self.chunk.get_or_insert_with(|| spare(worker, cap));
        let start = chunk.len();
        self.chunk_entries[ch - 1].push((log_time, start as u64));
        // opcode, record length (patched below), channel, sequence, log and publish time:
        // one copy into the chunk
        let mut head = [0u8; 1 + 8 + 2 + 4 + 8 + 8];
        head[0] = op::MESSAGE;
        head[9..11].copy_from_slice(&channel_id.to_le_bytes());
        head[11..15].copy_from_slice(&sequence.to_le_bytes());
        head[15..23].copy_from_slice(&log_time.to_le_bytes());
        head[23..31].copy_from_slice(&log_time.to_le_bytes());
        chunk.extend_from_slice(&head);
        let data = chunk.len();
        fill(chunk);
        end_record(chunk, start + 1);
        Ok(&chunk[data..])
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
        })?;
        Ok(())
    }

    /// Hands the open chunk and its message indexes to the writer thread.
    fn close_chunk(&mut self) -> Result<()> {
        let Some(records) = self.chunk.take() else {
            return Ok(());
        };
        self.chunk_capacity = self.chunk_capacity.max(records.len());
        let bounds = self.chunk_bounds.take().unwrap_or((0, 0));
        let entries = self
            .chunk_entries
            .iter_mut()
            .map(|e| {
                let cap = e.capacity();
                std::mem::replace(e, Vec::with_capacity(cap))
            })
            .collect();
        self.send(Job::Chunk {
            records,
            bounds,
            entries,
        })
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
        self.send(Job::Metadata {
            record: b,
            name: name.to_owned(),
        })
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
        let index = AttachmentIndex {
            offset: 0,
            length: b.len() as u64,
            log_time,
            create_time,
            data_size: data.len() as u64,
            name: name.to_owned(),
            media_type: media_type.to_owned(),
        };
        self.send(Job::Attachment { record: b, index })
    }

    /// Closes the open chunk and has the writer thread flush the file.
    pub(crate) fn flush(&mut self) -> Result<()> {
        self.close_chunk()?;
        self.send(Job::Flush)
    }

    /// Closes the open chunk; the writer thread writes DataEnd, the summary section and
    /// the footer, and ends (this waits for it).
    pub(crate) fn finish(&mut self) -> Result<()> {
        if self.finished {
            return Ok(());
        }
        self.close_chunk()?;
        let summary = Summary {
            schemas: std::mem::take(&mut self.schemas),
            channels: std::mem::take(&mut self.channels),
            counts: std::mem::take(&mut self.counts),
            bounds: self.bounds,
        };
        self.send(Job::Finish(summary))?;
        self.finished = true;
        self.stop_worker();
        if self.shared.failed.load(Ordering::Acquire) {
            return Err(self.take_error());
        }
        Ok(())
    }

    /// The file (finish it first, or it is cut after the last closed chunk).
    pub(crate) fn into_inner(mut self) -> Result<W> {
        self.stop_worker();
        self.out
            .take()
            .ok_or_else(|| Error::Recording("the MCAP writer was taken apart".into()))
    }
}

/// `bounds` (first, last) widened to take `t`.
fn widen(bounds: Option<(u64, u64)>, t: u64) -> (u64, u64) {
    match bounds {
        None => (t, t),
        Some((a, b)) => (a.min(t), b.max(t)),
    }
}

/// An emptied chunk buffer back from the writer thread, or a new one of `capacity`
/// (the largest chunk so far: no regrowing while the writer still holds the others).
fn spare<W: Write>(worker: &Option<Worker<W>>, capacity: usize) -> Vec<u8> {
    match worker.as_ref().map(|w| w.spares.try_recv()) {
        Some(Ok(b)) => b,
        Some(Err(TryRecvError::Empty | TryRecvError::Disconnected)) | None => {
            Vec::with_capacity(capacity)
        }
    }
}

impl<W: Write + Send + 'static> Drop for McapWriter<W> {
    /// Finishes the file, as the `mcap` crate's writer does when dropped (nothing is
    /// written after a failed write).
    fn drop(&mut self) {
        if self.worker.is_some() && !self.shared.failed.load(Ordering::Acquire) {
            let _ = self.finish();
        }
        self.stop_worker();
    }
}

impl<W: Write> Out<W> {
    /// The writer thread: runs the jobs in order until Finish, the queue closes, or a
    /// write fails (the error goes to `shared`, nothing more is written).
    fn run(
        mut self,
        jobs: &Receiver<Job>,
        give_back: &SyncSender<Vec<u8>>,
        shared: &Shared,
    ) -> Self {
        while let Ok(job) = jobs.recv() {
            let last = matches!(job, Job::Finish(_));
            let result = match job {
                Job::Chunk {
                    mut records,
                    bounds,
                    entries,
                } => {
                    let r = self.write_chunk(&records, bounds, &entries);
                    records.clear();
                    // the caller takes it back when it opens a chunk; none wanted: dropped
                    let _ = give_back.try_send(records);
                    r
                }
                Job::Metadata { record, name } => {
                    let offset = self.pos;
                    self.emit(&record).map(|()| {
                        self.metadata_indexes
                            .push((offset, record.len() as u64, name));
                    })
                }
                Job::Attachment { record, mut index } => {
                    index.offset = self.pos;
                    self.emit(&record)
                        .map(|()| self.attachment_indexes.push(index))
                }
                Job::Flush => self.out.flush().map_err(Error::from),
                Job::Finish(summary) => self.finish(&summary),
            };
            shared.in_flight.fetch_sub(1, Ordering::AcqRel);
            if let Err(e) = result {
                if let Ok(mut slot) = shared.error.lock() {
                    *slot = Some(e);
                }
                shared.failed.store(true, Ordering::Release);
                break;
            }
            if last {
                break;
            }
        }
        self
    }

    /// Writes `bytes` to the file (data section: counted into its CRC).
    fn emit(&mut self, bytes: &[u8]) -> Result<()> {
        self.out.write_all(bytes)?;
        self.data_crc.update(bytes);
        self.pos += bytes.len() as u64;
        Ok(())
    }

    /// Compresses and writes a chunk and its message indexes.
    fn write_chunk(
        &mut self,
        chunk: &[u8],
        (start, end): (u64, u64),
        chunk_entries: &[Vec<(u64, u64)>],
    ) -> Result<()> {
        let uncompressed_crc = crc32fast::hash(chunk);
        self.compressed.clear();
        self.compressed
            .reserve(zstd::zstd_safe::compress_bound(chunk.len()));
        self.zstd.compress_to_buffer(chunk, &mut self.compressed)?;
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
        let used = chunk_entries.iter().filter(|e| !e.is_empty()).count();
        put_len32(s, used * 10)?;
        b.clear();
        let index_start = self.pos;
        for (k, entries) in chunk_entries.iter().enumerate() {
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

    /// Writes DataEnd, the summary section and the footer, and flushes.
    fn finish(&mut self, sum: &Summary) -> Result<()> {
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
        for (opcode, records) in [(op::SCHEMA, &sum.schemas), (op::CHANNEL, &sum.channels)] {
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
        put_u64(&mut s, sum.counts.iter().sum());
        put_u16(&mut s, sum.schemas.len() as u16);
        put_u32(&mut s, sum.channels.len() as u32);
        put_u32(&mut s, self.attachment_indexes.len() as u32);
        put_u32(&mut s, self.metadata_indexes.len() as u32);
        put_u32(&mut s, self.chunk_count);
        let (first, last) = sum.bounds.unwrap_or((0, 0));
        put_u64(&mut s, first);
        put_u64(&mut s, last);
        let with_messages = sum.counts.iter().filter(|n| **n > 0).count();
        put_len32(&mut s, with_messages * 10)?;
        for (k, n) in sum.counts.iter().enumerate().filter(|(_, n)| **n > 0) {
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
        self.out.flush()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests;
