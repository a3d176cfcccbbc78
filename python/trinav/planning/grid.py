"""Occupancy grids: a boolean array with a resolution and an origin, or a world rasterised
with its obstacles inflated by the robot radius (plus margin)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._validate import bool_grid, finite, integer, non_negative, point, positive, short
from ..errors import InvalidInputError, OutOfGridError
from .world import World

Cell = tuple[int, int]

MAX_CELLS: int = _core.MAX_CELLS
"""Grids with more cells than this (2**28, 16384 x 16384) are refused, by the core and by
the map readers before they decode a file."""


class GridFrame:
    """Where the cells of a grid lie: ``(rows, cols)`` cells (``_shape``) of edge
    `resolution` (m) from the outer corner `origin` (m) of cell (0, 0). Shared by the grids
    here and :class:`~trinav.sensing.costmap.Costmap`."""

    __slots__ = ()
    _shape: tuple[int, int]
    _resolution: float
    _origin: tuple[float, float]

    @property
    def resolution(self) -> float:
        """Cell edge length (m)."""
        return self._resolution

    @property
    def origin(self) -> tuple[float, float]:
        """World coordinates (m) of the outer corner of cell (0, 0)."""
        return self._origin

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return self._shape

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` (m) covered by the cells."""
        (ox, oy), (rows, cols), res = self._origin, self._shape, self._resolution
        return (ox, ox + cols * res, oy, oy + rows * res)


class OccupancyGrid(GridFrame):
    """Boolean occupancy ``occupied[row, col]`` (row = y index, col = x index).

    ``origin`` is the world coordinate (m) of the outer corner of cell ``(0, 0)``; the centre
    of cell ``(row, col)`` is ``origin + ((col + 0.5) * resolution, (row + 0.5) * resolution)``.

    A grid is immutable: it holds one copy of the cells (in the Rust core; `occupied` is a
    read-only view of it). Once planned on, it keeps the working memory of its last search
    (10 bytes per cell; about 15 after a jump point search, 2 to 7 more after one with the
    ``"bfs"`` heuristic) so that the next search on it maps no fresh memory; that memory goes
    with the grid. Grids have at most ``2**28`` cells (16384 x 16384); a larger array is
    refused before anything is copied.
    """

    __slots__ = ("_cells", "_shape", "_resolution", "_origin", "_inner", "_distance")

    def __init__(self, occupied: ArrayLike, resolution: float = 1.0, origin: Any = (0.0, 0.0)):
        occ = bool_grid("occupied", occupied, max_cells=_core.MAX_CELLS)
        res = positive("resolution", resolution)
        org = point("origin", origin)
        self._setup(_core.OccupancyGrid(occ, res, org))

    def _setup(self, inner: _core.OccupancyGrid) -> None:
        self._inner = inner
        self._cells = inner.occupied()  # a read-only view of the core's cells
        self._shape = (int(self._cells.shape[0]), int(self._cells.shape[1]))
        self._resolution = float(inner.resolution)
        ox, oy = inner.origin
        self._origin = (ox, oy)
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
        grid._setup(inner)
        return grid

    @property
    def occupied(self) -> NDArray[np.bool_]:
        """Read-only ``(rows, cols)`` bool array."""
        return self._cells

    def __repr__(self) -> str:
        rows, cols = self.shape
        return (
            f"OccupancyGrid({rows} x {cols}, resolution={self._resolution}, "
            f"origin={self._origin}, {int(self._cells.sum())} occupied)"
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
        """World coordinates (m) of the centre of cell ``(row, col)`` (integers inside the
        grid; otherwise :class:`~trinav.errors.InvalidInputError`, or
        :class:`~trinav.errors.OutOfGridError` outside)."""
        r, c = integer("row", row), integer("col", col)
        self._check_cell(r, c)
        return self._inner.cell_center(r, c)

    def cells_to_points(self, cells: ArrayLike) -> NDArray[np.float64]:
        """World coordinates ``(n, 2)`` of the centres of cells ``(n, 2)`` given as (row, col).

        Cells need not lie inside the grid (the formula extends it); they must be integers
        (int64) whose centres are finite numbers.
        """
        c = cell_array("cells", cells)
        ox, oy = self._origin
        res = self._resolution
        with np.errstate(over="ignore"):  # checked right below
            out = np.column_stack((ox + (c[:, 1] + 0.5) * res, oy + (c[:, 0] + 0.5) * res))
        if not np.isfinite(out).all():
            bad = c[np.argwhere(~np.isfinite(out))[0][0]]
            raise InvalidInputError(f"cell {tuple(int(v) for v in bad)} has no finite centre")
        return out

    def is_free(self, row: int, col: int) -> bool:
        """Whether cell ``(row, col)`` (integers) is inside the grid and free."""
        r, c = integer("row", row), integer("col", col)
        rows, cols = self.shape
        return 0 <= r < rows and 0 <= c < cols and not self._cells[r, c]

    def nearest_free(self, x: float, y: float) -> Cell | None:
        """The free cell whose centre is nearest to ``(x, y)`` (m) (ties: lowest row, then
        col), or None when no cell is free.

        Right at any distance up to ``2**53`` cells from the origin along x or y (beyond,
        a float no longer tells neighbouring cells apart, and the point is refused with
        :class:`~trinav.errors.InvalidInputError`): cells of one row or column are told
        apart exactly however far the point, any two others up to rounding (about 1e-16 of
        the point's distance times the grid's size).
        """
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


LETHAL: int = _core.INSCRIBED_COST
"""Default threshold of :class:`CostGrid`: Nav2's "inscribed" cost, so cells of 253
(inscribed), 254 (lethal) and 255 (unknown) are blocked."""


class CostGrid(GridFrame):
    """A costmap ``costs[row, col]`` of uint8 costs in Nav2's values (0 free up to 252,
    253 inscribed, 254 lethal, 255 unknown) with a resolution (m) and an origin (m) as
    :class:`OccupancyGrid`; a cell is blocked when ``cost >= lethal``.

    :func:`trinav.astar` on a cost grid finds the path cheapest for a step cost weighted by
    the costs (see there). Immutable: the costs are copied once, into the Rust core, and
    `costs` is a read-only view of them. :meth:`blocked` gives the blocked cells as an
    :class:`OccupancyGrid` for the tools of binary grids (:func:`trinav.simplify_path`).
    """

    __slots__ = ("_inner", "_cells", "_shape", "_resolution", "_origin", "_lethal", "_blocked")

    def __init__(
        self,
        costs: ArrayLike,
        resolution: float = 1.0,
        origin: Any = (0.0, 0.0),
        lethal: int = LETHAL,
    ):
        arr = cost_grid("costs", costs, max_cells=_core.MAX_CELLS)
        res = positive("resolution", resolution)
        org = point("origin", origin)
        thr = integer("lethal", lethal)
        if not 0 <= thr <= 255:
            raise InvalidInputError(f"lethal must be a cost in 0..255, got {thr}")
        self._inner = _core.CostGrid(arr, res, org, thr)
        self._cells = self._inner.costs()  # a read-only view of the core's cells
        self._shape = (int(self._cells.shape[0]), int(self._cells.shape[1]))
        self._resolution = float(self._inner.resolution)
        ox, oy = self._inner.origin
        self._origin = (ox, oy)
        self._lethal = thr
        self._blocked: OccupancyGrid | None = None

    @property
    def costs(self) -> NDArray[np.uint8]:
        """Read-only ``(rows, cols)`` uint8 array."""
        return self._cells

    @property
    def lethal(self) -> int:
        """The cost from which a cell is blocked."""
        return self._lethal

    def __repr__(self) -> str:
        rows, cols = self.shape
        return (
            f"CostGrid({rows} x {cols}, resolution={self._resolution}, origin={self._origin}, "
            f"lethal={self._lethal}, {int((self._cells >= self._lethal).sum())} blocked)"
        )

    def blocked(self) -> OccupancyGrid:
        """The blocked cells (``cost >= lethal``) as an :class:`OccupancyGrid` of the same
        resolution and origin (made once)."""
        if self._blocked is None:
            grid = OccupancyGrid.__new__(OccupancyGrid)
            grid._setup(self._inner.blocked())
            self._blocked = grid
        return self._blocked

    def world_to_cell(self, x: float, y: float) -> Cell:
        """As :meth:`OccupancyGrid.world_to_cell`."""
        return self.blocked().world_to_cell(x, y)

    def cell_center(self, row: int, col: int) -> tuple[float, float]:
        """As :meth:`OccupancyGrid.cell_center`."""
        return self.blocked().cell_center(row, col)

    def cells_to_points(self, cells: ArrayLike) -> NDArray[np.float64]:
        """As :meth:`OccupancyGrid.cells_to_points`."""
        return self.blocked().cells_to_points(cells)


def cost_grid(name: str, value: Any, max_cells: int) -> NDArray[np.uint8]:
    """A non-empty C-contiguous 2-D uint8 array; integer arrays of values 0..255 are
    accepted. The shape is checked against `max_cells` before anything is converted."""
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:  # ragged nested lists and the like
        raise InvalidInputError(f"{name} must be a 2-D array of costs 0..255: {exc}") from None
    if arr.ndim != 2:
        raise InvalidInputError(f"{name} must be a 2-D array, got shape {arr.shape}")
    if arr.size == 0:
        raise InvalidInputError(f"{name} must have at least one cell, got shape {arr.shape}")
    if arr.size > max_cells:
        raise InvalidInputError(
            f"{name} of shape {arr.shape} has {arr.size} cells, more than {max_cells}"
        )
    if arr.dtype != np.uint8:
        if arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.integer):
            raise InvalidInputError(f"{name} must be integer costs 0..255, got dtype {arr.dtype}")
        lo, hi = arr.min(), arr.max()
        if lo < 0 or hi > 255:
            raise InvalidInputError(
                f"{name} must be costs in 0..255, got values from {short(lo)} to {short(hi)}"
            )
    return np.ascontiguousarray(arr, dtype=np.uint8)


def cell_array(name: str, value: Any) -> NDArray[np.int64]:
    """Cells ``(n, 2)`` as (row, col) integers in int64 (an empty sequence is ``(0, 2)``),
    or raise :class:`~trinav.errors.InvalidInputError` naming `name`."""
    try:
        raw = np.asarray(value)
    except (ValueError, TypeError) as exc:  # ragged lists and the like
        raise InvalidInputError(f"{name} must be an (n, 2) array of integers: {exc}") from None
    if raw.size == 0 and raw.ndim == 1:
        return np.zeros((0, 2), np.int64)
    if raw.ndim != 2 or raw.shape[1] != 2:
        raise InvalidInputError(f"{name} must have shape (n, 2), got {raw.shape}")
    if raw.size and not np.issubdtype(raw.dtype, np.integer):
        raise InvalidInputError(f"{name} must be integers (row, col), got dtype {raw.dtype}")
    if raw.dtype == np.uint64 and raw.size and raw.max() > np.iinfo(np.int64).max:
        raise InvalidInputError(f"{name} must fit int64, got {short(raw.max())}")
    return np.ascontiguousarray(raw, dtype=np.int64)
