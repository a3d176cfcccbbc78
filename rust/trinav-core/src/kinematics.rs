//! The one kinematic model of TriNav: a unicycle whose linear and angular velocities follow
//! their commands through first-order lags (time constants `tau_v`, `tau_omega`):
//!
//! ```text
//! v'     = v     + (v_cmd     - v)     / tau_v     * dt
//! omega' = omega + (omega_cmd - omega) / tau_omega * dt
//! x'     = x + v' * cos(theta) * dt
//! y'     = y + v' * sin(theta) * dt
//! theta' = wrap(theta + omega' * dt)
//! ```
//!
//! The explicit lag update is stable only for `dt < 2 * tau`; at `dt = 2 * tau` it oscillates
//! forever, beyond it diverges. Such time steps are rejected.

use crate::error::{check_finite, check_positive, Error, Result};
use std::f64::consts::{PI, TAU};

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
        PI - (PI - a).rem_euclid(TAU)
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
                "dt = {dt} s makes the velocity lag unstable: it must be < 2 * min(tau_v, tau_omega) = {limit} s"
            )));
        }
        Ok(())
    }

    /// One integration step from `s` under command `u` for `dt` seconds. Unchecked: callers
    /// validate with [`UnicycleModel::check_dt`] and [`check_state`] once per batch.
    #[inline]
    pub fn step(&self, s: &State, u: &Command, dt: f64) -> State {
        let v = s[3] + (u[0] - s[3]) / self.tau_v * dt;
        let w = s[4] + (u[1] - s[4]) / self.tau_omega * dt;
        let (sin, cos) = s[2].sin_cos();
        [
            s[0] + v * cos * dt,
            s[1] + v * sin * dt,
            wrap_angle(s[2] + w * dt),
            v,
            w,
        ]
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
        out[0] = *s;
        for (k, u) in commands.iter().enumerate() {
            out[k + 1] = self.step(&out[k], u, dt);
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
        if steps == 0 || commands.len() % steps != 0 {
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
        for (i, (seq, traj)) in commands
            .chunks_exact(steps)
            .zip(out.chunks_exact_mut(steps + 1))
            .enumerate()
        {
            let s = if states.len() == 1 { &states[0] } else { &states[i] };
            self.rollout_into(s, seq, dt, traj);
        }
        Ok(())
    }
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

    #[test]
    fn wrap_is_identity_in_range_and_periodic_outside() {
        for a in [0.0, 0.1, -3.0, PI, -PI + 1e-9] {
            assert_eq!(wrap_angle(a), a);
        }
        assert_eq!(wrap_angle(-PI), PI);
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
