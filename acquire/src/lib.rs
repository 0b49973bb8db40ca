//! hydrobench-acquire: the recorder on the bench PC, CAN bus -> MCAP.
//!
//! The crate that does the acquisition's I/O (bus -> frames -> **the recorder** -> MCAP):
//! its sources, the live view and the `hydrobench-acquire` binary. It links neither
//! polars nor plotters nor the stand twin's physics, so it builds and runs on a small
//! bench PC.
//!
//! - [`source`]: the recorder's sources: SocketCAN with its receive thread, a candump log,
//!   a recording played back, and the CANopen master-lite on any bus
//!   ([`source::canopen`]); each is a [`hydrobench_can::source::Source`].
//! - [`live`]: watching a recording while it is written: the Foxglove WebSocket protocol
//!   and a live page on one port, fed by the MCAP sink through a `sink::Tap`.
//! - [`cycles_live`]: the live cycle watch: each cycle analysed when it ends, with the
//!   code of `hydrobench analyse` (`hydrobench-cycles`), written on `/cycles` and shown
//!   on the live page.
//! - [`command`]: the command-line parts that `hydrobench-acquire` and `hydrobench-sim`
//!   share (the stand files, the run metadata, the flags that make a file sink, progress).
//!
//! The byte-level protocols ([`decode`], [`canopen`], ...) are `hydrobench-can`'s and the
//! recording store ([`sink`], [`reader`], ...) is `hydrobench-store`'s; both are
//! re-exported here under their old paths.
//!
//! ```
//! use hydrobench_acquire::{decode::Decoder, frame::Frame, stand::{Role, StandConfig}};
//!
//! let stand = StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML)?;
//! let decoder = Decoder::new(hydrobench_acquire::STAND_DBC, &stand)?;
//! // PressuresBoom (0x101): P_Piston = raw 0x3039 = 12345 * 0.001 MPa, little-endian.
//! let frame = Frame::data(0, 0, 0x101, &[0x39, 0x30, 0xF4, 0x01, 0, 0x0F, 0, 0]);
//! let mut piston = None;
//! decoder.decode(&frame, &mut |s| if s.role == Some(Role::PPiston) { piston = Some(s.value) });
//! assert!((piston.unwrap_or_default() - 12.345).abs() < 1e-9);
//! # Ok::<(), hydrobench_acquire::Error>(())
//! ```
#![warn(missing_docs)]

/// `eprintln!` that cannot panic: a message for a closed stderr is dropped, the command
/// goes on and its exit code says how it ended.
#[macro_export]
macro_rules! status {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

pub mod command;
pub mod cycles_live;
pub mod live;
pub mod source;

pub use hydrobench_can::{
    Error, Result, STAND_DBC, STAND_TOML, calibration, candump, canopen, decode, encode, frame,
    stand,
};
pub use hydrobench_store::{pipeline, reader, recover, sink, tare};
