//! The errors of building and running a simulation, typed end to end; the CLI and the wasm
//! package format them.

use crate::config::InputError;
use crate::integrate::IntegrationError;
use crate::observe::ObserveError;
use std::fmt;
use thiserror::Error;

/// Everything wrong with an input, each at its line and column. `source` names the input
/// (the file) when it has a name; `Display` prints one `SOURCE:LINE:COL: message` per line
/// (line 0, a model built in code, prints no position).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InputErrors {
    /// The file the errors are in, when the input came from one.
    pub source: Option<String>,
    /// The errors, in input order.
    pub errors: Vec<InputError>,
}

impl InputErrors {
    /// Errors of an unnamed input.
    pub fn new(errors: Vec<InputError>) -> Self {
        InputErrors { source: None, errors }
    }

    /// The same errors, attributed to the input called `source`.
    pub fn in_source(mut self, source: impl Into<String>) -> Self {
        self.source = Some(source.into());
        self
    }
}

/// The errors as a slice: `errors.len()`, `errors[0].message`, `for e in errors.iter()`.
impl std::ops::Deref for InputErrors {
    type Target = [InputError];
    fn deref(&self) -> &[InputError] {
        &self.errors
    }
}

impl From<Vec<InputError>> for InputErrors {
    fn from(errors: Vec<InputError>) -> Self {
        InputErrors::new(errors)
    }
}

impl fmt::Display for InputErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, e) in self.errors.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            // Line 0: the problem has no place in a file (a model built in code).
            match (&self.source, e.span.line) {
                (Some(s), 0) => write!(f, "{s}: {}", e.message)?,
                (None, 0) => write!(f, "{}", e.message)?,
                (Some(s), _) => write!(f, "{s}:{}:{}: {}", e.span.line, e.span.col, e.message)?,
                (None, _) => write!(f, "{}:{}: {}", e.span.line, e.span.col, e.message)?,
            }
        }
        Ok(())
    }
}

impl std::error::Error for InputErrors {}

/// Why a run, or an `advance_to`, did not reach its time.
#[derive(Debug, Error)]
pub enum RunError {
    /// The integrator failed: the time reached, the reason and the statistics so far.
    #[error(transparent)]
    Integration(#[from] IntegrationError),
    /// An observer could not write (the run stops there).
    #[error(transparent)]
    Observer(#[from] ObserveError),
    /// `advance_to` was asked for a time outside the simulated interval.
    #[error("time {t} is outside the simulation's interval [{t_now}, {t_end}]")]
    OutsideInterval {
        /// The time asked for.
        t: f64,
        /// The time the simulation has reached.
        t_now: f64,
        /// `<Timing TEnd>`.
        t_end: f64,
    },
    /// An event was added after the run started (the root search starts with the run).
    #[error("event '{name}' was added after the run started: add events before the first advance")]
    EventAfterStart {
        /// The event's name.
        name: String,
    },
    /// An event's action names an object, end or parameter that does not exist, cannot part
    /// or cannot change.
    #[error("{message}")]
    EventTarget {
        /// What is wrong, with the event's name.
        message: String,
    },
    /// A checkpoint could not be stored (the run stops there; the last stored one stays).
    #[error("cannot store the checkpoint at t = {t}: {source}")]
    Checkpoint {
        /// The time of the checkpoint.
        t: f64,
        /// What the sink reported.
        #[source]
        source: std::io::Error,
    },
}

/// Any failure of the library's front door: reading, building or running a simulation.
#[derive(Debug, Error)]
pub enum Error {
    /// The input is invalid (every problem, located).
    #[error(transparent)]
    Input(#[from] InputErrors),
    /// The input file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// What the system reported.
        #[source]
        source: std::io::Error,
    },
    /// The run failed.
    #[error(transparent)]
    Run(#[from] RunError),
}

impl From<IntegrationError> for Error {
    fn from(e: IntegrationError) -> Self {
        Error::Run(RunError::Integration(e))
    }
}
