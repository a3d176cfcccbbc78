use super::*;
use crate::test_rng::Lcg;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// The MPC's `8N` rows over `2N` variables ([`Linear::limits`]) in the form `a x + b >= 0`:
/// `lo <= v <= hi`, `|omega| <= w_hi`, `|dv| <= dv`, `|dw| <= dw`.
fn mpc_rows(n: usize, previous: [f64; 2], [lo, hi, w_hi]: [f64; 3], rate: [f64; 2]) -> (Vec<f64>, Vec<f64>) {
    let rows = crate::mpc::Linear::limits(n, previous, [lo, hi], w_hi, rate).unwrap();
    (rows.a, rows.b)
}

/// A random symmetric positive definite `n x n`: `M M^T / n + ridge I`, with a banded part
/// like the MPC's smoothness terms.
fn random_pd(rng: &mut Lcg, n: usize, ridge: f64) -> Vec<f64> {
    let m: Vec<f64> = (0..n * n).map(|_| rng.unit() - 0.5).collect();
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            h[i * n + j] = (0..n).map(|k| m[i * n + k] * m[j * n + k]).sum::<f64>() / n as f64;
        }
    }
    for i in 0..n {
        h[i * n + i] += ridge + 2.0;
        if i + 1 < n {
            h[i * n + i + 1] -= 1.0;
            h[(i + 1) * n + i] -= 1.0;
        }
    }
    h
}

/// Clarabel's answer to the same QP (objective, x), the independent reference.
fn clarabel(h: &[f64], g: &[f64], a: &[f64], c: &[f64]) -> (f64, Vec<f64>) {
    let n = g.len();
    let m = c.len();
    let p_colptr: Vec<usize> = (0..=n).map(|j| j * (j + 1) / 2).collect();
    let p_rowval: Vec<usize> = (0..n).flat_map(|j| 0..=j).collect();
    let p_nz: Vec<f64> = (0..n).flat_map(|j| (0..=j).map(move |i| h[i * n + j])).collect();
    let p = CscMatrix::new(n, n, p_colptr, p_rowval, p_nz);
    let (mut colptr, mut rowval, mut nz) = (vec![0usize], Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..m {
            if a[i * n + j] != 0.0 {
                rowval.push(i);
                nz.push(-a[i * n + j]);
            }
        }
        colptr.push(rowval.len());
    }
    let am = CscMatrix::new(m, n, colptr, rowval, nz);
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .max_iter(200)
        .build()
        .unwrap();
    let cones = [SupportedConeT::NonnegativeConeT(m)];
    let mut s = DefaultSolver::new(&p, g, &am, c, &cones, settings).unwrap();
    s.solve();
    assert!(
        matches!(
            s.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ),
        "Clarabel: {:?}",
        s.solution.status
    );
    (s.solution.obj_val, s.solution.x.clone())
}

fn objective(h: &[f64], g: &[f64], x: &[f64]) -> f64 {
    let n = g.len();
    (0..n)
        .map(|i| x[i] * (g[i] + 0.5 * (0..n).map(|j| h[i * n + j] * x[j]).sum::<f64>()))
        .sum()
}

/// The KKT residual of `x`, `lambda` (stationarity, complementarity, violation, sign).
fn kkt(h: &[f64], g: &[f64], a: &[f64], c: &[f64], x: &[f64], lambda: &[f64]) -> f64 {
    let n = g.len();
    let mut stat: Vec<f64> = (0..n)
        .map(|i| g[i] + (0..n).map(|j| h[i * n + j] * x[j]).sum::<f64>())
        .collect();
    let mut worst = 0.0f64;
    for (i, (&ci, &li)) in c.iter().zip(lambda).enumerate() {
        let row = &a[i * n..(i + 1) * n];
        let s = ci + row.iter().zip(x).map(|(p, q)| p * q).sum::<f64>();
        worst = worst.max((li * s).abs()).max(-s).max(-li);
        for (st, r) in stat.iter_mut().zip(row) {
            *st -= r * li;
        }
    }
    stat.iter().fold(worst, |m, s| m.max(s.abs()))
}

fn solve_ours(h: &[f64], g: &[f64], a: &[f64], c: &[f64]) -> (QpStatus, DualQp) {
    let rows = Rows::from_dense(a, g.len()).unwrap();
    let mut qp = DualQp::new(g.len()).unwrap();
    let status = qp.solve(h, g, &rows, c).unwrap();
    (status, qp)
}

#[test]
fn matches_clarabel_on_random_qps_with_the_mpc_rows() {
    let mut rng = Lcg::new(17);
    let mut actives = 0;
    for n in [1, 2, 3, 5, 10, 20, 30] {
        let dim = 2 * n;
        for _ in 0..30 {
            let ridge = 1e-3 + rng.unit();
            let h = random_pd(&mut rng, dim, ridge);
            let scale = 10.0 * rng.unit();
            let g: Vec<f64> = (0..dim).map(|_| scale * (rng.unit() - 0.5)).collect();
            let previous = [0.8 * rng.unit(), 3.0 * rng.unit() - 1.5];
            let (a, c) = mpc_rows(n, previous, [0.0, 0.8, 1.5], [0.1, 0.3]);
            let (status, qp) = solve_ours(&h, &g, &a, &c);
            assert_eq!(status, QpStatus::Optimal);
            let r = kkt(&h, &g, &a, &c, qp.x(), qp.multipliers());
            assert!(r <= 1e-9 * (1.0 + scale), "KKT residual {r} at n {n}");
            let (obj, x) = clarabel(&h, &g, &a, &c);
            let ours = objective(&h, &g, qp.x());
            assert!(
                ours <= obj + 1e-8 * (1.0 + obj.abs()),
                "{ours} above Clarabel's {obj}"
            );
            assert!((ours - obj).abs() <= 1e-7 * (1.0 + obj.abs()), "{ours} vs {obj}");
            let dx = x
                .iter()
                .zip(qp.x())
                .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
            assert!(dx <= 1e-5, "x differs by {dx} at n {n}");
            actives += qp.active().len();
        }
    }
    assert!(
        actives > 1000,
        "too few active rows ({actives}) to test the method"
    );
}

#[test]
fn degenerate_rows_zero_multipliers_coinciding_and_dependent_rows() {
    let mut rng = Lcg::new(4);
    for n in [1, 3, 10, 30] {
        let dim = 2 * n;
        // The unconstrained minimum exactly on the box: every v at its upper bound, every
        // omega at its lower one, rows active with zero multipliers.
        let h = random_pd(&mut rng, dim, 0.5);
        let target: Vec<f64> = (0..dim).map(|i| if i < n { 0.8 } else { -1.5 }).collect();
        let g: Vec<f64> = (0..dim)
            .map(|i| -(0..dim).map(|j| h[i * dim + j] * target[j]).sum::<f64>())
            .collect();
        let (a, c) = mpc_rows(n, [0.8, -1.5], [0.0, 0.8, 1.5], [0.1, 0.3]);
        let (status, qp) = solve_ours(&h, &g, &a, &c);
        assert_eq!(status, QpStatus::Optimal);
        let dx = target
            .iter()
            .zip(qp.x())
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(dx <= 1e-12, "n {n}: moved {dx} from the minimum on the bounds");
        assert!(qp.multipliers().iter().all(|&l| l.abs() <= 1e-12));

        // Coinciding bounds and zero rate limits (v fixed at the previous command, omega in
        // [0, 0]), each row given twice: a feasible set of one point, its rows dependent.
        let (a1, c1) = mpc_rows(n, [0.4, 0.0], [0.4, 0.4, 0.0], [0.0, 0.0]);
        let (a2, c2) = ([a1.clone(), a1].concat(), [c1.clone(), c1].concat());
        let g: Vec<f64> = (0..dim).map(|_| 5.0 * (rng.unit() - 0.5)).collect();
        let (status, qp) = solve_ours(&h, &g, &a2, &c2);
        assert_eq!(status, QpStatus::Optimal);
        for (i, &x) in qp.x().iter().enumerate() {
            let want = if i < n { 0.4 } else { 0.0 };
            assert!((x - want).abs() <= 1e-12, "x[{i}] = {x}");
        }
        let r = kkt(&h, &g, &a2, &c2, qp.x(), qp.multipliers());
        assert!(r <= 1e-9, "KKT residual {r}");
    }
    // Three rows through the optimum (1, 1) in 2-D: x >= 1, y >= 1, x + y >= 2.
    let h = [1.0, 0.0, 0.0, 1.0];
    let g = [0.0, 0.0];
    let a = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
    let c = [-1.0, -1.0, -2.0];
    let (status, qp) = solve_ours(&h, &g, &a, &c);
    assert_eq!(status, QpStatus::Optimal);
    assert!((qp.x()[0] - 1.0).abs() < 1e-12 && (qp.x()[1] - 1.0).abs() < 1e-12);
    assert!(kkt(&h, &g, &a, &c, qp.x(), qp.multipliers()) <= 1e-12);
}

#[test]
fn inconsistent_rows_and_indefinite_h_are_reported() {
    let h = [2.0, 0.0, 0.0, 2.0];
    // x >= 1 and x <= 0
    let (status, _) = solve_ours(&h, &[0.0, 0.0], &[1.0, 0.0, -1.0, 0.0], &[-1.0, 0.0]);
    assert_eq!(status, QpStatus::Infeasible);
    // a zero row with a negative constant
    let (status, _) = solve_ours(&h, &[0.0, 0.0], &[0.0, 0.0], &[-1.0]);
    assert_eq!(status, QpStatus::Infeasible);
    let (status, _) = solve_ours(&[1.0, 0.0, 0.0, -1.0], &[0.0, 0.0], &[1.0, 0.0], &[0.0]);
    assert_eq!(status, QpStatus::NotPositiveDefinite);
    let (status, _) = solve_ours(&[1.0, 0.0, 0.0, 0.0], &[0.0, 0.0], &[1.0, 0.0], &[0.0]);
    assert_eq!(status, QpStatus::NotPositiveDefinite);
}

#[test]
fn bad_input_is_refused() {
    assert!(DualQp::new(0).is_err());
    assert!(DualQp::new(MAX_QP_VARIABLES + 1).is_err());
    assert!(Rows::from_dense(&[1.0, 2.0, 3.0], 2).is_err());
    assert!(Rows::from_dense(&[1.0, f64::NAN], 2).is_err());
    assert!(Rows::from_dense(&[], 0).is_err());
    let rows = Rows::from_dense(&[1.0, 0.0], 2).unwrap();
    let mut qp = DualQp::new(2).unwrap();
    let h = [1.0, 0.0, 0.0, 1.0];
    assert!(qp.solve(&h[..3], &[0.0; 2], &rows, &[0.0]).is_err());
    assert!(qp.solve(&h, &[0.0; 3], &rows, &[0.0]).is_err());
    assert!(qp.solve(&h, &[0.0; 2], &rows, &[0.0, 1.0]).is_err());
    assert!(qp.solve(&h, &[f64::INFINITY, 0.0], &rows, &[0.0]).is_err());
    assert!(qp.solve(&h, &[0.0; 2], &rows, &[f64::NAN]).is_err());
    let wide = Rows::from_dense(&[1.0, 0.0, 0.0], 3).unwrap();
    assert!(qp.solve(&h, &[0.0; 2], &wide, &[0.0]).is_err());
    // and it still solves after refusing
    assert_eq!(
        qp.solve(&h, &[-1.0, 0.0], &rows, &[0.0]).unwrap(),
        QpStatus::Optimal
    );
    assert!((qp.x()[0] - 1.0).abs() < 1e-15);
}

/// `max |p - q|`.
fn max_diff(p: &[f64], q: &[f64]) -> f64 {
    p.iter().zip(q).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
}

#[test]
fn guessed_active_rows_reach_the_cold_optimum() {
    // Random QPs with the MPC's rows, each solved cold, then warm from guesses of its active
    // rows: right (the cold answer's rows with positive multipliers), a neighbour QP's (g
    // and c moved a little, as from one SQP step to the next), and wrong ones (missing rows,
    // extra rows, a row and its opposite, repeated or out-of-range indices, more rows than
    // variables). Every warm answer is the cold one's optimum (checked against Clarabel
    // too), with a KKT residual as small; the right guesses are taken as they are.
    let mut rng = Lcg::new(23);
    let (mut right, mut right_taken, mut neighbour_taken) = (0, 0, 0);
    for n in [1, 2, 5, 10, 20, 30] {
        let dim = 2 * n;
        for _ in 0..15 {
            let ridge = 1e-3 + rng.unit();
            let h = random_pd(&mut rng, dim, ridge);
            let scale = 10.0 * rng.unit();
            let g: Vec<f64> = (0..dim).map(|_| scale * (rng.unit() - 0.5)).collect();
            let previous = [0.8 * rng.unit(), 3.0 * rng.unit() - 1.5];
            let (a, c) = mpc_rows(n, previous, [0.0, 0.8, 1.5], [0.1, 0.3]);
            let rows = Rows::from_dense(&a, dim).unwrap();
            let m = c.len();
            let mut cold = DualQp::new(dim).unwrap();
            assert_eq!(cold.solve(&h, &g, &rows, &c).unwrap(), QpStatus::Optimal);
            let (obj, _) = clarabel(&h, &g, &a, &c);
            let held: Vec<usize> = cold
                .active()
                .iter()
                .copied()
                .filter(|&i| cold.multipliers()[i] > 0.0)
                .collect();
            let mut warm = DualQp::new(dim).unwrap();
            let check = |guess: &[usize], warm: &mut DualQp| {
                assert_eq!(
                    warm.solve_guessed(&h, &g, &rows, &c, guess).unwrap(),
                    QpStatus::Optimal
                );
                let dx = max_diff(warm.x(), cold.x());
                assert!(
                    dx <= 1e-8 * (1.0 + scale),
                    "x differs by {dx} at n {n}, guess {guess:?}"
                );
                let r = kkt(&h, &g, &a, &c, warm.x(), warm.multipliers());
                assert!(
                    r <= 1e-9 * (1.0 + scale),
                    "KKT residual {r} at n {n}, guess {guess:?}"
                );
                let ours = objective(&h, &g, warm.x());
                assert!(
                    ours <= obj + 1e-8 * (1.0 + obj.abs()),
                    "{ours} above Clarabel's {obj}"
                );
                warm.guessed()
            };
            if !held.is_empty() {
                right += 1;
                let taken = check(&held, &mut warm);
                right_taken += usize::from(taken);
                if taken {
                    assert_eq!(warm.iterations(), 0);
                    let dl = max_diff(warm.multipliers(), cold.multipliers());
                    assert!(dl <= 1e-8 * (1.0 + scale), "multipliers differ by {dl}");
                }
            }
            // wrong guesses: the answer is the dual method's
            let mut missing = held.clone();
            missing.truncate(held.len() / 2);
            let extra: Vec<usize> = held
                .iter()
                .copied()
                .chain((0..3).map(|_| (rng.unit() * m as f64) as usize % m))
                .collect();
            let opposite = vec![0, 1]; // |dv_0| <= rate: the same row with both signs
            let repeated: Vec<usize> = held.iter().chain(&held).copied().collect();
            let out_of_range = vec![m, 0];
            let too_many: Vec<usize> = (0..m).collect();
            for guess in [&missing, &extra, &opposite, &repeated, &out_of_range, &too_many] {
                if !guess.is_empty() {
                    check(guess, &mut warm);
                }
            }
            // a neighbour QP: guessed from this one's rows
            let g2: Vec<f64> = g.iter().map(|v| v + 0.05 * scale * (rng.unit() - 0.5)).collect();
            let c2: Vec<f64> = c.iter().map(|v| v + 0.002 * rng.unit()).collect();
            let mut cold2 = DualQp::new(dim).unwrap();
            assert_eq!(cold2.solve(&h, &g2, &rows, &c2).unwrap(), QpStatus::Optimal);
            assert_eq!(
                warm.solve_guessed(&h, &g2, &rows, &c2, &held).unwrap(),
                QpStatus::Optimal
            );
            let dx = max_diff(warm.x(), cold2.x());
            assert!(
                dx <= 1e-8 * (1.0 + scale),
                "neighbour: x differs by {dx} at n {n}"
            );
            let r = kkt(&h, &g2, &a, &c2, warm.x(), warm.multipliers());
            assert!(r <= 1e-9 * (1.0 + scale), "neighbour: KKT residual {r}");
            neighbour_taken += usize::from(warm.guessed() && !held.is_empty());
        }
    }
    // not vacuous: most right guesses and some neighbours' are taken as they are
    assert!(
        right >= 40 && right_taken * 10 >= right * 9,
        "{right_taken} of {right}"
    );
    assert!(neighbour_taken >= 10, "{neighbour_taken}");
}

#[test]
fn guesses_on_degenerate_and_inconsistent_rows() {
    // The unconstrained minimum exactly on the bounds (active rows with zero multipliers):
    // guessing those rows is taken or refused, and the answer is the minimum either way.
    let h = [2.0, 0.0, 0.0, 2.0];
    let g = [-2.0, -2.0]; // minimum (1, 1)
    let a = [-1.0, 0.0, 0.0, -1.0, -1.0, -1.0]; // x <= 1, y <= 1, x + y <= 2
    let rows = Rows::from_dense(&a, 2).unwrap();
    let c = [1.0, 1.0, 2.0];
    let mut qp = DualQp::new(2).unwrap();
    for guess in [&[0usize][..], &[0, 1], &[0, 1, 2], &[2], &[2, 0]] {
        assert_eq!(
            qp.solve_guessed(&h, &g, &rows, &c, guess).unwrap(),
            QpStatus::Optimal
        );
        assert!(max_diff(qp.x(), &[1.0, 1.0]) <= 1e-12, "{guess:?}: {:?}", qp.x());
        assert!(qp.multipliers().iter().all(|&l| l.abs() <= 1e-12));
    }
    // Inconsistent rows x >= 1, x <= 0: no guess makes them consistent.
    let rows = Rows::from_dense(&[1.0, 0.0, -1.0, 0.0], 2).unwrap();
    let c = [-1.0, 0.0];
    for guess in [&[0usize][..], &[1], &[0, 1], &[1, 0]] {
        assert_eq!(
            qp.solve_guessed(&h, &g, &rows, &c, guess).unwrap(),
            QpStatus::Infeasible,
            "{guess:?}"
        );
        assert!(!qp.guessed());
    }
    // A violated constant row (all zeros, c < 0) in the guess or outside it.
    let rows = Rows::from_dense(&[0.0, 0.0, 1.0, 0.0], 2).unwrap();
    for guess in [&[0usize][..], &[1]] {
        assert_eq!(
            qp.solve_guessed(&h, &g, &rows, &[-1.0, 0.0], guess).unwrap(),
            QpStatus::Infeasible
        );
    }
}
