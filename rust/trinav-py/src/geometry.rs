//! Bindings of `trinav_core::geometry`.

use crate::arrays::rows;
use crate::errors::to_py;
use nalgebra::Point2;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use trinav_core::{Bounds, World};

/// Circular obstacles inside rectangular bounds (walls); exact distance queries.
#[pyclass(name = "World", module = "trinav._core", frozen)]
pub struct PyWorld {
    pub inner: World,
}

#[pymethods]
impl PyWorld {
    #[new]
    fn new(circles: PyReadonlyArray2<'_, f64>, bounds: (f64, f64, f64, f64)) -> PyResult<Self> {
        let c: &[[f64; 3]] = rows("circles", &circles)?;
        let b = Bounds::new(bounds.0, bounds.1, bounds.2, bounds.3).map_err(to_py)?;
        Ok(Self {
            inner: World::new(c, b).map_err(to_py)?,
        })
    }

    /// Signed clearance (m) of each point `(n, 2)` to the nearest circle or wall.
    fn distance<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p: &[[f64; 2]] = rows("points", &points)?;
        let out: Vec<f64> = py.detach(|| {
            p.iter()
                .map(|q| self.inner.distance(Point2::new(q[0], q[1])))
                .collect()
        });
        Ok(out.into_pyarray(py))
    }

    /// Signed clearance (m) of disks of `radius` (m) centred at each point `(n, 2)`.
    fn distance_disk<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        radius: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p: &[[f64; 2]] = rows("points", &points)?;
        let out: Result<Vec<f64>, _> = py.detach(|| {
            p.iter()
                .map(|q| self.inner.distance_disk(Point2::new(q[0], q[1]), radius))
                .collect()
        });
        Ok(out.map_err(to_py)?.into_pyarray(py))
    }

    /// Number of circles.
    fn __len__(&self) -> usize {
        self.inner.len()
    }
}
