"""Type stubs of the Rust extension ``trinav._core`` (rust/trinav-py).

Units: metres, seconds, radians. Errors are raised as the classes of ``trinav.errors``.
"""

from typing import Any, final

import numpy as np
from numpy.typing import NDArray

__version__: str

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

class OccupancyGrid:
    def __init__(
        self, occupied: NDArray[np.bool_], resolution: float, origin: tuple[float, float]
    ) -> None: ...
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

class UnicycleModel:
    def __init__(self, tau_v: float, tau_omega: float) -> None: ...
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

class DwaPlanner:
    def __init__(
        self,
        *,
        robot_radius: float,
        safety_margin: float,
        v_min: float,
        v_max: float,
        omega_max: float,
        accel_v: float,
        accel_omega: float,
        period: float,
        dt: float,
        predict_time: float,
        n_v: int,
        n_omega: int,
        obstacle_range: float,
        lookahead: float,
        lookahead_gain: float,
        recovery_v: float,
        recovery_omega: float,
        weights: tuple[float, ...],
        tau_v: float,
        tau_omega: float,
    ) -> None: ...
    def plan(
        self,
        state: NDArray[np.float64],
        goal: tuple[float, float],
        world: World,
        path: NDArray[np.float64] | None = None,
    ) -> dict[str, Any]: ...
    @staticmethod
    def critic_names() -> list[str]: ...

def astar(
    grid: OccupancyGrid,
    start: tuple[int, int],
    goal: tuple[int, int],
    heuristic: str = "euclidean",
    allow_corner_cutting: bool = False,
    method: str = "astar",
) -> tuple[NDArray[np.int64], float, int]: ...
def simplify_cells(
    grid: OccupancyGrid, cells: NDArray[np.int64], epsilon: float
) -> NDArray[np.int64]: ...
def segment_is_free(grid: OccupancyGrid, a: tuple[int, int], b: tuple[int, int]) -> bool: ...
