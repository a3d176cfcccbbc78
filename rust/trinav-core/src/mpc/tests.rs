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
