"""The simulated robot: a differential drive with lagged wheel motors.

Model (SI units; from the :class:`~trinav.robot.Robot`: ``r`` wheel radius, ``L`` wheel
base, ``tau`` motor time constant, ``w_max`` wheel speed at full signal, ``R`` radius):

* **Motor signals** ``(u_forward, u_turn)`` are each clipped to [-1, 1] and mixed into
  wheel commands ``u_left = clip(u_forward - u_turn)``, ``u_right = clip(u_forward +
  u_turn)``, clipped to [-1, 1] again. When ``|u_forward| + |u_turn| > 1`` the outer wheel
  saturates and *both* the achieved speed and the achieved turn rate fall short of the
  request (``VelocityController`` avoids this by giving turning priority).
* **Motors**: each wheel's angular speed (rad/s) follows ``dw/dt = (u w_max - w) / tau``,
  integrated exactly (exponential) for the whole control step, during which the signals
  are held (zero-order hold).
* **Body velocities**: ``v = (g_R + g_L) / 2``, ``omega = (g_R - g_L) / L`` with the ground
  speeds ``g = r w`` (plus noise, below).
* **Pose**: ``theta(t)`` is integrated in closed form (``omega(t)`` is an exponential);
  ``x, y`` by composite Simpson's rule on the exact ``v(t) cos theta(t)``, ``v(t) sin
  theta(t)`` over substeps no longer than ``PlantConfig.substep``: error O(substep^4),
  below 1e-9 m over a second at the default 2 ms.
* **Noise** (off by default; seeded): per wheel and per :meth:`DifferentialDrive.step` call,
  the ground speed is ``g = r (1 - s) w + n`` with slip ``s ~ U(0, slip_fraction)`` and
  ``n ~ N(0, velocity_noise_std)`` (m/s), held over the step. Without noise nothing is drawn.
* **Collision**: with a :class:`~trinav.planning.world.World`, the robot collides when its
  exact clearance is negative at the start or the end of any substep: for the disk, the
  clearance of its centre, ``world.distance(p)``, minus ``R``; for a robot with a
  :attr:`~trinav.robot.Robot.footprint`, the footprint's signed distance at the pose,
  ``world.footprint_distance((x, y, theta), footprint)`` (the pose of each substep node,
  its heading from the closed form above). The contact instant inside the first colliding
  substep is then found by bisection on the same measure (to 1e-12 s), the robot stops there
  (``v = omega = 0``, wheels at rest), :attr:`DifferentialDrive.collided` becomes True and
  :attr:`DifferentialDrive.collision` records when and where. Later steps only advance the
  clock.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import STATE, finite_pair, float_array, non_negative, positive
from ..errors import InvalidInputError
from ..kinematics import wrap_angle
from ..planning.world import World
from ..robot import Robot

__all__ = ["PlantConfig", "DifferentialDrive", "Collision", "mix", "MAX_STEP"]

Seed = Union[int, np.integer, np.random.Generator, None]
_BISECTION_TOL = 1e-12  # s, contact-time tolerance
#: Longest control step (s) one :meth:`DifferentialDrive.step` simulates.
MAX_STEP = 10.0
#: Shortest substep (s): with :data:`MAX_STEP` it bounds the substeps of a step (and their
#: memory).
MIN_SUBSTEP = 1e-4
_MATRIX_SUBSTEPS = 64  # up to this many substeps, integrate by one matrix product


@dataclass(frozen=True)
class PlantConfig:
    """Simulation settings of :class:`DifferentialDrive` (s, m/s); the robot's own
    parameters (wheels, motors, size) come from its :class:`~trinav.robot.Robot`."""

    substep: float = 0.002
    """Longest internal integration step (s); a control step of ``dt`` uses
    ``ceil(dt / substep)`` equal substeps, at whose ends collision is checked."""
    velocity_noise_std: float = 0.0
    """Standard deviation (m/s) of the additive ground-speed noise of each wheel, drawn
    once per step."""
    slip_fraction: float = 0.0
    """Largest fraction of each wheel's rim speed lost to slip (0 <= s < 1); the slip of a
    wheel is uniform in ``[0, slip_fraction]``, drawn once per step."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "substep", positive("substep", self.substep))
        if self.substep < MIN_SUBSTEP:
            raise InvalidInputError(f"substep must be >= {MIN_SUBSTEP} s, got {self.substep}")
        for name in ("velocity_noise_std", "slip_fraction"):
            object.__setattr__(self, name, non_negative(name, getattr(self, name)))
        if self.slip_fraction >= 1.0:
            raise InvalidInputError(f"slip_fraction must be < 1, got {self.slip_fraction}")

    @property
    def noisy(self) -> bool:
        """True when either noise source is on."""
        return self.velocity_noise_std > 0.0 or self.slip_fraction > 0.0

    kind = "trinav"
    """The :class:`~trinav.sim.plants.PlantKind` value of this plant."""

    def build(
        self, *, robot: Robot | None = None, world: World | None = None, seed: Seed = 0
    ) -> DifferentialDrive:
        """A :class:`DifferentialDrive` of `robot` with these settings and noise `seed`
        (`world` is passed to each step by the caller; accepted for the
        :class:`~trinav.sim.plants.Plant` interface)."""
        del world
        return DifferentialDrive(self, robot=robot, seed=seed)


@dataclass(frozen=True, eq=False)
class Collision:
    """Where and when the robot hit the world."""

    time: float
    """Plant time (s) of contact."""
    state: NDArray[np.float64]
    """``(x, y, theta, v, omega)`` at contact (the velocities just before stopping)."""
    clearance: float
    """The robot's clearance at contact (m): ``world.distance(position) - robot_radius`` for
    the disk, the footprint's signed distance at the contact pose with a footprint; <= 0, ~0
    unless the robot started a step already inside an obstacle."""


def _clip(u: float) -> float:
    return -1.0 if u < -1.0 else (1.0 if u > 1.0 else u)


def mix(u_forward: float, u_turn: float) -> tuple[float, float]:
    """Wheel commands ``(u_left, u_right)`` in [-1, 1] for motor signals (clipped first)."""
    uf, ut = _clip(u_forward), _clip(u_turn)
    return _clip(uf - ut), _clip(uf + ut)


class _Grid:
    """Substep nodes of one control step ``dt``: times, motor exponentials, Simpson weights."""

    __slots__ = ("n", "h", "t", "e", "g", "w", "e_end", "g_end")

    def __init__(self, dt: float, substep: float, tau: float):
        n = max(1, math.ceil(dt / substep * (1.0 - 1e-12)))
        self.n, self.h = n, dt / n
        self.t = np.arange(2 * n + 1, dtype=np.float64) * (self.h / 2.0)
        self.t[-1] = dt
        self.e = np.exp(-self.t / tau)  # motor decay factor at each node
        self.g = tau * -np.expm1(-self.t / tau)  # its integral: int_0^t e
        self.e_end, self.g_end = float(self.e[-1]), float(self.g[-1])
        # Row k: Simpson weights of the integral from 0 to the end of substep k (row 0: 0).
        # One small matrix product is the fastest for the usual handful of substeps; long
        # steps sum the panels instead (the matrix grows as n^2).
        self.w: NDArray[np.complex128] | None = None
        if n <= _MATRIX_SUBSTEPS:
            w = np.zeros((n + 1, 2 * n + 1))
            for k in range(1, n + 1):
                w[k] = w[k - 1]
                w[k, 2 * k - 2 : 2 * k + 1] += np.array([1.0, 4.0, 1.0]) * (self.h / 6.0)
            self.w = w.astype(np.complex128)

    def integrate(self, z: NDArray[np.complex128], start: complex) -> NDArray[np.complex128]:
        """``start`` plus the integral of `z` (sampled at the nodes) to each substep end."""
        if self.w is not None:
            pos = self.w @ z
        else:
            panels = z[0:-1:2] + z[2::2]
            panels += 4.0 * z[1::2]
            panels *= self.h / 6.0
            pos = np.empty(self.n + 1, dtype=np.complex128)
            pos[0] = 0.0
            np.cumsum(panels, out=pos[1:])
        pos += start
        return pos


class PlantBase:
    """What both plants (:class:`DifferentialDrive`,
    :class:`~trinav.sim.mujoco_plant.MujocoPlant`) keep alike: the robot, the clock, the
    last wheel commands, the collision and the robot's top speeds."""

    robot: Robot
    _time: float
    _wheel_commands: tuple[float, float]
    _collision: Collision | None

    def _set_robot(self, robot: Robot | None) -> None:
        self.robot = robot if robot is not None else Robot()
        if not isinstance(self.robot, Robot):
            raise InvalidInputError(f"robot must be a trinav.Robot, got {type(robot).__name__}")

    def _restart(self) -> None:
        """Time 0, no wheel commands yet, not collided (a reset's common part)."""
        self._time = 0.0
        self._wheel_commands = (0.0, 0.0)
        self._collision = None

    @property
    def time(self) -> float:
        """Simulated time (s) since the last reset."""
        return self._time

    @property
    def wheel_commands(self) -> tuple[float, float]:
        """The mixed, saturated wheel commands ``(u_left, u_right)`` of the last step."""
        return self._wheel_commands

    @property
    def collided(self) -> bool:
        """True once the robot has hit the world (it then no longer moves)."""
        return self._collision is not None

    @property
    def collision(self) -> Collision | None:
        """The contact, or None."""
        return self._collision

    @property
    def top_speed(self) -> float:
        """Top linear speed (m/s), for feedforward."""
        return self.robot.top_speed

    @property
    def top_turn_rate(self) -> float:
        """Top turn rate (rad/s), for feedforward."""
        return self.robot.top_turn_rate

    @property
    def state(self) -> NDArray[np.float64]:
        """``(x, y, theta, v, omega)`` (m, m, rad, m/s, rad/s), a new array (each plant's)."""
        raise NotImplementedError

    def _wheels_for(self, v: float, omega: float) -> tuple[float, float]:
        """Wheel angular speeds ``(left, right)`` (rad/s) that drive at ``v, omega``."""
        r, half = self.robot.wheel_radius, self.robot.wheel_base / 2.0
        return (v - omega * half) / r, (v + omega * half) / r

    def __repr__(self) -> str:
        s = ", ".join(f"{v:.4g}" for v in self.state)
        return f"{type(self).__name__}(state=({s}), t={self._time:.4g}, collided={self.collided})"


def start_state(state: ArrayLike | None) -> tuple[float, float, float, float, float]:
    """A reset's `state` ``(x, y, theta, v, omega)`` as floats; None: origin, at rest."""
    if state is None:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    x, y, th, v, w = (float(c) for c in float_array("state", state, (5,), STATE))
    return x, y, th, v, w


class DifferentialDrive(PlantBase):
    """A simulated differential-drive robot (see the module docs for the model).

    ``plant.step((u_forward, u_turn), dt, world)`` advances ``dt`` seconds and returns the
    state ``(x, y, theta, v, omega)``. `seed` (an int, a :class:`numpy.random.Generator`, or
    None for fresh entropy) drives the noise; :meth:`reset` restores the generator to its
    initial state, so runs after a reset repeat exactly.
    """

    def __init__(
        self,
        config: PlantConfig | None = None,
        *,
        robot: Robot | None = None,
        state: ArrayLike | None = None,
        seed: Seed = 0,
    ):
        self.config = config if config is not None else PlantConfig()
        if not isinstance(self.config, PlantConfig):
            raise InvalidInputError(f"config must be a PlantConfig, got {type(config).__name__}")
        self._set_robot(robot)
        self._rng_template = _make_rng(seed)
        self._grids: dict[float, _Grid] = {}
        self.reset(state)

    # --- state ----------------------------------------------------------------------------

    def reset(self, state: ArrayLike | None = None, *, seed: Seed = None) -> NDArray[np.float64]:
        """Put the robot at `state` ``(x, y, theta, v, omega)`` (default: origin, at rest),
        time 0, not collided, and restart the noise generator (from `seed` if given, which
        then also becomes the seed of later resets). Wheel speeds are set to produce
        ``v, omega``. Returns the state."""
        x, y, th, v, w = start_state(state)
        if seed is not None:
            self._rng_template = _make_rng(seed)
        self._rng = copy.deepcopy(self._rng_template)
        self._x, self._y, self._theta = x, y, wrap_angle(th)
        self._v, self._omega = v, w
        self._wl, self._wr = self._wheels_for(v, w)
        self._al = self._ar = 0.0
        self._restart()
        return self.state

    @property
    def state(self) -> NDArray[np.float64]:
        """``(x, y, theta, v, omega)`` (m, m, rad, m/s, rad/s), a new array."""
        return np.array([self._x, self._y, self._theta, self._v, self._omega])

    @property
    def pose(self) -> tuple[float, float, float]:
        """``(x, y, theta)``."""
        return self._x, self._y, self._theta

    @property
    def wheel_speeds(self) -> tuple[float, float]:
        """Motor angular speeds ``(left, right)`` (rad/s)."""
        return self._wl, self._wr

    @property
    def wheel_angles(self) -> tuple[float, float]:
        """Motor rotations ``(left, right)`` (rad) since the last reset: what wheel
        encoders read (slip and ground noise act after them, on the ground speed)."""
        return self._al, self._ar

    def teleport(self, pose: ArrayLike) -> None:
        """Put the robot at `pose` ``(x, y, theta)`` without telling anything (clock,
        wheels, encoders and velocities unchanged): a kidnapped robot."""
        p = float_array("pose", pose, (3,), STATE[:3])
        self._x, self._y, self._theta = float(p[0]), float(p[1]), wrap_angle(float(p[2]))

    # --- simulation -----------------------------------------------------------------------

    def step(
        self, motor_signals: ArrayLike, dt: float, world: World | None = None
    ) -> NDArray[np.float64]:
        """Hold `motor_signals` ``(u_forward, u_turn)`` (clipped to [-1, 1]) for `dt` seconds
        and return the new state; with `world`, stop at the first contact."""
        uf, ut = finite_pair("motor_signals", motor_signals, ("u_forward", "u_turn"))
        dt = positive("dt", dt)
        if dt > MAX_STEP:
            raise InvalidInputError(f"dt must be <= {MAX_STEP} s per step, got {dt}")
        if world is not None and not isinstance(world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {type(world).__name__}")
        if self._collision is not None:
            self._time += dt
            return self.state
        cfg, rb = self.config, self.robot
        ul, ur = mix(uf, ut)
        self._wheel_commands = (ul, ur)
        grid = self._grids.get(dt)
        if grid is None:
            if len(self._grids) > 32:
                self._grids.clear()
            grid = self._grids[dt] = _Grid(dt, cfg.substep, rb.motor_tau)

        # Ground speeds g_i(t) = k_i (c_i + d_i e(t)) + n_i, e(t) = exp(-t / tau).
        cl, cr = ul * rb.max_wheel_speed, ur * rb.max_wheel_speed
        dl, dr = self._wl - cl, self._wr - cr
        kl = kr = rb.wheel_radius
        nl = nr = 0.0
        if cfg.noisy:
            slip = self._rng.random(2) * cfg.slip_fraction
            noise = self._rng.standard_normal(2) * cfg.velocity_noise_std
            kl, kr = kl * (1.0 - float(slip[0])), kr * (1.0 - float(slip[1]))
            nl, nr = float(noise[0]), float(noise[1])
        inv_l = 1.0 / rb.wheel_base
        av = 0.5 * (kr * cr + kl * cl + nr + nl)
        bv = 0.5 * (kr * dr + kl * dl)
        aw = (kr * cr - kl * cl + nr - nl) * inv_l
        bw = (kr * dr - kl * dl) * inv_l
        coeffs = (av, bv, aw, bw)

        theta = self._theta + aw * grid.t + bw * grid.g
        z = (av + bv * grid.e) * np.exp(1j * theta)
        pos = grid.integrate(z, complex(self._x, self._y))

        if world is not None:
            points = pos.view(np.float64).reshape(-1, 2)
            if rb.footprint is None:
                hit = np.asarray(world.distance(points)) < rb.radius
            else:
                # Substep ends are the even nodes: their headings in closed form.
                poses = np.column_stack((points, theta[::2]))
                hit = np.asarray(world.footprint_distance(poses, rb.footprint)) < 0.0
            if hit.any():
                self._collide(int(np.argmax(hit)), pos, grid, coeffs, world)
                self._time += dt
                return self.state

        end = complex(pos[-1])
        self._x, self._y = end.real, end.imag
        self._theta = wrap_angle(self._theta + aw * dt + bw * grid.g_end)
        self._v = av + bv * grid.e_end
        self._omega = aw + bw * grid.e_end
        self._wl, self._wr = cl + dl * grid.e_end, cr + dr * grid.e_end
        self._al += cl * dt + dl * grid.g_end
        self._ar += cr * dt + dr * grid.g_end
        self._time += dt
        return self.state

    def _collide(
        self,
        k: int,
        pos: NDArray[np.complex128],
        grid: _Grid,
        coeffs: tuple[float, float, float, float],
        world: World,
    ) -> None:
        """Stop at the contact inside substep `k` (0: the start pose already collides)."""
        av, bv, aw, bw = coeffs
        tau, radius, footprint = self.robot.motor_tau, self.robot.radius, self.robot.footprint
        th0 = self._theta

        def clearance(p: complex, heading: float) -> float:
            """The robot's clearance (m) at position `p` and `heading`: < 0 collides."""
            if footprint is None:
                return float(world.distance((p.real, p.imag))) - radius
            return float(world.footprint_distance((p.real, p.imag, heading), footprint))

        def heading_speed(t: float) -> tuple[float, float, float]:
            e = math.exp(-t / tau)
            return th0 + aw * t - bw * tau * math.expm1(-t / tau), av + bv * e, aw + bw * e

        if k == 0:
            t_hit, p_hit = 0.0, complex(pos[0])
        else:
            ta = (k - 1) * grid.h
            pa = complex(pos[k - 1])
            tha, va, _ = heading_speed(ta)
            fa = va * complex(math.cos(tha), math.sin(tha))

            def position(t: float) -> complex:  # one Simpson panel over [ta, t]
                thm, vm, _ = heading_speed(0.5 * (ta + t))
                thb, vb, _ = heading_speed(t)
                fm = vm * complex(math.cos(thm), math.sin(thm))
                fb = vb * complex(math.cos(thb), math.sin(thb))
                return pa + (t - ta) / 6.0 * (fa + 4.0 * fm + fb)

            lo, hi = ta, ta + grid.h
            p_hit = complex(pos[k])
            while hi - lo > _BISECTION_TOL:
                mid = 0.5 * (lo + hi)
                p_mid = position(mid)
                if clearance(p_mid, heading_speed(mid)[0]) < 0.0:
                    hi, p_hit = mid, p_mid
                else:
                    lo = mid
            t_hit = hi
        th, v, w = heading_speed(t_hit)
        th = wrap_angle(th)
        hit_state = np.array([p_hit.real, p_hit.imag, th, v, w])
        hit_state.setflags(write=False)
        self._collision = Collision(
            time=self._time + t_hit, state=hit_state, clearance=clearance(p_hit, th)
        )
        self._x, self._y, self._theta = p_hit.real, p_hit.imag, th
        self._v = self._omega = self._wl = self._wr = 0.0


def _make_rng(seed: Seed) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return copy.deepcopy(seed)
    if seed is None:
        return np.random.default_rng()
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError(
            f"seed must be a non-negative integer, a numpy Generator or None, got {seed!r}"
        )
    return np.random.default_rng(int(seed))
