//! Sources of CAN frames. A source yields timestamped frames in order, reports
//! events (new interface, kernel drops, skipped lines, notices) and says when the
//! stream ended; it knows nothing of sinks.
//!
//! Every source passes the shared conformance test in `acquire/tests/source_conformance.rs`
//! (ordered timestamps, every input accounted for, end of stream reported and sticky).
//! A recording played back ([`RecordingSource`]) is one more; the virtual stands
//! (`hydrobench_stand::virtual_stand`) implement [`Source`] too. The traits are
//! `hydrobench_can::source`'s, re-exported here.

mod candump;
pub mod canopen;
mod recording;
pub mod socketcan;

pub use self::candump::CandumpSource;
pub use self::recording::RecordingSource;
pub use self::socketcan::{SocketCanOptions, SocketCanSource};
pub use hydrobench_can::source::{Bus, Source, SourceEvent};
