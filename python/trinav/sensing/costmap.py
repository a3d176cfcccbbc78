"""A layered costmap in the manner of Nav2: a static layer from the prior map, an obstacle
layer marked at scan endpoints and cleared along each beam, and inflation of both into one
grid of ``uint8`` costs (design and numbers: ``docs/sensing.md``).

Costs, from the distance ``d`` (m) of a cell centre to the nearest obstacle and the robot
radius: :data:`LETHAL` (254) where ``d <= 0``, :data:`INSCRIBED` (253) where
``0 < d < radius`` (the robot's centre never goes there), ``floor(252 * exp(-cost_scaling *
(d - radius)))`` for ``radius <= d <= inflation_radius`` and 0 beyond. There is no "unknown"
(255): the prior map is known everywhere. The window is the full map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._validate import backend as check_backend
from .._validate import finite, float_array, integer, non_negative, positive
from .._validate import ranges as check_ranges
from ..errors import InvalidInputError, OutOfGridError
from ..planning.grid import GridFrame, OccupancyGrid
from ..planning.world import World

LETHAL = 254
"""Cost of a cell that holds an obstacle."""
INSCRIBED = 253
"""Cost of a cell whose centre is closer than the robot radius to an obstacle."""

_MAX_MAGNITUDE = 1e9  # the core's limit on coordinates (m) and range_max


@dataclass(frozen=True)
class CostmapConfig:
    """Parameters of a :class:`Costmap`."""

    resolution: float = 0.05
    """Cell edge (m)."""
    inflation_radius: float = 0.6
    """Distance (m) from an obstacle up to which costs decay from 252 (beyond the robot
    radius; below it the cost is :data:`INSCRIBED` whatever this is)."""
    cost_scaling: float = 5.0
    """Rate (1/m) of the exponential decay of the cost beyond the robot radius."""
    obstacle_range: float | None = None
    """Only returns closer than this (m) mark a cell (farther ones still clear the cells
    before them); None: every return below ``range_max`` marks."""
    noise_sigmas: float = _core.DEFAULT_NOISE_SIGMAS
    """How many standard deviations of the lidar's range noise a return may end off the
    prior map and still be explained by it (see :meth:`Costmap.explained_distance`)."""

    def __post_init__(self) -> None:
        positive("resolution", self.resolution)
        non_negative("inflation_radius", self.inflation_radius)
        non_negative("cost_scaling", self.cost_scaling)
        if self.obstacle_range is not None:
            positive("obstacle_range", self.obstacle_range)
        non_negative("noise_sigmas", self.noise_sigmas)


class Costmap(GridFrame):
    """The layered costmap of `world` (the prior map) for a robot of `radius` (m).

    * Grid: ``costs[row, col]`` (row = y index) covering the world's bounds at
      ``config.resolution``, the outer corner of cell (0, 0) at the bounds' lower corner:
      the same cells as ``OccupancyGrid.from_world(world, resolution, ...)``.
    * Static layer, built once: the cost of the exact :meth:`World.distance` of each cell
      centre (the bounds count as walls); walls, of zero thickness, also make the cells
      their segment meets :data:`LETHAL`.
    * Obstacle layer, from :meth:`update`: each scan first clears, along the integer
      Bresenham line of each beam, the marks strictly between the sensor's cell and the
      endpoint's cell (the endpoint's cell too for a miss, ``range >= range_max``), then
      marks the endpoint cell of every beam that hit (``range < range_max``, and closer
      than ``obstacle_range``), unless the prior map explains that cell (a known obstacle
      within :attr:`explained_distance` of its centre, half a cell diagonal plus
      ``config.noise_sigmas`` times the lidar's `range_noise_std` (m), or a known wall
      through it): the map's exact distances decide there, and a mark would narrow a known
      gap by up to a cell, or grow a mapped obstacle by the noise. A return off by ``e``
      along its beam ends within ``|e|`` of the surface it hit, so no return of a mapped
      surface within ``noise_sigmas`` sigma marks, at any incidence; whatever ends farther
      from the map still does. Clearing never lowers a static cost.
      Beams are clipped to the map first (what lies outside is ignored); NaN or infinite
      ranges (dropped beams) are skipped. Its distances are between cell centres.
    * Master cost: the larger of the two layers' costs. An update recomputes it only
      within the inflation reach of the cells whose mark changed.

    ``backend="python"`` runs the pure-Python twin (:mod:`trinav.reference.costmap`), with
    the same results bit for bit, for parity tests and benchmarks.
    """

    LETHAL = LETHAL
    INSCRIBED = INSCRIBED

    __slots__ = (
        "_impl",
        "_config",
        "_radius",
        "_static_lethal",
        "_resolution",
        "_origin",
        "_shape",
        "_explained",
    )

    def __init__(
        self,
        world: World,
        radius: float,
        config: CostmapConfig | None = None,
        *,
        range_noise_std: float = 0.0,
        backend: str = "rust",
    ):
        if not isinstance(world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {type(world).__name__}")
        r = non_negative("radius", radius)
        if r > _MAX_MAGNITUDE:
            raise InvalidInputError(f"radius must be at most 1e9 m, got {r}")
        cfg = CostmapConfig() if config is None else config
        if not isinstance(cfg, CostmapConfig):
            raise InvalidInputError(f"config must be a CostmapConfig, got {type(cfg).__name__}")
        sigma = non_negative("range_noise_std", range_noise_std)
        if sigma > _MAX_MAGNITUDE:
            raise InvalidInputError(f"range_noise_std must be at most 1e9 m, got {sigma}")
        args = (
            r,
            cfg.resolution,
            cfg.inflation_radius,
            cfg.cost_scaling,
            cfg.obstacle_range,
            sigma,
            float(cfg.noise_sigmas),
        )
        impl: Any
        if check_backend(backend) == "rust":
            impl = _core.Costmap(world._inner, *args)
        else:
            from ..reference.costmap import Costmap as Twin

            impl = Twin(world, *args)
        self._impl = impl
        self._config = cfg
        self._radius = r
        self._static_lethal = impl.static_costs() == LETHAL
        self._resolution = float(impl.resolution)
        self._origin = (float(impl.origin[0]), float(impl.origin[1]))
        self._shape = (int(impl.rows), int(impl.cols))
        self._explained = cfg.resolution * math.sqrt(0.5) + cfg.noise_sigmas * sigma

    def update(
        self, pose: ArrayLike, ranges: ArrayLike, angles: ArrayLike, range_max: float
    ) -> bool:
        """Take one scan: `pose` ``(x, y, theta)`` of the sensor (m, rad), `ranges` ``(B,)``
        (m; NaN or inf for a dropped beam), `angles` ``(B,)`` of the beams relative to the
        heading (rad), `range_max` (m) the sensor's range (a reading at or beyond it is a
        miss). Returns True when a master cost changed."""
        scan = _plain_scan(pose, ranges, angles, range_max)
        if scan is None:
            scan = _checked_scan(pose, ranges, angles, range_max)
        return bool(self._impl.update(*scan))

    @property
    def config(self) -> CostmapConfig:
        """The parameters."""
        return self._config

    @property
    def costs(self) -> NDArray[np.uint8]:
        """Master costs, a read-only ``(rows, cols)`` uint8 copy."""
        return _frozen(self._impl.costs())

    @property
    def static_costs(self) -> NDArray[np.uint8]:
        """Costs of the static layer alone, a read-only ``(rows, cols)`` uint8 copy."""
        return _frozen(self._impl.static_costs())

    @property
    def obstacles(self) -> NDArray[np.bool_]:
        """The obstacle layer's marked cells, a read-only ``(rows, cols)`` bool copy."""
        return _frozen(self._impl.obstacles())

    @property
    def explained_distance(self) -> float:
        """Distance (m) from a cell centre to the prior map within which a return ending in
        the cell is explained by the map and marks nothing: half the cell diagonal plus
        ``config.noise_sigmas`` times the lidar's range noise (the class docs say why)."""
        return self._explained

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """``(row, col)`` of the cell holding ``(x, y)`` (m); :class:`OutOfGridError`
        outside ``[xmin, xmax) x [ymin, ymax)``."""
        fx, fy = finite("x", x), finite("y", y)
        xmin, xmax, ymin, ymax = self.extent
        if not (xmin <= fx < xmax and ymin <= fy < ymax):
            raise OutOfGridError(
                f"point ({fx}, {fy}) is outside the costmap "
                f"x in [{xmin}, {xmax}), y in [{ymin}, {ymax})"
            )
        res, (rows, cols) = self._resolution, self._shape
        col = math.floor((fx - xmin) / res)
        row = math.floor((fy - ymin) / res)
        return min(row, rows - 1), min(col, cols - 1)

    def cell_center(self, row: int, col: int) -> tuple[float, float]:
        """World coordinates (m) of the centre of cell ``(row, col)``."""
        r, c = integer("row", row), integer("col", col)
        rows, cols = self._shape
        if not (0 <= r < rows and 0 <= c < cols):
            raise OutOfGridError(f"cell ({r}, {c}) is outside the {rows} x {cols} costmap")
        ox, oy = self._origin
        return (ox + (c + 0.5) * self._resolution, oy + (r + 0.5) * self._resolution)

    def sensed_points(self, near: ArrayLike | None = None) -> NDArray[np.float64]:
        """``(k, 2)`` centres (m) of the marked obstacle-layer cells that are not
        :data:`LETHAL` in the static layer: what the prior map lacks (row-major order; no
        cell the map explains is ever marked). With `near` ``(x, y, radius)`` (m) only the
        cells whose centre lies within `radius` of ``(x, y)``."""
        marked, lethal = self._impl.obstacles(), self._static_lethal
        (ox, oy), res = self._origin, self._resolution
        r0 = c0 = 0
        if near is not None:
            x, y, radius = float_array("near", near, (3,), ("x", "y", "radius")).tolist()
            rows, cols = marked.shape
            c0, c1 = (_clip_cell(v, ox, res, cols) for v in (x - radius, x + radius))
            r0, r1 = (_clip_cell(v, oy, res, rows) for v in (y - radius, y + radius))
            window = (slice(r0, r1 + 1), slice(c0, c1 + 1))
            marked, lethal = marked[window], lethal[window]
        # Row-major, as np.argwhere gives them; a 2-D nonzero is many times slower.
        cell_rows, cell_cols = np.divmod(np.flatnonzero(marked & ~lethal), marked.shape[1])
        pts = np.column_stack(
            (ox + (c0 + cell_cols + 0.5) * res, oy + (r0 + cell_rows + 0.5) * res)
        ).astype(np.float64)
        if near is not None:
            pts = pts[np.hypot(pts[:, 0] - x, pts[:, 1] - y) <= radius]
        return pts

    def cost_at(self, distance: float) -> int:
        """The cost (0 to 254) of a cell whose centre is `distance` (m) from the nearest
        obstacle: the layers' formula (module docs), for thresholds such as "closer than the
        robot radius plus a margin"."""
        d = finite("distance", distance)
        cfg = self._config
        if d <= 0.0:
            return LETHAL
        if d < self._radius:
            return INSCRIBED
        if d <= cfg.inflation_radius:
            return math.floor(252.0 * math.exp(-cfg.cost_scaling * (d - self._radius)))
        return 0

    def lethal(self, threshold: int = INSCRIBED) -> OccupancyGrid:
        """The cells whose master cost is at least `threshold` (1 to 254) as an
        :class:`OccupancyGrid` of the same resolution and origin."""
        t = integer("threshold", threshold)
        if not 1 <= t <= LETHAL:
            raise InvalidInputError(f"threshold must be in [1, 254], got {t}")
        return OccupancyGrid(self._impl.costs() >= t, self._resolution, self._origin)

    def __repr__(self) -> str:
        rows, cols = self._shape
        return f"Costmap({rows} x {cols} cells of {self._resolution} m, {self._config})"


_Scan = tuple[tuple[float, float, float], NDArray[np.float64], NDArray[np.float64], float]


def _plain_scan(pose: Any, ranges: Any, angles: Any, range_max: Any) -> _Scan | None:
    """The scan as it is, when it already is what the core takes (float64 C-contiguous
    arrays of one length, a pose of three floats) and passes every check of
    :func:`_checked_scan`, found in a handful of NumPy calls (that function's checks of a
    360-beam scan cost as much as the core's update); None leaves the rest, and every
    message, to it."""
    if not (
        type(ranges) is np.ndarray
        and type(angles) is np.ndarray
        and ranges.dtype == np.float64
        and angles.dtype == np.float64
        and ranges.ndim == 1
        and ranges.shape == angles.shape
        and ranges.flags.c_contiguous
        and angles.flags.c_contiguous
        and isinstance(range_max, float)
        and 0.0 < range_max <= _MAX_MAGNITUDE
    ):
        return None
    if isinstance(pose, np.ndarray) and pose.dtype == np.float64 and pose.shape == (3,):
        pose = pose.tolist()
    if not (isinstance(pose, (tuple, list)) and len(pose) == 3):
        return None
    x, y, theta = pose
    if not all(type(v) is float and abs(v) <= _MAX_MAGNITUDE for v in (x, y, theta)):
        return None
    # NaN compares False: the angle check refuses it; the range check lets it (a dropped
    # beam) through, as the checked path does.
    if not (np.abs(angles) <= _MAX_MAGNITUDE).all() or (ranges < 0.0).any():
        return None
    return (x, y, theta), ranges, angles, float(range_max)


def _checked_scan(pose: Any, ranges: Any, angles: Any, range_max: Any) -> _Scan:
    """The scan converted for the core, or :class:`InvalidInputError` naming the value."""
    p = float_array("pose", pose, (3,), ("x", "y", "theta"))
    for name, v in zip(("x", "y", "theta"), p.tolist()):
        if abs(v) > _MAX_MAGNITUDE:
            raise InvalidInputError(f"pose {name} must be within +-1e9, got {v}")
    rmax = positive("range_max", range_max)
    if rmax > _MAX_MAGNITUDE:
        raise InvalidInputError(f"range_max must be at most 1e9 m, got {rmax}")
    a = float_array("angles", angles, (None,))
    big = np.flatnonzero(np.abs(a) > _MAX_MAGNITUDE)
    if big.size:
        raise InvalidInputError(f"angle {int(big[0])} must be within +-1e9, got {a[big[0]]}")
    r = check_ranges(ranges, a.shape[0], allow_inf=True, like="angles")
    pose_t = (float(p[0]), float(p[1]), float(p[2]))
    return pose_t, r, a, rmax


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    a.setflags(write=False)
    return a


def _clip_cell(v: float, origin: float, resolution: float, n: int) -> int:
    """The index of the cell holding coordinate `v` (m) along an axis of `n` cells, clipped
    to ``0 .. n``."""
    return min(max(math.floor((v - origin) / resolution), 0), n)
