//! SDO (CiA 301 7.2.4): reading and writing a node's object dictionary over CAN.
//!
//! Both halves of the protocol live here, so that the recorder's client and the virtual
//! stand's emulated transmitters speak one definition of it:
//!
//! - the client: [`Upload`] reads an entry (expedited, or segmented for more than 4
//!   bytes), [`Download`] writes up to 4 bytes (expedited). Each is a state machine fed
//!   with the server's responses; the caller sends the frames and keeps the time-out.
//! - the server: [`Server`] answers requests from an [`ObjectDictionary`].
//!
//! Every SDO frame carries 8 bytes: a command specifier in byte 0, the multiplexer (index
//! little-endian, subindex) in bytes 1..4, and data or a size or an abort code in 4..8.

use super::od::{DataType, ObjectDictionary};

/// SDO abort codes (CiA 301 7.2.4.3.17, table 22) this crate sends or explains.
pub mod abort {
    /// Toggle bit not alternated.
    pub const TOGGLE: u32 = 0x0503_0000;
    /// SDO protocol timed out.
    pub const TIMEOUT: u32 = 0x0504_0000;
    /// Client/server command specifier not valid or unknown.
    pub const COMMAND: u32 = 0x0504_0001;
    /// Attempt to read a write only object.
    pub const WRITE_ONLY: u32 = 0x0601_0001;
    /// Attempt to write a read only object.
    pub const READ_ONLY: u32 = 0x0601_0002;
    /// Object does not exist in the object dictionary.
    pub const NO_OBJECT: u32 = 0x0602_0000;
    /// Data type does not match, length of service parameter does not match.
    pub const LENGTH: u32 = 0x0607_0010;
    /// Sub-index does not exist.
    pub const NO_SUBINDEX: u32 = 0x0609_0011;
    /// General error.
    pub const GENERAL: u32 = 0x0800_0000;
    /// No data available.
    pub const NO_DATA: u32 = 0x0800_0024;
}

/// What an abort code means, in CiA 301's words.
pub fn abort_text(code: u32) -> &'static str {
    match code {
        0x0503_0000 => "toggle bit not alternated",
        0x0504_0000 => "SDO protocol timed out",
        0x0504_0001 => "command specifier not valid or unknown",
        0x0504_0002 => "invalid block size",
        0x0504_0005 => "out of memory",
        0x0601_0000 => "unsupported access to an object",
        0x0601_0001 => "attempt to read a write only object",
        0x0601_0002 => "attempt to write a read only object",
        0x0602_0000 => "object does not exist in the object dictionary",
        0x0604_0041 => "object cannot be mapped to the PDO",
        0x0604_0043 => "general parameter incompatibility",
        0x0604_0047 => "general internal incompatibility in the device",
        0x0606_0000 => "access failed due to a hardware error",
        0x0607_0010 => "data type does not match, length of service parameter does not match",
        0x0607_0012 => "data type does not match, length of service parameter too high",
        0x0607_0013 => "data type does not match, length of service parameter too low",
        0x0609_0011 => "sub-index does not exist",
        0x0609_0030 => "invalid value for parameter",
        0x0609_0031 => "value of parameter written too high",
        0x0609_0032 => "value of parameter written too low",
        0x0800_0000 => "general error",
        0x0800_0020 => "data cannot be transferred or stored to the application",
        0x0800_0021 => "data cannot be transferred or stored because of local control",
        0x0800_0022 => "data cannot be transferred or stored because of the present device state",
        0x0800_0024 => "no data available",
        _ => "abort code not defined by CiA 301",
    }
}

/// An abort frame for (index, subindex).
pub fn abort_frame(index: u16, sub: u8, code: u32) -> [u8; 8] {
    frame(0x80, index, sub, code.to_le_bytes())
}

fn frame(cs: u8, index: u16, sub: u8, data: [u8; 4]) -> [u8; 8] {
    let i = index.to_le_bytes();
    [cs, i[0], i[1], sub, data[0], data[1], data[2], data[3]]
}

fn mux(b: &[u8; 8]) -> (u16, u8) {
    (u16::from_le_bytes([b[1], b[2]]), b[3])
}

/// `bytes` as an 8-byte SDO frame (shorter ones padded with zeros, as some devices send
/// them); `None` for more than 8.
fn padded(bytes: &[u8]) -> Option<[u8; 8]> {
    let mut b = [0u8; 8];
    b.get_mut(..bytes.len())?.copy_from_slice(bytes);
    Some(b)
}

/// What a client state machine says after a response.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Step {
    /// Send this request and wait for the next response.
    Send([u8; 8]),
    /// The transfer finished (an upload's data; empty for a download).
    Done(Vec<u8>),
    /// The server aborted the transfer.
    Aborted(u32),
    /// The response broke the protocol: send this abort frame, the transfer failed.
    Failed {
        /// What was wrong.
        reason: String,
        /// The abort to send.
        abort: [u8; 8],
    },
}

#[derive(Debug, Clone)]
enum UploadState {
    Initiated,
    Segments {
        toggle: u8,
        size: Option<usize>,
        data: Vec<u8>,
    },
    Finished,
}

/// An SDO upload (a read of one entry), expedited or segmented as the server answers.
#[derive(Debug, Clone)]
pub struct Upload {
    index: u16,
    sub: u8,
    state: UploadState,
}

impl Upload {
    /// Starts reading (index, subindex): the transfer and its first request.
    pub fn start(index: u16, sub: u8) -> (Upload, [u8; 8]) {
        let up = Upload {
            index,
            sub,
            state: UploadState::Initiated,
        };
        (up, frame(0x40, index, sub, [0; 4]))
    }

    /// The entry being read.
    pub fn target(&self) -> (u16, u8) {
        (self.index, self.sub)
    }

    fn fail(&mut self, reason: String, code: u32) -> Step {
        self.state = UploadState::Finished;
        Step::Failed {
            reason,
            abort: abort_frame(self.index, self.sub, code),
        }
    }

    /// The server's response (the payload of a 0x580 + node frame).
    pub fn on_response(&mut self, bytes: &[u8]) -> Step {
        let Some(b) = padded(bytes) else {
            return self.fail(
                format!("an SDO response of {} bytes", bytes.len()),
                abort::GENERAL,
            );
        };
        let scs = b[0] >> 5;
        if scs == 4 {
            self.state = UploadState::Finished;
            return Step::Aborted(u32::from_le_bytes([b[4], b[5], b[6], b[7]]));
        }
        match &mut self.state {
            UploadState::Initiated => {
                if scs != 2 {
                    return self.fail(
                        format!("server command specifier {scs} where 2 (initiate upload) was due"),
                        abort::COMMAND,
                    );
                }
                if mux(&b) != (self.index, self.sub) {
                    let (i, s) = mux(&b);
                    return self.fail(
                        format!("the response is for 0x{i:04X}:{s:02X}"),
                        abort::GENERAL,
                    );
                }
                let (e, s, n) = (
                    b[0] & 0x02 != 0,
                    b[0] & 0x01 != 0,
                    usize::from((b[0] >> 2) & 3),
                );
                if e {
                    self.state = UploadState::Finished;
                    let len = if s { 4 - n } else { 4 };
                    return Step::Done(b[4..4 + len].to_vec());
                }
                let size = s.then(|| u32::from_le_bytes([b[4], b[5], b[6], b[7]]) as usize);
                self.state = UploadState::Segments {
                    toggle: 0,
                    size,
                    data: Vec::with_capacity(size.unwrap_or(0).min(1 << 16)),
                };
                Step::Send(frame(0x60, 0, 0, [0; 4]))
            }
            UploadState::Segments { toggle, size, data } => {
                if scs != 0 {
                    return self.fail(
                        format!("server command specifier {scs} where 0 (upload segment) was due"),
                        abort::COMMAND,
                    );
                }
                if (b[0] >> 4) & 1 != *toggle {
                    return self.fail("toggle bit not alternated".into(), abort::TOGGLE);
                }
                let n = usize::from((b[0] >> 1) & 7);
                data.extend_from_slice(&b[1..8 - n]);
                if b[0] & 1 == 0 {
                    *toggle ^= 1;
                    let cs = 0x60 | *toggle << 4;
                    if size.is_some_and(|s| data.len() > s) {
                        let got = data.len();
                        let want = size.unwrap_or(0);
                        return self.fail(
                            format!("{got} bytes received of an upload of {want}"),
                            abort::LENGTH,
                        );
                    }
                    return Step::Send([cs, 0, 0, 0, 0, 0, 0, 0]);
                }
                let data = std::mem::take(data);
                if let Some(want) = *size
                    && data.len() != want
                {
                    let got = data.len();
                    return self.fail(
                        format!("the upload ended after {got} bytes of the {want} announced"),
                        abort::LENGTH,
                    );
                }
                self.state = UploadState::Finished;
                Step::Done(data)
            }
            UploadState::Finished => self.fail("a response after the end".into(), abort::COMMAND),
        }
    }
}

/// An expedited SDO download (a write of up to 4 bytes).
#[derive(Debug, Clone)]
pub struct Download {
    index: u16,
    sub: u8,
    done: bool,
}

impl Download {
    /// Starts writing `data` (1..=4 bytes) to (index, subindex); `None` for another length.
    pub fn expedited(index: u16, sub: u8, data: &[u8]) -> Option<(Download, [u8; 8])> {
        if data.is_empty() || data.len() > 4 {
            return None;
        }
        let mut d = [0u8; 4];
        d[..data.len()].copy_from_slice(data);
        let n = (4 - data.len()) as u8;
        let d_ = Download {
            index,
            sub,
            done: false,
        };
        Some((d_, frame(0x23 | n << 2, index, sub, d)))
    }

    /// The server's response.
    pub fn on_response(&mut self, bytes: &[u8]) -> Step {
        let Some(b) = padded(bytes) else {
            return Step::Failed {
                reason: format!("an SDO response of {} bytes", bytes.len()),
                abort: abort_frame(self.index, self.sub, abort::GENERAL),
            };
        };
        let scs = b[0] >> 5;
        if scs == 4 {
            self.done = true;
            return Step::Aborted(u32::from_le_bytes([b[4], b[5], b[6], b[7]]));
        }
        if self.done || scs != 3 || mux(&b) != (self.index, self.sub) {
            self.done = true;
            return Step::Failed {
                reason: format!("response 0x{:02X} to an expedited download", b[0]),
                abort: abort_frame(self.index, self.sub, abort::COMMAND),
            };
        }
        self.done = true;
        Step::Done(Vec::new())
    }
}

#[derive(Debug, Clone)]
struct Segmented {
    index: u16,
    sub: u8,
    data: Vec<u8>,
    pos: usize,
    toggle: u8,
}

/// The server half: answers SDO requests from an object dictionary, one transfer at a
/// time (expedited and segmented upload, expedited download).
#[derive(Debug, Clone, Default)]
pub struct Server {
    upload: Option<Segmented>,
}

impl Server {
    /// A server with no transfer in progress.
    pub fn new() -> Server {
        Server::default()
    }

    /// The response to `request` (the payload of a 0x600 + node frame); `None` for a
    /// client's abort, which needs none. A download writes into `od` when the entry is
    /// writable and the length fits its type.
    pub fn on_request(&mut self, od: &mut ObjectDictionary, request: &[u8]) -> Option<[u8; 8]> {
        let Some(b) = padded(request) else {
            return Some(abort_frame(0, 0, abort::GENERAL));
        };
        let (index, sub) = mux(&b);
        match b[0] >> 5 {
            // initiate upload
            2 => {
                self.upload = None;
                let data = match read(od, index, sub) {
                    Ok(d) => d,
                    Err(code) => return Some(abort_frame(index, sub, code)),
                };
                if data.len() <= 4 {
                    let mut d = [0u8; 4];
                    d[..data.len()].copy_from_slice(&data);
                    let n = (4 - data.len()) as u8;
                    return Some(frame(0x43 | n << 2, index, sub, d));
                }
                let size = (data.len() as u32).to_le_bytes();
                self.upload = Some(Segmented {
                    index,
                    sub,
                    data,
                    pos: 0,
                    toggle: 0,
                });
                Some(frame(0x41, index, sub, size))
            }
            // upload segment
            3 => {
                let Some(up) = self.upload.as_mut() else {
                    return Some(abort_frame(0, 0, abort::COMMAND));
                };
                if (b[0] >> 4) & 1 != up.toggle {
                    let (i, s) = (up.index, up.sub);
                    self.upload = None;
                    return Some(abort_frame(i, s, abort::TOGGLE));
                }
                let rest = &up.data[up.pos..];
                let k = rest.len().min(7);
                let last = k == rest.len();
                let mut out = [0u8; 8];
                out[0] = up.toggle << 4 | ((7 - k) as u8) << 1 | u8::from(last);
                out[1..1 + k].copy_from_slice(&rest[..k]);
                up.pos += k;
                up.toggle ^= 1;
                if last {
                    self.upload = None;
                }
                Some(out)
            }
            // initiate download
            1 => {
                self.upload = None;
                let (e, s, n) = (
                    b[0] & 0x02 != 0,
                    b[0] & 0x01 != 0,
                    usize::from((b[0] >> 2) & 3),
                );
                if !e {
                    // segmented downloads: not offered by this server
                    return Some(abort_frame(index, sub, abort::COMMAND));
                }
                let len = if s { 4 - n } else { 4 };
                match write(od, index, sub, &b[4..4 + len]) {
                    Ok(()) => Some(frame(0x60, index, sub, [0; 4])),
                    Err(code) => Some(abort_frame(index, sub, code)),
                }
            }
            // abort from the client
            4 => {
                self.upload = None;
                None
            }
            _ => Some(abort_frame(index, sub, abort::COMMAND)),
        }
    }
}

fn read(od: &ObjectDictionary, index: u16, sub: u8) -> Result<Vec<u8>, u32> {
    let Some(entry) = od.get(index, sub) else {
        return Err(if od.objects.contains_key(&index) {
            abort::NO_SUBINDEX
        } else {
            abort::NO_OBJECT
        });
    };
    if !entry.access.readable() {
        return Err(abort::WRITE_ONLY);
    }
    let value = entry.value.as_ref().ok_or(abort::NO_DATA)?;
    entry.data_type.encode(value).ok_or(abort::GENERAL)
}

fn write(od: &mut ObjectDictionary, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
    let known = od.objects.contains_key(&index);
    let Some(entry) = od.entries.get_mut(&(index, sub)) else {
        return Err(if known {
            abort::NO_SUBINDEX
        } else {
            abort::NO_OBJECT
        });
    };
    if !entry.access.writable() {
        return Err(abort::READ_ONLY);
    }
    let t: DataType = entry.data_type;
    if let Some(bits) = t.bits()
        && data.len() != bits.div_ceil(8) as usize
    {
        return Err(abort::LENGTH);
    }
    entry.value = Some(t.decode(data).ok_or(abort::LENGTH)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::od::{Access, Entry, Value};
    use super::*;

    fn od() -> ObjectDictionary {
        let mut od = ObjectDictionary::default();
        let e = |name: &str, t, access, v| Entry {
            name: name.into(),
            data_type: t,
            access,
            pdo_mappable: false,
            value: Some(v),
        };
        od.insert(
            0x1000,
            0,
            e(
                "Device type",
                DataType::UNSIGNED32,
                Access::ReadOnly,
                Value::UInt(0x0002_0194),
            ),
        );
        od.insert(
            0x1008,
            0,
            e(
                "Manufacturer device name",
                DataType::VISIBLE_STRING,
                Access::Const,
                Value::Text("PT-400 transmitter".into()),
            ),
        );
        od.insert(
            0x1017,
            0,
            e(
                "Producer heartbeat time",
                DataType::UNSIGNED16,
                Access::ReadWrite,
                Value::UInt(0),
            ),
        );
        od
    }

    /// Runs a client against the server until it finishes.
    fn transfer(
        server: &mut Server,
        od: &mut ObjectDictionary,
        first: [u8; 8],
        mut step: impl FnMut(&[u8]) -> Step,
    ) -> (Step, Vec<[u8; 8]>) {
        let mut wire = vec![first];
        let mut req = first;
        loop {
            let resp = server.on_request(od, &req).expect("a response");
            wire.push(resp);
            match step(&resp) {
                Step::Send(next) => {
                    wire.push(next);
                    req = next;
                }
                other => return (other, wire),
            }
        }
    }

    #[test]
    fn expedited_upload_of_the_device_type() {
        // CiA 301 example: read 0x1000:00 -> request 40 00 10 00 00 00 00 00, response
        // 43 00 10 00 <4 data bytes> (e = 1, s = 1, n = 0).
        let (mut up, req) = Upload::start(0x1000, 0);
        assert_eq!(req, [0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0]);
        let mut server = Server::new();
        let mut od = od();
        let (end, wire) = transfer(&mut server, &mut od, req, |r| up.on_response(r));
        assert_eq!(wire[1], [0x43, 0x00, 0x10, 0x00, 0x94, 0x01, 0x02, 0x00]);
        assert_eq!(end, Step::Done(vec![0x94, 0x01, 0x02, 0x00]));
        // a 2-byte value: n = 2 -> 0x4B
        let (mut up, req) = Upload::start(0x1017, 0);
        let (end, wire) = transfer(&mut server, &mut od, req, |r| up.on_response(r));
        assert_eq!(wire[1][0], 0x4B);
        assert_eq!(end, Step::Done(vec![0, 0]));
    }

    #[test]
    fn segmented_upload_of_a_device_name() {
        // 18 bytes: initiate response 41 08 10 00 12 00 00 00, then segments of 7, 7, 4
        // bytes with toggles 0, 1, 0: 00 .., 10 .., 07 (t=0, n=3, c=1).
        let (mut up, req) = Upload::start(0x1008, 0);
        let mut server = Server::new();
        let mut od = od();
        let (end, wire) = transfer(&mut server, &mut od, req, |r| up.on_response(r));
        assert_eq!(wire[1], [0x41, 0x08, 0x10, 0x00, 18, 0, 0, 0]);
        assert_eq!(wire[2][0], 0x60);
        assert_eq!(wire[3][0], 0x00);
        assert_eq!(wire[4][0], 0x70);
        assert_eq!(wire[5][0], 0x10);
        assert_eq!(wire[6][0], 0x60);
        assert_eq!(wire[7][0], 0x07);
        assert_eq!(end, Step::Done(b"PT-400 transmitter".to_vec()));
    }

    #[test]
    fn aborts_name_the_cause() {
        let mut server = Server::new();
        let mut od = od();
        let (mut up, req) = Upload::start(0x2000, 0);
        let resp = server.on_request(&mut od, &req).expect("an abort");
        assert_eq!(resp, [0x80, 0x00, 0x20, 0x00, 0x00, 0x00, 0x02, 0x06]);
        assert_eq!(up.on_response(&resp), Step::Aborted(abort::NO_OBJECT));
        let (_, req) = Upload::start(0x1000, 3);
        let resp = server.on_request(&mut od, &req).expect("an abort");
        assert_eq!(
            u32::from_le_bytes([resp[4], resp[5], resp[6], resp[7]]),
            abort::NO_SUBINDEX
        );
        assert_eq!(abort_text(abort::NO_SUBINDEX), "sub-index does not exist");
        // A wrong toggle from the server is the client's abort 0x05030000.
        let (mut up, req) = Upload::start(0x1008, 0);
        let first = server.on_request(&mut od, &req).expect("initiate");
        assert!(matches!(up.on_response(&first), Step::Send(_)));
        match up.on_response(&[0x10, b'x', 0, 0, 0, 0, 0, 0]) {
            Step::Failed { abort, .. } => assert_eq!(abort, abort_frame(0x1008, 0, abort::TOGGLE)),
            other => panic!("expected a toggle failure, got {other:?}"),
        }
    }

    #[test]
    fn expedited_download_writes_only_writable_entries() {
        // Write the heartbeat producer time 0x1017 = 100 ms: 2B 17 10 00 64 00 00 00 ->
        // 60 17 10 00 00 00 00 00.
        let mut server = Server::new();
        let mut od = od();
        let (mut dl, req) = Download::expedited(0x1017, 0, &100u16.to_le_bytes()).expect("2 bytes");
        assert_eq!(req, [0x2B, 0x17, 0x10, 0x00, 0x64, 0x00, 0, 0]);
        let resp = server.on_request(&mut od, &req).expect("response");
        assert_eq!(resp, [0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0]);
        assert_eq!(dl.on_response(&resp), Step::Done(Vec::new()));
        assert_eq!(od.value(0x1017, 0), Some(&Value::UInt(100)));
        let (_, req) = Download::expedited(0x1000, 0, &[1, 2, 3, 4]).expect("4 bytes");
        let resp = server.on_request(&mut od, &req).expect("abort");
        assert_eq!(resp, abort_frame(0x1000, 0, abort::READ_ONLY));
        let (_, req) = Download::expedited(0x1017, 0, &[1]).expect("1 byte");
        assert_eq!(
            server.on_request(&mut od, &req),
            Some(abort_frame(0x1017, 0, abort::LENGTH))
        );
    }
}
