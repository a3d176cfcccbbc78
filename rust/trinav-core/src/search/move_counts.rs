//! The fewest moves from every cell to the goal, by a breadth-first search on 8 x 8 tiles
//! of bits: the table behind [`Heuristic::Bfs`](super::options::Heuristic::Bfs).
//!
//! Why: a path of `s` straight and `d` diagonal steps makes `s + d >= K` moves, `K` the
//! fewest moves from its cell to the goal, and covers `s + 2d >= M`, `M` the Manhattan
//! distance (a step changes `|dr| + |dc|` by at most 1, a diagonal one by at most 2). So its
//! cost is at least the cheapest `s + sqrt2 d` meeting both: `K` when `K >= M`, else
//! `(2K - M) + (M - K) sqrt2`. In free space that is the octile distance; in clutter the
//! corner rule makes diagonal moves scarce, `K` grows, and the bound comes within a cell of
//! the true cost where the octile one falls short by a tenth of the path (on the 1024 x
//! 1024 grid with 20 % random blocks A* then expands about 2,400 cells, not 307,000).
//! `K` changes by at most one per step and `M` by at most one per straight step and two per
//! diagonal one, so the bound is consistent, and the searches stay exactly optimal.
//!
//! The price is the search itself, once per plan. Each level grows its frontier by one
//! move with shifts and masks, 64 cells (a tile of 8 x 8) at a time, and logs the cells it
//! reaches. Tiles, not 64 cells of a row: a frontier running down a column would cost a
//! row word per cell, a tile per eight. The search stops at the level that reaches the
//! start; a cell it did not reach is at least one move further, which is what the table
//! says of it.
//!
//! A count can keep to a [`Region`]: the cells where a path of a given cost can run
//! (its octile distances to both ends sum to at most that cost). Long queries otherwise
//! count the whole map; the region of a cost a little above the octile distance is a
//! fraction of it (see `estimate::Estimate::counted_within` for why the searches stay
//! exact).

use super::scan_maps::pack8;
use crate::cancel::Every;
use crate::error::Result;
use std::cell::RefCell;

/// Moves are counted up to this; a count above it reads as this (still a lower bound, and
/// still changing by at most one per step).
const CAP: u32 = u16::MAX as u32 - 1;

/// Bits of column 0 and column 7 of a tile (bit `8 * row + col`).
const COL0: u64 = 0x0101_0101_0101_0101;
const COL7: u64 = COL0 << 7;

/// A tile's cells each replaced by its neighbour's: the one to the west (`t` the tile,
/// `w` the tile to its west), east, north and south.
#[inline(always)]
fn from_west(t: u64, w: u64) -> u64 {
    (t << 1) & !COL0 | (w >> 7) & COL0
}
#[inline(always)]
fn from_east(t: u64, e: u64) -> u64 {
    (t >> 1) & !COL7 | (e << 7) & COL7
}
#[inline(always)]
fn from_north(t: u64, n: u64) -> u64 {
    t << 8 | n >> 56
}
#[inline(always)]
fn from_south(t: u64, s: u64) -> u64 {
    t >> 8 | s << 56
}

/// The free cells of a padded grid (one blocked cell around it, as in `scratch::padded_free`)
/// as 8 x 8 tiles: padded cell `(row, col)` is bit `8 * (row % 8) + col % 8` of tile
/// `(row / 8 + 1, col / 8 + 1)`. A ring of zero tiles goes around, so that every tile that
/// holds a free cell has all eight neighbours.
pub(crate) struct FreeTiles {
    tiles: Vec<u64>,
    /// Tiles per row of tiles.
    stride: usize,
}

impl FreeTiles {
    /// The free tiles of the padded free map `free` (`rows x cols` padded cells, 1 = free).
    pub(crate) fn new(free: &[u8], rows: usize, cols: usize) -> Self {
        let stride = cols.div_ceil(8) + 2;
        let mut tiles = vec![0u64; (rows.div_ceil(8) + 2) * stride];
        for (r, line) in free.chunks_exact(cols).enumerate() {
            let row = &mut tiles[(r / 8 + 1) * stride + 1..];
            for (tile, eight) in row.iter_mut().zip(line.chunks(8)) {
                *tile |= pack8(eight) << (8 * (r % 8));
            }
        }
        Self { tiles, stride }
    }

    /// Tile index and bit of padded cell `(row, col)`.
    #[inline]
    fn at(&self, (r, c): (usize, usize)) -> (usize, u64) {
        ((r / 8 + 1) * self.stride + c / 8 + 1, 1 << (8 * (r % 8) + c % 8))
    }
}

/// The working memory of the move counts of one search, reused between searches on a grid.
///
/// Why this layout: each level reads the eight tiles around every tile it computes; what
/// the search keeps of a tile sits in one place ([`Tile`]). The frontier is a list of
/// tiles, so a level costs what its frontier holds, whatever its shape. And the counts are
/// not written cell by cell (a million scattered writes on a 1024 x 1024 grid): each tile a
/// level reaches is logged once, and a cell's count is found when asked for, by walking
/// the log of its tile.
#[derive(Default)]
pub(crate) struct MoveScratch {
    /// Per tile of [`FreeTiles`] (same indices).
    tiles: Vec<Tile>,
    /// Added to levels in [`Tile::queued`], so that one search's marks mean nothing to the
    /// next.
    epoch: u32,
    /// Every tile a level reached, in order ([`Logged`]). The entries of level `l` start
    /// at `level_start[l]`; the last level's entries are the frontier.
    log: Vec<Logged>,
    level_start: Vec<u32>,
    /// The tiles the current level computes.
    queue: Vec<u32>,
    /// The tiles the search wrote, each once (for [`MoveScratch::clear`]).
    touched: Vec<u32>,
    /// The counts of the tiles read so far.
    decoded: Decoded,
}

/// The counts of each tile read, worked out from its log entries on its first read: the
/// searches read the tiles along their way, a small part of those the count reached.
#[derive(Default)]
struct Decoded {
    /// Per tile, its index in `counts`, or [`NIL`].
    index: Vec<u32>,
    counts: Vec<[u16; 64]>,
    /// The tiles with an index (for [`MoveScratch::clear`]).
    tiles: Vec<u32>,
}

/// One tile, 64 cells, and what the search keeps of it.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct Tile {
    /// Free cells not reached by the levels before the current one. Also what the corner
    /// rule reads: a free side cell reached at an earlier level is as good as blocked,
    /// since the cell past the corner is then one straight move from it, no later than
    /// through the corner.
    avail: u64,
    /// The frontier of even and odd levels.
    front: [u64; 2],
    /// The level (plus `epoch`) that last queued the tile, so that a level computes each
    /// tile once.
    queued: u32,
    /// The last log entry for the tile, or [`NIL`].
    head: u32,
}

/// Cells a level reached in one tile: the bits, the tile, and the entry before for the
/// same tile (or [`NIL`]).
#[derive(Clone, Copy)]
struct Logged {
    bits: u64,
    at: u32,
    prev: u32,
}

const NIL: u32 = u32::MAX;

/// The padded cells `n` with `octile(start, n) + octile(n, goal) <= limit` (cells): every
/// path of cost up to `limit` between the two lies inside.
pub(crate) struct Region {
    pub(crate) start: (usize, usize),
    pub(crate) goal: (usize, usize),
    pub(crate) limit: f64,
}

impl Region {
    fn octile(dr: usize, dc: usize) -> f64 {
        let (hi, lo) = (dr.max(dc), dr.min(dc));
        (hi - lo) as f64 + lo as f64 * std::f64::consts::SQRT_2
    }

    fn sum(&self, r: usize, c: usize) -> f64 {
        let (s, g) = (self.start, self.goal);
        Self::octile(r.abs_diff(s.0), c.abs_diff(s.1)) + Self::octile(r.abs_diff(g.0), c.abs_diff(g.1))
    }

    /// Bits of the 8 x 8 padded cells from `(r0, c0)` inside (bit `8 * row + col`).
    fn mask(&self, r0: usize, c0: usize) -> u64 {
        let (r7, c7) = (r0 + 7, c0 + 7);
        // The sum is convex: at most its largest corner value over the tile.
        if [(r0, c0), (r0, c7), (r7, c0), (r7, c7)]
            .iter()
            .all(|&(r, c)| self.sum(r, c) <= self.limit)
        {
            return u64::MAX;
        }
        let gap = |p: usize, lo: usize, hi: usize| if p < lo { lo - p } else { p.saturating_sub(hi) };
        let (s, g) = (self.start, self.goal);
        let low = Self::octile(gap(s.0, r0, r7), gap(s.1, c0, c7))
            + Self::octile(gap(g.0, r0, r7), gap(g.1, c0, c7));
        if low > self.limit {
            return 0;
        }
        let mut bits = 0u64;
        for dr in 0..8 {
            for dc in 0..8 {
                if self.sum(r0 + dr, c0 + dc) <= self.limit {
                    bits |= 1 << (8 * dr + dc);
                }
            }
        }
        bits
    }
}

/// The move counts of a finished breadth-first search, read by the searches' estimates.
pub(crate) struct MoveCounts<'a> {
    tiles: &'a [Tile],
    log: &'a [Logged],
    level_start: &'a [u32],
    decoded: RefCell<&'a mut Decoded>,
    free: &'a FreeTiles,
    /// What a cell not reached reads: one more than the last level searched.
    beyond: u32,
}

impl MoveCounts<'_> {
    /// A lower bound of the moves from padded cell `cell` to the goal (exact up to [`CAP`]
    /// for the cells the search reached).
    #[inline]
    pub(crate) fn at(&self, cell: (usize, usize)) -> u32 {
        let (at, bit) = self.free.at(cell);
        let mut decoded = self.decoded.borrow_mut();
        let mut k = decoded.index[at];
        if k == NIL {
            k = self.decode(&mut decoded, at);
        }
        u32::from(decoded.counts[k as usize][bit.trailing_zeros() as usize])
    }

    /// Works out the counts of tile `at` from its log entries; returns their index.
    #[cold]
    fn decode(&self, decoded: &mut Decoded, at: usize) -> u32 {
        let mut counts = [self.beyond as u16; 64];
        let mut e = self.tiles[at].head;
        while e != NIL {
            let logged = self.log[e as usize];
            // The level of entry e: the last level starting at or before it.
            let level = (self.level_start.partition_point(|&l| l <= e) - 1) as u32;
            let mut bits = logged.bits;
            while bits != 0 {
                counts[bits.trailing_zeros() as usize] = level.min(CAP) as u16;
                bits &= bits - 1;
            }
            e = logged.prev;
        }
        let k = decoded.counts.len() as u32;
        decoded.counts.push(counts);
        decoded.index[at] = k;
        decoded.tiles.push(at as u32);
        k
    }
}

impl MoveScratch {
    /// Counts the fewest moves from every cell to padded cell `goal` under the corner rule
    /// `cut` (as in [`super::options::AStarOptions::allow_corner_cutting`]), level by level
    /// until padded cell `start` is reached. `Ok(None)` when it cannot be: the frontier dies
    /// out first. The scratch must be cleared ([`MoveScratch::clear`]) before the next call,
    /// also after an error.
    ///
    /// # Errors
    /// [`crate::Error::Interrupted`] when `ticks` says so (one tick per tile computed).
    #[cfg(test)]
    pub(crate) fn count<'a>(
        &'a mut self,
        free: &'a FreeTiles,
        goal: (usize, usize),
        start: (usize, usize),
        cut: bool,
        ticks: &mut Every,
    ) -> Result<Option<MoveCounts<'a>>> {
        Ok(self
            .run(free, goal, start, cut, None, ticks)?
            .map(|level| self.view(free, level)))
    }

    /// The counts of the last [`MoveScratch::run`], which ended at `level`.
    pub(crate) fn view<'a>(&'a mut self, free: &'a FreeTiles, level: u32) -> MoveCounts<'a> {
        MoveCounts {
            tiles: &self.tiles,
            log: &self.log,
            level_start: &self.level_start,
            decoded: RefCell::new(&mut self.decoded),
            free,
            beyond: (level + 1).min(CAP),
        }
    }

    /// As [`MoveScratch::count`], over the free cells inside `region` only (all of them
    /// when `None`): the levels run (the start's count), or `None` when the start is not
    /// reached.
    pub(crate) fn run(
        &mut self,
        free: &FreeTiles,
        goal: (usize, usize),
        start: (usize, usize),
        cut: bool,
        region: Option<&Region>,
        ticks: &mut Every,
    ) -> Result<Option<u32>> {
        if self.tiles.len() != free.tiles.len() {
            let tile = |&avail: &u64| Tile {
                avail,
                front: [0, 0],
                queued: 0,
                head: NIL,
            };
            self.tiles = free.tiles.iter().map(tile).collect();
            self.decoded.index = vec![NIL; free.tiles.len()];
            self.epoch = 0;
        }
        // A search's levels are fewer than the grid's cells.
        if self.epoch as usize > (u32::MAX as usize).saturating_sub(2 * self.tiles.len() * 64) {
            self.tiles.iter_mut().for_each(|t| t.queued = 0);
            self.epoch = 0;
        }
        if let Some(region) = region {
            self.restrict(free, region);
        }
        let ((goal_at, goal_bit), (start_at, start_bit)) = (free.at(goal), free.at(start));
        self.tiles[goal_at].front[0] = goal_bit;
        self.log.push(Logged {
            bits: goal_bit,
            at: goal_at as u32,
            prev: NIL,
        });
        self.tiles[goal_at].head = 0;
        self.touched.push(goal_at as u32);
        self.level_start.push(0);
        self.tiles[goal_at].avail &= !goal_bit;
        let mut level = 0u32;
        let reached = loop {
            if self.tiles[start_at].avail & start_bit == 0 {
                break Ok(true);
            }
            if *self.level_start.last().unwrap_or(&0) as usize == self.log.len() {
                break Ok(false);
            }
            let done = match (level % 2, cut) {
                (0, false) => self.level::<0, false>(free.stride, level, ticks),
                (0, true) => self.level::<0, true>(free.stride, level, ticks),
                (_, false) => self.level::<1, false>(free.stride, level, ticks),
                (_, true) => self.level::<1, true>(free.stride, level, ticks),
            };
            level += 1;
            if let Err(e) = done {
                break Err(e);
            }
        };
        // Also after an interruption: the marks of its levels must mean nothing to the next
        // count (the clearing of the scratch leaves them).
        self.epoch += level + 1;
        Ok(reached?.then_some(level))
    }

    /// Clears the cells outside `region` from the tiles' `avail` (noting the tiles changed,
    /// for [`MoveScratch::clear`]).
    fn restrict(&mut self, free: &FreeTiles, region: &Region) {
        for (at, tile) in self.tiles.iter_mut().enumerate() {
            if tile.avail == 0 {
                continue;
            }
            let (tr, tc) = (at / free.stride, at % free.stride);
            let (r0, c0) = ((tr - 1) * 8, (tc - 1) * 8);
            let keep = region.mask(r0, c0);
            if keep != u64::MAX {
                tile.avail &= keep;
                // Nothing is logged yet (a run starts cleared): clear restores each once
                // or more, which is the same.
                self.touched.push(at as u32);
            }
        }
    }

    /// Level `level` of the search: the cells one move from frontier `NOW` (the last
    /// level's log entries) that were not reached before become frontier `1 - NOW` and the
    /// next level's entries; frontier `NOW` is cleared. An interruption leaves the level
    /// half done, for [`MoveScratch::clear`] to undo.
    fn level<const NOW: usize, const CUT: bool>(
        &mut self,
        stride: usize,
        level: u32,
        ticks: &mut Every,
    ) -> Result<()> {
        let then = 1 - NOW;
        let from = *self.level_start.last().unwrap_or(&0) as usize;
        let to = self.log.len();
        let mark = self.epoch + level + 1;
        let tiles = &mut self.tiles[..];
        // The tiles a move from the frontier may gain cells in: those where the frontier,
        // spread by one cell (its own tile) or carried over an edge (the neighbours), meets
        // free cells not yet reached. Most tiles beside the frontier have none left there,
        // and computing one costs far more than this test.
        let queue = &mut self.queue;
        queue.clear();
        const ROW0: u64 = 0xff;
        const ROW7: u64 = ROW0 << 56;
        for logged in &self.log[from..to] {
            let t = logged.at as usize;
            // Frontier tiles hold free cells, so they are inside the ring of zero tiles.
            assert!(t > stride && t + stride + 1 < tiles.len());
            let f = tiles[t].front[NOW];
            let across = from_west(f, 0) | f | from_east(f, 0);
            let down = from_north(f, 0) | f | from_south(f, 0);
            let a = |at: usize| tiles[at].avail;
            let near = [
                (t, (from_north(across, 0) | across | from_south(across, 0)) & a(t)),
                (t - stride, (across & ROW0) << 56 & a(t - stride)),
                (t + stride, (across & ROW7) >> 56 & a(t + stride)),
                (t - 1, (down & COL0) << 7 & a(t - 1)),
                (t + 1, (down & COL7) >> 7 & a(t + 1)),
                (t - stride - 1, f << 63 & a(t - stride - 1)),
                (t - stride + 1, (f >> 7 & 1) << 56 & a(t - stride + 1)),
                (t + stride - 1, (f >> 56 & 1) << 7 & a(t + stride - 1)),
                (t + stride + 1, f >> 63 & a(t + stride + 1)),
            ];
            for (at, meets) in near {
                if meets != 0 && tiles[at].queued != mark {
                    tiles[at].queued = mark;
                    queue.push(at as u32);
                }
            }
        }
        self.level_start.push(to as u32);
        for &at in queue.iter() {
            ticks.tick()?;
            let at = at as usize;
            let grown = grow::<NOW, CUT>(tiles, at, stride);
            let tile = &mut tiles[at];
            let new = grown & tile.avail;
            if new != 0 {
                tile.front[then] = new;
                if tile.head == NIL {
                    self.touched.push(at as u32);
                }
                self.log.push(Logged {
                    bits: new,
                    at: at as u32,
                    prev: tile.head,
                });
                tile.head = self.log.len() as u32 - 1;
            }
        }
        for logged in &self.log[from..to] {
            tiles[logged.at as usize].front[NOW] = 0;
        }
        // Only now: the corner rule of this level read the cells reached before it.
        for logged in &self.log[to..] {
            tiles[logged.at as usize].avail &= !logged.bits;
        }
        Ok(())
    }

    /// Undoes what the last [`MoveScratch::count`] wrote (`free`: the tiles it ran on).
    pub(crate) fn clear(&mut self, free: &FreeTiles) {
        for &at in &self.touched {
            let at = at as usize;
            let tile = &mut self.tiles[at];
            (tile.avail, tile.front, tile.head) = (free.tiles[at], [0, 0], NIL);
        }
        self.touched.clear();
        self.log.clear();
        self.level_start.clear();
        let decoded = &mut self.decoded;
        for &at in &decoded.tiles {
            decoded.index[at as usize] = NIL;
        }
        decoded.tiles.clear();
        decoded.counts.clear();
    }
}

/// The cells one move from frontier `NOW` into tile `at` (rows of tiles `stride` apart),
/// free or not, under the corner rule `CUT`.
#[inline(always)]
fn grow<const NOW: usize, const CUT: bool>(tiles: &[Tile], at: usize, stride: usize) -> u64 {
    assert!(at > stride && at + stride + 1 < tiles.len());
    // SAFETY: the assert above bounds every index below: rows at -+ stride, tiles -+ 1.
    let tile = |at: usize| unsafe { tiles.get_unchecked(at) };
    let f = |at: usize| tile(at).front[NOW];
    let a = |at: usize| tile(at).avail;
    let (up, down) = (at - stride, at + stride);
    // The frontier moved one column east and west, in this tile and those above and below.
    let east = |t: usize| from_west(f(t), f(t - 1));
    let west = |t: usize| from_east(f(t), f(t + 1));
    let (e, e_up, e_down) = (east(at), east(up), east(down));
    let (w, w_up, w_down) = (west(at), west(up), west(down));
    let (fc, fu, fd) = (f(at), f(up), f(down));
    let straight = from_north(fc, fu) | from_south(fc, fd) | e | w;
    // A diagonal move from (r -+ 1, c -+ 1) to (r, c) passes (r -+ 1, c) and (r, c -+ 1):
    // the first is the source row moved one column, the second this row.
    let (ac, au, ad) = (a(at), a(up), a(down));
    let vertical = |x: u64, x_up: u64, x_down: u64| from_north(x, x_up) | from_south(x, x_down);
    let (side_e, side_w) = (from_west(ac, a(at - 1)), from_east(ac, a(at + 1)));
    let diagonal = if CUT {
        vertical(e & ac, e_up & au, e_down & ad)
            | vertical(e, e_up, e_down) & side_e
            | vertical(w & ac, w_up & au, w_down & ad)
            | vertical(w, w_up, w_down) & side_w
    } else {
        vertical(e & ac, e_up & au, e_down & ad) & side_e | vertical(w & ac, w_up & au, w_down & ad) & side_w
    };
    straight | diagonal
}

/// The cheapest cost bound of the module docs for `moves` moves and Manhattan distance
/// `manhattan`, as straight and diagonal step counts. `moves` is at least half of
/// `manhattan` (a move covers at most two; the callers pass at least the Chebyshev
/// distance).
#[inline]
pub(crate) fn bound(moves: u32, manhattan: u32) -> (u32, u32) {
    if moves >= manhattan {
        (moves, 0)
    } else {
        (2 * moves - manhattan, manhattan - moves)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cancel::Never;
    use crate::test_rng::Lcg;
    use std::collections::VecDeque;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Moves from every cell to `goal` by a plain breadth-first search over cells (padded
    /// map `free`, `cols` padded columns), `None` where unreachable.
    fn reference(free: &[u8], cols: usize, goal: usize, cut: bool) -> Vec<Option<u32>> {
        let mut dist = vec![None; free.len()];
        dist[goal] = Some(0);
        let mut queue = VecDeque::from([goal]);
        while let Some(i) = queue.pop_front() {
            let (r, c) = ((i / cols) as isize, (i % cols) as isize);
            for dr in -1..=1isize {
                for dc in -1..=1isize {
                    let at = |r: isize, c: isize| r as usize * cols + c as usize;
                    let j = at(r + dr, c + dc);
                    if (dr, dc) == (0, 0) || free[j] == 0 || dist[j].is_some() {
                        continue;
                    }
                    if dr != 0 && dc != 0 {
                        let (a, b) = (free[at(r + dr, c)] != 0, free[at(r, c + dc)] != 0);
                        if !(if cut { a || b } else { a && b }) {
                            continue;
                        }
                    }
                    dist[j] = Some(dist[i].unwrap() + 1);
                    queue.push_back(j);
                }
            }
        }
        dist
    }

    /// The tile search counts what a cell-by-cell search counts, up to the level that
    /// reaches the start, and one more than that level elsewhere; it reports the start
    /// cut off exactly when it is. Random maps of 1 % to 60 % blocks, sides 1 to 40 (tiles
    /// of 8 cut across), both corner rules, the scratch reused throughout.
    #[test]
    fn counts_equal_a_plain_breadth_first_search() {
        let mut rng = Lcg::new(11);
        let mut next = || rng.index();
        for round in 0..300 {
            let (rows, cols) = (1 + next() % 40, 1 + next() % 40);
            let density = [1, 10, 30, 45, 60][round % 5];
            let (w, h) = (cols + 2, rows + 2);
            let mut free = vec![0u8; w * h];
            for r in 1..=rows {
                for c in 1..=cols {
                    free[r * w + c] = u8::from(next() % 100 >= density);
                }
            }
            let cut = round % 2 == 1;
            let tiles = FreeTiles::new(&free, h, w);
            // A scratch serves one map (as it does one grid), for several searches.
            let mut scratch = MoveScratch::default();
            for _ in 0..3 {
                let mut pick = || (1 + next() % rows, 1 + next() % cols);
                let (goal, start) = (pick(), pick());
                if free[goal.0 * w + goal.1] == 0 || free[start.0 * w + start.1] == 0 {
                    continue;
                }
                // An interrupted count first, now and then: it must leave nothing behind.
                if next() % 2 == 0 {
                    let calls = AtomicUsize::new(0);
                    let stop_at = next() % 4;
                    let cancel = || calls.fetch_add(1, Ordering::Relaxed) >= stop_at;
                    let other = (1 + next() % rows, 1 + next() % cols);
                    let period = 1 + (next() % 3) as u32;
                    if free[other.0 * w + other.1] != 0 {
                        let mut ticks = Every::new(&cancel, period);
                        let out = scratch.count(&tiles, other, start, cut, &mut ticks);
                        assert!(matches!(out, Ok(_) | Err(crate::Error::Interrupted)));
                        scratch.clear(&tiles);
                    }
                }
                let want = reference(&free, w, goal.0 * w + goal.1, cut);
                let start_moves = want[start.0 * w + start.1];
                match scratch
                    .count(&tiles, goal, start, cut, &mut Every::new(&Never, 1))
                    .unwrap()
                {
                    None => assert_eq!(start_moves, None, "round {round}: start reachable"),
                    Some(counts) => {
                        let last = start_moves.expect("start unreachable but counted");
                        for (j, &d) in want.iter().enumerate() {
                            let expect = match d {
                                Some(d) if d <= last => d,
                                _ => last + 1,
                            };
                            assert_eq!(counts.at((j / w, j % w)), expect, "round {round}, cell {j}");
                        }
                    }
                }
                scratch.clear(&tiles);
            }
        }
    }

    #[test]
    fn bound_is_the_cheapest_step_mix() {
        // Brute force over step mixes: s straight and d diagonal steps with s + d >= k and
        // s + 2d >= m, the cheapest s + sqrt2 d.
        for m in 0..30u32 {
            for k in m.div_ceil(2)..40 {
                let (s, d) = bound(k, m);
                assert!(s + d >= k && s + 2 * d >= m);
                let cost = |s: u32, d: u32| f64::from(s) + f64::from(d) * std::f64::consts::SQRT_2;
                let best = (0..60)
                    .flat_map(|d| (0..60).map(move |s| (s, d)))
                    .filter(|&(s, d)| s + d >= k && s + 2 * d >= m)
                    .map(|(s, d)| cost(s, d))
                    .fold(f64::INFINITY, f64::min);
                assert!((cost(s, d) - best).abs() < 1e-9, "k {k}, m {m}");
            }
        }
    }
}
