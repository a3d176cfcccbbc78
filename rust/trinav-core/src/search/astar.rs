//! Plain A* on an 8-connected grid: every reached cell goes through the open list.
//!
//! Steps cost one cell (straight) or `sqrt 2` (diagonal); by default a diagonal step needs
//! both cells it squeezes between to be free (no corner cutting, the MovingAI
//! convention). With a consistent heuristic the first time a cell is expanded its cost is
//! optimal, so the path returned is a shortest path. Costs are exact step counts (module
//! `steps`): equal costs are equal bit for bit whatever the order of the steps, so ties
//! are real ties and the open list can bucket equal `f` values.
//!
//! Determinism: the open list pops the lowest `f` first and, among equal `f`, the entry
//! pushed last (module `open_list`). Neighbours are generated in the fixed order of
//! [`MOVES`]. The pure-Python twin follows the same rules and yields the same path.
//!
//! Speed: the search keeps one cost rank per cell (blocked cells carry a rank no step
//! beats) and the move that reached it, padded so no neighbour needs a bounds test, in
//! memory kept per grid (module `scratch`). Neighbours are judged eight at a time from
//! the 3 x 3 block around a cell, without a branch each; the per-neighbour branches of a
//! textbook loop are data-dependent on a random map, and their mispredictions were its
//! main cost.

use super::estimate::{plain_f, Estimate};
use super::open_list::OpenList;
use super::options::{GridPath, Heuristic, Method};
use super::scratch::{Scratch, SearchMemory, Touched};
use super::steps::{rank, unrank, Divider, Steps, BLOCKED, MOVES, UNREACHED};
use crate::cancel::Every;
use crate::error::Result;
use crate::grid::{Cell, OccupancyGrid};

/// Shortest path from `start` to `goal` (free cells inside `grid`) by plain A* with
/// `heuristic` (not `Auto`), corner cutting as `cut` says, in the arrays of `scratch`
/// (taken from `memory`, which belongs to `grid`): `Ok(None)` when there is none.
/// The move count of [`Heuristic::Bfs`] keeps to the region of `limit` first
/// (`Estimate::counted_within`); `kept` says whether it did.
///
/// # Errors
/// [`crate::Error::Interrupted`] when `ticks` says so (one tick per expansion, and per
/// tile of the move count of [`Heuristic::Bfs`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn search(
    grid: &OccupancyGrid,
    memory: &SearchMemory,
    scratch: &mut Scratch,
    start: Cell,
    goal: Cell,
    heuristic: Heuristic,
    cut: bool,
    limit: Option<f64>,
    kept: &mut Option<f64>,
    ticks: &mut Every,
) -> Result<Option<GridPath>> {
    let Scratch {
        best,
        step,
        touched,
        open,
        moves,
        ..
    } = scratch;
    let mut arrays = Arrays {
        best,
        parent: step,
        touched,
        open,
    };
    // One compiled search per heuristic and corner rule: both are fixed for a search, and
    // deciding them once per push or per expansion was a measurable share of the loop.
    let (gr, gc) = (goal.0 as isize, goal.1 as isize);
    let delta = move |r: isize, c: isize| ((r - gr).unsigned_abs(), (c - gc).unsigned_abs());
    macro_rules! run {
        ($f_of:expr) => {{
            if cut {
                run::<true, _>(grid, start, goal, &mut arrays, ticks, $f_of)
            } else {
                run::<false, _>(grid, start, goal, &mut arrays, ticks, $f_of)
            }
        }};
    }
    macro_rules! run_plain {
        ($h:expr) => {
            run!(move |g: Steps, r: isize, c: isize| {
                let (dr, dc) = delta(r, c);
                plain_f($h, g, dr, dc)
            })
        };
    }
    let path = match heuristic {
        Heuristic::Euclidean => run_plain!(Heuristic::Euclidean),
        Heuristic::Zero => run_plain!(Heuristic::Zero),
        Heuristic::Bfs => {
            let tiles = memory.free_tiles(grid);
            // No estimate when the move count finds the start cut off: there is no path.
            match Estimate::counted_within(tiles, moves, start, goal, cut, limit, ticks)? {
                Some((estimate, within)) => {
                    *kept = within;
                    run!(|g: Steps, r: isize, c: isize| estimate.f(g, r, c))
                }
                None => Ok(None),
            }
        }
        Heuristic::Octile | Heuristic::Auto => run_plain!(Heuristic::Octile),
    }?;
    Ok(path.map(|(cells, cost, expanded)| GridPath {
        cells,
        cost: cost * grid.resolution(),
        expanded,
        heuristic: if heuristic == Heuristic::Auto {
            Heuristic::Octile
        } else {
            heuristic
        },
        method: Method::AStar,
    }))
}

/// The arrays of a search borrowed from its [`Scratch`].
struct Arrays<'s> {
    best: &'s mut Vec<u64>,
    parent: &'s mut Vec<u8>,
    touched: &'s mut Touched,
    open: &'s mut Option<OpenList>,
}

/// Plain A* with corner cutting allowed or not (`CUT`) and the estimate `f_of(g, row,
/// col)` (cells) of a cell reached at cost `g`, in the arrays of `arrays`: the path's
/// cells, cost (cells) and expansions, or `None` when there is none.
fn run<const CUT: bool, F: Fn(Steps, isize, isize) -> f64>(
    grid: &OccupancyGrid,
    start: Cell,
    goal: Cell,
    arrays: &mut Arrays,
    ticks: &mut Every,
    f_of: F,
) -> Result<Option<(Vec<Cell>, f64, usize)>> {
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
        ticks.tick()?;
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
        (cells, unrank(best[t]), expanded)
    });
    **spare_open = Some(open);
    Ok(path)
}
