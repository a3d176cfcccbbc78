"""Navigation scenarios: a world, a start pose and a goal; the reference scenario; seeded
generators (random forest, corridor wall with one gap, U-shaped trap) and suites of them;
and scenario files.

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
* a path exists: :func:`~trinav.astar` succeeds on
  ``OccupancyGrid.from_world(world, resolution, robot_radius + plan_margin)``, so also on the
  grid inflated by the robot radius alone (more inflation only occupies more cells).
  ``plan_margin`` defaults to 0.05 m, the navigator's default extra inflation.

An attempt that fails either check is redrawn from the next derived seed; after
``max_attempts`` failures the generator raises :class:`~trinav.errors.ScenarioError`.
"""

from __future__ import annotations

import importlib
import json
import math
import numbers
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path as FsPath
from typing import Any, Callable, Union

import numpy as np
from numpy.typing import NDArray

from ._validate import finite, non_negative, point, positive
from .astar import astar
from .errors import InvalidInputError, NoPathError, ScenarioError
from .grid import OccupancyGrid
from .world import World

__all__ = [
    "Scenario",
    "ScenarioError",
    "seed",
    "random_forest",
    "corridor_gap",
    "u_trap",
    "suite",
    "validate",
    "has_path",
    "to_dict",
    "from_dict",
    "save",
    "load",
    "SEED_CIRCLES",
    "SEED_BOUNDS",
]

#: The 25 circular obstacles ``(x, y, r)`` (m) of the originating report.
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

#: Parameters :func:`suite` varies (each combined with seeds ``seed .. seed + n - 1``).
SUITE_FOREST_DENSITIES = (0.05, 0.1, 0.2)
SUITE_GAP_WIDTHS = (1.0, 1.5, 2.5)
SUITE_UTRAP_SHAPES = ((3.0, 3.0), (4.0, 3.0), (5.0, 4.0))  # (depth, width)
SUITE_KINDS = ("forest", "gap", "utrap", "all")

#: Largest tilt (rad) of a U-trap's axis from +x.
UTRAP_MAX_TILT = math.radians(20.0)


@dataclass(frozen=True, eq=False)
class Scenario:
    """A start pose ``(x, y, theta)`` (m, m, rad) and a goal ``(x, y)`` (m) in a world.

    ``robot_radius`` (m, optional) is the robot the scenario was made or checked for; the
    generators set it. Two scenarios are equal when all fields are, the world compared by
    value (bounds and circles).
    """

    world: World
    start: tuple[float, float, float]
    goal: tuple[float, float]
    name: str = "scenario"
    robot_radius: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {type(self.world)}")
        s = tuple(self.start)
        if len(s) != 3:
            raise InvalidInputError(f"start must be (x, y, theta), got {self.start!r}")
        start = (finite("start x", s[0]), finite("start y", s[1]), finite("start theta", s[2]))
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", point("goal", self.goal))
        if self.robot_radius is not None:
            object.__setattr__(
                self, "robot_radius", non_negative("robot_radius", self.robot_radius)
            )

    @property
    def start_xy(self) -> tuple[float, float]:
        """The start position (m)."""
        return self.start[0], self.start[1]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return (
            self.name == other.name
            and self.start == other.start
            and self.goal == other.goal
            and self.robot_radius == other.robot_radius
            and self.world.bounds == other.world.bounds
            and bool(np.array_equal(self.world.circles, other.world.circles))
        )

    def __hash__(self) -> int:
        circles = tuple(self.world.circles.ravel().tolist())
        return hash(
            (self.name, self.start, self.goal, self.robot_radius, self.world.bounds, circles)
        )

    def to_dict(self) -> dict[str, Any]:
        """The file form: plain lists of floats (see the module docstring)."""
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: Any) -> Scenario:
        """Parse and validate the file form; raises :class:`ScenarioError` naming the field."""
        return from_dict(data)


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


def validate(scenario: Scenario, robot_radius: float | None = None, margin: float = 0.0) -> None:
    """Check that the start and goal lie inside the bounds and that a disk of radius
    ``robot_radius + margin`` there overlaps no circle and crosses no wall (touching is
    allowed). `robot_radius` defaults to ``scenario.robot_radius``, or 0 (a point robot).

    Raises :class:`ScenarioError` naming ``start`` or ``goal`` and the circle.
    """
    if not isinstance(scenario, Scenario):
        raise InvalidInputError(f"scenario must be a trinav.Scenario, got {type(scenario)}")
    clear = _robot_radius(scenario, robot_radius) + non_negative("margin", margin)
    for field, (x, y) in (("start", scenario.start_xy), ("goal", scenario.goal)):
        _check_endpoint(field, x, y, scenario.world, clear)


def has_path(
    scenario: Scenario,
    robot_radius: float | None = None,
    *,
    inflation: float | None = None,
    resolution: float = DEFAULT_RESOLUTION,
    snap: bool = False,
) -> bool:
    """Whether :func:`~trinav.astar` finds a path from start to goal on
    ``OccupancyGrid.from_world(world, resolution, inflation)``; `inflation` defaults to
    `robot_radius`, which defaults to ``scenario.robot_radius`` or 0. A start or goal in an
    occupied cell counts as no path unless `snap` (then A* starts from the nearest free
    cell, as ``astar(..., snap=True)``); one outside the grid always does."""
    if not isinstance(scenario, Scenario):
        raise InvalidInputError(f"scenario must be a trinav.Scenario, got {type(scenario)}")
    infl = (
        _robot_radius(scenario, robot_radius)
        if inflation is None
        else non_negative("inflation", inflation)
    )
    grid = OccupancyGrid.from_world(scenario.world, resolution, infl)
    try:
        astar(grid, scenario.start_xy, scenario.goal, snap=bool(snap))
    except (NoPathError, InvalidInputError):  # incl. OccupiedCellError, OutOfGridError
        return False
    return True


def _robot_radius(scenario: Scenario, robot_radius: float | None) -> float:
    if robot_radius is not None:
        return non_negative("robot_radius", robot_radius)
    return 0.0 if scenario.robot_radius is None else scenario.robot_radius


def _check_endpoint(field: str, x: float, y: float, world: World, clear: float) -> None:
    xmin, xmax, ymin, ymax = world.bounds
    if not (xmin <= x <= xmax and ymin <= y <= ymax):
        raise ScenarioError(
            f"field '{field}': ({x}, {y}) lies outside world.bounds "
            f"x in [{xmin}, {xmax}], y in [{ymin}, {ymax}]"
        )
    what = "the point" if clear == 0.0 else f"the robot disk of radius {clear}"
    c = world.circles
    if len(c):
        gap = np.hypot(c[:, 0] - x, c[:, 1] - y) - c[:, 2] - clear
        i = int(np.argmin(gap))
        if gap[i] < 0.0:
            cx, cy, r = (float(v) for v in c[i])
            raise ScenarioError(
                f"field '{field}': {what} at ({x}, {y}) overlaps world.circles[{i}] "
                f"({cx}, {cy}, {r})"
            )
    wall = min(x - xmin, xmax - x, y - ymin, ymax - y)
    if wall < clear:
        raise ScenarioError(
            f"field '{field}': {what} at ({x}, {y}) crosses the world bounds "
            f"(wall clearance {wall})"
        )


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
    edge = clear + 0.5
    _need(w > 2 * edge and h > 2 * edge, f"size {(w, h)} too small for robot_radius + margin")
    n = int(round(dens * w * h))
    name = f"forest_density{dens:g}_size{w:g}x{h:g}_radius{lo:g}-{hi:g}_robot{rr:g}_seed{s}"

    def build(rng: np.random.Generator) -> Scenario | None:
        sy, gy = rng.uniform(edge, h - edge, size=2)
        sx, gx = edge, w - edge
        chunks, total = [], 0
        batch = max(n, 16)
        for _ in range(100):
            if total >= n:
                break
            cand = np.column_stack(
                (rng.uniform(0, w, batch), rng.uniform(0, h, batch), rng.uniform(lo, hi, batch))
            )
            ok = (np.hypot(cand[:, 0] - sx, cand[:, 1] - sy) - cand[:, 2] >= clear) & (
                np.hypot(cand[:, 0] - gx, cand[:, 1] - gy) - cand[:, 2] >= clear
            )
            chunks.append(cand[ok])
            total += int(ok.sum())
        if total < n:
            return None
        circles = np.concatenate(chunks)[:n] if chunks else np.zeros((0, 3))
        return _scenario(circles, (0.0, w, 0.0, h), (sx, sy), (gx, gy), name, rr)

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
    _need(g > 2 * rr, f"gap_width {g} must exceed 2 * robot_radius = {2 * rr}")
    edge = clear + 0.5
    _need(w > 2 * edge + 2 * rc and h > g + 2.0, f"size {(w, h)} too small for the gap")
    name = f"gap_width{g:g}_size{w:g}x{h:g}_wall{rc:g}_robot{rr:g}_seed{s}"

    def build(rng: np.random.Generator) -> Scenario | None:
        wx = rng.uniform(0.4 * w, 0.6 * w)
        gy = rng.uniform(g / 2 + 1.0, h - g / 2 - 1.0)
        sy, gy_goal = rng.uniform(edge, h - edge, size=2)
        y0 = gy - g / 2 - rc  # centre of the circle just below the gap
        y1 = gy + g / 2 + rc  # ... and just above it
        below = y0 - rc * np.arange(math.ceil(y0 / rc) + 1)
        above = y1 + rc * np.arange(math.ceil((h - y1) / rc) + 1)
        ys = np.concatenate((below[::-1], above))
        circles = np.column_stack((np.full_like(ys, wx), ys, np.full_like(ys, rc)))
        return _scenario(circles, (0.0, w, 0.0, h), (edge, sy), (w - edge, gy_goal), name, rr)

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
        (sx, sy), (gx, gy) = world_xy(np.array([[su, sw], [gu, gw]]))
        return _scenario(circles, (0.0, w, 0.0, h), (sx, sy), (gx, gy), name, rr)

    return _generate(name, s, build, clear, common)


def suite(
    kind: str = "all", n: int = 1, seed: int = 0, robot_radius: float = 0.3
) -> list[Scenario]:
    """Scenarios with varied parameters, each with seeds ``seed .. seed + n - 1``.

    ``"forest"``: :func:`random_forest` at densities ``SUITE_FOREST_DENSITIES`` (0.05, 0.1,
    0.2 circles per m^2); ``"gap"``: :func:`corridor_gap` with gap widths
    ``SUITE_GAP_WIDTHS`` (1.0, 1.5, 2.5 m); ``"utrap"``: :func:`u_trap` with
    ``(depth, width)`` in ``SUITE_UTRAP_SHAPES``; ``"all"``: the three in that order.
    """
    if kind not in SUITE_KINDS:
        raise InvalidInputError(f"kind must be one of {SUITE_KINDS}, got {kind!r}")
    count = _seed(n, "n")
    if count < 1:
        raise InvalidInputError(f"n must be >= 1, got {count}")
    s0 = _seed(seed)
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
    return out


_Common = tuple[float, float, float, int]  # plan inflation, resolution, rr, max_attempts


def _common(
    robot_radius: Any, margin: Any, plan_margin: Any, resolution: Any, max_attempts: Any
) -> tuple[float, float, _Common]:
    rr = non_negative("robot_radius", robot_radius)
    clear = rr + non_negative("margin", margin)
    infl = rr + non_negative("plan_margin", plan_margin)
    res = positive("resolution", resolution)
    attempts = _seed(max_attempts, "max_attempts")
    if attempts < 1:
        raise InvalidInputError(f"max_attempts must be >= 1, got {attempts}")
    return rr, clear, (infl, res, rr, attempts)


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
        if np.min(sc.world.distance(points)) < clear:
            continue
        try:
            validate(sc, rr, clear - rr)
        except ScenarioError:
            continue
        if has_path(sc, inflation=infl, resolution=res):
            return sc
    raise ScenarioError(
        f"{name}: no scenario with free start and goal and a path (grid {res} m, inflation "
        f"{infl} m) in {attempts} attempts; relax the parameters or raise max_attempts"
    )


def _scenario(
    circles: Any,
    bounds: tuple[float, float, float, float],
    start: tuple[float, float],
    goal: tuple[float, float],
    name: str,
    robot_radius: float,
) -> Scenario:
    sx, sy = float(start[0]), float(start[1])
    gx, gy = float(goal[0]), float(goal[1])
    theta = math.atan2(gy - sy, gx - sx)
    world = World(np.asarray(circles, dtype=np.float64).reshape(-1, 3), bounds)
    return Scenario(world, (sx, sy, theta), (gx, gy), name=name, robot_radius=robot_radius)


def _seed(value: Any, name: str = "seed") -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InvalidInputError(f"{name} must be an integer, got {value!r}")
    if value < 0:
        raise InvalidInputError(f"{name} must be >= 0, got {value}")
    return int(value)


def _size(value: Any) -> tuple[float, float]:
    w, h = _range("size", value, ordered=False)
    return positive("size width", w), positive("size height", h)


def _range(name: str, value: Any, ordered: bool = True) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a pair of numbers, got {value!r}") from None
    lo, hi = finite(f"{name}[0]", a), finite(f"{name}[1]", b)
    if ordered:
        positive(f"{name}[0]", lo)
        if hi < lo:
            raise InvalidInputError(f"{name} must satisfy {name}[0] <= {name}[1], got {value!r}")
    return lo, hi


def _need(ok: bool, message: str) -> None:
    if not ok:
        raise InvalidInputError(message)


# --- dict and file forms ----------------------------------------------------------------------

_FIELDS = ("name", "start", "goal", "world", "robot_radius")
_REQUIRED = ("name", "start", "goal", "world")
_WORLD_FIELDS = ("bounds", "circles")
_SUFFIXES = {".yaml": "yaml", ".yml": "yaml", ".json": "json"}

PathArg = Union[str, "PathLike[str]"]


def to_dict(scenario: Scenario) -> dict[str, Any]:
    """The file form of `scenario`: ``{name, start, goal, world: {bounds, circles}}`` plus
    ``robot_radius`` when set, with plain Python floats."""
    if not isinstance(scenario, Scenario):
        raise InvalidInputError(f"scenario must be a trinav.Scenario, got {type(scenario)}")
    out: dict[str, Any] = {
        "name": str(scenario.name),
        "start": [float(v) for v in scenario.start],
        "goal": [float(v) for v in scenario.goal],
        "world": {
            "bounds": [float(v) for v in scenario.world.bounds],
            "circles": scenario.world.circles.tolist(),
        },
    }
    if scenario.robot_radius is not None:
        out["robot_radius"] = float(scenario.robot_radius)
    return out


def from_dict(data: Any) -> Scenario:
    """Parse and validate the file form (see the module docstring); raises
    :class:`ScenarioError` naming the field."""
    _check_keys("", data, _FIELDS, _REQUIRED)
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"field 'name' must be a non-empty string, got {_short(name)}")
    start = _numbers("start", data["start"], ("x", "y", "theta"))
    goal = _numbers("goal", data["goal"], ("x", "y"))
    world = data["world"]
    _check_keys("world.", world, _WORLD_FIELDS, _WORLD_FIELDS)
    bounds = _numbers("world.bounds", world["bounds"], ("xmin", "xmax", "ymin", "ymax"))
    if not (bounds[0] < bounds[1] and bounds[2] < bounds[3]):
        raise ScenarioError(
            f"field 'world.bounds' must satisfy xmin < xmax and ymin < ymax, got {bounds}"
        )
    raw = world["circles"]
    if not _is_list(raw):
        raise ScenarioError(
            f"field 'world.circles' must be a list of [x, y, r] (may be empty), got {_short(raw)}"
        )
    circles = []
    for i, c in enumerate(raw):
        x, y, r = _numbers(f"world.circles[{i}]", c, ("x", "y", "r"))
        if r < 0.0:
            raise ScenarioError(f"field 'world.circles[{i}][2]' (r) must be >= 0, got {r}")
        circles.append((x, y, r))
    robot_radius = data.get("robot_radius")
    if robot_radius is not None:
        robot_radius = _number("field 'robot_radius'", robot_radius)
        if robot_radius < 0.0:
            raise ScenarioError(f"field 'robot_radius' must be >= 0, got {robot_radius}")
    sc = Scenario(
        World(np.array(circles, dtype=np.float64).reshape(-1, 3), tuple(bounds)),
        (start[0], start[1], start[2]),
        (goal[0], goal[1]),
        name=name,
        robot_radius=robot_radius,
    )
    validate(sc)
    return sc


def save(scenario: Scenario, path: PathArg) -> FsPath:
    """Write `scenario` to `path`: YAML for ``.yaml``/``.yml``, JSON for ``.json``. Floats
    are written in shortest round-trip form, so :func:`load` gives back an equal scenario.
    Returns the path. The scenario is not validated (:func:`load` will be)."""
    p = FsPath(path)
    fmt = _format(p)
    data = to_dict(scenario)
    p.write_text(_dump_yaml(data) if fmt == "yaml" else _dump_json(data), encoding="utf-8")
    return p


def load(path: PathArg) -> Scenario:
    """Read and validate a scenario file (format by extension: ``.yaml``, ``.yml``,
    ``.json``). Raises :class:`ScenarioError` with the path and the field on any problem
    with the content; OS errors (a missing file) propagate."""
    p = FsPath(path)
    fmt = _format(p)
    raw = p.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{p}: not UTF-8 text ({exc})") from None
    if fmt == "yaml":
        yaml = _yaml()
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ScenarioError(f"{p}: unreadable YAML: {exc}") from None
    else:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ScenarioError(f"{p}: unreadable JSON: {exc}") from None
    try:
        return from_dict(data)
    except ScenarioError as exc:
        raise ScenarioError(f"{p}: {exc}") from None


def _format(p: FsPath) -> str:
    suffix = p.suffix.lower()
    if suffix not in _SUFFIXES:
        raise ScenarioError(
            f"{p}: unknown scenario file extension {suffix!r} (expected .yaml, .yml or .json)"
        )
    return _SUFFIXES[suffix]


def _yaml() -> Any:
    # Imported lazily (and untyped: PyYAML ships no stubs) so `import trinav` stays light.
    return importlib.import_module("yaml")


def _dump_yaml(data: dict[str, Any]) -> str:
    # Flow style for lists of scalars ([x, y, r]), block style around them; PyYAML writes
    # floats with repr(), which round-trips exactly. Non-ASCII characters are escaped: with
    # allow_unicode PyYAML writes U+0085 raw, which reads back as a line break.
    text: str = _yaml().safe_dump(
        data, sort_keys=False, default_flow_style=None, width=1 << 16, allow_unicode=False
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


def _check_keys(prefix: str, data: Any, fields: Sequence[str], required: Sequence[str]) -> None:
    what = f"field '{prefix[:-1]}'" if prefix else "a scenario"
    if not isinstance(data, Mapping):
        raise ScenarioError(
            f"{what} must be a mapping with fields {', '.join(fields)}, got {_short(data)}"
        )
    for key in data:
        if key not in fields:
            raise ScenarioError(
                f"unknown field '{prefix}{key}' (expected {', '.join(prefix + f for f in fields)})"
            )
    for key in required:
        if key not in data:
            raise ScenarioError(f"missing field '{prefix}{key}'")


def _is_list(value: Any) -> bool:
    return isinstance(value, Sequence) and not isinstance(value, (str, bytes, bytearray))


def _numbers(field: str, value: Any, labels: tuple[str, ...]) -> list[float]:
    form = "[" + ", ".join(labels) + "]"
    if not _is_list(value):
        raise ScenarioError(f"field '{field}' must be a list {form}, got {_short(value)}")
    if len(value) != len(labels):
        raise ScenarioError(
            f"field '{field}' must have {len(labels)} numbers {form}, got {len(value)}: "
            f"{_short(value)}"
        )
    return [
        _number(f"field '{field}[{i}]' ({lab})", v) for i, (lab, v) in enumerate(zip(labels, value))
    ]


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        hint = ""
        if isinstance(value, str):
            try:
                float(value)
                hint = " (a string; in YAML write numbers with a decimal point, e.g. 1.0e-3)"
            except ValueError:
                pass
        raise ScenarioError(f"{where} must be a number, got {_short(value)}{hint}")
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not math.isfinite(x):
        raise ScenarioError(f"{where} must be finite, got {x}")
    return x


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
