//! Bindings of `trinav_core::dwa`.
//!
//! The planner is built from a mapping of the core's field names to numbers
//! (`DwaConfig::FIELDS`, plus `weights`, `tau_v`, `tau_omega` and `footprint`), so that the
//! fields are declared once on each side of the language boundary: in the core, and in
//! `trinav.control.dwa.DWAConfig` with the robot record. The footprint, the one value that
//! is not a number, is `None` (the disk of `robot_radius`) or the outline's vertices as one
//! flat list `[x0, y0, x1, y1, ...]` (m, robot frame).

use crate::arrays::rows;
use crate::config::{report, Named};
use crate::errors::{invalid, to_py};
use crate::geometry::PyWorld;
use crate::signals;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use trinav_core::dwa::{self, DwaConfig, MovingDisk, Weights, N_CRITICS};
use trinav_core::geometry::Footprint;
use trinav_core::UnicycleModel;

/// The `(m, 5)` rows `(x, y, r, vx, vy)` (m, m/s) of moving disks as the core takes them
/// (none without), copied while the GIL is held; at most `dwa::MAX_DISKS`.
pub(crate) fn moving_disks(disks: Option<&PyReadonlyArray2<'_, f64>>) -> PyResult<Vec<MovingDisk>> {
    let Some(d) = disks else {
        return Ok(Vec::new());
    };
    let r = rows::<f64, 5, _>("disks", d)?;
    if r.len() > dwa::MAX_DISKS {
        return Err(invalid(format!(
            "at most {} disks, got {}",
            dwa::MAX_DISKS,
            r.len()
        )));
    }
    Ok(r.iter()
        .map(|&[x, y, r, vx, vy]| MovingDisk { x, y, r, vx, vy })
        .collect())
}

/// Most footprint vertices the planner takes (a footprint query costs O(vertices)).
const MAX_FOOTPRINT_VERTICES: usize = 1024;

/// A DWA configuration and kinematic model, validated once.
#[pyclass(name = "DwaPlanner", module = "trinav._core", frozen)]
pub struct PyDwaPlanner {
    config: DwaConfig,
    model: UnicycleModel,
}

/// The optional `footprint` entry: None or a flat list of an even number of numbers.
fn footprint(values: &Named<'_, '_>) -> PyResult<Option<Footprint>> {
    let Some(item) = values.get("footprint")? else {
        return Ok(None);
    };
    if item.is_none() {
        return Ok(None);
    }
    let bad = || invalid("DWA footprint must be None or a flat list of x, y numbers (m)");
    let len = item.len().map_err(|_| bad())?;
    if len % 2 != 0 || len > 2 * MAX_FOOTPRINT_VERTICES {
        return Err(invalid(format!(
            "DWA footprint must hold an even count of numbers (x, y pairs), at most {} \
             vertices, got {len} numbers",
            MAX_FOOTPRINT_VERTICES
        )));
    }
    let flat: Vec<f64> = item.extract().map_err(|_| bad())?;
    let vertices: Vec<[f64; 2]> = flat.chunks_exact(2).map(|p| [p[0], p[1]]).collect();
    Footprint::new(&vertices).map(Some).map_err(to_py)
}

#[pymethods]
impl PyDwaPlanner {
    /// `values`: every name of `DwaConfig::FIELDS`, `weights` (5 numbers in the order of
    /// `critic_names()`), `tau_v` and `tau_omega` (s), and optionally `footprint` (None, or
    /// the vertices as a flat list of numbers, m). Unknown names are refused.
    #[new]
    fn new(values: &Bound<'_, PyDict>) -> PyResult<Self> {
        let values = Named::new("DWA", values, DwaConfig::FIELDS, &["footprint"])?;
        let w: [f64; N_CRITICS] = values.weights()?;
        let [goal, speed, heading, obstacle, path] = w;
        let weights = Weights {
            goal,
            speed,
            heading,
            obstacle,
            path,
        };
        let config = DwaConfig::from_named(values.lookup(), weights).map_err(to_py)?;
        let config = DwaConfig {
            footprint: footprint(&values)?,
            ..config
        };
        let model = values.model()?;
        config.validate(&model).map_err(to_py)?;
        Ok(Self { config, model })
    }

    /// The configuration as the core holds it: every field of `DwaConfig::FIELDS`, the
    /// weights and the model's lags.
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (cfg, weights) = (&self.config, self.config.weights.as_array());
        let d = report(
            py,
            DwaConfig::FIELDS,
            |n| cfg.value(n),
            &weights,
            Some(&self.model),
        )?;
        let fp: Option<Vec<f64>> = self
            .config
            .footprint
            .as_ref()
            .map(|f| f.vertices().iter().flatten().copied().collect());
        d.set_item("footprint", fp)?;
        Ok(d)
    }

    /// Number of rollout steps of each candidate.
    fn steps(&self) -> usize {
        self.config.steps()
    }

    /// One planning step; returns a dict of arrays (see `trinav.control.dwa`). `disks`:
    /// `(m, 5)` rows `(x, y, r, vx, vy)` (m, m/s) avoided besides the world.
    #[pyo3(signature = (state, goal, world, path = None, disks = None))]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        state: PyReadonlyArray1<'py, f64>,
        goal: (f64, f64),
        world: &PyWorld,
        path: Option<PyReadonlyArray2<'py, f64>>,
        disks: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        // Copied while the GIL is held: another thread may rewrite the caller's arrays.
        let s: [f64; 5] = *rows::<f64, 5, _>("state", &state)?
            .first()
            .ok_or_else(|| invalid("state must have 5 entries"))?;
        let path: Option<Vec<[f64; 2]>> = path
            .as_ref()
            .map(|p| rows("path", p).map(<[[f64; 2]]>::to_vec))
            .transpose()?;
        let disks = moving_disks(disks.as_ref())?;
        let out = signals::detach(py, |cancel| {
            dwa::plan(
                &self.config,
                &self.model,
                &s,
                [goal.0, goal.1],
                dwa::Scene {
                    world: &world.inner,
                    disks: &disks,
                },
                path.as_deref(),
                cancel,
            )
        })?;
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

    /// The core's default configuration: every field of `DwaConfig::FIELDS` and `weights`
    /// (the one place the defaults are written).
    #[staticmethod]
    fn defaults<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let cfg = DwaConfig::default();
        report(
            py,
            DwaConfig::FIELDS,
            |n| cfg.value(n),
            &cfg.weights.as_array(),
            None,
        )
    }

    /// Names of the numeric fields the planner reads (`DwaConfig::FIELDS`).
    #[staticmethod]
    fn field_names() -> Vec<&'static str> {
        DwaConfig::FIELDS.to_vec()
    }
}

/// The lookahead point `distance` (m) along the polyline `path (m, 2)` beyond its point
/// nearest to `point`, and the direction (rad) of the segment it lies on (None for a
/// single-point path).
#[pyfunction]
pub fn lookahead_point(
    path: PyReadonlyArray2<'_, f64>,
    point: (f64, f64),
    distance: f64,
) -> PyResult<((f64, f64), Option<f64>)> {
    let p: &[[f64; 2]] = rows("path", &path)?;
    if p.is_empty() {
        return Err(invalid("path must hold at least one point"));
    }
    if !(point.0.is_finite() && point.1.is_finite() && distance.is_finite() && distance >= 0.0) {
        return Err(invalid(format!(
            "point must be finite and distance finite and >= 0, got {point:?} and {distance}"
        )));
    }
    let g = dwa::lookahead_point(p, [point.0, point.1], distance);
    Ok(((g.point[0], g.point[1]), g.path_heading))
}
