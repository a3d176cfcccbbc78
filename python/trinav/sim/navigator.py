"""The navigation loop: A* -> DWA -> MPC -> PID -> robot, and how it went.

Rates: the planning layers (A* once and on replanning, then DWA and MPC) run at
``planning_rate`` (10 Hz); the PID loops and the simulated robot at ``control_rate`` (50 Hz),
the robot integrating finer still. The layers a run uses are its
:class:`~trinav.sim.architecture.Architecture` (see :data:`ARCHITECTURES` for the named
ones: ``astar``, ``dwa``, ``dwa_mpc``, ``full``, ``astar_dwa``).

With ``safety="cbf"`` a control barrier function filter
(:class:`~trinav.control.cbf.CBFFilter`) changes the setpoint at every control step, before
the PID loops, where the command would bring the robot too close too fast
(``result.cbf_interventions``).

Every layer reads the one :class:`~trinav.robot.Robot`: ``NavConfig.robot`` when given,
else the scenario's robot, else the default robot.

The robot drives in the truth (:attr:`Scenario.truth` and the movers): the plant and the
metrics check it; the planners see the map (``scenario.world``) and what the sensor shows.
With an ``estimator`` they also see the robot's pose and velocities only as the estimator
has them (:mod:`trinav.estimation`): the lidar scans from the true pose, but what the
scan marks, the arrival check and every command are computed from the estimate.

The run ends when the robot is within ``goal_tolerance`` of the goal and stopped
(:attr:`Outcome.GOAL`), when it collides (checked by the plant against exact geometry), at
``timeout``, or when it makes no progress for ``progress_timeout`` twice in a row (a
recovery is tried in between: replanning from the current pose and a DWA reset).
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import InitVar, dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from .._validate import member, short
from ..control.cbf import CBFConfig, CBFFilter
from ..control.dwa import DWAConfig, DWAPlanner, DWAResult
from ..control.mpc import MPCConfig, MPCController
from ..control.mppi import MPPIConfig, MPPIPlanner, MPPIResult
from ..control.pid import VelocityController, VelocityControllerConfig
from ..control.tracker import PursuitConfig, pure_pursuit
from ..errors import InvalidInputError, NoPathError
from ..estimation.ekf import EKF, EKFConfig
from ..estimation.scan_match import ScanMatcher
from ..estimation.sensors import Gyro, SensorConfig
from ..kinematics import wrap_angle
from ..planning.astar import astar
from ..planning.grid import CostGrid, OccupancyGrid
from ..planning.simplify import simplify_path
from ..robot import Robot
from ..sensing.costmap import INSCRIBED, Costmap, CostmapConfig
from ..sensing.lidar import Lidar, scan_points
from ..sensing.tracking import Track, Tracker, TrackerConfig
from . import metrics
from .architecture import ARCHITECTURES, Architecture, Estimator, MoverSource, Outcome, Safety
from .plant import PlantConfig
from .plants import PlantSettings, plant_settings
from .result import NavResult
from .scenario import Scenario, validate

__all__ = ["NavConfig", "NavResult", "Navigator", "Episode", "ARCHITECTURES"]

#: Fields of NavConfig that must be finite and > 0, and those that must be finite and >= 0.
_POSITIVE = (
    "resolution",
    "planning_rate",
    "control_rate",
    "goal_tolerance",
    "stop_speed",
    "timeout",
    "progress_timeout",
    "progress_distance",
    "replan_distance",
)
_NON_NEGATIVE = ("inflation_margin", "cost_weight", "replan_period", "mover_margin")
#: Sub-configurations and their types.
_PARTS: dict[str, type] = {
    "dwa": DWAConfig,
    "mppi": MPPIConfig,
    "mpc": MPCConfig,
    "pid": VelocityControllerConfig,
    "pursuit": PursuitConfig,
    "costmap": CostmapConfig,
    "tracker": TrackerConfig,
    "sensors": SensorConfig,
    "ekf": EKFConfig,
    "cbf": CBFConfig,
}
#: Margin (m) beyond the local planners' reach (fastest speed times the DWA's horizon, plus
#: the robot's radius and the clearance that changes a decision) within which sensed cells
#: are handed to them as disks.
LOCAL_MARGIN = 0.5
#: Tracks slower than this (m/s) are left to the costmap as static obstacles.
MOVING_SPEED = 0.15
#: A beam whose end lies within this (m) of a known mover's rim hit the mover.
MOVER_HIT = 0.15
#: Longest run (s) and most control steps a configuration may ask for.
MAX_TIMEOUT = 86_400.0
MAX_STEPS = 10_000_000


@dataclass(frozen=True)
class NavConfig:
    """Navigation tuning (m, s, rad, Hz); the robot is :attr:`robot`.

    ``NavConfig(robot_radius=r)`` is short for a robot of radius `r` (on `robot` if given).
    A sub-configuration may name its robot too (``dwa=DWAConfig(robot=...)``); it must then
    be the same robot, which becomes the config's when `robot` is not given.
    """

    architecture: Architecture | str = "full"
    """A name of :data:`ARCHITECTURES` or an :class:`Architecture` (stored as the record)."""
    robot: Robot | None = None
    """The robot; None: the scenario's robot, else the default :class:`~trinav.robot.Robot`."""
    inflation_margin: float = 0.05
    """Extra inflation (m) of the A* grid beyond the robot's inscribed radius; with a
    sensor, the clearance (beyond the inscribed radius) the path's shortcuts keep.

    The grid is inflated by ``robot.inscribed_radius + inflation_margin`` (Nav2's convention:
    cells closer than the inscribed radius are certain collisions in any heading). For a disk
    that is its radius, and the path keeps the whole disk clear. For a footprint it is the
    radius of the largest disk about the centre inside it, so A* plans through gaps the
    footprint fits in some heading (narrower than its circumscribed diameter) and the local
    planner (the DWA), which checks the exact footprint, decides what it can drive; the
    ``astar`` architecture (pure pursuit, no local check) has no such guard."""
    resolution: float = 0.25
    """A* grid cell size (m) without a sensor, in a World of shapes; a scenario made from a
    grid map is planned on the map's own cells (its resolution and origin). With a sensor
    A* plans on the costmap (its own resolution, :attr:`costmap`)."""
    sensor: Lidar | None = field(default_factory=Lidar)
    """The robot's lidar, scanning the truth at `planning_rate`. Its returns mark and clear
    a layered costmap that the global planner plans on, that the global path is checked
    against (replanned when blocked) and whose obstacles the map lacks the DWA and MPC
    avoid. None: the map only (no scans; the planners see ``scenario.world`` alone, A*
    plans on the map inflated by `inflation_margin`)."""
    costmap: CostmapConfig = field(default_factory=CostmapConfig)
    """Costmap tuning (resolution, inflation radius, cost scaling); with a sensor. Its
    inscribed radius is the robot's (:attr:`Robot.inscribed_radius`)."""
    cost_weight: float = 2.0
    """Weight of the costmap's cost in A*'s step cost (with a sensor): a step costs its
    length times ``1 + cost_weight * c / 252``, ``c`` the mean cost of its two cells, so
    paths keep clearance where there is room and still take any gap the robot fits in."""
    replan_period: float = 0.0
    """Replan every this many seconds (s) as well as when the costmap blocks the path;
    0: only when blocked (or stuck, or strayed)."""
    movers: MoverSource | str = "track"
    """How the local planners learn of movers (with a sensor): a :class:`MoverSource` or
    its value. Beams that hit a known mover mark nothing in the costmap (the global
    planner keeps static obstacles only; a mover's earlier marks clear as beams pass
    through where it was)."""
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    """Tracker tuning (``movers="track"`` or ``"static"``)."""
    mover_margin: float = 0.1
    """Added to a known mover's radius (m) in the local planners' disks: the fitted
    radius of a partly seen circle and its predicted path are uncertain."""
    planning_rate: float = 10.0
    """Rate (Hz) of the planning layers (DWA, MPC, replanning checks)."""
    control_rate: float = 50.0
    """Rate (Hz) of the PID loops; a whole multiple of `planning_rate`."""
    goal_tolerance: float = 0.2
    """Distance (m) to the goal that counts as arrived (once stopped)."""
    stop_speed: float = 0.05
    """Speed (m/s) under which the robot counts as stopped."""
    timeout: float = 120.0
    """Simulated time (s) after which the run ends."""
    progress_timeout: float = 8.0
    """Seconds without getting `progress_distance` closer to the goal before recovering."""
    progress_distance: float = 0.3
    """Progress (m, along the path) that resets the progress timer."""
    replan_distance: float = 1.0
    """Replan when the robot strays this far (m) from the global path."""
    seed: int = 0
    """Seed of the robot's noise (if its plant config has any)."""
    dwa: DWAConfig = field(default_factory=DWAConfig)
    """DWA tuning; its period is set from `planning_rate`."""
    mpc: MPCConfig | None = None
    """MPC tuning; None: :meth:`MPCConfig.from_dwa` of `dwa`."""
    mppi: MPPIConfig = field(default_factory=MPPIConfig)
    """MPPI tuning (the ``astar_mppi`` architecture's local planner)."""
    pid: VelocityControllerConfig | None = None
    """Velocity loop tuning; None: the defaults at `control_rate`."""
    plant: PlantSettings | str = "trinav"
    """The plant and its settings: a :class:`~trinav.sim.plants.PlantKind` or its value
    (``"trinav"``, ``"mujoco"``: that plant with its default settings), a
    :class:`~trinav.sim.plant.PlantConfig` (TriNav's plant: noise, slip, substep) or a
    :class:`~trinav.sim.mujoco_plant.MujocoPlantConfig` (MuJoCo's); stored as the
    settings."""
    pursuit: PursuitConfig = field(default_factory=PursuitConfig)
    """Pure pursuit tuning (the ``astar`` architecture)."""
    estimator: Estimator | str | None = None
    """What the stack drives on: None, the true state; an :class:`Estimator` or its value
    (``"odometry"``: dead reckoning; ``"ekf"``: the EKF with scan matching, which needs the
    `sensor`). Success and collisions are judged on the truth either way."""
    sensors: SensorConfig = field(default_factory=SensorConfig)
    """Rates and noise of the encoders, the gyro and the scan matching (with an
    estimator)."""
    ekf: EKFConfig = field(default_factory=EKFConfig)
    """The filter's tuning (with an estimator)."""
    safety: Safety | str | None = None
    """The safety filter between the planning layers and the PID loops: a :class:`Safety`
    or its value (``"cbf"``: the control barrier function filter at every control step,
    on the map, the sensed disks and the known movers); None: none (stored as
    ``Safety.NONE``)."""
    cbf: CBFConfig = field(default_factory=CBFConfig)
    """CBF filter tuning (``safety="cbf"``); its step is set from `control_rate`."""
    robot_radius: InitVar[float | None] = None
    """Short for a robot of this radius (m)."""

    def __post_init__(self, robot_radius: float | None) -> None:
        object.__setattr__(self, "architecture", Architecture.parse(self.architecture))
        object.__setattr__(self, "plant", plant_settings(self.plant))
        object.__setattr__(self, "movers", member("movers", self.movers, MoverSource))
        safety = member("safety", self.safety or Safety.NONE, Safety, optional=True)
        object.__setattr__(self, "safety", safety)
        if self.estimator is not None:
            estimator = member("estimator", self.estimator, Estimator, optional=True)
            object.__setattr__(self, "estimator", estimator)
        for name in _POSITIVE + _NON_NEGATIVE:
            value = getattr(self, name)
            try:
                number = float(value) if isinstance(value, numbers.Real) else math.nan
            except OverflowError:  # an integer beyond float's range
                number = math.inf
            ok = (
                not isinstance(value, bool)
                and math.isfinite(number)
                and (number > 0 if name in _POSITIVE else number >= 0)
            )
            if not ok:
                bound = "> 0" if name in _POSITIVE else ">= 0"
                raise InvalidInputError(
                    f"{name} must be a finite number {bound}, got {short(value)}"
                )
            object.__setattr__(self, name, float(value))
        if self.timeout > MAX_TIMEOUT:
            raise InvalidInputError(f"timeout must be <= {MAX_TIMEOUT} s, got {self.timeout}")
        if self.timeout * self.control_rate > MAX_STEPS:
            raise InvalidInputError(
                f"timeout * control_rate must be <= {MAX_STEPS} control steps, got "
                f"{self.timeout} s at {self.control_rate} Hz"
            )
        ratio = self.control_rate / self.planning_rate
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise InvalidInputError(
                "control_rate must be a whole multiple of planning_rate, got "
                f"{self.control_rate} and {self.planning_rate}"
            )
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, numbers.Integral)
            or self.seed < 0
        ):
            raise InvalidInputError(f"seed must be an integer >= 0, got {short(self.seed)}")
        if self.sensor is not None and not isinstance(self.sensor, Lidar):
            raise InvalidInputError(
                f"sensor must be a trinav.Lidar or None, got {short(self.sensor)}"
            )
        for name, kind in _PARTS.items():
            value = getattr(self, name)
            if value is None and name in ("mpc", "pid"):
                continue
            if not isinstance(value, kind):
                raise InvalidInputError(f"{name} must be a {kind.__name__}, got {short(value)}")
        if self.mpc is not None and self.layers.uses_mpc:
            # The MPC tracks the DWA's rollout of its command: that rollout must cover the
            # MPC's horizon, step for step.
            dwa, mpc = self.dwa, self.mpc
            if abs(mpc.dt - dwa.dt) > 1e-12 or mpc.horizon * mpc.dt > dwa.predict_time + 1e-9:
                raise InvalidInputError(
                    f"the MPC's horizon ({mpc.horizon} steps of {mpc.dt} s) must lie within "
                    f"the DWA's rollout ({dwa.predict_time} s in steps of {dwa.dt} s): set "
                    f"DWAConfig(predict_time={mpc.horizon * mpc.dt:g}) or more, and the same dt"
                )
        if self.estimator is Estimator.EKF and self.sensor is None:
            raise InvalidInputError(
                "estimator='ekf' matches the lidar against the map: it needs a sensor"
            )
        if self.estimator is not None:
            for name, rate, base in (
                ("odometry_rate", self.sensors.odometry_rate, "control_rate"),
                ("gyro_rate", self.sensors.gyro_rate, "control_rate"),
                ("scan_match_rate", self.sensors.scan_match_rate, "planning_rate"),
            ):
                ratio = getattr(self, base) / rate
                if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                    raise InvalidInputError(
                        f"sensors.{name} must divide {base} a whole number of times, got "
                        f"{rate} and {getattr(self, base)} Hz"
                    )
        if self.robot is not None and not isinstance(self.robot, Robot):
            raise InvalidInputError(f"robot must be a trinav.Robot, got {short(self.robot)}")
        robot = self.robot
        named = {
            getattr(self, n).robot
            for n in ("dwa", "mpc", "mppi", "pid", "cbf")
            if getattr(self, n) is not None
        }
        named.discard(None)
        if robot is None and len(named) == 1:
            robot = named.pop()
        elif robot is not None and named - {robot} or len(named) > 1:
            raise InvalidInputError(
                "the sub-configurations name a different robot than the config: set the robot "
                "once, as NavConfig(robot=...)"
            )
        if robot_radius is not None:
            robot = (robot or Robot()).with_values(radius=robot_radius)
        object.__setattr__(self, "robot", robot)

    def robot_for(self, scenario: Scenario | None = None) -> Robot:
        """The robot of a run: :attr:`robot`, else the scenario's, else the default."""
        if self.robot is not None:
            return self.robot
        if scenario is not None and scenario.robot is not None:
            return scenario.robot
        return Robot()

    @property
    def layers(self) -> Architecture:
        """The architecture record (the same as :attr:`architecture`)."""
        return self.architecture  # type: ignore[return-value]

    def dwa_config(self) -> DWAConfig:
        """The DWA tuning with the planning period of `planning_rate` and the arrival radius
        of `goal_tolerance` (the robot left to the planner)."""
        return replace(
            self.dwa,
            robot=None,
            period=1.0 / self.planning_rate,
            arrival_radius=self.goal_tolerance,
        )

    def mppi_config(self) -> MPPIConfig:
        """MPPI tuning (the robot left to the planner)."""
        return replace(self.mppi, robot=None)

    def mpc_config(self) -> MPCConfig:
        """MPC tuning; by default the one matching the DWA's (step, period, range)."""
        base = self.mpc or MPCConfig.from_dwa(self.dwa_config())
        return replace(base, robot=None, period=1.0 / self.planning_rate)

    def cbf_config(self) -> CBFConfig:
        """CBF filter tuning at the control period."""
        return replace(self.cbf, robot=None, dt=1.0 / self.control_rate)

    def pid_config(self) -> VelocityControllerConfig:
        """Velocity loop tuning at the control period."""
        base = self.pid or VelocityControllerConfig()
        return replace(base, robot=None, dt=1.0 / self.control_rate)


# The short form reads back too; set after the class is built, as the init-only field
# of the same name is taken by then.
setattr(  # noqa: B010 (assigned, it would read as a second field to type checkers)
    NavConfig,
    "robot_radius",
    property(
        lambda self: self.robot_for().radius,
        doc="The radius (m) of the config's robot (the default robot's when none is set).",
    ),
)


class Navigator:
    """Runs a :class:`Scenario` under a :class:`NavConfig`."""

    def __init__(self, config: NavConfig | None = None):
        self.config = config if config is not None else NavConfig()
        if not isinstance(self.config, NavConfig):
            raise InvalidInputError(f"config must be a NavConfig, got {type(config).__name__}")

    def episode(self, scenario: Scenario, *, fan_every: float = 5.0) -> Episode:
        """The layers set up for one run of `scenario` (not run yet): see :class:`Episode`."""
        if not isinstance(scenario, Scenario):
            raise InvalidInputError(f"scenario must be a trinav.Scenario, got {short(scenario)}")
        fe = float(fan_every) if isinstance(fan_every, numbers.Real) else math.nan
        if not fe > 0:
            raise InvalidInputError(f"fan_every must be > 0 s, got {short(fan_every)}")
        return Episode(self.config, scenario, fe)

    def run(self, scenario: Scenario, *, fan_every: float = 5.0) -> NavResult:
        """Drive `scenario` from start to goal; `fan_every` (s) spaces the logged DWA fans."""
        return self.episode(scenario, fan_every=fan_every).run()


class Episode:
    """One run: the layers (``robot``, ``grid``, ``dwa``, ``mpc``, ``controller``,
    ``plant``: None where the architecture has no such layer), their logs and the loop.

    The robot's outline counts where it decides: the A* grid is inflated by its inscribed
    radius plus the margin (:attr:`inflation`), the DWA and the plant check its exact
    footprint (or disk), the metrics measure it; the MPC's obstacle term keeps the robot's
    circumscribed disk (``robot.radius``)."""

    def __init__(self, cfg: NavConfig, scenario: Scenario, fan_every: float):
        self.cfg, self.scenario, self.fan_every = cfg, scenario, fan_every
        self.robot = robot = cfg.robot_for(scenario)
        # The robot must fit where it starts and where it is sent.
        validate(scenario, robot.radius)
        arch: Architecture = cfg.layers
        self.architecture = arch
        self.uses_path = arch.global_path
        settings: PlantSettings = cfg.plant  # type: ignore[assignment]
        self.plant = settings.build(robot=robot, world=scenario.truth, seed=cfg.seed)
        self.truth = self.plant.reset(np.array([*scenario.start, 0.0, 0.0]))
        """The true state (the plant's)."""
        self.state = self.truth.copy()
        """The state the stack drives on: the truth, or the estimate with an estimator."""
        self.dt = 1.0 / cfg.control_rate
        self.ekf: EKF | None = None
        self.gyro: Gyro | None = None
        self.matcher: ScanMatcher | None = None
        if cfg.estimator is not None:
            sensors = cfg.sensors
            # The filter's ground model: TriNav's plant's noise statistics; MuJoCo's plant
            # has none of that kind (its slip is the contact's).
            own = cfg.plant if isinstance(cfg.plant, PlantConfig) else None
            self.ekf = EKF(
                robot,
                cfg.ekf,
                state=self.truth,
                slip_fraction=own.slip_fraction if own is not None else 0.0,
                wheel_noise_std=own.velocity_noise_std if own is not None else 0.0,
                gyro_bias_std=sensors.gyro_bias_std if cfg.estimator is Estimator.EKF else 0.0,
            )
            self.odometry_every = round(cfg.control_rate / sensors.odometry_rate)
            self.gyro_every = round(cfg.control_rate / sensors.gyro_rate)
            self.match_every = round(cfg.planning_rate / sensors.scan_match_rate)
            self.last_angles = self.plant.wheel_angles
            self.last_heading = float(self.truth[2])
            if cfg.estimator is Estimator.EKF:
                self.gyro = Gyro(sensors, seed=np.random.SeedSequence((cfg.seed, 16)))
                self.matcher = ScanMatcher(scenario.world, cfg.ekf.scan_match)
        self.estimates: list[NDArray[np.float64]] = []
        self.covariances: list[NDArray[np.float64]] = []
        self.scan_count = 0
        self.controller = VelocityController(cfg.pid_config(), robot=robot)
        self.dwa = DWAPlanner(cfg.dwa_config(), robot=robot) if arch.uses_dwa else None
        self.mpc = MPCController(cfg.mpc_config(), robot=robot) if arch.uses_mpc else None
        self.mppi = MPPIPlanner(cfg.mppi_config(), robot=robot) if arch.uses_mppi else None
        self.cbf = CBFFilter(cfg.cbf_config(), robot=robot) if cfg.safety is Safety.CBF else None
        self.cbf_interventions: list[float] = []
        """Times (s) of the control steps where the CBF filter changed the command."""
        self.inflation = robot.inscribed_radius + cfg.inflation_margin
        """Inflation (m) of the A* grid: the robot's inscribed radius plus the margin (the
        radius itself for a disk)."""
        # A grid map is planned on at its own cells: its World's bounds are the map's extent,
        # so the grid built at the map's resolution has the map's cells.
        gm = scenario.grid_map
        self.resolution = gm.resolution if gm is not None else cfg.resolution
        """A* grid cell size (m) of this run."""
        self.lidar: Lidar | None = cfg.sensor
        self.costmap: Costmap | None = None
        self.grid: OccupancyGrid
        """What A* plans on without a sensor; with one, the costmap's cells closer than the
        inscribed radius plus the margin (what the path's shortcuts avoid), at each plan."""
        if self.lidar is None:
            self.grid = OccupancyGrid.from_world(scenario.world, self.resolution, self.inflation)
        else:
            self.costmap = Costmap(
                scenario.world,
                robot.inscribed_radius,
                cfg.costmap,
                range_noise_std=self.lidar.noise_std,
            )
            self.resolution = self.costmap.resolution
            self.grid = self.costmap.lethal(INSCRIBED)
        self.tracker: Tracker | None = None
        if self.lidar is not None and cfg.movers is not MoverSource.ORACLE:
            self.tracker = Tracker(cfg.tracker)
        self.track_log: list[tuple[float, list[Track]]] = []
        """``(time, confirmed tracks)`` of every scan (with a tracker)."""
        self.mover_disks = np.zeros((0, 5))
        """The known movers as the local planners take them: ``(m, 5)`` disks ``(x, y, r +
        mover_margin, vx, vy)`` at the last scan's time (velocity 0 for
        ``movers="static"``)."""
        self.disks = np.zeros((0, 5))
        """What the DWA and MPC avoid besides the map: ``(m, 5)`` disks ``(x, y, r, vx,
        vy)``, one over each costmap cell near the robot that the sensor marked (the cell's
        half diagonal as radius, at rest), taken afresh at every scan."""
        self.timings: dict[str, list[float]] = {
            k: [] for k in ("sense", "astar", "dwa", "mpc", "pid", "plant")
        }
        if self.cbf is not None:
            self.timings["cbf"] = []
        if self.mppi is not None:
            self.timings["mppi"] = []
        if cfg.estimator is not None:
            self.timings["estimate"] = []
            if cfg.estimator is Estimator.EKF:
                self.timings["localise"] = []
        self.beams = self.lidar.beams if self.lidar is not None else 0
        self.angles = self.lidar.angles() if self.lidar is not None else np.zeros(0)
        """Beam angles (rad) relative to the heading, computed once."""
        self.scan_times: list[float] = []
        self.scans: list[NDArray[np.float64]] = []
        self.scan_poses: list[NDArray[np.float64]] = []
        self.replan_log: list[tuple[float, str]] = []
        self.paths: list[tuple[float, NDArray[np.float64]]] = []
        self.last_plan = 0.0
        self.raw_path = np.zeros((0, 2))
        self.path = np.zeros((0, 2))
        self.replans = self.recoveries = 0
        self.hit_mover = False
        """Whether the robot touched a mover (checked at the control steps; the plant
        checks the static truth within each step)."""
        self.plan_times: list[float] = []
        self.dwa_cmds: list[tuple[float, float]] = []
        self.mpc_cmds: list[tuple[float, float]] = []
        self.dwa_trajs: list[NDArray[np.float64]] = []
        self.mpc_trajs: list[NDArray[np.float64]] = []
        self.fan: list[tuple[float, NDArray[np.float64]]] = []
        self.filtered: list[tuple[float, float]] = []

    def plan_global(self, start: tuple[float, float]) -> tuple[NDArray, NDArray]:
        """A* from `start` (snapped to a free cell), simplified; the drivable polyline runs
        from `start` itself to the goal itself, not between cell centres. With a sensor on
        the costmap's costs (simplified on its lethal cells), else on :attr:`grid`."""
        t0 = time.perf_counter()
        if self.costmap is None:
            raw = astar(self.grid, start, self.scenario.goal, snap=True)
        else:
            cm = self.costmap
            costs = CostGrid(cm.costs, cm.resolution, cm.origin)
            # Shortcuts keep the margin (cells closer than inscribed radius + margin block
            # them); where the path itself runs closer (a narrow gap), its cells are kept.
            margin = cm.cost_at(self.robot.inscribed_radius + self.cfg.inflation_margin)
            self.grid = OccupancyGrid(cm.costs >= max(margin, 1), cm.resolution, cm.origin)
            raw = astar(
                costs, start, self.scenario.goal, cost_weight=self.cfg.cost_weight, snap=True
            )
        short = simplify_path(raw, self.grid)
        self.timings["astar"].append(time.perf_counter() - t0)
        return raw.points, np.vstack([start, short.points[1:-1], self.scenario.goal])

    def replan(self, t: float, reason: str) -> bool:
        """Plans again from the current pose at time `t` (s) for `reason` (logged); False
        (keeping the old path) if that fails."""
        self.last_plan = t
        try:
            self.raw_path, self.path = self.plan_global(
                (float(self.state[0]), float(self.state[1]))
            )
        except NoPathError:
            self.replan_log.append((t, f"{reason}: no path"))
            return False  # the progress checker decides what happens next
        self.replans += 1
        self.replan_log.append((t, reason))
        self.paths.append((t, self.path))
        return True

    def sense(self, t: float) -> bool:
        """Scan the truth at time `t` (s), learn of the movers (tracked from the scan, or
        the truth with ``movers="oracle"``), update the costmap with the beams that did not
        hit a known mover, and take the local planners' disks: the sensed cells and the
        movers. Returns whether the costmap changed (and the path should be checked
        against it)."""
        assert self.lidar is not None and self.costmap is not None
        t0 = time.perf_counter()
        ranges = self.lidar.scan(self.scenario.truth, self.truth[:3], t, self.scenario.movers)
        if self.matcher is not None and self.scan_count % self.match_every == 0:
            self.localise(t, ranges)
        self.scan_count += 1
        pose = self.state[:3].copy()
        ends = scan_points(ranges, pose, self.angles)  # nan rows for dropped beams
        self.mover_disks = self.known_movers(t, pose, ends[ranges < self.lidar.range_max])
        marking = ranges
        if len(self.mover_disks):
            m = self.mover_disks
            # Within MOVER_HIT of a rim: squared distances against squared reaches (r > 0).
            dx, dy = ends[:, None, 0] - m[:, 0], ends[:, None, 1] - m[:, 1]
            reach = m[:, 2] + MOVER_HIT
            hit = (dx * dx + dy * dy < reach * reach).any(axis=1)  # False for nan rows
            if hit.any():
                marking = ranges.copy()
                marking[hit] = np.nan  # no mark, no clearing along it
        changed = self.costmap.update(pose, marking, self.angles, self.lidar.range_max)
        self.disks = np.vstack([self.sensed_disks(), self.mover_disks])
        self.timings["sense"].append(time.perf_counter() - t0)
        self.scan_times.append(t)
        self.scans.append(ranges)
        self.scan_poses.append(pose)
        return changed

    def localise(self, t: float, ranges: NDArray[np.float64]) -> None:
        """Match the scan `ranges` taken at time `t` (s) against the map from the estimate
        and fuse the fit (gated) into the EKF."""
        assert self.matcher is not None and self.ekf is not None and self.lidar is not None
        t0 = time.perf_counter()
        pts = self.matcher.endpoints(ranges, self.angles, self.lidar.range_max)
        match = self.matcher.match(pts, self.ekf.state[:3])
        if match is not None:
            self.ekf.update_pose(t, match)
            self.state = self.ekf.state
        self.timings["localise"].append(time.perf_counter() - t0)

    def estimate(self, step: int, command: tuple[float, float]) -> None:
        """The estimator's share of control step `step` (just simulated): predict under
        the velocity `command` the PID loops track, fuse the encoders and the gyro when
        they read."""
        assert self.ekf is not None
        t0 = time.perf_counter()
        self.ekf.predict(command, self.dt)
        if step % self.odometry_every == 0:
            al, ar = self.plant.wheel_angles
            self.ekf.update_odometry(
                al - self.last_angles[0], ar - self.last_angles[1], self.odometry_every * self.dt
            )
            self.last_angles = (al, ar)
        if self.gyro is not None and step % self.gyro_every == 0:
            period = self.gyro_every * self.dt
            heading = float(self.truth[2])
            turn = wrap_angle(heading - self.last_heading) / period
            self.last_heading = heading
            self.ekf.update_gyro(self.gyro.read(turn), self.cfg.sensors.gyro_noise_std)
        self.state = self.ekf.state
        self.timings["estimate"].append(time.perf_counter() - t0)

    def log_estimate(self) -> None:
        if self.ekf is not None:
            self.estimates.append(self.ekf.state)
            self.covariances.append(self.ekf.covariance)

    def known_movers(
        self, t: float, pose: NDArray[np.float64], hits: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``(m, 5)`` disks ``(x, y, r, vx, vy)`` of the movers the planners know of at time
        `t` (s), from the scan's `hits` ``(k, 2)`` (its returns below range, m): the
        confirmed tracks faster than :data:`MOVING_SPEED` (their velocity dropped for
        ``movers="static"``), or the true movers (``"oracle"``); radii grown by
        ``mover_margin``."""
        margin = self.cfg.mover_margin
        if self.tracker is None:  # the oracle
            rows = [
                (*m.at(t)[:2], m.radius + margin, *m.velocity_at(t)) for m in self.scenario.movers
            ]
            return np.array(rows, dtype=np.float64).reshape(-1, 5)
        self.tracker.update(t, hits, pose, self.scenario.world)
        self.track_log.append((t, self.tracker.confirmed))
        circles = self.tracker.confirmed_circles()
        moving = circles[np.hypot(circles[:, 3], circles[:, 4]) > MOVING_SPEED]
        moving[:, 2] += margin
        if self.cfg.movers is not MoverSource.TRACK:
            moving[:, 3:] = 0.0
        return moving

    def local_reach(self) -> float:
        """Distance (m) from the robot's centre beyond which nothing changes what the local
        planners decide this cycle (their rollouts' reach, the robot's extent, the clearance
        that still counts, and :data:`LOCAL_MARGIN`)."""
        d = self.dwa.config if self.dwa is not None else self.cfg.dwa_config()
        fastest = max(abs(self.robot.v_min), abs(self.robot.v_max), abs(float(self.state[3])))
        cap = max(d.obstacle_range, fastest**2 / (2.0 * self.robot.accel_v), d.safety_margin)
        horizon = d.predict_time
        if self.mppi is not None:
            horizon = max(horizon, self.mppi.config.steps * self.mppi.config.dt)
        return fastest * horizon + self.robot.radius + cap + LOCAL_MARGIN

    def sensed_disks(self) -> NDArray[np.float64]:
        """``(m, 5)`` disks at rest over the costmap cells the sensor marked within
        :meth:`local_reach` of the robot (cells the map explains are never marked)."""
        assert self.costmap is not None
        x, y = float(self.state[0]), float(self.state[1])
        pts = self.costmap.sensed_points(near=np.array([x, y, self.local_reach()]))
        cover = self.costmap.resolution * math.sqrt(0.5)  # the cell's half diagonal
        out = np.zeros((len(pts), 5))
        out[:, :2], out[:, 2] = pts, cover
        return out

    def disk_model_fails(self, state: NDArray[np.float64]) -> bool:
        """Whether the robot has a footprint and its circumscribed disk (what the MPC
        models) overlaps the map or a sensed disk at `state`."""
        if self.robot.footprint is None:
            return False
        r = self.robot.radius
        if self.scenario.world.distance(state[:2]) < r:
            return True
        d = self.disks
        return bool(len(d) and (np.hypot(*(d[:, :2] - state[:2]).T) - d[:, 2] < r).any())

    def path_blocked(self) -> bool:
        """Whether the rest of the global path (from the robot's nearest point on, past the
        robot's own cells) crosses a costmap cell the robot cannot enter."""
        assert self.costmap is not None
        path = self.path
        if len(path) < 2:
            return False
        rest = _remaining(self.state, path)
        res = self.costmap.resolution
        seg = np.diff(rest, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        pts = [rest[:1]]
        for a, d, n in zip(rest[:-1], seg, np.ceil(lengths / (0.5 * res)).astype(int)):
            if n > 0:
                pts.append(a + np.outer(np.arange(1, n + 1) / n, d))
        samples = np.concatenate(pts)
        near = np.hypot(*(samples - self.state[:2]).T) <= self.robot.radius + res
        samples = samples[~near]
        if not len(samples):
            return False
        costs = self.costmap.costs
        ox, oy = self.costmap.origin
        cols = np.clip(np.floor((samples[:, 0] - ox) / res).astype(np.int64), 0, costs.shape[1] - 1)
        rows = np.clip(np.floor((samples[:, 1] - oy) / res).astype(np.int64), 0, costs.shape[0] - 1)
        return bool((costs[rows, cols] >= INSCRIBED).any())

    def run(self) -> NavResult:
        cfg, goal = self.cfg, self.scenario.goal
        if self.lidar is not None:
            self.sense(0.0)  # look around before planning
        # Every architecture plans once: the A* length is the yardstick of the path length
        # ratio; only those with a global path drive along it.
        try:
            raw, pts = self.plan_global(self.scenario.start_xy)
        except NoPathError as exc:
            return self.result(
                Outcome.NO_PATH, f"no global path: {exc}", [0.0], [self.truth], [], [], 0.0
            )
        astar_length = float(np.hypot(*np.diff(pts, axis=0).T).sum())
        if self.uses_path:
            self.raw_path, self.path = raw, pts
            self.paths.append((0.0, pts))
        per_plan = round(cfg.control_rate / cfg.planning_rate)
        times, states, setpoints, motors = [0.0], [self.truth.copy()], [], []
        self.log_estimate()
        filtered: list[tuple[float, float]] = []
        setpoint = (0.0, 0.0)
        best_dist, last_progress, recovering = math.inf, 0.0, False
        outcome, reason, step, t = Outcome.TIMEOUT, "timeout", 0, 0.0
        while t < cfg.timeout:
            state = self.state
            if step % per_plan == 0:
                if self.lidar is not None and step > 0:
                    changed = self.sense(t)
                    if self.uses_path and changed and self.path_blocked():
                        if self.replan(t, "blocked"):
                            best_dist = math.inf
                if self.uses_path and cfg.replan_period and t - self.last_plan >= cfg.replan_period:
                    if self.replan(t, "periodic"):
                        best_dist = math.inf
                dist = math.hypot(state[0] - goal[0], state[1] - goal[1])
                if dist < cfg.goal_tolerance:
                    setpoint = (0.0, 0.0)
                    if abs(state[3]) < cfg.stop_speed and abs(state[4]) < 5 * cfg.stop_speed:
                        miss = math.hypot(self.truth[0] - goal[0], self.truth[1] - goal[1])
                        if miss < cfg.goal_tolerance:
                            outcome, reason = Outcome.GOAL, "goal reached"
                        else:
                            outcome = Outcome.LOST
                            reason = f"stopped at the estimated goal, {miss:.2f} m from it"
                        break
                else:
                    # Progress is measured along the global path where there is one: leaving
                    # a trap means moving away from the goal for a while.
                    togo = _project(state, self.path)[1] if self.uses_path else dist
                    if togo < best_dist - cfg.progress_distance:
                        best_dist, last_progress, recovering = togo, t, False
                    elif t - last_progress > cfg.progress_timeout:
                        if recovering:
                            outcome = Outcome.NO_PROGRESS
                            reason = f"no progress for {2 * cfg.progress_timeout:g} s"
                            break
                        recovering, last_progress = True, t
                        self.recoveries += 1
                        if self.dwa is not None:
                            self.dwa.reset()
                        if self.mppi is not None:
                            self.mppi.reset()
                        if self.uses_path and self.replan(t, "no progress"):
                            best_dist = math.inf  # remaining lengths change with the path
                    if self.uses_path and _project(state, self.path)[0] > cfg.replan_distance:
                        if self.replan(t, "strayed"):
                            best_dist, last_progress = math.inf, t
                    setpoint = self.plan_local(t)
            # The PID loops track the planned setpoint, or what the safety filter makes of it.
            command = self.safe(t, setpoint) if self.cbf is not None else setpoint
            t0 = time.perf_counter()
            u = self.controller.step(command, (state[3], state[4]))
            t1 = time.perf_counter()
            self.truth = self.plant.step(u, self.dt, self.scenario.truth)
            self.timings["pid"].append(t1 - t0)
            self.timings["plant"].append(time.perf_counter() - t1)
            step += 1
            if self.ekf is None:
                self.state = self.truth
            else:
                lin, ang = self.controller.linear, self.controller.angular
                self.estimate(step, (lin.filtered_setpoint, ang.filtered_setpoint))
            t = step * self.dt
            times.append(t)
            states.append(self.truth.copy())
            self.log_estimate()
            setpoints.append(command)
            filtered.append(
                (
                    self.controller.linear.filtered_setpoint,
                    self.controller.angular.filtered_setpoint,
                )
            )
            motors.append(tuple(u))
            if self.scenario.movers and not self.plant.collided:
                here = np.array([self.truth])
                gap = metrics.mover_clearance(here, np.array([t]), self.scenario, self.robot)
                self.hit_mover = bool(gap[0] < 0.0)
            if self.plant.collided or self.hit_mover:
                outcome, reason = Outcome.COLLISION, "collision"
                break
        self.filtered = filtered
        return self.result(outcome, reason, times, states, setpoints, motors, astar_length)

    def safe(self, t: float, setpoint: tuple[float, float]) -> tuple[float, float]:
        """The CBF filter's command at time `t` (s) for the planned `setpoint`: on the map,
        the sensed disks and the known movers (advanced from the last scan to `t`)."""
        assert self.cbf is not None
        t0 = time.perf_counter()
        disks = self.disks
        if len(disks) and self.scan_times:
            disks = disks.copy()
            disks[:, :2] += disks[:, 3:5] * (t - self.scan_times[-1])
        out = self.cbf._filter(
            self.state, np.asarray(setpoint, dtype=np.float64), self.scenario.world, disks
        )
        self.timings["cbf"].append(time.perf_counter() - t0)
        if out.intervened:
            self.cbf_interventions.append(t)
        return out.v, out.omega

    def plan_local(self, t: float) -> tuple[float, float]:
        """One planning cycle of the local layers; returns the velocity setpoint."""
        state, goal = self.state, self.scenario.goal
        self.plan_times.append(t)
        if self.mppi is not None:
            return self.plan_mppi(state, goal)
        if self.dwa is None:
            cmd = pure_pursuit(state, self.path, self.cfg.pursuit, self.robot)
            self.dwa_cmds.append(cmd)
            return cmd
        want_fan = not self.fan or t - self.fan[-1][0] >= self.fan_every
        t0 = time.perf_counter()
        path = self.path if self.uses_path else None
        world, disks = self.scenario.world, self.disks if len(self.disks) else None
        out: DWAResult = self.dwa.plan(
            state, goal, world, path, disks=disks, return_candidates=want_fan
        )
        self.timings["dwa"].append(time.perf_counter() - t0)
        self.dwa_cmds.append((out.v, out.omega))
        self.dwa_trajs.append(out.trajectory)
        if want_fan and out.candidates is not None:
            self.fan.append((t, out.candidates.trajectories[out.candidates.feasible]))
        if out.stuck and self.uses_path and self.replan(t, "stuck"):
            # The DWA keeps failing along this path: take a fresh one from here.
            self.dwa.reset()
        if self.mpc is None:
            return out.v, out.omega
        if out.recovery or self.disk_model_fails(state):
            # Recovery commands go straight to the robot: there is nothing to refine. So do
            # the DWA's where the MPC's model of the robot, its circumscribed disk, overlaps
            # an obstacle: there only the DWA's exact footprint check tells what fits.
            # The MPC forgets its previous command, which the robot did not get: its next
            # rate limits start from the measured velocities, not from a stale command
            # (a recovery braking from 0.7 m/s let the next solve jump back to 0.6).
            self.mpc.reset()
            self.mpc_cmds.append((out.v, out.omega))
            return out.v, out.omega
        t0 = time.perf_counter()
        ref = self.mpc.solve(state, out.trajectory, out.v, out.omega, world, disks=disks)
        self.timings["mpc"].append(time.perf_counter() - t0)
        self.mpc_cmds.append((ref.v, ref.omega))
        self.mpc_trajs.append(ref.predicted)
        return ref.v, ref.omega

    def plan_mppi(
        self, state: NDArray[np.float64], goal: tuple[float, float]
    ) -> tuple[float, float]:
        """One MPPI cycle (in place of DWA and MPC); its commands and optimal rollouts are
        logged as the local planner's (``dwa_commands``, ``dwa_trajectories``)."""
        assert self.mppi is not None
        t0 = time.perf_counter()
        disks = self.disks if len(self.disks) else None
        path = self.path if self.uses_path else None
        out: MPPIResult = self.mppi.plan(state, goal, self.scenario.world, path, disks=disks)
        self.timings["mppi"].append(time.perf_counter() - t0)
        self.dwa_cmds.append((out.v, out.omega))
        self.dwa_trajs.append(out.trajectory)
        return out.v, out.omega

    def _sensed_circles(self) -> NDArray[np.float64]:
        """The ``(k, 3)`` circles over every costmap cell the sensor marked (what the map
        lacks, as the local planners take it), at the end of the run."""
        if self.costmap is None:
            return np.zeros((0, 3))
        pts = self.costmap.sensed_points()
        cover = self.costmap.resolution * math.sqrt(0.5)
        return np.column_stack([pts, np.full(len(pts), cover)]).reshape(-1, 3)

    def result(self, outcome, reason, times, states, setpoints, motors, astar_length) -> NavResult:
        ref = (
            self.path
            if len(self.path) >= 2
            else np.array([self.scenario.start_xy, self.scenario.goal])
        )
        seg = ref[-1] - ref[-2]
        final_heading = math.atan2(seg[1], seg[0]) if np.hypot(*seg) > 0 else None
        result = NavResult(
            success=outcome is Outcome.GOAL,
            collided=bool(self.plant.collided or self.hit_mover),
            reason=reason,
            outcome=outcome,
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
            robot=self.robot,
            architecture=self.architecture,
            fan=self.fan,
            scan_times=np.asarray(self.scan_times, dtype=np.float64),
            scans=np.asarray(self.scans, dtype=np.float64).reshape(len(self.scans), self.beams),
            scan_poses=np.asarray(self.scan_poses, dtype=np.float64).reshape(-1, 3),
            beam_angles=self.angles,
            sensed=self._sensed_circles(),
            replan_log=self.replan_log,
            paths=self.paths,
            tracks=self.track_log,
            scenario=self.scenario,
            config=self.cfg,
            estimates=np.asarray(self.estimates, dtype=np.float64).reshape(-1, 5),
            covariances=np.asarray(self.covariances, dtype=np.float64).reshape(-1, 5, 5),
            estimator_events=list(self.ekf.events) if self.ekf is not None else [],
            cbf_interventions=np.asarray(self.cbf_interventions, dtype=np.float64),
        )
        result.metrics = metrics.compute(result, self.scenario, self.robot)
        return result


def _remaining(state: NDArray[np.float64], path: NDArray[np.float64]) -> NDArray[np.float64]:
    """The part of the polyline `path` from the point nearest to the robot to its end."""
    a, b = path[:-1], path[1:]
    d = b - a
    seg2 = np.maximum((d * d).sum(axis=1), 1e-18)
    t = np.clip(((state[:2] - a) * d).sum(axis=1) / seg2, 0.0, 1.0)
    q = a + t[:, None] * d
    k = int(np.argmin(np.hypot(*(state[:2] - q).T)))
    return np.vstack([q[k], path[k + 1 :]])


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
