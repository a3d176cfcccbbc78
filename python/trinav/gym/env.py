"""The Gymnasium environment: a robot of TriNav's driven by ``(v, omega)`` setpoints.

One environment step is one planning period of the navigator (``1 / planning_rate``, 0.1 s
by default): the action ``(v, omega)`` (m/s, rad/s) is the setpoint of the same PID velocity
loops (:class:`~trinav.control.pid.VelocityController`) the navigator uses, run at
``control_rate`` (50 Hz) on the same plant (:class:`~trinav.sim.plant.DifferentialDrive`)
in the scenario's truth; then the lidar scans the truth and the movers.

**Observation** (float32, ``beams + 4`` values):

=======================  ===============================================  ===================
entries                  meaning                                          bounds
=======================  ===============================================  ===================
``0 .. beams-1``         lidar ranges (m); a dropped beam reads           ``[0, range_max]``
                         ``range_max``
``beams, beams+1``       the goal in the robot frame (m): ``x`` ahead,    ``[-goal_range,
                         ``y`` to the left, each clipped                  goal_range]``
``beams+2``              linear velocity ``v`` (m/s), clipped             ``[-top_speed,
                                                                          top_speed]``
``beams+3``              angular velocity ``omega`` (rad/s), clipped      ``[-top_turn_rate,
                                                                          top_turn_rate]``
=======================  ===============================================  ===================

``top_speed`` and ``top_turn_rate`` are the robot's wheel limits
(:attr:`~trinav.robot.Robot.top_speed`); the velocities exceed them only with wheel noise.

**Action** (float32): ``(v, omega)`` in ``[v_min, v_max] x [-omega_max, omega_max]``, the
robot's limits; an action outside is clipped to them, a NaN one is refused.

**Reward** of a step (:class:`EnvConfig` holds the weights)::

    progress_reward * (d_before - d_after) - step_penalty
        + goal_reward       (if the goal was reached in this step)
        - collision_penalty (if the robot collided in this step)

with ``d`` the distance (m) from the robot's centre to the goal.

**Termination** (checked after every control step, 50 Hz): *collision* when the plant
detects contact with the truth (exact World distance queries on its substeps, the robot's
disk or footprint) or the robot's outline overlaps a mover at a control step; *goal* when
the centre is within ``goal_tolerance`` (m) of the goal (collision wins when both happen in
the same control step). **Truncation** when the episode's time reaches ``timeout`` (s).

**Scenarios**: a fixed :class:`~trinav.Scenario`; a sequence of them (e.g.
``tn.scenarios.suite("all", n=5)``), one drawn uniformly per reset; a generator, a callable
taking ``seed=`` (e.g. ``functools.partial(tn.scenarios.random_forest, 0.1)``), or the name
of one in :mod:`trinav.lab.scenarios` (``"random_forest"``), called with a seed drawn per
reset. Draws come from the environment's generator (``reset(seed=...)`` seeds it), so the
same seed gives the same scenarios, the same plant noise and the same trajectory, bit for
bit. ``reset(options={"scenario": s})`` drives `s` once.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Union

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from .._validate import finite, non_negative, positive, short
from ..control.pid import VelocityController
from ..errors import InvalidInputError
from ..lab import scenarios as generators
from ..robot import Robot
from ..sensing.lidar import Lidar
from ..sim import metrics
from ..sim.navigator import NavConfig
from ..sim.plant import DifferentialDrive, PlantConfig
from ..sim.scenario import Scenario, validate

__all__ = ["EnvConfig", "NavEnv", "ScenarioSource"]

#: What an environment draws its scenarios from (see the module docs).
ScenarioSource = Union[Scenario, Sequence[Scenario], Callable[..., Scenario], str]


@dataclass(frozen=True)
class EnvConfig:
    """Settings of :class:`NavEnv` and :class:`~trinav.gym.VecNavEnv`.

    `nav` gives everything the navigator would use: the robot (``nav.robot``), the lidar
    (``nav.sensor``, required), the rates, the PID tuning, the plant (noise, substep),
    ``goal_tolerance`` (m) and ``timeout`` (s). The rest shapes the observation and the
    reward (see the module docs).
    """

    nav: NavConfig = field(default_factory=NavConfig)
    goal_range: float = 50.0
    """Bound (m) of each goal coordinate in the observation; beyond it the value is clipped."""
    progress_reward: float = 1.0
    """Reward per metre the robot gets closer to the goal (negative moving away)."""
    goal_reward: float = 10.0
    """Reward on reaching the goal."""
    collision_penalty: float = 10.0
    """Subtracted on collision."""
    step_penalty: float = 0.0
    """Subtracted every step (a price on time)."""

    def __post_init__(self) -> None:
        if not isinstance(self.nav, NavConfig):
            raise InvalidInputError(f"nav must be a trinav.NavConfig, got {short(self.nav)}")
        if not isinstance(self.nav.sensor, Lidar):
            raise InvalidInputError("the environment observes a lidar: nav.sensor must be a Lidar")
        object.__setattr__(self, "goal_range", positive("goal_range", self.goal_range))
        for name in ("progress_reward", "goal_reward", "collision_penalty", "step_penalty"):
            object.__setattr__(self, name, finite(name, getattr(self, name)))
        for name in ("goal_reward", "collision_penalty", "step_penalty"):
            non_negative(name, getattr(self, name))

    @property
    def lidar(self) -> Lidar:
        """The lidar of the observation."""
        assert isinstance(self.nav.sensor, Lidar)
        return self.nav.sensor


def _source(scenario: Any) -> tuple[Scenario | None, Callable[[np.random.Generator], Scenario]]:
    """``(fixed scenario or None, draw)``: `draw` takes the environment's generator."""
    if isinstance(scenario, Scenario):
        fixed = scenario
        return fixed, lambda rng: fixed
    if isinstance(scenario, str):
        gen = getattr(generators, scenario, None)
        if scenario.startswith("_") or not callable(gen) or scenario in ("seed", "suite"):
            raise InvalidInputError(
                f"scenario {scenario!r} names no scenario generator of trinav.scenarios"
            )
        scenario = gen
    if callable(scenario):
        make = scenario

        def draw(rng: np.random.Generator) -> Scenario:
            out = make(seed=int(rng.integers(generators.SEED_LIMIT)))
            if not isinstance(out, Scenario):
                raise InvalidInputError(f"the scenario generator returned {short(out)}")
            return out

        return None, draw
    if (
        isinstance(scenario, Sequence)
        and len(scenario)
        and all(isinstance(s, Scenario) for s in scenario)
    ):
        pool = list(scenario)
        return None, lambda rng: pool[int(rng.integers(len(pool)))]
    raise InvalidInputError(
        "scenario must be a trinav.Scenario, a non-empty sequence of them, a generator "
        f"taking seed= or a generator's name, got {short(scenario)}"
    )


def spaces_for(config: EnvConfig, robot: Robot) -> tuple[spaces.Box, spaces.Box]:
    """``(observation_space, action_space)`` of one environment (see the module docs)."""
    lidar = config.lidar
    g, top, turn = config.goal_range, robot.top_speed, robot.top_turn_rate
    low = np.concatenate([np.zeros(lidar.beams), [-g, -g, -top, -turn]])
    high = np.concatenate([np.full(lidar.beams, lidar.range_max), [g, g, top, turn]])
    obs = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
    act = spaces.Box(
        np.array([robot.v_min, -robot.omega_max], dtype=np.float32),
        np.array([robot.v_max, robot.omega_max], dtype=np.float32),
        dtype=np.float32,
    )
    return obs, act


class Driver:
    """One environment's simulation, shared by :class:`NavEnv` and
    :class:`~trinav.gym.VecNavEnv` (so both step exactly alike): the scenario, the PID loops
    and the plant of the current episode, and the rules of reward and termination."""

    def __init__(self, config: EnvConfig, scenario: Any, robot: Robot | None = None):
        self.config = config
        self.fixed, self._draw = _source(scenario)
        nav = config.nav
        self.robot = robot or nav.robot or (self.fixed.robot if self.fixed else None) or Robot()
        self.dt = 1.0 / nav.control_rate
        self.per_step = round(nav.control_rate / nav.planning_rate)
        self.max_steps = round(nav.timeout * nav.control_rate)
        self.lidar = config.lidar
        self.rng = np.random.default_rng()
        self._scenario: Scenario | None = None
        if not isinstance(nav.plant, PlantConfig):
            raise InvalidInputError("the environment runs on TriNav's plant (nav.plant)")
        self.plant = DifferentialDrive(nav.plant, robot=self.robot, seed=nav.seed)
        self.controller = VelocityController(nav.pid_config(), robot=self.robot)
        self.state = self.plant.state
        self.steps = 0  # control steps of this episode
        self.distance = math.inf
        self.collided = self.reached = False
        rb = self.robot
        self._act_lo = np.array([rb.v_min, -rb.omega_max])
        self._act_hi = np.array([rb.v_max, rb.omega_max])

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode."""
        if self._scenario is None:
            raise InvalidInputError("the environment has no episode yet: call reset() first")
        return self._scenario

    @property
    def time(self) -> float:
        """Time (s) since the episode's start."""
        return self.steps * self.dt

    def reset(self, scenario: Scenario | None = None) -> None:
        """Start an episode: `scenario`, else one drawn from the source with :attr:`rng`;
        the plant's and the lidar's noise seeds are drawn from it too."""
        sc = scenario if scenario is not None else self._draw(self.rng)
        if not isinstance(sc, Scenario):
            raise InvalidInputError(f"scenario must be a trinav.Scenario, got {short(sc)}")
        validate(sc, self.robot.radius)
        self._scenario = sc
        noise = self.rng.integers(2**32, size=2)
        self.lidar = replace(self.config.lidar, seed=int(noise[1]))
        self.state = self.plant.reset(np.array([*sc.start, 0.0, 0.0]), seed=int(noise[0]))
        self.controller.reset()
        self.steps = 0
        self.distance = self._goal_distance()
        self.collided = self.reached = False

    def _goal_distance(self) -> float:
        g = self.scenario.goal
        return math.hypot(self.state[0] - g[0], self.state[1] - g[1])

    def advance(self, action: ArrayLike) -> tuple[float, bool, bool]:
        """Hold the setpoint `action` for one environment step; ``(reward, terminated,
        truncated)``."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,) or not np.isfinite(a).all():
            raise InvalidInputError(f"action must be 2 finite numbers (v, omega), got {a!r}")
        a = np.clip(a, self._act_lo, self._act_hi)
        setpoint = (float(a[0]), float(a[1]))
        cfg, sc = self.config, self.scenario
        truth, movers, tol = sc.truth, sc.movers, cfg.nav.goal_tolerance
        before = self.distance
        for _ in range(self.per_step):
            state = self.state
            u = self.controller.step(setpoint, (state[3], state[4]))
            self.state = self.plant.step(u, self.dt, truth)
            self.steps += 1
            hit = self.plant.collided
            if movers and not hit:
                here = self.state[None, :]
                t = np.array([self.time])
                hit = bool(metrics.mover_clearance(here, t, sc, self.robot)[0] < 0.0)
            self.distance = self._goal_distance()
            if hit:
                self.collided = True
                break
            if self.distance <= tol:
                self.reached = True
                break
            if self.steps >= self.max_steps:
                break
        reward = cfg.progress_reward * (before - self.distance) - cfg.step_penalty
        if self.reached:
            reward += cfg.goal_reward
        if self.collided:
            reward -= cfg.collision_penalty
        terminated = self.collided or self.reached
        return reward, terminated, not terminated and self.steps >= self.max_steps

    def scan_request(self) -> tuple[Any, NDArray[np.float64], float, Any]:
        """``(world, pose, time, movers)`` of the scan that observes the current state."""
        sc = self.scenario
        return sc.truth, self.state[:3].copy(), self.time, sc.movers

    def observe(self, ranges: NDArray[np.float64]) -> NDArray[np.float32]:
        """The observation of the current state with the scan `ranges`."""
        lid, rb, cfg = self.lidar, self.robot, self.config
        x, y, th, v, w = (float(c) for c in self.state)
        gx, gy = self.scenario.goal
        dx, dy = gx - x, gy - y
        c, s = math.cos(th), math.sin(th)
        g = cfg.goal_range
        r = np.where(np.isnan(ranges), lid.range_max, ranges)
        out = np.empty(lid.beams + 4, dtype=np.float32)
        out[: lid.beams] = np.clip(r, 0.0, lid.range_max)
        out[lid.beams :] = (
            min(max(c * dx + s * dy, -g), g),
            min(max(-s * dx + c * dy, -g), g),
            min(max(v, -rb.top_speed), rb.top_speed),
            min(max(w, -rb.top_turn_rate), rb.top_turn_rate),
        )
        return out

    def info(self) -> dict[str, Any]:
        """What a step reports besides the observation."""
        return {
            "scenario": self.scenario.name,
            "time": self.time,
            "distance": self.distance,
            "reached": self.reached,
            "collided": self.collided,
        }


class NavEnv(gymnasium.Env[NDArray[Any], NDArray[Any]]):
    """A Gymnasium environment of a TriNav robot (see :mod:`trinav.gym.env` for the spaces,
    the reward and the termination).

    ``NavEnv(scenario, config)``: `scenario` a :class:`~trinav.Scenario`, a sequence of
    them, a generator taking ``seed=`` or a generator's name (default: the reference
    scenario, :func:`trinav.scenarios.seed`); `config` an :class:`EnvConfig`. Also made by
    ``gymnasium.make("trinav/Nav-v0", scenario=..., config=...)`` once :mod:`trinav.gym` is
    imported (or ``gymnasium.make("trinav.gym:trinav/Nav-v0", ...)``).

    The simulation is readable: :attr:`scenario`, :attr:`state` ``(x, y, theta, v,
    omega)``, :attr:`time` (s), :attr:`plant`, :attr:`controller`.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        scenario: ScenarioSource | None = None,
        config: EnvConfig | None = None,
        *,
        render_mode: str | None = None,
    ):
        self.config = config if config is not None else EnvConfig()
        if not isinstance(self.config, EnvConfig):
            raise InvalidInputError(f"config must be a trinav.gym.EnvConfig, got {short(config)}")
        if render_mode is not None:
            raise InvalidInputError(f"NavEnv renders nothing, got render_mode={render_mode!r}")
        self.render_mode = None
        self.driver = Driver(self.config, generators.seed() if scenario is None else scenario)
        self.observation_space, self.action_space = spaces_for(self.config, self.driver.robot)

    @property
    def robot(self) -> Robot:
        """The robot of every episode."""
        return self.driver.robot

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode."""
        return self.driver.scenario

    @property
    def state(self) -> NDArray[np.float64]:
        """The robot's true state ``(x, y, theta, v, omega)`` (a copy)."""
        return self.driver.state.copy()

    @property
    def time(self) -> float:
        """Time (s) since the episode's start."""
        return self.driver.time

    @property
    def plant(self) -> DifferentialDrive:
        return self.driver.plant

    @property
    def controller(self) -> VelocityController:
        return self.driver.controller

    def _observe(self) -> NDArray[np.float32]:
        d = self.driver
        world, pose, t, movers = d.scan_request()
        return d.observe(d.lidar.scan(world, pose, t, movers))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        forced = (options or {}).get("scenario")
        self.driver.rng = self.np_random
        self.driver.reset(forced)
        return self._observe(), self.driver.info()

    def step(
        self, action: ArrayLike
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        reward, terminated, truncated = self.driver.advance(action)
        return self._observe(), float(reward), terminated, truncated, self.driver.info()
