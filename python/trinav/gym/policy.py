"""Classical architectures as policies of :class:`~trinav.gym.NavEnv`: baselines for
learned ones, driving the same robot through the same PID loops and plant."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import gymnasium
import numpy as np
from numpy.typing import NDArray

from .._validate import short
from ..errors import InvalidInputError, NoPathError
from ..sim.architecture import Architecture
from ..sim.navigator import Episode, Navigator
from ..sim.scenario import Scenario
from .env import NavEnv

__all__ = ["ArchitecturePolicy"]


class ArchitecturePolicy:
    """The planning layers of a navigator architecture (``"astar"``, ``"dwa"``,
    ``"dwa_mpc"``, ``"full"``, ``"astar_dwa"`` or an
    :class:`~trinav.sim.architecture.Architecture`) choosing the environment's actions.

    ``policy(env)`` returns the ``(v, omega)`` setpoint (float32) for the environment's
    current state: at an episode's start the layers are set up for its scenario (with the
    environment's robot, lidar, rates and goal tolerance; the A* path planned after a first
    scan), then each call is one planning cycle of the navigator: scan, replan when the
    costmap blocks the path (or periodically, with ``replan_period``), the local planner's
    command, refined by the MPC where the architecture has one; ``(0, 0)`` within the goal
    tolerance. The navigator's progress watchdog and recoveries are not part of it. No path
    to the goal: the policy commands ``(0, 0)`` and :attr:`failure` says why.
    """

    def __init__(self, architecture: str | Architecture = "astar_dwa"):
        self.architecture = Architecture.parse(architecture)
        self.episode: Episode | None = None
        """The layers of the current episode (a :class:`~trinav.sim.navigator.Episode`)."""
        self.failure: str | None = None
        self._scenario: Scenario | None = None

    def _start(self, env: NavEnv) -> None:
        nav = replace(env.config.nav, architecture=self.architecture, robot=env.robot)
        ep = Navigator(nav).episode(env.scenario)
        ep.state = env.state
        self.episode, self._scenario, self.failure = ep, env.scenario, None
        if ep.lidar is not None:
            ep.sense(0.0)
        try:
            raw, pts = ep.plan_global(env.scenario.start_xy)
        except NoPathError as exc:
            self.failure = f"no global path: {exc}"
            return
        if ep.uses_path:
            ep.raw_path, ep.path = raw, pts
            ep.paths.append((0.0, pts))

    def __call__(self, env: gymnasium.Env[Any, Any]) -> NDArray[np.float32]:
        inner = env.unwrapped
        if not isinstance(inner, NavEnv):
            raise InvalidInputError(f"env must be a trinav.gym.NavEnv, got {short(inner)}")
        t = inner.time
        if self.episode is None or t == 0.0 or inner.scenario is not self._scenario:
            self._start(inner)
        ep = self.episode
        assert ep is not None
        if self.failure is not None:
            return np.zeros(2, dtype=np.float32)
        ep.state = inner.state
        cfg = ep.cfg
        if t > 0.0:
            if ep.lidar is not None:
                changed = ep.sense(t)
                if ep.uses_path and changed and ep.path_blocked():
                    ep.replan(t, "blocked")
            if ep.uses_path and cfg.replan_period and t - ep.last_plan >= cfg.replan_period:
                ep.replan(t, "periodic")
        gx, gy = inner.scenario.goal
        if math.hypot(ep.state[0] - gx, ep.state[1] - gy) < cfg.goal_tolerance:
            return np.zeros(2, dtype=np.float32)
        v, w = ep.plan_local(t)
        return np.array([v, w], dtype=np.float32)
