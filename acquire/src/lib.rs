//! hydrobench-acquire: CAN frames from the test stand -> decoded signals -> MCAP.
//!
//! The data path, one module per arrow:
//!
//! - [`source`]: a [`source::Source`] yields timestamped [`frame::Frame`]s (candump
//!   logs, SocketCAN, the [`virtual_stand`] that turns a model trace into the frames a
//!   real stand sends) and events such as kernel drops.
//! - [`decode`]: the stand's DBC (or a foreign one, decoded as cantools decodes it) turns
//!   a frame into [`decode::Sample`]s in engineering units, flagged when a J1939 message
//!   says error/not available, the value is out of range or a multiplexor value unknown;
//!   [`stand`] maps DBC signals to the trace roles (`p_piston`, `phi`, ...).
//! - [`sink`]: a [`sink::Sink`] takes the events: the MCAP sink writes raw frames,
//!   decoded signals, metadata and the stand files into a file with chunks closed every
//!   500 ms (others write a candump log or send onto a bus); [`reader`] reads a recording
//!   back (also unfinished files, saying what is damaged), [`recover`] rewrites a damaged
//!   one as a valid indexed file.
//! - [`pipeline`]: the one loop that moves a source's events into a sink.
//! - [`live`]: watching a recording while it is written: the Foxglove WebSocket protocol
//!   and a live page on one port, fed by the MCAP sink through a [`sink::Tap`].
//! - [`encode`]: the inverse of [`decode`] (value -> quantised raw -> payload).
//! - [`candump`]: the `candump -l` text format, parsed and written byte-level.
//!
//! Byte-level code ([`candump`], [`decode`], the MCAP mapping) does no I/O.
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

pub mod calibration;
pub mod candump;
pub mod canopen;
pub mod decode;
pub mod encode;
pub mod frame;
pub mod live;
pub mod pipeline;
pub mod reader;
pub mod recover;
pub mod sink;
pub mod source;
pub mod stand;
pub mod tare;
pub mod twin;

pub use source::virtual_stand;

/// The repository's `data/stand.dbc`, embedded as the default stand description.
pub const STAND_DBC: &str = include_str!("../../data/stand.dbc");
/// The repository's `data/stand.toml`, embedded as the default role mapping.
pub const STAND_TOML: &str = include_str!("../../data/stand.toml");

/// Everything that can go wrong in this crate; messages carry the evidence, and an error
/// that has a cause (the OS error of a file or socket, the MCAP crate's error) carries it as
/// its [`source`](std::error::Error::source): print the chain (`{:#}` of `anyhow`).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A candump line was rejected.
    #[error("candump line {line}, {reason}")]
    Candump {
        /// 1-based line number.
        line: u64,
        /// The column and what was expected there.
        reason: String,
    },
    /// `stand.toml` is invalid or does not fit the DBC.
    #[error("stand.toml: {0}")]
    Stand(String),
    /// The DBC is inconsistent or does not fit what this crate decodes.
    #[error("DBC: {0}")]
    Dbc(String),
    /// The DBC text does not parse (the parser's error says where).
    #[error("DBC")]
    DbcSyntax(#[from] can_dbc::DbcError),
    /// The MCAP library failed (its I/O errors hold the OS error, e.g. "No space left on
    /// device", in their source).
    #[error("MCAP")]
    Mcap(#[from] mcap::McapError),
    /// A recording is not what this crate writes, or is damaged beyond reading.
    #[error("recording: {0}")]
    Recording(String),
    /// A fault to inject is not `ROLE:FROM..TO[:error|na]` (see
    /// [`virtual_stand::InjectedFault`]).
    #[error("{reason} (expected ROLE:FROM..TO[:error|na], e.g. p_piston:10..12:error)")]
    FaultSpec {
        /// What is wrong with it.
        reason: String,
    },
    /// A tare was refused or cannot be set up (the message names the role and the figure).
    #[error("tare refused: {0}")]
    Tare(String),
    /// SocketCAN is unavailable or refused what was asked.
    #[error("SocketCAN: {0}")]
    SocketCan(String),
    /// A SocketCAN call failed.
    #[error("SocketCAN: {context}")]
    SocketCanIo {
        /// The interface and the call (`vcan0: SO_RXQ_OVFL`).
        context: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Opening, reading or writing a file (or a stream) failed.
    #[error("{context}")]
    File {
        /// What was done to which file (`opening run.log`, `reading candump line 7`).
        context: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The stand twin's parameters, condition or run are wrong (`file` names the file or
    /// the option).
    #[error("{file}: {reason}")]
    Twin {
        /// The file or option.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// The paper's model failed (a virtual stand running the model as its plant).
    #[error(transparent)]
    Model(#[from] hydrobench_model::Error),
    /// An output file exists: it is left as it was (`--force` overwrites it; a pattern
    /// such as `--out 'run-{date}-{n}.mcap'` names each run anew, see
    /// [`sink::output`]).
    #[error(
        "{} exists: refusing to overwrite it (--force overwrites it; --out 'run-{{date}}-{{n}}.mcap' names each run anew)",
        path.display()
    )]
    Exists {
        /// The file.
        path: std::path::PathBuf,
    },
    /// An I/O error (the caller adds the path).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A `--live` address is not `PORT` or `ADDR:PORT`.
    #[error("{0}")]
    Live(String),
    /// The live server could not listen (port in use, address not on this machine).
    #[error("{context}")]
    LiveIo {
        /// The address and what was done.
        context: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// `source` with what was done to which file (see [`Error::File`]).
    pub(crate) fn file(context: impl Into<String>, source: std::io::Error) -> Error {
        Error::File {
            context: context.into(),
            source,
        }
    }

    /// The kind of the first I/O error in this error's chain, if there is one (a closed
    /// pipe is [`std::io::ErrorKind::BrokenPipe`]).
    pub fn io_kind(&self) -> Option<std::io::ErrorKind> {
        let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(self);
        while let Some(e) = cause {
            if let Some(io) = e.downcast_ref::<std::io::Error>() {
                return Some(io.kind());
            }
            if let Some(Error::Io(io)) = e.downcast_ref::<Error>() {
                return Some(io.kind());
            }
            cause = e.source();
        }
        None
    }
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
