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
//! nothing). Non-finite ranges (dropped beams) are skipped. A return that the prior map
//! explains marks nothing: one whose endpoint's cell centre is within
//! [`CostmapConfig::explained_distance`] of a known obstacle (half a cell diagonal plus
//! `noise_sigmas` times the lidar's range noise), or whose cell a known wall crosses; so a
//! noisy lidar does not grow the mapped obstacles into the gaps beside them, while a return
//! from anything farther from the map still marks. Clearing only ever removes marks: it
//! never lowers a static cost. Here `d` is the distance between cell centres.
//!
//! **Cost of an update.** Clearing visits the marked cells near the scan rather than
//! every cell of every line: each is tested against the few lines whose direction comes
//! close to it, by the closed form of the Bresenham line (the same cells as stepping along
//! it). Inflation is recomputed only in tiles of 8 x 8 cells within the inflation reach of
//! a changed mark: around a removed mark the tiles are reset and re-stamped with a
//! precomputed kernel of costs from each mark within reach (a `max` over contiguous row
//! slices, which vectorises); an added mark is only stamped. The result equals a full
//! recomputation ([`Costmap::rebuild`]) bit for bit. `docs/costmap-speed.md` has the
//! numbers.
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
use crate::error::{check_non_negative, check_positive, Error, Result};
use crate::geometry::raster::cells_along;
use crate::geometry::{check_coordinate, World, MAX_COORDINATE};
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
    /// Standard deviation (m) of the lidar's range noise: returns within
    /// [`CostmapConfig::explained_distance`] of the prior map mark nothing.
    pub range_noise_std: f64,
    /// How many `range_noise_std` a return may lie off the prior map's surface and still be
    /// explained by it (see [`CostmapConfig::explained_distance`]).
    pub noise_sigmas: f64,
}

impl Default for CostmapConfig {
    fn default() -> Self {
        Self {
            resolution: 0.05,
            inflation_radius: 0.6,
            cost_scaling: 5.0,
            obstacle_range: f64::INFINITY,
            range_noise_std: 0.0,
            noise_sigmas: DEFAULT_NOISE_SIGMAS,
        }
    }
}

/// Default of [`CostmapConfig::noise_sigmas`]: a Gaussian range error beyond 5 sigma comes
/// once in about 1.7 million returns (a few per hour of a 360-beam lidar at 10 Hz).
pub const DEFAULT_NOISE_SIGMAS: f64 = 5.0;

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
            check_non_negative(what, v)?;
        }
        for (what, v) in [
            ("range_noise_std", self.range_noise_std),
            ("noise_sigmas", self.noise_sigmas),
        ] {
            check_coordinate(what, v)?;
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

impl CostmapConfig {
    /// The distance (m) from a cell centre to the prior map within which the map explains
    /// a return that ends in the cell, so that it marks nothing:
    /// `resolution / sqrt(2) + noise_sigmas * range_noise_std`. A return whose range is off
    /// by `e` along its beam ends within `|e|` of the surface it hit (the surface point is
    /// `|e|` away along the beam), and every point of a cell is within half its diagonal of
    /// the centre; so every return of a mapped surface with `|e| <= noise_sigmas *
    /// range_noise_std` ends in an explained cell, whatever the beam's incidence.
    ///
    /// ```
    /// use trinav_core::sensing::costmap::CostmapConfig;
    /// let c = CostmapConfig { resolution: 0.05, range_noise_std: 0.02, ..CostmapConfig::default() };
    /// assert!((c.explained_distance() - (0.05 / 2f64.sqrt() + 5.0 * 0.02)).abs() < 1e-15);
    /// ```
    pub fn explained_distance(&self) -> f64 {
        self.resolution * std::f64::consts::FRAC_1_SQRT_2 + self.noise_sigmas * self.range_noise_std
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

/// One beam's Bresenham line from the sensor's cell, for [`Costmap::update`]'s clearing:
/// `major` cells along the axis of the larger offset (`col_major` when the column offset is
/// at least the row offset) and `minor` across it, each stepped by its sign.
#[derive(Debug, Clone, Copy)]
struct Ray {
    major: i64,
    minor: i64,
    step_major: i64,
    step_minor: i64,
    col_major: bool,
    /// Whether the end cell is cleared too (a miss, or an end clipped off the map).
    clear_last: bool,
}

impl Ray {
    /// The ray from the sensor's cell to the cell `(dr, dc)` rows and columns away.
    fn new(dr: i64, dc: i64, clear_last: bool) -> Self {
        let col_major = dc.abs() >= dr.abs();
        let (a, b) = if col_major { (dc, dr) } else { (dr, dc) };
        Self {
            major: a.abs(),
            minor: b.abs(),
            step_major: a.signum(),
            step_minor: b.signum(),
            col_major,
            clear_last,
        }
    }

    /// Whether the line clears the cell `(dr, dc)` rows and columns from the sensor's (never
    /// the sensor's own cell). The line's cell `k` steps along the major axis is
    /// `ceil((2 k minor - major) / (2 major))` steps along the minor one: what
    /// [`Costmap::trace`]'s stepping visits (the test `the_closed_form_line_is_the_traced_line`
    /// checks every offset up to 60 cells), tested here without a division.
    #[inline]
    fn clears(&self, dr: i64, dc: i64) -> bool {
        let (a, b) = if self.col_major { (dc, dr) } else { (dr, dc) };
        let k = a * self.step_major;
        if k < 1 || k > self.major || (k == self.major && !self.clear_last) {
            return false;
        }
        let j = b * self.step_minor;
        if j < 0 || j * self.step_minor != b {
            return false;
        }
        let e = 2 * (k * self.minor - j * self.major) - self.major;
        e > -2 * self.major && e <= 0
    }
}

/// A pseudo-angle in `[0, 4)` of the direction `(dx, dy)` (not zero), increasing with the
/// angle and changing by at most as much as it.
#[inline]
fn pseudo_angle(dx: f64, dy: f64) -> f64 {
    let p = dy / (dx.abs() + dy.abs());
    if dx < 0.0 {
        2.0 - p
    } else if dy < 0.0 {
        4.0 + p
    } else {
        p
    }
}

/// Edge (cells) of the square tiles in which [`Costmap::update`] tracks what to refresh: a
/// tile's columns are one byte of a row's mark bits.
const TILE: usize = 8;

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
    /// Cells the prior map explains: a known obstacle comes within
    /// [`CostmapConfig::explained_distance`] of the centre (or a known wall crosses the
    /// cell). A return there marks nothing, so that the obstacle layer never narrows what
    /// the exact static layer keeps open between known obstacles, by up to a cell or by
    /// the range noise.
    known: Vec<bool>,
    marked: Vec<bool>,
    /// The marks again as bits, `words` `u64` per row (bit `col % 64` of word `col / 64`),
    /// to visit only marked cells.
    mark_bits: Vec<u64>,
    words: usize,
    /// Marks per tile of [`TILE`] x [`TILE`] cells (`tile_cols` per row of tiles).
    tile_marks: Vec<u32>,
    tile_cols: usize,
    /// The obstacle layer's costs, padded by the kernel's reach on every side (and its row
    /// padding on the right): cell `(row, col)` at `(row + reach) * obstacle_cols + col +
    /// reach`. Stamps then need no clipping; what they write outside the map is never read.
    obstacle_cost: Vec<u8>,
    obstacle_cols: usize,
    master: Vec<u8>,
    /// Set while an update or rebuild runs: one that was interrupted leaves the costs
    /// behind the marks, and the next update then rebuilds them all.
    stale: bool,
    /// Scratch of [`Costmap::update`] (kept to spare allocations): cells whose mark it
    /// removed, endpoints it marks, a flag per cell of the first list, the net changes, the
    /// beams' lines binned by direction, and the tiles to reset, to take marks from and to
    /// recompute.
    cleared: Vec<usize>,
    endpoints: Vec<usize>,
    was_cleared: Vec<bool>,
    removed: Vec<usize>,
    added: Vec<usize>,
    rays: Vec<Ray>,
    bin_start: Vec<u32>,
    bin_rays: Vec<u32>,
    reset_tiles: Vec<bool>,
    source_tiles: Vec<bool>,
    master_tiles: Vec<bool>,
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
        let explained = config.explained_distance();
        // Any cap above the extent (and the explained distance) tells "farther than the
        // extent" apart.
        let cap = extent.max(explained) + res;
        for row in 0..rows {
            let y = origin[1] + (row as f64 + 0.5) * res;
            for col in 0..cols {
                ticks.tick()?;
                let x = origin[0] + (col as f64 + 0.5) * res;
                let d = world.distance_capped(Point2::new(x, y), cap);
                known.push(d <= explained);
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
        let words = cols.div_ceil(64);
        let tile_cols = cols.div_ceil(TILE);
        let tiles = rows.div_ceil(TILE) * tile_cols;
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
            mark_bits: vec![0; rows * words],
            words,
            tile_marks: vec![0; tiles],
            tile_cols,
            obstacle_cost: vec![0; (rows + 2 * reach) * obstacle_cols],
            obstacle_cols,
            stale: false,
            cleared: Vec::new(),
            endpoints: Vec::new(),
            was_cleared: vec![false; n],
            removed: Vec::new(),
            added: Vec::new(),
            rays: Vec::new(),
            bin_start: Vec::new(),
            bin_rays: Vec::new(),
            reset_tiles: vec![false; tiles],
            source_tiles: vec![false; tiles],
            master_tiles: vec![false; tiles],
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
            // The message is formatted only for a bad angle (NaN too).
            if !a.is_finite() || a.abs() > MAX_COORDINATE {
                check_coordinate(&format!("angle {k}"), a)?;
            }
            if r < 0.0 {
                return Err(Error::InvalidInput(format!("range {k} must be >= 0, got {r}")));
            }
        }
        let mut ticks = Every::new(cancel, 64);
        let extent = self.extent();
        let (x, y) = (pose[0], pose[1]);
        let was_stale = self.stale;
        self.stale = true;
        self.cleared.clear();
        self.endpoints.clear();
        self.rays.clear();
        // The sensor's cell, where every line starts whose start is not clipped (the
        // sensor is then in the closed extent).
        let sensor = self.clamped_cell([x, y]);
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
            let b_pt = if end_clipped {
                [x + t1 * dx, y + t1 * dy]
            } else {
                end
            };
            let last = self.clamped_cell(b_pt);
            let clear_last = end_clipped || !hit;
            if start_clipped {
                // Rare (a sensor off the map): stepped along.
                let first = self.clamped_cell([x + t0 * dx, y + t0 * dy]);
                self.trace(first, last, true, clear_last);
            } else if last != sensor {
                // A line of one cell clears nothing: its only cell is the sensor's.
                self.rays
                    .push(Ray::new(last.0 - sensor.0, last.1 - sensor.1, clear_last));
            }
            let i = last.0 as usize * self.cols + last.1 as usize;
            if hit && r < self.config.obstacle_range && !end_clipped && !self.known[i] {
                self.endpoints.push(i);
            }
        }
        self.clear_along_rays(sensor, cancel)?;
        // Net changes: a cell cleared and marked again by the same scan did not change.
        self.removed.clear();
        self.added.clear();
        for k in 0..self.endpoints.len() {
            let i = self.endpoints[k];
            if !self.marked[i] {
                self.set_mark(i, true);
                if !self.was_cleared[i] {
                    self.added.push(i);
                }
            }
        }
        for k in 0..self.cleared.len() {
            let i = self.cleared[k];
            self.was_cleared[i] = false;
            if !self.marked[i] {
                self.removed.push(i);
            }
        }
        let changed = if was_stale {
            self.rebuild(cancel)?
        } else if self.removed.is_empty() && self.added.is_empty() {
            false
        } else {
            self.refresh_tiles(cancel)?
        };
        self.stale = false;
        Ok(changed)
    }

    /// Sets or removes the mark of cell `i` in every record of the marks.
    #[inline]
    fn set_mark(&mut self, i: usize, on: bool) {
        let (row, col) = (i / self.cols, i % self.cols);
        self.marked[i] = on;
        let bit = 1u64 << (col % 64);
        let tile = (row / TILE) * self.tile_cols + col / TILE;
        let word = &mut self.mark_bits[row * self.words + col / 64];
        if on {
            *word |= bit;
            self.tile_marks[tile] += 1;
        } else {
            *word &= !bit;
            self.tile_marks[tile] -= 1;
        }
    }

    /// Removes the mark of cell `i` (marked) and notes it as cleared by this scan.
    #[inline]
    fn clear_mark(&mut self, i: usize) {
        self.set_mark(i, false);
        self.was_cleared[i] = true;
        self.cleared.push(i);
    }

    /// Clears every mark that a line of `self.rays` (from the `sensor` cell) passes. Rather
    /// than stepping along some 57,000 cells of a 360-beam 8 m scan at 0.05 m, it visits the
    /// marks within the lines' bounding box and tests each against the few lines whose
    /// direction is close enough: a cell on a line is within half a cell of the segment
    /// between the end cells' centres (Bresenham's rounding), so its direction seen from
    /// the sensor's cell differs from the line's by at most `asin(0.5 / d) < 0.53 / k`, `d`
    /// its distance and `k >= 1` its Chebyshev distance in cells, and the pseudo-angle
    /// (binned) changes by no more than the angle.
    fn clear_along_rays(&mut self, sensor: (i64, i64), cancel: &dyn Cancel) -> Result<()> {
        if self.rays.is_empty() {
            return Ok(());
        }
        // Bin the lines by the pseudo-angle of their end cell (counting sort).
        let bins = self.rays.len().next_power_of_two().max(16);
        let scale = bins as f64 / 4.0;
        let bin_of = |dx: f64, dy: f64| ((pseudo_angle(dx, dy) * scale) as usize).min(bins - 1);
        let offset = |ray: &Ray| -> (i64, i64) {
            let (a, b) = (ray.major * ray.step_major, ray.minor * ray.step_minor);
            if ray.col_major {
                (b, a)
            } else {
                (a, b)
            }
        };
        self.bin_start.clear();
        self.bin_start.resize(bins + 1, 0);
        let (mut r_lo, mut r_hi, mut c_lo, mut c_hi) = (0i64, 0i64, 0i64, 0i64);
        for ray in &self.rays {
            let (dr, dc) = offset(ray);
            (r_lo, r_hi, c_lo, c_hi) = (r_lo.min(dr), r_hi.max(dr), c_lo.min(dc), c_hi.max(dc));
            self.bin_start[bin_of(dc as f64, dr as f64) + 1] += 1;
        }
        for b in 0..bins {
            self.bin_start[b + 1] += self.bin_start[b];
        }
        self.bin_rays.clear();
        self.bin_rays.resize(self.rays.len(), 0);
        for (k, ray) in self.rays.iter().enumerate() {
            let (dr, dc) = offset(ray);
            let b = bin_of(dc as f64, dr as f64);
            // bin_start[b] counts up while filling and ends at the next bin's start.
            self.bin_rays[self.bin_start[b] as usize] = k as u32;
            self.bin_start[b] += 1;
        }
        for b in (0..bins).rev() {
            self.bin_start[b + 1] = self.bin_start[b];
        }
        self.bin_start[0] = 0;
        let mut ticks = Every::new(cancel, 256);
        let (c0, c1) = ((sensor.1 + c_lo) as usize, (sensor.1 + c_hi) as usize);
        for row in (sensor.0 + r_lo) as usize..=(sensor.0 + r_hi) as usize {
            let dr = row as i64 - sensor.0;
            for w in c0 / 64..=c1 / 64 {
                let mut bits = self.mark_bits[row * self.words + w];
                if w == c0 / 64 {
                    bits &= !0u64 << (c0 % 64);
                }
                if w == c1 / 64 {
                    bits &= !0u64 >> (63 - c1 % 64);
                }
                while bits != 0 {
                    let col = w * 64 + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let dc = col as i64 - sensor.1;
                    let k = dr.abs().max(dc.abs());
                    if k == 0 {
                        continue;
                    }
                    ticks.tick()?;
                    let p = pseudo_angle(dc as f64, dr as f64) * scale;
                    let half = 0.53 / k as f64 * scale;
                    // One bin more on each side absorbs rounding.
                    let lo = (p - half).floor() as i64 - 1;
                    let hi = (p + half).floor() as i64 + 1;
                    let (lo, hi) = if hi - lo + 1 >= bins as i64 {
                        (0, bins as i64 - 1)
                    } else {
                        (lo, hi)
                    };
                    let hit = (lo..=hi).any(|b| {
                        // bins is a power of two: the mask wraps negative bins around too.
                        let b = (b as usize) & (bins - 1);
                        let span = self.bin_start[b] as usize..self.bin_start[b + 1] as usize;
                        self.bin_rays[span]
                            .iter()
                            .any(|&k| self.rays[k as usize].clears(dr, dc))
                    });
                    if hit {
                        self.clear_mark(row * self.cols + col);
                    }
                }
            }
        }
        Ok(())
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
                    self.clear_mark(u);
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
        self.stale = true;
        self.reset_tiles.fill(true);
        self.master_tiles.fill(true);
        self.source_tiles.fill(true);
        self.added.clear();
        let changed = self.refresh_marked_tiles(cancel)?;
        self.stale = false;
        Ok(changed)
    }

    /// Refreshes the tiles within the inflation reach of the net changes of an update
    /// (`self.removed`, `self.added`). Around a removed mark the tiles are reset and
    /// stamped from every mark within reach of them; an added mark is stamped where it
    /// lies (its stamp only raises costs). Stamps are not clipped: a cell outside the reset
    /// tiles is farther than the reach from every removed mark, so it already holds the
    /// largest cost of the marks around it. The master costs are recomputed within reach
    /// of either kind of change.
    fn refresh_tiles(&mut self, cancel: &dyn Cancel) -> Result<bool> {
        let (reach, rows, cols) = (self.kernel.reach, self.rows, self.cols);
        let tile_rows = rows.div_ceil(TILE);
        let tile_cols = self.tile_cols;
        // Marks within reach of a tile lie within this many tiles of it.
        let around = reach.div_ceil(TILE);
        self.reset_tiles.fill(false);
        self.source_tiles.fill(false);
        self.master_tiles.fill(false);
        // The tiles that the square of `reach` around cell `i` meets, grown by `grow` tiles.
        let span = |i: usize, grow: usize| {
            let (row, col) = (i / cols, i % cols);
            (
                (row.saturating_sub(reach) / TILE).saturating_sub(grow),
                ((row + reach).min(rows - 1) / TILE + grow).min(tile_rows - 1),
                (col.saturating_sub(reach) / TILE).saturating_sub(grow),
                ((col + reach).min(cols - 1) / TILE + grow).min(tile_cols - 1),
            )
        };
        for &i in &self.removed {
            let (tr0, tr1, tc0, tc1) = span(i, 0);
            for tr in tr0..=tr1 {
                self.reset_tiles[tr * tile_cols + tc0..=tr * tile_cols + tc1].fill(true);
                self.master_tiles[tr * tile_cols + tc0..=tr * tile_cols + tc1].fill(true);
            }
            let (tr0, tr1, tc0, tc1) = span(i, around);
            for tr in tr0..=tr1 {
                self.source_tiles[tr * tile_cols + tc0..=tr * tile_cols + tc1].fill(true);
            }
        }
        for &i in &self.added {
            let (tr0, tr1, tc0, tc1) = span(i, 0);
            for tr in tr0..=tr1 {
                self.master_tiles[tr * tile_cols + tc0..=tr * tile_cols + tc1].fill(true);
            }
        }
        self.refresh_marked_tiles(cancel)
    }

    /// Resets the obstacle costs of the reset tiles, stamps the marks of the source tiles
    /// (which must hold every mark within reach of a reset tile) and the added marks outside
    /// them, and recomputes the master costs of the master tiles. Returns whether any
    /// master cost changed.
    fn refresh_marked_tiles(&mut self, cancel: &dyn Cancel) -> Result<bool> {
        let (rows, cols, reach, w) = (self.rows, self.cols, self.kernel.reach, self.obstacle_cols);
        let tile_cols = self.tile_cols;
        let tile_rows = rows.div_ceil(TILE);
        let padded = |row: usize, col: usize| (row + reach) * w + col + reach;
        // The cells of a run `tc0..=tc1` of tiles in tile row `tr`: rows and columns.
        let cells = |tr: usize, tc0: usize, tc1: usize| {
            (
                tr * TILE..((tr + 1) * TILE).min(rows),
                tc0 * TILE,
                ((tc1 + 1) * TILE).min(cols) - 1,
            )
        };
        for_runs(&self.reset_tiles, tile_rows, tile_cols, |tr, tc0, tc1| {
            let (rs, c0, c1) = cells(tr, tc0, tc1);
            for row in rs {
                self.obstacle_cost[padded(row, c0)..=padded(row, c1)].fill(0);
            }
        });
        let mut ticks = Every::new(cancel, 256);
        for tr in 0..tile_rows {
            for tc in 0..tile_cols {
                let t = tr * tile_cols + tc;
                if !self.source_tiles[t] || self.tile_marks[t] == 0 {
                    continue;
                }
                for row in tr * TILE..((tr + 1) * TILE).min(rows) {
                    let word = self.mark_bits[row * self.words + tc * TILE / 64];
                    let mut bits = (word >> (tc * TILE % 64)) & 0xff;
                    while bits != 0 {
                        let col = tc * TILE + bits.trailing_zeros() as usize;
                        bits &= bits - 1;
                        ticks.tick()?;
                        stamp(&self.kernel, &mut self.obstacle_cost, w, row, col);
                    }
                }
            }
        }
        for &i in &self.added {
            let (row, col) = (i / cols, i % cols);
            if !self.source_tiles[(row / TILE) * tile_cols + col / TILE] {
                ticks.tick()?;
                stamp(&self.kernel, &mut self.obstacle_cost, w, row, col);
            }
        }
        let mut changed = false;
        for_runs(&self.master_tiles, tile_rows, tile_cols, |tr, tc0, tc1| {
            let (rs, c0, c1) = cells(tr, tc0, tc1);
            for row in rs {
                let span = row * cols + c0..=row * cols + c1;
                let obstacle = &self.obstacle_cost[padded(row, c0)..=padded(row, c1)];
                let out = &mut self.master[span.clone()];
                // Differences or-ed into a byte (which vectorises), tested once per row.
                let mut diff = 0u8;
                for ((m, &s), &o) in out.iter_mut().zip(&self.static_cost[span]).zip(obstacle) {
                    let v = s.max(o);
                    diff |= *m ^ v;
                    *m = v;
                }
                changed |= diff != 0;
            }
        });
        Ok(changed)
    }
}

/// Calls `f(tile_row, first, last)` for each run of consecutive set tiles in a row of
/// `flags` (`tile_rows` rows of `tile_cols`).
fn for_runs(flags: &[bool], tile_rows: usize, tile_cols: usize, mut f: impl FnMut(usize, usize, usize)) {
    for tr in 0..tile_rows {
        let line = &flags[tr * tile_cols..(tr + 1) * tile_cols];
        let mut tc = 0;
        while tc < tile_cols {
            if !line[tc] {
                tc += 1;
                continue;
            }
            let start = tc;
            while tc < tile_cols && line[tc] {
                tc += 1;
            }
            f(tr, start, tc - 1);
        }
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
