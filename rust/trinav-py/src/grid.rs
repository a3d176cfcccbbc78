//! Bindings of `trinav_core::grid`, with the search memory of `trinav_core::search::Planner`
//! kept beside each grid.

use crate::errors::{invalid, to_py};
use crate::geometry::PyWorld;
use numpy::ndarray::{Array2, ArrayView2};
use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use trinav_core::search::{CostGrid, CostPlanner};
use trinav_core::{OccupancyGrid, Planner};

/// Row-major boolean occupancy grid (row = y index, col = x index), and the memory its
/// searches reuse.
#[pyclass(name = "OccupancyGrid", module = "trinav._core", frozen)]
pub struct PyOccupancyGrid {
    pub planner: Planner,
}

impl PyOccupancyGrid {
    /// The grid.
    pub fn grid(&self) -> &OccupancyGrid {
        self.planner.grid()
    }
}

fn to_array<T: Clone>(grid: &OccupancyGrid, data: Vec<T>) -> Array2<T> {
    Array2::from_shape_vec((grid.rows(), grid.cols()), data).expect("grid data has rows * cols cells")
}

#[pymethods]
impl PyOccupancyGrid {
    /// Copies `occupied` (a C-contiguous bool array) into the grid, once its size is
    /// checked.
    #[new]
    fn new(occupied: PyReadonlyArray2<'_, bool>, resolution: f64, origin: (f64, f64)) -> PyResult<Self> {
        let [rows, cols] = [occupied.shape()[0], occupied.shape()[1]];
        OccupancyGrid::check_size(rows, cols).map_err(to_py)?;
        let cells = occupied
            .as_slice()
            .map_err(|_| invalid("occupied must be a C-contiguous array"))?
            .to_vec();
        let grid = OccupancyGrid::new(cells, rows, cols, resolution, [origin.0, origin.1]).map_err(to_py)?;
        Ok(Self {
            planner: Planner::new(grid),
        })
    }

    /// Rasterises `world` at `resolution` (m) with obstacles inflated by `inflation` (m);
    /// interruptible (Ctrl-C).
    #[staticmethod]
    fn from_world(py: Python<'_>, world: &PyWorld, resolution: f64, inflation: f64) -> PyResult<Self> {
        let grid = crate::signals::detach(py, |cancel| {
            OccupancyGrid::from_world_with(&world.inner, resolution, inflation, cancel)
        })?;
        Ok(Self {
            planner: Planner::new(grid),
        })
    }

    #[getter]
    fn rows(&self) -> usize {
        self.grid().rows()
    }
    #[getter]
    fn cols(&self) -> usize {
        self.grid().cols()
    }
    #[getter]
    fn resolution(&self) -> f64 {
        self.grid().resolution()
    }
    #[getter]
    fn origin(&self) -> (f64, f64) {
        let [x, y] = self.grid().origin();
        (x, y)
    }

    /// The occupancy as a read-only `(rows, cols)` bool array: a view of the grid's own
    /// cells (no copy), which keeps the grid alive.
    fn occupied<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray2<bool>> {
        let grid = slf.get().grid();
        let view = ArrayView2::from_shape((grid.rows(), grid.cols()), grid.occupied())
            .expect("grid data has rows * cols cells");
        // SAFETY: the cells live in the grid, which never changes (the class is frozen and
        // the grid has no mutating method) and lives as long as the array, its base. The
        // array is made read-only before it is handed out, and NumPy refuses to make it
        // writeable again: it does not own its data and its base exposes no buffer.
        let array = unsafe { PyArray2::borrow_from_array(&view, slf.clone().into_any()) };
        array.readwrite().make_nonwriteable();
        array
    }

    /// Distance (m) from each cell centre to the nearest occupied cell centre.
    fn distance_field<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let d = py.detach(|| self.grid().distance_field());
        to_array(self.grid(), d).into_pyarray(py)
    }

    /// `(row, col)` of the cell holding `(x, y)`, or None outside the grid.
    fn world_to_cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        self.grid().world_to_cell(x, y)
    }

    /// World coordinates (m) of the centre of cell `(row, col)`.
    fn cell_center(&self, row: usize, col: usize) -> (f64, f64) {
        let [x, y] = self.grid().cell_center((row, col));
        (x, y)
    }

    /// The free cell whose centre is nearest to `(x, y)`, or None when all are occupied.
    fn nearest_free(&self, py: Python<'_>, x: f64, y: f64) -> PyResult<Option<(usize, usize)>> {
        py.detach(|| self.grid().nearest_free(x, y)).map_err(to_py)
    }

    /// `(free, edge)`: the free cells, and those with a blocked 8-neighbour (the grid's
    /// border counts as blocked), the statistic of the automatic search choice.
    fn openness(&self, py: Python<'_>) -> (u64, u64) {
        let o = py.detach(|| self.planner.openness());
        (o.free, o.edge)
    }
}

/// Row-major `u8` cost grid (Nav2 values; blocked from `lethal` up), and the memory its
/// searches reuse.
#[pyclass(name = "CostGrid", module = "trinav._core", frozen)]
pub struct PyCostGrid {
    pub planner: CostPlanner,
}

#[pymethods]
impl PyCostGrid {
    /// Copies `costs` (a C-contiguous uint8 array) into the grid, once its size is checked.
    #[new]
    fn new(
        costs: PyReadonlyArray2<'_, u8>,
        resolution: f64,
        origin: (f64, f64),
        lethal: u8,
    ) -> PyResult<Self> {
        let [rows, cols] = [costs.shape()[0], costs.shape()[1]];
        OccupancyGrid::check_size(rows, cols).map_err(to_py)?;
        let cells = costs
            .as_slice()
            .map_err(|_| invalid("costs must be a C-contiguous array"))?
            .to_vec();
        let grid =
            CostGrid::new(cells, rows, cols, resolution, [origin.0, origin.1], lethal).map_err(to_py)?;
        Ok(Self {
            planner: CostPlanner::new(grid),
        })
    }

    #[getter]
    fn resolution(&self) -> f64 {
        self.planner.grid().blocked().resolution()
    }
    #[getter]
    fn origin(&self) -> (f64, f64) {
        let [x, y] = self.planner.grid().blocked().origin();
        (x, y)
    }
    #[getter]
    fn lethal(&self) -> u8 {
        self.planner.grid().lethal()
    }

    /// The costs as a read-only `(rows, cols)` uint8 array: a view of the grid's own cells
    /// (no copy), which keeps the grid alive.
    fn costs<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray2<u8>> {
        let grid = slf.get().planner.grid();
        let (rows, cols) = (grid.blocked().rows(), grid.blocked().cols());
        let view =
            ArrayView2::from_shape((rows, cols), grid.costs()).expect("grid data has rows * cols cells");
        // SAFETY: as `PyOccupancyGrid::occupied`: the cells live in the frozen, immutable
        // grid, the array's base, and the array is read-only before it is handed out.
        let array = unsafe { PyArray2::borrow_from_array(&view, slf.clone().into_any()) };
        array.readwrite().make_nonwriteable();
        array
    }

    /// The blocked cells as an occupancy grid (a copy, with search memory of its own).
    fn blocked(&self) -> PyOccupancyGrid {
        PyOccupancyGrid {
            planner: Planner::new(self.planner.grid().blocked().clone()),
        }
    }
}
