//! The simulated differential drive: lagged wheel motors, exact heading, Simpson positions,
//! seeded slip and noise, collisions against the world's exact geometry.
//!
//! The model of `trinav.sim.plant.DifferentialDrive` (its Python implementation, which the
//! navigator runs, is the reference; parity tests hold the two within 1e-12):
//!
//! * motor signals `(u_forward, u_turn)` are clipped to [-1, 1] and mixed into wheel
//!   commands `u_left = clip(u_f - u_t)`, `u_right = clip(u_f + u_t)`;
//! * each wheel's speed (rad/s) follows `dw/dt = (u w_max - w) / tau`, integrated exactly
//!   over the step (signals held);
//! * ground speeds `g = r (1 - s) w + n` with slip `s` and noise `n` drawn once per step
//!   (none without noise), `v = (g_R + g_L) / 2`, `omega = (g_R - g_L) / L`;
//! * the heading in closed form, the position by composite Simpson's rule over substeps of
//!   at most `substep` seconds; the clearance (disk: `world.distance(p) - R`, footprint: its
//!   signed distance) is checked at every substep end, and the contact inside the first
//!   colliding substep is found by bisection to 1e-12 s; the robot then stops there.

use crate::error::{check_finite, check_positive, Error, Result};
use crate::geometry::{Footprint, World};
use crate::kinematics::wrap_angle;
use nalgebra::Point2;

/// Contact-time tolerance (s) of the bisection.
const BISECTION_TOL: f64 = 1e-12;

/// Longest control step (s) one plant step simulates.
pub const MAX_STEP: f64 = 10.0;

/// Shortest substep (s): with [`MAX_STEP`] it bounds the substeps of a step.
pub const MIN_SUBSTEP: f64 = 1e-4;

/// The robot's physical parameters the plant reads (from `trinav.Robot`) and the plant's
/// settings (from `trinav.PlantConfig`). SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantParams {
    /// Wheel radius (m).
    pub wheel_radius: f64,
    /// Distance between the wheels (m).
    pub wheel_base: f64,
    /// Wheel speed at full signal (rad/s).
    pub max_wheel_speed: f64,
    /// Motor time constant (s).
    pub motor_tau: f64,
    /// Robot radius (m), the disk's (ignored for collisions with a footprint).
    pub radius: f64,
    /// The convex outline, or `None` for a disk.
    pub footprint: Option<Footprint>,
    /// Longest integration substep (s).
    pub substep: f64,
    /// Standard deviation (m/s) of each wheel's ground-speed noise.
    pub velocity_noise_std: f64,
    /// Largest slip fraction (0 <= s < 1).
    pub slip_fraction: f64,
}

impl PlantParams {
    /// Checks every value.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the first value out of its range.
    pub fn check(&self) -> Result<()> {
        for (name, v) in [
            ("robot wheel_radius", self.wheel_radius),
            ("robot wheel_base", self.wheel_base),
            ("robot max_wheel_speed", self.max_wheel_speed),
            ("robot motor_tau", self.motor_tau),
            ("substep", self.substep),
        ] {
            check_positive(name, v)?;
        }
        check_finite("robot radius", self.radius)?;
        if self.radius < 0.0 {
            return Err(Error::InvalidInput(format!(
                "robot radius must be >= 0, got {}",
                self.radius
            )));
        }
        if self.substep < MIN_SUBSTEP {
            return Err(Error::InvalidInput(format!(
                "substep must be >= {MIN_SUBSTEP} s, got {}",
                self.substep
            )));
        }
        check_finite("velocity_noise_std", self.velocity_noise_std)?;
        check_finite("slip_fraction", self.slip_fraction)?;
        if self.velocity_noise_std < 0.0 || !(0.0..1.0).contains(&self.slip_fraction) {
            return Err(Error::InvalidInput(format!(
                "velocity_noise_std must be >= 0 and slip_fraction in [0, 1), got {} and {}",
                self.velocity_noise_std, self.slip_fraction
            )));
        }
        Ok(())
    }

    /// True when either noise source is on (the plant then draws per step).
    pub fn noisy(&self) -> bool {
        self.velocity_noise_std > 0.0 || self.slip_fraction > 0.0
    }
}

/// The substep nodes of one control step `dt`: node times, motor decay factors and their
/// integrals (half-substep spacing, so that each substep is one Simpson panel).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    dt: f64,
    n: usize,
    h: f64,
    t: Vec<f64>,
    e: Vec<f64>,
    g: Vec<f64>,
}

impl Grid {
    /// The nodes of a step of `dt` seconds for substeps of at most `substep` and motor lag
    /// `tau` (s).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for `dt` not in `(0, MAX_STEP]`, `substep` below
    /// [`MIN_SUBSTEP`] or a non-positive `tau`; checked before allocating.
    ///
    /// ```
    /// use trinav_core::sim::plant::Grid;
    /// let g = Grid::new(0.02, 0.002, 0.05).unwrap();
    /// assert_eq!(g.substeps(), 10);
    /// assert!(Grid::new(20.0, 0.002, 0.05).is_err());
    /// ```
    pub fn new(dt: f64, substep: f64, tau: f64) -> Result<Self> {
        check_positive("dt", dt)?;
        if dt > MAX_STEP {
            return Err(Error::InvalidInput(format!(
                "dt must be <= {MAX_STEP} s per step, got {dt}"
            )));
        }
        check_positive("substep", substep)?;
        if substep < MIN_SUBSTEP {
            return Err(Error::InvalidInput(format!(
                "substep must be >= {MIN_SUBSTEP} s, got {substep}"
            )));
        }
        check_positive("motor_tau", tau)?;
        let n = ((dt / substep * (1.0 - 1e-12)).ceil() as usize).max(1);
        let h = dt / n as f64;
        let mut t: Vec<f64> = (0..=2 * n).map(|k| k as f64 * (h / 2.0)).collect();
        t[2 * n] = dt;
        let e = t.iter().map(|&s| (-s / tau).exp()).collect();
        let g = t.iter().map(|&s| tau * -(-s / tau).exp_m1()).collect();
        Ok(Self { dt, n, h, t, e, g })
    }

    /// Number of substeps.
    pub fn substeps(&self) -> usize {
        self.n
    }

    /// The step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
}

/// Where and when the robot hit the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Plant time (s) of contact.
    pub time: f64,
    /// `(x, y, theta, v, omega)` at contact (the velocities just before stopping).
    pub state: [f64; 5],
    /// The clearance (m) at contact, <= 0.
    pub clearance: f64,
}

/// The plant's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantState {
    /// Pose `(x, y, theta)` (m, m, rad).
    pub pose: [f64; 3],
    /// Body velocities `(v, omega)` (m/s, rad/s).
    pub velocity: [f64; 2],
    /// Wheel speeds `(left, right)` (rad/s).
    pub wheels: [f64; 2],
    /// Wheel rotations `(left, right)` (rad) since the reset.
    pub angles: [f64; 2],
    /// Time (s) since the reset.
    pub time: f64,
    /// The mixed wheel commands of the last step.
    pub commands: [f64; 2],
    /// The contact, once the robot hit something.
    pub contact: Option<Contact>,
}

impl PlantState {
    /// At rest-or-moving `state` `(x, y, theta, v, omega)`, time 0, wheels set to produce
    /// `v, omega`.
    pub fn new(p: &PlantParams, state: [f64; 5]) -> Self {
        let [x, y, th, v, w] = state;
        let (r, half) = (p.wheel_radius, p.wheel_base / 2.0);
        Self {
            pose: [x, y, wrap_angle(th)],
            velocity: [v, w],
            wheels: [(v - w * half) / r, (v + w * half) / r],
            ..Self::default()
        }
    }

    /// `(x, y, theta, v, omega)`.
    pub fn state(&self) -> [f64; 5] {
        let [x, y, th] = self.pose;
        [x, y, th, self.velocity[0], self.velocity[1]]
    }
}

/// The draws of one noisy step: `[u_left, u_right]` uniform in [0, 1) (scaled by the slip
/// fraction) and `[n_left, n_right]` standard normal (scaled by the noise std).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Draws {
    /// Uniform draws of the slip.
    pub uniform: [f64; 2],
    /// Standard normal draws of the ground-speed noise.
    pub normal: [f64; 2],
}

#[inline]
fn clip1(u: f64) -> f64 {
    u.clamp(-1.0, 1.0)
}

/// Wheel commands `(u_left, u_right)` in [-1, 1] for motor signals (clipped first).
pub fn mix(u_forward: f64, u_turn: f64) -> (f64, f64) {
    let (uf, ut) = (clip1(u_forward), clip1(u_turn));
    (clip1(uf - ut), clip1(uf + ut))
}

#[derive(Clone, Copy)]
struct C(f64, f64);

impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn scale(self, k: f64) -> C {
        C(self.0 * k, self.1 * k)
    }
}

/// The robot's clearance (m) at `p` with `heading`: < 0 collides.
fn clearance(p: &PlantParams, world: &World, q: C, heading: f64) -> f64 {
    match &p.footprint {
        None => world.distance(Point2::new(q.0, q.1)) - p.radius,
        Some(fp) => world.footprint_distance(fp, [q.0, q.1, heading]),
    }
}

/// Holds the motor signals `u` `(u_forward, u_turn)` for one step of `grid.dt()` seconds,
/// with the noise `draws` (used only when `p` is noisy), and stops at the first contact
/// with `world` (None: no collisions). Signals must be finite (the caller checks).
///
/// ```
/// use trinav_core::sim::plant::{step, Draws, Grid, PlantParams, PlantState};
/// use trinav_core::{Bounds, World};
/// let p = PlantParams { wheel_radius: 0.08, wheel_base: 0.4, max_wheel_speed: 12.5,
///     motor_tau: 0.05, radius: 0.3, footprint: None, substep: 0.002,
///     velocity_noise_std: 0.0, slip_fraction: 0.0 };
/// let grid = Grid::new(0.02, p.substep, p.motor_tau).unwrap();
/// let world = World::new(&[[1.0, 0.0, 0.5]], Bounds::new(-5.0, 5.0, -5.0, 5.0).unwrap()).unwrap();
/// let mut s = PlantState::new(&p, [0.0, 0.0, 0.0, 0.0, 0.0]);
/// for _ in 0..200 {
///     step(&p, &grid, &mut s, (1.0, 0.0), Draws::default(), Some(&world));
/// }
/// let hit = s.contact.unwrap();
/// assert!((hit.state[0] - 0.2).abs() < 1e-9); // stopped at the surface of the circle
/// assert_eq!(s.velocity, [0.0, 0.0]);
/// ```
pub fn step(
    p: &PlantParams,
    grid: &Grid,
    s: &mut PlantState,
    u: (f64, f64),
    draws: Draws,
    world: Option<&World>,
) {
    let dt = grid.dt;
    if s.contact.is_some() {
        s.time += dt;
        return;
    }
    let (ul, ur) = mix(u.0, u.1);
    s.commands = [ul, ur];
    let (cl, cr) = (ul * p.max_wheel_speed, ur * p.max_wheel_speed);
    let (dl, dr) = (s.wheels[0] - cl, s.wheels[1] - cr);
    let (mut kl, mut kr) = (p.wheel_radius, p.wheel_radius);
    let (mut nl, mut nr) = (0.0, 0.0);
    if p.noisy() {
        let slip = [
            draws.uniform[0] * p.slip_fraction,
            draws.uniform[1] * p.slip_fraction,
        ];
        kl *= 1.0 - slip[0];
        kr *= 1.0 - slip[1];
        nl = draws.normal[0] * p.velocity_noise_std;
        nr = draws.normal[1] * p.velocity_noise_std;
    }
    let inv_l = 1.0 / p.wheel_base;
    let av = 0.5 * (kr * cr + kl * cl + nr + nl);
    let bv = 0.5 * (kr * dr + kl * dl);
    let aw = (kr * cr - kl * cl + nr - nl) * inv_l;
    let bw = (kr * dr - kl * dl) * inv_l;
    let th0 = s.pose[2];
    let node = |j: usize| -> (f64, C) {
        let th = th0 + aw * grid.t[j] + bw * grid.g[j];
        let sp = av + bv * grid.e[j];
        let (sn, cs) = th.sin_cos();
        (th, C(sp * cs, sp * sn))
    };
    let mut pos = C(s.pose[0], s.pose[1]);
    let (th_first, mut z_prev) = node(0);
    if let Some(w) = world {
        if clearance_below(p, w, pos, th_first) {
            return collide(p, grid, s, 0, pos, pos, (av, bv, aw, bw), w);
        }
    }
    let h6 = grid.h / 6.0;
    for k in 1..=grid.n {
        let (_, zm) = node(2 * k - 1);
        let (thb, zb) = node(2 * k);
        let start = pos;
        // One Simpson panel: (z_a + 4 z_m + z_b) h / 6.
        pos = pos.add(z_prev.add(zm.scale(4.0)).add(zb).scale(h6));
        z_prev = zb;
        if let Some(w) = world {
            if clearance_below(p, w, pos, thb) {
                return collide(p, grid, s, k, start, pos, (av, bv, aw, bw), w);
            }
        }
    }
    let e_end = grid.e[2 * grid.n];
    let g_end = grid.g[2 * grid.n];
    s.pose = [pos.0, pos.1, wrap_angle(th0 + aw * dt + bw * g_end)];
    s.velocity = [av + bv * e_end, aw + bw * e_end];
    s.wheels = [cl + dl * e_end, cr + dr * e_end];
    s.angles[0] += cl * dt + dl * g_end;
    s.angles[1] += cr * dt + dr * g_end;
    s.time += dt;
}

/// The collision test at the substep ends: the disk's centre clearance below the radius,
/// or the footprint's signed distance below 0.
fn clearance_below(p: &PlantParams, world: &World, q: C, heading: f64) -> bool {
    match &p.footprint {
        None => world.distance(Point2::new(q.0, q.1)) < p.radius,
        Some(fp) => world.footprint_distance(fp, [q.0, q.1, heading]) < 0.0,
    }
}

/// Stops at the contact inside substep `k` (from `pa` to `pb`; 0: the start collides).
#[allow(clippy::too_many_arguments)]
fn collide(
    p: &PlantParams,
    grid: &Grid,
    s: &mut PlantState,
    k: usize,
    pa: C,
    pb: C,
    (av, bv, aw, bw): (f64, f64, f64, f64),
    world: &World,
) {
    let tau = p.motor_tau;
    let th0 = s.pose[2];
    let heading_speed = |t: f64| -> (f64, f64, f64) {
        let e = (-t / tau).exp();
        (
            th0 + aw * t - bw * tau * (-t / tau).exp_m1(),
            av + bv * e,
            aw + bw * e,
        )
    };
    let (t_hit, p_hit) = if k == 0 {
        (0.0, pa)
    } else {
        let ta = (k - 1) as f64 * grid.h;
        let (tha, va, _) = heading_speed(ta);
        let fa = C(va * tha.cos(), va * tha.sin());
        let position = |t: f64| -> C {
            let (thm, vm, _) = heading_speed(0.5 * (ta + t));
            let (thb, vb, _) = heading_speed(t);
            let fm = C(vm * thm.cos(), vm * thm.sin());
            let fb = C(vb * thb.cos(), vb * thb.sin());
            pa.add(fa.add(fm.scale(4.0)).add(fb).scale((t - ta) / 6.0))
        };
        let (mut lo, mut hi) = (ta, ta + grid.h);
        let mut p_hit = pb;
        while hi - lo > BISECTION_TOL {
            let mid = 0.5 * (lo + hi);
            let p_mid = position(mid);
            if clearance(p, world, p_mid, heading_speed(mid).0) < 0.0 {
                hi = mid;
                p_hit = p_mid;
            } else {
                lo = mid;
            }
        }
        (hi, p_hit)
    };
    let (th, v, w) = heading_speed(t_hit);
    let th = wrap_angle(th);
    s.contact = Some(Contact {
        time: s.time + t_hit,
        state: [p_hit.0, p_hit.1, th, v, w],
        clearance: clearance(p, world, p_hit, th),
    });
    s.pose = [p_hit.0, p_hit.1, th];
    s.velocity = [0.0, 0.0];
    s.wheels = [0.0, 0.0];
    s.time += grid.dt;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Bounds;

    fn params() -> PlantParams {
        PlantParams {
            wheel_radius: 0.08,
            wheel_base: 0.4,
            max_wheel_speed: 12.5,
            motor_tau: 0.05,
            radius: 0.3,
            footprint: None,
            substep: 0.002,
            velocity_noise_std: 0.0,
            slip_fraction: 0.0,
        }
    }

    /// Straight driving from rest against the closed form of the lagged motor.
    #[test]
    fn straight_line_matches_the_closed_form() {
        let p = params();
        for dt in [0.02, 0.013, 0.5] {
            let grid = Grid::new(dt, p.substep, p.motor_tau).unwrap();
            let mut s = PlantState::new(&p, [1.0, 2.0, 0.0, 0.0, 0.0]);
            let mut t = 0.0;
            for _ in 0..20 {
                step(&p, &grid, &mut s, (0.5, 0.0), Draws::default(), None);
                t += dt;
            }
            let c = 0.5 * p.max_wheel_speed;
            let tau = p.motor_tau;
            let x = 1.0 + p.wheel_radius * c * (t + tau * (-t / tau).exp_m1());
            assert!(
                (s.pose[0] - x).abs() < 1e-9 * t.max(1.0),
                "dt {dt}: {} vs {x}",
                s.pose[0]
            );
            assert_eq!(s.pose[1], 2.0);
            let v = p.wheel_radius * c * -(-t / tau).exp_m1();
            assert!((s.velocity[0] - v).abs() < 1e-12);
        }
    }

    /// Turning in place: the heading in closed form, the position unmoved.
    #[test]
    fn turning_in_place_keeps_the_position() {
        let p = params();
        let grid = Grid::new(0.02, p.substep, p.motor_tau).unwrap();
        let mut s = PlantState::new(&p, [0.0, 0.0, 0.0, 0.0, 0.0]);
        step(&p, &grid, &mut s, (0.0, 0.3), Draws::default(), None);
        let wr = 0.3 * p.max_wheel_speed;
        let tau = p.motor_tau;
        let th = 2.0 * p.wheel_radius * wr / p.wheel_base * (0.02 + tau * (-0.02 / tau).exp_m1());
        assert!((s.pose[2] - th).abs() < 1e-15);
        assert!(s.pose[0].abs() < 1e-15 && s.pose[1].abs() < 1e-15);
    }

    /// Driving into a wall stops on its surface, once; later steps only advance time.
    #[test]
    fn a_contact_stops_the_robot_on_the_surface() {
        let p = params();
        let world = World::new(&[], Bounds::new(-5.0, 2.0, -5.0, 5.0).unwrap()).unwrap();
        let grid = Grid::new(0.1, p.substep, p.motor_tau).unwrap();
        let mut s = PlantState::new(&p, [0.0, 0.0, 0.0, 0.0, 0.0]);
        let mut steps = 0;
        while s.contact.is_none() {
            step(&p, &grid, &mut s, (1.0, 0.0), Draws::default(), Some(&world));
            steps += 1;
            assert!(steps < 100);
        }
        let hit = s.contact.unwrap();
        assert!((hit.state[0] - 1.7).abs() < 1e-9);
        assert!(hit.clearance <= 0.0 && hit.clearance > -1e-9);
        let before = s;
        step(&p, &grid, &mut s, (1.0, 0.0), Draws::default(), Some(&world));
        assert_eq!(s.pose, before.pose);
        assert!((s.time - before.time - 0.1).abs() < 1e-15);
    }

    /// Slip slows the robot by its fraction; the noise shifts the speed by its mean.
    #[test]
    fn slip_and_noise_scale_the_ground_speed() {
        let mut p = params();
        p.slip_fraction = 0.5;
        p.velocity_noise_std = 0.1;
        let grid = Grid::new(0.02, p.substep, p.motor_tau).unwrap();
        let full = 12.5 * 0.5;
        let mut s = PlantState::new(&p, [0.0, 0.0, 0.0, 0.08 * full, 0.0]);
        let d = Draws {
            uniform: [0.4, 0.4],
            normal: [1.0, 1.0],
        };
        step(&p, &grid, &mut s, (0.5, 0.0), d, None);
        // Steady wheels: v = r (1 - 0.2) w + 0.1.
        assert!((s.velocity[0] - (0.08 * 0.8 * full + 0.1)).abs() < 1e-12);
        assert!(s.velocity[1].abs() < 1e-15);
    }
}
