//! NumPy <-> slice conversions shared by the binding modules.

use crate::errors::invalid;
use numpy::{PyReadonlyArray, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// A C-contiguous view of `a` whose last axis has length `N`, as `&[[T; N]]`.
pub fn rows<'a, T: numpy::Element, const N: usize, D: numpy::ndarray::Dimension>(
    what: &str,
    a: &'a PyReadonlyArray<'_, T, D>,
) -> PyResult<&'a [[T; N]]> {
    let shape = a.shape();
    if shape.last() != Some(&N) {
        return Err(invalid(format!(
            "{what} must have a last axis of length {N}, got shape {shape:?}"
        )));
    }
    let flat = a
        .as_slice()
        .map_err(|_| invalid(format!("{what} must be a C-contiguous array")))?;
    let (chunks, rest) = flat.as_chunks::<N>();
    debug_assert!(rest.is_empty());
    Ok(chunks)
}
