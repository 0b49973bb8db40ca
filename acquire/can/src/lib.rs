//! hydrobench-can: the CAN protocols of the test stand, byte level, no I/O.
//!
//! The first crate on the data path (bus -> **frames and decoded signals** -> MCAP ->
//! tables): what a frame is and what it means, as functions of bytes, so that every part
//! is unit-tested and fuzzed without a bench.
//!
//! - [`frame`]: a timestamped CAN / CAN FD frame; [`candump`]: the `candump -l` text
//!   format, parsed and written.
//! - [`decode`]: a DBC (the stand's, or a foreign one decoded as cantools decodes it) turns
//!   a frame into [`decode::Sample`]s in engineering units, flagged when a J1939 message
//!   says error/not available, the value is out of range or a multiplexor value unknown;
//!   [`encode`] is its inverse.
//! - [`stand`]: stand.toml, mapping DBC signals (or CANopen objects) to the trace roles
//!   (`p_piston`, `phi`, ...); [`calibration`]: a transducer's conversion after the DBC
//!   scaling.
//! - [`canopen`]: CiA 301 services (NMT, SDO, EMCY), object dictionaries, EDS/DCF files
//!   (CiA 306), PDO mappings and the master-lite's state machines.
//! - [`source`]: the [`source::Source`] and [`source::Bus`] traits every frame source
//!   implements (the sources themselves do I/O and live in the recorder and the virtual
//!   stands).
//! - [`Error`]: the one error of the acquisition crates.
//!
//! ```
//! use hydrobench_can::{decode::Decoder, frame::Frame, stand::{Role, StandConfig}};
//!
//! let stand = StandConfig::from_toml_str(hydrobench_can::STAND_TOML)?;
//! let decoder = Decoder::new(hydrobench_can::STAND_DBC, &stand)?;
//! // PressuresBoom (0x101): P_Piston = raw 0x3039 = 12345 * 0.001 MPa, little-endian.
//! let frame = Frame::data(0, 0, 0x101, &[0x39, 0x30, 0xF4, 0x01, 0, 0x0F, 0, 0]);
//! let mut piston = None;
//! decoder.decode(&frame, &mut |s| if s.role == Some(Role::PPiston) { piston = Some(s.value) });
//! assert!((piston.unwrap_or_default() - 12.345).abs() < 1e-9);
//! # Ok::<(), hydrobench_can::Error>(())
//! ```
#![warn(missing_docs)]

pub mod calibration;
pub mod candump;
pub mod canopen;
pub mod decode;
pub mod encode;
mod error;
pub mod frame;
pub mod source;
pub mod stand;

pub use error::{Error, Result};

/// The repository's `data/stand.dbc`, embedded as the default stand description.
pub const STAND_DBC: &str = include_str!("../../../data/stand.dbc");
/// The repository's `data/stand.toml`, embedded as the default role mapping.
pub const STAND_TOML: &str = include_str!("../../../data/stand.toml");
