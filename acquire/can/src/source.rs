//! The vocabulary of frame sources: a [`Source`] yields timestamped frames in order,
//! reports events (new interface, kernel drops, skipped lines, notices) and says when the
//! stream ended; it knows nothing of sinks. A [`Bus`] is a source that can also send.
//!
//! The sources themselves live where their I/O does: the recorder's SocketCAN, candump
//! and recording sources (`hydrobench_can::source`), the virtual stands
//! (`hydrobench_stand::virtual_stand`). Every one passes the shared conformance test
//! (`acquire/tests/source_conformance.rs`: ordered timestamps, every input
//! accounted for, end of stream reported and sticky).

use crate::Result;
use crate::frame::Frame;

/// What a source hands out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SourceEvent {
    /// A new interface: frames with `iface` come from `name`. Sent before its first frame.
    Interface {
        /// Index used by [`Frame::iface`].
        iface: u16,
        /// Interface name.
        name: String,
    },
    /// A frame.
    Frame(Frame),
    /// The kernel dropped frames (SO_RXQ_OVFL delta, or a candump DROPCOUNT line).
    Drop {
        /// Time of the report \[ns\] (the last frame's time for candump logs).
        t_ns: u64,
        /// Interface index.
        iface: u16,
        /// Frames dropped since the previous report.
        dropped: u32,
        /// Total drops on this socket.
        total: u32,
    },
    /// A malformed input line was skipped (only when the source was told to skip).
    BadLine {
        /// 1-based line number.
        line: u64,
        /// Why it was rejected.
        reason: String,
    },
    /// Something worth logging that is not a frame (e.g. an interface went down).
    Notice {
        /// Time \[ns\].
        t_ns: u64,
        /// Interface index.
        iface: u16,
        /// What happened.
        message: String,
    },
    /// Nothing arrived for a while (live sources); a chance to flush and check for stop.
    Idle,
}

/// A stream of frames and events.
pub trait Source {
    /// The next event, `Ok(None)` at the end of the stream (and on every call after it).
    fn next_event(&mut self) -> Result<Option<SourceEvent>>;

    /// How far the source got, in its own unit (bytes read for logs, frames sent for the
    /// virtual stand; 0 when it cannot tell), for progress bars.
    fn position(&self) -> u64 {
        0
    }

    /// The source's own counters for the recording's `acquisition` record (the CANopen
    /// nodes lost, restarted, ...), when it keeps any.
    fn acquisition(&self) -> Option<std::collections::BTreeMap<String, String>> {
        None
    }
}

/// A source that can also send: a bus the recorder talks on (the CANopen master's NMT and
/// SDO requests). What it sends comes back as frames of the source when the bus loops
/// them back (SocketCAN does; the virtual CANopen stand does), so the recording holds
/// the master's own traffic too.
pub trait Bus: Source {
    /// Sends `frame` onto the bus now (its `t_ns` is ignored).
    fn transmit(&mut self, frame: &Frame) -> Result<()>;

    /// The bus's clock \[ns since the Unix epoch\]: the wall clock on a real bus, the
    /// simulated time on a virtual one. Time-outs (SDO, heartbeat) are kept on it.
    fn now_ns(&self) -> u64;
}
