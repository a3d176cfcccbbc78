//! Tests of the public searches against independent solvers.

use super::*;
use crate::grid::from_art as grid;
use crate::test_rng::Lcg;
use std::f64::consts::SQRT_2;
use std::sync::atomic::{AtomicUsize, Ordering};

#[test]
fn open_grid_diagonal_is_octile() {
    let g = grid(&["....", "....", "...."]);
    for h in [
        Heuristic::Euclidean,
        Heuristic::Octile,
        Heuristic::Zero,
        Heuristic::Bfs,
    ] {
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
    assert!(matches!(astar(&g, (0, 0), (1, 1), opts), Err(Error::NoPath(_))));
}

#[test]
fn errors_name_the_cell() {
    let g = grid(&["..#", "###", "..."]);
    let e = astar(&g, (0, 0), (2, 2), AStarOptions::default()).unwrap_err();
    assert!(matches!(e, Error::NoPath(_)));
    let e = astar(&g, (0, 2), (2, 2), AStarOptions::default()).unwrap_err();
    assert!(matches!(e, Error::Occupied(ref m) if m.contains("(0, 2)")), "{e}");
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

/// A grid reuses its search memory: searches after others (and after a failed one) on
/// the same grid return what they return on a fresh copy.
#[test]
fn reused_search_memory_changes_nothing() {
    let g = grid(&[
        "......#...",
        ".####.#.#.",
        ".#....#.#.",
        ".#.####.#.",
        ".#......#.",
        ".########.",
        "..........",
    ]);
    let walled = grid(&["..#..", "..#..", "..#.."]);
    let queries = [
        ((0, 0), (4, 2)),
        ((6, 9), (0, 7)),
        ((2, 2), (6, 0)),
        ((0, 9), (0, 0)),
    ];
    let methods = [Method::AStar, Method::JumpPoint, Method::AStar];
    for (m, h) in methods
        .into_iter()
        .flat_map(|m| [Heuristic::Euclidean, Heuristic::Octile, Heuristic::Bfs].map(|h| (m, h)))
    {
        let opts = AStarOptions {
            heuristic: h,
            method: m,
            ..Default::default()
        };
        for (start, goal) in queries {
            let fresh = astar(&g.clone(), start, goal, opts).unwrap();
            assert_eq!(astar(&g, start, goal, opts).unwrap(), fresh);
            assert_eq!(astar(&g, start, goal, opts).unwrap(), fresh);
        }
        let fresh = astar(&walled.clone(), (0, 0), (2, 1), opts).unwrap();
        assert_eq!(astar(&walled, (0, 0), (2, 1), opts).unwrap(), fresh);
        assert!(matches!(
            astar(&walled, (0, 0), (2, 4), opts),
            Err(Error::NoPath(_))
        ));
        assert_eq!(astar(&walled, (0, 0), (2, 1), opts).unwrap(), fresh);
    }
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
    let mut rng = Lcg::new(7);
    let mut next = || rng.index();
    for _ in 0..300 {
        let (rows, cols) = (3 + next() % 12, 3 + next() % 12);
        let occ: Vec<bool> = (0..rows * cols).map(|_| next() % 100 < 30).collect();
        let mut occ = occ;
        occ[0] = false;
        let goal = rows * cols - 1;
        occ[goal] = false;
        let g = OccupancyGrid::new(occ, rows, cols, 1.0, [0.0, 0.0]).unwrap();
        let d = bellman_ford(&g, (0, 0));
        let combos = [Method::AStar, Method::JumpPoint].into_iter().flat_map(|m| {
            [
                Heuristic::Euclidean,
                Heuristic::Octile,
                Heuristic::Zero,
                Heuristic::Bfs,
            ]
            .map(|h| (m, h))
        });
        for (m, h) in combos {
            let opts = AStarOptions {
                heuristic: h,
                method: m,
                ..Default::default()
            };
            let r = astar(&g, (0, 0), (rows - 1, cols - 1), opts);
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
                    for w in p.cells.windows(2) {
                        let (dr, dc) = (
                            w[1].0 as isize - w[0].0 as isize,
                            w[1].1 as isize - w[0].1 as isize,
                        );
                        assert!(
                            dr.abs() <= 1 && dc.abs() <= 1 && (dr, dc) != (0, 0),
                            "{m:?}: not a move"
                        );
                        assert!(g.is_free(w[1]));
                        if dr != 0 && dc != 0 {
                            assert!(
                                g.is_free((w[0].0, w[1].1)) && g.is_free((w[1].0, w[0].1)),
                                "{m:?}: cut"
                            );
                        }
                    }
                }
                Err(Error::NoPath(_)) => assert!(d[goal].is_infinite()),
                Err(e) => panic!("{e}"),
            }
        }
    }
}

/// A grid of `rows x cols` cells, each blocked with probability `density` (seeded), the two
/// corners free.
fn random(rows: usize, cols: usize, density: f64, seed: u64) -> OccupancyGrid {
    let mut rng = Lcg::new(seed);
    let mut occ: Vec<bool> = (0..rows * cols).map(|_| rng.unit() < density).collect();
    occ[0] = false;
    occ[rows * cols - 1] = false;
    OccupancyGrid::new(occ, rows, cols, 1.0, [0.0, 0.0]).unwrap()
}

fn opts(heuristic: Heuristic, method: Method) -> AStarOptions {
    AStarOptions {
        heuristic,
        method,
        ..Default::default()
    }
}

/// The automatic choice: octile jump point search on open maps, the bfs bound on
/// cluttered ones, plain A* whenever corners may be cut; what is named is kept; the path
/// reports what ran, and costs what every other exact search costs.
#[test]
fn auto_resolves_by_openness() {
    let open = Planner::new(OccupancyGrid::new(vec![false; 40 * 30], 40, 30, 0.5, [0.0, 0.0]).unwrap());
    // Pillars on every other cell of every other row: all free cells touch one.
    let pillars = (0..41 * 31)
        .map(|i| (i / 31) % 2 == 1 && (i % 31) % 2 == 1)
        .collect();
    let cluttered = Planner::new(OccupancyGrid::new(pillars, 41, 31, 0.5, [0.0, 0.0]).unwrap());
    assert!(!open.openness().cluttered() && cluttered.openness().cluttered());
    let auto = AStarOptions::default();
    assert_eq!(open.resolve(auto), (Heuristic::Octile, Method::JumpPoint));
    let (h, _) = cluttered.resolve(auto);
    assert_eq!(h, Heuristic::Bfs);
    let cut = AStarOptions {
        allow_corner_cutting: true,
        ..auto
    };
    assert_eq!(open.resolve(cut).1, Method::AStar);
    assert_eq!(cluttered.resolve(cut), (Heuristic::Bfs, Method::AStar));
    let named = opts(Heuristic::Euclidean, Method::AStar);
    assert_eq!(open.resolve(named), (Heuristic::Euclidean, Method::AStar));
    assert_eq!(
        open.resolve(opts(Heuristic::Zero, Method::Auto)),
        (Heuristic::Zero, Method::JumpPoint)
    );
    for planner in [&open, &cluttered] {
        let (rows, cols) = (planner.grid().rows(), planner.grid().cols());
        let path = planner.astar((0, 0), (rows - 1, cols - 1), auto).unwrap();
        assert_eq!((path.heuristic, path.method), planner.resolve(auto));
        let plain = planner.astar((0, 0), (rows - 1, cols - 1), named).unwrap();
        assert_eq!(
            (plain.heuristic, plain.method),
            (Heuristic::Euclidean, Method::AStar)
        );
        assert!((path.cost - plain.cost).abs() < 1e-9);
        // The one-off function chooses the same.
        assert_eq!(
            astar(planner.grid(), (0, 0), (rows - 1, cols - 1), auto).unwrap(),
            path
        );
    }
    // Jump point search named with corner cutting is refused, never silently replaced.
    let jps_cut = AStarOptions {
        method: Method::JumpPoint,
        allow_corner_cutting: true,
        ..auto
    };
    assert!(matches!(
        open.astar((0, 0), (1, 1), jps_cut),
        Err(Error::InvalidInput(_))
    ));
}

/// Counts how often a search asks whether to stop, never stopping it.
struct Asked(AtomicUsize);

impl crate::cancel::Cancel for Asked {
    fn cancelled(&self) -> bool {
        self.0.fetch_add(1, Ordering::Relaxed);
        false
    }
}

/// Every long loop asks: plain A* (Dijkstra on an open grid: expansions), jump point search
/// (a blocked diagonal band makes it expand many jump points), and the move count of the
/// bfs bound (on an open grid A* then expands only the straight line along the border,
/// fewer cells than one period, while the count computes tens of thousands of tiles in the
/// band around it that can hold a path of 1.1 times its length). A cancel that says stop
/// ends each of them with `Error::Interrupted`, and the planner's next search returns what
/// a fresh planner returns.
#[test]
fn long_loops_ask_to_stop_and_stop() {
    let n = 600;
    let open = OccupancyGrid::new(vec![false; n * n], n, n, 1.0, [0.0, 0.0]).unwrap();
    let wide = OccupancyGrid::new(vec![false; 400 * 4 * n], 400, 4 * n, 1.0, [0.0, 0.0]).unwrap();
    let cases = [
        (open, opts(Heuristic::Zero, Method::AStar), (n - 1, n - 1)),
        (
            random(n, n, 0.3, 9),
            opts(Heuristic::Zero, Method::JumpPoint),
            (n - 1, n - 1),
        ),
        (wide, opts(Heuristic::Bfs, Method::AStar), (0, 4 * n - 1)),
    ];
    for (grid, options, goal) in cases {
        let planner = Planner::new(grid);
        let fresh = Planner::new(planner.grid().clone()).astar((0, 0), goal, options);
        if options.heuristic == Heuristic::Bfs {
            // Only the count can have asked: the A* expands about one row's worth.
            assert!(fresh.as_ref().unwrap().expanded < CHECK_PERIOD as usize);
        }
        let asked = Asked(AtomicUsize::new(0));
        assert_eq!(planner.astar_with((0, 0), goal, options, &asked), fresh);
        assert!(asked.0.load(Ordering::Relaxed) >= 2, "{options:?}");
        let stop = || true;
        assert_eq!(
            planner.astar_with((0, 0), goal, options, &stop),
            Err(Error::Interrupted)
        );
        assert_eq!(planner.astar((0, 0), goal, options), fresh, "{options:?}");
    }
}

/// The bfs bound's first count keeps to the cells where a path of 1.1 times the octile
/// distance can run, and a search whose path costs more runs again (module `estimate`):
/// the cost stays the optimum, on grids where the first region holds the optimal path and
/// where it does not (clutter of 5 % to 45 %, random ends, up to 48 x 48 cells so that
/// tiles and the region's edges cut across the grid).
#[test]
fn bfs_in_a_region_stays_optimal() {
    let mut rng = Lcg::new(29);
    let mut next = || rng.index();
    let mut checked = 0;
    for round in 0..400 {
        let (rows, cols) = (2 + next() % 47, 2 + next() % 47);
        let density = [5, 10, 20, 30, 45][round % 5];
        let occ: Vec<bool> = (0..rows * cols).map(|_| next() % 100 < density).collect();
        let g = OccupancyGrid::new(occ, rows, cols, 0.5, [0.0, 0.0]).unwrap();
        let (s, t) = ((next() % rows, next() % cols), (next() % rows, next() % cols));
        if !g.is_free(s) || !g.is_free(t) {
            continue;
        }
        let want = bellman_ford(&g, s)[g.index(t)];
        let planner = Planner::new(g);
        for method in [Method::AStar, Method::JumpPoint] {
            match planner.astar(s, t, opts(Heuristic::Bfs, method)) {
                Ok(p) => {
                    assert!((p.cost - 0.5 * want).abs() < 1e-9, "round {round}, {method:?}");
                    checked += 1;
                }
                Err(Error::NoPath(_)) => assert!(want.is_infinite(), "round {round}"),
                Err(e) => panic!("{e}"),
            }
        }
    }
    assert!(checked > 300, "{checked}");
}
