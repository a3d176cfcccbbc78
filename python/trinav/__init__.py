"""TriNav: navigation for differential-drive robots.

A* global path -> DWA local command -> MPC refinement -> PID motor signals -> robot, with the
hot loops (grid A*, rollouts) in a Rust core and pure-Python reference twins of each.
"""

from __future__ import annotations

from ._core import __version__
from .control.cbf import CBFConfig, CBFFilter, CBFResult
from .control.dwa import CRITICS, DWACandidates, DWAConfig, DWAPlanner, DWAResult, ExtraCritic
from .control.mpc import MPCConfig, MPCController, MPCResult, MPCSolver
from .control.pid import (
    PID,
    LoopGains,
    PIDConfig,
    PIDState,
    VelocityController,
    VelocityControllerConfig,
)
from .errors import (
    InvalidInputError,
    NoPathError,
    OccupiedCellError,
    OutOfGridError,
    RunFileError,
    ScenarioError,
    TrinavError,
)
from .estimation import EKF, EKFConfig, EstimatorEvent, ScanMatcher, ScanMatcherConfig, SensorConfig
from .kinematics import UnicycleModel, wrap_angle
from .lab import scenarios
from .lab.compare import compare
from .planning import movingai
from .planning.astar import Path, astar
from .planning.grid import CostGrid, OccupancyGrid
from .planning.maps import GridMap, load_map, save_map
from .planning.simplify import segment_is_free, simplify_path
from .planning.world import Mover, MovingCircle, WaypointMover, World, box_polygon
from .robot import Robot
from .sensing.costmap import Costmap, CostmapConfig
from .sensing.lidar import Lidar, scan_points
from .sensing.tracking import Track, Tracker, TrackerConfig
from .sim.architecture import (
    ARCHITECTURES,
    Architecture,
    Estimator,
    LocalPlanner,
    MoverSource,
    Outcome,
    Refinement,
    Safety,
)
from .sim.navigator import Episode, NavConfig, Navigator
from .sim.plant import Collision, DifferentialDrive, PlantConfig
from .sim.plants import MujocoPlant, MujocoPlantConfig, Plant, PlantKind
from .sim.result import NavResult
from .sim.runfile import load as load_result
from .sim.scenario import Scenario


def __getattr__(name: str):
    # The figures pull in matplotlib: load them on first use of ``tn.plot``.
    if name == "plot":
        import importlib

        return importlib.import_module(".lab.plot", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "EKF",
    "EKFConfig",
    "Estimator",
    "EstimatorEvent",
    "ScanMatcher",
    "ScanMatcherConfig",
    "SensorConfig",
    "Lidar",
    "scan_points",
    "Track",
    "Tracker",
    "TrackerConfig",
    "__version__",
    "Robot",
    "Architecture",
    "LocalPlanner",
    "Refinement",
    "Outcome",
    "MoverSource",
    "Safety",
    "CBFConfig",
    "CBFFilter",
    "CBFResult",
    "Episode",
    "World",
    "MovingCircle",
    "Mover",
    "WaypointMover",
    "Costmap",
    "CostmapConfig",
    "box_polygon",
    "OccupancyGrid",
    "CostGrid",
    "GridMap",
    "load_map",
    "save_map",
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
    "load_result",
    "RunFileError",
    "ARCHITECTURES",
    "compare",
    "MPCConfig",
    "MPCController",
    "MPCResult",
    "MPCSolver",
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
    "Plant",
    "PlantKind",
    "MujocoPlant",
    "MujocoPlantConfig",
]
