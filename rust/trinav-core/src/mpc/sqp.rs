//! The MPC's long-horizon solver: sequential quadratic programming on the condensed
//! problem (the `2N` commands alone), the Newton Hessian where it is positive definite
//! (else the Gauss-Newton one), each QP subproblem solved exactly by Goldfarb-Idnani's dual
//! active-set method ([`crate::qp`]) warm-started by the previous QP's active rows, with
//! Clarabel's interior-point method as the fallback and the reference ([`SqpQp`], with the
//! Gauss-Newton Hessian), and a backtracking line search on the true cost.
//!
//! Why condensed: the states are explicit functions of the commands (forward sensitivities,
//! already computed for the gradient), so the QP has `2N <= 100` variables and the `8N`
//! linear rows of the bounds and rate limits, and its dense Hessian (`2N x 2N`) costs
//! `O(N^3)` flops to build: about 36 000 multiply-adds at `N = 30`. The sparse form (states
//! as variables, the model as equality constraints) would have `7N` variables and `5N` more
//! rows, nonlinear in the states, and pays off only at horizons far beyond the 50 the MPC
//! takes.

use super::{Linear, MpcCost, MAX_HORIZON};
use crate::cancel::Cancel;
use crate::error::{Error, Result};
use crate::geometry::World;
use crate::qp::{DualQp, QpStatus, Rows};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use std::time::Instant;

/// Most SQP iterations one [`solve_sqp`] may be given.
pub const MAX_SQP_ITERATIONS: usize = 10_000;
/// Armijo's sufficient-decrease fraction of the line search.
const ARMIJO: f64 = 1e-4;
/// Halvings of the step before the line search gives up.
const MAX_BACKTRACKS: usize = 40;
/// How far (in row units) a step may take a row below 0: far inside the controller's 1e-9,
/// and it does not accumulate (a row below 0 counts as 0 for the next step's cut).
const FEASIBLE_SLACK: f64 = 1e-12;

/// How a [`solve_sqp`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SqpStatus {
    /// The KKT residual at the returned point is at most the tolerance.
    Converged,
    /// The iteration limit was reached first (the point is the last iterate).
    IterationLimit,
    /// The line search found no decrease along the QP's step (rounding near a minimum, or
    /// a kink of the cost); the point is the last iterate.
    Stalled,
    /// No QP method solved a subproblem; the point is the last iterate.
    QpFailed,
}

/// Which method solves the SQP's QP subproblems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SqpQp {
    /// Goldfarb-Idnani's dual active-set method ([`crate::qp::DualQp`]): exact, with the
    /// vertex's own multipliers; a subproblem it does not solve (rounding) goes to
    /// Clarabel.
    #[default]
    Dual,
    /// Clarabel's interior-point method alone, with a dense polish of its active set (the
    /// reference).
    Clarabel,
}

/// The outcome of a [`solve_sqp`].
#[derive(Debug, Clone, PartialEq)]
pub struct SqpSolution {
    /// The final commands `z` (`2N`).
    pub z: Vec<f64>,
    /// The cost at `z`.
    pub cost: f64,
    /// How the solve ended.
    pub status: SqpStatus,
    /// Steps taken (each one QP solve and a line search; the KKT test at the returned point
    /// takes the last QP's multipliers, or one more QP solved there).
    pub iterations: usize,
    /// Cost evaluations (with or without gradient and Hessian).
    pub evaluations: usize,
    /// KKT residual at `z` with `multipliers` (the infinity norm of the stationarity
    /// residual `grad f - A^T lambda`, the largest `|lambda_i (A z + b)_i|` and the largest
    /// constraint violation, whichever is largest); nan when no QP was solved there.
    pub kkt: f64,
    /// The multipliers `lambda >= 0` of the rows of `A z + b >= 0` that the KKT test at `z`
    /// used (the last QP's).
    pub multipliers: Vec<f64>,
    /// The cost at the start and after every step (non-increasing).
    pub costs: Vec<f64>,
    /// QP subproblems solved.
    pub qp_solves: usize,
    /// Their inner steps: rows added or dropped by the dual method, interior-point
    /// iterations of Clarabel.
    pub qp_steps: usize,
    /// Wall-clock time (s) in the QP solves, setup included: where the SQP's time goes
    /// beside the cost evaluations.
    pub qp_seconds: f64,
    /// QP subproblems whose guess of the active rows was their answer (no inner step; see
    /// [`crate::qp::DualQp::solve_guessed`]).
    pub qp_guessed: usize,
}

/// The KKT residual of `z` for `min f s.t. a z + b >= 0` with multipliers `lambda`: the
/// largest of `|grad - A^T lambda|_inf`, `max |lambda_i c_i|`, `max(0, -c_i)` (`c = A z + b`)
/// and `max(0, -lambda_i)`.
///
/// ```
/// use trinav_core::mpc::{kkt_residual, Linear};
/// // min (z - 2)^2 s.t. 1 - z >= 0: z = 1, gradient -2, multiplier 2.
/// let lin = Linear { a: vec![-1.0], b: vec![1.0] };
/// assert_eq!(kkt_residual(&lin, &[1.0], &[-2.0], &[2.0]), 0.0);
/// assert!(kkt_residual(&lin, &[1.0], &[-2.0], &[1.0]) > 0.9);
/// ```
pub fn kkt_residual(linear: &Linear, z: &[f64], grad: &[f64], lambda: &[f64]) -> f64 {
    let dim = z.len();
    let mut stat = grad.to_vec();
    let mut worst = 0.0f64;
    for (i, (&bi, &li)) in linear.b.iter().zip(lambda).enumerate() {
        let row = &linear.a[i * dim..(i + 1) * dim];
        let c = bi + row.iter().zip(z).map(|(p, q)| p * q).sum::<f64>();
        worst = worst.max((li * c).abs()).max(-c).max(-li);
        for (s, r) in stat.iter_mut().zip(row) {
            *s -= r * li;
        }
    }
    stat.iter().fold(worst, |m, s| m.max(s.abs()))
}

/// [`kkt_residual`] with the rows sparse and their values `c = A z + b` at `z` known: the
/// same sums in the same order (the zeros of a dense row change none of them).
fn kkt_sparse(rows: &Rows, c: &[f64], grad: &[f64], lambda: &[f64], stat: &mut [f64]) -> f64 {
    stat.copy_from_slice(grad);
    let mut worst = 0.0f64;
    for (i, (&ci, &li)) in c.iter().zip(lambda).enumerate() {
        worst = worst.max((li * ci).abs()).max(-ci).max(-li);
        if li != 0.0 {
            let (idx, val) = rows.row(i);
            for (&j, v) in idx.iter().zip(val) {
                stat[j] -= v * li;
            }
        }
    }
    stat.iter().fold(worst, |m, s| m.max(s.abs()))
}

/// The equality-constrained QP on the rows the interior-point answer holds active
/// (`lambda_i > s_i`): `H d - A_act^T lambda = -g`, `A_act d = -c_act`, solved densely.
/// Interior-point multipliers of a degenerate active row (active with a zero multiplier, as
/// at a bound the DWA command already sits on) stay of the order of the square root of the
/// barrier parameter, which the KKT test at `z` sees; this clean-up gives the vertex's own.
/// `None` when the system is singular or its answer breaks a row or a sign.
#[allow(clippy::too_many_arguments)]
fn polish(
    h: &[f64],
    g: &[f64],
    linear: &Linear,
    c: &[f64],
    slack: &[f64],
    lambda: &[f64],
    dim: usize,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let m = c.len();
    let act: Vec<usize> = (0..m).filter(|&i| lambda[i] > slack[i]).collect();
    let size = dim + act.len();
    let mut k = nalgebra::DMatrix::<f64>::zeros(size, size);
    let mut rhs = nalgebra::DVector::<f64>::zeros(size);
    for i in 0..dim {
        for j in 0..dim {
            k[(i, j)] = h[i * dim + j];
        }
        k[(i, i)] += 1e-12 * (1.0 + h[i * dim + i]);
        rhs[i] = -g[i];
    }
    for (r, &i) in act.iter().enumerate() {
        for j in 0..dim {
            let v = linear.a[i * dim + j];
            k[(dim + r, j)] = v;
            k[(j, dim + r)] = -v;
        }
        rhs[dim + r] = -c[i];
    }
    let x = k.lu().solve(&rhs)?;
    if !x.iter().all(|v| v.is_finite()) {
        return None;
    }
    let d: Vec<f64> = x.iter().take(dim).copied().collect();
    let mut lam = vec![0.0; m];
    for (r, &i) in act.iter().enumerate() {
        if x[dim + r] < -1e-10 {
            return None;
        }
        lam[i] = x[dim + r].max(0.0);
    }
    for (row, ci) in linear.a.chunks_exact(dim).zip(c) {
        if ci + row.iter().zip(&d).map(|(p, q)| p * q).sum::<f64>() < -1e-10 {
            return None;
        }
    }
    Some((d, lam))
}

/// The Clarabel solver of the QP subproblems, built at its first use and kept across the
/// steps of one solve (the patterns of `P` and `A` are fixed, later QPs update values).
struct ClarabelQp {
    dim: usize,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    a_csc: CscMatrix<f64>,
    settings: DefaultSettings<f64>,
    solver: Option<DefaultSolver<f64>>,
}

impl ClarabelQp {
    fn new(linear: &Linear, dim: usize) -> Result<Self> {
        let m = linear.b.len();
        // Clarabel's form: min d^T P d / 2 + q^T d s.t. -A d + s = c, s >= 0; P the dense
        // upper triangle (column j holds rows 0..=j), A's pattern its nonzeros.
        let p_colptr: Vec<usize> = (0..=dim).map(|j| j * (j + 1) / 2).collect();
        let p_rowval: Vec<usize> = (0..dim).flat_map(|j| 0..=j).collect();
        let (mut a_colptr, mut a_rowval, mut a_nzval) = (vec![0usize], Vec::new(), Vec::new());
        for j in 0..dim {
            for i in 0..m {
                let v = linear.a[i * dim + j];
                if v != 0.0 {
                    a_rowval.push(i);
                    a_nzval.push(-v);
                }
            }
            a_colptr.push(a_rowval.len());
        }
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(100)
            .tol_gap_abs(1e-9)
            .tol_gap_rel(1e-9)
            .tol_feas(1e-9)
            .build()
            .map_err(|e| Error::InvalidInput(format!("MPC SQP settings: {e}")))?;
        Ok(Self {
            dim,
            p_colptr,
            p_rowval,
            a_csc: CscMatrix::new(m, dim, a_colptr, a_rowval, a_nzval),
            settings,
            solver: None,
        })
    }

    /// The step, the multipliers and the slacks of the QP with the ridged Hessian `hr`
    /// (`dim x dim`), or None when Clarabel did not solve it; with its iterations.
    #[allow(clippy::type_complexity)]
    fn solve(
        &mut self,
        hr: &[f64],
        g: &[f64],
        c: &[f64],
    ) -> Result<(Option<(Vec<f64>, Vec<f64>, Vec<f64>)>, usize)> {
        let dim = self.dim;
        let p_vals: Vec<f64> = (0..dim)
            .flat_map(|j| (0..=j).map(move |i| hr[i * dim + j]))
            .collect();
        let qp = match self.solver.as_mut() {
            None => {
                let p_csc = CscMatrix::new(dim, dim, self.p_colptr.clone(), self.p_rowval.clone(), p_vals);
                let cones = [SupportedConeT::NonnegativeConeT(c.len())];
                let s = DefaultSolver::new(&p_csc, g, &self.a_csc, c, &cones, self.settings.clone())
                    .map_err(|e| Error::InvalidInput(format!("MPC SQP subproblem: {e}")))?;
                self.solver.insert(s)
            }
            Some(s) => {
                s.update_P(&p_vals)
                    .and_then(|_| s.update_q(&g.to_vec()))
                    .and_then(|_| s.update_b(&c.to_vec()))
                    .map_err(|e| Error::InvalidInput(format!("MPC SQP update: {e}")))?;
                s
            }
        };
        qp.solve();
        let sol = &qp.solution;
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let steps = sol.iterations as usize;
        if !matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved)
            || !finite(&sol.x)
            || !finite(&sol.z)
        {
            return Ok((None, steps));
        }
        Ok((Some((sol.x.clone(), sol.z.clone(), sol.s.clone())), steps))
    }
}

/// Minimises `cost` subject to `linear` (`a z + b >= 0`) by SQP from `start`, which must
/// satisfy the constraints (to rounding): each step solves the QP
/// `min g^T d + d^T H d / 2` s.t. `a (z + d) + b >= 0` with `H` the Newton Hessian of
/// [`MpcCost::cost_grad_newton_hessian`] where it is positive definite, else the
/// Gauss-Newton Hessian of [`MpcCost::cost_grad_hessian`] (either plus a ridge of `1e-10`
/// of its largest diagonal), by Goldfarb-Idnani's dual method ([`SqpQp::Dual`]; each QP
/// first from a guess of its active rows, [`crate::qp::DualQp::solve_guessed`]: the rows
/// the start sits on, then the previous QP's with positive multipliers; the Clarabel
/// reference takes the Gauss-Newton Hessian), cut back to stay feasible, and takes
/// the largest `t` in `1, 1/2, 1/4, ..` with Armijo's decrease of the true cost (the merit
/// function: with linear constraints every iterate is feasible, the costs never increase).
/// Stops when the KKT residual at the point, with the QP's multipliers, is at most `tol`
/// (see [`kkt_residual`]), or after `max_iterations` steps. `cancel` is asked before each
/// QP and each cost evaluation. [`solve_sqp_with`] picks the QP method.
///
/// # Errors
/// [`Error::InvalidInput`] for sizes that do not match the cost's horizon, values that are
/// not finite, `tol` not positive, `max_iterations` outside `1..=`[`MAX_SQP_ITERATIONS`] or
/// a start that breaks a constraint by more than `1e-9`; [`Error::Interrupted`] when
/// `cancel` said so.
///
/// ```
/// use trinav_core::cancel::Never;
/// use trinav_core::mpc::{solve_sqp, Linear, MpcCost, MpcParams, MpcWeights, SqpStatus};
/// let p = MpcParams { dt: 0.1, a: 0.5, b: 0.5, eps: 0.01, robot_radius: 0.2, obstacle_range: 0.45 };
/// let w = MpcWeights { pos: 1.0, head: 0.3, obs: 0.5, dv: 4.0, dw: 0.4, v: 0.5, w: 0.05 };
/// // Track a point 0.05 m ahead from rest; the DWA says (0.5, 0).
/// let cost = MpcCost::new(p, w, [0.0; 5], vec![[0.05, 0.0, 0.0]], [0.0; 2], [0.5, 0.0],
///     vec![], vec![], vec![]).unwrap();
/// // 0 <= v <= 1, |omega| <= 1
/// let linear = Linear { a: vec![1.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, -1.0], b: vec![0.0, 1.0, 1.0, 1.0] };
/// let s = solve_sqp(&cost, None, &linear, &[0.5, 0.0], 1e-8, 50, &Never).unwrap();
/// assert_eq!(s.status, SqpStatus::Converged);
/// assert!(s.kkt <= 1e-8 && (0.0..=1.0).contains(&s.z[0]));
/// assert!(s.costs.windows(2).all(|c| c[1] <= c[0]));
/// ```
pub fn solve_sqp(
    cost: &MpcCost,
    world: Option<&World>,
    linear: &Linear,
    start: &[f64],
    tol: f64,
    max_iterations: usize,
    cancel: &dyn Cancel,
) -> Result<SqpSolution> {
    solve_sqp_with(
        cost,
        world,
        linear,
        start,
        tol,
        max_iterations,
        SqpQp::Dual,
        cancel,
    )
}

/// [`solve_sqp`] with the QP subproblems solved by `qp`.
///
/// # Errors
/// As [`solve_sqp`].
#[allow(clippy::too_many_arguments)]
pub fn solve_sqp_with(
    cost: &MpcCost,
    world: Option<&World>,
    linear: &Linear,
    start: &[f64],
    tol: f64,
    max_iterations: usize,
    qp: SqpQp,
    cancel: &dyn Cancel,
) -> Result<SqpSolution> {
    let dim = 2 * cost.horizon();
    let m = linear.b.len();
    if start.len() != dim || linear.a.len() != m * dim {
        return Err(Error::InvalidInput(format!(
            "MPC SQP needs start (2N = {dim}) and A (m x {dim}) for m = {m} rows of b; got {} \
             and {}",
            start.len(),
            linear.a.len()
        )));
    }
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !(finite(start) && finite(&linear.a) && finite(&linear.b)) {
        return Err(Error::InvalidInput("MPC SQP inputs must be finite".into()));
    }
    if !(tol.is_finite() && tol > 0.0) {
        return Err(Error::InvalidInput(format!(
            "MPC SQP tolerance must be finite and > 0, got {tol}"
        )));
    }
    if !(1..=MAX_SQP_ITERATIONS).contains(&max_iterations) {
        return Err(Error::InvalidInput(format!(
            "MPC SQP max_iterations must be in 1..={MAX_SQP_ITERATIONS}, got {max_iterations}"
        )));
    }
    // The rows sparse: each of the MPC's touches one or two commands.
    let sparse = Rows::from_dense(&linear.a, dim)?;
    let rows = |z: &[f64], c: &mut [f64]| {
        for (i, ci) in c.iter_mut().enumerate() {
            *ci = linear.b[i] + sparse.dot(i, z);
        }
    };
    let mut c = vec![0.0; m];
    rows(start, &mut c);
    let violation = c.iter().fold(0.0f64, |v, &ci| v.max(-ci));
    if violation > 1e-9 {
        return Err(Error::InvalidInput(format!(
            "MPC SQP start breaks a constraint by {violation:.3e}"
        )));
    }
    debug_assert!(dim <= 2 * MAX_HORIZON);

    let mut dual = match qp {
        SqpQp::Dual => Some(DualQp::new(dim)?),
        SqpQp::Clarabel => None,
    };
    let mut clarabel: Option<ClarabelQp> = None;
    let (mut qp_solves, mut qp_steps, mut qp_seconds) = (0usize, 0usize, 0.0f64);
    let mut qp_guessed = 0usize;
    // The first QP's guess of its active rows: those the start sits on. Each later QP's:
    // the rows active with a positive multiplier in the one before. A wrong guess costs
    // one small factorisation and leaves the answer to the dual method (see
    // `DualQp::solve_guessed`).
    let mut guess: Vec<usize> = (0..m).filter(|&i| c[i].abs() <= 1e-12).collect();

    let mut evaluations = 0usize;
    let mut z = start.to_vec();
    let mut g = vec![0.0; dim];
    let mut h = vec![0.0; dim * dim];
    let mut hr = vec![0.0; dim * dim];
    // The dual method takes the Newton Hessian where it is positive definite (Cholesky
    // succeeds), else the Gauss-Newton one; Clarabel, the reference, the Gauss-Newton one.
    let newton = qp == SqpQp::Dual;
    let mut f = cost.eval(world, &z, &mut g, Some(&mut h), newton);
    evaluations += 1;
    let mut costs = vec![f];
    let (mut zt, mut gt, mut ad) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; m]);
    let mut stat = vec![0.0; dim];
    let mut iterations = 0;
    let mut multipliers = vec![0.0; m];
    let mut kkt = f64::NAN;
    let status = loop {
        if cancel.cancelled() {
            return Err(Error::Interrupted);
        }
        let ridged = |h: &[f64], hr: &mut [f64]| {
            // A tiny ridge keeps H positive definite when every command weight is 0.
            let ridge = 1e-10 * (1.0 + (0..dim).map(|i| h[i * dim + i]).fold(0.0, f64::max));
            hr.copy_from_slice(h);
            (0..dim).for_each(|i| hr[i * dim + i] += ridge);
        };
        ridged(&h, &mut hr);
        let clock = Instant::now();
        qp_solves += 1;
        let mut step = None;
        if let Some(dq) = dual.as_mut() {
            let mut status = dq.solve_guessed(&hr, &g, &sparse, &c, &guess)?;
            qp_steps += dq.iterations();
            if status == QpStatus::NotPositiveDefinite && newton {
                // The Newton Hessian is indefinite here: the Gauss-Newton one is not.
                if cancel.cancelled() {
                    return Err(Error::Interrupted);
                }
                cost.eval(world, &z, &mut g, Some(&mut h), false);
                evaluations += 1;
                ridged(&h, &mut hr);
                status = dq.solve_guessed(&hr, &g, &sparse, &c, &guess)?;
                qp_steps += dq.iterations();
            }
            qp_guessed += usize::from(dq.guessed());
            // The next QP's guess: the rows that hold this answer (positive multipliers).
            guess.clear();
            if status == QpStatus::Optimal {
                guess.extend(dq.active().iter().copied().filter(|&i| dq.multipliers()[i] > 0.0));
            }
            if status == QpStatus::Optimal {
                multipliers.copy_from_slice(dq.multipliers());
                step = Some(dq.x().to_vec());
            }
        }
        if step.is_none() {
            // Clarabel: the reference, or the fallback of a dual solve that failed.
            if clarabel.is_none() {
                clarabel = Some(ClarabelQp::new(linear, dim)?);
            }
            let Some(cq) = clarabel.as_mut() else {
                unreachable!("set above")
            };
            let (answer, steps) = cq.solve(&hr, &g, &c)?;
            qp_steps += steps;
            let Some((d, lam, slack)) = answer else {
                qp_seconds += clock.elapsed().as_secs_f64();
                break SqpStatus::QpFailed;
            };
            for (mi, &li) in multipliers.iter_mut().zip(&lam) {
                *mi = li.max(0.0);
            }
            kkt = kkt_sparse(&sparse, &c, &g, &multipliers, &mut stat);
            let mut d = d;
            if kkt > tol {
                // A step that the model says gains (almost) nothing while the test fails
                // is the interior point's inexactness at an active set: polish it.
                let gd: f64 = g.iter().zip(&d).map(|(p, q)| p * q).sum();
                let dhd: f64 = (0..dim)
                    .map(|i| d[i] * (0..dim).map(|j| h[i * dim + j] * d[j]).sum::<f64>())
                    .sum();
                if -(gd + 0.5 * dhd) <= tol * tol {
                    if let Some((dp, lp)) = polish(&h, &g, linear, &c, &slack, &lam, dim) {
                        let kp = kkt_sparse(&sparse, &c, &g, &lp, &mut stat);
                        if kp < kkt {
                            (d, multipliers) = (dp, lp);
                        }
                    }
                }
            }
            step = Some(d);
        }
        qp_seconds += clock.elapsed().as_secs_f64();
        let Some(d) = step else {
            unreachable!("a step or a break above")
        };
        kkt = kkt_sparse(&sparse, &c, &g, &multipliers, &mut stat);
        if kkt <= tol {
            break SqpStatus::Converged;
        }
        if iterations == max_iterations {
            break SqpStatus::IterationLimit;
        }
        let d = &d;
        // The largest t <= 1 keeping every row satisfied to FEASIBLE_SLACK: a QP's answer
        // meets its rows only to rounding (the interior point's to its tolerance), and a
        // row active now (c = 0) would otherwise stop the step at t = 0.
        for (i, adi) in ad.iter_mut().enumerate() {
            *adi = sparse.dot(i, d);
        }
        let t_max = c
            .iter()
            .zip(&ad)
            .filter(|(_, &adi)| adi < 0.0)
            .fold(1.0f64, |t, (&ci, &adi)| {
                t.min((ci.max(0.0) + FEASIBLE_SLACK) / -adi)
            });
        let slope: f64 = g.iter().zip(d).map(|(p, q)| p * q).sum();
        // (a nan slope counts as no descent)
        if slope.is_nan() || slope >= 0.0 || t_max <= 0.0 {
            break SqpStatus::Stalled;
        }
        let mut t = t_max;
        let mut accepted = None;
        for _ in 0..MAX_BACKTRACKS {
            if cancel.cancelled() {
                return Err(Error::Interrupted);
            }
            for ((q, &zi), &di) in zt.iter_mut().zip(&z).zip(d) {
                *q = zi + t * di;
            }
            let ft = cost.eval(world, &zt, &mut gt, None, false);
            evaluations += 1;
            if ft <= f + ARMIJO * t * slope {
                accepted = Some(ft);
                break;
            }
            t *= 0.5;
        }
        let Some(ft) = accepted else {
            break SqpStatus::Stalled;
        };
        std::mem::swap(&mut z, &mut zt);
        f = cost.eval(world, &z, &mut g, Some(&mut h), newton);
        evaluations += 1;
        debug_assert!((f - ft).abs() <= 1e-12 * (1.0 + ft.abs()));
        rows(&z, &mut c);
        costs.push(f);
        iterations += 1;
        // The QP's multipliers may already certify the new point: then no QP is needed
        // for the test.
        let certified = kkt_sparse(&sparse, &c, &g, &multipliers, &mut stat);
        if certified <= tol {
            kkt = certified;
            break SqpStatus::Converged;
        }
    };
    if status == SqpStatus::QpFailed {
        kkt = f64::NAN;
    }
    Ok(SqpSolution {
        z,
        cost: f,
        status,
        iterations,
        evaluations,
        kkt,
        multipliers,
        costs,
        qp_solves,
        qp_steps,
        qp_seconds,
        qp_guessed,
    })
}
