"""The static world: circles, convex polygons, axis-aligned boxes and walls inside
rectangular bounds (which act as walls too), with exact distance queries."""

from __future__ import annotations

import bisect
import math
from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._validate import (
    as_array,
    bool_grid,
    finite,
    flag,
    float_array,
    non_negative,
    point,
    positive,
    short,
)
from ..errors import InvalidInputError

Bounds = tuple[float, float, float, float]

#: The kinds of obstacle, in the order a World numbers them.
KINDS = ("circle", "polygon", "box", "wall")

__all__ = [
    "KINDS",
    "Mover",
    "MovingCircle",
    "WaypointMover",
    "World",
    "box_polygon",
    "movers_at",
]


def box_polygon(center: ArrayLike, size: ArrayLike, angle: float = 0.0) -> NDArray[np.float64]:
    """The ``(4, 2)`` vertices (m), counter-clockwise, of a rectangle of ``size = (width,
    height)`` (m) centred at ``center = (x, y)`` (m) and turned by `angle` (rad,
    counter-clockwise): a polygon for :class:`World`."""
    cx, cy = point("center", center)
    w, h = (positive(name, v) for name, v in zip(("width", "height"), _pair("size", size)))
    a = finite("angle", angle)
    c, s = math.cos(a), math.sin(a)
    half = np.array([[w, -h], [w, h], [-w, h], [-w, -h]]) / 2.0
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(half @ rot.T + (cx, cy), dtype=np.float64)


class Mover(ABC):
    """A circular obstacle moving on a known schedule, present in the simulated truth but on
    no map; time `t` is in seconds from the episode's start. Movers pass through other
    obstacles and the bounds.

    Every mover has a ``radius`` (m) and answers :meth:`at` (its circle at a time),
    :meth:`velocity_at`, the vectorised :meth:`positions` and :meth:`velocities`, and
    :attr:`resting_point` (where it stays for ever, if it comes to rest). Everything that
    takes movers (:func:`movers_at`, the lidar, the collision check, the metrics, the
    figures, scenario files) accepts any subclass: :class:`MovingCircle` (constant
    velocity) and :class:`WaypointMover` (a polyline at a constant speed).
    """

    __slots__ = ()
    radius: float

    @abstractmethod
    def positions(self, times: ArrayLike) -> NDArray[np.float64]:
        """The ``(n, 2)`` centres (m) at the ``(n,)`` `times` (s; finite, unchecked)."""

    @abstractmethod
    def velocities(self, times: ArrayLike) -> NDArray[np.float64]:
        """The ``(n, 2)`` velocities (m/s) at the ``(n,)`` `times` (s; finite, unchecked)."""

    @property
    @abstractmethod
    def resting_point(self) -> tuple[float, float] | None:
        """The centre (m) where the mover stays from some time on, or None if it never
        stops."""

    def at(self, t: float) -> NDArray[np.float64]:
        """The circle ``(x, y, r)`` (m) at time `t` (s)."""
        tt = finite("t", t)
        x, y = self.positions(np.array([tt]))[0]
        return np.array([x, y, self.radius])

    def velocity_at(self, t: float) -> NDArray[np.float64]:
        """The velocity ``(vx, vy)`` (m/s) at time `t` (s)."""
        tt = finite("t", t)
        return np.asarray(self.velocities(np.array([tt]))[0], dtype=np.float64)


@dataclass(frozen=True)
class MovingCircle(Mover):
    """A :class:`Mover` at constant velocity: its centre at time `t` (s from the episode's
    start) is ``position + velocity * t``.

    ``position`` (m), ``velocity`` (m/s) and ``radius`` (m, > 0) are checked on creation.
    """

    position: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.3

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", point("position", self.position))
        object.__setattr__(self, "velocity", point("velocity", self.velocity))
        object.__setattr__(self, "radius", positive("radius", self.radius))

    def positions(self, times: ArrayLike) -> NDArray[np.float64]:
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        return np.asarray(self.position) + np.outer(t, self.velocity)

    def at(self, t: float) -> NDArray[np.float64]:
        # The same operations as positions(), on floats: every scan asks each mover.
        tt = finite("t", t)
        (x, y), (vx, vy) = self.position, self.velocity
        return np.array([x + vx * tt, y + vy * tt, self.radius])

    def velocity_at(self, t: float) -> NDArray[np.float64]:
        finite("t", t)
        return np.array(self.velocity, dtype=np.float64)

    def velocities(self, times: ArrayLike) -> NDArray[np.float64]:
        n = np.asarray(times).reshape(-1).shape[0]
        return np.tile(np.asarray(self.velocity, dtype=np.float64), (n, 1))

    @property
    def resting_point(self) -> tuple[float, float] | None:
        return self.position if self.velocity == (0.0, 0.0) else None


@dataclass(frozen=True)
class WaypointMover(Mover):
    """A :class:`Mover` walking the polyline `waypoints` (``(k, 2)``, m, ``k >= 2``) at a
    constant `speed` (m/s, > 0).

    It waits at the first waypoint until `start_time` (s; may be negative: it set out
    before the episode began), then walks the polyline: the distance walked at time `t` is
    ``s = speed * max(0, t - start_time)`` and its centre the point at arc length `s` along
    the polyline. With ``loop=False`` it stops at the last waypoint and stays there; with
    ``loop=True`` the path is closed (last waypoint back to the first) and walked again and
    again, at arc length ``s mod L`` (``L`` the closed length). Two waypoints with
    ``loop=True`` make a patrol back and forth.

    Repeated consecutive waypoints (segments of zero length) are skipped; at least two must
    differ. The velocity is ``speed`` along the current segment, right-continuous in time:
    at a vertex it is the next segment's, at the start time already moving, at the arrival
    (``loop=False``) zero.
    """

    waypoints: tuple[tuple[float, float], ...]
    speed: float = 1.0
    radius: float = 0.3
    loop: bool = False
    start_time: float = 0.0
    _nodes: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _arc: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _lists: tuple[list[list[float]], list[float]] = field(init=False, repr=False, compare=False)

    if TYPE_CHECKING:  # the constructor takes any (k, 2) array; the field is always tuples

        def __init__(
            self,
            waypoints: ArrayLike,
            speed: float = 1.0,
            radius: float = 0.3,
            loop: bool = False,
            start_time: float = 0.0,
        ) -> None: ...

    def __post_init__(self) -> None:
        pts = float_array("waypoints", self.waypoints, (None, 2), ("x", "y"))
        if len(pts) < 2:
            raise InvalidInputError(f"waypoints must have at least 2 points, got {len(pts)}")
        if np.abs(pts).max() > 1e9:
            raise InvalidInputError("waypoints must lie within +-1e9 m")
        object.__setattr__(self, "waypoints", tuple((float(x), float(y)) for x, y in pts.tolist()))
        object.__setattr__(self, "speed", positive("speed", self.speed))
        object.__setattr__(self, "radius", positive("radius", self.radius))
        object.__setattr__(self, "loop", flag("loop", self.loop))
        object.__setattr__(self, "start_time", finite("start_time", self.start_time))
        nodes = np.vstack([pts, pts[:1]]) if self.loop else pts
        step = np.diff(nodes, axis=0)
        keep = np.concatenate([[True], (step != 0.0).any(axis=1)])
        nodes = nodes[keep]  # repeated consecutive points dropped
        if len(nodes) < 2:
            raise InvalidInputError("waypoints must hold at least two different points")
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(nodes, axis=0).T))])
        nodes.setflags(write=False)
        arc.setflags(write=False)
        object.__setattr__(self, "_nodes", nodes)
        object.__setattr__(self, "_arc", arc)
        object.__setattr__(self, "_lists", (nodes.tolist(), arc.tolist()))

    @property
    def length(self) -> float:
        """The length (m) of the path walked once (closed with ``loop=True``)."""
        return float(self._arc[-1])

    @property
    def period(self) -> float:
        """Seconds to walk the path once: ``length / speed``."""
        return self.length / self.speed

    def _where(self, times: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.intp], bool]:
        """Arc length along the path at `times`, the segment it lies on, and where the
        mover has arrived (``loop=False``, walked the whole length)."""
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        s = self.speed * np.maximum(t - self.start_time, 0.0)
        total = self._arc[-1]
        if self.loop:
            s = np.mod(s, total)
            done = np.zeros(len(s), dtype=bool)
        else:
            done = s >= total
            s = np.minimum(s, total)
        seg = np.searchsorted(self._arc, s, side="right") - 1
        seg = np.clip(seg, 0, len(self._arc) - 2)
        return s, seg, done  # type: ignore[return-value]

    def at(self, t: float) -> NDArray[np.float64]:
        # The operations of _where() and positions() on floats (the same results): every
        # scan asks each mover.
        tt = finite("t", t)
        nodes, arc = self._lists
        s = self.speed * max(tt - self.start_time, 0.0)
        total = arc[-1]
        if self.loop:
            s, done = s % total, False
        else:
            done, s = s >= total, min(s, total)
        if done:
            x, y = nodes[-1]
        else:
            seg = min(max(bisect.bisect_right(arc, s) - 1, 0), len(arc) - 2)
            (ax, ay), (bx, by) = nodes[seg], nodes[seg + 1]
            length = arc[seg + 1] - arc[seg]  # 0 for a step below the arc's rounding
            u = (s - arc[seg]) / length if length > 0.0 else 0.0
            x, y = ax + u * (bx - ax), ay + u * (by - ay)
        return np.array([x, y, self.radius])

    def positions(self, times: ArrayLike) -> NDArray[np.float64]:
        s, seg, done = self._where(times)
        a, b = self._nodes[seg], self._nodes[seg + 1]
        s0, s1 = self._arc[seg], self._arc[seg + 1]
        length = s1 - s0  # 0 for a step below the arc's rounding: then its start
        u = np.divide(s - s0, length, out=np.zeros_like(s), where=length > 0.0)[:, None]
        out = a + u * (b - a)
        out[done] = self._nodes[-1]  # exactly the last waypoint once arrived
        return out

    def velocities(self, times: ArrayLike) -> NDArray[np.float64]:
        s, seg, done = self._where(times)
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        d = self._nodes[seg + 1] - self._nodes[seg]
        v = d / np.hypot(d[:, 0], d[:, 1])[:, None] * self.speed
        v[done | (t < self.start_time)] = 0.0
        return v

    @property
    def resting_point(self) -> tuple[float, float] | None:
        return None if self.loop else self.waypoints[-1]


def movers_at(movers: Iterable[Mover], t: float) -> NDArray[np.float64]:
    """The ``(m, 3)`` circles ``(x, y, r)`` (m) of `movers` (any :class:`Mover`) at time `t`
    (s)."""
    rows = []
    for i, m in enumerate(movers):
        if not isinstance(m, Mover):
            raise InvalidInputError(
                f"movers[{i}] must be a trinav.Mover (MovingCircle, WaypointMover), "
                f"got {type(m).__name__}"
            )
        rows.append(m.at(t))
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


def _world_from_shapes(
    circles: NDArray[np.float64],
    bounds: Bounds,
    polygons: list[NDArray[np.float64]],
    boxes: NDArray[np.float64],
    walls: NDArray[np.float64],
) -> World:
    """The World of these shapes (how a pickled World is rebuilt)."""
    return World(circles, bounds, polygons=polygons, boxes=boxes, walls=walls)


class World:
    """Obstacles inside ``bounds = (xmin, xmax, ymin, ymax)`` (m).

    * ``circles``: ``(n, 3)`` rows ``(x, y, r)``;
    * ``polygons``: convex polygons, each a ``(k, 2)`` array of vertices (``k >= 3``, either
      orientation); :func:`box_polygon` makes a rotated rectangle;
    * ``boxes``: ``(n, 4)`` axis-aligned rectangles ``(xmin, xmax, ymin, ymax)`` (the form a
      grid map takes, see :meth:`from_occupancy`);
    * ``walls``: ``(n, 4)`` line segments ``(x1, y1, x2, y2)`` of zero thickness.

    The clearance of a point is its signed distance to the nearest obstacle or wall:
    negative inside a circle, polygon or box, or outside the bounds; walls never give a
    negative value. Every query is exact: it returns the same number as a scan over all
    obstacles (the Rust core's broad phase only decides which obstacles to measure; see
    ``docs/geometry.md``). Coordinates, radii and bounds must lie within +-1e9 m.

    Obstacles are numbered circles first, then polygons, boxes and walls (input order);
    where two are equally near, the one with the smaller number decides the gradient.
    """

    __slots__ = ("_circles", "_polygons", "_boxes", "_walls", "_bounds", "_inner")

    def __init__(
        self,
        circles: ArrayLike | None = None,
        bounds: Any = (-10.0, 10.0, -10.0, 10.0),
        *,
        polygons: Sequence[ArrayLike] | None = None,
        walls: ArrayLike | None = None,
        boxes: ArrayLike | None = None,
    ):
        c = _rows("circles", circles, 3)
        bad = np.flatnonzero(c[:, 2] < 0)
        if bad.size:
            i = int(bad[0])
            raise InvalidInputError(f"circle {i} radius must be >= 0, got {c[i, 2]}")
        polys = _polygons(polygons)
        w = _rows("walls", walls, 4)
        bx = _rows("boxes", boxes, 4)
        b = float_array("bounds", bounds, (4,))
        if not (b[0] < b[1] and b[2] < b[3]):
            raise InvalidInputError(
                f"bounds must satisfy xmin < xmax and ymin < ymax, got {tuple(b.tolist())}"
            )
        bounds_t: Bounds = (float(b[0]), float(b[1]), float(b[2]), float(b[3]))
        verts = np.concatenate(polys) if polys else np.zeros((0, 2))
        sizes = np.array([len(p) for p in polys], dtype=np.int64)
        inner = _core.World(c, bounds_t, np.ascontiguousarray(verts), sizes, bx, w)
        self._setup(inner, c, polys, bx, w, bounds_t)

    def _setup(
        self,
        inner: _core.World,
        circles: NDArray[np.float64],
        polygons: list[NDArray[np.float64]],
        boxes: NDArray[np.float64],
        walls: NDArray[np.float64],
        bounds: Bounds,
    ) -> None:
        for a in (circles, boxes, walls, *polygons):
            a.setflags(write=False)
        self._inner = inner
        self._circles = circles
        self._polygons = tuple(polygons)
        self._boxes = boxes
        self._walls = walls
        self._bounds = bounds

    def __reduce__(self) -> tuple[Any, ...]:
        # Pickled and deep-copied as its shapes; the core's index is rebuilt from them.
        shapes = (self._circles, self._bounds, list(self._polygons), self._boxes, self._walls)
        return (_world_from_shapes, shapes)

    @classmethod
    def from_occupancy(
        cls, occupied: ArrayLike, resolution: float = 1.0, origin: Any = (0.0, 0.0)
    ) -> World:
        """The occupied cells of a grid map as obstacles: ``occupied[row, col]`` (row = y
        index) with cell edge `resolution` (m) and the outer corner of cell (0, 0) at
        `origin` (m), as the few boxes that merge runs of cells along rows and then equal
        runs of consecutive rows; the map's extent is the bounds.

        Distances are then exact to the map's own cells, and
        ``OccupancyGrid.from_world(world, resolution, 0.0)`` gives back `occupied`.
        """
        occ = bool_grid("occupied", occupied)
        res = positive("resolution", resolution)
        org = point("origin", origin)
        inner = _core.World.from_occupancy(occ, res, org)
        world = cls.__new__(cls)
        boxes = np.ascontiguousarray(inner.boxes())
        world._setup(inner, np.zeros((0, 3)), [], boxes, np.zeros((0, 4)), inner.bounds)
        return world

    def with_shapes(
        self,
        circles: ArrayLike | None = None,
        *,
        polygons: Sequence[ArrayLike] | None = None,
        boxes: ArrayLike | None = None,
        walls: ArrayLike | None = None,
    ) -> World:
        """A new World with the same bounds holding this world's shapes and the given ones
        (appended after this world's of each kind, so this world's numbering of each kind is
        kept)."""
        c = _rows("circles", circles, 3)
        polys = _polygons(polygons)
        bx = _rows("boxes", boxes, 4)
        w = _rows("walls", walls, 4)
        if not (len(c) or polys or len(bx) or len(w)):
            return self
        return World(
            np.concatenate([self._circles, c]),
            self._bounds,
            polygons=[*self._polygons, *polys],
            boxes=np.concatenate([self._boxes, bx]),
            walls=np.concatenate([self._walls, w]),
        )

    @property
    def circles(self) -> NDArray[np.float64]:
        """Read-only ``(n, 3)`` array of circles ``(x, y, r)`` in metres."""
        return self._circles

    @property
    def polygons(self) -> list[NDArray[np.float64]]:
        """The convex polygons as given: a new list of read-only ``(k, 2)`` arrays (m)."""
        return list(self._polygons)

    @property
    def boxes(self) -> NDArray[np.float64]:
        """Read-only ``(n, 4)`` array of boxes ``(xmin, xmax, ymin, ymax)`` in metres."""
        return self._boxes

    @property
    def walls(self) -> NDArray[np.float64]:
        """Read-only ``(n, 4)`` array of walls ``(x1, y1, x2, y2)`` in metres."""
        return self._walls

    @property
    def bounds(self) -> Bounds:
        """``(xmin, xmax, ymin, ymax)`` in metres."""
        return self._bounds

    def __len__(self) -> int:
        """Number of obstacles (circles, polygons, boxes and walls)."""
        return len(self._inner)

    def __repr__(self) -> str:
        parts = [f"{len(self._circles)} circles"]
        for name, n in (
            ("polygons", len(self._polygons)),
            ("boxes", len(self._boxes)),
            ("walls", len(self._walls)),
        ):
            if n:
                parts.append(f"{n} {name}")
        return f"World({', '.join(parts)}, bounds={self._bounds})"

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

    def distance_gradient(
        self, points: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | tuple[float, NDArray[np.float64]]:
        """Signed clearance (m) and its gradient (unit vectors) at a point or points:
        ``(d (n,), g (n, 2))``, or ``(float, (2,))`` for one point.

        The gradient is that of the nearest obstacle's (or the bounds') signed distance.
        Where it has none: zero at a circle's centre; a wall's left normal on the wall;
        on the medial axis or the boundary of a box or polygon, the outward normal of the
        nearest side (the first: boxes left, right, bottom, top; polygons counter-clockwise
        from their first vertex, once made counter-clockwise); the inward normal of the
        nearest side of the bounds (left, right, bottom, top). Between equally near
        obstacles the one with the smaller number.
        """
        pts, single = _points(points)
        d, g = self._inner.distance_gradient(pts)
        if single:
            return float(d[0]), g[0]
        return d, g

    def nearest_of(
        self, points: ArrayLike, kinds: Sequence[str] = KINDS, cap: float = math.inf
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | tuple[float, NDArray[np.float64]]:
        """Signed distance (m) to the nearest obstacle of `kinds` (names from
        :data:`KINDS`), the bounds and the other kinds left out, at most `cap` (m), and its
        gradient, at a point or points: ``(d (n,), g (n, 2))``, or ``(float, (2,))`` for
        one point.

        The distance is ``min(cap, signed distance to the nearest obstacle of those
        kinds)`` (`cap` where there is none, ``inf`` without a cap); the gradient is zero
        where the cap decides, and elsewhere follows the rules of :meth:`distance_gradient`
        among those obstacles (ties to the smaller number).
        """
        names = self._kinds(kinds)
        if isinstance(cap, (bool, np.bool_)):
            raise InvalidInputError(f"cap must be a number, got {short(cap)}")
        try:
            c = float(cap)
        except (TypeError, ValueError):
            raise InvalidInputError(f"cap must be a number, got {short(cap)}") from None
        if math.isnan(c):
            raise InvalidInputError("cap must not be NaN")
        pts, single = _points(points)
        d, g = self._inner.nearest_of(pts, names, c)
        if single:
            return float(d[0]), g[0]
        return d, g

    def _nearest_of(
        self, points: NDArray[np.float64], kinds: list[str], cap: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`nearest_of` without the checks, for a solver's inner loop: `points` a
        C-contiguous float64 ``(n, 2)`` array (a non-finite point gives NaN), `kinds` a
        list of names from :data:`KINDS`, `cap` not NaN."""
        return self._inner.nearest_of(points, kinds, cap)

    @staticmethod
    def _kinds(kinds: Any) -> list[str]:
        if isinstance(kinds, str):
            kinds = (kinds,)
        try:
            names = list(kinds)
        except TypeError:
            raise InvalidInputError(
                f"kinds must be names from {KINDS}, got {short(kinds)}"
            ) from None
        for k in names:
            if not isinstance(k, str) or k not in KINDS:
                raise InvalidInputError(f"kinds must be names from {KINDS}, got {short(k)}")
        return names

    def escape_direction(self, points: ArrayLike) -> NDArray[np.float64] | None:
        """Unit vector(s) of steepest clearance increase, away from the nearest obstacle
        (any shape, or the bounds): ``(2,)`` for a point (None on a circle's centre, where
        there is none), ``(n, 2)`` for points (NaN rows there)."""
        pts, single = _points(points)
        e = self._inner.escape_direction(pts)
        if single:
            return None if np.isnan(e[0, 0]) else e[0]
        return e

    def footprint_distance(
        self, poses: ArrayLike, footprint: ArrayLike
    ) -> NDArray[np.float64] | float:
        """Signed distance (m) between a convex robot `footprint` ``(k, 2)`` (robot frame,
        m, ``k >= 3``, either orientation) placed at a pose ``(3,)`` or poses ``(n, 3)``
        ``(x, y, theta)`` and the world.

        Positive: the gap to the nearest obstacle or wall. Negative: minus the penetration
        depth of the deepest overlap (the shortest translation separating the footprint
        from that obstacle; for the bounds, how far the vertex furthest out is beyond a
        side). Exactly 0 at touching and continuous in the pose.
        """
        arr = as_array("poses", poses)
        single = arr.ndim == 1
        if single:
            p = float_array("pose", arr, (3,), ("x", "y", "theta")).reshape(1, 3)
        else:
            p = float_array("poses", arr, (None, 3), ("x", "y", "theta"))
        fp = float_array("footprint", footprint, (None, 2))
        d = self._inner.footprint_distance(p, fp)
        return float(d[0]) if single else d


def _pair(name: str, value: Any) -> tuple[float, float]:
    arr = float_array(name, value, (2,))
    return float(arr[0]), float(arr[1])


def _rows(name: str, value: Any, width: int) -> NDArray[np.float64]:
    """A private ``(n, width)`` float64 copy of `value` (None or empty: no rows)."""
    if value is None:
        return np.zeros((0, width))
    arr = np.asarray(value, dtype=object if _ragged(value) else None)
    if arr.size == 0:
        return np.zeros((0, width))
    return float_array(name, arr, (None, width)).copy()


def _polygons(value: Any) -> list[NDArray[np.float64]]:
    if value is None:
        return []
    if isinstance(value, np.ndarray) and value.ndim == 3:
        value = list(value)
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise InvalidInputError(
            f"polygons must be a list of (k, 2) arrays of vertices, got {short(value)}"
        )
    return [float_array(f"polygons[{i}]", p, (None, 2)).copy() for i, p in enumerate(value)]


def _ragged(value: Any) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (ValueError, TypeError):
        return True
    return False


def _points(points: ArrayLike) -> tuple[NDArray[np.float64], bool]:
    arr = as_array("points", points)
    if arr.ndim == 1:
        return float_array("point", arr, (2,)).reshape(1, 2), True
    return float_array("points", arr, (None, 2)), False
