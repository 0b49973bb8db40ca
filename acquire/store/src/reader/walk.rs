//! The record walk over a file's data section: in memory or a file read in pieces, chunks
//! opened (see [`super::decompress`]), every record handed out as an [`Item`] until the data
//! end record or the first damage.

use std::path::Path;

use mcap::records::{MessageHeader, Record, op};

use super::damage::{ChunkFault, StructureDamage, Unsupported};
use super::decompress::{Chunks, UNPACK_AHEAD_FROM_BYTES, unpack_ahead, unpack_ahead_file};
use super::pieces::Pieces;
use super::types::Item;
use super::validate::MESSAGE_HEADER_LEN;
use super::validate::{fields_fit, message_index_fits};
use crate::{Error, Result};

/// A message record's header and data, parsed here rather than by `mcap::parse_record`: half
/// the records of a recording are messages, and the crate's generic parser was 10 % of
/// reading one. Same rule as the crate: the body holds at least the header.
fn parse_message(body: &[u8]) -> Option<(MessageHeader, &[u8])> {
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
    let header = MessageHeader {
        channel_id: u16::from_le_bytes([head[0], head[1]]),
        sequence: u32::from_le_bytes([head[2], head[3], head[4], head[5]]),
        log_time: u64_at(6),
        publish_time: u64_at(14),
    };
    Some((header, data))
}

/// Where a [`walk`] stopped: the position in its buffer, the damage found, and whether it
/// met the data end record.
type Walked = (usize, Option<StructureDamage>, bool);

/// What a [`scan`] found: the damage (None when intact) and the chunks it skipped for their
/// compression.
pub(crate) type Scanned = (Option<StructureDamage>, Unsupported);

/// What a [`walk`] counts as it goes.
#[derive(Default)]
struct Tally {
    /// Chunks read completely.
    chunks: u64,
    /// Chunks skipped for their compression, and their messages.
    unsupported: Unsupported,
    /// The last chunk was skipped: the message index records after it count its messages.
    skipped_last: bool,
}

/// Walks the records in `buf` (no magic; its first byte is byte `base` of the file), calling
/// `f`. `unpack` unpacks the chunks (`None` inside a chunk, where no chunk may be). With
/// `more`, the file goes on after `buf`: a record cut at its end is not damage, the walk
/// stops at that record's start for the caller to read on.
fn walk(
    buf: &[u8],
    base: usize,
    unpack: Option<&mut Chunks>,
    f: &mut dyn FnMut(Item<'_>) -> Result<()>,
    tally: &mut Tally,
    more: bool,
) -> Result<Walked> {
    let in_chunk = unpack.is_none();
    let mut unpack = unpack;
    let mut pos = 0usize;
    while pos < buf.len() {
        let at = base + pos;
        let stop = |pos, damage| Ok((pos, Some(damage), false));
        let Some(head) = buf.get(pos..pos + 9) else {
            if more {
                return Ok((pos, None, false));
            }
            return stop(
                pos,
                StructureDamage::CutInRecordHeader {
                    end: (base + buf.len()) as u64,
                    at: at as u64,
                },
            );
        };
        let opcode = head[0];
        let len = u64::from_le_bytes([
            head[1], head[2], head[3], head[4], head[5], head[6], head[7], head[8],
        ]);
        let body_start = pos + 9;
        if opcode == op::CHUNK
            && let Some(unpack) = unpack.as_deref_mut()
        {
            tally.skipped_last = false;
            let walked = unpack.unpacked_ahead(at, |inner| walk(inner, 0, None, f, tally, false));
            if let Some(walked) = walked {
                // the thread checked that the whole record is in the file (it may go on past
                // `buf`: the caller skips to its end)
                pos = body_start.saturating_add(usize::try_from(len).unwrap_or(usize::MAX));
                if let Some(damage) = walked_chunk(walked, at as u64, tally)? {
                    return stop(pos, damage);
                }
                if pos > buf.len() && more {
                    return Ok((pos, None, false));
                }
                continue;
            }
        }
        let available = (buf.len() - body_start) as u64;
        if len > available {
            if more {
                return Ok((pos, None, false));
            }
            return stop(
                pos,
                StructureDamage::CutRecord {
                    opcode,
                    at: at as u64,
                    needs: len,
                    available,
                    in_chunk,
                    chunks_read: tally.chunks,
                },
            );
        }
        let body = &buf[body_start..body_start + len as usize];
        pos = body_start + len as usize;
        let at = at as u64;
        match opcode {
            op::DATA_END => return Ok((pos, None, true)),
            op::MESSAGE => {
                let Some((header, data)) = parse_message(body) else {
                    return stop(pos, StructureDamage::ShortMessage { at, len });
                };
                f(Item::Message { header, data })?;
                continue;
            }
            op::MESSAGE_INDEX => {
                if !message_index_fits(body) {
                    return stop(pos, StructureDamage::MessageIndexOverrun { at, len });
                }
                if tally.skipped_last {
                    // Its entries are 16 bytes each (`message_index_fits` read the length).
                    let n = u32::from_le_bytes([body[2], body[3], body[4], body[5]]);
                    tally.unsupported.messages += u64::from(n) / 16;
                }
                continue;
            }
            _ => {}
        }
        if fields_fit(opcode, body).is_none() {
            return stop(pos, StructureDamage::FieldOverrun { opcode, at, len });
        }
        let record = match mcap::parse_record(opcode, body) {
            Ok(r) => r,
            Err(e) => {
                let reason = e.to_string();
                return stop(pos, StructureDamage::Unparsable { opcode, at, reason });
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
                let walked = unpack.with_chunk(&header, &data, |inner| {
                    walk(inner, 0, None, f, tally, false)
                });
                if let Some(damage) = walked_chunk(walked, at, tally)? {
                    return stop(pos, damage);
                }
            }
            _ => {}
        }
    }
    let end = if in_chunk || more {
        None
    } else {
        Some(StructureDamage::Unfinished {
            file_len: (base + buf.len()) as u64,
        })
    };
    Ok((pos, end, false))
}

/// What a chunk's walk means for the walk around it: the damage that stops it, if any; a
/// chunk of a compression this reader does not know is counted and skipped.
fn walked_chunk(
    walked: std::result::Result<Result<Walked>, ChunkFault>,
    at: u64,
    tally: &mut Tally,
) -> Result<Option<StructureDamage>> {
    match walked {
        Ok(walked) => {
            let (_, damage, _) = walked?;
            if let Some(inner) = damage {
                let inner = Box::new(inner);
                return Ok(Some(StructureDamage::InChunk {
                    chunk_at: at,
                    inner,
                }));
            }
            tally.chunks += 1;
        }
        Err(ChunkFault::Compression(c)) => {
            // Not damage: the next chunks are read, this one is counted.
            tally.unsupported.add(&c);
            tally.skipped_last = true;
        }
        Err(fault) => return Ok(Some(StructureDamage::BadChunk { at, fault })),
    }
    Ok(None)
}

/// Scans an MCAP file's data section; returns the damage (None when intact) and the chunks
/// skipped for a compression this reader does not know.
pub(crate) fn scan(bytes: &[u8], f: &mut dyn FnMut(Item<'_>) -> Result<()>) -> Result<Scanned> {
    scan_with(bytes, bytes.len() >= UNPACK_AHEAD_FROM_BYTES, f)
}

/// [`scan`], with the chunks unpacked on a second thread when `ahead` is true.
pub(super) fn scan_with(
    bytes: &[u8],
    ahead: bool,
    f: &mut dyn FnMut(Item<'_>) -> Result<()>,
) -> Result<Scanned> {
    let magic = mcap::MAGIC;
    if bytes.len() < magic.len() {
        if magic.starts_with(bytes) {
            let damage = StructureDamage::CutInMagic {
                file_len: bytes.len() as u64,
            };
            return Ok((Some(damage), Unsupported::default()));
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
    let mut tally = Tally::default();
    let mut unpack = Chunks::new()?;
    let (_, damage, data_end) = std::thread::scope(|threads| {
        if ahead {
            let ends = unpack.unpack_ahead();
            threads.spawn(move || unpack_ahead(data, magic.len(), ends));
        }
        let walked = walk(data, magic.len(), Some(&mut unpack), f, &mut tally, false);
        unpack.stop_ahead();
        walked
    })?;
    let unsupported = tally.unsupported;
    if damage.is_some() {
        return Ok((damage, unsupported));
    }
    if data_end && !bytes.ends_with(magic) {
        return Ok((Some(StructureDamage::SummaryCut), unsupported));
    }
    Ok((None, unsupported))
}

/// [`scan_with`] of a file read in pieces of `piece` bytes, never whole.
pub(super) fn scan_file(
    path: &Path,
    piece: usize,
    ahead: bool,
    f: &mut dyn FnMut(Item<'_>) -> Result<()>,
) -> Result<Scanned> {
    use std::io::{Read, Seek, SeekFrom};
    let magic = mcap::MAGIC;
    let mut file = std::fs::File::open(path).map_err(|e| Error::reading(path, e))?;
    let mut head = Vec::new();
    (&mut file)
        .take(magic.len() as u64)
        .read_to_end(&mut head)
        .map_err(|e| Error::reading(path, e))?;
    if head.len() < magic.len() || head != magic {
        // Not an MCAP file, or shorter than its magic: the same answer as for the bytes.
        return scan_with(&head, false, f);
    }
    let mut pieces = Pieces::new(file, piece).map_err(|e| Error::reading(path, e))?;
    let mut tally = Tally::default();
    let mut unpack = Chunks::new()?;
    let (damage, data_end) = std::thread::scope(|threads| -> Result<_> {
        if ahead {
            let ends = unpack.unpack_ahead();
            threads.spawn(move || unpack_ahead_file(path, piece, ends));
        }
        let walked = loop {
            let more = !pieces.eof;
            let (pos, damage, data_end) = walk(
                &pieces.buf,
                pieces.base,
                Some(&mut unpack),
                f,
                &mut tally,
                more,
            )?;
            if damage.is_some() || data_end || !more {
                break (damage, data_end);
            }
            pieces.advance(pos).map_err(|e| Error::reading(path, e))?;
        };
        unpack.stop_ahead();
        Ok(walked)
    })?;
    let unsupported = tally.unsupported;
    if damage.is_some() {
        return Ok((damage, unsupported));
    }
    if data_end {
        let mut file = pieces.file;
        let len = file
            .seek(SeekFrom::End(0))
            .map_err(|e| Error::reading(path, e))?;
        let mut tail = Vec::new();
        file.seek(SeekFrom::Start(len.saturating_sub(magic.len() as u64)))
            .and_then(|_| file.read_to_end(&mut tail))
            .map_err(|e| Error::reading(path, e))?;
        if len < 2 * magic.len() as u64 || tail != magic {
            return Ok((Some(StructureDamage::SummaryCut), unsupported));
        }
    }
    Ok((None, unsupported))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-made message records: the header is 22 bytes, the rest is the data; a shorter
    /// body is corrupt (as the mcap crate reads it).
    #[test]
    fn message_header_is_parsed_by_hand_as_the_mcap_crate_does() {
        let mut body = vec![7, 0, 1, 0, 0, 0];
        body.extend_from_slice(&5u64.to_le_bytes());
        body.extend_from_slice(&6u64.to_le_bytes());
        body.extend_from_slice(b"xyz");
        let (h, data) = parse_message(&body).expect("22-byte header");
        let Ok(Record::Message { header, data: d }) = mcap::parse_record(op::MESSAGE, &body) else {
            panic!("the mcap crate reads it");
        };
        assert_eq!((h, data), (header, &d[..]));
        assert_eq!(
            (h.channel_id, h.sequence, h.log_time, h.publish_time),
            (7, 1, 5, 6)
        );
        assert!(parse_message(&body[..21]).is_none());
        assert!(mcap::parse_record(op::MESSAGE, &body[..21]).is_err());
    }
}
