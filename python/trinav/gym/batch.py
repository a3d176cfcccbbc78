"""The physics of the environments: every sub-environment's step in one Rust call.

:class:`Batch` holds ``n`` episodes (one :class:`~trinav.gym.episode.Driver` each: scenario,
generator, lidar noise seed) and their simulation in the Rust core
(``trinav_core::sim``, through ``trinav._core.EnvBatch``): per environment step, the action
held as the setpoint of the PID velocity loops for ``control_rate / planning_rate`` control
steps of the wheel-motor plant, each checked for collisions against the truth's exact
geometry and the movers and for the goal, then the lidar scan at the new pose; all
environments in one call with the GIL released. :class:`~trinav.gym.NavEnv` is a batch of
one, :class:`~trinav.gym.VecNavEnv` a batch of ``num_envs``, so sub-environment ``i``
equals a :class:`~trinav.gym.NavEnv` with its seed bit for bit.

The loops and the plant are those of :class:`~trinav.control.pid.VelocityController` and
:class:`~trinav.sim.plant.DifferentialDrive` (the navigator's, the reference the core is
tested against): their parameters come from the :class:`~trinav.Robot`, the
``NavConfig``'s PID tuning (:meth:`~trinav.NavConfig.pid_config`) and its
:class:`~trinav.PlantConfig`. The plant's slip and noise are drawn from a seeded generator
of each episode in the core (seeded from the episode's generator at reset), not from NumPy.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from ..control.pid import PID, VelocityController
from ..errors import InvalidInputError
from ..robot import Robot
from ..sim.plant import Collision
from ..sim.scenario import Scenario
from .episode import Driver

__all__ = ["Batch", "MAX_ENVS", "core_values"]

#: Most sub-environments one batch holds (the core's limit).
MAX_ENVS: int = _core.MAX_ENVS


def _pid_values(pid: PID) -> dict[str, Any]:
    c = pid.config
    lo, hi = c.output_limits
    return {
        "kp": c.kp,
        "ki": c.ki,
        "kd": c.kd,
        "kff": c.kff,
        "dt": c.dt,
        "lo": lo,
        "hi": hi,
        "setpoint_alpha": c.setpoint_alpha,
        "derivative_tau": c.derivative_tau,
        "anti_windup": c.anti_windup,
        "kaw": c.back_calculation_gain,
    }


def core_values(
    controller: VelocityController, robot: Robot, plant: Any
) -> tuple[dict[str, Any], dict[str, Any], bool, dict[str, Any]]:
    """``(linear, angular, turn_priority, plant)``: the mappings the core's simulation is
    built from, read off a :class:`VelocityController` (its loops' resolved tuning), the
    `robot` and a :class:`~trinav.PlantConfig`."""
    values = {
        "wheel_radius": robot.wheel_radius,
        "wheel_base": robot.wheel_base,
        "max_wheel_speed": robot.max_wheel_speed,
        "motor_tau": robot.motor_tau,
        "radius": robot.radius,
        "substep": plant.substep,
        "velocity_noise_std": plant.velocity_noise_std,
        "slip_fraction": plant.slip_fraction,
    }
    return (
        _pid_values(controller.linear),
        _pid_values(controller.angular),
        bool(controller.config.turn_priority),
        values,
    )


class Batch:
    """``len(drivers)`` episodes simulated together (see the module docs); the drivers
    share one configuration and robot."""

    def __init__(self, drivers: list[Driver]):
        if not drivers:
            raise InvalidInputError("a batch needs at least one environment")
        if len(drivers) > MAX_ENVS:
            raise InvalidInputError(f"num_envs must be in 1..{MAX_ENVS}, got {len(drivers)}")
        self.drivers = drivers
        d = drivers[0]
        cfg, rb = d.config, d.robot
        nav = cfg.nav
        controller = VelocityController(nav.pid_config(), robot=rb)
        linear, angular, priority, plant = core_values(controller, rb, nav.plant)
        lid = cfg.lidar
        env = {
            "per_step": d.per_step,
            "max_steps": d.max_steps,
            "goal_tolerance": nav.goal_tolerance,
            "v_min": rb.v_min,
            "v_max": rb.v_max,
            "omega_max": rb.omega_max,
            "goal_range": cfg.goal_range,
            "top_speed": rb.top_speed,
            "top_turn_rate": rb.top_turn_rate,
        }
        self.core = _core.EnvBatch(
            len(drivers),
            linear,
            angular,
            priority,
            plant,
            env,
            (lid.beams, lid.range_max, lid.fov),
            rb.footprint,
        )
        self.n = len(drivers)
        self.beams, self.range_max = lid.beams, lid.range_max
        self._noisy_lidar = lid.noise_std != 0.0 or lid.dropout != 0.0
        self.states = np.zeros((self.n, 5))
        self._obs = np.zeros((self.n, lid.beams + 4), dtype=np.float32)
        self._idle = np.zeros(self.n, dtype=bool)
        self._zeros = np.zeros((self.n, 2))

    def reset(self, i: int, scenario: Scenario | None = None) -> None:
        """Start a new episode in environment `i` (`scenario`, else drawn by its driver);
        its first observation comes with the next :meth:`step`."""
        d = self.drivers[i]
        seed = d.reset(scenario)
        sc = d.scenario
        x, y, theta = sc.start
        gx, gy = sc.goal
        self.core.reset(i, (float(x), float(y), float(theta)), (float(gx), float(gy)), seed)

    def step(
        self, actions: NDArray[np.float64] | None, active: NDArray[np.bool_] | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
        """Advance the environments whose `active` entry is true (all by default) by one
        environment step with their rows of `actions` ``(n, 2)`` (None: scan only), scan
        every one; ``(rewards, terminated, truncated)``, zero and False where inactive."""
        n = self.n
        if actions is None:
            actions, active = self._zeros, self._idle
        elif active is None:
            active = np.ones(n, dtype=bool)
        movers = None
        if any(d.scenario.movers for d in self.drivers):
            movers = [d.mover_slots() for d in self.drivers]
        worlds = [d.scenario.truth._inner for d in self.drivers]
        states, dist, before, _ran, steps, collided, reached, ranges, tails = self.core.step(
            np.ascontiguousarray(actions, dtype=np.float64),
            np.ascontiguousarray(active, dtype=bool),
            worlds,
            movers,
        )
        self.states = states
        cfg = self.drivers[0].config
        for i, d in enumerate(self.drivers):
            d.steps, d.distance = int(steps[i]), float(dist[i])
            d.collided, d.reached = bool(collided[i]), bool(reached[i])
            if self._noisy_lidar:  # each episode's own noise seed, as Lidar.scan draws it
                ranges[i] = d.lidar._corrupt(ranges[i], d.time)
        r = np.where(np.isnan(ranges), self.range_max, ranges)
        self._obs[:, : self.beams] = np.clip(r, 0.0, self.range_max)
        self._obs[:, self.beams :] = tails
        rewards = cfg.progress_reward * (before - dist) - cfg.step_penalty
        rewards = np.where(reached, rewards + cfg.goal_reward, rewards)
        rewards = np.where(collided, rewards - cfg.collision_penalty, rewards)
        terminated = collided | reached
        truncated = ~terminated & (steps >= self.drivers[0].max_steps)
        rewards[~active] = 0.0
        terminated &= active
        truncated &= active
        return rewards, terminated, truncated

    def observations(self) -> NDArray[np.float32]:
        """``(n, beams + 4)`` observations of the last :meth:`step` (a copy)."""
        return self._obs.copy()

    def collision(self, i: int) -> Collision | None:
        """The contact of environment `i`'s episode, or None."""
        c = self.core.contact(i)
        if c is None:
            return None
        state = np.array(c[1])
        state.setflags(write=False)
        return Collision(time=c[0], state=state, clearance=c[2])
