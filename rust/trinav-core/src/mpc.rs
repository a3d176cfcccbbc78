//! The MPC refinement's cost, its exact gradient, and its SLSQP solve.
//!
//! The problem is the one `trinav.control.mpc` documents (its module docs are the
//! reference for every term): commands `z = (v_0 .. v_{N-1}, omega_0 .. omega_{N-1})`, each
//! held for `dt` through the unicycle with first-order velocity lags, a smooth tracking
//! cost to the DWA rollout, a hinge-squared clearance penalty, smoothness and stay-near-DWA
//! terms, and linear bounds and rate limits `A z + b >= 0`.
//!
//! [`MpcCost::cost_grad`] evaluates the cost and its gradient by forward-mode sensitivities,
//! `O(N^2 + N m)` for `m` circles and disks. [`solve`] minimises it with SLSQP (Kraft's
//! algorithm, from the `slsqp` crate) in the scaled variable `y`, `z = start + L y`, with
//! every evaluation in Rust: no interpreter call per iteration.

use crate::cancel::Cancel;
use crate::dwa::MovingDisk;
use crate::error::{Error, Result};
use crate::geometry::{Kinds, ShapeKind, World};
use nalgebra::Point2;
use std::cell::Cell;
use std::f64::consts::{PI, TAU};

/// Largest horizon [`MpcCost::new`] takes (the Python config's limit).
pub const MAX_HORIZON: usize = 50;
/// Most circles plus disks one cost takes.
pub const MAX_OBSTACLES: usize = 1 << 16;
/// Most evaluations one [`solve`] may be given.
pub const MAX_EVALUATIONS: usize = 100_000;

/// The kinds of the shape term: polygons, boxes and wall segments (the circles and the
/// bounds have their own terms).
pub const SHAPE_KINDS: Kinds = Kinds::of(&[ShapeKind::Polygon, ShapeKind::Box, ShapeKind::Wall]);

/// The weights of the cost terms (units as in the Python config).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcWeights {
    pub pos: f64,
    pub head: f64,
    pub obs: f64,
    pub dv: f64,
    pub dw: f64,
    pub v: f64,
    pub w: f64,
}

/// One wall of the world's bounds: the robot disk's clearance from it is
/// `sign * p[axis] - offset` (m; axis 0 = x, 1 = y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundWall {
    pub axis: usize,
    pub sign: f64,
    pub offset: f64,
}

/// Everything one MPC cost reads, validated by [`MpcCost::new`].
#[derive(Debug, Clone)]
pub struct MpcCost {
    dt: f64,
    /// `dt / tau_v` and `dt / tau_omega`, in (0, 2).
    a: f64,
    b: f64,
    eps: f64,
    weights: MpcWeights,
    robot_radius: f64,
    obstacle_range: f64,
    state: [f64; 5],
    reference: Vec<[f64; 3]>,
    previous: [f64; 2],
    dwa: [f64; 2],
    circles: Vec<[f64; 3]>,
    disks: Vec<MovingDisk>,
    walls: Vec<BoundWall>,
}

/// The scalar parameters of a cost: step, lags as fractions per step, smoothing, radius,
/// obstacle range (s, 1, 1, m, m, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcParams {
    pub dt: f64,
    pub a: f64,
    pub b: f64,
    pub eps: f64,
    pub robot_radius: f64,
    pub obstacle_range: f64,
}

fn bad(what: &str, value: impl std::fmt::Display) -> Error {
    Error::InvalidInput(format!("MPC {what} must be finite, got {value}"))
}

impl MpcCost {
    /// A cost over `reference.len()` steps (the horizon N, 1..=[`MAX_HORIZON`]):
    /// `reference[k]` the `(x, y, theta)` the state after command `k` tracks, `state` the
    /// start `(x, y, theta, v, omega)`, `previous` the last applied command, `dwa` the DWA
    /// command, `circles` `(x, y, r)` fixed, `disks` moving (each counted where it is at the
    /// time `(k + 1) dt` of the state it is measured against), `walls` the bounds' walls
    /// kept. The shape term (the nearest polygon, box or wall segment) is the World's handed
    /// to [`MpcCost::cost_grad`], when one is.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a horizon out of range, too many obstacles, a value that
    /// is not finite, `dt`, `eps` or `obstacle_range` not positive, `a` or `b` outside
    /// `(0, 2)`, a negative weight or radius, or a wall axis other than 0 or 1.
    ///
    /// ```
    /// use trinav_core::mpc::{MpcCost, MpcParams, MpcWeights};
    /// let p = MpcParams { dt: 0.1, a: 0.5, b: 0.5, eps: 0.01, robot_radius: 0.2, obstacle_range: 0.45 };
    /// let w = MpcWeights { pos: 1.0, head: 0.3, obs: 0.5, dv: 4.0, dw: 0.4, v: 0.5, w: 0.05 };
    /// let cost = MpcCost::new(p, w, [0.0; 5], vec![[0.0, 0.0, 0.0]], [0.0; 2], [0.0; 2],
    ///     vec![], vec![], vec![]).unwrap();
    /// assert_eq!(cost.horizon(), 1);
    /// ```
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        params: MpcParams,
        weights: MpcWeights,
        state: [f64; 5],
        reference: Vec<[f64; 3]>,
        previous: [f64; 2],
        dwa: [f64; 2],
        circles: Vec<[f64; 3]>,
        disks: Vec<MovingDisk>,
        walls: Vec<BoundWall>,
    ) -> Result<Self> {
        let n = reference.len();
        if !(1..=MAX_HORIZON).contains(&n) {
            return Err(Error::InvalidInput(format!(
                "MPC horizon must be in 1..={MAX_HORIZON}, got {n}"
            )));
        }
        if circles.len() + disks.len() > MAX_OBSTACLES {
            return Err(Error::InvalidInput(format!(
                "MPC takes at most {MAX_OBSTACLES} circles and disks, got {}",
                circles.len() + disks.len()
            )));
        }
        let MpcParams {
            dt,
            a,
            b,
            eps,
            robot_radius,
            obstacle_range,
        } = params;
        for (what, v) in [("dt", dt), ("eps", eps), ("obstacle_range", obstacle_range)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidInput(format!(
                    "MPC {what} must be finite and > 0, got {v}"
                )));
            }
        }
        for (what, v) in [("a", a), ("b", b)] {
            // dt / tau below 2: the explicit lag update is stable (the kinematic model's rule).
            if !(v > 0.0 && v < 2.0) {
                return Err(Error::InvalidInput(format!(
                    "MPC lag fraction {what} = dt / tau must be in (0, 2), got {v}"
                )));
            }
        }
        if !(robot_radius.is_finite() && robot_radius >= 0.0) {
            return Err(Error::InvalidInput(format!(
                "MPC robot_radius must be finite and >= 0, got {robot_radius}"
            )));
        }
        let MpcWeights {
            pos,
            head,
            obs,
            dv,
            dw,
            v,
            w,
        } = weights;
        for (what, x) in [
            ("w_pos", pos),
            ("w_head", head),
            ("w_obs", obs),
            ("w_dv", dv),
            ("w_dw", dw),
            ("w_v", v),
            ("w_w", w),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(Error::InvalidInput(format!(
                    "MPC weight {what} must be finite and >= 0, got {x}"
                )));
            }
        }
        if let Some(x) = state.iter().chain(&previous).chain(&dwa).find(|x| !x.is_finite()) {
            return Err(bad("state, previous and DWA commands", x));
        }
        if let Some(x) = reference.iter().flatten().find(|x| !x.is_finite()) {
            return Err(bad("reference", x));
        }
        if let Some(c) = circles
            .iter()
            .find(|c| !c.iter().all(|x| x.is_finite()) || c[2] < 0.0)
        {
            return Err(Error::InvalidInput(format!(
                "MPC circle {c:?} must be finite with r >= 0"
            )));
        }
        if let Some(d) = disks
            .iter()
            .find(|d| ![d.x, d.y, d.r, d.vx, d.vy].iter().all(|x| x.is_finite()) || d.r < 0.0)
        {
            return Err(Error::InvalidInput(format!(
                "MPC disk {d:?} must be finite with r >= 0"
            )));
        }
        if let Some(wall) = walls
            .iter()
            .find(|w| w.axis > 1 || !w.sign.is_finite() || !w.offset.is_finite())
        {
            return Err(Error::InvalidInput(format!(
                "MPC bound wall {wall:?} is not valid"
            )));
        }
        Ok(Self {
            dt,
            a,
            b,
            eps,
            weights,
            robot_radius,
            obstacle_range,
            state,
            reference,
            previous,
            dwa,
            circles,
            disks,
            walls,
        })
    }

    /// The horizon N.
    pub fn horizon(&self) -> usize {
        self.reference.len()
    }

    /// The cost at `z` (`2N` values), with its gradient written to `grad` (`2N`). `world`,
    /// when given, makes the shape term (its nearest polygon, box or wall segment; its
    /// circles and bounds are not read: they are the cost's own circles and walls).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when `z` or `grad` is not `2N` long.
    pub fn cost_grad(&self, world: Option<&World>, z: &[f64], grad: &mut [f64]) -> Result<f64> {
        let n = self.horizon();
        if z.len() != 2 * n || grad.len() != 2 * n {
            return Err(Error::InvalidInput(format!(
                "MPC z and gradient must have 2N = {} values, got {} and {}",
                2 * n,
                z.len(),
                grad.len()
            )));
        }
        Ok(self.eval(world, z, grad, None, false))
    }

    /// The cost at `z`, its gradient (`grad`, `2N`) and its generalised Gauss-Newton
    /// Hessian (`hess`, `2N x 2N` row-major, symmetric positive semidefinite): the exact
    /// Hessian of the constant quadratic command terms plus, for each predicted state, the
    /// state sensitivities `J_k` (of `x, y, theta` to `z`) around the curvature of the
    /// convex outer functions, `J_k^T H_k J_k`: the smoothed norm's and absolute value's
    /// exact Hessians, and `2 grad(pen) grad(pen)^T` for each clearance penalty `pen^2` (the
    /// Gauss-Newton term of a squared residual). It leaves out the model's second
    /// derivatives and the penalties' `2 pen Hess(pen)`, so it is never indefinite; this is
    /// the Hessian model of [`solve_sqp`].
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when `z` or `grad` is not `2N` long or `hess` not `4N^2`.
    pub fn cost_grad_hessian(
        &self,
        world: Option<&World>,
        z: &[f64],
        grad: &mut [f64],
        hess: &mut [f64],
    ) -> Result<f64> {
        self.check_hessian_sizes(z, grad, hess)?;
        Ok(self.eval(world, z, grad, Some(hess), false))
    }

    /// The cost at `z`, its gradient (`grad`, `2N`) and its Newton Hessian (`hess`, `2N x
    /// 2N` row-major, symmetric, possibly indefinite): the Gauss-Newton Hessian of
    /// [`MpcCost::cost_grad_hessian`] plus the terms it leaves out, the model's second
    /// derivatives (the positions' curvature in the commands, weighted by the cost's
    /// gradient at each state) and each circle or disk penalty's `2 pen Hess(pen)`. The
    /// exact Hessian wherever the cost is twice differentiable, except the shape term
    /// (nearest polygon, box or wall segment), which keeps its Gauss-Newton curvature.
    /// [`solve_sqp`] takes it when it is positive definite: the Gauss-Newton model misses
    /// the radial curvature of the tracking term (a smoothed norm, linear along the error),
    /// which makes its SQP converge linearly.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when `z` or `grad` is not `2N` long or `hess` not `4N^2`.
    ///
    /// ```
    /// use trinav_core::mpc::{MpcCost, MpcParams, MpcWeights};
    /// let p = MpcParams { dt: 0.1, a: 0.5, b: 0.5, eps: 0.01, robot_radius: 0.2, obstacle_range: 0.45 };
    /// let w = MpcWeights { pos: 1.0, head: 0.3, obs: 0.5, dv: 4.0, dw: 0.4, v: 0.5, w: 0.05 };
    /// let cost = MpcCost::new(p, w, [0.0; 5], vec![[0.1, 0.05, 0.0], [0.2, 0.1, 0.0]], [0.0; 2],
    ///     [0.5, 0.0], vec![[0.3, 0.3, 0.1]], vec![], vec![]).unwrap();
    /// let z = [0.4, 0.5, 0.2, 0.1];
    /// let (mut g, mut h) = ([0.0; 4], [0.0; 16]);
    /// cost.cost_grad_newton_hessian(None, &z, &mut g, &mut h).unwrap();
    /// // Central differences of the gradient along omega_0.
    /// let (mut gp, mut gm) = ([0.0; 4], [0.0; 4]);
    /// cost.cost_grad(None, &[0.4, 0.5, 0.2 + 1e-6, 0.1], &mut gp).unwrap();
    /// cost.cost_grad(None, &[0.4, 0.5, 0.2 - 1e-6, 0.1], &mut gm).unwrap();
    /// for i in 0..4 {
    ///     assert!((h[i * 4 + 2] - (gp[i] - gm[i]) / 2e-6).abs() < 1e-5);
    /// }
    /// ```
    pub fn cost_grad_newton_hessian(
        &self,
        world: Option<&World>,
        z: &[f64],
        grad: &mut [f64],
        hess: &mut [f64],
    ) -> Result<f64> {
        self.check_hessian_sizes(z, grad, hess)?;
        Ok(self.eval(world, z, grad, Some(hess), true))
    }

    /// Fails unless `z` and `grad` have `2N` values and `hess` `4N^2`.
    fn check_hessian_sizes(&self, z: &[f64], grad: &[f64], hess: &[f64]) -> Result<()> {
        let n = self.horizon();
        if z.len() != 2 * n || grad.len() != 2 * n || hess.len() != 4 * n * n {
            return Err(Error::InvalidInput(format!(
                "MPC z, gradient and Hessian must have 2N = {}, 2N and 4N^2 values, got {}, {} \
                 and {}",
                2 * n,
                z.len(),
                grad.len(),
                hess.len()
            )));
        }
        Ok(())
    }

    /// The body of [`MpcCost::cost_grad`] for checked sizes. The float operations follow
    /// the plain-float evaluator of the Python module step by step.
    /// With `hess` (checked `4N^2`), also the Gauss-Newton Hessian of
    /// [`MpcCost::cost_grad_hessian`], or with `newton` the Newton Hessian of
    /// [`MpcCost::cost_grad_newton_hessian`].
    pub(crate) fn eval(
        &self,
        world: Option<&World>,
        z: &[f64],
        grad: &mut [f64],
        mut hess: Option<&mut [f64]>,
        newton: bool,
    ) -> f64 {
        let n = self.horizon();
        let dim = 2 * n;
        if let Some(h) = hess.as_deref_mut() {
            h.fill(0.0);
        }
        let (vc, wc) = z.split_at(n);
        let (gv, gw) = grad.split_at_mut(n);
        gv.fill(0.0);
        gw.fill(0.0);
        let (dt, a, b) = (self.dt, self.a, self.b);
        let (ma, mb) = (1.0 - a, 1.0 - b);
        let [x0, y0, th0, v0, w0] = self.state;
        let (eps, e2) = (self.eps, self.eps * self.eps);
        let MpcWeights {
            pos: wpos,
            head: whead,
            obs: wobs,
            dv: wdv,
            dw: wdw,
            v: wv,
            w: ww,
        } = self.weights;
        let inv = 1.0 / self.obstacle_range;
        let rad = self.robot_radius;
        let scap = rad + self.obstacle_range;
        let sgain = 2.0 * wobs * inv;
        // Forward sensitivities, O(N) each: dv_k/dv_j, domega_k/domega_j, dtheta/domega_j,
        // and of x and y to v_j and omega_j.
        let mut buf = [0.0f64; 7 * MAX_HORIZON];
        let (dvv, rest) = buf.split_at_mut(MAX_HORIZON);
        let (dww, rest) = rest.split_at_mut(MAX_HORIZON);
        let (dthw, rest) = rest.split_at_mut(MAX_HORIZON);
        let (dxv, rest) = rest.split_at_mut(MAX_HORIZON);
        let (dxw, rest) = rest.split_at_mut(MAX_HORIZON);
        let (dyv, dyw) = rest.split_at_mut(MAX_HORIZON);
        let (mut x, mut y, mut th, mut v, mut w) = (x0, y0, th0, v0, w0);
        let mut cost = 0.0;
        // For the Newton Hessian's model terms: per step k the gradient of the cost at the
        // state (gx, gy), the pre-step heading's cosine and sine, the lagged speed, and the
        // sensitivities dv_k/dv_p (p <= k) and dtheta_k/domega_q (q < k) of that step.
        let newton = newton && hess.is_some();
        let mut model = if newton {
            vec![0.0; 5 * n + 2 * n * n]
        } else {
            Vec::new()
        };
        for k in 0..n {
            v += (vc[k] - v) * a;
            w += (wc[k] - w) * b;
            for j in 0..k {
                dvv[j] *= ma;
                dww[j] *= mb;
            }
            dvv[k] = a;
            dww[k] = b;
            let (co, si) = (th.cos(), th.sin());
            let (vcd, vsd, cdt, sdt) = (v * co * dt, v * si * dt, dt * co, dt * si);
            x += vcd;
            y += vsd;
            if newton {
                model[5 * n + 2 * k * n..5 * n + 2 * k * n + k + 1].copy_from_slice(&dvv[..=k]);
                model[5 * n + (2 * k + 1) * n..5 * n + (2 * k + 1) * n + k].copy_from_slice(&dthw[..k]);
                (model[2 * n + k], model[3 * n + k], model[4 * n + k]) = (co, si, v);
            }
            for j in 0..=k {
                // th is still the pre-step heading theta_k here
                dxv[j] += cdt * dvv[j];
                dyv[j] += sdt * dvv[j];
                dxw[j] -= vsd * dthw[j];
                dyw[j] += vcd * dthw[j];
            }
            th += w * dt;
            for j in 0..=k {
                dthw[j] += dt * dww[j];
            }
            let [xr, yr, thr] = self.reference[k];
            let (ex, ey) = (x - xr, y - yr);
            let nrm = (ex * ex + ey * ey + e2).sqrt();
            cost += wpos * (nrm - eps);
            let (mut gx, mut gy) = (wpos * ex / nrm, wpos * ey / nrm);
            let mut eth = th - thr;
            if !(-PI < eth && eth <= PI) {
                eth = PI - (PI - eth).rem_euclid(TAU);
            }
            let hn = (eth * eth + e2).sqrt();
            cost += whead * (hn - eps);
            let gth = whead * eth / hn;
            // The 3 x 3 curvature (x, y, theta) of this step's outer functions, for the
            // Gauss-Newton Hessian: d2 rho / de2 = (I - e e^T / nrm^2) / nrm, and
            // 2 grad(pen) grad(pen)^T = 2 u u^T / range^2 per penalty (u its unit normal).
            let want_h = hess.is_some();
            let (mut hxx, mut hxy, mut hyy, mut htt) = (0.0, 0.0, 0.0, 0.0);
            let gn = 2.0 * wobs * inv * inv;
            if want_h {
                let n3 = nrm * nrm * nrm;
                hxx = wpos * (ey * ey + e2) / n3;
                hyy = wpos * (ex * ex + e2) / n3;
                hxy = -wpos * ex * ey / n3;
                htt = whead * e2 / (hn * hn * hn);
            }
            let t = (k + 1) as f64 * dt;
            let circles = self.circles.iter().map(|&[cx, cy, r]| (cx, cy, r));
            let disks = self.disks.iter().map(|d| (d.x + d.vx * t, d.y + d.vy * t, d.r));
            for (cx, cy, r) in circles.chain(disks) {
                let rr = r + rad;
                let (dx, dy) = (x - cx, y - cy);
                let dist = (dx * dx + dy * dy).sqrt();
                let pen = 1.0 - (dist - rr) * inv;
                if pen > 0.0 {
                    cost += wobs * pen * pen;
                    if dist > 0.0 {
                        let g = -2.0 * wobs * inv * pen / dist;
                        gx += g * dx;
                        gy += g * dy;
                        if want_h {
                            let (ux, uy) = (dx / dist, dy / dist);
                            hxx += gn * ux * ux;
                            hxy += gn * ux * uy;
                            hyy += gn * uy * uy;
                            if newton {
                                // 2 w pen Hess(pen) = g (I - u u^T): the distance's
                                // curvature across the normal.
                                hxx += g * (1.0 - ux * ux);
                                hxy -= g * ux * uy;
                                hyy += g * (1.0 - uy * uy);
                            }
                        }
                    }
                }
            }
            for wall in &self.walls {
                let gain = 2.0 * wobs * inv * wall.sign;
                let p = if wall.axis == 0 { x } else { y };
                let pen = 1.0 - (wall.sign * p - wall.offset) * inv;
                if pen > 0.0 {
                    cost += wobs * pen * pen;
                    if wall.axis == 0 {
                        gx -= gain * pen;
                        hxx += gn;
                    } else {
                        gy -= gain * pen;
                        hyy += gn;
                    }
                }
            }
            if let Some(world) = world {
                let (d, g, _) = world.nearest_of(Point2::new(x, y), SHAPE_KINDS, scap);
                if d < scap {
                    let pen = 1.0 - (d - rad) * inv;
                    if pen > 0.0 {
                        cost += wobs * pen * pen;
                        gx -= sgain * pen * g.x;
                        gy -= sgain * pen * g.y;
                        hxx += gn * g.x * g.x;
                        hxy += gn * g.x * g.y;
                        hyy += gn * g.y * g.y;
                    }
                }
            }
            if newton {
                (model[k], model[n + k]) = (gx, gy);
            }
            for j in 0..=k {
                gv[j] += gx * dxv[j] + gy * dyv[j];
                gw[j] += gx * dxw[j] + gy * dyw[j] + gth * dthw[j];
            }
            if let Some(h) = hess.as_deref_mut() {
                // J_k^T H_k J_k over the 2 (k + 1) commands this state depends on, upper
                // triangle (mirrored below at the end). Column v_j is (dxv, dyv, 0), column
                // omega_j is (dxw, dyw, dthw); every v index is below every omega index, so
                // the blocks are v-v (q >= p), v-omega (all) and omega-omega (q >= p).
                let m = k + 1;
                let (xv, yv) = (&dxv[..m], &dyv[..m]);
                let (xw, yw, tw) = (&dxw[..m], &dyw[..m], &dthw[..m]);
                for p in 0..m {
                    let (ux, uy) = (hxx * xv[p] + hxy * yv[p], hxy * xv[p] + hyy * yv[p]);
                    let row = &mut h[p * dim..(p + 1) * dim];
                    for ((hq, qx), qy) in row[p..m].iter_mut().zip(&xv[p..]).zip(&yv[p..]) {
                        *hq += qx * ux + qy * uy;
                    }
                    for ((hq, qx), qy) in row[n..n + m].iter_mut().zip(xw).zip(yw) {
                        *hq += qx * ux + qy * uy;
                    }
                }
                for p in 0..m {
                    let (ux, uy) = (hxx * xw[p] + hxy * yw[p], hxy * xw[p] + hyy * yw[p]);
                    let ut = htt * tw[p];
                    let row = &mut h[(n + p) * dim + n + p..(n + p) * dim + n + m];
                    let cols = xw[p..].iter().zip(&yw[p..]).zip(&tw[p..]);
                    for (hq, ((qx, qy), qt)) in row.iter_mut().zip(cols) {
                        *hq += qx * ux + qy * uy + qt * ut;
                    }
                }
            }
        }
        if let (true, Some(h)) = (newton, hess.as_deref_mut()) {
            // The model's second derivatives: x after step k is x_0 + sum_{i <= k} dt v_i
            // cos(theta_i), v_i linear in the v commands and the pre-step heading theta_i
            // linear in the omega commands, so sum_k (gx_k Hess x_k + gy_k Hess y_k) is a
            // sum over steps i of rank-one terms weighted by the suffix sums G_i = sum_{k >=
            // i} (gx_k, gy_k): v-omega dt (Gy cos - Gx sin) dv_i dtheta_i^T, omega-omega
            // -dt v_i (Gx cos + Gy sin) dtheta_i dtheta_i^T (upper triangle, mirrored below).
            let (mut sx, mut sy) = (0.0, 0.0);
            for i in (0..n).rev() {
                sx += model[i];
                sy += model[n + i];
                let (co, si, vi) = (model[2 * n + i], model[3 * n + i], model[4 * n + i]);
                let alpha = dt * (sy * co - sx * si);
                let beta = -dt * vi * (sx * co + sy * si);
                let dv = &model[5 * n + 2 * i * n..5 * n + 2 * i * n + i + 1];
                let dth = &model[5 * n + (2 * i + 1) * n..5 * n + (2 * i + 1) * n + i];
                for (p, &dvp) in dv.iter().enumerate() {
                    let s = alpha * dvp;
                    for (hq, &dq) in h[p * dim + n..p * dim + n + i].iter_mut().zip(dth) {
                        *hq += s * dq;
                    }
                }
                for (p, &dp) in dth.iter().enumerate() {
                    let s = beta * dp;
                    let row = &mut h[(n + p) * dim + n + p..(n + p) * dim + n + i];
                    for (hq, &dq) in row.iter_mut().zip(&dth[p..]) {
                        *hq += s * dq;
                    }
                }
            }
        }
        let [vd, wd] = self.dwa;
        let [mut pv, mut pw] = self.previous;
        for k in 0..n {
            let (uv, uw) = (vc[k], wc[k]);
            let (dv, dw) = (uv - pv, uw - pw);
            let (ev, ew) = (uv - vd, uw - wd);
            cost += wdv * dv * dv + wdw * dw * dw + wv * ev * ev + ww * ew * ew;
            let (sdv, sdw) = (2.0 * wdv * dv, 2.0 * wdw * dw);
            gv[k] += sdv + 2.0 * wv * ev;
            gw[k] += sdw + 2.0 * ww * ew;
            if k > 0 {
                gv[k - 1] -= sdv;
                gw[k - 1] -= sdw;
            }
            pv = uv;
            pw = uw;
        }
        if let Some(h) = hess {
            // The quadratic command terms' constant Hessian: 2 w (D^T D) + 2 w_ref I per
            // block, D the first differences (from the previous command).
            for (off, wr, wref) in [(0, wdv, wv), (n, wdw, ww)] {
                for k in 0..n {
                    let i = off + k;
                    let diff = if k + 1 < n { 2.0 } else { 1.0 };
                    h[i * dim + i] += 2.0 * (wr * diff + wref);
                    if k + 1 < n {
                        h[i * dim + i + 1] -= 2.0 * wr;
                    }
                }
            }
            for i in 0..dim {
                for j in 0..i {
                    h[i * dim + j] = h[j * dim + i];
                }
            }
        }
        cost
    }
}

/// Linear inequalities `a z + b >= 0`: `a` row-major `(m, 2N)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Linear {
    pub a: Vec<f64>,
    pub b: Vec<f64>,
}

impl Linear {
    /// The MPC's `8N` rows over the `2N` commands `z = (v_0 .. v_{N-1}, omega_0 ..
    /// omega_{N-1})`, in the order the Python controller builds them: per step `k` the
    /// rate limits `|v_k - v_{k-1}| <= rate[0]` (m/s per step) and `|omega_k -
    /// omega_{k-1}| <= rate[1]` (rad/s per step), from `previous` `(v, omega)` at `k = 0`;
    /// then `v[0] <= v_k` and `omega_k >= -omega_max` for every command, then `v_k <=
    /// v[1]` and `omega_k <= omega_max`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for `n` outside `1 ..= MAX_HORIZON`.
    ///
    /// ```
    /// use trinav_core::mpc::Linear;
    /// let rows = Linear::limits(1, [0.5, 0.0], [0.0, 0.8], 1.2, [0.1, 0.3]).unwrap();
    /// // z = (v, omega) = (0.55, 0.2) keeps every row; (0.7, 0.0) breaks |dv| <= 0.1.
    /// let ok = |z: [f64; 2]| {
    ///     rows.b.iter().enumerate().all(|(i, b)| rows.a[2 * i] * z[0] + rows.a[2 * i + 1] * z[1] + b >= 0.0)
    /// };
    /// assert!(ok([0.55, 0.2]) && !ok([0.7, 0.0]));
    /// assert!(Linear::limits(0, [0.0; 2], [0.0, 1.0], 1.0, [0.1, 0.1]).is_err());
    /// ```
    pub fn limits(n: usize, previous: [f64; 2], v: [f64; 2], omega_max: f64, rate: [f64; 2]) -> Result<Self> {
        if !(1..=MAX_HORIZON).contains(&n) {
            return Err(Error::InvalidInput(format!(
                "MPC rows need a horizon in 1..={MAX_HORIZON}, got {n}"
            )));
        }
        let dim = 2 * n;
        let (lower, upper) = ([v[0], -omega_max], [v[1], omega_max]);
        let mut a = vec![0.0; 8 * n * dim];
        let mut b = vec![0.0; 8 * n];
        for k in 0..n {
            for (s, off) in [(0usize, 0usize), (1, n)] {
                let (row, col) = (4 * k + 2 * s, off + k);
                a[row * dim + col] = -1.0;
                a[(row + 1) * dim + col] = 1.0;
                b[row] = rate[s];
                b[row + 1] = rate[s];
                if k > 0 {
                    a[row * dim + col - 1] = 1.0;
                    a[(row + 1) * dim + col - 1] = -1.0;
                } else {
                    b[row] += previous[s];
                    b[row + 1] -= previous[s];
                }
            }
        }
        for i in 0..dim {
            let s = usize::from(i >= n);
            a[(4 * n + i) * dim + i] = 1.0;
            b[4 * n + i] = -lower[s];
            a[(6 * n + i) * dim + i] = -1.0;
            b[6 * n + i] = upper[s];
        }
        Ok(Self { a, b })
    }
}

/// How a [`solve`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveStatus {
    /// Converged: the cost changed by less than the tolerance, or the step vanished.
    Converged,
    /// The evaluation limit was reached.
    EvaluationLimit,
    /// Rounding stopped the progress (NLopt's `ROUNDOFF_LIMITED`): near a minimum the line
    /// search can no longer tell costs apart. The point is the best SLSQP found.
    RoundoffLimited,
    /// SLSQP failed (an inconsistent linearisation, a singular step, rounding).
    Failed,
}

/// The outcome of a [`solve`]: the final `z`, its cost, the status and the number of cost
/// evaluations.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    pub z: Vec<f64>,
    pub cost: f64,
    pub status: SolveStatus,
    pub evaluations: usize,
}

/// Minimises `cost` subject to `linear` (`a z + b >= 0`) by SLSQP, in the scaled variable
/// `y` with `z = start + L y` (`l` row-major `(2N, 2N)`; the identity for no scaling), from
/// `y = 0`. Stops when the cost changes by less than `ftol` (absolute) or after
/// `max_evaluations` evaluations. `cancel` is asked between evaluations, about once per
/// million obstacle distances.
///
/// # Errors
/// [`Error::InvalidInput`] for sizes that do not match the cost's horizon, values that are
/// not finite, `ftol` not positive, or `max_evaluations` outside `1..=`[`MAX_EVALUATIONS`];
/// [`Error::Interrupted`] when `cancel` said so.
///
/// ```
/// use trinav_core::cancel::Never;
/// use trinav_core::mpc::{solve, Linear, MpcCost, MpcParams, MpcWeights, SolveStatus};
/// let p = MpcParams { dt: 0.1, a: 0.5, b: 0.5, eps: 0.01, robot_radius: 0.2, obstacle_range: 0.45 };
/// let w = MpcWeights { pos: 1.0, head: 0.3, obs: 0.5, dv: 4.0, dw: 0.4, v: 0.5, w: 0.05 };
/// // Track a point 0.05 m ahead from rest; the DWA says (0.5, 0).
/// let cost = MpcCost::new(p, w, [0.0; 5], vec![[0.05, 0.0, 0.0]], [0.0; 2], [0.5, 0.0],
///     vec![], vec![], vec![]).unwrap();
/// // 0 <= v <= 1, |omega| <= 1
/// let linear = Linear { a: vec![1.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, -1.0], b: vec![0.0, 1.0, 1.0, 1.0] };
/// let identity = [1.0, 0.0, 0.0, 1.0];
/// let s = solve(&cost, None, &linear, &[0.5, 0.0], &identity, 1e-10, 100, &Never).unwrap();
/// assert_eq!(s.status, SolveStatus::Converged);
/// assert!((0.0..=1.0).contains(&s.z[0]));
/// let mut g = [0.0; 2];
/// assert!(s.cost <= cost.cost_grad(None, &[0.5, 0.0], &mut g).unwrap());
/// ```
#[allow(clippy::too_many_arguments)]
pub fn solve(
    cost: &MpcCost,
    world: Option<&World>,
    linear: &Linear,
    start: &[f64],
    l: &[f64],
    ftol: f64,
    max_evaluations: usize,
    cancel: &dyn Cancel,
) -> Result<Solution> {
    let dim = 2 * cost.horizon();
    let m = linear.b.len();
    if start.len() != dim || l.len() != dim * dim || linear.a.len() != m * dim {
        return Err(Error::InvalidInput(format!(
            "MPC solve needs start (2N = {dim}), L ({dim} x {dim}) and A (m x {dim}) for m = {m} \
             rows of b; got {}, {} and {}",
            start.len(),
            l.len(),
            linear.a.len()
        )));
    }
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !(finite(start) && finite(l) && finite(&linear.a) && finite(&linear.b)) {
        return Err(Error::InvalidInput("MPC solve inputs must be finite".into()));
    }
    if !(ftol.is_finite() && ftol > 0.0) {
        return Err(Error::InvalidInput(format!(
            "MPC ftol must be finite and > 0, got {ftol}"
        )));
    }
    if !(1..=MAX_EVALUATIONS).contains(&max_evaluations) {
        return Err(Error::InvalidInput(format!(
            "MPC max_evaluations must be in 1..={MAX_EVALUATIONS}, got {max_evaluations}"
        )));
    }
    // In y: A L y + (A start + b) >= 0; SLSQP (NLopt's convention) wants c(y) <= 0.
    let mut al = vec![0.0; m * dim];
    let mut by = linear.b.clone();
    for i in 0..m {
        let row = &linear.a[i * dim..(i + 1) * dim];
        by[i] += row.iter().zip(start).map(|(p, q)| p * q).sum::<f64>();
        for j in 0..dim {
            al[i * dim + j] = (0..dim).map(|k| row[k] * l[k * dim + j]).sum();
        }
    }
    let to_z = |y: &[f64], z: &mut [f64]| {
        for (i, zi) in z.iter_mut().enumerate() {
            *zi = start[i] + (0..dim).map(|k| l[i * dim + k] * y[k]).sum::<f64>();
        }
    };
    let evaluations = Cell::new(0usize);
    let work = cost.horizon() * (1 + cost.circles.len() + cost.disks.len());
    let check_every = ((1usize << 20) / work).max(1);
    let interrupted = Cell::new(false);
    let objective = |y: &[f64], grad: Option<&mut [f64]>, _: &mut ()| -> f64 {
        let count = evaluations.get() + 1;
        evaluations.set(count);
        if interrupted.get() || (count.is_multiple_of(check_every) && cancel.cancelled()) {
            // Every later evaluation returns at once; SLSQP ends within its limit.
            interrupted.set(true);
            if let Some(g) = grad {
                g.fill(f64::NAN);
            }
            return f64::NAN;
        }
        let mut z = [0.0; 2 * MAX_HORIZON];
        let mut gz = [0.0; 2 * MAX_HORIZON];
        let (z, gz) = (&mut z[..dim], &mut gz[..dim]);
        to_z(y, z);
        let f = cost.eval(world, z, gz, None, false);
        if let Some(g) = grad {
            // L^T times the gradient in z
            for (j, gj) in g.iter_mut().enumerate() {
                *gj = (0..dim).map(|i| l[i * dim + j] * gz[i]).sum();
            }
        }
        f
    };
    let rows: Vec<_> = (0..m)
        .map(|i| {
            let (row, off) = (&al[i * dim..(i + 1) * dim], by[i]);
            move |y: &[f64], grad: Option<&mut [f64]>, _: &mut ()| -> f64 {
                if let Some(g) = grad {
                    for (gj, r) in g.iter_mut().zip(row) {
                        *gj = -r;
                    }
                }
                -(off + row.iter().zip(y).map(|(r, q)| r * q).sum::<f64>())
            }
        })
        .collect();
    let cons: Vec<&dyn slsqp::Func<()>> = rows.iter().map(|r| r as &dyn slsqp::Func<()>).collect();
    let bounds = vec![(f64::NEG_INFINITY, f64::INFINITY); dim];
    let tols = slsqp::StopTols {
        ftol_abs: ftol,
        ftol_rel: ftol,
        ..slsqp::StopTols::default()
    };
    let y0 = vec![0.0; dim];
    let (status, y) = match slsqp::minimize(objective, &y0, &bounds, &cons, (), max_evaluations, Some(tols)) {
        Ok((s, y, _)) => (
            match s {
                slsqp::SuccessStatus::MaxEvalReached | slsqp::SuccessStatus::MaxTimeReached => {
                    SolveStatus::EvaluationLimit
                }
                _ => SolveStatus::Converged,
            },
            y,
        ),
        Err((slsqp::FailStatus::RoundoffLimited, y, _)) => (SolveStatus::RoundoffLimited, y),
        Err((_, y, _)) => (SolveStatus::Failed, y),
    };
    if interrupted.get() {
        return Err(Error::Interrupted);
    }
    let mut z = vec![0.0; dim];
    if y.iter().all(|v| v.is_finite()) {
        to_z(&y, &mut z);
    } else {
        z.fill(f64::NAN);
    }
    let mut g = vec![0.0; dim];
    let c = if z.iter().all(|v| v.is_finite()) {
        cost.eval(world, &z, &mut g, None, false)
    } else {
        f64::NAN
    };
    Ok(Solution {
        z,
        cost: c,
        status,
        evaluations: evaluations.get(),
    })
}

mod sqp;
pub use sqp::{kkt_residual, solve_sqp, solve_sqp_with, SqpQp, SqpSolution, SqpStatus, MAX_SQP_ITERATIONS};

#[cfg(test)]
mod tests;
