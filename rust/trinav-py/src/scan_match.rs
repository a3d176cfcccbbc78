//! Bindings of `trinav_core::estimation::scan_match`: the map's distance field and scan to
//! map matching on it. Inputs are copied into Rust-owned memory before the GIL is released.

use crate::arrays::rows;
use crate::errors::{invalid, to_py};
use crate::signals::detach;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use trinav_core::estimation::scan_match::{match_scan, DistanceField, ScanMatchConfig};

/// A distance field (m) on a grid: `values[row, col]`, cells of `resolution` (m), cell
/// (0, 0)'s outer corner at `origin` (m).
#[pyclass(name = "DistanceField", module = "trinav._core", frozen)]
pub struct PyDistanceField {
    inner: DistanceField,
}

/// The fitted pose `(x, y, theta)`, its `(3, 3)` information matrix, the robust cost, the
/// iterations run, whether it converged and the inlier count.
type Match<'py> = (
    (f64, f64, f64),
    Bound<'py, PyArray2<f64>>,
    f64,
    usize,
    bool,
    usize,
);

#[pymethods]
impl PyDistanceField {
    #[new]
    fn new(values: PyReadonlyArray2<'_, f64>, resolution: f64, origin: (f64, f64)) -> PyResult<Self> {
        let shape = values.shape();
        let (r, c) = (shape[0], shape[1]);
        let flat = values
            .as_slice()
            .map_err(|_| invalid("values must be a C-contiguous array"))?
            .to_vec();
        let inner = DistanceField::new(flat, r, c, resolution, [origin.0, origin.1]).map_err(to_py)?;
        Ok(Self { inner })
    }

    /// `(n, 3)`: the field and its gradient `(d, dd/dx, dd/dy)` at `points` `(n, 2)` (m).
    fn sample<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pts: Vec<[f64; 2]> = rows("points", &points)?.to_vec();
        let out: Vec<f64> = py.detach(|| {
            pts.iter()
                .flat_map(|p| {
                    let (d, gx, gy) = self.inner.sample(p[0], p[1]);
                    [d, gx, gy]
                })
                .collect()
        });
        Ok(Array2::from_shape_vec((pts.len(), 3), out)
            .expect("three numbers per point")
            .into_pyarray(py))
    }

    /// Fits the pose of the scan endpoints `points` `(n, 2)` (m, robot frame) from
    /// `initial` `(x, y, theta)`; stops on a step below `tolerance` or a gain in cost below
    /// `min_decrease`; interruptible.
    #[allow(clippy::too_many_arguments)]
    fn match_scan<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        initial: (f64, f64, f64),
        sigma: f64,
        huber: f64,
        max_iterations: usize,
        tolerance: f64,
        min_decrease: f64,
    ) -> PyResult<Match<'py>> {
        let pts: Vec<[f64; 2]> = rows("points", &points)?.to_vec();
        let cfg = ScanMatchConfig {
            sigma,
            huber,
            max_iterations,
            tolerance,
            min_decrease,
        };
        let field = &self.inner;
        let m = detach(py, |cancel| {
            match_scan(field, &pts, [initial.0, initial.1, initial.2], &cfg, cancel)
        })?;
        let info = Array2::from_shape_vec((3, 3), m.information.iter().flatten().copied().collect())
            .expect("a 3 x 3 matrix")
            .into_pyarray(py);
        Ok((
            (m.pose[0], m.pose[1], m.pose[2]),
            info,
            m.cost,
            m.iterations,
            m.converged,
            m.inliers,
        ))
    }
}
