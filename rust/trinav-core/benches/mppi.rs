//! Criterion benchmarks of one MPPI cycle (1000 samples x 40 steps) on the forest of
//! `benches/bench_mppi.py`: `cargo bench -p trinav-core --bench mppi`. Group `mppi-1000x40`
//! measures wall time; `mppi-1000x40-thread-cpu` the one-thread cases again in the calling
//! thread's CPU time, which other processes on a shared machine disturb far less.

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;
use trinav_core::cancel::Never;
use trinav_core::mppi::{plan, sample_noise, MppiConfig, MppiPlanner, Noise};
use trinav_core::{UnicycleModel, World};

mod common;
use common::forest;

/// CPU time of the calling thread (`CLOCK_THREAD_CPUTIME_ID`).
struct ThreadCpu;

fn thread_cpu_now() -> Duration {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec to write; the clock exists on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    assert_eq!(rc, 0, "clock_gettime");
    Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
}

impl Measurement for ThreadCpu {
    type Intermediate = Duration;
    type Value = Duration;
    fn start(&self) -> Duration {
        thread_cpu_now()
    }
    fn end(&self, i: Duration) -> Duration {
        thread_cpu_now().saturating_sub(i)
    }
    fn add(&self, a: &Duration, b: &Duration) -> Duration {
        *a + *b
    }
    fn zero(&self) -> Duration {
        Duration::ZERO
    }
    fn to_f64(&self, v: &Duration) -> f64 {
        v.as_nanos() as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &Micros
    }
}

/// Values (ns) shown in microseconds of CPU time.
struct Micros;

impl ValueFormatter for Micros {
    fn scale_values(&self, _typical: f64, values: &mut [f64]) -> &'static str {
        values.iter_mut().for_each(|v| *v /= 1e3);
        "µs cpu"
    }
    fn scale_throughputs(&self, _typical: f64, _t: &Throughput, values: &mut [f64]) -> &'static str {
        self.scale_values(0.0, values)
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

/// The bench's robot: at the forest's centre at 0.4 m/s, heading 0.3 rad, towards a goal
/// 8 m ahead along a straight path: `(state, goal, path)`.
fn case() -> ([f64; 5], [f64; 2], [[f64; 2]; 2]) {
    let goal = [8.0 * 0.3f64.cos(), 8.0 * 0.3f64.sin()];
    ([0.0, 0.0, 0.3, 0.4, 0.0], goal, [[0.0, 0.0], goal])
}

/// Benches `planner`'s cycle from the bench's [`case`] in `world` with `noise`.
fn bench_cycle<M: Measurement>(
    group: &mut BenchmarkGroup<'_, M>,
    name: String,
    planner: &mut MppiPlanner,
    world: &World,
    noise: Noise<'_>,
) {
    let (state, goal, path) = case();
    group.bench_function(name, |b| {
        b.iter(|| {
            let noise = match noise {
                Noise::Seed(seed) => Noise::Seed(black_box(seed)),
                given => given,
            };
            planner.plan(&state, goal, world.into(), Some(&path), None, noise, &Never)
        })
    });
}

/// The one-thread cases of [`bench_mppi`] in thread CPU time.
fn bench_mppi_cpu(c: &mut Criterion<ThreadCpu>) {
    let (cfg, model) = (MppiConfig::default(), UnicycleModel::default());
    let mut group = c.benchmark_group("mppi-1000x40-thread-cpu");
    let mut planner = MppiPlanner::new(cfg.clone(), model, 1).expect("planner");
    group.bench_function("noise-1-threads", |b| {
        b.iter(|| planner.noise(black_box(7)).len())
    });
    for n in [25usize, 100] {
        let world = forest(n);
        let noise = sample_noise(&cfg, &model, 7).expect("noise");
        let name = format!("{n}-circles-hot-loop");
        bench_cycle(&mut group, name, &mut planner, &world, Noise::Given(&noise));
        let name = format!("{n}-circles-cycle-1-threads");
        bench_cycle(&mut group, name, &mut planner, &world, Noise::Seed(7));
    }
    group.finish();
}

fn bench_mppi(c: &mut Criterion) {
    let (cfg, model) = (MppiConfig::default(), UnicycleModel::default());
    let (state, goal, path) = case();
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
            let name = format!("{n}-circles-cycle-{threads}-threads");
            bench_cycle(&mut group, name, &mut planner, &world, Noise::Seed(7));
        }
    }
    group.finish();
}

criterion_group!(benches, bench_mppi);
criterion_group! {
    name = cpu;
    config = Criterion::default().with_measurement(ThreadCpu);
    targets = bench_mppi_cpu
}
criterion_main!(benches, cpu);
