"""PID velocity loops: velocity setpoints and measurements in, motor signals in [-1, 1] out.

One :class:`PID` step (fixed period ``dt``; ``s`` setpoint, ``m`` measurement)::

    s_f  = s_f + alpha * (s - s_f)              setpoint smoothing (alpha = 1: none)
    e    = s_f - m
    d_f  = d_f + dt / (tau_d + dt) * ((m - m_prev) / dt - d_f)
                                                filtered derivative *of the measurement*
    u    = clip(kff * s_f + kp * e + I - kd * d_f, lo, hi)
    I    = I + ki * e * dt                      (then anti-windup, below)

* The derivative acts on the measurement, not the error, so setpoint steps cause no
  derivative kick; its first-order filter (time constant ``derivative_tau``, discretised by
  backward Euler, stable for any value; 0 = unfiltered) tames measurement noise.
* The first step after construction or :meth:`PID.reset` starts the setpoint filter at the
  measurement (bumpless start: a robot already moving at the setpoint is not slowed down)
  and the derivative at 0.
* Anti-windup ``"conditional"`` (the default; conditional integration, also called
  clamping): the integral is frozen while the unclipped output is at or beyond a limit and
  the error would push it further; it integrates again as soon as the error changes sign.
  Parameter-free, and the integral never fights the other terms.
  ``"back_calculation"``: ``I += (ki * e + kaw * (u - u_unclipped)) * dt``, bleeding the
  excess off at the rate ``kaw`` (1/s, default ``ki / kp`` i.e. ``1 / T_i``, at most
  ``1 / dt``). It also cancels excess of the proportional and feedforward terms, so after
  long saturation by an unreachable setpoint the integral is negative and the response
  undershoots once the setpoint becomes reachable (about 1 s to settle in the velocity
  loop, against 0.3 s for conditional integration). ``"none"``: plain integration (for
  comparison: seconds stuck at the limit).
* The output is never outside ``output_limits`` (within [-1, 1]) and never NaN: each term
  is bounded by 1e300 before summing, so even extreme finite inputs saturate cleanly. NaN or
  infinite inputs raise :class:`~trinav.errors.InvalidInputError`.

:class:`VelocityController` runs two such loops, linear velocity (m/s) -> ``u_forward`` and
angular velocity (rad/s) -> ``u_turn``, for :class:`~trinav.sim.plant.DifferentialDrive`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .._validate import choice, finite, finite_pair, non_negative, positive
from ..errors import InvalidInputError
from ..robot import Robot

__all__ = [
    "ANTI_WINDUP",
    "PIDConfig",
    "PIDState",
    "PID",
    "LoopGains",
    "VelocityControllerConfig",
    "VelocityController",
    "matched_setpoint_alpha",
]

#: The anti-windup schemes of :class:`PID`.
ANTI_WINDUP: tuple[str, ...] = ("conditional", "back_calculation", "none")
_BIG = 1e300  # bound on every term, so that sums stay finite


def _bound(x: float) -> float:
    return _BIG if x > _BIG else (-_BIG if x < -_BIG else x)


@dataclass(frozen=True)
class PIDConfig:
    """Parameters of one :class:`PID` loop.

    Units for a loop from a quantity ``q`` (e.g. m/s) to a dimensionless output: `kp` per
    unit of ``q``, `ki` per unit of ``q`` per second of error, `kd` per unit of ``q`` / s
    (times s), `kff` per unit of ``q``.
    """

    kp: float
    """Proportional gain (>= 0)."""
    ki: float = 0.0
    """Integral gain (>= 0, 1/s per unit of error)."""
    kd: float = 0.0
    """Derivative gain (>= 0, s per unit of error), on the measurement."""
    dt: float = 0.02
    """Control period (s)."""
    output_limits: tuple[float, float] = (-1.0, 1.0)
    """``(lo, hi)`` with ``-1 <= lo < hi <= 1``."""
    setpoint_alpha: float = 1.0
    """Setpoint smoothing factor in (0, 1]: ``s_f += alpha (s - s_f)`` per step; 1 = off.
    Equivalent time constant ``-dt / ln(1 - alpha)``."""
    derivative_tau: float = 0.0
    """Time constant (s) of the first-order filter on the measurement derivative; 0 = off."""
    anti_windup: str = "conditional"
    """``"conditional"``, ``"back_calculation"`` or ``"none"`` (see the module docs)."""
    kaw: float | None = None
    """Back-calculation gain (1/s), in (0, 1 / dt]; None: ``min(ki / kp, 1 / dt)``
    (``1 / dt`` when ``kp = 0``)."""
    kff: float = 0.0
    """Feedforward gain on the filtered setpoint (any sign)."""

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "derivative_tau"):
            object.__setattr__(self, name, non_negative(name, getattr(self, name)))
        object.__setattr__(self, "dt", positive("dt", self.dt))
        object.__setattr__(self, "kff", finite("kff", self.kff))
        a = finite("setpoint_alpha", self.setpoint_alpha)
        if not 0.0 < a <= 1.0:
            raise InvalidInputError(f"setpoint_alpha must be in (0, 1], got {a}")
        object.__setattr__(self, "setpoint_alpha", a)
        try:
            lo_raw, hi_raw = self.output_limits
        except (TypeError, ValueError):
            raise InvalidInputError(
                f"output_limits must be a pair (lo, hi), got {self.output_limits!r}"
            ) from None
        lo, hi = finite("output_limits lo", lo_raw), finite("output_limits hi", hi_raw)
        if not -1.0 <= lo < hi <= 1.0:
            raise InvalidInputError(
                f"output_limits must satisfy -1 <= lo < hi <= 1, got {(lo, hi)}"
            )
        object.__setattr__(self, "output_limits", (lo, hi))
        object.__setattr__(
            self, "anti_windup", choice("anti_windup", self.anti_windup, ANTI_WINDUP)
        )
        if self.kaw is not None:
            k = positive("kaw", self.kaw)
            if k * self.dt > 1.0 + 1e-12:
                raise InvalidInputError(
                    f"kaw must be <= 1 / dt = {1.0 / self.dt} 1/s (larger values overshoot "
                    f"the limit and oscillate), got {k}"
                )
            object.__setattr__(self, "kaw", k)

    @property
    def back_calculation_gain(self) -> float:
        """The effective `kaw` (1/s)."""
        if self.kaw is not None:
            return self.kaw
        if self.kp > 0.0 and self.ki > 0.0:
            return min(self.ki / self.kp, 1.0 / self.dt)
        return 1.0 / self.dt


@dataclass(frozen=True)
class PIDState:
    """A snapshot of a :class:`PID` after its last step (all zero before the first)."""

    filtered_setpoint: float
    integral: float
    """The integral term (output units)."""
    derivative: float
    """Filtered derivative of the measurement (units of the measurement per second)."""
    previous_measurement: float
    error: float
    """``filtered_setpoint - measured`` of the last step."""
    output: float
    unclipped_output: float
    p_term: float
    i_term: float
    """The integral term used in the last output (before this step's update)."""
    d_term: float
    ff_term: float
    saturated: bool
    steps: int


class PID:
    """One PID loop with setpoint smoothing, filtered derivative on measurement,
    anti-windup and feedforward (see the module docs for the exact update)."""

    __slots__ = (
        "_cfg",
        "_kp",
        "_ki_dt",
        "_kd",
        "_kff",
        "_dt",
        "_lo",
        "_hi",
        "_alpha",
        "_dc",
        "_mode",
        "_kaw_dt",
        "_sf",
        "_i",
        "_df",
        "_m_prev",
        "_started",
        "_last",
        "_steps",
    )

    def __init__(
        self,
        kp: float,
        ki: float = 0.0,
        kd: float = 0.0,
        *,
        dt: float,
        output_limits: tuple[float, float] = (-1.0, 1.0),
        setpoint_alpha: float = 1.0,
        derivative_tau: float = 0.0,
        anti_windup: str = "conditional",
        kaw: float | None = None,
        kff: float = 0.0,
    ):
        self._configure(
            PIDConfig(
                kp=kp,
                ki=ki,
                kd=kd,
                dt=dt,
                output_limits=output_limits,
                setpoint_alpha=setpoint_alpha,
                derivative_tau=derivative_tau,
                anti_windup=anti_windup,
                kaw=kaw,
                kff=kff,
            )
        )

    @classmethod
    def from_config(cls, config: PIDConfig) -> PID:
        """A loop with the parameters of `config`."""
        if not isinstance(config, PIDConfig):
            raise InvalidInputError(f"config must be a PIDConfig, got {type(config).__name__}")
        pid = cls.__new__(cls)
        pid._configure(config)
        return pid

    def _configure(self, c: PIDConfig) -> None:
        self._cfg = c
        self._kp, self._kd, self._kff, self._dt = c.kp, c.kd, c.kff, c.dt
        self._ki_dt = c.ki * c.dt
        self._lo, self._hi = c.output_limits
        self._alpha = c.setpoint_alpha
        self._dc = c.dt / (c.derivative_tau + c.dt)
        self._mode = ANTI_WINDUP.index(c.anti_windup)
        self._kaw_dt = c.back_calculation_gain * c.dt
        self.reset()

    @property
    def config(self) -> PIDConfig:
        """The loop's parameters."""
        return self._cfg

    def reset(self) -> None:
        """Forget all history: the next step starts like the first."""
        self._sf = self._i = self._df = self._m_prev = 0.0
        self._started = False
        self._last = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self._steps = 0

    def step(self, setpoint: float, measured: float) -> float:
        """The output in ``output_limits`` for this period."""
        s = finite("setpoint", setpoint)
        m = finite("measured", measured)
        return self._step(s, m, self._lo, self._hi)

    def _step(self, s: float, m: float, lo: float, hi: float) -> float:
        """One update with finite `s`, `m` and limits ``lo <= hi`` inside the configured."""
        if not self._started:
            self._started = True
            self._sf = self._m_prev = m
            self._df = 0.0
        a = self._alpha
        sf = s if a == 1.0 else (1.0 - a) * self._sf + a * s  # convex: cannot overflow
        e = _bound(sf - m)
        raw_d = _bound((m - self._m_prev) / self._dt)
        df = self._df + self._dc * (raw_d - self._df)
        p = _bound(self._kp * e)
        d = _bound(-self._kd * df)
        ff = _bound(self._kff * sf)
        i = self._i
        u_raw = p + i + d + ff
        u = lo if u_raw < lo else (hi if u_raw > hi else u_raw)
        inc = self._ki_dt * e
        mode = self._mode
        if mode == 0:  # conditional integration
            if not ((u_raw >= hi and inc > 0.0) or (u_raw <= lo and inc < 0.0)):
                i += inc
        elif mode == 1:  # back-calculation
            i += inc + self._kaw_dt * (u - u_raw)
        else:
            i += inc
        self._last = (e, u, u_raw, p, self._i, d, ff)
        self._i = _bound(i)
        self._sf, self._df, self._m_prev = sf, df, m
        self._steps += 1
        return u

    # --- state ----------------------------------------------------------------------------

    @property
    def integral(self) -> float:
        """The integral term (output units) the next step will use."""
        return self._i

    @property
    def filtered_setpoint(self) -> float:
        """The smoothed setpoint of the last step."""
        return self._sf

    @property
    def derivative(self) -> float:
        """The filtered measurement derivative (measurement units per second)."""
        return self._df

    @property
    def output(self) -> float:
        """The last output (0 before the first step)."""
        return self._last[1]

    @property
    def error(self) -> float:
        """``filtered_setpoint - measured`` of the last step."""
        return self._last[0]

    @property
    def saturated(self) -> bool:
        """True when the last unclipped output was outside the limits."""
        _, u, u_raw = self._last[:3]
        return u != u_raw

    @property
    def steps(self) -> int:
        """Steps since the last reset."""
        return self._steps

    @property
    def state(self) -> PIDState:
        """A snapshot of everything above, and the last output's terms."""
        e, u, u_raw, p, i, d, ff = self._last
        return PIDState(
            filtered_setpoint=self._sf,
            integral=self._i,
            derivative=self._df,
            previous_measurement=self._m_prev,
            error=e,
            output=u,
            unclipped_output=u_raw,
            p_term=p,
            i_term=i,
            d_term=d,
            ff_term=ff,
            saturated=u != u_raw,
            steps=self._steps,
        )

    def __repr__(self) -> str:
        c = self._cfg
        return (
            f"PID(kp={c.kp}, ki={c.ki}, kd={c.kd}, dt={c.dt}, kff={c.kff}, "
            f"alpha={c.setpoint_alpha}, anti_windup={c.anti_windup!r})"
        )


# --- the two velocity loops -----------------------------------------------------------------


def matched_setpoint_alpha(
    dt: float, response_tau: float, motor_tau: float, kp: float = 0.0
) -> float:
    """The setpoint smoothing factor that makes a velocity loop respond roughly like one
    first-order lag of `response_tau` (s).

    The loop is the smoothing filter followed by the feedforward-driven plant (lag
    `motor_tau`, s), which proportional feedback of normalised gain `kp` speeds up to about
    ``motor_tau / (1 + kp)``; the filter supplies the rest of `response_tau`:
    ``alpha = 1 - exp(-dt / (response_tau - motor_tau / (1 + kp)))``, or 1 when nothing is
    left. A heuristic: the integral action makes the loop a little faster still.
    """
    dt = positive("dt", dt)
    response_tau = positive("response_tau", response_tau)
    motor_tau = non_negative("motor_tau", motor_tau)
    kp = non_negative("kp", kp)
    gap = response_tau - motor_tau / (1.0 + kp)
    if gap <= 0.0:
        return 1.0
    return -math.expm1(-dt / gap)


@dataclass(frozen=True)
class LoopGains:
    """Gains of one velocity loop, *normalised* by the plant's top speed ``V`` (m/s or
    rad/s): an error of ``V`` makes `kp` of output, so the physical gain is ``kp / V``
    (1/(m/s) for the linear loop). Likewise `ki` (1/s), `kd` (s) and `kff` (1 = the motor
    signal ``setpoint / V`` that holds the setpoint in steady state)."""

    kp: float = 1.0
    ki: float = 5.0
    kd: float = 0.0
    kff: float = 1.0
    setpoint_alpha: float = 1.0
    """Setpoint smoothing (see :class:`PIDConfig`)."""
    derivative_tau: float = 0.02
    """Derivative filter time constant (s), used when `kd` > 0."""
    anti_windup: str = "conditional"
    kaw: float | None = None
    """Back-calculation gain (1/s), see :class:`PIDConfig`."""

    def __post_init__(self) -> None:
        self.pid_config(1.0, 1.0)  # the checks of PIDConfig, with the same messages

    def pid_config(self, dt: float, top: float) -> PIDConfig:
        """The physical :class:`PIDConfig` for a loop of period `dt` and top speed `top`."""
        top = positive("top speed", top)
        return PIDConfig(
            kp=self.kp / top,
            ki=self.ki / top,
            kd=self.kd / top,
            dt=dt,
            setpoint_alpha=self.setpoint_alpha,
            derivative_tau=self.derivative_tau,
            anti_windup=self.anti_windup,
            kaw=self.kaw,
            kff=self.kff / top,
        )


#: Control period (s) of the velocity loops by default (50 Hz).
DEFAULT_DT = 0.02


@dataclass(frozen=True)
class VelocityControllerConfig:
    """Tuning of :class:`VelocityController`; the top speeds (feedforward) and the lags the
    loops are matched to come from the robot.

    The defaults suit the default :class:`~trinav.robot.Robot` at 50 Hz (dt = 0.02 s):

    * feedforward ``setpoint / top_speed`` does most of the work (exact in steady state
      for the noise-free plant);
    * a PI (normalised kp = 1, ki = 5 1/s, no D: a velocity loop on a first-order plant
      needs none) removes what the model misses: with 20 % random slip the mean speed error
      drops from -4.6 % (feedforward alone) to ~0; it stays well damped with two steps of
      measurement delay, and passes only ~1x of the velocity noise to the motor signal;
    * gains left ``None`` get setpoint smoothing that makes each closed loop respond roughly
      like the planners' velocity lags (``robot.tau_v``, ``robot.tau_omega``), see
      :func:`matched_setpoint_alpha`: alpha 0.108 (linear) and 0.234 (angular) for the
      default robot. A step of 0.5 m/s then settles within 5 % in ~0.4 s, a step of 1 rad/s
      in ~0.2 s.
    """

    dt: float = DEFAULT_DT
    """Control period (s)."""
    linear: LoopGains | None = None
    """Gains of the linear loop; None: the defaults, smoothing matched to ``robot.tau_v``."""
    angular: LoopGains | None = None
    """Gains of the angular loop; None: the defaults, matched to ``robot.tau_omega``."""
    turn_priority: bool = True
    """Keep ``|u_forward| + |u_turn| <= 1`` by limiting ``u_forward``, so that the wheel
    mixing never saturates and turning is never sacrificed to speed; the linear loop's
    anti-windup sees the reduced limit."""
    robot: Robot | None = None
    """The robot; None: the caller's (a :class:`~trinav.robot.Robot` by default)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", positive("dt", self.dt))
        if self.robot is not None and not isinstance(self.robot, Robot):
            raise InvalidInputError(
                f"robot must be a trinav.Robot, got {type(self.robot).__name__}"
            )
        for name in ("linear", "angular"):
            gains = getattr(self, name)
            if gains is not None and not isinstance(gains, LoopGains):
                raise InvalidInputError(f"{name} must be LoopGains or None, got {gains!r}")
        self.gains(self.robot or Robot())  # e.g. kaw against this dt

    def gains(self, robot: Robot) -> tuple[LoopGains, LoopGains]:
        """The ``(linear, angular)`` gains used with `robot`: the given ones, or the
        defaults with the setpoint smoothing matched to the robot's lags."""
        out = []
        for name, tau in (("linear", robot.tau_v), ("angular", robot.tau_omega)):
            g = getattr(self, name)
            if g is None:
                kp = LoopGains().kp
                g = LoopGains(
                    setpoint_alpha=matched_setpoint_alpha(self.dt, tau, robot.motor_tau, kp)
                )
            top = robot.top_speed if name == "linear" else robot.top_turn_rate
            g.pid_config(self.dt, top)
            out.append(g)
        return out[0], out[1]


class VelocityController:
    """Two :class:`PID` loops: ``(v, omega)`` setpoints and measurements to motor signals
    ``(u_forward, u_turn)`` in [-1, 1], for :class:`~trinav.sim.plant.DifferentialDrive`.

    ``VelocityController()`` uses the default tuning for the default robot;
    ``VelocityController(config, robot=robot)`` the tuning of a
    :class:`VelocityControllerConfig` for `robot` (default: ``config.robot``, else the
    default :class:`~trinav.robot.Robot`). ``linear`` and ``angular`` are the loops
    (physical units: m/s, rad/s).
    """

    __slots__ = ("config", "robot", "linear", "angular", "_turn_priority", "_last")

    def __init__(
        self, config: VelocityControllerConfig | None = None, *, robot: Robot | None = None
    ):
        self.config = config if config is not None else VelocityControllerConfig()
        if not isinstance(self.config, VelocityControllerConfig):
            raise InvalidInputError(
                f"config must be a VelocityControllerConfig, got {type(config).__name__}"
            )
        if robot is not None and not isinstance(robot, Robot):
            raise InvalidInputError(f"robot must be a trinav.Robot, got {type(robot).__name__}")
        self.robot = robot or self.config.robot or Robot()
        c, rb = self.config, self.robot
        lin, ang = c.gains(rb)
        self.linear = PID.from_config(lin.pid_config(c.dt, rb.top_speed))
        self.angular = PID.from_config(ang.pid_config(c.dt, rb.top_turn_rate))
        self._turn_priority = bool(c.turn_priority)
        self._last = (0.0, 0.0)

    @property
    def top_speed(self) -> float:
        """The robot's top linear speed (m/s): feedforward 1 holds it."""
        return self.robot.top_speed

    @property
    def top_turn_rate(self) -> float:
        """The robot's top turn rate (rad/s)."""
        return self.robot.top_turn_rate

    def reset(self) -> None:
        """Reset both loops."""
        self.linear.reset()
        self.angular.reset()
        self._last = (0.0, 0.0)

    @property
    def output(self) -> tuple[float, float]:
        """The last ``(u_forward, u_turn)``."""
        return self._last

    def step(self, setpoint: Any, measured: Any) -> tuple[float, float]:
        """Motor signals ``(u_forward, u_turn)`` for setpoints ``(v, omega)`` and measured
        ``(v, omega)`` (m/s, rad/s)."""
        v_sp, w_sp = finite_pair("setpoint", setpoint, ("v", "omega"))
        v_m, w_m = finite_pair("measured", measured, ("v", "omega"))
        ang = self.angular
        ut = ang._step(w_sp, w_m, ang._lo, ang._hi)
        lin = self.linear
        lo, hi = lin._lo, lin._hi
        if self._turn_priority:
            room = 1.0 - abs(ut)
            lo, hi = max(lo, -room), min(hi, room)
            if lo > hi:  # the configured limits lie beyond the room left: its nearest end
                lo = hi = room if lin._lo > room else -room
        uf = lin._step(v_sp, v_m, lo, hi)
        self._last = (uf, ut)
        return uf, ut

    def __repr__(self) -> str:
        return f"VelocityController({self.config}, robot={self.robot})"
