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
//! A scan is one angular sweep: every beam starts at `range_max` or where it leaves the
//! bounds (in closed form, for the sides within `range_max`); then the [`World`]'s
//! bounding-volume hierarchy is walked near first (in rings of distance) down to the boxes
//! nearer than the farthest reading so far. A box that subtends a narrow angle and behind
//! which every beam of that angle already reads less than the box's distance is left out
//! with everything in it (a beam cannot be shortened by what lies beyond its reading), and
//! the walk ends once the boxes left are not nearer than the farthest reading. The circles
//! of such a narrow box are intersected with its beams; every other obstacle only with the
//! beams inside the angle it subtends from the sensor; each beam keeps its nearest hit:
//! circles and movers in closed form, boxes, walls and polygon edges facing the sensor by
//! parry2d's [`RayCast`] (a convex polygon seen from outside is hit where one of its edges
//! is; a shape none of whose beams reads more than its box's distance is not cast at all).
//! The angles are bounded, never decided: each extent is widened by 1e-4 rad and the exact
//! test decides every beam in it, so a beam reads what a cast against every obstacle would.
//! Extents wider than 3 rad (obstacles very near the sensor) try every beam. The cost is about the obstacles not hidden
//! behind nearer ones times the few beams each covers.

use crate::cancel::{Cancel, Every};
use crate::error::{check_finite, check_positive, Error, Result};
use crate::geometry::index::Visit;
use crate::geometry::shapes::{point_rect_dist2, Prim, Rect, Shapes};
use crate::geometry::{check_coordinate, World};
use crate::limits::MAX_BEAMS;
use nalgebra::{Point2, Vector2};
use parry2d_f64::bounding_volume::Aabb;
use parry2d_f64::query::{Ray, RayCast};
use parry2d_f64::shape::Segment;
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
    /// stops it (checked every 1024 beams, then every 1024 boxes of the walk).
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
        // Each beam's direction in the world frame, and its range capped by the bounds.
        let b = &world.bounds();
        let mut dirs = vec![[0.0; 2]; self.beams()];
        // Only the sides nearer than `range_max` can cap a beam: the others' exits (two
        // divisions per beam) are not computed.
        let rm = self.range_max;
        let near_x = o[0] - b.xmin < rm || b.xmax - o[0] < rm;
        let near_y = o[1] - b.ymin < rm || b.ymax - o[1] < rm;
        // In blocks of 1024 beams, `cancel` checked between them.
        for (i, ((out, dirs), units)) in out
            .chunks_mut(1024)
            .zip(dirs.chunks_mut(1024))
            .zip(self.units.chunks(1024))
            .enumerate()
        {
            if i > 0 && cancel.cancelled() {
                return Err(Error::Interrupted);
            }
            match (near_x, near_y) {
                (false, false) => setup::<false, false>(out, dirs, units, [c, s], o, b, rm),
                (true, false) => setup::<true, false>(out, dirs, units, [c, s], o, b, rm),
                (false, true) => setup::<false, true>(out, dirs, units, [c, s], o, b, rm),
                (true, true) => setup::<true, true>(out, dirs, units, [c, s], o, b, rm),
            }
        }
        let (base, step) = if self.fov == TAU {
            (0.0, TAU / self.beams() as f64)
        } else {
            (-0.5 * self.fov, self.fov / (self.beams() - 1) as f64)
        };
        let mut sweep = Sweep {
            o,
            rot: [c, s],
            base,
            inv_step: 1.0 / step,
            dirs: &dirs,
            out,
            tol: world.parts().0.tol(),
        };
        for &m in movers {
            ticks.tick()?;
            sweep.circle(m);
        }
        if !world.is_empty() {
            sweep.obstacles(world, &mut ticks)?;
        }
        Ok(())
    }
}

/// Each beam's direction in the world frame (the lidar's `units` turned by `rot`, the
/// heading's `(cos, sin)`), and its range capped by the bounds (`o` strictly inside them):
/// where it leaves the rectangle, through a side in x when `X`, in y when `Y`. Towards +x
/// (or +0.0) the right side, else the left; a zero component gives +inf (the numerator has
/// the sign of the zero's side), so this is branch free.
#[inline(always)]
fn setup<const X: bool, const Y: bool>(
    out: &mut [f64],
    dirs: &mut [[f64; 2]],
    units: &[[f64; 2]],
    [c, s]: [f64; 2],
    o: [f64; 2],
    b: &crate::geometry::Bounds,
    range_max: f64,
) {
    let exit = |lo: f64, hi: f64, p: f64, v: f64| (if v.is_sign_positive() { hi } else { lo } - p) / v;
    for ((range, dir), u) in out.iter_mut().zip(dirs.iter_mut()).zip(units) {
        let d = [c * u[0] - s * u[1], s * u[0] + c * u[1]];
        let mut r = range_max;
        if X {
            r = r.min(exit(b.xmin, b.xmax, o[0], d[0]));
        }
        if Y {
            r = r.min(exit(b.ymin, b.ymax, o[1], d[1]));
        }
        *range = r;
        *dir = d;
    }
}

/// Extra angle (rad) on each side of an obstacle's angular extent: far above the error of
/// [`atan2`] (1.2e-5 rad) and the rounding of the beam angles (about 1e-15 rad), so that
/// every beam the exact test could hit is tried.
const PAD: f64 = 1e-4;

/// The direction `y.atan2(x)` (rad, in `[-pi, pi]`; pi for `y = -0.0`, `x < 0`) to within
/// 1.2e-5 rad, several times cheaper than the library's correctly rounded one: it only
/// bounds which beams are tried, and [`PAD`] covers its error. The polynomial is Abramowitz
/// and Stegun's 4.4.47 for `atan` on `[0, 1]` (the test `fast_atan2_is_within_its_bound`
/// measures it); 0 at the origin.
#[inline(always)]
fn atan2(y: f64, x: f64) -> f64 {
    const A: [f64; 5] = [0.999_866_0, -0.330_299_5, 0.180_141_0, -0.085_133_0, 0.020_835_1];
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = if ay > ax { (ax, ay) } else { (ay, ax) };
    if hi == 0.0 {
        return 0.0;
    }
    let z = lo / hi;
    let z2 = z * z;
    let mut p = A[4];
    for &c in A[..4].iter().rev() {
        p = p * z2 + c;
    }
    let mut a = p * z;
    if ay > ax {
        a = std::f64::consts::FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = std::f64::consts::PI - a;
    }
    if y < 0.0 {
        -a
    } else {
        a
    }
}
/// Nodes walked between refreshes of the farthest reading.
const REFRESH: u32 = 32;
/// A node is tested for being hidden when its squared diagonal is at most this times its
/// squared distance (so it spans at most pi / 3). Measured among 400 circles: 0.36 (a
/// diagonal of 0.6 of the distance) took 3 % longer, 2.25 2 % (`docs/lidar-speed.md`).
const NARROW: f64 = 1.0;
/// Extents wider than this (rad), from obstacles very near the sensor, try every beam.
const WIDE: f64 = 3.0;

/// One scan's angular sweep: each obstacle is intersected with the beams inside the angle
/// it subtends from the sensor, each beam keeping its nearest hit.
struct Sweep<'a> {
    /// The sensor (strictly outside every obstacle and inside the bounds).
    o: [f64; 2],
    /// `(cos, sin)` of the heading: beam angles are relative to it.
    rot: [f64; 2],
    /// Beam `k` points at `base + k / inv_step` from the heading.
    base: f64,
    inv_step: f64,
    /// Each beam's unit direction in the world frame.
    dirs: &'a [[f64; 2]],
    /// Each beam's nearest hit so far (m).
    out: &'a mut [f64],
    /// The world's rounding tolerance (m).
    tol: f64,
}

impl Sweep<'_> {
    /// The farthest reading so far (m). Four running maxima, so that it vectorises (the
    /// readings are never NaN).
    fn farthest(&self) -> f64 {
        let mut m = [0.0f64; 4];
        let chunks = self.out.chunks_exact(4);
        for &r in chunks.remainder() {
            m[0] = if r > m[0] { r } else { m[0] };
        }
        for q in chunks {
            for (m, &r) in m.iter_mut().zip(q) {
                *m = if r > *m { r } else { *m };
            }
        }
        m.into_iter().fold(0.0, |a, b| if b > a { b } else { a })
    }

    /// Sweeps the world's obstacles: the nodes of the bounding-volume hierarchy nearer
    /// than the farthest reading, near first (in rings of the distance of their boxes). A
    /// node that subtends a narrow angle (its diagonal at most its distance) none of whose
    /// beams (those within that angle) reads more than the box's distance cannot shorten
    /// any beam and is left out with its subtree; when some beam does, the node is opened
    /// and a leaf's circles are intersected with those beams (a few, and cheaper than an
    /// extent per circle). The sweep ends when the nodes left are not nearer than the
    /// farthest reading (refreshed every [`REFRESH`] nodes). Every other obstacle of
    /// the leaves opened is swept with its own extent.
    fn obstacles(&mut self, world: &World, ticks: &mut Every<'_>) -> Result<()> {
        let (index, shapes) = world.parts();
        let o = self.o;
        let tol = self.tol;
        let reach = self.farthest();
        // Nodes come in rings this wide: one whose bound is `ring` beyond the farthest
        // reading has only farther ones after it.
        let ring = reach / crate::geometry::index::RINGS as f64;
        let mut far = reach;
        let mut nodes = 0u32;
        let mut stopped = Ok(());
        // The sweep is shared by the node test and the leaf calls, which run one at a time.
        let sweep = std::cell::RefCell::new(self);
        // The beams of the node just opened, when it was tested: a leaf's obstacles follow
        // its test at once, and its circles are tried on them.
        let node_runs = std::cell::Cell::new(None);
        index.near_first(
            reach,
            |r| point_rect_dist2(o, r).sqrt(),
            |r, lb| {
                if let Err(e) = ticks.tick() {
                    stopped = Err(e);
                    return Visit::Stop;
                }
                let sweep = sweep.borrow();
                node_runs.set(None);
                nodes += 1;
                // Every 32 nodes: among open circles some beam nearly always reads the
                // full range, so a refresh seldom lowers `far`; among walls and boxes it
                // does, and stops the walk early (criterion: 16 took 8 % longer among 400
                // circles, 16, 32, 64, ... 41 % longer among mixed shapes).
                if nodes.is_multiple_of(REFRESH) {
                    far = sweep.farthest();
                }
                if lb >= far {
                    return if lb >= far + ring {
                        Visit::Stop
                    } else {
                        Visit::Skip
                    };
                }
                // The box's distance (already lowered by the rounding tolerance), lowered
                // once more. Only a box that subtends a narrow angle (a diagonal at most
                // its distance) is tested: wider ones are opened untested.
                let near = lb.max(0.0) - tol;
                let (dx, dy) = (r.x1 - r.x0, r.y1 - r.y0);
                if dx * dx + dy * dy > NARROW * near * near {
                    return Visit::Open;
                }
                let (lo, hi) = sweep.box_extent(r);
                let runs = sweep.runs(lo, hi, false);
                if !sweep.live(&runs, near) {
                    return Visit::Skip;
                }
                node_runs.set(Some(runs));
                Visit::Open
            },
            |prim| match (prim, node_runs.get()) {
                // Circles of a narrow box: tried on the box's beams (at most pi / 3 of
                // them), without an extent of their own.
                (Prim::Circle(c), Some(runs)) => sweep.borrow_mut().circle_on(&runs, *c),
                _ => {
                    let near = match prim {
                        Prim::Circle(_) => 0.0,
                        _ => point_rect_dist2(o, &shapes.aabb(prim)).sqrt() - tol,
                    };
                    sweep.borrow_mut().prim(shapes, prim, near);
                }
            },
        );
        stopped
    }

    /// Angle (rad, in `[-pi, pi]`) of the world-frame vector `w` from the heading.
    #[inline(always)]
    fn local_angle(&self, w: [f64; 2]) -> f64 {
        let [c, s] = self.rot;
        atan2(c * w[1] - s * w[0], c * w[0] + s * w[1])
    }

    /// The beams whose angle from the heading lies in `[lo, hi]` (rad; `lo` in
    /// `[-pi - PAD, pi]`, `hi - lo` at most `WIDE + 2 PAD`), whichever turn it is written
    /// in, as up to three runs `a..=b` (the first `n`); every beam when `wide`.
    #[inline(always)]
    fn runs(&self, lo: f64, hi: f64, wide: bool) -> ([(usize, usize); 3], usize) {
        let mut runs = [(0, 0); 3];
        let last = self.out.len() as i64 - 1;
        if wide {
            runs[0] = (0, last as usize);
            return (runs, 1);
        }
        let mut n = 0;
        // A full circle's beams run over [0, 2 pi), a partial one's over [-fov/2, fov/2]:
        // the extent, within (-2 pi, 2 pi), is tried as it is and, where it reaches below
        // the first beam or above the last, one turn up or down (a turn can only meet
        // beams then). (Beam numbers stay below 2^22, so the casts are exact; `ceil` and
        // `floor` are library calls on the baseline x86-64 target. Multiplying by the
        // inverse step moves a bound by about 1e-16 of a beam, far inside PAD.)
        let mut turn = |lo: f64, hi: f64| {
            let x = (lo - self.base) * self.inv_step;
            let y = (hi - self.base) * self.inv_step;
            let (xi, yi) = (x as i64, y as i64);
            let a = if (xi as f64) < x { xi + 1 } else { xi }.max(0);
            let b = if (yi as f64) > y { yi - 1 } else { yi }.min(last);
            if a <= b {
                runs[n] = (a as usize, b as usize);
                n += 1;
            }
            (x < 0.0, y > last as f64)
        };
        let (below, above) = turn(lo, hi);
        if below {
            turn(lo + TAU, hi + TAU);
        }
        if above {
            turn(lo - TAU, hi - TAU);
        }
        (runs, n)
    }

    /// Whether some beam of `runs` reads more than `near` (m): if not, an obstacle at
    /// least `near` away in their directions cannot shorten any of them.
    #[inline(always)]
    fn live(&self, (runs, n): &([(usize, usize); 3], usize), near: f64) -> bool {
        runs[..*n]
            .iter()
            .any(|&(a, b)| self.out.get(a..=b).is_some_and(|r| r.iter().any(|&r| r > near)))
    }

    /// Calls `f` with each beam of `runs`: its unit direction and its reading.
    #[inline(always)]
    fn each(&mut self, (runs, n): &([(usize, usize); 3], usize), mut f: impl FnMut([f64; 2], &mut f64)) {
        for &(a, b) in &runs[..*n] {
            let (Some(dirs), Some(out)) = (self.dirs.get(a..=b), self.out.get_mut(a..=b)) else {
                continue;
            };
            for (d, r) in dirs.iter().zip(out.iter_mut()) {
                f(*d, r);
            }
        }
    }

    /// A closed circle `[x, y, r]` not holding the sensor: the first point of each beam
    /// in it, in closed form.
    fn circle(&mut self, [x, y, r]: [f64; 3]) {
        let o = self.o;
        let w = [x - o[0], y - o[1]];
        let ww = w[0] * w[0] + w[1] * w[1];
        let rr = r * r;
        // Half the angle the circle subtends: asin(r / |w|), bounded above by its tangent
        // r / sqrt(|w|^2 - r^2) (cheaper, and within 0.1 % of it for the far circles).
        let (half, wide) = if 4.0 * rr < ww {
            (r / (ww - rr).sqrt(), false)
        } else if rr < ww {
            let h = (r / ww.sqrt()).min(1.0).asin();
            (h, 2.0 * h > WIDE)
        } else {
            (0.0, true)
        };
        let mid = self.local_angle(w);
        let runs = self.runs(mid - half - PAD, mid + half + PAD, wide);
        self.circle_on(&runs, [x, y, r]);
    }

    /// The closed circle `[x, y, r]` (not holding the sensor) intersected with the beams
    /// of `runs`, in closed form: exact on any beam, so `runs` may hold more beams than
    /// the circle's extent.
    #[inline(always)]
    fn circle_on(&mut self, runs: &([(usize, usize); 3], usize), [x, y, r]: [f64; 3]) {
        let o = self.o;
        let w = [x - o[0], y - o[1]];
        let rr = r * r;
        self.each(runs, |d, best| {
            let along = w[0] * d[0] + w[1] * d[1];
            let across = w[0] * d[1] - w[1] * d[0];
            let disc = rr - across * across;
            // Without branches (hit or miss is not predictable beam to beam).
            let t = (along - disc.max(0.0).sqrt()).max(0.0);
            let hit = (along > 0.0) & (disc >= 0.0);
            *best = if hit { best.min(t) } else { *best };
        });
    }

    /// The angular extent of the convex hull of `pts` (world frame) from the sensor,
    /// which lies strictly outside it, `near` (m) or more away: `(lo, hi, wide)`, `wide`
    /// when it is too wide or the sensor too near to trust it (`sd` gives the distance when
    /// `near` cannot tell).
    fn extent(
        &self,
        pts: impl Iterator<Item = [f64; 2]>,
        near: f64,
        sd: impl FnOnce() -> f64,
    ) -> (f64, f64, bool) {
        let o = self.o;
        let mut first = true;
        let (mut cw, mut ccw) = ([0.0; 2], [0.0; 2]);
        let mut far2 = 0.0f64;
        let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
        for p in pts {
            let w = [p[0] - o[0], p[1] - o[1]];
            far2 = far2.max(w[0] * w[0] + w[1] * w[1]);
            if first {
                (cw, ccw, first) = (w, w, false);
                continue;
            }
            if cross(cw, w) < 0.0 {
                cw = w;
            }
            if cross(ccw, w) > 0.0 {
                ccw = w;
            }
        }
        // Seen from at least 1e-6 of its size away, the hull spans less than pi by far
        // more than rounding, so the one-pass extremes above are its true extremes.
        let close = 1e-6 * far2.sqrt() + self.tol;
        if first || (near <= close && sd() <= close) {
            return (0.0, 0.0, true);
        }
        // A narrow extent (below 0.5 rad) is bounded by its tangent, without an atan2.
        let (cr, dot) = (cross(cw, ccw), cw[0] * ccw[0] + cw[1] * ccw[1]);
        let width = if cr < 0.5 * dot { cr / dot } else { atan2(cr, dot) };
        let lo = self.local_angle(cw);
        (lo - PAD, lo + width + PAD, width > WIDE)
    }

    /// The angular extent `(lo, hi)` (rad, padded by [`PAD`]) of the box `r`, seen from
    /// at least its diagonal away (so it spans at most pi / 3): its two extreme corners
    /// follow from where the sensor lies beside it, without comparing all four.
    #[inline(always)]
    fn box_extent(&self, r: &Rect) -> (f64, f64) {
        let o = self.o;
        let (left, right, below, above) = (o[0] < r.x0, o[0] > r.x1, o[1] < r.y0, o[1] > r.y1);
        // The corner furthest clockwise, then the one furthest counter-clockwise.
        let cx = if below {
            r.x1
        } else if above || left {
            r.x0
        } else {
            r.x1
        };
        let cy = if left {
            r.y0
        } else if right || !below {
            r.y1
        } else {
            r.y0
        };
        let ax = if below {
            r.x0
        } else if above || !left {
            r.x1
        } else {
            r.x0
        };
        let ay = if left {
            r.y1
        } else if right || below {
            r.y0
        } else {
            r.y1
        };
        let cw = [cx - o[0], cy - o[1]];
        let ccw = [ax - o[0], ay - o[1]];
        let (cr, dot) = (cw[0] * ccw[1] - cw[1] * ccw[0], cw[0] * ccw[0] + cw[1] * ccw[1]);
        // A narrow extent (below 0.5 rad) is bounded by its tangent, without an atan2.
        let width = if cr < 0.5 * dot { cr / dot } else { atan2(cr, dot) };
        let lo = self.local_angle(cw);
        (lo - PAD, lo + width + PAD)
    }

    /// An obstacle of the world (the sensor strictly outside it), at least `near` (m)
    /// away: skipped when no beam of its angular extent reads more.
    fn prim(&mut self, shapes: &Shapes, prim: &Prim, near: f64) {
        let o = self.o;
        let ray = |d: [f64; 2]| Ray::new(Point2::new(o[0], o[1]), Vector2::new(d[0], d[1]));
        let sd = || shapes.sd(prim, o);
        match *prim {
            Prim::Circle(c) => self.circle(c),
            Prim::Box([x0, x1, y0, y1]) => {
                let (lo, hi, wide) =
                    self.extent([[x0, y0], [x1, y0], [x1, y1], [x0, y1]].into_iter(), near, sd);
                let runs = self.runs(lo, hi, wide);
                if !self.live(&runs, near) {
                    return;
                }
                let aabb = Aabb::new(Point2::new(x0, y0), Point2::new(x1, y1));
                self.each(&runs, |d, best| {
                    if let Some(t) = aabb.cast_local_ray(&ray(d), *best, true) {
                        *best = best.min(t);
                    }
                });
            }
            Prim::Wall([x1, y1, x2, y2]) => {
                let (lo, hi, wide) = self.extent([[x1, y1], [x2, y2]].into_iter(), near, sd);
                let runs = self.runs(lo, hi, wide);
                if !self.live(&runs, near) {
                    return;
                }
                let seg = Segment::new(Point2::new(x1, y1), Point2::new(x2, y2));
                self.each(&runs, |d, best| {
                    if let Some(t) = seg.cast_local_ray(&ray(d), *best, true) {
                        *best = best.min(t);
                    }
                });
            }
            Prim::Polygon { start, len } => {
                let edges = shapes
                    .edges
                    .get(start as usize..start as usize + len as usize)
                    .unwrap_or(&[]);
                let (lo, hi, wide) = self.extent(edges.iter().map(|e| e.v), near, sd);
                let runs = self.runs(lo, hi, wide);
                if !self.live(&runs, near) {
                    return;
                }
                let tol = self.tol;
                for (i, e) in edges.iter().enumerate() {
                    // Seen from outside, a beam first meets an edge the sensor is in front
                    // of (or on the line of, for a beam along it).
                    if e.side(o) < -tol {
                        continue;
                    }
                    let next = edges[(i + 1) % edges.len()].v;
                    let seg = Segment::new(Point2::new(e.v[0], e.v[1]), Point2::new(next[0], next[1]));
                    self.each(&runs, |d, best| {
                        if let Some(t) = seg.cast_local_ray(&ray(d), *best, true) {
                            *best = best.min(t);
                        }
                    });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
