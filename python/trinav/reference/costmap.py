"""Pure-Python twin of ``rust/trinav-core/src/sensing/costmap.rs``.

The same grid, kernel, clipping, Bresenham lines and rounding, operation for operation
(``math.sin``/``math.cos``/``math.exp`` call the same C library as the core), so that the
two give the same costs bit for bit. Two deliberate differences, neither visible in a
result: the static layer's distances come from :meth:`trinav.World.distance` (the prior
map's exact geometry, not the loop under test), and every update recomputes the whole
obstacle layer's inflation (the core recomputes only around changed marks; equal by
construction, checked by the parity tests).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._core import DEFAULT_NOISE_SIGMAS, MAX_CELLS
from ..errors import InvalidInputError

LETHAL = 254
INSCRIBED = 253
MAX_DECAY = 252


def inflation_cost(d: float, radius: float, inflation_radius: float, cost_scaling: float) -> int:
    """Cost of a cell whose centre is `d` (m) from the nearest obstacle."""
    if d <= 0.0:
        return LETHAL
    if d < radius:
        return INSCRIBED
    if d <= inflation_radius:
        return math.floor(float(MAX_DECAY) * math.exp(-cost_scaling * (d - radius)))
    return 0


def cells_along(lo: float, hi: float, resolution: float) -> int:
    """Cells of `resolution` from `lo` needed to cover up to `hi` (as the core's raster)."""
    n = max(math.ceil((hi - lo) / resolution), 1)
    while n > 1 and lo + float(n - 1) * resolution >= hi:
        n -= 1
    while lo + float(n) * resolution < hi:
        n += 1
    return n


def clip(p: tuple[float, float], q: tuple[float, float], rect: tuple[float, float, float, float]):
    """``(t0, t1)`` of the part of segment ``p -> q`` inside the closed rectangle
    ``(x0, x1, y0, y1)`` (Liang-Barsky), or None."""
    dx, dy = q[0] - p[0], q[1] - p[1]
    t0, t1 = 0.0, 1.0
    for den, num in (
        (-dx, p[0] - rect[0]),
        (dx, rect[1] - p[0]),
        (-dy, p[1] - rect[2]),
        (dy, rect[3] - p[1]),
    ):
        if den == 0.0:
            if num < 0.0:
                return None
        else:
            t = num / den
            if den < 0.0:
                if t > t0:
                    t0 = t
            elif t < t1:
                t1 = t
    return (t0, t1) if t0 <= t1 else None


def bresenham(first: tuple[int, int], last: tuple[int, int]) -> list[tuple[int, int]]:
    """The cells ``(row, col)`` of the integer line from `first` to `last`, both included."""
    r, c = first
    dr, dc = abs(last[0] - r), abs(last[1] - c)
    sr = (last[0] > r) - (last[0] < r)
    sc = (last[1] > c) - (last[1] < c)
    err = dc - dr
    out = []
    while True:
        out.append((r, c))
        if (r, c) == last:
            return out
        e2 = 2 * err
        if e2 > -dr:
            err -= dr
            c += sc
        if e2 < dc:
            err += dc
            r += sr


class Costmap:
    """The twin of ``trinav._core.Costmap`` (same constructor and methods)."""

    def __init__(
        self,
        world: Any,
        radius: float,
        resolution: float,
        inflation_radius: float,
        cost_scaling: float,
        obstacle_range: float | None = None,
        range_noise_std: float = 0.0,
        noise_sigmas: float | None = None,
    ):
        self.radius = radius
        self.resolution = res = resolution
        self._infl = inflation_radius
        self._k = cost_scaling
        self._obstacle_range = math.inf if obstacle_range is None else obstacle_range
        xmin, xmax, ymin, ymax = world.bounds
        cols_f, rows_f = (xmax - xmin) / res, (ymax - ymin) / res
        if not cols_f * rows_f <= 2.0 * MAX_CELLS:  # before counting cell by cell
            raise InvalidInputError(f"resolution {res} gives more than {MAX_CELLS} cells")
        self.cols = cells_along(xmin, xmax, res)
        self.rows = cells_along(ymin, ymax, res)
        if self.rows * self.cols > MAX_CELLS:
            raise InvalidInputError(
                f"resolution {res} gives a {self.rows} x {self.cols} costmap, "
                f"more than {MAX_CELLS} cells"
            )
        self.origin = (xmin, ymin)
        extent = max(radius, inflation_radius)
        self._reach = reach = int(min(math.ceil(extent / res), max(self.rows, self.cols)))
        side = 2 * reach + 1
        self._kernel = np.zeros((side, side), dtype=np.uint8)
        for di in range(-reach, reach + 1):
            for dj in range(-reach, reach + 1):
                d = res * math.sqrt(float(di * di + dj * dj))
                self._kernel[di + reach, dj + reach] = self._cost(d)
        xs = xmin + (np.arange(self.cols) + 0.5) * res
        ys = ymin + (np.arange(self.rows) + 0.5) * res
        pts = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        dist = np.asarray(world.distance(pts)).reshape(self.rows, self.cols)
        # A return from a cell the map explains marks nothing (see the core's `known` and
        # `CostmapConfig::explained_distance`).
        sigmas = DEFAULT_NOISE_SIGMAS if noise_sigmas is None else noise_sigmas
        explained = res * math.sqrt(0.5) + sigmas * range_noise_std
        self._known = dist <= explained
        self._static = np.array(
            [[self._cost(float(d)) for d in row] for row in dist], dtype=np.uint8
        ).reshape(self.rows, self.cols)
        for x1, y1, x2, y2 in np.asarray(world.walls).tolist():
            self._wall(x1, y1, x2, y2)
        self._marked = np.zeros((self.rows, self.cols), dtype=bool)
        self._obstacle = np.zeros((self.rows, self.cols), dtype=np.uint8)
        self._master = self._static.copy()

    def _cost(self, d: float) -> int:
        return inflation_cost(d, self.radius, self._infl, self._k)

    def _wall(self, x1: float, y1: float, x2: float, y2: float) -> None:
        res, (ox, oy) = self.resolution, self.origin

        def span(lo: float, hi: float, o: float, n: int) -> range:
            a = math.floor((lo - o) / res) - 1.0
            z = math.floor((hi - o) / res) + 1.0
            if not (z >= 0.0 and a < n):
                return range(0)
            return range(int(max(a, 0.0)), int(min(z, n - 1.0)) + 1)

        for row in span(min(y1, y2), max(y1, y2), oy, self.rows):
            ya, yb = oy + float(row) * res, oy + float(row + 1) * res
            for col in span(min(x1, x2), max(x1, x2), ox, self.cols):
                xa, xb = ox + float(col) * res, ox + float(col + 1) * res
                if clip((x1, y1), (x2, y2), (xa, xb, ya, yb)) is not None:
                    self._static[row, col] = LETHAL
                    self._known[row, col] = True

    def _extent(self) -> tuple[float, float, float, float]:
        ox, oy = self.origin
        return (ox, ox + self.cols * self.resolution, oy, oy + self.rows * self.resolution)

    def _cell(self, p: tuple[float, float]) -> tuple[int, int]:
        col = math.floor((p[0] - self.origin[0]) / self.resolution)
        row = math.floor((p[1] - self.origin[1]) / self.resolution)
        return min(max(row, 0), self.rows - 1), min(max(col, 0), self.cols - 1)

    def update(
        self,
        pose: tuple[float, float, float],
        ranges: NDArray[np.float64],
        angles: NDArray[np.float64],
        range_max: float,
    ) -> bool:
        """Clear along every beam, then mark every endpoint, then re-inflate."""
        x, y, theta = pose
        extent = self._extent()
        endpoints = []
        for r, a in zip(ranges.tolist(), angles.tolist()):
            if not math.isfinite(r):
                continue
            hit = r < range_max
            length = r if hit else range_max
            heading = theta + a
            end = (x + length * math.cos(heading), y + length * math.sin(heading))
            ts = clip((x, y), end, extent)
            if ts is None:
                continue
            t0, t1 = ts
            dx, dy = end[0] - x, end[1] - y
            start_clipped, end_clipped = t0 > 0.0, t1 < 1.0
            a_pt = (x + t0 * dx, y + t0 * dy) if start_clipped else (x, y)
            b_pt = (x + t1 * dx, y + t1 * dy) if end_clipped else end
            first, last = self._cell(a_pt), self._cell(b_pt)
            line = bresenham(first, last)
            clear_last = end_clipped or not hit
            for k, cell in enumerate(line):
                at_first, at_last = k == 0, k == len(line) - 1
                if (not at_first or start_clipped) and (not at_last or clear_last):
                    self._marked[cell] = False
            if hit and r < self._obstacle_range and not end_clipped and not self._known[last]:
                endpoints.append(last)
        for cell in endpoints:
            self._marked[cell] = True
        return self.rebuild()

    def rebuild(self) -> bool:
        """Recompute every cell's cost from the layers; True when a master cost changed."""
        reach, (rows, cols) = self._reach, self._marked.shape
        obstacle = np.zeros((rows, cols), dtype=np.uint8)
        for mr, mc in np.argwhere(self._marked).tolist():
            r0, r1 = max(mr - reach, 0), min(mr + reach, rows - 1)
            c0, c1 = max(mc - reach, 0), min(mc + reach, cols - 1)
            k = self._kernel[
                r0 - mr + reach : r1 - mr + reach + 1, c0 - mc + reach : c1 - mc + reach + 1
            ]
            np.maximum(
                obstacle[r0 : r1 + 1, c0 : c1 + 1], k, out=obstacle[r0 : r1 + 1, c0 : c1 + 1]
            )
        master = np.maximum(self._static, obstacle)
        changed = not np.array_equal(master, self._master)
        self._obstacle, self._master = obstacle, master
        return changed

    def costs(self) -> NDArray[np.uint8]:
        return self._master.copy()

    def static_costs(self) -> NDArray[np.uint8]:
        return self._static.copy()

    def obstacle_costs(self) -> NDArray[np.uint8]:
        return self._obstacle.copy()

    def obstacles(self) -> NDArray[np.bool_]:
        return self._marked.copy()
