//! What a recording read back is: its frames, events, channels, attachments and
//! metadata ([`Recording`]), and the items a walk of its records hands out.

use std::collections::BTreeMap;

use hydrobench_can::frame::Frame;

use super::damage::{Damage, Unsupported};

/// An attachment (the recording's `stand.dbc` and `stand.toml`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Attachment {
    /// File name.
    pub name: String,
    /// Media type.
    pub media_type: String,
    /// Content.
    pub data: Vec<u8>,
}

/// What happened besides frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// The kernel dropped `dropped` frames (`total` so far on that socket).
    Drop {
        /// Frames dropped since the previous report.
        dropped: u32,
        /// Total on this socket.
        total: u32,
    },
}

/// An event of the `/events` channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Event {
    /// Time \[ns\].
    pub t_ns: u64,
    /// Interface index.
    pub iface: u16,
    /// What happened.
    pub kind: EventKind,
}

/// One channel of the file and how many messages it had.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSummary {
    /// Channel id.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding.
    pub message_encoding: String,
    /// Schema name ("" without schema).
    pub schema_name: String,
    /// Messages read (0 until the whole file is read: see [`super::read_recording_with`]).
    pub messages: u64,
    /// The channel record's metadata.
    pub metadata: BTreeMap<String, String>,
}

/// A recording read back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    /// Interface names; [`Frame::iface`] indexes this.
    pub interfaces: Vec<String>,
    /// Raw frames in log-time order (ties in file order).
    pub frames: Vec<Frame>,
    /// Kernel drop reports in log-time order.
    pub events: Vec<Event>,
    /// Metadata records by name (`run`, `acquisition`).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Attachments in file order.
    pub attachments: Vec<Attachment>,
    /// Every channel with its message count, by id (in file order while the file is read).
    pub channels: Vec<ChannelSummary>,
    /// Messages read (all channels).
    pub message_count: u64,
    /// `None` for an intact file, else what was cut or corrupt.
    pub damage: Option<Damage>,
    /// Chunks not read because this reader does not know their compression (`None` when
    /// every chunk's compression is none, zstd or lz4): not damage, but their messages are
    /// not in [`Recording::message_count`].
    pub unsupported: Option<Unsupported>,
}

/// One record of the data section, as [`scan`] hands it out.
pub(crate) enum Item<'a> {
    Schema {
        id: u16,
        name: &'a str,
        encoding: &'a str,
        data: &'a [u8],
    },
    Channel(&'a mcap::records::Channel),
    Message {
        header: mcap::records::MessageHeader,
        data: &'a [u8],
    },
    Attachment {
        log_time: u64,
        create_time: u64,
        name: &'a str,
        media_type: &'a str,
        data: &'a [u8],
    },
    Metadata(&'a mcap::records::Metadata),
}

/// Pieces of this size hold the file being read by [`Recording::open_with`].
pub(super) const PIECE_BYTES: usize = 8 << 20;
