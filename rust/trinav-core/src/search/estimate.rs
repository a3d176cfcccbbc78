//! The estimate `f = g + h` of a search: a [`Heuristic`] toward the goal, with the move
//! counts of module `move_counts` for [`Heuristic::Bfs`].
//!
//! Every heuristic here is a step count (`straight + diagonal sqrt 2`) except the
//! Euclidean one, so equal `f` values are bit-equal and the open list's buckets hold a
//! single value.

use super::move_counts::{bound, FreeTiles, MoveCounts, MoveScratch};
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
    /// `start`. `Ok(None)` when the count finds `start` cut off (there is no path).
    ///
    /// # Errors
    /// [`crate::Error::Interrupted`] when `ticks` says so during the count.
    pub(crate) fn counted(
        tiles: &'a FreeTiles,
        scratch: &'a mut MoveScratch,
        start: Cell,
        goal: Cell,
        cut: bool,
        ticks: &mut Every,
    ) -> Result<Option<Self>> {
        let padded = |(r, c): Cell| (r + 1, c + 1);
        let counts = scratch.count(tiles, padded(goal), padded(start), cut, ticks)?;
        Ok(counts.map(|moves| Self {
            heuristic: Heuristic::Bfs,
            goal: (goal.0 as isize, goal.1 as isize),
            moves: Some(moves),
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
