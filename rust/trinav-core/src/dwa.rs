//! The Dynamic Window Approach (Fox, Burgard and Thrun, 1997) for a unicycle with velocity
//! lags: sample the commands reachable within one planning period, roll each out with the
//! one kinematic model, reject those that collide (or could not brake in the free space
//! left at the end), score the rest with weighted critics and take the best. Collision is
//! decided on the rollout polyline itself, not only at its samples (see `simulate`).
//!
//! Critics (each a plain number per candidate, in the units given; the score adds them with
//! the signs shown, so every weight is >= 0 and pulls the way its sign says):
//!
//! | critic     | sign | value                                                              |
//! |------------|------|--------------------------------------------------------------------|
//! | `goal`     | +    | minus the distance (m) from the rollout's end to the local goal    |
//! | `speed`    | +    | the candidate's linear velocity command (m/s)                      |
//! | `heading`  | +    | cosine of the angle between the end heading and the end-to-goal ray |
//! | `obstacle` | -    | `1 - min(c, range) / range` for the smallest clearance `c` (m) of  |
//! |            |      | the robot over the rollout: 0 far from obstacles, 1 touching       |
//! | `path`     | -    | absolute angle (rad) between the end heading and the global path's |
//! |            |      | direction at the lookahead point (0 without a path)                |
//!
//! A rollout that comes within `arrival_radius` of the goal is checked (collision, braking,
//! the obstacle critic) up to that state only: the robot stops at the goal. The goal,
//! heading and path critics still read the end of the whole horizon, so a candidate that
//! would carry the robot far past the goal scores worse than one that arrives slowly.
//!
//! No feasible candidate: a recovery command moves away from the nearest obstacle (reversing
//! from one in front, driving on from one behind) while turning the front away from it, and
//! the result says so.
//!
//! # The robot's outline: a disk or a footprint
//!
//! Without a footprint ([`DwaConfig::footprint`] `None`) the robot is the disk of
//! `robot_radius`, and the clearance of a state is the World's clearance of its centre minus
//! the radius. With a convex [`Footprint`] the clearance of a state is the footprint's signed
//! distance at the state's pose ([`World::footprint_distance_capped`]: the gap to the
//! nearest obstacle or wall, minus the penetration depth when overlapping); `robot_radius`
//! is then not read. Everything that looks at clearance (the collision rule, the braking
//! rule, the obstacle critic, the reported clearance and its cap) uses that one number.
//!
//! **The chord rule.** Between two samples the model moves along a straight chord: the pose
//! goes linearly from `(x_k, y_k, theta_k)` to `(x_k+1, y_k+1, theta_k+1)` (for the disk,
//! whose outline turning does not change, that is the straight segment of its centre). A
//! point of the robot at distance `rho` from the centre then moves at most
//! `l + rho |dtheta|` (`l` the chord's length, `dtheta = omega_k+1 dt` the turn), so every
//! point of the robot moves at most `m = l + rho_max |dtheta|`, with `rho_max` the
//! footprint's [`Footprint::circumradius`] (`m = l` for the disk). Signed distance changes
//! by no more than the largest motion of any point of the robot, so at the fraction `s` of
//! the chord the clearance is at least `max(c_k - s m, c_k+1 - (1 - s) m) >=
//! min(c_k, c_k+1) - m / 2`: a chord keeps the safety margin when both its ends have
//! clearance `>= margin + m / 2`, and that is the test (with `l = |v_k+1| dt`). It is
//! conservative: a candidate whose chords could touch an obstacle anywhere is rejected.
//!
//! **The braking rule.** A feasible rollout ends with at least its braking distance of
//! clearance: `v^2 / (2 accel_v)` for the disk; for a footprint, where braking the turn
//! sweeps the outline too, `v^2 / (2 accel_v) + rho_max omega^2 / (2 accel_omega)`, the
//! farthest any point of it moves while both velocities brake at their limits.
//!
//! **Disks.** Besides the World the planner avoids a list of [`MovingDisk`]s: circles given
//! at the plan's time, each moving at its constant velocity over the rollouts (sensed
//! obstacles the World lacks, with zero velocity; tracked movers, with their estimated
//! one). The clearance of the state `k` steps ahead counts each disk where it is at
//! `k dt`. Relative to a disk moving at speed `s` the robot's points move at most
//! `(reach + s) dt` along a chord, so for the chord rule a disk counts as `s dt / 2`
//! larger: its radius plus that is what every clearance reads. Disks that no rollout can
//! come within the clearance cap of are dropped before the rollouts.
//!
//! **Recovery with a footprint** moves along the footprint clearance's own slope: central
//! differences of [`World::footprint_distance`] in `x`, `y` and `theta` at the pose (steps
//! of `1e-6` m, scaled with the position's magnitude, and `1e-6` rad). It reverses when
//! driving forward would not increase the clearance (otherwise drives on), and turns the way
//! that increases it (by the side of the clearance's ascent when turning changes nothing).

use crate::cancel::{Cancel, Every};
use crate::error::{check_finite, check_non_negative, check_positive, Error, Result};
use crate::geometry::{Footprint, World};
use crate::kinematics::{
    advance, advance_lanes, check_state, sin_cos, wrap_angle, Gains, State, UnicycleModel,
};
use nalgebra::Point2;
use std::f64::consts::FRAC_PI_2;

/// Number of built-in critics.
pub const N_CRITICS: usize = 5;
/// Names of the critics, in the order of [`Candidate::critics`] and [`Weights::as_array`].
pub const CRITICS: [&str; N_CRITICS] = ["goal", "speed", "heading", "obstacle", "path"];

/// [`plan`] refuses coordinates (m) and rollout reaches beyond this: every position of a
/// rollout then stays below it, and squared distances stay finite numbers.
pub const MAX_COORDINATE: f64 = 1e150;

/// Most [`MovingDisk`]s one [`plan`] takes.
pub const MAX_DISKS: usize = 1 << 16;

/// A circle the planner avoids besides the World (module docs): centre `(x, y)` (m) at the
/// plan's time, radius `r` (m, >= 0), moving at the constant velocity `(vx, vy)` (m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MovingDisk {
    pub x: f64,
    pub y: f64,
    pub r: f64,
    pub vx: f64,
    pub vy: f64,
}

impl MovingDisk {
    /// A disk that does not move.
    pub fn fixed(x: f64, y: f64, r: f64) -> Self {
        Self {
            x,
            y,
            r,
            vx: 0.0,
            vy: 0.0,
        }
    }

    /// Its circle `(x, y, r)` at time `t` (s after the plan's time).
    pub fn at(&self, t: f64) -> [f64; 3] {
        [self.x + self.vx * t, self.y + self.vy * t, self.r]
    }
}

/// What a plan avoids: the World and the disks besides it (module docs).
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    pub world: &'a World,
    pub disks: &'a [MovingDisk],
}

impl<'a> From<&'a World> for Scene<'a> {
    /// The World alone.
    fn from(world: &'a World) -> Self {
        Self { world, disks: &[] }
    }
}

/// The disks one plan measures: those a rollout can come near, with the chord term added to
/// their radii (module docs), in the order of the first rollout step at which they can
/// matter. Kept as columns for the hot loop.
#[derive(Debug, Default)]
pub(crate) struct Disks {
    x: Vec<f64>,
    y: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    /// Radius plus the chord term `s dt / 2`.
    r: Vec<f64>,
    /// First rollout step at which each can come within the clearance cap (ascending).
    first: Vec<usize>,
    /// Rollout time step (s).
    dt: f64,
}

impl Disks {
    pub(crate) fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// How many (from the start) can matter at rollout step `k`.
    #[inline(always)]
    fn active(&self, k: usize) -> usize {
        self.first.partition_point(|&f| f <= k)
    }

    /// Circles `(x, y, r + chord term)` at rollout step `k` (those that can matter then).
    #[inline(always)]
    fn at_step(&self, k: usize) -> impl Iterator<Item = [f64; 3]> + '_ {
        let t = k as f64 * self.dt;
        (0..self.active(k)).map(move |i| [self.x[i] + self.vx[i] * t, self.y[i] + self.vy[i] * t, self.r[i]])
    }

    /// `min(cap, distance from (x, y) to the nearest disk's centre minus its radius)` at
    /// rollout step `k`.
    #[inline(always)]
    pub(crate) fn centre_distance(&self, x: f64, y: f64, k: usize, cap: f64) -> f64 {
        let t = k as f64 * self.dt;
        let mut best = cap;
        for i in 0..self.active(k) {
            let dx = x - (self.x[i] + self.vx[i] * t);
            let dy = y - (self.y[i] + self.vy[i] * t);
            let reach = best + self.r[i];
            let d2 = dx * dx + dy * dy;
            if d2 < reach * reach {
                best = best.min(d2.sqrt() - self.r[i]);
            }
        }
        best
    }

    /// Every disk at time 0 (for the recovery).
    fn now(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        (0..self.x.len()).map(|i| [self.x[i], self.y[i], self.r[i]])
    }

    /// The nearest disk's outward direction at `(x, y)` at time 0 and its distance, or None
    /// without disks (or on a centre).
    fn nearest(&self, x: f64, y: f64) -> Option<(f64, [f64; 2])> {
        let mut best: Option<(f64, [f64; 2])> = None;
        for c in self.now() {
            let (dx, dy) = (x - c[0], y - c[1]);
            let n = dx.hypot(dy);
            let d = n - c[2];
            if n > 0.0 && best.is_none_or(|(b, _)| d < b) {
                best = Some((d, [dx / n, dy / n]));
            }
        }
        best
    }
}

/// Checks `disks` and keeps those that a rollout of `steps` steps of `dt` (s) from `state`,
/// at speeds up to `fastest` (m/s), with points up to `extent` (m) from the centre, can
/// come within `cap` (m) of, ordered by the first step at which they can: at step `k` the
/// robot's centre lies within `fastest k dt` of the state's and a disk of speed `s` within
/// `s k dt` of where it started, so a disk whose gap exceeds `(fastest + s) k dt + extent +
/// cap` cannot matter before step `k`.
pub(crate) fn relevant_disks(
    disks: &[MovingDisk],
    state: &State,
    steps: usize,
    fastest: f64,
    extent: f64,
    cap: f64,
    dt: f64,
) -> Result<Disks> {
    if disks.len() > MAX_DISKS {
        return Err(Error::InvalidInput(format!(
            "at most {MAX_DISKS} disks, got {}",
            disks.len()
        )));
    }
    let horizon = steps as f64 * dt;
    let mut kept: Vec<(usize, MovingDisk, f64)> = Vec::new();
    for (i, d) in disks.iter().enumerate() {
        let ok = [d.x, d.y, d.vx, d.vy]
            .iter()
            .all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE)
            && d.r.is_finite()
            && d.r >= 0.0
            && d.r <= MAX_COORDINATE;
        if !ok {
            return Err(Error::InvalidInput(format!(
                "disk {i} must have finite x, y, vx, vy and a radius >= 0, all within \
                 {MAX_COORDINATE:e}, got {d:?}"
            )));
        }
        let speed = d.vx.hypot(d.vy);
        let r = d.r + 0.5 * speed * dt;
        // 1e-9 relative slack: the rollouts' own rounding never reaches a disk dropped here.
        let gap = (d.x - state[0]).hypot(d.y - state[1]) - r;
        let room = extent + cap;
        let slack = |v: f64| v * (1.0 + 1e-9) + 1e-9;
        if gap > slack((fastest + speed) * horizon + room) {
            continue;
        }
        let closing = (fastest + speed) * dt;
        let first = if gap <= slack(room) || closing <= 0.0 {
            0
        } else {
            // The last step before which it cannot matter, one step early against rounding.
            (((gap - room) / slack(closing)).floor() as usize)
                .saturating_sub(1)
                .min(steps)
        };
        kept.push((first, *d, r));
    }
    kept.sort_by_key(|&(first, _, _)| first);
    let mut out = Disks {
        dt,
        ..Disks::default()
    };
    for (first, d, r) in kept {
        out.x.push(d.x);
        out.y.push(d.y);
        out.vx.push(d.vx);
        out.vy.push(d.vy);
        out.r.push(r);
        out.first.push(first);
    }
    Ok(out)
}

/// Weights of the critics (all >= 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    pub goal: f64,
    pub speed: f64,
    pub heading: f64,
    pub obstacle: f64,
    pub path: f64,
}

impl Weights {
    /// Weights in the order of [`CRITICS`], signed as the score uses them.
    pub fn signed(&self) -> [f64; N_CRITICS] {
        [self.goal, self.speed, self.heading, -self.obstacle, -self.path]
    }

    /// Weights in the order of [`CRITICS`].
    pub fn as_array(&self) -> [f64; N_CRITICS] {
        [self.goal, self.speed, self.heading, self.obstacle, self.path]
    }
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            goal: 2.0,
            speed: 0.6,
            heading: 0.3,
            obstacle: 1.0,
            // Light: off the path, aligning with the path's direction fights the goal critic,
            // which draws the robot back to it (at 0.3 a robot beside a door, facing the
            // wall, found staying put cheaper than turning towards the door).
            path: 0.1,
        }
    }
}

/// Declares [`DwaConfig`] once: its fields, their docs and defaults, and the list of names
/// the bindings read them by ([`DwaConfig::FIELDS`], [`DwaConfig::from_named`]).
/// Declares a planner's configuration (the DWA's and the MPPI's): the struct `$name` with
/// the robot's fields (written once, here: the size, margin and limits both planners read,
/// first), its own numeric fields (each with its doc and default), `weights: Weights` and the
/// `extra` fields that are not numbers; `Default`; `FIELDS`, the numeric fields' names;
/// `from_named`, which reads them by name (how the bindings read a mapping); and `value`.
/// `Weights`, `Field` and `Result` are those of the invoking module; `$module` names it for
/// the doc example.
macro_rules! named_config {
    (
        $(#[doc = $sdoc:literal])*
        $config:ident in $module:literal {
            $( $(#[doc = $doc:literal])* $name:ident : $ty:ty = $default:expr, )*
        }
        extra {
            $( $(#[doc = $xdoc:literal])* $xname:ident : $xty:ty = $xdefault:expr, )*
        }
    ) => {
        named_config! {
            @robot
            $(#[doc = $sdoc])*
            $config in $module {
                /// Radius (m) of the robot disk checked against obstacles (the DWA does not
                /// read it when it has a footprint).
                robot_radius: f64 = 0.3,
                /// Slowest linear velocity command (m/s); negative allows reversing.
                v_min: f64 = -0.2,
                /// Fastest linear velocity command (m/s).
                v_max: f64 = 0.8,
                /// Largest angular speed command (rad/s), both ways.
                omega_max: f64 = 1.2,
                /// Linear acceleration limit (m/s^2), also the braking deceleration: a
                /// command changes by at most `accel_v dt` a step.
                accel_v: f64 = 1.0,
                /// Angular acceleration limit (rad/s^2).
                accel_omega: f64 = 3.0,
                /// Clearance (m) a feasible rollout keeps from every obstacle, beyond the
                /// radius.
                safety_margin: f64 = 0.02,
                $( $(#[doc = $doc])* $name : $ty = $default, )*
            }
            extra {
                $( $(#[doc = $xdoc])* $xname : $xty = $xdefault, )*
            }
        }
    };
    (
        @robot
        $(#[doc = $sdoc:literal])*
        $config:ident in $module:literal {
            $( $(#[doc = $doc:literal])* $name:ident : $ty:ty = $default:expr, )*
        }
        extra {
            $( $(#[doc = $xdoc:literal])* $xname:ident : $xty:ty = $xdefault:expr, )*
        }
    ) => {
        $(#[doc = $sdoc])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $config {
            $( $(#[doc = $doc])* pub $name: $ty, )*
            /// Critic weights.
            pub weights: Weights,
            $( $(#[doc = $xdoc])* pub $xname: $xty, )*
        }

        impl Default for $config {
            fn default() -> Self {
                Self { $( $name: $default, )* weights: Weights::default(), $( $xname: $xdefault, )* }
            }
        }

        impl $config {
            /// Names of the numeric fields, in declaration order (the weights apart).
            pub const FIELDS: &'static [&'static str] = &[$( stringify!($name) ),*];

            /// Builds a configuration from a lookup of every numeric field by its name (how
            /// the bindings read a mapping) and the weights, the fields that are not numbers
            /// at their defaults (set them after); not validated (see `validate`).
            ///
            /// # Errors
            /// Whatever `get` returns, and [`Error::InvalidInput`] for a count field that is
            /// not a whole number >= 0.
            ///
            #[doc = concat!("```\nuse trinav_core::", $module, "::", stringify!($config), ";")]
            #[doc = concat!("let d = ", stringify!($config), "::default();")]
            #[doc = concat!("let cfg = ", stringify!($config), "::from_named(|name| Ok(d.value(name).unwrap()), d.weights).unwrap();")]
            /// assert_eq!(cfg, d);
            /// ```
            pub fn from_named(
                mut get: impl FnMut(&str) -> Result<f64>,
                weights: Weights,
            ) -> Result<Self> {
                Ok(Self {
                    $( $name: <$ty as Field>::from_f64(stringify!($name), get(stringify!($name))?)?, )*
                    weights,
                    $( $xname: $xdefault, )*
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
pub(crate) use named_config;

/// Checks the robot's fields that the DWA's and the MPPI's configurations share (size,
/// margin, velocity and acceleration limits), naming the first bad one.
macro_rules! check_robot_fields {
    ($cfg:expr) => {{
        let cfg = $cfg;
        $crate::error::check_non_negative("robot_radius", cfg.robot_radius)?;
        $crate::error::check_non_negative("safety_margin", cfg.safety_margin)?;
        $crate::error::check_finite("v_min", cfg.v_min)?;
        $crate::error::check_finite("v_max", cfg.v_max)?;
        if cfg.v_min > cfg.v_max {
            return Err(Error::InvalidInput(format!(
                "v_min must be <= v_max, got v_min = {} and v_max = {}",
                cfg.v_min, cfg.v_max
            )));
        }
        $crate::error::check_non_negative("omega_max", cfg.omega_max)?;
        $crate::error::check_positive("accel_v", cfg.accel_v)?;
        $crate::error::check_positive("accel_omega", cfg.accel_omega)?;
    }};
}
pub(crate) use check_robot_fields;

/// A numeric configuration field, read from and reported as `f64` (the DWA's and the
/// MPPI's configurations).
pub(crate) trait Field: Sized {
    fn from_f64(name: &str, v: f64) -> Result<Self>;
    fn to_f64(self) -> f64;
}

impl Field for f64 {
    fn from_f64(_: &str, v: f64) -> Result<Self> {
        Ok(v)
    }
    fn to_f64(self) -> f64 {
        self
    }
}

impl Field for usize {
    fn from_f64(name: &str, v: f64) -> Result<Self> {
        // `contains` is false for NaN; below 2^53 every whole value is exact.
        if !((0.0..=9_007_199_254_740_992.0).contains(&v) && v.fract() == 0.0) {
            return Err(Error::InvalidInput(format!(
                "{name} must be a whole number >= 0, got {v}"
            )));
        }
        Ok(v as usize)
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
}

named_config! {
    /// DWA parameters. Units: m, s, rad. The robot's size and limits (`robot_radius` or
    /// `footprint`, `v_min` .. `accel_omega`) come from the one robot record of the caller;
    /// the rest is tuning.
    DwaConfig in "dwa" {
    /// Planning period (s): the window holds what is reachable within it.
    period: f64 = 0.1,
    /// Rollout time step (s).
    dt: f64 = 0.1,
    /// Rollout horizon (s).
    predict_time: f64 = 2.0,
    /// Linear velocity samples across the window.
    n_v: usize = 11,
    /// Angular velocity samples across the window.
    n_omega: usize = 21,
    /// Distance (m) below which clearance is penalised by the obstacle critic.
    obstacle_range: f64 = 0.45,
    /// A rollout that comes this close (m) to the goal ends there: the robot stops at the
    /// goal, so what the rollout would do afterwards neither collides nor scores. 0: off
    /// (the navigator sets it to its goal tolerance).
    arrival_radius: f64 = 0.0,
    /// Lookahead (m) along the global path at standstill ...
    lookahead: f64 = 1.0,
    /// ... growing by this many metres per m/s of speed (s).
    lookahead_gain: f64 = 1.0,
    /// Linear velocity (m/s, <= 0) of the recovery command.
    recovery_v: f64 = -0.15,
    /// Angular speed (rad/s) of the recovery command.
    recovery_omega: f64 = 0.8,
    }
    extra {
        /// The robot's convex outline (robot frame: x forward, y left, m); `None`: the disk
        /// of `robot_radius`. See the module docs for what changes with it.
        footprint: Option<Footprint> = None,
    }
}

/// Most rollout steps a configuration may ask for (`predict_time / dt`).
pub const MAX_STEPS: usize = 10_000;
/// Most sampled commands (`n_v * n_omega`).
pub const MAX_CANDIDATES: usize = 100_000;
/// Most simulated states per planning step (candidates x steps): about a second of work.
pub const MAX_STATES: usize = 50_000_000;

impl DwaConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the first bad field.
    pub fn validate(&self, model: &UnicycleModel) -> Result<()> {
        check_robot_fields!(self);
        check_positive("period", self.period)?;
        check_positive("predict_time", self.predict_time)?;
        model.check_dt(self.dt)?;
        if self.predict_time < self.dt {
            return Err(Error::InvalidInput(format!(
                "predict_time must be >= dt, got predict_time = {} and dt = {}",
                self.predict_time, self.dt
            )));
        }
        if self.n_v == 0 || self.n_omega == 0 {
            return Err(Error::InvalidInput(format!(
                "n_v and n_omega must be >= 1, got n_v = {} and n_omega = {}",
                self.n_v, self.n_omega
            )));
        }
        check_positive("obstacle_range", self.obstacle_range)?;
        check_non_negative("arrival_radius", self.arrival_radius)?;
        check_non_negative("lookahead", self.lookahead)?;
        check_non_negative("lookahead_gain", self.lookahead_gain)?;
        check_finite("recovery_v", self.recovery_v)?;
        if self.recovery_v > 0.0 {
            return Err(Error::InvalidInput(format!(
                "recovery_v must be <= 0, got {}",
                self.recovery_v
            )));
        }
        let candidates = self.n_v.saturating_mul(self.n_omega);
        if candidates > MAX_CANDIDATES {
            return Err(Error::InvalidInput(format!(
                "n_v * n_omega must be <= {MAX_CANDIDATES}, got n_v = {} and n_omega = {}",
                self.n_v, self.n_omega
            )));
        }
        // In floating point first: a huge ratio must not wrap or saturate unnoticed.
        let steps = (self.predict_time / self.dt + 0.5).floor();
        if steps > MAX_STEPS as f64 {
            return Err(Error::InvalidInput(format!(
                "predict_time / dt must give <= {MAX_STEPS} rollout steps, got predict_time = {} \
                 and dt = {} ({steps} steps)",
                self.predict_time, self.dt
            )));
        }
        let states = (candidates + 2).saturating_mul(self.steps() + 1);
        if states > MAX_STATES {
            return Err(Error::InvalidInput(format!(
                "a planning step would simulate {states} states (candidates x steps), more than \
                 {MAX_STATES}: lower n_v, n_omega or predict_time / dt"
            )));
        }
        check_non_negative("recovery_omega", self.recovery_omega)?;
        for (name, w) in CRITICS.iter().zip(self.weights.as_array()) {
            check_non_negative(&format!("weight {name}"), w)?;
        }
        Ok(())
    }

    /// Clearance (m) beyond which no decision of the planner changes: the obstacle critic's
    /// range, the largest chord test and the largest braking distance. Clearances are
    /// computed up to it ([`World::distance_capped`], [`World::footprint_distance_capped`])
    /// and reported capped at it.
    ///
    /// For the disk: `max(obstacle_range, safety_margin + v dt / 2, v^2 / (2 accel_v))`
    /// with `v` the fastest of the current speed `v0` (m/s) and the limits (the rollouts'
    /// speeds move monotonically from `v0` towards commands inside the limits while the lag
    /// does not overshoot, `dt <= tau_v`; `w0` and `model` are not read).
    ///
    /// With a footprint of circumradius `rho` the chord test and the braking distance add
    /// the turn (module docs): `safety_margin + (v + rho w) dt / 2` and the sum of
    /// `v^2 / (2 accel_v)` and `rho w^2 / (2 accel_omega)`, with `v` and `w` the largest
    /// speed and turn rate a rollout from `v0`, `w0` (rad/s) can reach under the `model`'s
    /// lags: the fastest of the current value and the limits when `dt <= tau`; when a lag
    /// overshoots (`tau < dt < 2 tau`: each step reflects the gap to the command `u` and
    /// shrinks it), the largest of `|x0|` and `|2 u - x0|` over the limits `u`.
    pub fn clearance_cap(&self, model: &UnicycleModel, v0: f64, w0: f64) -> f64 {
        let fastest = self.v_min.abs().max(self.v_max.abs()).max(v0.abs());
        let Some(fp) = &self.footprint else {
            return self
                .obstacle_range
                .max(self.safety_margin + 0.5 * fastest * self.dt)
                .max(fastest * fastest / (2.0 * self.accel_v));
        };
        let peak = |x0: f64, lo: f64, hi: f64, tau: f64| {
            let far = if self.dt > tau {
                (2.0 * lo - x0).abs().max((2.0 * hi - x0).abs())
            } else {
                lo.abs().max(hi.abs())
            };
            far.max(x0.abs())
        };
        let rho = fp.circumradius();
        let fastest = peak(v0, self.v_min, self.v_max, model.tau_v());
        let turn = peak(w0, -self.omega_max, self.omega_max, model.tau_omega());
        self.obstacle_range
            .max(self.safety_margin + 0.5 * (fastest + rho * turn) * self.dt)
            .max(fastest * fastest / (2.0 * self.accel_v) + rho * turn * turn / (2.0 * self.accel_omega))
    }

    /// Braking distance (m) at velocities `v` (m/s), `w` (rad/s): how far a point of the
    /// robot can move while both brake at their limits (module docs).
    fn braking(&self, v: f64, w: f64) -> f64 {
        let linear = v * v / (2.0 * self.accel_v);
        match &self.footprint {
            None => linear,
            Some(fp) => linear + fp.circumradius() * w * w / (2.0 * self.accel_omega),
        }
    }

    /// Rollout steps: `floor(predict_time / dt + 1/2)` (halves round up), at least 1.
    pub fn steps(&self) -> usize {
        ((self.predict_time / self.dt + 0.5).floor() as usize).max(1)
    }
}

/// The window of reachable commands `[v_lo, v_hi] x [w_lo, w_hi]` from velocities `(v, w)`.
pub fn window(cfg: &DwaConfig, v: f64, w: f64) -> [f64; 4] {
    let dv = cfg.accel_v * cfg.period;
    let dw = cfg.accel_omega * cfg.period;
    // Clip to the limits; a robot moving beyond them gets the nearest reachable band.
    let v_lo = (v - dv).clamp(cfg.v_min, cfg.v_max);
    let v_hi = (v + dv).clamp(cfg.v_min, cfg.v_max).max(v_lo);
    let w_lo = (w - dw).clamp(-cfg.omega_max, cfg.omega_max);
    let w_hi = (w + dw).clamp(-cfg.omega_max, cfg.omega_max).max(w_lo);
    [v_lo, v_hi, w_lo, w_hi]
}

/// The sampled commands: an `n_v x n_omega` lattice over the window (v-major), then the
/// current velocities and a stop, each clipped into the window and added unless present.
pub fn sample_commands(cfg: &DwaConfig, v: f64, w: f64) -> Vec<[f64; 2]> {
    let [v_lo, v_hi, w_lo, w_hi] = window(cfg, v, w);
    // Rounding must not carry a sample past the window's edge.
    let lin = |lo: f64, hi: f64, n: usize, k: usize| {
        if n == 1 {
            0.5 * (lo + hi)
        } else {
            (lo + (hi - lo) * k as f64 / (n - 1) as f64).min(hi)
        }
    };
    let mut out = Vec::with_capacity(cfg.n_v * cfg.n_omega + 2);
    for i in 0..cfg.n_v {
        for j in 0..cfg.n_omega {
            out.push([lin(v_lo, v_hi, cfg.n_v, i), lin(w_lo, w_hi, cfg.n_omega, j)]);
        }
    }
    for extra in [
        [v.clamp(v_lo, v_hi), w.clamp(w_lo, w_hi)],
        [0.0f64.clamp(v_lo, v_hi), 0.0f64.clamp(w_lo, w_hi)],
    ] {
        if !out.contains(&extra) {
            out.push(extra);
        }
    }
    out
}

/// The point the DWA steers to and the path direction there (rad), if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalGoal {
    pub point: [f64; 2],
    pub path_heading: Option<f64>,
}

/// Where a local planner at `state` `[x, y, theta, v, omega]` steers: the lookahead point
/// on `path` [`lookahead`](lookahead_point) `lookahead + gain * |v|` (m) ahead of the
/// robot, or the `goal` itself (without a direction) when there is no path.
///
/// ```
/// use trinav_core::dwa::local_goal;
/// let path = [[0.0, 0.0], [10.0, 0.0]];
/// // At 0.5 m/s, 1 m + 2 s * 0.5 m/s ahead of the nearest point (1, 0) of the path.
/// let g = local_goal(Some(&path), [10.0, 0.0], &[1.0, 0.3, 0.0, 0.5, 0.0], 1.0, 2.0);
/// assert!((g.point[0] - 3.0).abs() < 1e-12 && g.point[1] == 0.0);
/// assert_eq!(g.path_heading, Some(0.0));
/// let g = local_goal(None, [4.0, 5.0], &[0.0; 5], 1.0, 2.0);
/// assert_eq!((g.point, g.path_heading), ([4.0, 5.0], None));
/// ```
pub fn local_goal(
    path: Option<&[[f64; 2]]>,
    goal: [f64; 2],
    state: &[f64; 5],
    lookahead: f64,
    gain: f64,
) -> LocalGoal {
    match path {
        Some(p) => lookahead_point(p, [state[0], state[1]], lookahead + gain * state[3].abs()),
        None => LocalGoal {
            point: goal,
            path_heading: None,
        },
    }
}

/// The lookahead point on `path` (m, polyline): from the point of the path nearest to `p`,
/// `distance` metres further along it (the path's end if shorter); with the direction of
/// the segment it lies on. A single-point path is its point, without direction.
pub fn lookahead_point(path: &[[f64; 2]], p: [f64; 2], distance: f64) -> LocalGoal {
    if path.len() < 2 {
        return LocalGoal {
            point: path[0],
            path_heading: None,
        };
    }
    // Nearest point: segment index and fraction (the first of equally near ones).
    let (mut best, mut seg, mut frac) = (f64::INFINITY, 0usize, 0.0f64);
    for (k, s) in path.windows(2).enumerate() {
        let (ax, ay, dx, dy) = (s[0][0], s[0][1], s[1][0] - s[0][0], s[1][1] - s[0][1]);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((p[0] - ax) * dx + (p[1] - ay) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (qx, qy) = (ax + t * dx, ay + t * dy);
        let d2 = (p[0] - qx) * (p[0] - qx) + (p[1] - qy) * (p[1] - qy);
        if d2 < best {
            (best, seg, frac) = (d2, k, t);
        }
    }
    // Walk `distance` along the path from there.
    let mut left = distance;
    let mut k = seg;
    let mut t = frac;
    loop {
        let (a, b) = (path[k], path[k + 1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt();
        let remaining = (1.0 - t) * len;
        if left <= remaining || k + 2 == path.len() {
            let u = if len > 0.0 { (t + left / len).min(1.0) } else { 1.0 };
            let heading = (len > 0.0).then(|| dy.atan2(dx));
            return LocalGoal {
                point: [a[0] + u * dx, a[1] + u * dy],
                path_heading: heading,
            };
        }
        left -= remaining;
        k += 1;
        t = 0.0;
    }
}

/// One scored candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Command `[v (m/s), omega (rad/s)]`.
    pub command: [f64; 2],
    /// Neither colliding within the horizon nor unable to brake at its end.
    pub feasible: bool,
    /// Smallest clearance (m) of the robot (disk or footprint) over the rollout (up to the
    /// first collision), capped at [`DwaConfig::clearance_cap`].
    pub min_clearance: f64,
    /// Critic values in the order of [`CRITICS`].
    pub critics: [f64; N_CRITICS],
    /// Weighted score (`-inf` when infeasible).
    pub score: f64,
}

/// What [`plan`] decided.
#[derive(Debug, Clone, PartialEq)]
pub struct DwaPlan {
    /// Chosen command `[v, omega]`.
    pub command: [f64; 2],
    /// Index of the chosen candidate, `None` in recovery.
    pub best: Option<usize>,
    /// True when nothing was feasible and the recovery command was chosen.
    pub recovery: bool,
    /// Every candidate, in sampling order.
    pub candidates: Vec<Candidate>,
    /// Rollout of the chosen command, `steps + 1` states.
    pub trajectory: Vec<State>,
    /// The local goal used.
    pub local_goal: LocalGoal,
}

impl DwaPlan {
    /// Number of feasible candidates.
    pub fn n_feasible(&self) -> usize {
        self.candidates.iter().filter(|c| c.feasible).count()
    }
}

/// What rolling one candidate out found.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    /// Last state simulated (at the collision, if any; the horizon's end after arrival).
    end: State,
    /// Smallest clearance (m) of the robot at the samples checked.
    min_c: f64,
    /// Clearance (m) at the last state checked (`end`, or the arrival state).
    end_c: f64,
    /// Velocities (m/s, rad/s) at the last state checked: what the braking rule reads.
    end_vw: [f64; 2],
    collided: bool,
}

/// Where rollouts arrive: the goal and the squared arrival radius (see
/// [`DwaConfig::arrival_radius`]).
#[derive(Debug, Clone, Copy)]
struct Arrival {
    goal: [f64; 2],
    radius2: f64,
}

impl Arrival {
    #[inline(always)]
    fn reached(&self, x: f64, y: f64) -> bool {
        let (dx, dy) = (x - self.goal[0], y - self.goal[1]);
        dx * dx + dy * dy <= self.radius2
    }
}

/// How a rollout measures the robot: its clearance at a pose (capped) and the motion bound
/// of the chord rule (module docs). The planner is compiled once per outline.
trait Body: Copy {
    /// Clearance (m) of the robot at pose `(x, y, theta)` at rollout step `k`, capped.
    fn clearance(&self, world: &World, disks: &Disks, x: f64, y: f64, theta: f64, k: usize) -> f64;
    /// Largest speed (m/s) of any point of the robot at velocities `v` (m/s), `w` (rad/s).
    fn reach(&self, v: f64, w: f64) -> f64;
}

/// The disk of `radius`; clearances are computed up to `cap` (m, from the centre).
#[derive(Clone, Copy)]
struct Disk {
    radius: f64,
    cap: f64,
}

impl Body for Disk {
    #[inline(always)]
    fn clearance(&self, world: &World, disks: &Disks, x: f64, y: f64, _theta: f64, k: usize) -> f64 {
        let d = world.distance_capped(Point2::new(x, y), self.cap);
        if disks.is_empty() {
            return d - self.radius;
        }
        disks.centre_distance(x, y, k, d) - self.radius
    }
    #[inline(always)]
    fn reach(&self, v: f64, _w: f64) -> f64 {
        // Turning moves no point of the disk's outline off it.
        v.abs()
    }
}

/// A convex footprint of circumradius `rho`; clearances are computed up to `cap` (m).
#[derive(Clone, Copy)]
struct Outline<'a> {
    footprint: &'a Footprint,
    rho: f64,
    cap: f64,
}

impl Body for Outline<'_> {
    #[inline(always)]
    fn clearance(&self, world: &World, disks: &Disks, x: f64, y: f64, theta: f64, k: usize) -> f64 {
        let d = world.footprint_distance_capped(self.footprint, [x, y, theta], self.cap);
        if disks.is_empty() {
            return d;
        }
        self.footprint
            .circles_distance_capped([x, y, theta], disks.at_step(k), d)
    }
    #[inline(always)]
    fn reach(&self, v: f64, w: f64) -> f64 {
        v.abs() + self.rho * w.abs()
    }
}

/// What every rollout of one planning step shares.
#[derive(Clone, Copy)]
struct Sim<'a, B: Body> {
    world: &'a World,
    disks: &'a Disks,
    cfg: &'a DwaConfig,
    body: B,
    g: Gains,
    steps: usize,
    arrival: Arrival,
}

/// Rolls the constant command `u` out from `s`, tracking the clearance of the robot;
/// stops at the first collision, or where the rollout arrives at the goal. Between samples
/// every point of the robot moves at most `reach * dt` (`reach`: [`Body::reach`] at the
/// chord's velocities) and clearance changes no faster, so a chord keeps the safety margin
/// when both its ends have clearance >= `margin + reach * dt / 2`: that is the test (module
/// docs).
#[inline(always)]
fn simulate<B: Body>(sim: &Sim<B>, s: &State, u: [f64; 2]) -> Outcome {
    let Sim {
        world,
        disks,
        cfg,
        body,
        g,
        steps,
        arrival,
    } = *sim;
    let clearance = |st: &State, k: usize| body.clearance(world, disks, st[0], st[1], st[2], k);
    let mut st = *s;
    let mut prev = clearance(&st, 0);
    let mut min_c = prev;
    if prev < cfg.safety_margin {
        return Outcome {
            end: st,
            min_c,
            end_c: prev,
            end_vw: [st[3], st[4]],
            collided: true,
        };
    }
    let mut arrived = false;
    let mut end_vw = [st[3], st[4]];
    for k in 1..=steps {
        st = advance(&st, &u, g);
        if arrived {
            continue;
        }
        let c = clearance(&st, k);
        min_c = min_c.min(c);
        if prev.min(c) < cfg.safety_margin + 0.5 * body.reach(st[3], st[4]) * cfg.dt {
            return Outcome {
                end: st,
                min_c,
                end_c: c,
                end_vw: [st[3], st[4]],
                collided: true,
            };
        }
        prev = c;
        end_vw = [st[3], st[4]];
        // Past the goal nothing is checked (the robot stops there), but the rollout goes on
        // for the goal and heading critics: one that would carry the robot far past the
        // goal scores worse than one that arrives slowly.
        arrived = arrival.reached(st[0], st[1]);
    }
    Outcome {
        end: st,
        min_c,
        end_c: prev,
        end_vw,
        collided: false,
    }
}

/// [`simulate`] for `L` candidates in lockstep, with identical results: the kinematics of
/// all lanes advance together (and vectorise), the clearance queries of different lanes
/// overlap in the pipeline. A lane that collides keeps its outcome and idles.
#[inline(always)]
fn simulate_lanes<B: Body, const L: usize>(sim: &Sim<B>, s: &State, u: &[[f64; 2]; L]) -> [Outcome; L] {
    let Sim {
        world,
        disks,
        cfg,
        body,
        g,
        steps,
        arrival,
    } = *sim;
    let c0 = body.clearance(world, disks, s[0], s[1], s[2], 0);
    let mut out = [Outcome {
        end: *s,
        min_c: c0,
        end_c: c0,
        end_vw: [s[3], s[4]],
        collided: c0 < cfg.safety_margin,
    }; L];
    if c0 < cfg.safety_margin {
        return out;
    }
    let mut st: [[f64; L]; 5] = std::array::from_fn(|c| [s[c]; L]);
    // A lane that arrived keeps its end moving (for the critics) but is checked no more.
    let mut arrived = [false; L];
    let mut alive = L;
    for k in 1..=steps {
        advance_lanes(&mut st, u, g);
        for (l, o) in out.iter_mut().enumerate() {
            if o.collided {
                continue;
            }
            let here = [st[0][l], st[1][l], st[2][l], st[3][l], st[4][l]];
            o.end = here;
            if arrived[l] {
                continue;
            }
            let c = body.clearance(world, disks, st[0][l], st[1][l], st[2][l], k);
            o.min_c = o.min_c.min(c);
            if o.end_c.min(c) < cfg.safety_margin + 0.5 * body.reach(here[3], here[4]) * cfg.dt {
                o.collided = true;
                alive -= 1;
            }
            o.end_c = c;
            o.end_vw = [here[3], here[4]];
            arrived[l] = arrival.reached(here[0], here[1]);
        }
        if alive == 0 {
            break;
        }
    }
    out
}

const LANES: usize = 4;

/// Outcomes of all `commands`, groups of [`LANES`] in lockstep and the rest one by one.
#[inline(always)]
fn simulate_all_generic<B: Body>(
    sim: &Sim<B>,
    s: &State,
    commands: &[[f64; 2]],
    cancel: &dyn Cancel,
) -> Result<Vec<Outcome>> {
    let steps = sim.steps;
    let mut out = Vec::with_capacity(commands.len());
    // About 10^5 states between checks: a few milliseconds.
    let mut ticks = Every::new(cancel, (100_000 / (LANES * (steps + 1))).max(1) as u32);
    let mut groups = commands.chunks_exact(LANES);
    for group in groups.by_ref() {
        ticks.tick()?;
        let u: [[f64; 2]; LANES] = std::array::from_fn(|l| group[l]);
        out.extend(simulate_lanes(sim, s, &u));
    }
    out.extend(groups.remainder().iter().map(|&u| simulate(sim, s, u)));
    Ok(out)
}

/// [`simulate_all_generic`] compiled for AVX2; same operations, bit-identical results.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn simulate_all_avx2<B: Body>(
    sim: &Sim<B>,
    s: &State,
    commands: &[[f64; 2]],
    cancel: &dyn Cancel,
) -> Result<Vec<Outcome>> {
    simulate_all_generic(sim, s, commands, cancel)
}

fn simulate_all<B: Body>(
    sim: &Sim<B>,
    s: &State,
    commands: &[[f64; 2]],
    cancel: &dyn Cancel,
) -> Result<Vec<Outcome>> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { simulate_all_avx2(sim, s, commands, cancel) };
    }
    simulate_all_generic(sim, s, commands, cancel)
}

/// One DWA planning step from `state` towards `goal` (m), following `path` (m, polyline
/// from start to goal) when given, avoiding the `scene`: its World and its disks (module
/// docs).
///
/// # Errors
/// [`Error::InvalidInput`] for a bad configuration, a non-finite state, goal or path point,
/// an empty path, coordinates beyond [`MAX_COORDINATE`], a disk with a non-finite value or
/// a negative radius, or more than [`MAX_DISKS`] disks; [`Error::Interrupted`] when
/// `cancel` asks to stop.
///
/// ```
/// use trinav_core::cancel::Never;
/// use trinav_core::dwa::{plan, DwaConfig, MovingDisk, Scene};
/// use trinav_core::{Bounds, UnicycleModel, World};
///
/// let world = World::new(&[[2.0, 0.0, 0.5]], Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap()).unwrap();
/// let cfg = DwaConfig::default();
/// let out = plan(&cfg, &UnicycleModel::default(), &[0.0, 0.0, 0.0, 0.0, 0.0], [4.0, 0.0], (&world).into(), None, &Never)
///     .unwrap();
/// assert!(!out.recovery && out.command[0] >= 0.0);
/// assert_eq!(out.trajectory.len(), cfg.steps() + 1);
///
/// // A disk crossing ahead, as a tracked mover: no candidate's clearance counts it as far.
/// let mover = MovingDisk { x: 1.5, y: -1.0, r: 0.3, vx: 0.0, vy: 0.5 };
/// let out2 = plan(&cfg, &UnicycleModel::default(), &[0.0, 0.0, 0.0, 0.0, 0.0], [4.0, 0.0], Scene { world: &world, disks: &[mover] }, None, &Never)
///     .unwrap();
/// assert!(out2.candidates.iter().zip(&out.candidates).all(|(a, b)| a.min_clearance <= b.min_clearance));
/// ```
pub fn plan(
    cfg: &DwaConfig,
    model: &UnicycleModel,
    state: &State,
    goal: [f64; 2],
    scene: Scene<'_>,
    path: Option<&[[f64; 2]]>,
    cancel: &dyn Cancel,
) -> Result<DwaPlan> {
    let Scene { world, disks } = scene;
    cfg.validate(model)?;
    check_state(state)?;
    check_finite("goal x", goal[0])?;
    check_finite("goal y", goal[1])?;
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
    // Speeds move monotonically from the state's towards the limits (stable lags), so a
    // rollout moves at most `fastest * predict_time` from the state.
    let fastest = cfg.v_min.abs().max(cfg.v_max.abs()).max(state[3].abs());
    let reach = state[0].abs().max(state[1].abs()) + fastest * cfg.predict_time;
    let far = |q: [f64; 2]| q[0].abs().max(q[1].abs()) > MAX_COORDINATE;
    // No NaN here: everything is finite, and a product that overflows is +inf.
    if reach > MAX_COORDINATE || far(goal) || path.is_some_and(|p| p.iter().any(|&q| far(q))) {
        return Err(Error::InvalidInput(format!(
            "positions and the rollout's reach (|state x, y| + fastest speed * predict_time \
             = {reach:e} m) must be at most {MAX_COORDINATE:e} m, as must the goal and the path"
        )));
    }
    let local_goal = local_goal(path, goal, state, cfg.lookahead, cfg.lookahead_gain);
    let steps = cfg.steps();
    let weights = cfg.weights.signed();
    let commands = sample_commands(cfg, state[3], state[4]);
    let mut candidates = Vec::with_capacity(commands.len());
    let mut best: Option<(usize, f64)> = None;
    let arrival = Arrival {
        goal,
        radius2: cfg.arrival_radius * cfg.arrival_radius,
    };
    let g = model.gains(cfg.dt);
    let cap = cfg.clearance_cap(model, state[3], state[4]);
    let extent = cfg
        .footprint
        .as_ref()
        .map_or(cfg.robot_radius, Footprint::circumradius);
    let disks = relevant_disks(disks, state, steps, fastest, extent, cap, cfg.dt)?;
    let outcomes = match &cfg.footprint {
        None => {
            let body = Disk {
                radius: cfg.robot_radius,
                cap: cap + cfg.robot_radius,
            };
            let sim = Sim {
                world,
                disks: &disks,
                cfg,
                body,
                g,
                steps,
                arrival,
            };
            simulate_all(&sim, state, &commands, cancel)?
        }
        Some(footprint) => {
            let body = Outline {
                footprint,
                rho: footprint.circumradius(),
                cap,
            };
            let sim = Sim {
                world,
                disks: &disks,
                cfg,
                body,
                g,
                steps,
                arrival,
            };
            simulate_all(&sim, state, &commands, cancel)?
        }
    };
    for (k, (&u, o)) in commands.iter().zip(&outcomes).enumerate() {
        let (end, min_c) = (o.end, o.min_c);
        let braking = cfg.braking(o.end_vw[0], o.end_vw[1]);
        let feasible = !o.collided && braking <= o.end_c;
        let (gx, gy) = (local_goal.point[0] - end[0], local_goal.point[1] - end[1]);
        let (sin_e, cos_e) = sin_cos(end[2]);
        let dist = (gx * gx + gy * gy).sqrt();
        let heading = if dist > 0.0 {
            (cos_e * gx + sin_e * gy) / dist
        } else {
            1.0
        };
        let obstacle = 1.0 - min_c.clamp(0.0, cfg.obstacle_range) / cfg.obstacle_range;
        let path_term = local_goal
            .path_heading
            .map_or(0.0, |h| wrap_angle(end[2] - h).abs());
        let critics = [-dist, u[0], heading, obstacle, path_term];
        let score = if feasible {
            critics.iter().zip(weights).map(|(c, w)| c * w).sum()
        } else {
            f64::NEG_INFINITY
        };
        if feasible && best.is_none_or(|(_, b)| score > b) {
            best = Some((k, score));
        }
        candidates.push(Candidate {
            command: u,
            feasible,
            min_clearance: min_c,
            critics,
            score,
        });
    }
    let (command, recovery) = match best {
        Some((k, _)) => (commands[k], false),
        None => (recovery_command(cfg, state, world, &disks), true),
    };
    let trajectory = model.rollout(state, &vec![command; steps], cfg.dt)?;
    Ok(DwaPlan {
        command,
        best: best.map(|b| b.0),
        recovery,
        candidates,
        trajectory,
        local_goal,
    })
}

/// Reverse as fast as the window allows, turning the front away from the nearest obstacle.
fn recovery_command(cfg: &DwaConfig, state: &State, world: &World, disks: &Disks) -> [f64; 2] {
    let [v_lo, v_hi, w_lo, w_hi] = window(cfg, state[3], state[4]);
    if let Some(fp) = &cfg.footprint {
        let [v, w] = footprint_recovery(cfg, fp, state, world, disks);
        return [v.clamp(v_lo, v_hi), w.clamp(w_lo, w_hi)];
    }
    let p = Point2::new(state[0], state[1]);
    // Away from the nearest of the World's obstacles and the disks (where they are now).
    let away = match disks.nearest(state[0], state[1]) {
        Some((d, dir)) if d < world.distance(p) => Some(dir),
        _ => world.escape_direction(p).map(|a| [a.x, a.y]),
    };
    match away {
        Some(away) => {
            // Bearing of the obstacle seen from the robot (rad, + = on the left).
            let bearing = wrap_angle((-away[1]).atan2(-away[0]) - state[2]);
            // Back off an obstacle in front, drive off one behind; turn the front away.
            let v = if bearing.abs() <= FRAC_PI_2 {
                cfg.recovery_v
            } else {
                -cfg.recovery_v
            };
            let w = if bearing > 0.0 {
                -cfg.recovery_omega
            } else {
                cfg.recovery_omega
            };
            [v.clamp(v_lo, v_hi), w.clamp(w_lo, w_hi)]
        }
        None => [
            cfg.recovery_v.clamp(v_lo, v_hi),
            cfg.recovery_omega.clamp(w_lo, w_hi),
        ],
    }
}

/// The recovery command (before clipping to the window) of a footprint: along the slope of
/// its clearance, by central differences (module docs).
fn footprint_recovery(
    cfg: &DwaConfig,
    fp: &Footprint,
    state: &State,
    world: &World,
    disks: &Disks,
) -> [f64; 2] {
    let (x, y, th) = (state[0], state[1], state[2]);
    let h = 1e-6 * x.abs().max(y.abs()).max(1.0);
    let ht = 1e-6;
    let f = |dx: f64, dy: f64, dt: f64| {
        let pose = [x + dx, y + dy, th + dt];
        fp.circles_distance_capped(pose, disks.now(), world.footprint_distance(fp, pose))
    };
    let gx = f(h, 0.0, 0.0) - f(-h, 0.0, 0.0);
    let gy = f(0.0, h, 0.0) - f(0.0, -h, 0.0);
    let gt = f(0.0, 0.0, ht) - f(0.0, 0.0, -ht);
    if gx == 0.0 && gy == 0.0 && gt == 0.0 {
        return [cfg.recovery_v, cfg.recovery_omega];
    }
    let (sin_t, cos_t) = th.sin_cos();
    let ahead = gx * cos_t + gy * sin_t;
    let left = -gx * sin_t + gy * cos_t;
    // Back off when driving forward would not gain clearance, drive on otherwise.
    let v = if ahead <= 0.0 {
        cfg.recovery_v
    } else {
        -cfg.recovery_v
    };
    // Turn the way that gains clearance; if turning changes nothing, away from the side
    // the obstacle is on (clearance grows to the left: it is on the right).
    let w = if gt > 0.0 || (gt == 0.0 && left >= 0.0) {
        cfg.recovery_omega
    } else {
        -cfg.recovery_omega
    };
    [v, w]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Bounds;

    fn open_world() -> World {
        World::new(&[], Bounds::new(-20.0, 20.0, -20.0, 20.0).unwrap()).unwrap()
    }

    #[test]
    fn window_respects_limits() {
        let cfg = DwaConfig::default();
        let [v_lo, v_hi, w_lo, w_hi] = window(&cfg, 0.5, 0.0);
        assert!((v_lo - 0.4).abs() < 1e-12 && (v_hi - 0.6).abs() < 1e-12);
        assert!((w_lo + 0.3).abs() < 1e-12 && (w_hi - 0.3).abs() < 1e-12);
        let [_, v_hi, _, w_hi] = window(&cfg, 0.8, 1.2);
        assert_eq!((v_hi, w_hi), (0.8, 1.2));
        let cmds = sample_commands(&cfg, 0.5, 0.0);
        assert!(cmds.len() >= cfg.n_v * cfg.n_omega);
        assert!(cmds.contains(&[0.5, 0.0]));
    }

    #[test]
    fn drives_toward_the_goal_in_free_space() {
        let cfg = DwaConfig::default();
        let model = UnicycleModel::default();
        let p = plan(
            &cfg,
            &model,
            &[0.0, 0.0, 0.0, 0.5, 0.0],
            [5.0, 0.0],
            (&open_world()).into(),
            None,
            &crate::cancel::Never,
        )
        .unwrap();
        assert!(!p.recovery);
        assert!(p.command[0] > 0.5, "{:?}", p.command);
        assert!(p.command[1].abs() < 0.1);
        assert_eq!(p.trajectory.len(), cfg.steps() + 1);
    }

    #[test]
    fn boxed_in_robot_recovers_backwards() {
        let cfg = DwaConfig::default();
        let model = UnicycleModel::default();
        // Touching a circle ahead and slightly left.
        let world = World::new(&[[0.55, 0.1, 0.3]], Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap()).unwrap();
        let p = plan(
            &cfg,
            &model,
            &[0.0, 0.0, 0.0, 0.0, 0.0],
            [3.0, 0.0],
            (&world).into(),
            None,
            &crate::cancel::Never,
        )
        .unwrap();
        assert!(p.recovery && p.best.is_none() && p.n_feasible() == 0);
        assert!(p.command[0] < 0.0);
        assert!(
            p.command[1] < 0.0,
            "turns right, away from the obstacle on the left"
        );
    }

    fn rectangle() -> Footprint {
        // 0.8 m long, 0.44 m wide, the centre 0.2 m from the rear.
        Footprint::new(&[[0.6, 0.22], [-0.2, 0.22], [-0.2, -0.22], [0.6, -0.22]]).unwrap()
    }

    /// Clearance of the footprint at `k` poses along each chord of `traj` (linear in the
    /// pose), the chord's ends included.
    fn swept_clearance(world: &World, fp: &Footprint, traj: &[State], k: usize) -> f64 {
        let mut low = f64::INFINITY;
        for w in traj.windows(2) {
            for j in 0..=k {
                let s = j as f64 / k as f64;
                let turn = wrap_angle(w[1][2] - w[0][2]);
                let pose = [
                    w[0][0] + s * (w[1][0] - w[0][0]),
                    w[0][1] + s * (w[1][1] - w[0][1]),
                    w[0][2] + s * turn,
                ];
                low = low.min(world.footprint_distance(fp, pose));
            }
        }
        low
    }

    #[test]
    fn footprint_candidates_never_touch_obstacles_between_samples() {
        use crate::geometry::Obstacles;
        let mut rng = crate::test_rng::Lcg::new(5);
        let model = UnicycleModel::default();
        let (mut checked, mut rejected) = (0usize, 0usize);
        for trial in 0..60 {
            let mut u = || rng.unit();
            // Thin walls and small boxes around the robot, which sits at the origin.
            let walls: Vec<[f64; 4]> = (0..6)
                .map(|_| {
                    let (x, y, a) = (u() * 4.0 - 2.0, u() * 4.0 - 2.0, u() * 6.3);
                    [x, y, x + 0.6 * a.cos(), y + 0.6 * a.sin()]
                })
                .collect();
            let boxes: Vec<[f64; 4]> = (0..3)
                .map(|_| {
                    let (x, y) = (u() * 4.0 - 2.0, u() * 4.0 - 2.0);
                    [x, x + 0.1 + 0.3 * u(), y, y + 0.1 + 0.3 * u()]
                })
                .collect();
            let world = World::build(
                Obstacles {
                    walls: &walls,
                    boxes: &boxes,
                    ..Obstacles::default()
                },
                Bounds::new(-3.0, 3.0, -3.0, 3.0).unwrap(),
                &crate::cancel::Never,
            )
            .unwrap();
            let fp = rectangle();
            let state = [0.0, 0.0, u() * 6.3 - 3.15, u() * 0.8 - 0.1, u() * 2.4 - 1.2];
            if world.footprint_distance(&fp, [state[0], state[1], state[2]]) < 0.05 {
                continue;
            }
            let cfg = DwaConfig {
                footprint: Some(fp.clone()),
                safety_margin: [0.0, 0.02][trial % 2],
                n_v: 5,
                n_omega: 9,
                ..Default::default()
            };
            let p = plan(
                &cfg,
                &model,
                &state,
                [2.5, 2.5],
                (&world).into(),
                None,
                &crate::cancel::Never,
            )
            .unwrap();
            for c in &p.candidates {
                if !c.feasible {
                    rejected += 1;
                    continue;
                }
                let traj = model
                    .rollout(&state, &vec![c.command; cfg.steps()], cfg.dt)
                    .unwrap();
                let low = swept_clearance(&world, &fp, &traj, 16);
                assert!(low >= cfg.safety_margin - 1e-9, "{:?}: {low}", c.command);
                checked += 1;
            }
        }
        assert!(checked > 500 && rejected > 500, "{checked} {rejected}");
    }

    /// A robot outline for the disk tests: the disk of `r`, or the rectangle.
    fn outlines() -> [Option<Footprint>; 2] {
        [None, Some(rectangle())]
    }

    #[test]
    fn fixed_disks_plan_as_the_same_circles_in_the_world() {
        let mut rng = crate::test_rng::Lcg::new(11);
        let model = UnicycleModel::default();
        let bounds = Bounds::new(-4.0, 4.0, -4.0, 4.0).unwrap();
        let empty = World::new(&[], bounds).unwrap();
        let mut compared = 0;
        for trial in 0..40 {
            let mut u = || rng.unit();
            let circles: Vec<[f64; 3]> = (0..12)
                .map(|_| [u() * 6.0 - 3.0, u() * 6.0 - 3.0, 0.03 + 0.3 * u()])
                .collect();
            let world = World::new(&circles, bounds).unwrap();
            let disks: Vec<MovingDisk> = circles
                .iter()
                .map(|c| MovingDisk::fixed(c[0], c[1], c[2]))
                .collect();
            let state = [0.0, 0.0, u() * 6.3 - 3.15, u() * 0.8, u() * 1.0 - 0.5];
            let cfg = DwaConfig {
                footprint: outlines()[trial % 2].clone(),
                n_v: 5,
                n_omega: 9,
                ..Default::default()
            };
            let a = plan(
                &cfg,
                &model,
                &state,
                [3.5, 3.0],
                (&world).into(),
                None,
                &crate::cancel::Never,
            )
            .unwrap();
            let b = plan(
                &cfg,
                &model,
                &state,
                [3.5, 3.0],
                Scene {
                    world: &empty,
                    disks: &disks,
                },
                None,
                &crate::cancel::Never,
            )
            .unwrap();
            assert_eq!(a.recovery, b.recovery);
            assert_eq!(a.best, b.best, "trial {trial}");
            for (ca, cb) in a.candidates.iter().zip(&b.candidates) {
                assert_eq!(ca.feasible, cb.feasible, "trial {trial} {:?}", ca.command);
                assert!(
                    (ca.min_clearance - cb.min_clearance).abs() <= 1e-12,
                    "trial {trial}"
                );
                compared += 1;
            }
        }
        assert!(compared > 1000);
    }

    #[test]
    fn moving_disks_are_cleared_between_samples() {
        // Every feasible rollout keeps the safety margin from every disk at every moment:
        // dense poses along each chord, with the disks where they are at that moment.
        let mut rng = crate::test_rng::Lcg::new(12);
        let model = UnicycleModel::default();
        let world = World::new(&[], Bounds::new(-20.0, 20.0, -20.0, 20.0).unwrap()).unwrap();
        let (mut checked, mut rejected) = (0usize, 0usize);
        for trial in 0..60 {
            let mut u = || rng.unit();
            let disks: Vec<MovingDisk> = (0..5)
                .map(|_| {
                    let (a, d, h, s) = (u() * 6.3, 0.8 + 2.0 * u(), u() * 6.3, 1.5 * u());
                    MovingDisk {
                        x: d * a.cos(),
                        y: d * a.sin(),
                        r: 0.1 + 0.3 * u(),
                        vx: s * h.cos(),
                        vy: s * h.sin(),
                    }
                })
                .collect();
            let state = [0.0, 0.0, u() * 6.3 - 3.15, u() * 0.8, u() * 1.0 - 0.5];
            let fp = outlines()[trial % 2].clone();
            let cfg = DwaConfig {
                footprint: fp.clone(),
                safety_margin: [0.0, 0.05][(trial / 2) % 2],
                n_v: 5,
                n_omega: 9,
                ..Default::default()
            };
            let p = plan(
                &cfg,
                &model,
                &state,
                [15.0, 0.0],
                Scene {
                    world: &world,
                    disks: &disks,
                },
                None,
                &crate::cancel::Never,
            )
            .unwrap();
            for c in &p.candidates {
                if !c.feasible {
                    rejected += 1;
                    continue;
                }
                let traj = model
                    .rollout(&state, &vec![c.command; cfg.steps()], cfg.dt)
                    .unwrap();
                let k = 16;
                let mut low = f64::INFINITY;
                for (i, w) in traj.windows(2).enumerate() {
                    for j in 0..=k {
                        let s = j as f64 / k as f64;
                        let t = (i as f64 + s) * cfg.dt;
                        let turn = wrap_angle(w[1][2] - w[0][2]);
                        let pose = [
                            w[0][0] + s * (w[1][0] - w[0][0]),
                            w[0][1] + s * (w[1][1] - w[0][1]),
                            w[0][2] + s * turn,
                        ];
                        for d in &disks {
                            let [cx, cy, r] = d.at(t);
                            let gap = match &fp {
                                None => (pose[0] - cx).hypot(pose[1] - cy) - r - cfg.robot_radius,
                                Some(f) => f.circles_distance_capped(pose, [[cx, cy, r]], f64::INFINITY),
                            };
                            low = low.min(gap);
                        }
                    }
                }
                assert!(
                    low >= cfg.safety_margin - 1e-9,
                    "trial {trial} {:?}: {low}",
                    c.command
                );
                checked += 1;
            }
        }
        assert!(checked > 500 && rejected > 300, "{checked} {rejected}");
    }

    #[test]
    fn bad_disks_are_refused() {
        let cfg = DwaConfig::default();
        let model = UnicycleModel::default();
        let s = [0.0, 0.0, 0.0, 0.0, 0.0];
        for d in [
            MovingDisk {
                x: f64::NAN,
                ..MovingDisk::fixed(1.0, 0.0, 0.2)
            },
            MovingDisk {
                vy: f64::INFINITY,
                ..MovingDisk::fixed(1.0, 0.0, 0.2)
            },
            MovingDisk::fixed(1.0, 0.0, -0.1),
        ] {
            let err = plan(
                &cfg,
                &model,
                &s,
                [3.0, 0.0],
                Scene {
                    world: &open_world(),
                    disks: &[d],
                },
                None,
                &crate::cancel::Never,
            );
            assert!(matches!(err, Err(Error::InvalidInput(m)) if m.contains("disk 0")));
        }
        let many = vec![MovingDisk::fixed(9.0, 9.0, 0.1); MAX_DISKS + 1];
        assert!(plan(
            &cfg,
            &model,
            &s,
            [3.0, 0.0],
            Scene {
                world: &open_world(),
                disks: &many
            },
            None,
            &crate::cancel::Never
        )
        .is_err());
    }

    #[test]
    fn a_turning_corner_is_checked_between_samples() {
        // Turning in place at 1.2 rad/s, a corner of the rectangle sweeps 0.12 rad per step.
        // A wall pokes into the circle it sweeps, midway between two samples: at every sample
        // the footprint clears it, between them it crosses it.
        let fp = rectangle();
        let rho = fp.circumradius();
        let corner = 0.22f64.atan2(0.6);
        let a = corner + 0.06;
        let wall = [[
            (rho - 0.005) * a.cos(),
            (rho - 0.005) * a.sin(),
            (rho + 0.5) * a.cos(),
            (rho + 0.5) * a.sin(),
        ]];
        let world = World::build(
            crate::geometry::Obstacles {
                walls: &wall,
                ..Default::default()
            },
            Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap(),
            &crate::cancel::Never,
        )
        .unwrap();
        let cfg = DwaConfig {
            footprint: Some(fp.clone()),
            safety_margin: 0.0,
            v_min: 0.0,
            ..Default::default()
        };
        let model = UnicycleModel::default();
        let state = [0.0, 0.0, 0.0, 0.0, 1.2];
        let traj = model.rollout(&state, &[[0.0, 1.2]; 2], cfg.dt).unwrap();
        let at = |s: &State| world.footprint_distance(&fp, [s[0], s[1], s[2]]);
        assert!(at(&traj[0]) > 0.0 && at(&traj[1]) > 0.0);
        assert!(swept_clearance(&world, &fp, &traj[..2], 64) < 0.0);
        let p = plan(
            &cfg,
            &model,
            &state,
            [3.0, 0.0],
            (&world).into(),
            None,
            &crate::cancel::Never,
        )
        .unwrap();
        let spin = p.candidates.iter().find(|c| c.command == [0.0, 1.2]).unwrap();
        assert!(!spin.feasible);
        // The chord rule without the turn's term would have accepted it.
        #[derive(Clone, Copy)]
        struct NoTurn<'a>(Outline<'a>);
        impl Body for NoTurn<'_> {
            fn clearance(&self, world: &World, disks: &Disks, x: f64, y: f64, theta: f64, k: usize) -> f64 {
                self.0.clearance(world, disks, x, y, theta, k)
            }
            fn reach(&self, v: f64, _w: f64) -> f64 {
                v.abs()
            }
        }
        let body = Outline {
            footprint: &fp,
            rho,
            cap: cfg.clearance_cap(&model, 0.0, 1.2),
        };
        let arrival = Arrival {
            goal: [3.0, 0.0],
            radius2: 0.0,
        };
        let none = Disks::default();
        let sim = |steps| Sim {
            world: &world,
            disks: &none,
            cfg: &cfg,
            body: NoTurn(body),
            g: model.gains(cfg.dt),
            steps,
            arrival,
        };
        assert!(!simulate(&sim(1), &state, [0.0, 1.2]).collided);
        let with_turn = Sim {
            world: &world,
            disks: &none,
            cfg: &cfg,
            body,
            g: model.gains(cfg.dt),
            steps: 1,
            arrival,
        };
        assert!(simulate(&with_turn, &state, [0.0, 1.2]).collided);
    }

    #[test]
    fn footprint_recovery_backs_away_from_what_it_touches() {
        let fp = rectangle();
        let model = UnicycleModel::default();
        // A box right in front of the nose, another (farther) behind: back off.
        let boxes = [[0.61, 1.0, -1.0, 1.0], [-0.7, -0.5, -1.0, 1.0]];
        let world = World::build(
            crate::geometry::Obstacles {
                boxes: &boxes,
                ..Default::default()
            },
            Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap(),
            &crate::cancel::Never,
        )
        .unwrap();
        let cfg = DwaConfig {
            footprint: Some(fp.clone()),
            ..Default::default()
        };
        let p = plan(
            &cfg,
            &model,
            &[0.0, 0.0, 0.0, 0.0, 0.0],
            [3.0, 0.0],
            (&world).into(),
            None,
            &crate::cancel::Never,
        )
        .unwrap();
        assert!(p.recovery && p.command[0] < 0.0, "{:?}", p.command);
        // Heading pi: the near box is behind the robot now, so it drives on (forward).
        let world = World::build(
            crate::geometry::Obstacles {
                boxes: &[[0.21, 1.0, -1.0, 1.0], [-1.5, -0.61, -1.0, 1.0]],
                ..Default::default()
            },
            Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap(),
            &crate::cancel::Never,
        )
        .unwrap();
        let p = plan(
            &cfg,
            &model,
            &[0.0, 0.0, std::f64::consts::PI, 0.0, 0.0],
            [3.0, 0.0],
            (&world).into(),
            None,
            &crate::cancel::Never,
        )
        .unwrap();
        assert!(p.recovery && p.command[0] > 0.0, "{:?}", p.command);
        // A post touching the front-left corner: turning right (clockwise) frees it.
        let world = World::new(&[[0.7, 0.3, 0.13]], Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap()).unwrap();
        let p = plan(
            &cfg,
            &model,
            &[0.0, 0.0, 0.0, 0.0, 0.0],
            [3.0, 0.0],
            (&world).into(),
            None,
            &crate::cancel::Never,
        )
        .unwrap();
        assert!(
            p.recovery && p.command[0] < 0.0 && p.command[1] < 0.0,
            "{:?}",
            p.command
        );
    }

    #[test]
    fn lookahead_walks_along_the_path() {
        let path = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]];
        let g = lookahead_point(&path, [0.5, 0.3], 1.0);
        assert!((g.point[0] - 1.5).abs() < 1e-12 && g.point[1].abs() < 1e-12);
        let g = lookahead_point(&path, [1.9, 0.0], 1.0);
        assert!((g.point[0] - 2.0).abs() < 1e-12 && (g.point[1] - 0.9).abs() < 1e-12);
        assert!((g.path_heading.unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let g = lookahead_point(&path, [0.0, 0.0], 100.0);
        assert_eq!(g.point, [2.0, 2.0]);
    }

    #[test]
    fn bad_config_is_rejected() {
        let model = UnicycleModel::default();
        for cfg in [
            DwaConfig {
                dt: 0.0,
                ..Default::default()
            },
            DwaConfig {
                predict_time: -1.0,
                ..Default::default()
            },
            DwaConfig {
                n_v: 0,
                ..Default::default()
            },
            DwaConfig {
                accel_v: -1.0,
                ..Default::default()
            },
            DwaConfig {
                weights: Weights {
                    goal: -1.0,
                    ..Default::default()
                },
                ..Default::default()
            },
            DwaConfig {
                v_min: 1.0,
                v_max: 0.5,
                ..Default::default()
            },
        ] {
            assert!(cfg.validate(&model).is_err(), "{cfg:?}");
        }
        let e = plan(
            &DwaConfig::default(),
            &model,
            &[f64::NAN, 0.0, 0.0, 0.0, 0.0],
            [1.0, 1.0],
            (&open_world()).into(),
            None,
            &crate::cancel::Never,
        );
        assert!(matches!(e, Err(Error::InvalidInput(m)) if m.contains("x")));
    }
}
