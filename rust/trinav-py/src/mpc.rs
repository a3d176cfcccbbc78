//! Bindings of `trinav_core::mpc`: one MPC cost, its gradient and its SLSQP solve.

use crate::arrays::rows;
use crate::errors::{invalid, to_py};
use crate::geometry::PyWorld;
use crate::signals;
use numpy::ndarray::Array1;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use trinav_core::dwa::MovingDisk;
use trinav_core::mpc::{
    self, BoundWall, Linear, MpcCost, MpcParams, MpcWeights, SolveStatus, SqpQp, SqpStatus,
};

/// An owned copy of a 1-D array (the caller's buffer may change once the GIL is released).
fn owned(what: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    Ok(a.as_slice()
        .map_err(|_| invalid(format!("{what} must be a C-contiguous array")))?
        .to_vec())
}

/// One MPC cost (see `trinav.control.mpc`), built once per solve from copies of its data.
#[pyclass(name = "MpcCost", module = "trinav._core", frozen)]
pub struct PyMpcCost {
    cost: MpcCost,
    world: Option<Py<PyWorld>>,
}

#[pymethods]
impl PyMpcCost {
    /// `params` `(dt, a, b, eps, robot_radius, obstacle_range)` with `a = dt / tau_v`,
    /// `b = dt / tau_omega`; `weights` `(w_pos, w_head, w_obs, w_dv, w_dw, w_v, w_w)`;
    /// `state (5,)`; `reference (N, 3)`; `previous` and `dwa` `(v, omega)`; `circles (m, 3)`;
    /// `disks (k, 5)` rows `(x, y, r, vx, vy)`; `walls (w, 3)` rows `(axis, sign, offset)`;
    /// `world` the World whose polygons, boxes and walls make the shape term, or None.
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        params: (f64, f64, f64, f64, f64, f64),
        weights: (f64, f64, f64, f64, f64, f64, f64),
        state: PyReadonlyArray1<'_, f64>,
        reference: PyReadonlyArray2<'_, f64>,
        previous: (f64, f64),
        dwa: (f64, f64),
        circles: PyReadonlyArray2<'_, f64>,
        disks: PyReadonlyArray2<'_, f64>,
        walls: PyReadonlyArray2<'_, f64>,
        world: Option<Py<PyWorld>>,
    ) -> PyResult<Self> {
        let (dt, a, b, eps, robot_radius, obstacle_range) = params;
        let (pos, head, obs, dv, dw, v, w) = weights;
        let s = owned("state", &state)?;
        let s: [f64; 5] = s
            .try_into()
            .map_err(|s: Vec<f64>| invalid(format!("state must have 5 entries, got {}", s.len())))?;
        let walls = rows::<f64, 3, _>("walls", &walls)?
            .iter()
            .map(|&[axis, sign, offset]| {
                if axis == 0.0 || axis == 1.0 {
                    Ok(BoundWall {
                        axis: axis as usize,
                        sign,
                        offset,
                    })
                } else {
                    Err(invalid(format!("wall axis must be 0 or 1, got {axis}")))
                }
            })
            .collect::<PyResult<Vec<_>>>()?;
        let cost = MpcCost::new(
            MpcParams {
                dt,
                a,
                b,
                eps,
                robot_radius,
                obstacle_range,
            },
            MpcWeights {
                pos,
                head,
                obs,
                dv,
                dw,
                v,
                w,
            },
            s,
            rows::<f64, 3, _>("reference", &reference)?.to_vec(),
            [previous.0, previous.1],
            [dwa.0, dwa.1],
            rows::<f64, 3, _>("circles", &circles)?.to_vec(),
            rows::<f64, 5, _>("disks", &disks)?
                .iter()
                .map(|&[x, y, r, vx, vy]| MovingDisk { x, y, r, vx, vy })
                .collect(),
            walls,
        )
        .map_err(to_py)?;
        Ok(Self { cost, world })
    }

    /// The horizon N.
    fn horizon(&self) -> usize {
        self.cost.horizon()
    }

    /// `(cost, gradient (2N,))` at `z (2N,)`.
    fn cost_grad<'py>(
        &self,
        py: Python<'py>,
        z: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(f64, Bound<'py, PyArray1<f64>>)> {
        let z = owned("z", &z)?;
        let mut g = vec![0.0; z.len()];
        let world = self.world.as_ref().map(|w| &w.get().inner);
        let f = py
            .detach(|| self.cost.cost_grad(world, &z, &mut g))
            .map_err(to_py)?;
        Ok((f, Array1::from_vec(g).into_pyarray(py)))
    }

    /// SLSQP on the cost subject to `a z + b >= 0` (`a (m, 2N)`), in `y` with
    /// `z = start + l y` (`l (2N, 2N)`), from `y = 0`; stops when the cost changes by less
    /// than `ftol` or after `max_evaluations`. Returns `(z, cost, status, evaluations)`,
    /// `status` 0 converged, 9 the evaluation limit, 20 stopped by rounding, -1 failed.
    #[allow(clippy::too_many_arguments)]
    fn solve<'py>(
        &self,
        py: Python<'py>,
        a: PyReadonlyArray2<'py, f64>,
        b: PyReadonlyArray1<'py, f64>,
        start: PyReadonlyArray1<'py, f64>,
        l: PyReadonlyArray2<'py, f64>,
        ftol: f64,
        max_evaluations: usize,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, i32, usize)> {
        let dim = 2 * self.cost.horizon();
        let flat = |what: &str, x: &PyReadonlyArray2<'_, f64>| -> PyResult<Vec<f64>> {
            if x.shape()[1] != dim {
                return Err(invalid(format!(
                    "{what} must have 2N = {dim} columns, got shape {:?}",
                    x.shape()
                )));
            }
            Ok(x.as_slice()
                .map_err(|_| invalid(format!("{what} must be a C-contiguous array")))?
                .to_vec())
        };
        let linear = Linear {
            a: flat("a", &a)?,
            b: owned("b", &b)?,
        };
        let start = owned("start", &start)?;
        let l = flat("l", &l)?;
        let world = self.world.as_ref().map(|w| &w.get().inner);
        let s = signals::detach(py, |cancel| {
            mpc::solve(
                &self.cost,
                world,
                &linear,
                &start,
                &l,
                ftol,
                max_evaluations,
                cancel,
            )
        })?;
        let status = match s.status {
            SolveStatus::Converged => 0,
            SolveStatus::EvaluationLimit => 9,
            SolveStatus::RoundoffLimited => 20,
            SolveStatus::Failed => -1,
        };
        Ok((
            Array1::from_vec(s.z).into_pyarray(py),
            s.cost,
            status,
            s.evaluations,
        ))
    }

    /// SQP (Newton or Gauss-Newton Hessian, QP subproblems by `qp`: `"dual"` Goldfarb-Idnani's
    /// method with Clarabel as its fallback, `"clarabel"` Clarabel alone with the Gauss-Newton
    /// Hessian; line search on the cost)
    /// on the cost subject to `a z + b >= 0` (`a (m, 2N)`) from the feasible `start`; stops
    /// when the KKT residual is at most `tol` or after `max_iterations` steps. Returns
    /// `(z, cost, status, iterations, evaluations, kkt, multipliers (m,), costs,
    /// (qp_solves, qp_steps, qp_seconds, qp_guessed))`, `status` 0 converged, 9 the iteration limit, 20
    /// the line search stalled, -1 a QP failed.
    #[pyo3(signature = (a, b, start, tol, max_iterations, qp = "dual"))]
    #[allow(clippy::too_many_arguments)]
    fn solve_sqp<'py>(
        &self,
        py: Python<'py>,
        a: PyReadonlyArray2<'py, f64>,
        b: PyReadonlyArray1<'py, f64>,
        start: PyReadonlyArray1<'py, f64>,
        tol: f64,
        max_iterations: usize,
        qp: &str,
    ) -> PyResult<SqpOut<'py>> {
        let qp = match qp {
            "dual" => SqpQp::Dual,
            "clarabel" => SqpQp::Clarabel,
            other => return Err(invalid(format!("qp must be 'dual' or 'clarabel', got {other:?}"))),
        };
        let dim = 2 * self.cost.horizon();
        if a.shape()[1] != dim {
            return Err(invalid(format!(
                "a must have 2N = {dim} columns, got shape {:?}",
                a.shape()
            )));
        }
        let linear = Linear {
            a: a.as_slice()
                .map_err(|_| invalid("a must be a C-contiguous array"))?
                .to_vec(),
            b: owned("b", &b)?,
        };
        let start = owned("start", &start)?;
        let world = self.world.as_ref().map(|w| &w.get().inner);
        let s = signals::detach(py, |cancel| {
            mpc::solve_sqp_with(
                &self.cost,
                world,
                &linear,
                &start,
                tol,
                max_iterations,
                qp,
                cancel,
            )
        })?;
        let status = match s.status {
            SqpStatus::Converged => 0,
            SqpStatus::IterationLimit => 9,
            SqpStatus::Stalled => 20,
            SqpStatus::QpFailed => -1,
        };
        Ok((
            Array1::from_vec(s.z).into_pyarray(py),
            s.cost,
            status,
            s.iterations,
            s.evaluations,
            s.kkt,
            Array1::from_vec(s.multipliers).into_pyarray(py),
            s.costs,
            (s.qp_solves, s.qp_steps, s.qp_seconds, s.qp_guessed),
        ))
    }
}

/// What [`PyMpcCost::solve_sqp`] returns.
type SqpOut<'py> = (
    Bound<'py, PyArray1<f64>>,
    f64,
    i32,
    usize,
    usize,
    f64,
    Bound<'py, PyArray1<f64>>,
    Vec<f64>,
    (usize, usize, f64, usize),
);
