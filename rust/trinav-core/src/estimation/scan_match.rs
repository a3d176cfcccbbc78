//! Scan-to-map matching on a likelihood field: the pose at which a scan's endpoints lie
//! nearest to the map's surfaces.
//!
//! The map is a [`DistanceField`]: the distance (m) from each cell centre to the nearest
//! surface of the prior map, sampled on a grid (`values[row * cols + col]`, row = y index,
//! `origin` the outer corner of cell (0, 0), as every grid of the crate). Between centres
//! it is interpolated bilinearly; outside the centres' hull the nearest border value is
//! taken (and the gradient across the border is 0).
//!
//! [`match_scan`] minimises, over the pose `(x, y, theta)`, the robust cost
//!
//! ```text
//!     C(pose) = sum_i rho(d(T(pose) p_i)) / sigma^2,   rho(e) = e^2 / 2          if |e| <= k
//!                                                             = k |e| - k^2 / 2   otherwise
//! ```
//!
//! with `p_i` the scan's endpoints in the robot frame, `T(pose)` the rigid motion to the
//! world, `d` the field and `k` the Huber threshold (endpoints on what the map lacks are
//! down-weighted, not trusted). It runs Gauss-Newton with iteratively reweighted residuals
//! (weight `min(1, k / |e|)`), each step halved until the cost decreases (at most
//! [`MAX_HALVINGS`] times; the next step starts at twice the fraction that worked), and
//! stops when a step is below the tolerance, lowers the cost by less than [`MIN_DECREASE`]
//! of it or by less than `min_decrease` (a gain in log-likelihood too small to matter
//! against the fit's uncertainty), no halving helps, or after `max_iterations`. Each trial pose is linearised in one
//! pass over the points (cost, gradient and Hessian together), so an accepted step costs
//! one pass, not two. The returned information matrix
//! `sum_i w_i J_i^T J_i / sigma^2` at the final pose is the inverse covariance of the fit
//! under the likelihood (the Hessian of the Gauss-Newton model).

use crate::cancel::{Cancel, Every};
use crate::error::{check_finite, check_positive, Error, Result};
use crate::limits::{MAX_BEAMS, MAX_CELLS};
use crate::wrap_angle;
use nalgebra::{Matrix3, Vector3};

/// Most step halvings per Gauss-Newton iteration.
pub const MAX_HALVINGS: usize = 8;
/// A step that lowers the cost by less than this fraction of it ends the iterations (the
/// bilinear field is only piecewise smooth: near the optimum steps creep).
pub const MIN_DECREASE: f64 = 1e-5;
/// Default of [`ScanMatchConfig::min_decrease`]: a step gaining less than 0.01 in
/// log-likelihood moves the pose by under 0.15 of its standard deviation.
pub const DEFAULT_MIN_DECREASE: f64 = 0.01;
/// Most Gauss-Newton iterations a match may ask for.
pub const MAX_ITERATIONS: usize = 1000;

/// A distance field sampled on a grid (see the module docs); values in metres, >= 0.
#[derive(Debug, Clone)]
pub struct DistanceField {
    values: Vec<f64>,
    rows: usize,
    cols: usize,
    resolution: f64,
    origin: [f64; 2],
}

impl DistanceField {
    /// A field of `rows x cols` values (row-major, m) on cells of `resolution` (m) whose
    /// cell (0, 0) has its outer corner at `origin` (m).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when the grid is smaller than 2 x 2 or larger than
    /// [`MAX_CELLS`], `values` has another length, a value is negative or not finite, or
    /// `resolution` / `origin` are not finite (or `resolution <= 0`).
    ///
    /// ```
    /// use trinav_core::estimation::scan_match::DistanceField;
    /// let f = DistanceField::new(vec![0.0, 1.0, 0.0, 1.0], 2, 2, 1.0, [0.0, 0.0]).unwrap();
    /// let (d, gx, gy) = f.sample(1.0, 0.5);
    /// assert!((d - 0.5).abs() < 1e-12 && (gx - 1.0).abs() < 1e-12 && gy == 0.0);
    /// ```
    pub fn new(
        values: Vec<f64>,
        rows: usize,
        cols: usize,
        resolution: f64,
        origin: [f64; 2],
    ) -> Result<Self> {
        if rows < 2 || cols < 2 {
            return Err(Error::InvalidInput(format!(
                "a distance field needs at least 2 x 2 cells, got {rows} x {cols}"
            )));
        }
        if rows.checked_mul(cols).is_none_or(|n| n > MAX_CELLS) {
            return Err(Error::InvalidInput(format!(
                "a distance field of {rows} x {cols} cells exceeds {MAX_CELLS} cells"
            )));
        }
        if values.len() != rows * cols {
            return Err(Error::InvalidInput(format!(
                "distance field values must number rows * cols = {}, got {}",
                rows * cols,
                values.len()
            )));
        }
        if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(Error::InvalidInput(format!(
                "distance field values must be finite and >= 0, got {v}"
            )));
        }
        check_positive("resolution", resolution)?;
        check_finite("origin x", origin[0])?;
        check_finite("origin y", origin[1])?;
        Ok(Self {
            values,
            rows,
            cols,
            resolution,
            origin,
        })
    }

    /// Number of rows (y).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns (x).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The field `d` (m) and its gradient `(dd/dx, dd/dy)` at world point `(x, y)` (m):
    /// bilinear between cell centres, the border value outside them (gradient 0 across
    /// the border). A non-finite point reads as outside.
    #[inline]
    pub fn sample(&self, x: f64, y: f64) -> (f64, f64, f64) {
        let inv = 1.0 / self.resolution;
        let (c, fu, du) = axis((x - self.origin[0]) * inv - 0.5, self.cols);
        let (r, fv, dv) = axis((y - self.origin[1]) * inv - 0.5, self.rows);
        let i = r * self.cols + c;
        let (f00, f01) = (self.values[i], self.values[i + 1]);
        let (f10, f11) = (self.values[i + self.cols], self.values[i + self.cols + 1]);
        let bottom = f00 + fu * (f01 - f00);
        let top = f10 + fu * (f11 - f10);
        let d = bottom + fv * (top - bottom);
        let gx = du * ((1.0 - fv) * (f01 - f00) + fv * (f11 - f10)) * inv;
        let gy = dv * (top - bottom) * inv;
        (d, gx, gy)
    }
}

/// Cell index, fraction and "inside" flag (1 or 0) of coordinate `u` (in cell units from
/// the first centre) on an axis of `n >= 2` centres.
#[inline]
fn axis(u: f64, n: usize) -> (usize, f64, f64) {
    let last = (n - 1) as f64;
    if u > 0.0 && u < last {
        let c = (u.floor() as usize).min(n - 2);
        (c, u - c as f64, 1.0)
    } else if u >= last {
        (n - 2, 1.0, 0.0)
    } else {
        (0, 0.0, 0.0) // below the first centre, and NaN
    }
}

/// Tuning of [`match_scan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanMatchConfig {
    /// Standard deviation (m) of an endpoint's distance to the map's surface.
    pub sigma: f64,
    /// Huber threshold `k` (m) on that distance.
    pub huber: f64,
    /// Most Gauss-Newton iterations (1 to [`MAX_ITERATIONS`]).
    pub max_iterations: usize,
    /// A step shorter than this (m, plus rad) ends the iterations.
    pub tolerance: f64,
    /// A step that lowers the cost `C` (in the units of [`ScanMatch::cost`], a negative
    /// log-likelihood) by less than this ends the iterations: near the optimum the cost is
    /// about `C* + d^T I d / 2` for a pose `d` off it (`I` the information), so a step
    /// gaining less than `m` moves the pose by at most about `sqrt(2 m)` standard
    /// deviations of the likelihood, far inside the uncertainty of the fit.
    pub min_decrease: f64,
}

impl Default for ScanMatchConfig {
    fn default() -> Self {
        Self {
            sigma: 0.05,
            huber: 0.1,
            max_iterations: 30,
            tolerance: 1e-4,
            min_decrease: DEFAULT_MIN_DECREASE,
        }
    }
}

impl ScanMatchConfig {
    fn check(&self) -> Result<()> {
        check_positive("sigma", self.sigma)?;
        check_positive("huber", self.huber)?;
        for (what, v) in [("tolerance", self.tolerance), ("min_decrease", self.min_decrease)] {
            crate::error::check_non_negative(what, v)?;
        }
        if !(1..=MAX_ITERATIONS).contains(&self.max_iterations) {
            return Err(Error::InvalidInput(format!(
                "max_iterations must be in 1..={MAX_ITERATIONS}, got {}",
                self.max_iterations
            )));
        }
        Ok(())
    }
}

/// The result of [`match_scan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanMatch {
    /// The fitted pose `(x, y, theta)` (m, m, rad; theta wrapped to (-pi, pi]).
    pub pose: [f64; 3],
    /// Information matrix (inverse covariance, units of 1/m^2, 1/(m rad), 1/rad^2) of the
    /// fitted pose: `sum_i w_i J_i^T J_i / sigma^2` there, row-major.
    pub information: [[f64; 3]; 3],
    /// The robust cost `C` at the fitted pose (dimensionless).
    pub cost: f64,
    /// Gauss-Newton iterations run.
    pub iterations: usize,
    /// True when the last step was below the tolerance (or no step lowered the cost).
    pub converged: bool,
    /// Endpoints within the Huber threshold at the fitted pose.
    pub inliers: usize,
}

/// Cost, gradient and Gauss-Newton Hessian of the points at `pose`.
fn linearise(
    field: &DistanceField,
    points: &[[f64; 2]],
    pose: [f64; 3],
    k: f64,
    ticks: &mut Every<'_>,
) -> Result<(f64, Vector3<f64>, Matrix3<f64>, usize)> {
    let (s, c) = pose[2].sin_cos();
    let mut cost = 0.0;
    // The six distinct entries of the symmetric Hessian and the gradient, as scalars.
    let (mut g0, mut g1, mut g2) = (0.0, 0.0, 0.0);
    let (mut h00, mut h01, mut h02, mut h11, mut h12, mut h22) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut inliers = 0;
    for p in points {
        ticks.tick()?;
        let (rx, ry) = (c * p[0] - s * p[1], s * p[0] + c * p[1]);
        let (e, gx, gy) = field.sample(pose[0] + rx, pose[1] + ry);
        // d(world point)/d(theta) = (-ry, rx)
        let jt = -gx * ry + gy * rx;
        let a = e.abs();
        let w = if a <= k {
            inliers += 1;
            cost += 0.5 * e * e;
            1.0
        } else {
            cost += k * a - 0.5 * k * k;
            k / a
        };
        let we = w * e;
        g0 += gx * we;
        g1 += gy * we;
        g2 += jt * we;
        let (wx, wy, wt) = (w * gx, w * gy, w * jt);
        h00 += wx * gx;
        h01 += wx * gy;
        h02 += wx * jt;
        h11 += wy * gy;
        h12 += wy * jt;
        h22 += wt * jt;
    }
    let g = Vector3::new(g0, g1, g2);
    let h = Matrix3::new(h00, h01, h02, h01, h11, h12, h02, h12, h22);
    Ok((cost, g, h, inliers))
}

/// Fits the pose of a scan to the field (see the module docs): `points` are the scan's
/// endpoints `(x, y)` (m) in the robot frame (returns only), `initial` the pose
/// `(x, y, theta)` to start from (the filter's prediction).
///
/// # Errors
/// [`Error::InvalidInput`] for a bad configuration, a non-finite initial pose or point,
/// or more than [`MAX_BEAMS`] points; [`Error::Interrupted`] when `cancel` says so.
///
/// ```
/// use trinav_core::cancel::Never;
/// use trinav_core::estimation::scan_match::{match_scan, DistanceField, ScanMatchConfig};
/// // A wall along x = 0: the field is |x| on a 1 cm grid over [-1, 1] x [-1, 1].
/// let n = 200;
/// let values: Vec<f64> = (0..n * n)
///     .map(|i| ((i % n) as f64 * 0.01 + 0.005 - 1.0).abs())
///     .collect();
/// let field = DistanceField::new(values, n, n, 0.01, [-1.0, -1.0]).unwrap();
/// // The robot at x = 0.5 facing the wall (theta = pi) sees it 0.5 m ahead.
/// let points: Vec<[f64; 2]> = (-3..=3).map(|k| [0.5, 0.05 * k as f64]).collect();
/// let cfg = ScanMatchConfig::default();
/// let m = match_scan(&field, &points, [0.55, 0.0, std::f64::consts::PI], &cfg, &Never).unwrap();
/// assert!((m.pose[0] - 0.5).abs() < 1e-6);
/// ```
pub fn match_scan(
    field: &DistanceField,
    points: &[[f64; 2]],
    initial: [f64; 3],
    config: &ScanMatchConfig,
    cancel: &dyn Cancel,
) -> Result<ScanMatch> {
    config.check()?;
    for (v, name) in initial.iter().zip(["x", "y", "theta"]) {
        check_finite(&format!("initial {name}"), *v)?;
    }
    if points.len() > MAX_BEAMS {
        return Err(Error::InvalidInput(format!(
            "at most {MAX_BEAMS} scan points, got {}",
            points.len()
        )));
    }
    if let Some(p) = points.iter().find(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(Error::InvalidInput(format!(
            "scan points must be finite, got ({}, {})",
            p[0], p[1]
        )));
    }
    let k = config.huber;
    let inv_var = 1.0 / (config.sigma * config.sigma);
    let mut ticks = Every::new(cancel, 4096);
    let mut pose = [initial[0], initial[1], wrap_angle(initial[2])];
    let (mut cost, mut g, mut h, mut inliers) = linearise(field, points, pose, k, &mut ticks)?;
    let mut iterations = 0;
    let mut scale = 1.0;
    let mut converged = points.is_empty();
    while !converged && iterations < config.max_iterations {
        iterations += 1;
        // A tiny ridge keeps a degenerate fit (a corridor, too few points) solvable; the
        // direction the scan does not constrain then barely moves.
        let ridge = 1e-12 * (h.trace() + 1e-12);
        let Some(chol) = (h + Matrix3::identity() * ridge).cholesky() else {
            converged = true;
            break;
        };
        let mut step = -chol.solve(&g) * scale;
        // Each trial is linearised in full: the one accepted (nearly always the first) is
        // then the next iteration's model without a second pass over the points.
        let mut accepted = None;
        for _ in 0..=MAX_HALVINGS {
            let trial = [
                pose[0] + step[0],
                pose[1] + step[1],
                wrap_angle(pose[2] + step[2]),
            ];
            let lin = linearise(field, points, trial, k, &mut ticks)?;
            if lin.0 < cost {
                accepted = Some((trial, lin));
                break;
            }
            step *= 0.5;
            scale *= 0.5;
        }
        // The next step starts from twice the scale that worked (at most the full step):
        // far from the optimum the quadratic model overshoots for several iterations.
        scale = (scale * 2.0).min(1.0);
        let Some((next, lin)) = accepted else {
            converged = true;
            break;
        };
        pose = next;
        let before = cost;
        (cost, g, h, inliers) = lin;
        let gain = before - cost;
        if step[0].hypot(step[1]) + step[2].abs() < config.tolerance
            || gain <= MIN_DECREASE * before
            || gain * inv_var < config.min_decrease
        {
            converged = true;
        }
    }
    let mut information = [[0.0; 3]; 3];
    for (r, row) in information.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = h[(r, c)] * inv_var;
        }
    }
    Ok(ScanMatch {
        pose,
        information,
        cost: cost * inv_var,
        iterations,
        converged,
        inliers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cancel::Never;

    /// The field of a square room `[-2, 2]^2` (distance to the nearest wall, near the
    /// walls), 2 cm cells over `[-2.5, 2.5]^2`.
    fn room() -> DistanceField {
        let (n, res) = (250, 0.02);
        let mut values = Vec::with_capacity(n * n);
        for r in 0..n {
            for c in 0..n {
                let x = -2.5 + (c as f64 + 0.5) * res;
                let y = -2.5 + (r as f64 + 0.5) * res;
                values.push((2.0 - x.abs()).min(2.0 - y.abs()).abs());
            }
        }
        DistanceField::new(values, n, n, res, [-2.5, -2.5]).unwrap()
    }

    /// Endpoints (robot frame) of a `beams`-beam scan of the room from `pose`.
    fn scan(pose: [f64; 3], beams: usize) -> Vec<[f64; 2]> {
        (0..beams)
            .map(|k| {
                let a = pose[2] + k as f64 * std::f64::consts::TAU / beams as f64;
                let (s, c) = a.sin_cos();
                // Distance to the square's boundary along (c, s).
                let hit = |p: f64, u: f64| {
                    if u.abs() < 1e-12 {
                        f64::INFINITY
                    } else {
                        (2.0_f64.copysign(u) - p) / u
                    }
                };
                let (tx, ty) = (hit(pose[0], c), hit(pose[1], s));
                let r = tx.min(ty);
                let rel = a - pose[2];
                [r * rel.cos(), r * rel.sin()]
            })
            .collect()
    }

    #[test]
    fn recovers_a_known_offset() {
        let f = room();
        let truth = [0.3, -0.4, 0.2];
        let pts = scan(truth, 90);
        let cfg = ScanMatchConfig::default();
        let m = match_scan(&f, &pts, [0.4, -0.3, 0.25], &cfg, &Never).unwrap();
        assert!(m.converged);
        assert!((m.pose[0] - truth[0]).abs() < 5e-3, "{:?}", m.pose);
        assert!((m.pose[1] - truth[1]).abs() < 5e-3, "{:?}", m.pose);
        assert!((m.pose[2] - truth[2]).abs() < 5e-3, "{:?}", m.pose);
        // The information is symmetric and positive definite.
        let i = m.information;
        for (r, row) in i.iter().enumerate() {
            assert!(row[r] > 0.0);
            for (c, v) in row.iter().enumerate() {
                assert!((v - i[c][r]).abs() <= 1e-9 * v.abs().max(1.0));
            }
        }
    }

    #[test]
    fn sample_is_bilinear_and_clamped() {
        let f = DistanceField::new(vec![0.0, 1.0, 2.0, 3.0], 2, 2, 1.0, [0.0, 0.0]).unwrap();
        let (d, gx, gy) = f.sample(1.0, 1.0);
        assert!((d - 1.5).abs() < 1e-12 && (gx - 1.0).abs() < 1e-12 && (gy - 2.0).abs() < 1e-12);
        let (d, gx, gy) = f.sample(-5.0, 1.0);
        assert!((d - 1.0).abs() < 1e-12 && gx == 0.0 && (gy - 2.0).abs() < 1e-12);
        let (d, gx, gy) = f.sample(f64::NAN, 9.0);
        assert!((d - 2.0).abs() < 1e-12 && gx == 0.0 && gy == 0.0);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(DistanceField::new(vec![0.0; 3], 1, 3, 1.0, [0.0, 0.0]).is_err());
        assert!(DistanceField::new(vec![0.0; 4], 2, 2, 0.0, [0.0, 0.0]).is_err());
        assert!(DistanceField::new(vec![0.0, -1.0, 0.0, 0.0], 2, 2, 1.0, [0.0, 0.0]).is_err());
        assert!(DistanceField::new(vec![0.0; 5], 2, 2, 1.0, [0.0, 0.0]).is_err());
        let f = room();
        let cfg = ScanMatchConfig::default();
        assert!(match_scan(&f, &[[f64::NAN, 0.0]], [0.0; 3], &cfg, &Never).is_err());
        assert!(match_scan(&f, &[], [f64::INFINITY, 0.0, 0.0], &cfg, &Never).is_err());
        let bad = ScanMatchConfig {
            max_iterations: 0,
            ..cfg
        };
        assert!(match_scan(&f, &[], [0.0; 3], &bad, &Never).is_err());
        let stop = || true;
        let pts = scan([0.0, 0.0, 0.0], 5000);
        assert_eq!(
            match_scan(&f, &pts, [0.1, 0.0, 0.0], &cfg, &stop),
            Err(Error::Interrupted)
        );
    }
}
