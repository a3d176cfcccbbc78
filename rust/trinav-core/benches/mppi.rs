//! Criterion benchmarks of one MPPI cycle (1000 samples x 40 steps) on the forest of
//! `benches/bench_mppi.py`: `cargo bench -p trinav-core --bench mppi`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use trinav_core::cancel::Never;
use trinav_core::mppi::{plan, sample_noise, MppiConfig, MppiPlanner, Noise};
use trinav_core::{Bounds, UnicycleModel, World};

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

/// `n` circles (r 0.2..0.5 m) around a free centre, 12 m^2 per circle.
fn forest(n: usize) -> World {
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
    World::new(&circles, bounds).expect("world")
}

fn bench_mppi(c: &mut Criterion) {
    let cfg = MppiConfig::default();
    let model = UnicycleModel::default();
    let state = [0.0, 0.0, 0.3, 0.4, 0.0];
    let goal = [8.0 * 0.3f64.cos(), 8.0 * 0.3f64.sin()];
    let path = [[0.0, 0.0], goal];
    let mut group = c.benchmark_group("mppi-1000x40");
    group.bench_function("noise", |b| b.iter(|| sample_noise(&cfg, &model, black_box(7))));
    for threads in [1usize, 2] {
        let mut planner = MppiPlanner::new(cfg.clone(), model, threads).expect("planner");
        group.bench_function(format!("noise-{threads}-threads"), |b| {
            b.iter(|| planner.noise(black_box(7)).len())
        });
    }
    for n in [25usize, 100] {
        let world = forest(n);
        let noise = sample_noise(&cfg, &model, 7).expect("noise");
        group.bench_function(format!("{n}-circles-hot-loop"), |b| {
            b.iter(|| {
                plan(
                    &cfg,
                    &model,
                    black_box(&state),
                    goal,
                    (&world).into(),
                    Some(&path),
                    None,
                    &noise,
                    &Never,
                )
            })
        });
        // A planner's cycle as the navigator runs it: noise drawn into its buffers.
        for threads in [1usize, 2] {
            let mut planner = MppiPlanner::new(cfg.clone(), model, threads).expect("planner");
            group.bench_function(format!("{n}-circles-cycle-{threads}-threads"), |b| {
                b.iter(|| {
                    let scene = (&world).into();
                    planner.plan(
                        &state,
                        goal,
                        scene,
                        Some(&path),
                        None,
                        Noise::Seed(black_box(7)),
                        &Never,
                    )
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_mppi);
criterion_main!(benches);
