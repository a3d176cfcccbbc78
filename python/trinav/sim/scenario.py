"""The scenario record: the world the robot is given, a start pose and a goal, and the
checks that a start or goal is where a robot can stand.

Generators, the reference scenario and scenario files live in :mod:`trinav.lab.scenarios`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import InitVar, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import finite, non_negative, point
from .._validate import short as _short
from ..errors import InvalidInputError, ScenarioError
from ..planning.world import World
from ..robot import Robot

__all__ = ["Scenario", "validate", "to_dict", "from_dict"]


@dataclass(frozen=True, eq=False)
class Scenario:
    """A start pose ``(x, y, theta)`` (m, m, rad) and a goal ``(x, y)`` (m) in a world.

    ``robot`` (optional) is the robot the scenario is for: a run uses it unless its
    :class:`~trinav.sim.navigator.NavConfig` names a robot itself; the generators set it.
    ``robot_radius=r`` is short for ``robot=Robot(radius=r)``. Two scenarios are equal when
    all fields are, the world compared by value (bounds and circles).
    """

    world: World
    start: tuple[float, float, float]
    goal: tuple[float, float]
    name: str = "scenario"
    robot: Robot | None = None
    robot_radius: InitVar[float | None] = None

    def __post_init__(self, robot_radius: float | None) -> None:
        if not isinstance(self.world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {_short(self.world)}")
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
            and self.world.bounds == other.world.bounds
            and bool(np.array_equal(self.world.circles, other.world.circles))
        )

    def __hash__(self) -> int:
        circles = tuple(self.world.circles.ravel().tolist())
        return hash((self.name, self.start, self.goal, self.robot, self.world.bounds, circles))

    def to_dict(self) -> dict[str, Any]:
        """The file form: plain lists of floats (see the module docstring)."""
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: Any) -> Scenario:
        """Parse and validate the file form; raises :class:`ScenarioError` naming the field."""
        return from_dict(data)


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

    Raises :class:`ScenarioError` naming ``start`` or ``goal`` and the circle.
    """
    if not isinstance(scenario, Scenario):
        raise InvalidInputError(f"scenario must be a trinav.Scenario, got {type(scenario)}")
    clear = _robot_radius(scenario, robot_radius) + non_negative("margin", margin)
    for field, (x, y) in (("start", scenario.start_xy), ("goal", scenario.goal)):
        _check_endpoint(field, x, y, scenario.world, clear)


def _robot_radius(scenario: Scenario, robot_radius: float | None) -> float:
    if robot_radius is not None:
        return non_negative("robot_radius", robot_radius)
    return 0.0 if scenario.robot is None else scenario.robot.radius


def _check_endpoint(field: str, x: float, y: float, world: World, clear: float) -> None:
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
                f"field '{field}': {what} at ({x}, {y}) overlaps world.circles[{i}] "
                f"({cx}, {cy}, {r})"
            )
    wall = min(x - xmin, xmax - x, y - ymin, ymax - y)
    if wall < clear:
        raise ScenarioError(
            f"field '{field}': {what} at ({x}, {y}) crosses the world bounds "
            f"(wall clearance {wall})"
        )


# --- the dict form (what scenario files hold) ---------------------------------------------

_FIELDS = ("name", "start", "goal", "world", "robot", "robot_radius")
_REQUIRED = ("name", "start", "goal", "world")
_WORLD_FIELDS = ("bounds", "circles")


def to_dict(scenario: Scenario) -> dict[str, Any]:
    """The file form of `scenario`: ``{name, start, goal, world: {bounds, circles}}`` plus
    ``robot`` (every field of :class:`~trinav.robot.Robot`) when set, with plain Python
    floats."""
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
    if scenario.robot is not None:
        out["robot"] = scenario.robot.to_dict()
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
    circles = _circles(world["circles"])
    robot = _robot(data)
    try:
        world_obj = World(circles, tuple(bounds))
    except InvalidInputError as exc:  # e.g. magnitudes beyond what the geometry carries
        raise ScenarioError(f"field 'world': {exc}") from None
    sc = Scenario(
        world_obj,
        (start[0], start[1], start[2]),
        (goal[0], goal[1]),
        name=name,
        robot=robot,
    )
    validate(sc)
    return sc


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


def _circles(raw: Any) -> NDArray[np.float64]:
    """``world.circles`` as a float64 ``(n, 3)`` array. A list of ``[x, y, r]`` lists of
    floats and ints (what files hold) is converted by NumPy in one call and checked
    vectorised; any other entry, and the first one that fails a check, goes through the
    per-entry checks, which name it (``world.circles[3][2]``). Floats are kept exactly."""
    if not _is_list(raw):
        raise ScenarioError(
            f"field 'world.circles' must be a list of [x, y, r] (may be empty), got {_short(raw)}"
        )
    n = len(raw)
    out = np.full((n, 3), np.nan)
    plain = [
        type(c) in (list, tuple)
        and len(c) == 3
        and type(c[0]) in _PLAIN
        and type(c[1]) in _PLAIN
        and type(c[2]) in _PLAIN
        for c in raw
    ]
    rows = np.flatnonzero(plain)
    try:
        if len(rows) == n:
            out[:] = np.array(raw, dtype=np.float64).reshape(n, 3)
        elif len(rows):
            out[rows] = np.array([raw[i] for i in rows], dtype=np.float64).reshape(-1, 3)
    except OverflowError:  # an integer beyond float range: the per-entry checks say where
        out[:] = np.nan
    bad = ~np.isfinite(out).all(axis=1) | (out[:, 2] < 0.0)  # incl. the entries not converted
    for i in np.flatnonzero(bad).tolist():
        x, y, r = _numbers(f"world.circles[{i}]", raw[i], ("x", "y", "r"))
        if r < 0.0:
            raise ScenarioError(f"field 'world.circles[{i}][2]' (r) must be >= 0, got {r}")
        out[i] = x, y, r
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
