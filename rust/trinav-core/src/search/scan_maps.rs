//! Where the straight scans of jump point search (module `jps`) stop, as bit maps, 64
//! cells to a word.
//!
//! A straight scan stops at the first cell that is blocked or has a forced side (a side
//! cell free there but blocked one step back). Both depend on the map only, not on the
//! search, so they are worked out once per grid and direction: one bit per cell, set where
//! a scan arriving in that direction stops. A scan is then one 64-cell window (plus the
//! goal's bit, the one stop that depends on the search) and one bit count, whatever its
//! length.
//!
//! Why: cell by cell, a scan's cost grows with its length and its end is a branch no
//! predictor can guess; on open maps the scans are long and were most of the search. The
//! price is six bits per cell (the two ways and the free cells, by rows and by columns),
//! kept with the grid's other search memory.

/// Bits by rows: bit `col % 64` of word `col / 64 + 1` of a row is cell `(row, col)`. Each
/// row has one zero word before and after, so that a 64-cell window of the [`StopRows`]
/// built from it, reaching past either end of a row, stays inside that row.
#[derive(Debug, Clone)]
struct BitRows {
    words: Vec<u64>,
    /// Words per row.
    stride: usize,
}

impl BitRows {
    fn zeros(rows: usize, cols: usize) -> Self {
        let stride = cols.div_ceil(64) + 2;
        Self {
            words: vec![0; rows * stride],
            stride,
        }
    }

    fn row(&self, row: usize) -> &[u64] {
        &self.words[row * self.stride..(row + 1) * self.stride]
    }
}

/// The stop maps of both ways along the rows of a map, laid out as [`BitRows`] but word by
/// word side by side with the free cells (`words[3 * k + way]`, `words[3 * k + 2]`), so that
/// a scan either way and the test whether it ended on a free cell read the same cache lines.
#[derive(Debug, Clone)]
struct StopRows {
    words: Vec<u64>,
    /// Words per row and way.
    stride: usize,
}

impl StopRows {
    /// Stops ahead, cells `col ..= col + 63` of `row`, cell `col + i` in bit `i`; `col` at
    /// most the row's length.
    #[inline]
    fn ahead(&self, row: usize, col: usize) -> u64 {
        self.window(row, col + 64, Way::Ahead)
    }

    /// Stops behind, cells `col - 63 ..= col` of `row`, cell `col - i` in bit `63 - i`;
    /// `col` below the row's length.
    #[inline]
    fn behind(&self, row: usize, col: usize) -> u64 {
        self.window(row, col + 1, Way::Behind)
    }

    /// The 64 bits of `row`'s map `way` from bit `bit` (the leading zero word included).
    #[inline]
    fn window(&self, row: usize, bit: usize, way: Way) -> u64 {
        let at = 3 * (row * self.stride + bit / 64) + way as usize;
        let pair = u128::from(self.words[at + 3]) << 64 | u128::from(self.words[at]);
        (pair >> (bit % 64)) as u64
    }

    /// Whether cell `(row, col)` is free.
    #[inline]
    fn free(&self, row: usize, col: usize) -> bool {
        self.words[3 * (row * self.stride + col / 64 + 1) + 2] >> (col % 64) & 1 != 0
    }
}

/// Eight cells of 0 (blocked) or 1 (free) as the low eight bits, cell `i` in bit `i`.
#[inline]
pub(crate) fn pack8(cells: &[u8]) -> u64 {
    let mut eight = [0u8; 8];
    eight[..cells.len()].copy_from_slice(cells);
    // Byte i (bit 8 i) times 2^(56 - 7 i) lands on bit 56 + i; no two products share a bit,
    // so nothing carries.
    u64::from_le_bytes(eight).wrapping_mul(0x0102_0408_1020_4080) >> 56
}

/// Transposes a 64 x 64 bit matrix in place: bit `c` of word `r` trades places with bit `r`
/// of word `c`, by swapping ever smaller off-diagonal blocks (32, 16, ... 1 wide).
fn transpose64(a: &mut [u64; 64]) {
    let mut width = 32;
    // Low `width` bits of every `2 * width`.
    let mut mask: u64 = 0x0000_0000_ffff_ffff;
    while width != 0 {
        for k in (0..64).filter(|k| k & width == 0) {
            // Bits [width, 2 width) of row k against bits [0, width) of row k + width.
            let t = (a[k] >> width ^ a[k + width]) & mask;
            a[k + width] ^= t;
            a[k] ^= t << width;
        }
        width >>= 1;
        mask ^= mask << width;
    }
}

/// Which way a straight scan runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Way {
    /// Towards higher columns (`Along::Rows`) or rows (`Along::Cols`).
    Ahead,
    /// Towards lower columns or rows.
    Behind,
}

/// Whether a straight scan runs along a row or along a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Along {
    Rows,
    Cols,
}

/// The stop maps of a padded free map (blocked border), for the four straight directions.
#[derive(Debug, Clone)]
pub(crate) struct ScanMaps {
    /// Indexed by [`Along`]; the maps of column scans are transposed (a column is a row).
    stops: [StopRows; 2],
}

impl ScanMaps {
    /// The stop maps of `free` (0: blocked), `rows` rows of `cols` cells, whose border
    /// cells are all blocked.
    pub(crate) fn new(free: &[u8], rows: usize, cols: usize) -> Self {
        // Free cells as bits, by rows, then by columns (64 x 64 blocks transposed).
        let mut by_row = BitRows::zeros(rows, cols);
        for (r, line) in free.chunks_exact(cols).enumerate() {
            let words = &mut by_row.words[r * by_row.stride + 1..];
            for (word, cells) in words.iter_mut().zip(line.chunks(64)) {
                *word = cells
                    .chunks(8)
                    .enumerate()
                    .fold(0, |w, (k, eight)| w | pack8(eight) << (8 * k));
            }
        }
        let mut by_col = BitRows::zeros(cols, rows);
        let mut block = [0u64; 64];
        for r0 in (0..rows).step_by(64) {
            for k in 0..cols.div_ceil(64) {
                for (i, word) in block.iter_mut().enumerate() {
                    *word = if r0 + i < rows {
                        by_row.row(r0 + i)[k + 1]
                    } else {
                        0
                    };
                }
                transpose64(&mut block);
                for (i, &word) in block.iter().enumerate().take(cols - 64 * k) {
                    by_col.words[(64 * k + i) * by_col.stride + r0 / 64 + 1] = word;
                }
            }
        }
        Self {
            stops: [Self::stops(&by_row), Self::stops(&by_col)],
        }
    }

    /// The stop maps of the rows of `free`. Rows without a row on both sides are the
    /// border, where no scan runs; they stop everywhere.
    fn stops(free: &BitRows) -> StopRows {
        let (n, rows) = (free.stride, free.words.len() / free.stride);
        let mut words = vec![u64::MAX; 3 * free.words.len()];
        for three in words.chunks_exact_mut(3) {
            three[2] = 0;
        }
        for r in 1..rows.saturating_sub(1) {
            let (up, here, down) = (free.row(r - 1), free.row(r), free.row(r + 1));
            for (k, three) in words[3 * r * n..3 * (r + 1) * n].chunks_exact_mut(3).enumerate() {
                let prev = |s: &[u64]| if k > 0 { s[k - 1] } else { 0 };
                let next = |s: &[u64]| if k + 1 < n { s[k + 1] } else { 0 };
                // Side free at a cell but blocked at the cell one step back: for a scan
                // ahead that is the cell before (bit i - 1), behind the cell after.
                let forced_ahead = |s: &[u64]| s[k] & !(s[k] << 1 | prev(s) >> 63);
                let forced_behind = |s: &[u64]| s[k] & !(s[k] >> 1 | next(s) << 63);
                three[Way::Ahead as usize] = !here[k] | forced_ahead(up) | forced_ahead(down);
                three[Way::Behind as usize] = !here[k] | forced_behind(up) | forced_behind(down);
                three[2] = here[k];
            }
        }
        StopRows { words, stride: n }
    }

    /// Straight scan from padded `(row, col)` (a free cell inside the border): the number
    /// of steps to the first jump point (a cell with a forced side, or the goal), or `None`
    /// when the scan runs into a blocked cell first. `along` and `way` give the direction,
    /// `goal` is the goal's padded `(row, col)`.
    #[inline]
    pub(crate) fn scan(
        &self,
        (row, col): (usize, usize),
        along: Along,
        way: Way,
        goal: (usize, usize),
    ) -> Option<u32> {
        // In a column map the column is the row and the row the position along it.
        let (line, at, goal_at) = match along {
            Along::Rows => (row, col, if goal.0 == row { goal.1 } else { usize::MAX }),
            Along::Cols => (col, row, if goal.1 == col { goal.0 } else { usize::MAX }),
        };
        let stops = &self.stops[along as usize];
        let mut done = 0;
        loop {
            // The goal as a bit of the window (a shift past 63 marks nothing: then the
            // mask of `g < 64` is zero).
            let stop = match way {
                Way::Ahead => {
                    let g = goal_at.wrapping_sub(at + done);
                    let goal = u64::from(g < 64) << (g % 64);
                    ((stops.ahead(line, at + done) | goal) & !1).trailing_zeros()
                }
                Way::Behind => {
                    let g = (at - done).wrapping_sub(goal_at);
                    let goal = u64::from(g < 64) << (63 - g % 64);
                    ((stops.behind(line, at - done) | goal) & !(1 << 63)).leading_zeros()
                }
            };
            if stop < 64 {
                let steps = done + stop as usize;
                let end = if way == Way::Ahead { at + steps } else { at - steps };
                return stops.free(line, end).then_some(steps as u32);
            }
            // No stop among the 63 cells past the start: the last becomes the next start.
            done += 63;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Lcg;

    /// Cell-by-cell scan of a 0/1 map with `cols` columns from `(row, col)` along the row by
    /// `step`: the steps to the first jump point, `None` if blocked first (the reference).
    fn slow_scan(
        free: &[u8],
        cols: usize,
        row: usize,
        col: usize,
        step: isize,
        goal: Option<usize>,
    ) -> Option<u32> {
        let at = |r: usize, c: isize| free[r * cols + c as usize] != 0;
        let (mut c, mut k) = (col as isize, 0);
        loop {
            c += step;
            k += 1;
            let forced = |r: usize| at(r, c) && !at(r, c - step);
            if !at(row, c) {
                return None;
            }
            if goal == Some(c as usize) || forced(row - 1) || forced(row + 1) {
                return Some(k);
            }
        }
    }

    #[test]
    fn transpose_and_pack() {
        let mut seed = 5u64;
        let mut m = [0u64; 64];
        for w in &mut m {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            *w = seed;
        }
        let mut t = m;
        transpose64(&mut t);
        for (r, c) in (0..64).flat_map(|r| (0..64).map(move |c| (r, c))) {
            assert_eq!(m[r] >> c & 1, t[c] >> r & 1);
        }
        assert_eq!(pack8(&[1, 0, 0, 1, 1]), 0b11001);
        assert_eq!(pack8(&[1; 8]), 0xff);
    }

    #[test]
    fn scans_match_cell_by_cell_scans() {
        let mut rng = Lcg::new(11);
        let mut next = || rng.index();
        for trial in 0..300 {
            let (rows, cols) = (3 + next() % 200, 3 + next() % 200);
            // Sparse maps make long scans that cross several windows.
            let density = [1, 10, 30, 60][trial % 4];
            let mut free: Vec<u8> = (0..rows * cols)
                .map(|_| u8::from(next() % 100 >= density))
                .collect();
            for r in 0..rows {
                for c in 0..cols {
                    if r == 0 || c == 0 || r == rows - 1 || c == cols - 1 {
                        free[r * cols + c] = 0;
                    }
                }
            }
            let maps = ScanMaps::new(&free, rows, cols);
            let transposed: Vec<u8> = (0..rows * cols)
                .map(|i| free[(i % rows) * cols + i / rows])
                .collect();
            for _ in 0..50 {
                let (r, c) = (1 + next() % (rows - 2), 1 + next() % (cols - 2));
                if free[r * cols + c] == 0 {
                    continue;
                }
                let goal = (1 + next() % (rows - 2), 1 + next() % (cols - 2));
                let in_row = (goal.0 == r).then_some(goal.1);
                let in_col = (goal.1 == c).then_some(goal.0);
                let cases = [
                    (Along::Rows, Way::Ahead, slow_scan(&free, cols, r, c, 1, in_row)),
                    (Along::Rows, Way::Behind, slow_scan(&free, cols, r, c, -1, in_row)),
                    (
                        Along::Cols,
                        Way::Ahead,
                        slow_scan(&transposed, rows, c, r, 1, in_col),
                    ),
                    (
                        Along::Cols,
                        Way::Behind,
                        slow_scan(&transposed, rows, c, r, -1, in_col),
                    ),
                ];
                for (along, way, want) in cases {
                    assert_eq!(
                        maps.scan((r, c), along, way, goal),
                        want,
                        "{along:?} {way:?} {r} {c} {goal:?}"
                    );
                }
            }
        }
    }
}
