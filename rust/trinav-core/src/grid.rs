//! Occupancy grids: row-major boolean cells with a resolution and an origin, built from a
//! boolean array or rasterised from a [`World`] inflated by the robot radius.
//!
//! Rasterisation is conservative and exact: a cell is occupied when **any point of its
//! closed square** lies strictly closer than `r + inflation` to a circle (or closer than
//! `inflation` to a wall, or outside the bounds). Hence every point of a free cell has at
//! least `inflation` of clearance, which is what lets [`crate::simplify`] prove a straight
//! segment safe from the cells it crosses. The price is at most half a cell diagonal of extra
//! inflation.

use crate::cancel::{Cancel, Never};
use crate::error::{check_finite, check_positive, Error, Result};
use crate::geometry::raster::rasterize;
use crate::geometry::World;

/// A grid cell `(row, col)`.
pub type Cell = (usize, usize);

/// A 2-D occupancy grid. `occupied[row * cols + col]`; the outer corner of cell (0, 0) is
/// `origin`; cell `(row, col)` has its centre at
/// `origin + ((col + 0.5) * resolution, (row + 0.5) * resolution)`.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    rows: usize,
    cols: usize,
    resolution: f64,
    origin: [f64; 2],
    occupied: Vec<bool>,
}

/// [`OccupancyGrid::nearest_free`] refuses points farther than this many cells (2^53) from
/// the origin along x or y: beyond it a float no longer tells neighbouring cells apart.
pub const MAX_POINT_CELLS: f64 = 9_007_199_254_740_992.0;

pub use crate::limits::MAX_CELLS;

impl OccupancyGrid {
    /// Wraps a row-major boolean array.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for an empty grid, a length that is not `rows * cols`, too many
    /// cells, a non-positive or non-finite resolution, a non-finite origin, or a resolution
    /// so large that the extent or a path length (up to `2 * rows * cols * resolution`) is
    /// not a finite number.
    pub fn new(
        occupied: Vec<bool>,
        rows: usize,
        cols: usize,
        resolution: f64,
        origin: [f64; 2],
    ) -> Result<Self> {
        let n = Self::check_size(rows, cols)?;
        if occupied.len() != n {
            return Err(Error::InvalidInput(format!(
                "occupied has {} cells, expected rows * cols = {rows} * {cols} = {n}",
                occupied.len()
            )));
        }
        check_positive("resolution", resolution)?;
        check_finite("origin x", origin[0])?;
        check_finite("origin y", origin[1])?;
        // Every cell centre, the extent and the length of any path (at most two steps per
        // cell) must be finite numbers too.
        let far = [
            origin[0] + cols as f64 * resolution,
            origin[1] + rows as f64 * resolution,
        ];
        if !(far[0].is_finite() && far[1].is_finite()) {
            return Err(Error::InvalidInput(format!(
                "a {rows} x {cols} grid of resolution {resolution} from origin ({}, {}) reaches \
                 ({}, {}): its extent must be finite",
                origin[0], origin[1], far[0], far[1]
            )));
        }
        if !(n as f64 * resolution * 2.0).is_finite() {
            return Err(Error::InvalidInput(format!(
                "resolution {resolution} is too large for a {rows} x {cols} grid: path lengths \
                 would overflow"
            )));
        }
        Ok(Self {
            rows,
            cols,
            resolution,
            origin,
            occupied,
        })
    }

    /// The number of cells of a `rows x cols` grid, checked before anything that size is
    /// allocated.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for an empty grid or one of more than [`MAX_CELLS`] cells.
    pub fn check_size(rows: usize, cols: usize) -> Result<usize> {
        if rows == 0 || cols == 0 {
            return Err(Error::InvalidInput(format!(
                "grid must have at least one cell, got {rows} x {cols}"
            )));
        }
        rows.checked_mul(cols).filter(|&n| n <= MAX_CELLS).ok_or_else(|| {
            Error::InvalidInput(format!("grid of {rows} x {cols} cells exceeds {MAX_CELLS} cells"))
        })
    }

    /// Rasterises `world` at `resolution` (m), inflating every obstacle by `inflation` (m,
    /// usually robot radius plus a safety margin). The grid starts at the bounds' lower corner
    /// and covers them with whole cells; cells reaching past the bounds are occupied.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a non-positive resolution, a negative or non-finite
    /// inflation, or a grid that would exceed [`MAX_CELLS`].
    pub fn from_world(world: &World, resolution: f64, inflation: f64) -> Result<Self> {
        Self::from_world_with(world, resolution, inflation, &Never)
    }

    /// [`OccupancyGrid::from_world`], stopped when `cancel` asks.
    ///
    /// # Errors
    /// As [`OccupancyGrid::from_world`], and [`Error::Interrupted`].
    pub fn from_world_with(
        world: &World,
        resolution: f64,
        inflation: f64,
        cancel: &dyn Cancel,
    ) -> Result<Self> {
        let r = rasterize(world, resolution, inflation, cancel)?;
        Self::new(r.occupied, r.rows, r.cols, resolution, r.origin)
    }

    /// Number of rows (y direction).
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Number of columns (x direction).
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// Cell edge length (m).
    pub fn resolution(&self) -> f64 {
        self.resolution
    }
    /// World coordinate (m) of the outer corner of cell (0, 0).
    pub fn origin(&self) -> [f64; 2] {
        self.origin
    }
    /// Row-major occupancy.
    pub fn occupied(&self) -> &[bool] {
        &self.occupied
    }
    /// Flat index of a cell (no bounds check beyond debug builds).
    #[inline]
    pub fn index(&self, (row, col): Cell) -> usize {
        row * self.cols + col
    }
    /// Whether `cell` is inside the grid.
    #[inline]
    pub fn contains(&self, (row, col): Cell) -> bool {
        row < self.rows && col < self.cols
    }
    /// Whether `cell` is inside the grid and free.
    #[inline]
    pub fn is_free(&self, cell: Cell) -> bool {
        self.contains(cell) && !self.occupied[self.index(cell)]
    }

    /// World extent `(xmin, xmax, ymin, ymax)` (m) covered by the cells.
    pub fn extent(&self) -> [f64; 4] {
        let [ox, oy] = self.origin;
        [
            ox,
            ox + self.cols as f64 * self.resolution,
            oy,
            oy + self.rows as f64 * self.resolution,
        ]
    }

    /// The cell holding world point `(x, y)`, or `None` outside `[xmin, xmax) x [ymin, ymax)`
    /// of [`OccupancyGrid::extent`] (or for NaN). The extent decides inside-ness, so a point
    /// an ulp inside it always gets a cell even where the division rounds up.
    pub fn world_to_cell(&self, x: f64, y: f64) -> Option<Cell> {
        let [xmin, xmax, ymin, ymax] = self.extent();
        // Written so that NaN fails the test.
        if !(x >= xmin && x < xmax && y >= ymin && y < ymax) {
            return None;
        }
        let col = ((x - xmin) / self.resolution).floor() as usize;
        let row = ((y - ymin) / self.resolution).floor() as usize;
        Some((row.min(self.rows - 1), col.min(self.cols - 1)))
    }

    /// World coordinates (m) of the centre of `cell`.
    pub fn cell_center(&self, (row, col): Cell) -> [f64; 2] {
        [
            self.origin[0] + (col as f64 + 0.5) * self.resolution,
            self.origin[1] + (row as f64 + 0.5) * self.resolution,
        ]
    }

    /// The free cell whose centre is nearest to `(x, y)` (m) (ties: lowest row, then
    /// column), or `None` when no cell is free. A linear scan: it runs once per plan, not
    /// per step.
    ///
    /// Right at any distance: cells are compared through the difference of their squared
    /// distances, `(c1 - c2)(c1 + c2 - 2u) + (r1 - r2)(r1 + r2 - 2v)` with `(u, v)` the
    /// point in cell units, not through the squared distances themselves (which, for a
    /// point far away, round to the same number for every cell of a column). Two cells of
    /// one row or one column are told apart exactly (for `(u, v)` as rounded), any two
    /// others unless their squared distances agree to within about 1e-16 of the point's
    /// distance times the grid's size, in cells squared.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a NaN or infinite coordinate, or a point more than
    /// [`MAX_POINT_CELLS`] cells from the origin along x or y.
    ///
    /// ```
    /// use trinav_core::OccupancyGrid;
    /// let g = OccupancyGrid::new(vec![false; 100], 10, 10, 1.0, [0.0, 0.0])?;
    /// assert_eq!(g.nearest_free(1e15, 9.5)?, Some((9, 9)));
    /// assert!(g.nearest_free(1e300, 9.5).is_err());
    /// # Ok::<(), trinav_core::Error>(())
    /// ```
    pub fn nearest_free(&self, x: f64, y: f64) -> Result<Option<Cell>> {
        check_finite("x", x)?;
        check_finite("y", y)?;
        // The point in cell units, from the centre of cell (0, 0).
        let u = (x - self.origin[0]) / self.resolution - 0.5;
        let v = (y - self.origin[1]) / self.resolution - 0.5;
        if !(u.abs() <= MAX_POINT_CELLS && v.abs() <= MAX_POINT_CELLS) {
            return Err(Error::InvalidInput(format!(
                "point ({x:?}, {y:?}) is more than 2^53 cells from the grid's origin"
            )));
        }
        let mut best: Option<(f64, f64, usize)> = None;
        for (i, &occ) in self.occupied.iter().enumerate() {
            if occ {
                continue;
            }
            let (r, c) = ((i / self.cols) as f64, (i % self.cols) as f64);
            match best {
                Some((br, bc, _)) if (c - bc) * (c + bc - 2.0 * u) + (r - br) * (r + br - 2.0 * v) >= 0.0 => {
                }
                _ => best = Some((r, c, i)),
            }
        }
        Ok(best.map(|(_, _, i)| (i / self.cols, i % self.cols)))
    }

    /// Euclidean distance field: for every cell, the distance (m) from its centre to the
    /// centre of the nearest occupied cell (0 on occupied cells, `+inf` when none is).
    /// Exact, by the separable squared-distance transform of Felzenszwalb and Huttenlocher.
    pub fn distance_field(&self) -> Vec<f64> {
        let (rows, cols) = (self.rows, self.cols);
        let mut d2: Vec<f64> = self
            .occupied
            .iter()
            .map(|&o| if o { 0.0 } else { f64::INFINITY })
            .collect();
        let n = rows.max(cols);
        let mut f = vec![0.0; n];
        let mut out = vec![0.0; n];
        let mut v = vec![0usize; n];
        let mut z = vec![0.0; n + 1];
        for c in 0..cols {
            for r in 0..rows {
                f[r] = d2[r * cols + c];
            }
            edt_1d(&f[..rows], &mut out[..rows], &mut v, &mut z);
            for r in 0..rows {
                d2[r * cols + c] = out[r];
            }
        }
        for r in 0..rows {
            let line = &mut d2[r * cols..(r + 1) * cols];
            f[..cols].copy_from_slice(line);
            edt_1d(&f[..cols], &mut out[..cols], &mut v, &mut z);
            line.copy_from_slice(&out[..cols]);
        }
        d2.iter().map(|&s| s.sqrt() * self.resolution).collect()
    }
}

/// Abscissa where the parabolas rooted at samples `p < q` of `f` intersect.
#[inline]
fn intersection(f: &[f64], p: usize, q: usize) -> f64 {
    ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64))
}

/// One-dimensional squared Euclidean distance transform of the sampled function `f`
/// (lower envelope of parabolas). `f` may hold `+inf`; the output is `+inf` only when all
/// of `f` is.
fn edt_1d(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    // Skip leading infinite samples: a parabola rooted at +inf never forms the envelope.
    let Some(first) = f.iter().position(|x| x.is_finite()) else {
        out.fill(f64::INFINITY);
        return;
    };
    let mut k = 0usize;
    v[0] = first;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in first + 1..n {
        if !f[q].is_finite() {
            continue;
        }
        // Pop the parabolas that the one rooted at q hides; z[0] = -inf stops the loop.
        let mut s = intersection(f, v[k], q);
        while s <= z[k] {
            k -= 1;
            s = intersection(f, v[k], q);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    let mut k = 0usize;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let d = q as f64 - v[k] as f64;
        *o = d * d + f[v[k]];
    }
}

/// A grid drawn as text rows, `#` occupied and anything else free (resolution 1, origin 0),
/// for the tests of the searches.
#[cfg(test)]
pub(crate) fn from_art(rows: &[&str]) -> OccupancyGrid {
    let cols = rows[0].len();
    let occ = rows.iter().flat_map(|r| r.chars().map(|ch| ch == '#')).collect();
    OccupancyGrid::new(occ, rows.len(), cols, 1.0, [0.0, 0.0]).expect("a valid drawing")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Bounds;
    use crate::test_rng::Lcg;

    #[test]
    fn inflation_is_conservative_and_tight() {
        let world = World::new(&[[2.3, 1.7, 0.4]], Bounds::new(0.0, 5.0, 0.0, 4.0).unwrap()).unwrap();
        let (res, infl) = (0.25, 0.3);
        let g = OccupancyGrid::from_world(&world, res, infl).unwrap();
        assert_eq!((g.rows(), g.cols()), (16, 20));
        let half_diag = res * std::f64::consts::FRAC_1_SQRT_2;
        for row in 0..g.rows() {
            for col in 0..g.cols() {
                let [x, y] = g.cell_center((row, col));
                let clearance = world.distance(nalgebra::Point2::new(x, y));
                let occ = !g.is_free((row, col));
                if clearance < infl {
                    assert!(occ, "cell {row},{col} at clearance {clearance} must be occupied");
                }
                if occ {
                    assert!(
                        clearance < infl + half_diag + 1e-12,
                        "cell {row},{col} over-inflated"
                    );
                }
            }
        }
    }

    #[test]
    fn world_to_cell_and_back() {
        let g = OccupancyGrid::new(vec![false; 12], 3, 4, 0.5, [-1.0, 2.0]).unwrap();
        assert_eq!(g.world_to_cell(-1.0, 2.0), Some((0, 0)));
        assert_eq!(g.world_to_cell(0.9, 3.4), Some((2, 3)));
        assert_eq!(g.world_to_cell(1.0, 3.0), None);
        assert_eq!(g.world_to_cell(f64::NAN, 3.0), None);
        assert_eq!(g.cell_center((2, 3)), [0.75, 3.25]);
        assert_eq!(g.world_to_cell(0.75, 3.25), Some((2, 3)));
    }

    #[test]
    fn distance_field_matches_brute_force() {
        let (rows, cols) = (13, 17);
        let mut occ = vec![false; rows * cols];
        let mut rng = Lcg::new(12345);
        for o in occ.iter_mut() {
            *o = rng.index().is_multiple_of(7);
        }
        let g = OccupancyGrid::new(occ.clone(), rows, cols, 0.5, [0.0, 0.0]).unwrap();
        let df = g.distance_field();
        for r in 0..rows {
            for c in 0..cols {
                let mut best = f64::INFINITY;
                for rr in 0..rows {
                    for cc in 0..cols {
                        if occ[rr * cols + cc] {
                            let d = (((r as f64 - rr as f64).powi(2) + (c as f64 - cc as f64).powi(2))
                                .sqrt())
                                * 0.5;
                            best = best.min(d);
                        }
                    }
                }
                assert!((df[r * cols + c] - best).abs() < 1e-12, "at {r},{c}");
            }
        }
        let empty = OccupancyGrid::new(vec![false; 6], 2, 3, 1.0, [0.0, 0.0]).unwrap();
        assert!(empty.distance_field().iter().all(|d| d.is_infinite()));
    }

    #[test]
    fn bad_grids_are_rejected() {
        assert!(OccupancyGrid::new(vec![], 0, 3, 1.0, [0.0, 0.0]).is_err());
        assert!(OccupancyGrid::new(vec![false; 5], 2, 3, 1.0, [0.0, 0.0]).is_err());
        assert!(OccupancyGrid::new(vec![false; 6], 2, 3, -1.0, [0.0, 0.0]).is_err());
        assert!(OccupancyGrid::new(vec![false; 6], 2, 3, 1.0, [f64::NAN, 0.0]).is_err());
    }

    #[test]
    fn nearest_free_prefers_lowest_index_on_ties() {
        let g = OccupancyGrid::new(
            vec![false, true, false, false, true, false],
            2,
            3,
            1.0,
            [0.0, 0.0],
        )
        .unwrap();
        assert_eq!(g.nearest_free(1.5, 0.5), Ok(Some((0, 0))));
        assert_eq!(g.nearest_free(1.5, 1.6), Ok(Some((1, 0))));
    }

    /// Far points: a brute force in exact integer arithmetic (points on a lattice of
    /// quarter cells, so every squared distance is an integer number of sixteenths)
    /// agrees, at distances where the squared distances themselves round together.
    #[test]
    fn nearest_free_is_exact_far_away() {
        let mut rng = Lcg::new(99);
        for round in 0..300 {
            let (rows, cols) = (1 + rng.index() % 9, 1 + rng.index() % 9);
            let occ: Vec<bool> = (0..rows * cols).map(|_| rng.index().is_multiple_of(3)).collect();
            let g = OccupancyGrid::new(occ.clone(), rows, cols, 1.0, [0.0, 0.0]).unwrap();
            let scale = [1i128, 1 << 20, 1 << 40, 1 << 48][round % 4];
            let pick = |rng: &mut Lcg| (rng.index() as i128 % 80 - 40) * scale + rng.index() as i128 % 40;
            // Quarter cells: x = qx / 4.
            let (qx, qy) = (pick(&mut rng), pick(&mut rng));
            let want = (0..rows * cols)
                .filter(|&i| !occ[i])
                .min_by_key(|&i| {
                    let (cx, cy) = (4 * (i % cols) as i128 + 2, 4 * (i / cols) as i128 + 2);
                    ((cx - qx).pow(2) + (cy - qy).pow(2), i)
                })
                .map(|i| (i / cols, i % cols));
            let got = g.nearest_free(qx as f64 / 4.0, qy as f64 / 4.0).unwrap();
            assert_eq!(got, want, "round {round}: ({qx}, {qy}) / 4");
        }
        let g = OccupancyGrid::new(vec![false; 100], 10, 10, 1.0, [0.0, 0.0]).unwrap();
        assert_eq!(g.nearest_free(1e150 / 1e140, 9.5), Ok(Some((9, 9))));
        assert_eq!(g.nearest_free(-4e15, 9.5), Ok(Some((9, 0))));
        assert!(matches!(g.nearest_free(1e150, 9.5), Err(Error::InvalidInput(_))));
        assert!(matches!(
            g.nearest_free(f64::NAN, 9.5),
            Err(Error::InvalidInput(_))
        ));
    }
}
