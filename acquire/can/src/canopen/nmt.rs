//! NMT (CiA 301 7.2.8): the master's node-control commands on COB-ID 0x000, and the
//! nodes' error-control messages on 0x700 + node (boot-up, heartbeat).

use crate::frame::Frame;

/// A node-control command: byte 0 of an NMT frame (CiA 301 7.2.8.3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// 0x01: to operational (PDOs flow).
    Start,
    /// 0x02: to stopped (only NMT and error control).
    Stop,
    /// 0x80: to pre-operational (SDO, no PDOs).
    EnterPreOperational,
    /// 0x81: reset the application (and then communication), then boot up.
    ResetNode,
    /// 0x82: reset communication, then boot up.
    ResetCommunication,
}

impl Command {
    /// The command specifier.
    pub fn code(self) -> u8 {
        match self {
            Command::Start => 0x01,
            Command::Stop => 0x02,
            Command::EnterPreOperational => 0x80,
            Command::ResetNode => 0x81,
            Command::ResetCommunication => 0x82,
        }
    }

    /// The command with specifier `code`.
    pub fn from_code(code: u8) -> Option<Command> {
        Some(match code {
            0x01 => Command::Start,
            0x02 => Command::Stop,
            0x80 => Command::EnterPreOperational,
            0x81 => Command::ResetNode,
            0x82 => Command::ResetCommunication,
            _ => return None,
        })
    }

    /// The frame that sends this command to `node` (0: every node) at `t_ns`.
    pub fn frame(self, t_ns: u64, iface: u16, node: u8) -> Frame {
        Frame::data(t_ns, iface, 0, &[self.code(), node])
    }

    /// A received NMT frame: the command and its addressee (0: every node).
    pub fn parse(frame: &Frame) -> Option<(Command, u8)> {
        match frame.payload() {
            [cs, node] if frame.id == 0 && !frame.extended => {
                Some((Command::from_code(*cs)?, *node))
            }
            _ => None,
        }
    }

    /// Whether the command is meant for `node`.
    pub fn addresses(target: u8, node: u8) -> bool {
        target == 0 || target == node
    }
}

/// A node's NMT state as its heartbeat says (CiA 301 7.2.8.3.2.1, table 53).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum State {
    /// 0x00: the boot-up message (the node just entered pre-operational).
    BootUp,
    /// 0x04.
    Stopped,
    /// 0x05.
    Operational,
    /// 0x7F.
    PreOperational,
}

impl State {
    /// The state byte (bit 7, the node-guarding toggle, is 0).
    pub fn code(self) -> u8 {
        match self {
            State::BootUp => 0x00,
            State::Stopped => 0x04,
            State::Operational => 0x05,
            State::PreOperational => 0x7F,
        }
    }

    /// The state in an error-control message's byte 0 (the toggle bit ignored).
    pub fn from_code(code: u8) -> Option<State> {
        Some(match code & 0x7F {
            0x00 => State::BootUp,
            0x04 => State::Stopped,
            0x05 => State::Operational,
            0x7F => State::PreOperational,
            _ => return None,
        })
    }

    /// The name in CiA 301's words.
    pub fn as_str(self) -> &'static str {
        match self {
            State::BootUp => "boot-up",
            State::Stopped => "stopped",
            State::Operational => "operational",
            State::PreOperational => "pre-operational",
        }
    }

    /// The error-control frame of `node` in this state (a heartbeat, or the boot-up).
    pub fn frame(self, t_ns: u64, iface: u16, node: u8) -> Frame {
        Frame::data(t_ns, iface, super::heartbeat_id(node), &[self.code()])
    }
}

/// A received error-control message: (node, state); `None` when `frame` is not one or its
/// state byte is not a CiA 301 state.
pub fn parse_heartbeat(frame: &Frame) -> Option<(u8, State)> {
    match super::Cob::of(frame.id, frame.extended)? {
        super::Cob::Heartbeat(node) => match frame.payload() {
            [b] => Some((node, State::from_code(*b)?)),
            _ => None,
        },
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nmt_frames_are_two_bytes_on_id_zero() {
        // CiA 301: "Start remote node" to node 5 is 000#0105; reset node to all 000#8100.
        let f = Command::Start.frame(7, 0, 5);
        assert_eq!((f.id, f.payload()), (0, &[0x01, 0x05][..]));
        assert_eq!(Command::parse(&f), Some((Command::Start, 5)));
        let all = Command::ResetNode.frame(7, 0, 0);
        assert_eq!(all.payload(), &[0x81, 0x00]);
        assert!(Command::addresses(0, 9) && Command::addresses(9, 9) && !Command::addresses(8, 9));
        assert_eq!(Command::parse(&Frame::data(0, 0, 0, &[0x03, 5])), None);
    }

    #[test]
    fn heartbeat_states_and_boot_up() {
        // 705#7F: node 5 pre-operational; 705#00: its boot-up; 0x85: operational with the
        // node-guarding toggle set.
        assert_eq!(
            parse_heartbeat(&Frame::data(0, 0, 0x705, &[0x7F])),
            Some((5, State::PreOperational))
        );
        assert_eq!(
            parse_heartbeat(&State::BootUp.frame(0, 0, 5)),
            Some((5, State::BootUp))
        );
        assert_eq!(
            parse_heartbeat(&Frame::data(0, 0, 0x70A, &[0x85])),
            Some((10, State::Operational))
        );
        assert_eq!(parse_heartbeat(&Frame::data(0, 0, 0x705, &[0x7F, 0])), None);
        assert_eq!(parse_heartbeat(&Frame::data(0, 0, 0x705, &[0x06])), None);
        assert_eq!(parse_heartbeat(&Frame::data(0, 0, 0x185, &[0x05])), None);
    }
}
