//! Bindings of `trinav_core::dwa`.

use crate::arrays::rows;
use crate::errors::to_py;
use crate::geometry::PyWorld;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use trinav_core::dwa::{self, DwaConfig, Weights, N_CRITICS};
use trinav_core::UnicycleModel;

/// A DWA configuration and kinematic model, validated once.
#[pyclass(name = "DwaPlanner", module = "trinav._core", frozen)]
pub struct PyDwaPlanner {
    config: DwaConfig,
    model: UnicycleModel,
}

#[pymethods]
impl PyDwaPlanner {
    #[new]
    #[pyo3(signature = (*, robot_radius, safety_margin, v_min, v_max, omega_max, accel_v, accel_omega, period, dt,
        predict_time, n_v, n_omega, obstacle_range, lookahead, lookahead_gain, recovery_v,
        recovery_omega, weights, tau_v, tau_omega))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot_radius: f64,
        safety_margin: f64,
        v_min: f64,
        v_max: f64,
        omega_max: f64,
        accel_v: f64,
        accel_omega: f64,
        period: f64,
        dt: f64,
        predict_time: f64,
        n_v: usize,
        n_omega: usize,
        obstacle_range: f64,
        lookahead: f64,
        lookahead_gain: f64,
        recovery_v: f64,
        recovery_omega: f64,
        weights: [f64; N_CRITICS],
        tau_v: f64,
        tau_omega: f64,
    ) -> PyResult<Self> {
        let [goal, speed, heading, obstacle, path] = weights;
        let config = DwaConfig {
            robot_radius,
            safety_margin,
            v_min,
            v_max,
            omega_max,
            accel_v,
            accel_omega,
            period,
            dt,
            predict_time,
            n_v,
            n_omega,
            obstacle_range,
            lookahead,
            lookahead_gain,
            recovery_v,
            recovery_omega,
            weights: Weights {
                goal,
                speed,
                heading,
                obstacle,
                path,
            },
        };
        let model = UnicycleModel::new(tau_v, tau_omega).map_err(to_py)?;
        config.validate(&model).map_err(to_py)?;
        Ok(Self { config, model })
    }

    /// One planning step; returns a dict of arrays (see `trinav.dwa`).
    #[pyo3(signature = (state, goal, world, path = None))]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        state: PyReadonlyArray1<'py, f64>,
        goal: (f64, f64),
        world: &PyWorld,
        path: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s: &[[f64; 5]] = rows("state", &state)?;
        let path: Option<&[[f64; 2]]> = path.as_ref().map(|p| rows("path", p)).transpose()?;
        let s = s[0];
        let out = py
            .detach(|| {
                dwa::plan(
                    &self.config,
                    &self.model,
                    &s,
                    [goal.0, goal.1],
                    &world.inner,
                    path,
                )
            })
            .map_err(to_py)?;
        let n = out.candidates.len();
        let commands: Vec<f64> = out.candidates.iter().flat_map(|c| c.command).collect();
        let critics: Vec<f64> = out.candidates.iter().flat_map(|c| c.critics).collect();
        let steps = out.trajectory.len();
        let d = PyDict::new(py);
        d.set_item("command", out.command.to_vec().into_pyarray(py))?;
        d.set_item("best", out.best)?;
        d.set_item("recovery", out.recovery)?;
        d.set_item(
            "commands",
            Array2::from_shape_vec((n, 2), commands)
                .expect("2 per candidate")
                .into_pyarray(py),
        )?;
        d.set_item(
            "critics",
            Array2::from_shape_vec((n, N_CRITICS), critics)
                .expect("one row per candidate")
                .into_pyarray(py),
        )?;
        let column = |f: &dyn Fn(&dwa::Candidate) -> f64| -> Bound<'py, PyArray1<f64>> {
            Array1::from_iter(out.candidates.iter().map(f)).into_pyarray(py)
        };
        d.set_item("scores", column(&|c| c.score))?;
        d.set_item("min_clearance", column(&|c| c.min_clearance))?;
        d.set_item(
            "feasible",
            Array1::from_iter(out.candidates.iter().map(|c| c.feasible)).into_pyarray(py),
        )?;
        let traj: Bound<'py, PyArray2<f64>> =
            Array2::from_shape_vec((steps, 5), out.trajectory.into_flattened())
                .expect("5 per state")
                .into_pyarray(py);
        d.set_item("trajectory", traj)?;
        d.set_item("local_goal", out.local_goal.point.to_vec().into_pyarray(py))?;
        d.set_item("path_heading", out.local_goal.path_heading)?;
        Ok(d)
    }

    /// Names of the critics, in the column order of `critics`.
    #[staticmethod]
    fn critic_names() -> Vec<&'static str> {
        dwa::CRITICS.to_vec()
    }
}
