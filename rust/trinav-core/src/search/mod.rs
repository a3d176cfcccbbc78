//! Optimal 8-connected search on an [`OccupancyGrid`]: plain A* and jump point search,
//! with the Euclidean, octile, zero and breadth-first-count heuristics, and by default the
//! fastest exact combination of them for the map.
//!
//! Steps cost `resolution` (straight) or `resolution * sqrt(2)` (diagonal). By default a
//! diagonal step needs both cells it squeezes between to be free (no corner cutting, the
//! MovingAI convention). Every heuristic is consistent and costs are exact step counts, so
//! every combination returns a shortest path, the same cost bit for bit; two combinations
//! may return different ones of the equally short paths.
//!
//! **The default is the best one.** [`Heuristic::Auto`] and [`Method::Auto`] (the
//! defaults of [`AStarOptions`]) pick the search from one statistic of the grid, counted
//! once per [`Planner`]: the share of free cells that touch a blocked one ([`Openness`]).
//! Open maps get octile jump point search, cluttered ones the breadth-first-count bound
//! ([`Heuristic::Bfs`]) with jump point search; corner cutting always gets plain A*. The
//! measurements behind the choice are in `docs/search.md`.
//!
//! **Memory is reused.** A [`Planner`] keeps a grid beside the memory its searches reuse:
//! the padded free map, what the searches derive from it (jump point search's stop maps,
//! the bit tiles of the move count, the statistic of the choice) and the arrays of the
//! last search, handed back cleared. Replanning on one grid maps no fresh memory. The free
//! function [`astar`] plans once, with memory of its own.
//!
//! **Long searches can be stopped.** [`Planner::astar_with`] asks a
//! [`Cancel`](crate::cancel::Cancel) every few thousand units of work (expansions,
//! diagonal scan steps, tiles of the move count) and returns
//! [`Error::Interrupted`] when it says so.
//!
//! ```
//! use trinav_core::search::{astar, AStarOptions, Heuristic, Method, Planner};
//! use trinav_core::OccupancyGrid;
//!
//! // 3 x 4 cells of 0.5 m, a wall in column 2 with a gap in the bottom row.
//! let occupied = vec![
//!     false, false, true, false, //
//!     false, false, true, false, //
//!     false, false, false, false,
//! ];
//! let grid = OccupancyGrid::new(occupied, 3, 4, 0.5, [0.0, 0.0])?;
//! let path = astar(&grid, (0, 0), (0, 3), AStarOptions::default())?;
//! assert_eq!(path.cells.first(), Some(&(0, 0)));
//! assert_eq!(path.cells.last(), Some(&(0, 3)));
//! // Through the gap: 5 straight steps and one diagonal one of 0.5 m.
//! assert!((path.cost - 0.5 * (5.0 + 2f64.sqrt())).abs() < 1e-12);
//!
//! // A planner keeps the grid and reuses its memory; every search gives the same cost.
//! let planner = Planner::new(grid);
//! for method in [Method::AStar, Method::JumpPoint] {
//!     let options = AStarOptions { heuristic: Heuristic::Octile, method, ..Default::default() };
//!     assert_eq!(planner.astar((0, 0), (0, 3), options)?.cost, path.cost);
//! }
//! # Ok::<(), trinav_core::Error>(())
//! ```

mod astar;
mod choice;
mod costs;
mod estimate;
mod jps;
mod move_counts;
mod open_list;
mod options;
mod scan_maps;
mod scratch;
mod steps;
#[cfg(test)]
mod tests;

pub use choice::{Openness, EDGE_DEN, EDGE_NUM};
pub use costs::{CostGrid, CostPath, CostPlanner, INSCRIBED_COST, MAX_FREE_COST};
pub use options::{AStarOptions, GridPath, Heuristic, Method};
pub use steps::MOVES;

use crate::cancel::{Cancel, Every, Never};
use crate::error::{Error, Result};
use crate::grid::{Cell, OccupancyGrid};
use scratch::SearchMemory;
use steps::Steps;

/// The searches ask their [`Cancel`] once per this many units of work: an expansion of
/// plain A* (tens of nanoseconds), a step of a diagonal scan or an expansion of jump point
/// search, a tile of the move count. So a check comes every fraction of a millisecond to a
/// few milliseconds, and costs nothing measurable even when it has to wait for the GIL.
const CHECK_PERIOD: u32 = 1 << 14;

/// The first count of the bfs bound keeps to cells where a path of this many times the
/// octile distance (plus two cells) can run.
const REGION_SLACK: f64 = 1.1;

/// A grid and the memory its searches reuse (see the [module docs](self)).
///
/// Searches borrow the memory one at a time; a search that starts while another runs on
/// the same planner (from another thread) works in memory of its own, with the same
/// result.
///
/// ```
/// use trinav_core::search::{AStarOptions, Heuristic, Method, Planner};
/// use trinav_core::{Error, OccupancyGrid};
///
/// let n = 256;
/// let planner = Planner::new(OccupancyGrid::new(vec![false; n * n], n, n, 0.25, [0.0, 0.0])?);
/// let path = planner.astar((0, 0), (255, 100), AStarOptions::default())?;
/// // An open map: the default ran octile jump point search.
/// assert_eq!((path.heuristic, path.method), (Heuristic::Octile, Method::JumpPoint));
/// assert!((path.cost - 0.25 * (155.0 + 100.0 * 2f64.sqrt())).abs() < 1e-12);
///
/// // A cancel that says stop ends a long search with Error::Interrupted (Dijkstra here
/// // expands most of the 65,536 cells, and is asked every 16,384).
/// let stop = || true;
/// let options = AStarOptions { heuristic: Heuristic::Zero, method: Method::AStar, ..Default::default() };
/// assert_eq!(planner.astar_with((0, 0), (255, 255), options, &stop), Err(Error::Interrupted));
/// // Stopped searches leave nothing behind.
/// assert_eq!(planner.astar((0, 0), (255, 100), AStarOptions::default())?, path);
/// # Ok::<(), Error>(())
/// ```
#[derive(Debug)]
pub struct Planner {
    grid: OccupancyGrid,
    memory: SearchMemory,
}

impl Planner {
    /// A planner on `grid`, its memory empty until the first search.
    pub fn new(grid: OccupancyGrid) -> Self {
        Self {
            grid,
            memory: SearchMemory::default(),
        }
    }

    /// The grid searched.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// The grid, and the memory dropped.
    pub fn into_grid(self) -> OccupancyGrid {
        self.grid
    }

    /// How open the grid is: the statistic behind the automatic choice (counted once).
    pub fn openness(&self) -> Openness {
        self.memory.openness(&self.grid)
    }

    /// The heuristic and method a search with `options` runs on this grid: each `Auto`
    /// resolved (see the [module docs](self)), the others as given.
    pub fn resolve(&self, options: AStarOptions) -> (Heuristic, Method) {
        resolve(&self.grid, &self.memory, options)
    }

    /// Shortest 8-connected path from `start` to `goal` (cells `(row, col)`) as `options`
    /// ask.
    ///
    /// # Errors
    /// As [`astar`].
    pub fn astar(&self, start: Cell, goal: Cell, options: AStarOptions) -> Result<GridPath> {
        plan(&self.grid, &self.memory, start, goal, options, &Never)
    }

    /// As [`Planner::astar`], stopping with [`Error::Interrupted`] when `cancel` says so
    /// (asked every few thousand units of work).
    ///
    /// # Errors
    /// As [`astar`], and [`Error::Interrupted`].
    pub fn astar_with(
        &self,
        start: Cell,
        goal: Cell,
        options: AStarOptions,
        cancel: &dyn Cancel,
    ) -> Result<GridPath> {
        plan(&self.grid, &self.memory, start, goal, options, cancel)
    }
}

/// Shortest 8-connected path from `start` to `goal` (cells `(row, col)`) on `grid`, by the
/// heuristic and method of `options` (by default the fastest exact ones for the map). Plans
/// once, in memory of its own; a [`Planner`] reuses it across searches.
///
/// # Errors
/// - [`Error::InvalidInput`] for jump point search with corner cutting;
/// - [`Error::OutOfGrid`] when start or goal lies outside the grid;
/// - [`Error::Occupied`] when start or goal is occupied;
/// - [`Error::NoPath`] when the goal is unreachable.
///
/// ```
/// use trinav_core::{astar, AStarOptions, Error, OccupancyGrid};
///
/// let walled = OccupancyGrid::new(vec![false, true, false], 1, 3, 1.0, [0.0, 0.0])?;
/// assert!(matches!(astar(&walled, (0, 0), (0, 2), AStarOptions::default()), Err(Error::NoPath(_))));
/// assert!(matches!(astar(&walled, (0, 0), (0, 1), AStarOptions::default()), Err(Error::Occupied(_))));
/// assert!(matches!(astar(&walled, (0, 0), (1, 0), AStarOptions::default()), Err(Error::OutOfGrid(_))));
/// # Ok::<(), Error>(())
/// ```
pub fn astar(grid: &OccupancyGrid, start: Cell, goal: Cell, options: AStarOptions) -> Result<GridPath> {
    plan(grid, &SearchMemory::default(), start, goal, options, &Never)
}

/// [`Planner::resolve`] on `grid` with its `memory`.
fn resolve(grid: &OccupancyGrid, memory: &SearchMemory, options: AStarOptions) -> (Heuristic, Method) {
    let openness = if options.heuristic == Heuristic::Auto || options.method == Method::Auto {
        memory.openness(grid)
    } else {
        // Not read: nothing to resolve.
        Openness { free: 0, edge: 0 }
    };
    choice::resolve(options, openness)
}

/// [`Planner::astar_with`] on `grid` with its `memory`.
fn plan(
    grid: &OccupancyGrid,
    memory: &SearchMemory,
    start: Cell,
    goal: Cell,
    options: AStarOptions,
    cancel: &dyn Cancel,
) -> Result<GridPath> {
    let (heuristic, method) = resolve(grid, memory, options);
    let cut = options.allow_corner_cutting;
    if method == Method::JumpPoint && cut {
        return Err(Error::InvalidInput(
            "jump point search needs allow_corner_cutting = false; use plain A* to cut corners".into(),
        ));
    }
    check_endpoints(grid, start, goal)?;
    let mut ticks = Every::new(cancel, CHECK_PERIOD);
    // The bfs bound counts first only where a path of a little more than the octile
    // distance can run (see `Estimate::counted_within`); a path dearer than that runs
    // again with its cost as the limit, which then holds the optimum.
    let (dr, dc) = (start.0.abs_diff(goal.0), start.1.abs_diff(goal.1));
    let mut limit = (heuristic == Heuristic::Bfs).then(|| Steps::octile(dr, dc).cells() * REGION_SLACK + 2.0);
    let path = loop {
        let mut kept = None;
        let mut scratch = memory.take(grid, method == Method::JumpPoint);
        let found = match method {
            Method::JumpPoint => jps::search(
                grid,
                memory,
                &mut scratch,
                start,
                goal,
                heuristic,
                limit,
                &mut kept,
                &mut ticks,
            ),
            Method::AStar | Method::Auto => astar::search(
                grid,
                memory,
                &mut scratch,
                start,
                goal,
                heuristic,
                cut,
                limit,
                &mut kept,
                &mut ticks,
            ),
        };
        // Also after an interruption: what the search wrote is cleared for the next one.
        memory.give(grid, scratch);
        let path = found?.ok_or_else(|| {
            Error::NoPath(format!("no path from start cell {start:?} to goal cell {goal:?}"))
        })?;
        match kept {
            Some(within) if path.cost > within * grid.resolution() => {
                limit = Some(path.cost / grid.resolution() * (1.0 + 1e-12));
            }
            _ => break path,
        }
    };
    if !path.cost.is_finite() {
        // Only a grid rasterised at an absurd resolution gets here (`OccupancyGrid::new`
        // refuses such grids).
        return Err(Error::InvalidInput(format!(
            "the path's cost overflows at resolution {}",
            grid.resolution()
        )));
    }
    Ok(path)
}

/// Checks that `start` and `goal` are inside the grid and free.
fn check_endpoints(grid: &OccupancyGrid, start: Cell, goal: Cell) -> Result<()> {
    for (what, cell) in [("start", start), ("goal", goal)] {
        if !grid.contains(cell) {
            return Err(Error::OutOfGrid(format!(
                "{what} cell {cell:?} is outside the {} x {} grid",
                grid.rows(),
                grid.cols()
            )));
        }
        if !grid.is_free(cell) {
            return Err(Error::Occupied(format!("{what} cell {cell:?} is occupied")));
        }
    }
    Ok(())
}
