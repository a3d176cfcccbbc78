//! Bindings of `trinav_core::kinematics`.

use crate::arrays::rows;
use crate::errors::{invalid, to_py};
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use trinav_core::{State, UnicycleModel};

/// Unicycle with first-order velocity lags (time constants in s).
#[pyclass(name = "UnicycleModel", module = "trinav._core", frozen)]
pub struct PyUnicycleModel {
    pub inner: UnicycleModel,
}

fn state(s: &PyReadonlyArray1<'_, f64>) -> PyResult<State> {
    let v: &[[f64; 5]] = rows("state", s)?;
    v.first()
        .copied()
        .ok_or_else(|| invalid("state must have 5 entries"))
}

#[pymethods]
impl PyUnicycleModel {
    #[new]
    fn new(tau_v: f64, tau_omega: f64) -> PyResult<Self> {
        Ok(Self {
            inner: UnicycleModel::new(tau_v, tau_omega).map_err(to_py)?,
        })
    }

    #[getter]
    fn tau_v(&self) -> f64 {
        self.inner.tau_v()
    }
    #[getter]
    fn tau_omega(&self) -> f64 {
        self.inner.tau_omega()
    }

    /// Raises unless `dt` (s) is a stable step.
    fn check_dt(&self, dt: f64) -> PyResult<()> {
        self.inner.check_dt(dt).map_err(to_py)
    }

    /// Rollout `(n + 1, 5)` of `commands (n, 2)` from `state (5,)`.
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        state0: PyReadonlyArray1<'py, f64>,
        commands: PyReadonlyArray2<'py, f64>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let s = state(&state0)?;
        let u: &[[f64; 2]] = rows("commands", &commands)?;
        let traj = py.detach(|| self.inner.rollout(&s, u, dt)).map_err(to_py)?;
        let n = traj.len();
        PyArray1::from_vec(py, traj.into_flattened()).reshape([n, 5])
    }

    /// Rollouts `(m, n + 1, 5)` of `commands (m, n, 2)` from `states (m, 5)` or `(1, 5)`.
    fn rollout_batch<'py>(
        &self,
        py: Python<'py>,
        states: PyReadonlyArray2<'py, f64>,
        commands: PyReadonlyArray3<'py, f64>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let s: &[[f64; 5]] = rows("states", &states)?;
        let u: &[[f64; 2]] = rows("commands", &commands)?;
        let (m, n) = (commands.shape()[0], commands.shape()[1]);
        if n == 0 {
            return Err(invalid("commands must hold at least one step per sequence"));
        }
        let mut out = vec![[0.0; 5]; m * (n + 1)];
        py.detach(|| self.inner.rollout_batch(s, u, n, dt, &mut out))
            .map_err(to_py)?;
        PyArray1::from_vec(py, out.into_flattened()).reshape([m, n + 1, 5])
    }
}
