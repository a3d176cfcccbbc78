"""Reference twin of ``trinav-core/src/sensing/lidar.rs``: the same ranges by brute force,
every beam against every circle and every segment (polygon edges, box sides, walls) at
once in NumPy, the bounds by where the beam leaves them. Same semantics (see
:mod:`trinav.sensing.lidar`): the first point of the beam in a closed obstacle,
``range_max`` when none is met, 0 on every beam for a sensor on a surface, inside an
obstacle or a mover, or outside the bounds."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ..planning.world import World

TAU = 2.0 * math.pi
# Beams x segments per block: bounds the memory of the broadcast arrays.
BLOCK = 1 << 20


def angles(beams: int, fov: float) -> NDArray[np.float64]:
    """Beam angles (rad) relative to the heading, with the core's operations."""
    k = np.arange(beams, dtype=np.float64)
    if fov == TAU:
        return k * TAU / beams
    return -0.5 * fov + k * fov / (beams - 1)


def _segments(world: World) -> NDArray[np.float64]:
    """Every polygon edge, box side and wall as rows ``(x1, y1, x2, y2)``."""
    rows = [np.asarray(world.walls, dtype=np.float64).reshape(-1, 4)]
    for v in world.polygons:
        v = np.asarray(v, dtype=np.float64)
        rows.append(np.column_stack((v, np.roll(v, -1, axis=0))))
    b = np.asarray(world.boxes, dtype=np.float64).reshape(-1, 4)
    x0, x1, y0, y1 = b.T
    for a, c in (
        ((x0, y0), (x1, y0)),
        ((x1, y0), (x1, y1)),
        ((x1, y1), (x0, y1)),
        ((x0, y1), (x0, y0)),
    ):
        rows.append(np.column_stack((a[0], a[1], c[0], c[1])))
    return np.concatenate(rows)


def _solid(world: World, o: NDArray[np.float64], movers: NDArray[np.float64]) -> bool:
    """Whether the sensor is on or in an obstacle, on a wall, or not strictly inside the
    bounds."""
    x, y = float(o[0]), float(o[1])
    xmin, xmax, ymin, ymax = world.bounds
    if not (xmin < x < xmax and ymin < y < ymax):
        return True
    if (np.hypot(x - movers[:, 0], y - movers[:, 1]) <= movers[:, 2]).any():
        return True
    # On or in a shape of the map: the World's own exact distance, the predicate the core
    # uses (a formula of the twin's own disagreed with it in the last bit on surfaces, and
    # for subnormal gaps the squared distance underflows to 0 in both).
    return bool(world.distance(np.array([x, y])) <= 0.0)


def _circle_hits(o, dx, dy, circles, best):
    """`best` lowered by the first hits on `circles` ``(n, 3)`` (parry's formula)."""
    if len(circles) == 0:
        return best
    ox = o[0] - circles[:, 0]
    oy = o[1] - circles[:, 1]
    a = (dx * dx + dy * dy)[:, None]
    b = dx[:, None] * ox + dy[:, None] * oy
    c = ox * ox + oy * oy - circles[:, 2] ** 2
    delta = b * b - a * c
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(delta)) / a
    ok = (delta >= 0.0) & ~((c > 0.0) & (b > 0.0)) & (t > 0.0)
    return np.minimum(best, np.where(ok, t, np.inf).min(axis=1))


def _segment_hits(o, dx, dy, segs, best):
    """`best` lowered by the first hits on the segments ``(m, 4)``."""
    ax = segs[:, 0] - o[0]
    ay = segs[:, 1] - o[1]
    ex = segs[:, 2] - segs[:, 0]
    ey = segs[:, 3] - segs[:, 1]
    den = dx[:, None] * ey - dy[:, None] * ex
    wxe = ax * ey - ay * ex
    wxd = ax * dy[:, None] - ay * dx[:, None]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = wxe / den
        s = wxd / den
    cross = (den != 0.0) & (t >= 0.0) & (s >= 0.0) & (s <= 1.0)
    hit = np.where(cross, t, np.inf)
    # On the beam's line: the nearer end ahead (the sensor is on no segment).
    on_line = (den == 0.0) & (wxd == 0.0)
    if on_line.any():
        t1 = ax * dx[:, None] + ay * dy[:, None]
        t2 = (segs[:, 2] - o[0]) * dx[:, None] + (segs[:, 3] - o[1]) * dy[:, None]
        near = np.where((t1 >= 0) & (t2 >= 0), np.minimum(t1, t2), np.inf)
        hit = np.where(on_line, near, hit)
    return np.minimum(best, hit.min(axis=1))


def scan(
    world: World,
    pose: NDArray[np.float64],
    beams: int,
    range_max: float,
    fov: float,
    movers: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The ``(beams,)`` ranges (m) from `pose` ``(x, y, theta)`` among the obstacles of
    `world` and the circles `movers` ``(m, 3)`` (inputs already validated)."""
    o = np.asarray(pose[:2], dtype=np.float64)
    movers = np.asarray(movers, dtype=np.float64).reshape(-1, 3)
    if _solid(world, o, movers):
        return np.zeros(beams)
    rel = angles(beams, fov)
    ux, uy = np.cos(rel), np.sin(rel)
    s, c = math.sin(pose[2]), math.cos(pose[2])
    dx = c * ux - s * uy
    dy = s * ux + c * uy
    xmin, xmax, ymin, ymax = world.bounds
    with np.errstate(divide="ignore", over="ignore"):
        tx = np.where(dx > 0, (xmax - o[0]) / dx, np.where(dx < 0, (xmin - o[0]) / dx, np.inf))
        ty = np.where(dy > 0, (ymax - o[1]) / dy, np.where(dy < 0, (ymin - o[1]) / dy, np.inf))
    best = np.minimum(range_max, np.minimum(tx, ty))
    circles = np.concatenate((np.asarray(world.circles).reshape(-1, 3), movers))
    step = max(1, BLOCK // beams)
    for i in range(0, len(circles), step):
        best = _circle_hits(o, dx, dy, circles[i : i + step], best)
    segs = _segments(world)
    for i in range(0, len(segs), step):
        best = _segment_hits(o, dx, dy, segs[i : i + step], best)
    return best
