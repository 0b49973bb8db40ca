//! CANopen (CiA 301, with the CiA 404 objects of measuring devices) as the recorder needs
//! it: a master-lite that starts transmitters and watches them; the virtual stand's
//! emulated transmitters (`hydrobench_stand::device`) answer with the same services.
//!
//! Byte-level code, no I/O; one module per service:
//!
//! - [`nmt`]: network management commands (start, stop, reset) and the error-control
//!   messages (boot-up, heartbeat) with the node states.
//! - [`sdo`]: the SDO protocol, both halves: a client's upload (expedited and segmented)
//!   and expedited download, and the server that answers them from an object dictionary.
//! - [`emcy`]: emergency messages decoded into text.
//! - [`od`]: object dictionaries, CiA 301 data types and values, the CiA 303-2 units.
//! - [`eds`]: Electronic Data Sheets (CiA 306) read into an object dictionary.
//! - [`pdo`]: TPDO mappings (objects 0x1800.. and 0x1A00..) and the DBC text that decodes
//!   them, so a transmitter decodes without a DBC of its own.
//!
//! Identifiers follow CiA 301's predefined connection set ([`Cob`]): a function code in
//! bits 10..7 and the node id (1..=127) in bits 6..0.

pub mod config;
pub mod eds;
pub mod emcy;
pub mod master;
pub mod nmt;
pub mod od;
pub mod pdo;
pub mod sdo;

/// The predefined connection set of CiA 301 (7.3.5): what an 11-bit identifier carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cob {
    /// 0x000: NMT commands from the master.
    Nmt,
    /// 0x080: SYNC.
    Sync,
    /// 0x080 + node: an emergency message.
    Emcy(u8),
    /// 0x180/0x280/0x380/0x480 + node: transmit PDO 1..=4 of the node.
    Tpdo(u8, u8),
    /// 0x200/0x300/0x400/0x500 + node: receive PDO 1..=4 of the node.
    Rpdo(u8, u8),
    /// 0x580 + node: an SDO response (server to client).
    SdoResponse(u8),
    /// 0x600 + node: an SDO request (client to server).
    SdoRequest(u8),
    /// 0x700 + node: boot-up and heartbeat (NMT error control).
    Heartbeat(u8),
}

/// The COB-ID of an SDO request to `node` (0x600 + node).
pub const fn sdo_request_id(node: u8) -> u32 {
    0x600 + node as u32
}

/// The COB-ID of `node`'s SDO responses (0x580 + node).
pub const fn sdo_response_id(node: u8) -> u32 {
    0x580 + node as u32
}

/// The COB-ID of `node`'s boot-up and heartbeat messages (0x700 + node).
pub const fn heartbeat_id(node: u8) -> u32 {
    0x700 + node as u32
}

/// The COB-ID of `node`'s emergency messages (0x080 + node).
pub const fn emcy_id(node: u8) -> u32 {
    0x080 + node as u32
}

/// The default COB-ID of transmit PDO `n` (1..=4) of `node`: 0x180, 0x280, 0x380, 0x480
/// + node.
pub const fn tpdo_id(n: u8, node: u8) -> u32 {
    0x80 + 0x100 * n as u32 + node as u32
}

/// A valid CANopen node id: 1..=127.
pub fn valid_node(node: u32) -> bool {
    (1..=127).contains(&node)
}

impl Cob {
    /// What a standard (11-bit) identifier is in the predefined connection set; `None` for
    /// an extended id, a node id of 0 where one is needed, or an id outside the set.
    pub fn of(id: u32, extended: bool) -> Option<Cob> {
        if extended || id > 0x7FF {
            return None;
        }
        if id == 0 {
            return Some(Cob::Nmt);
        }
        if id == 0x080 {
            return Some(Cob::Sync);
        }
        let node = (id & 0x7F) as u8;
        if node == 0 {
            return None;
        }
        Some(match id >> 7 {
            0x1 => Cob::Emcy(node),
            0x3 => Cob::Tpdo(1, node),
            0x4 => Cob::Rpdo(1, node),
            0x5 => Cob::Tpdo(2, node),
            0x6 => Cob::Rpdo(2, node),
            0x7 => Cob::Tpdo(3, node),
            0x8 => Cob::Rpdo(3, node),
            0x9 => Cob::Tpdo(4, node),
            0xA => Cob::Rpdo(4, node),
            0xB => Cob::SdoResponse(node),
            0xC => Cob::SdoRequest(node),
            0xE => Cob::Heartbeat(node),
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn predefined_connection_set_of_cia_301() {
        // CiA 301 table 43 (pre-defined connection set), node 5.
        assert_eq!(Cob::of(0x000, false), Some(Cob::Nmt));
        assert_eq!(Cob::of(0x085, false), Some(Cob::Emcy(5)));
        assert_eq!(Cob::of(0x185, false), Some(Cob::Tpdo(1, 5)));
        assert_eq!(Cob::of(0x285, false), Some(Cob::Tpdo(2, 5)));
        assert_eq!(Cob::of(0x485, false), Some(Cob::Tpdo(4, 5)));
        assert_eq!(Cob::of(0x205, false), Some(Cob::Rpdo(1, 5)));
        assert_eq!(Cob::of(0x585, false), Some(Cob::SdoResponse(5)));
        assert_eq!(Cob::of(0x605, false), Some(Cob::SdoRequest(5)));
        assert_eq!(Cob::of(0x705, false), Some(Cob::Heartbeat(5)));
        assert_eq!(Cob::of(0x700, false), None);
        assert_eq!(Cob::of(0x185, true), None);
        assert_eq!(tpdo_id(1, 5), 0x185);
        assert_eq!(tpdo_id(3, 0x7F), 0x3FF);
        assert_eq!(sdo_request_id(127), 0x67F);
        assert_eq!(heartbeat_id(1), 0x701);
        assert_eq!(emcy_id(0x10), 0x090);
    }
}
