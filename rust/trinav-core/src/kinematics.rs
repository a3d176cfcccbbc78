//! The one kinematic model of TriNav: a unicycle whose linear and angular velocities follow
//! their commands through first-order lags (time constants `tau_v`, `tau_omega`):
//!
//! ```text
//! v'     = v     + (v_cmd     - v)     * (dt / tau_v)
//! omega' = omega + (omega_cmd - omega) * (dt / tau_omega)
//! x'     = x + v' * cos(theta) * dt
//! y'     = y + v' * sin(theta) * dt
//! theta' = wrap(theta + omega' * dt)
//! ```
//!
//! The explicit lag update is stable only for `dt < 2 * tau`; at `dt = 2 * tau` it oscillates
//! forever, beyond it diverges. Such time steps are rejected.

use crate::error::{check_finite, check_positive, Error, Result};
use std::f64::consts::{FRAC_2_PI, PI, TAU};

/// Robot state `[x (m), y (m), theta (rad), v (m/s), omega (rad/s)]`.
pub type State = [f64; 5];
/// Velocity command `[v_cmd (m/s), omega_cmd (rad/s)]`.
pub type Command = [f64; 2];

/// Wraps an angle (rad) to (-pi, pi]. Angles already in range are returned unchanged, bit
/// for bit.
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        a
    } else {
        // rem_euclid may round up to TAU itself, which would give -pi: map that to pi.
        let r = PI - (PI - a).rem_euclid(TAU);
        if r > -PI {
            r
        } else {
            PI
        }
    }
}

/// `(sin a, cos a)`, within about one ulp of the C library's, for the rollout hot loop.
///
/// Inlined and free of calls so that the sines of independent steps and candidates overlap
/// in the pipeline (the C library's `sincos` is an opaque call, and was most of a rollout's
/// time). For `|a| <= 8 pi`: reduction by `pi/2` in three parts (the first two with 33
/// significant bits, so `q * part` is exact), then Taylor polynomials on `[-pi/4, pi/4]`
/// truncated where the next term is below `1e-19`. Larger or non-finite angles go to
/// [`f64::sin_cos`].
#[inline]
pub fn sin_cos(a: f64) -> (f64, f64) {
    if a.abs() <= SIN_COS_RANGE {
        sin_cos_kernel(a)
    } else {
        a.sin_cos()
    }
}

/// Angles (rad) up to which [`sin_cos_kernel`] is accurate.
const SIN_COS_RANGE: f64 = 8.0 * PI;

/// The branch-free core of [`sin_cos`], valid for `|a| <= SIN_COS_RANGE`; branch-free so
/// that it vectorises across lanes.
#[inline(always)]
fn sin_cos_kernel(a: f64) -> (f64, f64) {
    const P1: f64 = 1.570_796_326_734_125_6;
    const P2: f64 = 6.077_100_506_303_966e-11;
    const P3: f64 = 2.022_266_248_795_950_6e-21;
    // Round to nearest by the 1.5 * 2^52 trick: `f64::round` is a library call on baseline
    // x86-64.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let q = (a * FRAC_2_PI + ROUND) - ROUND;
    let r = ((a - q * P1) - q * P2) - q * P3;
    let z = r * r;
    // 1/n! for the odd (sine) and even (cosine) terms.
    let sin = r + r
        * z
        * (-1.0 / 6.0
            + z * (1.0 / 120.0
                + z * (-1.0 / 5040.0
                    + z * (1.0 / 362_880.0
                        + z * (-1.0 / 39_916_800.0
                            + z * (1.0 / 6_227_020_800.0
                                + z * (-1.0 / 1_307_674_368_000.0 + z * (1.0 / 355_687_428_096_000.0))))))));
    let cos = 1.0 - 0.5 * z
        + z * z
            * (1.0 / 24.0
                + z * (-1.0 / 720.0
                    + z * (1.0 / 40_320.0
                        + z * (-1.0 / 3_628_800.0
                            + z * (1.0 / 479_001_600.0
                                + z * (-1.0 / 87_178_291_200.0
                                    + z * (1.0 / 20_922_789_888_000.0
                                        + z * (-1.0 / 6_402_373_705_728_000.0))))))));
    // Quadrant q mod 4 maps (sin r, cos r) to (s, c), (c, -s), (-s, -c), (-c, s).
    let q = q as i64;
    let odd = q & 1 != 0;
    let (s, c) = (if odd { cos } else { sin }, if odd { sin } else { cos });
    let s = if q & 2 != 0 { -s } else { s };
    let c = if (q + 1) & 2 != 0 { -c } else { c };
    (s, c)
}

/// The constants of one time step: `dt` and the lag gains `dt / tau`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Gains {
    kv: f64,
    kw: f64,
    dt: f64,
}

/// One step of the model with precomputed gains (the same operations, in the same order, as
/// the Python twin's `step`).
#[inline(always)]
pub(crate) fn advance(s: &State, u: &Command, g: Gains) -> State {
    let v = s[3] + (u[0] - s[3]) * g.kv;
    let w = s[4] + (u[1] - s[4]) * g.kw;
    let (sin, cos) = sin_cos(s[2]);
    [
        s[0] + v * cos * g.dt,
        s[1] + v * sin * g.dt,
        wrap_angle(s[2] + w * g.dt),
        v,
        w,
    ]
}

/// Advances `L` states (structure of arrays `st[component][lane]`) by one step each. The
/// arithmetic is [`advance`]'s, written lane-wise and branch-free so that it vectorises;
/// lanes whose angle needs the slow paths are redone by [`advance`].
#[inline(always)]
pub(crate) fn advance_lanes<const L: usize>(st: &mut [[f64; L]; 5], u: &[Command; L], g: Gains) {
    let th = st[2];
    // Negated so that a NaN heading also takes the exact path.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if th.iter().any(|a| !(a.abs() <= SIN_COS_RANGE)) {
        for (l, ul) in u.iter().enumerate() {
            let next = advance(&[st[0][l], st[1][l], st[2][l], st[3][l], st[4][l]], ul, g);
            for (c, value) in next.into_iter().enumerate() {
                st[c][l] = value;
            }
        }
        return;
    }
    for l in 0..L {
        let v = st[3][l] + (u[l][0] - st[3][l]) * g.kv;
        let w = st[4][l] + (u[l][1] - st[4][l]) * g.kw;
        let (sin, cos) = sin_cos_kernel(th[l]);
        st[0][l] += v * cos * g.dt;
        st[1][l] += v * sin * g.dt;
        st[2][l] = th[l] + w * g.dt;
        st[3][l] = v;
        st[4][l] = w;
    }
    for a in st[2].iter_mut() {
        if !(*a > -PI && *a <= PI) {
            *a = wrap_angle(*a);
        }
    }
}

/// Unicycle with first-order velocity lags.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnicycleModel {
    tau_v: f64,
    tau_omega: f64,
}

impl Default for UnicycleModel {
    /// `tau_v = 0.2 s`, `tau_omega = 0.1 s`.
    fn default() -> Self {
        Self {
            tau_v: 0.2,
            tau_omega: 0.1,
        }
    }
}

impl UnicycleModel {
    /// A model with lag time constants `tau_v` and `tau_omega` (s).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] unless both are finite and > 0.
    pub fn new(tau_v: f64, tau_omega: f64) -> Result<Self> {
        check_positive("tau_v", tau_v)?;
        check_positive("tau_omega", tau_omega)?;
        Ok(Self { tau_v, tau_omega })
    }

    /// Linear velocity time constant (s).
    pub fn tau_v(&self) -> f64 {
        self.tau_v
    }

    /// Angular velocity time constant (s).
    pub fn tau_omega(&self) -> f64 {
        self.tau_omega
    }

    /// Checks that `dt` (s) is a stable time step: finite, > 0 and < 2 * min(tau).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming `dt` and the bound.
    pub fn check_dt(&self, dt: f64) -> Result<()> {
        check_positive("dt", dt)?;
        let limit = 2.0 * self.tau_v.min(self.tau_omega);
        if dt >= limit {
            return Err(Error::InvalidInput(format!(
                "dt = {dt:?} s makes the velocity lag unstable: it must be < 2 * min(tau_v, tau_omega) = {limit:?} s"
            )));
        }
        Ok(())
    }

    /// One integration step from `s` under command `u` for `dt` seconds. Unchecked: callers
    /// validate with [`UnicycleModel::check_dt`] and [`check_state`] once per batch.
    #[inline]
    pub fn step(&self, s: &State, u: &Command, dt: f64) -> State {
        advance(s, u, self.gains(dt))
    }

    pub(crate) fn gains(&self, dt: f64) -> Gains {
        Gains {
            kv: dt / self.tau_v,
            kw: dt / self.tau_omega,
            dt,
        }
    }

    /// Rolls `s` forward through `commands`, writing `commands.len() + 1` states (the first is
    /// `s`) into `out`. Unchecked, allocation-free; see [`UnicycleModel::rollout`].
    ///
    /// # Panics
    /// When `out.len() != commands.len() + 1`.
    #[inline]
    pub fn rollout_into(&self, s: &State, commands: &[Command], dt: f64, out: &mut [State]) {
        assert_eq!(
            out.len(),
            commands.len() + 1,
            "rollout_into: out must hold commands + 1 states"
        );
        let g = self.gains(dt);
        out[0] = *s;
        for (k, u) in commands.iter().enumerate() {
            out[k + 1] = advance(&out[k], u, g);
        }
    }

    /// Checked rollout of a command sequence: `commands.len() + 1` states starting with `s`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a non-finite state or command, or an unstable `dt`.
    pub fn rollout(&self, s: &State, commands: &[Command], dt: f64) -> Result<Vec<State>> {
        self.check_dt(dt)?;
        check_state(s)?;
        check_commands(commands)?;
        let mut out = vec![[0.0; 5]; commands.len() + 1];
        self.rollout_into(s, commands, dt, &mut out);
        Ok(out)
    }

    /// Rolls out `m = commands.len() / steps` command sequences of `steps` commands each,
    /// sequence `i` from `states[i]` (or from `states[0]` for all when one state is given),
    /// into `out` of `m * (steps + 1)` states, sequence-major.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for inconsistent lengths, non-finite values or an unstable `dt`.
    pub fn rollout_batch(
        &self,
        states: &[State],
        commands: &[Command],
        steps: usize,
        dt: f64,
        out: &mut [State],
    ) -> Result<()> {
        self.check_dt(dt)?;
        if steps == 0 || !commands.len().is_multiple_of(steps) {
            return Err(Error::InvalidInput(format!(
                "commands hold {} entries, not a whole number of sequences of {steps} steps",
                commands.len()
            )));
        }
        let m = commands.len() / steps;
        if states.len() != 1 && states.len() != m {
            return Err(Error::InvalidInput(format!(
                "got {} start states for {m} command sequences: give 1 or {m}",
                states.len()
            )));
        }
        if out.len() != m * (steps + 1) {
            return Err(Error::InvalidInput(format!(
                "output holds {} states, expected {m} * ({steps} + 1)",
                out.len()
            )));
        }
        states.iter().try_for_each(check_state)?;
        check_commands(commands)?;
        let start = |i: usize| if states.len() == 1 { states[0] } else { states[i] };
        let g = self.gains(dt);
        let done = batch_dispatch(&start, commands, steps, g, out);
        for j in done..m {
            let traj = &mut out[j * (steps + 1)..(j + 1) * (steps + 1)];
            self.rollout_into(&start(j), &commands[j * steps..(j + 1) * steps], dt, traj);
        }
        Ok(())
    }
}

/// Sequences advanced together by [`batch_lanes`].
const LANES: usize = 4;

/// Rolls out whole groups of [`LANES`] sequences in lockstep (independent steps overlap,
/// and the lane-wise arithmetic vectorises); returns how many sequences it did.
#[inline(always)]
fn batch_lanes(
    start: &dyn Fn(usize) -> State,
    commands: &[Command],
    steps: usize,
    g: Gains,
    out: &mut [State],
) -> usize {
    let m = commands.len() / steps;
    let groups = m / LANES;
    for group in 0..groups {
        let i = group * LANES;
        let mut st = [[0.0; LANES]; 5];
        for l in 0..LANES {
            let s = start(i + l);
            for c in 0..5 {
                st[c][l] = s[c];
            }
            out[(i + l) * (steps + 1)] = s;
        }
        for k in 0..steps {
            let u: [Command; LANES] = std::array::from_fn(|l| commands[(i + l) * steps + k]);
            advance_lanes(&mut st, &u, g);
            for l in 0..LANES {
                out[(i + l) * (steps + 1) + k + 1] = [st[0][l], st[1][l], st[2][l], st[3][l], st[4][l]];
            }
        }
    }
    groups * LANES
}

/// [`batch_lanes`] compiled for AVX2 (4 lanes of f64 per instruction). Only the vector width
/// changes, not the operations: results are bit-identical to the baseline build.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn batch_lanes_avx2(
    start: &dyn Fn(usize) -> State,
    commands: &[Command],
    steps: usize,
    g: Gains,
    out: &mut [State],
) -> usize {
    batch_lanes(start, commands, steps, g, out)
}

fn batch_dispatch(
    start: &dyn Fn(usize) -> State,
    commands: &[Command],
    steps: usize,
    g: Gains,
    out: &mut [State],
) -> usize {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { batch_lanes_avx2(start, commands, steps, g, out) };
    }
    batch_lanes(start, commands, steps, g, out)
}

/// Fails unless all five state components are finite.
///
/// # Errors
/// [`Error::InvalidInput`] naming the component.
pub fn check_state(s: &State) -> Result<()> {
    const NAMES: [&str; 5] = ["x", "y", "theta", "v", "omega"];
    for (name, &v) in NAMES.iter().zip(s) {
        check_finite(&format!("state {name}"), v)?;
    }
    Ok(())
}

/// Fails unless every command component is finite.
///
/// # Errors
/// [`Error::InvalidInput`] naming the command index.
pub fn check_commands(commands: &[Command]) -> Result<()> {
    match commands
        .iter()
        .position(|u| !(u[0].is_finite() && u[1].is_finite()))
    {
        None => Ok(()),
        Some(k) => Err(Error::InvalidInput(format!(
            "command {k} must be finite, got {:?}",
            commands[k]
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Lcg;

    #[test]
    fn sin_cos_matches_the_c_library() {
        let mut rng = Lcg::new(99);
        let mut worst: f64 = 0.0;
        for k in 0..200_000 {
            let u = rng.unit();
            let a = if k % 2 == 0 {
                (2.0 * u - 1.0) * 8.0 * PI
            } else {
                (2.0 * u - 1.0) * 1e-3
            };
            let (s, c) = sin_cos(a);
            let (s0, c0) = a.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
            assert!(
                (s - s0).abs() <= 2.5e-16 * s0.abs().max(1e-3),
                "sin({a}) = {s} vs {s0}"
            );
            assert!((c - c0).abs() <= 2.5e-16, "cos({a}) = {c} vs {c0}");
        }
        for a in [0.0, PI, -PI, PI / 2.0, 1e300, f64::NAN] {
            let (s, c) = sin_cos(a);
            let (s0, c0) = a.sin_cos();
            assert!((s - s0).abs() <= 1e-15 || (s.is_nan() && s0.is_nan()), "sin({a})");
            assert!((c - c0).abs() <= 1e-15 || (c.is_nan() && c0.is_nan()), "cos({a})");
        }
    }

    #[test]
    fn wrap_is_identity_in_range_and_periodic_outside() {
        for a in [0.0, 0.1, -3.0, PI, -PI + 1e-9] {
            assert_eq!(wrap_angle(a), a);
        }
        assert_eq!(wrap_angle(-PI), PI);
        let just_above_pi = f64::from_bits(PI.to_bits() + 1);
        assert_eq!(wrap_angle(just_above_pi), PI);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-7.0) - (-7.0 + TAU)).abs() < 1e-12);
    }

    #[test]
    fn velocity_converges_and_straight_line() {
        let m = UnicycleModel::default();
        let traj = m.rollout(&[0.0; 5], &vec![[1.0, 0.0]; 200], 0.01).unwrap();
        let last = traj.last().unwrap();
        assert!((last[3] - 1.0).abs() < 1e-4);
        assert_eq!(last[1], 0.0);
        assert!(last[0] > 1.5 && last[0] < 2.0);
    }

    #[test]
    fn constant_turn_is_a_circle() {
        let m = UnicycleModel::default();
        let s = [0.0, 0.0, 0.0, 0.5, 1.0];
        let traj = m.rollout(&s, &vec![[0.5, 1.0]; 2000], 0.001).unwrap();
        // Radius v / omega = 0.5 m around (0, 0.5).
        for p in traj {
            let r = (p[0].powi(2) + (p[1] - 0.5).powi(2)).sqrt();
            assert!((r - 0.5).abs() < 2e-3, "r = {r}");
        }
    }

    #[test]
    fn unstable_dt_and_bad_values_are_rejected() {
        let m = UnicycleModel::default();
        let e = m.rollout(&[0.0; 5], &[[0.0, 0.0]], 0.2).unwrap_err();
        assert!(e.to_string().contains("0.2"), "{e}");
        assert!(m.rollout(&[0.0; 5], &[[0.0, 0.0]], 0.0).is_err());
        assert!(m
            .rollout(&[0.0, f64::NAN, 0.0, 0.0, 0.0], &[[0.0, 0.0]], 0.05)
            .is_err());
        assert!(m.rollout(&[0.0; 5], &[[f64::INFINITY, 0.0]], 0.05).is_err());
        assert!(UnicycleModel::new(-0.1, 0.1).is_err());
    }

    #[test]
    fn batch_equals_single_rollouts() {
        let m = UnicycleModel::default();
        let cmds: Vec<Command> = (0..12).map(|k| [0.1 * k as f64, 0.3 - 0.05 * k as f64]).collect();
        let starts = [
            [0.0, 0.0, 0.3, 0.2, 0.0],
            [1.0, -1.0, -2.0, 0.0, 0.5],
            [0.0, 2.0, 3.1, -0.1, 0.0],
        ];
        let mut out = vec![[0.0; 5]; 3 * 5];
        m.rollout_batch(&starts, &cmds, 4, 0.1, &mut out).unwrap();
        for i in 0..3 {
            let single = m.rollout(&starts[i], &cmds[4 * i..4 * i + 4], 0.1).unwrap();
            assert_eq!(&out[5 * i..5 * i + 5], single.as_slice());
        }
        assert!(m.rollout_batch(&starts, &cmds, 5, 0.1, &mut out).is_err());
        assert!(m.rollout_batch(&starts[..2], &cmds, 4, 0.1, &mut out).is_err());
    }
}
