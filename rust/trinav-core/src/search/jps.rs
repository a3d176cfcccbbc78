//! Jump point search (JPS): A* that expands only *jump points* of an 8-connected grid with
//! uniform costs and no corner cutting (Harabor & Grastien 2011, with the pruning rules of
//! the no-corner-cutting variant). It returns a path of the same optimal cost as plain A*
//! while pushing far fewer cells through the open list; between consecutive jump points the
//! path is a straight or diagonal run, filled in cell by cell.
//!
//! Rules, for a move in direction `d` into cell `n` (no corner cutting):
//! - a diagonal step needs both cells it squeezes between to be free;
//! - straight arrival: `n + d` is natural; a perpendicular side `s` is *forced* when `n + s`
//!   is free but `n - d + s` is blocked, and then `n + s` and `n + s + d` are successors too;
//!   a cell with a forced side is a jump point;
//! - diagonal arrival: the two straight components and `d` itself are natural, nothing is
//!   forced; a cell is a jump point when a straight scan along either component finds one;
//! - the goal is always a jump point; the start generates all eight directions.
//!
//! The open list is plain A*'s (module `open_list`); successor directions
//! are tried in the order of [`MOVES`]. The Python twin does the same.
//!
//! Speed: where a straight scan stops depends on the map alone, so the grid's search
//! memory keeps it as bit maps (module `scan_maps`) and a scan of any length is a 64-cell
//! window and a bit count. Diagonal scans step cell by cell, each step running the two
//! straight scans.

use super::estimate::Estimate;
use super::open_list::OpenList;
use super::options::{GridPath, Heuristic, Method};
use super::scan_maps::{Along, ScanMaps, Way};
use super::scratch::{Scratch, SearchMemory, CLOSED_FLAG};
use super::steps::{rank, unrank, Divider, Steps, MOVES};
use crate::cancel::Every;
use crate::error::Result;
use crate::grid::{Cell, OccupancyGrid};

struct Scan<'a> {
    /// The padded free map (0: blocked).
    free: &'a [u8],
    /// Where straight scans stop.
    maps: &'a ScanMaps,
    w: isize,
    /// The goal's padded index, row and column.
    goal: usize,
    goal_at: (usize, usize),
}

impl Scan<'_> {
    #[inline]
    fn blocked(&self, p: isize) -> bool {
        self.free[p as usize] == 0
    }

    /// Straight scan from padded cell `p` at padded `at` along the unit move `(dr, dc)`:
    /// the first jump point and its distance in steps, or `None` when the scan runs into a
    /// blocked cell first (see [`ScanMaps`]).
    #[inline]
    fn straight(&self, p: isize, at: (usize, usize), (dr, dc): (isize, isize)) -> Option<(isize, u32)> {
        let (along, d, step) = if dr == 0 {
            (Along::Rows, dc, dc)
        } else {
            (Along::Cols, dr, dr * self.w)
        };
        let way = if d > 0 { Way::Ahead } else { Way::Behind };
        let m = self.maps.scan(at, along, way, self.goal_at)?;
        Some((p + step * m as isize, m))
    }

    /// Diagonal scan from `p` at padded `(row, col)` along `(dr, dc)`, one tick per step.
    fn diagonal(
        &self,
        p: isize,
        (row, col): (usize, usize),
        (dr, dc): (isize, isize),
        ticks: &mut Every,
    ) -> Result<Option<(isize, u32)>> {
        let (vert, horiz) = (dr * self.w, dc);
        let (mut n, mut at, mut k) = (p, (row as isize, col as isize), 0u32);
        loop {
            ticks.tick()?;
            if self.blocked(n + vert) || self.blocked(n + horiz) {
                return Ok(None);
            }
            n += vert + horiz;
            at = (at.0 + dr, at.1 + dc);
            k += 1;
            if self.blocked(n) {
                return Ok(None);
            }
            let cell = (at.0 as usize, at.1 as usize);
            if n as usize == self.goal
                || self.straight(n, cell, (dr, 0)).is_some()
                || self.straight(n, cell, (0, dc)).is_some()
            {
                return Ok(Some((n, k)));
            }
        }
    }

    /// Jump from `p` at padded `(row, col)` in direction `MOVES[k]`.
    #[inline]
    fn jump(
        &self,
        p: isize,
        at: (usize, usize),
        k: usize,
        ticks: &mut Every,
    ) -> Result<Option<(isize, u32)>> {
        let (dr, dc) = MOVES[k];
        if dr != 0 && dc != 0 {
            self.diagonal(p, at, (dr, dc), ticks)
        } else {
            Ok(self.straight(p, at, (dr, dc)))
        }
    }

    /// Bit set of the directions (indices into [`MOVES`]) to search from `n`, reached by a
    /// move along `MOVES[arrival]` (or `None` at the start).
    #[inline]
    fn successors(&self, n: isize, arrival: Option<usize>) -> u8 {
        let Some(a) = arrival else { return 0xff };
        let (dr, dc) = MOVES[a];
        let mut set = 1u8 << a;
        if dr != 0 && dc != 0 {
            set |= 1 << direction(dr, 0) | 1 << direction(0, dc);
        } else {
            let d = dr * self.w + dc;
            // Perpendicular unit moves (row, col) of a straight move.
            let sides = if dr == 0 {
                [(1, 0), (-1, 0)]
            } else {
                [(0, 1), (0, -1)]
            };
            for (sr, sc) in sides {
                let s = sr * self.w + sc;
                if !self.blocked(n + s) && self.blocked(n - d + s) {
                    set |= 1 << direction(sr, sc) | 1 << direction(sr + dr, sc + dc);
                }
            }
        }
        set
    }
}

/// Index into [`MOVES`] of the unit move `(dr, dc)`.
#[inline]
fn direction(dr: isize, dc: isize) -> usize {
    let t = ((dr + 1) * 3 + dc + 1) as usize;
    t - usize::from(t > 4)
}

/// Shortest path from `start` to `goal` (free cells inside `grid`) by jump point search
/// (no corner cutting) with `heuristic` (not `Auto`), in the arrays of `scratch` (taken
/// from `memory`, which belongs to `grid`, with parents): `Ok(None)` when there is none.
/// The move count of [`Heuristic::Bfs`] keeps to the region of `limit` first
/// (`Estimate::counted_within`); `kept` says whether it did.
///
/// # Errors
/// [`crate::Error::Interrupted`] when `ticks` says so (one tick per expansion and per
/// diagonal step, and per tile of the move count of [`Heuristic::Bfs`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn search(
    grid: &OccupancyGrid,
    memory: &SearchMemory,
    scratch: &mut Scratch,
    start: Cell,
    goal: Cell,
    heuristic: Heuristic,
    limit: Option<f64>,
    kept: &mut Option<f64>,
    ticks: &mut Every,
) -> Result<Option<GridPath>> {
    let w = grid.cols() + 2;
    let free = memory.free(grid);
    let maps = memory.scan_maps(grid);
    let pad = |(r, c): Cell| ((r + 1) * w + c + 1) as isize;
    let rows_of = Divider::new(w);
    let rc = |p: isize| {
        let (r, c) = rows_of.div_rem(p as usize);
        (r as isize - 1, c as isize - 1)
    };
    let (s, t) = (pad(start), pad(goal));
    // best: cost ranks (module `steps`; blocked cells marked); arrival: the direction a
    // jump point was reached in, plus CLOSED_FLAG once expanded; parent: the jump point it
    // was reached from.
    let Scratch {
        best,
        step: arrival,
        parent,
        touched,
        open: spare_open,
        moves,
    } = scratch;
    let heuristic = if heuristic == Heuristic::Auto {
        Heuristic::Octile
    } else {
        heuristic
    };
    let estimate = if heuristic == Heuristic::Bfs {
        // No estimate when the move count finds the start cut off: there is no path.
        let tiles = memory.free_tiles(grid);
        match Estimate::counted_within(tiles, moves, start, goal, false, limit, ticks)? {
            Some((estimate, within)) => {
                *kept = within;
                estimate
            }
            None => return Ok(None),
        }
    } else {
        Estimate::plain(heuristic, goal)
    };
    let f_of = |g: Steps, (r, c): (isize, isize)| estimate.f(g, r, c);
    best[s as usize] = rank(Steps::ZERO);
    touched.note(start.0 + 1, start.1 + 1);
    let extent = grid.rows().max(grid.cols());
    let f_start = f_of(Steps::ZERO, rc(s));
    let mut open = OpenList::restart(spare_open.take(), f_start, s as u32, 0, extent);
    let mut expanded = 0usize;

    let scan = Scan {
        free,
        maps,
        w: w as isize,
        goal: t as usize,
        goal_at: (goal.0 + 1, goal.1 + 1),
    };
    while let Some(entry) = open.pop() {
        let i = entry.cell as usize;
        let gi = Steps(entry.payload);
        if arrival[i] & CLOSED_FLAG != 0 {
            continue;
        }
        arrival[i] |= CLOSED_FLAG;
        expanded += 1;
        if i == t as usize {
            break;
        }
        ticks.tick()?;
        let at = rows_of.div_rem(i);
        let came = (i != s as usize).then_some((arrival[i] & !CLOSED_FLAG) as usize);
        let set = scan.successors(i as isize, came);
        let mut found = [(0isize, 0u32, 0usize); 8];
        let mut n_found = 0;
        for k in (0..8).filter(|k| set & (1 << k) != 0) {
            if let Some((j, steps)) = scan.jump(i as isize, at, k, ticks)? {
                found[n_found] = (j, steps, k);
                n_found += 1;
            }
        }
        for &(j, steps, k) in &found[..n_found] {
            let ju = j as usize;
            if arrival[ju] & CLOSED_FLAG != 0 {
                continue;
            }
            let (dr, dc) = MOVES[k];
            let step = if dr != 0 && dc != 0 {
                Steps::DIAGONAL
            } else {
                Steps::STRAIGHT
            };
            let ng = gi.plus(Steps::times(step, steps));
            if rank(ng) > best[ju] {
                best[ju] = rank(ng);
                parent[ju] = i as u32;
                arrival[ju] = k as u8;
                let (r, c) = rc(j);
                touched.note((r + 1) as usize, (c + 1) as usize);
                open.push(f_of(ng, (r, c)), j as u32, ng.0);
            }
        }
    }

    // Walk back through the jump points, filling each straight or diagonal run.
    let path = (arrival[t as usize] & CLOSED_FLAG != 0).then(|| {
        let mut cells = vec![goal];
        let mut cur = t;
        while cur != s {
            let p = parent[cur as usize] as isize;
            let ((r1, c1), (r0, c0)) = (rc(cur), rc(p));
            let (dr, dc) = ((r0 - r1).signum(), (c0 - c1).signum());
            let (mut r, mut c) = (r1, c1);
            while (r, c) != (r0, c0) {
                r += dr;
                c += dc;
                cells.push((r as usize, c as usize));
            }
            cur = p;
        }
        cells.reverse();
        GridPath {
            cells,
            cost: unrank(best[t as usize]) * grid.resolution(),
            expanded,
            heuristic,
            method: Method::JumpPoint,
        }
    });
    *spare_open = Some(open);
    Ok(path)
}
