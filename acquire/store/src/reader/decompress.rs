//! Chunk decompression (zstd and lz4, the specification's two): one reused zstd context, CRC check, and for large files a second
//! thread that unpacks the chunks ahead of the record walk.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender, SyncSender};

use mcap::records::{ChunkHeader, Record, op};

use super::damage::ChunkFault;
use super::pieces::Pieces;
use super::validate::fields_fit;
use crate::{Error, Result};

/// Decompresses and checks chunks, reusing its zstd context from one chunk to the next (a
/// fresh context per chunk cost 3 % of reading a one-hour recording).
pub(super) struct Unpacker {
    zstd: zstd::zstd_safe::DCtx<'static>,
}

impl Unpacker {
    pub(super) fn new() -> Result<Unpacker> {
        Ok(Unpacker {
            zstd: zstd::zstd_safe::DCtx::try_create().ok_or_else(|| {
                Error::Recording("cannot create a zstd decompression context".into())
            })?,
        })
    }

    /// The records of a chunk into `out` (cleared first): decompressed, CRC-checked.
    fn unpack(
        &mut self,
        header: &ChunkHeader,
        data: &[u8],
        out: &mut Vec<u8>,
    ) -> std::result::Result<(), ChunkFault> {
        self.decompress(header, data, out)?;
        check_crc(header.uncompressed_crc, out)
    }

    /// [`Unpacker::unpack`] without the CRC check (the unpacking thread leaves it to the
    /// walk, the thread with less to do).
    fn decompress(
        &mut self,
        header: &ChunkHeader,
        data: &[u8],
        out: &mut Vec<u8>,
    ) -> std::result::Result<(), ChunkFault> {
        match header.compression.as_str() {
            "" => {
                out.clear();
                out.extend_from_slice(data);
            }
            "zstd" => unzstd(data, header.uncompressed_size, &mut self.zstd, out)?,
            "lz4" => unlz4(data, header.uncompressed_size, out)?,
            other => return Err(ChunkFault::Compression(other.to_owned())),
        }
        Ok(())
    }
}

/// The chunk's records against the CRC of its header (0: none recorded).
fn check_crc(crc: u32, records: &[u8]) -> std::result::Result<(), ChunkFault> {
    if crc != 0 && crc32fast::hash(records) != crc {
        return Err(ChunkFault::Crc);
    }
    Ok(())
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
) -> std::result::Result<(), ChunkFault> {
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
        .map_err(|e| ChunkFault::Decompress(e.to_string()))?;
    if out.len() as u64 != size {
        return Err(ChunkFault::Size {
            got: out.len() as u64,
            header: size,
        });
    }
    Ok(())
}

/// Decompresses an lz4 chunk (the LZ4 frame format, as the MCAP specification says) that
/// claims `size` bytes into `out` (cleared first); like [`unzstd`], memory grows with the
/// data actually decompressed.
fn unlz4(data: &[u8], size: u64, out: &mut Vec<u8>) -> std::result::Result<(), ChunkFault> {
    use std::io::Read;
    out.clear();
    out.reserve(usize::try_from(size.min(ONE_CALL_MAX_BYTES)).unwrap_or(0));
    lz4_flex::frame::FrameDecoder::new(data)
        .take(size)
        .read_to_end(out)
        .map_err(|e| ChunkFault::Decompress(format!("lz4: {e}")))?;
    if out.len() as u64 != size {
        return Err(ChunkFault::Size {
            got: out.len() as u64,
            header: size,
        });
    }
    Ok(())
}

/// A chunk unpacked ahead: its record's offset in the file, its records, why it could not
/// be unpacked, and the CRC its records must have (checked by the walk).
pub(super) type Unpacked = (usize, Vec<u8>, std::result::Result<(), ChunkFault>, u32);

/// Files from this size on have their chunks unpacked on a second thread, ahead of the walk
/// (decompression was a third of reading a one-hour recording); smaller ones are not worth
/// a thread.
pub(super) const UNPACK_AHEAD_FROM_BYTES: usize = 8 << 20;

/// Chunks to unpack ahead of the walk at most (about 150 kB each for the recorder's files).
const UNPACK_AHEAD_CHUNKS: usize = 16;

/// How the walk gets the records of a top-level chunk: unpacked here, or by the thread of
/// [`unpack_ahead`] (falling back to here for a chunk that thread did not unpack).
pub(super) struct Chunks {
    unpacker: Unpacker,
    /// The buffer of the chunk unpacked here, reused.
    data: Vec<u8>,
    ahead: Option<Ahead>,
}

/// The receiving end of [`unpack_ahead`].
struct Ahead {
    unpacked: Receiver<Unpacked>,
    /// Buffers walked, handed back for reuse.
    spare: Sender<Vec<u8>>,
    /// A chunk received for a later offset than the walk asked for.
    pending: Option<Unpacked>,
    /// Shared with the thread: see [`Claims`].
    claims: Arc<Claims>,
    /// The walk's count of top-level chunks so far (the index of the next one).
    index: usize,
    /// The offset of the chunk the walk claimed to unpack itself.
    here: Option<usize>,
}

/// Who unpacks which chunk: the walk and the thread meet the top-level chunks in the same
/// file order and count them; `next` is the index of the first chunk neither has claimed.
/// Each claims chunk `i` by moving `next` from `i` to `i + 1`; a side that finds `next`
/// past `i` leaves chunk `i` to the other. So the thread unpacks ahead while it can, and a
/// walk that caught up with it unpacks the next chunk itself instead of waiting (zstd was
/// the slower of the two threads once decoding got faster): both cores decompress.
#[derive(Default)]
pub(super) struct Claims {
    next: AtomicUsize,
}

impl Claims {
    /// Claims chunk `index`; false when the other side has it.
    fn claim(&self, index: usize) -> bool {
        self.next
            .compare_exchange(index, index + 1, Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
    }
}

/// The thread's ends of the channels to [`Ahead`]: where it sends chunks, where it gets
/// buffers back, and the claims it shares with the walk.
pub(super) type AheadEnds = (SyncSender<Unpacked>, Receiver<Vec<u8>>, Arc<Claims>);

impl Chunks {
    /// Chunks unpacked in line.
    pub(super) fn new() -> Result<Chunks> {
        Ok(Chunks {
            unpacker: Unpacker::new()?,
            data: Vec::new(),
            ahead: None,
        })
    }

    /// From now on, takes the chunks that a thread given the returned ends unpacks
    /// ([`unpack_ahead`], [`unpack_ahead_file`]).
    pub(super) fn unpack_ahead(&mut self) -> AheadEnds {
        let (out, unpacked) = std::sync::mpsc::sync_channel(UNPACK_AHEAD_CHUNKS);
        let (spare, spares) = std::sync::mpsc::channel();
        let claims = Arc::new(Claims::default());
        self.ahead = Some(Ahead {
            unpacked,
            spare,
            pending: None,
            claims: Arc::clone(&claims),
            index: 0,
            here: None,
        });
        (out, spares, claims)
    }

    /// Hangs up on the thread, so that it stops even when the walk stopped early.
    pub(super) fn stop_ahead(&mut self) {
        self.ahead = None;
    }

    /// Calls `walk` on the records of the chunk whose record starts at byte `at` when the
    /// thread unpacks it (then the walk needs none of the chunk's bytes: a file read in pieces
    /// skips them); `None` when it is to be unpacked here ([`Chunks::with_chunk`], asked
    /// again for the same chunk after the walk read the rest of its record).
    pub(super) fn unpacked_ahead<T>(
        &mut self,
        at: usize,
        walk: impl FnOnce(&[u8]) -> T,
    ) -> Option<std::result::Result<T, ChunkFault>> {
        let ahead = self.ahead.as_mut()?;
        if ahead.here == Some(at) {
            return None;
        }
        if ahead.claim_next() {
            ahead.here = Some(at);
            return None;
        }
        let Some((_, buf, unpacked, crc)) = ahead.take(at) else {
            // the thread stopped before it: unpacked here
            ahead.here = Some(at);
            return None;
        };
        let walked = unpacked
            .and_then(|()| check_crc(crc, &buf))
            .map(|()| walk(&buf));
        // The thread may have finished: then the buffer is simply freed.
        let _ = ahead.spare.send(buf);
        Some(walked)
    }

    /// Unpacks the chunk `header`, `data` here and calls `walk` on its records (after
    /// [`Chunks::unpacked_ahead`] said so).
    pub(super) fn with_chunk<T>(
        &mut self,
        header: &ChunkHeader,
        data: &[u8],
        walk: impl FnOnce(&[u8]) -> T,
    ) -> std::result::Result<T, ChunkFault> {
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
    /// Claims the walk's next chunk for unpacking here; false when the thread has it.
    fn claim_next(&mut self) -> bool {
        self.index += 1;
        self.claims.claim(self.index - 1)
    }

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
pub(super) fn unpack_ahead(buf: &[u8], base: usize, (out, spare, claims): AheadEnds) {
    if let Ok(unpacker) = Unpacker::new() {
        let mut ahead = Unpacking {
            unpacker,
            out,
            spare,
            claims,
            index: 0,
        };
        ahead.piece(buf, base);
    }
}

/// [`unpack_ahead`] for a file read piece by piece (see [`Pieces`]).
pub(super) fn unpack_ahead_file(path: &Path, piece: usize, (out, spare, claims): AheadEnds) {
    let (Ok(file), Ok(unpacker)) = (std::fs::File::open(path), Unpacker::new()) else {
        return;
    };
    let Ok(mut pieces) = Pieces::new(file, piece) else {
        return;
    };
    let mut ahead = Unpacking {
        unpacker,
        out,
        spare,
        claims,
        index: 0,
    };
    while let Some(pos) = ahead.piece(&pieces.buf, pieces.base) {
        if pieces.eof || pieces.advance(pos).is_err() {
            return;
        }
    }
}

/// The thread's side of [`unpack_ahead`]: its unpacker, its ends, and its count of
/// top-level chunks (see [`Claims`]).
struct Unpacking {
    unpacker: Unpacker,
    out: SyncSender<Unpacked>,
    spare: Receiver<Vec<u8>>,
    claims: Arc<Claims>,
    /// The index of the next top-level chunk.
    index: usize,
}

impl Unpacking {
    /// Unpacks the chunks of `buf` that it claims (see [`unpack_ahead`]); `Some(position)`
    /// of the first record that does not fit in `buf` (the rest of the file may hold it),
    /// `None` when it stopped.
    fn piece(&mut self, buf: &[u8], base: usize) -> Option<usize> {
        let mut pos = 0usize;
        loop {
            let Some(head) = buf.get(pos..pos + 9) else {
                return Some(pos);
            };
            let opcode = head[0];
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
            match opcode {
                op::DATA_END => return None,
                op::CHUNK => {
                    fields_fit(opcode, body)?;
                    let Ok(Record::Chunk { header, data }) = mcap::parse_record(opcode, body)
                    else {
                        return None;
                    };
                    self.index += 1;
                    if !self.claims.claim(self.index - 1) {
                        // the walk unpacked it itself
                        continue;
                    }
                    let mut records = self.spare.try_recv().unwrap_or_default();
                    let unpacked = self.unpacker.decompress(&header, &data, &mut records);
                    let crc = header.uncompressed_crc;
                    if self.out.send((at, records, unpacked, crc)).is_err() {
                        return None;
                    }
                }
                _ => {}
            }
        }
    }
}
