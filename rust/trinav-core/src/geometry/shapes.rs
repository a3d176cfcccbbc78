//! Exact formulas of the obstacle shapes: signed distance to a point, its gradient, the
//! lowest and highest signed distance over an axis-aligned rectangle (what the index and the
//! rasteriser need), and the signed distance between two convex polygons (the footprint).
//!
//! All shapes are convex sets, so their signed distance is a convex function of the point:
//! over a rectangle its maximum is reached at a corner, which makes [`Shapes::highest`]
//! exact and cheap. Every formula is closed-form (no iteration, no tolerance).
//!
//! These are hand-written rather than parry2d's point projections: parry projects onto a
//! convex polygon with GJK, an iterative method with a tolerance, and its ball, cuboid and
//! segment queries go through isometries; the formulas here are exact and measured faster
//! (`cargo bench -p trinav-core --bench core -- shape`, numbers in `docs/geometry.md`).

/// A 2-D point or vector `[x, y]` (m).
pub(crate) type P2 = [f64; 2];

/// A closed axis-aligned rectangle `[x0, x1] x [y0, y1]` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rect {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
}

impl Rect {
    /// The rectangle grown by `d` on every side.
    pub fn grown(&self, d: f64) -> Rect {
        Rect {
            x0: self.x0 - d,
            x1: self.x1 + d,
            y0: self.y0 - d,
            y1: self.y1 + d,
        }
    }

    /// The four corners, counter-clockwise from the lower left.
    pub fn corners(&self) -> [P2; 4] {
        [
            [self.x0, self.y0],
            [self.x1, self.y0],
            [self.x1, self.y1],
            [self.x0, self.y1],
        ]
    }

    /// Smallest rectangle holding both.
    pub fn union(&self, o: &Rect) -> Rect {
        Rect {
            x0: self.x0.min(o.x0),
            x1: self.x1.max(o.x1),
            y0: self.y0.min(o.y0),
            y1: self.y1.max(o.y1),
        }
    }

    /// Lowest signed distance to this rectangle (as a solid box) over the rectangle `cell`:
    /// the gap between them when they are apart, minus the deepest penetration of `cell`
    /// into it when they meet. Exact.
    #[inline(always)]
    pub fn lowest_over(&self, cell: &Rect) -> f64 {
        let gx = (self.x0 - cell.x1).max(cell.x0 - self.x1);
        let gy = (self.y0 - cell.y1).max(cell.y0 - self.y1);
        if gx > 0.0 || gy > 0.0 {
            let (gx, gy) = (gx.max(0.0), gy.max(0.0));
            return (gx * gx + gy * gy).sqrt();
        }
        // Depth min(x - x0, x1 - x, y - y0, y1 - y) is separable: its maximum over the
        // overlap is the smaller of the per-axis maxima, each reached nearest the midpoint.
        let depth = |lo: f64, hi: f64, a: f64, b: f64| {
            let m = (0.5 * (lo + hi)).clamp(a.max(lo), b.min(hi));
            (m - lo).min(hi - m)
        };
        -depth(self.x0, self.x1, cell.x0, cell.x1).min(depth(self.y0, self.y1, cell.y0, cell.y1))
    }

    /// Signed distance between two rectangles: their gap when apart, minus the smaller
    /// overlap width when they overlap (the penetration depth of two boxes).
    #[inline]
    pub fn signed_gap(&self, o: &Rect) -> f64 {
        let gx = (self.x0 - o.x1).max(o.x0 - self.x1);
        let gy = (self.y0 - o.y1).max(o.y0 - self.y1);
        if gx > 0.0 || gy > 0.0 {
            let (gx, gy) = (gx.max(0.0), gy.max(0.0));
            (gx * gx + gy * gy).sqrt()
        } else {
            gx.max(gy)
        }
    }
}

/// One edge of a convex polygon stored counter-clockwise: from `v` to `v + e`, with unit
/// outward normal `n`, `c = n . v` and `inv_len2 = 1 / |e|^2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Edge {
    pub v: P2,
    pub e: P2,
    pub n: P2,
    pub c: f64,
    pub inv_len2: f64,
}

impl Edge {
    /// The edge from `a` to `b` (distinct points).
    pub fn new(a: P2, b: P2) -> Edge {
        let e = [b[0] - a[0], b[1] - a[1]];
        let len2 = e[0] * e[0] + e[1] * e[1];
        let len = len2.sqrt();
        let n = [e[1] / len, -e[0] / len];
        Edge {
            v: a,
            e,
            n,
            c: n[0] * a[0] + n[1] * a[1],
            inv_len2: 1.0 / len2,
        }
    }

    /// Signed distance of `p` to the edge's line, positive outside.
    #[inline(always)]
    pub fn side(&self, p: P2) -> f64 {
        self.n[0] * p[0] + self.n[1] * p[1] - self.c
    }

    /// Closest point of the edge segment to `p`, as the vector `p - q`.
    #[inline(always)]
    pub fn offset(&self, p: P2) -> P2 {
        let w = [p[0] - self.v[0], p[1] - self.v[1]];
        let t = ((w[0] * self.e[0] + w[1] * self.e[1]) * self.inv_len2).clamp(0.0, 1.0);
        [w[0] - t * self.e[0], w[1] - t * self.e[1]]
    }
}

/// Edges of the convex polygon `v` (at least 3 vertices, counter-clockwise, validated).
pub(crate) fn edges_of(v: &[P2]) -> impl Iterator<Item = Edge> + '_ {
    (0..v.len()).map(move |i| Edge::new(v[i], v[(i + 1) % v.len()]))
}

#[inline(always)]
fn norm(v: P2) -> f64 {
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

/// Signed distance from `p` to the disk `[x, y, r]`.
#[inline(always)]
pub(crate) fn circle_sd(&[x, y, r]: &[f64; 3], p: P2) -> f64 {
    let (dx, dy) = (p[0] - x, p[1] - y);
    (dx * dx + dy * dy).sqrt() - r
}

/// Signed distance from `p` to the box `[xmin, xmax, ymin, ymax]`, branch-free: of the two
/// terms one is 0 on each side of the boundary.
#[inline(always)]
pub(crate) fn box_sd(&[x0, x1, y0, y1]: &[f64; 4], p: P2) -> f64 {
    let dx = (x0 - p[0]).max(p[0] - x1);
    let dy = (y0 - p[1]).max(p[1] - y1);
    let (ox, oy) = (dx.max(0.0), dy.max(0.0));
    (ox * ox + oy * oy).sqrt() + dx.max(dy).min(0.0)
}

/// Distance from `p` to the segment `a b` (a point when `a == b`) and `p - q` for its
/// closest point `q`.
#[inline(always)]
pub(crate) fn segment_offset(a: P2, b: P2, p: P2) -> P2 {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let (wx, wy) = (p[0] - a[0], p[1] - a[1]);
    let l2 = ex * ex + ey * ey;
    let t = if l2 > 0.0 {
        ((wx * ex + wy * ey) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [wx - t * ex, wy - t * ey]
}

/// Signed distance from `p` to the convex polygon with `edges`: the largest edge-line
/// distance inside (negative; for a convex polygon that is minus the distance to the
/// boundary), the distance to the nearest edge outside. Only edges that face `p` can hold
/// the nearest point, so only those are measured.
#[inline(always)]
pub(crate) fn polygon_sd(edges: &[Edge], p: P2) -> f64 {
    let mut hmax = f64::NEG_INFINITY;
    let mut d2 = f64::INFINITY;
    for ed in edges {
        let h = ed.side(p);
        hmax = hmax.max(h);
        if h > 0.0 {
            let o = ed.offset(p);
            d2 = d2.min(o[0] * o[0] + o[1] * o[1]);
        }
    }
    // An empty edge list (never built) measures as infinitely far.
    if hmax > 0.0 || edges.is_empty() {
        d2.sqrt()
    } else {
        hmax
    }
}

/// [`polygon_sd`] and its gradient: outside, the unit vector from the nearest point to `p`;
/// inside or on the boundary, the outward normal of the nearest edge line (the first such
/// edge in counter-clockwise order at a tie).
pub(crate) fn polygon_gradient(edges: &[Edge], p: P2) -> (f64, P2) {
    let mut hmax = f64::NEG_INFINITY;
    let mut inside_n = [0.0, 0.0];
    let mut d2 = f64::INFINITY;
    let mut off = [0.0, 0.0];
    for ed in edges {
        let h = ed.side(p);
        if h > hmax {
            hmax = h;
            inside_n = ed.n;
        }
        if h > 0.0 {
            let o = ed.offset(p);
            let q = o[0] * o[0] + o[1] * o[1];
            if q < d2 {
                d2 = q;
                off = o;
            }
        }
    }
    if hmax > 0.0 {
        let d = d2.sqrt();
        (d, [off[0] / d, off[1] / d])
    } else {
        (hmax, inside_n)
    }
}

/// Distance between the closed rectangle `r` and the segment `a b` (0 when they meet).
pub(crate) fn rect_segment_distance(r: &Rect, a: P2, b: P2) -> f64 {
    // Liang-Barsky: does the segment enter the rectangle?
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let mut meets = true;
    for (p, q) in [
        (-dx, a[0] - r.x0),
        (dx, r.x1 - a[0]),
        (-dy, a[1] - r.y0),
        (dy, r.y1 - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                meets = false;
                break;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                meets = false;
                break;
            }
        }
    }
    if meets {
        return 0.0;
    }
    let mut d2 = point_rect_dist2(a, r).min(point_rect_dist2(b, r));
    for c in r.corners() {
        let o = segment_offset(a, b, c);
        d2 = d2.min(o[0] * o[0] + o[1] * o[1]);
    }
    d2.sqrt()
}

/// Squared distance from `p` to the closed rectangle `r` (0 inside).
#[inline(always)]
pub(crate) fn point_rect_dist2(p: P2, r: &Rect) -> f64 {
    let dx = (r.x0 - p[0]).max(p[0] - r.x1).max(0.0);
    let dy = (r.y0 - p[1]).max(p[1] - r.y1).max(0.0);
    dx * dx + dy * dy
}

/// The kind of an obstacle, in the order obstacles are numbered (circles first).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeKind {
    /// A disk `(x, y, r)`.
    Circle,
    /// A convex polygon.
    Polygon,
    /// An axis-aligned box `(xmin, xmax, ymin, ymax)`.
    Box,
    /// A line segment `(x1, y1, x2, y2)` of zero thickness.
    Wall,
}

impl ShapeKind {
    /// Every kind, in numbering order.
    pub const ALL: [ShapeKind; 4] = [
        ShapeKind::Circle,
        ShapeKind::Polygon,
        ShapeKind::Box,
        ShapeKind::Wall,
    ];
}

/// A set of obstacle kinds: the obstacles a restricted query looks at
/// ([`super::World::nearest_of`]).
///
/// ```
/// use trinav_core::geometry::{Kinds, ShapeKind};
/// let shapes = Kinds::of(&[ShapeKind::Polygon, ShapeKind::Box, ShapeKind::Wall]);
/// assert!(shapes.contains(ShapeKind::Box) && !shapes.contains(ShapeKind::Circle));
/// assert_eq!(Kinds::ALL, Kinds::of(&ShapeKind::ALL));
/// assert!(Kinds::NONE.is_empty());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Kinds(u8);

impl Kinds {
    /// No kind.
    pub const NONE: Kinds = Kinds(0);
    /// Every kind.
    pub const ALL: Kinds = Kinds(0b1111);

    /// The set of `kinds` (repeats are fine).
    pub const fn of(kinds: &[ShapeKind]) -> Kinds {
        let mut bits = 0u8;
        let mut i = 0;
        while i < kinds.len() {
            bits |= 1 << kinds[i] as u8;
            i += 1;
        }
        Kinds(bits)
    }

    /// True when `kind` is in the set.
    #[inline(always)]
    pub const fn contains(self, kind: ShapeKind) -> bool {
        self.0 & (1 << kind as u8) != 0
    }

    /// True for the empty set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
}

/// One obstacle in the form the queries read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Prim {
    Circle([f64; 3]),
    /// `[xmin, xmax, ymin, ymax]`.
    Box([f64; 4]),
    /// `[x1, y1, x2, y2]`.
    Wall([f64; 4]),
    /// Edges `start .. start + len` of [`Shapes::edges`].
    Polygon {
        start: u32,
        len: u32,
    },
}

/// The obstacles of a world: one [`Prim`] per obstacle, numbered circles, polygons, boxes,
/// walls in input order, and the edges of the polygons.
#[derive(Debug, Clone, Default)]
pub(crate) struct Shapes {
    pub prims: Vec<Prim>,
    pub edges: Vec<Edge>,
}

impl Prim {
    /// Its kind.
    #[inline(always)]
    pub fn kind(&self) -> ShapeKind {
        match self {
            Prim::Circle(_) => ShapeKind::Circle,
            Prim::Polygon { .. } => ShapeKind::Polygon,
            Prim::Box(_) => ShapeKind::Box,
            Prim::Wall(_) => ShapeKind::Wall,
        }
    }
}

impl Shapes {
    /// Edges of a polygon; empty only for a prim not of these shapes (never: no panic path,
    /// so that the queries stay free of calls, see `tree.rs`).
    #[inline(always)]
    fn poly(&self, start: u32, len: u32) -> &[Edge] {
        self.edges
            .get(start as usize..start as usize + len as usize)
            .unwrap_or(&[])
    }

    /// Signed distance (m) from `p` to obstacle `prim`: negative inside a circle, box or
    /// polygon; walls are never negative.
    #[inline(always)]
    pub fn sd(&self, prim: &Prim, p: P2) -> f64 {
        match *prim {
            Prim::Circle(c) => circle_sd(&c, p),
            Prim::Box(b) => box_sd(&b, p),
            Prim::Wall([x1, y1, x2, y2]) => norm(segment_offset([x1, y1], [x2, y2], p)),
            Prim::Polygon { start, len } => polygon_sd(self.poly(start, len), p),
        }
    }

    /// [`Shapes::sd`] and its gradient (unit length except where noted). Where the
    /// distance has no gradient: at a circle's centre the zero vector (the centre is the
    /// minimum of the distance, and zero is a subgradient there); on a wall its left normal
    /// (`(-dy, dx) / |d|` for the direction `d` from its first point to its second; zero for
    /// a zero-length wall); on the medial axis of a box or polygon, and on its boundary, the
    /// outward normal of the nearest side (boxes: left, right, bottom, top first; polygons:
    /// the first edge counter-clockwise).
    pub fn gradient(&self, prim: &Prim, p: P2) -> (f64, P2) {
        match *prim {
            Prim::Circle([x, y, r]) => {
                let (dx, dy) = (p[0] - x, p[1] - y);
                let n = (dx * dx + dy * dy).sqrt();
                let g = if n > 0.0 { [dx / n, dy / n] } else { [0.0, 0.0] };
                (n - r, g)
            }
            Prim::Box([x0, x1, y0, y1]) => {
                let sides = [
                    (x0 - p[0], [-1.0, 0.0]),
                    (p[0] - x1, [1.0, 0.0]),
                    (y0 - p[1], [0.0, -1.0]),
                    (p[1] - y1, [0.0, 1.0]),
                ];
                let dx = sides[0].0.max(sides[1].0);
                let dy = sides[2].0.max(sides[3].0);
                if dx > 0.0 || dy > 0.0 {
                    let (ox, oy) = (dx.max(0.0), dy.max(0.0));
                    let d = (ox * ox + oy * oy).sqrt();
                    let sx = if p[0] < x0 { -1.0 } else { 1.0 };
                    let sy = if p[1] < y0 { -1.0 } else { 1.0 };
                    (d, [sx * ox / d, sy * oy / d])
                } else {
                    let mut best = sides[0];
                    for s in &sides[1..] {
                        if s.0 > best.0 {
                            best = *s;
                        }
                    }
                    best
                }
            }
            Prim::Wall([x1, y1, x2, y2]) => {
                let o = segment_offset([x1, y1], [x2, y2], p);
                let d = norm(o);
                if d > 0.0 {
                    (d, [o[0] / d, o[1] / d])
                } else {
                    let (ex, ey) = (x2 - x1, y2 - y1);
                    let l = (ex * ex + ey * ey).sqrt();
                    let g = if l > 0.0 { [-ey / l, ex / l] } else { [0.0, 0.0] };
                    (0.0, g)
                }
            }
            Prim::Polygon { start, len } => polygon_gradient(self.poly(start, len), p),
        }
    }

    /// Bounding box of the obstacle.
    pub fn aabb(&self, prim: &Prim) -> Rect {
        match *prim {
            Prim::Circle([x, y, r]) => Rect {
                x0: x - r,
                x1: x + r,
                y0: y - r,
                y1: y + r,
            },
            Prim::Box([x0, x1, y0, y1]) => Rect { x0, x1, y0, y1 },
            Prim::Wall([x1, y1, x2, y2]) => Rect {
                x0: x1.min(x2),
                x1: x1.max(x2),
                y0: y1.min(y2),
                y1: y1.max(y2),
            },
            Prim::Polygon { start, len } => {
                let e = self.poly(start, len);
                e[1..].iter().fold(
                    Rect {
                        x0: e[0].v[0],
                        x1: e[0].v[0],
                        y0: e[0].v[1],
                        y1: e[0].v[1],
                    },
                    |r, ed| Rect {
                        x0: r.x0.min(ed.v[0]),
                        x1: r.x1.max(ed.v[0]),
                        y0: r.y0.min(ed.v[1]),
                        y1: r.y1.max(ed.v[1]),
                    },
                )
            }
        }
    }

    /// Lowest signed distance to the obstacle over the closed rectangle `cell`, exact (up
    /// to rounding) except for a polygon overlapping the cell, where it is a lower bound
    /// (the largest over the edges of the lowest edge-line distance over the cell).
    pub fn lowest(&self, prim: &Prim, cell: &Rect) -> f64 {
        match *prim {
            Prim::Circle([x, y, r]) => point_rect_dist2([x, y], cell).sqrt() - r,
            Prim::Box([x0, x1, y0, y1]) => Rect { x0, x1, y0, y1 }.lowest_over(cell),
            Prim::Wall([x1, y1, x2, y2]) => rect_segment_distance(cell, [x1, y1], [x2, y2]),
            Prim::Polygon { start, len } => {
                let edges = self.poly(start, len);
                let corners = cell.corners();
                let mut lb = f64::NEG_INFINITY;
                for ed in edges {
                    let m = corners.iter().map(|&c| ed.side(c)).fold(f64::INFINITY, f64::min);
                    lb = lb.max(m);
                }
                let aabb = self.aabb(prim);
                if lb <= 0.0 && aabb.signed_gap(cell) <= 0.0 {
                    // No separating axis among the edge normals and the two box axes: the
                    // two convex sets meet.
                    return lb;
                }
                polygon_rect_distance(edges, cell)
            }
        }
    }

    /// Highest signed distance to the obstacle over `cell`: the largest at its corners,
    /// exact because the signed distance to a convex set is convex.
    #[inline]
    pub fn highest(&self, prim: &Prim, cell: &Rect) -> f64 {
        cell.corners()
            .iter()
            .map(|&c| self.sd(prim, c))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Signed distance between the convex set with `edges` (at least 3, counter-clockwise)
    /// and the obstacle: see [`convex_pair_sd`]; against a disk, the polygon's signed
    /// distance at its centre minus its radius (exact: the disk is the centre grown by it).
    pub fn pair_sd(&self, edges: &[Edge], prim: &Prim) -> f64 {
        match *prim {
            Prim::Circle([x, y, r]) => polygon_sd(edges, [x, y]) - r,
            Prim::Box(b) => convex_pair_sd(edges, &box_edges(&b)),
            Prim::Wall([x1, y1, x2, y2]) => match segment_edges([x1, y1], [x2, y2]) {
                Some(w) => convex_pair_sd(edges, &w),
                None => polygon_sd(edges, [x1, y1]),
            },
            Prim::Polygon { start, len } => convex_pair_sd(edges, self.poly(start, len)),
        }
    }

    /// Vertices of a box, polygon or wall as a convex polygon (counter-clockwise; a wall
    /// gives its two end points), or `None` for a circle.
    pub fn vertices(&self, prim: &Prim, out: &mut Vec<P2>) -> bool {
        out.clear();
        match *prim {
            Prim::Circle(_) => return false,
            Prim::Box([x0, x1, y0, y1]) => out.extend([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]),
            Prim::Wall([x1, y1, x2, y2]) => out.extend([[x1, y1], [x2, y2]]),
            Prim::Polygon { start, len } => out.extend(self.poly(start, len).iter().map(|e| e.v)),
        }
        true
    }
}

/// Distance between a convex polygon (its `edges`) and a closed rectangle they do not meet:
/// the closest pair of points of two disjoint convex polygons has a vertex of one of them.
fn polygon_rect_distance(edges: &[Edge], cell: &Rect) -> f64 {
    let mut d2 = f64::INFINITY;
    for ed in edges {
        d2 = d2.min(point_rect_dist2(ed.v, cell));
        for c in cell.corners() {
            let o = ed.offset(c);
            d2 = d2.min(o[0] * o[0] + o[1] * o[1]);
        }
    }
    d2.sqrt()
}

/// Why a polygon is refused, for the error message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PolygonFault {
    TooFew,
    Degenerate,
    RepeatedVertex(usize),
    NotConvex(usize),
}

/// Checks that `v` is a convex polygon (either orientation, strictly turning one way at
/// every vertex except straight runs, winding once) and returns it counter-clockwise.
pub(crate) fn convex_ccw(v: &[P2]) -> Result<Vec<P2>, PolygonFault> {
    let k = v.len();
    if k < 3 {
        return Err(PolygonFault::TooFew);
    }
    if let Some(j) = (0..k).find(|&j| v[j] == v[(j + 1) % k]) {
        return Err(PolygonFault::RepeatedVertex(j));
    }
    let area2: f64 = (0..k)
        .map(|i| {
            let (a, b) = (v[i], v[(i + 1) % k]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum();
    // A shoelace sum of exactly zero (or NaN) has no orientation.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(area2 != 0.0) {
        return Err(PolygonFault::Degenerate);
    }
    let mut out: Vec<P2> = v.to_vec();
    if area2 < 0.0 {
        out.reverse();
    }
    let mut turning = 0.0;
    let mut strict = 0usize;
    for i in 0..k {
        let (a, b, c) = (out[i], out[(i + 1) % k], out[(i + 2) % k]);
        let e1 = [b[0] - a[0], b[1] - a[1]];
        let e2 = [c[0] - b[0], c[1] - b[1]];
        let cross = e1[0] * e2[1] - e1[1] * e2[0];
        let dot = e1[0] * e2[0] + e1[1] * e2[1];
        // A right turn, or a reversal along a line, breaks convexity at vertex i + 1.
        if cross < 0.0 || (cross == 0.0 && dot <= 0.0) {
            let j = (i + 1) % k;
            let j = if area2 < 0.0 { (k - 1 - j) % k } else { j };
            return Err(PolygonFault::NotConvex(j));
        }
        if cross > 0.0 {
            strict += 1;
        }
        turning += cross.atan2(dot);
    }
    // Left turns that add up to more than one full turn: a star, not a convex polygon.
    if strict < 3 || turning > 3.0 * std::f64::consts::PI {
        return Err(if strict < 3 {
            PolygonFault::Degenerate
        } else {
            PolygonFault::NotConvex(0)
        });
    }
    Ok(out)
}

/// Signed distance between two convex sets given by their edges (a convex polygon
/// counter-clockwise, or a segment as its two opposite edges): the distance between them
/// when apart, minus the penetration depth (the shortest translation that separates them)
/// when they overlap. Both exactly: by the separating axis theorem the depth is the smallest
/// overlap along the outward edge normals of either, the first axis with a gap proves them
/// apart, and the distance of disjoint convex polygons is reached at a vertex of one.
pub(crate) fn convex_pair_sd(a: &[Edge], b: &[Edge]) -> f64 {
    let mut sep = f64::NEG_INFINITY;
    for (s, t) in [(a, b), (b, a)] {
        for e in s {
            // How far the other set lies beyond this edge's line (negative: overlap).
            let lo = t
                .iter()
                .map(|f| e.n[0] * f.v[0] + e.n[1] * f.v[1])
                .fold(f64::INFINITY, f64::min);
            let gap = lo - e.c;
            if gap > 0.0 {
                return vertex_edge_distance(a, b);
            }
            sep = sep.max(gap);
        }
    }
    sep
}

/// Distance between two disjoint convex sets given by their edges: the closest pair of a
/// vertex of one and an edge of the other.
fn vertex_edge_distance(a: &[Edge], b: &[Edge]) -> f64 {
    let mut d2 = f64::INFINITY;
    for (s, t) in [(a, b), (b, a)] {
        for v in s {
            for e in t {
                let o = e.offset(v.v);
                d2 = d2.min(o[0] * o[0] + o[1] * o[1]);
            }
        }
    }
    d2.sqrt()
}

/// The two opposite edges of the segment `p q` (`None` when it has no length).
pub(crate) fn segment_edges(p: P2, q: P2) -> Option<[Edge; 2]> {
    (p != q).then(|| [Edge::new(p, q), Edge::new(q, p)])
}

/// The four edges of the box `[xmin, xmax, ymin, ymax]`, counter-clockwise, computed
/// without rounding (axis normals).
pub(crate) fn box_edges(&[x0, x1, y0, y1]: &[f64; 4]) -> [Edge; 4] {
    let edge = |v: P2, e: P2, n: P2| Edge {
        v,
        e,
        n,
        c: n[0] * v[0] + n[1] * v[1],
        inv_len2: 1.0 / (e[0] * e[0] + e[1] * e[1]),
    };
    let (w, h) = (x1 - x0, y1 - y0);
    [
        edge([x0, y0], [w, 0.0], [0.0, -1.0]),
        edge([x1, y0], [0.0, h], [1.0, 0.0]),
        edge([x1, y1], [-w, 0.0], [0.0, 1.0]),
        edge([x0, y1], [0.0, -h], [-1.0, 0.0]),
    ]
}

/// [`convex_pair_sd`] of two convex polygons given by their vertices (either orientation;
/// `b` may be a segment of two points or a single point).
#[cfg(test)]
pub(crate) fn convex_convex_sd(a: &[P2], b: &[P2]) -> f64 {
    let ea: Vec<Edge> = edges_of(&convex_ccw(a).expect("convex")).collect();
    match b.len() {
        1 => polygon_sd(&ea, b[0]),
        2 => segment_edges(b[0], b[1]).map_or_else(|| polygon_sd(&ea, b[0]), |eb| convex_pair_sd(&ea, &eb)),
        _ => convex_pair_sd(
            &ea,
            &edges_of(&convex_ccw(b).expect("convex")).collect::<Vec<_>>(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Lcg;

    fn square() -> Vec<P2> {
        vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]
    }

    fn shapes_with(poly: &[P2]) -> (Shapes, Prim) {
        let edges: Vec<Edge> = edges_of(poly).collect();
        let len = edges.len() as u32;
        (Shapes { prims: vec![], edges }, Prim::Polygon { start: 0, len })
    }

    /// Signed distance to a polygon from first principles: nearest of all edge segments,
    /// negative when every edge line has the point on its inner side.
    fn brute_polygon(v: &[P2], p: P2) -> f64 {
        let k = v.len();
        let d = (0..k)
            .map(|i| norm(segment_offset(v[i], v[(i + 1) % k], p)))
            .fold(f64::INFINITY, f64::min);
        let inside = (0..k).all(|i| {
            let (a, b) = (v[i], v[(i + 1) % k]);
            (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0.0
        });
        if inside {
            -d
        } else {
            d
        }
    }

    #[test]
    fn polygon_distance_matches_brute_force() {
        let mut rng = Lcg::new(7);
        let hexagon: Vec<P2> = (0..6)
            .map(|i| {
                let a = i as f64 * std::f64::consts::PI / 3.0 + 0.2;
                [1.5 * a.cos() + 0.3, 0.8 * a.sin() - 0.1]
            })
            .collect();
        for poly in [square(), hexagon] {
            let (s, prim) = shapes_with(&poly);
            for _ in 0..5000 {
                let p = [rng.unit() * 6.0 - 2.0, rng.unit() * 6.0 - 2.0];
                let want = brute_polygon(&poly, p);
                assert!((s.sd(&prim, p) - want).abs() < 1e-12, "{p:?}");
                let (d, g) = s.gradient(&prim, p);
                assert_eq!(d, s.sd(&prim, p));
                assert!((norm(g) - 1.0).abs() < 1e-12);
                // The gradient is the slope of the distance (away from kinks).
                let h = 1e-7;
                let fd = (s.sd(&prim, [p[0] + h * g[0], p[1] + h * g[1]])
                    - s.sd(&prim, [p[0] - h * g[0], p[1] - h * g[1]]))
                    / (2.0 * h);
                assert!((fd - 1.0).abs() < 1e-5 || d.abs() < 1e-6, "{p:?} {fd}");
            }
        }
    }

    #[test]
    fn box_formula_matches_the_polygon_formula() {
        let b = Prim::Box([0.0, 2.0, 0.0, 2.0]);
        let (s, poly) = shapes_with(&square());
        let mut rng = Lcg::new(8);
        for _ in 0..5000 {
            let p = [rng.unit() * 6.0 - 2.0, rng.unit() * 6.0 - 2.0];
            assert!((s.sd(&b, p) - s.sd(&poly, p)).abs() < 1e-12);
            let (gb, gp) = (s.gradient(&b, p).1, s.gradient(&poly, p).1);
            assert!(
                (gb[0] - gp[0]).abs() < 1e-9 && (gb[1] - gp[1]).abs() < 1e-9,
                "{p:?}"
            );
        }
    }

    #[test]
    fn lowest_and_highest_bound_the_distance_over_a_cell() {
        let mut rng = Lcg::new(9);
        let tri: Vec<P2> = vec![[0.0, 0.0], [3.0, 0.5], [1.0, 2.5]];
        let (mut s, poly) = shapes_with(&tri);
        s.prims = vec![
            Prim::Circle([1.0, 1.0, 0.7]),
            Prim::Box([-1.0, 0.5, 1.0, 3.0]),
            Prim::Wall([-1.0, -1.0, 2.0, 0.5]),
            poly,
        ];
        for _ in 0..3000 {
            let (x, y) = (rng.unit() * 6.0 - 2.0, rng.unit() * 6.0 - 2.0);
            let (w, h) = (rng.unit() * 1.5, rng.unit() * 1.5);
            let cell = Rect {
                x0: x,
                x1: x + w,
                y0: y,
                y1: y + h,
            };
            for prim in &s.prims {
                let (lo, hi) = (s.lowest(prim, &cell), s.highest(prim, &cell));
                let mut seen_lo = f64::INFINITY;
                let mut seen_hi = f64::NEG_INFINITY;
                for i in 0..=20 {
                    for j in 0..=20 {
                        let p = [x + w * i as f64 / 20.0, y + h * j as f64 / 20.0];
                        let d = s.sd(prim, p);
                        seen_lo = seen_lo.min(d);
                        seen_hi = seen_hi.max(d);
                    }
                }
                assert!(lo <= seen_lo + 1e-12, "{prim:?} {cell:?} {lo} {seen_lo}");
                assert!((hi - seen_hi).abs() < 1e-12, "{prim:?} {cell:?}");
                // Exact for every kind apart from an overlapping polygon (a lower bound):
                // within the sampling error of the 21 x 21 grid.
                if !matches!(prim, Prim::Polygon { .. }) || lo > 0.0 {
                    assert!(seen_lo - lo < 0.08 * (w + h) + 1e-12, "{prim:?} {cell:?}");
                }
            }
        }
    }

    #[test]
    fn convexity_is_checked() {
        assert_eq!(convex_ccw(&square()).unwrap(), square());
        let mut cw = square();
        cw.reverse();
        assert_eq!(convex_ccw(&cw).unwrap(), square());
        assert_eq!(convex_ccw(&square()[..2]), Err(PolygonFault::TooFew));
        assert_eq!(
            convex_ccw(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),
            Err(PolygonFault::Degenerate)
        );
        let dart = [[0.0, 0.0], [2.0, 1.0], [4.0, 0.0], [2.0, 3.0]];
        assert!(matches!(convex_ccw(&dart), Err(PolygonFault::NotConvex(_))));
        let star: Vec<P2> = (0..5)
            .map(|i| {
                let a = i as f64 * 4.0 * std::f64::consts::PI / 5.0;
                [a.cos(), a.sin()]
            })
            .collect();
        assert!(matches!(convex_ccw(&star), Err(PolygonFault::NotConvex(_))));
        let repeated = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(matches!(
            convex_ccw(&repeated),
            Err(PolygonFault::RepeatedVertex(_))
        ));
        // A straight run along an edge is fine.
        assert!(convex_ccw(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0]]).is_ok());
    }

    #[test]
    fn convex_pair_distance_and_penetration() {
        let a = square();
        let shift = |d: P2| -> Vec<P2> { a.iter().map(|v| [v[0] + d[0], v[1] + d[1]]).collect() };
        assert!((convex_convex_sd(&a, &shift([3.0, 0.0])) - 1.0).abs() < 1e-12);
        assert!((convex_convex_sd(&a, &shift([3.0, 3.0])) - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(convex_convex_sd(&a, &shift([2.0, 0.5])), 0.0);
        assert!((convex_convex_sd(&a, &shift([1.5, 0.2])) + 0.5).abs() < 1e-12);
        // A segment through the square: shortest escape is sideways.
        assert!((convex_convex_sd(&a, &[[0.5, -1.0], [0.5, 3.0]]) + 0.5).abs() < 1e-12);
        assert!((convex_convex_sd(&a, &[[3.0, 1.0], [4.0, 1.0]]) - 1.0).abs() < 1e-12);
        assert!((convex_convex_sd(&a, &[[3.0, 1.0]]) - 1.0).abs() < 1e-12);
    }
}
