"""Type stubs of the Rust extension ``trinav._core`` (rust/trinav-py).

Units: metres, seconds, radians. Errors are raised as the classes of ``trinav.errors``.
"""

from collections.abc import Sequence
from typing import Any, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "CostGrid",
    "DistanceField",
    "Costmap",
    "INSCRIBED_COST",
    "cost_astar",
    "DwaPlanner",
    "MppiPlanner",
    "MpcCost",
    "MAX_CELLS",
    "OccupancyGrid",
    "UnicycleModel",
    "World",
    "__version__",
    "astar",
    "lookahead_point",
    "wrap_angle",
    "seed_sequence_u64",
    "search_choice",
    "segment_is_free",
    "simplify_cells",
    "MAX_BEAMS",
    "lidar_angles",
    "lidar_scan",
    "MAX_SCAN_RANGES",
    "EnvBatch",
    "MAX_ENVS",
    "DEFAULT_NOISE_SIGMAS",
    "plant_step",
    "plant_noise",
    "pid_steps",
    "lidar_scan_many",
    "TrackClusters",
    "tracking_clusters",
    "CvFilters",
]

__version__: str
MAX_CELLS: int
INSCRIBED_COST: int

@final
class World:
    def __new__(
        cls,
        circles: NDArray[np.float64],
        bounds: tuple[float, float, float, float],
        polygon_vertices: NDArray[np.float64] | None = None,
        polygon_sizes: NDArray[np.int64] | None = None,
        boxes: NDArray[np.float64] | None = None,
        walls: NDArray[np.float64] | None = None,
    ) -> World: ...
    @staticmethod
    def from_occupancy(
        occupied: NDArray[np.bool_], resolution: float, origin: tuple[float, float]
    ) -> World: ...
    def distance(self, points: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def distance_disk(self, points: NDArray[np.float64], radius: float) -> NDArray[np.float64]: ...
    def distance_gradient(
        self, points: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
    def nearest_of(
        self, points: NDArray[np.float64], kinds: Sequence[str], cap: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
    def escape_direction(self, points: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def footprint_distance(
        self, poses: NDArray[np.float64], footprint: NDArray[np.float64]
    ) -> NDArray[np.float64]: ...
    def circles(self) -> NDArray[np.float64]: ...
    def boxes(self) -> NDArray[np.float64]: ...
    def walls(self) -> NDArray[np.float64]: ...
    def polygons(self) -> list[NDArray[np.float64]]: ...
    @property
    def bounds(self) -> tuple[float, float, float, float]: ...
    def index_stats(self) -> dict[str, Any]: ...
    def __len__(self) -> int: ...

@final
class OccupancyGrid:
    def __new__(
        cls, occupied: NDArray[np.bool_], resolution: float, origin: tuple[float, float]
    ) -> OccupancyGrid: ...
    @staticmethod
    def from_world(world: World, resolution: float, inflation: float) -> OccupancyGrid: ...
    @property
    def rows(self) -> int: ...
    @property
    def cols(self) -> int: ...
    @property
    def resolution(self) -> float: ...
    @property
    def origin(self) -> tuple[float, float]: ...
    def occupied(self) -> NDArray[np.bool_]: ...
    def distance_field(self) -> NDArray[np.float64]: ...
    def world_to_cell(self, x: float, y: float) -> tuple[int, int] | None: ...
    def cell_center(self, row: int, col: int) -> tuple[float, float]: ...
    def nearest_free(self, x: float, y: float) -> tuple[int, int] | None: ...
    def openness(self) -> tuple[int, int]: ...

@final
class CostGrid:
    def __new__(
        cls, costs: NDArray[np.uint8], resolution: float, origin: tuple[float, float], lethal: int
    ) -> CostGrid: ...
    @property
    def resolution(self) -> float: ...
    @property
    def origin(self) -> tuple[float, float]: ...
    @property
    def lethal(self) -> int: ...
    def costs(self) -> NDArray[np.uint8]: ...
    def blocked(self) -> OccupancyGrid: ...

def cost_astar(
    grid: CostGrid, start: tuple[int, int], goal: tuple[int, int], cost_weight: float
) -> tuple[NDArray[np.int64], float, int]: ...

@final
class Costmap:
    def __new__(
        cls,
        world: World,
        radius: float,
        resolution: float,
        inflation_radius: float,
        cost_scaling: float,
        obstacle_range: float | None = None,
        range_noise_std: float = 0.0,
        noise_sigmas: float | None = None,
    ) -> Costmap: ...
    def update(
        self,
        pose: tuple[float, float, float],
        ranges: NDArray[np.float64],
        angles: NDArray[np.float64],
        range_max: float,
    ) -> bool: ...
    def rebuild(self) -> bool: ...
    def costs(self) -> NDArray[np.uint8]: ...
    def static_costs(self) -> NDArray[np.uint8]: ...
    def obstacle_costs(self) -> NDArray[np.uint8]: ...
    def obstacles(self) -> NDArray[np.bool_]: ...
    @property
    def rows(self) -> int: ...
    @property
    def cols(self) -> int: ...
    @property
    def resolution(self) -> float: ...
    @property
    def origin(self) -> tuple[float, float]: ...
    @property
    def radius(self) -> float: ...

@final
class UnicycleModel:
    def __new__(cls, tau_v: float, tau_omega: float) -> UnicycleModel: ...
    @property
    def tau_v(self) -> float: ...
    @property
    def tau_omega(self) -> float: ...
    def check_dt(self, dt: float) -> None: ...
    def rollout(
        self, state0: NDArray[np.float64], commands: NDArray[np.float64], dt: float
    ) -> NDArray[np.float64]: ...
    def rollout_batch(
        self, states: NDArray[np.float64], commands: NDArray[np.float64], dt: float
    ) -> NDArray[np.float64]: ...

@final
class MpcCost:
    def __new__(
        cls,
        params: tuple[float, float, float, float, float, float],
        weights: tuple[float, float, float, float, float, float, float],
        state: NDArray[np.float64],
        reference: NDArray[np.float64],
        previous: tuple[float, float],
        dwa: tuple[float, float],
        circles: NDArray[np.float64],
        disks: NDArray[np.float64],
        walls: NDArray[np.float64],
        world: World | None,
    ) -> MpcCost: ...
    def horizon(self) -> int: ...
    def cost_grad(self, z: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]: ...
    def solve(
        self,
        a: NDArray[np.float64],
        b: NDArray[np.float64],
        start: NDArray[np.float64],
        l: NDArray[np.float64],
        ftol: float,
        max_evaluations: int,
    ) -> tuple[NDArray[np.float64], float, int, int]: ...
    def solve_sqp(
        self,
        a: NDArray[np.float64],
        b: NDArray[np.float64],
        start: NDArray[np.float64],
        tol: float,
        max_iterations: int,
        qp: str = "dual",
    ) -> tuple[
        NDArray[np.float64],
        float,
        int,
        int,
        int,
        float,
        NDArray[np.float64],
        list[float],
        tuple[int, int, float, int],
    ]: ...

@final
class DwaPlanner:
    def __new__(cls, values: dict[str, Any]) -> DwaPlanner: ...
    def values(self) -> dict[str, Any]: ...
    def steps(self) -> int: ...
    def plan(
        self,
        state: NDArray[np.float64],
        goal: tuple[float, float],
        world: World,
        path: NDArray[np.float64] | None = None,
        disks: NDArray[np.float64] | None = None,
    ) -> dict[str, Any]: ...
    @staticmethod
    def critic_names() -> list[str]: ...
    @staticmethod
    def defaults() -> dict[str, Any]: ...
    @staticmethod
    def field_names() -> list[str]: ...

@final
class MppiPlanner:
    def __new__(cls, values: dict[str, Any]) -> MppiPlanner: ...
    def values(self) -> dict[str, Any]: ...
    def noise(self, seed: int) -> NDArray[np.float64]: ...
    def plan(
        self,
        state: NDArray[np.float64],
        goal: tuple[float, float],
        world: World,
        path: NDArray[np.float64] | None = None,
        disks: NDArray[np.float64] | None = None,
        nominal: NDArray[np.float64] | None = None,
        noise: NDArray[np.float64] | None = None,
        seed: int = 0,
    ) -> dict[str, Any]: ...
    @staticmethod
    def critic_names() -> list[str]: ...
    @staticmethod
    def defaults() -> dict[str, Any]: ...
    @staticmethod
    def field_names() -> list[str]: ...

def wrap_angle(a: float) -> float: ...
def seed_sequence_u64(entropy: Sequence[int]) -> int: ...
def lookahead_point(
    path: NDArray[np.float64], point: tuple[float, float], distance: float
) -> tuple[tuple[float, float], float | None]: ...
def astar(
    grid: OccupancyGrid,
    start: tuple[int, int],
    goal: tuple[int, int],
    heuristic: str = "auto",
    allow_corner_cutting: bool = False,
    method: str = "auto",
) -> tuple[NDArray[np.int64], float, int, str, str]: ...
def search_choice(
    grid: OccupancyGrid,
    heuristic: str = "auto",
    allow_corner_cutting: bool = False,
    method: str = "auto",
) -> tuple[str, str]: ...
def simplify_cells(
    grid: OccupancyGrid, cells: NDArray[np.int64], epsilon: float
) -> NDArray[np.int64]: ...
def segment_is_free(grid: OccupancyGrid, a: tuple[int, int], b: tuple[int, int]) -> bool: ...

# sensing: the lidar
MAX_BEAMS: int

def lidar_scan(
    world: World,
    pose: tuple[float, float, float],
    beams: int,
    range_max: float,
    fov: float,
    movers: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]: ...
def lidar_angles(beams: int, range_max: float, fov: float) -> NDArray[np.float64]: ...

MAX_SCAN_RANGES: int

def lidar_scan_many(
    worlds: list[World],
    poses: NDArray[np.float64],
    beams: int,
    range_max: float,
    fov: float,
    movers: list[NDArray[np.float64] | None] | None = None,
) -> NDArray[np.float64]: ...

# sensing: tracking's clusters
@final
class TrackClusters:
    def circles(self) -> NDArray[np.float64]: ...
    def refit(self, radii: NDArray[np.float64]) -> NDArray[np.float64]: ...

def tracking_clusters(
    points: NDArray[np.float64],
    origin: tuple[float, float],
    gap: float,
    gap_per_range: float,
    min_points: int,
    radius_min: float,
    radius_max: float,
    range_std: float,
) -> TrackClusters: ...

@final
class CvFilters:
    def __new__(
        cls, accel_psd: float, measurement_std: float, initial_speed_std: float
    ) -> CvFilters: ...
    def __len__(self) -> int: ...
    def __copy__(self) -> CvFilters: ...
    def __deepcopy__(self, memo: Any) -> CvFilters: ...
    def predict(self, dt: float) -> None: ...
    def costs(self, z: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def correct(self, idx: NDArray[np.int64], z: NDArray[np.float64]) -> None: ...
    def retain(self, keep: NDArray[np.bool_]) -> None: ...
    def birth(self, z: NDArray[np.float64]) -> None: ...
    def states(self) -> NDArray[np.float64]: ...
    def covariances(self) -> NDArray[np.float64]: ...

# estimation: scan to map matching
@final
class DistanceField:
    def __new__(
        cls, values: NDArray[np.float64], resolution: float, origin: tuple[float, float]
    ) -> DistanceField: ...
    def sample(self, points: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def match_scan(
        self,
        points: NDArray[np.float64],
        initial: tuple[float, float, float],
        sigma: float,
        huber: float,
        max_iterations: int,
        tolerance: float,
        min_decrease: float,
    ) -> tuple[tuple[float, float, float], NDArray[np.float64], float, int, bool, int]: ...

# sim: the environments' plant and PID loops
MAX_ENVS: int
DEFAULT_NOISE_SIGMAS: float

@final
class EnvBatch:
    def __new__(
        cls,
        n: int,
        linear: dict[str, Any],
        angular: dict[str, Any],
        turn_priority: bool,
        plant: dict[str, Any],
        env: dict[str, Any],
        lidar: tuple[int, float, float],
        footprint: NDArray[np.float64] | None = None,
    ) -> EnvBatch: ...
    def __len__(self) -> int: ...
    def reset(
        self, i: int, start: tuple[float, float, float], goal: tuple[float, float], seed: int
    ) -> None: ...
    def step(
        self,
        actions: NDArray[np.float64],
        active: NDArray[np.bool_],
        worlds: list[World],
        movers: list[NDArray[np.float64] | None] | None = None,
    ) -> tuple[
        NDArray[np.float64],
        NDArray[np.float64],
        NDArray[np.float64],
        NDArray[np.uint32],
        NDArray[np.uint64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        NDArray[np.float64],
        NDArray[np.float64],
    ]: ...
    def states(self) -> NDArray[np.float64]: ...
    def contact(self, i: int) -> tuple[float, list[float], float] | None: ...
    def pid(self, i: int) -> tuple[list[float], list[float]]: ...
    def wheels(self, i: int) -> tuple[list[float], list[float]]: ...

def plant_step(
    plant: dict[str, Any],
    state: Sequence[float],
    u: tuple[float, float],
    dt: float,
    draws: Sequence[float],
    world: World | None = None,
    footprint: NDArray[np.float64] | None = None,
) -> tuple[list[float], list[float], list[float], tuple[float, list[float], float] | None]: ...
def plant_noise(seed: int, count: int) -> NDArray[np.float64]: ...
def pid_steps(
    linear: dict[str, Any],
    angular: dict[str, Any],
    turn_priority: bool,
    setpoints: NDArray[np.float64],
    measured: NDArray[np.float64],
) -> NDArray[np.float64]: ...
