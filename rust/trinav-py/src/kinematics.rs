//! Bindings of `trinav_core::kinematics`.

use crate::arrays::rows;
use crate::errors::{invalid, to_py};
use crate::signals;

/// Most states one batch may produce (sequences x (steps + 1)): 1.6 GB of output.
const MAX_BATCH_STATES: usize = 40_000_000;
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
        // Copied while the GIL is held: another thread may rewrite the caller's array.
        let u: Vec<[f64; 2]> = rows("commands", &commands)?.to_vec();
        let traj = py.detach(|| self.inner.rollout(&s, &u, dt)).map_err(to_py)?;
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
        let (m, n) = (commands.shape()[0], commands.shape()[1]);
        if n == 0 {
            return Err(invalid("commands must hold at least one step per sequence"));
        }
        // Sizes first: the output is allocated before any work.
        let cells = m
            .checked_mul(n + 1)
            .filter(|&c| c <= MAX_BATCH_STATES)
            .ok_or_else(|| {
                invalid(format!(
                    "a batch of {m} x {} states exceeds {MAX_BATCH_STATES}",
                    n + 1
                ))
            })?;
        // Copied while the GIL is held: another thread may rewrite the caller's arrays.
        let s: Vec<[f64; 5]> = rows("states", &states)?.to_vec();
        let u: Vec<[f64; 2]> = rows("commands", &commands)?.to_vec();
        let mut out = vec![[0.0; 5]; cells];
        signals::detach(py, |cancel| {
            if cancel.cancelled() {
                return Err(trinav_core::Error::Interrupted);
            }
            self.inner.rollout_batch(&s, &u, n, dt, &mut out)
        })?;
        PyArray1::from_vec(py, out.into_flattened()).reshape([m, n + 1, 5])
    }
}

/// Wraps an angle (rad) to (-pi, pi]; angles in range are returned unchanged.
#[pyfunction]
pub fn wrap_angle(a: f64) -> f64 {
    trinav_core::wrap_angle(a)
}
