//! DBC encoding, the inverse of [`crate::decode`]: a physical value -> raw bits -> payload.
//!
//! Used by the virtual stand to send what a real stand would send, and by tests to build
//! fixtures from the DBC instead of hand-written hex. Byte-level: no I/O.
//!
//! - [`raw_for`]: a value in the signal's [`SignalInfo::unit`] (the role's column unit for
//!   role signals: MPa, rad, %, degC) -> the raw integer, rounded to the DBC factor (that
//!   rounding is the quantisation every real transmitter does) and clamped to what the
//!   signal can carry as a measurement: `0..=2^n - 1` unsigned, `-2^(n-1)..=2^(n-1) - 1`
//!   signed, and for unsigned signals that carry J1939 markers (see [`crate::decode`]) below
//!   the reserved top byte `0xFB` (2-bit signals: 0 and 1), so a clamped value never reads
//!   back as an error or not-available marker.
//! - [`marker_raw`]: the J1939 error / not-available raw of a signal, for fault injection.
//! - [`insert`]: the inverse of [`crate::decode::extract`], Intel and Motorola.
//! - [`encode_signal`]: both steps for one signal; a multiplexed message is built by
//!   encoding the switch and the signals of the selected page.
//!
//! ```
//! use hydrobench_can::{decode::Decoder, encode, stand::StandConfig};
//!
//! let stand = StandConfig::from_toml_str(hydrobench_can::STAND_TOML)?;
//! let decoder = Decoder::new(hydrobench_can::STAND_DBC, &stand)?;
//! let msg = &decoder.messages()[0]; // PressuresBoom, P_Piston 0|16@1+ (0.001,0) MPa
//! let mut data = [0u8; 64];
//! encode::encode_signal(&mut data, msg.len, &msg.signals[0], 12.3454);
//! assert_eq!(&data[..2], &[0x39, 0x30]); // round(12.3454 / 0.001) = 12345 = 0x3039
//! # Ok::<(), hydrobench_can::Error>(())
//! ```

use crate::decode::SignalInfo;

/// A J1939 marker a transmitter sends instead of a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Marker {
    /// Error indicator (top byte `0xFE`; 2-bit signals: 2).
    Error,
    /// Not available (all ones; 2-bit signals: 3).
    NotAvailable,
}

/// True for the signals on which the decoder reads J1939 markers (unsigned, 2, 8, 16, 24
/// or 32 bits).
pub fn has_markers(s: &SignalInfo) -> bool {
    !s.signed && matches!(s.size, 2 | 8 | 16 | 24 | 32)
}

/// The raw of `marker` for signal `s`, or `None` when the signal carries no markers.
///
/// Error is `0xFE` followed by zero bytes (`0xFE00` for 16 bits), not available is all
/// ones (`0xFFFF`), as J1939-71 sends them.
pub fn marker_raw(s: &SignalInfo, marker: Marker) -> Option<u64> {
    if !has_markers(s) {
        return None;
    }
    if s.size == 2 {
        return Some(match marker {
            Marker::Error => 2,
            Marker::NotAvailable => 3,
        });
    }
    let shift = u32::from(s.size) - 8;
    Some(match marker {
        Marker::Error => 0xFE << shift,
        Marker::NotAvailable => (1u64 << s.size) - 1,
    })
}

/// The raw range a measurement of `s` may use, as integers before two's complement.
pub fn raw_range(s: &SignalInfo) -> (i128, i128) {
    let n = u32::from(s.size);
    if s.signed {
        (-(1i128 << (n - 1)), (1i128 << (n - 1)) - 1)
    } else if has_markers(s) {
        if n == 2 {
            (0, 1)
        } else {
            // 0xFB.. 0xFD reserved, 0xFE error, 0xFF not available
            (0, (0xFBi128 << (n - 8)) - 1)
        }
    } else {
        (0, (1i128 << n) - 1)
    }
}

/// The raw bits for physical `value` (in `s.unit`): rounded to the DBC factor and
/// clamped to [`raw_range`]. A NaN is sent as not available where the signal has markers,
/// else as the lowest raw.
pub fn raw_for(s: &SignalInfo, value: f64) -> u64 {
    let (lo, hi) = raw_range(s);
    let n = if value.is_nan() {
        if let Some(r) = marker_raw(s, Marker::NotAvailable) {
            return r;
        }
        lo
    } else {
        // a calibrated role: the transmitter's value that calibrates to `value`
        let value = s.conversion.as_ref().map_or(value, |c| c.invert(value));
        // physical = (raw * factor + offset) * to_column  (inverse of decode::physical)
        let x = ((value / s.to_column - s.offset) / s.factor).round();
        if x <= lo as f64 {
            lo
        } else if x >= hi as f64 {
            hi
        } else {
            x as i128
        }
    };
    let mask = if s.size >= 64 {
        u64::MAX
    } else {
        (1u64 << s.size) - 1
    };
    (n as i64 as u64) & mask
}

/// Writes `size` raw bits at DBC `start_bit` into the first `len` bytes of `data`
/// (inverse of [`crate::decode::extract`]); other bits are kept. Returns `false`, writing
/// nothing, when the signal does not fit in `len` bytes.
pub fn insert(
    data: &mut [u8; 64],
    len: u8,
    start_bit: u16,
    size: u16,
    big_endian: bool,
    raw: u64,
) -> bool {
    let (start, size) = (u32::from(start_bit), u32::from(size));
    if size == 0 || size > 64 {
        return false;
    }
    let len = u32::from(len.min(64));
    // Bit positions from the LSB (i = 0) to the MSB, in DBC numbering.
    let mut positions = [0u32; 64];
    if big_endian {
        // start_bit is the MSB; walk towards the LSB (sawtooth: after bit 0, bit 7 of the
        // next byte).
        let mut p = start;
        for i in (0..size).rev() {
            positions[i as usize] = p;
            p = if p % 8 == 0 {
                p + 15
            } else {
                p.wrapping_sub(1)
            };
        }
    } else {
        for i in 0..size {
            positions[i as usize] = start + i;
        }
    }
    if positions[..size as usize].iter().any(|p| p / 8 >= len) {
        return false;
    }
    for i in 0..size {
        let p = positions[i as usize];
        let (byte, bit) = ((p / 8) as usize, p % 8);
        if raw >> i & 1 == 1 {
            data[byte] |= 1 << bit;
        } else {
            data[byte] &= !(1 << bit);
        }
    }
    true
}

/// Encodes physical `value` of `s` into `data` (see [`raw_for`], [`insert`]); returns the
/// raw written, or `None` when the signal does not fit in `len` bytes.
pub fn encode_signal(data: &mut [u8; 64], len: u8, s: &SignalInfo, value: f64) -> Option<u64> {
    let raw = raw_for(s, value);
    insert(data, len, s.start_bit, s.size, s.big_endian, raw).then_some(raw)
}

/// Writes a raw (e.g. a [`marker_raw`]) of `s` into `data`; `false` when it does not fit.
pub fn encode_raw(data: &mut [u8; 64], len: u8, s: &SignalInfo, raw: u64) -> bool {
    insert(data, len, s.start_bit, s.size, s.big_endian, raw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decode::extract;

    #[test]
    fn insert_is_the_inverse_of_extract_on_hand_examples() {
        // Motorola 7|16 = 0x1234 -> bytes 12 34; 3|12 = 0x234 -> low nibble of byte 0, byte 1.
        let mut d = [0u8; 64];
        assert!(insert(&mut d, 8, 7, 16, true, 0x1234));
        assert_eq!(&d[..2], &[0x12, 0x34]);
        let mut d = [0xF0u8; 64];
        assert!(insert(&mut d, 8, 3, 12, true, 0x234));
        assert_eq!(&d[..2], &[0xF2, 0x34], "the high nibble of byte 0 is kept");
        // Intel 72|16 = 0xCDAB in an FD frame: byte 9 = 0xAB, byte 10 = 0xCD.
        let mut d = [0u8; 64];
        assert!(insert(&mut d, 12, 72, 16, false, 0xCDAB));
        assert_eq!((d[9], d[10]), (0xAB, 0xCD));
        assert_eq!(extract(&d, 12, 72, 16, false), Some(0xCDAB));
        // does not fit: nothing written
        let mut d = [0u8; 64];
        assert!(!insert(&mut d, 1, 7, 16, true, 0xFFFF));
        assert_eq!(d, [0u8; 64]);
    }

    #[test]
    fn insert_then_extract_round_trips_every_layout() {
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        for start in 0..64u16 {
            for size in [1u16, 2, 4, 7, 8, 12, 16, 23, 32] {
                for big in [false, true] {
                    x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                    let raw = x >> (64 - size);
                    let mut d = [0u8; 64];
                    if insert(&mut d, 8, start, size, big, raw) {
                        assert_eq!(
                            extract(&d, 8, start, size, big),
                            Some(raw),
                            "start {start} size {size} big {big}"
                        );
                        assert_eq!(
                            d.iter().map(|b| b.count_ones()).sum::<u32>(),
                            raw.count_ones(),
                            "only the signal's bits are set"
                        );
                    } else {
                        assert_eq!(extract(&d, 8, start, size, big), None);
                    }
                }
            }
        }
    }
}
