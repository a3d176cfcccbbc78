//! Rasterisation of a [`World`] into occupancy cells, and the reverse: a grid map's occupied
//! cells as a few axis-aligned boxes.
//!
//! The rule is conservative and exact for every shape: a cell is occupied when **some point
//! of its closed square** has a signed distance below `inflation` to an obstacle (strictly
//! closer than `inflation`, or inside it), or below `inflation` to the bounds (so a cell that
//! reaches past them is occupied). With `inflation = 0` a cell is occupied when its square
//! overlaps the interior of a circle, box or polygon, or reaches past the bounds; walls, of
//! zero thickness, occupy no cell then. Every point of a free cell therefore keeps at least
//! `inflation` of clearance.
//!
//! Cell edges are computed as `origin + i * resolution` for every `i`, so that neighbouring
//! cells share their edge bit for bit and a box built by [`occupancy_boxes`] from cells of
//! the same grid rasterises back to exactly those cells.

use super::shapes::{point_rect_dist2, rect_segment_distance, Edge, Prim, Rect};
use super::{Bounds, Obstacles, World};
use crate::cancel::{Cancel, Every, Never};
use crate::error::{check_finite, check_positive, Error, Result};
use crate::limits::MAX_CELLS;

/// An occupancy raster: `occupied[row * cols + col]`, the outer corner of cell (0, 0) at
/// `origin` (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    pub rows: usize,
    pub cols: usize,
    pub origin: [f64; 2],
    pub occupied: Vec<bool>,
}

/// Number of cells of `resolution` from `lo` needed to cover up to `hi`: the smallest `n`
/// with `lo + n * resolution >= hi` as computed in floating point (so no cell starts at or
/// beyond `hi`, as a plain `ceil((hi - lo) / resolution)` can give).
pub(crate) fn cells_along(lo: f64, hi: f64, resolution: f64) -> f64 {
    let mut n = ((hi - lo) / resolution).ceil().max(1.0);
    if n > MAX_CELLS as f64 || !n.is_finite() {
        return n;
    }
    while n > 1.0 && lo + (n - 1.0) * resolution >= hi {
        n -= 1.0;
    }
    while lo + n * resolution < hi {
        n += 1.0;
    }
    n
}

/// Columns (or rows) `first ..= last` whose cells can meet the interval `[lo, hi]`, widened
/// by one cell against rounding; `None` when none of `0 .. n` can.
fn span(lo: f64, hi: f64, origin: f64, resolution: f64, n: usize) -> Option<(usize, usize)> {
    let a = ((lo - origin) / resolution).floor() - 1.0;
    let z = ((hi - origin) / resolution).floor() + 1.0;
    // Negated so that NaN gives None.
    if !(z >= 0.0 && a < n as f64) {
        return None;
    }
    Some((a.max(0.0) as usize, (z.min((n - 1) as f64)) as usize))
}

/// The x-extent of the part of the convex polygon `verts` (or segment) within the closed
/// strip `y0 <= y <= y1`, or `None` when it does not reach the strip.
fn strip_extent(verts: &[[f64; 2]], y0: f64, y1: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let k = verts.len();
    let edges = if k == 2 { 1 } else { k };
    for i in 0..edges {
        let (a, b) = (verts[i], verts[(i + 1) % k]);
        let (ya, yb) = (a[1].min(b[1]), a[1].max(b[1]));
        if yb < y0 || ya > y1 {
            continue;
        }
        let mut put = |x: f64| {
            lo = lo.min(x);
            hi = hi.max(x);
        };
        let dy = b[1] - a[1];
        if dy == 0.0 {
            put(a[0]);
            put(b[0]);
            continue;
        }
        // The sub-segment with y in [y0, y1].
        for y in [y0.clamp(ya, yb), y1.clamp(ya, yb)] {
            let t = ((y - a[1]) / dy).clamp(0.0, 1.0);
            put(a[0] + t * (b[0] - a[0]));
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// Whether a cell `r` counts as occupied by the convex polygon with `edges` (bounding box
/// `aabb`) under `inflation`.
fn polygon_hits(edges: &[Edge], aabb: &Rect, r: &Rect, inflation: f64) -> bool {
    let corners = r.corners();
    // Largest over the edges of the lowest edge-line distance of the square.
    let mut sep = f64::NEG_INFINITY;
    for ed in edges {
        let m = corners
            .iter()
            .map(|c| ed.n[0] * c[0] + ed.n[1] * c[1] - ed.c)
            .fold(f64::INFINITY, f64::min);
        sep = sep.max(m);
    }
    let gap = (aabb.x0 - r.x1)
        .max(r.x0 - aabb.x1)
        .max(aabb.y0 - r.y1)
        .max(r.y0 - aabb.y1);
    let sep = sep.max(gap);
    if inflation == 0.0 {
        // Interiors overlap iff no axis separates or merely touches (separating axes).
        return sep < 0.0;
    }
    if sep <= 0.0 {
        return true; // the closed sets meet: distance 0 < inflation
    }
    let mut d2 = f64::INFINITY;
    for ed in edges {
        d2 = d2.min(point_rect_dist2(ed.v, r));
        for c in corners {
            let w = [c[0] - ed.v[0], c[1] - ed.v[1]];
            let t = ((w[0] * ed.e[0] + w[1] * ed.e[1]) * ed.inv_len2).clamp(0.0, 1.0);
            let o = [w[0] - t * ed.e[0], w[1] - t * ed.e[1]];
            d2 = d2.min(o[0] * o[0] + o[1] * o[1]);
        }
    }
    d2 < inflation * inflation
}

/// Rasterises `world` at `resolution` (m) with every obstacle inflated by `inflation` (m).
/// The raster starts at the bounds' lower corner and covers them with whole cells (the
/// fewest whose edges, computed in floating point, reach past `xmax` and `ymax`).
///
/// # Errors
/// [`Error::InvalidInput`] for a non-positive or non-finite resolution, a negative or
/// non-finite inflation, or a raster of more than [`MAX_CELLS`] cells (refused before
/// anything is allocated); [`Error::Interrupted`] when `cancel` stops it.
///
/// ```
/// use trinav_core::cancel::Never;
/// use trinav_core::geometry::{raster::rasterize, Bounds, World};
/// let world = World::new(&[[1.5, 1.5, 0.4]], Bounds::new(0.0, 3.0, 0.0, 3.0).unwrap()).unwrap();
/// let r = rasterize(&world, 1.0, 0.0, &Never).unwrap();
/// assert_eq!((r.rows, r.cols), (3, 3));
/// assert_eq!(r.occupied.iter().filter(|&&o| o).count(), 1); // the middle cell
/// ```
pub fn rasterize(world: &World, resolution: f64, inflation: f64, cancel: &dyn Cancel) -> Result<Raster> {
    check_positive("resolution", resolution)?;
    check_finite("inflation", inflation)?;
    if inflation < 0.0 {
        return Err(Error::InvalidInput(format!(
            "inflation must be >= 0, got {inflation}"
        )));
    }
    let b = world.bounds();
    let cols_f = cells_along(b.xmin, b.xmax, resolution);
    let rows_f = cells_along(b.ymin, b.ymax, resolution);
    // Negated so that a NaN size is refused too.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(cols_f * rows_f <= MAX_CELLS as f64) {
        return Err(Error::InvalidInput(format!(
            "resolution {resolution} gives a {rows_f} x {cols_f} grid, more than {MAX_CELLS} cells"
        )));
    }
    let (rows, cols) = (rows_f as usize, cols_f as usize);
    let origin = [b.xmin, b.ymin];
    let xe = |c: usize| origin[0] + c as f64 * resolution;
    let ye = |r: usize| origin[1] + r as f64 * resolution;
    let cell = |row: usize, col: usize| Rect {
        x0: xe(col),
        x1: xe(col + 1),
        y0: ye(row),
        y1: ye(row + 1),
    };
    let mut occupied = vec![false; rows * cols];
    let mut ticks = Every::new(cancel, 1024);

    // The bounds: a cell reaching within `inflation` of a side, or past it.
    for row in 0..rows {
        ticks.tick()?;
        let row_blocked = ye(row) < b.ymin + inflation || ye(row + 1) > b.ymax - inflation;
        for col in 0..cols {
            if row_blocked || xe(col) < b.xmin + inflation || xe(col + 1) > b.xmax - inflation {
                occupied[row * cols + col] = true;
            }
        }
    }

    let shapes = &world.shapes;
    let mut verts = Vec::new();
    for prim in &shapes.prims {
        ticks.tick()?;
        let reach = shapes.aabb(prim).grown(inflation);
        let (Some((c0, c1)), Some((r0, r1))) = (
            span(reach.x0, reach.x1, origin[0], resolution, cols),
            span(reach.y0, reach.y1, origin[1], resolution, rows),
        ) else {
            continue;
        };
        match *prim {
            Prim::Circle([cx, cy, r]) => {
                let reach2 = (r + inflation) * (r + inflation);
                for row in r0..=r1 {
                    ticks.tick()?;
                    let dy = cy.clamp(ye(row), ye(row + 1)) - cy;
                    for col in c0..=c1 {
                        let dx = cx.clamp(xe(col), xe(col + 1)) - cx;
                        if dx * dx + dy * dy < reach2 {
                            occupied[row * cols + col] = true;
                        }
                    }
                }
            }
            Prim::Box([x0, x1, y0, y1]) => {
                let i2 = inflation * inflation;
                for row in r0..=r1 {
                    ticks.tick()?;
                    let (lo, hi) = (ye(row), ye(row + 1));
                    let gy = (y0 - hi).max(lo - y1);
                    for col in c0..=c1 {
                        let (xl, xh) = (xe(col), xe(col + 1));
                        let gx = (x0 - xh).max(xl - x1);
                        let hit = if inflation == 0.0 {
                            gx < 0.0 && gy < 0.0
                        } else {
                            let (ax, ay) = (gx.max(0.0), gy.max(0.0));
                            ax * ax + ay * ay < i2
                        };
                        if hit {
                            occupied[row * cols + col] = true;
                        }
                    }
                }
            }
            Prim::Wall([x1, y1, x2, y2]) => {
                if inflation == 0.0 {
                    continue; // zero thickness: no square gets strictly closer than 0
                }
                let seg = [[x1, y1], [x2, y2]];
                for row in r0..=r1 {
                    ticks.tick()?;
                    let Some((lo, hi)) = strip_extent(&seg, ye(row) - inflation, ye(row + 1) + inflation)
                    else {
                        continue;
                    };
                    let Some((a, z)) = span(lo - inflation, hi + inflation, origin[0], resolution, cols)
                    else {
                        continue;
                    };
                    for col in a..=z {
                        if rect_segment_distance(&cell(row, col), seg[0], seg[1]) < inflation {
                            occupied[row * cols + col] = true;
                        }
                    }
                }
            }
            Prim::Polygon { start, len } => {
                let edges = &shapes.edges[start as usize..(start + len) as usize];
                let aabb = shapes.aabb(prim);
                shapes.vertices(prim, &mut verts);
                for row in r0..=r1 {
                    ticks.tick()?;
                    let Some((lo, hi)) = strip_extent(&verts, ye(row) - inflation, ye(row + 1) + inflation)
                    else {
                        continue;
                    };
                    let Some((a, z)) = span(lo - inflation, hi + inflation, origin[0], resolution, cols)
                    else {
                        continue;
                    };
                    for col in a..=z {
                        if polygon_hits(edges, &aabb, &cell(row, col), inflation) {
                            occupied[row * cols + col] = true;
                        }
                    }
                }
            }
        }
    }
    Ok(Raster {
        rows,
        cols,
        origin,
        occupied,
    })
}

/// The occupied cells of a row-major grid as axis-aligned boxes `[xmin, xmax, ymin, ymax]`
/// (m): runs of occupied cells along each row, then runs with the same columns in
/// consecutive rows merged into one box. The boxes are disjoint and cover exactly the
/// occupied cells; their edges are `origin + i * resolution`.
///
/// # Errors
/// [`Error::InvalidInput`] for an empty grid, `cells.len() != rows * cols`, more than
/// [`MAX_CELLS`] cells, a non-positive resolution or a non-finite origin;
/// [`Error::Interrupted`] when `cancel` stops it.
///
/// ```
/// use trinav_core::cancel::Never;
/// use trinav_core::geometry::raster::occupancy_boxes;
/// let cells = [true, true, false, true, true, false]; // 2 rows x 3 columns
/// let boxes = occupancy_boxes(&cells, 2, 3, 0.5, [0.0, 0.0], &Never).unwrap();
/// assert_eq!(boxes, vec![[0.0, 1.0, 0.0, 1.0]]);
/// ```
pub fn occupancy_boxes(
    cells: &[bool],
    rows: usize,
    cols: usize,
    resolution: f64,
    origin: [f64; 2],
    cancel: &dyn Cancel,
) -> Result<Vec<[f64; 4]>> {
    if rows == 0 || cols == 0 {
        return Err(Error::InvalidInput(format!(
            "grid must have at least one cell, got {rows} x {cols}"
        )));
    }
    let n = rows
        .checked_mul(cols)
        .filter(|&n| n <= MAX_CELLS)
        .ok_or_else(|| {
            Error::InvalidInput(format!("grid of {rows} x {cols} cells exceeds {MAX_CELLS} cells"))
        })?;
    if cells.len() != n {
        return Err(Error::InvalidInput(format!(
            "occupied has {} cells, expected rows * cols = {rows} * {cols} = {n}",
            cells.len()
        )));
    }
    check_positive("resolution", resolution)?;
    super::check_coordinate("origin x", origin[0])?;
    super::check_coordinate("origin y", origin[1])?;
    let xe = |c: usize| origin[0] + c as f64 * resolution;
    let ye = |r: usize| origin[1] + r as f64 * resolution;
    let mut ticks = Every::new(cancel, 64);
    let mut boxes = Vec::new();
    // Runs `(first col, last col, first row)` still open from the previous row, by column.
    let mut open: Vec<(usize, usize, usize)> = Vec::new();
    let mut next: Vec<(usize, usize, usize)> = Vec::new();
    let close = |(c0, c1, r0): (usize, usize, usize), r1: usize, boxes: &mut Vec<[f64; 4]>| {
        boxes.push([xe(c0), xe(c1 + 1), ye(r0), ye(r1 + 1)]);
    };
    for row in 0..=rows {
        ticks.tick()?;
        let mut k = 0; // next open run to match
        let line = if row < rows {
            &cells[row * cols..(row + 1) * cols]
        } else {
            &[][..]
        };
        let mut col = 0;
        while col < line.len() {
            if !line[col] {
                col += 1;
                continue;
            }
            let c0 = col;
            while col < line.len() && line[col] {
                col += 1;
            }
            let c1 = col - 1;
            // Open runs that start before this one cannot continue: close them.
            while k < open.len() && open[k].0 < c0 {
                close(open[k], row - 1, &mut boxes);
                k += 1;
            }
            if k < open.len() && open[k].0 == c0 && open[k].1 == c1 {
                next.push(open[k]);
                k += 1;
            } else {
                next.push((c0, c1, row));
            }
        }
        for &run in &open[k..] {
            close(run, row - 1, &mut boxes);
        }
        std::mem::swap(&mut open, &mut next);
        next.clear();
    }
    Ok(boxes)
}

impl World {
    /// A world whose obstacles are the occupied cells of a grid map (row-major `cells`,
    /// `rows x cols`, cell edge `resolution` m, outer corner of cell (0, 0) at `origin`), as
    /// the few axis-aligned boxes of [`occupancy_boxes`], with the map's extent as bounds.
    /// Distances are then exact to the map's own cells, and [`rasterize`] at the same
    /// resolution with `inflation = 0` gives back exactly the occupied cells.
    ///
    /// # Errors
    /// As [`occupancy_boxes`], and [`Error::InvalidInput`] when the extent goes beyond
    /// +-[`super::MAX_COORDINATE`].
    ///
    /// ```
    /// use nalgebra::Point2;
    /// use trinav_core::World;
    /// let cells = [false, true, false, false]; // 2 x 2, cell (0, 1) occupied
    /// let w = World::from_occupancy(&cells, 2, 2, 1.0, [0.0, 0.0]).unwrap();
    /// assert_eq!(w.len(), 1);
    /// assert_eq!(w.distance(Point2::new(0.25, 0.5)), 0.25); // 0.75 from the box, 0.25 from a wall
    /// assert_eq!(w.distance(Point2::new(1.5, 0.5)), -0.5); // inside the occupied cell
    /// ```
    pub fn from_occupancy(
        cells: &[bool],
        rows: usize,
        cols: usize,
        resolution: f64,
        origin: [f64; 2],
    ) -> Result<Self> {
        Self::from_occupancy_with(cells, rows, cols, resolution, origin, &Never)
    }

    /// [`World::from_occupancy`], checking `cancel` as it goes.
    ///
    /// # Errors
    /// As [`World::from_occupancy`]; [`Error::Interrupted`] when `cancel` stops it.
    pub fn from_occupancy_with(
        cells: &[bool],
        rows: usize,
        cols: usize,
        resolution: f64,
        origin: [f64; 2],
        cancel: &dyn Cancel,
    ) -> Result<Self> {
        let boxes = occupancy_boxes(cells, rows, cols, resolution, origin, cancel)?;
        let bounds = Bounds::new(
            origin[0],
            origin[0] + cols as f64 * resolution,
            origin[1],
            origin[1] + rows as f64 * resolution,
        )?;
        World::build(
            Obstacles {
                boxes: &boxes,
                ..Obstacles::default()
            },
            bounds,
            cancel,
        )
    }
}
