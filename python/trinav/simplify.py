"""Collision-aware Ramer-Douglas-Peucker simplification of grid paths."""

from __future__ import annotations

import math

import numpy as np

from . import _core
from ._validate import backend as check_backend
from ._validate import non_negative
from .astar import Path, path_cost
from .errors import InvalidInputError
from .grid import OccupancyGrid
from .reference import simplify as reference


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
    eps = math.inf if epsilon is None else non_negative("epsilon", epsilon)
    cells = np.ascontiguousarray(path.cells, dtype=np.int64).reshape(-1, 2)
    if be == "rust":
        keep = _core.simplify_cells(grid._inner, cells, eps)
    else:
        keep = np.asarray(
            reference.simplify_cells(
                grid.occupied.tolist(), grid.resolution, [tuple(c) for c in cells.tolist()], eps
            ),
            dtype=np.int64,
        )
    kept = cells[keep]
    return Path(grid.cells_to_points(kept), path_cost(kept, grid.resolution), kept, path.expanded)


def segment_is_free(grid: OccupancyGrid, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether the segment between the centres of cells `a` and `b` touches only free cells."""
    return bool(_core.segment_is_free(grid._inner, tuple(a), tuple(b)))
