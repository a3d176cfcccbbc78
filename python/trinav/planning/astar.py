"""Global planning: optimal 8-connected A* on an occupancy grid."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._validate import backend as check_backend
from .._validate import choice, point
from ..errors import NoPathError, OccupiedCellError, OutOfGridError
from ..reference import astar as reference
from ..reference import jps as reference_jps
from .grid import Cell, OccupancyGrid

HEURISTICS = ("euclidean", "octile", "zero", "bfs")
METHODS = ("astar", "jps")


@dataclass(frozen=True, eq=False)
class Path:
    """A grid path.

    Attributes:
        points: ``(n, 2)`` float64 world coordinates (m) of the cell centres, start to goal.
        cost: sum of the step costs (m); for A* the optimal cost.
        cells: ``(n, 2)`` int64 ``(row, col)`` of each point.
        expanded: cells expanded by the search that produced the path.
    """

    points: NDArray[np.float64]
    cost: float
    cells: NDArray[np.int64]
    expanded: int = 0

    def __len__(self) -> int:
        return len(self.points)

    @property
    def length(self) -> float:
        """Polyline length (m) of `points`."""
        return float(np.hypot(*np.diff(self.points, axis=0).T).sum())


def astar(
    grid: OccupancyGrid,
    start: Any,
    goal: Any,
    *,
    heuristic: str = "euclidean",
    allow_corner_cutting: bool = False,
    snap: bool = False,
    method: str = "astar",
    backend: str = "rust",
) -> Path:
    """Shortest 8-connected path between world points `start` and `goal` (m).

    Steps cost ``resolution`` (straight) or ``resolution * sqrt(2)`` (diagonal); a diagonal
    step needs both cells it squeezes between to be free unless `allow_corner_cutting`
    (then one suffices). `heuristic` is ``"euclidean"`` (default), ``"octile"`` (tighter,
    faster, same optimal cost), ``"zero"`` (Dijkstra) or ``"bfs"``: a bound from the fewest
    moves to the goal, counted by a breadth-first search over the grid before the search.
    In clutter and mazes that bound is within a cell or so of the true cost, where the
    octile one falls short by a tenth of it, so A* expands little more than the path (the
    same optimal cost); the breadth-first search costs a few milliseconds per million
    cells, so on open maps ``"octile"`` is faster. Ties are broken deterministically, so both
    backends return the same path.

    `method` ``"astar"`` expands cells one by one; ``"jps"`` (jump point search, no corner
    cutting only) expands only jump points: the same optimal cost, possibly a different one of
    the equally short paths. It is much faster on maps with rooms, streets or corridors
    (1.3x to 85x faster than plain A* on the MovingAI maps) and slower on uniform random
    clutter.

    With `snap`, a start or goal in an occupied cell moves to the nearest free cell (useful
    when inflation swallows a pose near an obstacle); otherwise that raises
    :class:`~trinav.errors.OccupiedCellError`. Raises
    :class:`~trinav.errors.OutOfGridError` for points outside the grid and
    :class:`~trinav.errors.NoPathError` when the goal is unreachable.
    """
    if not isinstance(grid, OccupancyGrid):
        raise TypeError(f"grid must be a trinav.OccupancyGrid, got {type(grid).__name__}")
    be = check_backend(backend)
    h = choice("heuristic", heuristic, HEURISTICS)
    m = choice("method", method, METHODS)
    s = _endpoint_cell(grid, "start", start, snap)
    g = _endpoint_cell(grid, "goal", goal, snap)
    if be == "rust":
        cells, cost, expanded = _core.astar(grid._inner, s, g, h, bool(allow_corner_cutting), m)
    else:
        search = reference.astar_cells if m == "astar" else reference_jps.jps_cells
        cell_list, cost, expanded = search(
            grid.occupied.tolist(), grid.resolution, s, g, h, bool(allow_corner_cutting)
        )
        cells = np.asarray(cell_list, dtype=np.int64).reshape(-1, 2)
    return Path(grid.cells_to_points(cells), float(cost), cells, int(expanded))


def _endpoint_cell(grid: OccupancyGrid, name: str, value: Any, snap: bool) -> Cell:
    x, y = point(name, value)
    try:
        row, col = grid.world_to_cell(x, y)
    except OutOfGridError:
        xmin, xmax, ymin, ymax = grid.extent
        raise OutOfGridError(
            f"{name} ({x}, {y}) is outside the grid x in [{xmin}, {xmax}), y in [{ymin}, {ymax})"
        ) from None
    if grid.is_free(row, col):
        return row, col
    if not snap:
        raise OccupiedCellError(
            f"{name} ({x}, {y}) falls in occupied cell ({row}, {col}); "
            "pass snap=True to plan from the nearest free cell"
        )
    near = grid.nearest_free(x, y)
    if near is None:
        raise NoPathError(f"{name} ({x}, {y}) cannot be snapped: the grid has no free cell")
    return near


def path_cost(cells: NDArray[np.int64], resolution: float) -> float:
    """Polyline length (m) through the centres of `cells`, summed in order."""
    total = 0.0
    for (r0, c0), (r1, c1) in zip(cells.tolist(), cells[1:].tolist()):
        total += resolution * math.sqrt((r1 - r0) ** 2 + (c1 - c0) ** 2)
    return total
