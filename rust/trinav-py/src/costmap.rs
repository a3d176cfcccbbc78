//! Bindings of `trinav_core::sensing::costmap`.
//!
//! The costmap changes with every scan, so it lives behind a mutex; the lock is only ever
//! taken with the GIL released (inside `py.detach` or `signals::detach`), so that a thread
//! holding the GIL never waits for one that needs the GIL to finish. Scans are copied into
//! Rust-owned memory before the GIL is released.

use crate::errors::invalid;
use crate::geometry::PyWorld;
use crate::signals::detach;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;
use std::sync::{Mutex, MutexGuard};
use trinav_core::sensing::costmap::{Costmap, CostmapConfig};

/// A layered costmap (static, obstacle and inflation layers) of a world.
#[pyclass(name = "Costmap", module = "trinav._core", frozen)]
pub struct PyCostmap {
    inner: Mutex<Costmap>,
    rows: usize,
    cols: usize,
    resolution: f64,
    origin: (f64, f64),
    radius: f64,
}

impl PyCostmap {
    /// The costmap; a panic elsewhere never leaves it half-written (the core does not
    /// panic), so a poisoned lock is taken over.
    fn lock(&self) -> MutexGuard<'_, Costmap> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A `(rows, cols)` array copied from `f(costmap)` with the GIL released.
    fn grid<'py, T: numpy::Element + Copy + Send>(
        &self,
        py: Python<'py>,
        f: impl Fn(&Costmap) -> &[T] + Send + Sync,
    ) -> Bound<'py, PyArray2<T>> {
        let data = py.detach(|| f(&self.lock()).to_vec());
        Array2::from_shape_vec((self.rows, self.cols), data)
            .expect("costmap layers have rows * cols cells")
            .into_pyarray(py)
    }
}

/// An owned copy of a 1-D float array.
fn owned(what: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    Ok(a.as_slice()
        .map_err(|_| invalid(format!("{what} must be a C-contiguous array")))?
        .to_vec())
}

#[pymethods]
impl PyCostmap {
    /// Builds the static layer of `world` for a robot of `radius` (m); interruptible.
    /// `obstacle_range` None marks every return; returns within the explained distance of
    /// the map (`range_noise_std`, `noise_sigmas`; None: the core's default) mark nothing.
    #[new]
    #[pyo3(signature = (world, radius, resolution, inflation_radius, cost_scaling, obstacle_range=None, range_noise_std=0.0, noise_sigmas=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        world: &PyWorld,
        radius: f64,
        resolution: f64,
        inflation_radius: f64,
        cost_scaling: f64,
        obstacle_range: Option<f64>,
        range_noise_std: f64,
        noise_sigmas: Option<f64>,
    ) -> PyResult<Self> {
        let config = CostmapConfig {
            resolution,
            inflation_radius,
            cost_scaling,
            obstacle_range: obstacle_range.unwrap_or(f64::INFINITY),
            range_noise_std,
            noise_sigmas: noise_sigmas.unwrap_or(trinav_core::sensing::costmap::DEFAULT_NOISE_SIGMAS),
        };
        let map = detach(py, |cancel| Costmap::new(&world.inner, radius, config, cancel))?;
        let [ox, oy] = map.origin();
        Ok(Self {
            rows: map.rows(),
            cols: map.cols(),
            resolution: map.resolution(),
            origin: (ox, oy),
            radius: map.radius(),
            inner: Mutex::new(map),
        })
    }

    /// Takes one scan from the sensor at `pose` `(x, y, theta)`; True when a master cost
    /// changed.
    fn update(
        &self,
        py: Python<'_>,
        pose: (f64, f64, f64),
        ranges: PyReadonlyArray1<'_, f64>,
        angles: PyReadonlyArray1<'_, f64>,
        range_max: f64,
    ) -> PyResult<bool> {
        let ranges = owned("ranges", &ranges)?;
        let angles = owned("angles", &angles)?;
        let pose = [pose.0, pose.1, pose.2];
        detach(py, |cancel| {
            self.lock().update(pose, &ranges, &angles, range_max, cancel)
        })
    }

    /// Recomputes every cell from the layers; True when a master cost changed.
    fn rebuild(&self, py: Python<'_>) -> PyResult<bool> {
        detach(py, |cancel| self.lock().rebuild(cancel))
    }

    /// Master costs, a `(rows, cols)` uint8 copy.
    fn costs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u8>> {
        self.grid(py, |m| m.costs())
    }

    /// Static layer costs, a `(rows, cols)` uint8 copy.
    fn static_costs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u8>> {
        self.grid(py, |m| m.static_costs())
    }

    /// Obstacle layer costs, a `(rows, cols)` uint8 copy.
    fn obstacle_costs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u8>> {
        let data = py.detach(|| self.lock().obstacle_costs());
        Array2::from_shape_vec((self.rows, self.cols), data)
            .expect("costmap layers have rows * cols cells")
            .into_pyarray(py)
    }

    /// Marked cells of the obstacle layer, a `(rows, cols)` bool copy.
    fn obstacles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        self.grid(py, |m| m.marked())
    }

    #[getter]
    fn rows(&self) -> usize {
        self.rows
    }
    #[getter]
    fn cols(&self) -> usize {
        self.cols
    }
    #[getter]
    fn resolution(&self) -> f64 {
        self.resolution
    }
    #[getter]
    fn origin(&self) -> (f64, f64) {
        self.origin
    }
    #[getter]
    fn radius(&self) -> f64 {
        self.radius
    }
}
