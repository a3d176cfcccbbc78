"""The scenario record: the world the robot is given, a start pose and a goal, and the
checks that a start or goal is where a robot can stand.

Generators, the reference scenario and scenario files live in :mod:`trinav.lab.scenarios`.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping, Sequence
from dataclasses import InitVar, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._validate import finite, non_negative, point
from .._validate import short as _short
from ..errors import InvalidInputError, ScenarioError
from ..planning.maps import GridMap, load_map
from ..planning.world import Mover, MovingCircle, WaypointMover, World
from ..robot import Robot

__all__ = ["Scenario", "validate", "to_dict", "from_dict"]


@dataclass(frozen=True, eq=False)
class Scenario:
    """A start pose ``(x, y, theta)`` (m, m, rad) and a goal ``(x, y)`` (m) in a world.

    `world` is a :class:`~trinav.planning.world.World` (circles, polygons, boxes, walls) or a
    grid map (:class:`~trinav.planning.maps.GridMap`, from :func:`~trinav.load_map`): a map
    becomes the World of its occupied cells (``world``) and stays as ``grid_map``, so that the
    run plans on the map's own cells and the figures draw the map.

    ``robot`` (optional) is the robot the scenario is for: a run uses it unless its
    :class:`~trinav.sim.navigator.NavConfig` names a robot itself; the generators set it.
    ``robot_radius=r`` is short for ``robot=Robot(radius=r)``. Two scenarios are equal when
    all fields are, the world compared by value (bounds and every shape).

    The world the map does not show: ``unknown`` holds static obstacles that exist but are
    not on `world` (an ``(n, 3)`` array of circles ``(x, y, r)``, or a World whose shapes,
    not bounds, count), ``movers`` the moving ones (any :class:`~trinav.planning.world.Mover`:
    a :class:`~trinav.planning.world.MovingCircle` or a
    :class:`~trinav.planning.world.WaypointMover`). The
    simulated truth is :attr:`truth` (the map's shapes and the unknown ones) plus the movers;
    the robot collides with the truth, and its planners see only `world` and what its
    sensor reports.
    """

    world: World
    start: tuple[float, float, float]
    goal: tuple[float, float]
    name: str = "scenario"
    robot: Robot | None = None
    robot_radius: InitVar[float | None] = None
    grid_map: GridMap | None = None
    """The grid map the world was made from, if any."""
    unknown: World = None  # type: ignore[assignment]  # None becomes the empty World
    """Static obstacles not on the map, as a World with the map's bounds (maybe empty)."""
    movers: tuple[Mover, ...] = ()
    """Moving obstacles (on no map)."""
    _truth: World = field(init=False, repr=False, compare=False, default=None)  # type: ignore[assignment]

    if TYPE_CHECKING:  # the constructor takes a map too; the attribute is always a World

        def __init__(
            self,
            world: World | GridMap,
            start: Any,
            goal: Any,
            name: str = "scenario",
            robot: Robot | None = None,
            robot_radius: float | None = None,
            grid_map: GridMap | None = None,
            unknown: Any = None,
            movers: Any = (),
        ) -> None: ...

    def __post_init__(self, robot_radius: float | None) -> None:
        if isinstance(self.world, GridMap):
            if self.grid_map is not None and self.grid_map is not self.world:
                raise InvalidInputError("give the grid map once: as world or as grid_map")
            object.__setattr__(self, "grid_map", self.world)
            object.__setattr__(self, "world", self.world.world())
        elif self.grid_map is not None:
            if not isinstance(self.grid_map, GridMap):
                raise InvalidInputError(f"grid_map must be a GridMap, got {_short(self.grid_map)}")
            if self.world is not self.grid_map.world():
                raise InvalidInputError("world must be grid_map.world() when a grid map is given")
        if not isinstance(self.world, World):
            raise InvalidInputError(
                f"world must be a trinav.World or a grid map, got {_short(self.world)}"
            )
        if isinstance(self.start, (str, bytes)) or not hasattr(self.start, "__len__"):
            raise InvalidInputError(f"start must be (x, y, theta), got {_short(self.start)}")
        s = tuple(self.start)
        if len(s) != 3:
            raise InvalidInputError(f"start must be (x, y, theta), got {_short(self.start)}")
        start = (finite("start x", s[0]), finite("start y", s[1]), finite("start theta", s[2]))
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", point("goal", self.goal))
        if not isinstance(self.name, str):
            raise InvalidInputError(f"name must be a string, got {_short(self.name)}")
        if self.robot is not None and not isinstance(self.robot, Robot):
            raise InvalidInputError(f"robot must be a trinav.Robot, got {_short(self.robot)}")
        if robot_radius is not None:
            base = self.robot if self.robot is not None else Robot()
            object.__setattr__(self, "robot", base.with_values(radius=robot_radius))
        object.__setattr__(self, "unknown", _unknown(self.unknown, self.world))
        if isinstance(self.movers, Mover) or not isinstance(self.movers, Sequence):
            raise InvalidInputError(
                f"movers must be a list of trinav.Mover (MovingCircle, WaypointMover), "
                f"got {_short(self.movers)}"
            )
        for i, m in enumerate(self.movers):
            if not isinstance(m, Mover):
                raise InvalidInputError(
                    f"movers[{i}] must be a trinav.Mover (MovingCircle, WaypointMover), "
                    f"got {_short(m)}"
                )
        object.__setattr__(self, "movers", tuple(self.movers))
        u = self.unknown
        truth = self.world.with_shapes(u.circles, polygons=u.polygons, boxes=u.boxes, walls=u.walls)
        object.__setattr__(self, "_truth", truth)

    @property
    def truth(self) -> World:
        """The static truth: the map's shapes and the unknown ones (movers aside)."""
        return self._truth

    @property
    def has_unknown(self) -> bool:
        """Whether anything exists that the map does not show (unknown shapes or movers)."""
        return len(self.unknown) > 0 or len(self.movers) > 0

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
            and self.robot == other.robot
            and same_world(self.world, other.world)
            and same_world(self.unknown, other.unknown)
            and self.movers == other.movers
        )

    def __hash__(self) -> int:
        circles = tuple(self.world.circles.ravel().tolist())
        return hash((self.name, self.start, self.goal, self.robot, self.world.bounds, circles))

    def to_dict(self) -> dict[str, Any]:
        """The file form: plain lists of floats (see the module docstring)."""
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: Any, base: Any = None) -> Scenario:
        """Parse and validate the file form; raises :class:`ScenarioError` naming the field.
        A map file is found relative to `base` (a folder; default: the working folder)."""
        return from_dict(data, base)


def _unknown(value: Any, world: World) -> World:
    """`value` (None, circles ``(n, 3)`` or a World) as a World with `world`'s bounds."""
    if value is None:
        return World(None, world.bounds)
    if isinstance(value, World):
        if value.bounds == world.bounds:
            return value
        return World(None, world.bounds).with_shapes(
            value.circles, polygons=value.polygons, boxes=value.boxes, walls=value.walls
        )
    if isinstance(value, (str, bytes, Mapping)):
        raise InvalidInputError(
            f"unknown must be circles (n, 3) or a trinav.World, got {_short(value)}"
        )
    try:
        return World(value, world.bounds)
    except InvalidInputError as exc:
        raise InvalidInputError(f"unknown: {exc}") from None


def same_world(a: World, b: World) -> bool:
    """Whether two worlds hold the same bounds and shapes (in the same order)."""
    if a is b:
        return True
    if a.bounds != b.bounds or len(a.polygons) != len(b.polygons):
        return False
    return (
        bool(np.array_equal(a.circles, b.circles))
        and bool(np.array_equal(a.boxes, b.boxes))
        and bool(np.array_equal(a.walls, b.walls))
        and all(np.array_equal(p, q) for p, q in zip(a.polygons, b.polygons))
    )


# The short form reads back too; set after the class is built, as the init-only field
# of the same name is taken by then.
setattr(  # noqa: B010 (assigned, it would read as a second field to type checkers)
    Scenario,
    "robot_radius",
    property(
        lambda self: None if self.robot is None else self.robot.radius,
        doc="The scenario robot's radius (m), or None without a robot.",
    ),
)


def validate(scenario: Scenario, robot_radius: float | None = None, margin: float = 0.0) -> None:
    """Check that the start and goal lie inside the bounds and that a disk of radius
    ``robot_radius + margin`` there overlaps no circle and crosses no wall (touching is
    allowed). `robot_radius` defaults to the scenario robot's radius, or 0 (a point robot).
    The same disk must not overlap a mover at the start at time 0, nor at the goal where a
    mover comes to rest (:attr:`~trinav.planning.world.Mover.resting_point`): a goal a mover
    passes over is allowed, one it covers for ever is not.

    Raises :class:`ScenarioError` naming ``start`` or ``goal`` and the circle or mover.
    """
    if not isinstance(scenario, Scenario):
        raise InvalidInputError(f"scenario must be a trinav.Scenario, got {type(scenario)}")
    clear = _robot_radius(scenario, robot_radius) + non_negative("margin", margin)
    for name, (x, y) in (("start", scenario.start_xy), ("goal", scenario.goal)):
        _check_endpoint(name, x, y, scenario.world, clear)
        _check_endpoint(name, x, y, scenario.unknown, clear, "unknown")
    what = "the point" if clear == 0.0 else f"the robot disk of radius {clear}"
    (sx, sy), (gx, gy) = scenario.start_xy, scenario.goal
    for i, m in enumerate(scenario.movers):
        mx, my = (float(v) for v in m.positions(np.zeros(1))[0])
        if math.hypot(mx - sx, my - sy) < m.radius + clear:
            raise ScenarioError(
                f"field 'start': {what} at ({sx}, {sy}) overlaps movers[{i}] at time 0 "
                f"(centre ({mx}, {my}), radius {m.radius})"
            )
        rest = m.resting_point
        if rest is not None and math.hypot(rest[0] - gx, rest[1] - gy) < m.radius + clear:
            raise ScenarioError(
                f"field 'goal': {what} at ({gx}, {gy}) overlaps movers[{i}] for ever "
                f"(it comes to rest at ({rest[0]}, {rest[1]}), radius {m.radius})"
            )


def _robot_radius(scenario: Scenario, robot_radius: float | None) -> float:
    if robot_radius is not None:
        return non_negative("robot_radius", robot_radius)
    return 0.0 if scenario.robot is None else scenario.robot.radius


def _check_endpoint(
    field: str, x: float, y: float, world: World, clear: float, label: str = "world"
) -> None:
    """Raise unless a disk of radius `clear` at ``(x, y)`` fits in `world` (called `label`
    in the message)."""
    xmin, xmax, ymin, ymax = world.bounds
    # Half-open, as the grid's cells cover the bounds: a point on xmax or ymax has no cell.
    if not (xmin <= x < xmax and ymin <= y < ymax):
        raise ScenarioError(
            f"field '{field}': ({x}, {y}) lies outside world.bounds: it must satisfy "
            f"{xmin} <= x < {xmax} and {ymin} <= y < {ymax}"
        )
    what = "the point" if clear == 0.0 else f"the robot disk of radius {clear}"
    c = world.circles
    if len(c):
        gap = np.hypot(c[:, 0] - x, c[:, 1] - y) - c[:, 2] - clear
        i = int(np.argmin(gap))
        if gap[i] < 0.0:
            cx, cy, r = (float(v) for v in c[i])
            raise ScenarioError(
                f"field '{field}': {what} at ({x}, {y}) overlaps {label}.circles[{i}] "
                f"({cx}, {cy}, {r})"
            )
    wall = min(x - xmin, xmax - x, y - ymin, ymax - y)
    if wall < clear:
        raise ScenarioError(
            f"field '{field}': {what} at ({x}, {y}) crosses the world bounds "
            f"(wall clearance {wall})"
        )


# --- the dict form (what scenario files hold) ---------------------------------------------

_FIELDS = ("name", "start", "goal", "world", "robot", "robot_radius", "unknown", "movers")
_REQUIRED = ("name", "start", "goal", "world")
_SHAPE_FIELDS = ("bounds", "circles", "polygons", "boxes", "walls")
_UNKNOWN_FIELDS = _SHAPE_FIELDS[1:]
_MOVER_FIELDS = ("position", "velocity", "radius")
_WAYPOINT_FIELDS = ("waypoints", "speed", "radius", "loop", "start_time")
_MAP_FIELDS = ("map", "resolution", "origin", "occupied_thresh", "free_thresh", "negate")
#: Map formats read with a resolution and an origin of their own (the others carry theirs).
_BARE_MAPS = (".png", ".pgm", ".ppm", ".pnm", ".bmp", ".npy")


def to_dict(scenario: Scenario, base: Any = None) -> dict[str, Any]:
    """The file form of `scenario`: ``{name, start, goal, world}`` plus ``robot`` (every
    field of :class:`~trinav.robot.Robot`) when set, with plain Python floats. ``world`` is
    ``{bounds, circles}`` and, when the world has them, ``polygons``, ``boxes`` and ``walls``;
    for a scenario made from a grid map it is ``{map: path}`` (with ``resolution`` and
    ``origin`` for an image or array map), the path relative to the folder `base` when it
    can be (the folder the file will be written to)."""
    if not isinstance(scenario, Scenario):
        raise InvalidInputError(f"scenario must be a trinav.Scenario, got {type(scenario)}")
    w = scenario.world
    world: dict[str, Any]
    if scenario.grid_map is not None:
        gm = scenario.grid_map
        if gm.source is None:
            raise ScenarioError(
                "a scenario made from a grid map is written with the map's file: write the map "
                "first (tn.save_map) and load it (tn.load_map)"
            )
        world = {"map": _map_path(gm.source, base)}
        if gm.source.suffix.lower() in _BARE_MAPS:
            world["resolution"] = float(gm.resolution)
            world["origin"] = [float(v) for v in gm.origin]
    else:
        world = {"bounds": [float(v) for v in w.bounds], **_shape_lists(w)}
    out: dict[str, Any] = {
        "name": str(scenario.name),
        "start": [float(v) for v in scenario.start],
        "goal": [float(v) for v in scenario.goal],
        "world": world,
    }
    if scenario.robot is not None:
        out["robot"] = scenario.robot.to_dict()
    if len(scenario.unknown):
        out["unknown"] = _shape_lists(scenario.unknown)
    if scenario.movers:
        out["movers"] = [_mover_dict(m) for m in scenario.movers]
    return out


def _mover_dict(m: Mover) -> dict[str, Any]:
    """The file form of a mover: ``{position, velocity, radius}`` or ``{waypoints, speed,
    radius, loop}`` (and ``start_time`` when not 0)."""
    if isinstance(m, MovingCircle):
        return {
            "position": [float(v) for v in m.position],
            "velocity": [float(v) for v in m.velocity],
            "radius": float(m.radius),
        }
    if isinstance(m, WaypointMover):
        out: dict[str, Any] = {
            "waypoints": [[float(x), float(y)] for x, y in m.waypoints],
            "speed": float(m.speed),
            "radius": float(m.radius),
            "loop": bool(m.loop),
        }
        if m.start_time != 0.0:
            out["start_time"] = float(m.start_time)
        return out
    raise ScenarioError(f"a mover of type {type(m).__name__} has no file form")


def _shape_lists(w: World) -> dict[str, Any]:
    """The shapes of `w` as plain lists (``circles`` always, the other kinds when present)."""
    out: dict[str, Any] = {"circles": w.circles.tolist()}
    if len(w.polygons):
        out["polygons"] = [p.tolist() for p in w.polygons]
    if len(w.boxes):
        out["boxes"] = w.boxes.tolist()
    if len(w.walls):
        out["walls"] = w.walls.tolist()
    return out


def _map_path(source: Path, base: Any) -> str:
    if base is not None:
        try:
            return os.path.relpath(source.resolve(), Path(base).resolve())
        except ValueError:  # another drive (Windows)
            pass
    return str(source.resolve())


def from_dict(data: Any, base: Any = None) -> Scenario:
    """Parse and validate the file form (see :mod:`trinav.lab.scenarios`); raises
    :class:`ScenarioError` naming the field. A ``world.map`` path is relative to the folder
    `base` (the scenario file's; default: the working folder)."""
    _check_keys("", data, _FIELDS, _REQUIRED)
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"field 'name' must be a non-empty string, got {_short(name)}")
    start = _numbers("start", data["start"], ("x", "y", "theta"))
    goal = _numbers("goal", data["goal"], ("x", "y"))
    world_field = data["world"]
    if isinstance(world_field, Mapping) and "map" in world_field:
        _check_keys("world.", world_field, _MAP_FIELDS, ("map",))
        world: World | GridMap = _grid_map(world_field, base)
    else:
        _check_keys("world.", world_field, _SHAPE_FIELDS, ("bounds",))
        world = _shapes(world_field)
    robot = _robot(data)
    bounds = world.world().bounds if isinstance(world, GridMap) else world.bounds
    unknown = _unknown_field(data.get("unknown"), bounds)
    movers = _movers(data.get("movers"))
    sc = Scenario(
        world,
        (start[0], start[1], start[2]),
        (goal[0], goal[1]),
        name=name,
        robot=robot,
        unknown=unknown,
        movers=movers,
    )
    validate(sc)
    return sc


def _unknown_field(raw: Any, bounds: tuple[float, float, float, float]) -> World | None:
    """``unknown``: a mapping of shape lists (as ``world`` has, without bounds), or a bare
    list of circles."""
    if raw is None:
        return None
    if _is_list(raw):
        raw = {"circles": raw}
    _check_keys("unknown.", raw, _UNKNOWN_FIELDS, ())
    fields = {k: raw[k] for k in _UNKNOWN_FIELDS if k in raw}
    return _shapes({"bounds": list(bounds), **fields}, prefix="unknown")


def _movers(raw: Any) -> list[Mover]:
    """``movers``: a list of ``{position: [x, y], velocity: [vx, vy], radius: r}`` (constant
    velocity) and ``{waypoints: [[x, y], ...], speed: s, radius: r, loop: false,
    start_time: t0}`` (a polyline; ``speed`` required, ``loop`` false and ``start_time`` 0
    by default)."""
    if raw is None:
        return []
    if not _is_list(raw):
        raise ScenarioError(
            "field 'movers' must be a list of {position, velocity, radius} or "
            f"{{waypoints, speed, radius, loop}}, got {_short(raw)}"
        )
    out: list[Mover] = []
    for i, m in enumerate(raw):
        where = f"movers[{i}]"
        if isinstance(m, Mapping) and "waypoints" in m:
            out.append(_waypoint_mover(where, m))
            continue
        _check_keys(f"{where}.", m, _MOVER_FIELDS, ("position",))
        pos = _numbers(f"{where}.position", m["position"], ("x", "y"))
        vel = _numbers(f"{where}.velocity", m.get("velocity", [0.0, 0.0]), ("vx", "vy"))
        radius = _mover_radius(where, m)
        out.append(MovingCircle((pos[0], pos[1]), (vel[0], vel[1]), radius))
    return out


def _mover_radius(where: str, m: Mapping[str, Any]) -> float:
    radius = _number(f"field '{where}.radius'", m.get("radius", 0.3))
    if radius <= 0:
        raise ScenarioError(f"field '{where}.radius' must be > 0, got {radius}")
    return radius


def _waypoint_mover(where: str, m: Mapping[str, Any]) -> WaypointMover:
    """A ``{waypoints, speed, radius, loop, start_time}`` entry of ``movers``."""
    _check_keys(f"{where}.", m, _WAYPOINT_FIELDS, ("waypoints", "speed"))
    raw = m["waypoints"]
    if not _is_list(raw) or len(raw) < 2:
        raise ScenarioError(
            f"field '{where}.waypoints' must be a list of at least 2 [x, y], got {_short(raw)}"
        )
    pts = _table(f"{where}.waypoints", raw, ("x", "y"))
    speed = _number(f"field '{where}.speed'", m["speed"])
    if speed <= 0:
        raise ScenarioError(f"field '{where}.speed' must be > 0, got {speed}")
    radius = _mover_radius(where, m)
    loop = m.get("loop", False)
    if not isinstance(loop, bool):
        raise ScenarioError(f"field '{where}.loop' must be true or false, got {_short(loop)}")
    start_time = _number(f"field '{where}.start_time'", m.get("start_time", 0.0))
    try:
        return WaypointMover(pts, speed, radius, loop=loop, start_time=start_time)
    except InvalidInputError as exc:  # e.g. all waypoints the same point
        raise ScenarioError(f"field '{where}.waypoints': {exc}") from None


def _shapes(world: Mapping[str, Any], prefix: str = "world") -> World:
    """The World of the file form's ``bounds``, ``circles``, ``polygons``, ``boxes``, ``walls``
    (fields named ``<prefix>.circles`` and so on in errors)."""
    bounds = _numbers("world.bounds", world["bounds"], ("xmin", "xmax", "ymin", "ymax"))
    if not (bounds[0] < bounds[1] and bounds[2] < bounds[3]):
        raise ScenarioError(
            f"field 'world.bounds' must satisfy xmin < xmax and ymin < ymax, got {bounds}"
        )
    circles = _circles(world.get("circles", []), f"{prefix}.circles")
    boxes = _table(f"{prefix}.boxes", world.get("boxes", []), ("xmin", "xmax", "ymin", "ymax"))
    walls = _table(f"{prefix}.walls", world.get("walls", []), ("x1", "y1", "x2", "y2"))
    raw_polys = world.get("polygons", [])
    if not _is_list(raw_polys):
        raise ScenarioError(
            f"field '{prefix}.polygons' must be a list of polygons, each a list of [x, y], "
            f"got {_short(raw_polys)}"
        )
    polygons = [_table(f"{prefix}.polygons[{i}]", p, ("x", "y")) for i, p in enumerate(raw_polys)]
    try:
        return World(circles, tuple(bounds), polygons=polygons, boxes=boxes, walls=walls)
    except InvalidInputError as exc:  # e.g. magnitudes beyond what the geometry carries
        raise ScenarioError(f"field '{prefix}': {exc}") from None


def _grid_map(world: Mapping[str, Any], base: Any) -> GridMap:
    """The grid map a file's ``world.map`` names, read with the optional overrides."""
    raw = world["map"]
    if not isinstance(raw, str) or not raw:
        raise ScenarioError(f"field 'world.map' must be a path (a string), got {_short(raw)}")
    path = Path(raw)
    if not path.is_absolute() and base is not None:
        path = Path(base) / path
    options: dict[str, Any] = {}
    for key in ("resolution", "occupied_thresh", "free_thresh"):
        if key in world:
            options[key] = _number(f"field 'world.{key}'", world[key])
    if "origin" in world:
        options["origin"] = tuple(_numbers("world.origin", world["origin"], ("x", "y")))
    if "negate" in world:
        if not isinstance(world["negate"], (bool, int)) or world["negate"] not in (0, 1):
            raise ScenarioError(
                f"field 'world.negate' must be 0 or 1, got {_short(world['negate'])}"
            )
        options["negate"] = int(world["negate"])
    try:
        return load_map(path, **options)
    except OSError as exc:
        raise ScenarioError(
            f"field 'world.map': cannot read {path}: {exc.strerror or exc}"
        ) from None
    except InvalidInputError as exc:
        raise ScenarioError(f"field 'world.map': {exc}") from None


def _robot(data: Mapping[str, Any]) -> Robot | None:
    """The robot of the file form: ``robot`` (a mapping of :class:`~trinav.robot.Robot`
    fields), or the short form ``robot_radius`` (a number), or None."""
    raw, radius = data.get("robot"), data.get("robot_radius")
    if raw is not None and radius is not None:
        raise ScenarioError("give either field 'robot' or field 'robot_radius', not both")
    if radius is not None:
        raw = {"radius": radius}
    if raw is None:
        return None
    if not isinstance(raw, Mapping):
        raise ScenarioError(f"field 'robot' must be a mapping of robot fields, got {_short(raw)}")
    values: dict[str, Any] = {}
    for key, value in raw.items():
        where = "field 'robot_radius'" if radius is not None else f"field 'robot.{key}'"
        if key == "footprint":
            if not _is_list(value) or not all(_is_list(v) for v in value):
                raise ScenarioError(f"{where} must be a list of [x, y], got {_short(value)}")
            values[key] = [
                _numbers(f"robot.footprint[{i}]", v, ("x", "y")) for i, v in enumerate(value)
            ]
        else:
            values[key] = _number(where, value)
    try:
        return Robot.from_dict(values)
    except InvalidInputError as exc:
        where = "robot_radius" if radius is not None else "robot"
        raise ScenarioError(f"field '{where}': {exc}") from None


_PLAIN = (float, int)  # what JSON and YAML numbers are; bool is neither


def _circles(raw: Any, field: str = "world.circles") -> NDArray[np.float64]:
    """``world.circles`` as a float64 ``(n, 3)`` array (radii >= 0); see :func:`_table`."""
    out = _table(field, raw, ("x", "y", "r"), last_non_negative=True)
    return out


def _table(
    field: str, raw: Any, labels: tuple[str, ...], last_non_negative: bool = False
) -> NDArray[np.float64]:
    """A list of rows of ``len(labels)`` numbers as a float64 array. A list of lists of
    floats and ints (what files hold) is converted by NumPy in one call and checked
    vectorised; any other entry, and the first one that fails a check, goes through the
    per-entry checks, which name it (``world.circles[3][2]``). Floats are kept exactly."""
    k = len(labels)
    if not _is_list(raw):
        raise ScenarioError(
            f"field '{field}' must be a list of [{', '.join(labels)}] (may be empty), "
            f"got {_short(raw)}"
        )
    n = len(raw)
    out = np.full((n, k), np.nan)
    plain = [
        type(c) in (list, tuple) and len(c) == k and all(type(v) in _PLAIN for v in c) for c in raw
    ]
    rows = np.flatnonzero(plain)
    try:
        if len(rows) == n:
            out[:] = np.array(raw, dtype=np.float64).reshape(n, k)
        elif len(rows):
            out[rows] = np.array([raw[i] for i in rows], dtype=np.float64).reshape(-1, k)
    except OverflowError:  # an integer beyond float range: the per-entry checks say where
        out[:] = np.nan
    bad = ~np.isfinite(out).all(axis=1)  # incl. the entries not converted
    if last_non_negative:
        bad |= out[:, -1] < 0.0
    for i in np.flatnonzero(bad).tolist():
        values = _numbers(f"{field}[{i}]", raw[i], labels)
        if last_non_negative and values[-1] < 0.0:
            raise ScenarioError(
                f"field '{field}[{i}][{k - 1}]' ({labels[-1]}) must be >= 0, got {values[-1]}"
            )
        out[i] = values
    return out


def _check_keys(prefix: str, data: Any, fields: Sequence[str], required: Sequence[str]) -> None:
    what = f"field '{prefix[:-1]}'" if prefix else "a scenario"
    if not isinstance(data, Mapping):
        raise ScenarioError(
            f"{what} must be a mapping with fields {', '.join(fields)}, got {_short(data)}"
        )
    for key in data:
        if key not in fields:
            name = key if isinstance(key, str) and len(key) <= 60 else _short(key)
            raise ScenarioError(
                f"unknown field '{prefix}{name}' (expected {', '.join(prefix + f for f in fields)})"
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
