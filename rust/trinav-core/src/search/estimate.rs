//! The estimate `f = g + h` of a search: a [`Heuristic`] toward the goal, with the move
//! counts of module `move_counts` for [`Heuristic::Bfs`].
//!
//! Every heuristic here is a step count (`straight + diagonal sqrt 2`) except the
//! Euclidean one, so equal `f` values are bit-equal and the open list's buckets hold a
//! single value.

use super::move_counts::{bound, FreeTiles, MoveCounts, MoveScratch, Region};
use super::options::Heuristic;
use super::steps::Steps;
use crate::cancel::Every;
use crate::error::Result;
use crate::grid::Cell;

/// `f = g + h` (cells) of a cell reached at cost `g`, `dr` rows and `dc` columns from the
/// goal, for the heuristics that need no table. [`Heuristic::Bfs`] reads as octile here
/// (its bound without the move counts).
#[inline]
pub(crate) fn plain_f(heuristic: Heuristic, g: Steps, dr: usize, dc: usize) -> f64 {
    match heuristic {
        Heuristic::Euclidean => g.cells() + ((dr * dr + dc * dc) as f64).sqrt(),
        Heuristic::Octile | Heuristic::Bfs | Heuristic::Auto => g.plus(Steps::octile(dr, dc)).cells(),
        Heuristic::Zero => g.cells(),
    }
}

/// The estimate of one search toward `goal`.
pub(crate) struct Estimate<'a> {
    heuristic: Heuristic,
    goal: (isize, isize),
    /// The move counts of [`Heuristic::Bfs`] (per padded cell).
    moves: Option<MoveCounts<'a>>,
}

impl<'a> Estimate<'a> {
    /// The estimate toward `goal` with a `heuristic` that needs no move counts (for
    /// [`Heuristic::Bfs`] this is its octile floor; use [`Estimate::counted`]).
    pub(crate) fn plain(heuristic: Heuristic, goal: Cell) -> Self {
        Self {
            heuristic,
            goal: (goal.0 as isize, goal.1 as isize),
            moves: None,
        }
    }

    /// The estimate of [`Heuristic::Bfs`] toward `goal`: counts the moves to it over the
    /// free `tiles` into `scratch` under the corner rule `cut`, up to the level reaching
    /// `start`; first, given a `limit` (cells), only over the cells `n` with
    /// `octile(start, n) + octile(n, goal) <= limit`, which hold every path of cost up to
    /// `limit`, then over all cells when that count does not reach `start` within a cost
    /// bound of at most `limit`. Returns the estimate and the limit its count kept to
    /// (`None`: all cells), or `Ok(None)` when `start` is cut off (there is no path).
    ///
    /// Why: the count is most of a search's time on cluttered maps, and covers every cell
    /// within the start's move count of the goal, often the whole map; the region of a
    /// limit a little above the octile distance is a fraction of it. A search on that
    /// count whose path costs at most the limit is optimal: every path of cost at most
    /// the limit lies in the region, and on the cells of such paths the bound is a lower
    /// bound that changes by at most one move per move (consistent along them), which is
    /// all A* and jump point search need to return an optimal path. A path dearer than the
    /// limit says nothing; the caller searches again with its cost as the limit, which
    /// then holds the optimum.
    ///
    /// # Errors
    /// [`crate::Error::Interrupted`] when `ticks` says so during a count.
    pub(crate) fn counted_within(
        tiles: &'a FreeTiles,
        scratch: &'a mut MoveScratch,
        start: Cell,
        goal: Cell,
        cut: bool,
        limit: Option<f64>,
        ticks: &mut Every,
    ) -> Result<Option<(Self, Option<f64>)>> {
        let padded = |(r, c): Cell| (r + 1, c + 1);
        let (ps, pg) = (padded(start), padded(goal));
        let mut kept = None;
        let mut level = None;
        if let Some(limit) = limit {
            // A little room for the rounding of the octile sums.
            let limit = limit * (1.0 + 1e-12) + 1e-9;
            let region = Region {
                start: ps,
                goal: pg,
                limit,
            };
            if let Some(k) = scratch.run(tiles, pg, ps, cut, Some(&region), ticks)? {
                let (dr, dc) = (start.0.abs_diff(goal.0), start.1.abs_diff(goal.1));
                let (straight, diagonal) = bound(k.max(dr.max(dc) as u32), (dr + dc) as u32);
                if Steps::new(straight, diagonal).cells() <= limit {
                    kept = Some(limit);
                    level = Some(k);
                }
            }
            if level.is_none() {
                scratch.clear(tiles);
            }
        }
        if level.is_none() {
            level = scratch.run(tiles, pg, ps, cut, None, ticks)?;
        }
        Ok(level.map(|k| {
            (
                Self {
                    heuristic: Heuristic::Bfs,
                    goal: (goal.0 as isize, goal.1 as isize),
                    moves: Some(scratch.view(tiles, k)),
                },
                kept,
            )
        }))
    }

    /// `f = g + h` (cells) of cell `(r, c)` reached at cost `g`.
    #[inline]
    pub(crate) fn f(&self, g: Steps, r: isize, c: isize) -> f64 {
        let (dr, dc) = ((r - self.goal.0).unsigned_abs(), (c - self.goal.1).unsigned_abs());
        match &self.moves {
            None => plain_f(self.heuristic, g, dr, dc),
            Some(moves) => {
                // At least the Chebyshev distance, which also covers the cells the count
                // did not reach; both bounds change by at most one per move.
                let k = moves
                    .at(((r + 1) as usize, (c + 1) as usize))
                    .max(dr.max(dc) as u32);
                let (straight, diagonal) = bound(k, (dr + dc) as u32);
                g.plus(Steps::new(straight, diagonal)).cells()
            }
        }
    }
}
