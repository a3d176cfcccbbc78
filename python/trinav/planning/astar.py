"""Global planning: optimal 8-connected A* on an occupancy grid."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._validate import backend as check_backend
from .._validate import choice, flag, non_negative, point, positive, short
from ..errors import InvalidInputError, NoPathError, OccupiedCellError, OutOfGridError
from .grid import Cell, CostGrid, OccupancyGrid, cell_array

HEURISTICS = ("auto", "euclidean", "octile", "zero", "bfs")
METHODS = ("auto", "astar", "jps")
COST_WEIGHT = 1.0
"""The weight of the costs of a :class:`CostGrid` when `cost_weight` is not given."""


@dataclass(frozen=True, eq=False)
class Path:
    """A grid path.

    Attributes:
        points: ``(n, 2)`` float64 world coordinates (m) of the cell centres, start to goal.
        cost: sum of the step costs (m); for A* the optimal cost. On a :class:`CostGrid`
            the weighted cost; :attr:`length` is then the geometric length.
        cells: ``(n, 2)`` int64 ``(row, col)`` of each point.
        expanded: cells expanded by the search that produced the path.
        heuristic, method: the search that produced it (what ``"auto"`` chose), or None
            (``"octile"`` and ``"astar"`` on a :class:`CostGrid`).
    """

    points: NDArray[np.float64]
    cost: float
    cells: NDArray[np.int64]
    expanded: int = 0
    heuristic: str | None = None
    method: str | None = None

    def __len__(self) -> int:
        return len(self.points)

    @property
    def length(self) -> float:
        """Polyline length (m) of `points`."""
        return float(np.hypot(*np.diff(self.points, axis=0).T).sum())


def astar(
    grid: OccupancyGrid | CostGrid,
    start: Any,
    goal: Any,
    *,
    heuristic: str = "auto",
    allow_corner_cutting: bool = False,
    snap: bool = False,
    method: str = "auto",
    backend: str = "rust",
    cost_weight: float | None = None,
) -> Path:
    """Shortest 8-connected path between world points `start` and `goal` (m).

    Steps cost ``resolution`` (straight) or ``resolution * sqrt(2)`` (diagonal); a diagonal
    step needs both cells it squeezes between to be free unless `allow_corner_cutting`
    (then one suffices). Every choice below returns an optimal path, of the same cost; they
    differ in speed, and two of them may return different ones of the equally short paths.

    The defaults, ``heuristic="auto"`` and ``method="auto"``, pick the fastest exact search
    for the grid from one statistic counted once per grid: the share of free cells that
    touch a blocked one (8-neighbourhood; the grid's border counts as blocked). Below a
    quarter (open maps: streets, rooms, wide corridors) that is octile jump point search,
    from a quarter up (clutter, mazes) the ``"bfs"`` bound with jump point search; with
    `allow_corner_cutting`, plain A*. The measurements behind the choice are in
    ``docs/search.md``; the returned :class:`Path` says what ran.

    `heuristic` can also name one: ``"euclidean"`` (the classic one; the slowest),
    ``"octile"`` (exact in free space), ``"zero"`` (Dijkstra) or ``"bfs"``: a bound from
    the fewest moves to the goal, counted by a breadth-first search over the grid before
    the search (first only over the cells where a path of 1.1 times the octile distance
    can run; again over all of them, or with the found cost as the limit, when that does
    not settle it). In clutter and mazes that bound is within a cell or so of the true cost,
    where the octile one falls short by a tenth of it, so A* expands little more than the
    path; on open maps the breadth-first search costs more than it saves. `method` can name
    ``"astar"`` (cells expanded one by one) or ``"jps"`` (jump point search, no corner
    cutting: expands only jump points; fastest by far on open maps).

    With `snap`, a start or goal in an occupied cell moves to the nearest free cell (useful
    when inflation swallows a pose near an obstacle); otherwise that raises
    :class:`~trinav.errors.OccupiedCellError`. Raises
    :class:`~trinav.errors.OutOfGridError` for points outside the grid,
    :class:`~trinav.errors.NoPathError` when the goal is unreachable and
    :class:`~trinav.errors.InvalidInputError` for bad arguments. The Rust search runs
    without the GIL and stops with KeyboardInterrupt on Ctrl-C.

    **On a** :class:`~trinav.planning.grid.CostGrid` the path is the cheapest for the step
    cost ``step_length * (1 + cost_weight * (c_a + c_b) / (2 * 252))`` (m), with ``c_a``,
    ``c_b`` the costs of the two cells and ``step_length`` the resolution or the resolution
    times ``sqrt(2)``; blocked cells (``cost >= lethal``) are never entered and a diagonal
    step needs both cells it squeezes between unblocked. `cost_weight` (``>= 0``, default
    ``1.0``; only for a cost grid) trades length for clearance: 0 is the shortest path on
    :meth:`CostGrid.blocked`. The search is A* with the octile heuristic (consistent, as no
    step costs less than its length), so the path is optimal for that cost; ``Path.cost`` is
    the weighted cost, ``Path.length`` the geometric length. `heuristic`, `method` and
    `allow_corner_cutting` keep their defaults there (others raise
    :class:`~trinav.errors.InvalidInputError`); `snap` moves to the nearest unblocked cell.
    """
    if isinstance(grid, CostGrid):
        return _cost_astar(
            grid, start, goal, heuristic, allow_corner_cutting, snap, method, backend, cost_weight
        )
    if not isinstance(grid, OccupancyGrid):
        raise InvalidInputError(
            f"grid must be a trinav.OccupancyGrid or trinav.CostGrid, got {type(grid).__name__}"
        )
    if cost_weight is not None:
        raise InvalidInputError(
            "cost_weight weighs the costs of a trinav.CostGrid; an OccupancyGrid has none"
        )
    be = check_backend(backend)
    h = choice("heuristic", heuristic, HEURISTICS)
    m = choice("method", method, METHODS)
    cut = flag("allow_corner_cutting", allow_corner_cutting)
    do_snap = flag("snap", snap)
    s = _endpoint_cell(grid, "start", start, do_snap)
    g = _endpoint_cell(grid, "goal", goal, do_snap)
    if be == "rust":
        cells, cost, expanded, h, m = _core.astar(grid._inner, s, g, h, cut, m)
    else:
        from ..reference import astar as reference  # the twins, only when asked for
        from ..reference import jps as reference_jps

        occupied = grid.occupied.tolist()
        h, m = reference.resolve(occupied, h, m, cut)
        search = reference.astar_cells if m == "astar" else reference_jps.jps_cells
        cell_list, cost, expanded = search(occupied, grid.resolution, s, g, h, cut)
        cells = np.asarray(cell_list, dtype=np.int64).reshape(-1, 2)
    return Path(grid.cells_to_points(cells), float(cost), cells, int(expanded), h, m)


def _cost_astar(
    grid: CostGrid,
    start: Any,
    goal: Any,
    heuristic: Any,
    allow_corner_cutting: Any,
    snap: Any,
    method: Any,
    backend: Any,
    cost_weight: Any,
) -> Path:
    """:func:`astar` on a cost grid."""
    be = check_backend(backend)
    for name, value, default in (
        ("heuristic", heuristic, "auto"),
        ("method", method, "auto"),
        ("allow_corner_cutting", allow_corner_cutting, False),
    ):
        if not (type(value) is type(default) and value == default):
            raise InvalidInputError(
                f"{name} must keep its default ({default!r}) on a CostGrid, got {short(value)}: "
                "a cost grid is searched by octile A* without corner cutting"
            )
    weight = non_negative("cost_weight", COST_WEIGHT if cost_weight is None else cost_weight)
    do_snap = flag("snap", snap)
    blocked = grid.blocked()
    s = _endpoint_cell(blocked, "start", start, do_snap)
    g = _endpoint_cell(blocked, "goal", goal, do_snap)
    if be == "rust":
        cells, cost, expanded = _core.cost_astar(grid._inner, s, g, weight)
    else:
        from ..reference import astar as reference  # the twin, only when asked for

        cell_list, cost, expanded = reference.cost_astar_cells(
            grid.costs.tolist(), grid.lethal, grid.resolution, s, g, weight
        )
        cells = np.asarray(cell_list, dtype=np.int64).reshape(-1, 2)
    return Path(grid.cells_to_points(cells), float(cost), cells, int(expanded), "octile", "astar")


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


def path_cost(cells: Any, resolution: float) -> float:
    """Polyline length (m) through the centres of `cells` (``(n, 2)`` integer (row, col))
    at `resolution` (m), summed in order."""
    c = cell_array("cells", cells)
    res = positive("resolution", resolution)
    total = 0.0
    for (r0, c0), (r1, c1) in zip(c.tolist(), c[1:].tolist()):
        total += res * math.sqrt((r1 - r0) ** 2 + (c1 - c0) ** 2)
    return total
