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
//!   its raw value is one of the signal's values.
//! - **Long names**: `SystemMessageLongSymbol` and `SystemSignalLongSymbol` replace the
//!   32-character names (stand.toml names the long ones).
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
//!   [`crate::reader::Recording::decoder`] sets [`StandConfig::markers_everywhere`] when its
//!   stand.toml has no `[j1939]` and its decoded channels lack the `j1939_markers` metadata
//!   every decoded channel carries now ([`crate::sink::J1939_MARKERS_KEY`]).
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

use std::collections::HashMap;

use can_dbc::{
    AttributeDefinition, AttributeValue, AttributeValueType, ByteOrder, Dbc, MessageId,
    MultiplexIndicator, NumericValue, SignalExtendedValueType, ValueDescription, ValueType,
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
    /// Outside the sensor's valid range (the value is kept).
    OutOfRange,
    /// A multiplexor value the DBC defines no layout for (the value is kept).
    UnknownMux,
}

impl SampleStatus {
    /// Every status, in the order of the sink's counters.
    pub const ALL: [SampleStatus; 5] = [
        SampleStatus::Valid,
        SampleStatus::Error,
        SampleStatus::NotAvailable,
        SampleStatus::OutOfRange,
        SampleStatus::UnknownMux,
    ];

    /// Lower-case name used in JSON and counters (`valid`, `error`, `not_available`,
    /// `out_of_range`, `unknown_mux`).
    pub fn as_str(&self) -> &'static str {
        match self {
            SampleStatus::Valid => "valid",
            SampleStatus::Error => "error",
            SampleStatus::NotAvailable => "not_available",
            SampleStatus::OutOfRange => "out_of_range",
            SampleStatus::UnknownMux => "unknown_mux",
        }
    }

    /// Whether the value is still written (out of range, unknown mux): a reading outside
    /// its declared range is shown, the flag says it is not to be used.
    pub fn keeps_value(&self) -> bool {
        matches!(self, SampleStatus::OutOfRange | SampleStatus::UnknownMux)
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

/// How a signal is placed in the multiplexed layout of its message (the DBC's marker).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mux {
    /// Always present.
    Plain,
    /// A multiplexer switch (`M`, or `m<k>M` in cascaded multiplexing).
    Multiplexor,
    /// Present when its multiplexor has this value (the lowest of
    /// [`SignalInfo::mux_values`]).
    Multiplexed(u64),
}

/// How a signal's raw bits are read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// An integer (two's complement when [`SignalInfo::signed`]).
    Integer,
    /// IEEE 754 single precision (32 bits).
    Float32,
    /// IEEE 754 double precision (64 bits).
    Float64,
}

/// One signal's extraction plan.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalInfo {
    /// DBC signal name (its `SystemSignalLongSymbol` when it has one).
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
    /// Two's complement signed (the DBC's `-`; for integers only).
    pub signed: bool,
    /// Integer or IEEE float.
    pub encoding: Encoding,
    /// DBC factor.
    pub factor: f64,
    /// DBC offset.
    pub offset: f64,
    /// Multiplexing marker.
    pub mux: Mux,
    /// The multiplexor this signal depends on (index into the message's signals).
    pub mux_parent: Option<u16>,
    /// Inclusive raw ranges of the parent's value that select this signal.
    pub mux_values: Vec<(u64, u64)>,
    /// Multiplier from the DBC unit to the column unit (1 for non-role signals).
    pub to_column: f64,
    /// The role's calibration (`[calibration.<role>]` of stand.toml), applied after the
    /// DBC scaling and `to_column`, before the range check.
    pub conversion: Option<crate::calibration::Conversion>,
    /// Valid range in the unit of `value`, if any.
    pub valid: Option<(f64, f64)>,
    /// For a multiplexor: the raw ranges that select a layout (its signals' values and
    /// its `VAL_` entries); empty for other signals and for a multiplexor nothing depends on.
    defined: Vec<(u64, u64)>,
    /// For a multiplexor: its slot in the per-frame table of switch values.
    slot: u8,
}

/// One DBC message.
#[derive(Debug, Clone, PartialEq)]
pub struct MessageInfo {
    /// DBC message name (its `SystemMessageLongSymbol` when it has one).
    pub name: String,
    /// CAN id without flags (for J1939: as the DBC writes it, priority and address included).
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
    /// J1939 conventions apply (markers; PGN matching for 29-bit ids).
    pub j1939: bool,
    /// J1939 markers are read on its signals: a J1939 message, or any message under
    /// [`StandConfig::markers_everywhere`].
    pub markers: bool,
    /// The multiplexors, parents before the signals they select.
    mux_order: Vec<u16>,
}

impl MessageInfo {
    /// Index into [`MessageInfo::signals`] of the first top-level multiplexer switch, if
    /// the message has one.
    pub fn multiplexor(&self) -> Option<usize> {
        self.mux_order
            .iter()
            .map(|&i| usize::from(i))
            .find(|&i| self.signals[i].mux_parent.is_none())
    }
}

/// An Address Claimed frame (J1939-81, PGN 60928): who claims which address.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AddressClaim {
    /// The claimed source address (254 = cannot claim).
    pub source_address: u8,
    /// The 64-bit NAME (payload bytes 0..8, little-endian).
    pub name: u64,
}

/// The most multiplexors one message may have (the per-frame switch table lives on the
/// stack).
pub const MAX_MULTIPLEXORS: usize = 16;

/// PGN of J1939-81 Address Claimed.
pub const PGN_ADDRESS_CLAIMED: u32 = 0xEE00;

/// Decodes frames of the stand's DBC into [`Sample`]s.
#[derive(Debug, Clone)]
pub struct Decoder {
    messages: Vec<MessageInfo>,
    by_key: HashMap<u32, u16>,
    /// `by_key` for the 2048 standard ids, `u16::MAX` where the DBC has none (a table
    /// lookup instead of a hash for every frame).
    by_std_id: Vec<u16>,
    /// 29-bit J1939 messages: `pgn << 8 | source address`, and `ANY_SOURCE | pgn`.
    by_pgn: HashMap<u32, u16>,
    stand: StandConfig,
}

const ANY_SOURCE: u32 = 1 << 30;

fn key(id: u32, extended: bool) -> u32 {
    id | u32::from(extended) << 31
}

/// The PGN of a 29-bit id: priority and source address dropped, and for PDU1 (PF < 240)
/// the destination address too.
pub fn pgn(id: u32) -> u32 {
    let pgn = id >> 8 & 0x3_FFFF;
    if pgn >> 8 & 0xFF < 240 {
        pgn & !0xFF
    } else {
        pgn
    }
}

fn numeric(v: &NumericValue) -> f64 {
    match *v {
        NumericValue::Uint(u) => u as f64,
        NumericValue::Int(i) => i as f64,
        NumericValue::Double(d) => d,
    }
}

/// How the bytes of a DBC file are read as text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DbcEncoding {
    /// UTF-8 when the bytes are valid UTF-8, else Windows-1252.
    #[default]
    Auto,
    /// UTF-8 (a byte order mark is skipped).
    Utf8,
    /// Windows-1252 (Vector CANdb++'s encoding).
    Cp1252,
}

impl std::str::FromStr for DbcEncoding {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(DbcEncoding::Auto),
            "utf-8" | "utf8" => Ok(DbcEncoding::Utf8),
            "cp1252" | "windows-1252" => Ok(DbcEncoding::Cp1252),
            _ => Err(format!(
                "unknown DBC encoding \"{s}\" (expected auto, utf-8 or cp1252)"
            )),
        }
    }
}

/// Windows-1252's characters for bytes 0x80..=0x9F (`None`: undefined); the other bytes
/// are their Latin-1 code points.
const CP1252_HIGH: [Option<char>; 32] = [
    Some('€'),
    None,
    Some('‚'),
    Some('ƒ'),
    Some('„'),
    Some('…'),
    Some('†'),
    Some('‡'),
    Some('ˆ'),
    Some('‰'),
    Some('Š'),
    Some('‹'),
    Some('Œ'),
    None,
    Some('Ž'),
    None,
    None,
    Some('‘'),
    Some('’'),
    Some('“'),
    Some('”'),
    Some('•'),
    Some('–'),
    Some('—'),
    Some('˜'),
    Some('™'),
    Some('š'),
    Some('›'),
    Some('œ'),
    None,
    Some('ž'),
    Some('Ÿ'),
];

/// The text of a DBC file: UTF-8, or Windows-1252 (detected when the bytes are not valid
/// UTF-8, or chosen). An invalid byte (one Windows-1252 leaves undefined, a NUL) is an
/// error naming its line.
pub fn dbc_text(bytes: &[u8], encoding: DbcEncoding) -> Result<String> {
    let line_of = |at: usize| bytes[..at].iter().filter(|b| **b == b'\n').count() + 1;
    if let Some(at) = bytes.iter().position(|b| *b == 0) {
        return Err(Error::Dbc(format!(
            "line {}: byte 0x00 (NUL): not a text file",
            line_of(at)
        )));
    }
    let utf8 = || {
        let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        std::str::from_utf8(bytes).map(str::to_owned)
    };
    match encoding {
        DbcEncoding::Utf8 => utf8().map_err(|e| {
            Error::Dbc(format!(
                "line {}: byte 0x{:02X} is not UTF-8 (try --dbc-encoding cp1252)",
                line_of(e.valid_up_to()),
                bytes[e.valid_up_to()]
            ))
        }),
        DbcEncoding::Auto if let Ok(text) = utf8() => Ok(text),
        DbcEncoding::Auto | DbcEncoding::Cp1252 => {
            let mut text = String::with_capacity(bytes.len() + bytes.len() / 8);
            for (at, &b) in bytes.iter().enumerate() {
                let c = match b {
                    0x80..=0x9F => CP1252_HIGH[usize::from(b - 0x80)].ok_or_else(|| {
                        Error::Dbc(format!(
                            "line {}: byte 0x{b:02X} is neither UTF-8 nor Windows-1252",
                            line_of(at)
                        ))
                    })?,
                    _ => char::from(b),
                };
                text.push(c);
            }
            Ok(text)
        }
    }
}

/// `BO_` lines as written: (1-based line, id as written, name). can-dbc stores a
/// standard id in 16 bits and masks an extended one, so the ids are checked here.
fn message_lines(text: &str) -> Vec<(usize, &str, &str)> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() != Some("BO_") {
            continue;
        }
        let (Some(id), Some(name)) = (words.next(), words.next()) else {
            continue;
        };
        out.push((n + 1, id, name.trim_end_matches(':')));
    }
    out
}

const INDEPENDENT_SIGNALS: &str = "VECTOR__INDEPENDENT_SIG_MSG";

fn check_ids(text: &str) -> Result<()> {
    for (line, id, name) in message_lines(text) {
        let Ok(raw) = id.parse::<u64>() else {
            continue; // the parser reports it
        };
        if name == INDEPENDENT_SIGNALS {
            continue;
        }
        if raw > u64::from(u32::MAX) {
            return Err(Error::Dbc(format!(
                "line {line}: BO_ {id} {name}: id above 32 bits"
            )));
        }
        if raw & 1 << 31 == 0 && raw > 0x7FF {
            return Err(Error::Dbc(format!(
                "line {line}: BO_ {id} {name}: standard id 0x{raw:X} above 0x7FF; a 29-bit id has bit 31 set (0x{:X} = {})",
                raw | 1 << 31,
                raw | 1 << 31
            )));
        }
        if raw & 1 << 31 != 0 && raw & 0x7FFF_FFFF > 0x1FFF_FFFF {
            return Err(Error::Dbc(format!(
                "line {line}: BO_ {id} {name}: extended id 0x{:X} above 29 bits",
                raw & 0x7FFF_FFFF
            )));
        }
    }
    Ok(())
}

/// The name of a `VFrameFormat`-like enum attribute value (an index or the name itself).
fn enum_value(dbc: &Dbc, attribute: &str, value: &AttributeValue) -> Option<String> {
    let choices = dbc.attribute_definitions.iter().find_map(|d| match d {
        AttributeDefinition::Message(n, AttributeValueType::Enum(c)) if n == attribute => Some(c),
        _ => None,
    });
    match value {
        AttributeValue::String(s) => Some(s.clone()),
        AttributeValue::Uint(i) => choices?.get(usize::try_from(*i).ok()?).cloned(),
        AttributeValue::Int(i) => choices?.get(usize::try_from(*i).ok()?).cloned(),
        AttributeValue::Double(d) => choices?.get(*d as usize).cloned(),
    }
}

fn is_j1939(dbc: &Dbc, id: MessageId) -> bool {
    let defines_frame_format = dbc
        .attribute_definitions
        .iter()
        .any(|d| matches!(d, AttributeDefinition::Message(n, _) if n == "VFrameFormat"));
    if defines_frame_format {
        return dbc
            .resolved_message_attribute(id, "VFrameFormat")
            .and_then(|v| enum_value(dbc, "VFrameFormat", v))
            .is_some_and(|f| f == "J1939PG");
    }
    matches!(id, MessageId::Extended(_))
        && dbc.attribute_values_database.iter().any(|a| {
            a.name == "ProtocolType"
                && matches!(&a.value, AttributeValue::String(s) if s == "J1939")
        })
}

fn string_attribute(value: Option<&AttributeValue>) -> Option<String> {
    match value {
        Some(AttributeValue::String(s)) if !s.is_empty() => Some(s.clone()),
        _ => None,
    }
}

/// Inclusive ranges -> sorted, merged.
fn merged(mut r: Vec<(u64, u64)>) -> Vec<(u64, u64)> {
    r.sort_unstable();
    let mut out: Vec<(u64, u64)> = Vec::with_capacity(r.len());
    for (lo, hi) in r {
        match out.last_mut() {
            Some(last) if lo <= last.1.saturating_add(1) => last.1 = last.1.max(hi),
            _ => out.push((lo, hi)),
        }
    }
    out
}

fn contains(ranges: &[(u64, u64)], v: u64) -> bool {
    ranges.iter().any(|&(lo, hi)| lo <= v && v <= hi)
}

/// Inclusive ranges of raw multiplexor values.
type Ranges = Vec<(u64, u64)>;

/// Each signal's multiplexor (index) and the values that select it, as cantools' DBC
/// loader assigns them.
fn multiplexing(dbc: &Dbc, m: &can_dbc::Message) -> Result<Vec<(Option<usize>, Ranges)>> {
    let where_ = |s: &str| {
        format!(
            "signal {}.{s} (id 0x{:X})",
            m.name,
            m.id.raw() & 0x7FFF_FFFF
        )
    };
    let ends_m = |i: &MultiplexIndicator| {
        matches!(
            i,
            MultiplexIndicator::Multiplexor
                | MultiplexIndicator::MultiplexorAndMultiplexedSignal(_)
        )
    };
    let muxes: Vec<usize> = (0..m.signals.len())
        .filter(|&i| ends_m(&m.signals[i].multiplexer_indicator))
        .collect();
    let single = (muxes.len() == 1).then(|| muxes[0]);
    // SG_MUL_VAL_: signal -> (multiplexor name, ranges); a later line for a signal wins
    let mut extended: HashMap<&str, (&str, Ranges)> = HashMap::new();
    for e in dbc
        .extended_multiplex
        .iter()
        .filter(|e| e.message_id == m.id)
    {
        if !m.signals.iter().any(|s| s.name == e.signal_name) {
            return Err(Error::Dbc(format!(
                "SG_MUL_VAL_ {} {} {}: message {} has no signal {}",
                m.id.raw(),
                e.signal_name,
                e.multiplexor_signal_name,
                m.name,
                e.signal_name
            )));
        }
        let ranges: Vec<(u64, u64)> = e
            .mappings
            .iter()
            .map(|r| (r.min_value, r.max_value))
            .collect();
        if let Some((lo, hi)) = ranges.iter().find(|(lo, hi)| lo > hi) {
            return Err(Error::Dbc(format!(
                "SG_MUL_VAL_ {} {}: range {lo}-{hi} is empty",
                m.id.raw(),
                e.signal_name
            )));
        }
        extended.insert(&e.signal_name, (&e.multiplexor_signal_name, ranges));
    }
    let index_of = |name: &str| m.signals.iter().position(|s| s.name == name);
    let mut out = Vec::with_capacity(m.signals.len());
    for (i, s) in m.signals.iter().enumerate() {
        let ext = extended.get(s.name.as_str());
        let ext_for = |mux: &str| {
            ext.filter(|(n, _)| *n == mux)
                .map(|(_, r)| r.clone())
                .unwrap_or_default()
        };
        let plan = match (s.multiplexer_indicator, single) {
            (MultiplexIndicator::Plain, _) => (None, Vec::new()),
            (_, Some(sm)) if sm == i => (None, Vec::new()),
            (indicator, Some(sm)) => {
                let mut ids = ext_for(&m.signals[sm].name);
                if let MultiplexIndicator::MultiplexedSignal(v) = indicator {
                    ids.push((v, v));
                }
                (Some(sm), ids)
            }
            (_, None) => match ext {
                None => (None, Vec::new()),
                Some((mux, ranges)) => {
                    let parent = index_of(mux).ok_or_else(|| {
                        Error::Dbc(format!(
                            "{}: SG_MUL_VAL_ names multiplexor {mux}, which the message does not have",
                            where_(&s.name)
                        ))
                    })?;
                    (Some(parent), ranges.clone())
                }
            },
        };
        if let (Some(p), _) = plan
            && !ends_m(&m.signals[p].multiplexer_indicator)
        {
            return Err(Error::Dbc(format!(
                "{}: its multiplexor {} is not marked M (cantools would never decode it)",
                where_(&s.name),
                m.signals[p].name
            )));
        }
        out.push((plan.0, merged(plan.1)));
    }
    Ok(out)
}

impl Decoder {
    /// Parses `dbc_text` and checks every role of `stand` against it (message and
    /// signal exist, the declared unit matches the DBC's).
    pub fn new(dbc_text: &str, stand: &StandConfig) -> Result<Decoder> {
        check_ids(dbc_text)?;
        let dbc = Dbc::try_from(dbc_text)?;
        let mut messages = Vec::new();
        let mut by_key = HashMap::new();
        let mut by_pgn = HashMap::new();
        for m in dbc
            .messages
            .iter()
            .filter(|m| m.name != INDEPENDENT_SIGNALS)
        {
            let (id, extended) = match m.id {
                MessageId::Standard(id) => (u32::from(id), false),
                MessageId::Extended(id) => (id, true),
            };
            let name = string_attribute(dbc.message_attribute(m.id, "SystemMessageLongSymbol"))
                .unwrap_or_else(|| m.name.clone());
            let len = u8::try_from(m.size)
                .ok()
                .filter(|l| *l <= 64)
                .ok_or_else(|| {
                    Error::Dbc(format!("message {name} (0x{id:X}): length {} > 64", m.size))
                })?;
            let plans = multiplexing(&dbc, m)?;
            let choices = |signal: &str| -> Vec<(u64, u64)> {
                dbc.value_descriptions
                    .iter()
                    .filter_map(|v| match v {
                        ValueDescription::Signal {
                            message_id,
                            name,
                            value_descriptions,
                        } if *message_id == m.id && name == signal => Some(value_descriptions),
                        _ => None,
                    })
                    .flatten()
                    .filter_map(|d| u64::try_from(d.id).ok().map(|v| (v, v)))
                    .collect()
            };
            let mut signals = Vec::with_capacity(m.signals.len());
            for (s, (parent, values)) in m.signals.iter().zip(&plans) {
                let where_ = || format!("signal {name}.{} (id 0x{id:X})", s.name);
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
                let signed = s.value_type == ValueType::Signed;
                let encoding = match dbc.extended_value_type_for_signal(m.id, &s.name) {
                    None | Some(SignalExtendedValueType::SignedOrUnsignedInteger) => {
                        Encoding::Integer
                    }
                    Some(SignalExtendedValueType::IEEEfloat32Bit) if s.size == 32 => {
                        Encoding::Float32
                    }
                    Some(SignalExtendedValueType::IEEEdouble64bit) if s.size == 64 => {
                        Encoding::Float64
                    }
                    Some(t) => {
                        return Err(Error::Dbc(format!(
                            "{}: SIG_VALTYPE_ {t:?} on a {}-bit signal (a float has 32 bits, a double 64)",
                            where_(),
                            s.size
                        )));
                    }
                };
                let is_mux = matches!(
                    s.multiplexer_indicator,
                    MultiplexIndicator::Multiplexor
                        | MultiplexIndicator::MultiplexorAndMultiplexedSignal(_)
                );
                let mux = if is_mux {
                    Mux::Multiplexor
                } else if parent.is_some() {
                    Mux::Multiplexed(values.first().map_or(0, |r| r.0))
                } else {
                    Mux::Plain
                };
                let (lo, hi) = (numeric(&s.min), numeric(&s.max));
                signals.push(SignalInfo {
                    name: string_attribute(dbc.signal_attribute(
                        m.id,
                        &s.name,
                        "SystemSignalLongSymbol",
                    ))
                    .unwrap_or_else(|| s.name.clone()),
                    unit: s.unit.clone(),
                    role: None,
                    start_bit: s.start_bit as u16,
                    size: s.size as u16,
                    big_endian: s.byte_order == ByteOrder::BigEndian,
                    signed,
                    encoding,
                    factor: s.factor,
                    offset: s.offset,
                    mux,
                    mux_parent: parent.map(|p| p as u16),
                    mux_values: values.clone(),
                    to_column: 1.0,
                    conversion: None,
                    valid: (lo < hi).then_some((lo, hi)),
                    defined: if is_mux { choices(&s.name) } else { Vec::new() },
                    slot: 0,
                });
            }
            let mux_order = mux_order(&name, id, &mut signals)?;
            let index = u16::try_from(messages.len())
                .map_err(|_| Error::Dbc("more than 65535 messages".into()))?;
            let j1939 = is_j1939(&dbc, m.id) || stand.j1939.contains(&name);
            let previous = if j1939 && extended {
                let pgn = pgn(id);
                by_pgn.entry(ANY_SOURCE | pgn).or_insert(index);
                by_pgn.insert(pgn << 8 | id & 0xFF, index)
            } else {
                by_key.insert(key(id, extended), index)
            };
            if previous.is_some() {
                return Err(Error::Dbc(format!(
                    "message {name}: id 0x{id:X} defined twice{}",
                    if j1939 && extended {
                        " (as a J1939 PGN and source address)"
                    } else {
                        ""
                    }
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
                        "message {name} (0x{id:X}): GenMsgCycleTime {other:?}, expected a number of ms"
                    )));
                }
            }
            .filter(|ms| *ms > 0);
            messages.push(MessageInfo {
                name,
                id,
                extended,
                len,
                signals,
                cycle_ms,
                j1939,
                markers: j1939 || stand.markers_everywhere,
                mux_order,
            });
        }
        for n in &stand.j1939 {
            if !messages.iter().any(|m| m.name == *n) {
                return Err(Error::Stand(format!(
                    "[j1939] messages: \"{n}\" is not in the DBC"
                )));
            }
        }
        for map in &stand.roles {
            let role_key = map.role.key();
            // A CANopen role's signal sits in whichever TPDO maps it.
            let msg = messages
                .iter_mut()
                .find(|m| {
                    if map.message.is_empty() {
                        m.signals.iter().any(|s| s.name == map.signal)
                    } else {
                        m.name == map.message
                    }
                })
                .ok_or_else(|| {
                    if let Some((node, index, sub)) = map.canopen {
                        return Error::Stand(format!(
                            "[roles.{role_key}] node {node} object 0x{index:04X}:{sub:02X}: no TPDO of the node maps it (the recorder reads the mappings from the nodes on a live bus; without one, as in import, they come from the node's EDS: eds = \"...\" under its [[canopen.nodes]])"
                        ));
                    }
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
            if sig.unit != map.unit
                && let Some((node, index, sub)) = map.canopen
            {
                return Err(Error::Stand(format!(
                    "[roles.{role_key}] unit: stand.toml says \"{}\", node {node} reports \"{}\" for 0x{index:04X}:{sub:02X} (its object 0x6131:{sub:02X})",
                    map.unit, sig.unit
                )));
            }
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
            sig.conversion = stand
                .calibration
                .iter()
                .find(|c| c.role == map.role)
                .map(|c| c.conversion.clone());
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
            by_pgn,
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

    /// The J1939 source address of a frame of message `message` (`None` for messages that
    /// are not 29-bit J1939 messages).
    pub fn source_address(&self, message: u16, frame: &Frame) -> Option<u8> {
        let m = self.messages.get(usize::from(message))?;
        (m.j1939 && frame.extended).then_some((frame.id & 0xFF) as u8)
    }

    /// An Address Claimed frame (PGN 60928, 8 bytes), when the DBC has J1939 messages.
    pub fn address_claim(&self, frame: &Frame) -> Option<AddressClaim> {
        if self.by_pgn.is_empty()
            || !frame.extended
            || frame.kind != FrameKind::Data
            || frame.len < 8
            || pgn(frame.id) != PGN_ADDRESS_CLAIMED
        {
            return None;
        }
        let mut name = [0u8; 8];
        name.copy_from_slice(&frame.data[..8]);
        Some(AddressClaim {
            source_address: (frame.id & 0xFF) as u8,
            name: u64::from_le_bytes(name),
        })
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

/// Gives each multiplexor a slot and the union of its signals' values, and orders the
/// multiplexors parents first.
fn mux_order(name: &str, id: u32, signals: &mut [SignalInfo]) -> Result<Vec<u16>> {
    let muxes: Vec<usize> = (0..signals.len())
        .filter(|&i| signals[i].mux == Mux::Multiplexor)
        .collect();
    if muxes.len() > MAX_MULTIPLEXORS {
        return Err(Error::Dbc(format!(
            "message {name} (0x{id:X}): {} multiplexors, at most {MAX_MULTIPLEXORS} are supported",
            muxes.len()
        )));
    }
    for (slot, &m) in muxes.iter().enumerate() {
        signals[m].slot = slot as u8;
        let mut defined = std::mem::take(&mut signals[m].defined);
        for s in signals.iter().filter(|s| s.mux_parent == Some(m as u16)) {
            defined.extend_from_slice(&s.mux_values);
        }
        signals[m].defined = merged(defined);
    }
    let depth = |mut i: usize| -> Option<usize> {
        let mut d = 0;
        while let Some(p) = signals[i].mux_parent {
            d += 1;
            if d > signals.len() {
                return None;
            }
            i = usize::from(p);
        }
        Some(d)
    };
    let mut order = Vec::with_capacity(muxes.len());
    for &m in &muxes {
        let d = depth(m).ok_or_else(|| {
            Error::Dbc(format!(
                "message {name} (0x{id:X}): multiplexor {} depends on itself (SG_MUL_VAL_ cycle)",
                signals[m].name
            ))
        })?;
        order.push((d, m as u16));
    }
    order.sort_unstable();
    Ok(order.into_iter().map(|(_, m)| m).collect())
}

fn physical(s: &SignalInfo, raw: u64) -> f64 {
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
