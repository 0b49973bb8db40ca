//! Reading recordings back: finished (indexed) files and unfinished ones alike.
//!
//! The data section is scanned record by record, so a file whose writer died (no
//! summary, a chunk cut in half) still yields every message of every closed chunk;
//! [`Recording::damage`] then says what was cut and where. A finished file's
//! summary is cross-checked against what the scan found.
//!
//! One module per step: `validate` checks what the `mcap` crate would trust (length
//! fields, the summary section), `decompress` unpacks chunks (on a thread ahead of the
//! walk for large files), `walk` walks the records of a file in memory or in pieces, and
//! `assemble` builds the [`Recording`]; [`Damage`] is what can be wrong with it.

use std::path::Path;

use crate::{Error, Result};
use hydrobench_can::decode::Decoder;
use hydrobench_can::frame::Frame;
use hydrobench_can::stand::StandConfig;

mod assemble;
mod damage;
mod decompress;
mod pieces;
mod types;
mod validate;
mod walk;

pub use self::damage::{ChunkFault, ContentDamage, Damage, StructureDamage, Unsupported};
pub(crate) use self::types::Item;
use self::types::PIECE_BYTES;
pub use self::types::{Attachment, ChannelSummary, Event, EventKind, Recording};
pub(crate) use self::walk::scan;

impl Recording {
    /// Reads a recording from a file (see [`read_recording`]). Its errors name the file.
    pub fn open(path: impl AsRef<Path>) -> Result<Recording> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| Error::reading(path, e))?;
        read_recording(&bytes).map_err(|e| with_path(e, path))
    }

    /// Reads a recording from a file, handing its frames to `on_frame` instead of keeping
    /// them (see [`read_recording_with`]). The file is read in pieces, never whole. Its
    /// errors name the file.
    pub fn open_with(
        path: impl AsRef<Path>,
        on_frame: &mut dyn FnMut(&Recording, &Frame),
    ) -> Result<Recording> {
        let path = path.as_ref();
        let ahead = std::fs::metadata(path)
            .map_err(|e| Error::reading(path, e))?
            .len()
            >= decompress::UNPACK_AHEAD_FROM_BYTES as u64;
        assemble::read_file_in_pieces(path, PIECE_BYTES, ahead, on_frame)
            .map_err(|e| with_path(e, path))
    }

    /// The attachment called `name`.
    pub fn attachment(&self, name: &str) -> Option<&Attachment> {
        self.attachments.iter().find(|a| a.name == name)
    }

    /// Whether the recording comes from a recorder that read J1939 markers on every message
    /// (before stand.toml's `[j1939]` section): it has decoded channels and none of them
    /// says which rule it followed ([`crate::sink::J1939_MARKERS_KEY`]).
    pub fn recorded_with_markers_everywhere(&self) -> bool {
        let mut decoded = self
            .channels
            .iter()
            .filter(|c| c.topic.starts_with(crate::sink::DECODED_TOPIC_PREFIX))
            .peekable();
        decoded.peek().is_some()
            && decoded.all(|c| !c.metadata.contains_key(crate::sink::J1939_MARKERS_KEY))
    }

    /// A decoder built from the recording's own `stand.dbc` and `stand.toml`, reading the
    /// frames as the recorder did: a recording of a recorder from before stand.toml's
    /// `[j1939]` section whose stand.toml has none is decoded with J1939 markers on every
    /// message, the rule it was recorded with ([`StandConfig::markers_everywhere`]; its
    /// sensors' 0xFE../0xFF.. stay `error`/`not_available`, not `out_of_range`).
    pub fn decoder(&self) -> Result<Decoder> {
        let text = |name: &str| -> Result<&str> {
            let a = self
                .attachment(name)
                .ok_or_else(|| Error::Recording(format!("no attachment named {name}")))?;
            std::str::from_utf8(&a.data)
                .map_err(|e| Error::Recording(format!("attachment {name} is not UTF-8: {e}")))
        };
        let mut stand = StandConfig::from_toml_str(text("stand.toml")?)?;
        stand.markers_everywhere = !stand.j1939_section && self.recorded_with_markers_everywhere();
        Decoder::new(text("stand.dbc")?, &stand)
    }
}

/// Names the file in an error of reading it, once: I/O errors already say `reading PATH`.
fn with_path(e: Error, path: &Path) -> Error {
    match e {
        Error::Recording(m) => Error::Recording(format!("{}: {m}", path.display())),
        e => e,
    }
}

/// Reads a recording written by this crate from memory.
pub fn read_recording(bytes: &[u8]) -> Result<Recording> {
    let mut frames = Vec::new();
    let mut rec = read_recording_with(bytes, &mut |_, frame| frames.push(*frame))?;
    frames.sort_by_key(|f| f.t_ns);
    rec.frames = frames;
    Ok(rec)
}

/// Reads a recording like [`read_recording`], but hands every raw frame to `on_frame`, in
/// file order, instead of keeping it: the returned [`Recording::frames`] is empty. With each
/// frame comes the recording as read so far (the attachments and metadata before that
/// frame; the recorder writes them first). One pass over a long recording without holding
/// its frames (88 bytes each, 700 MB for an hour of the stand) in memory.
pub fn read_recording_with(
    bytes: &[u8],
    on_frame: &mut dyn FnMut(&Recording, &Frame),
) -> Result<Recording> {
    assemble::read(
        bytes,
        bytes.len() >= decompress::UNPACK_AHEAD_FROM_BYTES,
        on_frame,
    )
}

#[cfg(test)]
mod tests;
