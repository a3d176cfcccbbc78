//! The hot parts of tracking from a lidar: segment the scan points the map did not explain
//! into clusters and fit a circle to each ([`cluster`], [`refit_all`]), and the tracks'
//! constant-velocity Kalman filters ([`CvFilters`]). Association and track bookkeeping
//! live in Python (`trinav.sensing.tracking`), over the few clusters and tracks.
//!
//! * **Segment.** Points ordered by bearing from the sensor (a stable sort) split where two
//!   neighbours are farther apart than `gap + gap_per_range * (the nearer one's range)`; the
//!   last and first points are neighbours too (the wrap-around), and a ring with no split
//!   is cut at its widest gap. A cluster of fewer than `min_points` points, or with a point
//!   farther than `2 * radius_max` from its first point (a wall, a ring around the sensor:
//!   larger than any circle the fit may return), is dropped.
//! * **Radius from the angle.** A cluster spanning `s` rad over `n` points subtends about
//!   `s + s / (n - 1)` (half a mean beam step beyond each end); with its nearest range `d`,
//!   `sin(half angle) = r / (d + r)` gives `r_angle`, clamped to `[radius_min,
//!   radius_max]`, uncertain by about `sigma = max(d * s / (n - 1) / 2, 1e-3)` m.
//! * **Fit.** Gauss-Newton ([`FIT_STEPS`] steps) on `sum (|p - c| - r)^2 + w (r -
//!   r_angle)^2` with `w = (range_std / sigma)^2`, from the centroid pushed `r_angle` away
//!   from the sensor. The radius is then clamped (and the centre refitted for the clamped
//!   radius, [`REFIT_STEPS`] steps); a non-finite fit, or a centre in front of the centroid
//!   as seen from the sensor, falls back to the start.
//!
//! ```
//! use trinav_core::cancel::Never;
//! use trinav_core::sensing::tracking::{cluster, ClusterParams};
//!
//! // The near side of a circle of radius 0.5 centred 3 m ahead, 1 degree apart.
//! let pts: Vec<[f64; 2]> = (-8..=8)
//!     .map(|k| {
//!         let a = std::f64::consts::PI + (k as f64) * 0.06;
//!         [3.0 + 0.5 * a.cos(), 0.5 * a.sin()]
//!     })
//!     .collect();
//! // Noise-free points: a tiny range_std makes the angular radius prior negligible.
//! let params = ClusterParams::new(0.2, 0.05, 3, 0.05, 0.8, 1e-9).unwrap();
//! let out = cluster(&pts, [0.0, 0.0], &params, &Never).unwrap();
//! assert_eq!(out.circles.len(), 1);
//! let [x, y, r] = out.circles[0];
//! assert!((x - 3.0).abs() < 1e-6 && y.abs() < 1e-6 && (r - 0.5).abs() < 1e-6);
//! assert_eq!(out.offsets, vec![0, 17]);
//! ```

use crate::cancel::{Cancel, Every};
use crate::error::{check_finite, check_positive, Error, Result};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::{FRAC_PI_2, TAU};

/// Gauss-Newton steps of the free fit.
pub const FIT_STEPS: usize = 4;
/// Gauss-Newton steps of a fixed-radius refit from a fitted centre.
pub const REFIT_STEPS: usize = 2;
const EPS: f64 = 1e-12;
const DAMPING: f64 = 1e-9; // per point, on the centre's normal equations

/// Checked parameters of [`cluster`]: the split distance `gap` (m, > 0) and its growth
/// with range `gap_per_range` (m per m, >= 0), the smallest cluster `min_points` (>= 2),
/// the radius range `[radius_min, radius_max]` (m, > 0), and `range_std` (m, > 0) the
/// points' noise along their beams as the fit assumes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClusterParams {
    gap: f64,
    gap_per_range: f64,
    min_points: usize,
    radius_min: f64,
    radius_max: f64,
    range_std: f64,
}

impl ClusterParams {
    /// # Errors
    /// [`Error::InvalidInput`] naming the first value outside its domain.
    pub fn new(
        gap: f64,
        gap_per_range: f64,
        min_points: usize,
        radius_min: f64,
        radius_max: f64,
        range_std: f64,
    ) -> Result<Self> {
        check_positive("cluster_gap", gap)?;
        check_finite("cluster_gap_per_range", gap_per_range)?;
        if gap_per_range < 0.0 {
            return Err(Error::InvalidInput(format!(
                "cluster_gap_per_range must be >= 0, got {gap_per_range}"
            )));
        }
        if min_points < 2 {
            return Err(Error::InvalidInput(format!(
                "min_points must be >= 2, got {min_points}"
            )));
        }
        check_positive("radius_min", radius_min)?;
        check_positive("radius_max", radius_max)?;
        if radius_min > radius_max {
            return Err(Error::InvalidInput(format!(
                "radius_min must be at most radius_max = {radius_max}, got {radius_min}"
            )));
        }
        check_positive("range_std", range_std)?;
        Ok(Self {
            gap,
            gap_per_range,
            min_points,
            radius_min,
            radius_max,
            range_std,
        })
    }
}

/// The clusters of one scan.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Clusters {
    /// `(x, y, r)` of each cluster's circle, world frame (m).
    pub circles: Vec<[f64; 3]>,
    /// The kept clusters' points relative to the sensor (m), in bearing order, cluster
    /// after cluster (what [`refit`] takes).
    pub points: Vec<[f64; 2]>,
    /// Cluster `i` is `points[offsets[i]..offsets[i + 1]]` (length clusters + 1).
    pub offsets: Vec<usize>,
}

/// Segments `points` (world frame, m, finite) seen from `origin` and fits a circle to each
/// cluster (see the module documentation).
///
/// # Errors
/// [`Error::InvalidInput`] for a non-finite point or origin; [`Error::Interrupted`] when
/// `cancel` says so.
pub fn cluster(
    points: &[[f64; 2]],
    origin: [f64; 2],
    params: &ClusterParams,
    cancel: &dyn Cancel,
) -> Result<Clusters> {
    check_finite("sensor x", origin[0])?;
    check_finite("sensor y", origin[1])?;
    if let Some(k) = points
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(Error::InvalidInput(format!(
            "points must be finite, got {:?} at row {k}",
            points[k]
        )));
    }
    let n = points.len();
    let mut out = Clusters {
        offsets: vec![0],
        ..Clusters::default()
    };
    if n < params.min_points {
        return Ok(out);
    }
    let mut ticks = Every::new(cancel, 64); // ticks per cluster fitted
                                            // Relative points with their bearings, stably sorted by bearing.
    let mut rel: Vec<([f64; 2], f64)> = points
        .iter()
        .map(|p| {
            let d = [p[0] - origin[0], p[1] - origin[1]];
            (d, d[1].atan2(d[0]))
        })
        .collect();
    rel.sort_by(|a, b| a.1.total_cmp(&b.1));
    let rng: Vec<f64> = rel.iter().map(|(d, _)| d[0].hypot(d[1])).collect();
    let mut split = vec![false; n];
    let mut widest = (0usize, f64::NEG_INFINITY);
    for i in 0..n {
        let j = (i + 1) % n;
        let gap = (rel[j].0[0] - rel[i].0[0]).hypot(rel[j].0[1] - rel[i].0[1]);
        if gap > widest.1 {
            widest = (i, gap);
        }
        split[i] = gap > params.gap + params.gap_per_range * rng[i].min(rng[j]);
    }
    let first = match split.iter().position(|&s| s) {
        Some(k) => k + 1,
        None => {
            split[widest.0] = true; // one ring all around the sensor: cut its widest gap
            widest.0 + 1
        }
    };
    // Start after a split, so that no cluster straddles the ends.
    let order: Vec<usize> = (0..n).map(|k| (k + first) % n).collect();
    let mut start = 0usize;
    for (pos, &k) in order.iter().enumerate() {
        if !split[k] {
            continue;
        }
        let idx = &order[start..=pos];
        start = pos + 1;
        let cnt = idx.len();
        if cnt < params.min_points {
            continue;
        }
        let a = rel[idx[0]].0;
        let extent = idx
            .iter()
            .map(|&k| (rel[k].0[0] - a[0]).hypot(rel[k].0[1] - a[1]))
            .fold(0.0, f64::max);
        if extent > 2.0 * params.radius_max {
            continue;
        }
        ticks.tick()?;
        let pts: Vec<[f64; 2]> = idx.iter().map(|&k| rel[k].0).collect();
        let near = idx.iter().map(|&k| rng[k]).fold(f64::INFINITY, f64::min);
        let span = (rel[idx[cnt - 1]].1 - rel[idx[0]].1).rem_euclid(TAU);
        let [cx, cy, r] = fit_cluster(&pts, near, span, params);
        out.circles.push([cx + origin[0], cy + origin[1], r]);
        out.points.extend_from_slice(&pts);
        out.offsets.push(out.points.len());
    }
    Ok(out)
}

/// The circle `(x, y, r)` (relative to the sensor) of one cluster's points `pts`, nearest
/// range `near` and bearing span `span`.
fn fit_cluster(pts: &[[f64; 2]], near: f64, span: f64, params: &ClusterParams) -> [f64; 3] {
    let n = pts.len() as f64;
    let step = span / (n - 1.0);
    let half = (0.5 * (span + step)).min(FRAC_PI_2 - 1e-6);
    let s = half.sin();
    let r_angle = (near * s / (1.0 - s)).clamp(params.radius_min, params.radius_max);
    let sigma = (0.5 * near * step).max(1e-3);
    let weight = (params.range_std / sigma).powi(2);
    let mut mean = [0.0, 0.0];
    for p in pts {
        mean[0] += p[0];
        mean[1] += p[1];
    }
    mean = [mean[0] / n, mean[1] / n];
    let norm = mean[0].hypot(mean[1]).max(EPS);
    let away = [mean[0] / norm, mean[1] / norm];
    let start = [mean[0] + r_angle * away[0], mean[1] + r_angle * away[1]];
    let (mut c, mut r) = (start, r_angle);
    for _ in 0..FIT_STEPS {
        let sums = normal_sums(pts, c, r);
        let a = Matrix3::new(
            sums[0] + DAMPING * n,
            sums[1],
            sums[3],
            sums[1],
            sums[2] + DAMPING * n,
            sums[4],
            sums[3],
            sums[4],
            n + weight,
        );
        let g = Vector3::new(sums[5], sums[6], sums[7] - weight * (r - r_angle));
        match a.lu().solve(&g) {
            Some(d) => {
                c = [c[0] + d[0], c[1] + d[1]];
                r += d[2];
            }
            None => {
                c = [f64::NAN, f64::NAN];
                break;
            }
        }
    }
    let clamped = r < params.radius_min || r > params.radius_max;
    r = r.clamp(params.radius_min, params.radius_max);
    let ahead = (c[0] - mean[0]) * away[0] + (c[1] - mean[1]) * away[1];
    if !(c[0].is_finite() && c[1].is_finite() && r.is_finite()) || ahead.is_nan() || ahead <= 0.0 {
        return [start[0], start[1], r_angle];
    }
    if clamped {
        c = refit(pts, c, r, REFIT_STEPS);
    }
    [c[0], c[1], r]
}

/// The sums of the fit's normal equations at centre `c`, radius `r`: `(ux^2, ux uy, uy^2,
/// ux, uy, ux e, uy e, e)` over the points, `u` the unit vector from the centre to a point
/// and `e` its distance minus `r`.
fn normal_sums(pts: &[[f64; 2]], c: [f64; 2], r: f64) -> [f64; 8] {
    let mut s = [0.0; 8];
    for p in pts {
        let d = [p[0] - c[0], p[1] - c[1]];
        let dist = d[0].hypot(d[1]).max(EPS);
        let (ux, uy) = (d[0] / dist, d[1] / dist);
        let e = dist - r;
        s[0] += ux * ux;
        s[1] += ux * uy;
        s[2] += uy * uy;
        s[3] += ux;
        s[4] += uy;
        s[5] += ux * e;
        s[6] += uy * e;
        s[7] += e;
    }
    s
}

/// The least-squares centre of circles of the fixed radius `r` (m) through `pts` (any
/// frame), by `steps` Gauss-Newton steps from `c`.
///
/// ```
/// use trinav_core::sensing::tracking::refit;
///
/// let pts = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]];
/// let c = refit(&pts, [0.1, -0.1], 1.0, 6);
/// assert!(c[0].abs() < 1e-9 && c[1].abs() < 1e-9);
/// ```
pub fn refit(pts: &[[f64; 2]], mut c: [f64; 2], r: f64, steps: usize) -> [f64; 2] {
    let n = pts.len() as f64;
    for _ in 0..steps {
        let s = normal_sums(pts, c, r);
        let (axx, axy, ayy) = (s[0] + DAMPING * n, s[1], s[2] + DAMPING * n);
        let det = axx * ayy - axy * axy;
        c = [
            c[0] + (ayy * s[5] - axy * s[6]) / det,
            c[1] + (axx * s[6] - axy * s[5]) / det,
        ];
    }
    c
}

/// [`refit`] for every cluster of `clusters` with a new radius each (`radii`, m), from
/// their fitted centres: the world-frame centres.
///
/// # Errors
/// [`Error::InvalidInput`] unless `radii` has one finite positive radius per cluster.
pub fn refit_all(clusters: &Clusters, origin: [f64; 2], radii: &[f64]) -> Result<Vec<[f64; 2]>> {
    if radii.len() != clusters.circles.len() {
        return Err(Error::InvalidInput(format!(
            "radii must have one entry per cluster ({}), got {}",
            clusters.circles.len(),
            radii.len()
        )));
    }
    let mut out = Vec::with_capacity(radii.len());
    for (i, (&r, circle)) in radii.iter().zip(&clusters.circles).enumerate() {
        check_positive(&format!("radii[{i}]"), r)?;
        let pts = &clusters.points[clusters.offsets[i]..clusters.offsets[i + 1]];
        let start = [circle[0] - origin[0], circle[1] - origin[1]];
        let c = refit(pts, start, r, REFIT_STEPS);
        out.push([c[0] + origin[0], c[1] + origin[1]]);
    }
    Ok(out)
}

/// Constant-velocity Kalman filters, one per track, on `(x, y, vx, vy)` (m, m/s): white
/// acceleration noise of spectral density `accel_psd` (m^2/s^3), position measurements
/// with `measurement_std` (m) per axis, new tracks at rest with `initial_speed_std` (m/s)
/// per velocity axis. Updates use the Joseph form, so covariances stay symmetric positive
/// definite.
///
/// ```
/// use trinav_core::sensing::tracking::CvFilters;
///
/// let mut f = CvFilters::new(0.1, 0.03, 1.0).unwrap();
/// f.birth(&[[1.0, 2.0]]);
/// for k in 1..=20 {
///     f.predict(0.1).unwrap();
///     let z = [1.0 + 0.05 * k as f64, 2.0]; // 0.5 m/s along x
///     f.correct(&[0], &[z]).unwrap();
/// }
/// let [_, _, vx, vy] = f.states()[0];
/// assert!((vx - 0.5).abs() < 0.02 && vy.abs() < 0.02);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CvFilters {
    x: Vec<[f64; 4]>,
    p: Vec<[[f64; 4]; 4]>,
    accel_psd: f64,
    r: f64,
    v0: f64,
}

type M4 = nalgebra::Matrix4<f64>;

fn m4(a: &[[f64; 4]; 4]) -> M4 {
    M4::from_fn(|i, j| a[i][j])
}

fn rows4(m: &M4) -> [[f64; 4]; 4] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

impl CvFilters {
    /// No tracks yet.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] unless every parameter is finite and > 0.
    pub fn new(accel_psd: f64, measurement_std: f64, initial_speed_std: f64) -> Result<Self> {
        check_positive("accel_psd", accel_psd)?;
        check_positive("measurement_std", measurement_std)?;
        check_positive("initial_speed_std", initial_speed_std)?;
        Ok(Self {
            x: Vec::new(),
            p: Vec::new(),
            accel_psd,
            r: measurement_std * measurement_std,
            v0: initial_speed_std * initial_speed_std,
        })
    }

    /// How many tracks.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The states `(x, y, vx, vy)`.
    pub fn states(&self) -> &[[f64; 4]] {
        &self.x
    }

    /// The covariances (row-major 4 x 4).
    pub fn covariances(&self) -> &[[[f64; 4]; 4]] {
        &self.p
    }

    /// New tracks at the positions `z` (m), at rest.
    pub fn birth(&mut self, z: &[[f64; 2]]) {
        for q in z {
            self.x.push([q[0], q[1], 0.0, 0.0]);
            let mut p = [[0.0; 4]; 4];
            p[0][0] = self.r;
            p[1][1] = self.r;
            p[2][2] = self.v0;
            p[3][3] = self.v0;
            self.p.push(p);
        }
    }

    /// Keeps the tracks whose `keep` is true, in order.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] unless `keep` has one entry per track.
    pub fn retain(&mut self, keep: &[bool]) -> Result<()> {
        if keep.len() != self.len() {
            return Err(Error::InvalidInput(format!(
                "keep must have one entry per track ({}), got {}",
                self.len(),
                keep.len()
            )));
        }
        let mut k = keep.iter();
        self.x.retain(|_| *k.next().expect("one per track"));
        let mut k = keep.iter();
        self.p.retain(|_| *k.next().expect("one per track"));
        Ok(())
    }

    /// Every track `dt` (s, >= 0) ahead: `x = F x`, `P = F P F^T + Q`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a negative or non-finite `dt`.
    pub fn predict(&mut self, dt: f64) -> Result<()> {
        check_finite("dt", dt)?;
        if dt < 0.0 {
            return Err(Error::InvalidInput(format!("dt must be >= 0, got {dt}")));
        }
        if dt == 0.0 {
            return Ok(());
        }
        let mut f = M4::identity();
        f[(0, 2)] = dt;
        f[(1, 3)] = dt;
        let q = self.accel_psd;
        let (a, b, c) = (q * dt.powi(3) / 3.0, q * dt * dt / 2.0, q * dt);
        let qm = M4::new(a, 0.0, b, 0.0, 0.0, a, 0.0, b, b, 0.0, c, 0.0, 0.0, b, 0.0, c);
        for (x, p) in self.x.iter_mut().zip(self.p.iter_mut()) {
            x[0] += dt * x[2];
            x[1] += dt * x[3];
            *p = rows4(&(f * m4(p) * f.transpose() + qm));
        }
        Ok(())
    }

    /// `(n, m)` row-major squared Mahalanobis distances of the measurements `z` (m) to the
    /// tracks' positions: `y^T S^-1 y`, `y = z - (x, y)`, `S = P_pos + R`.
    pub fn costs(&self, z: &[[f64; 2]]) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.len() * z.len());
        for (x, p) in self.x.iter().zip(&self.p) {
            let (sxx, sxy, syy) = (p[0][0] + self.r, p[0][1], p[1][1] + self.r);
            let det = sxx * syy - sxy * sxy;
            for q in z {
                let (dx, dy) = (q[0] - x[0], q[1] - x[1]);
                out.push((syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / det);
            }
        }
        out
    }

    /// The measurement `z[k]` (m) of track `idx[k]`, for each `k`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for mismatched lengths, an index out of range or a
    /// non-finite measurement; nothing is changed then.
    pub fn correct(&mut self, idx: &[usize], z: &[[f64; 2]]) -> Result<()> {
        if idx.len() != z.len() {
            return Err(Error::InvalidInput(format!(
                "one measurement per index: {} indices, {} measurements",
                idx.len(),
                z.len()
            )));
        }
        if let Some(&i) = idx.iter().find(|&&i| i >= self.len()) {
            return Err(Error::InvalidInput(format!(
                "track index {i} out of range for {} tracks",
                self.len()
            )));
        }
        if let Some(q) = z.iter().find(|q| !(q[0].is_finite() && q[1].is_finite())) {
            return Err(Error::InvalidInput(format!(
                "measurements must be finite, got {q:?}"
            )));
        }
        let r2 = nalgebra::Matrix2::new(self.r, 0.0, 0.0, self.r);
        for (&i, q) in idx.iter().zip(z) {
            let p = m4(&self.p[i]);
            let h = nalgebra::Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
            let s = h * p * h.transpose() + r2;
            let det = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
            let s_inv = nalgebra::Matrix2::new(s[(1, 1)], -s[(0, 1)], -s[(1, 0)], s[(0, 0)]) / det;
            let k = p * h.transpose() * s_inv; // 4 x 2
            let x = &mut self.x[i];
            let y = nalgebra::Vector2::new(q[0] - x[0], q[1] - x[1]);
            let dx = k * y;
            for (j, d) in dx.iter().enumerate() {
                x[j] += d;
            }
            let a = M4::identity() - k * h;
            let pn = a * p * a.transpose() + k * r2 * k.transpose();
            self.p[i] = rows4(&((pn + pn.transpose()) * 0.5));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cancel::Never;
    use crate::test_rng::Lcg;

    /// Parameters whose radius prior is negligible (noise-free points fit exactly).
    fn params() -> ClusterParams {
        ClusterParams::new(0.2, 0.05, 3, 0.05, 0.8, 1e-9).unwrap()
    }

    /// Points of the near side of circle `(x, y, r)` seen from the origin, beams `step`
    /// rad apart.
    fn arc(x: f64, y: f64, r: f64, step: f64) -> Vec<[f64; 2]> {
        let (d, b) = (x.hypot(y), y.atan2(x));
        let half = (r / d).asin();
        let mut out = Vec::new();
        let mut a = (b - half) - (b - half).rem_euclid(step) + step;
        while a < b + half {
            let (u, v) = (a.cos(), a.sin());
            let proj = u * x + v * y;
            let t = proj - (proj * proj - (x * x + y * y - r * r)).max(0.0).sqrt();
            out.push([t * u, t * v]);
            a += step;
        }
        out
    }

    #[test]
    fn exact_arcs_give_exact_circles() {
        let step = TAU / 360.0;
        for &(x, y, r) in &[
            (3.0, 1.0, 0.3),
            (-2.0, 2.5, 0.6),
            (0.5, -4.0, 0.2),
            (-3.0, 0.01, 0.4),
        ] {
            let out = cluster(&arc(x, y, r, step), [0.0, 0.0], &params(), &Never).unwrap();
            assert_eq!(out.circles.len(), 1, "{x} {y}");
            let c = out.circles[0];
            assert!((c[0] - x).abs() < 1e-6 && (c[1] - y).abs() < 1e-6, "{c:?}");
            assert!((c[2] - r).abs() < 1e-6, "{c:?}");
        }
    }

    #[test]
    fn origin_shift_moves_the_circles() {
        let pts = arc(3.0, 1.0, 0.3, 0.02);
        let a = cluster(&pts, [0.0, 0.0], &params(), &Never).unwrap();
        let moved: Vec<[f64; 2]> = pts.iter().map(|p| [p[0] + 5.0, p[1] - 2.0]).collect();
        let b = cluster(&moved, [5.0, -2.0], &params(), &Never).unwrap();
        for k in 0..3 {
            let shift = [5.0, -2.0, 0.0][k];
            assert!((a.circles[0][k] + shift - b.circles[0][k]).abs() < 1e-9);
        }
    }

    #[test]
    fn splits_drops_and_wraps() {
        let step = TAU / 360.0;
        let mut pts = arc(-3.0, 0.001, 0.3, step); // straddles the bearing +-pi
        pts.extend(arc(2.0, 2.0, 0.3, step));
        pts.push([1.0, -1.0]); // a lone point: too few
        pts.extend((0..60).map(|k| [4.0, -3.0 + 0.05 * k as f64])); // a long wall: too big
        let mut rng = Lcg::new(3);
        for i in (1..pts.len()).rev() {
            pts.swap(i, rng.index() % (i + 1)); // the order of the input does not matter
        }
        let out = cluster(&pts, [0.0, 0.0], &params(), &Never).unwrap();
        assert_eq!(out.circles.len(), 2, "{:?}", out.circles);
        assert_eq!(out.offsets.len(), 3);
        assert!(out.circles.iter().any(|c| (c[0] + 3.0).abs() < 1e-6));
        assert!(out.circles.iter().any(|c| (c[0] - 2.0).abs() < 1e-6));
        // A ring all around at 7 m, closed or open (its chord, first to last point, is
        // short either way): too big.
        for n in [360, 355] {
            let ring: Vec<[f64; 2]> = (0..n)
                .map(|k| {
                    let a = TAU * k as f64 / 360.0;
                    [7.0 * a.cos(), 7.0 * a.sin()]
                })
                .collect();
            assert!(cluster(&ring, [0.0, 0.0], &params(), &Never)
                .unwrap()
                .circles
                .is_empty());
        }
    }

    #[test]
    fn clamped_radius_and_refit() {
        let p = ClusterParams::new(0.2, 0.05, 3, 0.05, 0.25, 1e-9).unwrap();
        let out = cluster(&arc(3.0, 0.0, 0.24, 0.01), [0.0, 0.0], &p, &Never).unwrap();
        assert_eq!(out.circles.len(), 1);
        let centres = refit_all(&out, [0.0, 0.0], &[0.24]).unwrap();
        assert!((centres[0][0] - 3.0).abs() < 1e-6 && centres[0][1].abs() < 1e-6);
        assert!(refit_all(&out, [0.0, 0.0], &[]).is_err());
        assert!(refit_all(&out, [0.0, 0.0], &[f64::NAN]).is_err());
    }

    #[test]
    fn bad_inputs() {
        assert!(cluster(&[[f64::NAN, 0.0]], [0.0, 0.0], &params(), &Never).is_err());
        assert!(cluster(&[], [f64::INFINITY, 0.0], &params(), &Never).is_err());
        assert!(ClusterParams::new(0.0, 0.05, 3, 0.05, 0.8, 0.02).is_err());
        assert!(ClusterParams::new(0.2, -0.1, 3, 0.05, 0.8, 0.02).is_err());
        assert!(ClusterParams::new(0.2, 0.05, 1, 0.05, 0.8, 0.02).is_err());
        assert!(ClusterParams::new(0.2, 0.05, 3, 0.9, 0.8, 0.02).is_err());
        assert!(ClusterParams::new(0.2, 0.05, 3, 0.05, 0.8, f64::NAN).is_err());
        let empty = cluster(&[[1.0, 1.0]], [0.0, 0.0], &params(), &Never).unwrap();
        assert!(empty.circles.is_empty() && empty.offsets == vec![0]);
    }

    #[test]
    fn interrupted() {
        let stop = || true;
        // 100 small circles all around: more clusters than the checking period.
        let pts: Vec<[f64; 2]> = (0..100)
            .flat_map(|k| {
                let a = TAU * k as f64 / 100.0;
                arc(5.0 * a.cos(), 5.0 * a.sin(), 0.1, 0.002)
            })
            .collect();
        let p = ClusterParams::new(0.05, 0.0, 3, 0.05, 0.8, 0.02).unwrap();
        assert_eq!(cluster(&pts, [0.0, 0.0], &p, &Never).unwrap().circles.len(), 100);
        assert_eq!(cluster(&pts, [0.0, 0.0], &p, &stop), Err(Error::Interrupted));
    }

    #[test]
    fn filter_checks_and_retain() {
        assert!(CvFilters::new(0.0, 0.03, 1.0).is_err());
        assert!(CvFilters::new(0.1, f64::NAN, 1.0).is_err());
        let mut f = CvFilters::new(0.1, 0.03, 1.0).unwrap();
        f.birth(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]);
        assert!(f.predict(-0.1).is_err());
        assert!(f.correct(&[3], &[[0.0, 0.0]]).is_err());
        assert!(f.correct(&[0], &[]).is_err());
        assert!(f.correct(&[0], &[[f64::NAN, 0.0]]).is_err());
        assert!(f.retain(&[true]).is_err());
        f.retain(&[true, false, true]).unwrap();
        assert_eq!(
            f.states().iter().map(|x| x[0]).collect::<Vec<_>>(),
            vec![0.0, 2.0]
        );
        let c = f.costs(&[[0.0, 0.0], [0.0, 0.03]]);
        // S = 2 r I at birth: a 0.03 m offset costs 0.03^2 / (2 * 0.03^2).
        assert_eq!(c.len(), 4);
        assert!(c[0].abs() < 1e-12 && (c[1] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn covariances_stay_symmetric_positive_definite() {
        let mut rng = Lcg::new(11);
        let mut f = CvFilters::new(0.5, 0.01, 2.0).unwrap();
        f.birth(&[[0.0, 0.0], [3.0, -1.0]]);
        for _ in 0..500 {
            f.predict(0.5 * rng.unit()).unwrap();
            let z = [rng.unit() * 10.0, rng.unit() * 10.0];
            f.correct(&[rng.index() % 2], &[z]).unwrap();
            for p in f.covariances() {
                let m = m4(p);
                assert_eq!(m, m.transpose());
                assert!(m.cholesky().is_some(), "{m}");
            }
        }
    }
}
