//! Criterion benchmarks of the core's hot loops, the Rust-side view of `benches/` (Python):
//! `cargo bench -p trinav-core`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use trinav_core::dwa::{plan, DwaConfig};
use trinav_core::{
    astar, AStarOptions, Bounds, Heuristic, Method, OccupancyGrid, Planner, UnicycleModel, World,
};

/// Deterministic uniform numbers in [0, 1).
fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn random_grid(n: usize, density: f64) -> OccupancyGrid {
    let mut rnd = lcg(1);
    let mut occ: Vec<bool> = (0..n * n).map(|_| rnd() < density).collect();
    for r in 0..3 {
        for c in 0..3 {
            occ[r * n + c] = false;
            occ[(n - 1 - r) * n + n - 1 - c] = false;
        }
    }
    OccupancyGrid::new(occ, n, n, 1.0, [0.0, 0.0]).expect("valid grid")
}

fn bench_astar(c: &mut Criterion) {
    let n = 1024;
    // Searches on a planner reuse its memory, as replanning on one grid does.
    let planner = Planner::new(random_grid(n, 0.2));
    let mut group = c.benchmark_group("astar-1024x1024-20pct");
    group.sample_size(20);
    for (name, method, heuristic) in [
        ("auto", Method::Auto, Heuristic::Auto),
        ("astar-octile", Method::AStar, Heuristic::Octile),
        ("astar-euclidean", Method::AStar, Heuristic::Euclidean),
        ("jps-octile", Method::JumpPoint, Heuristic::Octile),
        ("astar-bfs", Method::AStar, Heuristic::Bfs),
        ("jps-bfs", Method::JumpPoint, Heuristic::Bfs),
    ] {
        let opts = AStarOptions {
            heuristic,
            method,
            ..Default::default()
        };
        group.bench_function(name, |b| {
            b.iter(|| planner.astar((0, 0), (n - 1, n - 1), black_box(opts)))
        });
    }
    // The one-off function: the memory and the statistic of the choice built every time.
    group.bench_function("auto-one-off", |b| {
        b.iter(|| {
            astar(
                black_box(planner.grid()),
                (0, 0),
                (n - 1, n - 1),
                AStarOptions::default(),
            )
        })
    });
    group.finish();
}

fn bench_rollout(c: &mut Criterion) {
    let (m, steps) = (1000, 40);
    let mut rnd = lcg(5);
    let cmds: Vec<[f64; 2]> = (0..m * steps)
        .map(|_| [rnd() * 1.2 - 0.2, rnd() * 3.0 - 1.5])
        .collect();
    let model = UnicycleModel::default();
    let mut out = vec![[0.0; 5]; m * (steps + 1)];
    c.bench_function("rollout-1000x40", |b| {
        b.iter(|| {
            model.rollout_batch(
                &[[0.0, 0.0, 0.3, 0.2, 0.0]],
                black_box(&cmds),
                steps,
                0.05,
                &mut out,
            )
        })
    });
}

fn bench_dwa(c: &mut Criterion) {
    let mut group = c.benchmark_group("dwa-800x40");
    for n in [25usize, 100, 400] {
        let mut rnd = lcg(11);
        let half = (n as f64 * 12.0).sqrt() / 2.0;
        let mut circles = Vec::new();
        while circles.len() < n {
            let (x, y) = (rnd() * 2.0 * half - half, rnd() * 2.0 * half - half);
            if (x * x + y * y).sqrt() > 1.5 {
                circles.push([x, y, 0.2 + 0.3 * rnd()]);
            }
        }
        let bounds = Bounds::new(-half - 2.0, half + 2.0, -half - 2.0, half + 2.0).expect("bounds");
        let world = World::new(&circles, bounds).expect("world");
        let cfg = DwaConfig {
            n_v: 20,
            n_omega: 40,
            predict_time: 4.0,
            dt: 0.1,
            ..Default::default()
        };
        let model = UnicycleModel::default();
        let state = [0.0, 0.0, 0.3, 0.4, 0.0];
        group.bench_function(format!("{n}-circles"), |b| {
            b.iter(|| {
                plan(
                    &cfg,
                    &model,
                    black_box(&state),
                    [7.6, 2.4],
                    &world,
                    None,
                    &trinav_core::cancel::Never,
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_astar, bench_rollout, bench_dwa);
criterion_main!(benches);
