//! The PID velocity loops: velocity setpoints and measurements in, motor signals out.
//!
//! The same update as `trinav.control.pid.PID` and `VelocityController` (the Python
//! reference the navigator runs), operation for operation, so the two agree bit for bit.
//! One step of a loop (period `dt`; `s` setpoint, `m` measurement):
//!
//! ```text
//! s_f = s_f + alpha (s - s_f)                 setpoint smoothing (alpha = 1: none)
//! e   = s_f - m
//! d_f = d_f + dt / (tau_d + dt) ((m - m_prev) / dt - d_f)   derivative of the measurement
//! u   = clip(kff s_f + kp e + I - kd d_f, lo, hi)
//! I   = I + ki e dt                           (then the anti-windup rule)
//! ```
//!
//! Every term is bounded by `1e300` before summing, so extreme finite inputs saturate. The
//! first step after a reset starts the setpoint filter at the measurement. The tuning comes
//! from the Python configuration (`VelocityControllerConfig`); nothing here has a default.

use crate::error::{check_finite, Error, Result};

/// Bound on every term, so that sums stay finite.
const BIG: f64 = 1e300;

#[inline]
fn bound(x: f64) -> f64 {
    // NaN passes through, as in the Python loop.
    x.clamp(-BIG, BIG)
}

/// How a loop keeps its integral from winding up while the output is clipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AntiWindup {
    /// Freeze the integral while the unclipped output is at or beyond a limit and the error
    /// pushes it further.
    Conditional,
    /// `I += (ki e + kaw (u - u_unclipped)) dt`.
    BackCalculation,
    /// Plain integration.
    None,
}

impl AntiWindup {
    /// The scheme of a name: `"conditional"`, `"back_calculation"` or `"none"`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for any other name.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "conditional" => Ok(Self::Conditional),
            "back_calculation" => Ok(Self::BackCalculation),
            "none" => Ok(Self::None),
            _ => Err(Error::InvalidInput(format!(
                "anti_windup must be 'conditional', 'back_calculation' or 'none', got {name:?}"
            ))),
        }
    }
}

/// The parameters of one loop (physical units: `kp` per unit of the measured quantity,
/// `ki` per unit per second, `kd` seconds per unit, `kff` per unit; `dt`, `derivative_tau`
/// in seconds; `kaw` in 1/s, the effective back-calculation gain).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidParams {
    kp: f64,
    ki_dt: f64,
    kd: f64,
    kff: f64,
    dt: f64,
    lo: f64,
    hi: f64,
    alpha: f64,
    dc: f64,
    mode: AntiWindup,
    kaw_dt: f64,
}

/// The raw values of a [`PidParams`], as `PIDConfig` holds them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains {
    /// Proportional gain (>= 0).
    pub kp: f64,
    /// Integral gain (>= 0, 1/s).
    pub ki: f64,
    /// Derivative gain (>= 0, s), on the measurement.
    pub kd: f64,
    /// Feedforward gain on the filtered setpoint.
    pub kff: f64,
    /// Control period (s, > 0).
    pub dt: f64,
    /// Output limits `(lo, hi)`, `-1 <= lo < hi <= 1`.
    pub limits: (f64, f64),
    /// Setpoint smoothing factor in `(0, 1]`.
    pub setpoint_alpha: f64,
    /// Time constant (s, >= 0) of the derivative filter.
    pub derivative_tau: f64,
    /// Anti-windup scheme.
    pub anti_windup: AntiWindup,
    /// Effective back-calculation gain (1/s, > 0).
    pub kaw: f64,
}

impl PidParams {
    /// Checks `g` and precomputes the step's constants the way the Python loop does.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming a gain that is not finite or out of its range.
    ///
    /// ```
    /// use trinav_core::sim::pid::{AntiWindup, PidGains, PidParams, PidState};
    /// let g = PidGains { kp: 1.0, ki: 0.0, kd: 0.0, kff: 0.0, dt: 0.02, limits: (-1.0, 1.0),
    ///     setpoint_alpha: 1.0, derivative_tau: 0.0, anti_windup: AntiWindup::Conditional, kaw: 50.0 };
    /// let p = PidParams::new(g).unwrap();
    /// let mut s = PidState::default();
    /// assert_eq!(p.step(&mut s, 0.5, 0.0, -1.0, 1.0), 0.5);
    /// assert_eq!(p.step(&mut s, 5.0, 0.0, -1.0, 1.0), 1.0); // clipped
    /// ```
    pub fn new(g: PidGains) -> Result<Self> {
        for (name, v) in [
            ("kp", g.kp),
            ("ki", g.ki),
            ("kd", g.kd),
            ("derivative_tau", g.derivative_tau),
        ] {
            crate::error::check_non_negative(name, v)?;
        }
        crate::error::check_positive("dt", g.dt)?;
        crate::error::check_positive("kaw", g.kaw)?;
        check_finite("kff", g.kff)?;
        let a = g.setpoint_alpha;
        if !(a > 0.0 && a <= 1.0) {
            return Err(Error::InvalidInput(format!(
                "setpoint_alpha must be in (0, 1], got {a}"
            )));
        }
        let (lo, hi) = g.limits;
        if !(-1.0 <= lo && lo < hi && hi <= 1.0) {
            return Err(Error::InvalidInput(format!(
                "output_limits must satisfy -1 <= lo < hi <= 1, got ({lo}, {hi})"
            )));
        }
        Ok(Self {
            kp: g.kp,
            ki_dt: g.ki * g.dt,
            kd: g.kd,
            kff: g.kff,
            dt: g.dt,
            lo,
            hi,
            alpha: a,
            dc: g.dt / (g.derivative_tau + g.dt),
            mode: g.anti_windup,
            kaw_dt: g.kaw * g.dt,
        })
    }

    /// The control period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The configured output limits `(lo, hi)`.
    pub fn limits(&self) -> (f64, f64) {
        (self.lo, self.hi)
    }

    /// One update with finite `s`, `m` and limits `lo <= hi` within the configured ones;
    /// returns the output in `[lo, hi]`.
    pub fn step(&self, st: &mut PidState, s: f64, m: f64, lo: f64, hi: f64) -> f64 {
        if !st.started {
            st.started = true;
            st.sf = m;
            st.m_prev = m;
            st.df = 0.0;
        }
        let a = self.alpha;
        let sf = if a == 1.0 { s } else { (1.0 - a) * st.sf + a * s };
        let e = bound(sf - m);
        let raw_d = bound((m - st.m_prev) / self.dt);
        let df = st.df + self.dc * (raw_d - st.df);
        let p = bound(self.kp * e);
        let d = bound(-self.kd * df);
        let ff = bound(self.kff * sf);
        let mut i = st.integral;
        let u_raw = p + i + d + ff;
        let u = if u_raw < lo {
            lo
        } else if u_raw > hi {
            hi
        } else {
            u_raw
        };
        let inc = self.ki_dt * e;
        match self.mode {
            AntiWindup::Conditional => {
                if !((u_raw >= hi && inc > 0.0) || (u_raw <= lo && inc < 0.0)) {
                    i += inc;
                }
            }
            AntiWindup::BackCalculation => i += inc + self.kaw_dt * (u - u_raw),
            AntiWindup::None => i += inc,
        }
        st.integral = bound(i);
        st.sf = sf;
        st.df = df;
        st.m_prev = m;
        u
    }
}

/// What a loop remembers between steps; `Default` is the state after a reset.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PidState {
    /// The smoothed setpoint of the last step.
    pub sf: f64,
    /// The integral term (output units) the next step uses.
    pub integral: f64,
    /// The filtered measurement derivative.
    pub df: f64,
    /// The last measurement.
    pub m_prev: f64,
    /// Whether a step has run since the reset.
    pub started: bool,
}

/// The two velocity loops of a differential drive: linear velocity (m/s) to `u_forward`,
/// angular velocity (rad/s) to `u_turn`, with turning priority (`|u_forward| + |u_turn| <=
/// 1` by limiting `u_forward`) when asked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityPid {
    /// The linear loop.
    pub linear: PidParams,
    /// The angular loop.
    pub angular: PidParams,
    /// Keep the wheel mixing out of saturation by limiting the linear output.
    pub turn_priority: bool,
}

impl VelocityPid {
    /// Motor signals `(u_forward, u_turn)` for the setpoint `(v, omega)` and the measured
    /// `(v, omega)`; `st` holds `[linear, angular]`.
    ///
    /// ```
    /// use trinav_core::sim::pid::{AntiWindup, PidGains, PidParams, PidState, VelocityPid};
    /// let g = PidGains { kp: 1.0, ki: 0.0, kd: 0.0, kff: 0.0, dt: 0.02, limits: (-1.0, 1.0),
    ///     setpoint_alpha: 1.0, derivative_tau: 0.0, anti_windup: AntiWindup::Conditional, kaw: 50.0 };
    /// let p = PidParams::new(g).unwrap();
    /// let pid = VelocityPid { linear: p, angular: p, turn_priority: true };
    /// let mut st = [PidState::default(); 2];
    /// let (uf, ut) = pid.step(&mut st, [0.9, 0.4], [0.0, 0.0]);
    /// assert_eq!(ut, 0.4);
    /// assert!((uf - 0.6).abs() < 1e-15); // what the turn leaves
    /// ```
    pub fn step(&self, st: &mut [PidState; 2], setpoint: [f64; 2], measured: [f64; 2]) -> (f64, f64) {
        let (alo, ahi) = self.angular.limits();
        let ut = self.angular.step(&mut st[1], setpoint[1], measured[1], alo, ahi);
        let (llo, lhi) = self.linear.limits();
        let (mut lo, mut hi) = (llo, lhi);
        if self.turn_priority {
            let room = 1.0 - ut.abs();
            // Python's max(a, b) and min(a, b): the second only when strictly beyond.
            lo = if -room > lo { -room } else { lo };
            hi = if room < hi { room } else { hi };
            if lo > hi {
                let end = if llo > room { room } else { -room };
                lo = end;
                hi = end;
            }
        }
        let uf = self.linear.step(&mut st[0], setpoint[0], measured[0], lo, hi);
        (uf, ut)
    }
}
