//! J1939 (SAE J1939-21/-81) in the decoder: which DBC messages are J1939 parameter
//! groups, matching 29-bit frames by PGN (any priority, any source address, any
//! destination of a PDU1 PGN), the sender's source address and Address Claimed frames.

use can_dbc::{AttributeDefinition, AttributeValue, AttributeValueType, Dbc, MessageId};

use super::types::Decoder;
use crate::frame::{Frame, FrameKind};

/// An Address Claimed frame (J1939-81, PGN 60928): who claims which address.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AddressClaim {
    /// The claimed source address (254 = cannot claim).
    pub source_address: u8,
    /// The 64-bit NAME (payload bytes 0..8, little-endian).
    pub name: u64,
}

/// PGN of J1939-81 Address Claimed.
pub const PGN_ADDRESS_CLAIMED: u32 = 0xEE00;

pub(super) const ANY_SOURCE: u32 = 1 << 30;

pub(super) fn key(id: u32, extended: bool) -> u32 {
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

pub(super) fn is_j1939(dbc: &Dbc, id: MessageId) -> bool {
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

impl Decoder {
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
