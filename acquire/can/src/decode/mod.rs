//! DBC decoding: frame payload -> signal values in engineering units, flagged.
//!
//! The DBC is parsed with the maintained `can-dbc` crate; this module turns each
//! signal into a small extraction plan (byte order, signedness, IEEE float, factor/offset,
//! multiplexing) and decodes frames without allocating. Foreign DBCs decode as cantools
//! (45.1) decodes them with `decode(scaling=True, decode_choices=False)`; the differential
//! test `acquire/tests/cantools.rs` holds the two equal.
//!
//! What the DBC says and how it is read:
//! - **Ids**: `BO_` ids with bit 31 set are 29-bit (Vector's convention); an id above
//!   0x7FF without bit 31, or above 29 bits with it, is refused naming the line.
//!   `VECTOR__INDEPENDENT_SIG_MSG` (signals not sent in any message) is skipped.
//! - **Floats**: `SIG_VALTYPE_ ... : 1` is an IEEE float (32 bits), `: 2` a double (64
//!   bits), then factor and offset as for integers.
//! - **Multiplexing** as cantools reads it: one `M` signal in a message is its
//!   multiplexor and `m<k>` signals depend on it (plus their `SG_MUL_VAL_` ranges); with
//!   several multiplexors (`M`, `m<k>M`) each signal's multiplexor and values come from
//!   `SG_MUL_VAL_` only (extended and cascaded multiplexing); an `m<k>` signal that no
//!   multiplexor claims is plain. A signal is decoded when its multiplexor is decoded and
//!   its raw value is one of the signal's values. A signal whose `SG_MUL_VAL_` names a
//!   multiplexor not marked `M`, or one the message does not have, is skipped (cantools
//!   loads it and never decodes it), and so is what depends on it; [`Decoder::warnings`]
//!   names each.
//! - **Long names**: `SystemMessageLongSymbol` and `SystemSignalLongSymbol` replace the
//!   32-character names, as in cantools and Vector's tools (stand.toml names the long
//!   ones); the `BO_`/`SG_` names stay in [`MessageInfo::short_name`] and
//!   [`SignalInfo::short_name`]. A long-named multiplexor selects its signals here as in
//!   CANdb++; cantools 45.1 never decodes them (it looks the multiplexor up by its long
//!   name, its signals by the short one).
//! - **J1939** messages: `VFrameFormat` is `J1939PG`, or the database's `ProtocolType` is
//!   `"J1939"` and the DBC defines no `VFrameFormat` (then every 29-bit message), or
//!   stand.toml lists the message under `[j1939] messages`. A 29-bit J1939 message
//!   matches frames by PGN: any priority, any source address (a DBC message with the
//!   frame's exact source address first), and for PDU1 PGNs (PF < 240) any destination.
//!   [`Decoder::source_address`] gives the sender of each frame; [`Decoder::address_claim`]
//!   recognises Address Claimed frames (PGN 60928).
//! - **Old stand.toml files and recordings**: recorders before stand.toml's `[j1939]`
//!   section read markers on every message. A stand.toml without the section now means
//!   markers on the DBC's J1939 messages only (`record`/`import` warn when a role's message
//!   is not one of them: the stand's own modules send markers on 11-bit messages too). A
//!   recording of such a recorder is decoded again as it was recorded:
//!   `hydrobench_store::reader::Recording::decoder` sets [`StandConfig::markers_everywhere`] when its
//!   stand.toml has no `[j1939]` and its decoded channels lack the `j1939_markers` metadata
//!   every decoded channel carries now (`hydrobench_store::sink::J1939_MARKERS_KEY`).
//! - **Text**: UTF-8 or Windows-1252 (Vector's usual encoding), see [`dbc_text`].
//! - **Calibration**: a role with a `[calibration.<role>]` of stand.toml gets its
//!   conversion ([`crate::calibration`]) after the DBC scaling and the unit conversion; the
//!   range check applies to the calibrated value, and a value beyond a calibration table's
//!   margin is flagged out of range. The raw frame is not changed.
//!
//! Flags (a value that is not a measurement is never written as if it were one):
//! - J1939 markers, on unsigned integer signals of J1939 messages only: for 8, 16, 24 or
//!   32 bits a top byte of `0xFE` is [`SampleStatus::Error`], `0xFF` is
//!   [`SampleStatus::NotAvailable`]; 2-bit signals: 2 = error, 3 = not available. Other
//!   sizes (1-bit flags, 4-bit counters), signed and float signals carry no markers.
//! - [`SampleStatus::OutOfRange`] when a role's value is outside its `stand.toml`
//!   range, or any other signal's value outside the DBC `[min|max]` (when min < max).
//!   The value is kept: the JSON channel writes it beside the flag.
//! - [`SampleStatus::UnknownMux`] on a multiplexor whose value selects no layout the DBC
//!   defines (neither a multiplexed signal nor a `VAL_` entry; cantools refuses such a
//!   frame); the value is kept, the signals that do not depend on it are decoded.
//! - A signal that does not fit in a short frame is [`SampleStatus::Error`] with a
//!   NaN value; so is a value that is not finite (a huge DBC factor, a float NaN).

mod extract;
mod j1939;
mod load;
mod mux;
mod text;
mod types;

pub use self::extract::extract;
use self::extract::physical;
use self::j1939::{ANY_SOURCE, key};
pub use self::j1939::{AddressClaim, PGN_ADDRESS_CLAIMED, pgn};
use self::mux::contains;
pub use self::text::{DbcEncoding, dbc_text};
pub use self::types::{
    Decoder, Encoding, MAX_MULTIPLEXORS, MessageInfo, Mux, Sample, SampleStatus, SignalInfo,
};
use crate::frame::{Frame, FrameKind};
use crate::stand::StandConfig;

impl Decoder {
    /// The DBC's messages (indexed by [`Sample::message`]).
    pub fn messages(&self) -> &[MessageInfo] {
        &self.messages
    }

    /// What loading the DBC skipped, one text per signal (message, signal, why): a
    /// multiplexed signal whose multiplexor is not marked `M` or not in the message, which
    /// cantools loads and never decodes. `record` and `import` print them as warnings.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The stand configuration this decoder was built with.
    pub fn stand(&self) -> &StandConfig {
        &self.stand
    }

    /// Index of the message with this id, if the DBC knows it (a 29-bit J1939 message by
    /// its PGN, the DBC message with this source address first).
    pub fn message_index(&self, id: u32, extended: bool) -> Option<u16> {
        if !extended && let Some(&index) = self.by_std_id.get(id as usize) {
            return (index != u16::MAX).then_some(index);
        }
        if let Some(&index) = self.by_key.get(&key(id, extended)) {
            return Some(index);
        }
        if !extended || self.by_pgn.is_empty() {
            return None;
        }
        let pgn = pgn(id);
        self.by_pgn
            .get(&(pgn << 8 | id & 0xFF))
            .or_else(|| self.by_pgn.get(&(ANY_SOURCE | pgn)))
            .copied()
    }

    /// Name of the signal a sample came from.
    pub fn signal_name(&self, sample: &Sample) -> &str {
        self.messages
            .get(usize::from(sample.message))
            .and_then(|m| m.signals.get(usize::from(sample.signal)))
            .map_or("?", |s| s.name.as_str())
    }

    /// Decodes a data or FD frame, calling `f` for every signal present (multiplexed
    /// signals only when their multiplexor selects them). Returns the message index, or
    /// `None` for a remote/error frame or an id the DBC does not know (the caller counts it).
    pub fn decode<F: FnMut(Sample)>(&self, frame: &Frame, f: &mut F) -> Option<u16> {
        if matches!(frame.kind, FrameKind::Remote | FrameKind::Error) {
            return None;
        }
        let index = self.message_index(frame.id, frame.extended)?;
        let msg = &self.messages[usize::from(index)];
        let len = frame.len.min(64);
        if msg.mux_order.is_empty() {
            // no multiplexor: every signal is present (the stand's messages but one)
            for (i, s) in msg.signals.iter().enumerate() {
                f(sample(frame, len, index, msg.markers, i, s));
            }
            return Some(index);
        }
        // the raw value of each decoded multiplexor, by slot (None: not decoded)
        let mut switch = [None::<u64>; MAX_MULTIPLEXORS];
        let selected = |s: &SignalInfo, switch: &[Option<u64>; MAX_MULTIPLEXORS]| match s.mux_parent
        {
            None => true,
            Some(p) => switch[usize::from(msg.signals[usize::from(p)].slot)]
                .is_some_and(|v| contains(&s.mux_values, v)),
        };
        for &i in &msg.mux_order {
            let s = &msg.signals[usize::from(i)];
            if selected(s, &switch) {
                switch[usize::from(s.slot)] =
                    extract(&frame.data, len, s.start_bit, s.size, s.big_endian);
            }
        }
        for (i, s) in msg.signals.iter().enumerate() {
            if selected(s, &switch) {
                f(sample(frame, len, index, msg.markers, i, s));
            }
        }
        Some(index)
    }

    /// [`Decoder::decode`] of only the signals that feed a stand role (the analysis' trace
    /// columns): the other signals of a message are not extracted, scaled or checked.
    /// Calls `f` for the same samples `decode` gives that have a role, in the same order.
    pub fn decode_roles<F: FnMut(Sample)>(&self, frame: &Frame, f: &mut F) -> Option<u16> {
        if matches!(frame.kind, FrameKind::Remote | FrameKind::Error) {
            return None;
        }
        let index = self.message_index(frame.id, frame.extended)?;
        let msg = &self.messages[usize::from(index)];
        if !msg.mux_order.is_empty() {
            return self.decode(frame, &mut |s| {
                if s.role.is_some() {
                    f(s);
                }
            });
        }
        let len = frame.len.min(64);
        for (i, s) in msg.signals.iter().enumerate() {
            if s.role.is_some() {
                f(sample(frame, len, index, msg.markers, i, s));
            }
        }
        Some(index)
    }
}

/// The sample of signal `i` (`s`) of message `index` in `frame`.
#[inline(always)]
fn sample(frame: &Frame, len: u8, index: u16, j1939: bool, i: usize, s: &SignalInfo) -> Sample {
    match extract(&frame.data, len, s.start_bit, s.size, s.big_endian) {
        Some(raw) => {
            let mut value = physical(s, raw);
            let mut calibrated = true;
            if let Some(c) = &s.conversion {
                (value, calibrated) = c.apply(value);
            }
            let mut status = status(s, j1939, raw, value);
            if !calibrated && status == SampleStatus::Valid {
                // beyond the calibration table's margin: never calibrated there
                status = SampleStatus::OutOfRange;
            }
            if !s.defined.is_empty() && status != SampleStatus::Error && !contains(&s.defined, raw)
            {
                status = SampleStatus::UnknownMux;
            }
            Sample {
                t_ns: frame.t_ns,
                message: index,
                signal: i as u16,
                role: s.role,
                value,
                raw,
                status,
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
    }
}

fn status(s: &SignalInfo, j1939: bool, raw: u64, value: f64) -> SampleStatus {
    if !value.is_finite() {
        // a DBC factor such as 1e300 overflows, a float is NaN: no measurement (and no
        // valid JSON number)
        return SampleStatus::Error;
    }
    if j1939 && s.encoding == Encoding::Integer && !s.signed {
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
