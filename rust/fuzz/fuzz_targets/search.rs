//! Grids, searches, nearest free cells and path simplification from arbitrary bytes: sizes
//! up to 255 x 255, any resolution and origin (NaN, infinite, huge, tiny), any endpoints
//! (inside or not), every heuristic, method and corner rule, interruptions after any number
//! of checks, any epsilon. No call may panic; every answer must be right:
//! - a path runs from start to goal over free cells by legal moves (the corner rule), its
//!   cost is the recount of its steps, and that is the cost of an independent Dijkstra;
//! - no path exactly when that Dijkstra finds none; errors exactly for bad input;
//! - an interrupted search leaves the planner answering as a fresh one;
//! - simplified paths keep their ends, and every chord that replaces steps touches only
//!   free cells.

#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use std::collections::BinaryHeap;
use std::sync::atomic::{AtomicUsize, Ordering};
use trinav_core::search::{AStarOptions, Heuristic, Method, Planner, MOVES};
use trinav_core::{segment_is_free, simplify_cells, Error, OccupancyGrid};

#[derive(Debug, Arbitrary)]
struct Input {
    rows: u8,
    cols: u8,
    /// Occupancy bits (set: blocked), cycled over the cells (all free when empty).
    bits: Vec<u8>,
    resolution: f64,
    origin: (f64, f64),
    start: (u16, u16),
    goal: (u16, u16),
    heuristic: u8,
    method: u8,
    cut: bool,
    stop_after: u8,
    epsilon: f64,
    point: (f64, f64),
    extra_cells: Vec<(u16, u16)>,
}

const HEURISTICS: [Heuristic; 5] = [
    Heuristic::Auto,
    Heuristic::Euclidean,
    Heuristic::Octile,
    Heuristic::Zero,
    Heuristic::Bfs,
];
const METHODS: [Method; 3] = [Method::Auto, Method::AStar, Method::JumpPoint];

/// Dijkstra over the move graph (plain, independent of the core): the cost in cells, or
/// None when unreachable.
fn dijkstra(
    free: &dyn Fn(isize, isize) -> bool,
    rows: usize,
    cols: usize,
    s: (usize, usize),
    t: (usize, usize),
    cut: bool,
) -> Option<f64> {
    let mut dist = vec![f64::INFINITY; rows * cols];
    let mut heap = BinaryHeap::new();
    dist[s.0 * cols + s.1] = 0.0;
    heap.push((std::cmp::Reverse(0u64), s));
    while let Some((std::cmp::Reverse(key), (r, c))) = heap.pop() {
        let d = f64::from_bits(key);
        if d > dist[r * cols + c] {
            continue;
        }
        if (r, c) == t {
            return Some(d);
        }
        for &(dr, dc) in &MOVES {
            let (nr, nc) = (r as isize + dr, c as isize + dc);
            if !free(nr, nc) {
                continue;
            }
            let diag = dr != 0 && dc != 0;
            if diag {
                let (a, b) = (free(nr, c as isize), free(r as isize, nc));
                if !(if cut { a || b } else { a && b }) {
                    continue;
                }
            }
            let nd = d + if diag { std::f64::consts::SQRT_2 } else { 1.0 };
            let j = nr as usize * cols + nc as usize;
            if nd < dist[j] - 1e-9 {
                dist[j] = nd;
                heap.push((std::cmp::Reverse(nd.to_bits()), (nr as usize, nc as usize)));
            }
        }
    }
    None
}

fuzz_target!(|input: Input| {
    let (rows, cols) = (1 + input.rows as usize, 1 + input.cols as usize);
    let occupied: Vec<bool> = (0..rows * cols)
        .map(|i| {
            let bits = &input.bits;
            !bits.is_empty() && bits[(i / 8) % bits.len()] >> (i % 8) & 1 == 1
        })
        .collect();
    let grid = match OccupancyGrid::new(
        occupied.clone(),
        rows,
        cols,
        input.resolution,
        [input.origin.0, input.origin.1],
    ) {
        Ok(g) => g,
        Err(Error::InvalidInput(_)) => {
            let res_ok = input.resolution.is_finite() && input.resolution > 0.0;
            let origin_ok = input.origin.0.is_finite() && input.origin.1.is_finite();
            let far = [
                input.origin.0 + cols as f64 * input.resolution,
                input.origin.1 + rows as f64 * input.resolution,
            ];
            let longest = (rows * cols) as f64 * input.resolution * 2.0;
            let finite = far[0].is_finite() && far[1].is_finite() && longest.is_finite();
            assert!(!(res_ok && origin_ok && finite), "valid grid refused");
            return;
        }
        Err(e) => panic!("unexpected error {e}"),
    };
    let res = grid.resolution();
    let free = |r: isize, c: isize| {
        r >= 0
            && c >= 0
            && (r as usize) < rows
            && (c as usize) < cols
            && !occupied[r as usize * cols + c as usize]
    };
    let any_free = occupied.iter().any(|&o| !o);

    // Points: world_to_cell and nearest_free.
    let (x, y) = input.point;
    if let Some(cell) = grid.world_to_cell(x, y) {
        assert!(grid.contains(cell));
    }
    match grid.nearest_free(x, y) {
        Ok(Some(cell)) => assert!(grid.is_free(cell)),
        Ok(None) => assert!(!any_free),
        Err(Error::InvalidInput(_)) => {
            let u = (x - grid.origin()[0]) / res - 0.5;
            let v = (y - grid.origin()[1]) / res - 0.5;
            let limit = trinav_core::grid::MAX_POINT_CELLS;
            assert!(
                !(u.abs() <= limit && v.abs() <= limit),
                "a point within the limit refused"
            );
        }
        Err(e) => panic!("unexpected error {e}"),
    }

    // A search.
    let options = AStarOptions {
        heuristic: HEURISTICS[input.heuristic as usize % HEURISTICS.len()],
        method: METHODS[input.method as usize % METHODS.len()],
        allow_corner_cutting: input.cut,
    };
    let pick = |(r, c): (u16, u16)| (r as usize % (rows + 2), c as usize % (cols + 2));
    let (start, goal) = (pick(input.start), pick(input.goal));
    let planner = Planner::new(grid.clone());
    let asked = AtomicUsize::new(0);
    let stop_after = input.stop_after as usize;
    let cancel = || asked.fetch_add(1, Ordering::Relaxed) >= stop_after;
    let interrupted = planner.astar_with(start, goal, options, &cancel);
    let result = planner.astar(start, goal, options);
    // The planner answers as a fresh one after whatever the first search did.
    assert_eq!(result, Planner::new(grid.clone()).astar(start, goal, options));
    match &interrupted {
        Err(Error::Interrupted) | Ok(_) => {}
        Err(_) => assert_eq!(&interrupted, &result),
    }
    if let Ok(p) = &interrupted {
        assert_eq!(Ok(p), result.as_ref());
    }
    let inside = |(r, c): (usize, usize)| r < rows && c < cols;
    let (h, m) = planner.resolve(options);
    assert!(h != Heuristic::Auto && m != Method::Auto);
    match &result {
        Err(Error::InvalidInput(_)) => assert!(m == Method::JumpPoint && input.cut),
        Err(Error::OutOfGrid(_)) => assert!(!inside(start) || !inside(goal)),
        Err(Error::Occupied(_)) => assert!(!grid.is_free(start) || !grid.is_free(goal)),
        Err(Error::NoPath(_)) => assert!(dijkstra(&free, rows, cols, start, goal, input.cut).is_none()),
        Err(e) => panic!("unexpected error {e}"),
        Ok(path) => {
            assert_eq!((path.heuristic, path.method), (h, m));
            assert_eq!(path.cells.first(), Some(&start));
            assert_eq!(path.cells.last(), Some(&goal));
            let (mut straight, mut diagonal) = (0u32, 0u32);
            for w in path.cells.windows(2) {
                let (dr, dc) = (
                    w[1].0 as isize - w[0].0 as isize,
                    w[1].1 as isize - w[0].1 as isize,
                );
                assert!(dr.abs() <= 1 && dc.abs() <= 1 && (dr, dc) != (0, 0), "not a move");
                assert!(grid.is_free(w[1]), "an occupied cell");
                if dr != 0 && dc != 0 {
                    let (a, b) = (grid.is_free((w[1].0, w[0].1)), grid.is_free((w[0].0, w[1].1)));
                    assert!(if input.cut { a || b } else { a && b }, "a corner cut");
                    diagonal += 1;
                } else {
                    straight += 1;
                }
            }
            let cells = f64::from(straight) + f64::from(diagonal) * std::f64::consts::SQRT_2;
            // The cost is the recount times the resolution, the same float operations (so
            // also where the product is subnormal and has lost digits).
            assert!(
                (path.cost - cells * res).abs() <= 1e-12 * (cells * res),
                "cost {} vs recount {} (cells) at resolution {res}",
                path.cost,
                cells
            );
            let best =
                dijkstra(&free, rows, cols, start, goal, input.cut).expect("a path Dijkstra does not find");
            assert!(
                (cells - best).abs() <= 1e-9 * best.max(1.0),
                "not optimal: {cells} vs {best}"
            );

            // Simplification of the path.
            match simplify_cells(&grid, &path.cells, input.epsilon) {
                Ok(keep) => {
                    assert!(input.epsilon >= 0.0);
                    assert_eq!(keep.first(), Some(&0));
                    assert_eq!(keep.last(), Some(&(path.cells.len() - 1)));
                    for w in keep.windows(2) {
                        assert!(w[0] < w[1]);
                        // A step of the path itself may cut a corner (with corner cutting);
                        // a chord that replaces steps never does.
                        assert!(
                            w[1] == w[0] + 1 || segment_is_free(&grid, path.cells[w[0]], path.cells[w[1]]),
                            "an unsafe chord"
                        );
                    }
                }
                Err(Error::InvalidInput(_)) => assert!(!(input.epsilon >= 0.0)),
                Err(e) => panic!("unexpected error {e}"),
            }
        }
    }

    // Simplification of arbitrary cells (inside the grid or not).
    let cells: Vec<(usize, usize)> = input.extra_cells.iter().map(|&c| pick(c)).collect();
    match simplify_cells(&grid, &cells, input.epsilon) {
        Ok(keep) => {
            assert!(!cells.is_empty() && cells.iter().all(|&c| inside(c)));
            assert_eq!(keep.first(), Some(&0));
            assert_eq!(keep.last(), Some(&(cells.len() - 1)));
        }
        Err(Error::InvalidInput(_)) => {}
        Err(e) => panic!("unexpected error {e}"),
    }
});
