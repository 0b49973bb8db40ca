//! DBC decoding: frame payload -> signal values in engineering units, flagged.
//!
//! The DBC is parsed with the maintained `can-dbc` crate; this module turns each
//! signal into a small extraction plan (byte order, signedness, factor/offset,
//! multiplexing) and decodes frames without allocating.
//!
//! Flags (never written as if they were measurements):
//! - J1939 markers on unsigned signals of 8, 16, 24 or 32 bits: a top byte of `0xFE`
//!   is [`SampleStatus::Error`], `0xFF` is [`SampleStatus::NotAvailable`]; 2-bit
//!   signals: 2 = error, 3 = not available. Other sizes (1-bit flags, 4-bit counters)
//!   and signed signals carry no markers.
//! - [`SampleStatus::OutOfRange`] when a role's value is outside its `stand.toml`
//!   range, or any other signal's value outside the DBC `[min|max]` (when min < max).
//! - A signal that does not fit in a short frame is [`SampleStatus::Error`] with a
//!   NaN value; so is a value that overflows to infinity (a huge DBC factor).

use std::collections::HashMap;

use can_dbc::{
    AttributeValue, ByteOrder, Dbc, MessageId, MultiplexIndicator, NumericValue, ValueType,
};

use crate::frame::{Frame, FrameKind};
use crate::stand::{Role, StandConfig};
use crate::{Error, Result};

/// What a decoded value may be used for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SampleStatus {
    /// A measurement.
    Valid,
    /// The sender flagged an error (J1939 error indicator) or the frame was too short.
    Error,
    /// The sender has no value (J1939 not-available).
    NotAvailable,
    /// Outside the sensor's valid range.
    OutOfRange,
}

impl SampleStatus {
    /// Lower-case name used in JSON and counters (`valid`, `error`, `not_available`, `out_of_range`).
    pub fn as_str(&self) -> &'static str {
        match self {
            SampleStatus::Valid => "valid",
            SampleStatus::Error => "error",
            SampleStatus::NotAvailable => "not_available",
            SampleStatus::OutOfRange => "out_of_range",
        }
    }
}

/// One decoded signal value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Frame timestamp \[ns\].
    pub t_ns: u64,
    /// Index into [`Decoder::messages`].
    pub message: u16,
    /// Index into that message's [`MessageInfo::signals`].
    pub signal: u16,
    /// The stand role this signal feeds, if any.
    pub role: Option<Role>,
    /// Physical value; for a role in its column unit (MPa, rad, %, degC). Check `status`.
    pub value: f64,
    /// The raw bits as extracted (before sign extension and scaling).
    pub raw: u64,
    /// Whether `value` is a measurement.
    pub status: SampleStatus,
}

/// How a signal is placed in the multiplexed layout of its message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mux {
    /// Always present.
    Plain,
    /// The multiplexer switch itself.
    Multiplexor,
    /// Present when the switch has this value.
    Multiplexed(u64),
}

/// One signal's extraction plan.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalInfo {
    /// DBC signal name.
    pub name: String,
    /// Unit of [`Sample::value`]: the role's column unit, else the DBC unit.
    pub unit: String,
    /// The role it feeds.
    pub role: Option<Role>,
    /// DBC start bit (LSB for Intel, MSB for Motorola).
    pub start_bit: u16,
    /// Size in bits (1..=64).
    pub size: u16,
    /// Motorola (big-endian) byte order.
    pub big_endian: bool,
    /// Two's complement signed.
    pub signed: bool,
    /// DBC factor.
    pub factor: f64,
    /// DBC offset.
    pub offset: f64,
    /// Multiplexing.
    pub mux: Mux,
    /// Multiplier from the DBC unit to the column unit (1 for non-role signals).
    pub to_column: f64,
    /// Valid range in the unit of `value`, if any.
    pub valid: Option<(f64, f64)>,
}

/// One DBC message.
#[derive(Debug, Clone, PartialEq)]
pub struct MessageInfo {
    /// DBC message name.
    pub name: String,
    /// CAN id without flags.
    pub id: u32,
    /// 29-bit id.
    pub extended: bool,
    /// Declared length in bytes.
    pub len: u8,
    /// Signals in DBC order.
    pub signals: Vec<SignalInfo>,
    /// Transmission period from the DBC attribute `GenMsgCycleTime` \[ms\] (its default
    /// when the message has none); `None` when it is 0 or absent (event-driven).
    pub cycle_ms: Option<u32>,
    mux_signal: Option<usize>,
}

impl MessageInfo {
    /// Index into [`MessageInfo::signals`] of the multiplexer switch, if the message has one.
    pub fn multiplexor(&self) -> Option<usize> {
        self.mux_signal
    }
}

/// Decodes frames of the stand's DBC into [`Sample`]s.
#[derive(Debug, Clone)]
pub struct Decoder {
    messages: Vec<MessageInfo>,
    by_key: HashMap<u32, u16>,
    /// `by_key` for the 2048 standard ids, `u16::MAX` where the DBC has none (a table
    /// lookup instead of a hash for every frame).
    by_std_id: Vec<u16>,
    stand: StandConfig,
}

fn key(id: u32, extended: bool) -> u32 {
    id | u32::from(extended) << 31
}

fn numeric(v: &NumericValue) -> f64 {
    match *v {
        NumericValue::Uint(u) => u as f64,
        NumericValue::Int(i) => i as f64,
        NumericValue::Double(d) => d,
    }
}

impl Decoder {
    /// Parses `dbc_text` and checks every role of `stand` against it (message and
    /// signal exist, the declared unit matches the DBC's).
    pub fn new(dbc_text: &str, stand: &StandConfig) -> Result<Decoder> {
        let dbc = Dbc::try_from(dbc_text)?;
        let mut messages = Vec::new();
        let mut by_key = HashMap::new();
        for m in &dbc.messages {
            let (id, extended) = match m.id {
                MessageId::Standard(id) => (u32::from(id), false),
                MessageId::Extended(id) => (id, true),
            };
            let len = u8::try_from(m.size)
                .ok()
                .filter(|l| *l <= 64)
                .ok_or_else(|| {
                    Error::Dbc(format!(
                        "message {} (0x{id:X}): length {} > 64",
                        m.name, m.size
                    ))
                })?;
            let mut signals = Vec::new();
            let mut mux_signal = None;
            for s in &m.signals {
                let where_ = || format!("signal {}.{} (id 0x{id:X})", m.name, s.name);
                if s.size == 0 || s.size > 64 {
                    return Err(Error::Dbc(format!(
                        "{}: size {} bits, expected 1..=64",
                        where_(),
                        s.size
                    )));
                }
                if s.start_bit >= 512 {
                    return Err(Error::Dbc(format!(
                        "{}: start bit {} beyond 64 bytes",
                        where_(),
                        s.start_bit
                    )));
                }
                let mux = match s.multiplexer_indicator {
                    MultiplexIndicator::Plain => Mux::Plain,
                    MultiplexIndicator::Multiplexor => {
                        if mux_signal.is_some() {
                            return Err(Error::Dbc(format!(
                                "{}: second multiplexor in message",
                                where_()
                            )));
                        }
                        mux_signal = Some(signals.len());
                        Mux::Multiplexor
                    }
                    MultiplexIndicator::MultiplexedSignal(v)
                    | MultiplexIndicator::MultiplexorAndMultiplexedSignal(v) => Mux::Multiplexed(v),
                };
                let (lo, hi) = (numeric(&s.min), numeric(&s.max));
                signals.push(SignalInfo {
                    name: s.name.clone(),
                    unit: s.unit.clone(),
                    role: None,
                    start_bit: s.start_bit as u16,
                    size: s.size as u16,
                    big_endian: s.byte_order == ByteOrder::BigEndian,
                    signed: s.value_type == ValueType::Signed,
                    factor: s.factor,
                    offset: s.offset,
                    mux,
                    to_column: 1.0,
                    valid: (lo < hi).then_some((lo, hi)),
                });
            }
            if mux_signal.is_none() && signals.iter().any(|s| matches!(s.mux, Mux::Multiplexed(_)))
            {
                return Err(Error::Dbc(format!(
                    "message {} (0x{id:X}): multiplexed signals without a multiplexor",
                    m.name
                )));
            }
            let index = u16::try_from(messages.len())
                .map_err(|_| Error::Dbc("more than 65535 messages".into()))?;
            if by_key.insert(key(id, extended), index).is_some() {
                return Err(Error::Dbc(format!(
                    "message {}: id 0x{id:X} defined twice",
                    m.name
                )));
            }
            let cycle_ms = match dbc.resolved_message_attribute(m.id, "GenMsgCycleTime") {
                None => None,
                Some(AttributeValue::Uint(v)) => u32::try_from(*v).ok(),
                Some(AttributeValue::Int(v)) => u32::try_from(*v).ok(),
                Some(AttributeValue::Double(v)) if v.is_finite() && *v >= 0.0 => {
                    Some(v.round() as u32)
                }
                Some(other) => {
                    return Err(Error::Dbc(format!(
                        "message {} (0x{id:X}): GenMsgCycleTime {other:?}, expected a number of ms",
                        m.name
                    )));
                }
            }
            .filter(|ms| *ms > 0);
            messages.push(MessageInfo {
                name: m.name.clone(),
                id,
                extended,
                len,
                signals,
                cycle_ms,
                mux_signal,
            });
        }
        for map in &stand.roles {
            let role_key = map.role.key();
            let msg = messages
                .iter_mut()
                .find(|m| m.name == map.message)
                .ok_or_else(|| {
                    Error::Stand(format!(
                        "[roles.{role_key}] message \"{}\" is not in the DBC",
                        map.message
                    ))
                })?;
            let msg_name = msg.name.clone();
            let sig = msg
                .signals
                .iter_mut()
                .find(|s| s.name == map.signal)
                .ok_or_else(|| {
                    Error::Stand(format!(
                        "[roles.{role_key}] signal \"{}\" is not in DBC message {msg_name}",
                        map.signal
                    ))
                })?;
            if sig.unit != map.unit {
                return Err(Error::Stand(format!(
                    "[roles.{role_key}] unit: stand.toml says \"{}\", the DBC signal {msg_name}.{} says \"{}\"",
                    map.unit, sig.name, sig.unit
                )));
            }
            if let Some(r) = sig.role {
                return Err(Error::Stand(format!(
                    "[roles.{role_key}] signal {msg_name}.{} already feeds {}",
                    sig.name,
                    r.key()
                )));
            }
            sig.role = Some(map.role);
            sig.to_column = map.to_column;
            sig.unit = map.role.column_unit().to_owned();
            sig.valid = Some(map.valid);
        }
        let mut by_std_id = vec![u16::MAX; 0x800];
        for (&k, &index) in &by_key {
            if let Some(slot) = by_std_id.get_mut(k as usize) {
                *slot = index;
            }
        }
        Ok(Decoder {
            messages,
            by_key,
            by_std_id,
            stand: stand.clone(),
        })
    }

    /// The DBC's messages (indexed by [`Sample::message`]).
    pub fn messages(&self) -> &[MessageInfo] {
        &self.messages
    }

    /// The stand configuration this decoder was built with.
    pub fn stand(&self) -> &StandConfig {
        &self.stand
    }

    /// Index of the message with this id, if the DBC knows it.
    pub fn message_index(&self, id: u32, extended: bool) -> Option<u16> {
        if !extended && let Some(&index) = self.by_std_id.get(id as usize) {
            return (index != u16::MAX).then_some(index);
        }
        self.by_key.get(&key(id, extended)).copied()
    }

    /// Name of the signal a sample came from.
    pub fn signal_name(&self, sample: &Sample) -> &str {
        self.messages
            .get(usize::from(sample.message))
            .and_then(|m| m.signals.get(usize::from(sample.signal)))
            .map_or("?", |s| s.name.as_str())
    }

    /// Decodes a data or FD frame, calling `f` for every signal present (multiplexed
    /// signals only when the switch selects them). Returns the message index, or `None`
    /// for a remote/error frame or an id the DBC does not know (the caller counts it).
    pub fn decode<F: FnMut(Sample)>(&self, frame: &Frame, f: &mut F) -> Option<u16> {
        if matches!(frame.kind, FrameKind::Remote | FrameKind::Error) {
            return None;
        }
        let index = self.message_index(frame.id, frame.extended)?;
        let msg = &self.messages[usize::from(index)];
        let len = frame.len.min(64);
        let switch = msg.mux_signal.and_then(|i| {
            let s = &msg.signals[i];
            extract(&frame.data, len, s.start_bit, s.size, s.big_endian)
        });
        for (i, s) in msg.signals.iter().enumerate() {
            if let Mux::Multiplexed(v) = s.mux
                && switch != Some(v)
            {
                continue;
            }
            let sample = match extract(&frame.data, len, s.start_bit, s.size, s.big_endian) {
                Some(raw) => {
                    let value = physical(s, raw);
                    Sample {
                        t_ns: frame.t_ns,
                        message: index,
                        signal: i as u16,
                        role: s.role,
                        value,
                        raw,
                        status: status(s, raw, value),
                    }
                }
                None => Sample {
                    t_ns: frame.t_ns,
                    message: index,
                    signal: i as u16,
                    role: s.role,
                    value: f64::NAN,
                    raw: 0,
                    status: SampleStatus::Error,
                },
            };
            f(sample);
        }
        Some(index)
    }
}

fn physical(s: &SignalInfo, raw: u64) -> f64 {
    let n = if s.signed && s.size < 64 {
        let shift = 64 - u32::from(s.size);
        (((raw << shift) as i64) >> shift) as f64
    } else if s.signed {
        raw as i64 as f64
    } else {
        raw as f64
    };
    (n * s.factor + s.offset) * s.to_column
}

fn status(s: &SignalInfo, raw: u64, value: f64) -> SampleStatus {
    if !value.is_finite() {
        // a DBC factor such as 1e300 overflows: no measurement (and no valid JSON number)
        return SampleStatus::Error;
    }
    if !s.signed {
        match s.size {
            8 | 16 | 24 | 32 => match raw >> (s.size - 8) {
                0xFE => return SampleStatus::Error,
                0xFF => return SampleStatus::NotAvailable,
                _ => {}
            },
            2 => match raw {
                2 => return SampleStatus::Error,
                3 => return SampleStatus::NotAvailable,
                _ => {}
            },
            _ => {}
        }
    }
    match s.valid {
        // A relative tolerance so that 40.000 from raw 40000 * 0.001 is inside [0, 40].
        Some((lo, hi))
            if value < lo - 1e-9 * lo.abs().max(1.0) || value > hi + 1e-9 * hi.abs().max(1.0) =>
        {
            SampleStatus::OutOfRange
        }
        _ => SampleStatus::Valid,
    }
}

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
