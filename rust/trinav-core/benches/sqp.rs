//! Criterion benchmarks of the MPC's SQP at N = 10 and 30 on fixed cycles, each QP method
//! (Goldfarb-Idnani's dual method, Clarabel) on the same problems, and their parts: one
//! cost evaluation with the Gauss-Newton Hessian, one QP of the MPC's rows.
//! `cargo bench -p trinav-core --bench sqp`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use trinav_core::cancel::Never;
use trinav_core::mpc::{solve_sqp_with, Linear, MpcCost, MpcParams, MpcWeights, SqpQp};
use trinav_core::qp::{DualQp, Rows};

mod common;
use common::lcg;

/// `count` cycles at horizon `n`: the robot at speed in a field of circles, a reference
/// that curves past them (the DWA's rollout), a DWA command at the speed limit; the start
/// is the previous command held (feasible).
fn cycles(n: usize, count: usize) -> Vec<(MpcCost, Linear, Vec<f64>)> {
    let mut rnd = lcg(5 + n as u64);
    let params = MpcParams {
        dt: 0.1,
        a: 0.5,
        b: 1.0,
        eps: 0.01,
        robot_radius: 0.2,
        obstacle_range: 0.45,
    };
    let weights = MpcWeights {
        pos: 1.0,
        head: 0.3,
        obs: 0.2,
        dv: 4.0,
        dw: 0.4,
        v: 0.5,
        w: 0.05,
    };
    (0..count)
        .map(|_| {
            let (v0, w0) = (0.3 + 0.4 * rnd(), rnd() - 0.5);
            let th0 = 6.0 * rnd();
            let (vr, wr) = (0.7, 1.5 * (rnd() - 0.5));
            let (mut x, mut y, mut th) = (0.0, 0.0, th0);
            let reference: Vec<[f64; 3]> = (0..n)
                .map(|_| {
                    x += vr * th.cos() * 0.1;
                    y += vr * th.sin() * 0.1;
                    th += wr * 0.1;
                    [x, y, th]
                })
                .collect();
            let circles = (0..30)
                .map(|_| [8.0 * rnd() - 4.0, 8.0 * rnd() - 4.0, 0.2 + 0.3 * rnd()])
                .filter(|c| (c[0] * c[0] + c[1] * c[1]).sqrt() > c[2] + 0.3)
                .collect();
            let previous = [v0.min(0.8), w0];
            let cost = MpcCost::new(
                params,
                weights,
                [0.0, 0.0, th0, v0, w0],
                reference,
                previous,
                [vr, wr],
                circles,
                vec![],
                vec![],
            )
            .expect("cost");
            let mut start = vec![previous[0]; n];
            start.extend(vec![previous[1]; n]);
            // The default robot's limits: 0 <= v <= 0.8, |omega| <= 1.2, |dv| <= 0.1,
            // |domega| <= 0.3.
            let rows = Linear::limits(n, previous, [0.0, 0.8], 1.2, [0.1, 0.3]).expect("rows");
            (cost, rows, start)
        })
        .collect()
}

fn bench_sqp(c: &mut Criterion) {
    for n in [10usize, 30] {
        let cases = cycles(n, 16);
        let mut group = c.benchmark_group(format!("mpc_sqp_n{n}"));
        for (name, qp) in [("dual", SqpQp::Dual), ("clarabel", SqpQp::Clarabel)] {
            group.bench_function(name, |bench| {
                let mut i = 0;
                bench.iter(|| {
                    let (cost, linear, start) = &cases[i % cases.len()];
                    i += 1;
                    black_box(solve_sqp_with(cost, None, linear, start, 1e-7, 50, qp, &Never).expect("sqp"))
                })
            });
        }
        let (cost, linear, start) = &cases[0];
        let dim = 2 * n;
        let (mut g, mut h) = (vec![0.0; dim], vec![0.0; dim * dim]);
        group.bench_function("cost_grad", |bench| {
            bench.iter(|| black_box(cost.cost_grad(None, start, &mut g).expect("eval")))
        });
        group.bench_function("cost_grad_hessian", |bench| {
            bench.iter(|| black_box(cost.cost_grad_hessian(None, start, &mut g, &mut h).expect("eval")))
        });
        group.bench_function("cost_grad_newton_hessian", |bench| {
            bench.iter(|| {
                black_box(
                    cost.cost_grad_newton_hessian(None, start, &mut g, &mut h)
                        .expect("eval"),
                )
            })
        });
        // One QP of the first SQP step: the Hessian and gradient at the start.
        cost.cost_grad_hessian(None, start, &mut g, &mut h).expect("eval");
        (0..dim).for_each(|i| h[i * dim + i] += 1e-10);
        let rows = Rows::from_dense(&linear.a, dim).expect("rows");
        let cvals: Vec<f64> = (0..linear.b.len())
            .map(|i| linear.b[i] + rows.dot(i, start))
            .collect();
        let mut dual = DualQp::new(dim).expect("qp");
        group.bench_function("qp_dual", |bench| {
            bench.iter(|| black_box(dual.solve(&h, &g, &rows, &cvals).expect("qp")))
        });
        // The same QP warm-started by its own active rows (a right guess, as the SQP's
        // later steps often have): one factorisation and the guess's check.
        dual.solve(&h, &g, &rows, &cvals).expect("qp");
        let held: Vec<usize> = dual
            .active()
            .iter()
            .copied()
            .filter(|&i| dual.multipliers()[i] > 0.0)
            .collect();
        group.bench_function("qp_dual_guessed", |bench| {
            bench.iter(|| black_box(dual.solve_guessed(&h, &g, &rows, &cvals, &held).expect("qp")))
        });
        // The same QP without rows: the factorisation and the unconstrained minimum alone.
        let free = Rows::from_dense(&[], dim).expect("rows");
        group.bench_function("qp_dual_factor", |bench| {
            bench.iter(|| black_box(dual.solve(&h, &g, &free, &[]).expect("qp")))
        });
        group.finish();
    }
}

criterion_group!(benches, bench_sqp);
criterion_main!(benches);
