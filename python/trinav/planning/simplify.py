"""Collision-aware Ramer-Douglas-Peucker simplification of grid paths."""

from __future__ import annotations

import math

import numpy as np

from .. import _core
from .._validate import backend as check_backend
from .._validate import non_negative, short
from ..errors import InvalidInputError
from .astar import Path, path_cost
from .grid import OccupancyGrid, cell_array


def simplify_path(
    path: Path,
    grid: OccupancyGrid,
    *,
    epsilon: float | None = None,
    backend: str = "rust",
) -> Path:
    """Drop waypoints of `path` wherever a straight chord is safe on `grid`.

    A run of cells is replaced by its chord only when no dropped cell deviates more than
    `epsilon` (m) from the chord's line and every cell the chord touches is free (an exact
    integer supercover test, counting both side cells where it passes through a corner).
    `epsilon=None` means no deviation bound: shortcut whenever the chord is collision-free.
    Since free cells of an inflated grid keep the inflation radius of clearance everywhere,
    each chord does too. Same endpoints; never longer than `path`. ``cost`` of the result
    is its polyline length (m).
    """
    if not isinstance(path, Path):
        raise InvalidInputError(f"path must be a trinav.Path, got {type(path).__name__}")
    if not isinstance(grid, OccupancyGrid):
        raise InvalidInputError(f"grid must be a trinav.OccupancyGrid, got {type(grid).__name__}")
    be = check_backend(backend)
    if epsilon is None or (isinstance(epsilon, (int, float)) and epsilon == math.inf):
        eps = math.inf
    else:
        eps = non_negative("epsilon", epsilon)
    cells = cell_array("path.cells", path.cells)
    if len(cells) == 0:
        raise InvalidInputError("path has no cells")
    if be == "rust":
        keep = _core.simplify_cells(grid._inner, cells, eps)
    else:
        from ..reference import simplify as reference  # the twin, only when asked for

        keep = np.asarray(
            reference.simplify_cells(
                grid.occupied.tolist(), grid.resolution, [(r, c) for r, c in cells.tolist()], eps
            ),
            dtype=np.int64,
        )
    kept = cells[keep]
    return Path(
        grid.cells_to_points(kept),
        path_cost(kept, grid.resolution),
        kept,
        path.expanded,
        path.heuristic,
        path.method,
    )


def segment_is_free(grid: OccupancyGrid, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether the segment between the centres of cells `a` and `b` (``(row, col)``) touches
    only free cells; False when either cell is outside the grid."""
    if not isinstance(grid, OccupancyGrid):
        raise InvalidInputError(f"grid must be a trinav.OccupancyGrid, got {type(grid).__name__}")
    ca, cb = _cell("a", a), _cell("b", b)
    rows, cols = grid.shape
    if not all(0 <= r < rows and 0 <= c < cols for r, c in (ca, cb)):
        return False
    return bool(_core.segment_is_free(grid._inner, ca, cb))


def _cell(name: str, value: object) -> tuple[int, int]:
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError):  # ragged and the like
        arr = np.empty(0)
    if arr.shape != (2,) or not np.issubdtype(arr.dtype, np.integer):
        raise InvalidInputError(f"{name} must be a (row, col) pair of integers, got {short(value)}")
    return int(arr[0]), int(arr[1])
