//! Bindings of `trinav_core::mppi`.
//!
//! The planner is built from a mapping of the core's field names to numbers
//! (`MppiConfig::FIELDS`, plus `weights`, `tau_v` and `tau_omega`), declared once in the core
//! and once in `trinav.control.mppi.MPPIConfig` with the robot record.

use crate::arrays::rows;
use crate::errors::{invalid, to_py};
use crate::geometry::PyWorld;
use crate::signals;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use trinav_core::dwa::{self, MovingDisk};
use trinav_core::mppi::{self, MppiConfig, Weights, N_CRITICS};
use trinav_core::UnicycleModel;

/// An MPPI configuration and kinematic model, validated once.
#[pyclass(name = "MppiPlanner", module = "trinav._core", frozen)]
pub struct PyMppiPlanner {
    config: MppiConfig,
    model: UnicycleModel,
}

/// `values[name]` as a float, naming the missing or bad entry.
fn number(values: &Bound<'_, PyDict>, name: &str) -> PyResult<f64> {
    let item = values
        .get_item(name)?
        .ok_or_else(|| invalid(format!("MPPI values lack {name:?}")))?;
    item.extract::<f64>()
        .map_err(|_| invalid(format!("MPPI value {name} must be a number, got {item}")))
}

#[pymethods]
impl PyMppiPlanner {
    /// `values`: every name of `MppiConfig::FIELDS`, `weights` (numbers in the order of
    /// `critic_names()`), `tau_v` and `tau_omega` (s). Unknown names are refused.
    #[new]
    fn new(values: &Bound<'_, PyDict>) -> PyResult<Self> {
        for key in values.keys() {
            let k: String = key.extract()?;
            if !(MppiConfig::FIELDS.contains(&k.as_str())
                || matches!(k.as_str(), "weights" | "tau_v" | "tau_omega"))
            {
                return Err(invalid(format!("unknown MPPI value {k:?}")));
            }
        }
        let w: [f64; N_CRITICS] = values
            .get_item("weights")?
            .ok_or_else(|| invalid("MPPI values lack \"weights\""))?
            .extract()
            .map_err(|_| invalid(format!("MPPI weights must be {N_CRITICS} numbers")))?;
        let config = MppiConfig::from_named(
            |name| {
                number(values, name).map_err(|_| {
                    trinav_core::Error::InvalidInput(format!("MPPI value {name} missing or not a number"))
                })
            },
            Weights(w),
        )
        .map_err(to_py)?;
        let model =
            UnicycleModel::new(number(values, "tau_v")?, number(values, "tau_omega")?).map_err(to_py)?;
        config.validate(&model).map_err(to_py)?;
        Ok(Self { config, model })
    }

    /// The configuration as the core holds it: every field, the weights and the lags.
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for &name in MppiConfig::FIELDS {
            d.set_item(name, self.config.value(name))?;
        }
        d.set_item("weights", self.config.weights.as_array().to_vec())?;
        d.set_item("tau_v", self.model.tau_v())?;
        d.set_item("tau_omega", self.model.tau_omega())?;
        Ok(d)
    }

    /// The seeded noise of one plan: `(samples, steps, 2)` (m/s, rad/s), sample 0 zeros.
    fn noise<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let (k, t) = (self.config.samples, self.config.steps);
        let out = signals::detach(py, |_| mppi::sample_noise(&self.config, &self.model, seed))?;
        Ok(Array3::from_shape_vec((k, t, 2), out.into_flattened())
            .expect("samples * steps * 2")
            .into_pyarray(py))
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
        let (k, t) = (self.config.samples, self.config.steps);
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
        let disks: Vec<MovingDisk> = match &disks {
            None => Vec::new(),
            Some(d) => {
                let r = rows::<f64, 5, _>("disks", d)?;
                if r.len() > dwa::MAX_DISKS {
                    return Err(invalid(format!(
                        "at most {} disks, got {}",
                        dwa::MAX_DISKS,
                        r.len()
                    )));
                }
                r.iter()
                    .map(|&[x, y, r, vx, vy]| MovingDisk { x, y, r, vx, vy })
                    .collect()
            }
        };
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
            let drawn;
            let noise = match &noise {
                Some(n) => n.as_slice(),
                None => {
                    drawn = mppi::sample_noise(&self.config, &self.model, seed)?;
                    drawn.as_slice()
                }
            };
            mppi::plan(
                &self.config,
                &self.model,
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
        let d = PyDict::new(py);
        for &name in MppiConfig::FIELDS {
            d.set_item(name, cfg.value(name))?;
        }
        d.set_item("weights", cfg.weights.as_array().to_vec())?;
        Ok(d)
    }

    /// Names of the numeric fields (`MppiConfig::FIELDS`).
    #[staticmethod]
    fn field_names() -> Vec<&'static str> {
        MppiConfig::FIELDS.to_vec()
    }
}
