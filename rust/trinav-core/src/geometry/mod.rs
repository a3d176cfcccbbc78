//! Exact world geometry: circles, convex polygons, axis-aligned boxes and walls (line
//! segments of zero thickness) inside rectangular bounds, which act as walls too.
//!
//! The signed distance of a point is the smallest signed distance to any obstacle or to the
//! bounds: negative inside a circle, box or polygon, or outside the bounds; walls never give
//! a negative value. Every query is exact (the same number a scan over all obstacles gives):
//! the broad phase (`index.rs`: a bounding-volume hierarchy and a grid of candidate lists,
//! bounded in memory, see [`World`]) only decides which obstacles need to be measured; the
//! shape formulas are closed-form (`shapes.rs`). Rasterisation into occupancy grids is in
//! [`raster`].
//!
//! Obstacles are numbered circles first, then polygons, boxes and walls, each in input
//! order; where two are equally near, the smaller number decides (gradients, nearest).
//!
//! Magnitudes: every coordinate, radius and bound must lie within +-[`MAX_COORDINATE`]
//! (1e9 m), so that squares of differences stay far from overflow and the rounding of a
//! distance stays below a micrometre. Query points may be any finite values.
//!
//! ```
//! use nalgebra::Point2;
//! use trinav_core::cancel::Never;
//! use trinav_core::geometry::{Bounds, Obstacles, World};
//!
//! let square = [[2.0, -1.0], [4.0, -1.0], [4.0, 1.0], [2.0, 1.0]];
//! let world = World::build(
//!     Obstacles {
//!         circles: &[[0.0, 0.0, 1.0]],
//!         polygon_vertices: &square,
//!         polygon_sizes: &[4],
//!         walls: &[[-5.0, 3.0, 5.0, 3.0]],
//!         ..Obstacles::default()
//!     },
//!     Bounds::new(-10.0, 10.0, -10.0, 10.0).unwrap(),
//!     &Never,
//! )
//! .unwrap();
//! assert_eq!(world.len(), 3);
//! assert!((world.distance(Point2::new(1.5, 0.0)) - 0.5).abs() < 1e-12); // circle and square
//! assert!((world.distance(Point2::new(3.0, 0.5)) + 0.5).abs() < 1e-12); // inside the square
//! assert!((world.distance(Point2::new(0.0, 2.5)) - 0.5).abs() < 1e-12); // the wall
//! ```

pub(crate) mod index;
pub mod raster;
pub(crate) mod shapes;
mod tree;

pub use index::{max_cells, CELL_CAP, EMBED_LIMIT, ITEM_BUDGET};
pub use shapes::{Kinds, ShapeKind};

use crate::cancel::{Cancel, Never};
use crate::error::{check_finite, Error, Result};
use index::Index;
use nalgebra::{Point2, Vector2};
use shapes::{convex_ccw, edges_of, Edge, PolygonFault, Prim, Rect, Shapes, P2};

/// Largest magnitude (m) accepted for a coordinate, radius or bound.
pub const MAX_COORDINATE: f64 = 1e9;

/// Most obstacles a world holds (they are numbered with `u32`).
pub const MAX_OBSTACLES: usize = (1 << 30) - 1;

/// Upper bound of the number of grid cells of the index, whatever the world:
/// see [`max_cells`].
pub const MAX_INDEX_CELLS: usize = 1 << 20;

/// Fails unless `v` is finite and within +-[`MAX_COORDINATE`].
pub(crate) fn check_coordinate(what: &str, v: f64) -> Result<()> {
    check_finite(what, v)?;
    if v.abs() > MAX_COORDINATE {
        return Err(Error::InvalidInput(format!(
            "{what} must be within +-1e9 m, got {v:e}"
        )));
    }
    Ok(())
}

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
    /// [`Error::InvalidInput`] when a value is not finite, beyond +-[`MAX_COORDINATE`], or
    /// a side is empty.
    pub fn new(xmin: f64, xmax: f64, ymin: f64, ymax: f64) -> Result<Self> {
        for (what, v) in [("xmin", xmin), ("xmax", xmax), ("ymin", ymin), ("ymax", ymax)] {
            check_coordinate(&format!("bounds {what}"), v)?;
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
    #[inline(always)]
    pub fn wall_distance(&self, p: Point2<f64>) -> f64 {
        // Plain comparisons (one minsd each): no operand is NaN for a finite point.
        let least = |a: f64, b: f64| if b < a { b } else { a };
        least(
            least(p.x - self.xmin, self.xmax - p.x),
            least(p.y - self.ymin, self.ymax - p.y),
        )
    }

    /// [`Bounds::wall_distance`] and its gradient, the inward normal of the nearest side
    /// (at a tie the first of left, right, bottom, top).
    pub fn wall_gradient(&self, p: Point2<f64>) -> (f64, Vector2<f64>) {
        let sides = [
            (p.x - self.xmin, Vector2::new(1.0, 0.0)),
            (self.xmax - p.x, Vector2::new(-1.0, 0.0)),
            (p.y - self.ymin, Vector2::new(0.0, 1.0)),
            (self.ymax - p.y, Vector2::new(0.0, -1.0)),
        ];
        let mut best = sides[0];
        for s in &sides[1..] {
            if s.0 < best.0 {
                best = *s;
            }
        }
        best
    }
}

/// The obstacles of a world, borrowed from the caller. Polygons are given as the vertices
/// of all of them one after the other (`polygon_vertices`) and the number of vertices of
/// each (`polygon_sizes`, each at least 3); boxes as `[xmin, xmax, ymin, ymax]`; walls as
/// `[x1, y1, x2, y2]`; circles as `[x, y, r]`. Metres throughout.
#[derive(Debug, Clone, Copy, Default)]
pub struct Obstacles<'a> {
    pub circles: &'a [[f64; 3]],
    pub polygon_vertices: &'a [[f64; 2]],
    pub polygon_sizes: &'a [usize],
    pub boxes: &'a [[f64; 4]],
    pub walls: &'a [[f64; 4]],
}

/// Footprints of up to this many vertices are placed at a pose without allocating.
const POSED_ON_STACK: usize = 16;

/// A convex robot footprint (robot frame, metres), validated and stored counter-clockwise.
///
/// ```
/// use trinav_core::geometry::Footprint;
/// let fp = Footprint::new(&[[0.4, 0.25], [-0.3, 0.25], [-0.3, -0.25], [0.4, -0.25]]).unwrap();
/// assert_eq!(fp.vertices().len(), 4);
/// assert!(Footprint::new(&[[0.0, 0.0], [1.0, 0.0]]).is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Footprint {
    vertices: Vec<P2>,
    /// Its edges in the robot frame, turned and moved to each pose.
    edges: Vec<Edge>,
    /// Largest distance (m) of a vertex from the robot centre.
    reach: f64,
}

impl Footprint {
    /// Checks and stores a convex polygon of at least 3 vertices, in either orientation.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for fewer than 3 vertices, a coordinate that is not finite or
    /// beyond +-[`MAX_COORDINATE`], or a polygon that is not convex or has no area.
    pub fn new(vertices: &[[f64; 2]]) -> Result<Self> {
        for (j, v) in vertices.iter().enumerate() {
            check_coordinate(&format!("footprint vertex {j} x"), v[0])?;
            check_coordinate(&format!("footprint vertex {j} y"), v[1])?;
        }
        let vertices = convex_ccw(vertices).map_err(|f| polygon_error("footprint", vertices.len(), f))?;
        let edges = edges_of(&vertices).collect();
        let reach = vertices.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max);
        Ok(Self {
            vertices,
            edges,
            reach,
        })
    }

    /// The vertices (m, robot frame), counter-clockwise.
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.vertices
    }

    /// Circumscribed radius (m) about the robot centre (the frame's origin): the largest
    /// distance of a vertex from it, so every point of the footprint lies within it. A
    /// point at distance `rho` moves at most `|d| + rho |dtheta|` when the pose moves by a
    /// translation `d` and a turn `dtheta` along a straight line in `(x, y, theta)`.
    ///
    /// ```
    /// use trinav_core::geometry::Footprint;
    /// let fp = Footprint::new(&[[0.6, 0.22], [-0.2, 0.22], [-0.2, -0.22], [0.6, -0.22]]).unwrap();
    /// assert_eq!(fp.circumradius(), 0.6f64.hypot(0.22));
    /// ```
    pub fn circumradius(&self) -> f64 {
        self.reach
    }

    /// Smallest signed distance (m) between the footprint placed at `pose` `[x, y, theta]`
    /// and the `circles` `(x, y, r)` (m), capped at `cap`: for each circle its distance from
    /// the outline minus `r` (negative when they overlap, by the penetration depth). Circles
    /// whose centre is farther from the pose than `cap + r + circumradius` are not measured.
    /// NaN for a non-finite pose.
    ///
    /// ```
    /// use trinav_core::geometry::Footprint;
    /// let fp = Footprint::new(&[[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]]).unwrap();
    /// let d = fp.circles_distance_capped([0.0, 0.0, 0.0], [[2.0, 0.0, 0.5], [0.0, 9.0, 0.1]], 5.0);
    /// assert!((d - 1.0).abs() < 1e-12);
    /// assert_eq!(fp.circles_distance_capped([0.0, 0.0, 0.0], [[9.0, 0.0, 0.5]], 1.0), 1.0);
    /// ```
    pub fn circles_distance_capped<I>(&self, pose: [f64; 3], circles: I, cap: f64) -> f64
    where
        I: IntoIterator<Item = [f64; 3]>,
    {
        if !pose.iter().all(|v| v.is_finite()) {
            return f64::NAN;
        }
        let mut stack = [Edge::new([0.0, 0.0], [1.0, 0.0]); POSED_ON_STACK];
        let mut heap = Vec::new();
        let edges = self.buffer(&mut stack, &mut heap);
        let mut posed = false;
        let mut best = cap;
        // Every point of the outline lies within `reach` of the centre, so a circle's
        // distance is at least the centre's minus `reach`; the slack covers rounding.
        let slack = 1e-12 * (pose[0].abs() + pose[1].abs() + self.reach + 1.0);
        for [cx, cy, r] in circles {
            let low = (cx - pose[0]).hypot(cy - pose[1]) - r - self.reach;
            if low >= best + slack {
                continue;
            }
            if !posed {
                self.pose_into(pose, edges);
                posed = true;
            }
            best = best.min(shapes::polygon_sd(edges, [cx, cy]) - r);
        }
        best
    }

    /// Room for the posed edges: in `stack` when they fit, else in `heap`.
    fn buffer<'s>(&self, stack: &'s mut [Edge; POSED_ON_STACK], heap: &'s mut Vec<Edge>) -> &'s mut [Edge] {
        match self.edges.len() {
            k if k <= POSED_ON_STACK => &mut stack[..k],
            k => {
                heap.resize(k, stack[0]);
                &mut heap[..]
            }
        }
    }

    /// Writes the edges moved to `pose` into `out` (of the edges' length).
    fn pose_into(&self, pose: [f64; 3], out: &mut [Edge]) {
        let (s, c) = pose[2].sin_cos();
        let turn = |v: P2| [c * v[0] - s * v[1], s * v[0] + c * v[1]];
        for (o, e) in out.iter_mut().zip(&self.edges) {
            let [x, y] = turn(e.v);
            let (v, n) = ([x + pose[0], y + pose[1]], turn(e.n));
            *o = Edge {
                v,
                e: turn(e.e),
                n,
                c: n[0] * v[0] + n[1] * v[1],
                inv_len2: e.inv_len2,
            };
        }
    }
}

fn polygon_error(what: &str, k: usize, f: PolygonFault) -> Error {
    Error::InvalidInput(match f {
        PolygonFault::TooFew => format!("{what} has {k} vertices, needs at least 3"),
        PolygonFault::Degenerate => {
            format!("{what} is degenerate: its vertices enclose no area (all on one line)")
        }
        PolygonFault::RepeatedVertex(j) => {
            format!("{what} is degenerate: vertex {j} repeats the next vertex")
        }
        PolygonFault::NotConvex(j) => format!("{what} is not convex (at vertex {j})"),
    })
}

/// Index statistics, for the benchmarks and docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndexStats {
    /// Grid columns and rows (0 without a grid).
    pub cols: usize,
    pub rows: usize,
    /// Cell edge (m).
    pub cell: f64,
    /// Candidate entries over all cells.
    pub entries: usize,
    /// Cells answered by the BVH.
    pub overflowing: usize,
    /// Distinct obstacles (exact duplicates count once).
    pub distinct: usize,
    /// Bytes held by the index (grid, entries, BVH).
    pub bytes: usize,
}

/// A static world of obstacles inside bounds. See the module documentation.
///
/// Memory is bounded whatever the obstacles (duplicates, huge or tiny shapes, clusters):
/// each obstacle takes about 80 bytes (its shape and its share of the bounding-volume
/// hierarchy; each polygon edge 56 more), and the grid of candidate lists at most 32.5 MB
/// up to 32768 distinct obstacles and at most 112 bytes per obstacle beyond (117 MB at most);
/// see [`max_cells`], [`ITEM_BUDGET`], [`CELL_CAP`] and [`EMBED_LIMIT`]. A cell whose list
/// would not fit is answered, as exactly, by the hierarchy. Building costs about one nearest
/// query per grid cell: about 0.6 s for 180,000 circles.
#[derive(Debug, Clone)]
pub struct World {
    bounds: Bounds,
    shapes: Shapes,
    /// Obstacles of each kind: circles, polygons, boxes, walls.
    counts: [usize; 4],
    index: Index,
}

impl World {
    /// Builds a world of circles `[x, y, r]` (metres).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a non-finite or too large coordinate, or a negative or
    /// too large radius.
    pub fn new(circles: &[[f64; 3]], bounds: Bounds) -> Result<Self> {
        Self::build(
            Obstacles {
                circles,
                ..Obstacles::default()
            },
            bounds,
            &Never,
        )
    }

    /// Builds a world of any obstacles. Validation runs before anything is allocated for
    /// the index; the build checks `cancel` as it goes. About 2 us per obstacle for large
    /// worlds (`docs/geometry.md`).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the obstacle and value: a coordinate that is not finite
    /// or beyond +-[`MAX_COORDINATE`], a negative radius, a box with `xmin >= xmax` or
    /// `ymin >= ymax`, a polygon with fewer than 3 vertices or that is not convex or has no
    /// area, `polygon_sizes` that do not add up to the vertices given, more than
    /// [`MAX_OBSTACLES`] obstacles. [`Error::Interrupted`] when `cancel` stops the build.
    pub fn build(obstacles: Obstacles<'_>, bounds: Bounds, cancel: &dyn Cancel) -> Result<Self> {
        let Obstacles {
            circles,
            polygon_vertices,
            polygon_sizes,
            boxes,
            walls,
        } = obstacles;
        let total = circles.len() + polygon_sizes.len() + boxes.len() + walls.len();
        if total > MAX_OBSTACLES {
            return Err(Error::InvalidInput(format!(
                "a world holds at most {MAX_OBSTACLES} obstacles, got {total}"
            )));
        }
        let nverts: usize = polygon_sizes
            .iter()
            .try_fold(0usize, |a, &k| a.checked_add(k))
            .unwrap_or(usize::MAX);
        if nverts != polygon_vertices.len() {
            return Err(Error::InvalidInput(format!(
                "polygon_sizes add up to {nverts} vertices, but {} polygon vertices are given",
                polygon_vertices.len()
            )));
        }
        if nverts > u32::MAX as usize {
            return Err(Error::InvalidInput(format!(
                "polygons have {nverts} vertices in all, more than {}",
                u32::MAX
            )));
        }
        let b = bounds;
        let mut magnitude = [b.xmin, b.xmax, b.ymin, b.ymax]
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let mut shapes = Shapes {
            prims: Vec::with_capacity(total),
            edges: Vec::with_capacity(nverts),
        };
        for (i, &[x, y, r]) in circles.iter().enumerate() {
            check_coordinate(&format!("circle {i} x"), x)?;
            check_coordinate(&format!("circle {i} y"), y)?;
            check_coordinate(&format!("circle {i} radius"), r)?;
            if r < 0.0 {
                return Err(Error::InvalidInput(format!(
                    "circle {i} radius must be >= 0, got {r}"
                )));
            }
            magnitude = magnitude.max(x.abs() + r).max(y.abs() + r);
            shapes.prims.push(Prim::Circle([x, y, r]));
        }
        let mut first = 0usize;
        for (i, &k) in polygon_sizes.iter().enumerate() {
            let v = &polygon_vertices[first..first + k];
            first += k;
            for (j, p) in v.iter().enumerate() {
                check_coordinate(&format!("polygon {i} vertex {j} x"), p[0])?;
                check_coordinate(&format!("polygon {i} vertex {j} y"), p[1])?;
                magnitude = magnitude.max(p[0].abs()).max(p[1].abs());
            }
            let ccw = convex_ccw(v).map_err(|f| polygon_error(&format!("polygon {i}"), k, f))?;
            let start = shapes.edges.len() as u32;
            shapes.edges.extend(edges_of(&ccw));
            shapes.prims.push(Prim::Polygon { start, len: k as u32 });
        }
        for (i, &[x0, x1, y0, y1]) in boxes.iter().enumerate() {
            for (what, v) in [("xmin", x0), ("xmax", x1), ("ymin", y0), ("ymax", y1)] {
                check_coordinate(&format!("box {i} {what}"), v)?;
                magnitude = magnitude.max(v.abs());
            }
            if x0 >= x1 || y0 >= y1 {
                return Err(Error::InvalidInput(format!(
                    "box {i} must satisfy xmin < xmax and ymin < ymax, got ({x0}, {x1}, {y0}, {y1})"
                )));
            }
            shapes.prims.push(Prim::Box([x0, x1, y0, y1]));
        }
        for (i, w) in walls.iter().enumerate() {
            for (what, v) in ["x1", "y1", "x2", "y2"].iter().zip(w) {
                check_coordinate(&format!("wall {i} {what}"), *v)?;
                magnitude = magnitude.max(v.abs());
            }
            shapes.prims.push(Prim::Wall(*w));
        }
        let index = Index::build(&shapes, [b.xmin, b.xmax, b.ymin, b.ymax], magnitude, cancel)?;
        Ok(Self {
            bounds,
            shapes,
            counts: [circles.len(), polygon_sizes.len(), boxes.len(), walls.len()],
            index,
        })
    }

    /// The broad phase and the shapes, for queries that live elsewhere (the lidar).
    pub(crate) fn parts(&self) -> (&Index, &Shapes) {
        (&self.index, &self.shapes)
    }

    /// The map bounds.
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// Number of obstacles (circles, polygons, boxes and walls; the bounds not counted).
    pub fn len(&self) -> usize {
        self.shapes.prims.len()
    }

    /// True when the world has no obstacle (only its bounds).
    pub fn is_empty(&self) -> bool {
        self.shapes.prims.is_empty()
    }

    /// Numbers of circles, polygons, boxes and walls.
    pub fn counts(&self) -> [usize; 4] {
        self.counts
    }

    /// Kind of obstacle `id` and its position among the obstacles of that kind, or `None`
    /// when `id >= self.len()`.
    pub fn kind(&self, id: usize) -> Option<(ShapeKind, usize)> {
        let mut rest = id;
        for (kind, &n) in ShapeKind::ALL.iter().zip(&self.counts) {
            if rest < n {
                return Some((*kind, rest));
            }
            rest -= n;
        }
        None
    }

    fn of_kind(&self, kind: usize) -> &[Prim] {
        let start: usize = self.counts[..kind].iter().sum();
        &self.shapes.prims[start..start + self.counts[kind]]
    }

    /// Circle `i` as `[x, y, r]`.
    ///
    /// # Panics
    /// When `i` is not below the number of circles.
    pub fn circle(&self, i: usize) -> [f64; 3] {
        match self.of_kind(0)[i] {
            Prim::Circle(c) => c,
            _ => unreachable!("circles come first"),
        }
    }

    /// The circles as `[x, y, r]`.
    pub fn circles(&self) -> impl ExactSizeIterator<Item = [f64; 3]> + '_ {
        self.of_kind(0).iter().map(|p| match p {
            Prim::Circle(c) => *c,
            _ => unreachable!("circles come first"),
        })
    }

    /// The boxes as `[xmin, xmax, ymin, ymax]`.
    pub fn boxes(&self) -> impl ExactSizeIterator<Item = [f64; 4]> + '_ {
        self.of_kind(2).iter().map(|p| match p {
            Prim::Box(b) => *b,
            _ => unreachable!("boxes follow the polygons"),
        })
    }

    /// The walls as `[x1, y1, x2, y2]`.
    pub fn walls(&self) -> impl ExactSizeIterator<Item = [f64; 4]> + '_ {
        self.of_kind(3).iter().map(|p| match p {
            Prim::Wall(w) => *w,
            _ => unreachable!("walls come last"),
        })
    }

    /// Vertices of polygon `i`, counter-clockwise (the input order, reversed if it was
    /// clockwise).
    ///
    /// # Panics
    /// When `i` is not below the number of polygons.
    pub fn polygon(&self, i: usize) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        self.shapes.vertices(&self.of_kind(1)[i], &mut out);
        out
    }

    /// Statistics of the broad phase.
    pub fn index_stats(&self) -> IndexStats {
        let (cols, rows, cell, entries, overflowing) = self.index.stats();
        IndexStats {
            cols,
            rows,
            cell,
            entries,
            overflowing,
            distinct: self.index.entries().len(),
            bytes: self.index.memory(),
        }
    }

    /// Signed clearance (m) of point `p`: the distance to the nearest obstacle or wall,
    /// negative when `p` is inside a circle, box or polygon or outside the bounds. NaN for a
    /// non-finite `p`.
    pub fn distance(&self, p: Point2<f64>) -> f64 {
        self.distance_capped(p, f64::INFINITY)
    }

    /// `min(self.distance(p), cap)`, exactly, and faster for a small `cap` (m): the scan of
    /// the candidates stops as soon as none can come closer than the best so far.
    #[inline(always)]
    pub fn distance_capped(&self, p: Point2<f64>, cap: f64) -> f64 {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return f64::NAN;
        }
        let w = self.bounds.wall_distance(p);
        let best = if cap < w { cap } else { w };
        self.index.distance_below(&self.shapes, [p.x, p.y], best)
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

    /// The nearest obstacle to `p`: `(signed distance, gradient, obstacle)`, where
    /// `obstacle` is `None` when the bounds are nearest (they lose ties). The gradient is
    /// that of the nearest obstacle's signed distance (see [`World::distance_gradient`]).
    pub fn nearest(&self, p: Point2<f64>) -> (f64, Vector2<f64>, Option<usize>) {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return (f64::NAN, Vector2::new(f64::NAN, f64::NAN), None);
        }
        let (w, g) = self.bounds.wall_gradient(p);
        let (d, g, id) = self
            .index
            .nearest(&self.shapes, [p.x, p.y], (w, [g.x, g.y], u32::MAX));
        (
            d,
            Vector2::new(g[0], g[1]),
            (id != u32::MAX).then_some(id as usize),
        )
    }

    /// Signed distance (m) and its gradient at `p`: the gradient of the nearest obstacle's
    /// (or the bounds') signed distance, a unit vector. Where that has no gradient it is
    /// defined as: at a circle's centre, zero; on a wall, the wall's left normal; inside a
    /// box or polygon on its medial axis, or on its boundary, the outward normal of the
    /// nearest side (the first one: boxes left, right, bottom, top; polygons
    /// counter-clockwise from the first vertex); for the bounds the inward normal of the
    /// nearest side (left, right, bottom, top). Between equally near obstacles the one with
    /// the smaller number (circles, polygons, boxes, walls, then the bounds).
    pub fn distance_gradient(&self, p: Point2<f64>) -> (f64, Vector2<f64>) {
        let (d, g, _) = self.nearest(p);
        (d, g)
    }

    /// The nearest obstacle of one of `kinds` to `p`, the bounds and the other kinds left
    /// out, when its signed distance is at most `cap` (m): `(signed distance, gradient,
    /// Some(obstacle))`; otherwise `(cap, zero, None)`. So the distance is exactly
    /// `min(cap, signed distance to the nearest obstacle of those kinds)` (`cap` when there
    /// is none, `f64::INFINITY` for no cap), and where it is below `cap` the gradient is
    /// that of [`World::distance_gradient`] among those obstacles (same rules at kinks,
    /// ties to the smaller number). NaN distance and gradient for a non-finite `p` or a NaN
    /// `cap`.
    ///
    /// First the unrestricted query ([`World::nearest`], the grid's fast path): when the
    /// nearest obstacle is of one of `kinds` it is the answer (no obstacle of those kinds is
    /// nearer, none as near has a smaller number), and when it is farther than `cap` so is
    /// every obstacle of those kinds. Otherwise (another kind or the bounds hide them) a
    /// branch and bound over the bounding-volume hierarchy that visits only the nodes
    /// within `cap` of `p`.
    ///
    /// ```
    /// use nalgebra::Point2;
    /// use trinav_core::cancel::Never;
    /// use trinav_core::geometry::{Bounds, Kinds, Obstacles, ShapeKind, World};
    ///
    /// let world = World::build(
    ///     Obstacles {
    ///         circles: &[[0.0, 0.0, 1.0]],
    ///         boxes: &[[3.0, 4.0, -1.0, 1.0]],
    ///         ..Obstacles::default()
    ///     },
    ///     Bounds::new(-2.0, 10.0, -10.0, 10.0).unwrap(),
    ///     &Never,
    /// )
    /// .unwrap();
    /// let boxes = Kinds::of(&[ShapeKind::Box]);
    /// // The circle (0.5 m) and the bounds (1.5 m) are left out: the box, 1.5 m away.
    /// let (d, g, id) = world.nearest_of(Point2::new(1.5, 0.0), boxes, f64::INFINITY);
    /// assert_eq!((d, [g.x, g.y], id), (1.5, [-1.0, 0.0], Some(1)));
    /// // Nothing of those kinds within 1 m: the cap and no gradient.
    /// let (d, g, id) = world.nearest_of(Point2::new(1.5, 0.0), boxes, 1.0);
    /// assert_eq!((d, [g.x, g.y], id), (1.0, [0.0, 0.0], None));
    /// ```
    pub fn nearest_of(&self, p: Point2<f64>, kinds: Kinds, cap: f64) -> (f64, Vector2<f64>, Option<usize>) {
        if !(p.x.is_finite() && p.y.is_finite()) || cap.is_nan() {
            return (f64::NAN, Vector2::new(f64::NAN, f64::NAN), None);
        }
        let none = (cap, Vector2::new(0.0, 0.0), None);
        if !ShapeKind::ALL
            .iter()
            .zip(&self.counts)
            .any(|(&k, &n)| n > 0 && kinds.contains(k))
        {
            return none;
        }
        let (d, g, id) = self.nearest(p);
        if d > cap {
            return none;
        }
        if let Some(i) = id {
            if self.kind(i).is_some_and(|(k, _)| kinds.contains(k)) {
                return (d, g, id);
            }
        }
        let (d, g, id) =
            self.index
                .nearest_where(&self.shapes, [p.x, p.y], (cap, [0.0, 0.0], u32::MAX), |prim| {
                    kinds.contains(prim.kind())
                });
        if id == u32::MAX {
            return none;
        }
        (d, Vector2::new(g[0], g[1]), Some(id as usize))
    }

    /// Unit vector of steepest clearance increase at `p`, pointing away from the nearest
    /// obstacle (any shape, or the bounds): the normalised [`World::distance_gradient`];
    /// `None` where it is zero (on a circle's centre) or for a non-finite `p`.
    pub fn escape_direction(&self, p: Point2<f64>) -> Option<Vector2<f64>> {
        let g = self.distance_gradient(p).1;
        let n = g.norm();
        (n > 0.0).then(|| g / n)
    }

    /// Signed distance (m) between the robot `footprint` placed at `pose` `[x, y, theta]`
    /// and the world: the smallest over all obstacles of their distance (when apart) or
    /// minus their penetration depth (the shortest translation that separates them, when
    /// they overlap), and of the footprint's clearance inside the bounds (the smallest
    /// signed bounds distance of its vertices, negative by how far the worst vertex is
    /// out). Exactly 0 at touching, continuous in the pose. NaN for a non-finite pose.
    ///
    /// ```
    /// use trinav_core::geometry::{Bounds, Footprint, World};
    /// let world = World::new(&[[3.0, 0.0, 1.0]], Bounds::new(-10.0, 10.0, -10.0, 10.0).unwrap()).unwrap();
    /// let fp = Footprint::new(&[[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]]).unwrap();
    /// assert!((world.footprint_distance(&fp, [0.0, 0.0, 0.0]) - 1.5).abs() < 1e-12);
    /// assert!((world.footprint_distance(&fp, [1.8, 0.0, 0.0]) + 0.3).abs() < 1e-12);
    /// ```
    pub fn footprint_distance(&self, footprint: &Footprint, pose: [f64; 3]) -> f64 {
        self.footprint_below(footprint, pose, f64::INFINITY)
    }

    /// `min(self.footprint_distance(footprint, pose), cap)`, bit for bit, and faster for a
    /// small `cap` (m): obstacles that cannot come closer than `cap` are not measured, and
    /// when the centre's own clearance shows the whole footprint (within
    /// [`Footprint::circumradius`] of it) to be farther than `cap` by more than a rounding
    /// slack (`1e-12` of the magnitudes of the world and the pose), the answer is `cap`
    /// without a footprint query. What the DWA measures. NaN for a non-finite pose.
    ///
    /// ```
    /// use trinav_core::geometry::{Bounds, Footprint, World};
    /// let world = World::new(&[[3.0, 0.0, 1.0]], Bounds::new(-10.0, 10.0, -10.0, 10.0).unwrap()).unwrap();
    /// let fp = Footprint::new(&[[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]]).unwrap();
    /// assert_eq!(world.footprint_distance_capped(&fp, [0.0, 0.0, 0.0], 0.4), 0.4);
    /// let near = [1.8, 0.0, 0.3];
    /// assert_eq!(world.footprint_distance_capped(&fp, near, 0.4), world.footprint_distance(&fp, near));
    /// ```
    #[inline]
    pub fn footprint_distance_capped(&self, footprint: &Footprint, pose: [f64; 3], cap: f64) -> f64 {
        if !pose.iter().all(|v| v.is_finite()) {
            return f64::NAN;
        }
        // Every point of the footprint lies within `reach` of the centre, so its distance to
        // anything is at least the centre's minus `reach`; the slack covers the rounding of
        // both computations, so the shortcut never answers `cap` where the full query
        // would answer less.
        let reach = footprint.reach;
        let slack = self.index.tol() + 1e-12 * (pose[0].abs() + pose[1].abs() + reach);
        let far = cap + slack + reach;
        if self.distance_capped(Point2::new(pose[0], pose[1]), far) >= far {
            return cap;
        }
        self.footprint_below(footprint, pose, cap)
    }

    /// `min(footprint_distance, best)`: the search starts from `best`.
    fn footprint_below(&self, footprint: &Footprint, pose: [f64; 3], best: f64) -> f64 {
        if !pose.iter().all(|v| v.is_finite()) {
            return f64::NAN;
        }
        let mut stack = [Edge::new([0.0, 0.0], [1.0, 0.0]); POSED_ON_STACK];
        let mut heap = Vec::new();
        let edges = footprint.buffer(&mut stack, &mut heap);
        footprint.pose_into(pose, edges);
        let edges = &*edges;
        let mut bounds = f64::INFINITY;
        let mut aabb = Rect {
            x0: f64::INFINITY,
            x1: f64::NEG_INFINITY,
            y0: f64::INFINITY,
            y1: f64::NEG_INFINITY,
        };
        for e in edges.iter() {
            let v = e.v;
            bounds = bounds.min(self.bounds.wall_distance(Point2::new(v[0], v[1])));
            aabb = aabb.union(&Rect {
                x0: v[0],
                x1: v[0],
                y0: v[1],
                y1: v[1],
            });
        }
        self.index.min_cost(
            bounds.min(best),
            |r| aabb.signed_gap(r),
            |prim| self.shapes.pair_sd(edges, prim),
        )
    }

    /// Signed distance of obstacle `id` to `p`, by the same formula the queries use (for
    /// tests and brute-force checks).
    ///
    /// # Panics
    /// When `id >= self.len()`.
    pub fn obstacle_distance(&self, id: usize, p: Point2<f64>) -> f64 {
        self.shapes.sd(&self.shapes.prims[id], [p.x, p.y])
    }
}

#[cfg(test)]
mod tests;
