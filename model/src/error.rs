//! The crate's one error type.

/// Everything that can go wrong in this crate; messages carry the evidence (key, expected vs
/// found, time and state of a failed integration).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A TOML document that does not parse (syntax, or a field of the wrong type).
    #[error("{what}")]
    Toml {
        /// What was being read ("parameters", "scenario").
        what: &'static str,
        /// The parser's error (its message names line and column).
        #[source]
        source: toml::de::Error,
    },
    /// A parameter key the model needs is not in the file.
    #[error("parameter {key:?} is missing (expected unit {unit:?}: {meaning})")]
    MissingKey {
        /// The key.
        key: &'static str,
        /// The unit it must be given in.
        unit: &'static str,
        /// What the parameter is.
        meaning: &'static str,
    },
    /// A parameter key the model does not know (a typo would otherwise be ignored silently).
    #[error("unknown parameter {key:?}; known keys are {known}")]
    UnknownKey {
        /// The key found.
        key: String,
        /// The known keys, comma-separated.
        known: String,
    },
    /// A parameter given in another unit than the one the model expects.
    #[error("parameter {key:?} has unit {found:?}, expected {expected:?}")]
    WrongUnit {
        /// The key.
        key: String,
        /// The unit expected.
        expected: &'static str,
        /// The unit found.
        found: String,
    },
    /// A non-physical or out-of-range value.
    #[error("parameter {key:?} = {value}: {reason}")]
    BadValue {
        /// The key (or scenario field).
        key: String,
        /// The offending value.
        value: f64,
        /// Why it is rejected, with the limit.
        reason: String,
    },
    /// An invalid scenario field.
    #[error("scenario field {field:?}: {reason}")]
    Scenario {
        /// The field.
        field: String,
        /// What is wrong, with the value found.
        reason: String,
    },
    /// The paper's explicit scheme blew up: the step is too large.
    #[error(
        "the paper's scheme diverged at t = {t_s:.4} s with step h = {h_s:e} s ({state}); \
         the linearised explicit step is stable for h below {h_stable_s:.2e} s here"
    )]
    Diverged {
        /// Time of detection \[s\].
        t_s: f64,
        /// Step used \[s\].
        h_s: f64,
        /// The offending state.
        state: String,
        /// Largest stable step of the linearisation at the last finite state \[s\].
        h_stable_s: f64,
    },
    /// The adaptive solver could not meet its tolerance.
    #[error("adaptive solver failed at t = {t_s:.6} s: {reason}")]
    SolverFailed {
        /// Time of failure \[s\].
        t_s: f64,
        /// Why (step underflow, singular matrix, too many steps), with numbers.
        reason: String,
    },
    /// A motion that does not reach its target angle within the allowed time.
    #[error(
        "{phase} did not reach phi = {target_rad:.4} rad within {max_s} s (phi = {phi_rad:.4} rad at the end)"
    )]
    TargetNotReached {
        /// "lift" or "lower".
        phase: &'static str,
        /// The target angle \[rad\].
        target_rad: f64,
        /// The time allowed \[s\].
        max_s: f64,
        /// The angle reached \[rad\].
        phi_rad: f64,
    },
    /// The simulation left the physical state space: the boom cylinder went more than
    /// [`crate::scenario::STOP_OVERTRAVEL_M`] past an end stop (the stops' contact holds a
    /// physical parameter set well within it).
    #[error(
        "the model left its physical state space at t = {t_s:.3} s: boom cylinder length {s_m:.4} m, more than 0.01 m past its end stops [{min_m}, {max_m}] m (phi = {phi_rad:.4} rad)"
    )]
    OutOfStroke {
        /// Time \[s\].
        t_s: f64,
        /// Cylinder length \[m\].
        s_m: f64,
        /// Shortest length \[m\].
        min_m: f64,
        /// Longest length \[m\].
        max_m: f64,
        /// Boom angle \[rad\].
        phi_rad: f64,
    },
    /// A run-metadata value that does not parse (`bench::RunMeta`).
    #[error("run metadata {key} = {value:?}, expected {expected}")]
    RunMeta {
        /// The key.
        key: &'static str,
        /// The value found.
        value: String,
        /// What the key takes.
        expected: &'static str,
    },
    /// A fit that cannot be set up or run (unknown free parameter, missing column, too few
    /// residuals).
    #[error("fit: {0}")]
    Fit(String),
    /// A recorded cycle that the fit or the replay could not simulate.
    #[error("fit: {label}")]
    FitCycle {
        /// The cycle's label ("run.mcap cycle 3").
        label: String,
        /// Why its simulation failed.
        #[source]
        source: Box<Error>,
    },
    /// Levenberg-Marquardt gave up: the model failed at every point it tried.
    #[error("fit: the fit stopped")]
    FitStopped {
        /// The last failure of the model (a trial point's simulation).
        #[source]
        source: Option<Box<Error>>,
    },
    /// The data cannot tell two free parameters apart (found on the fit's first Jacobian,
    /// with [`crate::fit::FitOptions::stop_if_correlated`]): the verdict carries the
    /// combination the data determine, its value, and what data would separate the two. No
    /// estimate of either parameter alone is made.
    #[error("fit: {0}")]
    NotIdentifiable(Box<crate::fit::NotIdentifiable>),
    /// Reading a file failed. The message is the OS error alone: the caller names the file
    /// (as for every error of a file's contents), so that the path is said once.
    #[error("{cause}")]
    Io {
        /// The file.
        path: String,
        /// The cause (part of the message, so not a `source` to be printed again).
        cause: std::io::Error,
    },
}

impl Error {
    /// True when the model failed on valid input: a simulation that diverged, that the
    /// adaptive solver could not carry on, that left the physical state space, or a fit that
    /// stopped on such failures. A check reports these as a failure of the model against
    /// the data (exit 1), not as bad input.
    pub fn is_model_failure(&self) -> bool {
        match self {
            Error::Diverged { .. } | Error::SolverFailed { .. } | Error::OutOfStroke { .. } => true,
            Error::FitCycle { source, .. } => source.is_model_failure(),
            Error::FitStopped { .. } => true,
            _ => false,
        }
    }
}

/// This crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

/// The text of the file at `path` (a parameter file, a scenario).
pub(crate) fn read_text(path: &std::path::Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|cause| Error::Io {
        path: path.display().to_string(),
        cause,
    })
}

/// `text` parsed as TOML into `T`; `what` names the document in the error.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    what: &'static str,
    text: &str,
) -> Result<T> {
    toml::from_str(text).map_err(|source| Error::Toml { what, source })
}
