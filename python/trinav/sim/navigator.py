"""The navigation loop: A* -> DWA -> MPC -> PID -> robot, and how it went.

Rates: the planning layers (A* once and on replanning, then DWA and MPC) run at
``planning_rate`` (10 Hz); the PID loops and the simulated robot at ``control_rate`` (50 Hz),
the robot integrating finer still. Architectures:

- ``"astar"``: the global path followed by pure pursuit; no local obstacle reaction.
- ``"dwa"``: DWA straight to the goal; no global path, no MPC.
- ``"dwa_mpc"``: DWA to the goal, refined by the MPC.
- ``"full"``: DWA following the global path, refined by the MPC (the default).
- ``"astar_dwa"``: DWA following the global path, without the MPC: ``"full"`` minus one
  layer, to measure what the MPC adds.

The run ends when the robot is within ``goal_tolerance`` of the goal and stopped
(success), when it collides (checked by the plant against exact geometry), at ``timeout``,
or when it makes no progress for ``progress_timeout`` twice in a row (a recovery is tried
in between: replanning from the current pose and a DWA reset).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import choice
from ..control.dwa import DWAConfig, DWAPlanner, DWAResult
from ..control.mpc import MPCConfig, MPCController
from ..control.pid import VelocityController
from ..control.tracker import PursuitConfig, pure_pursuit
from ..errors import InvalidInputError, NoPathError
from ..planning.astar import astar
from ..planning.grid import OccupancyGrid
from ..planning.simplify import simplify_path
from . import metrics
from .plant import DifferentialDrive, PlantConfig
from .scenario import Scenario

ARCHITECTURES = ("astar", "dwa", "dwa_mpc", "full", "astar_dwa")


@dataclass(frozen=True)
class NavConfig:
    """Navigation parameters (m, s, rad, Hz). Defaults drive a 0.3 m robot at <= 0.8 m/s."""

    architecture: str = "full"
    robot_radius: float = 0.3
    inflation_margin: float = 0.05
    """Extra inflation (m) of the A* grid beyond the robot radius."""
    resolution: float = 0.25
    planning_rate: float = 10.0
    control_rate: float = 50.0
    goal_tolerance: float = 0.2
    stop_speed: float = 0.05
    """Speed (m/s) under which the robot counts as stopped."""
    timeout: float = 120.0
    progress_timeout: float = 8.0
    """Seconds without getting `progress_distance` closer to the goal before recovering."""
    progress_distance: float = 0.3
    replan_distance: float = 1.0
    """Replan when the robot strays this far (m) from the global path."""
    seed: int = 0
    """Seed of the robot's noise (if its config has any)."""
    dwa: DWAConfig | None = None
    """DWA parameters; None derives them from the defaults and `robot_radius`."""
    mpc: MPCConfig | None = None
    plant: PlantConfig = field(default_factory=PlantConfig)
    pursuit: PursuitConfig = field(default_factory=PursuitConfig)

    def __post_init__(self) -> None:
        choice("architecture", self.architecture, ARCHITECTURES)
        for name in ("planning_rate", "control_rate", "goal_tolerance", "timeout", "resolution"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InvalidInputError(f"{name} must be a finite number > 0, got {value!r}")
        ratio = self.control_rate / self.planning_rate
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise InvalidInputError(
                "control_rate must be a whole multiple of planning_rate, got "
                f"{self.control_rate} and {self.planning_rate}"
            )

    def dwa_config(self) -> DWAConfig:
        base = self.dwa or DWAConfig()
        return replace(base, robot_radius=self.robot_radius, period=1.0 / self.planning_rate)

    def mpc_config(self) -> MPCConfig:
        """MPC parameters; None derives them from the DWA's (limits, rates, radius)."""
        return self.mpc or MPCConfig.from_dwa(self.dwa_config())


@dataclass(eq=False)
class NavResult:
    """Logs of one run. Per control step: `times`, `states`, `setpoints` (the command the
    planners sent), `filtered_setpoints` (after the PID's setpoint smoothing), `motor_signals`;
    per planning cycle: `plan_times`, `dwa_commands`, `mpc_commands` (empty where unused)."""

    success: bool
    collided: bool
    reason: str
    times: NDArray[np.float64]
    states: NDArray[np.float64]
    setpoints: NDArray[np.float64]
    filtered_setpoints: NDArray[np.float64]
    motor_signals: NDArray[np.float64]
    plan_times: NDArray[np.float64]
    dwa_commands: NDArray[np.float64]
    mpc_commands: NDArray[np.float64]
    global_path: NDArray[np.float64]
    simplified_path: NDArray[np.float64]
    dwa_trajectories: list[NDArray[np.float64]]
    mpc_trajectories: list[NDArray[np.float64]]
    layer_times: dict[str, NDArray[np.float64]]
    replans: int
    recoveries: int
    mpc_fallbacks: int
    astar_length: float
    final_path_heading: float | None
    metrics: dict[str, Any] = field(default_factory=dict)
    fan: list[tuple[float, NDArray[np.float64]]] = field(default_factory=list)
    """A few planning cycles' DWA candidate rollouts ``(time, (n, steps + 1, 5))``."""


class Navigator:
    """Runs a :class:`Scenario` under a :class:`NavConfig`."""

    def __init__(self, config: NavConfig | None = None):
        self.config = config or NavConfig()
        if not isinstance(self.config, NavConfig):
            raise InvalidInputError(f"config must be a NavConfig, got {type(config).__name__}")

    def run(self, scenario: Scenario, *, fan_every: float = 5.0) -> NavResult:
        """Drive `scenario` from start to goal; `fan_every` (s) spaces the logged DWA fans."""
        if not isinstance(scenario, Scenario):
            raise InvalidInputError(f"scenario must be a trinav.Scenario, got {type(scenario)}")
        return _Episode(self.config, scenario, fan_every).run()


class _Episode:
    """One run: the layers, their logs and the loop."""

    def __init__(self, cfg: NavConfig, scenario: Scenario, fan_every: float):
        self.cfg, self.scenario, self.fan_every = cfg, scenario, fan_every
        arch = cfg.architecture
        self.uses_path = arch in ("astar", "full", "astar_dwa")
        self.plant = DifferentialDrive(cfg.plant, seed=cfg.seed)
        self.state = self.plant.reset(np.array([*scenario.start, 0.0, 0.0]))
        self.dt = 1.0 / cfg.control_rate
        self.controller = VelocityController(plant=self.plant, dt=self.dt)
        self.dwa = DWAPlanner(cfg.dwa_config()) if arch != "astar" else None
        self.mpc = MPCController(cfg.mpc_config()) if arch in ("dwa_mpc", "full") else None
        self.grid = OccupancyGrid.from_world(
            scenario.world, cfg.resolution, cfg.robot_radius + cfg.inflation_margin
        )
        self.timings: dict[str, list[float]] = {
            k: [] for k in ("astar", "dwa", "mpc", "pid", "plant")
        }
        self.raw_path = np.zeros((0, 2))
        self.path = np.zeros((0, 2))
        self.replans = self.recoveries = 0
        self.plan_times: list[float] = []
        self.dwa_cmds: list[tuple[float, float]] = []
        self.mpc_cmds: list[tuple[float, float]] = []
        self.dwa_trajs: list[NDArray[np.float64]] = []
        self.mpc_trajs: list[NDArray[np.float64]] = []
        self.fan: list[tuple[float, NDArray[np.float64]]] = []
        self.filtered: list[tuple[float, float]] = []

    def plan_global(self, start: tuple[float, float]) -> tuple[NDArray, NDArray]:
        """A* from `start` (snapped to a free cell), simplified; the drivable polyline runs
        from `start` itself to the goal itself, not between cell centres."""
        t0 = time.perf_counter()
        raw = astar(self.grid, start, self.scenario.goal, snap=True)
        short = simplify_path(raw, self.grid)
        self.timings["astar"].append(time.perf_counter() - t0)
        return raw.points, np.vstack([start, short.points[1:-1], self.scenario.goal])

    def replan(self) -> bool:
        """Plans again from the current pose; False (keeping the old path) if that fails."""
        try:
            self.raw_path, self.path = self.plan_global(
                (float(self.state[0]), float(self.state[1]))
            )
        except NoPathError:
            return False  # the progress checker decides what happens next
        self.replans += 1
        return True

    def run(self) -> NavResult:
        cfg, goal = self.cfg, self.scenario.goal
        # Every architecture plans once: the A* length is the yardstick of the path length
        # ratio; only those with a global path drive along it.
        try:
            raw, pts = self.plan_global(self.scenario.start_xy)
        except NoPathError as exc:
            return self.result(False, f"no global path: {exc}", [0.0], [self.state], [], [], 0.0)
        astar_length = float(np.hypot(*np.diff(pts, axis=0).T).sum())
        if self.uses_path:
            self.raw_path, self.path = raw, pts
        per_plan = round(cfg.control_rate / cfg.planning_rate)
        times, states, setpoints, motors = [0.0], [self.state.copy()], [], []
        filtered: list[tuple[float, float]] = []
        setpoint = (0.0, 0.0)
        best_dist, last_progress, recovering = math.inf, 0.0, False
        reason, success, step, t = "timeout", False, 0, 0.0
        while t < cfg.timeout:
            state = self.state
            if step % per_plan == 0:
                dist = math.hypot(state[0] - goal[0], state[1] - goal[1])
                if dist < cfg.goal_tolerance:
                    setpoint = (0.0, 0.0)
                    if abs(state[3]) < cfg.stop_speed and abs(state[4]) < 5 * cfg.stop_speed:
                        reason, success = "goal reached", True
                        break
                else:
                    # Progress is measured along the global path where there is one: leaving
                    # a trap means moving away from the goal for a while.
                    togo = _project(state, self.path)[1] if self.uses_path else dist
                    if togo < best_dist - cfg.progress_distance:
                        best_dist, last_progress, recovering = togo, t, False
                    elif t - last_progress > cfg.progress_timeout:
                        if recovering:
                            reason = f"no progress for {2 * cfg.progress_timeout:.0f} s"
                            break
                        recovering, last_progress = True, t
                        self.recoveries += 1
                        if self.dwa is not None:
                            self.dwa.reset()
                        if self.uses_path and self.replan():
                            best_dist = math.inf  # remaining lengths change with the path
                    if self.uses_path and _project(state, self.path)[0] > cfg.replan_distance:
                        if self.replan():
                            best_dist, last_progress = math.inf, t
                    setpoint = self.plan_local(t)
            t0 = time.perf_counter()
            u = self.controller.step(setpoint, (state[3], state[4]))
            t1 = time.perf_counter()
            self.state = self.plant.step(u, self.dt, self.scenario.world)
            self.timings["pid"].append(t1 - t0)
            self.timings["plant"].append(time.perf_counter() - t1)
            step += 1
            t = step * self.dt
            times.append(t)
            states.append(self.state.copy())
            setpoints.append(setpoint)
            filtered.append(
                (
                    self.controller.linear.filtered_setpoint,
                    self.controller.angular.filtered_setpoint,
                )
            )
            motors.append(tuple(u))
            if self.plant.collided:
                reason = "collision"
                break
        self.filtered = filtered
        return self.result(success, reason, times, states, setpoints, motors, astar_length)

    def plan_local(self, t: float) -> tuple[float, float]:
        """One planning cycle of the local layers; returns the velocity setpoint."""
        state, goal = self.state, self.scenario.goal
        self.plan_times.append(t)
        if self.dwa is None:
            cmd = pure_pursuit(state, self.path, self.cfg.pursuit)
            self.dwa_cmds.append(cmd)
            return cmd
        want_fan = not self.fan or t - self.fan[-1][0] >= self.fan_every
        t0 = time.perf_counter()
        path = self.path if self.uses_path else None
        out: DWAResult = self.dwa.plan(
            state, goal, self.scenario.world, path, return_candidates=want_fan
        )
        self.timings["dwa"].append(time.perf_counter() - t0)
        self.dwa_cmds.append((out.v, out.omega))
        self.dwa_trajs.append(out.trajectory)
        if want_fan and out.candidates is not None:
            self.fan.append((t, out.candidates.trajectories[out.candidates.feasible]))
        if out.stuck and self.uses_path and self.replan():
            # The DWA keeps failing along this path: take a fresh one from here.
            self.dwa.reset()
        if self.mpc is None:
            return out.v, out.omega
        if out.recovery:
            # Recovery commands go straight to the robot: there is nothing to refine.
            self.mpc_cmds.append((out.v, out.omega))
            return out.v, out.omega
        t0 = time.perf_counter()
        ref = self.mpc.solve(state, out.trajectory, out.v, out.omega, self.scenario.world)
        self.timings["mpc"].append(time.perf_counter() - t0)
        self.mpc_cmds.append((ref.v, ref.omega))
        self.mpc_trajs.append(ref.predicted)
        return ref.v, ref.omega

    def result(self, success, reason, times, states, setpoints, motors, astar_length) -> NavResult:
        ref = (
            self.path
            if len(self.path) >= 2
            else np.array([self.scenario.start_xy, self.scenario.goal])
        )
        seg = ref[-1] - ref[-2]
        final_heading = math.atan2(seg[1], seg[0]) if np.hypot(*seg) > 0 else None
        result = NavResult(
            success=success,
            collided=bool(self.plant.collided),
            reason=reason,
            times=np.asarray(times, dtype=np.float64),
            states=np.asarray(states, dtype=np.float64).reshape(-1, 5),
            setpoints=np.asarray(setpoints, dtype=np.float64).reshape(-1, 2),
            filtered_setpoints=np.asarray(self.filtered, dtype=np.float64).reshape(-1, 2),
            motor_signals=np.asarray(motors, dtype=np.float64).reshape(-1, 2),
            plan_times=np.asarray(self.plan_times, dtype=np.float64),
            dwa_commands=np.asarray(self.dwa_cmds, dtype=np.float64).reshape(-1, 2),
            mpc_commands=np.asarray(self.mpc_cmds, dtype=np.float64).reshape(-1, 2),
            global_path=self.raw_path,
            simplified_path=self.path,
            dwa_trajectories=self.dwa_trajs,
            mpc_trajectories=self.mpc_trajs,
            layer_times={k: np.asarray(v) for k, v in self.timings.items()},
            replans=self.replans,
            recoveries=self.recoveries,
            mpc_fallbacks=self.mpc.fallbacks if self.mpc is not None else 0,
            astar_length=astar_length,
            final_path_heading=final_heading,
            fan=self.fan,
        )
        result.metrics = metrics.compute(result, self.scenario, self.cfg.robot_radius)
        return result


def _project(state: NDArray[np.float64], path: NDArray[np.float64]) -> tuple[float, float]:
    """``(distance, remaining)`` (m): from the robot to the polyline `path`, and the length
    of `path` from the point nearest to the robot to its end (for a single point, the
    distance to it both times; for no point, zeros)."""
    if len(path) < 2:
        gap = float(np.hypot(*(state[:2] - path[-1]))) if len(path) else 0.0
        return gap, gap
    a, b = path[:-1], path[1:]
    d = b - a
    seg = np.hypot(d[:, 0], d[:, 1])
    t = np.clip(((state[:2] - a) * d).sum(axis=1) / np.maximum(seg**2, 1e-18), 0.0, 1.0)
    q = a + t[:, None] * d
    gaps = np.hypot(*(state[:2] - q).T)
    k = int(np.argmin(gaps))
    return float(gaps[k]), float((1.0 - t[k]) * seg[k] + seg[k + 1 :].sum())
