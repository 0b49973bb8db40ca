//! What a recording's messages look like on the wire: the raw frame layout, the topics,
//! and the JSON schemas of the decoded and event channels.

use std::collections::BTreeMap;

use super::counters::id_text;
use hydrobench_can::decode::{MessageInfo, Mux};
use hydrobench_can::frame::{Frame, FrameKind};

/// Schema name of the raw frame channels.
pub const RAW_SCHEMA_NAME: &str = "hydrobench.CanFrame";
/// Schema and message encoding of the raw frame channels.
pub const RAW_ENCODING: &str = "hydrobench-can-frame";
/// The raw frame layout, stored as the schema's data.
pub const RAW_LAYOUT: &str = "hydrobench.CanFrame v1, little-endian: u32 id (11 or 29 bits, no flag bits); \
u8 flags (bit0 extended id, bit1 remote request, bit2 CAN FD, bit3 BRS, bit4 ESI, bit5 error frame (id = CAN_ERR class bits), bit6 FDF); \
u8 len (payload bytes; requested length for remote frames); u8 raw_dlc (classic 8-byte frames: DLC 9..15, else 0); u8 reserved = 0; \
then len payload bytes (none for remote frames). log_time = receive time [ns since the Unix epoch].";
/// Topic prefix of the raw frame channels.
pub const RAW_TOPIC_PREFIX: &str = "/can/";
/// Topic prefix of the decoded channels.
pub const DECODED_TOPIC_PREFIX: &str = "/decoded/";
/// Metadata key of a decoded channel: `true` when the recorder read J1939 markers
/// (0xFE../0xFF..) on its message, else `false`.
pub const J1939_MARKERS_KEY: &str = "j1939_markers";
/// Topic of the event channel.
pub const EVENTS_TOPIC: &str = "/events";

/// Schema name of the event channel.
pub(super) const EVENTS_SCHEMA_NAME: &str = "hydrobench.Event";
/// JSON schema of the event channel.
pub(super) const EVENTS_SCHEMA: &str = r#"{"type":"object","title":"hydrobench event","properties":{"kind":{"type":"string","enum":["drop","notice","mark"]},"message":{"type":"string"},"text":{"type":"string"},"source":{"type":"string"},"iface":{"type":"string"},"iface_index":{"type":"integer"},"dropped":{"type":"integer"},"total":{"type":"integer"}},"required":["kind"]}"#;

/// Encodes a frame in the raw layout (without timestamp and interface).
pub fn encode_raw(frame: &Frame, out: &mut Vec<u8>) {
    let mut flags = u8::from(frame.extended);
    match frame.kind {
        FrameKind::Data => {}
        FrameKind::Remote => flags |= 2,
        FrameKind::Fd { brs, esi, fdf } => {
            flags |= 4 | u8::from(brs) << 3 | u8::from(esi) << 4 | u8::from(fdf) << 6;
        }
        FrameKind::Error => flags |= 32,
    }
    out.extend_from_slice(&frame.id.to_le_bytes());
    out.extend_from_slice(&[flags, frame.len, frame.raw_dlc, 0]);
    out.extend_from_slice(frame.payload());
}

/// Decodes the raw layout; `None` when `bytes` is not a valid encoding.
pub fn decode_raw(t_ns: u64, iface: u16, bytes: &[u8]) -> Option<Frame> {
    let head = bytes.get(..8)?;
    let id = u32::from_le_bytes([head[0], head[1], head[2], head[3]]);
    let (flags, len, raw_dlc) = (head[4], head[5], head[6]);
    let kind = if flags & 32 != 0 {
        FrameKind::Error
    } else if flags & 4 != 0 {
        FrameKind::Fd {
            brs: flags & 8 != 0,
            esi: flags & 16 != 0,
            fdf: flags & 64 != 0,
        }
    } else if flags & 2 != 0 {
        FrameKind::Remote
    } else {
        FrameKind::Data
    };
    let payload = &bytes[8..];
    let expected = if kind == FrameKind::Remote {
        0
    } else {
        usize::from(len)
    };
    if payload.len() != expected || len > 64 || id > 0x1FFF_FFFF {
        return None;
    }
    // built in place (the reader decodes every raw frame of a file with this)
    let mut data = [0u8; 64];
    data[..payload.len()].copy_from_slice(payload);
    Some(Frame {
        t_ns,
        iface,
        id,
        extended: flags & 1 != 0,
        kind,
        len,
        raw_dlc,
        data,
    })
}

/// The decoded channel of DBC message `m`: its JSON schema (one nullable number per signal,
/// `invalid` for the signals that are not a measurement) and its channel metadata
/// (`can_id`, `j1939_markers`, `unit.<Sig>`, `role.<Sig>`, `mux.<Sig>`; `j1939_pgn` on a
/// PGN-matched message). Messages and signals are named by their DBC long names
/// (`SystemMessageLongSymbol`, `SystemSignalLongSymbol`, as cantools and Vector's tools
/// name them); where one differs from the `BO_`/`SG_` name, that short name is kept in
/// `short_name` / `short_name.<Sig>` and in the signal's schema description (`SG_ <name>`).
pub(super) fn decoded_channel(m: &MessageInfo) -> (String, BTreeMap<String, String>) {
    let mut props = String::new();
    let mut meta = BTreeMap::new();
    meta.insert(
        "can_id".to_owned(),
        id_text(m.id | u32::from(m.extended) << 31),
    );
    // Whether 0xFE../0xFF.. are read as J1939 markers here: a reader decoding the frames
    // again knows the rule the recorder used (recorders before this key read them on every
    // message, see Recording::decoder).
    meta.insert(J1939_MARKERS_KEY.to_owned(), m.markers.to_string());
    if m.short_name != m.name {
        meta.insert("short_name".to_owned(), m.short_name.clone());
    }
    for s in &m.signals {
        if !props.is_empty() {
            props.push(',');
        }
        let description = format!(
            "[{}]{}{}",
            s.unit.replace('"', "'"),
            s.role
                .map(|r| format!(" role {} -> column {}", r.key(), r.column()))
                .unwrap_or_default(),
            if s.short_name == s.name {
                String::new()
            } else {
                format!(" SG_ {}", s.short_name)
            }
        );
        props.push_str(&format!(
            r#"{}:{{"type":["number","null"],"description":{}}}"#,
            json_string(&s.name),
            json_string(&description),
        ));
        meta.insert(format!("unit.{}", s.name), s.unit.clone());
        if s.short_name != s.name {
            // the DBC's 32-character name, which VAL_ and the DBC's other sections use
            meta.insert(format!("short_name.{}", s.name), s.short_name.clone());
        }
        if let Some(r) = s.role {
            meta.insert(format!("role.{}", s.name), r.key().to_owned());
        }
        if let Mux::Multiplexed(v) = s.mux {
            meta.insert(format!("mux.{}", s.name), v.to_string());
        }
    }
    if m.j1939 && m.extended {
        // matched by PGN: the sender of each frame (Decoder::source_address)
        props.push_str(r#","source_address":{"type":"integer","description":"J1939 source address of the frame"}"#);
        meta.insert(
            "j1939_pgn".to_owned(),
            hydrobench_can::decode::pgn(m.id).to_string(),
        );
    }
    let schema = format!(
        r#"{{"type":"object","title":{},"properties":{{{props},"invalid":{{"type":"object","description":"signals whose value is not a measurement, with why","additionalProperties":{{"type":"string","enum":["error","not_available","out_of_range","unknown_mux"]}}}}}}}}"#,
        json_string(&m.name)
    );
    (schema, meta)
}

/// `text` as a JSON string, quotes included (escaped: a DBC name or unit with a quote,
/// backslash or control character stays valid JSON; other text is its own bytes).
pub(super) fn json_string(text: &str) -> String {
    // serializing a str cannot fail
    serde_json::to_string(text).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use hydrobench_can::decode::Decoder;
    use hydrobench_can::stand::StandConfig;

    #[test]
    fn a_long_named_signal_keeps_its_short_name_in_the_schema() {
        let dbc = "VERSION \"\"\n\nBS_:\n\nBU_: ECU\n\nBO_ 100 Pressures_Of_The_Boom_Cylinder_Si: 8 ECU\n SG_ Pressure_Piston_Side_Of_The_Boom : 0|16@1+ (0.001,0) [0|40] \"MPa\" ECU\n SG_ Plain : 16|8@1+ (1,0) [0|255] \"\" ECU\n\nBA_DEF_ BO_ \"SystemMessageLongSymbol\" STRING ;\nBA_DEF_ SG_ \"SystemSignalLongSymbol\" STRING ;\nBA_ \"SystemMessageLongSymbol\" BO_ 100 \"Pressures_Of_The_Boom_Cylinder_Side\";\nBA_ \"SystemSignalLongSymbol\" SG_ 100 Pressure_Piston_Side_Of_The_Boom \"Pressure_Piston_Side_Of_The_Boom_Cylinder\";\n";
        let stand = StandConfig::from_toml_str("[stand]\nname = \"x\"\n").expect("stand");
        let d = Decoder::new(dbc, &stand).expect("DBC");
        let (schema, meta) = decoded_channel(&d.messages()[0]);
        assert!(
            schema.contains(r#""title":"Pressures_Of_The_Boom_Cylinder_Side""#),
            "{schema}"
        );
        assert!(
            schema.contains(r#""Pressure_Piston_Side_Of_The_Boom_Cylinder":{"type":["number","null"],"description":"[MPa] SG_ Pressure_Piston_Side_Of_The_Boom"}"#),
            "{schema}"
        );
        assert!(
            schema.contains(r#""Plain":{"type":["number","null"],"description":"[]"}"#),
            "{schema}"
        );
        assert_eq!(
            meta.get("short_name").map(String::as_str),
            Some("Pressures_Of_The_Boom_Cylinder_Si")
        );
        assert_eq!(
            meta.get("short_name.Pressure_Piston_Side_Of_The_Boom_Cylinder")
                .map(String::as_str),
            Some("Pressure_Piston_Side_Of_The_Boom")
        );
        assert!(!meta.contains_key("short_name.Plain"), "{meta:?}");
    }
}
