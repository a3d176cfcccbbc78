//! A* on a cost grid: 8-connected, optimal for a step cost weighted by the cells' costs.
//!
//! A [`CostGrid`] holds one `u8` cost per cell, in the values of a ROS Nav2 costmap (0
//! free up to 252, 253 inscribed, 254 lethal, 255 unknown); a cell is blocked when its
//! cost is at least the grid's `lethal` threshold. A step between 8-neighbours `a` and `b`
//! costs
//!
//! ```text
//! step_length * (1 + cost_weight * (c_a + c_b) / (2 * 252))
//! ```
//!
//! with `step_length` the resolution (straight) or the resolution times `sqrt 2`
//! (diagonal). A diagonal step needs both cells it squeezes between unblocked (no corner
//! cutting). Every step costs at least its length, so the octile distance is an admissible
//! and consistent heuristic and the path returned is optimal for that cost. With
//! `cost_weight = 0` the cost is the path's length, as for the binary search of
//! [`crate::search`] on [`CostGrid::blocked`].
//!
//! Determinism: the open list of the binary search (lowest `f`, newest first), the moves
//! in the order of [`MOVES`], a cell closed at its first expansion. The pure-Python twin
//! (`trinav.reference.astar.cost_astar_cells`) makes the same float operations in the same
//! order and returns the same path, bit for bit the same cost.
//!
//! Memory: a [`CostPlanner`] keeps the arrays of its last search (9 bytes per padded
//! cell) and reuses them; the open list holds at most 8 entries per cell.

use super::open_list::OpenList;
use super::steps::{Divider, MOVES};
use super::CHECK_PERIOD;
use crate::cancel::{Cancel, Every, Never};
use crate::error::{Error, Result};
use crate::grid::{Cell, OccupancyGrid};
use std::f64::consts::SQRT_2;
use std::sync::Mutex;

/// The cost of a free cell next to an obstacle in a Nav2 costmap, the highest cost a
/// robot's centre may take: the weight is normalised by it.
pub const MAX_FREE_COST: u8 = 252;

/// Nav2's "inscribed" cost: the default `lethal` threshold, so cells of 253 (inscribed),
/// 254 (lethal) and 255 (unknown) are blocked.
pub const INSCRIBED_COST: u8 = 253;

/// A grid of `u8` costs `costs[row * cols + col]` with a resolution and an origin (as
/// [`OccupancyGrid`]), and the threshold `lethal` from which a cell is blocked.
#[derive(Debug, Clone, PartialEq)]
pub struct CostGrid {
    costs: Vec<u8>,
    lethal: u8,
    /// The blocked cells as occupied: the geometry, and what the binary tools read.
    blocked: OccupancyGrid,
}

impl CostGrid {
    /// Wraps row-major `costs`; cells of cost `>= lethal` are blocked.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] as [`OccupancyGrid::new`] (sizes, resolution, origin).
    pub fn new(
        costs: Vec<u8>,
        rows: usize,
        cols: usize,
        resolution: f64,
        origin: [f64; 2],
        lethal: u8,
    ) -> Result<Self> {
        let n = OccupancyGrid::check_size(rows, cols)?;
        if costs.len() != n {
            return Err(Error::InvalidInput(format!(
                "costs has {} cells, expected rows * cols = {rows} * {cols} = {n}",
                costs.len()
            )));
        }
        let occupied = costs.iter().map(|&c| c >= lethal).collect();
        let blocked = OccupancyGrid::new(occupied, rows, cols, resolution, origin)?;
        Ok(Self {
            costs,
            lethal,
            blocked,
        })
    }

    /// Row-major costs.
    pub fn costs(&self) -> &[u8] {
        &self.costs
    }

    /// The cost from which a cell is blocked.
    pub fn lethal(&self) -> u8 {
        self.lethal
    }

    /// The blocked cells as an occupancy grid of the same size, resolution and origin.
    pub fn blocked(&self) -> &OccupancyGrid {
        &self.blocked
    }
}

/// The arrays of one search over the padded grid (row stride `cols + 2`): `best`, the
/// cheapest cost found (cells; `INFINITY` unreached); `step`, the move that reached the
/// cell, with [`CLOSED`] once expanded. Between searches `best` is all `INFINITY` and
/// `step` all zero.
struct CostScratch {
    best: Vec<f64>,
    step: Vec<u8>,
    /// Padded cells written, to clear only those.
    written: Vec<u32>,
    open: Option<OpenList>,
}

/// Marks an expanded cell in [`CostScratch::step`].
const CLOSED: u8 = 8;

impl CostScratch {
    fn new(len: usize) -> Self {
        Self {
            best: vec![f64::INFINITY; len],
            step: vec![0; len],
            written: Vec::new(),
            open: None,
        }
    }

    fn clear(&mut self) {
        for &j in &self.written {
            self.best[j as usize] = f64::INFINITY;
            self.step[j as usize] = 0;
        }
        self.written.clear();
    }
}

/// A [`CostGrid`] and the memory its searches reuse: the padded costs (blocked cells and
/// padding marked) and the arrays of the last search, handed back cleared. A search that
/// starts while another runs on the same planner works in memory of its own.
///
/// Its searches find the cheapest 8-connected path for the step cost
/// `step_length * (1 + cost_weight * (c_a + c_b) / (2 * 252))` (m; `c_a`, `c_b` the costs
/// of the two cells, `step_length` the resolution or the resolution times `sqrt 2`),
/// without corner cutting, by A* with the octile heuristic: no step costs less than its
/// length, so that bound is consistent and the path optimal. With `cost_weight = 0` the
/// cost is the length, the optimum of [`crate::search::astar`] on [`CostGrid::blocked`].
///
/// ```
/// use trinav_core::search::{CostGrid, CostPlanner};
///
/// // 3 x 3 cells of 0.5 m; the middle cell costs 252, the rest is free.
/// let mut costs = vec![0u8; 9];
/// costs[4] = 252;
/// let grid = CostGrid::new(costs, 3, 3, 0.5, [0.0, 0.0], 253)?;
/// let planner = CostPlanner::new(grid);
/// // Ignoring the costs, the straight line through the middle is shortest.
/// let straight = planner.astar((1, 0), (1, 2), 0.0)?;
/// assert_eq!(straight.cells, vec![(1, 0), (1, 1), (1, 2)]);
/// assert!((straight.cost - 1.0).abs() < 1e-12);
/// // Weighted, the two steps through the middle cost 0.5 * (1 + 252 / 504) each (1.5 m in
/// // all): going round it by two diagonals (2 * 0.5 * sqrt 2 = 1.41 m) is cheaper.
/// let around = planner.astar((1, 0), (1, 2), 1.0)?;
/// assert_eq!(around.cells.len(), 3);
/// assert_ne!(around.cells[1], (1, 1));
/// assert!((around.cost - 2f64.sqrt()).abs() < 1e-12);
/// # Ok::<(), trinav_core::Error>(())
/// ```
pub struct CostPlanner {
    grid: CostGrid,
    /// Padded costs, `BLOCKED_CELL` where blocked or outside.
    padded: Vec<u8>,
    spare: Mutex<Option<CostScratch>>,
}

/// A padded cell that no step enters: free cells cost less than `lethal <= 255`, so no
/// free cell has this cost.
const BLOCKED_CELL: u8 = u8::MAX;

impl std::fmt::Debug for CostPlanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CostPlanner")
            .field("grid", &self.grid)
            .finish_non_exhaustive()
    }
}

/// A path on a cost grid.
#[derive(Debug, Clone, PartialEq)]
pub struct CostPath {
    /// Cells from start to goal inclusive; consecutive cells are 8-neighbours.
    pub cells: Vec<Cell>,
    /// The weighted cost (m): the sum of the step costs of the module docs.
    pub cost: f64,
    /// Number of cells expanded (closed) by the search.
    pub expanded: usize,
}

impl CostPlanner {
    /// A planner on `grid`.
    pub fn new(grid: CostGrid) -> Self {
        let (rows, cols) = (grid.blocked.rows(), grid.blocked.cols());
        let w = cols + 2;
        let mut padded = vec![BLOCKED_CELL; (rows + 2) * w];
        for (r, line) in grid.costs.chunks_exact(cols).enumerate() {
            for (p, &c) in padded[(r + 1) * w + 1..].iter_mut().zip(line) {
                *p = if c >= grid.lethal { BLOCKED_CELL } else { c };
            }
        }
        Self {
            grid,
            padded,
            spare: Mutex::new(None),
        }
    }

    /// The grid searched.
    pub fn grid(&self) -> &CostGrid {
        &self.grid
    }

    /// The cheapest 8-connected path from `start` to `goal` (cells `(row, col)`) for the
    /// step cost of the module docs with `cost_weight`.
    ///
    /// # Errors
    /// - [`Error::InvalidInput`] for a negative or non-finite `cost_weight`, or a cost
    ///   that overflows;
    /// - [`Error::OutOfGrid`] when start or goal lies outside the grid;
    /// - [`Error::Occupied`] when start or goal is blocked;
    /// - [`Error::NoPath`] when the goal is unreachable.
    pub fn astar(&self, start: Cell, goal: Cell, cost_weight: f64) -> Result<CostPath> {
        self.astar_with(start, goal, cost_weight, &Never)
    }

    /// As [`CostPlanner::astar`], stopping with [`Error::Interrupted`] when `cancel` says
    /// so (asked every few thousand expansions).
    ///
    /// # Errors
    /// As [`CostPlanner::astar`], and [`Error::Interrupted`].
    pub fn astar_with(
        &self,
        start: Cell,
        goal: Cell,
        cost_weight: f64,
        cancel: &dyn Cancel,
    ) -> Result<CostPath> {
        if !(cost_weight.is_finite() && cost_weight >= 0.0) {
            return Err(Error::InvalidInput(format!(
                "cost_weight must be finite and >= 0, got {cost_weight}"
            )));
        }
        let grid = &self.grid.blocked;
        for (what, cell) in [("start", start), ("goal", goal)] {
            if !grid.contains(cell) {
                return Err(Error::OutOfGrid(format!(
                    "{what} cell {cell:?} is outside the {} x {} grid",
                    grid.rows(),
                    grid.cols()
                )));
            }
            if !grid.is_free(cell) {
                return Err(Error::Occupied(format!("{what} cell {cell:?} is blocked")));
            }
        }
        let len = self.padded.len();
        let spare = self.spare.lock().ok().and_then(|mut s| s.take());
        let mut scratch = spare.unwrap_or_else(|| CostScratch::new(len));
        let mut ticks = Every::new(cancel, CHECK_PERIOD);
        let found = self.search(&mut scratch, start, goal, cost_weight, &mut ticks);
        // Also after an interruption: what the search wrote is cleared for the next one.
        scratch.clear();
        if let Ok(mut s) = self.spare.lock() {
            *s = Some(scratch);
        }
        let path = found?.ok_or_else(|| {
            Error::NoPath(format!("no path from start cell {start:?} to goal cell {goal:?}"))
        })?;
        if !path.cost.is_finite() {
            return Err(Error::InvalidInput(format!(
                "the path's cost overflows with cost_weight {cost_weight} at resolution {}",
                grid.resolution()
            )));
        }
        Ok(path)
    }

    fn search(
        &self,
        scratch: &mut CostScratch,
        start: Cell,
        goal: Cell,
        weight: f64,
        ticks: &mut Every,
    ) -> Result<Option<CostPath>> {
        let grid = &self.grid.blocked;
        let w = grid.cols() + 2;
        let pad = |(r, c): Cell| (r + 1) * w + c + 1;
        let offsets: [isize; 8] = MOVES.map(|(dr, dc)| dr * w as isize + dc);
        // factor[c_a + c_b]: the multiplier of a step's length (the twin computes the same
        // expression).
        let factor: Vec<f64> = (0..=2 * u32::from(u8::MAX))
            .map(|s| 1.0 + weight * f64::from(s) / (2.0 * f64::from(MAX_FREE_COST)))
            .collect();
        let (gr, gc) = (goal.0 as isize, goal.1 as isize);
        let h = |r: isize, c: isize| {
            let (dr, dc) = ((r - gr).unsigned_abs(), (c - gc).unsigned_abs());
            let (hi, lo) = (dr.max(dc), dr.min(dc));
            (hi - lo) as f64 + lo as f64 * SQRT_2
        };
        let CostScratch {
            best,
            step,
            written,
            open: spare_open,
        } = scratch;
        let cost = &self.padded;
        let (s, t) = (pad(start), pad(goal));
        best[s] = 0.0;
        written.push(s as u32);
        let mut open = OpenList::restart(
            spare_open.take(),
            h(start.0 as isize, start.1 as isize),
            s as u32,
            0f64.to_bits(),
            grid.rows().max(grid.cols()),
        );
        let rows_of = Divider::new(w);
        let mut expanded = 0usize;
        while let Some(entry) = open.pop() {
            let i = entry.cell as usize;
            if step[i] & CLOSED != 0 {
                continue;
            }
            step[i] |= CLOSED;
            let gi = f64::from_bits(entry.payload);
            expanded += 1;
            if i == t {
                break;
            }
            ticks.tick()?;
            let (r, c) = rows_of.div_rem(i);
            let (r, c) = (r as isize - 1, c as isize - 1);
            let ci = u32::from(cost[i]);
            for (k, &(dr, dc)) in MOVES.iter().enumerate() {
                let j = (i as isize + offsets[k]) as usize;
                let cj = cost[j];
                if cj == BLOCKED_CELL || step[j] & CLOSED != 0 {
                    continue;
                }
                let mult = factor[(ci + u32::from(cj)) as usize];
                let ng = if dr != 0 && dc != 0 {
                    let side_a = (i as isize + dr * w as isize) as usize;
                    let side_b = (i as isize + dc) as usize;
                    if cost[side_a] == BLOCKED_CELL || cost[side_b] == BLOCKED_CELL {
                        continue;
                    }
                    gi + SQRT_2 * mult
                } else {
                    gi + mult
                };
                if ng < best[j] {
                    if best[j] == f64::INFINITY {
                        written.push(j as u32);
                    }
                    best[j] = ng;
                    step[j] = k as u8;
                    open.push(ng + h(r + dr, c + dc), j as u32, ng.to_bits());
                }
            }
        }
        let found = (step[t] & CLOSED != 0).then(|| {
            let mut cells = vec![goal];
            let (mut cur, mut cell) = (t, goal);
            while cur != s {
                let k = (step[cur] & !CLOSED) as usize;
                let (dr, dc) = MOVES[k];
                cur = (cur as isize - offsets[k]) as usize;
                cell = ((cell.0 as isize - dr) as usize, (cell.1 as isize - dc) as usize);
                cells.push(cell);
            }
            cells.reverse();
            CostPath {
                cells,
                cost: best[t] * grid.resolution(),
                expanded,
            }
        });
        *spare_open = Some(open);
        Ok(found)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Lcg;
    use std::collections::BinaryHeap;

    /// The step cost of the module docs between `a` and `b` (cells) on `grid`, written
    /// out independently of the search.
    fn step_cost(grid: &CostGrid, a: Cell, b: Cell, weight: f64) -> f64 {
        let cols = grid.blocked().cols();
        let (ca, cb) = (grid.costs()[a.0 * cols + a.1], grid.costs()[b.0 * cols + b.1]);
        let diagonal = a.0 != b.0 && a.1 != b.1;
        let length = if diagonal { SQRT_2 } else { 1.0 } * grid.blocked().resolution();
        length * (1.0 + weight * (f64::from(ca) + f64::from(cb)) / 504.0)
    }

    /// Brute Dijkstra over every cell with a binary heap: the cheapest cost to each cell.
    fn dijkstra(grid: &CostGrid, start: Cell, weight: f64) -> Vec<f64> {
        let g = grid.blocked();
        let (rows, cols) = (g.rows() as isize, g.cols() as isize);
        let free = |r: isize, c: isize| {
            r >= 0 && c >= 0 && r < rows && c < cols && g.is_free((r as usize, c as usize))
        };
        let mut dist = vec![f64::INFINITY; (rows * cols) as usize];
        let mut heap = BinaryHeap::new();
        dist[g.index(start)] = 0.0;
        heap.push((std::cmp::Reverse(0u64), start));
        while let Some((std::cmp::Reverse(bits), (r, c))) = heap.pop() {
            let d = f64::from_bits(bits);
            if d > dist[g.index((r, c))] {
                continue;
            }
            for dr in -1..=1isize {
                for dc in -1..=1isize {
                    let (nr, nc) = (r as isize + dr, c as isize + dc);
                    if (dr, dc) == (0, 0) || !free(nr, nc) {
                        continue;
                    }
                    if dr != 0 && dc != 0 && !(free(nr, c as isize) && free(r as isize, nc)) {
                        continue;
                    }
                    let n = (nr as usize, nc as usize);
                    let nd = d + step_cost(grid, (r, c), n, weight);
                    if nd < dist[g.index(n)] {
                        dist[g.index(n)] = nd;
                        heap.push((std::cmp::Reverse(nd.to_bits()), n));
                    }
                }
            }
        }
        dist
    }

    fn random_grid(rng: &mut Lcg, rows: usize, cols: usize, lethal: u8) -> CostGrid {
        let costs = (0..rows * cols)
            .map(|_| match rng.index() % 10 {
                0 | 1 => 254,
                2 => 253,
                3 => 0,
                _ => (rng.index() % 256) as u8,
            })
            .collect();
        CostGrid::new(costs, rows, cols, 0.5, [1.0, -2.0], lethal).unwrap()
    }

    /// Optimal against the brute Dijkstra on random grids, weights and thresholds; the
    /// path is valid and its cost recomputed step by step is the reported one.
    #[test]
    fn matches_brute_dijkstra() {
        let mut rng = Lcg::new(7);
        let mut found = 0;
        for round in 0..300 {
            let (rows, cols) = (1 + rng.index() % 14, 1 + rng.index() % 14);
            let lethal = [253, 254, 255, 128][round % 4];
            let weight = [0.0, 1.0, 3.5, 20.0][(round / 4) % 4];
            let grid = random_grid(&mut rng, rows, cols, lethal);
            let g = grid.blocked().clone();
            let start = (rng.index() % rows, rng.index() % cols);
            let goal = (rng.index() % rows, rng.index() % cols);
            let planner = CostPlanner::new(grid.clone());
            let got = planner.astar(start, goal, weight);
            if !g.is_free(start) || !g.is_free(goal) {
                assert!(matches!(got, Err(Error::Occupied(_))));
                continue;
            }
            let want = dijkstra(&grid, start, weight)[g.index(goal)];
            match got {
                Err(Error::NoPath(_)) => assert!(want.is_infinite(), "round {round}"),
                Ok(path) => {
                    found += 1;
                    assert!((path.cost - want).abs() <= 1e-9 * want.max(1.0), "round {round}");
                    assert_eq!((path.cells[0], *path.cells.last().unwrap()), (start, goal));
                    let mut total = 0.0;
                    for pair in path.cells.windows(2) {
                        let (a, b) = (pair[0], pair[1]);
                        assert!(a.0.abs_diff(b.0) <= 1 && a.1.abs_diff(b.1) <= 1 && a != b);
                        assert!(g.is_free(b) && g.is_free((a.0, b.1)) && g.is_free((b.0, a.1)));
                        total += step_cost(&grid, a, b, weight);
                    }
                    assert!((total - path.cost).abs() <= 1e-9 * want.max(1.0), "round {round}");
                }
                Err(e) => panic!("round {round}: {e}"),
            }
        }
        assert!(found > 100, "only {found} rounds had a path");
    }

    #[test]
    fn bad_input_is_refused_and_stops_leave_nothing_behind() {
        let grid = CostGrid::new(vec![0; 4096], 64, 64, 1.0, [0.0, 0.0], 253).unwrap();
        let planner = CostPlanner::new(grid);
        for w in [-1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                planner.astar((0, 0), (1, 1), w),
                Err(Error::InvalidInput(_))
            ));
        }
        assert!(matches!(
            planner.astar((0, 0), (64, 0), 1.0),
            Err(Error::OutOfGrid(_))
        ));
        assert!(CostGrid::new(vec![0; 3], 2, 2, 1.0, [0.0, 0.0], 253).is_err());
        // Uniform high costs make the octile bound weak: the search expands most of the
        // 90,000 cells and is asked every 16,384.
        let big =
            CostPlanner::new(CostGrid::new(vec![252; 300 * 300], 300, 300, 1.0, [0.0, 0.0], 253).unwrap());
        let want = big.astar((0, 0), (299, 299), 50.0).unwrap();
        assert!(want.expanded > 2 * CHECK_PERIOD as usize);
        let stop = || true;
        assert_eq!(
            big.astar_with((0, 0), (299, 299), 50.0, &stop),
            Err(Error::Interrupted)
        );
        // Stopped searches leave nothing behind.
        assert_eq!(big.astar((0, 0), (299, 299), 50.0).unwrap(), want);
    }
}
