//! Checks that run before the `mcap` crate parses anything of a file it must not trust: the
//! length fields inside records, message indexes, and the summary section.

use std::path::Path;

use mcap::records::op;

use crate::{Error, Result};

/// Size of a message record's header: channel id u16, sequence u32, log and publish time u64.
pub(super) const MESSAGE_HEADER_LEN: usize = 22;

/// True when a message index record parses (channel id u16, then a u32 byte length and
/// 16-byte entries read while fewer than that many bytes were consumed, as the mcap crate
/// reads it). The scan does not use message indexes, so it checks them without building
/// their entries (one per message: a vector of 16 M entries for a one-hour recording).
pub(super) fn message_index_fits(body: &[u8]) -> bool {
    let Some(n) = body.get(2..6) else {
        return false;
    };
    let byte_len = u64::from(u32::from_le_bytes([n[0], n[1], n[2], n[3]]));
    byte_len.div_ceil(16) * 16 <= (body.len() - 6) as u64
}

/// The mcap crate trusts the length fields inside a record: a string's u32 length is
/// allocated before it is read (a 4 GiB `malloc` from a 20-byte record, found by
/// fuzz/mcap_read), and an attachment shorter than its header plus CRC panics. This
/// checks those fields against the record's real size before the crate parses it.
pub(super) fn fields_fit(opcode: u8, body: &[u8]) -> Option<()> {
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
    match opcode {
        // profile, library
        op::HEADER => {
            string(b)?;
            string(b)?;
        }
        // id, name, encoding (the crate checks the data length)
        op::SCHEMA => {
            take(b, 2)?;
            string(b)?;
            string(b)?;
        }
        // id, schema id, topic, message encoding, metadata
        op::CHANNEL => {
            take(b, 4)?;
            string(b)?;
            string(b)?;
            map(b)?;
        }
        // times, uncompressed size and crc, compression (the crate checks the rest)
        op::CHUNK => {
            take(b, 28)?;
            string(b)?;
        }
        // times, offset, length, message index offsets, index length, compression
        op::CHUNK_INDEX => {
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
        // times, name, media type, data, crc
        op::ATTACHMENT => {
            take(b, 16)?;
            string(b)?;
            string(b)?;
            let n = len(b, 8)?;
            take(b, n)?;
            take(b, 4)?;
        }
        // offset, length, times, size, name, media type
        op::ATTACHMENT_INDEX => {
            take(b, 40)?;
            string(b)?;
            string(b)?;
        }
        // name, map
        op::METADATA => {
            string(b)?;
            map(b)?;
        }
        // offset, length, name
        op::METADATA_INDEX => {
            take(b, 16)?;
            string(b)?;
        }
        _ => {}
    }
    Some(())
}

/// Opcodes from this one on are user-defined (MCAP specification); the mcap crate skips
/// them.
const FIRST_USER_OPCODE: u8 = 0x80;

/// Record kinds of a summary section (MCAP spec): schema, channel, chunk index,
/// attachment index, statistics, metadata index, summary offset, and user-defined ones.
fn in_summary(opcode: u8) -> bool {
    matches!(
        opcode,
        op::SCHEMA
            | op::CHANNEL
            | op::CHUNK_INDEX
            | op::ATTACHMENT_INDEX
            | op::STATISTICS
            | op::METADATA_INDEX
            | op::SUMMARY_OFFSET
            | FIRST_USER_OPCODE..
    )
}

/// Bytes of the footer record and the closing magic at the end of a finished file: opcode,
/// u64 length 20, summary start, summary offset start, crc.
const FOOTER_AND_MAGIC_LEN: usize = 29 + 8;

/// True when every record of the summary section is a summary record ([`in_summary`])
/// and passes [`fields_fit`], so that `mcap::Summary::read` cannot be made to allocate by
/// a hostile summary. The crate's summary reader unpacks a chunk it meets there and parses
/// its records unchecked: a footer pointing the summary start at chunks (fuzz/mcap_read)
/// must not get that far.
fn summary_fits(bytes: &[u8]) -> bool {
    let Some(footer_at) = bytes.len().checked_sub(FOOTER_AND_MAGIC_LEN) else {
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

/// The message count of the summary's statistics record of `bytes` (a whole file, or one
/// whose bytes before the summary section are zeros), when the summary reads.
pub(super) fn summary_message_count(bytes: &[u8]) -> Option<u64> {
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
pub(super) fn summary_message_count_of_file(path: &Path) -> Result<Option<u64>> {
    use std::io::{Read, Seek, SeekFrom};
    let mut file = std::fs::File::open(path).map_err(|e| Error::reading(path, e))?;
    let len = file.metadata().map_err(|e| Error::reading(path, e))?.len();
    let Ok(len) = usize::try_from(len) else {
        return Ok(None);
    };
    let Some(footer_at) = len.checked_sub(FOOTER_AND_MAGIC_LEN) else {
        return Ok(None);
    };
    let mut bytes = vec![0u8; len];
    let mut fill = |from: usize, bytes: &mut [u8]| -> std::io::Result<()> {
        file.seek(SeekFrom::Start(from as u64))?;
        file.read_exact(&mut bytes[from..])
    };
    fill(footer_at, &mut bytes).map_err(|e| Error::reading(path, e))?;
    let start = u64::from_le_bytes(
        bytes[footer_at + 9..footer_at + 17]
            .try_into()
            .unwrap_or_default(),
    );
    if let Ok(start) = usize::try_from(start)
        && start > 0
        && start < footer_at
    {
        fill(start, &mut bytes).map_err(|e| Error::reading(path, e))?;
    }
    Ok(summary_message_count(&bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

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
                    mcap::parse_record(op::MESSAGE_INDEX, &body).is_ok(),
                    "byte length {byte_len}, body {body_len} bytes"
                );
            }
        }
        assert!(!message_index_fits(&[0, 0, 1]));
    }
}
