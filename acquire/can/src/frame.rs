//! The one CAN frame type every source yields and every sink takes.
//!
//! `Frame` is `Copy` and holds its payload inline (64 bytes, the CAN FD maximum), so
//! moving frames from a source through the decoder into a sink never allocates.

/// What kind of frame this is (classic data, remote request, CAN FD, or error frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameKind {
    /// Classic CAN data frame (0..=8 bytes).
    Data,
    /// Classic CAN remote transmission request: no payload, `len` is the requested length.
    Remote,
    /// CAN FD frame (0..=64 bytes).
    Fd {
        /// Bit rate switch: the data phase ran at the higher bit rate.
        brs: bool,
        /// Error state indicator: the transmitter was error passive.
        esi: bool,
        /// The kernel's `CANFD_FDF` flag was set (newer kernels and can-utils set it on
        /// every FD frame; kept so that a candump line is written back unchanged).
        fdf: bool,
    },
    /// Error frame reported by the controller (`CAN_ERR_FLAG`): `id` holds the error
    /// class bits (`CAN_ERR_*`, e.g. `0x40` = bus-off), `data` the details.
    Error,
}

/// Linux `CAN_ERR_BUSOFF`: the error class bit that says the controller went bus-off.
pub const CAN_ERR_BUSOFF: u32 = 0x0000_0040;

/// One CAN frame with its receive timestamp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// Receive time \[ns\] since the Unix epoch (kernel, hardware or log timestamp).
    pub t_ns: u64,
    /// Index into the recording's (or source's) list of interface names.
    pub iface: u16,
    /// Identifier: 11 bits, or 29 bits when `extended`; error class bits for error frames.
    pub id: u32,
    /// 29-bit (extended) identifier.
    pub extended: bool,
    /// Data, remote, FD or error frame.
    pub kind: FrameKind,
    /// Payload length in bytes (for remote frames: the requested length).
    pub len: u8,
    /// Classic CAN only: the raw DLC 9..=15 of an 8-byte frame (`len8_dlc`), else 0.
    pub raw_dlc: u8,
    /// Payload; bytes past `len` are zero.
    pub data: [u8; 64],
}

impl Frame {
    /// A classic data frame (standard id when `id <= 0x7FF`, extended otherwise).
    ///
    /// Bytes past 8 are ignored; use [`Frame::fd`] for longer payloads.
    pub fn data(t_ns: u64, iface: u16, id: u32, payload: &[u8]) -> Frame {
        let mut frame = Frame::empty(t_ns, iface, id);
        let n = payload.len().min(8);
        frame.data[..n].copy_from_slice(&payload[..n]);
        frame.len = n as u8;
        frame
    }

    /// A CAN FD frame without BRS/ESI (bytes past 64 are ignored).
    pub fn fd(t_ns: u64, iface: u16, id: u32, payload: &[u8]) -> Frame {
        let mut frame = Frame::empty(t_ns, iface, id);
        let n = payload.len().min(64);
        frame.data[..n].copy_from_slice(&payload[..n]);
        frame.len = n as u8;
        frame.kind = FrameKind::Fd {
            brs: false,
            esi: false,
            fdf: true,
        };
        frame
    }

    fn empty(t_ns: u64, iface: u16, id: u32) -> Frame {
        Frame {
            t_ns,
            iface,
            id,
            extended: id > 0x7FF,
            kind: FrameKind::Data,
            len: 0,
            raw_dlc: 0,
            data: [0; 64],
        }
    }

    /// The payload (empty for remote frames).
    pub fn payload(&self) -> &[u8] {
        match self.kind {
            FrameKind::Remote => &[],
            _ => &self.data[..usize::from(self.len.min(64))],
        }
    }

    /// True for an error frame whose class says the controller went bus-off.
    pub fn is_bus_off(&self) -> bool {
        self.kind == FrameKind::Error && self.id & CAN_ERR_BUSOFF != 0
    }
}
