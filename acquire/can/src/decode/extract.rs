//! Signal extraction: raw bits out of a payload (Intel and Motorola byte order) and the
//! raw value to engineering units.

use super::types::{Encoding, SignalInfo};

/// Extracts `size` raw bits at DBC `start_bit` from the first `len` bytes of `data`;
/// `None` when the signal does not fit in `len` bytes.
///
/// Intel (little-endian): `start_bit` is the LSB, bits count upwards through the bytes.
/// Motorola (big-endian): `start_bit` is the MSB in DBC "sawtooth" numbering (bit
/// `8 * byte + bit_in_byte`); going towards the LSB, the next bit after bit 0 of a byte
/// is bit 7 of the following byte.
pub fn extract(
    data: &[u8; 64],
    len: u8,
    start_bit: u16,
    size: u16,
    big_endian: bool,
) -> Option<u64> {
    let (start, size) = (u32::from(start_bit), u32::from(size));
    if size == 0 || size > 64 {
        return None;
    }
    let mask = if size == 64 {
        u64::MAX
    } else {
        (1u64 << size) - 1
    };
    let len = u32::from(len);
    if !big_endian {
        let last = start + size - 1;
        if last / 8 >= len {
            return None;
        }
        if last < 64 {
            let word = u64::from_le_bytes(first8(data));
            return Some(word >> start & mask);
        }
        let mut v = 0u64;
        for i in (0..size).rev() {
            let p = start + i;
            v = v << 1 | u64::from(data[(p / 8) as usize] >> (p % 8) & 1);
        }
        return Some(v);
    }
    let (byte, bit) = (start / 8, start % 8);
    // Bytes spanned from the MSB byte: bits left after the MSB's byte, rounded up.
    let last_byte = byte + (size - 1).saturating_sub(bit).div_ceil(8);
    if last_byte >= len {
        return None;
    }
    if last_byte < 8 {
        let word = u64::from_be_bytes(first8(data));
        let msb = (7 - byte) * 8 + bit;
        return Some(word >> (msb + 1 - size) & mask);
    }
    let mut v = 0u64;
    let mut p = start;
    for _ in 0..size {
        v = v << 1 | u64::from(data[(p / 8) as usize] >> (p % 8) & 1);
        p = if p % 8 == 0 { p + 15 } else { p - 1 };
    }
    Some(v)
}

fn first8(data: &[u8; 64]) -> [u8; 8] {
    let mut b = [0u8; 8];
    b.copy_from_slice(&data[..8]);
    b
}

pub(super) fn physical(s: &SignalInfo, raw: u64) -> f64 {
    let n = match s.encoding {
        Encoding::Float32 => f64::from(f32::from_bits(raw as u32)),
        Encoding::Float64 => f64::from_bits(raw),
        Encoding::Integer if s.signed && s.size < 64 => {
            let shift = 64 - u32::from(s.size);
            (((raw << shift) as i64) >> shift) as f64
        }
        Encoding::Integer if s.signed => raw as i64 as f64,
        Encoding::Integer => raw as f64,
    };
    (n * s.factor + s.offset) * s.to_column
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(bytes: &[u8]) -> [u8; 64] {
        let mut d = [0u8; 64];
        d[..bytes.len()].copy_from_slice(bytes);
        d
    }

    #[test]
    fn motorola_fast_path_matches_the_bit_walk() {
        // 7|16@0+ over bytes 0x12 0x34 is 0x1234; 23|16@0+ over bytes 2..4 is 0x5678;
        // 3|12@0+ : MSB byte 0 bit 3 -> low nibble of byte 0 then byte 1 = 0x2_34 = 0x234.
        let d = data(&[0x12, 0x34, 0x56, 0x78]);
        assert_eq!(extract(&d, 4, 7, 16, true), Some(0x1234));
        assert_eq!(extract(&d, 4, 23, 16, true), Some(0x5678));
        assert_eq!(extract(&d, 4, 3, 12, true), Some(0x234));
        // the same signal at byte 9 (FD) goes through the bit walk: bytes 9,10 = 0xAB 0xCD
        let mut fd = [0u8; 64];
        fd[9] = 0xAB;
        fd[10] = 0xCD;
        assert_eq!(extract(&fd, 12, 79, 16, true), Some(0xABCD));
        // Intel across byte 9/10: 72|16@1+ = 0xCDAB? byte 9 is bits 72..80 -> LSB 0xAB.
        assert_eq!(extract(&fd, 12, 72, 16, false), Some(0xCDAB));
        assert_eq!(extract(&d, 1, 7, 16, true), None);
    }
}
