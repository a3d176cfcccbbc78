//! A layered costmap in the manner of Nav2: a static layer from the prior map, an obstacle
//! layer marked at scan endpoints and cleared along each beam, and inflation of both into
//! one master grid of `u8` costs.
//!
//! **Grid.** `costs[row * cols + col]`, row = y index, col = x index; the outer corner of
//! cell (0, 0) is the world's lower bounds corner and the cells cover the bounds at
//! `resolution` exactly as [`crate::OccupancyGrid::from_world`] does (same rows and
//! columns). The window is the full map (no rolling window).
//!
//! **Costs** (Nav2's values), from the distance `d` (m) of a cell centre to the nearest
//! obstacle and the robot `radius` (m):
//!
//! | `d` | cost |
//! |---|---|
//! | `d <= 0` (an obstacle holds the centre) | [`LETHAL`] 254 |
//! | `0 < d < radius` | [`INSCRIBED`] 253: the robot's centre never goes there |
//! | `radius <= d <= inflation_radius` | `floor(252 * exp(-cost_scaling * (d - radius)))` |
//! | beyond | 0 |
//!
//! There is no "unknown" cost (255): the prior map is known everywhere. The master cost of
//! a cell is the larger of the static and the obstacle layer's cost (the cost of the smaller
//! distance, since the cost never grows with distance).
//!
//! **Static layer.** `d` is the exact [`World::distance`] of each cell centre (the bounds
//! count as walls), computed once; walls, of zero thickness, also make every cell whose
//! closed square they meet [`LETHAL`]. Exact distances keep narrow passages open: a gap
//! `2 * radius + 0.1` m wide between known obstacles keeps a band of cells below
//! [`INSCRIBED`] at 0.05 m.
//!
//! **Obstacle layer.** [`Costmap::update`] takes a scan: for each beam of finite range, the
//! integer Bresenham line from the sensor's cell to the endpoint's cell; all beams first
//! clear the cells of their lines strictly between the two (and the endpoint's cell too when
//! the range is at least `range_max`: nothing was hit within it), then every beam whose
//! range is below `range_max` and `obstacle_range` marks its endpoint's cell. A beam is first
//! clipped to the map's extent (its cells outside are dropped; an endpoint outside marks
//! nothing). Non-finite ranges (dropped beams) are skipped. Clearing only ever removes
//! marks: it never lowers a static cost. Here `d` is the distance between cell centres.
//!
//! **Cost of an update.** Inflation is recomputed only in the bounding box of the cells whose
//! mark changed, grown by the inflation reach: every cell there is reset and re-stamped with
//! a precomputed kernel of costs from each mark within reach (a `max` over contiguous row
//! slices, which vectorises), so the result equals a full recomputation ([`Costmap::rebuild`])
//! bit for bit. `docs/sensing.md` has the numbers.
//!
//! ```
//! use trinav_core::cancel::Never;
//! use trinav_core::sensing::costmap::{Costmap, CostmapConfig, INSCRIBED, LETHAL};
//! use trinav_core::{Bounds, World};
//!
//! let world = World::new(&[], Bounds::new(0.0, 4.0, 0.0, 4.0).unwrap()).unwrap();
//! let mut map = Costmap::new(&world, 0.2, CostmapConfig::default(), &Never).unwrap();
//! assert_eq!((map.rows(), map.cols()), (80, 80));
//! // One beam straight ahead from (1, 2) that hits at 1 m: the cell of (2, 2) is marked.
//! let changed = map.update([1.0, 2.0, 0.0], &[1.0], &[0.0], 8.0, &Never).unwrap();
//! assert!(changed);
//! let (row, col) = map.world_to_cell(2.0, 2.0).unwrap();
//! assert_eq!(map.cost(row, col), LETHAL);
//! assert_eq!(map.cost(row, col - 2), INSCRIBED); // 0.1 m from the mark, inside the radius
//! // The same scan again changes nothing.
//! assert!(!map.update([1.0, 2.0, 0.0], &[1.0], &[0.0], 8.0, &Never).unwrap());
//! ```

use crate::cancel::{Cancel, Every};
use crate::error::{check_finite, check_positive, Error, Result};
use crate::geometry::raster::cells_along;
use crate::geometry::{check_coordinate, World};
use crate::limits::MAX_CELLS;
use nalgebra::Point2;

/// Cost of a cell that holds an obstacle.
pub const LETHAL: u8 = 254;
/// Cost of a cell whose centre is closer than the robot radius to an obstacle.
pub const INSCRIBED: u8 = 253;
/// Cost at exactly the robot radius from an obstacle, where the decay starts.
pub const MAX_DECAY: u8 = 252;

/// Kernel rows are padded to a multiple of this many bytes (one SSE register).
const LANES: usize = 16;

/// Cells between two checks for cancellation while the static layer is built.
const CHECK_CELLS: u32 = 1 << 12;

/// Parameters of a [`Costmap`] (metres, and 1/m for `cost_scaling`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostmapConfig {
    /// Cell edge (m).
    pub resolution: f64,
    /// Distance (m) from an obstacle up to which costs decay from 252; below the robot
    /// radius the cost is [`INSCRIBED`] whatever this is.
    pub inflation_radius: f64,
    /// Rate (1/m) of the exponential decay of the cost beyond the robot radius.
    pub cost_scaling: f64,
    /// Only returns closer than this (m) mark a cell; `f64::INFINITY` for all.
    pub obstacle_range: f64,
}

impl Default for CostmapConfig {
    fn default() -> Self {
        Self {
            resolution: 0.05,
            inflation_radius: 0.6,
            cost_scaling: 5.0,
            obstacle_range: f64::INFINITY,
        }
    }
}

impl CostmapConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a non-positive or non-finite resolution, a negative or
    /// non-finite inflation radius or cost scaling, or an obstacle range that is NaN or not
    /// positive.
    pub fn validate(&self) -> Result<()> {
        check_positive("resolution", self.resolution)?;
        for (what, v) in [
            ("inflation_radius", self.inflation_radius),
            ("cost_scaling", self.cost_scaling),
        ] {
            check_finite(what, v)?;
            if v < 0.0 {
                return Err(Error::InvalidInput(format!("{what} must be >= 0, got {v}")));
            }
        }
        if self.obstacle_range.is_nan() || self.obstacle_range <= 0.0 {
            return Err(Error::InvalidInput(format!(
                "obstacle_range must be > 0, got {}",
                self.obstacle_range
            )));
        }
        Ok(())
    }
}

/// Cost of a cell whose centre is `d` (m) from the nearest obstacle (see the module table).
///
/// ```
/// use trinav_core::sensing::costmap::inflation_cost;
/// assert_eq!(inflation_cost(0.0, 0.3, 0.6, 5.0), 254);
/// assert_eq!(inflation_cost(0.29, 0.3, 0.6, 5.0), 253);
/// assert_eq!(inflation_cost(0.3, 0.3, 0.6, 5.0), 252);
/// assert_eq!(inflation_cost(0.4, 0.3, 0.6, 5.0), (252.0 * (-0.5f64).exp()).floor() as u8);
/// assert_eq!(inflation_cost(0.61, 0.3, 0.6, 5.0), 0);
/// ```
#[inline]
pub fn inflation_cost(d: f64, radius: f64, inflation_radius: f64, cost_scaling: f64) -> u8 {
    if d <= 0.0 {
        LETHAL
    } else if d < radius {
        INSCRIBED
    } else if d <= inflation_radius {
        (f64::from(MAX_DECAY) * (-cost_scaling * (d - radius)).exp()).floor() as u8
    } else {
        0
    }
}

/// Parameters `t0 <= t1` in `[0, 1]` of the part of segment `p -> q` inside the closed
/// rectangle `[x0, x1, y0, y1]` (Liang-Barsky), or `None` when it misses the rectangle.
#[inline]
fn clip(p: [f64; 2], q: [f64; 2], rect: [f64; 4]) -> Option<(f64, f64)> {
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (den, num) in [
        (-dx, p[0] - rect[0]),
        (dx, rect[1] - p[0]),
        (-dy, p[1] - rect[2]),
        (dy, rect[3] - p[1]),
    ] {
        if den == 0.0 {
            if num < 0.0 {
                return None;
            }
        } else {
            let t = num / den;
            if den < 0.0 {
                if t > t0 {
                    t0 = t;
                }
            } else if t < t1 {
                t1 = t;
            }
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

/// Inclusive cell rectangle `rows r0..=r1`, `cols c0..=c1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Region {
    r0: usize,
    r1: usize,
    c0: usize,
    c1: usize,
}

impl Region {
    fn grown(self, by: usize, rows: usize, cols: usize) -> Self {
        Self {
            r0: self.r0.saturating_sub(by),
            r1: (self.r1 + by).min(rows - 1),
            c0: self.c0.saturating_sub(by),
            c1: (self.c1 + by).min(cols - 1),
        }
    }
}

/// The costs around one mark: `costs[(di + reach) * width + (dj + reach)]` for the cell
/// `(di, dj)` cells away (rows padded with zeros to `width`, a multiple of [`LANES`], so
/// that a stamp is whole vector operations), and per row the largest `|dj|` with a nonzero
/// cost.
#[derive(Debug, Clone)]
struct Kernel {
    reach: usize,
    width: usize,
    costs: Vec<u8>,
    /// Per row: `Some(w)` when the costs of `|dj| <= w` are nonzero, `None` for none.
    half: Vec<Option<usize>>,
}

/// A layered costmap over a [`World`]. See the module documentation.
#[derive(Debug, Clone)]
pub struct Costmap {
    rows: usize,
    cols: usize,
    resolution: f64,
    origin: [f64; 2],
    radius: f64,
    config: CostmapConfig,
    kernel: Kernel,
    static_cost: Vec<u8>,
    /// Cells the prior map explains: a known obstacle comes within half a cell diagonal of
    /// the centre (or a known wall crosses the cell). A return there marks nothing, so that
    /// the obstacle layer never narrows, by up to a cell, what the exact static layer keeps
    /// open between known obstacles.
    known: Vec<bool>,
    marked: Vec<bool>,
    /// Marks per row, to skip empty rows when collecting the marks of a region.
    row_marks: Vec<u32>,
    /// The obstacle layer's costs, padded by the kernel's reach on every side (and its row
    /// padding on the right): cell `(row, col)` at `(row + reach) * obstacle_cols + col +
    /// reach`. Stamps then need no clipping; what they write outside the map is never read.
    obstacle_cost: Vec<u8>,
    obstacle_cols: usize,
    master: Vec<u8>,
    /// Scratch of [`Costmap::update`]: cells whose mark it removed, endpoints it marks, and
    /// a flag per cell of the first list.
    cleared: Vec<usize>,
    endpoints: Vec<usize>,
    was_cleared: Vec<bool>,
}

impl Costmap {
    /// Builds the costmap of `world` for a robot of `radius` (m): the static layer from exact
    /// distances (one capped [`World::distance`] per cell), an empty obstacle layer.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a negative or non-finite radius, an invalid `config`
    /// ([`CostmapConfig::validate`]), or a grid (or inflation kernel) of more than
    /// [`MAX_CELLS`] cells, refused before anything is allocated; [`Error::Interrupted`]
    /// when `cancel` stops the build.
    pub fn new(world: &World, radius: f64, config: CostmapConfig, cancel: &dyn Cancel) -> Result<Self> {
        check_coordinate("radius", radius)?;
        if radius < 0.0 {
            return Err(Error::InvalidInput(format!("radius must be >= 0, got {radius}")));
        }
        config.validate()?;
        let res = config.resolution;
        let b = world.bounds();
        let cols_f = cells_along(b.xmin, b.xmax, res);
        let rows_f = cells_along(b.ymin, b.ymax, res);
        // Negated so that a NaN size is refused too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(cols_f * rows_f <= MAX_CELLS as f64) {
            return Err(Error::InvalidInput(format!(
                "resolution {res} gives a {rows_f} x {cols_f} costmap, more than {MAX_CELLS} cells"
            )));
        }
        let (rows, cols) = (rows_f as usize, cols_f as usize);
        let origin = [b.xmin, b.ymin];
        let extent = radius.max(config.inflation_radius);
        // Marks farther than the map's size never reach a cell of it.
        let reach_f = (extent / res).ceil().min(rows.max(cols) as f64);
        let side_f = 2.0 * reach_f + 1.0;
        if side_f * side_f > MAX_CELLS as f64 {
            return Err(Error::InvalidInput(format!(
                "inflation over {extent} m at resolution {res} needs a kernel of {side_f} x {side_f} \
                 cells, more than {MAX_CELLS}"
            )));
        }
        let reach = reach_f as usize;
        let side = 2 * reach + 1;
        let width = side.div_ceil(LANES) * LANES;
        let obstacle_cols = cols + width - 1;
        let padded = (rows + 2 * reach) as f64 * obstacle_cols as f64;
        if padded > 2.0 * MAX_CELLS as f64 {
            return Err(Error::InvalidInput(format!(
                "inflation over {extent} m at resolution {res} pads the {rows} x {cols} costmap to \
                 {padded} cells, more than {}",
                2 * MAX_CELLS
            )));
        }
        let kernel = Self::kernel(reach, res, radius, &config);
        let n = rows * cols;
        let mut ticks = Every::new(cancel, CHECK_CELLS);
        let mut static_cost = Vec::with_capacity(n);
        let mut known = Vec::with_capacity(n);
        let half_diagonal = res * std::f64::consts::FRAC_1_SQRT_2;
        // Any cap above the extent (and the half diagonal) tells "farther than the extent"
        // apart.
        let cap = extent.max(half_diagonal) + res;
        for row in 0..rows {
            let y = origin[1] + (row as f64 + 0.5) * res;
            for col in 0..cols {
                ticks.tick()?;
                let x = origin[0] + (col as f64 + 0.5) * res;
                let d = world.distance_capped(Point2::new(x, y), cap);
                known.push(d <= half_diagonal);
                static_cost.push(inflation_cost(
                    d,
                    radius,
                    config.inflation_radius,
                    config.cost_scaling,
                ));
            }
        }
        for w in world.walls() {
            let [x1, y1, x2, y2] = w;
            let span = |lo: f64, hi: f64, o: f64, n: usize| -> Option<(usize, usize)> {
                let a = ((lo - o) / res).floor() - 1.0;
                let z = ((hi - o) / res).floor() + 1.0;
                // Negated so that NaN gives None.
                if !(z >= 0.0 && a < n as f64) {
                    return None;
                }
                Some((a.max(0.0) as usize, z.min((n - 1) as f64) as usize))
            };
            let (Some((c0, c1)), Some((r0, r1))) = (
                span(x1.min(x2), x1.max(x2), origin[0], cols),
                span(y1.min(y2), y1.max(y2), origin[1], rows),
            ) else {
                continue;
            };
            for row in r0..=r1 {
                let (ya, yb) = (origin[1] + row as f64 * res, origin[1] + (row + 1) as f64 * res);
                for col in c0..=c1 {
                    ticks.tick()?;
                    let (xa, xb) = (origin[0] + col as f64 * res, origin[0] + (col + 1) as f64 * res);
                    if clip([x1, y1], [x2, y2], [xa, xb, ya, yb]).is_some() {
                        static_cost[row * cols + col] = LETHAL;
                        known[row * cols + col] = true;
                    }
                }
            }
        }
        Ok(Self {
            rows,
            cols,
            resolution: res,
            origin,
            radius,
            config,
            kernel,
            master: static_cost.clone(),
            static_cost,
            known,
            marked: vec![false; n],
            row_marks: vec![0; rows],
            obstacle_cost: vec![0; (rows + 2 * reach) * obstacle_cols],
            obstacle_cols,
            cleared: Vec::new(),
            endpoints: Vec::new(),
            was_cleared: vec![false; n],
        })
    }

    fn kernel(reach: usize, res: f64, radius: f64, config: &CostmapConfig) -> Kernel {
        let side = 2 * reach + 1;
        let width = side.div_ceil(LANES) * LANES;
        let mut costs = vec![0u8; side * width];
        let mut half = vec![None; side];
        let r = reach as i64;
        for di in -r..=r {
            let k = (di + r) as usize;
            for dj in -r..=r {
                let d = res * ((di * di + dj * dj) as f64).sqrt();
                let c = inflation_cost(d, radius, config.inflation_radius, config.cost_scaling);
                costs[k * width + (dj + r) as usize] = c;
                if c > 0 && dj >= 0 {
                    half[k] = Some(dj as usize);
                }
            }
        }
        Kernel {
            reach,
            width,
            costs,
            half,
        }
    }

    /// Number of rows (y cells).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns (x cells).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Cell edge (m).
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// World coordinates (m) of the outer corner of cell (0, 0).
    pub fn origin(&self) -> [f64; 2] {
        self.origin
    }

    /// Robot radius (m).
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The parameters.
    pub fn config(&self) -> &CostmapConfig {
        &self.config
    }

    /// Master costs, row-major.
    pub fn costs(&self) -> &[u8] {
        &self.master
    }

    /// Master cost of one cell.
    ///
    /// # Panics
    /// When the cell is outside the grid.
    pub fn cost(&self, row: usize, col: usize) -> u8 {
        assert!(
            row < self.rows && col < self.cols,
            "cell ({row}, {col}) is outside the grid"
        );
        self.master[row * self.cols + col]
    }

    /// Costs of the static layer alone, row-major.
    pub fn static_costs(&self) -> &[u8] {
        &self.static_cost
    }

    /// Costs of the obstacle layer alone, row-major (a copy).
    pub fn obstacle_costs(&self) -> Vec<u8> {
        let (reach, w) = (self.kernel.reach, self.obstacle_cols);
        (0..self.rows)
            .flat_map(|row| {
                let start = (row + reach) * w + reach;
                self.obstacle_cost[start..start + self.cols].iter().copied()
            })
            .collect()
    }

    /// The obstacle layer's marked cells, row-major.
    pub fn marked(&self) -> &[bool] {
        &self.marked
    }

    /// World extent `[xmin, xmax, ymin, ymax]` (m) covered by the cells.
    pub fn extent(&self) -> [f64; 4] {
        let [ox, oy] = self.origin;
        [
            ox,
            ox + self.cols as f64 * self.resolution,
            oy,
            oy + self.rows as f64 * self.resolution,
        ]
    }

    /// The cell `(row, col)` holding `(x, y)` (m), or `None` outside `[xmin, xmax) x
    /// [ymin, ymax)` of [`Costmap::extent`] or for NaN (as [`crate::OccupancyGrid::world_to_cell`]).
    pub fn world_to_cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let [xmin, xmax, ymin, ymax] = self.extent();
        if !(x >= xmin && x < xmax && y >= ymin && y < ymax) {
            return None;
        }
        let col = ((x - xmin) / self.resolution).floor() as usize;
        let row = ((y - ymin) / self.resolution).floor() as usize;
        Some((row.min(self.rows - 1), col.min(self.cols - 1)))
    }

    /// World coordinates (m) of the centre of cell `(row, col)`.
    pub fn cell_center(&self, row: usize, col: usize) -> [f64; 2] {
        [
            self.origin[0] + (col as f64 + 0.5) * self.resolution,
            self.origin[1] + (row as f64 + 0.5) * self.resolution,
        ]
    }

    /// The cell of a point known to be in the (closed) extent, clamped against rounding.
    #[inline]
    fn clamped_cell(&self, p: [f64; 2]) -> (i64, i64) {
        let col = ((p[0] - self.origin[0]) / self.resolution).floor() as i64;
        let row = ((p[1] - self.origin[1]) / self.resolution).floor() as i64;
        (
            row.clamp(0, self.rows as i64 - 1),
            col.clamp(0, self.cols as i64 - 1),
        )
    }

    /// Takes one scan from the sensor at `pose` `[x, y, theta]` (m, rad): beam `k` points at
    /// `theta + angles[k]` and measured `ranges[k]` (m; NaN or infinite: dropped, skipped);
    /// `range_max` (m) is the sensor's range, a reading at or beyond it a miss. Clears and
    /// marks the obstacle layer (module documentation) and updates the master costs where
    /// marks changed. Returns whether any master cost changed.
    ///
    /// # Errors
    /// [`Error::InvalidInput`], before anything changes, for a pose that is not finite or
    /// beyond +-1e9, `ranges` and `angles` of different lengths, an angle that is not finite,
    /// a negative range, or a `range_max` that is not positive, finite and at most 1e9;
    /// [`Error::Interrupted`] when `cancel` stops it (the obstacle layer may then hold part
    /// of the scan; the next update or [`Costmap::rebuild`] makes the costs consistent).
    pub fn update(
        &mut self,
        pose: [f64; 3],
        ranges: &[f64],
        angles: &[f64],
        range_max: f64,
        cancel: &dyn Cancel,
    ) -> Result<bool> {
        check_coordinate("pose x", pose[0])?;
        check_coordinate("pose y", pose[1])?;
        check_coordinate("pose theta", pose[2])?;
        check_positive("range_max", range_max)?;
        check_coordinate("range_max", range_max)?;
        if ranges.len() != angles.len() {
            return Err(Error::InvalidInput(format!(
                "ranges and angles must have the same length, got {} and {}",
                ranges.len(),
                angles.len()
            )));
        }
        for (k, (&r, &a)) in ranges.iter().zip(angles).enumerate() {
            check_coordinate(&format!("angle {k}"), a)?;
            if r < 0.0 {
                return Err(Error::InvalidInput(format!("range {k} must be >= 0, got {r}")));
            }
        }
        let mut ticks = Every::new(cancel, 64);
        let extent = self.extent();
        let (x, y) = (pose[0], pose[1]);
        self.cleared.clear();
        self.endpoints.clear();
        for (&r, &a) in ranges.iter().zip(angles) {
            if !r.is_finite() {
                continue;
            }
            ticks.tick()?;
            let hit = r < range_max;
            let length = if hit { r } else { range_max };
            let heading = pose[2] + a;
            let end = [x + length * heading.cos(), y + length * heading.sin()];
            let Some((t0, t1)) = clip([x, y], end, extent) else {
                continue;
            };
            let (dx, dy) = (end[0] - x, end[1] - y);
            let start_clipped = t0 > 0.0;
            let end_clipped = t1 < 1.0;
            let a_pt = if start_clipped {
                [x + t0 * dx, y + t0 * dy]
            } else {
                [x, y]
            };
            let b_pt = if end_clipped {
                [x + t1 * dx, y + t1 * dy]
            } else {
                end
            };
            let first = self.clamped_cell(a_pt);
            let last = self.clamped_cell(b_pt);
            let clear_last = end_clipped || !hit;
            self.trace(first, last, start_clipped, clear_last);
            let i = last.0 as usize * self.cols + last.1 as usize;
            if hit && r < self.config.obstacle_range && !end_clipped && !self.known[i] {
                self.endpoints.push(i);
            }
        }
        // Net changes: a cell cleared and marked again by the same scan did not change.
        let mut changed: Option<Region> = None;
        let mut note = |i: usize, cols: usize| {
            let (row, col) = (i / cols, i % cols);
            changed = Some(match changed {
                None => Region {
                    r0: row,
                    r1: row,
                    c0: col,
                    c1: col,
                },
                Some(g) => Region {
                    r0: g.r0.min(row),
                    r1: g.r1.max(row),
                    c0: g.c0.min(col),
                    c1: g.c1.max(col),
                },
            });
        };
        for k in 0..self.endpoints.len() {
            let i = self.endpoints[k];
            if !self.marked[i] {
                self.marked[i] = true;
                self.row_marks[i / self.cols] += 1;
                if !self.was_cleared[i] {
                    note(i, self.cols);
                }
            }
        }
        for k in 0..self.cleared.len() {
            let i = self.cleared[k];
            self.was_cleared[i] = false;
            if !self.marked[i] {
                note(i, self.cols);
            }
        }
        match changed {
            None => Ok(false),
            Some(region) => self.refresh(region, cancel),
        }
    }

    /// Clears the marks on the Bresenham line from `first` to `last` (`(row, col)`), the
    /// end cells only when asked.
    #[inline]
    fn trace(&mut self, first: (i64, i64), last: (i64, i64), clear_first: bool, clear_last: bool) {
        let cols = self.cols as i64;
        let (dr, dc) = ((last.0 - first.0).abs(), (last.1 - first.1).abs());
        let (sr, sc) = ((last.0 - first.0).signum(), (last.1 - first.1).signum());
        let (mut i, end) = (first.0 * cols + first.1, last.0 * cols + last.1);
        let mut err = dc - dr;
        let mut at_first = true;
        loop {
            let at_last = i == end;
            if (!at_first || clear_first) && (!at_last || clear_last) {
                let u = i as usize;
                if self.marked[u] {
                    self.marked[u] = false;
                    self.row_marks[u / self.cols] -= 1;
                    self.was_cleared[u] = true;
                    self.cleared.push(u);
                }
            }
            if at_last {
                break;
            }
            at_first = false;
            // The classic two-test step, without branches (the tests are unpredictable).
            let e2 = 2 * err;
            let step_c = i64::from(e2 > -dr);
            let step_r = i64::from(e2 < dc);
            err += step_r * dc - step_c * dr;
            i += step_c * sc + step_r * sr * cols;
        }
    }

    /// Recomputes the obstacle layer's inflation and the master costs of every cell from
    /// the layers (what [`Costmap::update`] does only around changed marks). Returns whether
    /// any master cost changed.
    ///
    /// # Errors
    /// [`Error::Interrupted`] when `cancel` stops it.
    pub fn rebuild(&mut self, cancel: &dyn Cancel) -> Result<bool> {
        let all = Region {
            r0: 0,
            r1: self.rows - 1,
            c0: 0,
            c1: self.cols - 1,
        };
        self.refresh_area(all, all, cancel)
    }

    /// Refreshes the cells within the inflation reach of `changed`: they are reset and
    /// stamped from every mark within reach of them. Stamps are not clipped to them: a cell
    /// outside is farther than the reach from every changed mark, so it already holds the
    /// largest cost of the (unchanged) marks around it, which includes the stamp's.
    fn refresh(&mut self, changed: Region, cancel: &dyn Cancel) -> Result<bool> {
        let reach = self.kernel.reach;
        let area = changed.grown(reach, self.rows, self.cols);
        let sources = area.grown(reach, self.rows, self.cols);
        self.refresh_area(area, sources, cancel)
    }

    /// Resets and re-stamps the obstacle costs of `area` from the marks in `sources` (which
    /// must hold every cell within reach of `area`), then recomputes its master costs.
    fn refresh_area(&mut self, area: Region, sources: Region, cancel: &dyn Cancel) -> Result<bool> {
        let (cols, reach, w) = (self.cols, self.kernel.reach, self.obstacle_cols);
        let padded = |row: usize, col: usize| (row + reach) * w + col + reach;
        for row in area.r0..=area.r1 {
            self.obstacle_cost[padded(row, area.c0)..=padded(row, area.c1)].fill(0);
        }
        let mut ticks = Every::new(cancel, 256);
        for row in sources.r0..=sources.r1 {
            if self.row_marks[row] == 0 {
                continue;
            }
            let line = &self.marked[row * cols + sources.c0..=row * cols + sources.c1];
            for (j, chunk) in line.chunks(LANES).enumerate() {
                // Whole chunks at a time: most are empty.
                if !chunk.iter().fold(false, |a, &b| a | b) {
                    continue;
                }
                for (k, &m) in chunk.iter().enumerate() {
                    if m {
                        ticks.tick()?;
                        stamp(
                            &self.kernel,
                            &mut self.obstacle_cost,
                            w,
                            row,
                            sources.c0 + j * LANES + k,
                        );
                    }
                }
            }
        }
        let mut changed = false;
        for row in area.r0..=area.r1 {
            let span = row * cols + area.c0..=row * cols + area.c1;
            let obstacle = &self.obstacle_cost[padded(row, area.c0)..=padded(row, area.c1)];
            let out = &mut self.master[span.clone()];
            for ((m, &s), &o) in out.iter_mut().zip(&self.static_cost[span]).zip(obstacle) {
                let v = s.max(o);
                changed |= *m != v;
                *m = v;
            }
        }
        Ok(changed)
    }
}

/// Raises the padded obstacle costs `out` (rows of `w` cells) around the mark at map cell
/// `(row, col)` to the kernel's (cells outside the refreshed area already hold at least as
/// much: see [`Costmap::refresh`]).
#[inline]
fn stamp(k: &Kernel, out: &mut [u8], w: usize, row: usize, col: usize) {
    for (kr, half) in k.half.iter().enumerate() {
        if half.is_none() {
            continue;
        }
        // Padded row `row + kr` holds map row `row + kr - reach`; padded column `col` holds
        // map column `col - reach`, where the kernel row starts.
        let start = (row + kr) * w + col;
        let dst = &mut out[start..start + k.width];
        let src = &k.costs[kr * k.width..(kr + 1) * k.width];
        for (o, v) in dst.chunks_exact_mut(LANES).zip(src.chunks_exact(LANES)) {
            for (a, &b) in o.iter_mut().zip(v) {
                *a = (*a).max(b);
            }
        }
    }
}

#[cfg(test)]
mod tests;
