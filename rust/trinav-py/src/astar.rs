//! Bindings of `trinav_core::search`.

use crate::errors::to_py;
use crate::grid::{PyCostGrid, PyOccupancyGrid};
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
    Ok((
        cell_array(py, &path.cells),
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

/// Cheapest 8-connected path between cells of a cost grid for the step cost weighted by
/// `cost_weight` (`trinav_core::search::CostPlanner`), without the GIL and interruptible
/// by Ctrl-C; returns `(cells (n, 2) int64, cost_m, expanded)`.
#[pyfunction]
pub fn cost_astar<'py>(
    py: Python<'py>,
    grid: &PyCostGrid,
    start: (usize, usize),
    goal: (usize, usize),
    cost_weight: f64,
) -> PyResult<(Bound<'py, PyArray2<i64>>, f64, usize)> {
    let path = detach(py, |cancel| {
        grid.planner.astar_with(start, goal, cost_weight, cancel)
    })?;
    Ok((cell_array(py, &path.cells), path.cost, path.expanded))
}

/// Cells as an `(n, 2)` int64 array.
fn cell_array<'py>(py: Python<'py>, cells: &[(usize, usize)]) -> Bound<'py, PyArray2<i64>> {
    let flat: Vec<i64> = cells.iter().flat_map(|&(r, c)| [r as i64, c as i64]).collect();
    Array2::from_shape_vec((cells.len(), 2), flat)
        .expect("two entries per cell")
        .into_pyarray(py)
}
