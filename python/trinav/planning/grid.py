"""Occupancy grids: a boolean array with a resolution and an origin, or a world rasterised
with its obstacles inflated by the robot radius (plus margin)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._validate import bool_grid, finite, non_negative, point, positive
from ..errors import InvalidInputError, OutOfGridError
from .world import World

Cell = tuple[int, int]


class OccupancyGrid:
    """Boolean occupancy ``occupied[row, col]`` (row = y index, col = x index).

    ``origin`` is the world coordinate (m) of the outer corner of cell ``(0, 0)``; the centre
    of cell ``(row, col)`` is ``origin + ((col + 0.5) * resolution, (row + 0.5) * resolution)``.

    A grid is immutable. Once planned on, it keeps the working memory of its last search
    (10 bytes per cell; about 15 after a jump point search, 2 to 7 more after one with the
    ``"bfs"`` heuristic) so that the next search on it maps no fresh memory; that memory goes
    with the grid.
    """

    __slots__ = ("_occupied", "_resolution", "_origin", "_inner", "_distance")

    def __init__(self, occupied: ArrayLike, resolution: float = 1.0, origin: Any = (0.0, 0.0)):
        occ = bool_grid("occupied", occupied)
        res = positive("resolution", resolution)
        org = point("origin", origin)
        self._setup(_core.OccupancyGrid(occ, res, org), occ.copy())

    def _setup(self, inner: _core.OccupancyGrid, occupied: NDArray[np.bool_]) -> None:
        occupied.setflags(write=False)
        self._inner = inner
        self._occupied = occupied
        self._resolution = float(inner.resolution)
        self._origin = tuple(inner.origin)
        self._distance: NDArray[np.float64] | None = None

    @classmethod
    def from_world(
        cls, world: World, resolution: float = 0.25, inflation: float = 0.3
    ) -> OccupancyGrid:
        """Rasterise `world` at `resolution` (m), inflating obstacles by `inflation` (m).

        A cell is occupied when any point of its closed square lies strictly closer than
        `inflation` to an obstacle (circle, polygon, box or wall) or inside one, or closer
        than `inflation` to the bounds (or past them): every point of a free cell keeps at
        least `inflation` of clearance. So a cell whose centre has less clearance than
        `inflation` is always occupied, and none is occupied whose centre has more than that
        plus half a cell diagonal. With ``inflation = 0`` walls, of zero thickness, occupy no
        cell. A world from :meth:`World.from_occupancy` rasterises back, at the map's
        resolution with ``inflation = 0``, to exactly the map's cells.
        """
        if not isinstance(world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {type(world).__name__}")
        res = positive("resolution", resolution)
        infl = non_negative("inflation", inflation)
        inner = _core.OccupancyGrid.from_world(world._inner, res, infl)
        grid = cls.__new__(cls)
        grid._setup(inner, inner.occupied())
        return grid

    @property
    def occupied(self) -> NDArray[np.bool_]:
        """Read-only ``(rows, cols)`` bool array."""
        return self._occupied

    @property
    def resolution(self) -> float:
        """Cell edge length (m)."""
        return self._resolution

    @property
    def origin(self) -> tuple[float, float]:
        """World coordinates (m) of the outer corner of cell (0, 0)."""
        return self._origin  # type: ignore[return-value]

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        rows, cols = self._occupied.shape
        return rows, cols

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` (m) covered by the grid."""
        rows, cols = self.shape
        ox, oy = self._origin
        return (ox, ox + cols * self._resolution, oy, oy + rows * self._resolution)

    def __repr__(self) -> str:
        rows, cols = self.shape
        return (
            f"OccupancyGrid({rows} x {cols}, resolution={self._resolution}, "
            f"origin={self._origin}, {int(self._occupied.sum())} occupied)"
        )

    def world_to_cell(self, x: float, y: float) -> Cell:
        """``(row, col)`` of the cell holding world point ``(x, y)`` (m).

        Raises :class:`~trinav.errors.OutOfGridError` outside the grid.
        """
        fx, fy = finite("x", x), finite("y", y)
        cell = self._inner.world_to_cell(fx, fy)
        if cell is None:
            xmin, xmax, ymin, ymax = self.extent
            raise OutOfGridError(
                f"point ({fx}, {fy}) is outside the grid "
                f"x in [{xmin}, {xmax}), y in [{ymin}, {ymax})"
            )
        return cell

    def cell_center(self, row: int, col: int) -> tuple[float, float]:
        """World coordinates (m) of the centre of cell ``(row, col)``."""
        self._check_cell(row, col)
        return self._inner.cell_center(int(row), int(col))

    def cells_to_points(self, cells: ArrayLike) -> NDArray[np.float64]:
        """World coordinates ``(n, 2)`` of the centres of cells ``(n, 2)`` given as (row, col).

        Cells need not lie inside the grid (the formula extends it); they must be integers.
        """
        raw = np.asarray(cells)
        if raw.size and not np.issubdtype(raw.dtype, np.integer):
            raise InvalidInputError(f"cells must be integers (row, col), got dtype {raw.dtype}")
        c = raw.astype(np.int64, copy=False).reshape(-1, 2)
        ox, oy = self._origin
        res = self._resolution
        return np.column_stack((ox + (c[:, 1] + 0.5) * res, oy + (c[:, 0] + 0.5) * res))

    def is_free(self, row: int, col: int) -> bool:
        """Whether cell ``(row, col)`` is inside the grid and free."""
        rows, cols = self.shape
        return 0 <= row < rows and 0 <= col < cols and not self._occupied[row, col]

    def nearest_free(self, x: float, y: float) -> Cell | None:
        """The free cell whose centre is nearest to ``(x, y)`` (ties: lowest row, then col)."""
        return self._inner.nearest_free(finite("x", x), finite("y", y))

    def distance_field(self) -> NDArray[np.float64]:
        """Distance (m) from each cell centre to the nearest occupied cell centre.

        0 on occupied cells, ``inf`` everywhere when no cell is occupied. Exact Euclidean
        distance transform, computed once and cached (read-only).
        """
        if self._distance is None:
            d = self._inner.distance_field()
            d.setflags(write=False)
            self._distance = d
        return self._distance

    def _check_cell(self, row: int, col: int) -> None:
        rows, cols = self.shape
        if not (0 <= row < rows and 0 <= col < cols):
            raise OutOfGridError(f"cell ({row}, {col}) is outside the {rows} x {cols} grid")
