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
    /// A copy of this error with the same variant and fields, for the other cases of a
    /// sweep that share its cause (`Error` is not `Clone` because `std::io::Error` is not:
    /// an I/O error is copied as its kind and message).
    pub fn duplicate(&self) -> Error {
        match self {
            Error::InvalidInput(m) => Error::InvalidInput(m.clone()),
            Error::NotConverged {
                solver,
                iterations,
                residual,
                tolerance,
            } => Error::NotConverged {
                solver: solver.clone(),
                iterations: *iterations,
                residual: *residual,
                tolerance: *tolerance,
            },
            Error::Numerical(m) => Error::Numerical(m.clone()),
            Error::Io { path, source } => Error::Io {
                path: path.clone(),
                source: std::io::Error::new(source.kind(), source.to_string()),
            },
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicate_keeps_the_variant_and_the_message() {
        let errors = [
            Error::invalid("bad radius"),
            Error::NotConverged {
                solver: "CG".into(),
                iterations: 7,
                residual: 1.5e-3,
                tolerance: 1e-8,
            },
            Error::numerical("singular"),
            Error::io(
                "/tmp/x.csv",
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            ),
        ];
        for e in &errors {
            let d = e.duplicate();
            assert_eq!(d.to_string(), e.to_string());
            assert_eq!(std::mem::discriminant(&d), std::mem::discriminant(e));
        }
        match errors[1].duplicate() {
            Error::NotConverged {
                iterations,
                residual,
                ..
            } => assert!(iterations == 7 && residual == 1.5e-3),
            other => panic!("{other}"),
        }
        match errors[3].duplicate() {
            Error::Io { source, .. } => assert_eq!(source.kind(), std::io::ErrorKind::NotFound),
            other => panic!("{other}"),
        }
    }
}
