//! Times A* on a random grid: `cargo run --release --example astar_random -- 1024 0.2`.
use std::time::Instant;
use trinav_core::{astar, AStarOptions, Heuristic, Method, OccupancyGrid};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1024);
    let density: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.2);
    let mut seed = 1u64;
    let mut occ: Vec<bool> = (0..n * n)
        .map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed % 1_000_000) as f64 / 1e6 < density
        })
        .collect();
    for r in 0..3 {
        for c in 0..3 {
            occ[r * n + c] = false;
            occ[(n - 1 - r) * n + n - 1 - c] = false;
        }
    }
    let grid = OccupancyGrid::new(occ, n, n, 1.0, [0.0, 0.0]).unwrap();
    for (m, h) in [Method::AStar, Method::JumpPoint]
        .into_iter()
        .flat_map(|m| [(m, Heuristic::Euclidean), (m, Heuristic::Octile)])
    {
        if let Some(only) = args.get(3) {
            if !format!("{m:?} {h:?}").contains(only.as_str()) {
                continue;
            }
        }
        let t = Instant::now();
        let opts = AStarOptions {
            heuristic: h,
            method: m,
            ..Default::default()
        };
        let p = astar(&grid, (0, 0), (n - 1, n - 1), opts);
        let dt = t.elapsed();
        match p {
            Ok(p) => println!(
                "{m:?} {h:?}: {:.2} ms, cost {:.4}, expanded {}",
                dt.as_secs_f64() * 1e3,
                p.cost,
                p.expanded
            ),
            Err(e) => println!("{m:?} {h:?}: {e}"),
        }
    }
}
