//! Model Predictive Path Integral control (MPPI; Williams et al., 2017; the design of Nav2's
//! `nav2_mppi_controller`) for the unicycle with velocity lags: sample `samples` control
//! sequences of `steps` commands `(v, omega)` around a nominal sequence (the previous
//! optimum, shifted by one step), clip each to the robot's limits, roll each out with the
//! one kinematic model, score each with weighted critics, and take the softmax-weighted
//! average of the sampled sequences, smoothed over time.
//!
//! **Sampling.** Sequence `i` is `nominal + noise_i` (noise `(samples, steps, 2)`, m/s and
//! rad/s; [`sample_noise`] draws it from a seed, one xoshiro256++ stream per sample and
//! `rand_distr`'s ziggurat: Gaussian with the configured standard deviation per channel,
//! sample 0 all zeros so that the nominal itself is scored). Each
//! sequence is clipped step by step: a command moves at most `accel * dt` from the one
//! before it (from the state's velocities for the first), then into `[v_min, v_max]` and
//! `[-omega_max, omega_max]`.
//!
//! **Critics** (costs, lower is better; each a plain number per sample, in the units
//! given; the cost of a sample is the weighted sum, every weight >= 0). Means run over the
//! `steps` predicted states (or commands):
//!
//! | critic      | value                                                                    |
//! |-------------|--------------------------------------------------------------------------|
//! | `goal`      | mean distance (m) of the predicted positions to the local goal           |
//! | `path`      | mean distance (m) of the predicted positions to the global path (0 without) |
//! | `alignment` | mean absolute angle (rad) between the predicted heading and the direction of the path's nearest segment (0 without a path) |
//! | `obstacle`  | mean of `1 - min(c, obstacle_range) / obstacle_range` over the predicted clearances `c` (m) |
//! | `collision` | 1 when the rollout collides (below), else 0: a large constant cost       |
//! | `effort`    | mean of `(dv / (accel_v dt))^2 + (domega / (accel_omega dt))^2` over the command changes (the first from the state's velocities) |
//! | `forward`   | mean reverse speed `max(0, -v)` (m/s) of the commands                    |
//!
//! The local goal is the lookahead point on the path ([`crate::dwa::lookahead_point`],
//! `lookahead + lookahead_gain |v|` metres ahead) or the goal itself without a path.
//!
//! **Collision** is the DWA's chord rule for the disk of `robot_radius`: the state has
//! clearance `c_0 >= safety_margin`, and every chord between predicted states `k-1` and
//! `k` has `min(c_k-1, c_k) >= safety_margin + |v_k| dt / 2`, so that no point between the
//! samples comes closer than the margin. Clearance counts the World and the
//! [`MovingDisk`](crate::dwa::MovingDisk)s where they are at `k dt` (each `speed dt / 2` larger, as in the DWA).
//!
//! **Update.** With costs `J_i` and their minimum `J_min`, the weights are
//! `exp(-(J_i - J_min) / temperature)`, normalised; the new sequence is the weighted mean
//! of the clipped samples, smoothed by a centred moving average over `smoothing` steps
//! (truncated at the ends) and clipped again. Its rollout is checked with the same rule;
//! when it collides the cheapest collision-free sample is taken instead (`fallback`), and
//! when every sample collides, the cheapest one (`collision_free` false).

use crate::cancel::Cancel;
use crate::dwa::{
    check_robot_fields, local_goal, named_config, relevant_disks, Disks, Field, LocalGoal, Scene,
    MAX_COORDINATE,
};
use crate::error::{check_finite, check_non_negative, check_positive, Error, Result};
use crate::geometry::World;
use crate::kinematics::{advance_lanes, check_state, wrap_angle, Command, Gains, State, UnicycleModel};
use nalgebra::Point2;
use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use rayon::{ThreadPool, ThreadPoolBuilder};
use std::f64::consts::PI;

/// Number of critics.
pub const N_CRITICS: usize = 7;
/// Names of the critics, in the order of [`MppiPlan::critics`] and [`Weights::as_array`].
pub const CRITICS: [&str; N_CRITICS] = [
    "goal",
    "path",
    "alignment",
    "obstacle",
    "collision",
    "effort",
    "forward",
];
/// Most samples one plan takes.
pub const MAX_SAMPLES: usize = 1 << 20;
/// Most steps of a sequence.
pub const MAX_STEPS: usize = 10_000;
/// Most sampled commands (`samples * steps`) one plan holds: 64 MiB of noise.
pub const MAX_SAMPLED: usize = 1 << 22;
/// Most steps of the smoothing window.
pub const MAX_SMOOTHING: usize = 1001;

/// Critic weights (all >= 0), in the order of [`CRITICS`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights(pub [f64; N_CRITICS]);

impl Weights {
    /// The weights in the order of [`CRITICS`].
    pub fn as_array(&self) -> [f64; N_CRITICS] {
        self.0
    }
}

impl Default for Weights {
    fn default() -> Self {
        // goal, path, alignment, obstacle, collision, effort, forward
        Self([1.0, 1.0, 0.1, 1.0, 1e4, 0.05, 2.0])
    }
}

named_config! {
    /// MPPI parameters. Units: m, s, rad. The robot's size and limits (`robot_radius`,
    /// `v_min` .. `accel_omega`) come from the caller's robot record; the rest is tuning.
    MppiConfig in "mppi" {
    /// Time step (s) of the sequences.
    dt: f64 = 0.05,
    /// Steps per sequence.
    steps: usize = 40,
    /// Sampled sequences per plan.
    samples: usize = 1000,
    /// Standard deviation (m/s) of the linear velocity noise.
    noise_v: f64 = 0.2,
    /// Standard deviation (rad/s) of the angular velocity noise.
    noise_omega: f64 = 0.5,
    /// Softmax temperature `lambda` (cost units): lower follows the cheapest samples closer.
    temperature: f64 = 0.05,
    /// Steps of the centred moving average that smooths the result (1: none; odd).
    smoothing: usize = 5,
    /// Clearance (m) below which the obstacle critic grows.
    obstacle_range: f64 = 0.45,
    /// Lookahead (m) along the global path at standstill, ...
    lookahead: f64 = 1.0,
    /// ... plus this many metres per m/s of speed (s).
    lookahead_gain: f64 = 1.0,
    }
    extra {}
}

impl MppiConfig {
    /// Checks every field against `model` (a stable `dt`) and the size limits.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the first bad field.
    pub fn validate(&self, model: &UnicycleModel) -> Result<()> {
        check_robot_fields!(self);
        model.check_dt(self.dt)?;
        if !(1..=MAX_STEPS).contains(&self.steps) {
            return Err(Error::InvalidInput(format!(
                "steps must be in 1..={MAX_STEPS}, got {}",
                self.steps
            )));
        }
        if !(1..=MAX_SAMPLES).contains(&self.samples) {
            return Err(Error::InvalidInput(format!(
                "samples must be in 1..={MAX_SAMPLES}, got {}",
                self.samples
            )));
        }
        if self.samples.saturating_mul(self.steps) > MAX_SAMPLED {
            return Err(Error::InvalidInput(format!(
                "samples * steps must be <= {MAX_SAMPLED}, got samples = {} and steps = {}",
                self.samples, self.steps
            )));
        }
        check_non_negative("noise_v", self.noise_v)?;
        check_non_negative("noise_omega", self.noise_omega)?;
        check_positive("temperature", self.temperature)?;
        if self.smoothing.is_multiple_of(2) || self.smoothing > MAX_SMOOTHING {
            return Err(Error::InvalidInput(format!(
                "smoothing must be an odd number of steps <= {MAX_SMOOTHING}, got {}",
                self.smoothing
            )));
        }
        check_positive("obstacle_range", self.obstacle_range)?;
        check_non_negative("lookahead", self.lookahead)?;
        check_non_negative("lookahead_gain", self.lookahead_gain)?;
        for (name, w) in CRITICS.iter().zip(self.weights.as_array()) {
            check_non_negative(&format!("weight {name}"), w)?;
        }
        Ok(())
    }
}

/// SplitMix64's output function (Stafford's "Mix13"): a bijection of 64-bit words.
#[inline]
fn mix64(mut x: u64) -> u64 {
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// The generator of sample `i`'s noise for `seed`: xoshiro256++ seeded through SplitMix64
/// from the key `mix64(seed ^ mix64(i))`, distinct for every sample of a seed. Each sample
/// has a stream of its own, so the noise does not depend on how the samples are shared out
/// among threads.
fn stream(seed: u64, i: usize) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(mix64(seed ^ mix64(i as u64)))
}

/// Fills `out` (`samples * steps` commands, sample-major) with the noise of `seed`: sample 0
/// zeros, sample `i` from [`stream`]`(seed, i)`, standard normals (`rand_distr`'s ziggurat)
/// taken in pairs `(dv, domega)` and scaled by `noise_v`, `noise_omega`.
fn fill_noise(cfg: &MppiConfig, seed: u64, out: &mut [Command], pool: Option<&ThreadPool>) {
    let steps = cfg.steps;
    let fill = |(i, seq): (usize, &mut [Command])| draw(cfg, seed, i, seq);
    match pool {
        Some(p) => p.install(|| {
            out.par_chunks_mut(steps)
                .enumerate()
                .with_min_len(16)
                .for_each(fill)
        }),
        None => out.chunks_mut(steps).enumerate().for_each(fill),
    }
}

/// Fills `seq` with the noise of sample `i` of `seed` (see [`fill_noise`]).
#[inline(always)]
fn draw(cfg: &MppiConfig, seed: u64, i: usize, seq: &mut [Command]) {
    if i == 0 {
        seq.fill([0.0; 2]);
        return;
    }
    let (sv, sw) = (cfg.noise_v, cfg.noise_omega);
    let mut rng = stream(seed, i);
    for u in seq {
        let a: f64 = StandardNormal.sample(&mut rng);
        let b: f64 = StandardNormal.sample(&mut rng);
        *u = [a * sv, b * sw];
    }
}

/// The noise of one plan: `samples * steps` offsets `(dv, domega)` (m/s, rad/s), sample-
/// major, Gaussian with standard deviations `noise_v`, `noise_omega` from `seed`; sample 0
/// is all zeros (the nominal sequence itself). The same as [`MppiPlanner::noise`] with any
/// number of threads.
///
/// # Errors
/// [`Error::InvalidInput`] for a bad configuration.
///
/// ```
/// use trinav_core::mppi::{sample_noise, MppiConfig};
/// use trinav_core::UnicycleModel;
/// let cfg = MppiConfig { samples: 3, steps: 4, ..Default::default() };
/// let a = sample_noise(&cfg, &UnicycleModel::default(), 7).unwrap();
/// assert_eq!(a.len(), 12);
/// assert!(a[..4].iter().all(|u| *u == [0.0, 0.0]));
/// ```
pub fn sample_noise(cfg: &MppiConfig, model: &UnicycleModel, seed: u64) -> Result<Vec<Command>> {
    cfg.validate(model)?;
    let mut out = vec![[0.0; 2]; cfg.samples * cfg.steps];
    fill_noise(cfg, seed, &mut out, None);
    Ok(out)
}

/// What [`plan`] decided.
#[derive(Debug, Clone, PartialEq)]
pub struct MppiPlan {
    /// The first command `[v, omega]` of `sequence`.
    pub command: Command,
    /// The chosen sequence (`steps` commands): the smoothed weighted mean, or the fallback.
    pub sequence: Vec<Command>,
    /// Its rollout, `steps + 1` states from the state.
    pub trajectory: Vec<State>,
    /// Cost of every sample.
    pub costs: Vec<f64>,
    /// Critic values of every sample, in the order of [`CRITICS`].
    pub critics: Vec<[f64; N_CRITICS]>,
    /// Softmax weight of every sample (they sum to 1).
    pub weights: Vec<f64>,
    /// Critic values of the chosen sequence.
    pub chosen_critics: [f64; N_CRITICS],
    /// Smallest clearance (m) of the robot over the chosen rollout.
    pub min_clearance: f64,
    /// Whether the chosen rollout keeps the margin (module docs).
    pub collision_free: bool,
    /// True when the weighted mean collided and a sample was taken instead.
    pub fallback: bool,
    /// The local goal used.
    pub local_goal: LocalGoal,
}

impl MppiPlan {
    /// The chosen sequence advanced by one step (its last command repeated): the nominal
    /// sequence of the next plan.
    pub fn shifted(&self) -> Vec<Command> {
        let mut out = self.sequence[1..].to_vec();
        out.push(*self.sequence.last().expect("steps >= 1"));
        out
    }
}

/// The path segments a rollout can be nearest to, with their directions.
struct PathNear {
    /// `(ax, ay, dx, dy, 1 / len^2, heading)` per kept segment.
    segs: Vec<[f64; 6]>,
}

impl PathNear {
    /// Keeps the segments of `path` (non-degenerate) within `d + 2 reach` of `p`, with `d`
    /// the distance of `p` to the path: no point within `reach` of `p` is nearer to another.
    fn new(path: &[[f64; 2]], p: [f64; 2], reach: f64) -> Self {
        let all: Vec<[f64; 6]> = path
            .windows(2)
            .filter_map(|s| {
                let (dx, dy) = (s[1][0] - s[0][0], s[1][1] - s[0][1]);
                let len2 = dx * dx + dy * dy;
                (len2 > 0.0).then(|| [s[0][0], s[0][1], dx, dy, 1.0 / len2, dy.atan2(dx)])
            })
            .collect();
        let dists: Vec<f64> = all.iter().map(|s| seg_distance2(s, p[0], p[1]).sqrt()).collect();
        let d = dists.iter().copied().fold(f64::INFINITY, f64::min);
        let limit = (d + 2.0 * reach) * (1.0 + 1e-9) + 1e-9;
        let segs = all
            .into_iter()
            .zip(dists)
            .filter(|&(_, q)| q <= limit)
            .map(|(s, _)| s)
            .collect();
        Self { segs }
    }

    /// Adds, for each of `L` lanes at `(x, y)` heading `th`, the distance (m) to the nearest
    /// kept segment (the first of equally near ones) to `dist` and the absolute wrapped
    /// angle between `th` and that segment's direction to `align`; nothing without
    /// segments.
    #[inline(always)]
    // The lanes advance together so that the comparisons vectorise.
    #[allow(clippy::needless_range_loop)]
    fn accumulate<const L: usize>(
        &self,
        x: &[f64; L],
        y: &[f64; L],
        th: &[f64; L],
        dist: &mut [f64; L],
        align: &mut [f64; L],
    ) {
        let Some((first, rest)) = self.segs.split_first() else {
            return;
        };
        // Loops rather than `std::array::from_fn`: its closure is a function of its own,
        // which the compiler may keep out of line and so without the caller's AVX2.
        let mut best = [0.0; L];
        for l in 0..L {
            best[l] = seg_distance2(first, x[l], y[l]);
        }
        let mut head = [first[5]; L];
        for s in rest {
            for l in 0..L {
                let d2 = seg_distance2(s, x[l], y[l]);
                if d2 < best[l] {
                    best[l] = d2;
                    head[l] = s[5];
                }
            }
        }
        let mut a = [0.0; L];
        for l in 0..L {
            a[l] = th[l] - head[l];
        }
        // Headings and directions lie in (-pi, pi]: the difference rarely needs wrapping.
        let wrapped = a.iter().all(|&a| a > -PI && a <= PI);
        for l in 0..L {
            dist[l] += best[l].sqrt();
            align[l] += if wrapped { a[l] } else { wrap_angle(a[l]) }.abs();
        }
    }
}

/// Refuses pairs `v` (`name`'s `item`s) that are not all finite or, with `len = Some((what,
/// n))`, not `n` of them.
fn check_pairs(name: &str, item: &str, v: &[[f64; 2]], len: Option<(&str, usize)>) -> Result<()> {
    if let Some((what, n)) = len {
        if v.len() != n {
            return Err(Error::InvalidInput(format!(
                "{name} must hold {what} = {n} commands, got {}",
                v.len()
            )));
        }
    }
    if let Some(i) = v.iter().position(|u| !(u[0].is_finite() && u[1].is_finite())) {
        return Err(Error::InvalidInput(format!(
            "{name} {item} {i} must be finite, got {:?}",
            v[i]
        )));
    }
    Ok(())
}

/// Squared distance from `(x, y)` to the segment `s` (see [`PathNear`]).
#[inline(always)]
fn seg_distance2(s: &[f64; 6], x: f64, y: f64) -> f64 {
    let t = (((x - s[0]) * s[2] + (y - s[1]) * s[3]) * s[4]).clamp(0.0, 1.0);
    let (qx, qy) = (s[0] + t * s[2] - x, s[1] + t * s[3] - y);
    qx * qx + qy * qy
}

/// What every rollout of one plan shares.
struct Ctx<'a> {
    cfg: &'a MppiConfig,
    world: &'a World,
    disks: &'a Disks,
    g: Gains,
    goal: [f64; 2],
    path: Option<PathNear>,
    /// Clearance cap (m, from the centre).
    cap: f64,
    /// Cap (m, from the centre, at least `cap`) of the World's distance queries: a query
    /// that finds the World `s` farther than `cap` lets the next steps of that rollout
    /// skip their queries until they have moved `s` (the distance is 1-Lipschitz, so it
    /// stays above `cap` and the capped value is exactly `cap`).
    reach: f64,
}

/// Extra reach (m) of the World's distance queries beyond the cap: a farther query costs
/// little more, and the rollouts in open space skip most of theirs (`docs/mppi-speed.md`).
const SKIP_REACH: f64 = 1.0;

/// A bound (m) on the rounding of a distance query and of one step's motion at `(x, y)`:
/// the slack is lowered by it so that a skipped query is exactly the cap.
#[inline(always)]
fn slack_error(x: f64, y: f64) -> f64 {
    1e-12 + 1e-13 * (x.abs() + y.abs())
}

/// Clips `seq` in place: each command within `accel dt` of the one before (the state's
/// velocities before the first), then within the limits.
fn clip(cfg: &MppiConfig, state: &State, seq: &mut [Command]) {
    let (dv, dw) = (cfg.accel_v * cfg.dt, cfg.accel_omega * cfg.dt);
    let (mut pv, mut pw) = (state[3], state[4]);
    for u in seq.iter_mut() {
        let v = u[0].clamp(pv - dv, pv + dv).clamp(cfg.v_min, cfg.v_max);
        let w = u[1].clamp(pw - dw, pw + dw).clamp(-cfg.omega_max, cfg.omega_max);
        *u = [v, w];
        (pv, pw) = (v, w);
    }
}

/// The samples `nominal + noise` of `L` lanes, clipped as [`clip`] does, into `out` (`L`
/// sequences one after the other): the lanes advance together so that the clamps vectorise.
/// Every value is finite and every lower bound below its upper, so `max`/`min` clamp
/// exactly as `clamp` does.
#[inline(always)]
// The step index reads every lane at once.
#[allow(clippy::needless_range_loop)]
fn clip_lanes<const L: usize>(
    cfg: &MppiConfig,
    state: &State,
    nominal: &[Command],
    noise: &[Command],
    out: &mut [Command],
) {
    let steps = nominal.len();
    let (dv, dw) = (cfg.accel_v * cfg.dt, cfg.accel_omega * cfg.dt);
    let (mut pv, mut pw) = ([state[3]; L], [state[4]; L]);
    for k in 0..steps {
        let n = nominal[k];
        for l in 0..L {
            let e = noise[l * steps + k];
            let v = (n[0] + e[0])
                .max(pv[l] - dv)
                .min(pv[l] + dv)
                .max(cfg.v_min)
                .min(cfg.v_max);
            let w = (n[1] + e[1])
                .max(pw[l] - dw)
                .min(pw[l] + dw)
                .max(-cfg.omega_max)
                .min(cfg.omega_max);
            out[l * steps + k] = [v, w];
            (pv[l], pw[l]) = (v, w);
        }
    }
}

/// Rolls `seq` out from `state` and returns its critics and smallest clearance, writing the
/// states into `traj` when given.
fn score(
    ctx: &Ctx,
    state: &State,
    seq: &[Command],
    traj: Option<&mut Vec<State>>,
) -> ([f64; N_CRITICS], f64) {
    let [(c, m)] = score_lanes::<1>(ctx, state, [seq], traj, &mut Vec::new());
    (c, m)
}

/// [`score`] for `L` sequences in lockstep, with identical results: the kinematics and the
/// critics of all lanes advance together (structure of arrays, so that they vectorise), the
/// clearance queries of different lanes overlap in the pipeline. `traj` records lane 0.
#[inline(always)]
// The step index reads every lane's sequence at once.
#[allow(clippy::needless_range_loop)]
fn score_lanes<const L: usize>(
    ctx: &Ctx,
    state: &State,
    seqs: [&[Command]; L],
    mut traj: Option<&mut Vec<State>>,
    scratch: &mut Vec<[[f64; L]; 3]>,
) -> [([f64; N_CRITICS], f64); L] {
    let cfg = ctx.cfg;
    let mut st: [[f64; L]; 5] = std::array::from_fn(|c| [state[c]; L]);
    if let Some(t) = traj.as_deref_mut() {
        t.clear();
        t.push(*state);
    }
    // One accumulator per critic (the order of CRITICS; the collision one unused) and lane.
    let mut acc = [[0.0f64; L]; N_CRITICS];
    let (sv, sw) = (1.0 / (cfg.accel_v * cfg.dt), 1.0 / (cfg.accel_omega * cfg.dt));
    let mut pu = [[state[3]; L], [state[4]; L]];
    let steps = seqs[0].len();
    // First the rollouts and the critics that need no clearance: a loop without calls,
    // so that the steps overlap in the pipeline. Positions and speeds are kept for the
    // clearances.
    scratch.clear();
    for k in 0..steps {
        let mut u = [[0.0; 2]; L];
        for l in 0..L {
            u[l] = seqs[l][k];
        }
        advance_lanes(&mut st, &u, ctx.g);
        if let Some(t) = traj.as_deref_mut() {
            t.push([st[0][0], st[1][0], st[2][0], st[3][0], st[4][0]]);
        }
        scratch.push([st[0], st[1], st[3]]);
        for l in 0..L {
            let (gx, gy) = (st[0][l] - ctx.goal[0], st[1][l] - ctx.goal[1]);
            acc[0][l] += (gx * gx + gy * gy).sqrt();
            let (dv, dw) = ((u[l][0] - pu[0][l]) * sv, (u[l][1] - pu[1][l]) * sw);
            acc[5][l] += dv * dv + dw * dw;
            acc[6][l] += (-u[l][0]).max(0.0);
            pu[0][l] = u[l][0];
            pu[1][l] = u[l][1];
        }
        if let Some(p) = &ctx.path {
            let [a1, a2] = acc.get_disjoint_mut([1, 2]).expect("distinct critics");
            p.accumulate(&st[0], &st[1], &st[2], a1, a2);
        }
    }
    // Then the clearances, lane by lane, in the order of the steps.
    // The World's capped distance at (x, y), and a lower bound of how much farther than
    // `ctx.cap` it is (the slack): queried up to `ctx.reach`, so that the next steps can
    // skip their queries while the slack lasts (see `Ctx::reach`).
    let world = |x: f64, y: f64| {
        let q = ctx.world.distance_capped(Point2::new(x, y), ctx.reach);
        (q.min(ctx.cap), q - ctx.cap - slack_error(x, y))
    };
    let clearance = |x: f64, y: f64, k: usize, d: f64| {
        let d = if ctx.disks.is_empty() {
            d
        } else {
            ctx.disks.centre_distance(x, y, k, d)
        };
        d - cfg.robot_radius
    };
    let (w0, s0) = world(state[0], state[1]);
    let c0 = clearance(state[0], state[1], 0, w0);
    // Each step moves a lane by |v| dt (the heading's sine and cosine are within an ulp of
    // the unit circle); the factor covers that and the rounding of the products.
    let step_len = cfg.dt * (1.0 + 1e-9);
    let range = cfg.obstacle_range;
    let mut min_c = [c0; L];
    let mut collided = [c0 < cfg.safety_margin; L];
    for l in 0..L {
        // Locals rather than the lane arrays: kept in registers.
        let (mut slack, mut prev, mut least, mut hit, mut obstacle) = (s0, c0, c0, collided[l], 0.0);
        for (k, [x, y, v]) in scratch.iter().enumerate() {
            let (x, y, v) = (x[l], y[l], v[l].abs());
            slack -= v * step_len + slack_error(x, y);
            // The World's distance is 1-Lipschitz: with slack left it is still above the
            // cap, and the query would return the cap.
            let d = if slack > 0.0 {
                ctx.cap
            } else {
                let (d, s) = world(x, y);
                slack = s;
                d
            };
            let c = clearance(x, y, k + 1, d);
            least = least.min(c);
            hit |= prev.min(c) < cfg.safety_margin + 0.5 * v * cfg.dt;
            prev = c;
            // c is finite and 0 < range: max/min clamp exactly.
            obstacle += 1.0 - c.max(0.0).min(range) / range;
        }
        (min_c[l], collided[l], acc[3][l]) = (least, hit, obstacle);
    }
    let n = steps as f64;
    std::array::from_fn(|l| {
        let critics = [
            acc[0][l] / n,
            acc[1][l] / n,
            acc[2][l] / n,
            acc[3][l] / n,
            if collided[l] { 1.0 } else { 0.0 },
            acc[5][l] / n,
            acc[6][l] / n,
        ];
        (critics, min_c[l])
    })
}

/// Samples scored in lockstep.
const LANES: usize = 8;
/// Samples per unit of work shared among threads (a multiple of [`LANES`]).
const BLOCK: usize = 128;
/// Blocks between two questions to `cancel` (about 2 10^4 states: well under a millisecond).
const CHECK_EVERY: usize = 4;

/// Clips and scores one block of samples: `noise` and `sampled` hold its sequences,
/// `critics` receives theirs. Groups of [`LANES`] in lockstep, the rest one by one.
#[inline(always)]
fn score_block(
    ctx: &Ctx,
    state: &State,
    nominal: &[Command],
    noise: &[Command],
    sampled: &mut [Command],
    critics: &mut [[f64; N_CRITICS]],
) {
    let steps = nominal.len();
    let group = LANES * steps;
    let (mut scratch, mut scratch1) = (Vec::with_capacity(steps), Vec::new());
    let mut outs = critics.chunks_exact_mut(LANES);
    let mut noises = noise.chunks_exact(group);
    let mut seqs = sampled.chunks_exact_mut(group);
    for ((e, s), out) in noises.by_ref().zip(seqs.by_ref()).zip(outs.by_ref()) {
        clip_lanes::<LANES>(ctx.cfg, state, nominal, e, s);
        let lanes: [&[Command]; LANES] = std::array::from_fn(|l| &s[l * steps..(l + 1) * steps]);
        let scored = score_lanes(ctx, state, lanes, None, &mut scratch);
        for (o, (c, _)) in out.iter_mut().zip(scored) {
            *o = c;
        }
    }
    let rest = noises.remainder().chunks_exact(steps);
    let outs = outs.into_remainder();
    for ((e, s), o) in rest.zip(seqs.into_remainder().chunks_exact_mut(steps)).zip(outs) {
        clip_lanes::<1>(ctx.cfg, state, nominal, e, s);
        let lanes = [&s[..]];
        *o = score_lanes::<1>(ctx, state, lanes, None, &mut scratch1)[0].0;
    }
}

/// [`score_block`] compiled for AVX2; the same operations (no fused multiply-adds), so
/// bit-identical results. The feature has to sit on the function that does the work:
/// closures do not inherit it from a caller.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn score_block_avx2(
    ctx: &Ctx,
    state: &State,
    nominal: &[Command],
    noise: &[Command],
    sampled: &mut [Command],
    critics: &mut [[f64; N_CRITICS]],
) {
    score_block(ctx, state, nominal, noise, sampled, critics)
}

/// A block's number, clipped samples and critics.
type Block<'a> = (usize, (&'a mut [Command], &'a mut [[f64; N_CRITICS]]));

/// Clips and scores every sample, in blocks of [`BLOCK`], shared among the threads of
/// `pool` when there is one. Each block writes its own samples' slots only, and a seed's
/// noise is drawn block by block from each sample's own stream (into a buffer that stays
/// in cache rather than one for the whole plan), so the result does not depend on the
/// number of threads.
#[allow(clippy::too_many_arguments)]
fn score_all(
    ctx: &Ctx,
    state: &State,
    nominal: &[Command],
    noise: Noise<'_>,
    sampled: &mut [Command],
    critics: &mut [[f64; N_CRITICS]],
    pool: Option<&ThreadPool>,
    cancel: &dyn Cancel,
) -> Result<()> {
    #[cfg(target_arch = "x86_64")]
    let avx2 = std::arch::is_x86_feature_detected!("avx2");
    let steps = nominal.len();
    let n = BLOCK * steps;
    let work = |(b, (s, c)): Block<'_>| {
        if b % CHECK_EVERY == 0 && cancel.cancelled() {
            return Err(Error::Interrupted);
        }
        let drawn: Vec<Command>;
        let e: &[Command] = match noise {
            Noise::Given(all) => &all[b * n..b * n + s.len()],
            Noise::Seed(seed) => {
                let mut buf = vec![[0.0; 2]; s.len()];
                for (j, seq) in buf.chunks_mut(steps).enumerate() {
                    draw(ctx.cfg, seed, b * BLOCK + j, seq);
                }
                drawn = buf;
                &drawn
            }
        };
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: the CPU supports AVX2, checked above.
            unsafe { score_block_avx2(ctx, state, nominal, e, s, c) };
            return Ok(());
        }
        score_block(ctx, state, nominal, e, s, c);
        Ok(())
    };
    match pool {
        Some(p) => p.install(|| {
            sampled
                .par_chunks_mut(n)
                .zip(critics.par_chunks_mut(BLOCK))
                .enumerate()
                .try_for_each(work)
        }),
        None => sampled
            .chunks_mut(n)
            .zip(critics.chunks_mut(BLOCK))
            .enumerate()
            .try_for_each(work),
    }
}

fn cost(cfg: &MppiConfig, critics: &[f64; N_CRITICS]) -> f64 {
    critics
        .iter()
        .zip(cfg.weights.as_array())
        .map(|(c, w)| c * w)
        .sum()
}

/// Where the noise of a plan comes from.
#[derive(Debug, Clone, Copy)]
pub enum Noise<'a> {
    /// Drawn from this seed, as [`sample_noise`] draws it.
    Seed(u64),
    /// Given: `samples * steps` offsets `(dv, domega)` (m/s, rad/s), sample-major.
    Given(&'a [Command]),
}

/// An MPPI planner: a validated configuration and model, the threads it plans on, and the
/// buffer of the clipped samples, kept from one plan to the next so that a cycle allocates
/// only its result and a block's noise at a time ([`MppiPlanner::noise`] keeps a buffer of
/// its own).
///
/// The plans do not depend on the number of threads: each sample's noise has a stream of
/// its own and each sample is scored on its own; the sums over the samples run in one
/// order on the calling thread.
///
/// ```
/// use trinav_core::cancel::Never;
/// use trinav_core::mppi::{MppiConfig, MppiPlanner, Noise};
/// use trinav_core::{Bounds, UnicycleModel, World};
///
/// let world = World::new(&[[2.0, 0.0, 0.5]], Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap()).unwrap();
/// let mut one = MppiPlanner::new(MppiConfig::default(), UnicycleModel::default(), 1).unwrap();
/// let mut two = MppiPlanner::new(MppiConfig::default(), UnicycleModel::default(), 2).unwrap();
/// let s = [0.0, 0.0, 0.0, 0.0, 0.0];
/// let a = one.plan(&s, [4.0, 0.0], (&world).into(), None, None, Noise::Seed(3), &Never).unwrap();
/// let b = two.plan(&s, [4.0, 0.0], (&world).into(), None, None, Noise::Seed(3), &Never).unwrap();
/// assert!(a.collision_free && a.command[0] > 0.0);
/// assert_eq!(a, b);
/// ```
#[derive(Debug)]
pub struct MppiPlanner {
    cfg: MppiConfig,
    model: UnicycleModel,
    /// `None`: the calling thread alone.
    pool: Option<ThreadPool>,
    noise: Vec<Command>,
    sampled: Vec<Command>,
}

/// Most threads one planner starts.
pub const MAX_THREADS: usize = 256;

impl MppiPlanner {
    /// A planner of `cfg` and `model` on `threads` threads (1: the calling thread alone; 0:
    /// one per available core; the calling thread alone where threads cannot be started).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a bad configuration or more than [`MAX_THREADS`] threads.
    pub fn new(cfg: MppiConfig, model: UnicycleModel, threads: usize) -> Result<Self> {
        cfg.validate(&model)?;
        if threads > MAX_THREADS {
            return Err(Error::InvalidInput(format!(
                "threads must be at most {MAX_THREADS}, got {threads}"
            )));
        }
        let threads = match threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            t => t,
        };
        // Plans do not depend on the threads: where they cannot be started, plan alone.
        let pool = (threads > 1)
            .then(|| {
                ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|i| format!("trinav-mppi-{i}"))
                    .build()
                    .ok()
            })
            .flatten();
        Ok(Self {
            cfg,
            model,
            pool,
            noise: Vec::new(),
            sampled: Vec::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &MppiConfig {
        &self.cfg
    }

    /// The kinematic model.
    pub fn model(&self) -> &UnicycleModel {
        &self.model
    }

    /// Threads the planner works on.
    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or(1, ThreadPool::current_num_threads)
    }

    /// The noise of `seed` (as [`sample_noise`]), drawn into the planner's buffer.
    pub fn noise(&mut self, seed: u64) -> &[Command] {
        self.noise.resize(self.cfg.samples * self.cfg.steps, [0.0; 2]);
        fill_noise(&self.cfg, seed, &mut self.noise, self.pool.as_ref());
        &self.noise
    }

    /// One MPPI plan from `state` towards `goal` (m), following `path` (m, polyline) when
    /// given, avoiding the `scene`, around `nominal` (`steps` commands; `None`: the state's
    /// velocities held) with `noise`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a non-finite state, goal, path point, nominal command or
    /// given noise value, wrong lengths, coordinates beyond [`MAX_COORDINATE`], or bad disks
    /// (as the DWA's); [`Error::Interrupted`] when `cancel` asks to stop.
    #[allow(clippy::too_many_arguments)]
    pub fn plan(
        &mut self,
        state: &State,
        goal: [f64; 2],
        scene: Scene<'_>,
        path: Option<&[[f64; 2]]>,
        nominal: Option<&[Command]>,
        noise: Noise<'_>,
        cancel: &dyn Cancel,
    ) -> Result<MppiPlan> {
        let cfg = &self.cfg;
        check_state(state)?;
        check_finite("goal x", goal[0])?;
        check_finite("goal y", goal[1])?;
        let (k_samples, steps) = (cfg.samples, cfg.steps);
        if let Noise::Given(noise) = noise {
            check_pairs(
                "noise",
                "entry",
                noise,
                Some(("samples * steps", k_samples * steps)),
            )?;
        }
        if let Some(n) = nominal {
            check_pairs("nominal", "command", n, Some(("steps", steps)))?;
        }
        if let Some(p) = path {
            if p.is_empty() {
                return Err(Error::InvalidInput("path must hold at least one point".into()));
            }
            check_pairs("path", "point", p, None)?;
        }
        let horizon = steps as f64 * cfg.dt;
        // Speeds move monotonically from the state's towards commands inside the limits.
        let fastest = cfg.v_min.abs().max(cfg.v_max.abs()).max(state[3].abs());
        let reach = fastest * horizon;
        let far = |q: [f64; 2]| q[0].abs().max(q[1].abs()) > MAX_COORDINATE;
        if state[0].abs().max(state[1].abs()) + reach > MAX_COORDINATE
            || far(goal)
            || path.is_some_and(|p| p.iter().any(|&q| far(q)))
        {
            return Err(Error::InvalidInput(format!(
                "positions and the rollout's reach must be at most {MAX_COORDINATE:e} m, as must \
                 the goal and the path"
            )));
        }
        let local_goal = local_goal(path, goal, state, cfg.lookahead, cfg.lookahead_gain);
        let cap = cfg.obstacle_range.max(cfg.safety_margin + 0.5 * fastest * cfg.dt);
        let Scene { world, disks } = scene;
        let disks = relevant_disks(disks, state, steps, fastest, cfg.robot_radius, cap, cfg.dt)?;
        let ctx = Ctx {
            cfg,
            world,
            disks: &disks,
            g: self.model.gains(cfg.dt),
            goal: local_goal.point,
            path: path.map(|p| PathNear::new(p, [state[0], state[1]], reach)),
            cap: cap + cfg.robot_radius,
            reach: cap + cfg.robot_radius + SKIP_REACH,
        };
        let held;
        let nominal: &[Command] = match nominal {
            Some(n) => n,
            None => {
                held = vec![[state[3], state[4]]; steps];
                &held
            }
        };
        // The clipped samples, kept for the weighted mean.
        let sampled = &mut self.sampled;
        sampled.resize(k_samples * steps, [0.0; 2]);
        let mut critics = vec![[0.0; N_CRITICS]; k_samples];
        let pool = self.pool.as_ref();
        score_all(&ctx, state, nominal, noise, sampled, &mut critics, pool, cancel)?;
        let sampled = &self.sampled[..];
        let costs: Vec<f64> = critics.iter().map(|c| cost(cfg, c)).collect();
        let best = costs.iter().copied().fold(f64::INFINITY, f64::min);
        let mut weights: Vec<f64> = costs
            .iter()
            .map(|&c| (-(c - best) / cfg.temperature).exp())
            .collect();
        let total: f64 = weights.iter().sum();
        weights.iter_mut().for_each(|w| *w /= total);
        let mut mean = vec![[0.0; 2]; steps];
        for (i, &w) in weights.iter().enumerate() {
            if w == 0.0 {
                continue;
            }
            for (m, u) in mean.iter_mut().zip(&sampled[i * steps..(i + 1) * steps]) {
                m[0] += w * u[0];
                m[1] += w * u[1];
            }
        }
        let mut sequence = smooth(&mean, cfg.smoothing);
        clip(cfg, state, &mut sequence);
        let mut trajectory = Vec::with_capacity(steps + 1);
        let (mut chosen, mut min_clearance) = score(&ctx, state, &sequence, Some(&mut trajectory));
        let mut fallback = false;
        let mut collision_free = chosen[4] == 0.0;
        if !collision_free {
            // The cheapest collision-free sample (the first of equal ones), else the cheapest.
            let pick = |free: bool| {
                (0..k_samples)
                    .filter(|&i| !free || critics[i][4] == 0.0)
                    .min_by(|&a, &b| costs[a].total_cmp(&costs[b]))
            };
            let i = pick(true).or_else(|| pick(false)).expect("samples >= 1");
            sequence = sampled[i * steps..(i + 1) * steps].to_vec();
            (chosen, min_clearance) = score(&ctx, state, &sequence, Some(&mut trajectory));
            fallback = true;
            collision_free = chosen[4] == 0.0;
        }
        Ok(MppiPlan {
            command: sequence[0],
            sequence,
            trajectory,
            costs,
            critics,
            weights,
            chosen_critics: chosen,
            min_clearance,
            collision_free,
            fallback,
            local_goal,
        })
    }
}

/// One MPPI plan with given `noise` (`samples * steps` offsets, sample-major; see
/// [`sample_noise`]) on the calling thread: [`MppiPlanner::plan`] of a planner made for it.
///
/// # Errors
/// [`Error::InvalidInput`] for a bad configuration and as [`MppiPlanner::plan`];
/// [`Error::Interrupted`] when `cancel` asks to stop.
///
/// ```
/// use trinav_core::cancel::Never;
/// use trinav_core::mppi::{plan, sample_noise, MppiConfig};
/// use trinav_core::{Bounds, UnicycleModel, World};
///
/// let world = World::new(&[[2.0, 0.0, 0.5]], Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap()).unwrap();
/// let (cfg, model) = (MppiConfig::default(), UnicycleModel::default());
/// let noise = sample_noise(&cfg, &model, 1).unwrap();
/// let s = [0.0, 0.0, 0.0, 0.0, 0.0];
/// let out = plan(&cfg, &model, &s, [4.0, 0.0], (&world).into(), None, None, &noise, &Never).unwrap();
/// assert!(out.collision_free && out.command[0] > 0.0);
/// assert_eq!(out.trajectory.len(), cfg.steps + 1);
/// assert_eq!(out.costs.len(), cfg.samples);
/// ```
#[allow(clippy::too_many_arguments)]
pub fn plan(
    cfg: &MppiConfig,
    model: &UnicycleModel,
    state: &State,
    goal: [f64; 2],
    scene: Scene<'_>,
    path: Option<&[[f64; 2]]>,
    nominal: Option<&[Command]>,
    noise: &[Command],
    cancel: &dyn Cancel,
) -> Result<MppiPlan> {
    MppiPlanner::new(cfg.clone(), *model, 1)?.plan(
        state,
        goal,
        scene,
        path,
        nominal,
        Noise::Given(noise),
        cancel,
    )
}

/// Centred moving average of `seq` over `window` (odd) steps, truncated at the ends.
fn smooth(seq: &[Command], window: usize) -> Vec<Command> {
    let h = window / 2;
    let n = seq.len();
    (0..n)
        .map(|k| {
            let (lo, hi) = (k.saturating_sub(h), (k + h).min(n - 1));
            let m = (hi - lo + 1) as f64;
            let s = seq[lo..=hi]
                .iter()
                .fold([0.0, 0.0], |a, u| [a[0] + u[0], a[1] + u[1]]);
            [s[0] / m, s[1] / m]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cancel::Never;
    use crate::dwa::MovingDisk;
    use crate::geometry::Bounds;
    use crate::kinematics::advance;

    fn world(circles: &[[f64; 3]]) -> World {
        World::new(circles, Bounds::new(-10.0, 10.0, -10.0, 10.0).unwrap()).unwrap()
    }

    #[test]
    fn noise_is_seeded_and_has_the_asked_spread() {
        let cfg = MppiConfig {
            samples: 2001,
            steps: 50,
            ..Default::default()
        };
        let m = UnicycleModel::default();
        let a = sample_noise(&cfg, &m, 3).unwrap();
        assert_eq!(a, sample_noise(&cfg, &m, 3).unwrap());
        assert_ne!(a, sample_noise(&cfg, &m, 4).unwrap());
        let rest = &a[cfg.steps..];
        let n = rest.len() as f64;
        for (c, sd) in [(0, cfg.noise_v), (1, cfg.noise_omega)] {
            let mean = rest.iter().map(|u| u[c]).sum::<f64>() / n;
            let var = rest.iter().map(|u| (u[c] - mean).powi(2)).sum::<f64>() / n;
            assert!(mean.abs() < 4.0 * sd / n.sqrt(), "{mean}");
            assert!((var.sqrt() / sd - 1.0).abs() < 0.01, "{}", var.sqrt());
            // The shape: kurtosis 3, and the two-sided 2 and 3 sigma tails of the normal.
            let m4 = rest.iter().map(|u| (u[c] - mean).powi(4)).sum::<f64>() / n;
            assert!((m4 / (var * var) - 3.0).abs() < 0.05, "{}", m4 / (var * var));
            for (k, p) in [(2.0, 0.045_500_26), (3.0, 0.002_699_80)] {
                let out = rest.iter().filter(|u| u[c].abs() > k * sd).count() as f64 / n;
                assert!((out - p).abs() < 5.0 * (p / n).sqrt(), "{k}: {out}");
            }
        }
    }

    #[test]
    fn plans_do_not_depend_on_the_threads() {
        // 2 blocks and a remainder of lanes; moving disks and a path too.
        let cfg = MppiConfig {
            samples: 2 * BLOCK + LANES + 1,
            steps: 30,
            ..Default::default()
        };
        let m = UnicycleModel::default();
        let w = world(&[[2.0, 0.3, 0.4], [3.5, -0.8, 0.5], [1.2, -1.5, 0.3]]);
        let disks = [MovingDisk {
            x: 2.5,
            y: 1.5,
            r: 0.3,
            vx: 0.0,
            vy: -0.6,
        }];
        let scene = Scene {
            world: &w,
            disks: &disks,
        };
        let path = [[0.0, 0.0], [2.0, 1.0], [5.0, 0.0]];
        let s = [0.0, 0.0, 0.2, 0.3, 0.1];
        let given = sample_noise(&cfg, &m, 11).unwrap();
        let want = plan(&cfg, &m, &s, [5.0, 0.0], scene, Some(&path), None, &given, &Never).unwrap();
        for threads in [1, 2, 3] {
            let mut p = MppiPlanner::new(cfg.clone(), m, threads).unwrap();
            assert_eq!(p.noise(11), &given[..]);
            for _ in 0..2 {
                // Again on the planner's reused buffers.
                let got = p.plan(&s, [5.0, 0.0], scene, Some(&path), None, Noise::Seed(11), &Never);
                assert_eq!(got.unwrap(), want, "{threads} threads");
            }
        }
    }

    #[test]
    fn plans_are_deterministic_within_limits_and_collision_free() {
        let mut rng = crate::test_rng::Lcg::new(5);
        let m = UnicycleModel::default();
        let cfg = MppiConfig {
            samples: 200,
            ..Default::default()
        };
        for trial in 0..20 {
            let mut u = || rng.unit();
            let circles: Vec<[f64; 3]> = (0..15)
                .map(|_| [u() * 8.0 - 2.0, u() * 8.0 - 4.0, 0.1 + 0.4 * u()])
                .filter(|c| c[0].hypot(c[1]) > c[2] + 0.5)
                .collect();
            let w = world(&circles);
            let s = [0.0, 0.0, u() * 6.0 - 3.0, u() * 0.6, u() - 0.5];
            let noise = sample_noise(&cfg, &m, trial).unwrap();
            let go = || plan(&cfg, &m, &s, [6.0, 0.0], (&w).into(), None, None, &noise, &Never).unwrap();
            let a = go();
            assert_eq!(a, go());
            let (dv, dw) = (cfg.accel_v * cfg.dt, cfg.accel_omega * cfg.dt);
            let mut prev = [s[3], s[4]];
            for c in &a.sequence {
                assert!(c[0] >= cfg.v_min && c[0] <= cfg.v_max && c[1].abs() <= cfg.omega_max);
                assert!((c[0] - prev[0]).abs() <= dv + 1e-12 && (c[1] - prev[1]).abs() <= dw + 1e-12);
                prev = *c;
            }
            assert!((a.weights.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            if a.collision_free {
                for t in &a.trajectory {
                    assert!(w.distance(Point2::new(t[0], t[1])) - cfg.robot_radius >= cfg.safety_margin);
                }
            }
        }
    }

    /// The obstacle and collision critics of every sample, bit for bit, from rollouts by
    /// the scalar model and a World query at every state: the skipped queries change
    /// nothing.
    #[test]
    fn skipped_queries_change_no_critic() {
        let mut rng = crate::test_rng::Lcg::new(23);
        let m = UnicycleModel::default();
        let cfg = MppiConfig {
            samples: 2 * LANES + 3,
            steps: 60,
            noise_omega: 1.0,
            ..Default::default()
        };
        let g = m.gains(cfg.dt);
        let cap = cfg
            .obstacle_range
            .max(cfg.safety_margin + 0.5 * cfg.v_max * cfg.dt)
            + cfg.robot_radius;
        let (mut skipped_world, mut near) = (0usize, 0usize);
        for trial in 0..40 {
            let mut u = || rng.unit();
            let n = 3 + trial % 25;
            let circles: Vec<[f64; 3]> = (0..n)
                .map(|_| [u() * 8.0 - 3.0, u() * 8.0 - 4.0, 0.05 + 0.5 * u()])
                .filter(|c| c[0].hypot(c[1]) > c[2] + 0.4)
                .collect();
            let w = world(&circles);
            let disks = [MovingDisk {
                x: 1.5,
                y: 1.0,
                r: 0.3,
                vx: 0.1,
                vy: -0.5,
            }];
            let with_disks = trial % 3 == 0;
            let scene = Scene {
                world: &w,
                disks: if with_disks { &disks } else { &[] },
            };
            let s = [0.0, 0.0, u() * 6.0 - 3.0, u() * 0.8, u() - 0.5];
            let noise = sample_noise(&cfg, &m, trial).unwrap();
            let out = plan(&cfg, &m, &s, [6.0, 0.0], scene, None, None, &noise, &Never).unwrap();
            let clear = |t: &State, k: usize| {
                let mut d = w.distance(Point2::new(t[0], t[1])).min(cap);
                if with_disks {
                    for c in &disks {
                        let tk = k as f64 * cfg.dt;
                        let (x, y) = (c.x + c.vx * tk, c.y + c.vy * tk);
                        let r = c.r + 0.5 * c.vx.hypot(c.vy) * cfg.dt;
                        let (dx, dy) = (t[0] - x, t[1] - y);
                        let e = (dx * dx + dy * dy).sqrt() - r;
                        d = d.min(e);
                    }
                }
                d - cfg.robot_radius
            };
            for i in 0..cfg.samples {
                let mut seq: Vec<Command> = (0..cfg.steps)
                    .map(|k| {
                        let e = noise[i * cfg.steps + k];
                        [s[3] + e[0], s[4] + e[1]]
                    })
                    .collect();
                clip(&cfg, &s, &mut seq);
                let mut t = s;
                let mut prev = clear(&t, 0);
                let (mut obstacle, mut collided) = (0.0, prev < cfg.safety_margin);
                for (k, c) in seq.iter().enumerate() {
                    t = advance(&t, c, g);
                    let d = clear(&t, k + 1);
                    near += usize::from(d + cfg.robot_radius < cap);
                    skipped_world += usize::from(w.distance(Point2::new(t[0], t[1])) > cap + 0.1);
                    collided |= prev.min(d) < cfg.safety_margin + 0.5 * t[3].abs() * cfg.dt;
                    prev = d;
                    obstacle += 1.0 - d.max(0.0).min(cfg.obstacle_range) / cfg.obstacle_range;
                }
                let got = out.critics[i];
                assert_eq!(got[3], obstacle / cfg.steps as f64, "trial {trial} sample {i}");
                assert_eq!(got[4], f64::from(u8::from(collided)), "trial {trial} sample {i}");
            }
        }
        // Both kinds of state occur: below the cap, and far enough for skipped queries.
        assert!(near > 1000 && skipped_world > 1000, "{near} {skipped_world}");
    }

    #[test]
    fn bad_input_is_refused() {
        let m = UnicycleModel::default();
        let cfg = MppiConfig {
            samples: 4,
            steps: 5,
            ..Default::default()
        };
        let w = world(&[]);
        let noise = sample_noise(&cfg, &m, 0).unwrap();
        let s = [0.0; 5];
        assert!(plan(
            &cfg,
            &m,
            &s,
            [1.0, 0.0],
            (&w).into(),
            None,
            None,
            &noise[1..],
            &Never
        )
        .is_err());
        let mut bad = noise.clone();
        bad[3][1] = f64::NAN;
        assert!(plan(&cfg, &m, &s, [1.0, 0.0], (&w).into(), None, None, &bad, &Never).is_err());
        assert!(plan(
            &cfg,
            &m,
            &s,
            [1.0, 0.0],
            (&w).into(),
            None,
            Some(&[[0.0; 2]; 4]),
            &noise,
            &Never
        )
        .is_err());
        for c in [
            MppiConfig {
                temperature: 0.0,
                ..cfg.clone()
            },
            MppiConfig {
                smoothing: 4,
                ..cfg.clone()
            },
            MppiConfig {
                samples: MAX_SAMPLES,
                steps: 100,
                ..cfg.clone()
            },
            MppiConfig {
                weights: Weights([-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
                ..cfg.clone()
            },
        ] {
            assert!(c.validate(&m).is_err(), "{c:?}");
        }
        let stop = || true;
        let cfg = MppiConfig::default();
        let noise = sample_noise(&cfg, &m, 0).unwrap();
        let e = plan(&cfg, &m, &s, [1.0, 0.0], (&w).into(), None, None, &noise, &stop);
        assert_eq!(e, Err(Error::Interrupted));
    }
}
