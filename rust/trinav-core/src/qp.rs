//! Dense strictly convex quadratic programs with sparse inequality rows, solved exactly by
//! Goldfarb and Idnani's dual active-set method.
//!
//! The problem: `min g^T x + x^T H x / 2` subject to `a_i^T x + c_i >= 0` for every row `i`,
//! `H` symmetric positive definite (`n x n`, row-major). The method (D. Goldfarb and A.
//! Idnani, "A numerically stable dual method for solving strictly convex quadratic
//! programs", Math. Programming 27, 1983) starts at the unconstrained minimum `-H^-1 g` and
//! adds violated rows one at a time, dropping a row of the active set whenever its
//! multiplier would turn negative; every iterate is optimal for the rows it holds active,
//! the dual objective grows, and it ends after finitely many steps at the exact optimum
//! with its multipliers, or with a proof that the rows are inconsistent. No feasible start
//! is needed and degenerate rows (active with a zero multiplier, rows that coincide or are
//! linearly dependent) are handled by the method itself.
//!
//! It keeps `J = L^-T Q` (`H = L L^T`, `Q` orthogonal) and the upper triangle `R` of
//! `J^T N = [R; 0]`, `N` the active rows, updated by Givens rotations: `O(n^2)` per step.
//! The rows are kept sparse ([`Rows`]): a row of the MPC touches one or two variables, so
//! the row products of each step cost `O(nnz)` and `J^T a_p` costs `O(n nnz(a_p))`.
//!
//! Why here and not a crate: the Rust crate of this method on crates.io (`quadprog`) is
//! GPL-2.0, which this MIT package cannot ship; the interior-point solver already a
//! dependency (Clarabel) is kept as the reference and fallback of the MPC's SQP, and is
//! measured against this one in docs/mpc-solvers.md.

use crate::error::{Error, Result};

/// `a . b` over the shorter length, with four partial sums: a single running sum is one
/// dependent add per element, which keeps the factorisation at a quarter of its speed.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Tries of a guess of the active rows, each without the rows whose multipliers came out
/// negative in the one before.
const GUESS_ATTEMPTS: usize = 3;

/// How a guess of the active rows ended.
enum Guess {
    /// Its answer is the optimum.
    Optimal,
    /// A multiplier is negative (`rv` holds them all, the tiny negatives set to 0).
    Negative,
    /// A row is violated, the guessed rows are dependent or not valid.
    Failed,
}

/// Most variables one [`DualQp`] takes.
pub const MAX_QP_VARIABLES: usize = 1024;
/// Most rows one [`Rows`] takes.
pub const MAX_QP_ROWS: usize = 1 << 16;

/// Inequality rows `a_i^T x + c_i >= 0` over `n` variables, stored sparse (compressed rows:
/// the nonzero columns and values of each row).
#[derive(Debug, Clone, PartialEq)]
pub struct Rows {
    n: usize,
    ptr: Vec<usize>,
    idx: Vec<usize>,
    val: Vec<f64>,
}

impl Rows {
    /// The rows of the dense row-major `a` (`m x n`), zeros dropped.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when `n` is 0 or above [`MAX_QP_VARIABLES`], `a` is not a
    /// whole number of rows of `n`, there are more than [`MAX_QP_ROWS`] rows, or a value is
    /// not finite.
    ///
    /// ```
    /// use trinav_core::qp::Rows;
    /// let rows = Rows::from_dense(&[1.0, 0.0, -1.0, 1.0], 2).unwrap();
    /// assert_eq!((rows.len(), rows.dim()), (2, 2));
    /// assert_eq!(rows.dot(1, &[2.0, 3.0]), 1.0);
    /// ```
    pub fn from_dense(a: &[f64], n: usize) -> Result<Self> {
        if !(1..=MAX_QP_VARIABLES).contains(&n) || !a.len().is_multiple_of(n) {
            return Err(Error::InvalidInput(format!(
                "QP rows need 1..={MAX_QP_VARIABLES} variables and a whole number of rows, \
                 got {n} variables and {} values",
                a.len()
            )));
        }
        let m = a.len() / n;
        if m > MAX_QP_ROWS {
            return Err(Error::InvalidInput(format!(
                "QP takes at most {MAX_QP_ROWS} rows, got {m}"
            )));
        }
        if let Some(v) = a.iter().find(|v| !v.is_finite()) {
            return Err(Error::InvalidInput(format!("QP rows must be finite, got {v}")));
        }
        let (mut ptr, mut idx, mut val) = (Vec::with_capacity(m + 1), Vec::new(), Vec::new());
        ptr.push(0);
        for row in a.chunks_exact(n) {
            for (j, &v) in row.iter().enumerate() {
                if v != 0.0 {
                    idx.push(j);
                    val.push(v);
                }
            }
            ptr.push(idx.len());
        }
        Ok(Self { n, ptr, idx, val })
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.ptr.len() - 1
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The number of variables.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Row `i`'s nonzero columns and values.
    pub(crate) fn row(&self, i: usize) -> (&[usize], &[f64]) {
        let (s, e) = (self.ptr[i], self.ptr[i + 1]);
        (&self.idx[s..e], &self.val[s..e])
    }

    /// `a_i^T x` (`x` at least [`Rows::dim`] long; row `i` below [`Rows::len`]).
    pub fn dot(&self, i: usize, x: &[f64]) -> f64 {
        let (idx, val) = self.row(i);
        idx.iter().zip(val).map(|(&j, v)| v * x[j]).sum()
    }
}

/// How a [`DualQp::solve`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStatus {
    /// The optimum, with its multipliers.
    Optimal,
    /// The rows have no common point (a violated row the active ones cannot make room for).
    Infeasible,
    /// `H` is not (numerically) positive definite: its Cholesky factorisation failed.
    NotPositiveDefinite,
    /// The step limit was reached (rounding made the method cycle); the point is not
    /// optimal.
    IterationLimit,
}

/// The workspace and answer of Goldfarb-Idnani's method for `n` variables; reuse it across
/// solves of one size to allocate nothing per solve.
///
/// ```
/// use trinav_core::qp::{DualQp, QpStatus, Rows};
/// // min (x - 2)^2 + (y - 1)^2 s.t. x + y <= 2: x = 1.5, y = 0.5, multiplier 1.
/// let h = [2.0, 0.0, 0.0, 2.0];
/// let g = [-4.0, -2.0];
/// let rows = Rows::from_dense(&[-1.0, -1.0], 2).unwrap();
/// let mut qp = DualQp::new(2).unwrap();
/// assert_eq!(qp.solve(&h, &g, &rows, &[2.0]).unwrap(), QpStatus::Optimal);
/// assert!((qp.x()[0] - 1.5).abs() < 1e-12 && (qp.x()[1] - 0.5).abs() < 1e-12);
/// assert!((qp.multipliers()[0] - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct DualQp {
    n: usize,
    /// `J`, column-major (`j[k * n + i]` = `J[i][k]`).
    j: Vec<f64>,
    /// `R`, column-major upper triangle of the active columns.
    r: Vec<f64>,
    /// The Cholesky factor's transpose while factoring.
    lt: Vec<f64>,
    x: Vec<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    rv: Vec<f64>,
    /// Multipliers of the active rows, in active-set order.
    u: Vec<f64>,
    active: Vec<usize>,
    is_active: Vec<bool>,
    lambda: Vec<f64>,
    iterations: usize,
    max_iterations: usize,
    /// Whether `j` holds `L^-T` for the current `H` (formed at the first violated row).
    j_ready: bool,
    /// Whether the last solve's answer was its guess of the active rows.
    guessed: bool,
    /// The guessed rows' Gram matrix, and the factor of the kept rows' (`n x n` room each).
    gram_raw: Vec<f64>,
    gram: Vec<f64>,
    /// `B^T L^-1 g` of the guessed rows.
    bd: Vec<f64>,
    /// The guess's answer before it is checked.
    xg: Vec<f64>,
}

/// Applies the rotation `(c, s)` to columns `p` and `q` of the column-major `n`-row `j`:
/// `(J_p, J_q) <- (c J_p + s J_q, -s J_p + c J_q)`.
fn rotate_columns(j: &mut [f64], n: usize, p: usize, q: usize, c: f64, s: f64) {
    debug_assert!(p < q);
    let (lo, hi) = j.split_at_mut(q * n);
    for (a, b) in lo[p * n..(p + 1) * n].iter_mut().zip(&mut hi[..n]) {
        let (ja, jb) = (*a, *b);
        *a = c * ja + s * jb;
        *b = c * jb - s * ja;
    }
}

/// The rotation `(c, s, h)` with `c a + s b = h`, `-s a + c b = 0`.
fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    let h = a.hypot(b);
    if h == 0.0 {
        (1.0, 0.0, 0.0)
    } else {
        (a / h, b / h, h)
    }
}

impl DualQp {
    /// A workspace for `n` variables (1..=[`MAX_QP_VARIABLES`]).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for `n` out of range.
    pub fn new(n: usize) -> Result<Self> {
        if !(1..=MAX_QP_VARIABLES).contains(&n) {
            return Err(Error::InvalidInput(format!(
                "QP needs 1..={MAX_QP_VARIABLES} variables, got {n}"
            )));
        }
        Ok(Self {
            n,
            j: vec![0.0; n * n],
            r: vec![0.0; n * n],
            lt: vec![0.0; n * n],
            x: vec![0.0; n],
            d: vec![0.0; n],
            z: vec![0.0; n],
            rv: vec![0.0; n],
            u: Vec::with_capacity(n),
            active: Vec::with_capacity(n),
            is_active: Vec::new(),
            lambda: Vec::new(),
            iterations: 0,
            max_iterations: 0,
            j_ready: false,
            guessed: false,
            gram_raw: vec![0.0; n * n],
            gram: vec![0.0; n * n],
            bd: vec![0.0; n],
            xg: vec![0.0; n],
        })
    }

    /// The answer of the last solve (`n`).
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The multipliers `lambda_i >= 0` of every row at the last solve's answer (0 off the
    /// active set): `g + H x = sum_i lambda_i a_i` at the optimum.
    pub fn multipliers(&self) -> &[f64] {
        &self.lambda
    }

    /// The rows active at the last solve's answer, in the order they were added.
    pub fn active(&self) -> &[usize] {
        &self.active
    }

    /// Steps of the last solve (each adds or drops one row).
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// Whether the last [`DualQp::solve_guessed`]'s answer was its guess (no step taken).
    pub fn guessed(&self) -> bool {
        self.guessed
    }

    /// Solves `min g^T x + x^T H x / 2` s.t. `rows x + c >= 0`; a row counts as violated
    /// below `-1e-12` times its norm. The answer is [`DualQp::x`] and
    /// [`DualQp::multipliers`] when the status is [`QpStatus::Optimal`].
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when `h` is not `n x n`, `g` not `n`, `rows` not over `n`
    /// variables, `c` not one value per row, or a value is not finite.
    pub fn solve(&mut self, h: &[f64], g: &[f64], rows: &Rows, c: &[f64]) -> Result<QpStatus> {
        self.solve_guessed(h, g, rows, c, &[])
    }

    /// [`DualQp::solve`] warm-started by a guess of the active rows (e.g. the previous
    /// QP's of a sequence): first the equality-constrained QP on the guessed rows is solved
    /// (by the Cholesky factor of `H` and that of the guessed rows' Gram matrix in the
    /// metric `H^-1`); when its answer satisfies every row and its multipliers are
    /// nonnegative it is the KKT point of the strictly convex QP, hence the optimum, and no
    /// step of the dual method is taken ([`DualQp::guessed`]). Guessed rows whose
    /// multipliers come out negative are dropped and the rest tried again (at most three
    /// tries). Otherwise (a row violated, dependent guessed rows, indices out of range or
    /// repeated) the guess is dropped and the dual method runs from the unconstrained
    /// minimum: the answer is the same optimum either way, to rounding.
    ///
    /// # Errors
    /// As [`DualQp::solve`].
    ///
    /// ```
    /// use trinav_core::qp::{DualQp, QpStatus, Rows};
    /// // min (x - 2)^2 + (y - 1)^2 s.t. x <= 1, y <= 2: x = 1 (multiplier 2), y = 1.
    /// let (h, g) = ([2.0, 0.0, 0.0, 2.0], [-4.0, -2.0]);
    /// let rows = Rows::from_dense(&[-1.0, 0.0, 0.0, -1.0], 2).unwrap();
    /// let mut qp = DualQp::new(2).unwrap();
    /// // The right guess: taken as it is.
    /// assert_eq!(qp.solve_guessed(&h, &g, &rows, &[1.0, 2.0], &[0]).unwrap(), QpStatus::Optimal);
    /// assert!(qp.guessed() && (qp.x()[0] - 1.0).abs() < 1e-12 && (qp.multipliers()[0] - 2.0).abs() < 1e-12);
    /// // One row too many (row 1's multiplier would be negative): dropped, the rest taken.
    /// assert_eq!(qp.solve_guessed(&h, &g, &rows, &[1.0, 2.0], &[0, 1]).unwrap(), QpStatus::Optimal);
    /// assert!(qp.guessed() && (qp.x()[1] - 1.0).abs() < 1e-12 && qp.multipliers()[1] == 0.0);
    /// // A wrong one: the dual method's answer, the same.
    /// assert_eq!(qp.solve_guessed(&h, &g, &rows, &[1.0, 2.0], &[1]).unwrap(), QpStatus::Optimal);
    /// assert!(!qp.guessed() && (qp.x()[0] - 1.0).abs() < 1e-12 && qp.multipliers()[1] == 0.0);
    /// ```
    pub fn solve_guessed(
        &mut self,
        h: &[f64],
        g: &[f64],
        rows: &Rows,
        c: &[f64],
        guess: &[usize],
    ) -> Result<QpStatus> {
        let n = self.n;
        let m = rows.len();
        if h.len() != n * n || g.len() != n || rows.dim() != n || c.len() != m {
            return Err(Error::InvalidInput(format!(
                "QP needs H ({n} x {n}), g ({n}), rows over {n} variables and c (one per row, \
                 {m}); got {}, {}, {} and {}",
                h.len(),
                g.len(),
                rows.dim(),
                c.len()
            )));
        }
        if let Some(v) = h.iter().chain(g).chain(c).find(|v| !v.is_finite()) {
            return Err(Error::InvalidInput(format!("QP values must be finite, got {v}")));
        }
        self.active.clear();
        self.u.clear();
        self.is_active.clear();
        self.is_active.resize(m, false);
        self.lambda.clear();
        self.lambda.resize(m, 0.0);
        self.iterations = 0;
        // Each row is added at most once per drop; rounding aside the method ends within
        // a few passes over the rows.
        self.max_iterations = 10 * (n + m) + 100;
        if !self.factor(h) {
            self.x.fill(f64::NAN);
            return Ok(QpStatus::NotPositiveDefinite);
        }
        // x = -L^-T L^-1 g, the unconstrained minimum, by two triangular solves; J = L^-T
        // is formed only when a row is violated there (`iterate`): at most of the MPC's
        // QPs none is, and the inverse costs as much as the factorisation.
        self.j_ready = false;
        for (i, gi) in g.iter().enumerate() {
            // L (row-major, lower) is in r's buffer until J is formed.
            let s = dot(&self.r[i * n..i * n + i], &self.d[..i]);
            self.d[i] = (gi - s) / self.r[i * n + i];
        }
        for i in (0..n).rev() {
            let s = dot(&self.lt[i * n + i + 1..(i + 1) * n], &self.x[i + 1..]);
            self.x[i] = (-self.d[i] - s) / self.lt[i * n + i];
        }
        let norms: Vec<f64> = (0..m)
            .map(|i| rows.row(i).1.iter().map(|v| v * v).sum::<f64>().sqrt())
            .collect();
        self.guessed = false;
        if !guess.is_empty() && self.guess_rows(rows, &norms, guess) {
            // A guessed row whose multiplier comes out negative is dropped and the rest
            // tried again, a few times (each try a Cholesky factorisation of the guessed
            // rows' Gram matrix, the rows' own products kept): a guess from the previous
            // QP often holds one row too many.
            let mut keep: Vec<usize> = (0..guess.len()).collect();
            for _ in 0..GUESS_ATTEMPTS {
                match self.try_guess(rows, c, &norms, guess, &keep) {
                    Guess::Optimal => {
                        self.guessed = true;
                        return Ok(QpStatus::Optimal);
                    }
                    Guess::Negative if keep.len() > 1 => {
                        let lam = &self.rv;
                        let mut k = 0;
                        keep.retain(|_| {
                            k += 1;
                            lam[k - 1] >= 0.0
                        });
                    }
                    _ => break,
                }
            }
        }
        let status = self.iterate(rows, c, &norms);
        if status == QpStatus::Optimal {
            for (&i, &ui) in self.active.iter().zip(&self.u) {
                self.lambda[i] = ui.max(0.0);
            }
        }
        Ok(status)
    }

    /// For the rows `guess`: `B = L^-1 N` (`N` the rows as columns; in `j`'s buffer, J not
    /// being formed yet), their Gram matrix `B^T B` (lower, in `gram_raw`) and `B^T d`
    /// (`d = L^-1 g`, in `bd`). False when the guess is not valid: more rows than
    /// variables, an index out of range or repeated, a zero row.
    fn guess_rows(&mut self, rows: &Rows, norms: &[f64], guess: &[usize]) -> bool {
        let n = self.n;
        let m = rows.len();
        if guess.len() > n || guess.iter().any(|&i| i >= m || norms[i] == 0.0) {
            return false;
        }
        for (k, &i) in guess.iter().enumerate() {
            if guess[..k].contains(&i) {
                return false;
            }
        }
        debug_assert!(!self.j_ready);
        let (l, b) = (&self.r, &mut self.j);
        for (k, &i) in guess.iter().enumerate() {
            // forward substitution from the row's first nonzero variable
            let col = &mut b[k * n..(k + 1) * n];
            col.fill(0.0);
            let (idx, val) = rows.row(i);
            for (&jj, &v) in idx.iter().zip(val) {
                col[jj] = v;
            }
            let first = idx.iter().copied().min().unwrap_or(n);
            for t in first..n {
                let s = dot(&l[t * n + first..t * n + t], &col[first..t]);
                col[t] = (col[t] - s) / l[t * n + t];
            }
        }
        for a in 0..guess.len() {
            let ca = &b[a * n..(a + 1) * n];
            for bb in 0..=a {
                self.gram_raw[a * n + bb] = dot(ca, &b[bb * n..(bb + 1) * n]);
            }
            self.bd[a] = dot(ca, &self.d);
        }
        true
    }

    /// The equality-constrained QP on the rows `guess[keep]` from the factor `L` (in `r`,
    /// `lt`), `d = L^-1 g` and [`DualQp::guess_rows`]' products: with `y = L^T x` it is
    /// `min |y - y0|^2 / 2` s.t. `B^T y + c_W = 0`, `y0 = -d`, so `(B^T B) lambda = B^T d -
    /// c_W`, `y = y0 + B lambda`, `x = L^-T y`. [`Guess::Optimal`], with `x`, the
    /// multipliers and the active set written, when `x` keeps every row (the dual method's
    /// violation test) and `lambda >= 0` (to rounding, then clamped): the QP's KKT point.
    fn try_guess(&mut self, rows: &Rows, c: &[f64], norms: &[f64], guess: &[usize], keep: &[usize]) -> Guess {
        let n = self.n;
        let q = keep.len();
        let m = rows.len();
        // The Gram matrix of the kept rows and its Cholesky factor (lower, in `gram`); the
        // right side in rv.
        let gram = &mut self.gram;
        let lam = &mut self.rv;
        for (a, &ka) in keep.iter().enumerate() {
            for (bb, &kb) in keep[..=a].iter().enumerate() {
                gram[a * n + bb] = self.gram_raw[ka * n + kb];
            }
            lam[a] = self.bd[ka] - c[guess[ka]];
        }
        let scale = (0..q).map(|a| gram[a * n + a]).fold(0.0, f64::max);
        for a in 0..q {
            for bb in 0..=a {
                let s = dot(&gram[a * n..a * n + bb], &gram[bb * n..bb * n + bb]);
                let v = gram[a * n + bb] - s;
                if a == bb {
                    // dependent guessed rows: the dual method sorts them out
                    if v.is_nan() || v <= 1e-12 * scale {
                        return Guess::Failed;
                    }
                    gram[a * n + a] = v.sqrt();
                } else {
                    gram[a * n + bb] = v / gram[bb * n + bb];
                }
            }
        }
        for a in 0..q {
            let s = dot(&gram[a * n..a * n + a], &lam[..a]);
            lam[a] = (lam[a] - s) / gram[a * n + a];
        }
        for a in (0..q).rev() {
            let s: f64 = (a + 1..q).map(|k| gram[k * n + a] * lam[k]).sum();
            lam[a] = (lam[a] - s) / gram[a * n + a];
        }
        let lmax = lam[..q].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if lam[..q].iter().any(|v| v.is_nan()) {
            return Guess::Failed;
        }
        if lam[..q].iter().any(|&v| v < -1e-12 * (1.0 + lmax)) {
            // (the retry keeps the rows with lambda >= 0: clamp the tiny negatives)
            for v in lam[..q]
                .iter_mut()
                .filter(|v| **v < 0.0 && **v >= -1e-12 * (1.0 + lmax))
            {
                *v = 0.0;
            }
            return Guess::Negative;
        }
        // y = y0 + B lambda (in z), then x = L^-T y (in xg).
        let y = &mut self.z;
        for (yi, di) in y.iter_mut().zip(&self.d) {
            *yi = -di;
        }
        for (&ka, &la) in keep.iter().zip(&lam[..q]) {
            for (yi, bi) in y.iter_mut().zip(&self.j[ka * n..(ka + 1) * n]) {
                *yi += la * bi;
            }
        }
        let xg = &mut self.xg;
        for i in (0..n).rev() {
            let s = dot(&self.lt[i * n + i + 1..(i + 1) * n], &xg[i + 1..]);
            xg[i] = (y[i] - s) / self.lt[i * n + i];
        }
        for i in 0..m {
            if norms[i] == 0.0 {
                if c[i] < 0.0 {
                    return Guess::Failed;
                }
            } else if (rows.dot(i, xg) + c[i]) / norms[i] < -1e-12 {
                return Guess::Failed;
            }
        }
        self.x.copy_from_slice(xg);
        for (&ka, &la) in keep.iter().zip(&lam[..q]) {
            let i = guess[ka];
            self.active.push(i);
            self.lambda[i] = la.max(0.0);
            self.is_active[i] = true;
            self.u.push(la);
        }
        Guess::Optimal
    }

    /// The Cholesky factor `L` of `h` (row-major in `r`, its transpose in `lt`); false when
    /// `h` is not positive definite.
    fn factor(&mut self, h: &[f64]) -> bool {
        let n = self.n;
        // L (lower, row-major) in r's buffer, then its inverse's rows are J's columns.
        let l = &mut self.r;
        l.fill(0.0);
        let scale = (0..n).map(|i| h[i * n + i].abs()).fold(0.0, f64::max);
        for i in 0..n {
            for k in 0..=i {
                let s = dot(&l[i * n..i * n + k], &l[k * n..k * n + k]);
                let v = 0.5 * (h[i * n + k] + h[k * n + i]) - s;
                if i == k {
                    if v.is_nan() || v <= 1e-14 * scale {
                        return false;
                    }
                    l[i * n + i] = v.sqrt();
                } else {
                    l[i * n + k] = v / l[k * n + k];
                }
            }
        }
        // L^T (row i holds column i of L) for contiguous products below.
        let lt = &mut self.lt;
        for i in 0..n {
            for p in i..n {
                lt[i * n + p] = l[p * n + i];
            }
        }
        true
    }

    /// `J = L^-T` from the factor `L^T` in `lt`; clears `r` (which held `L`) for `R`.
    fn invert(&mut self) {
        let n = self.n;
        let lt = &self.lt;
        // Row k of L^-1 (lower) is column k of J = L^-T: L^-1[k][i] for i <= k.
        let j = &mut self.j;
        j.fill(0.0);
        for k in 0..n {
            j[k * n + k] = 1.0 / lt[k * n + k];
            for i in (0..k).rev() {
                // (L^-1)[k][i] = -sum_{p = i+1..=k} (L^-1)[k][p] L[p][i] / L[i][i]
                let s = dot(&j[k * n + i + 1..=k * n + k], &lt[i * n + i + 1..=i * n + k]);
                j[k * n + i] = -s / lt[i * n + i];
            }
        }
        self.r.fill(0.0);
        self.j_ready = true;
    }

    /// The method's main loop from the unconstrained minimum in `x`.
    fn iterate(&mut self, rows: &Rows, c: &[f64], norms: &[f64]) -> QpStatus {
        let n = self.n;
        let m = rows.len();
        loop {
            // Step 1: the most violated row (by distance), or done.
            let mut p = usize::MAX;
            let mut worst = 0.0;
            for i in 0..m {
                if self.is_active[i] || norms[i] == 0.0 {
                    continue;
                }
                let s = (rows.dot(i, &self.x) + c[i]) / norms[i];
                if s < -1e-12 && s < worst {
                    worst = s;
                    p = i;
                }
            }
            if p != usize::MAX && !self.j_ready {
                self.invert();
            }
            if p == usize::MAX {
                // A zero row is a constant: violated when its c is negative.
                if (0..m).any(|i| norms[i] == 0.0 && c[i] < 0.0) {
                    return QpStatus::Infeasible;
                }
                return QpStatus::Optimal;
            }
            let mut s_p = rows.dot(p, &self.x) + c[p];
            let mut u_new = 0.0;
            // Step 2: move x and the multipliers until row p holds (added) or a row of the
            // active set leaves.
            loop {
                self.iterations += 1;
                if self.iterations > self.max_iterations {
                    return QpStatus::IterationLimit;
                }
                let q = self.active.len();
                let (idx, val) = rows.row(p);
                for k in 0..n {
                    let col = &self.j[k * n..(k + 1) * n];
                    self.d[k] = idx.iter().zip(val).map(|(&i, v)| v * col[i]).sum();
                }
                // z = J2 d2, the step direction in x.
                self.z.fill(0.0);
                for k in q..n {
                    let dk = self.d[k];
                    if dk != 0.0 {
                        for (zi, jk) in self.z.iter_mut().zip(&self.j[k * n..(k + 1) * n]) {
                            *zi += dk * jk;
                        }
                    }
                }
                // r = R^-1 d1, the change of the active multipliers.
                for i in (0..q).rev() {
                    let s: f64 = (i + 1..q).map(|k| self.r[k * n + i] * self.rv[k]).sum();
                    self.rv[i] = (self.d[i] - s) / self.r[i * n + i];
                }
                // Partial step: the first active multiplier to reach 0.
                let (mut t1, mut l) = (f64::INFINITY, usize::MAX);
                for k in 0..q {
                    if self.rv[k] > 0.0 {
                        let t = self.u[k] / self.rv[k];
                        if t < t1 {
                            (t1, l) = (t, k);
                        }
                    }
                }
                // Full step: row p satisfied. |d2|^2 = z^T a_p; 0 when a_p depends on the
                // active rows (then only the multipliers move).
                let dd: f64 = self.d.iter().map(|v| v * v).sum();
                let zn: f64 = idx.iter().zip(val).map(|(&i, v)| v * self.z[i]).sum();
                let t2 = if zn > 1e-20 * dd { -s_p / zn } else { f64::INFINITY };
                let t = t1.min(t2);
                if t == f64::INFINITY {
                    return QpStatus::Infeasible;
                }
                for k in 0..q {
                    self.u[k] -= t * self.rv[k];
                }
                u_new += t;
                if t2.is_finite() {
                    for (xi, zi) in self.x.iter_mut().zip(&self.z) {
                        *xi += t * zi;
                    }
                }
                if t2 <= t1 {
                    if !self.add(p, u_new) {
                        return QpStatus::Infeasible;
                    }
                    break;
                }
                // (in exact arithmetic s_p stays negative here: t1 < t2)
                self.drop_active(l);
                s_p = rows.dot(p, &self.x) + c[p];
            }
        }
    }

    /// Adds row `p` (its `J^T a_p` in `d`) with multiplier `u`: rotates `d`'s tail into its
    /// entry `q` and makes `d[..=q]` the new column of `R`. False when `a_p` is dependent.
    fn add(&mut self, p: usize, u: f64) -> bool {
        let n = self.n;
        let q = self.active.len();
        for k in (q + 1..n).rev() {
            if self.d[k] == 0.0 {
                continue;
            }
            let (cs, sn, h) = givens(self.d[k - 1], self.d[k]);
            self.d[k - 1] = h;
            self.d[k] = 0.0;
            rotate_columns(&mut self.j, n, k - 1, k, cs, sn);
        }
        if self.d[q] == 0.0 {
            return false;
        }
        self.r[q * n..q * n + q + 1].copy_from_slice(&self.d[..=q]);
        self.active.push(p);
        self.u.push(u);
        self.is_active[p] = true;
        true
    }

    /// Drops the active row at position `l`: shifts `R`'s later columns left and restores
    /// its triangle by rotations, applied to `J`'s columns too.
    fn drop_active(&mut self, l: usize) {
        let n = self.n;
        let row = self.active.remove(l);
        self.u.remove(l);
        self.is_active[row] = false;
        let q = self.active.len();
        for k in l..q {
            // column k + 1 moves to k (rows 0..=k + 1)
            let (lo, hi) = self.r.split_at_mut((k + 1) * n);
            lo[k * n..k * n + k + 2].copy_from_slice(&hi[..k + 2]);
        }
        for k in l..q {
            let (a, b) = (self.r[k * n + k], self.r[k * n + k + 1]);
            let (cs, sn, h) = givens(a, b);
            self.r[k * n + k] = h;
            self.r[k * n + k + 1] = 0.0;
            for col in k + 1..q {
                let (ra, rb) = (self.r[col * n + k], self.r[col * n + k + 1]);
                self.r[col * n + k] = cs * ra + sn * rb;
                self.r[col * n + k + 1] = cs * rb - sn * ra;
            }
            rotate_columns(&mut self.j, n, k, k + 1, cs, sn);
        }
    }
}

#[cfg(test)]
mod tests;
