//! Bindings of `trinav_core::grid`.

use crate::errors::{invalid, to_py};
use crate::geometry::PyWorld;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use trinav_core::OccupancyGrid;

/// Row-major boolean occupancy grid (row = y index, col = x index).
#[pyclass(name = "OccupancyGrid", module = "trinav._core", frozen)]
pub struct PyOccupancyGrid {
    pub inner: OccupancyGrid,
}

fn to_array<T: Clone>(grid: &OccupancyGrid, data: Vec<T>) -> Array2<T> {
    Array2::from_shape_vec((grid.rows(), grid.cols()), data).expect("grid data has rows * cols cells")
}

#[pymethods]
impl PyOccupancyGrid {
    #[new]
    fn new(occupied: PyReadonlyArray2<'_, bool>, resolution: f64, origin: (f64, f64)) -> PyResult<Self> {
        let [rows, cols] = [occupied.shape()[0], occupied.shape()[1]];
        let cells = occupied
            .as_slice()
            .map_err(|_| invalid("occupied must be a C-contiguous array"))?
            .to_vec();
        let inner = OccupancyGrid::new(cells, rows, cols, resolution, [origin.0, origin.1]).map_err(to_py)?;
        Ok(Self { inner })
    }

    /// Rasterises `world` at `resolution` (m) with obstacles inflated by `inflation` (m);
    /// interruptible (Ctrl-C).
    #[staticmethod]
    fn from_world(py: Python<'_>, world: &PyWorld, resolution: f64, inflation: f64) -> PyResult<Self> {
        let inner = crate::signals::detach(py, |cancel| {
            trinav_core::geometry::raster::grid_from_world(&world.inner, resolution, inflation, cancel)
        })?;
        Ok(Self { inner })
    }

    #[getter]
    fn rows(&self) -> usize {
        self.inner.rows()
    }
    #[getter]
    fn cols(&self) -> usize {
        self.inner.cols()
    }
    #[getter]
    fn resolution(&self) -> f64 {
        self.inner.resolution()
    }
    #[getter]
    fn origin(&self) -> (f64, f64) {
        let [x, y] = self.inner.origin();
        (x, y)
    }

    /// A copy of the occupancy as a `(rows, cols)` bool array.
    fn occupied<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        to_array(&self.inner, self.inner.occupied().to_vec()).into_pyarray(py)
    }

    /// Distance (m) from each cell centre to the nearest occupied cell centre.
    fn distance_field<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let d = py.detach(|| self.inner.distance_field());
        to_array(&self.inner, d).into_pyarray(py)
    }

    /// `(row, col)` of the cell holding `(x, y)`, or None outside the grid.
    fn world_to_cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        self.inner.world_to_cell(x, y)
    }

    /// World coordinates (m) of the centre of cell `(row, col)`.
    fn cell_center(&self, row: usize, col: usize) -> (f64, f64) {
        let [x, y] = self.inner.cell_center((row, col));
        (x, y)
    }

    /// The free cell whose centre is nearest to `(x, y)`, or None when all are occupied.
    fn nearest_free(&self, py: Python<'_>, x: f64, y: f64) -> Option<(usize, usize)> {
        py.detach(|| self.inner.nearest_free(x, y))
    }
}
