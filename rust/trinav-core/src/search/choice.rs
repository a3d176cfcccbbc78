//! The choice behind [`Heuristic::Auto`] and [`Method::Auto`]: the fastest exact search for
//! the map, from one statistic of the grid counted once per grid ([`Openness`]).
//!
//! Which search is fastest depends on how much of the free space lies next to obstacles.
//! On open maps (streets, open areas, wide corridors: few free cells touch a blocked one)
//! octile jump point search wins by far: its scans cross the open space in a few word
//! operations, and the octile bound is close to the true cost there. In clutter and mazes
//! (most free cells touch a blocked one) the octile bound falls short by a tenth of the
//! path and forces hundreds of thousands of expansions; the bound of the breadth-first
//! move count ([`Heuristic::Bfs`]) removes them. The threshold between the two was measured
//! on the MovingAI maps and random grids (`docs/search.md`). Both choices are exact, so the
//! threshold only decides speed, never the cost of the path.

use super::options::{AStarOptions, Heuristic, Method};
use super::scan_maps::pack8;

/// A map is cluttered when at least `EDGE_NUM / EDGE_DEN` (a quarter) of its free cells
/// have a blocked 8-neighbour. On the measured maps (`docs/search.md`) the open ones have
/// at most 0.13 and the cluttered ones at least 0.33.
pub const EDGE_NUM: u64 = 1;
/// See [`EDGE_NUM`].
pub const EDGE_DEN: u64 = 4;

/// How open a grid is: its free cells, and those of them with a blocked 8-neighbour
/// (cells beyond the grid's border do not count as blocked: an empty grid is open).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Openness {
    /// Free cells.
    pub free: u64,
    /// Free cells with at least one blocked cell among their 8 neighbours.
    pub edge: u64,
}

impl Openness {
    /// Counts a padded free map `free` (`rows x cols` padded cells, 1 = free, a border of
    /// padding), 64 cells per word operation.
    pub(crate) fn count(free: &[u8], rows: usize, cols: usize) -> Self {
        let mut counts = Self { free: 0, edge: 0 };
        if rows < 3 || cols < 3 {
            return counts;
        }
        let words = cols.div_ceil(64);
        // The grid's own cells (the padding columns 0 and cols - 1 excepted), per word.
        let inside: Vec<u64> = (0..words)
            .map(|k| {
                let bit = |c: usize| u64::from(c >= 1 && c + 1 < cols) << (c - 64 * k);
                (64 * k..(64 * k + 64).min(cols)).fold(0, |w, c| w | bit(c))
            })
            .collect();
        // Row `r` as bits, the padding read as free.
        let pack = |r: usize, out: &mut Vec<u64>| {
            out.clear();
            if r == 0 || r + 1 == rows {
                out.extend(inside.iter().map(|_| u64::MAX));
                return;
            }
            out.extend(
                free[r * cols..(r + 1) * cols]
                    .chunks(64)
                    .zip(&inside)
                    .map(|(cells, &inner)| {
                        let bits = cells
                            .chunks(8)
                            .enumerate()
                            .fold(0, |w, (k, eight)| w | pack8(eight) << (8 * k));
                        bits | !inner
                    }),
            );
        };
        let (mut up, mut here, mut down) = (Vec::with_capacity(words), Vec::new(), Vec::new());
        let mut v = vec![0u64; words];
        pack(0, &mut up);
        pack(1, &mut here);
        for r in 1..rows - 1 {
            pack(r + 1, &mut down);
            // Free columns of the 3 x 1 block around each cell, then of the 3 x 3 block.
            for k in 0..words {
                v[k] = up[k] & here[k] & down[k];
            }
            for k in 0..words {
                let west = v[k] << 1 | if k > 0 { v[k - 1] >> 63 } else { u64::MAX >> 63 };
                let east = v[k] >> 1 | if k + 1 < words { v[k + 1] << 63 } else { 1 << 63 };
                let open = v[k] & west & east;
                let cells = here[k] & inside[k];
                counts.free += u64::from(cells.count_ones());
                counts.edge += u64::from((cells & !open).count_ones());
            }
            std::mem::swap(&mut up, &mut here);
            std::mem::swap(&mut here, &mut down);
        }
        counts
    }

    /// Whether the map counts as cluttered (see [`EDGE_NUM`]).
    pub fn cluttered(self) -> bool {
        self.free > 0 && self.edge * EDGE_DEN >= self.free * EDGE_NUM
    }
}

/// The heuristic and method that `options` ask for on a map of `openness`: what they name,
/// with each `Auto` replaced by the fastest choice for the map. Plain A* when corners may
/// be cut (jump point search has no such variant).
pub(crate) fn resolve(options: AStarOptions, openness: Openness) -> (Heuristic, Method) {
    let cluttered = openness.cluttered();
    let heuristic = match options.heuristic {
        Heuristic::Auto if cluttered => Heuristic::Bfs,
        Heuristic::Auto => Heuristic::Octile,
        h => h,
    };
    // Jump point search on both kinds of map: with the bfs bound neither method was
    // faster throughout on the cluttered maps measured (the count dominates both).
    let method = match options.method {
        Method::Auto if options.allow_corner_cutting => Method::AStar,
        Method::Auto => Method::JumpPoint,
        m => m,
    };
    (heuristic, method)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Lcg;

    /// The word count equals a cell-by-cell count on random padded maps, narrow and wide
    /// (words cut across), sparse and dense.
    #[test]
    fn openness_counts_what_a_plain_loop_counts() {
        let mut rng = Lcg::new(21);
        let mut next = || rng.index();
        for round in 0..200 {
            let (rows, cols) = (1 + next() % 30, 1 + next() % 200);
            let density = [0, 2, 10, 40, 90][round % 5];
            let (h, w) = (rows + 2, cols + 2);
            let mut free = vec![0u8; h * w];
            for r in 1..=rows {
                for c in 1..=cols {
                    free[r * w + c] = u8::from(next() % 100 >= density);
                }
            }
            let mut want = Openness { free: 0, edge: 0 };
            // Off the grid counts as free.
            let at = |r: usize, c: usize| r == 0 || c == 0 || r > rows || c > cols || free[r * w + c] != 0;
            for r in 1..=rows {
                for c in 1..=cols {
                    if free[r * w + c] == 0 {
                        continue;
                    }
                    want.free += 1;
                    let open = (r - 1..=r + 1).all(|rr| (c - 1..=c + 1).all(|cc| at(rr, cc)));
                    want.edge += u64::from(!open);
                }
            }
            assert_eq!(Openness::count(&free, h, w), want, "round {round}");
        }
    }
}
