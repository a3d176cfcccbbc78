//! Optimal A* on an 8-connected [`OccupancyGrid`].
//!
//! Steps cost `resolution` (straight) or `resolution * sqrt(2)` (diagonal). By default a
//! diagonal step needs both cells it squeezes between to be free (no corner cutting, the
//! MovingAI convention). With a consistent heuristic (Euclidean, octile, zero, or the bound
//! of module `move_counts`) the first time a cell is expanded its cost is optimal, so the
//! returned path is a shortest path.
//!
//! Costs are exact step counts (`Steps`): equal costs are equal bit for bit whatever the
//! order of the steps, so ties are real ties and the open list can bucket equal `f` values.
//!
//! Determinism: the open list pops the lowest `f` first and, among equal `f`, the entry
//! pushed last (module `open_list`). Neighbours are generated in the fixed
//! order of [`MOVES`]. The pure-Python twin follows the same rules and yields the same path.
//!
//! Speed: the search keeps one cost rank per cell (blocked cells carry a rank no step
//! beats) and the move that reached it, padded so no neighbour needs a bounds test, in
//! memory the grid lends (module `scratch`). Neighbours are judged eight at a time from
//! the 3 x 3 block around a cell, without a branch each; the per-neighbour branches of a
//! textbook loop are data-dependent on a random map, and their mispredictions were its
//! main cost.

use crate::error::{Error, Result};
use crate::grid::{Cell, OccupancyGrid};
use crate::move_counts::{bound, MoveCounts, MoveScratch};
use crate::open_list::OpenList;
use crate::scratch::{Scratch, Touched};
use std::f64::consts::SQRT_2;

/// The admissible, consistent heuristics available to [`astar`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Heuristic {
    /// Straight-line distance (the classic choice; weaker than octile on 8-connected grids).
    #[default]
    Euclidean,
    /// Exact free-space cost on an 8-connected grid: `max + (sqrt2 - 1) * min`.
    Octile,
    /// No heuristic: Dijkstra's algorithm.
    Zero,
    /// A bound from the fewest moves to the goal, counted by a breadth-first search over
    /// the grid before each search (module `move_counts`): near the true cost in clutter and
    /// mazes, where the octile one falls far short, at the price of that search. The
    /// octile distance in free space.
    Bfs,
}

impl std::str::FromStr for Heuristic {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "euclidean" => Ok(Self::Euclidean),
            "octile" => Ok(Self::Octile),
            "zero" => Ok(Self::Zero),
            "bfs" => Ok(Self::Bfs),
            other => Err(Error::InvalidInput(format!(
                "heuristic must be 'euclidean', 'octile', 'zero' or 'bfs', got {other:?}"
            ))),
        }
    }
}

/// How [`astar`] searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Textbook A*: every reached cell goes through the open list.
    #[default]
    AStar,
    /// Jump point search ([`crate::jps`]): same optimal cost, far fewer open-list
    /// operations; needs `allow_corner_cutting = false`.
    JumpPoint,
}

impl std::str::FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "astar" => Ok(Self::AStar),
            "jps" => Ok(Self::JumpPoint),
            other => Err(Error::InvalidInput(format!(
                "method must be 'astar' or 'jps', got {other:?}"
            ))),
        }
    }
}

/// Options of [`astar`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AStarOptions {
    /// Heuristic guiding the search.
    pub heuristic: Heuristic,
    /// Plain A* or jump point search.
    pub method: Method,
    /// When true a diagonal step needs only one of the two cells it passes between to be
    /// free (it may cut a corner, never squeeze between two occupied cells).
    pub allow_corner_cutting: bool,
}

/// A path of grid cells from start to goal.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPath {
    /// Cells from start to goal inclusive; consecutive cells are 8-neighbours.
    pub cells: Vec<Cell>,
    /// Sum of step costs (m).
    pub cost: f64,
    /// Number of cells expanded (closed) by the search.
    pub expanded: usize,
}

/// Neighbour offsets `(d_row, d_col)` in the order they are generated.
pub const MOVES: [(isize, isize); 8] = [
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, -1),
    (0, 1),
    (1, -1),
    (1, 0),
    (1, 1),
];

/// Checks that `start` and `goal` are inside the grid and free.
pub(crate) fn check_endpoints(grid: &OccupancyGrid, start: Cell, goal: Cell) -> Result<()> {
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

/// A path cost counted in steps: `straight` unit steps in the high 32 bits, `diagonal`
/// `sqrt 2` steps in the low 32 (a path has fewer than 2^28 steps, so neither overflows).
///
/// Why counts and not a running `f64` sum: mathematically equal costs reached in different
/// step orders round differently as sums, and then neither ties nor buckets of equal `f`
/// are exact. As counts they are identical, and [`Steps::cells`] turns them into one `f64`
/// the same way every time (also in the Python twins).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Steps(pub(crate) u64);

impl Steps {
    pub(crate) const ZERO: Steps = Steps(0);
    pub(crate) const STRAIGHT: Steps = Steps(1 << 32);
    pub(crate) const DIAGONAL: Steps = Steps(1);

    /// `n` steps of kind `step` ([`Steps::STRAIGHT`] or [`Steps::DIAGONAL`]).
    #[inline]
    pub(crate) fn times(step: Steps, n: u32) -> Steps {
        Steps(step.0 * n as u64)
    }

    #[inline]
    pub(crate) fn plus(self, other: Steps) -> Steps {
        Steps(self.0 + other.0)
    }

    /// Length in cells: `straight + diagonal * sqrt 2`.
    #[inline]
    pub(crate) fn cells(self) -> f64 {
        // Through u32 (both counts fit): converting a u32 to f64 is one instruction.
        f64::from((self.0 >> 32) as u32) + f64::from(self.0 as u32) * SQRT_2
    }
}

impl Heuristic {
    /// Estimate `f = g + h` (cells) of a cell reached at cost `g`, `dr` rows and `dc`
    /// columns from the goal. The octile `h` is itself a step count
    /// (`|dr - dc|` straight, `min` diagonal), so equal octile `f` values are bit-equal.
    /// [`Heuristic::Bfs`] reads as octile here, its bound without the move counts; the
    /// searches go through [`Estimate`], which has them.
    #[inline]
    pub(crate) fn f(self, g: Steps, dr: usize, dc: usize) -> f64 {
        match self {
            Heuristic::Euclidean => g.cells() + ((dr * dr + dc * dc) as f64).sqrt(),
            Heuristic::Octile | Heuristic::Bfs => {
                let (hi, lo) = (dr.max(dc) as u64, dr.min(dc) as u64);
                g.plus(Steps((hi - lo) << 32 | lo)).cells()
            }
            Heuristic::Zero => g.cells(),
        }
    }
}

/// The estimate of one search: a [`Heuristic`] toward `goal`, with the move counts when it
/// is [`Heuristic::Bfs`].
pub(crate) struct Estimate<'a> {
    heuristic: Heuristic,
    goal: (isize, isize),
    /// The move counts of [`Heuristic::Bfs`] (per padded cell).
    moves: Option<MoveCounts<'a>>,
}

impl<'a> Estimate<'a> {
    /// The estimate of a search on `grid` toward `goal` with `heuristic`, counting moves
    /// into `scratch` for [`Heuristic::Bfs`]. `None` when that count finds `start`
    /// unreachable (under the corner rule `cut`).
    pub(crate) fn new(
        grid: &'a OccupancyGrid,
        heuristic: Heuristic,
        start: Cell,
        goal: Cell,
        cut: bool,
        scratch: &'a mut MoveScratch,
    ) -> Option<Self> {
        let moves = if heuristic == Heuristic::Bfs {
            let tiles = grid.search_cache().free_tiles(grid);
            let padded = |(r, c): Cell| (r + 1, c + 1);
            Some(scratch.count(tiles, padded(goal), padded(start), cut)?)
        } else {
            None
        };
        Some(Self {
            heuristic,
            goal: (goal.0 as isize, goal.1 as isize),
            moves,
        })
    }

    /// `f = g + h` (cells) of cell `(r, c)` reached at cost `g`.
    #[inline]
    pub(crate) fn f(&self, g: Steps, r: isize, c: isize) -> f64 {
        let (dr, dc) = ((r - self.goal.0).unsigned_abs(), (c - self.goal.1).unsigned_abs());
        match &self.moves {
            None => self.heuristic.f(g, dr, dc),
            Some(moves) => {
                // At least the Chebyshev distance, which also covers the cells the count
                // did not reach; both bounds change by at most one per move.
                let k = moves
                    .at(((r + 1) as usize, (c + 1) as usize))
                    .max(dr.max(dc) as u32);
                let (straight, diagonal) = bound(k, (dr + dc) as u32);
                g.plus(Steps(u64::from(straight) << 32 | u64::from(diagonal)))
                    .cells()
            }
        }
    }
}

/// Shortest 8-connected path from `start` to `goal` (cells `(row, col)`), by plain A* or
/// jump point search as `options.method` says.
///
/// # Errors
/// - [`Error::InvalidInput`] for jump point search with corner cutting;
/// - [`Error::OutOfGrid`] when start or goal lies outside the grid;
/// - [`Error::Occupied`] when start or goal is occupied;
/// - [`Error::NoPath`] when the goal is unreachable.
pub fn astar(grid: &OccupancyGrid, start: Cell, goal: Cell, options: AStarOptions) -> Result<GridPath> {
    match options.method {
        Method::AStar => plain(grid, start, goal, options),
        Method::JumpPoint => crate::jps::jps(grid, start, goal, options),
    }
}

/// Division by a fixed divisor as a multiplication (`i / w` runs once per expansion).
pub(crate) struct Divider {
    divisor: usize,
    magic: u64,
}

impl Divider {
    pub(crate) fn new(divisor: usize) -> Self {
        // ceil(2^64 / d): exact quotients for every n with n * d < 2^64.
        Self {
            divisor,
            magic: u64::MAX / divisor as u64 + 1,
        }
    }

    /// `(n / divisor, n % divisor)` for `n * divisor < 2^64`.
    #[inline]
    pub(crate) fn div_rem(&self, n: usize) -> (usize, usize) {
        let q = ((n as u128 * self.magic as u128) >> 64) as usize;
        (q, n - q * self.divisor)
    }
}

/// A cost as an integer that orders the opposite way (a cheaper cost ranks higher): the
/// complement of the bits of its length in cells (non-negative floats order like their
/// bits), top bit cleared. That leaves two values no cost takes: [`UNREACHED`] (0) and
/// [`BLOCKED`] (all ones), so one array says both whether a cell is free and how cheaply
/// it was reached, and no step ever ranks above a blocked cell.
#[inline]
pub(crate) fn rank(cost: Steps) -> u64 {
    !cost.cells().to_bits() & (u64::MAX >> 1)
}

/// The cost (cells) of a rank.
#[inline]
pub(crate) fn unrank(rank: u64) -> f64 {
    f64::from_bits(!(rank | 1 << 63))
}

/// [`rank`] of a cell not reached yet.
pub(crate) const UNREACHED: u64 = 0;
/// [`rank`] of a blocked cell (padding included).
pub(crate) const BLOCKED: u64 = u64::MAX;

fn plain(grid: &OccupancyGrid, start: Cell, goal: Cell, options: AStarOptions) -> Result<GridPath> {
    check_endpoints(grid, start, goal)?;
    let mut scratch = grid.search_cache().take(grid, false);
    let Scratch {
        best,
        step,
        touched,
        open,
        moves,
        ..
    } = &mut scratch;
    let mut arrays = Arrays {
        best,
        parent: step,
        touched,
        open,
    };
    let cut = options.allow_corner_cutting;
    // One compiled search per heuristic and corner rule: both are fixed for a search, and
    // deciding them once per push or per expansion was a measurable share of the loop.
    let (gr, gc) = (goal.0 as isize, goal.1 as isize);
    let delta = move |r: isize, c: isize| ((r - gr).unsigned_abs(), (c - gc).unsigned_abs());
    macro_rules! run {
        ($f_of:expr) => {{
            if cut {
                search::<true, _>(grid, start, goal, &mut arrays, $f_of)
            } else {
                search::<false, _>(grid, start, goal, &mut arrays, $f_of)
            }
        }};
    }
    macro_rules! run_plain {
        ($h:expr) => {
            run!(move |g: Steps, r: isize, c: isize| {
                let (dr, dc) = delta(r, c);
                $h.f(g, dr, dc)
            })
        };
    }
    let path = match options.heuristic {
        Heuristic::Euclidean => run_plain!(Heuristic::Euclidean),
        Heuristic::Octile => run_plain!(Heuristic::Octile),
        Heuristic::Zero => run_plain!(Heuristic::Zero),
        // No estimate when the move count finds the start cut off: there is no path.
        Heuristic::Bfs => Estimate::new(grid, Heuristic::Bfs, start, goal, cut, moves)
            .and_then(|estimate| run!(|g: Steps, r: isize, c: isize| estimate.f(g, r, c))),
    };
    finish(grid, scratch, start, goal, path)
}

/// The arrays of a search borrowed from its [`Scratch`].
struct Arrays<'s> {
    best: &'s mut Vec<u64>,
    parent: &'s mut Vec<u8>,
    touched: &'s mut Touched,
    open: &'s mut Option<OpenList>,
}

/// Plain A* with corner cutting allowed or not (`CUT`) and the estimate `f_of(g, row,
/// col)` (cells) of a cell reached at cost `g`, in the arrays of `arrays`: the path, or
/// `None` when there is none.
fn search<const CUT: bool, F: Fn(Steps, isize, isize) -> f64>(
    grid: &OccupancyGrid,
    start: Cell,
    goal: Cell,
    arrays: &mut Arrays,
    f_of: F,
) -> Option<GridPath> {
    let w = grid.cols() + 2;
    let pad = |(r, c): Cell| (r + 1) * w + c + 1;
    let offsets: [isize; 8] = MOVES.map(|(dr, dc)| dr * w as isize + dc);
    // best[j]: rank of the cheapest cost found for padded cell j (or UNREACHED, BLOCKED);
    // parent[j]: the move that reached it.
    let Arrays {
        best,
        parent,
        touched,
        open: spare_open,
    } = arrays;
    let (s, t) = (pad(start), pad(goal));
    best[s] = rank(Steps::ZERO);
    touched.note(start.0 + 1, start.1 + 1);
    let mut open = OpenList::restart(
        spare_open.take(),
        f_of(Steps::ZERO, start.0 as isize, start.1 as isize),
        s as u32,
        0,
        grid.rows().max(grid.cols()),
    );
    let mut expanded = 0usize;

    let rows_of = Divider::new(w);
    while let Some(entry) = open.pop() {
        let i = entry.cell as usize;
        let gi = Steps(entry.payload);
        // A cheaper entry for this cell was pushed later and expanded first.
        if rank(gi) < best[i] {
            continue;
        }
        let (straight, diagonal) = (gi.plus(Steps::STRAIGHT), gi.plus(Steps::DIAGONAL));
        let (rank_s, rank_d) = (rank(straight), rank(diagonal));
        // The 3 x 3 block around `i`, row by row (padding keeps it inside the arrays).
        let (above, below) = (i - w - 1, i + w - 1);
        let best3 = [above, i - 1, below].map(|at| <[u64; 3]>::try_from(&best[at..at + 3]).unwrap());
        expanded += 1;
        if i == t {
            break;
        }
        // Which neighbours a step from here reaches more cheaply than known, without a branch
        // per neighbour. Nothing ranks above a blocked cell, and a closed cell never
        // qualifies either: its cost is optimal (consistent heuristic, exact costs), so no
        // closed flag is needed.
        let cheaper = |row: usize, col: usize| {
            let via = if row != 1 && col != 1 { rank_d } else { rank_s };
            u32::from(via > best3[row][col])
        };
        let passable = |row: usize, col: usize| u32::from(best3[row][col] != BLOCKED);
        let squeeze = |a: u32, b: u32| if CUT { a | b } else { a & b };
        let (up, left, right, down) = (passable(0, 1), passable(1, 0), passable(1, 2), passable(2, 1));
        let mut moves = cheaper(0, 0) & squeeze(up, left)
            | cheaper(0, 1) << 1
            | (cheaper(0, 2) & squeeze(up, right)) << 2
            | cheaper(1, 0) << 3
            | cheaper(1, 2) << 4
            | (cheaper(2, 0) & squeeze(down, left)) << 5
            | cheaper(2, 1) << 6
            | (cheaper(2, 2) & squeeze(down, right)) << 7;
        let (r, c) = rows_of.div_rem(i);
        let (r, c) = (r as isize - 1, c as isize - 1);
        while moves != 0 {
            let k = moves.trailing_zeros() as usize;
            moves &= moves - 1;
            let (dr, dc) = MOVES[k];
            let (ng, rank_ng) = if dr != 0 && dc != 0 {
                (diagonal, rank_d)
            } else {
                (straight, rank_s)
            };
            let j = (i as isize + offsets[k]) as usize;
            best[j] = rank_ng;
            parent[j] = k as u8;
            touched.note((r + dr + 1) as usize, (c + dc + 1) as usize);
            open.push(f_of(ng, r + dr, c + dc), j as u32, ng.0);
        }
    }

    let path = (best[t] != UNREACHED).then(|| {
        let mut cells = vec![goal];
        let (mut cur, mut cell) = (t, goal);
        while cur != s {
            let k = parent[cur] as usize;
            let (dr, dc) = MOVES[k];
            cur = (cur as isize - offsets[k]) as usize;
            cell = ((cell.0 as isize - dr) as usize, (cell.1 as isize - dc) as usize);
            cells.push(cell);
        }
        cells.reverse();
        GridPath {
            cells,
            cost: unrank(best[t]) * grid.resolution(),
            expanded,
        }
    });
    **spare_open = Some(open);
    path
}

/// Hands a search's memory back to its grid and reports its result: `path`, or
/// [`Error::NoPath`] when there is none.
pub(crate) fn finish(
    grid: &OccupancyGrid,
    scratch: Scratch,
    start: Cell,
    goal: Cell,
    path: Option<GridPath>,
) -> Result<GridPath> {
    grid.search_cache().give(grid, scratch);
    path.ok_or_else(|| Error::NoPath(format!("no path from start cell {start:?} to goal cell {goal:?}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Lcg;

    use crate::grid::from_art as grid;

    #[test]
    fn open_grid_diagonal_is_octile() {
        let g = grid(&["....", "....", "...."]);
        for h in [
            Heuristic::Euclidean,
            Heuristic::Octile,
            Heuristic::Zero,
            Heuristic::Bfs,
        ] {
            let p = astar(
                &g,
                (0, 0),
                (2, 3),
                AStarOptions {
                    heuristic: h,
                    ..Default::default()
                },
            )
            .unwrap();
            assert!((p.cost - (1.0 + 2.0 * SQRT_2)).abs() < 1e-12);
            assert_eq!(p.cells.first(), Some(&(0, 0)));
            assert_eq!(p.cells.last(), Some(&(2, 3)));
        }
    }

    #[test]
    fn no_corner_cutting_by_default() {
        let g = grid(&[".#", ".."]);
        let p = astar(&g, (0, 0), (1, 1), AStarOptions::default()).unwrap();
        assert_eq!(p.cost, 2.0);
        let opts = AStarOptions {
            allow_corner_cutting: true,
            ..Default::default()
        };
        let p = astar(&g, (0, 0), (1, 1), opts).unwrap();
        assert_eq!(p.cost, SQRT_2);
        // Never squeeze between two occupied cells.
        let g = grid(&[".#", "#."]);
        assert!(matches!(astar(&g, (0, 0), (1, 1), opts), Err(Error::NoPath(_))));
    }

    #[test]
    fn errors_name_the_cell() {
        let g = grid(&["..#", "###", "..."]);
        let e = astar(&g, (0, 0), (2, 2), AStarOptions::default()).unwrap_err();
        assert!(matches!(e, Error::NoPath(_)));
        let e = astar(&g, (0, 2), (2, 2), AStarOptions::default()).unwrap_err();
        assert!(matches!(e, Error::Occupied(ref m) if m.contains("(0, 2)")), "{e}");
        let e = astar(&g, (0, 0), (3, 0), AStarOptions::default()).unwrap_err();
        assert!(
            matches!(e, Error::OutOfGrid(ref m) if m.contains("(3, 0)")),
            "{e}"
        );
        assert!("bogus".parse::<Heuristic>().is_err());
    }

    #[test]
    fn start_equals_goal() {
        let g = grid(&["..."]);
        let p = astar(&g, (0, 1), (0, 1), AStarOptions::default()).unwrap();
        assert_eq!(p.cells, vec![(0, 1)]);
        assert_eq!(p.cost, 0.0);
    }

    /// A grid reuses its search memory: searches after others (and after a failed one) on
    /// the same grid return what they return on a fresh copy.
    #[test]
    fn reused_search_memory_changes_nothing() {
        let g = grid(&[
            "......#...",
            ".####.#.#.",
            ".#....#.#.",
            ".#.####.#.",
            ".#......#.",
            ".########.",
            "..........",
        ]);
        let walled = grid(&["..#..", "..#..", "..#.."]);
        let queries = [
            ((0, 0), (4, 2)),
            ((6, 9), (0, 7)),
            ((2, 2), (6, 0)),
            ((0, 9), (0, 0)),
        ];
        let methods = [Method::AStar, Method::JumpPoint, Method::AStar];
        for (m, h) in methods
            .into_iter()
            .flat_map(|m| [Heuristic::Euclidean, Heuristic::Octile, Heuristic::Bfs].map(|h| (m, h)))
        {
            let opts = AStarOptions {
                heuristic: h,
                method: m,
                ..Default::default()
            };
            for (start, goal) in queries {
                let fresh = astar(&g.clone(), start, goal, opts).unwrap();
                assert_eq!(astar(&g, start, goal, opts).unwrap(), fresh);
                assert_eq!(astar(&g, start, goal, opts).unwrap(), fresh);
            }
            let fresh = astar(&walled.clone(), (0, 0), (2, 1), opts).unwrap();
            assert_eq!(astar(&walled, (0, 0), (2, 1), opts).unwrap(), fresh);
            assert!(matches!(
                astar(&walled, (0, 0), (2, 4), opts),
                Err(Error::NoPath(_))
            ));
            assert_eq!(astar(&walled, (0, 0), (2, 1), opts).unwrap(), fresh);
        }
    }

    /// Dijkstra by relaxation to a fixed point, an independent check of optimality.
    fn bellman_ford(g: &OccupancyGrid, s: Cell) -> Vec<f64> {
        let (rows, cols) = (g.rows(), g.cols());
        let mut d = vec![f64::INFINITY; rows * cols];
        d[g.index(s)] = 0.0;
        loop {
            let mut changed = false;
            for r in 0..rows {
                for c in 0..cols {
                    if !g.is_free((r, c)) {
                        continue;
                    }
                    for &(dr, dc) in &MOVES {
                        let (pr, pc) = (r as isize - dr, c as isize - dc);
                        if pr < 0 || pc < 0 || pr >= rows as isize || pc >= cols as isize {
                            continue;
                        }
                        let p = (pr as usize, pc as usize);
                        if !g.is_free(p) {
                            continue;
                        }
                        let diag = dr != 0 && dc != 0;
                        if diag && !(g.is_free((p.0, c)) && g.is_free((r, p.1))) {
                            continue;
                        }
                        let w = if diag { SQRT_2 } else { 1.0 };
                        let cand = d[g.index(p)] + w;
                        if cand < d[g.index((r, c))] - 1e-12 {
                            d[g.index((r, c))] = cand;
                            changed = true;
                        }
                    }
                }
            }
            if !changed {
                return d;
            }
        }
    }

    #[test]
    fn optimal_on_random_grids() {
        let mut rng = Lcg::new(7);
        let mut next = || rng.index();
        for _ in 0..300 {
            let (rows, cols) = (3 + next() % 12, 3 + next() % 12);
            let occ: Vec<bool> = (0..rows * cols).map(|_| next() % 100 < 30).collect();
            let mut occ = occ;
            occ[0] = false;
            let goal = rows * cols - 1;
            occ[goal] = false;
            let g = OccupancyGrid::new(occ, rows, cols, 1.0, [0.0, 0.0]).unwrap();
            let d = bellman_ford(&g, (0, 0));
            let combos = [Method::AStar, Method::JumpPoint].into_iter().flat_map(|m| {
                [
                    Heuristic::Euclidean,
                    Heuristic::Octile,
                    Heuristic::Zero,
                    Heuristic::Bfs,
                ]
                .map(|h| (m, h))
            });
            for (m, h) in combos {
                let opts = AStarOptions {
                    heuristic: h,
                    method: m,
                    ..Default::default()
                };
                let r = astar(&g, (0, 0), (rows - 1, cols - 1), opts);
                match r {
                    Ok(p) => {
                        assert!((p.cost - d[goal]).abs() < 1e-9);
                        let len: f64 = p
                            .cells
                            .windows(2)
                            .map(|w| {
                                if w[0].0 != w[1].0 && w[0].1 != w[1].1 {
                                    SQRT_2
                                } else {
                                    1.0
                                }
                            })
                            .sum();
                        assert!((len - p.cost).abs() < 1e-9);
                        for w in p.cells.windows(2) {
                            let (dr, dc) = (
                                w[1].0 as isize - w[0].0 as isize,
                                w[1].1 as isize - w[0].1 as isize,
                            );
                            assert!(
                                dr.abs() <= 1 && dc.abs() <= 1 && (dr, dc) != (0, 0),
                                "{m:?}: not a move"
                            );
                            assert!(g.is_free(w[1]));
                            if dr != 0 && dc != 0 {
                                assert!(
                                    g.is_free((w[0].0, w[1].1)) && g.is_free((w[1].0, w[0].1)),
                                    "{m:?}: cut"
                                );
                            }
                        }
                    }
                    Err(Error::NoPath(_)) => assert!(d[goal].is_infinite()),
                    Err(e) => panic!("{e}"),
                }
            }
        }
    }
}
