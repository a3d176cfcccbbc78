//! The one place where core errors become Python exceptions. The exception classes are
//! defined once, in `trinav/errors.py`, so that they can inherit from both `TrinavError` and
//! `ValueError`; this module looks them up by name.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyType;
use trinav_core::Error;

/// The `trinav.errors` class raised for each core error variant.
fn class_name(e: &Error) -> &'static str {
    match e {
        Error::InvalidInput(_) => "InvalidInputError",
        Error::OutOfGrid(_) => "OutOfGridError",
        Error::Occupied(_) => "OccupiedCellError",
        Error::NoPath(_) => "NoPathError",
        // Only reached without a pending signal error (see `signals.rs`).
        Error::Interrupted => "TrinavError",
    }
}

/// Converts a core error into the matching `trinav.errors` exception.
pub fn to_py(e: Error) -> PyErr {
    Python::attach(|py| {
        let class = py
            .import("trinav.errors")
            .and_then(|m| m.getattr(class_name(&e)))
            .and_then(|c| c.cast_into::<PyType>().map_err(PyErr::from));
        match class {
            Ok(ty) => PyErr::from_type(ty, e.to_string()),
            // Only reachable when `_core` is imported without its package.
            Err(_) => PyValueError::new_err(e.to_string()),
        }
    })
}

/// An `InvalidInputError` for bad array arguments found by the bindings themselves.
pub fn invalid(msg: impl Into<String>) -> PyErr {
    to_py(Error::InvalidInput(msg.into()))
}
