//! The recording assembled from the walk's records: interfaces from the raw channels, raw
//! frames decoded, drop events parsed, metadata and attachments kept, messages counted per
//! channel and the count checked against the summary.

use std::collections::BTreeMap;
use std::path::Path;

use super::damage::{ContentDamage, Damage, StructureDamage};
use super::types::{Attachment, ChannelSummary, Event, EventKind, Item, Recording};
use super::validate::{summary_message_count, summary_message_count_of_file};
use super::walk::{Scanned, scan_file, scan_with};
use crate::Result;
use crate::sink::{EVENTS_TOPIC, RAW_ENCODING, RAW_TOPIC_PREFIX, decode_raw};
use hydrobench_can::frame::Frame;

/// [`super::read_recording_with`], the chunks unpacked on a second thread when `ahead` is
/// true.
pub(super) fn read(
    bytes: &[u8],
    ahead: bool,
    on_frame: &mut dyn FnMut(&Recording, &Frame),
) -> Result<Recording> {
    collect(
        &mut |f| scan_with(bytes, ahead, f),
        &mut || Ok(summary_message_count(bytes)),
        on_frame,
    )
}

/// [`read`] of a file in pieces of `piece` bytes.
pub(super) fn read_file_in_pieces(
    path: &Path,
    piece: usize,
    ahead: bool,
    on_frame: &mut dyn FnMut(&Recording, &Frame),
) -> Result<Recording> {
    collect(
        &mut |f| scan_file(path, piece, ahead, f),
        &mut || summary_message_count_of_file(path),
        on_frame,
    )
}

/// How [`collect`] hands the walk's records to a closure.
type Scan<'a> = dyn FnMut(&mut dyn FnMut(Item<'_>) -> Result<()>) -> Result<Scanned> + 'a;

/// The recording that `scan` walks; `summary_count` is the message count of the summary
/// (asked only of a file whose data section is intact).
fn collect(
    scan: &mut Scan<'_>,
    summary_count: &mut dyn FnMut() -> Result<Option<u64>>,
    on_frame: &mut dyn FnMut(&Recording, &Frame),
) -> Result<Recording> {
    /// What the walk needs of a channel; its [`ChannelSummary`] (same index) is in
    /// `rec.channels` from its record on.
    struct Chan {
        schema: u16,
        iface: Option<u16>,
        /// The `/events` channel.
        events: bool,
        messages: u64,
    }
    let mut rec = Recording::default();
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    // Channels in file order, and where each id is in that list (`NONE` for no channel): a
    // lookup per message, 16 M of them for a one-hour recording.
    const NONE: u32 = u32::MAX;
    let mut chans: Vec<(u16, Chan)> = Vec::new();
    let mut slot_of: Vec<u32> = Vec::new();
    let mut bad = None;
    let (mut structure, mut unsupported) = scan(&mut |item| {
        match item {
            Item::Schema { id, name, .. } => {
                schemas.insert(id, name.to_owned());
            }
            Item::Channel(c) => {
                let index = c.metadata.get("iface_index").and_then(|v| v.parse().ok());
                let iface = if c.message_encoding != RAW_ENCODING {
                    None
                } else if let Some(index) = index {
                    let name =
                        c.metadata.get("iface").cloned().unwrap_or_else(|| {
                            c.topic.trim_start_matches(RAW_TOPIC_PREFIX).to_owned()
                        });
                    let i = usize::from(index);
                    if rec.interfaces.len() <= i {
                        rec.interfaces.resize(i + 1, String::new());
                    }
                    rec.interfaces[i] = name;
                    Some(index)
                } else {
                    // A damaged channel record: the other channels are still read.
                    bad.get_or_insert_with(|| ContentDamage::RawChannelWithoutIface {
                        topic: c.topic.clone(),
                    });
                    None
                };
                let id = usize::from(c.id);
                if slot_of.len() <= id {
                    slot_of.resize(id + 1, NONE);
                }
                if slot_of[id] == NONE {
                    slot_of[id] = chans.len() as u32;
                    chans.push((
                        c.id,
                        Chan {
                            schema: c.schema_id,
                            iface,
                            events: c.topic == EVENTS_TOPIC,
                            messages: 0,
                        },
                    ));
                    rec.channels.push(ChannelSummary {
                        id: c.id,
                        topic: c.topic.clone(),
                        message_encoding: c.message_encoding.clone(),
                        schema_name: String::new(),
                        messages: 0,
                        metadata: c.metadata.clone(),
                    });
                }
            }
            Item::Message { header, data } => {
                rec.message_count += 1;
                let slot = slot_of.get(usize::from(header.channel_id)).copied();
                let Some((slot, (_, ch))) =
                    slot.and_then(|i| Some((i as usize, chans.get_mut(i as usize)?)))
                else {
                    bad.get_or_insert(ContentDamage::UnknownChannel {
                        channel_id: header.channel_id,
                        t_ns: header.log_time,
                    });
                    return Ok(());
                };
                ch.messages += 1;
                if let Some(iface) = ch.iface {
                    match decode_raw(header.log_time, iface, data) {
                        Some(frame) => on_frame(&rec, &frame),
                        None => {
                            bad.get_or_insert_with(|| ContentDamage::BadRawFrame {
                                sequence: header.sequence,
                                topic: rec.channels[slot].topic.clone(),
                                bytes: data.len(),
                            });
                        }
                    }
                } else if ch.events
                    && let Some(e) = parse_event(header.log_time, data)
                {
                    rec.events.push(e);
                }
            }
            Item::Attachment {
                name,
                media_type,
                data,
                ..
            } => rec.attachments.push(Attachment {
                name: name.to_owned(),
                media_type: media_type.to_owned(),
                data: data.to_vec(),
            }),
            Item::Metadata(m) => {
                rec.metadata.insert(m.name.clone(), m.metadata.clone());
            }
        }
        Ok(())
    })?;
    if structure.is_none()
        && let Some(count) = summary_count()?
    {
        let data = rec.message_count + unsupported.messages;
        if unsupported.chunks > 0 && count > data {
            // Skipped chunks without message indexes: the summary knows how many they hold.
            unsupported.messages = count - rec.message_count;
        } else if count != data {
            structure = Some(StructureDamage::CountMismatch {
                summary: count,
                data,
            });
        }
    }
    rec.damage = Damage::of(structure, bad);
    rec.unsupported = (unsupported.chunks > 0).then_some(unsupported);
    rec.events.sort_by_key(|e| e.t_ns);
    for (summary, (_, c)) in rec.channels.iter_mut().zip(&chans) {
        summary.schema_name = schemas.get(&c.schema).cloned().unwrap_or_default();
        summary.messages = c.messages;
    }
    rec.channels.sort_by_key(|c| c.id);
    Ok(rec)
}

fn parse_event(t_ns: u64, data: &[u8]) -> Option<Event> {
    let v: serde_json::Value = serde_json::from_slice(data).ok()?;
    let iface = u16::try_from(v.get("iface_index")?.as_u64()?).ok()?;
    match v.get("kind")?.as_str()? {
        "drop" => Some(Event {
            t_ns,
            iface,
            kind: EventKind::Drop {
                dropped: u32::try_from(v.get("dropped")?.as_u64()?).ok()?,
                total: u32::try_from(v.get("total")?.as_u64()?).ok()?,
            },
        }),
        _ => None,
    }
}
