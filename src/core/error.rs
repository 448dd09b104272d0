//! The crate's error type: every failure a user can cause or a solver can meet.

use thiserror::Error;

/// Errors returned by every stage of the pipeline.
///
/// Bad input is reported as [`Error::InvalidInput`] with a one-line message; a solver
/// that stops before its tolerance is met returns [`Error::NotConverged`] (never a value).
#[derive(Debug, Error)]
pub enum Error {
    /// A parameter or an input file is out of its domain.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// An iterative solver reached its iteration limit.
    #[error("{solver} did not converge: residual {residual:.3e} after {iterations} iterations (tolerance {tolerance:.1e})")]
    NotConverged {
        solver: String,
        iterations: usize,
        residual: f64,
        tolerance: f64,
    },
    /// A numerical failure (singular system, non-finite value, factorization failure).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::InvalidInput`].
    pub fn invalid(msg: impl Into<String>) -> Self {
        Error::InvalidInput(msg.into())
    }
    /// Shorthand for [`Error::Numerical`].
    pub fn numerical(msg: impl Into<String>) -> Self {
        Error::Numerical(msg.into())
    }
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}

/// Checks that `value` is finite and strictly positive.
pub fn require_positive(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(format!(
            "{name} must be finite and > 0, got {value}"
        )))
    }
}
