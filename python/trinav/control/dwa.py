"""DWA local planner: sample the dynamic window, roll out, score with weighted critics.

The critics, each a number per candidate rollout (the score adds them with these signs):

=========  ====  ===================================================================
critic     sign  value
=========  ====  ===================================================================
goal       \\+    minus the distance (m) from the rollout's end to the local goal
speed      \\+    the candidate's linear velocity command (m/s)
heading    \\+    cosine of the angle between the end heading and the end-to-goal ray
obstacle   \\-    ``1 - min(c, obstacle_range) / obstacle_range`` for the smallest
                 clearance ``c`` (m) of the robot over the rollout
path       \\-    absolute angle (rad) between the end heading and the global path's
                 direction at the lookahead point (0 without a path)
=========  ====  ===================================================================

A rollout that comes within ``arrival_radius`` of the goal ends there: the robot stops at
the goal, so what the constant command would do afterwards is neither checked nor scored
(without it, a rollout that holds its speed past a goal near a wall could not brake in time,
and the planner would veer off instead of arriving).

Candidates that come closer than ``safety_margin`` to an obstacle within the horizon (on
the rollout polyline, not only at its samples: both ends of every chord need the margin plus
half the chord's length of clearance), or end with less free space than
their braking distance ``v**2 / (2 * accel_v)``, are infeasible. When none is feasible the
planner commands a recovery (away from the nearest obstacle: reversing from one in front,
driving on from one behind, while turning the front away from it) and says so; after
``max_recovery_cycles`` consecutive recoveries the result is flagged ``stuck``.

**The robot's outline.** A robot without a footprint is the disk of its radius: the
clearance of a state is the world's clearance of its centre minus the radius. With a
:attr:`~trinav.robot.Robot.footprint` the clearance of a state is the footprint's signed
distance at the state's pose (:meth:`~trinav.planning.world.World.footprint_distance`),
and everything above uses it: the collision rule, the braking rule, the obstacle critic and
the reported clearances. Turning sweeps a footprint, so its chord rule and braking distance
count the turn: every point of the robot lies within ``rho`` (the footprint's circumscribed
radius, ``robot.radius``) of the centre and moves at most ``|v| dt + rho |omega| dt`` along a
chord, so both ends of every chord need ``safety_margin + (|v| + rho |omega|) dt / 2`` of
clearance, and the braking distance is ``v**2 / (2 accel_v) + rho omega**2 / (2
accel_omega)``. A footprint's recovery follows the slope of its clearance (reversing unless
driving forward gains clearance, turning the way that gains it). ``trinav-core/src/dwa.rs``
states the argument.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import InitVar, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._validate import STATE, float_array, point
from .._validate import backend as check_backend
from .._validate import disks as check_disks
from ..errors import InvalidInputError
from ..kinematics import UnicycleModel
from ..planning.world import World
from ..robot import Robot, RobotView
from ._tuning import check_tuning, core_values, weight_vector

#: The built-in critics, in the column order of :attr:`DWACandidates.critics`.
CRITICS: tuple[str, ...] = tuple(_core.DwaPlanner.critic_names())
#: The core's defaults (written once, in ``trinav-core``'s ``DwaConfig``).
_DEFAULTS: Mapping[str, Any] = _core.DwaPlanner.defaults()
#: Default critic weights (all >= 0; the sign is the critic's, see the module docs).
DEFAULT_WEIGHTS: Mapping[str, float] = dict(zip(CRITICS, _DEFAULTS["weights"]))
_COUNTS = ("n_v", "n_omega", "max_recovery_cycles")


@dataclass(frozen=True)
class DWAConfig(RobotView):
    """DWA tuning (m, s, rad). The robot's size and limits come from its
    :class:`~trinav.robot.Robot` (``robot``, or the planner's); ``DWAConfig(robot_radius=r)``
    is short for ``DWAConfig(robot=Robot(radius=r))``."""

    safety_margin: float = _DEFAULTS["safety_margin"]
    """Clearance (m) every feasible rollout keeps from obstacles, beyond the robot."""
    period: float = _DEFAULTS["period"]
    """Planning period (s): the window holds the commands reachable within it."""
    dt: float = _DEFAULTS["dt"]
    """Rollout time step (s)."""
    predict_time: float = _DEFAULTS["predict_time"]
    """Rollout horizon (s); at most ``MAX_STEPS`` steps of `dt`."""
    n_v: int = int(_DEFAULTS["n_v"])
    """Linear velocity samples across the window."""
    n_omega: int = int(_DEFAULTS["n_omega"])
    """Angular velocity samples across the window."""
    obstacle_range: float = _DEFAULTS["obstacle_range"]
    """Clearance (m) below which the obstacle critic grows."""
    arrival_radius: float = _DEFAULTS["arrival_radius"]
    """A rollout that comes this close (m) to the goal ends there (the robot will stop at
    the goal): it is scored, and checked for collision and braking, up to that point only.
    0 turns it off; the navigator sets its goal tolerance."""
    lookahead: float = _DEFAULTS["lookahead"]
    """Lookahead (m) along the global path at standstill, ..."""
    lookahead_gain: float = _DEFAULTS["lookahead_gain"]
    """... plus this many metres per m/s of speed."""
    recovery_v: float = _DEFAULTS["recovery_v"]
    """Linear velocity (m/s, <= 0) of the recovery command."""
    recovery_omega: float = _DEFAULTS["recovery_omega"]
    """Angular speed (rad/s) of the recovery command."""
    max_recovery_cycles: int = 30
    """Consecutive recovery cycles after which results are flagged ``stuck``."""
    weights: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_WEIGHTS))
    """Critic weights by name (missing ones keep their defaults)."""
    robot: Robot | None = None
    """The robot; None: the planner's (the default :class:`~trinav.robot.Robot`)."""
    robot_radius: InitVar[float | None] = None
    """Short for ``robot=Robot(radius=...)`` (or that radius on `robot`)."""

    def __post_init__(self, robot_radius: float | None) -> None:
        if robot_radius is not None:
            base = self.robot if self.robot is not None else Robot()
            object.__setattr__(self, "robot", base.with_values(radius=robot_radius))
        check_tuning(self, CRITICS, DEFAULT_WEIGHTS, _COUNTS, least=1, most=100_000)

    def weight_vector(self) -> tuple[float, ...]:
        """Weights in the order of :data:`CRITICS`."""
        return weight_vector(self.weights, CRITICS)

    def core_values(self, robot: Robot) -> dict[str, Any]:
        """The mapping ``trinav._core.DwaPlanner`` is built from: the tuning, `robot`'s size
        and limits, the model's lags, the weights and the footprint (None, or its vertices as
        one flat list ``[x0, y0, x1, y1, ...]``, m, robot frame)."""
        values = core_values(self, _core.DwaPlanner.field_names(), robot)
        values["weights"] = self.weight_vector()
        values["footprint"] = None if robot.footprint is None else robot.footprint.ravel().tolist()
        return values


# The short form reads back too; set after the class is built, as the init-only field
# of the same name is taken by then.
setattr(  # noqa: B010 (assigned, it would read as a second field to type checkers)
    DWAConfig,
    "robot_radius",
    property(lambda self: (self.robot or Robot()).radius, doc="The robot's radius (m)."),
)


@dataclass(frozen=True, eq=False)
class DWACandidates:
    """Every candidate of one planning step (n rows), for plots and tuning."""

    commands: NDArray[np.float64]
    """``(n, 2)`` commands ``(v, omega)``."""
    feasible: NDArray[np.bool_]
    min_clearance: NDArray[np.float64]
    """Smallest clearance (m) of the robot (its disk, or its footprint) over each rollout,
    capped at the largest clearance any decision looks at (``max(obstacle_range,
    safety_margin + v dt / 2, v**2 / (2 accel_v))`` for the fastest v; with a footprint the
    turn's terms of the module docs are added, for the fastest omega)."""
    critics: NDArray[np.float64]
    """``(n, len(CRITICS))`` raw critic values."""
    scores: NDArray[np.float64]
    """Weighted scores, ``-inf`` where infeasible (extra critics included)."""
    trajectories: NDArray[np.float64]
    """``(n, steps + 1, 5)`` rollouts of every candidate over the whole horizon (the planner
    stops a rollout at its first collision; these go on)."""
    names: tuple[str, ...] = CRITICS
    """Names of the columns of `critics`: the built-ins, then any extra critics."""


@dataclass(frozen=True)
class ExtraCritic:
    """A user critic: ``weight * fn(candidates)`` is added to each feasible score.

    `fn` receives the :class:`DWACandidates` of the step (built-in critics, trajectories) and
    returns one number per candidate, higher meaning better; `weight` >= 0.
    """

    name: str
    weight: float
    fn: Callable[[DWACandidates], ArrayLike]


@dataclass(frozen=True, eq=False)
class DWAResult:
    """The outcome of :meth:`DWAPlanner.plan`."""

    v: float
    omega: float
    trajectory: NDArray[np.float64]
    """``(steps + 1, 5)`` rollout of the chosen command."""
    score: float
    """Score of the chosen candidate (``-inf`` in recovery)."""
    n_candidates: int
    n_feasible: int
    recovery: bool
    """True when nothing was feasible and the recovery command was chosen."""
    recovery_cycles: int
    """Consecutive recovery cycles up to this one."""
    stuck: bool
    """True once ``recovery_cycles`` exceeds ``max_recovery_cycles``."""
    local_goal: tuple[float, float]
    candidates: DWACandidates | None = None


class DWAPlanner:
    """Dynamic Window Approach planner; ``backend="python"`` runs the reference twin.

    The planner keeps one piece of state, the count of consecutive recovery cycles, so that
    repeated failure is reported (``stuck``) instead of spinning silently; :meth:`reset`
    clears it.
    """

    def __init__(
        self,
        config: DWAConfig | None = None,
        backend: str = "rust",
        extra_critics: Sequence[ExtraCritic] = (),
        *,
        robot: Robot | None = None,
    ):
        self.config = config if config is not None else DWAConfig()
        if not isinstance(self.config, DWAConfig):
            raise InvalidInputError(f"config must be a DWAConfig, got {type(config).__name__}")
        if robot is not None and not isinstance(robot, Robot):
            raise InvalidInputError(f"robot must be a trinav.Robot, got {type(robot).__name__}")
        self.robot = robot or self.config.robot or Robot()
        self.backend = check_backend(backend)
        values = self.config.core_values(self.robot)
        # Both backends validate the same way (the core's checks, messages and all).
        self._core = _core.DwaPlanner(values)
        self._reference = None
        if self.backend == "python":
            from ..reference.dwa import ReferenceDWA  # the twin, only when asked for

            self._reference = ReferenceDWA(values)
        self._model = UnicycleModel(self.robot.tau_v, self.robot.tau_omega)
        self.extra_critics = tuple(extra_critics)
        for c in self.extra_critics:
            if not isinstance(c, ExtraCritic):
                raise InvalidInputError(f"extra critics must be ExtraCritic, got {c!r}")
            if c.name in CRITICS or not (math.isfinite(c.weight) and c.weight >= 0):
                raise InvalidInputError(
                    f"extra critic {c.name!r} needs a new name and a weight >= 0, got {c.weight}"
                )
        self._recovery_cycles = 0

    def reset(self) -> None:
        """Forget past recovery cycles."""
        self._recovery_cycles = 0

    def core_values(self) -> dict[str, Any]:
        """The configuration as the Rust core holds it (for checks and logs)."""
        return dict(self._core.values())

    @property
    def steps(self) -> int:
        """Rollout steps per candidate."""
        return int(self._core.steps())

    def plan(
        self,
        state: ArrayLike,
        goal: Any,
        world: World,
        path: ArrayLike | None = None,
        *,
        disks: ArrayLike | None = None,
        return_candidates: bool = False,
    ) -> DWAResult:
        """One planning step from `state` ``(x, y, theta, v, omega)`` toward `goal` (m).

        `path` is the global path ``(m, 2)`` to follow (its lookahead point becomes the local
        goal); without it the DWA steers to `goal` itself.

        `disks` are circles avoided besides `world`: ``(m, 3)`` rows ``(x, y, r)`` at rest
        (sensed obstacles the world lacks) or ``(m, 5)`` rows ``(x, y, r, vx, vy)`` (m, m/s)
        moving at constant velocity from the plan's time (tracked movers). The rollout
        state ``k`` steps ahead is checked against each disk where it is at ``k * dt``, a
        disk of speed ``s`` counting ``s * dt / 2`` larger so that the chord rule holds
        relative to it (``trinav-core/src/dwa.rs``).
        """
        s = float_array("state", state, (5,), STATE)
        g = point("goal", goal)
        if not isinstance(world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {type(world).__name__}")
        p = None if path is None else float_array("path", path, (None, 2))
        if p is not None and len(p) == 0:
            raise InvalidInputError("path must hold at least one point")
        d = check_disks(disks)
        if self._reference is None:
            out = self._core.plan(s, g, world._inner, p, d if len(d) else None)
        else:
            from ..reference.dwa import Shapes  # the twin, only when asked for

            shapes = Shapes(
                world.circles.tolist(),
                [q.tolist() for q in world.polygons],
                world.boxes.tolist(),
                world.walls.tolist(),
                world.bounds,
            )
            path_list = None if p is None else p.tolist()
            out = self._reference.plan(s.tolist(), g, shapes, path_list, d.tolist())
        best = out["best"]
        scores = np.asarray(out["scores"], dtype=np.float64)
        command = np.asarray(out["command"], dtype=np.float64)
        trajectory = np.asarray(out["trajectory"], dtype=np.float64).reshape(-1, 5)
        cands = None
        if return_candidates or self.extra_critics:
            cands = self._candidates(s, out, scores)
            if self.extra_critics:
                cands, best = self._rescore(cands)
                scores = cands.scores
                if best is not None:
                    command = cands.commands[best]
                    trajectory = cands.trajectories[best]
        recovery = best is None
        self._recovery_cycles = self._recovery_cycles + 1 if recovery else 0
        lg = out["local_goal"]
        return DWAResult(
            v=float(command[0]),
            omega=float(command[1]),
            trajectory=trajectory,
            score=float(scores[best]) if best is not None else -math.inf,
            n_candidates=len(scores),
            n_feasible=int(np.count_nonzero(np.asarray(out["feasible"]))),
            recovery=recovery,
            recovery_cycles=self._recovery_cycles,
            stuck=self._recovery_cycles > self.config.max_recovery_cycles,
            local_goal=(float(lg[0]), float(lg[1])),
            candidates=cands if return_candidates else None,
        )

    def _candidates(self, state, out, scores) -> DWACandidates:
        commands = np.asarray(out["commands"], dtype=np.float64).reshape(-1, 2)
        steps = len(out["trajectory"]) - 1
        seqs = np.repeat(commands[:, None, :], steps, axis=1)
        trajectories = self._model.rollout_batch(state, seqs, self.config.dt, backend=self.backend)
        return DWACandidates(
            commands=commands,
            feasible=np.asarray(out["feasible"], dtype=bool),
            min_clearance=np.asarray(out["min_clearance"], dtype=np.float64),
            critics=np.asarray(out["critics"], dtype=np.float64).reshape(-1, len(CRITICS)),
            scores=scores,
            trajectories=trajectories,
        )

    def _rescore(self, cands: DWACandidates) -> tuple[DWACandidates, int | None]:
        """Adds the extra critics to the feasible scores and picks the best again (first
        index on ties, as the core does)."""
        columns, scores = [cands.critics], cands.scores.copy()
        for c in self.extra_critics:
            values = np.asarray(c.fn(cands), dtype=np.float64).reshape(-1)
            if values.shape != scores.shape or not np.isfinite(values[cands.feasible]).all():
                raise InvalidInputError(
                    f"extra critic {c.name!r} must return {len(scores)} finite values"
                )
            columns.append(values[:, None])
            scores[cands.feasible] += c.weight * values[cands.feasible]
        best = int(np.argmax(scores)) if cands.feasible.any() else None
        rescored = DWACandidates(
            commands=cands.commands,
            feasible=cands.feasible,
            min_clearance=cands.min_clearance,
            critics=np.hstack(columns),
            scores=scores,
            trajectories=cands.trajectories,
            names=CRITICS + tuple(c.name for c in self.extra_critics),
        )
        return rescored, best
