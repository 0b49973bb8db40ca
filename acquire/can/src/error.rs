//! The error of the acquisition crates.
//!
//! `hydrobench-can`, `hydrobench-store`, the recorder and the virtual stands share this one
//! enum (each re-exports it as its `Error`): their traits ([`crate::source::Source`],
//! `hydrobench_store::sink::Sink`, [`crate::source::Bus`]) carry errors from one crate into
//! the next (a SocketCAN source's error through the pump of the store, a virtual stand's
//! model failure into a recording), and a caller matches one type (a refused tare, an
//! existing output, a closed pipe) wherever it arose. Each variant names what failed.

/// Everything that can go wrong in the acquisition crates; messages carry the evidence, and an error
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
    /// device", in their source). Kept boxed so that this crate does not depend on the
    /// MCAP library: the recording store wraps it with [`Error::mcap`].
    #[error("MCAP")]
    Mcap(#[source] Box<dyn std::error::Error + Send + Sync + 'static>),
    /// A recording is not what this crate writes, or is damaged beyond reading.
    #[error("recording: {0}")]
    Recording(String),
    /// A fault to inject is not `ROLE:FROM..TO[:error|na]` (see
    /// `hydrobench_stand::virtual_stand::InjectedFault`).
    #[error("{reason} (expected ROLE:FROM..TO[:error|na], e.g. p_piston:10..12:error)")]
    FaultSpec {
        /// What is wrong with it.
        reason: String,
    },
    /// A tare was refused or cannot be set up (the message names the role and the figure).
    #[error("tare refused: {0}")]
    Tare(String),
    /// A recording trigger (`--trigger`, `--pre`, `--post`) that does not parse or does not
    /// fit the stand (the message names the word and what was expected).
    #[error("trigger: {0}")]
    Trigger(String),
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
    /// `hydrobench_store::sink::output`).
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
    pub fn file(context: impl Into<String>, source: std::io::Error) -> Error {
        Error::File {
            context: context.into(),
            source,
        }
    }

    /// The error of reading the file `path` ([`Error::File`] with `reading PATH`).
    pub fn reading(path: &std::path::Path, source: std::io::Error) -> Error {
        Error::file(format!("reading {}", path.display()), source)
    }

    /// An error of the MCAP library (see [`Error::Mcap`]).
    pub fn mcap(e: impl std::error::Error + Send + Sync + 'static) -> Error {
        Error::Mcap(Box::new(e))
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
