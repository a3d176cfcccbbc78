//! Bindings of `trinav_core::astar`.

use crate::errors::to_py;
use crate::grid::PyOccupancyGrid;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use trinav_core::{AStarOptions, Heuristic, Method};

/// Shortest 8-connected path between cells (plain A* or jump point search); returns `(cells (n, 2) int64, cost_m, expanded)`.
#[pyfunction]
#[pyo3(signature = (grid, start, goal, heuristic = "euclidean", allow_corner_cutting = false, method = "astar"))]
pub fn astar<'py>(
    py: Python<'py>,
    grid: &PyOccupancyGrid,
    start: (usize, usize),
    goal: (usize, usize),
    heuristic: &str,
    allow_corner_cutting: bool,
    method: &str,
) -> PyResult<(Bound<'py, PyArray2<i64>>, f64, usize)> {
    let heuristic: Heuristic = heuristic.parse().map_err(to_py)?;
    let method: Method = method.parse().map_err(to_py)?;
    let options = AStarOptions {
        heuristic,
        method,
        allow_corner_cutting,
    };
    let path = py
        .detach(|| trinav_core::astar(&grid.inner, start, goal, options))
        .map_err(to_py)?;
    let flat: Vec<i64> = path
        .cells
        .iter()
        .flat_map(|&(r, c)| [r as i64, c as i64])
        .collect();
    let cells = Array2::from_shape_vec((path.cells.len(), 2), flat).expect("two entries per cell");
    Ok((cells.into_pyarray(py), path.cost, path.expanded))
}
