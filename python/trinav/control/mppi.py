"""MPPI local planner: sampled control sequences, weighted critics, softmax update.

Model Predictive Path Integral control as in Nav2's ``nav2_mppi_controller``: each cycle
samples ``samples`` sequences of ``steps`` commands ``(v, omega)`` around the previous optimum
(shifted by one step: the warm start), clips each to the robot's velocity and acceleration
limits, rolls them out with the one kinematic model, scores them with weighted critics, and
takes the softmax-weighted mean (temperature ``lambda``), smoothed by a moving average. The hot
loop is the Rust core's (``trinav-core/src/mppi.rs``, which states every rule exactly).

The critics, costs (lower is better), each a number per sample:

==========  ========================================================================
critic      value
==========  ========================================================================
goal        mean distance (m) of the predicted positions to the local goal
path        mean distance (m) of the predicted positions to the global path
alignment   mean absolute angle (rad) between predicted heading and the nearest
            path segment's direction (0 without a path)
obstacle    mean of ``1 - min(c, obstacle_range) / obstacle_range`` over the predicted
            clearances ``c`` (m)
collision   1 when the rollout breaks the DWA's chord rule (clearance below
            ``safety_margin``, between samples too), else 0: a large constant cost
effort      mean of ``(dv / (accel_v dt))**2 + (domega / (accel_omega dt))**2``
forward     mean reverse speed ``max(0, -v)`` (m/s) of the commands
==========  ========================================================================

When the smoothed mean's rollout collides, the cheapest collision-free sample is taken
instead (``fallback``); when every sample collides the cheapest one is, and the result has
``collision_free`` False (``recovery`` True, as the DWA's would be).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._validate import STATE, float_array, integer, point
from .._validate import backend as check_backend
from .._validate import disks as check_disks
from ..errors import InvalidInputError
from ..planning.world import World
from ..robot import Robot, RobotView
from ._tuning import check_tuning, core_values, weight_vector

#: The critics, in the column order of :attr:`MPPIResult.critics`.
CRITICS: tuple[str, ...] = tuple(_core.MppiPlanner.critic_names())
#: The core's defaults (written once, in ``trinav-core``'s ``MppiConfig``).
_DEFAULTS: Mapping[str, Any] = _core.MppiPlanner.defaults()
#: Default critic weights (all >= 0).
DEFAULT_WEIGHTS: Mapping[str, float] = dict(zip(CRITICS, _DEFAULTS["weights"]))
_COUNTS = ("samples", "steps", "smoothing", "seed", "threads")


@dataclass(frozen=True)
class MPPIConfig(RobotView):
    """MPPI tuning (m, s, rad). The robot's size and limits come from its
    :class:`~trinav.robot.Robot` (``robot``, or the planner's). A robot with a footprint is
    planned as its circumscribed disk (``robot.radius``)."""

    samples: int = int(_DEFAULTS["samples"])
    """Sampled sequences per cycle."""
    steps: int = int(_DEFAULTS["steps"])
    """Commands per sequence."""
    dt: float = _DEFAULTS["dt"]
    """Time step (s) of the sequences."""
    noise_v: float = _DEFAULTS["noise_v"]
    """Standard deviation (m/s) of the linear velocity noise."""
    noise_omega: float = _DEFAULTS["noise_omega"]
    """Standard deviation (rad/s) of the angular velocity noise."""
    temperature: float = _DEFAULTS["temperature"]
    """Softmax temperature ``lambda`` (cost units)."""
    smoothing: int = int(_DEFAULTS["smoothing"])
    """Steps (odd) of the centred moving average over the result; 1: none."""
    safety_margin: float = _DEFAULTS["safety_margin"]
    """Clearance (m) a collision-free rollout keeps, beyond the robot's radius."""
    obstacle_range: float = _DEFAULTS["obstacle_range"]
    """Clearance (m) below which the obstacle critic grows."""
    lookahead: float = _DEFAULTS["lookahead"]
    """Lookahead (m) of the local goal along the path at standstill, ..."""
    lookahead_gain: float = _DEFAULTS["lookahead_gain"]
    """... plus this many metres per m/s of speed."""
    weights: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_WEIGHTS))
    """Critic weights by name (missing ones keep their defaults)."""
    seed: int = 0
    """Seed of the noise: cycle ``n`` draws from ``SeedSequence((seed, n))``."""
    threads: int = 1
    """Threads a cycle runs on (1: the calling thread alone; 0: one per core, for a robot
    that has the machine to itself; sweeps already run one episode per core). The plans
    are the same with any number: each sample's noise has a stream of its own."""
    robot: Robot | None = None
    """The robot; None: the planner's (the default :class:`~trinav.robot.Robot`)."""

    def __post_init__(self) -> None:
        check_tuning(self, CRITICS, DEFAULT_WEIGHTS, _COUNTS, least=0)

    def weight_vector(self) -> tuple[float, ...]:
        """Weights in the order of :data:`CRITICS`."""
        return weight_vector(self.weights, CRITICS)

    def core_values(self, robot: Robot) -> dict[str, Any]:
        """The mapping ``trinav._core.MppiPlanner`` is built from."""
        values = core_values(self, _core.MppiPlanner.field_names(), robot)
        values.update(weights=self.weight_vector(), threads=self.threads)
        return values


def _words(n: int) -> list[int]:
    """`n` >= 0 as NumPy's ``SeedSequence`` reads an integer: 32-bit words, low first."""
    words = [n & 0xFFFFFFFF]
    n >>= 32
    while n:
        words.append(n & 0xFFFFFFFF)
        n >>= 32
    return words


@dataclass(frozen=True, eq=False)
class MPPIResult:
    """The outcome of :meth:`MPPIPlanner.plan`."""

    v: float
    omega: float
    trajectory: NDArray[np.float64]
    """``(steps + 1, 5)`` rollout of the chosen sequence (the optimal rollout)."""
    sequence: NDArray[np.float64]
    """``(steps, 2)`` the chosen command sequence."""
    costs: NDArray[np.float64]
    """``(samples,)`` cost of every sampled sequence."""
    critics: NDArray[np.float64]
    """``(samples, len(CRITICS))`` raw critic values of every sample."""
    weights: NDArray[np.float64]
    """``(samples,)`` softmax weights (summing to 1)."""
    min_clearance: float
    """Smallest clearance (m) of the robot over the chosen rollout (capped at the critics'
    range)."""
    collision_free: bool
    fallback: bool
    """True when the smoothed mean collided and the cheapest collision-free sample was taken."""
    local_goal: tuple[float, float]
    n_candidates: int
    """Sampled sequences (``samples``)."""

    @property
    def recovery(self) -> bool:
        """True when every sample collided (the DWA's recovery flag, for the navigator)."""
        return not self.collision_free


class MPPIPlanner:
    """MPPI planner; ``backend="python"`` runs the NumPy twin on the core's noise.

    The planner keeps the previous optimal sequence (the warm start) and a cycle count (for
    the noise's seed); :meth:`reset` clears both.
    """

    def __init__(
        self, config: MPPIConfig | None = None, backend: str = "rust", *, robot: Robot | None = None
    ):
        self.config = config if config is not None else MPPIConfig()
        if not isinstance(self.config, MPPIConfig):
            raise InvalidInputError(f"config must be an MPPIConfig, got {type(config).__name__}")
        if robot is not None and not isinstance(robot, Robot):
            raise InvalidInputError(f"robot must be a trinav.Robot, got {type(robot).__name__}")
        self.robot = robot or self.config.robot or Robot()
        self.backend = check_backend(backend)
        self._values = self.config.core_values(self.robot)
        self._core = _core.MppiPlanner(self._values)
        self._seed_words = _words(self.config.seed)
        self._nominal: NDArray[np.float64] | None = None
        self._cycle = 0

    def reset(self) -> None:
        """Forget the warm start and restart the noise's cycle count."""
        self._nominal, self._cycle = None, 0

    def core_values(self) -> dict[str, Any]:
        """The configuration as the Rust core holds it."""
        return dict(self._core.values())

    def cycle_seed(self, cycle: int) -> int:
        """The noise seed of cycle `cycle`: ``SeedSequence((seed, cycle)).generate_state(1,
        np.uint64)[0]``, hashed in the core (NumPy's own call costs a control loop ~30 us)."""
        n = integer("cycle", cycle)
        if n < 0:
            raise InvalidInputError(f"cycle must be an integer >= 0, got {n}")
        return self._seed(n)

    def _seed(self, cycle: int) -> int:
        """:meth:`cycle_seed` of a checked `cycle`."""
        return _core.seed_sequence_u64(self._seed_words + _words(cycle))

    def noise(self, cycle: int) -> NDArray[np.float64]:
        """The ``(samples, steps, 2)`` noise of cycle `cycle` (sample 0 zeros)."""
        return np.asarray(self._core.noise(self.cycle_seed(cycle)))

    def plan(
        self,
        state: ArrayLike,
        goal: Any,
        world: World,
        path: ArrayLike | None = None,
        *,
        disks: ArrayLike | None = None,
    ) -> MPPIResult:
        """One cycle from `state` ``(x, y, theta, v, omega)`` toward `goal` (m), following
        `path` ``(m, 2)`` when given (its lookahead point is the local goal), avoiding `world`
        and `disks` (``(m, 3)`` at rest or ``(m, 5)`` moving rows, as :meth:`DWAPlanner.plan`
        takes them)."""
        s = float_array("state", state, (5,), STATE)
        g = point("goal", goal)
        if not isinstance(world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {type(world).__name__}")
        p = None if path is None else float_array("path", path, (None, 2))
        if p is not None and len(p) == 0:
            raise InvalidInputError("path must hold at least one point")
        d = check_disks(disks)
        seed = self._seed(self._cycle)
        if self.backend == "rust":
            out = self._core.plan(
                s, g, world._inner, p, d if len(d) else None, self._nominal, None, seed
            )
        else:
            from ..reference.mppi import ReferenceMPPI, world_clearance  # the twin

            noise = np.asarray(self._core.noise(seed))
            twin = ReferenceMPPI(self._values, world_clearance(world))
            out = twin.plan(s, g, p, d, self._nominal, noise)
        self._cycle += 1
        self._nominal = np.asarray(out["shifted"], dtype=np.float64)
        command = np.asarray(out["command"], dtype=np.float64)
        lg = out["local_goal"]
        return MPPIResult(
            v=float(command[0]),
            omega=float(command[1]),
            trajectory=np.asarray(out["trajectory"], dtype=np.float64),
            sequence=np.asarray(out["sequence"], dtype=np.float64),
            costs=np.asarray(out["costs"], dtype=np.float64),
            critics=np.asarray(out["critics"], dtype=np.float64),
            weights=np.asarray(out["weights"], dtype=np.float64),
            min_clearance=float(out["min_clearance"]),
            collision_free=bool(out["collision_free"]),
            fallback=bool(out["fallback"]),
            local_goal=(float(lg[0]), float(lg[1])),
            n_candidates=len(out["costs"]),
        )
