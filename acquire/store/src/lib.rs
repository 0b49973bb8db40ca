//! hydrobench-store: the recording store, MCAP files written and read.
//!
//! The second crate on the data path (bus -> frames and decoded signals -> **MCAP** ->
//! tables): what a recording holds and how it survives a crash. Frames come in through
//! [`pipeline::pump`] from any [`hydrobench_can::source::Source`] and go out through a
//! [`sink::Sink`]; the reader gives them back to the analysis.
//!
//! - [`sink`]: the MCAP sink (raw frames per interface, decoded JSON per message, `run` and
//!   `acquisition` metadata, stand.dbc / stand.toml attachments; chunks compressed on a
//!   writer thread, closed every 500 ms), rotation, counters, the candump sink, and
//!   [`sink::output`] (no file is overwritten unless told to).
//! - [`reader`]: reads a recording back, also an unfinished or damaged one (saying what is
//!   damaged); [`recover`] rewrites a damaged one as a valid indexed file.
//! - [`tare`]: measuring the transducers' zeros at the start of a recording, and its
//!   `tare` metadata record.
//! - [`trigger`]: triggered recording, the spans around a condition or each cycle, each
//!   its own file or marked in one (a [`sink::Sink`] over the file sinks).
//! - [`pipeline`]: the one loop that moves a source's events into a sink.
//!
//! ```
//! use std::collections::BTreeMap;
//! use std::io::Cursor;
//! use hydrobench_can::{decode::Decoder, frame::Frame, stand::StandConfig};
//! use hydrobench_store::reader::read_recording;
//! use hydrobench_store::sink::{McapSink, SinkOptions};
//!
//! let stand = StandConfig::from_toml_str(hydrobench_can::STAND_TOML)?;
//! let decoder = Decoder::new(hydrobench_can::STAND_DBC, &stand)?;
//! let mut sink = McapSink::new(
//!     Cursor::new(Vec::new()),
//!     decoder,
//!     hydrobench_can::STAND_DBC,
//!     hydrobench_can::STAND_TOML,
//!     &BTreeMap::new(),
//!     SinkOptions::default(),
//! )?;
//! sink.add_interface("can0")?;
//! sink.write_frame(&Frame::data(1_000, 0, 0x101, &[0x39, 0x30, 0xF4, 0x01, 0, 0x0F, 0, 0]))?;
//! let bytes = sink.finish()?.into_inner();
//! let rec = read_recording(&bytes)?;
//! assert_eq!(rec.frames.len(), 1);
//! # Ok::<(), hydrobench_store::Error>(())
//! ```
#![warn(missing_docs)]

pub mod pipeline;
pub mod reader;
pub mod recover;
pub mod sink;
pub mod tare;
pub mod trigger;

pub use hydrobench_can::{Error, Result};
