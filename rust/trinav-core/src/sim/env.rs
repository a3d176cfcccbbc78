//! Environment steps of many episodes at once: the physics of `trinav.gym`.
//!
//! One environment step holds an action `(v, omega)` (clipped to the robot's limits) as the
//! setpoint of the [`VelocityPid`] for `per_step` control steps of `dt` seconds, each a
//! [`plant::step`](super::plant::step) with the plant's seeded noise, a check against the
//! movers and the goal; it ends early on a collision, on reaching the goal or at the
//! episode's step limit. Then the lidar scans the truth at the new pose. [`step_batch`] does
//! this for every environment of a batch.

use super::pid::{PidState, VelocityPid};
use super::plant::{self, Draws, Grid, PlantParams, PlantState};
use crate::cancel::{Cancel, Every};
use crate::error::{check_finite, Error, Result};
use crate::geometry::World;
use crate::sensing::lidar::Lidar;
use rand_distr::{Distribution, StandardNormal, StandardUniform};
use rand_pcg::rand_core::SeedableRng;
use rand_pcg::Pcg64Mcg;

/// Most environments one batch holds.
pub const MAX_ENVS: usize = 1 << 16;

/// What every environment of a batch shares: the loops, the plant, the rates and the
/// limits. Its values come from the Python configuration (`NavConfig`, `Robot`).
#[derive(Debug, Clone)]
pub struct EnvParams {
    /// The velocity loops.
    pub pid: VelocityPid,
    /// The plant.
    pub plant: PlantParams,
    /// Control steps per environment step.
    pub per_step: u32,
    /// Control steps of an episode before it is truncated.
    pub max_steps: u64,
    /// Distance (m) from the goal that counts as reached.
    pub goal_tolerance: f64,
    /// Lower action limits `(v_min, -omega_max)`.
    pub act_lo: [f64; 2],
    /// Upper action limits `(v_max, omega_max)`.
    pub act_hi: [f64; 2],
    /// Bound (m) of the goal coordinates in the observation.
    pub goal_range: f64,
    /// Bound (m/s) of `v` in the observation.
    pub top_speed: f64,
    /// Bound (rad/s) of `omega` in the observation.
    pub top_turn_rate: f64,
}

/// The seeded generator of one episode's plant noise.
///
/// ```
/// use trinav_core::sim::env::NoiseSource;
/// let (mut a, mut b) = (NoiseSource::new(3), NoiseSource::new(3));
/// assert_eq!(a.draw(), b.draw());
/// let d = a.draw();
/// assert!((0.0..1.0).contains(&d.uniform[0]) && d.normal[0].is_finite());
/// ```
#[derive(Debug, Clone)]
pub struct NoiseSource(Pcg64Mcg);

impl NoiseSource {
    /// The generator of `seed`.
    pub fn new(seed: u64) -> Self {
        Self(Pcg64Mcg::seed_from_u64(seed))
    }

    /// The next draws of one control step: two uniform in [0, 1), then two standard normal.
    pub fn draw(&mut self) -> Draws {
        let r = &mut self.0;
        let u0: f64 = StandardUniform.sample(r);
        let u1: f64 = StandardUniform.sample(r);
        let n0: f64 = StandardNormal.sample(r);
        let n1: f64 = StandardNormal.sample(r);
        Draws {
            uniform: [u0, u1],
            normal: [n0, n1],
        }
    }
}

/// One environment's episode.
#[derive(Debug, Clone)]
pub struct EnvState {
    /// The plant.
    pub plant: PlantState,
    /// The loops `[linear, angular]`.
    pub pid: [PidState; 2],
    noise: NoiseSource,
    /// Control steps of this episode.
    pub steps: u64,
    /// The goal `(x, y)` (m).
    pub goal: [f64; 2],
    /// Distance (m) from the centre to the goal.
    pub distance: f64,
    /// The episode ended on a collision (plant or mover).
    pub collided: bool,
    /// The episode ended at the goal.
    pub reached: bool,
}

impl EnvState {
    /// A new episode at `start` `(x, y, theta)`, at rest, heading for `goal`, its plant noise
    /// drawn from `seed`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a non-finite start or goal.
    pub fn new(p: &EnvParams, start: [f64; 3], goal: [f64; 2], seed: u64) -> Result<Self> {
        for (name, v) in [
            ("start x", start[0]),
            ("start y", start[1]),
            ("start theta", start[2]),
        ] {
            check_finite(name, v)?;
        }
        check_finite("goal x", goal[0])?;
        check_finite("goal y", goal[1])?;
        let plant = PlantState::new(&p.plant, [start[0], start[1], start[2], 0.0, 0.0]);
        let mut s = Self {
            plant,
            pid: [PidState::default(); 2],
            noise: NoiseSource::new(seed),
            steps: 0,
            goal,
            distance: 0.0,
            collided: false,
            reached: false,
        };
        s.distance = s.goal_distance();
        Ok(s)
    }

    fn goal_distance(&self) -> f64 {
        (self.plant.pose[0] - self.goal[0]).hypot(self.plant.pose[1] - self.goal[1])
    }

    /// The observation's tail: the goal in the robot frame (m, x ahead, y left) and `(v,
    /// omega)`, each clipped to its bound.
    pub fn observation_tail(&self, p: &EnvParams) -> [f64; 4] {
        let [x, y, th] = self.plant.pose;
        let [v, w] = self.plant.velocity;
        let (dx, dy) = (self.goal[0] - x, self.goal[1] - y);
        let (c, s) = (th.cos(), th.sin());
        let clip = |a: f64, b: f64| a.max(-b).min(b);
        [
            clip(c * dx + s * dy, p.goal_range),
            clip(-s * dx + c * dy, p.goal_range),
            clip(v, p.top_speed),
            clip(w, p.top_turn_rate),
        ]
    }

    /// Holds `action` for one environment step (see the module docs). `movers[k]` are the
    /// mover circles `(x, y, r)` at the end of control step `k + 1` of this call; `world`
    /// the truth. Returns the control steps run.
    fn advance(
        &mut self,
        p: &EnvParams,
        grid: &Grid,
        action: [f64; 2],
        world: &World,
        movers: &[&[[f64; 3]]],
    ) -> u32 {
        let sp = [
            action[0].max(p.act_lo[0]).min(p.act_hi[0]),
            action[1].max(p.act_lo[1]).min(p.act_hi[1]),
        ];
        let noisy = p.plant.noisy();
        let mut ran = 0;
        for k in 0..p.per_step as usize {
            let u = p.pid.step(&mut self.pid, sp, self.plant.velocity);
            let draws = if noisy {
                self.noise.draw()
            } else {
                Draws::default()
            };
            plant::step(&p.plant, grid, &mut self.plant, u, draws, Some(world));
            self.steps += 1;
            ran += 1;
            let mut hit = self.plant.contact.is_some();
            if !hit {
                hit = movers
                    .get(k)
                    .is_some_and(|circles| mover_hit(p, self.plant.pose, circles));
            }
            self.distance = self.goal_distance();
            if hit {
                self.collided = true;
                break;
            }
            if self.distance <= p.goal_tolerance {
                self.reached = true;
                break;
            }
            if self.steps >= p.max_steps {
                break;
            }
        }
        ran
    }
}

/// True when the robot at `pose` overlaps one of the `circles` `(x, y, r)`: disk distance
/// minus both radii, or the footprint's signed distance to the circle, below 0.
fn mover_hit(p: &EnvParams, pose: [f64; 3], circles: &[[f64; 3]]) -> bool {
    match &p.plant.footprint {
        None => circles
            .iter()
            .any(|&[x, y, r]| (x - pose[0]).hypot(y - pose[1]) - p.plant.radius - r < 0.0),
        Some(fp) => fp.circles_distance_capped(pose, circles.iter().copied(), f64::INFINITY) < 0.0,
    }
}

/// The input of one environment in [`step_batch`].
pub struct EnvInput<'a> {
    /// The action `(v, omega)`, or `None` to leave the episode as it is (only scan it).
    pub action: Option<[f64; 2]>,
    /// The truth the robot drives and scans in.
    pub world: &'a World,
    /// Mover circles `(x, y, r)` per time slot: slot 0 at the current time, slot `k` at the
    /// end of control step `k` of this call (`per_step + 1` slots, or none without movers).
    pub movers: Vec<&'a [[f64; 3]]>,
}

/// What [`step_batch`] reports per environment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvReport {
    /// Distance (m) to the goal before the step.
    pub before: f64,
    /// Control steps run.
    pub ran: u32,
}

/// Advances every environment with an action by one environment step, then scans each
/// with `lidar` into its row of `ranges` (`envs.len() * beams`, m) and writes its
/// observation tail ([`EnvState::observation_tail`]) into `tails`.
///
/// # Errors
/// [`Error::InvalidInput`] for mismatched lengths, a non-finite action (naming the
/// environment) or a bad mover; [`Error::Interrupted`] when `cancel` stops it (checked
/// between environments). Inputs are checked before anything moves.
///
/// ```
/// use trinav_core::cancel::Never;
/// use trinav_core::sensing::lidar::Lidar;
/// use trinav_core::sim::env::{step_batch, EnvInput, EnvParams, EnvState};
/// use trinav_core::sim::pid::{AntiWindup, PidGains, PidParams, VelocityPid};
/// use trinav_core::sim::plant::{Grid, PlantParams};
/// use trinav_core::{Bounds, World};
/// let gains = PidGains { kp: 1.0, ki: 5.0, kd: 0.0, kff: 1.0, dt: 0.02, limits: (-1.0, 1.0),
///     setpoint_alpha: 1.0, derivative_tau: 0.02, anti_windup: AntiWindup::Conditional, kaw: 5.0 };
/// let pid = PidParams::new(gains).unwrap();
/// let plant = PlantParams { wheel_radius: 0.08, wheel_base: 0.4, max_wheel_speed: 12.5,
///     motor_tau: 0.05, radius: 0.3, footprint: None, substep: 0.002,
///     velocity_noise_std: 0.0, slip_fraction: 0.0 };
/// let params = EnvParams { pid: VelocityPid { linear: pid, angular: pid, turn_priority: true },
///     plant, per_step: 5, max_steps: 1000, goal_tolerance: 0.2, act_lo: [-0.2, -1.2],
///     act_hi: [0.8, 1.2], goal_range: 50.0, top_speed: 1.0, top_turn_rate: 5.0 };
/// let grid = Grid::new(0.02, 0.002, 0.05).unwrap();
/// let world = World::new(&[], Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap()).unwrap();
/// let mut envs = vec![EnvState::new(&params, [0.0, 0.0, 0.0], [3.0, 0.0], 7).unwrap()];
/// let lidar = Lidar::new(4, 8.0, std::f64::consts::TAU).unwrap();
/// let (mut ranges, mut tails) = (vec![0.0; 4], vec![[0.0; 4]]);
/// let input = vec![EnvInput { action: Some([0.5, 0.0]), world: &world, movers: vec![] }];
/// let rep = step_batch(&params, &grid, &mut envs, &input, &lidar, &mut ranges, &mut tails, &Never).unwrap();
/// assert_eq!(rep[0].ran, 5);
/// assert!(envs[0].plant.pose[0] > 0.0 && envs[0].distance < 3.0);
/// assert!((ranges[0] + envs[0].plant.pose[0] - 5.0).abs() < 1e-12); // the wall ahead
/// ```
#[allow(clippy::too_many_arguments)]
pub fn step_batch(
    p: &EnvParams,
    grid: &Grid,
    envs: &mut [EnvState],
    inputs: &[EnvInput<'_>],
    lidar: &Lidar,
    ranges: &mut [f64],
    tails: &mut [[f64; 4]],
    cancel: &dyn Cancel,
) -> Result<Vec<EnvReport>> {
    let n = envs.len();
    let b = lidar.beams();
    if inputs.len() != n || tails.len() != n || Some(ranges.len()) != n.checked_mul(b) {
        return Err(Error::InvalidInput(format!(
            "a batch of {n} environments needs {n} inputs, {n} tails and {n} x {b} ranges, got {}, {} and {}",
            inputs.len(),
            tails.len(),
            ranges.len()
        )));
    }
    if grid.dt() != p.pid.linear.dt() {
        return Err(Error::InvalidInput(format!(
            "the plant's step {} s differs from the loops' period {} s",
            grid.dt(),
            p.pid.linear.dt()
        )));
    }
    let slots = p.per_step as usize + 1;
    for (i, inp) in inputs.iter().enumerate() {
        if let Some(a) = inp.action {
            if !(a[0].is_finite() && a[1].is_finite()) {
                return Err(Error::InvalidInput(format!(
                    "action {i} must be 2 finite numbers (v, omega), got ({}, {})",
                    a[0], a[1]
                )));
            }
        }
        if !inp.movers.is_empty() && inp.movers.len() != slots {
            return Err(Error::InvalidInput(format!(
                "movers of environment {i} must have {slots} time slots, got {}",
                inp.movers.len()
            )));
        }
        for circles in &inp.movers {
            for c in circles.iter() {
                if !c.iter().all(|v| v.is_finite()) || c[2] < 0.0 {
                    return Err(Error::InvalidInput(format!(
                        "movers of environment {i} must be finite circles (x, y, r >= 0), got {c:?}"
                    )));
                }
            }
        }
    }
    let mut ticks = Every::new(cancel, 16);
    let mut out = Vec::with_capacity(n);
    for (i, ((env, inp), (row, tail))) in envs
        .iter_mut()
        .zip(inputs)
        .zip(ranges.chunks_mut(b).zip(tails.iter_mut()))
        .enumerate()
    {
        ticks.tick()?;
        let before = env.distance;
        let ran = match inp.action {
            Some(a) => {
                let later = inp.movers.get(1..).unwrap_or(&[]);
                env.advance(p, grid, a, inp.world, later)
            }
            None => 0,
        };
        let placed: &[[f64; 3]] = inp.movers.get(ran as usize).copied().unwrap_or(&[]);
        lidar
            .scan(inp.world, env.plant.pose, placed, row, cancel)
            .map_err(|e| match e {
                Error::InvalidInput(m) => Error::InvalidInput(format!("environment {i}: {m}")),
                other => other,
            })?;
        *tail = env.observation_tail(p);
        out.push(EnvReport { before, ran });
    }
    Ok(out)
}
