"""The static world: circular obstacles inside rectangular bounds (walls)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._validate import float_array, non_negative
from ..errors import InvalidInputError

Bounds = tuple[float, float, float, float]


class World:
    """Circles ``(x, y, r)`` (metres) inside ``bounds = (xmin, xmax, ymin, ymax)``.

    The bounds act as walls: the clearance of a point is its distance to the nearest circle
    surface or wall, negative inside a circle or outside the bounds. Geometry is exact
    (parry2d balls in the Rust core).
    """

    __slots__ = ("_circles", "_bounds", "_inner")

    def __init__(self, circles: ArrayLike | None = None, bounds: Any = (-10.0, 10.0, -10.0, 10.0)):
        if circles is None:
            circles = np.zeros((0, 3))
        arr = np.asarray(circles, dtype=object if _ragged(circles) else None)
        if arr.size == 0:
            arr = np.zeros((0, 3))
        c = float_array("circles", arr, (None, 3))
        bad = np.flatnonzero(c[:, 2] < 0)
        if bad.size:
            i = int(bad[0])
            raise InvalidInputError(f"circle {i} radius must be >= 0, got {c[i, 2]}")
        b = float_array("bounds", bounds, (4,))
        if not (b[0] < b[1] and b[2] < b[3]):
            raise InvalidInputError(
                f"bounds must satisfy xmin < xmax and ymin < ymax, got {tuple(b.tolist())}"
            )
        c = c.copy()  # never freeze the caller's array
        c.setflags(write=False)
        self._circles = c
        self._bounds: Bounds = (float(b[0]), float(b[1]), float(b[2]), float(b[3]))
        self._inner = _core.World(c, self._bounds)

    @property
    def circles(self) -> NDArray[np.float64]:
        """Read-only ``(n, 3)`` array of circles ``(x, y, r)`` in metres."""
        return self._circles

    @property
    def bounds(self) -> Bounds:
        """``(xmin, xmax, ymin, ymax)`` in metres."""
        return self._bounds

    def __len__(self) -> int:
        return len(self._circles)

    def __repr__(self) -> str:
        return f"World({len(self)} circles, bounds={self._bounds})"

    def distance(self, points: ArrayLike) -> NDArray[np.float64] | float:
        """Signed clearance (m) of a point ``(2,)`` or points ``(n, 2)``."""
        pts, single = _points(points)
        d = self._inner.distance(pts)
        return float(d[0]) if single else d

    def distance_disk(self, points: ArrayLike, radius: float) -> NDArray[np.float64] | float:
        """Signed clearance (m) of disks of `radius` (m) at a point or points; < 0 = collision."""
        r = non_negative("radius", radius)
        pts, single = _points(points)
        d = self._inner.distance_disk(pts, r)
        return float(d[0]) if single else d


def _ragged(value: Any) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (ValueError, TypeError):
        return True
    return False


def _points(points: ArrayLike) -> tuple[NDArray[np.float64], bool]:
    arr = np.asarray(points)
    if arr.ndim == 1:
        return float_array("point", arr, (2,)).reshape(1, 2), True
    return float_array("points", arr, (None, 2)), False
