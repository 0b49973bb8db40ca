//! `recover`: rewrite a damaged or unfinished recording as a valid indexed MCAP file.
//!
//! Everything the scan of [`crate::reader`] can still read (schemas, channels, every
//! message of every closed chunk, attachments, metadata) is copied with its ids; a
//! `recovery` metadata record says what was cut. Chunks of a compression this reader does
//! not know are not copied; the record counts them (`unsupported_chunks`).

use std::collections::{BTreeMap, BTreeSet};
use std::io::{Seek, Write};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, WriteOptions};

use crate::reader::{Damage, Item, Unsupported, scan};
use crate::{Error, Result};

/// What [`recover`] copied.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecoveryReport {
    /// Messages copied.
    pub messages: u64,
    /// Messages dropped because their channel record was lost.
    pub orphans: u64,
    /// Attachments copied.
    pub attachments: u64,
    /// Metadata records copied.
    pub metadata: u64,
    /// What was damaged in the input (None if it was intact).
    pub damage: Option<Damage>,
    /// Chunks not copied because this reader does not know their compression (None when
    /// there were none).
    pub unsupported: Option<Unsupported>,
}

/// Copies what is readable in `input` into a new indexed MCAP written to `out`.
pub fn recover<W: Write + Seek>(input: &[u8], out: W) -> Result<(RecoveryReport, W)> {
    let mut writer = WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .library(concat!(
            "hydrobench-acquire ",
            env!("CARGO_PKG_VERSION"),
            " recover"
        ))
        .create(out)
        .map_err(Error::mcap)?;
    let mut report = RecoveryReport::default();
    let mut channels = BTreeSet::new();
    let (damage, unsupported) = scan(input, &mut |item| {
        match item {
            Item::Schema {
                id,
                name,
                encoding,
                data,
            } => {
                writer
                    .add_schema_with_id(id, name, encoding, data)
                    .map_err(Error::mcap)?;
            }
            Item::Channel(c) => {
                writer
                    .add_channel_with_id(
                        c.id,
                        c.schema_id,
                        &c.topic,
                        &c.message_encoding,
                        &c.metadata,
                    )
                    .map_err(Error::mcap)?;
                channels.insert(c.id);
            }
            Item::Message { header, data } => {
                if channels.contains(&header.channel_id) {
                    let h = MessageHeader { ..header };
                    writer
                        .write_to_known_channel(&h, data)
                        .map_err(Error::mcap)?;
                    report.messages += 1;
                } else {
                    report.orphans += 1;
                }
            }
            Item::Attachment {
                log_time,
                create_time,
                name,
                media_type,
                data,
            } => {
                writer
                    .attach(&Attachment {
                        log_time,
                        create_time,
                        name: name.to_owned(),
                        media_type: media_type.to_owned(),
                        data: data.into(),
                    })
                    .map_err(Error::mcap)?;
                report.attachments += 1;
            }
            Item::Metadata(m) => {
                writer.write_metadata(m).map_err(Error::mcap)?;
                report.metadata += 1;
            }
        }
        Ok(())
    })?;
    // The structure is what the scan saw; the content of what it copied is left as it was.
    report.damage = Damage::of(damage, None);
    report.unsupported = (unsupported.chunks > 0).then_some(unsupported);
    let mut meta = BTreeMap::new();
    meta.insert(
        "damage".to_owned(),
        report
            .damage
            .as_ref()
            .map_or_else(|| "none".into(), ToString::to_string),
    );
    if let Some(u) = &report.unsupported {
        meta.insert("unsupported_chunks".to_owned(), u.to_string());
    }
    meta.insert("input_bytes".to_owned(), input.len().to_string());
    meta.insert("messages_recovered".to_owned(), report.messages.to_string());
    meta.insert(
        "orphan_messages_dropped".to_owned(),
        report.orphans.to_string(),
    );
    writer
        .write_metadata(&Metadata {
            name: "recovery".into(),
            metadata: meta,
        })
        .map_err(Error::mcap)?;
    writer.finish().map_err(Error::mcap)?;
    Ok((report, writer.into_inner()))
}
