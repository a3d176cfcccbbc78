//! Working memory of the grid searches (modules `astar` and `jps`), kept per grid by a
//! [`super::Planner`].

use super::choice::Openness;
use super::move_counts::{FreeTiles, MoveScratch};
use super::open_list::OpenList;
use super::scan_maps::ScanMaps;
use super::steps::{BLOCKED, UNREACHED};
use crate::grid::OccupancyGrid;
use std::sync::{Mutex, OnceLock};

/// The grid as a padded array of 0 (blocked) and 1 (free), one blocked cell of padding on
/// every side so that neighbours need no bounds test; its row stride is `cols + 2`.
fn padded_free(grid: &OccupancyGrid) -> Vec<u8> {
    let (rows, cols) = (grid.rows(), grid.cols());
    let w = cols + 2;
    let mut free = vec![0u8; (rows + 2) * w];
    for (r, line) in grid.occupied().chunks_exact(cols).enumerate() {
        let row = &mut free[(r + 1) * w + 1..(r + 1) * w + 1 + cols];
        for (f, &o) in row.iter_mut().zip(line) {
            *f = u8::from(!o);
        }
    }
    free
}

/// Memory that searches on one grid reuse, kept beside the grid (never shared between
/// grids; every method takes that grid): the padded free map, built on first use, what
/// the searches derive from it, and the arrays and open list of a finished search, handed
/// back cleared. One search at a time borrows the arrays; a search that finds them taken
/// allocates its own.
///
/// Why: fresh arrays are fresh pages, and mapping them cost about a quarter of a search on
/// a 1024 x 1024 grid. Planning again on the same grid, as a navigator replanning does,
/// now maps none. The price is that a grid keeps about 10 bytes per cell once planned on
/// (about 15 after a jump point search, which adds its scan maps: 6 bits per cell; 2 to 7
/// more after a search with the `bfs` heuristic, for its tiles and the log of its count).
#[derive(Default)]
pub(crate) struct SearchMemory {
    free: OnceLock<Vec<u8>>,
    /// The statistic the automatic choice reads.
    openness: OnceLock<Openness>,
    /// Where straight scans stop (jump point search only).
    scan_maps: OnceLock<ScanMaps>,
    /// The free cells as bits (the `bfs` heuristic only).
    free_tiles: OnceLock<FreeTiles>,
    spare: Mutex<Option<Scratch>>,
}

/// The arrays of one search, one entry per padded cell: `best`, cost ranks (module
/// `steps`, with blocked cells marked `BLOCKED` once and for all); `step`, the move that reached the
/// cell (jump point search adds [`CLOSED_FLAG`]); `parent`, the jump point it came from
/// (jump point search only, else empty). Between searches `best` holds only `UNREACHED`
/// and `BLOCKED` and `step` is all zero; `parent` is read only where `best` was written.
pub(crate) struct Scratch {
    pub(crate) best: Vec<u64>,
    pub(crate) step: Vec<u8>,
    pub(crate) parent: Vec<u32>,
    /// Where `best` and `step` were written, so that only that is cleared.
    pub(crate) touched: Touched,
    /// The open list of the last search, for its buffers.
    pub(crate) open: Option<OpenList>,
    /// The breadth-first search of the `bfs` heuristic (empty until one runs).
    pub(crate) moves: MoveScratch,
}

/// The written span `(first, last)` of columns of each padded row.
///
/// Why per row and not one index range: clearing memory the search never touched would map
/// its pages, and a corner-to-corner search touches every row but not every column.
pub(crate) struct Touched(Vec<(u32, u32)>);

impl Touched {
    const NONE: (u32, u32) = (u32::MAX, 0);

    fn new(rows: usize) -> Self {
        Self(vec![Self::NONE; rows])
    }

    /// Notes a write at padded `(row, col)`.
    #[inline]
    pub(crate) fn note(&mut self, row: usize, col: usize) {
        let span = &mut self.0[row];
        *span = (span.0.min(col as u32), span.1.max(col as u32));
    }

    /// Resets the written parts of `best` (from the free map `free`) and `step` (row
    /// stride `w`) and forgets them.
    fn clear(&mut self, best: &mut [u64], step: &mut [u8], free: &[u8], w: usize) {
        for (row, span) in self.0.iter_mut().enumerate() {
            if span.0 <= span.1 {
                let cells = row * w + span.0 as usize..=row * w + span.1 as usize;
                for (b, &f) in best[cells.clone()].iter_mut().zip(&free[cells.clone()]) {
                    *b = blank(f);
                }
                step[cells].fill(0);
                *span = Self::NONE;
            }
        }
    }
}

/// Marks a closed cell in [`Scratch::step`] (jump point search).
pub(crate) const CLOSED_FLAG: u8 = 8;

impl SearchMemory {
    /// The padded free map of `grid` (this memory's grid).
    pub(crate) fn free(&self, grid: &OccupancyGrid) -> &[u8] {
        self.free.get_or_init(|| padded_free(grid))
    }

    /// How open `grid` is, counted once.
    pub(crate) fn openness(&self, grid: &OccupancyGrid) -> Openness {
        *self
            .openness
            .get_or_init(|| Openness::count(self.free(grid), grid.rows() + 2, grid.cols() + 2))
    }

    /// The stop maps of the straight scans of jump point search on `grid`.
    pub(crate) fn scan_maps(&self, grid: &OccupancyGrid) -> &ScanMaps {
        self.scan_maps
            .get_or_init(|| ScanMaps::new(self.free(grid), grid.rows() + 2, grid.cols() + 2))
    }

    /// The free cells of `grid` as tiles of bits, for the move counts of the `bfs`
    /// heuristic.
    pub(crate) fn free_tiles(&self, grid: &OccupancyGrid) -> &FreeTiles {
        self.free_tiles
            .get_or_init(|| FreeTiles::new(self.free(grid), grid.rows() + 2, grid.cols() + 2))
    }

    /// Cleared arrays for `grid` (this memory's grid), with `parent` if `with_parent`: the
    /// spare ones if any, else new ones.
    pub(crate) fn take(&self, grid: &OccupancyGrid, with_parent: bool) -> Scratch {
        let (rows, len) = (grid.rows() + 2, (grid.rows() + 2) * (grid.cols() + 2));
        // A poisoned lock only means a search panicked; the spare is then simply not used.
        let spare = self.spare.lock().ok().and_then(|mut s| s.take());
        let mut scratch = spare.unwrap_or_else(|| Scratch {
            best: self.free(grid).iter().map(|&f| blank(f)).collect(),
            step: vec![0; len],
            parent: Vec::new(),
            touched: Touched::new(rows),
            open: None,
            moves: MoveScratch::default(),
        });
        if with_parent && scratch.parent.is_empty() {
            scratch.parent = vec![0; len];
        }
        scratch
    }

    /// Keeps `scratch` for the next search on `grid`, after clearing what it wrote.
    pub(crate) fn give(&self, grid: &OccupancyGrid, mut scratch: Scratch) {
        let Scratch {
            best,
            step,
            touched,
            moves,
            ..
        } = &mut scratch;
        touched.clear(best, step, self.free(grid), grid.cols() + 2);
        if let Some(tiles) = self.free_tiles.get() {
            moves.clear(tiles);
        }
        if let Ok(mut spare) = self.spare.lock() {
            *spare = Some(scratch);
        }
    }
}

impl std::fmt::Debug for SearchMemory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SearchMemory")
    }
}

/// The `best` entry of a cell with free flag `free` before any search: `UNREACHED` if
/// free, `BLOCKED` if not.
#[inline]
fn blank(free: u8) -> u64 {
    if free != 0 {
        UNREACHED
    } else {
        BLOCKED
    }
}
