//! Optimal A* on an 8-connected [`OccupancyGrid`].
//!
//! Steps cost `resolution` (straight) or `resolution * sqrt(2)` (diagonal). By default a
//! diagonal step needs both cells it squeezes between to be free (no corner cutting, the
//! MovingAI convention). With a consistent heuristic (Euclidean, octile or zero) the first
//! time a cell is expanded its cost is optimal, so the returned path is a shortest path.
//!
//! Determinism: the open list is ordered by `(f, h, cell index)`: lowest `f` first, then the
//! cell nearer the goal, then the lower flat index. Neighbours are generated in the fixed
//! order of [`MOVES`]. The pure-Python twin follows the same rules and yields the same path.

use crate::error::{Error, Result};
use crate::grid::{Cell, OccupancyGrid};
use std::cmp::Ordering;
use std::collections::BinaryHeap;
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
}

impl std::str::FromStr for Heuristic {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "euclidean" => Ok(Self::Euclidean),
            "octile" => Ok(Self::Octile),
            "zero" | "dijkstra" => Ok(Self::Zero),
            other => Err(Error::InvalidInput(format!(
                "heuristic must be 'euclidean', 'octile' or 'zero', got {other:?}"
            ))),
        }
    }
}

/// Options of [`astar`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AStarOptions {
    /// Heuristic guiding the search.
    pub heuristic: Heuristic,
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

const NO_PARENT: u8 = u8::MAX;

#[derive(Clone, Copy)]
struct Open {
    f: f64,
    h: f64,
    idx: u32,
}

impl PartialEq for Open {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Open {}
impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Open {
    // Reversed: BinaryHeap is a max-heap and we pop the smallest (f, h, idx).
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| other.h.total_cmp(&self.h))
            .then_with(|| other.idx.cmp(&self.idx))
    }
}

/// Shortest 8-connected path from `start` to `goal` (cells `(row, col)`).
///
/// # Errors
/// - [`Error::OutOfGrid`] when start or goal lies outside the grid;
/// - [`Error::Occupied`] when start or goal is occupied;
/// - [`Error::NoPath`] when the goal is unreachable.
pub fn astar(
    grid: &OccupancyGrid,
    start: Cell,
    goal: Cell,
    options: AStarOptions,
) -> Result<GridPath> {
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

    let (rows, cols) = (grid.rows(), grid.cols());
    let occ = grid.occupied();
    let res = grid.resolution();
    let (straight, diagonal) = (res, res * SQRT_2);
    let (gr, gc) = goal;
    let heuristic = |idx: usize| -> f64 {
        let dr = (idx / cols).abs_diff(gr);
        let dc = (idx % cols).abs_diff(gc);
        match options.heuristic {
            Heuristic::Euclidean => res * ((dr * dr + dc * dc) as f64).sqrt(),
            Heuristic::Octile => res * (dr.max(dc) as f64 + (SQRT_2 - 1.0) * dr.min(dc) as f64),
            Heuristic::Zero => 0.0,
        }
    };

    let n = rows * cols;
    let (s, t) = (grid.index(start), grid.index(goal));
    let mut g = vec![f64::INFINITY; n];
    let mut closed = vec![false; n];
    let mut parent = vec![NO_PARENT; n];
    let mut open = BinaryHeap::with_capacity(1024);
    g[s] = 0.0;
    let hs = heuristic(s);
    open.push(Open {
        f: hs,
        h: hs,
        idx: s as u32,
    });
    let mut expanded = 0usize;

    while let Some(Open { idx, .. }) = open.pop() {
        let i = idx as usize;
        if closed[i] {
            continue;
        }
        closed[i] = true;
        expanded += 1;
        if i == t {
            break;
        }
        let (r, c) = ((i / cols) as isize, (i % cols) as isize);
        let gi = g[i];
        for (k, &(dr, dc)) in MOVES.iter().enumerate() {
            let (nr, nc) = (r + dr, c + dc);
            if nr < 0 || nc < 0 || nr >= rows as isize || nc >= cols as isize {
                continue;
            }
            let j = nr as usize * cols + nc as usize;
            if occ[j] || closed[j] {
                continue;
            }
            let step = if dr != 0 && dc != 0 {
                let side_a = !occ[nr as usize * cols + c as usize];
                let side_b = !occ[r as usize * cols + nc as usize];
                let ok = if options.allow_corner_cutting {
                    side_a || side_b
                } else {
                    side_a && side_b
                };
                if !ok {
                    continue;
                }
                diagonal
            } else {
                straight
            };
            let ng = gi + step;
            if ng < g[j] {
                g[j] = ng;
                parent[j] = k as u8;
                let hj = heuristic(j);
                open.push(Open {
                    f: ng + hj,
                    h: hj,
                    idx: j as u32,
                });
            }
        }
    }

    if !closed[t] {
        return Err(Error::NoPath(format!(
            "no path from start cell {start:?} to goal cell {goal:?}"
        )));
    }
    let mut cells = vec![goal];
    let mut cur = goal;
    while cur != start {
        let (dr, dc) = MOVES[parent[grid.index(cur)] as usize];
        cur = (
            (cur.0 as isize - dr) as usize,
            (cur.1 as isize - dc) as usize,
        );
        cells.push(cur);
    }
    cells.reverse();
    Ok(GridPath {
        cells,
        cost: g[t],
        expanded,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: &[&str]) -> OccupancyGrid {
        let cols = rows[0].len();
        let occ = rows
            .iter()
            .flat_map(|r| r.chars().map(|ch| ch == '#'))
            .collect();
        OccupancyGrid::new(occ, rows.len(), cols, 1.0, [0.0, 0.0]).unwrap()
    }

    #[test]
    fn open_grid_diagonal_is_octile() {
        let g = grid(&["....", "....", "...."]);
        for h in [Heuristic::Euclidean, Heuristic::Octile, Heuristic::Zero] {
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
        assert!(matches!(
            astar(&g, (0, 0), (1, 1), opts),
            Err(Error::NoPath(_))
        ));
    }

    #[test]
    fn errors_name_the_cell() {
        let g = grid(&["..#", "###", "..."]);
        let e = astar(&g, (0, 0), (2, 2), AStarOptions::default()).unwrap_err();
        assert!(matches!(e, Error::NoPath(_)));
        let e = astar(&g, (0, 2), (2, 2), AStarOptions::default()).unwrap_err();
        assert!(
            matches!(e, Error::Occupied(ref m) if m.contains("(0, 2)")),
            "{e}"
        );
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
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as usize
        };
        for _ in 0..60 {
            let (rows, cols) = (3 + next() % 12, 3 + next() % 12);
            let occ: Vec<bool> = (0..rows * cols).map(|_| next() % 100 < 30).collect();
            let mut occ = occ;
            occ[0] = false;
            let goal = rows * cols - 1;
            occ[goal] = false;
            let g = OccupancyGrid::new(occ, rows, cols, 1.0, [0.0, 0.0]).unwrap();
            let d = bellman_ford(&g, (0, 0));
            for h in [Heuristic::Euclidean, Heuristic::Octile] {
                let r = astar(
                    &g,
                    (0, 0),
                    (rows - 1, cols - 1),
                    AStarOptions {
                        heuristic: h,
                        ..Default::default()
                    },
                );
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
                    }
                    Err(Error::NoPath(_)) => assert!(d[goal].is_infinite()),
                    Err(e) => panic!("{e}"),
                }
            }
        }
    }
}
