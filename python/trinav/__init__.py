"""TriNav: navigation for differential-drive robots.

A* global path -> DWA local command -> MPC refinement -> PID motor signals -> robot, with the
hot loops (grid A*, rollouts) in a Rust core and pure-Python reference twins of each.
"""

from __future__ import annotations

from . import movingai, scenarios
from ._core import __version__
from .astar import Path, astar
from .compare import compare
from .dwa import CRITICS, DWACandidates, DWAConfig, DWAPlanner, DWAResult, ExtraCritic
from .errors import (
    InvalidInputError,
    NoPathError,
    OccupiedCellError,
    OutOfGridError,
    ScenarioError,
    TrinavError,
)
from .grid import OccupancyGrid
from .kinematics import UnicycleModel, wrap_angle
from .mpc import MPCConfig, MPCController, MPCResult
from .navigator import ARCHITECTURES, NavConfig, Navigator, NavResult
from .pid import PID, LoopGains, PIDConfig, PIDState, VelocityController, VelocityControllerConfig
from .plant import Collision, DifferentialDrive, PlantConfig
from .scenarios import Scenario
from .simplify import segment_is_free, simplify_path
from .world import World


def __getattr__(name: str):
    # The figures pull in matplotlib: load them on first use of ``tn.plot``.
    if name == "plot":
        import importlib

        return importlib.import_module(".plot", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "__version__",
    "World",
    "OccupancyGrid",
    "Path",
    "astar",
    "simplify_path",
    "segment_is_free",
    "UnicycleModel",
    "DWAConfig",
    "DWAPlanner",
    "DWAResult",
    "DWACandidates",
    "CRITICS",
    "ExtraCritic",
    "wrap_angle",
    "Navigator",
    "NavConfig",
    "NavResult",
    "ARCHITECTURES",
    "compare",
    "MPCConfig",
    "MPCController",
    "MPCResult",
    "Scenario",
    "scenarios",
    "movingai",
    "TrinavError",
    "InvalidInputError",
    "OutOfGridError",
    "OccupiedCellError",
    "NoPathError",
    "ScenarioError",
    "PID",
    "PIDConfig",
    "PIDState",
    "LoopGains",
    "VelocityController",
    "VelocityControllerConfig",
    "DifferentialDrive",
    "PlantConfig",
    "Collision",
]
