"""The Gymnasium environment: a robot of TriNav's driven by ``(v, omega)`` setpoints.

One environment step is one planning period of the navigator (``1 / planning_rate``, 0.1 s
by default): the action ``(v, omega)`` (m/s, rad/s) is the setpoint of the same PID velocity
loops (:class:`~trinav.control.pid.VelocityController`) the navigator uses, run at
``control_rate`` (50 Hz) on the same plant model (:class:`~trinav.sim.plant.DifferentialDrive`)
in the scenario's truth; then the lidar scans the truth and the movers. The whole step runs
in one Rust call (:class:`~trinav.gym.batch.Batch`, the core's implementation of those
loops and that plant, tested against them).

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
same seed gives the same scenarios, the same plant noise (drawn in the core from a
generator seeded per episode from it) and the same trajectory, bit for bit.
``reset(options={"scenario": s})`` drives `s` once.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import short
from ..errors import InvalidInputError
from ..lab import scenarios as generators
from ..robot import Robot
from ..sim.plant import Collision
from ..sim.scenario import Scenario
from .batch import Batch
from .episode import Driver, EnvConfig, ScenarioSource, spaces_for

__all__ = ["EnvConfig", "NavEnv", "ScenarioSource", "Driver", "spaces_for"]


class NavEnv(gymnasium.Env[NDArray[Any], NDArray[Any]]):
    """A Gymnasium environment of a TriNav robot (see :mod:`trinav.gym.env` for the spaces,
    the reward and the termination).

    ``NavEnv(scenario, config)``: `scenario` a :class:`~trinav.Scenario`, a sequence of
    them, a generator taking ``seed=`` or a generator's name (default: the reference
    scenario, :func:`trinav.scenarios.seed`); `config` an :class:`EnvConfig`. Also made by
    ``gymnasium.make("trinav/Nav-v0", scenario=..., config=...)`` once :mod:`trinav.gym` is
    imported (or ``gymnasium.make("trinav.gym:trinav/Nav-v0", ...)``).

    The simulation (one :class:`~trinav.gym.batch.Batch`, the same Rust step as
    :class:`~trinav.gym.VecNavEnv`'s) is readable: :attr:`scenario`, :attr:`state` ``(x,
    y, theta, v, omega)``, :attr:`time` (s), :attr:`collision`, :attr:`setpoint`.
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
        self._batch = Batch([self.driver])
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
        return self._batch.states[0].copy()

    @property
    def time(self) -> float:
        """Time (s) since the episode's start."""
        return self.driver.time

    @property
    def collision(self) -> Collision | None:
        """Where and when the robot hit the truth in this episode (a mover: None, see
        ``info["collided"]``), or None."""
        return self._batch.collision(0)

    @property
    def setpoint(self) -> tuple[float, float]:
        """The PID loops' filtered setpoints ``(v, omega)`` (m/s, rad/s) of the last control
        step: the action as clipped to the robot's limits and smoothed."""
        linear, angular = self._batch.core.pid(0)
        return linear[0], angular[0]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        forced = (options or {}).get("scenario")
        self.driver.rng = self.np_random
        self._batch.reset(0, forced)
        self._batch.step(None)
        return self._batch.observations()[0], self.driver.info()

    def step(
        self, action: ArrayLike
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        self.driver.scenario  # noqa: B018 (raises before the first reset)
        a = _action(action)
        rewards, terminated, truncated = self._batch.step(a[None, :])
        obs = self._batch.observations()[0]
        return obs, float(rewards[0]), bool(terminated[0]), bool(truncated[0]), self.driver.info()


def _action(action: ArrayLike) -> NDArray[np.float64]:
    """`action` as 2 finite float64 numbers, or an InvalidInputError."""
    try:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != (2,) or not np.isfinite(a).all():
        raise InvalidInputError(f"action must be 2 finite numbers (v, omega), got {short(action)}")
    return a
