"""Type stubs of the Rust extension ``trinav._core`` (rust/trinav-py).

Units: metres, seconds, radians. Errors are raised as the classes of ``trinav.errors``.
"""

from typing import Any, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DwaPlanner",
    "MAX_CELLS",
    "OccupancyGrid",
    "UnicycleModel",
    "World",
    "__version__",
    "astar",
    "search_choice",
    "segment_is_free",
    "simplify_cells",
]

__version__: str
MAX_CELLS: int

@final
class World:
    def __new__(
        cls, circles: NDArray[np.float64], bounds: tuple[float, float, float, float]
    ) -> World: ...
    def distance(self, points: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def distance_disk(self, points: NDArray[np.float64], radius: float) -> NDArray[np.float64]: ...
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
class DwaPlanner:
    def __new__(
        cls,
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
    ) -> DwaPlanner: ...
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
