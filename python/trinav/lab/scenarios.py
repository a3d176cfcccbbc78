"""Navigation scenarios: a world, a start pose and a goal; the reference scenario; seeded
generators (random forest, corridor wall with one gap, U-shaped trap, obstacles the map
lacks, moving obstacles) and suites of them; and scenario files.

Scenario files are YAML (``.yaml``, ``.yml``) or JSON (``.json``), chosen by extension::

    name: seed
    start: [0.0, 0.0, 1.5707963267948966]   # x, y (m), heading theta (rad)
    goal: [9.0, 10.0]                         # x, y (m)
    world:
      bounds: [-3.0, 20.0, -3.0, 14.0]        # xmin, xmax, ymin, ymax (m)
      circles:                                # x, y, r (m); may be empty: []
      - [1.2, 10.8, 0.6]
      - [16.8, 1.2, 0.7]
    robot_radius: 0.3                         # optional (m)

:func:`load` validates everything and raises :class:`~trinav.errors.ScenarioError` naming
the file and the field (``world.circles[3][2]``): missing or unknown fields, wrong types,
NaN or infinite numbers, negative radii, bad bounds, a start or goal outside the bounds, or
a start or goal where the robot disk (``robot_radius``, 0 when absent) overlaps a circle or
crosses a wall. Floats round-trip exactly through both formats.

The generators are deterministic for a seed (NumPy's PCG64 seeded with ``[seed, attempt]``)
and guarantee, for the ``robot_radius`` they are given:

* the start and goal are free with a margin: ``world.distance(p) >= robot_radius + margin``
  (circles and walls, exact geometry);
* a path exists: :func:`~trinav.planning.astar` succeeds on
  ``OccupancyGrid.from_world(world, resolution, robot_radius + plan_margin)``, so also on the
  grid inflated by the robot radius alone (more inflation only occupies more cells).
  ``plan_margin`` defaults to 0.05 m, the navigator's default extra inflation. In the
  scenarios with obstacles the map lacks (:func:`unmapped_forest`, :func:`unmapped_walls`)
  that holds both on the map and on the truth (``Scenario.truth``), and the start and goal
  are free in the truth.

An attempt that fails either check is redrawn from the next derived seed; after
``max_attempts`` failures the generator raises :class:`~trinav.errors.ScenarioError`.

Arguments are bounded before anything is allocated (:class:`~trinav.errors.InvalidInputError`
beyond): at most :data:`MAX_OBSTACLES` obstacles per scenario, :data:`MAX_ATTEMPTS`
attempts, :data:`MAX_GRID_CELLS` cells in the path check's grid, :data:`MAX_SUITE_N` seeds
per parameter of a suite.
"""

from __future__ import annotations

import json
import math
import numbers
import re
from os import PathLike
from pathlib import Path as FsPath
from typing import Any, Callable, Union

import numpy as np
from numpy.typing import NDArray

from .._validate import finite, non_negative, positive
from .._validate import short as _short
from ..errors import InvalidInputError, NoPathError, ScenarioError
from ..planning.astar import astar
from ..planning.grid import OccupancyGrid
from ..planning.simplify import simplify_path
from ..planning.world import Mover, MovingCircle, WaypointMover, World, box_polygon
from ..sim.scenario import Scenario, _robot_radius, from_dict, to_dict, validate
from . import _bounded
from ._bounded import _yaml

__all__ = [
    "Scenario",
    "ScenarioError",
    "seed",
    "random_forest",
    "corridor_gap",
    "u_trap",
    "box_field",
    "rooms",
    "unmapped_forest",
    "unmapped_walls",
    "UNMAPPED_WALL_SHAPES",
    "crossing",
    "head_on",
    "overtaking",
    "crowd",
    "MOVER_KINDS",
    "suite",
    "validate",
    "has_path",
    "to_dict",
    "from_dict",
    "save",
    "load",
    "scenario_from",
    "is_map_file",
    "SEED_CIRCLES",
    "SEED_BOUNDS",
    "MAX_OBSTACLES",
    "MAX_ATTEMPTS",
    "MAX_GRID_CELLS",
    "MAX_SUITE_N",
    "MAX_FILE_BYTES",
    "MAX_DEPTH",
    "MAX_NODES",
]

#: The 25 circular obstacles ``(x, y, r)`` (m) of the reference scenario.
SEED_CIRCLES = np.array(
    [
        (1.2, 10.8, 0.6),
        (16.8, 1.2, 0.7),
        (2.5, 2.5, 0.5),
        (15.5, 10.5, 0.6),
        (1.0, 6.0, 0.7),
        (17.0, 6.0, 0.6),
        (4.0, 11.0, 0.5),
        (14.0, 1.0, 0.7),
        (3.0, 8.5, 0.6),
        (15.0, 3.5, 0.5),
        (8.0, 1.5, 0.7),
        (10.0, 10.5, 0.6),
        (1.5, 3.5, 0.5),
        (16.5, 8.5, 0.7),
        (5.5, 5.0, 0.6),
        (12.5, 7.0, 0.5),
        (9.0, 8.0, 0.7),
        (9.0, 4.0, 0.6),
        (3.5, 6.5, 0.5),
        (14.5, 5.5, 0.7),
        (7.0, 9.0, 0.6),
        (11.0, 3.0, 0.5),
        (6.0, 2.0, 0.7),
        (12.0, 9.0, 0.6),
        (8.5, 6.0, 0.5),
    ],
    dtype=np.float64,
)
SEED_BOUNDS = (-3.0, 20.0, -3.0, 14.0)

#: Defaults shared by the generators.
DEFAULT_MARGIN = 0.2
DEFAULT_PLAN_MARGIN = 0.05
DEFAULT_RESOLUTION = 0.25
DEFAULT_MAX_ATTEMPTS = 100

#: Bounds on what a generator may be asked for, checked before anything is allocated: the
#: obstacles of one scenario, the attempts of one generator call, the grid cells of the
#: path check (``OccupancyGrid.from_world`` at `resolution`; A* keeps about 10 bytes a
#: cell), and the seeds per parameter of :func:`suite`.
MAX_OBSTACLES = 100_000
MAX_ATTEMPTS = 1000
MAX_GRID_CELLS = 2**22
MAX_SUITE_N = 1000

#: Parameters :func:`suite` varies (each combined with seeds ``seed .. seed + n - 1``).
SUITE_FOREST_DENSITIES = (0.05, 0.1, 0.2)
SUITE_GAP_WIDTHS = (1.0, 1.5, 2.5)
SUITE_UTRAP_SHAPES = ((3.0, 3.0), (4.0, 3.0), (5.0, 4.0))  # (depth, width)
SUITE_BOX_DENSITIES = (0.03, 0.06, 0.1)
SUITE_ROOM_GRIDS = ((2, 2), (2, 3), (3, 3))  # (rows, cols) of rooms
SUITE_UNMAPPED_DENSITIES = (0.05, 0.1)
SUITE_KINDS = (
    "forest", "gap", "utrap", "boxes", "rooms", "all", "shapes", "unmapped", "movers"
)  # fmt: skip

#: Seeds are below 2**32: NumPy splits larger integers into 32-bit words, so ``[2**32, t]``
#: would seed like ``[0, 1, t]``, and two seeds could draw the same scenario.
SEED_LIMIT = 2**32

#: Largest tilt (rad) of a U-trap's axis from +x.
UTRAP_MAX_TILT = math.radians(20.0)


def seed(**overrides: Any) -> Scenario:
    """The reference scenario: start (0, 0) heading pi/2, goal (9, 10), 25 circles, bounds
    x in [-3, 20], y in [-3, 14]."""
    params: dict[str, Any] = dict(
        world=World(SEED_CIRCLES, SEED_BOUNDS),
        start=(0.0, 0.0, math.pi / 2),
        goal=(9.0, 10.0),
        name="seed",
    )
    params.update(overrides)
    return Scenario(**params)


# --- checks -----------------------------------------------------------------------------------


def has_path(
    scenario: Scenario,
    robot_radius: float | None = None,
    *,
    inflation: float | None = None,
    resolution: float = DEFAULT_RESOLUTION,
    snap: bool = False,
    truth: bool = False,
) -> bool:
    """Whether :func:`~trinav.planning.astar` finds a path from start to goal on
    ``OccupancyGrid.from_world(world, resolution, inflation)``; `inflation` defaults to
    `robot_radius`, which defaults to ``scenario.robot_radius`` or 0. A start or goal in an
    occupied cell counts as no path unless `snap` (then A* starts from the nearest free
    cell, as ``astar(..., snap=True)``); one outside the grid always does. With `truth`,
    on the world as it is (:attr:`Scenario.truth`: the map and the obstacles it lacks)."""
    if not isinstance(scenario, Scenario):
        raise InvalidInputError(f"scenario must be a trinav.Scenario, got {type(scenario)}")
    infl = (
        _robot_radius(scenario, robot_radius)
        if inflation is None
        else non_negative("inflation", inflation)
    )
    world = scenario.truth if truth else scenario.world
    grid = OccupancyGrid.from_world(world, resolution, infl)
    try:
        astar(grid, scenario.start_xy, scenario.goal, snap=bool(snap))
    except (NoPathError, InvalidInputError):  # incl. OccupiedCellError, OutOfGridError
        return False
    return True


# --- generators -------------------------------------------------------------------------------


def random_forest(
    density: float = 0.1,
    seed: int = 0,
    size: Any = (20, 15),
    radius_range: Any = (0.2, 0.6),
    robot_radius: float = 0.3,
    *,
    margin: float = DEFAULT_MARGIN,
    plan_margin: float = DEFAULT_PLAN_MARGIN,
    resolution: float = DEFAULT_RESOLUTION,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
) -> Scenario:
    """Circles scattered uniformly over a ``size = (width, height)`` (m) map.

    `density` is the number of circles per square metre of map: the forest has exactly
    ``round(density * width * height)`` circles (0.1 on 20 x 15 m: 30 circles). Centres are
    uniform over the bounds ``(0, width, 0, height)`` (circles may overlap each other and the
    walls), radii uniform in `radius_range` (m). Circles that would come within
    ``robot_radius + margin`` of the start or goal are redrawn. The start is
    ``robot_radius + margin + 0.5`` from the left wall, the goal as far from the right one,
    both at uniform heights; the start heads at the goal.
    """
    s = _seed(seed)
    dens = non_negative("density", density)
    w, h = _size(size)
    lo, hi = _range("radius_range", radius_range)
    rr, clear, common = _common(robot_radius, margin, plan_margin, resolution, max_attempts)
    _grid_cells(w, h, common[1])
    edge, n = _field(dens, w, h, clear)
    name = f"forest_density{dens:g}_size{w:g}x{h:g}_radius{lo:g}-{hi:g}_robot{rr:g}_seed{s}"

    def build(rng: np.random.Generator) -> Scenario | None:
        start, goal = _ends(rng, w, h, edge)
        chunks, total = [], 0
        batch = max(n, 16)
        for _ in range(100):
            if total >= n:
                break
            cand = np.column_stack(
                (rng.uniform(0, w, batch), rng.uniform(0, h, batch), rng.uniform(lo, hi, batch))
            )
            ok = _clear_of(cand, start, goal, clear)
            chunks.append(cand[ok])
            total += int(ok.sum())
        if total < n:
            return None
        circles = np.concatenate(chunks)[:n] if chunks else np.zeros((0, 3))
        return _placed(World(circles, (0.0, w, 0.0, h)), start, goal, name, rr)

    return _generate(name, s, build, clear, common)


def corridor_gap(
    gap_width: float = 1.0,
    seed: int = 0,
    size: Any = (20, 15),
    wall_radius: float = 0.4,
    robot_radius: float = 0.3,
    *,
    margin: float = DEFAULT_MARGIN,
    plan_margin: float = DEFAULT_PLAN_MARGIN,
    resolution: float = DEFAULT_RESOLUTION,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
) -> Scenario:
    """A wall of circles across a ``size = (width, height)`` (m) map with one gap; the
    start on the left of it, the goal on the right.

    The wall is vertical at a uniform x in the middle fifth of the map: circles of
    `wall_radius` (m) with centres `wall_radius` apart (so they overlap and leak nowhere),
    running from the bottom wall to the top wall. `gap_width` (m) is the clear opening:
    the distance between the surfaces of the two circles flanking the gap, whose centre is
    at a uniform height at least ``gap_width / 2 + 1`` from the walls. Start and goal are
    placed as in :func:`random_forest`.
    """
    s = _seed(seed)
    g = positive("gap_width", gap_width)
    w, h = _size(size)
    rc = positive("wall_radius", wall_radius)
    rr, clear, common = _common(robot_radius, margin, plan_margin, resolution, max_attempts)
    _grid_cells(w, h, common[1])
    _need(g > 2 * rr, f"gap_width {g} must exceed 2 * robot_radius = {2 * rr}")
    edge = clear + 0.5
    _need(w > 2 * edge + 2 * rc and h > g + 2.0, f"size {(w, h)} too small for the gap")
    # At most ceil(y0 / rc) + ceil((h - y1) / rc) + 2 circles, y1 - y0 > 0 (see build).
    _obstacles(h / rc + 4.0, f"wall_radius {rc:g} over a {h:g} m high map")
    name = f"gap_width{g:g}_size{w:g}x{h:g}_wall{rc:g}_robot{rr:g}_seed{s}"

    def build(rng: np.random.Generator) -> Scenario | None:
        wx = rng.uniform(0.4 * w, 0.6 * w)
        gy = rng.uniform(g / 2 + 1.0, h - g / 2 - 1.0)
        start, goal = _ends(rng, w, h, edge)
        y0 = gy - g / 2 - rc  # centre of the circle just below the gap
        y1 = gy + g / 2 + rc  # ... and just above it
        below = y0 - rc * np.arange(math.ceil(y0 / rc) + 1)
        above = y1 + rc * np.arange(math.ceil((h - y1) / rc) + 1)
        ys = np.concatenate((below[::-1], above))
        circles = np.column_stack((np.full_like(ys, wx), ys, np.full_like(ys, rc)))
        return _placed(World(circles, (0.0, w, 0.0, h)), start, goal, name, rr)

    return _generate(name, s, build, clear, common)


def u_trap(
    seed: int = 0,
    depth: float = 4.0,
    width: float = 3.0,
    size: Any = (20, 15),
    wall_radius: float = 0.3,
    robot_radius: float = 0.3,
    *,
    margin: float = DEFAULT_MARGIN,
    plan_margin: float = DEFAULT_PLAN_MARGIN,
    resolution: float = DEFAULT_RESOLUTION,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
) -> Scenario:
    """A U of circles whose closed end faces the goal, with the start inside it.

    In the U's own frame (u along its axis, from the opening towards the closed end and the
    goal; w across) the inside is ``0 <= u <= depth``, ``|w| <= width / 2`` (m): the arms are
    circles of `wall_radius` centred on ``w = +-(width / 2 + wall_radius)`` for
    ``0 <= u <= depth + wall_radius``, the closed end circles centred on
    ``u = depth + wall_radius``; neighbours are at most `wall_radius` apart (they overlap).
    `width` and `depth` are thus the clear inner width and depth. The axis is tilted by up to
    20 degrees from +x, the opening centre placed in the left part of the map, the start at
    ``u`` in ``[depth / 2, depth - robot_radius - margin]`` near the axis heading at the goal,
    the goal 2 to 5 m beyond the closed end. The straight line from start to goal crosses
    the closed end: heading straight for the goal traps the robot; the way out is back
    through the opening and around an arm.
    """
    s = _seed(seed)
    d = positive("depth", depth)
    wd = positive("width", width)
    w, h = _size(size)
    rc = positive("wall_radius", wall_radius)
    rr, clear, common = _common(robot_radius, margin, plan_margin, resolution, max_attempts)
    _need(wd > 2 * clear, f"width {wd} must exceed 2 * (robot_radius + margin) = {2 * clear}")
    _need(d > 2 * clear, f"depth {d} must exceed 2 * (robot_radius + margin) = {2 * clear}")
    _grid_cells(w, h, common[1])
    # The nb + 2 * (na - 1) circles below.
    _obstacles(
        (wd + 2 * rc) / rc + 2 * (d + rc) / rc + 5.0,
        f"depth {d:g} and width {wd:g} with wall_radius {rc:g}",
    )
    name = f"utrap_depth{d:g}_width{wd:g}_size{w:g}x{h:g}_wall{rc:g}_robot{rr:g}_seed{s}"

    half = wd / 2 + rc
    nb = math.ceil(2 * half / rc) + 1
    na = math.ceil((d + rc) / rc) + 1
    base = np.column_stack((np.full(nb, d + rc), np.linspace(-half, half, nb)))
    arm_u = np.linspace(d + rc, 0.0, na)[1:]
    arms = np.concatenate(
        (
            np.column_stack((arm_u, np.full(na - 1, -half))),
            np.column_stack((arm_u, np.full(na - 1, half))),
        )
    )
    local = np.concatenate((base, arms))  # (u, w) of every centre

    def build(rng: np.random.Generator) -> Scenario | None:
        phi = rng.uniform(-UTRAP_MAX_TILT, UTRAP_MAX_TILT)
        ox = rng.uniform(0.2 * w, 0.35 * w)
        oy = rng.uniform(0.35 * h, 0.65 * h)
        su = rng.uniform(d / 2, d - clear)
        sw = rng.uniform(-0.5, 0.5) * max(0.0, wd / 2 - clear)
        gu = d + 2 * rc + rng.uniform(2.0, 5.0)
        gw = rng.uniform(-0.25, 0.25) * wd
        a = np.array([math.cos(phi), math.sin(phi)])
        nrm = np.array([-math.sin(phi), math.cos(phi)])
        o = np.array([ox, oy])

        def world_xy(uw: NDArray[np.float64]) -> NDArray[np.float64]:
            return o + np.outer(uw[..., 0], a) + np.outer(uw[..., 1], nrm)

        centres = world_xy(local)
        if not (
            (centres[:, 0] >= 0).all()
            and (centres[:, 0] <= w).all()
            and (centres[:, 1] >= 0).all()
            and (centres[:, 1] <= h).all()
        ):
            return None
        circles = np.column_stack((centres, np.full(len(centres), rc)))
        start, goal = world_xy(np.array([[su, sw], [gu, gw]]))
        return _placed(World(circles, (0.0, w, 0.0, h)), start, goal, name, rr)

    return _generate(name, s, build, clear, common)


def box_field(
    density: float = 0.05,
    seed: int = 0,
    size: Any = (20, 15),
    side_range: Any = (0.4, 1.4),
    robot_radius: float = 0.3,
    *,
    margin: float = DEFAULT_MARGIN,
    plan_margin: float = DEFAULT_PLAN_MARGIN,
    resolution: float = DEFAULT_RESOLUTION,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
) -> Scenario:
    """Rectangles (convex polygons) at uniform positions and angles over a ``size = (width,
    height)`` (m) map: ``round(density * width * height)`` of them, each side uniform in
    `side_range` (m). Boxes whose circumscribed circle would come within ``robot_radius +
    margin`` of the start or goal are redrawn; start and goal are placed as in
    :func:`random_forest`.
    """
    s = _seed(seed)
    dens = non_negative("density", density)
    w, h = _size(size)
    lo, hi = _range("side_range", side_range)
    rr, clear, common = _common(robot_radius, margin, plan_margin, resolution, max_attempts)
    _grid_cells(w, h, common[1])
    edge, n = _field(dens, w, h, clear)
    name = f"boxes_density{dens:g}_size{w:g}x{h:g}_side{lo:g}-{hi:g}_robot{rr:g}_seed{s}"

    def build(rng: np.random.Generator) -> Scenario | None:
        start, goal = _ends(rng, w, h, edge)
        (sx, sy), (gx, gy) = start, goal
        boxes: list[NDArray[np.float64]] = []
        for _ in range(100 * max(n, 1)):
            if len(boxes) >= n:
                break
            cx, cy = rng.uniform(0, w), rng.uniform(0, h)
            sides = rng.uniform(lo, hi, 2)
            angle = rng.uniform(-math.pi, math.pi)
            reach = 0.5 * math.hypot(*sides)
            if min(math.hypot(cx - sx, cy - sy), math.hypot(cx - gx, cy - gy)) - reach < clear:
                continue
            boxes.append(box_polygon((cx, cy), sides, angle))
        if len(boxes) < n:
            return None
        world = World(None, (0.0, w, 0.0, h), polygons=boxes)
        return _placed(world, start, goal, name, rr)

    return _generate(name, s, build, clear, common)


def rooms(
    seed: int = 0,
    grid: Any = (2, 3),
    room_size: Any = (5.0, 4.0),
    door_width: float = 1.2,
    wall_thickness: float = 0.15,
    robot_radius: float = 0.3,
    *,
    margin: float = DEFAULT_MARGIN,
    plan_margin: float = DEFAULT_PLAN_MARGIN,
    resolution: float = DEFAULT_RESOLUTION,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
) -> Scenario:
    """A floor plan: ``grid = (rows, cols)`` rooms of ``room_size = (width, height)`` (m)
    separated by walls of `wall_thickness` (m, axis-aligned boxes), the outer walls being the
    bounds. Every wall between two neighbouring rooms has one door of `door_width` (m) at a
    uniform place along it (at least a wall thickness from its ends). The default door
    leaves a 0.3 m robot (with the navigator's 0.05 m margin) at least two cells of its
    0.25 m grid to plan through. The start is in the
    bottom left room, the goal in the top right one, each at a uniform point at least
    ``robot_radius + margin`` from the walls.
    """
    s = _seed(seed)
    rows, cols = (
        _count(v, name, 100) for v, name in zip(_pair_ints(grid), ("grid rows", "grid cols"))
    )
    rw, rh = _size(room_size)
    door = positive("door_width", door_width)
    t = positive("wall_thickness", wall_thickness)
    rr, clear, common = _common(robot_radius, margin, plan_margin, resolution, max_attempts)
    w, h = cols * rw, rows * rh
    _grid_cells(w, h, common[1])
    _need(door + 2 * t <= min(rw, rh), f"door_width {door} does not fit in a {rw} x {rh} m room")
    _need(min(rw, rh) > 2 * clear + t, f"rooms of {rw} x {rh} m are too small for the robot")
    _obstacles(2.0 * rows * cols * 2, "the walls")
    name = f"rooms_{rows}x{cols}_room{rw:g}x{rh:g}_door{door:g}_robot{rr:g}_seed{s}"

    def build(rng: np.random.Generator) -> Scenario | None:
        boxes = []
        # Vertical walls between columns: x = c * rw, one door per room row.
        for c in range(1, cols):
            x = c * rw
            for r in range(rows):
                y0, y1 = r * rh, (r + 1) * rh
                d = rng.uniform(y0 + t, y1 - t - door)
                boxes += [(x - t / 2, x + t / 2, y0, d), (x - t / 2, x + t / 2, d + door, y1)]
        # Horizontal walls between rows: y = r * rh, one door per room column.
        for r in range(1, rows):
            y = r * rh
            for c in range(cols):
                x0, x1 = c * rw, (c + 1) * rw
                d = rng.uniform(x0 + t, x1 - t - door)
                boxes += [(x0, d, y - t / 2, y + t / 2), (d + door, x1, y - t / 2, y + t / 2)]
        inset = clear + t
        start = (rng.uniform(inset, rw - inset), rng.uniform(inset, rh - inset))
        goal = (w - rw + rng.uniform(inset, rw - inset), h - rh + rng.uniform(inset, rh - inset))
        box_array = np.array(boxes, dtype=np.float64).reshape(-1, 4)
        world = World(None, (0.0, w, 0.0, h), boxes=box_array)
        return _placed(world, start, goal, name, rr)

    return _generate(name, s, build, clear, common)


def _pair_ints(value: Any) -> tuple[Any, Any]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise InvalidInputError(f"grid must be a pair of integers, got {_short(value)}") from None
    return a, b


def unmapped_forest(
    density: float = 0.08,
    seed: int = 0,
    size: Any = (20, 15),
    radius_range: Any = (0.2, 0.6),
    robot_radius: float = 0.3,
    *,
    hidden: float = 0.3,
    blockers: int = 3,
    margin: float = DEFAULT_MARGIN,
    plan_margin: float = DEFAULT_PLAN_MARGIN,
    resolution: float = DEFAULT_RESOLUTION,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
) -> Scenario:
    """A :func:`random_forest` of which the map shows only part: a share `hidden` of its
    circles (uniformly chosen) is left off the map, and `blockers` more circles, also
    unmapped, sit on the path A* plans on the map (simplified; at 30 % to 80 % of its
    length), so a robot that trusts the map drives into them. Radii uniform in
    `radius_range` (m)."""
    s = _seed(seed)
    share = finite("hidden", hidden)
    _need(0.0 <= share <= 1.0, f"hidden must be in [0, 1], got {share}")
    nb = 0 if blockers == 0 else _count(blockers, "blockers", 100)
    lo, hi = _range("radius_range", radius_range)
    rr, clear, common = _common(robot_radius, margin, plan_margin, resolution, max_attempts)
    infl, res = common[0], common[1]
    base = random_forest(
        density,
        s,
        size,
        radius_range,
        robot_radius,
        margin=margin,
        plan_margin=plan_margin,
        resolution=resolution,
        max_attempts=max_attempts,
    )
    name = base.name.replace("forest_", "unmapped_forest_", 1) + f"_hidden{share:g}_blockers{nb}"

    def build(rng: np.random.Generator) -> Scenario | None:
        c = base.world.circles
        off = rng.random(len(c)) < share
        world = World(c[~off], base.world.bounds)
        try:  # the route a robot that trusts the map takes
            grid = OccupancyGrid.from_world(world, res, infl)
            route = simplify_path(astar(grid, base.start_xy, base.goal), grid).points
        except NoPathError:
            return None
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route, axis=0).T))])
        at = rng.uniform(0.3, 0.8, nb) * along[-1]
        pts = np.column_stack(
            [np.interp(at, along, route[:, 0]), np.interp(at, along, route[:, 1])]
        )
        block = np.column_stack([pts, rng.uniform(lo, hi, nb)])
        unknown = np.concatenate([c[off], block])
        return Scenario(world, base.start, base.goal, name=name, robot=base.robot, unknown=unknown)

    return _generate(name, s, build, clear, common)


#: Shapes of :func:`unmapped_walls`.
UNMAPPED_WALL_SHAPES = ("wall", "pocket")


def unmapped_walls(
    seed: int = 0,
    shape: str = "wall",
    size: Any = (20, 12),
    robot_radius: float = 0.3,
    *,
    density: float = 0.03,
    margin: float = DEFAULT_MARGIN,
    plan_margin: float = DEFAULT_PLAN_MARGIN,
    resolution: float = DEFAULT_RESOLUTION,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
) -> Scenario:
    """A sparse mapped forest (`density` circles of radius 0.2 to 0.5 m per m^2) with
    unmapped walls (segments of zero thickness) across the way from start (left) to goal
    (right) that force a detour the map does not show.

    ``shape="wall"``: one wall at a uniform x in the middle fifth, from the bottom or the
    top bound (uniformly) to 3 m short of the other, the start and goal at heights it
    covers. ``shape="pocket"``: a U of three walls (a 4 m back, 2.5 m arms) across the line
    from start to goal, open towards the start: a robot that trusts the map drives in.
    """
    s = _seed(seed)
    if not isinstance(shape, str) or shape not in UNMAPPED_WALL_SHAPES:
        raise InvalidInputError(f"shape must be one of {UNMAPPED_WALL_SHAPES}, got {_short(shape)}")
    w, h = _size(size)
    dens = non_negative("density", density)
    rr, clear, common = _common(robot_radius, margin, plan_margin, resolution, max_attempts)
    _grid_cells(w, h, common[1])
    edge = clear + 0.5
    _need(w > 2 * edge + 6.0 and h > 2 * edge + 4.5, f"size {(w, h)} too small for the walls")
    n = _per_area(dens, w, h)
    name = f"unmapped_{shape}_size{w:g}x{h:g}_density{dens:g}_robot{rr:g}_seed{s}"

    def build(rng: np.random.Generator) -> Scenario | None:
        wx = rng.uniform(0.4 * w, 0.6 * w)
        if shape == "wall":
            sy, gy = rng.uniform(edge, h - 3.0 - edge, size=2)
            walls = np.array([[wx, 0.0, wx, h - 3.0]])
            if rng.random() < 0.5:  # from the top instead
                sy, gy = h - sy, h - gy
                walls = np.array([[wx, h, wx, 3.0]])
        else:
            sy = gy = rng.uniform(2.0 + edge, h - 2.0 - edge)
            y0, y1, arm = sy - 2.0, sy + 2.0, 2.5
            walls = np.array([[wx, y0, wx, y1], [wx - arm, y0, wx, y0], [wx - arm, y1, wx, y1]])
        sx, gx = edge, w - edge
        circles = np.column_stack(
            (rng.uniform(0, w, n), rng.uniform(0, h, n), rng.uniform(0.2, 0.5, n))
        )
        # Keep the mapped circles off the start, the goal and the walls (so the detour
        # exists).
        keep = _clear_of(circles, (sx, sy), (gx, gy), clear)
        keep &= np.abs(circles[:, 0] - wx) - circles[:, 2] > 3.0
        world = World(circles[keep], (0.0, w, 0.0, h))
        unknown = World(None, (0.0, w, 0.0, h), walls=walls)
        return _placed(world, (sx, sy), (gx, gy), name, rr, unknown=unknown)

    return _generate(name, s, build, clear, common)


# --- moving obstacles -------------------------------------------------------------------------

#: Defaults of the mover generators: the speed (m/s) a robot is assumed to drive at when a
#: mover is timed to meet it (about the default stack's mean speed over 10 m of open
#: floor, start-up included), the movers' speeds (m/s) and radii (m), the map.
MOVER_NOMINAL_SPEED = 0.6
MOVER_SPEED_RANGE = (0.2, 0.6)
MOVER_RADIUS_RANGE = (0.25, 0.45)
MOVER_SIZE = (12, 12)
#: No mover comes within ``robot_radius + margin`` of the start during the first this many
#: seconds (a robot at rest there could not get out of the way).
MOVER_START_FREE_TIME = 3.0
#: Largest angle (rad) between a crossing mover's heading and the normal of the robot's line.
CROSSING_MAX_ANGLE = math.radians(20.0)


def crossing(
    seed: int = 0, size: Any = MOVER_SIZE, robot_radius: float = 0.3, **options: Any
) -> Scenario:
    """A mover crossing the robot's way from the side: the robot starts at the left and its
    goal is at the right (heights within 1 m of the middle); a :class:`MovingCircle` moves
    across the straight start-goal line (its heading within :data:`CROSSING_MAX_ANGLE` of
    the line's normal, from either side) and is there, at a uniform 40 % to 60 % of the line,
    when a robot driving the line at `nominal_speed` (m/s) from time 0 would be. Its speed is
    uniform in `speed_range` (m/s) as far as its start lies inside the bounds and at least
    2 m from the meeting point; its radius uniform in `radius_range` (m).

    Options (keywords) of every mover generator: `nominal_speed`, `speed_range`,
    `radius_range`, `density` (mapped circles per m^2 of radius 0.2 to 0.5 m, kept 0.5 m
    beyond ``robot_radius + margin`` off the straight line; default 0), `margin`,
    `plan_margin`, `resolution`, `max_attempts`. Every mover scenario has its start and goal
    free in the truth, a path, no mover within ``robot_radius + margin`` of the start for
    the first :data:`MOVER_START_FREE_TIME` seconds, and no mover resting on the goal.
    """
    return _mover_scenario("crossing", seed, size, robot_radius, options)


def head_on(
    seed: int = 0, size: Any = MOVER_SIZE, robot_radius: float = 0.3, **options: Any
) -> Scenario:
    """A mover coming down the robot's way towards it: a :class:`MovingCircle` from a
    uniform 70 % to 95 % of the straight start-goal line (within 0.3 m of it) towards a
    point within 0.3 m of the start, at a speed uniform in `speed_range` (m/s). Options as
    :func:`crossing`."""
    return _mover_scenario("head_on", seed, size, robot_radius, options)


def overtaking(
    seed: int = 0, size: Any = MOVER_SIZE, robot_radius: float = 0.3, **options: Any
) -> Scenario:
    """A slower mover ahead going the same way: a :class:`MovingCircle` starting on the
    straight start-goal line (within 0.2 m of it), its disk 1.5 m to 3 m plus the margin
    ahead of the robot's disk at the start, and moving along it at 30 % to 60 % of
    `nominal_speed` (m/s), so a robot at that speed must pass it. Options as
    :func:`crossing` (`speed_range` unused)."""
    return _mover_scenario("overtaking", seed, size, robot_radius, options)


def crowd(
    seed: int = 0,
    size: Any = MOVER_SIZE,
    robot_radius: float = 0.3,
    n: int = 6,
    **options: Any,
) -> Scenario:
    """`n` movers (at most 100) about the middle of the map between start and goal, half of
    them (rounded up) :class:`MovingCircle` s crossing a uniform point of the middle half of
    the map in a uniform direction at a uniform time before a robot at `nominal_speed`
    would be through, the others :class:`WaypointMover` loops (``loop=True``, 2 to 4
    waypoints in the middle 60 % of the map; two make a patrol back and forth) at a uniform
    phase. Speeds uniform in `speed_range` (m/s). Options as :func:`crossing`."""
    count = _count(n, "n", 100)
    return _mover_scenario("crowd", seed, size, robot_radius, options, count)


#: The generators of the ``"movers"`` suite, by kind.
MOVER_KINDS = ("crossing", "head_on", "overtaking", "crowd")


def _mover_scenario(
    kind: str, seed: Any, size: Any, robot_radius: Any, options: dict[str, Any], n: int = 1
) -> Scenario:
    known = ("nominal_speed", "speed_range", "radius_range", "density", "margin",
             "plan_margin", "resolution", "max_attempts")  # fmt: skip
    for key in options:
        if key not in known:
            raise InvalidInputError(f"unknown option {_short(key)} (expected one of {known})")
    s = _seed(seed)
    w, h = _size(size)
    nominal = positive("nominal_speed", options.get("nominal_speed", MOVER_NOMINAL_SPEED))
    v_lo, v_hi = _range("speed_range", options.get("speed_range", MOVER_SPEED_RANGE))
    r_lo, r_hi = _range("radius_range", options.get("radius_range", MOVER_RADIUS_RANGE))
    dens = non_negative("density", options.get("density", 0.0))
    rr, clear, common = _common(
        robot_radius,
        options.get("margin", DEFAULT_MARGIN),
        options.get("plan_margin", DEFAULT_PLAN_MARGIN),
        options.get("resolution", DEFAULT_RESOLUTION),
        options.get("max_attempts", DEFAULT_MAX_ATTEMPTS),
    )
    _grid_cells(w, h, common[1])
    edge = clear + 0.5
    _need(w > 2 * edge + 4.0 and h > 2 * r_hi + 4.0, f"size {(w, h)} too small for movers")
    n_static = _per_area(dens, w, h)
    label = f"crowd{n}" if kind == "crowd" else kind
    name = f"movers_{label}_size{w:g}x{h:g}_robot{rr:g}_seed{s}"
    if dens:
        name += f"_density{dens:g}"
    box = (0.0, w, 0.0, h)

    def build(rng: np.random.Generator) -> Scenario | None:
        dy = min(1.0, h / 2 - edge)
        sy, gy = h / 2 + rng.uniform(-dy, dy, size=2)
        start, goal = np.array([edge, sy]), np.array([w - edge, gy])
        length = float(np.hypot(*(goal - start)))
        u = (goal - start) / length
        movers: list[Mover] = []
        for i in range(n):
            for _ in range(50):  # redraw a mover that comes too near the start too soon
                m = _draw_mover(kind, i, rng, start, u, length, box, nominal,
                                (v_lo, v_hi), rng.uniform(r_lo, r_hi), clear)  # fmt: skip
                if m is not None and _keeps_off(m, start, clear, MOVER_START_FREE_TIME):
                    break
            else:
                return None
            movers.append(m)
        circles = _off_line(rng, n_static, w, h, start, goal, clear)
        # _generate validates it, the movers at start and goal included.
        return _placed(World(circles, box), start, goal, name, rr, movers=movers)

    return _generate(name, s, build, clear, common)


def _draw_mover(
    kind: str,
    index: int,
    rng: np.random.Generator,
    start: NDArray[np.float64],
    u: NDArray[np.float64],
    length: float,
    box: tuple[float, float, float, float],
    nominal: float,
    speeds: tuple[float, float],
    radius: float,
    clear: float,
) -> Mover | None:
    """Mover `index` of `kind` for the line from `start` along the unit `u` (`length` m),
    or None where the draw does not fit the bounds (`clear`: the robot's radius and
    margin)."""
    normal = np.array([-u[1], u[0]])
    if kind == "crossing":
        f = rng.uniform(0.4, 0.6)
        meet = start + f * length * u
        t_meet = f * length / nominal
        side = 1.0 if rng.random() < 0.5 else -1.0
        a = rng.uniform(-CROSSING_MAX_ANGLE, CROSSING_MAX_ANGLE)
        c, s = math.cos(a), math.sin(a)
        heading = -side * np.array([c * normal[0] - s * normal[1], s * normal[0] + c * normal[1]])
        room = _ray_to_bounds(meet, -heading, box) - radius - 0.1
        lo, hi = max(speeds[0], 2.0 / t_meet), min(speeds[1], room / t_meet)
        if not lo <= hi:
            return None
        speed = rng.uniform(lo, hi)
        p0 = meet - heading * speed * t_meet
        return MovingCircle((float(p0[0]), float(p0[1])), tuple(heading * speed), radius)
    if kind == "head_on":
        p0 = start + rng.uniform(0.7, 0.95) * length * u + rng.uniform(-0.3, 0.3) * normal
        p1 = start + rng.uniform(-0.3, 0.3) * normal
        d = (p1 - p0) / np.hypot(*(p1 - p0))
        v = d * rng.uniform(*speeds)
        return MovingCircle((float(p0[0]), float(p0[1])), (float(v[0]), float(v[1])), radius)
    if kind == "overtaking":
        ahead = rng.uniform(1.5, 3.0) + radius + clear
        p0 = start + ahead * u + rng.uniform(-0.2, 0.2) * normal
        v = u * nominal * rng.uniform(0.3, 0.6)
        return MovingCircle((float(p0[0]), float(p0[1])), (float(v[0]), float(v[1])), radius)
    # crowd: constant-velocity crossers and waypoint loops, alternately
    xmin, xmax, ymin, ymax = box
    w, h = xmax - xmin, ymax - ymin
    speed = rng.uniform(*speeds)
    if index % 2 == 0:
        q = np.array([rng.uniform(xmin + 0.25 * w, xmax - 0.25 * w),
                      rng.uniform(ymin + 0.25 * h, ymax - 0.25 * h)])  # fmt: skip
        a = rng.uniform(-math.pi, math.pi)
        heading = np.array([math.cos(a), math.sin(a)])
        reach = max(_ray_to_bounds(q, -heading, box) - radius - 0.1, 0.0)
        t_q = rng.uniform(0.0, min(reach / speed, length / nominal))
        p0 = q - heading * speed * t_q
        return MovingCircle((float(p0[0]), float(p0[1])), tuple(heading * speed), radius)
    k = int(rng.integers(2, 5))
    pts = np.column_stack([rng.uniform(xmin + 0.2 * w, xmax - 0.2 * w, k),
                           rng.uniform(ymin + 0.2 * h, ymax - 0.2 * h, k)])  # fmt: skip
    period = WaypointMover(pts, speed, radius, loop=True).period
    return WaypointMover(pts, speed, radius, loop=True, start_time=-rng.uniform(0, period))


def _ray_to_bounds(p: NDArray[np.float64], d: NDArray[np.float64], box: Any) -> float:
    """How far (m) from `p` (inside `box`) along the unit `d` the bounds are."""
    xmin, xmax, ymin, ymax = box
    out = math.inf
    for lo, hi, pc, dc in ((xmin, xmax, p[0], d[0]), (ymin, ymax, p[1], d[1])):
        if dc > 0:
            out = min(out, (hi - pc) / dc)
        elif dc < 0:
            out = min(out, (lo - pc) / dc)
    return max(out, 0.0)


def _keeps_off(m: Mover, point: NDArray[np.float64], gap: float, until: float) -> bool:
    """Whether mover `m`'s disk stays at least `gap` (m) from `point` over ``[0, until]`` (s):
    sampled every 0.02 s, each sample asked for half a step's travel more (a mover moves at
    most its speed), so the answer holds between the samples too."""
    t = np.linspace(0.0, until, int(math.ceil(until / 0.02)) + 1)
    speed = m.speed if isinstance(m, WaypointMover) else float(np.hypot(*m.velocity_at(0.0)))
    d = np.hypot(*(m.positions(t) - point).T) - m.radius
    return bool(d.min() >= gap + speed * (t[1] - t[0]) / 2.0)


def _off_line(
    rng: np.random.Generator,
    n: int,
    w: float,
    h: float,
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    clear: float,
) -> NDArray[np.float64]:
    """`n` circles (radius 0.2 to 0.5 m) uniform over the map, those that would come within
    ``clear + 0.5`` m of the segment start-goal left out."""
    if n == 0:
        return np.zeros((0, 3))
    c = np.column_stack((rng.uniform(0, w, n), rng.uniform(0, h, n), rng.uniform(0.2, 0.5, n)))
    d = goal - start
    s = np.clip(((c[:, :2] - start) @ d) / (d @ d), 0.0, 1.0)
    gap = np.hypot(*(c[:, :2] - (start + s[:, None] * d)).T) - c[:, 2]
    return c[gap >= clear + 0.5]


def suite(
    kind: str = "all", n: int = 1, seed: int = 0, robot_radius: float = 0.3
) -> list[Scenario]:
    """Scenarios with varied parameters, each with seeds ``seed .. seed + n - 1``.

    ``"forest"``: :func:`random_forest` at densities ``SUITE_FOREST_DENSITIES`` (0.05, 0.1,
    0.2 circles per m^2); ``"gap"``: :func:`corridor_gap` with gap widths
    ``SUITE_GAP_WIDTHS`` (1.0, 1.5, 2.5 m); ``"utrap"``: :func:`u_trap` with
    ``(depth, width)`` in ``SUITE_UTRAP_SHAPES``; ``"all"``: the three in that order;
    ``"boxes"``: :func:`box_field` at densities ``SUITE_BOX_DENSITIES`` (0.03, 0.06, 0.1
    boxes per m^2); ``"rooms"``: :func:`rooms` with ``(rows, cols)`` in ``SUITE_ROOM_GRIDS``;
    ``"shapes"``: boxes and rooms; ``"unmapped"``: :func:`unmapped_forest` at densities
    ``SUITE_UNMAPPED_DENSITIES`` (0.05, 0.1) and :func:`unmapped_walls` of each shape in
    ``UNMAPPED_WALL_SHAPES`` (a wall, a pocket): obstacles the map lacks; ``"movers"``:
    moving obstacles, :func:`crossing`, :func:`head_on`, :func:`overtaking` and
    :func:`crowd` (:data:`MOVER_KINDS`).
    """
    if not isinstance(kind, str) or kind not in SUITE_KINDS:
        raise InvalidInputError(f"kind must be one of {SUITE_KINDS}, got {_short(kind)}")
    count = _count(n, "n", MAX_SUITE_N)
    s0 = _seed(seed)
    if s0 + count > SEED_LIMIT:
        raise InvalidInputError(f"seed + n - 1 must be below 2**32, got seed {s0} and n {count}")
    seeds = range(s0, s0 + count)
    out: list[Scenario] = []
    if kind in ("forest", "all"):
        out += [
            random_forest(dens, s, robot_radius=robot_radius)
            for dens in SUITE_FOREST_DENSITIES
            for s in seeds
        ]
    if kind in ("gap", "all"):
        out += [
            corridor_gap(g, s, robot_radius=robot_radius) for g in SUITE_GAP_WIDTHS for s in seeds
        ]
    if kind in ("utrap", "all"):
        out += [
            u_trap(s, dep, wid, robot_radius=robot_radius)
            for dep, wid in SUITE_UTRAP_SHAPES
            for s in seeds
        ]
    if kind in ("boxes", "shapes"):
        out += [
            box_field(dens, s, robot_radius=robot_radius)
            for dens in SUITE_BOX_DENSITIES
            for s in seeds
        ]
    if kind in ("rooms", "shapes"):
        out += [rooms(s, g, robot_radius=robot_radius) for g in SUITE_ROOM_GRIDS for s in seeds]
    if kind == "unmapped":
        out += [
            unmapped_forest(dens, s, robot_radius=robot_radius)
            for dens in SUITE_UNMAPPED_DENSITIES
            for s in seeds
        ]
        out += [
            unmapped_walls(s, shape, robot_radius=robot_radius)
            for shape in UNMAPPED_WALL_SHAPES
            for s in seeds
        ]
    if kind == "movers":
        makers = {"crossing": crossing, "head_on": head_on, "overtaking": overtaking,
                  "crowd": crowd}  # fmt: skip
        out += [makers[k](s, robot_radius=robot_radius) for k in MOVER_KINDS for s in seeds]
    return out


_Common = tuple[float, float, float, int]  # plan inflation, resolution, rr, max_attempts


def _common(
    robot_radius: Any, margin: Any, plan_margin: Any, resolution: Any, max_attempts: Any
) -> tuple[float, float, _Common]:
    rr = non_negative("robot_radius", robot_radius)
    clear = rr + non_negative("margin", margin)
    infl = rr + non_negative("plan_margin", plan_margin)
    res = positive("resolution", resolution)
    attempts = _count(max_attempts, "max_attempts", MAX_ATTEMPTS)
    return rr, clear, (infl, res, rr, attempts)


def _count(value: Any, name: str, limit: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InvalidInputError(f"{name} must be an integer, got {_short(value)}")
    v = int(value)
    if not 1 <= v <= limit:
        raise InvalidInputError(f"{name} must be in [1, {limit}], got {_short(v)}")
    return v


def _obstacles(count: float, what: str) -> int:
    """`count` (a float: it may be huge) rounded, if at most MAX_OBSTACLES."""
    if not count <= MAX_OBSTACLES:
        raise InvalidInputError(
            f"{what} gives {count:.6g} obstacles, more than MAX_OBSTACLES = {MAX_OBSTACLES}"
        )
    return int(round(count))


def _per_area(density: float, w: float, h: float) -> int:
    """The obstacles of a `w` x `h` m map at `density` per m^2 (at most MAX_OBSTACLES)."""
    return _obstacles(density * w * h, f"density {density:g} on a {w:g} x {h:g} m map")


def _field(density: float, w: float, h: float, clear: float) -> tuple[float, int]:
    """The start's and goal's distance from the side walls of a field of obstacles
    (``clear + 0.5``, checked to fit the `w` x `h` m map) and its obstacles at `density`."""
    edge = clear + 0.5
    _need(w > 2 * edge and h > 2 * edge, f"size {(w, h)} too small for robot_radius + margin")
    return edge, _per_area(density, w, h)


def _grid_cells(w: float, h: float, res: float) -> None:
    cells = (w / res + 1.0) * (h / res + 1.0)
    if not cells <= MAX_GRID_CELLS:
        raise InvalidInputError(
            f"size {(w, h)} at resolution {res} m needs a grid of about {cells:.3g} cells for "
            f"the path check, more than MAX_GRID_CELLS = {MAX_GRID_CELLS}"
        )


def _generate(
    name: str,
    seed: int,
    build: Callable[[np.random.Generator], Scenario | None],
    clear: float,
    common: _Common,
) -> Scenario:
    infl, res, rr, attempts = common
    for attempt in range(attempts):
        sc = build(np.random.default_rng([seed, attempt]))
        if sc is None:
            continue
        points = np.array([sc.start_xy, sc.goal])
        if np.min(sc.truth.distance(points)) < clear:
            continue
        try:
            validate(sc, rr, clear - rr)
        except ScenarioError:
            continue
        if has_path(sc, inflation=infl, resolution=res) and (
            not sc.has_unknown or has_path(sc, inflation=infl, resolution=res, truth=True)
        ):
            return sc
    raise ScenarioError(
        f"{name}: no scenario with free start and goal and a path (grid {res} m, inflation "
        f"{infl} m) in {attempts} attempts; relax the parameters or raise max_attempts"
    )


def _placed(
    world: World, start: Any, goal: Any, name: str, robot_radius: float, **more: Any
) -> Scenario:
    """The scenario in `world` from `start` ``(x, y)`` (heading at the goal) to `goal`
    ``(x, y)``; `more`: further :class:`Scenario` fields (``unknown``, ``movers``)."""
    sx, sy = float(start[0]), float(start[1])
    gx, gy = float(goal[0]), float(goal[1])
    theta = math.atan2(gy - sy, gx - sx)
    return Scenario(world, (sx, sy, theta), (gx, gy), name=name, robot_radius=robot_radius, **more)


def _ends(
    rng: np.random.Generator, w: float, h: float, edge: float
) -> tuple[tuple[float, float], tuple[float, float]]:
    """A start `edge` from the left wall and a goal as far from the right one of a `w` x
    `h` m map, at uniform heights at least `edge` from the bottom and top."""
    sy, gy = rng.uniform(edge, h - edge, size=2)
    return (edge, sy), (w - edge, gy)


def _clear_of(
    circles: NDArray[np.float64], start: Any, goal: Any, clear: float
) -> NDArray[np.bool_]:
    """Which `circles` ``(n, 3)`` keep at least `clear` (m) from both `start` and `goal`."""
    c = circles
    return (np.hypot(c[:, 0] - start[0], c[:, 1] - start[1]) - c[:, 2] >= clear) & (
        np.hypot(c[:, 0] - goal[0], c[:, 1] - goal[1]) - c[:, 2] >= clear
    )


def _seed(value: Any, name: str = "seed", limit: int = SEED_LIMIT) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InvalidInputError(f"{name} must be an integer, got {_short(value)}")
    v = int(value)
    if not 0 <= v < limit:
        raise InvalidInputError(f"{name} must be in [0, {limit}), got {_short(v)}")
    return v


def _size(value: Any) -> tuple[float, float]:
    w, h = _range("size", value, ordered=False)
    return positive("size width", w), positive("size height", h)


def _range(name: str, value: Any, ordered: bool = True) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a pair of numbers, got {_short(value)}") from None
    lo, hi = finite(f"{name}[0]", a), finite(f"{name}[1]", b)
    if ordered:
        positive(f"{name}[0]", lo)
        if hi < lo:
            raise InvalidInputError(f"{name} must satisfy {name}[0] <= {name}[1], got {(lo, hi)}")
    return lo, hi


def _need(ok: bool, message: str) -> None:
    if not ok:
        raise InvalidInputError(message)


# --- files ----------------------------------------------------------------------------------

#: Largest scenario file :func:`load` reads (bytes): 16 MiB, some 280,000 circles written at
#: full float precision (600,000 with three decimals).
MAX_FILE_BYTES = 16 * 2**20
#: Deepest nesting of lists and mappings in a scenario file (the format itself uses 4).
MAX_DEPTH = 32
#: Most values (numbers, strings, lists, mappings) a YAML scenario file may expand to, an
#: alias counted as a copy of what it names. Without aliases a file within
#: :data:`MAX_FILE_BYTES` holds fewer (a value takes at least 2 bytes), so only aliases
#: that expand the file (a "billion laughs") ever meet this limit.
MAX_NODES = MAX_FILE_BYTES // 2

_SUFFIXES = {".yaml": "yaml", ".yml": "yaml", ".json": "json"}

PathArg = Union[str, "PathLike[str]"]


def save(scenario: Scenario, path: PathArg) -> FsPath:
    """Write `scenario` to `path`: YAML for ``.yaml``/``.yml``, JSON for ``.json``. Floats
    are written in shortest round-trip form, so :func:`load` gives back an equal scenario.
    Returns the path. The scenario is not validated (:func:`load` will be)."""
    p = FsPath(path)
    fmt = _format(p)
    data = to_dict(scenario, base=p.parent)
    p.write_text(_dump_yaml(data) if fmt == "yaml" else _dump_json(data), encoding="utf-8")
    return p


def load(path: PathArg) -> Scenario:
    """Read and validate a scenario file (format by extension: ``.yaml``, ``.yml``,
    ``.json``). Raises :class:`ScenarioError` with the path and the field on any problem
    with the content; OS errors (a missing file) propagate.

    Files are read within limits, each refused with a ScenarioError before it costs much:
    at most :data:`MAX_FILE_BYTES`, nesting at most :data:`MAX_DEPTH` lists and mappings,
    and (YAML) at most :data:`MAX_NODES` values once aliases are expanded. YAML is parsed
    by libyaml (``yaml.CSafeLoader``, or ``yaml.SafeLoader`` where PyYAML lacks it) as
    ``yaml.safe_load`` would, see :mod:`trinav.lab._bounded` for the few differences.
    """
    p = FsPath(path)
    fmt = _format(p)
    with open(p, "rb") as f:  # read no more than the limit, whatever the file claims
        raw = f.read(MAX_FILE_BYTES + 1)
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(
            f"{p}: larger than MAX_FILE_BYTES = {MAX_FILE_BYTES} bytes "
            f"({MAX_FILE_BYTES / 2**20:g} MiB); not read"
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{p}: not UTF-8 text ({exc})") from None
    del raw
    try:
        if fmt == "yaml":
            yaml = _yaml()
            try:
                data = _bounded.read_yaml(text, MAX_DEPTH, MAX_NODES)
            except yaml.YAMLError as exc:
                raise ScenarioError(f"unreadable YAML: {exc}") from None
        else:
            try:
                data = _bounded.read_json(text, MAX_DEPTH)
            except json.JSONDecodeError as exc:
                raise ScenarioError(f"unreadable JSON: {exc}") from None
        del text
        if isinstance(data, dict) and "image" in data and "start" not in data:
            raise ScenarioError(
                "this is a map (ROS map_server YAML), not a scenario: name it in a scenario "
                "file's world.map, or give a start and a goal (trinav run MAP --start X Y "
                "THETA --goal X Y)"
            )
        return from_dict(data, base=p.parent)
    except ScenarioError as exc:
        raise ScenarioError(f"{p}: {exc}") from None


#: Extensions of the map files :func:`scenario_from` reads as maps.
MAP_SUFFIXES = (".png", ".pgm", ".ppm", ".pnm", ".bmp", ".npy", ".map")


def is_map_file(path: PathArg) -> bool:
    """Whether `path` is a map file (an image, an array, a MovingAI map, or a ROS map YAML:
    one with an ``image`` field) rather than a scenario file."""
    p = FsPath(path)
    suffix = p.suffix.lower()
    if suffix in MAP_SUFFIXES:
        return True
    if suffix in (".yaml", ".yml") and p.is_file() and p.stat().st_size <= MAX_FILE_BYTES:
        try:
            data = _bounded.read_yaml(p.read_text(encoding="utf-8"), MAX_DEPTH, MAX_NODES)
        except Exception:  # not readable as YAML: load() will say why
            return False
        return isinstance(data, dict) and "image" in data and "start" not in data
    return False


def scenario_from(
    path: PathArg, start: Any = None, goal: Any = None, *, name: str | None = None
) -> Scenario:
    """The scenario of a scenario file (:func:`load`), or of a map file (see
    :func:`is_map_file`, read by :func:`~trinav.load_map`) with `start` ``(x, y, theta)``
    and `goal` ``(x, y)``, both required for a map."""
    if not is_map_file(path):
        if start is not None or goal is not None:
            sc = load(path)
            return Scenario(
                sc.grid_map if sc.grid_map is not None else sc.world,
                tuple(start) if start is not None else sc.start,
                tuple(goal) if goal is not None else sc.goal,
                name=sc.name,
                robot=sc.robot,
            )
        return load(path)
    if start is None or goal is None:
        raise ScenarioError(f"{path}: a map file needs a start (x, y, theta) and a goal (x, y)")
    from ..planning.maps import load_map

    grid_map = load_map(path)
    sc = Scenario(grid_map, tuple(start), tuple(goal), name=name or grid_map.name or "map")
    validate(sc)
    return sc


def _format(p: FsPath) -> str:
    suffix = p.suffix.lower()
    if suffix not in _SUFFIXES:
        raise ScenarioError(
            f"{p}: unknown scenario file extension {suffix!r} (expected .yaml, .yml or .json)"
        )
    return _SUFFIXES[suffix]


def _dump_yaml(data: dict[str, Any]) -> str:
    # Flow style for lists of scalars ([x, y, r]), block style around them; PyYAML writes
    # floats with repr(), which round-trips exactly. Non-ASCII characters are escaped: with
    # allow_unicode PyYAML writes U+0085 raw, which reads back as a line break. libyaml's
    # emitter (CSafeDumper) writes the same text as the pure-Python one, three times faster.
    yaml = _yaml()
    text: str = yaml.dump(
        data,
        Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper),
        sort_keys=False,
        default_flow_style=None,
        width=1 << 16,
        allow_unicode=False,
    )
    return text


_NUMBER_LIST = re.compile(r"\[\s+([^\[\]{}\"]*?)\s+\]")


def _dump_json(data: dict[str, Any]) -> str:
    # Indented, with each list of numbers on one line.
    text = json.dumps(data, indent=2, allow_nan=False, ensure_ascii=False)
    text = _NUMBER_LIST.sub(
        lambda m: "[" + ", ".join(v.strip() for v in m[1].split(",")) + "]", text
    )
    return text + "\n"
