//! Model Predictive Path Integral control (MPPI; Williams et al., 2017; the design of Nav2's
//! `nav2_mppi_controller`) for the unicycle with velocity lags: sample `samples` control
//! sequences of `steps` commands `(v, omega)` around a nominal sequence (the previous
//! optimum, shifted by one step), clip each to the robot's limits, roll each out with the
//! one kinematic model, score each with weighted critics, and take the softmax-weighted
//! average of the sampled sequences, smoothed over time.
//!
//! **Sampling.** Sequence `i` is `nominal + noise_i` (noise `(samples, steps, 2)`, m/s and
//! rad/s; [`sample_noise`] draws it from a seed with xoshiro256++ and the ziggurat:
//! Gaussian with the configured standard deviation per channel, sample 0 all zeros so that
//! the nominal itself is scored). Each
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

use crate::cancel::{Cancel, Every};
use crate::dwa::{lookahead_point, relevant_disks, Disks, Field, LocalGoal, Scene, MAX_COORDINATE};
use crate::error::{check_finite, check_positive, Error, Result};
use crate::geometry::World;
use crate::kinematics::{advance_lanes, check_state, wrap_angle, Command, Gains, State, UnicycleModel};
use nalgebra::Point2;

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

macro_rules! mppi_config {
    ($( $(#[doc = $doc:literal])* $name:ident : $ty:ty = $default:expr, )*) => {
        /// MPPI parameters. Units: m, s, rad. The robot's size and limits (`robot_radius`,
        /// `v_min` .. `accel_omega`) come from the caller's robot record; the rest is tuning.
        #[derive(Debug, Clone, PartialEq)]
        pub struct MppiConfig {
            $( $(#[doc = $doc])* pub $name: $ty, )*
            /// Critic weights.
            pub weights: Weights,
        }

        impl Default for MppiConfig {
            fn default() -> Self {
                Self { $( $name: $default, )* weights: Weights::default() }
            }
        }

        impl MppiConfig {
            /// Names of the numeric fields, in declaration order (the weights apart).
            pub const FIELDS: &'static [&'static str] = &[$( stringify!($name) ),*];

            /// Builds a configuration from a lookup of every numeric field by name and the
            /// weights; not validated (see [`MppiConfig::validate`]).
            ///
            /// # Errors
            /// Whatever `get` returns, and [`Error::InvalidInput`] for a count field that is
            /// not a whole number >= 0.
            ///
            /// ```
            /// use trinav_core::mppi::MppiConfig;
            /// let d = MppiConfig::default();
            /// let cfg = MppiConfig::from_named(|name| Ok(d.value(name).unwrap()), d.weights).unwrap();
            /// assert_eq!(cfg, d);
            /// ```
            pub fn from_named(mut get: impl FnMut(&str) -> Result<f64>, weights: Weights) -> Result<Self> {
                Ok(Self {
                    $( $name: <$ty as Field>::from_f64(stringify!($name), get(stringify!($name))?)?, )*
                    weights,
                })
            }

            /// The value of the numeric field `name`, or `None` for an unknown name.
            pub fn value(&self, name: &str) -> Option<f64> {
                match name {
                    $( stringify!($name) => Some(<$ty as Field>::to_f64(self.$name)), )*
                    _ => None,
                }
            }
        }
    };
}

// The numeric fields convert as the DWA's do (`dwa::Field`).

mppi_config! {
    /// Radius (m) of the robot disk checked against obstacles.
    robot_radius: f64 = 0.3,
    /// Slowest linear velocity command (m/s); negative allows reversing.
    v_min: f64 = -0.2,
    /// Fastest linear velocity command (m/s).
    v_max: f64 = 0.8,
    /// Largest angular speed command (rad/s), both ways.
    omega_max: f64 = 1.2,
    /// Linear acceleration limit (m/s^2): commands change by at most `accel_v dt` a step.
    accel_v: f64 = 1.0,
    /// Angular acceleration limit (rad/s^2).
    accel_omega: f64 = 3.0,
    /// Clearance (m) a collision-free rollout keeps from every obstacle, beyond the radius.
    safety_margin: f64 = 0.02,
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

impl MppiConfig {
    /// Checks every field against `model` (a stable `dt`) and the size limits.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the first bad field.
    pub fn validate(&self, model: &UnicycleModel) -> Result<()> {
        let non_negative = |what: &str, v: f64| -> Result<()> {
            check_finite(what, v)?;
            if v < 0.0 {
                return Err(Error::InvalidInput(format!("{what} must be >= 0, got {v}")));
            }
            Ok(())
        };
        non_negative("robot_radius", self.robot_radius)?;
        non_negative("safety_margin", self.safety_margin)?;
        check_finite("v_min", self.v_min)?;
        check_finite("v_max", self.v_max)?;
        if self.v_min > self.v_max {
            return Err(Error::InvalidInput(format!(
                "v_min must be <= v_max, got v_min = {} and v_max = {}",
                self.v_min, self.v_max
            )));
        }
        non_negative("omega_max", self.omega_max)?;
        check_positive("accel_v", self.accel_v)?;
        check_positive("accel_omega", self.accel_omega)?;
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
        non_negative("noise_v", self.noise_v)?;
        non_negative("noise_omega", self.noise_omega)?;
        check_positive("temperature", self.temperature)?;
        if self.smoothing.is_multiple_of(2) || self.smoothing > MAX_SMOOTHING {
            return Err(Error::InvalidInput(format!(
                "smoothing must be an odd number of steps <= {MAX_SMOOTHING}, got {}",
                self.smoothing
            )));
        }
        check_positive("obstacle_range", self.obstacle_range)?;
        non_negative("lookahead", self.lookahead)?;
        non_negative("lookahead_gain", self.lookahead_gain)?;
        for (name, w) in CRITICS.iter().zip(self.weights.as_array()) {
            non_negative(&format!("weight {name}"), w)?;
        }
        Ok(())
    }
}

/// The seeded generator of the noise: xoshiro256++ (Blackman and Vigna), its state filled
/// by SplitMix64 from the seed.
#[derive(Debug, Clone)]
pub struct Rng([u64; 4]);

impl Rng {
    /// The generator of `seed`.
    pub fn new(seed: u64) -> Self {
        let mut z = seed;
        let mut split = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Self([split(), split(), split(), split()])
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.0;
        let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// A number uniform in `[0, 1)` from the top 53 bits.
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A number uniform in `(0, 1]` (its logarithm is finite).
    fn unit_open(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 / (1u64 << 53) as f64
    }
}

/// Standard normal numbers by the ziggurat method (Marsaglia and Tsang, 2000, in Doornik's
/// 2005 form with 128 blocks): most draws cost one random word, a multiply and a compare.
#[derive(Debug, Clone)]
pub struct Ziggurat {
    /// Right edges of the blocks (`x[0]`: the base block's virtual width, `x[128] = 0`).
    x: [f64; ZIG_BLOCKS + 1],
    /// `x[i + 1] / x[i]`: the share of block `i` inside the curve for sure.
    ratio: [f64; ZIG_BLOCKS],
}

const ZIG_BLOCKS: usize = 128;
/// Start of the tail (the base block's right edge).
const ZIG_R: f64 = 3.442619855899;
/// Area of each block.
const ZIG_V: f64 = 9.91256303526217e-3;

impl Default for Ziggurat {
    fn default() -> Self {
        Self::new()
    }
}

impl Ziggurat {
    /// The tables.
    pub fn new() -> Self {
        let mut x = [0.0; ZIG_BLOCKS + 1];
        let mut f = (-0.5 * ZIG_R * ZIG_R).exp();
        x[0] = ZIG_V / f;
        x[1] = ZIG_R;
        for i in 2..ZIG_BLOCKS {
            x[i] = (-2.0 * (ZIG_V / x[i - 1] + f).ln()).sqrt();
            f = (-0.5 * x[i] * x[i]).exp();
        }
        let ratio = std::array::from_fn(|i| x[i + 1] / x[i]);
        Self { x, ratio }
    }

    /// One standard normal number.
    #[inline]
    pub fn sample(&self, rng: &mut Rng) -> f64 {
        loop {
            let bits = rng.next_u64();
            // The block from the low 7 bits, the uniform from the top 53: disjoint bits.
            let i = (bits & 0x7F) as usize;
            let u = 2.0 * ((bits >> 11) as f64 / (1u64 << 53) as f64) - 1.0;
            if u.abs() < self.ratio[i] {
                return u * self.x[i];
            }
            if i == 0 {
                // The tail beyond R (Marsaglia, 1964).
                loop {
                    let t = rng.unit_open().ln() / ZIG_R;
                    let y = rng.unit_open().ln();
                    if -2.0 * y >= t * t {
                        return if u < 0.0 { t - ZIG_R } else { ZIG_R - t };
                    }
                }
            }
            let x = u * self.x[i];
            let f0 = (-0.5 * (self.x[i] * self.x[i] - x * x)).exp();
            let f1 = (-0.5 * (self.x[i + 1] * self.x[i + 1] - x * x)).exp();
            if f1 + rng.unit() * (f0 - f1) < 1.0 {
                return x;
            }
        }
    }
}

/// The noise of one plan: `samples * steps` offsets `(dv, domega)` (m/s, rad/s), sample-
/// major, Gaussian with standard deviations `noise_v`, `noise_omega` from `seed`; sample 0
/// is all zeros (the nominal sequence itself).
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
/// assert_eq!(a, sample_noise(&cfg, &UnicycleModel::default(), 7).unwrap());
/// ```
pub fn sample_noise(cfg: &MppiConfig, model: &UnicycleModel, seed: u64) -> Result<Vec<Command>> {
    cfg.validate(model)?;
    let mut rng = Rng::new(seed);
    let zig = Ziggurat::new();
    let mut out = vec![[0.0; 2]; cfg.samples * cfg.steps];
    for u in out.iter_mut().skip(cfg.steps) {
        let a = zig.sample(&mut rng);
        let b = zig.sample(&mut rng);
        *u = [a * cfg.noise_v, b * cfg.noise_omega];
    }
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

    /// Distance (m) of `(x, y)` to the nearest kept segment and that segment's heading
    /// (the first of equally near ones); None without segments.
    #[inline(always)]
    fn nearest(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let mut best: Option<(f64, f64)> = None;
        for s in &self.segs {
            let d2 = seg_distance2(s, x, y);
            if best.is_none_or(|(b, _)| d2 < b) {
                best = Some((d2, s[5]));
            }
        }
        best.map(|(d2, h)| (d2.sqrt(), h))
    }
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

/// Rolls `seq` out from `state` and returns its critics and smallest clearance, writing the
/// states into `traj` when given.
fn score(
    ctx: &Ctx,
    state: &State,
    seq: &[Command],
    traj: Option<&mut Vec<State>>,
) -> ([f64; N_CRITICS], f64) {
    let [(c, m)] = score_lanes::<1>(ctx, state, [seq], traj);
    (c, m)
}

/// [`score`] for `L` sequences in lockstep, with identical results: the kinematics of all
/// lanes advance together (and vectorise), the clearance queries of different lanes overlap
/// in the pipeline. `traj` records lane 0.
#[inline(always)]
// The step index reads every lane's sequence at once.
#[allow(clippy::needless_range_loop)]
fn score_lanes<const L: usize>(
    ctx: &Ctx,
    state: &State,
    seqs: [&[Command]; L],
    mut traj: Option<&mut Vec<State>>,
) -> [([f64; N_CRITICS], f64); L] {
    let cfg = ctx.cfg;
    let clearance = |x: f64, y: f64, k: usize| {
        let d = ctx.world.distance_capped(Point2::new(x, y), ctx.cap);
        let d = if ctx.disks.is_empty() {
            d
        } else {
            ctx.disks.centre_distance(x, y, k, d)
        };
        d - cfg.robot_radius
    };
    let mut st: [[f64; L]; 5] = std::array::from_fn(|c| [state[c]; L]);
    if let Some(t) = traj.as_deref_mut() {
        t.clear();
        t.push(*state);
    }
    let c0 = clearance(state[0], state[1], 0);
    let mut prev = [c0; L];
    let mut min_c = [c0; L];
    let mut collided = [c0 < cfg.safety_margin; L];
    let mut acc = [[0.0f64; N_CRITICS]; L];
    let (sv, sw) = (1.0 / (cfg.accel_v * cfg.dt), 1.0 / (cfg.accel_omega * cfg.dt));
    let mut pu = [[state[3], state[4]]; L];
    let steps = seqs[0].len();
    for k in 0..steps {
        let u: [Command; L] = std::array::from_fn(|l| seqs[l][k]);
        advance_lanes(&mut st, &u, ctx.g);
        if let Some(t) = traj.as_deref_mut() {
            t.push([st[0][0], st[1][0], st[2][0], st[3][0], st[4][0]]);
        }
        for l in 0..L {
            let (x, y, th, v) = (st[0][l], st[1][l], st[2][l], st[3][l]);
            let c = clearance(x, y, k + 1);
            min_c[l] = min_c[l].min(c);
            if prev[l].min(c) < cfg.safety_margin + 0.5 * v.abs() * cfg.dt {
                collided[l] = true;
            }
            prev[l] = c;
            let a = &mut acc[l];
            a[3] += 1.0 - c.clamp(0.0, cfg.obstacle_range) / cfg.obstacle_range;
            let (gx, gy) = (x - ctx.goal[0], y - ctx.goal[1]);
            a[0] += (gx * gx + gy * gy).sqrt();
            if let Some((d, h)) = ctx.path.as_ref().and_then(|p| p.nearest(x, y)) {
                a[1] += d;
                a[2] += wrap_angle(th - h).abs();
            }
            let (dv, dw) = ((u[l][0] - pu[l][0]) * sv, (u[l][1] - pu[l][1]) * sw);
            a[5] += dv * dv + dw * dw;
            a[6] += (-u[l][0]).max(0.0);
            pu[l] = u[l];
        }
    }
    let n = steps as f64;
    std::array::from_fn(|l| {
        let a = acc[l];
        let critics = [
            a[0] / n,
            a[1] / n,
            a[2] / n,
            a[3] / n,
            if collided[l] { 1.0 } else { 0.0 },
            a[5] / n,
            a[6] / n,
        ];
        (critics, min_c[l])
    })
}

const LANES: usize = 4;

/// Critics and costs of every clipped sample of `sampled` (`steps` commands each), groups
/// of [`LANES`] in lockstep and the rest one by one.
#[inline(always)]
fn score_all_generic(
    ctx: &Ctx,
    state: &State,
    sampled: &[Command],
    steps: usize,
    cancel: &dyn Cancel,
) -> Result<Vec<[f64; N_CRITICS]>> {
    let n = sampled.len() / steps;
    let mut out = Vec::with_capacity(n);
    // About 2 10^4 states between checks: well under a millisecond.
    let mut ticks = Every::new(cancel, (20_000 / (LANES * (steps + 1))).max(1) as u32);
    let mut groups = sampled.chunks_exact(LANES * steps);
    for group in groups.by_ref() {
        ticks.tick()?;
        let seqs: [&[Command]; LANES] = std::array::from_fn(|l| &group[l * steps..(l + 1) * steps]);
        out.extend(score_lanes(ctx, state, seqs, None).map(|(c, _)| c));
    }
    for seq in groups.remainder().chunks_exact(steps) {
        ticks.tick()?;
        out.push(score(ctx, state, seq, None).0);
    }
    Ok(out)
}

/// [`score_all_generic`] compiled for AVX2; same operations, bit-identical results.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn score_all_avx2(
    ctx: &Ctx,
    state: &State,
    sampled: &[Command],
    steps: usize,
    cancel: &dyn Cancel,
) -> Result<Vec<[f64; N_CRITICS]>> {
    score_all_generic(ctx, state, sampled, steps, cancel)
}

fn score_all(
    ctx: &Ctx,
    state: &State,
    sampled: &[Command],
    steps: usize,
    cancel: &dyn Cancel,
) -> Result<Vec<[f64; N_CRITICS]>> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { score_all_avx2(ctx, state, sampled, steps, cancel) };
    }
    score_all_generic(ctx, state, sampled, steps, cancel)
}

fn cost(cfg: &MppiConfig, critics: &[f64; N_CRITICS]) -> f64 {
    critics
        .iter()
        .zip(cfg.weights.as_array())
        .map(|(c, w)| c * w)
        .sum()
}

/// One MPPI plan from `state` towards `goal` (m), following `path` (m, polyline) when
/// given, avoiding the `scene`, around `nominal` (`steps` commands; `None`: the state's
/// velocities held) with `noise` (`samples * steps` offsets, sample-major; see
/// [`sample_noise`]).
///
/// # Errors
/// [`Error::InvalidInput`] for a bad configuration, a non-finite state, goal, path point,
/// nominal command or noise value, wrong lengths, coordinates beyond [`MAX_COORDINATE`], or
/// bad disks (as the DWA's); [`Error::Interrupted`] when `cancel` asks to stop.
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
    cfg.validate(model)?;
    check_state(state)?;
    check_finite("goal x", goal[0])?;
    check_finite("goal y", goal[1])?;
    let (k_samples, steps) = (cfg.samples, cfg.steps);
    if noise.len() != k_samples * steps {
        return Err(Error::InvalidInput(format!(
            "noise must hold samples * steps = {} commands, got {}",
            k_samples * steps,
            noise.len()
        )));
    }
    if let Some(i) = noise.iter().position(|u| !(u[0].is_finite() && u[1].is_finite())) {
        return Err(Error::InvalidInput(format!(
            "noise entry {i} must be finite, got {:?}",
            noise[i]
        )));
    }
    if let Some(n) = nominal {
        if n.len() != steps {
            return Err(Error::InvalidInput(format!(
                "nominal must hold steps = {steps} commands, got {}",
                n.len()
            )));
        }
        if let Some(i) = n.iter().position(|u| !(u[0].is_finite() && u[1].is_finite())) {
            return Err(Error::InvalidInput(format!(
                "nominal command {i} must be finite, got {:?}",
                n[i]
            )));
        }
    }
    if let Some(p) = path {
        if p.is_empty() {
            return Err(Error::InvalidInput("path must hold at least one point".into()));
        }
        if let Some(k) = p.iter().position(|q| !(q[0].is_finite() && q[1].is_finite())) {
            return Err(Error::InvalidInput(format!(
                "path point {k} must be finite, got {:?}",
                p[k]
            )));
        }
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
    let local_goal = match path {
        Some(p) => lookahead_point(
            p,
            [state[0], state[1]],
            cfg.lookahead + cfg.lookahead_gain * state[3].abs(),
        ),
        None => LocalGoal {
            point: goal,
            path_heading: None,
        },
    };
    let cap = cfg.obstacle_range.max(cfg.safety_margin + 0.5 * fastest * cfg.dt);
    let Scene { world, disks } = scene;
    let disks = relevant_disks(disks, state, steps, fastest, cfg.robot_radius, cap, cfg.dt)?;
    let ctx = Ctx {
        cfg,
        world,
        disks: &disks,
        g: model.gains(cfg.dt),
        goal: local_goal.point,
        path: path.map(|p| PathNear::new(p, [state[0], state[1]], reach)),
        cap: cap + cfg.robot_radius,
    };
    let nominal: Vec<Command> = match nominal {
        Some(n) => n.to_vec(),
        None => vec![[state[3], state[4]]; steps],
    };
    // The clipped samples, kept for the weighted mean.
    let mut sampled: Vec<Command> = Vec::with_capacity(k_samples * steps);
    for eps in noise.chunks_exact(steps) {
        let start = sampled.len();
        sampled.extend(nominal.iter().zip(eps).map(|(n, e)| [n[0] + e[0], n[1] + e[1]]));
        clip(cfg, state, &mut sampled[start..]);
    }
    let critics = score_all(&ctx, state, &sampled, steps, cancel)?;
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
    use crate::geometry::Bounds;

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
