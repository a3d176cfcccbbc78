"""One environment's episode bookkeeping: the settings (:class:`EnvConfig`), where the
scenarios come from (:data:`ScenarioSource`), the spaces, and :class:`Driver`, which draws
the scenarios and noise seeds of one environment. The physics is
:class:`~trinav.gym.batch.Batch`'s."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Union

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from .._validate import finite, non_negative, positive, short
from ..errors import InvalidInputError
from ..lab import scenarios as generators
from ..robot import Robot
from ..sensing.lidar import Lidar
from ..sim.navigator import NavConfig
from ..sim.plant import PlantConfig
from ..sim.scenario import Scenario, validate

__all__ = ["EnvConfig", "ScenarioSource", "Driver", "spaces_for"]

#: What an environment draws its scenarios from (see :mod:`trinav.gym.env`).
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
    """One environment's episodes: the scenario source and generator, the current
    scenario, the lidar with its episode's noise seed, and what the last step reported
    (:attr:`steps`, :attr:`distance`, :attr:`collided`, :attr:`reached`). The simulation
    itself runs in a :class:`~trinav.gym.batch.Batch`, which updates these."""

    def __init__(self, config: EnvConfig, scenario: Any, robot: Robot | None = None):
        self.config = config
        self.fixed, self._draw = _source(scenario)
        nav = config.nav
        self.robot = robot or nav.robot or (self.fixed.robot if self.fixed else None) or Robot()
        if not isinstance(nav.plant, PlantConfig):
            raise InvalidInputError("the environment runs on TriNav's plant (nav.plant)")
        self.dt = 1.0 / nav.control_rate
        self.per_step = round(nav.control_rate / nav.planning_rate)
        self.max_steps = round(nav.timeout * nav.control_rate)
        self.lidar = config.lidar
        self.rng = np.random.default_rng()
        self._scenario: Scenario | None = None
        self.steps = 0  # control steps of this episode
        self.distance = math.inf
        self.collided = self.reached = False
        self.plant_seed = 0
        """The seed of the current episode's plant noise."""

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

    def reset(self, scenario: Scenario | None = None) -> int:
        """Start an episode: `scenario`, else one drawn from the source with :attr:`rng`;
        the plant's and the lidar's noise seeds are drawn from it too. Returns the plant's
        noise seed."""
        sc = scenario if scenario is not None else self._draw(self.rng)
        if not isinstance(sc, Scenario):
            raise InvalidInputError(f"scenario must be a trinav.Scenario, got {short(sc)}")
        validate(sc, self.robot.radius)
        self._scenario = sc
        noise = self.rng.integers(2**32, size=2)
        self.lidar = replace(self.config.lidar, seed=int(noise[1]))
        self.steps = 0
        g = sc.goal
        self.distance = math.hypot(sc.start[0] - g[0], sc.start[1] - g[1])
        self.collided = self.reached = False
        self.plant_seed = int(noise[0])
        return self.plant_seed

    def mover_slots(self) -> NDArray[np.float64] | None:
        """The movers' circles ``(per_step + 1, m, 3)`` (m) at the current time and at the
        end of each control step of the next environment step; None without movers."""
        movers = self.scenario.movers
        if not movers:
            return None
        times = (self.steps + np.arange(self.per_step + 1)) * self.dt
        out = np.empty((self.per_step + 1, len(movers), 3))
        for j, m in enumerate(movers):
            out[:, j, :2] = m.positions(times)
            out[:, j, 2] = m.radius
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
