//! [`Damage`]: what is wrong with a recording, as a value. Its text is what `info` prints
//! after `DAMAGED:` and what `recover` writes into its `recovery` metadata record.

use std::fmt;

use mcap::records::op;

/// What is wrong with a recording: where its structure breaks off, the first message that
/// could not be used, or both (shown as `structure; content`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Damage {
    /// Where the file's structure is cut or corrupt: reading stopped there.
    pub structure: Option<StructureDamage>,
    /// The first channel or message whose content could not be used: reading went on.
    pub content: Option<ContentDamage>,
}

impl Damage {
    /// The damage of `structure` and `content`; `None` when both are `None` (intact).
    pub fn of(
        structure: Option<StructureDamage>,
        content: Option<ContentDamage>,
    ) -> Option<Damage> {
        (structure.is_some() || content.is_some()).then_some(Damage { structure, content })
    }

    /// Why a chunk could not be unpacked (corrupt), when that is the damage: a file that holds
    /// data no message of which could be read makes `info`, `export` and `recover` fail.
    pub fn chunk_fault(&self) -> Option<&ChunkFault> {
        match &self.structure {
            Some(StructureDamage::BadChunk { fault, .. }) => Some(fault),
            _ => None,
        }
    }
}

impl fmt::Display for Damage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.structure, &self.content) {
            (Some(s), Some(c)) => write!(f, "{s}; {c}"),
            (Some(s), None) => write!(f, "{s}"),
            (None, Some(c)) => write!(f, "{c}"),
            (None, None) => f.write_str("none"),
        }
    }
}

/// Where a file's structure breaks off. Byte offsets count from the file's start, except
/// inside [`StructureDamage::InChunk`], where they count from the chunk's first record.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum StructureDamage {
    /// The file ends inside the 8-byte magic.
    CutInMagic {
        /// File length \[bytes\].
        file_len: u64,
    },
    /// The data ends inside the 9-byte header (opcode, length) of a record.
    CutInRecordHeader {
        /// Where the data ends.
        end: u64,
        /// Where the record starts.
        at: u64,
    },
    /// A record claims more bytes than there are.
    CutRecord {
        /// The record's opcode.
        opcode: u8,
        /// Where the record starts.
        at: u64,
        /// Its length field.
        needs: u64,
        /// Bytes left after its header.
        available: u64,
        /// The record is one of a chunk's.
        in_chunk: bool,
        /// Chunks read completely before it.
        chunks_read: u64,
    },
    /// A message record too short for the message header.
    ShortMessage {
        /// Where the record starts.
        at: u64,
        /// Its length.
        len: u64,
    },
    /// A message index record whose entries exceed it.
    MessageIndexOverrun {
        /// Where the record starts.
        at: u64,
        /// Its length.
        len: u64,
    },
    /// A length field inside a record exceeds the record (a hostile file).
    FieldOverrun {
        /// The record's opcode.
        opcode: u8,
        /// Where the record starts.
        at: u64,
        /// The record's length.
        len: u64,
    },
    /// The MCAP crate cannot parse a record.
    Unparsable {
        /// The record's opcode.
        opcode: u8,
        /// Where the record starts.
        at: u64,
        /// The crate's message.
        reason: String,
    },
    /// A record inside a chunk is damaged.
    InChunk {
        /// Where the chunk record starts.
        chunk_at: u64,
        /// What is wrong inside it.
        inner: Box<StructureDamage>,
    },
    /// A chunk cannot be unpacked.
    BadChunk {
        /// Where the chunk record starts.
        at: u64,
        /// Why.
        fault: ChunkFault,
    },
    /// No data end record: the writer did not finish the file.
    Unfinished {
        /// File length \[bytes\].
        file_len: u64,
    },
    /// The summary section after the data end record is cut.
    SummaryCut,
    /// The summary's message count differs from the data section's.
    CountMismatch {
        /// Messages the summary counts.
        summary: u64,
        /// Messages in the data section.
        data: u64,
    },
}

impl fmt::Display for StructureDamage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StructureDamage::CutInMagic { file_len } => {
                write!(f, "file ends at byte {file_len} inside the MCAP magic")
            }
            StructureDamage::CutInRecordHeader { end, at } => {
                write!(
                    f,
                    "file ends at byte {end} inside a record header at byte {at}"
                )
            }
            StructureDamage::CutRecord {
                opcode,
                at,
                needs,
                available,
                in_chunk,
                chunks_read,
            } => write!(
                f,
                "{} record{} at byte {at} needs {needs} bytes but the file ends after {available} ({chunks_read} closed chunks read)",
                op_name(*opcode),
                if *in_chunk { " inside a chunk" } else { "" }
            ),
            StructureDamage::ShortMessage { at, len } => write!(
                f,
                "message record at byte {at} is corrupt: {len} bytes, shorter than the {}-byte message header",
                super::validate::MESSAGE_HEADER_LEN
            ),
            StructureDamage::MessageIndexOverrun { at, len } => write!(
                f,
                "message index record at byte {at} is corrupt: its entries exceed its {len} bytes"
            ),
            StructureDamage::FieldOverrun { opcode, at, len } => write!(
                f,
                "{} record at byte {at} is corrupt: a length inside it exceeds its {len} bytes",
                op_name(*opcode)
            ),
            StructureDamage::Unparsable { opcode, at, reason } => write!(
                f,
                "{} record at byte {at} is corrupt: {reason}",
                op_name(*opcode)
            ),
            StructureDamage::InChunk { chunk_at, inner } => {
                write!(f, "chunk at byte {chunk_at}: {inner}")
            }
            StructureDamage::BadChunk { at, fault } => {
                write!(f, "chunk at byte {at} is corrupt: {fault}")
            }
            StructureDamage::Unfinished { file_len } => write!(
                f,
                "file ends at byte {file_len} without a data end record: the recording was not finished"
            ),
            StructureDamage::SummaryCut => f.write_str(
                "the summary section after the data end record is cut (no closing magic)",
            ),
            StructureDamage::CountMismatch { summary, data } => write!(
                f,
                "the summary counts {summary} messages, the data section has {data}"
            ),
        }
    }
}

/// Chunks skipped because their compression is one this reader does not know: not damage
/// (the file may be intact, another reader may read them), but their messages are not read.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Unsupported {
    /// The compressions met, each once, in file order.
    pub compressions: Vec<String>,
    /// Chunks not read.
    pub chunks: u64,
    /// Messages in them: the entries of the message index records after them, or what the
    /// summary counts beyond the messages read when that is more (the specification lets a
    /// writer leave out message indexes).
    pub messages: u64,
}

impl Unsupported {
    /// Counts a skipped chunk of `compression`.
    pub(super) fn add(&mut self, compression: &str) {
        self.chunks += 1;
        if !self.compressions.iter().any(|c| c == compression) {
            self.compressions.push(compression.to_owned());
        }
    }
}

impl fmt::Display for Unsupported {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<String> = self
            .compressions
            .iter()
            .map(|c| format!("\"{c}\""))
            .collect();
        write!(
            f,
            "{} chunks ({} messages) not read: compression {} is not supported by this reader (none, zstd and lz4 are); not damage",
            self.chunks,
            self.messages,
            names.join(", ")
        )
    }
}

/// Why a chunk cannot be unpacked.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum ChunkFault {
    /// A compression other than none, zstd and lz4: the walk skips the chunk and counts it
    /// in [`Unsupported`]; it is never a [`StructureDamage::BadChunk`].
    Compression(String),
    /// zstd refused the data (its message).
    Decompress(String),
    /// The data decompresses to another size than the header says.
    Size {
        /// Bytes the data holds.
        got: u64,
        /// Bytes the chunk header says.
        header: u64,
    },
    /// The records do not match the chunk's CRC.
    Crc,
}

impl fmt::Display for ChunkFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ChunkFault::Compression(c) => write!(
                f,
                "compression \"{c}\" is not supported by this reader (none, zstd and lz4 are); the chunk is not read, not damaged"
            ),
            ChunkFault::Decompress(e) => f.write_str(e),
            ChunkFault::Size { got, header } => {
                write!(f, "decompresses to {got} bytes, the header says {header}")
            }
            ChunkFault::Crc => f.write_str("CRC mismatch"),
        }
    }
}

/// A channel or message the structure holds but whose content cannot be used.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum ContentDamage {
    /// A raw frame channel without a valid `iface_index`: its messages are not read.
    RawChannelWithoutIface {
        /// The channel's topic.
        topic: String,
    },
    /// A message on a channel that was never defined.
    UnknownChannel {
        /// The message's channel id.
        channel_id: u16,
        /// Its log time \[ns\].
        t_ns: u64,
    },
    /// A message on a raw frame channel that is not a valid raw frame.
    BadRawFrame {
        /// The message's sequence number.
        sequence: u32,
        /// The channel's topic.
        topic: String,
        /// The message's size \[bytes\].
        bytes: usize,
    },
}

impl fmt::Display for ContentDamage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ContentDamage::RawChannelWithoutIface { topic } => write!(
                f,
                "raw channel {topic} has no valid iface_index metadata: its messages are not read"
            ),
            ContentDamage::UnknownChannel { channel_id, t_ns } => {
                write!(f, "message on unknown channel {channel_id} at {t_ns} ns")
            }
            ContentDamage::BadRawFrame {
                sequence,
                topic,
                bytes,
            } => write!(
                f,
                "message {sequence} on {topic} is not a valid raw frame ({bytes} bytes)"
            ),
        }
    }
}

/// The name of a record kind (MCAP specification, "Records").
fn op_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        _ => "unknown",
    }
}
