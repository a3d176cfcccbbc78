use super::*;
use crate::cancel::Never;
use crate::geometry::{Bounds, Obstacles};
use crate::test_rng::Lcg;

const PARAMS: MpcParams = MpcParams {
    dt: 0.1,
    a: 0.4,
    b: 0.5,
    eps: 0.01,
    robot_radius: 0.2,
    obstacle_range: 0.45,
};
const WEIGHTS: MpcWeights = MpcWeights {
    pos: 1.0,
    head: 0.3,
    obs: 0.5,
    dv: 4.0,
    dw: 0.4,
    v: 0.5,
    w: 0.05,
};

fn shapes_world() -> World {
    let verts = [[1.0, 0.3], [1.6, 0.3], [1.3, 0.9]];
    World::build(
        Obstacles {
            circles: &[[0.8, -0.5, 0.2]],
            polygon_vertices: &verts,
            polygon_sizes: &[3],
            boxes: &[[-1.0, -0.6, 0.4, 0.9]],
            walls: &[[0.0, 1.2, 1.5, 1.2]],
        },
        Bounds::new(-3.0, 3.0, -3.0, 3.0).unwrap(),
        &Never,
    )
    .unwrap()
}

/// A random cost near the obstacles of `shapes_world`, horizon `n`.
fn random_cost(rng: &mut Lcg, n: usize) -> MpcCost {
    let u = |rng: &mut Lcg, lo: f64, hi: f64| lo + (hi - lo) * rng.unit();
    let state = [
        u(rng, -0.5, 1.0),
        u(rng, -0.5, 0.8),
        u(rng, -3.0, 3.0),
        u(rng, -0.2, 0.8),
        u(rng, -1.0, 1.0),
    ];
    let reference = (0..n)
        .map(|k| {
            let s = 0.05 * (k + 1) as f64;
            [
                state[0] + s * state[2].cos(),
                state[1] + s * state[2].sin(),
                state[2] + u(rng, -4.0, 4.0),
            ]
        })
        .collect();
    let circles = (0..3)
        .map(|_| [u(rng, -0.5, 1.5), u(rng, -0.5, 1.0), u(rng, 0.0, 0.3)])
        .collect();
    let disks = (0..3)
        .map(|_| MovingDisk {
            x: u(rng, -0.5, 1.5),
            y: u(rng, -0.5, 1.0),
            r: u(rng, 0.0, 0.3),
            vx: u(rng, -1.0, 1.0),
            vy: u(rng, -1.0, 1.0),
        })
        .collect();
    let walls = vec![
        BoundWall {
            axis: 0,
            sign: 1.0,
            offset: -0.8,
        },
        BoundWall {
            axis: 1,
            sign: -1.0,
            offset: -1.0,
        },
    ];
    MpcCost::new(
        PARAMS,
        WEIGHTS,
        state,
        reference,
        [u(rng, -0.2, 0.8), u(rng, -1.0, 1.0)],
        [u(rng, -0.2, 0.8), u(rng, -1.0, 1.0)],
        circles,
        disks,
        walls,
    )
    .unwrap()
}

#[test]
fn gradient_matches_central_differences() {
    let world = shapes_world();
    let mut rng = Lcg::new(7);
    let mut checked = 0;
    for n in [1, 2, 5, 12] {
        for _ in 0..40 {
            let cost = random_cost(&mut rng, n);
            let z: Vec<f64> = (0..2 * n)
                .map(|i| {
                    if i < n {
                        0.8 * rng.unit() - 0.2
                    } else {
                        2.0 * rng.unit() - 1.0
                    }
                })
                .collect();
            let mut g = vec![0.0; 2 * n];
            cost.cost_grad(Some(&world), &z, &mut g).unwrap();
            let mut scratch = vec![0.0; 2 * n];
            for i in 0..2 * n {
                let h = 1e-6;
                let (mut zp, mut zm) = (z.clone(), z.clone());
                zp[i] += h;
                zm[i] -= h;
                let fd = (cost.cost_grad(Some(&world), &zp, &mut scratch).unwrap()
                    - cost.cost_grad(Some(&world), &zm, &mut scratch).unwrap())
                    / (2.0 * h);
                // The cost is C1 away from measure-zero sets (module docs): a kink of the
                // nearest-shape or wrap terms between the two points shows as a large gap.
                if (fd - g[i]).abs() > 1e-5 * (1.0 + g[i].abs()) {
                    let (mut g1, mut g2) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
                    cost.cost_grad(Some(&world), &zp, &mut g1).unwrap();
                    cost.cost_grad(Some(&world), &zm, &mut g2).unwrap();
                    assert!(
                        (g1[i] - g2[i]).abs() > 1e-3,
                        "n {n} coordinate {i}: analytic {} vs central difference {fd}",
                        g[i]
                    );
                } else {
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 1500, "only {checked} coordinates checked");
}

#[test]
fn solve_reaches_the_constrained_minimum_of_a_quadratic() {
    // With the tracking, heading and obstacle weights 0 the cost is the quadratic
    // w_v (v - v_dwa)^2 + w_dv (v - v_prev)^2 (+ the omega twin): one step, minimum at
    // (w_v v_dwa + w_dv v_prev) / (w_v + w_dv), clipped by the rate limit.
    let world = World::new(&[], Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap()).unwrap();
    let weights = MpcWeights {
        pos: 0.0,
        head: 0.0,
        obs: 0.0,
        ..WEIGHTS
    };
    let cost = MpcCost::new(
        PARAMS,
        weights,
        [0.0; 5],
        vec![[0.0; 3]],
        [0.2, 0.0],
        [0.8, 1.0],
        vec![],
        vec![],
        vec![],
    )
    .unwrap();
    let free_v = (0.5 * 0.8 + 4.0 * 0.2) / 4.5;
    let free_w = (0.05 * 1.0 + 0.4 * 0.0) / 0.45;
    for (dv_max, want_v) in [(1.0, free_v), (0.05, 0.25)] {
        // |v - 0.2| <= dv_max, |omega| <= 1
        let linear = Linear {
            a: vec![-1.0, 0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 1.0],
            b: vec![dv_max + 0.2, dv_max - 0.2, 1.0, 1.0],
        };
        let s = solve(
            &cost,
            Some(&world),
            &linear,
            &[0.8, 1.0],
            &[1.0, 0.0, 0.0, 1.0],
            1e-12,
            200,
            &Never,
        )
        .unwrap();
        assert_eq!(s.status, SolveStatus::Converged);
        assert!((s.z[0] - want_v).abs() < 1e-6, "v {} vs {want_v}", s.z[0]);
        assert!((s.z[1] - free_w).abs() < 1e-6, "omega {} vs {free_w}", s.z[1]);
    }
}

#[test]
fn solve_keeps_the_constraints_and_never_ends_above_its_start() {
    let world = shapes_world();
    let mut rng = Lcg::new(11);
    for n in [1, 2, 4, 10] {
        let dim = 2 * n;
        for _ in 0..30 {
            let cost = random_cost(&mut rng, n);
            // box 0 <= v <= 0.8, |omega| <= 1.5 as rows; the start is inside.
            let mut a = vec![0.0; 2 * dim * dim];
            let mut b = vec![0.0; 2 * dim];
            for i in 0..dim {
                a[i * dim + i] = 1.0;
                a[(dim + i) * dim + i] = -1.0;
                let (lo, hi) = if i < n { (0.0, 0.8) } else { (-1.5, 1.5) };
                b[i] = -lo;
                b[dim + i] = hi;
            }
            let start: Vec<f64> = (0..dim)
                .map(|i| {
                    if i < n {
                        0.8 * rng.unit()
                    } else {
                        3.0 * rng.unit() - 1.5
                    }
                })
                .collect();
            let mut l = vec![0.0; dim * dim];
            for i in 0..dim {
                l[i * dim + i] = 0.5 + rng.unit();
            }
            let linear = Linear { a, b };
            let s = solve(&cost, Some(&world), &linear, &start, &l, 1e-9, 500, &Never).unwrap();
            let mut g = vec![0.0; dim];
            let f0 = cost.cost_grad(Some(&world), &start, &mut g).unwrap();
            if s.status == SolveStatus::Failed {
                continue;
            }
            assert!(s.cost <= f0 + 1e-12, "cost {} above the start's {f0}", s.cost);
            for (i, zi) in s.z.iter().enumerate() {
                let (lo, hi) = if i < n { (0.0, 0.8) } else { (-1.5, 1.5) };
                assert!(*zi >= lo - 1e-9 && *zi <= hi + 1e-9, "z[{i}] = {zi}");
            }
        }
    }
}

#[test]
fn bad_input_is_refused() {
    let world = World::new(&[], Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap()).unwrap();
    let mk = |state: [f64; 5], n: usize, params: MpcParams| {
        MpcCost::new(
            params,
            WEIGHTS,
            state,
            vec![[0.0; 3]; n],
            [0.0; 2],
            [0.0; 2],
            vec![],
            vec![],
            vec![],
        )
    };
    assert!(mk([f64::NAN, 0.0, 0.0, 0.0, 0.0], 2, PARAMS).is_err());
    assert!(mk([0.0; 5], 0, PARAMS).is_err());
    assert!(mk([0.0; 5], MAX_HORIZON + 1, PARAMS).is_err());
    assert!(mk([0.0; 5], 2, MpcParams { a: 0.0, ..PARAMS }).is_err());
    assert!(mk(
        [0.0; 5],
        2,
        MpcParams {
            dt: f64::INFINITY,
            ..PARAMS
        }
    )
    .is_err());
    let cost = mk([0.0; 5], 2, PARAMS).unwrap();
    let mut g = vec![0.0; 3];
    assert!(cost.cost_grad(Some(&world), &[0.0; 3], &mut g).is_err());
    let lin = Linear {
        a: vec![1.0; 4],
        b: vec![1.0],
    };
    let eye = [
        1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ];
    assert!(solve(&cost, Some(&world), &lin, &[0.0; 4], &eye, 1e-9, 10, &Never).is_ok());
    assert!(solve(&cost, Some(&world), &lin, &[0.0; 3], &eye, 1e-9, 10, &Never).is_err());
    assert!(solve(&cost, Some(&world), &lin, &[0.0; 4], &eye, 0.0, 10, &Never).is_err());
    assert!(solve(&cost, Some(&world), &lin, &[0.0; 4], &eye, 1e-9, 0, &Never).is_err());
    assert!(solve(&cost, Some(&world), &lin, &[f64::NAN; 4], &eye, 1e-9, 10, &Never).is_err());
}

#[test]
fn solve_stops_when_cancelled() {
    let world = shapes_world();
    // Enough disks that every evaluation asks (about a million distances each).
    let n = 16;
    let disks = vec![MovingDisk::fixed(1.0, 1.0, 0.1); MAX_OBSTACLES - 1];
    let cost = MpcCost::new(
        PARAMS,
        WEIGHTS,
        [0.0; 5],
        vec![[0.0; 3]; n],
        [0.0; 2],
        [0.0; 2],
        vec![],
        disks,
        vec![],
    )
    .unwrap();
    let lin = Linear {
        a: vec![0.0; 2 * n],
        b: vec![1.0],
    };
    let mut eye = vec![0.0; 4 * n * n];
    for i in 0..2 * n {
        eye[i * 2 * n + i] = 1.0;
    }
    let stop = || true;
    let out = solve(
        &cost,
        Some(&world),
        &lin,
        &vec![0.0; 2 * n],
        &eye,
        1e-9,
        100_000,
        &stop,
    );
    assert_eq!(out, Err(Error::Interrupted));
}

/// A random cost of `random_cost` with its previous command inside the box, the MPC's rows
/// ([`Linear::limits`]), and a feasible start: the previous command held.
fn random_problem(rng: &mut Lcg, n: usize) -> (MpcCost, Linear, Vec<f64>) {
    let mut cost = random_cost(rng, n);
    cost.previous = [
        cost.previous[0].clamp(0.0, 0.8),
        cost.previous[1].clamp(-1.5, 1.5),
    ];
    // 0 <= v <= 0.8, |omega| <= 1.5, |dv| <= 0.1, |domega| <= 0.3
    let linear = Linear::limits(n, cost.previous, [0.0, 0.8], 1.5, [0.1, 0.3]).unwrap();
    let mut start = vec![cost.previous[0]; n];
    start.extend(vec![cost.previous[1]; n]);
    (cost, linear, start)
}

/// Asserts that `h` (row-major, `2N x 2N`) equals central differences (step 1e-6) of the
/// exact gradient of `cost` at `z`, entry by entry to `tol` relative to `1 + |difference|`.
fn assert_hessian_is_gradient_differences(cost: &MpcCost, z: &[f64], h: &[f64], tol: f64) {
    let dim = z.len();
    let (mut gp, mut gm) = (vec![0.0; dim], vec![0.0; dim]);
    for j in 0..dim {
        let step = 1e-6;
        let (mut zp, mut zm) = (z.to_vec(), z.to_vec());
        zp[j] += step;
        zm[j] -= step;
        cost.cost_grad(None, &zp, &mut gp).unwrap();
        cost.cost_grad(None, &zm, &mut gm).unwrap();
        for i in 0..dim {
            let fd = (gp[i] - gm[i]) / (2.0 * step);
            let got = h[i * dim + j];
            assert!(
                (fd - got).abs() < tol * (1.0 + fd.abs()),
                "n {} H[{i}][{j}] {got} vs {fd}",
                dim / 2
            );
        }
    }
}

#[test]
fn gauss_newton_hessian_is_exact_where_the_model_is_linear() {
    // With the position and clearance weights 0 the cost is the smoothed heading error of
    // theta (linear in omega) plus the quadratic command terms: the Gauss-Newton model
    // leaves nothing out, and must equal central differences of the exact gradient.
    let mut rng = Lcg::new(5);
    for n in [1, 3, 8] {
        let dim = 2 * n;
        let mut cost = random_cost(&mut rng, n);
        cost.weights.pos = 0.0;
        cost.weights.obs = 0.0;
        let z: Vec<f64> = (0..dim).map(|_| rng.unit() - 0.3).collect();
        let (mut g, mut h) = (vec![0.0; dim], vec![0.0; dim * dim]);
        cost.cost_grad_hessian(None, &z, &mut g, &mut h).unwrap();
        assert_hessian_is_gradient_differences(&cost, &z, &h, 1e-4);
    }
}

#[test]
fn newton_hessian_equals_differences_of_the_gradient() {
    // Every term but the shape term (no world here) is twice differentiable away from the
    // penalties' edges and the heading's wrap, which random points miss: the Newton
    // Hessian must equal central differences of the exact gradient, symmetric, and keep
    // the cost and gradient of the plain evaluation.
    let mut rng = Lcg::new(21);
    let mut penalised = 0;
    for n in [1, 2, 5, 12] {
        let dim = 2 * n;
        for _ in 0..10 {
            let cost = random_cost(&mut rng, n);
            let z: Vec<f64> = (0..dim).map(|_| rng.unit() - 0.3).collect();
            let (mut g, mut h) = (vec![0.0; dim], vec![0.0; dim * dim]);
            let f = cost.cost_grad_newton_hessian(None, &z, &mut g, &mut h).unwrap();
            let mut g2 = vec![0.0; dim];
            assert_eq!(f, cost.cost_grad(None, &z, &mut g2).unwrap());
            assert_eq!(g, g2);
            let mut gn = vec![0.0; dim * dim];
            cost.cost_grad_hessian(None, &z, &mut g2, &mut gn).unwrap();
            if h.iter().zip(&gn).any(|(a, b)| (a - b).abs() > 1e-6) {
                penalised += 1;
            }
            assert_hessian_is_gradient_differences(&cost, &z, &h, 1e-5);
            for i in 0..dim {
                for j in 0..dim {
                    assert_eq!(h[i * dim + j], h[j * dim + i]);
                }
            }
        }
    }
    // The model terms are not vacuous: the Newton Hessian differs from Gauss-Newton's.
    assert!(penalised >= 30, "{penalised}");
}

#[test]
fn gauss_newton_hessian_is_symmetric_positive_semidefinite() {
    let world = shapes_world();
    let mut rng = Lcg::new(9);
    for n in [1, 2, 6, 15] {
        let dim = 2 * n;
        for _ in 0..20 {
            let cost = random_cost(&mut rng, n);
            let z: Vec<f64> = (0..dim).map(|_| rng.unit() - 0.3).collect();
            let (mut g, mut h) = (vec![0.0; dim], vec![0.0; dim * dim]);
            let f = cost.cost_grad_hessian(Some(&world), &z, &mut g, &mut h).unwrap();
            let mut g2 = vec![0.0; dim];
            assert_eq!(f, cost.cost_grad(Some(&world), &z, &mut g2).unwrap());
            assert_eq!(g, g2);
            let hm = nalgebra::DMatrix::from_row_slice(dim, dim, &h);
            assert_eq!(hm, hm.transpose());
            let min = hm.symmetric_eigenvalues().min();
            let max = hm.symmetric_eigenvalues().max();
            assert!(min >= -1e-10 * (1.0 + max), "smallest eigenvalue {min}");
        }
    }
}

#[test]
fn sqp_converges_to_a_kkt_point_with_costs_never_rising() {
    let world = shapes_world();
    let mut rng = Lcg::new(21);
    let tol = 1e-7;
    let mut converged = 0;
    let mut total = 0;
    for n in [1, 2, 5, 10, 20, 30] {
        for _ in 0..25 {
            let (cost, linear, start) = random_problem(&mut rng, n);
            let s = solve_sqp(&cost, Some(&world), &linear, &start, tol, 200, &Never).unwrap();
            total += 1;
            assert!(
                s.costs.windows(2).all(|c| c[1] <= c[0]),
                "costs rose: {:?}",
                s.costs
            );
            assert_eq!(s.costs.len(), s.iterations + 1);
            assert_eq!(*s.costs.last().unwrap(), s.cost);
            // feasible to rounding
            let mut zero = vec![0.0; 8 * n];
            zero.iter_mut().enumerate().for_each(|(i, c)| {
                let row = &linear.a[i * 2 * n..(i + 1) * 2 * n];
                *c = linear.b[i] + row.iter().zip(&s.z).map(|(p, q)| p * q).sum::<f64>();
            });
            assert!(zero.iter().all(|&c| c >= -1e-11), "infeasible: {zero:?}");
            if s.status == SqpStatus::Converged {
                converged += 1;
                // The KKT conditions at the answer, from a fresh gradient and the returned
                // multipliers.
                let mut g = vec![0.0; 2 * n];
                let f = cost.cost_grad(Some(&world), &s.z, &mut g).unwrap();
                assert_eq!(f, s.cost);
                assert!(s.multipliers.iter().all(|&l| l >= 0.0));
                let r = kkt_residual(&linear, &s.z, &g, &s.multipliers);
                assert!(r <= tol, "KKT residual {r} at n {n}");
                assert_eq!(r, s.kkt);
            }
        }
    }
    // The cost is C1 but not C2 everywhere (hinge edges, nearest-shape switches): allow a
    // few stalls, never many.
    assert!(converged * 100 >= total * 95, "{converged} of {total} converged");
}

#[test]
fn sqp_converges_where_the_newton_hessian_is_indefinite() {
    // Without the command terms' curvature the Newton Hessian (the model's second
    // derivatives, the penalties' curvature) is indefinite at many points: the SQP then
    // takes the Gauss-Newton one and must still end at a KKT point, costs never rising.
    let world = shapes_world();
    let mut rng = Lcg::new(41);
    let tol = 1e-7;
    let (mut indefinite, mut converged, mut total) = (0, 0, 0);
    for n in [2, 5, 10, 20] {
        for _ in 0..12 {
            let (mut cost, linear, start) = random_problem(&mut rng, n);
            cost.weights.dv = 1e-3;
            cost.weights.dw = 1e-3;
            cost.weights.v = 0.0;
            cost.weights.w = 0.0;
            let dim = 2 * n;
            let (mut g, mut h) = (vec![0.0; dim], vec![0.0; dim * dim]);
            cost.cost_grad_newton_hessian(Some(&world), &start, &mut g, &mut h)
                .unwrap();
            let min = nalgebra::DMatrix::from_row_slice(dim, dim, &h)
                .symmetric_eigenvalues()
                .min();
            indefinite += usize::from(min < 0.0);
            let s = solve_sqp(&cost, Some(&world), &linear, &start, tol, 200, &Never).unwrap();
            total += 1;
            assert!(
                s.costs.windows(2).all(|c| c[1] <= c[0]),
                "costs rose: {:?}",
                s.costs
            );
            if s.status == SqpStatus::Converged {
                converged += 1;
                let f = cost.cost_grad(Some(&world), &s.z, &mut g).unwrap();
                assert_eq!(f, s.cost);
                let r = kkt_residual(&linear, &s.z, &g, &s.multipliers);
                assert!(r <= tol, "KKT residual {r} at n {n}");
            }
        }
    }
    assert!(
        indefinite * 3 >= total,
        "only {indefinite} of {total} starts indefinite"
    );
    assert!(converged * 100 >= total * 90, "{converged} of {total} converged");
}

#[test]
fn sqp_agrees_with_slsqp_on_short_horizons() {
    let world = shapes_world();
    let mut rng = Lcg::new(33);
    let mut close = 0;
    let mut total = 0;
    for n in [1, 2, 3] {
        let dim = 2 * n;
        let mut eye = vec![0.0; dim * dim];
        (0..dim).for_each(|i| eye[i * dim + i] = 1.0);
        for _ in 0..40 {
            let (cost, linear, start) = random_problem(&mut rng, n);
            let q = solve_sqp(&cost, Some(&world), &linear, &start, 1e-8, 200, &Never).unwrap();
            let s = solve(&cost, Some(&world), &linear, &start, &eye, 1e-12, 600, &Never).unwrap();
            if s.status == SolveStatus::Failed || q.status != SqpStatus::Converged {
                continue;
            }
            total += 1;
            // Both are local methods on a non-convex cost: each may find another local
            // minimum, but from the same start they mostly find the same one.
            let dz =
                q.z.iter()
                    .zip(&s.z)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            if (q.cost - s.cost).abs() <= 1e-7 * (1.0 + s.cost.abs()) && dz <= 1e-3 {
                close += 1;
            }
        }
    }
    assert!(total >= 100, "only {total} compared");
    assert!(close * 100 >= total * 90, "{close} of {total} agree");
}

#[test]
fn sqp_refuses_bad_input_and_stops_when_cancelled() {
    let world = shapes_world();
    let mut rng = Lcg::new(3);
    let (cost, linear, start) = random_problem(&mut rng, 4);
    let ok = |s: &[f64], tol, it| solve_sqp(&cost, Some(&world), &linear, s, tol, it, &Never);
    assert!(ok(&start, 1e-8, 50).is_ok());
    assert!(ok(&start[1..], 1e-8, 50).is_err());
    assert!(ok(&start, 0.0, 50).is_err());
    assert!(ok(&start, f64::NAN, 50).is_err());
    assert!(ok(&start, 1e-8, 0).is_err());
    assert!(ok(&start, 1e-8, MAX_SQP_ITERATIONS + 1).is_err());
    let mut nan = start.clone();
    nan[0] = f64::NAN;
    assert!(ok(&nan, 1e-8, 50).is_err());
    let mut outside = start.clone();
    outside[0] = 5.0; // beyond v_max and the rate limit
    assert!(matches!(ok(&outside, 1e-8, 50), Err(Error::InvalidInput(_))));
    let short = Linear {
        a: linear.a[1..].to_vec(),
        b: linear.b.clone(),
    };
    assert!(solve_sqp(&cost, None, &short, &start, 1e-8, 50, &Never).is_err());
    let stop = || true;
    assert_eq!(
        solve_sqp(&cost, Some(&world), &linear, &start, 1e-8, 50, &stop),
        Err(Error::Interrupted)
    );
    let (mut g, mut h) = (vec![0.0; 8], vec![0.0; 63]);
    assert!(cost.cost_grad_hessian(None, &start, &mut g, &mut h).is_err());
}

#[test]
fn sqp_with_the_dual_qp_matches_the_clarabel_reference() {
    // The same SQP with each QP method from the same start: the dual method's QPs are
    // exact, so it converges at least as often and ends no costlier (to the tolerances).
    let world = shapes_world();
    let mut rng = Lcg::new(77);
    let tol = 1e-7;
    let (mut total, mut lower, mut dual_conv, mut ref_conv) = (0, 0, 0, 0);
    for n in [1, 2, 5, 10, 20, 30] {
        for _ in 0..12 {
            let (cost, linear, start) = random_problem(&mut rng, n);
            let run = |qp| solve_sqp_with(&cost, Some(&world), &linear, &start, tol, 200, qp, &Never);
            let dual = run(SqpQp::Dual).unwrap();
            let reference = run(SqpQp::Clarabel).unwrap();
            // solve_sqp is the dual method (the times aside, the same run)
            let default = solve_sqp(&cost, Some(&world), &linear, &start, tol, 200, &Never).unwrap();
            assert_eq!((&default.z, default.costs.len()), (&dual.z, dual.costs.len()));
            total += 1;
            dual_conv += usize::from(dual.status == SqpStatus::Converged);
            ref_conv += usize::from(reference.status == SqpStatus::Converged);
            lower += usize::from(dual.cost <= reference.cost + 1e-6 * (1.0 + reference.cost.abs()));
            assert!(dual.qp_solves >= 1 && dual.qp_solves <= dual.iterations + 1);
            assert!(dual.costs.windows(2).all(|c| c[1] <= c[0]));
        }
    }
    assert!(
        dual_conv >= ref_conv,
        "dual converged {dual_conv}, Clarabel {ref_conv} of {total}"
    );
    assert!(
        lower * 100 >= total * 95,
        "dual no costlier on {lower} of {total}"
    );
}
