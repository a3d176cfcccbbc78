//! Exact world geometry: circular obstacles stored as parry2d balls inside rectangular
//! bounds. The bounds are walls: a point's clearance is the smaller of its distance to the
//! nearest circle and its distance to the nearest wall.

use crate::error::{check_finite, Error, Result};
use nalgebra::{Isometry2, Point2, Vector2};
use parry2d_f64::shape::Ball;

/// Axis-aligned map bounds in metres, `xmin < xmax`, `ymin < ymax`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub xmin: f64,
    pub xmax: f64,
    pub ymin: f64,
    pub ymax: f64,
}

impl Bounds {
    /// Checked constructor.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when a value is not finite or a side is empty.
    pub fn new(xmin: f64, xmax: f64, ymin: f64, ymax: f64) -> Result<Self> {
        for (what, v) in [("xmin", xmin), ("xmax", xmax), ("ymin", ymin), ("ymax", ymax)] {
            check_finite(&format!("bounds {what}"), v)?;
        }
        if xmin >= xmax || ymin >= ymax {
            return Err(Error::InvalidInput(format!(
                "bounds must satisfy xmin < xmax and ymin < ymax, got ({xmin}, {xmax}, {ymin}, {ymax})"
            )));
        }
        Ok(Self {
            xmin,
            xmax,
            ymin,
            ymax,
        })
    }

    /// Signed distance (m) from `p` to the nearest wall: positive inside, negative outside.
    pub fn wall_distance(&self, p: Point2<f64>) -> f64 {
        (p.x - self.xmin)
            .min(self.xmax - p.x)
            .min(p.y - self.ymin)
            .min(self.ymax - p.y)
    }
}

/// A static world of circular obstacles inside bounds.
#[derive(Debug, Clone)]
pub struct World {
    centers: Vec<Isometry2<f64>>,
    balls: Vec<Ball>,
    bounds: Bounds,
    index: NearestIndex,
}

/// Exact nearest-circle lookup: a uniform grid of cells over the bounds, each listing only
/// the circles that can be nearest to some point of the cell (circle `j` is listed when its
/// lowest possible distance over the cell does not exceed the smallest highest possible
/// distance of any circle), sorted by that lowest distance. A query scans its cell's list
/// and stops at the first circle whose lowest distance cannot beat the best found, so it
/// reads one or two circles, however many obstacles the world has.
#[derive(Debug, Clone, Default)]
struct NearestIndex {
    origin: [f64; 2],
    inv_cell: f64,
    cols: usize,
    rows: usize,
    /// Circles of cell `k` are `items[starts[k]..starts[k + 1]]`, as
    /// `[x, y, r, lowest distance over the cell]`.
    starts: Vec<u32>,
    items: Vec<[f64; 4]>,
}

impl NearestIndex {
    fn new(circles: &[[f64; 3]], b: Bounds) -> Self {
        if circles.is_empty() {
            return Self::default();
        }
        let (w, h) = (b.xmax - b.xmin, b.ymax - b.ymin);
        // About eight cells per circle: few candidates per cell, a cheap build.
        let target = (8 * circles.len()).clamp(64, 1 << 16) as f64;
        let cell = (w * h / target).sqrt();
        let cols = ((w / cell).ceil() as usize).clamp(1, 1 << 10);
        let rows = ((h / cell).ceil() as usize).clamp(1, 1 << 10);
        let cell = (w / cols as f64).max(h / rows as f64);
        let mut starts = Vec::with_capacity(rows * cols + 1);
        let mut items = Vec::new();
        starts.push(0);
        // Each list is exact for its cell grown by a hair, so that a point that rounding puts
        // into a neighbouring cell still finds its nearest circle there.
        let hair = 1e-9 * cell;
        for row in 0..rows {
            let y0 = b.ymin + row as f64 * cell - hair;
            let y1 = b.ymin + (row + 1) as f64 * cell + hair;
            for col in 0..cols {
                let x0 = b.xmin + col as f64 * cell - hair;
                let x1 = b.xmin + (col + 1) as f64 * cell + hair;
                let lowest = |&[x, y, r]: &[f64; 3]| {
                    let (dx, dy) = (x.clamp(x0, x1) - x, y.clamp(y0, y1) - y);
                    (dx * dx + dy * dy).sqrt() - r
                };
                let highest = |&[x, y, r]: &[f64; 3]| {
                    let (dx, dy) = (
                        (x - x0).abs().max((x - x1).abs()),
                        (y - y0).abs().max((y - y1).abs()),
                    );
                    (dx * dx + dy * dy).sqrt() - r
                };
                let bound = circles.iter().map(highest).fold(f64::INFINITY, f64::min);
                let first = items.len();
                items.extend(
                    circles
                        .iter()
                        .map(|c| [c[0], c[1], c[2], lowest(c)])
                        .filter(|it| it[3] <= bound),
                );
                items[first..].sort_by(|a, b| a[3].total_cmp(&b[3]));
                starts.push(items.len() as u32);
            }
        }
        Self {
            origin: [b.xmin, b.ymin],
            inv_cell: 1.0 / cell,
            cols,
            rows,
            starts,
            items,
        }
    }

    /// Candidate circles for a point, or `None` outside the indexed area (or no index).
    #[inline(always)]
    fn candidates(&self, p: &Point2<f64>) -> Option<&[[f64; 4]]> {
        if self.cols == 0 {
            return None;
        }
        let col = (p.x - self.origin[0]) * self.inv_cell;
        let row = (p.y - self.origin[1]) * self.inv_cell;
        // Written so that NaN fails the test; truncation is floor for these non-negatives.
        if !(col >= 0.0 && row >= 0.0 && col < self.cols as f64 && row < self.rows as f64) {
            return None;
        }
        let k = row as usize * self.cols + col as usize;
        Some(&self.items[self.starts[k] as usize..self.starts[k + 1] as usize])
    }
}

impl World {
    /// Builds a world from circles `[x, y, r]` (metres).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a non-finite coordinate or a negative radius.
    pub fn new(circles: &[[f64; 3]], bounds: Bounds) -> Result<Self> {
        let mut centers = Vec::with_capacity(circles.len());
        let mut balls = Vec::with_capacity(circles.len());
        for (i, &[x, y, r]) in circles.iter().enumerate() {
            check_finite(&format!("circle {i} x"), x)?;
            check_finite(&format!("circle {i} y"), y)?;
            check_finite(&format!("circle {i} radius"), r)?;
            if r < 0.0 {
                return Err(Error::InvalidInput(format!(
                    "circle {i} radius must be >= 0, got {r}"
                )));
            }
            centers.push(Isometry2::translation(x, y));
            balls.push(Ball::new(r));
        }
        let index = NearestIndex::new(circles, bounds);
        Ok(Self {
            centers,
            balls,
            bounds,
            index,
        })
    }

    /// The map bounds.
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// Number of circular obstacles.
    pub fn len(&self) -> usize {
        self.balls.len()
    }

    /// True when the world has no circular obstacle.
    pub fn is_empty(&self) -> bool {
        self.balls.is_empty()
    }

    /// Circle `i` as `[x, y, r]`.
    ///
    /// # Panics
    /// When `i >= self.len()`.
    pub fn circle(&self, i: usize) -> [f64; 3] {
        let t = self.centers[i].translation.vector;
        [t.x, t.y, self.balls[i].radius]
    }

    /// Iterates over the circles as `[x, y, r]`.
    pub fn circles(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        (0..self.len()).map(|i| self.circle(i))
    }

    /// Signed distance (m) from `p` to the surface of circle `i`: negative inside it. Computed
    /// from the centre directly, exact also at the centre itself (where a surface projection
    /// has no direction).
    fn circle_distance(&self, i: usize, p: &Point2<f64>) -> f64 {
        (p.coords - self.centers[i].translation.vector).norm() - self.balls[i].radius
    }

    /// Signed clearance (m) of point `p`: the distance to the nearest circle surface or wall,
    /// negative when `p` is inside a circle or outside the bounds.
    pub fn distance(&self, p: Point2<f64>) -> f64 {
        self.distance_capped(p, f64::INFINITY)
    }

    /// `min(self.distance(p), cap)`, exactly, and faster for a small `cap` (m): the scan of
    /// the candidate circles stops as soon as none can come closer than the best so far.
    #[inline(always)]
    pub fn distance_capped(&self, p: Point2<f64>, cap: f64) -> f64 {
        // Plain comparisons instead of f64::min (one minsd each): past the check below no
        // operand is NaN.
        if !(p.x.is_finite() && p.y.is_finite()) {
            return f64::NAN;
        }
        let least = |a: f64, b: f64| if b < a { b } else { a };
        let b = &self.bounds;
        let mut best = least(
            least(
                least(p.x - b.xmin, b.xmax - p.x),
                least(p.y - b.ymin, b.ymax - p.y),
            ),
            cap,
        );
        match self.index.candidates(&p) {
            Some(near) => {
                for &[x, y, r, lowest] in near {
                    if lowest >= best {
                        break;
                    }
                    let (dx, dy) = (p.x - x, p.y - y);
                    best = least(best, (dx * dx + dy * dy).sqrt() - r);
                }
                best
            }
            None => (0..self.len())
                .map(|i| self.circle_distance(i, &p))
                .fold(best, f64::min),
        }
    }

    /// Signed clearance (m) of a disk of `radius` centred at `p`: [`World::distance`] minus
    /// the radius; negative means the disk overlaps an obstacle or leaves the bounds.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when `radius` is negative or not finite.
    pub fn distance_disk(&self, p: Point2<f64>, radius: f64) -> Result<f64> {
        check_finite("radius", radius)?;
        if radius < 0.0 {
            return Err(Error::InvalidInput(format!("radius must be >= 0, got {radius}")));
        }
        Ok(self.distance(p) - radius)
    }

    /// Index and signed distance of the circle nearest to `p`, or `None` for an empty world.
    pub fn nearest_circle(&self, p: Point2<f64>) -> Option<(usize, f64)> {
        (0..self.len())
            .map(|i| (i, self.circle_distance(i, &p)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Unit vector pointing from the nearest obstacle (circle or wall) towards `p`, the
    /// direction that increases clearance fastest; `None` when `p` sits on a circle centre.
    pub fn escape_direction(&self, p: Point2<f64>) -> Option<Vector2<f64>> {
        let wall = self.bounds.wall_distance(p);
        match self.nearest_circle(p) {
            Some((i, d)) if d <= wall => {
                let away = p.coords - self.centers[i].translation.vector;
                let n = away.norm();
                (n > 0.0).then(|| away / n)
            }
            _ => {
                let b = self.bounds;
                let options = [
                    (p.x - b.xmin, Vector2::new(1.0, 0.0)),
                    (b.xmax - p.x, Vector2::new(-1.0, 0.0)),
                    (p.y - b.ymin, Vector2::new(0.0, 1.0)),
                    (b.ymax - p.y, Vector2::new(0.0, -1.0)),
                ];
                options
                    .into_iter()
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|o| o.1)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Lcg;

    fn world() -> World {
        World::new(
            &[[0.0, 0.0, 1.0], [5.0, 0.0, 0.5]],
            Bounds::new(-10.0, 10.0, -10.0, 10.0).unwrap(),
        )
        .unwrap()
    }

    #[test]
    fn distance_is_exact_for_circles_and_walls() {
        let w = world();
        assert!((w.distance(Point2::new(2.0, 0.0)) - 1.0).abs() < 1e-12);
        assert!((w.distance(Point2::new(0.5, 0.0)) + 0.5).abs() < 1e-12);
        assert!((w.distance(Point2::new(3.0, 0.0)) - 1.5).abs() < 1e-12);
        assert!((w.distance(Point2::new(9.5, 9.0)) - 0.5).abs() < 1e-12);
        assert!(w.distance(Point2::new(11.0, 0.0)) < 0.0);
        assert!((w.distance_disk(Point2::new(2.0, 0.0), 0.3).unwrap() - 0.7).abs() < 1e-12);
    }

    #[test]
    fn indexed_distance_equals_brute_force() {
        let mut rng = Lcg::new(3);
        let mut rnd = || rng.unit();
        for n in [1, 5, 40, 300] {
            let circles: Vec<[f64; 3]> = (0..n)
                .map(|_| [rnd() * 30.0 - 5.0, rnd() * 20.0 - 2.0, rnd() * 1.5])
                .collect();
            let w = World::new(&circles, Bounds::new(-3.0, 24.0, -1.0, 17.0).unwrap()).unwrap();
            for _ in 0..2000 {
                let p = Point2::new(rnd() * 33.0 - 6.0, rnd() * 24.0 - 4.0);
                let brute = circles
                    .iter()
                    .map(|&[x, y, r]| ((p.x - x).powi(2) + (p.y - y).powi(2)).sqrt() - r)
                    .fold(w.bounds().wall_distance(p), f64::min);
                assert_eq!(w.distance(p), brute, "n = {n}, p = {p:?}");
            }
        }
    }

    #[test]
    fn distance_at_a_centre_is_minus_the_radius() {
        let w = world();
        assert_eq!(w.distance(Point2::new(0.0, 0.0)), -1.0);
        assert_eq!(w.distance(Point2::new(5.0, 0.0)), -0.5);
    }

    #[test]
    fn bad_values_are_rejected() {
        let b = Bounds::new(0.0, 1.0, 0.0, 1.0).unwrap();
        assert!(matches!(
            World::new(&[[f64::NAN, 0.0, 1.0]], b),
            Err(Error::InvalidInput(_))
        ));
        let e = World::new(&[[0.0, 0.0, -1.0]], b).unwrap_err();
        assert!(e.to_string().contains("-1"), "{e}");
        assert!(Bounds::new(1.0, 0.0, 0.0, 1.0).is_err());
        assert!(Bounds::new(0.0, f64::INFINITY, 0.0, 1.0).is_err());
        assert!(world().distance_disk(Point2::new(0.0, 0.0), -0.1).is_err());
    }

    #[test]
    fn escape_direction_points_away() {
        let w = world();
        let d = w.escape_direction(Point2::new(1.5, 0.0)).unwrap();
        assert!((d.x - 1.0).abs() < 1e-12 && d.y.abs() < 1e-12);
        let d = w.escape_direction(Point2::new(0.0, 9.8)).unwrap();
        assert!((d.y + 1.0).abs() < 1e-12);
    }
}
