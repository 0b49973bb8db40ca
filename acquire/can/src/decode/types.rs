//! The decoder's types: samples and their flags, the signals and messages of a DBC as
//! extraction plans, and the [`Decoder`] itself (its methods are in the sibling files).

use std::collections::HashMap;

use crate::stand::{Role, StandConfig};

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
    /// DBC signal name: its `SystemSignalLongSymbol` when it has one (as cantools and
    /// Vector's tools name it), else the `SG_` name.
    pub name: String,
    /// The `SG_` name as written (at most 32 characters in Vector's files; `VAL_`,
    /// `SIG_VALTYPE_` and `SG_MUL_VAL_` refer to it); equal to `name` without a long name.
    pub short_name: String,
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
    pub(super) defined: Vec<(u64, u64)>,
    /// For a multiplexor: its slot in the per-frame table of switch values.
    pub(super) slot: u8,
}

/// One DBC message.
#[derive(Debug, Clone, PartialEq)]
pub struct MessageInfo {
    /// DBC message name: its `SystemMessageLongSymbol` when it has one, else the `BO_` name.
    pub name: String,
    /// The `BO_` name as written; equal to `name` without a long name.
    pub short_name: String,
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
    pub(super) mux_order: Vec<u16>,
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

/// The most multiplexors one message may have (the per-frame switch table lives on the
/// stack).
pub const MAX_MULTIPLEXORS: usize = 16;

/// Decodes frames of the stand's DBC into [`Sample`]s.
#[derive(Debug, Clone)]
pub struct Decoder {
    pub(super) messages: Vec<MessageInfo>,
    pub(super) by_key: HashMap<u32, u16>,
    /// `by_key` for the 2048 standard ids, `u16::MAX` where the DBC has none (a table
    /// lookup instead of a hash for every frame).
    pub(super) by_std_id: Vec<u16>,
    /// 29-bit J1939 messages: `pgn << 8 | source address`, and `ANY_SOURCE | pgn`.
    pub(super) by_pgn: HashMap<u32, u16>,
    pub(super) stand: StandConfig,
    pub(super) warnings: Vec<String>,
}
