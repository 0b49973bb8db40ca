//! [`SocketCanSource`]: live frames from one or more SocketCAN interfaces.
//!
//! Sockets are opened with the `socketcan` crate (CAN FD enabled, all error classes
//! through the error filter). Frames are read with `recvmmsg(2)` because the kernel
//! delivers the receive timestamp (`SO_TIMESTAMPING` hardware stamp when the driver
//! has one, else `SO_TIMESTAMPNS`) and the drop counter (`SO_RXQ_OVFL`) only as
//! control messages, which the crate does not expose (up to 32 frames per call).

// unsafe: recvmmsg(2), setsockopt(2), poll(2) and the CMSG_* walk over the control
// buffer have no safe wrapper in the socketcan crate or std; each block below is the
// plain libc call with buffers owned by this module.
#![allow(unsafe_code)]

use std::collections::VecDeque;
use std::ffi::CString;
use std::io;
use std::os::fd::AsRawFd;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

use socketcan::{CanFdSocket, Socket, SocketOptions};

use crate::{Error, Result};
use hydrobench_can::frame::{Frame, FrameKind};
use hydrobench_can::source::{Source, SourceEvent};
use hydrobench_store::sink::Sink;

const CAN_EFF_FLAG: u32 = 0x8000_0000;
const CAN_RTR_FLAG: u32 = 0x4000_0000;
const CAN_ERR_FLAG: u32 = 0x2000_0000;
const CAN_MTU: usize = 16;
const CANFD_MTU: usize = 72;
const SOF_TIMESTAMPING_RX_HARDWARE: u32 = 1 << 2;
const SOF_TIMESTAMPING_RX_SOFTWARE: u32 = 1 << 3;
const SOF_TIMESTAMPING_SOFTWARE: u32 = 1 << 4;
const SOF_TIMESTAMPING_RAW_HARDWARE: u32 = 1 << 6;

/// Options for opening the sockets.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SocketCanOptions {
    /// Receive buffer size (`SO_RCVBUF`) in bytes; the kernel default when `None`.
    pub rcvbuf: Option<usize>,
    /// Poll timeout after which [`SourceEvent::Idle`] is returned \[ms\] (default 100).
    pub idle_ms: Option<u16>,
}

struct Iface {
    socket: CanFdSocket,
    name: String,
    drops: u32,
}

/// Frames from several interfaces, merged in timestamp order per read round.
///
/// The sockets are read on a thread of their own (`receive`), which does nothing but
/// `poll(2)` and `recvmmsg(2)` and hands each round to [`Source::next_event`] through a
/// queue: decoding, the live view and chunk building never delay the draining of a
/// socket, so the recorder's kernel queue empties as fast as candump's (tests/vcan,
/// scenario overload). The queue holds 4096 rounds; when it is full the
/// thread waits and the kernel's queue fills (and counts what it drops).
pub struct SocketCanSource {
    names: Vec<String>,
    pending: VecDeque<SourceEvent>,
    rounds: Receiver<Result<Vec<SourceEvent>>>,
    spares: SyncSender<Vec<SourceEvent>>,
    idle: Duration,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

/// Rounds of frames the receive thread may be ahead of the recording (a round is what one
/// `poll(2)` found: one frame on a quiet bus, hundreds in a burst).
const ROUNDS_QUEUED: usize = 4096;

/// The receive thread's state: the sockets and the round being read.
struct Receiving {
    ifaces: Vec<Iface>,
    round: Vec<SourceEvent>,
    idle_ms: i32,
}

/// A CAN FD socket bound to the interface `name`, with errors that say what to do.
fn open_by_name(name: &str) -> Result<CanFdSocket> {
    let cname = CString::new(name)
        .map_err(|_| Error::SocketCan(format!("interface name {name:?} contains a NUL byte")))?;
    // SAFETY: cname is a valid NUL-terminated string.
    let index = unsafe { libc::if_nametoindex(cname.as_ptr()) };
    if index == 0 {
        return Err(Error::SocketCan(format!(
            "unknown interface {name}: no such network interface (see `ip link`; for a virtual bus: ip link add dev {name} type vcan)"
        )));
    }
    CanFdSocket::open_iface(index).map_err(|e| no_can(name, &e))
}

fn no_can(name: &str, e: &io::Error) -> Error {
    Error::SocketCan(format!(
        "cannot open a CAN socket for {name}: {e}. This kernel has no SocketCAN support loaded: \
         load the modules can and can-raw (modprobe can can-raw; vcan for a virtual bus: \
         modprobe vcan && ip link add dev vcan0 type vcan && ip link set up vcan0)"
    ))
}

fn setsockopt<T>(fd: i32, level: i32, name: i32, value: &T) -> io::Result<()> {
    // SAFETY: value points to a live T of the given size for the duration of the call.
    let r = unsafe {
        libc::setsockopt(
            fd,
            level,
            name,
            (value as *const T).cast(),
            std::mem::size_of::<T>() as libc::socklen_t,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

impl SocketCanSource {
    /// Opens every interface. Errors name the interface: unknown interface, no CAN
    /// support in the kernel (naming the modules to load), or a failing option.
    pub fn open(names: &[String], opts: SocketCanOptions) -> Result<SocketCanSource> {
        if names.is_empty() {
            return Err(Error::SocketCan("no interface given (--iface can0)".into()));
        }
        let mut ifaces = Vec::new();
        let mut pending = VecDeque::new();
        for (i, name) in names.iter().enumerate() {
            let socket = open_by_name(name)?;
            let fd = socket.as_raw_fd();
            let ctx = |what: &str, source: io::Error| Error::SocketCanIo {
                context: format!("{name}: {what}"),
                source,
            };
            socket
                .set_error_filter_accept_all()
                .map_err(|e| ctx("error filter", e))?;
            socket
                .set_nonblocking(true)
                .map_err(|e| ctx("non-blocking mode", e))?;
            let one: libc::c_int = 1;
            setsockopt(fd, libc::SOL_SOCKET, libc::SO_RXQ_OVFL, &one)
                .map_err(|e| ctx("SO_RXQ_OVFL", e))?;
            setsockopt(fd, libc::SOL_SOCKET, libc::SO_TIMESTAMPNS, &one)
                .map_err(|e| ctx("SO_TIMESTAMPNS", e))?;
            // Hardware timestamps when the driver has them; harmless when it does not.
            let ts_flags: libc::c_int = (SOF_TIMESTAMPING_RX_HARDWARE
                | SOF_TIMESTAMPING_RAW_HARDWARE
                | SOF_TIMESTAMPING_RX_SOFTWARE
                | SOF_TIMESTAMPING_SOFTWARE) as libc::c_int;
            let _ = setsockopt(fd, libc::SOL_SOCKET, libc::SO_TIMESTAMPING, &ts_flags);
            if let Some(bytes) = opts.rcvbuf {
                let v = libc::c_int::try_from(bytes).unwrap_or(libc::c_int::MAX);
                setsockopt(fd, libc::SOL_SOCKET, libc::SO_RCVBUF, &v)
                    .map_err(|e| ctx("SO_RCVBUF", e))?;
            }
            pending.push_back(SourceEvent::Interface {
                iface: i as u16,
                name: name.clone(),
            });
            ifaces.push(Iface {
                socket,
                name: name.clone(),
                drops: 0,
            });
        }
        let idle_ms = i32::from(opts.idle_ms.unwrap_or(100));
        let receiving = Receiving {
            ifaces,
            round: Vec::new(),
            idle_ms,
        };
        let (out, rounds) = sync_channel(ROUNDS_QUEUED);
        let (spares, spare_rounds) = sync_channel(ROUNDS_QUEUED);
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let stop = Arc::clone(&stop);
            std::thread::Builder::new()
                .name("can-receive".into())
                .spawn(move || receive(receiving, out, spare_rounds, stop))
                .map_err(|e| Error::SocketCanIo {
                    context: "starting the receive thread".into(),
                    source: e,
                })?
        };
        Ok(SocketCanSource {
            names: names.to_vec(),
            pending,
            rounds,
            spares,
            idle: Duration::from_millis(u64::from(opts.idle_ms.unwrap_or(100))),
            stop,
            thread: Some(thread),
        })
    }

    /// The interface names, by index.
    pub fn interfaces(&self) -> Vec<String> {
        self.names.clone()
    }
}

impl Drop for SocketCanSource {
    /// Stops the receive thread (within one poll timeout) and waits for it.
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // hang up, so that a thread waiting on a full queue stops too
        let (_, closed) = sync_channel(1);
        drop(std::mem::replace(&mut self.rounds, closed));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The receive thread: reads rounds until `stop` or until the source hangs up; a failing
/// `poll(2)` is handed over as the round's error and ends it.
fn receive(
    mut r: Receiving,
    out: SyncSender<Result<Vec<SourceEvent>>>,
    spares: Receiver<Vec<SourceEvent>>,
    stop: Arc<AtomicBool>,
) {
    let mut buffers = RecvBuffers::new();
    while !stop.load(Ordering::Relaxed) {
        match r.read_round(&mut buffers) {
            Ok(()) if r.round.is_empty() => {}
            Ok(()) => {
                let next = spares.try_recv().unwrap_or_default();
                let round = std::mem::replace(&mut r.round, next);
                if out.send(Ok(round)).is_err() {
                    return;
                }
            }
            Err(e) => {
                let _ = out.send(Err(e));
                return;
            }
        }
    }
}

impl Receiving {
    /// Waits up to `idle_ms` for frames, then reads every ready socket into `self.round`,
    /// in timestamp order.
    fn read_round(&mut self, buffers: &mut RecvBuffers) -> Result<()> {
        let mut fds: Vec<libc::pollfd> = self
            .ifaces
            .iter()
            .map(|i| libc::pollfd {
                fd: i.socket.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            })
            .collect();
        // SAFETY: fds is a live array of fds.len() pollfd structs.
        let r = unsafe { libc::poll(fds.as_mut_ptr(), fds.len() as libc::nfds_t, self.idle_ms) };
        if r < 0 {
            let e = io::Error::last_os_error();
            if e.kind() == io::ErrorKind::Interrupted {
                return Ok(());
            }
            return Err(Error::SocketCanIo {
                context: "poll".into(),
                source: e,
            });
        }
        for (i, p) in fds.iter().enumerate() {
            if p.revents != 0 {
                self.drain(i, buffers);
            }
        }
        let t = |e: &SourceEvent| match e {
            SourceEvent::Frame(f) => f.t_ns,
            SourceEvent::Drop { t_ns, .. } | SourceEvent::Notice { t_ns, .. } => *t_ns,
            _ => 0,
        };
        self.round.sort_by_key(t);
        Ok(())
    }

    /// Reads everything available on interface `i` into `self.round`, [`BATCH`] frames
    /// per `recvmmsg(2)`: under a burst the socket is emptied with one system call per
    /// batch instead of one per frame (and none to learn that it is empty when a batch
    /// comes back short), which is what lets the recorder drain its queue at least as
    /// fast as candump (tests/vcan, scenario overload).
    fn drain(&mut self, i: usize, b: &mut RecvBuffers) {
        let iface = &mut self.ifaces[i];
        let fd = iface.socket.as_raw_fd();
        loop {
            for k in 0..BATCH {
                b.iov[k] = libc::iovec {
                    iov_base: b.frames[k].as_mut_ptr().cast(),
                    iov_len: CANFD_MTU,
                };
                // SAFETY: mmsghdr is plain data; zeroed is a valid initial state.
                b.msgs[k] = unsafe { std::mem::zeroed() };
                let h = &mut b.msgs[k].msg_hdr;
                h.msg_iov = &mut b.iov[k];
                h.msg_iovlen = 1;
                h.msg_control = b.control[k].as_mut_ptr().cast();
                h.msg_controllen = std::mem::size_of_val(&b.control[k]) as _;
            }
            // SAFETY: every header points into `b`, which lives until the call returns.
            let n = unsafe {
                libc::recvmmsg(
                    fd,
                    b.msgs.as_mut_ptr(),
                    BATCH as libc::c_uint,
                    libc::MSG_DONTWAIT,
                    std::ptr::null_mut(),
                )
            };
            if n < 0 {
                let e = io::Error::last_os_error();
                match e.kind() {
                    io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted => return,
                    _ => {
                        self.round.push(SourceEvent::Notice {
                            t_ns: now_ns(),
                            iface: i as u16,
                            message: format!("{}: receive failed (link down?): {e}", iface.name),
                        });
                        return;
                    }
                }
            }
            let n = n as usize;
            for k in 0..n {
                let len = (b.msgs[k].msg_len as usize).min(CANFD_MTU);
                let (t_ns, drops) = control_of(&b.msgs[k].msg_hdr);
                if let Some(total) = drops
                    && total != iface.drops
                {
                    let dropped = total.wrapping_sub(iface.drops);
                    iface.drops = total;
                    self.round.push(SourceEvent::Drop {
                        t_ns,
                        iface: i as u16,
                        dropped,
                        total,
                    });
                }
                if let Some(f) = parse_kernel_frame(&b.frames[k][..len], t_ns, i as u16) {
                    self.round.push(SourceEvent::Frame(f));
                }
            }
            if n < BATCH {
                return;
            }
        }
    }
}

/// Frames read per `recvmmsg(2)` call at most.
const BATCH: usize = 32;

/// The buffers of one `recvmmsg(2)` call (boxed: 19 KiB), reused from call to call.
struct RecvBuffers {
    frames: [[u8; CANFD_MTU]; BATCH],
    control: [[u64; 64]; BATCH],
    iov: [libc::iovec; BATCH],
    msgs: [libc::mmsghdr; BATCH],
}

impl RecvBuffers {
    fn new() -> Box<RecvBuffers> {
        // SAFETY: all four arrays are plain data (bytes, integers, pointers): zeroed is a
        // valid value; drain sets every pointer before each call.
        Box::new(unsafe { std::mem::zeroed() })
    }
}

/// The receive time (hardware stamp when the driver has one, else the kernel's software
/// stamp, else now) and the socket's drop counter of a message `recvmmsg(2)` filled in.
fn control_of(msg: &libc::msghdr) -> (u64, Option<u32>) {
    let (mut sw, mut hw, mut drops) = (None, None, None);
    // SAFETY: the CMSG_* macros walk the control buffer the kernel filled in, bounded by
    // msg_controllen; data is read unaligned.
    unsafe {
        let mut c = libc::CMSG_FIRSTHDR(msg);
        while !c.is_null() {
            let (level, kind) = ((*c).cmsg_level, (*c).cmsg_type);
            let data = libc::CMSG_DATA(c);
            if level == libc::SOL_SOCKET && kind == libc::SCM_TIMESTAMPNS {
                let ts: libc::timespec = std::ptr::read_unaligned(data.cast());
                sw = Some(ts_ns(&ts));
            } else if level == libc::SOL_SOCKET && kind == libc::SCM_TIMESTAMPING {
                let ts: [libc::timespec; 3] = std::ptr::read_unaligned(data.cast());
                if ts[2].tv_sec != 0 || ts[2].tv_nsec != 0 {
                    hw = Some(ts_ns(&ts[2]));
                }
                if sw.is_none() && (ts[0].tv_sec != 0 || ts[0].tv_nsec != 0) {
                    sw = Some(ts_ns(&ts[0]));
                }
            } else if level == libc::SOL_SOCKET && kind == libc::SO_RXQ_OVFL {
                let v: u32 = std::ptr::read_unaligned(data.cast());
                drops = Some(v);
            }
            c = libc::CMSG_NXTHDR(msg, c);
        }
    }
    (hw.or(sw).unwrap_or_else(now_ns), drops)
}

fn ts_ns(ts: &libc::timespec) -> u64 {
    (ts.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec as u64)
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Parses a kernel `struct can_frame` (16 bytes) or `struct canfd_frame` (72 bytes).
pub fn parse_kernel_frame(bytes: &[u8], t_ns: u64, iface: u16) -> Option<Frame> {
    if bytes.len() != CAN_MTU && bytes.len() != CANFD_MTU {
        return None;
    }
    let can_id = u32::from_ne_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]);
    let len = bytes[4];
    let fd = bytes.len() == CANFD_MTU;
    let mut f = Frame::data(t_ns, iface, 0, &[]);
    f.extended = can_id & CAN_EFF_FLAG != 0;
    f.id = if f.extended {
        can_id & 0x1FFF_FFFF
    } else {
        can_id & 0x7FF
    };
    f.len = len.min(if fd { 64 } else { 8 });
    if can_id & CAN_ERR_FLAG != 0 {
        f.kind = FrameKind::Error;
        f.extended = false;
        f.id = can_id & 0x1FFF_FFFF;
    } else if fd {
        let flags = bytes[5];
        f.kind = FrameKind::Fd {
            brs: flags & 1 != 0,
            esi: flags & 2 != 0,
            fdf: flags & 4 != 0,
        };
    } else if can_id & CAN_RTR_FLAG != 0 {
        f.kind = FrameKind::Remote;
    }
    if !fd && f.len == 8 && (9..=15).contains(&bytes[7]) {
        f.raw_dlc = bytes[7];
    }
    if f.kind != FrameKind::Remote {
        let n = usize::from(f.len);
        f.data[..n].copy_from_slice(&bytes[8..8 + n]);
    }
    Some(f)
}

impl Source for SocketCanSource {
    fn next_event(&mut self) -> Result<Option<SourceEvent>> {
        loop {
            if let Some(e) = self.pending.pop_front() {
                return Ok(Some(e));
            }
            match self.rounds.recv_timeout(self.idle) {
                Ok(Ok(mut round)) => {
                    self.pending.extend(round.drain(..));
                    let _ = self.spares.try_send(round);
                }
                Ok(Err(e)) => return Err(e),
                Err(RecvTimeoutError::Timeout) => return Ok(Some(SourceEvent::Idle)),
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(Error::SocketCan(
                        "the receive thread ended (see the error before)".into(),
                    ));
                }
            }
        }
    }
}

/// Sends frames onto one SocketCAN interface (the virtual stand as a fake bench:
/// `hydrobench-acquire sim --iface vcan0`). Not a source but a [`Sink`]: it lives here
/// with the socket code, and [`hydrobench_store::pipeline::pump`] connects it.
pub struct SocketCanSender {
    socket: CanFdSocket,
    name: String,
}

impl SocketCanSender {
    /// Opens `name` for sending (CAN FD enabled). Errors as [`SocketCanSource::open`].
    pub fn open(name: &str) -> Result<SocketCanSender> {
        let socket = open_by_name(name)?;
        Ok(SocketCanSender {
            socket,
            name: name.to_owned(),
        })
    }

    /// Sends a data or FD frame, waiting while the transmit queue is full (ENOBUFS).
    /// Remote and error frames are refused (a stand does not send them).
    pub fn send(&self, frame: &Frame) -> Result<()> {
        use socketcan::{EmbeddedFrame, ExtendedId, Id, StandardId};
        let id: Id = if frame.extended {
            ExtendedId::new(frame.id).map(Id::Extended)
        } else {
            u16::try_from(frame.id)
                .ok()
                .and_then(StandardId::new)
                .map(Id::Standard)
        }
        .ok_or_else(|| {
            Error::SocketCan(format!("{}: id 0x{:X} out of range", self.name, frame.id))
        })?;
        let bad = || {
            Error::SocketCan(format!(
                "{}: frame 0x{:X} with {} bytes cannot be built",
                self.name, frame.id, frame.len
            ))
        };
        let mut tries = 0u32;
        loop {
            let r = match frame.kind {
                FrameKind::Data => {
                    let f = socketcan::CanDataFrame::new(id, frame.payload()).ok_or_else(bad)?;
                    self.socket.write_frame(&socketcan::CanFrame::Data(f))
                }
                FrameKind::Fd { .. } => {
                    let f = socketcan::CanFdFrame::new(id, frame.payload()).ok_or_else(bad)?;
                    self.socket.write_frame(&f)
                }
                FrameKind::Remote | FrameKind::Error => {
                    return Err(Error::SocketCan(format!(
                        "{}: only data and FD frames are sent, not {:?}",
                        self.name, frame.kind
                    )));
                }
            };
            match r {
                Ok(()) => return Ok(()),
                Err(e) if e.raw_os_error() == Some(libc::ENOBUFS) && tries < 1000 => {
                    tries += 1;
                    std::thread::sleep(std::time::Duration::from_micros(200));
                }
                Err(source) => {
                    return Err(Error::SocketCanIo {
                        context: format!("{}: sending 0x{:X}", self.name, frame.id),
                        source,
                    });
                }
            }
        }
    }
}

impl SocketCanSender {
    /// Receives, on this socket, the frames of others (never its own) whose standard id
    /// matches one of `filters` (`(id, mask)`: `received & mask == id & mask`; extended,
    /// remote and error frames are left out): the virtual CANopen stand hears the master's
    /// NMT and SDO requests with it.
    pub fn listen(&self, filters: &[(u32, u32)]) -> Result<()> {
        let f: Vec<socketcan::CanFilter> = filters
            .iter()
            .map(|&(id, mask)| socketcan::CanFilter::new(id, mask | CAN_EFF_FLAG | CAN_RTR_FLAG))
            .collect();
        self.socket
            .set_filters(&f)
            .map_err(|source| Error::SocketCanIo {
                context: format!("{}: CAN_RAW_FILTER", self.name),
                source,
            })
    }

    /// The next frame [`SocketCanSender::listen`] lets through, waiting at most `timeout`;
    /// `None` when none came. Its `t_ns` is the wall clock when it was read.
    pub fn receive(&self, timeout: std::time::Duration) -> Result<Option<Frame>> {
        use socketcan::{CanAnyFrame, EmbeddedFrame, Frame as _};
        let got = match self.socket.read_frame_timeout(timeout) {
            Ok(f) => f,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                ) =>
            {
                return Ok(None);
            }
            Err(source) => {
                return Err(Error::SocketCanIo {
                    context: format!("{}: receiving", self.name),
                    source,
                });
            }
        };
        let t_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        Ok(match got {
            CanAnyFrame::Normal(f) => {
                let mut frame = Frame::data(t_ns, 0, f.raw_id(), f.data());
                frame.extended = f.is_extended();
                Some(frame)
            }
            _ => None,
        })
    }
}

/// Only the frames go onto the bus; the rest has no place there.
impl Sink for SocketCanSender {
    fn interface(&mut self, _iface: u16, _name: &str) -> Result<()> {
        Ok(())
    }

    fn frame(&mut self, frame: &Frame) -> Result<()> {
        self.send(frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_frames_are_parsed() {
        // struct can_frame: id 0x123 | RTR, len 4 -> remote request of 4 bytes
        let mut b = [0u8; CAN_MTU];
        b[..4].copy_from_slice(&(0x123 | CAN_RTR_FLAG).to_ne_bytes());
        b[4] = 4;
        let f = parse_kernel_frame(&b, 7, 1).expect("16 bytes is a can_frame");
        assert_eq!(
            (f.id, f.kind, f.len, f.payload().len()),
            (0x123, FrameKind::Remote, 4, 0)
        );
        // struct canfd_frame: EFF id 0x18FEEE00, 12 bytes, flags BRS|FDF
        let mut b = [0u8; CANFD_MTU];
        b[..4].copy_from_slice(&(0x18FE_EE00 | CAN_EFF_FLAG).to_ne_bytes());
        b[4] = 12;
        b[5] = 0x05;
        b[8 + 11] = 0xAA;
        let f = parse_kernel_frame(&b, 7, 0).expect("72 bytes is a canfd_frame");
        assert!(f.extended);
        assert_eq!(
            f.kind,
            FrameKind::Fd {
                brs: true,
                esi: false,
                fdf: true
            }
        );
        assert_eq!(f.payload()[11], 0xAA);
        assert!(parse_kernel_frame(&b[..20], 0, 0).is_none());
    }

    #[test]
    fn unknown_interface_is_named() {
        let e = SocketCanSource::open(&["nosuchcan7".into()], SocketCanOptions::default())
            .err()
            .expect("no such interface");
        assert!(
            e.to_string().contains("unknown interface nosuchcan7"),
            "{e}"
        );
    }
}
