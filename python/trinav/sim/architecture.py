"""Which layers a run uses: the architecture record, and how a run ended.

An :class:`Architecture` names its layers as typed fields (a global path or not, the local
planner, a refinement or not) so that the navigator, the comparison and the figures read
them instead of decoding a name. :data:`ARCHITECTURES` holds the named ones;
``NavConfig(architecture="full")`` takes a name or a record.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum
from types import MappingProxyType
from typing import Any

from .._validate import short
from ..errors import InvalidInputError

__all__ = [
    "LocalPlanner",
    "Refinement",
    "MoverSource",
    "Estimator",
    "Safety",
    "Architecture",
    "ARCHITECTURES",
    "Outcome",
]


class LocalPlanner(str, Enum):
    """The layer that turns the path (or the goal) into velocity commands."""

    PURSUIT = "pursuit"
    """Pure pursuit along the global path: no reaction to obstacles."""
    DWA = "dwa"
    """The Dynamic Window Approach."""
    MPPI = "mppi"
    """Model Predictive Path Integral control (:class:`~trinav.control.mppi.MPPIPlanner`)."""


class Refinement(str, Enum):
    """What refines the local planner's command before the PID loops."""

    NONE = "none"
    MPC = "mpc"
    """The SLSQP model-predictive refinement of the DWA command."""


class MoverSource(str, Enum):
    """How the local planners learn of moving obstacles (with a sensor)."""

    TRACK = "track"
    """Tracked from the scan (:class:`~trinav.Tracker`), each confirmed moving track a
    disk predicted at its estimated constant velocity."""
    STATIC = "static"
    """Tracked the same way but not predicted: each moving track a disk at rest where it
    is now (the "no prediction" ablation)."""
    ORACLE = "oracle"
    """The true movers, where they are and how fast they go now (the ablation that hands
    the planners the truth)."""


class Estimator(str, Enum):
    """What the stack drives on instead of the true state (``NavConfig(estimator=None)``:
    the truth)."""

    ODOMETRY = "odometry"
    """Dead reckoning: the EKF's prediction and wheel odometry alone (no gyro, no lidar)."""
    EKF = "ekf"
    """The EKF fusing wheel odometry, the gyro and scan-to-map matching of the lidar."""


class Safety(str, Enum):
    """The safety filter between the planning layers and the PID loops
    (``NavConfig(safety=None)``: none)."""

    NONE = "none"
    """No filter: the planned command goes to the PID loops."""
    CBF = "cbf"
    """The control barrier function filter (:class:`~trinav.control.cbf.CBFFilter`) at
    every control step."""


@dataclass(frozen=True)
class Architecture:
    """The layers of a run. ``global_path``: plan an A* path and follow it (otherwise the
    local planner steers to the goal itself); ``local``: the local planner; ``refine``: the
    refinement of its commands."""

    name: str
    global_path: bool
    local: LocalPlanner
    refine: Refinement = Refinement.NONE

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidInputError(
                f"architecture name must be a non-empty string, got {short(self.name)}"
            )
        object.__setattr__(self, "global_path", bool(self.global_path))
        object.__setattr__(self, "local", LocalPlanner(self.local))
        object.__setattr__(self, "refine", Refinement(self.refine))
        if self.local is LocalPlanner.PURSUIT and self.refine is not Refinement.NONE:
            raise InvalidInputError("pure pursuit has no refinement: refine must be NONE")
        if self.local is LocalPlanner.MPPI and self.refine is not Refinement.NONE:
            raise InvalidInputError("MPPI has no refinement: refine must be NONE")
        if self.local is LocalPlanner.PURSUIT and not self.global_path:
            raise InvalidInputError("pure pursuit needs the global path: global_path must be True")

    @property
    def uses_dwa(self) -> bool:
        """True when the DWA plans the commands."""
        return self.local is LocalPlanner.DWA

    @property
    def uses_mppi(self) -> bool:
        """True when MPPI plans the commands."""
        return self.local is LocalPlanner.MPPI

    @property
    def uses_mpc(self) -> bool:
        """True when the MPC refines them."""
        return self.refine is Refinement.MPC

    def __str__(self) -> str:
        return self.name

    def __eq__(self, other: object) -> bool:
        # An architecture equals its name, so that ``config.architecture == "full"`` reads
        # as it should.
        if isinstance(other, str):
            return self.name == other
        if not isinstance(other, Architecture):
            return NotImplemented
        return (self.name, self.global_path, self.local, self.refine) == (
            other.name,
            other.global_path,
            other.local,
            other.refine,
        )

    def __hash__(self) -> int:
        return hash(self.name)

    @classmethod
    def parse(cls, value: Any) -> Architecture:
        """The architecture named `value` (one of :data:`ARCHITECTURES`), or `value` itself."""
        if isinstance(value, Architecture):
            return value
        if isinstance(value, str) and value in ARCHITECTURES:
            return ARCHITECTURES[value]
        raise InvalidInputError(
            f"architecture must be one of {tuple(ARCHITECTURES)} or an Architecture, "
            f"got {short(value)}"
        )


_NAMED = (
    Architecture("astar", True, LocalPlanner.PURSUIT),
    Architecture("dwa", False, LocalPlanner.DWA),
    Architecture("dwa_mpc", False, LocalPlanner.DWA, Refinement.MPC),
    Architecture("full", True, LocalPlanner.DWA, Refinement.MPC),
    Architecture("astar_dwa", True, LocalPlanner.DWA),
    Architecture("astar_mppi", True, LocalPlanner.MPPI),
)

#: The named architectures: ``astar`` (A* followed by pure pursuit, no obstacle reaction),
#: ``dwa`` (DWA to the goal), ``dwa_mpc`` (DWA refined by the MPC), ``full`` (DWA along the A*
#: path, refined by the MPC: the default) and ``astar_dwa`` (``full`` without the MPC, to
#: measure what the MPC adds) and ``astar_mppi`` (MPPI along the A* path, in place of DWA and
#: MPC).
ARCHITECTURES: Mapping[str, Architecture] = MappingProxyType({a.name: a for a in _NAMED})


class Outcome(str, Enum):
    """How a run ended."""

    GOAL = "goal"
    """Within the goal tolerance and stopped."""
    COLLISION = "collision"
    """The plant hit an obstacle (judged against the truth)."""
    TIMEOUT = "timeout"
    """The run's time limit passed."""
    NO_PROGRESS = "no progress"
    """No progress along the path for twice the progress timeout (one recovery between)."""
    LOST = "lost"
    """Stopped where the estimate said the goal was, but the true pose is outside the goal
    tolerance (judged on the truth)."""
    NO_PATH = "no path"
    """The global planner found no path from the start."""
    ERROR = "error"
    """The run raised (only in sweeps, which record it instead of stopping)."""

    def __str__(self) -> str:
        return self.value
