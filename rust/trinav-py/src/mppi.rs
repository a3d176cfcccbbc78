//! Bindings of `trinav_core::mppi`.
//!
//! The planner is built from a mapping of the core's field names to numbers
//! (`MppiConfig::FIELDS`, plus `weights`, `tau_v`, `tau_omega` and `threads`), declared once
//! in the core and once in `trinav.control.mppi.MPPIConfig` with the robot record.

use crate::arrays::rows;
use crate::config::{report, Named};
use crate::errors::{invalid, to_py};
use crate::geometry::PyWorld;
use crate::signals;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard};
use trinav_core::dwa;
use trinav_core::mppi::{self, MppiConfig, MppiPlanner, Noise, Weights, N_CRITICS};

/// An MPPI planner: its configuration and model, validated once, its threads and buffers.
#[pyclass(name = "MppiPlanner", module = "trinav._core", frozen)]
pub struct PyMppiPlanner {
    /// Locked by one plan at a time (without the GIL): the buffers are reused.
    inner: Mutex<MppiPlanner>,
}

impl PyMppiPlanner {
    fn planner(&self) -> MutexGuard<'_, MppiPlanner> {
        // A plan that failed left only buffers that the next one overwrites.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl PyMppiPlanner {
    /// `values`: every name of `MppiConfig::FIELDS`, `weights` (numbers in the order of
    /// `critic_names()`), `tau_v` and `tau_omega` (s), and optionally `threads` (1: the
    /// calling thread alone, the default; 0: one per core; the plans are the same with any
    /// number). Unknown names are refused.
    #[new]
    fn new(values: &Bound<'_, PyDict>) -> PyResult<Self> {
        let values = Named::new("MPPI", values, MppiConfig::FIELDS, &["threads"])?;
        let weights = Weights(values.weights::<N_CRITICS>()?);
        let config = MppiConfig::from_named(values.lookup(), weights).map_err(to_py)?;
        let model = values.model()?;
        let threads = match values.get("threads")? {
            None => 1,
            Some(t) => t
                .extract::<usize>()
                .map_err(|_| invalid(format!("MPPI value threads must be an integer >= 0, got {t}")))?,
        };
        let planner = MppiPlanner::new(config, model, threads).map_err(to_py)?;
        Ok(Self {
            inner: Mutex::new(planner),
        })
    }

    /// The configuration as the core holds it: every field, the weights, the lags and the
    /// threads.
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.planner();
        let (cfg, weights) = (p.config(), p.config().weights.as_array());
        let d = report(
            py,
            MppiConfig::FIELDS,
            |n| cfg.value(n),
            &weights,
            Some(p.model()),
        )?;
        d.set_item("threads", p.threads())?;
        Ok(d)
    }

    /// The seeded noise of one plan: `(samples, steps, 2)` (m/s, rad/s), sample 0 zeros.
    fn noise<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let out = signals::detach(py, |_| {
            let mut p = self.planner();
            let (k, t) = (p.config().samples, p.config().steps);
            let flat = p.noise(seed).as_flattened().to_vec();
            Ok(Array3::from_shape_vec((k, t, 2), flat).expect("samples * steps * 2"))
        })?;
        Ok(out.into_pyarray(py))
    }

    /// One plan; returns a dict of arrays (see `trinav.control.mppi`). `nominal`: `(steps,
    /// 2)` or None; `noise`: `(samples, steps, 2)`, or None for `noise(seed)`; `disks`:
    /// `(m, 5)` rows `(x, y, r, vx, vy)`.
    #[pyo3(signature = (state, goal, world, path = None, disks = None, nominal = None, noise = None, seed = 0))]
    #[allow(clippy::too_many_arguments)]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        state: PyReadonlyArray1<'py, f64>,
        goal: (f64, f64),
        world: &PyWorld,
        path: Option<PyReadonlyArray2<'py, f64>>,
        disks: Option<PyReadonlyArray2<'py, f64>>,
        nominal: Option<PyReadonlyArray2<'py, f64>>,
        noise: Option<PyReadonlyArray3<'py, f64>>,
        seed: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (k, t) = {
            let p = self.planner();
            (p.config().samples, p.config().steps)
        };
        // Copied while the GIL is held: another thread may rewrite the caller's arrays.
        let s: [f64; 5] = *rows::<f64, 5, _>("state", &state)?
            .first()
            .ok_or_else(|| invalid("state must have 5 entries"))?;
        let path: Option<Vec<[f64; 2]>> = path
            .as_ref()
            .map(|p| rows("path", p).map(<[[f64; 2]]>::to_vec))
            .transpose()?;
        let nominal: Option<Vec<[f64; 2]>> = nominal
            .as_ref()
            .map(|p| rows("nominal", p).map(<[[f64; 2]]>::to_vec))
            .transpose()?;
        let disks = crate::dwa::moving_disks(disks.as_ref())?;
        let noise: Option<Vec<[f64; 2]>> = match &noise {
            None => None,
            Some(n) => {
                let view = n.as_array();
                let shape = view.shape();
                if shape != [k, t, 2] {
                    return Err(invalid(format!(
                        "noise must have shape ({k}, {t}, 2) (samples, steps, 2), got {shape:?}"
                    )));
                }
                let flat: Vec<f64> = view.iter().copied().collect();
                Some(flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
            }
        };
        let out = signals::detach(py, |cancel| {
            let noise = match &noise {
                Some(n) => Noise::Given(n),
                None => Noise::Seed(seed),
            };
            self.planner().plan(
                &s,
                [goal.0, goal.1],
                dwa::Scene {
                    world: &world.inner,
                    disks: &disks,
                },
                path.as_deref(),
                nominal.as_deref(),
                noise,
                cancel,
            )
        })?;
        let d = PyDict::new(py);
        let pairs =
            |v: Vec<[f64; 2]>| Array2::from_shape_vec((t, 2), v.into_flattened()).expect("2 per step");
        d.set_item("command", out.command.to_vec().into_pyarray(py))?;
        d.set_item("shifted", pairs(out.shifted()).into_pyarray(py))?;
        d.set_item("sequence", pairs(out.sequence).into_pyarray(py))?;
        d.set_item(
            "trajectory",
            Array2::from_shape_vec((t + 1, 5), out.trajectory.into_flattened())
                .expect("5 per state")
                .into_pyarray(py),
        )?;
        d.set_item("costs", Array1::from_vec(out.costs).into_pyarray(py))?;
        d.set_item("weights", Array1::from_vec(out.weights).into_pyarray(py))?;
        d.set_item(
            "critics",
            Array2::from_shape_vec((k, N_CRITICS), out.critics.into_flattened())
                .expect("one row per sample")
                .into_pyarray(py),
        )?;
        d.set_item("chosen_critics", out.chosen_critics.to_vec().into_pyarray(py))?;
        d.set_item("min_clearance", out.min_clearance)?;
        d.set_item("collision_free", out.collision_free)?;
        d.set_item("fallback", out.fallback)?;
        d.set_item("local_goal", out.local_goal.point.to_vec().into_pyarray(py))?;
        Ok(d)
    }

    /// Names of the critics, in the column order of `critics`.
    #[staticmethod]
    fn critic_names() -> Vec<&'static str> {
        mppi::CRITICS.to_vec()
    }

    /// The core's default configuration: every field and `weights`.
    #[staticmethod]
    fn defaults<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let cfg = MppiConfig::default();
        report(
            py,
            MppiConfig::FIELDS,
            |n| cfg.value(n),
            &cfg.weights.as_array(),
            None,
        )
    }

    /// Names of the numeric fields (`MppiConfig::FIELDS`).
    #[staticmethod]
    fn field_names() -> Vec<&'static str> {
        MppiConfig::FIELDS.to_vec()
    }
}
