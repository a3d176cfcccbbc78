//! Bindings of `trinav_core::search`.

use crate::errors::to_py;
use crate::grid::PyOccupancyGrid;
use crate::signals::detach;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use trinav_core::{AStarOptions, Heuristic, Method};

fn options(heuristic: &str, method: &str, allow_corner_cutting: bool) -> PyResult<AStarOptions> {
    Ok(AStarOptions {
        heuristic: heuristic.parse::<Heuristic>().map_err(to_py)?,
        method: method.parse::<Method>().map_err(to_py)?,
        allow_corner_cutting,
    })
}

/// What `astar` returns: cells `(n, 2)`, cost (m), expansions, heuristic and method.
type Found<'py> = (Bound<'py, PyArray2<i64>>, f64, usize, &'static str, &'static str);

/// Shortest 8-connected path between cells (by default the fastest exact search for the
/// grid), without the GIL and interruptible by Ctrl-C; returns `(cells (n, 2) int64,
/// cost_m, expanded, heuristic, method)`, the last two naming what ran.
#[pyfunction]
#[pyo3(signature = (grid, start, goal, heuristic = "auto", allow_corner_cutting = false, method = "auto"))]
pub fn astar<'py>(
    py: Python<'py>,
    grid: &PyOccupancyGrid,
    start: (usize, usize),
    goal: (usize, usize),
    heuristic: &str,
    allow_corner_cutting: bool,
    method: &str,
) -> PyResult<Found<'py>> {
    let options = options(heuristic, method, allow_corner_cutting)?;
    let path = detach(py, |cancel| grid.planner.astar_with(start, goal, options, cancel))?;
    let flat: Vec<i64> = path
        .cells
        .iter()
        .flat_map(|&(r, c)| [r as i64, c as i64])
        .collect();
    let cells = Array2::from_shape_vec((path.cells.len(), 2), flat).expect("two entries per cell");
    Ok((
        cells.into_pyarray(py),
        path.cost,
        path.expanded,
        path.heuristic.name(),
        path.method.name(),
    ))
}

/// `(heuristic, method)`: what a search with these options runs on `grid`, each "auto"
/// resolved.
#[pyfunction]
#[pyo3(signature = (grid, heuristic = "auto", allow_corner_cutting = false, method = "auto"))]
pub fn search_choice(
    py: Python<'_>,
    grid: &PyOccupancyGrid,
    heuristic: &str,
    allow_corner_cutting: bool,
    method: &str,
) -> PyResult<(&'static str, &'static str)> {
    let options = options(heuristic, method, allow_corner_cutting)?;
    let (h, m) = py.detach(|| grid.planner.resolve(options));
    Ok((h.name(), m.name()))
}
