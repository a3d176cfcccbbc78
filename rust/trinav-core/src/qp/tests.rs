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
