//! Sinks: where a source's events go. [`Sink`] is what every sink implements; the
//! pipeline ([`crate::pipeline::pump`]) connects a source to one, and neither knows the
//! other. The sinks: [`McapSink`] (a recording on any `Write + Seek`), [`FileSink`] (on
//! files, with [`Rotation`]), [`CandumpSink`] (a `candump -l` log) and
//! `hydrobench_acquire::source::socketcan::SocketCanSender` (onto a bus).
//!
//! Layout of a recording (all times are frame timestamps, ns since the Unix epoch):
//!
//! | topic              | encoding                 | content                                   |
//! |--------------------|--------------------------|-------------------------------------------|
//! | `/can/<iface>`     | `hydrobench-can-frame`   | one raw frame per message, layout below   |
//! | `/decoded/<Msg>`   | `json` + `jsonschema`    | one object per frame: `{"Sig": value|null, "invalid": {"Sig": "error"}}` |
//! | `/events`          | `json` + `jsonschema`    | kernel drop reports `{"kind":"drop",...}`, notices, operator marks `{"kind":"mark","text":...}` |
//! | `/cycles`          | `json` + `jsonschema`    | `record`/`sim`: one object per cycle as it ends (`hydrobench_acquire::cycles_live`, through [`FileSink::add_json_channel`]) |
//!
//! Raw frame layout ([`RAW_LAYOUT`], little-endian): `u32 id` (11/29 bits, no flags),
//! `u8 flags` (bit 0 extended, 1 remote, 2 FD, 3 BRS, 4 ESI, 5 error frame, 6 FDF),
//! `u8 len`, `u8 raw_dlc`, `u8 reserved`, then the payload (`len` bytes; none for
//! remote frames). Channel metadata `iface` and `iface_index` name the interface; a
//! decoded channel's (`can_id`, `j1939_markers`, `unit.<Sig>`, …) describe its message.
//!
//! Metadata records: `run` (operator, stand, accumulator, load_kg, t_oil_c, notes, the
//! transducers' `calibration.*` and any `--meta` keys) first, `tare` when a tare's window
//! closes ([`FileSink::set_tare`]), `acquisition` (counters, see [`Counters::to_metadata`])
//! last. Attachments `stand.dbc` and `stand.toml`. Chunks are zstd-compressed and
//! closed and flushed at least every `flush_ns` of frame time or wall time.
//!
//! One module per part: `wire` (the layout above), `counters`, `json` (the decoded
//! messages' text), `rotate` ([`FileSink`]), `candump` ([`CandumpSink`]) and
//! `mcap_writer` (the chunk writer under [`McapSink`]).

mod candump;
mod counters;
mod json;
mod mcap;
mod mcap_writer;
pub mod output;
mod rotate;
mod wire;

pub use self::candump::CandumpSink;
pub use self::counters::Counters;
pub use self::mcap::{ChannelInfo, McapSink, Sink, SinkOptions, Tap};
pub use self::rotate::{Counting, FileSink, Rotation, SyncFile};
pub use self::wire::{
    DECODED_TOPIC_PREFIX, EVENTS_TOPIC, J1939_MARKERS_KEY, RAW_ENCODING, RAW_LAYOUT,
    RAW_SCHEMA_NAME, RAW_TOPIC_PREFIX, decode_raw, encode_raw,
};
