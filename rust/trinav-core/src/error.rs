//! The one error type of the core. Every fallible public function returns [`Result`]; the
//! bindings map each variant to one Python exception class in a single place.

use std::fmt;

/// What went wrong, with a message that names the offending value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Error {
    /// A value outside its domain: NaN or infinite, a negative radius, a non-positive
    /// resolution, an unstable time step, mismatched lengths, an empty grid.
    InvalidInput(String),
    /// A world point that lies outside the grid.
    OutOfGrid(String),
    /// A start or goal cell that is occupied (after inflation).
    Occupied(String),
    /// The goal cannot be reached from the start.
    NoPath(String),
    /// The caller stopped a long loop through its [`crate::cancel::Cancel`].
    Interrupted,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidInput(m) | Error::OutOfGrid(m) | Error::Occupied(m) | Error::NoPath(m) => {
                f.write_str(m)
            }
            Error::Interrupted => f.write_str("interrupted"),
        }
    }
}

impl std::error::Error for Error {}

/// Result alias used by the whole core.
pub type Result<T> = std::result::Result<T, Error>;

/// Fails with [`Error::InvalidInput`] unless `value` is finite.
pub(crate) fn check_finite(what: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::InvalidInput(format!("{what} must be finite, got {value}")))
    }
}

/// Fails with [`Error::InvalidInput`] unless `value` is finite and >= 0.
pub(crate) fn check_non_negative(what: &str, value: f64) -> Result<()> {
    check_finite(what, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidInput(format!("{what} must be >= 0, got {value}")))
    }
}

/// Fails with [`Error::InvalidInput`] unless `value` is finite and strictly positive.
pub(crate) fn check_positive(what: &str, value: f64) -> Result<()> {
    check_finite(what, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidInput(format!("{what} must be > 0, got {value}")))
    }
}
