//! Bindings of `trinav_core::simplify`.

use crate::arrays::rows;
use crate::errors::{invalid, to_py};
use crate::grid::PyOccupancyGrid;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

/// Indices (int64) of the path cells `(n, 2)` kept by the collision-aware RDP.
#[pyfunction]
pub fn simplify_cells<'py>(
    py: Python<'py>,
    grid: &PyOccupancyGrid,
    cells: PyReadonlyArray2<'py, i64>,
    epsilon: f64,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let raw: &[[i64; 2]] = rows("cells", &cells)?;
    let (n_rows, n_cols) = (grid.grid().rows(), grid.grid().cols());
    // Copied before the GIL is released; negative cells get the core's out-of-grid message.
    let cells: Vec<(usize, usize)> = raw
        .iter()
        .enumerate()
        .map(|(i, &[r, c])| {
            let ok = |v: i64| usize::try_from(v).ok();
            ok(r).zip(ok(c)).ok_or_else(|| {
                invalid(format!(
                    "path cell {i} ({r}, {c}) is outside the {n_rows} x {n_cols} grid"
                ))
            })
        })
        .collect::<PyResult<_>>()?;
    let keep = py
        .detach(|| trinav_core::simplify_cells(grid.grid(), &cells, epsilon))
        .map_err(to_py)?;
    Ok(keep
        .into_iter()
        .map(|k| k as i64)
        .collect::<Vec<_>>()
        .into_pyarray(py))
}

/// Whether the segment between the centres of cells `a` and `b` touches only free cells.
#[pyfunction]
pub fn segment_is_free(grid: &PyOccupancyGrid, a: (usize, usize), b: (usize, usize)) -> bool {
    trinav_core::segment_is_free(grid.grid(), a, b)
}
