//! Bindings of `trinav_core::sensing::tracking`: the clusters of a scan and their circles,
//! and the tracks' Kalman filters.
//! Points are copied into Rust-owned memory before the GIL is released.

use crate::arrays::rows;
use crate::errors::{invalid, to_py};
use crate::signals::detach;
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use trinav_core::sensing::tracking::{cluster, refit_all, ClusterParams, Clusters, CvFilters};

/// The clusters of one scan: their circles, and their points kept for refits.
#[pyclass(name = "TrackClusters", module = "trinav._core", frozen)]
pub struct PyTrackClusters {
    inner: Clusters,
    origin: [f64; 2],
}

#[pymethods]
impl PyTrackClusters {
    /// `(m, 3)` circles `(x, y, r)` (m), world frame.
    fn circles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let c = &self.inner.circles;
        Array2::from_shape_vec((c.len(), 3), c.iter().flatten().copied().collect())
            .expect("three numbers per circle")
            .into_pyarray(py)
    }

    /// `(m, 2)` least-squares centres (m) of the clusters for new radii `(m,)` (m).
    fn refit<'py>(
        &self,
        py: Python<'py>,
        radii: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let radii = radii
            .as_slice()
            .map_err(|_| invalid("radii must be a C-contiguous array".to_string()))?
            .to_vec();
        let out = py
            .detach(|| refit_all(&self.inner, self.origin, &radii))
            .map_err(to_py)?;
        Ok(
            Array2::from_shape_vec((out.len(), 2), out.iter().flatten().copied().collect())
                .expect("two numbers per centre")
                .into_pyarray(py),
        )
    }
}

/// Segments `points` `(k, 2)` (m) seen from `origin` into clusters and fits a circle to
/// each; interruptible.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn tracking_clusters(
    py: Python<'_>,
    points: PyReadonlyArray2<'_, f64>,
    origin: (f64, f64),
    gap: f64,
    gap_per_range: f64,
    min_points: usize,
    radius_min: f64,
    radius_max: f64,
    range_std: f64,
) -> PyResult<PyTrackClusters> {
    let params = ClusterParams::new(gap, gap_per_range, min_points, radius_min, radius_max, range_std)
        .map_err(to_py)?;
    let pts: Vec<[f64; 2]> = rows("points", &points)?.to_vec();
    let origin = [origin.0, origin.1];
    let inner = detach(py, |cancel| cluster(&pts, origin, &params, cancel))?;
    Ok(PyTrackClusters { inner, origin })
}

/// Constant-velocity Kalman filters of the tracks (see the core's `CvFilters`).
#[pyclass(name = "CvFilters", module = "trinav._core")]
pub struct PyCvFilters {
    inner: CvFilters,
}

fn xy_rows(what: &str, a: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<[f64; 2]>> {
    Ok(rows::<f64, 2, _>(what, a)?.to_vec())
}

#[pymethods]
impl PyCvFilters {
    #[new]
    fn new(accel_psd: f64, measurement_std: f64, initial_speed_std: f64) -> PyResult<Self> {
        Ok(Self {
            inner: CvFilters::new(accel_psd, measurement_std, initial_speed_std).map_err(to_py)?,
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __copy__(&self) -> Self {
        Self {
            inner: self.inner.clone(),
        }
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.__copy__()
    }

    /// Every track `dt` (s) ahead.
    fn predict(&mut self, py: Python<'_>, dt: f64) -> PyResult<()> {
        let inner = &mut self.inner;
        py.detach(|| inner.predict(dt)).map_err(to_py)
    }

    /// `(n, m)` squared Mahalanobis distances of the measurements `z` `(m, 2)` (m).
    fn costs<'py>(
        &self,
        py: Python<'py>,
        z: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let z = xy_rows("z", &z)?;
        let inner = &self.inner;
        let out = py.detach(|| inner.costs(&z));
        Ok(Array2::from_shape_vec((inner.len(), z.len()), out)
            .expect("n * m costs")
            .into_pyarray(py))
    }

    /// Measurement `z[k]` `(k, 2)` (m) of track `idx[k]`.
    fn correct(
        &mut self,
        py: Python<'_>,
        idx: PyReadonlyArray1<'_, i64>,
        z: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<()> {
        let idx: Vec<usize> = idx
            .as_slice()
            .map_err(|_| invalid("idx must be a C-contiguous array".to_string()))?
            .iter()
            .map(|&i| usize::try_from(i).map_err(|_| invalid(format!("track index {i} < 0"))))
            .collect::<PyResult<_>>()?;
        let z = xy_rows("z", &z)?;
        let inner = &mut self.inner;
        py.detach(|| inner.correct(&idx, &z)).map_err(to_py)
    }

    /// Keeps the tracks whose `keep` `(n,)` is true.
    fn retain(&mut self, py: Python<'_>, keep: PyReadonlyArray1<'_, bool>) -> PyResult<()> {
        let keep = keep
            .as_slice()
            .map_err(|_| invalid("keep must be a C-contiguous array".to_string()))?
            .to_vec();
        let inner = &mut self.inner;
        py.detach(|| inner.retain(&keep)).map_err(to_py)
    }

    /// New tracks at rest at `z` `(k, 2)` (m).
    fn birth(&mut self, py: Python<'_>, z: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let z = xy_rows("z", &z)?;
        if let Some(q) = z.iter().find(|q| !(q[0].is_finite() && q[1].is_finite())) {
            return Err(invalid(format!("births must be finite, got {q:?}")));
        }
        let inner = &mut self.inner;
        py.detach(|| inner.birth(&z));
        Ok(())
    }

    /// `(n, 4)` states `(x, y, vx, vy)`.
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let x = self.inner.states();
        Array2::from_shape_vec((x.len(), 4), x.iter().flatten().copied().collect())
            .expect("four numbers per state")
            .into_pyarray(py)
    }

    /// `(n, 4, 4)` covariances.
    fn covariances<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let p = self.inner.covariances();
        Array3::from_shape_vec((p.len(), 4, 4), p.iter().flatten().flatten().copied().collect())
            .expect("16 numbers per covariance")
            .into_pyarray(py)
    }
}
