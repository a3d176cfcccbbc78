//! A planar lidar: exact ranges by ray casting through the [`World`]'s broad phase.
//!
//! Beam `k` of `B` points at `theta + k * 2 pi / B` for a full circle (`fov` = 2 pi, beam 0
//! straight ahead), otherwise at `theta - fov / 2 + k * fov / (B - 1)` (both ends included).
//! A range is the distance (m) from the sensor to the first point of the beam that lies in
//! a closed obstacle: a circle, polygon or box (boundary included), a wall (a segment), the
//! bounds (their sides are walls, and everything outside them is solid) or an extra circle
//! (the movers, placed at the scan's time by the caller); `range_max` where the beam meets
//! nothing within it. So a beam tangent to a circle reads the distance to the tangent
//! point, a beam along a wall reads the distance to the wall's nearer end, and a sensor on
//! a surface (an obstacle's boundary, a wall, a side of the bounds), inside an obstacle or
//! outside the bounds reads 0 on every beam (it is in the solid: what
//! [`World::distance`] `<= 0` means).
//!
//! Each beam walks the grid cells of the World's broad phase in the order it crosses them
//! (Amanatides and Woo) and casts against the candidates each cell lists (parry2d's
//! [`RayCast`]: balls, axis-aligned boxes and segments; a convex polygon from outside is
//! hit where one of its edges is), stopping at the first cell whose far side lies beyond
//! the nearest hit so far: the cost is about the cells the beam crosses, not the number of
//! obstacles. A cell lists every obstacle that can be nearest to some point of it, which
//! includes every obstacle whose boundary holds the first solid point of a beam in that
//! cell (that point is in no obstacle's interior, so nothing covers the whole cell, and
//! its obstacle is at distance 0 there). Overflowing cells, and worlds without a grid, are
//! answered by a branch and bound over the bounding-volume hierarchy (ray against box).
//! Extra circles are cast one by one (a few movers).

use crate::cancel::{Cancel, Every};
use crate::error::{check_finite, check_positive, Error, Result};
use crate::geometry::shapes::{Prim, Rect, Shapes};
use crate::geometry::{check_coordinate, World};
use crate::limits::MAX_BEAMS;
use nalgebra::{Point2, Vector2};
use parry2d_f64::bounding_volume::Aabb;
use parry2d_f64::query::{Ray, RayCast};
use parry2d_f64::shape::{Ball, Segment};
use std::f64::consts::TAU;

/// A lidar's beams: how many, how far, over which field of view. See the module
/// documentation for the beam directions and what a range means.
///
/// ```
/// use trinav_core::cancel::Never;
/// use trinav_core::geometry::{Bounds, World};
/// use trinav_core::sensing::lidar::Lidar;
///
/// let world = World::new(&[[3.0, 0.0, 1.0]], Bounds::new(-10.0, 10.0, -5.0, 5.0).unwrap()).unwrap();
/// let lidar = Lidar::new(4, 8.0, std::f64::consts::TAU).unwrap();
/// let mut ranges = [0.0; 4];
/// lidar.scan(&world, [0.0, 0.0, 0.0], &[], &mut ranges, &Never).unwrap();
/// // Ahead the circle (2 m), left the top side (5 m), behind nothing within 8 m
/// // (the left side is 10 m away), right the bottom side.
/// assert!((ranges[0] - 2.0).abs() < 1e-12);
/// assert!((ranges[1] - 5.0).abs() < 1e-12);
/// assert_eq!(ranges[2], 8.0);
/// assert!((ranges[3] - 5.0).abs() < 1e-12);
/// // A mover 1 m behind the sensor, radius 0.5.
/// lidar.scan(&world, [0.0, 0.0, 0.0], &[[-1.0, 0.0, 0.5]], &mut ranges, &Never).unwrap();
/// assert!((ranges[2] - 0.5).abs() < 1e-12);
/// assert!(Lidar::new(0, 8.0, 1.0).is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Lidar {
    range_max: f64,
    fov: f64,
    /// `(cos, sin)` of each beam's angle relative to the heading.
    units: Vec<[f64; 2]>,
}

impl Lidar {
    /// Checked constructor: `beams` in `1 ..= MAX_BEAMS`, `range_max` (m) finite and > 0,
    /// `fov` (rad) in `(0, 2 pi]`; exactly `2 pi` (`std::f64::consts::TAU`) is a full circle,
    /// anything less needs at least 2 beams (its ends are both beams).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the value. Checked before anything is allocated.
    pub fn new(beams: usize, range_max: f64, fov: f64) -> Result<Self> {
        if beams == 0 || beams > MAX_BEAMS {
            return Err(Error::InvalidInput(format!(
                "beams must be in 1..={MAX_BEAMS}, got {beams}"
            )));
        }
        check_positive("range_max", range_max)?;
        check_positive("fov", fov)?;
        if fov > TAU {
            return Err(Error::InvalidInput(format!(
                "fov must be at most 2 pi, got {fov}"
            )));
        }
        if fov < TAU && beams < 2 {
            return Err(Error::InvalidInput(format!(
                "a fov below 2 pi spans both its ends and needs at least 2 beams, got {beams}"
            )));
        }
        let mut lidar = Self {
            range_max,
            fov,
            units: Vec::with_capacity(beams),
        };
        for k in 0..beams {
            let (s, c) = lidar.angle_of(k, beams).sin_cos();
            lidar.units.push([c, s]);
        }
        Ok(lidar)
    }

    fn angle_of(&self, k: usize, beams: usize) -> f64 {
        if self.fov == TAU {
            k as f64 * TAU / beams as f64
        } else {
            -0.5 * self.fov + k as f64 * self.fov / (beams - 1) as f64
        }
    }

    /// Number of beams.
    pub fn beams(&self) -> usize {
        self.units.len()
    }

    /// Largest range (m): what a beam reads when it meets nothing.
    pub fn range_max(&self) -> f64 {
        self.range_max
    }

    /// Field of view (rad).
    pub fn fov(&self) -> f64 {
        self.fov
    }

    /// Angle (rad) of beam `k` relative to the heading (not wrapped: a full circle runs
    /// from 0 up to `2 pi (B - 1) / B`).
    ///
    /// # Panics
    /// When `k >= self.beams()`.
    pub fn angle(&self, k: usize) -> f64 {
        assert!(k < self.beams(), "beam {k} of {}", self.beams());
        self.angle_of(k, self.beams())
    }

    /// Ranges (m) seen from `pose` `[x, y, theta]` (m, m, rad) in `world` with the extra
    /// circles `movers` `[x, y, r]` (already placed at the scan's time), written into
    /// `out` (one per beam). See the module documentation for what a range is.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for `out` not of [`Lidar::beams`] values, a pose that is not
    /// finite or whose position is beyond +-1e9 m, a mover with a coordinate that is not
    /// finite or beyond +-1e9 m or a negative radius. [`Error::Interrupted`] when `cancel`
    /// stops it (checked every 1024 beams).
    pub fn scan(
        &self,
        world: &World,
        pose: [f64; 3],
        movers: &[[f64; 3]],
        out: &mut [f64],
        cancel: &dyn Cancel,
    ) -> Result<()> {
        if out.len() != self.beams() {
            return Err(Error::InvalidInput(format!(
                "the output holds {} ranges, the lidar has {} beams",
                out.len(),
                self.beams()
            )));
        }
        check_coordinate("pose x", pose[0])?;
        check_coordinate("pose y", pose[1])?;
        check_finite("pose theta", pose[2])?;
        for (i, &[x, y, r]) in movers.iter().enumerate() {
            check_coordinate(&format!("mover {i} x"), x)?;
            check_coordinate(&format!("mover {i} y"), y)?;
            check_coordinate(&format!("mover {i} radius"), r)?;
            if r < 0.0 {
                return Err(Error::InvalidInput(format!(
                    "mover {i} radius must be >= 0, got {r}"
                )));
            }
        }
        let o = [pose[0], pose[1]];
        let inside_mover = movers.iter().any(|&[x, y, r]| (o[0] - x).hypot(o[1] - y) <= r);
        if inside_mover || world.distance(Point2::new(o[0], o[1])) <= 0.0 {
            out.fill(0.0);
            return Ok(());
        }
        let (s, c) = pose[2].sin_cos();
        let mut ticks = Every::new(cancel, 1024);
        for (range, u) in out.iter_mut().zip(&self.units) {
            ticks.tick()?;
            let d = [c * u[0] - s * u[1], s * u[0] + c * u[1]];
            let mut best = cast_world(world, o, d, self.range_max);
            for &[x, y, r] in movers {
                let local = Ray::new(Point2::new(o[0] - x, o[1] - y), Vector2::new(d[0], d[1]));
                if let Some(t) = Ball::new(r).cast_local_ray(&local, best, true) {
                    best = best.min(t);
                }
            }
            *range = best;
        }
        Ok(())
    }
}

/// First hit (m) along the unit direction `d` from `o` (strictly inside the bounds and
/// outside every obstacle), at most `cap`.
#[inline]
fn cast_world(world: &World, o: [f64; 2], d: [f64; 2], cap: f64) -> f64 {
    let b = world.bounds();
    // The bounds: where the beam leaves the rectangle (o is inside it).
    let exit = |lo: f64, hi: f64, p: f64, v: f64| {
        if v > 0.0 {
            (hi - p) / v
        } else if v < 0.0 {
            (lo - p) / v
        } else {
            f64::INFINITY
        }
    };
    let best = cap
        .min(exit(b.xmin, b.xmax, o[0], d[0]))
        .min(exit(b.ymin, b.ymax, o[1], d[1]));
    if world.is_empty() {
        return best;
    }
    let (index, shapes) = world.parts();
    let ray = Ray::new(Point2::new(o[0], o[1]), Vector2::new(d[0], d[1]));
    let Some((origin, cell, cols, rows)) = index.grid() else {
        return cast_tree(world, &ray, o, d, best);
    };
    let inv = 1.0 / cell;
    let gx = (o[0] - origin[0]) * inv;
    let gy = (o[1] - origin[1]) * inv;
    // `o` is inside the bounds, which the grid covers; the clamps only absorb rounding.
    let mut col = (gx.max(0.0) as usize).min(cols - 1);
    let mut row = (gy.max(0.0) as usize).min(rows - 1);
    // Amanatides-Woo: the beam parameter at which it crosses the next vertical (x) and
    // horizontal (y) cell side, and the parameter between two such sides.
    let first = |k: usize, g0: f64, p: f64, v: f64| {
        if v > 0.0 {
            (g0 + (k + 1) as f64 * cell - p) / v
        } else if v < 0.0 {
            (g0 + k as f64 * cell - p) / v
        } else {
            f64::INFINITY
        }
    };
    let mut tx = first(col, origin[0], o[0], d[0]);
    let mut ty = first(row, origin[1], o[1], d[1]);
    let dtx = cell / d[0].abs();
    let dty = cell / d[1].abs();
    let mut best = best;
    // The entries cast lately: neighbouring cells list mostly the same obstacles.
    let mut recent = [u32::MAX; 8];
    let mut slot = 0usize;
    loop {
        let listed = index.cell_candidates(col, row, |entry, prim| {
            if recent.contains(&entry) {
                return;
            }
            recent[slot % recent.len()] = entry;
            slot += 1;
            best = cast_prim(shapes, prim, &ray, best);
        });
        if !listed {
            return cast_tree(world, &ray, o, d, best);
        }
        let leave = tx.min(ty);
        if best <= leave {
            return best;
        }
        if tx < ty {
            if d[0] > 0.0 {
                col += 1;
                if col >= cols {
                    return best;
                }
            } else {
                if col == 0 {
                    return best;
                }
                col -= 1;
            }
            tx += dtx;
        } else {
            if d[1] > 0.0 {
                row += 1;
                if row >= rows {
                    return best;
                }
            } else {
                if row == 0 {
                    return best;
                }
                row -= 1;
            }
            ty += dty;
        }
    }
}

/// The same first hit from the bounding-volume hierarchy alone: nodes whose box the beam
/// enters before `best`.
fn cast_tree(world: &World, ray: &Ray, o: [f64; 2], d: [f64; 2], best: f64) -> f64 {
    let (index, shapes) = world.parts();
    let inv = [1.0 / d[0], 1.0 / d[1]];
    index.min_cost_below(
        best,
        |r| ray_enters(r, o, d, inv),
        |prim, best| cast_prim(shapes, prim, ray, best),
    )
}

/// Parameter (>= 0) at which the beam enters the box `r`, infinity when it misses it.
#[inline(always)]
fn ray_enters(r: &Rect, o: [f64; 2], d: [f64; 2], inv: [f64; 2]) -> f64 {
    let mut lo = 0.0f64;
    let mut hi = f64::INFINITY;
    for (a, b, p, v, iv) in [(r.x0, r.x1, o[0], d[0], inv[0]), (r.y0, r.y1, o[1], d[1], inv[1])] {
        if v == 0.0 {
            if p < a || p > b {
                return f64::INFINITY;
            }
        } else {
            let (t0, t1) = ((a - p) * iv, (b - p) * iv);
            lo = lo.max(t0.min(t1));
            hi = hi.min(t0.max(t1));
        }
    }
    if lo <= hi {
        lo
    } else {
        f64::INFINITY
    }
}

/// `min(best, first hit of the ray on prim)` (the ray's origin is outside the obstacle).
#[inline(always)]
fn cast_prim(shapes: &Shapes, prim: &Prim, ray: &Ray, best: f64) -> f64 {
    let hit = match *prim {
        Prim::Circle([x, y, r]) => {
            // Behind the sensor or off the beam's line: no cast.
            let w = [x - ray.origin.x, y - ray.origin.y];
            let along = w[0] * ray.dir.x + w[1] * ray.dir.y;
            let across = w[0] * ray.dir.y - w[1] * ray.dir.x;
            if along < -r || along - r >= best || across.abs() > r * (1.0 + 1e-9) {
                return best;
            }
            let local = Ray::new(Point2::new(ray.origin.x - x, ray.origin.y - y), ray.dir);
            Ball::new(r).cast_local_ray(&local, best, true)
        }
        Prim::Box([x0, x1, y0, y1]) => {
            Aabb::new(Point2::new(x0, y0), Point2::new(x1, y1)).cast_local_ray(ray, best, true)
        }
        Prim::Wall([x1, y1, x2, y2]) => {
            Segment::new(Point2::new(x1, y1), Point2::new(x2, y2)).cast_local_ray(ray, best, true)
        }
        Prim::Polygon { start, len } => {
            let edges = shapes
                .edges
                .get(start as usize..start as usize + len as usize)
                .unwrap_or(&[]);
            let mut t = best;
            for (i, e) in edges.iter().enumerate() {
                let next = edges[(i + 1) % edges.len()].v;
                let seg = Segment::new(Point2::new(e.v[0], e.v[1]), Point2::new(next[0], next[1]));
                if let Some(h) = seg.cast_local_ray(ray, t, true) {
                    t = t.min(h);
                }
            }
            Some(t)
        }
    };
    match hit {
        Some(t) if t < best => t,
        _ => best,
    }
}

#[cfg(test)]
mod tests;
