"""The robot: the one record of its size and limits that every layer reads.

The planners (DWA, MPC, pure pursuit), the PID loops, the simulated plant, the metrics, the
figures, scenario files and the command line all take their physical parameters from one
:class:`Robot`. Their own configurations hold tuning only, so a value set once (in the API,
a scenario file or on the command line) is the value everywhere.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validate import finite, float_array, non_negative, positive
from .errors import InvalidInputError

__all__ = ["Robot", "RobotView", "ROBOT_FIELDS", "DEFAULT_RADIUS"]

#: Radius (m) of the default robot.
DEFAULT_RADIUS = 0.3


def _param(default: float | None, unit: str, doc: str) -> Any:
    """A numeric robot field; its unit and meaning live in the metadata, read by the command
    line and the docs."""
    return field(default=default, metadata={"unit": unit, "doc": doc})


@dataclass(frozen=True)
class Robot:
    """A differential-drive robot (SI units). The defaults are the reference robot: a 0.3 m
    disk, 0.8 m/s, 1.2 rad/s, wheels of 0.08 m on a 0.4 m axle.

    With a `footprint` (a convex polygon in the robot frame, x forward, y left, metres), the
    robot's outline is that polygon and `radius` is its circumscribed radius (computed; leave
    `radius` unset or give the same value). Without one the robot is a disk of `radius`.
    """

    radius: float = _param(
        None,
        "m",
        "radius of the robot disk, 0.3 by default (with a footprint: its circumscribed radius)",
    )
    wheel_base: float = _param(0.4, "m", "distance between the wheel contact points")
    wheel_radius: float = _param(0.08, "m", "wheel radius")
    max_wheel_speed: float = _param(12.5, "rad/s", "wheel speed at full motor signal")
    motor_tau: float = _param(0.05, "s", "time constant of a wheel motor's speed")
    v_min: float = _param(-0.2, "m/s", "slowest linear velocity (negative: reverse allowed)")
    v_max: float = _param(0.8, "m/s", "fastest linear velocity")
    omega_max: float = _param(1.2, "rad/s", "largest angular velocity, both ways")
    accel_v: float = _param(1.0, "m/s^2", "linear acceleration limit")
    accel_omega: float = _param(3.0, "rad/s^2", "angular acceleration limit")
    tau_v: float = _param(0.2, "s", "lag of the linear velocity in the planners' model")
    tau_omega: float = _param(0.1, "s", "lag of the angular velocity in the planners' model")
    footprint: Any = field(
        default=None,
        metadata={"unit": "m", "doc": "convex outline (k, 2) in the robot frame; None: a disk"},
        compare=False,
    )

    def __post_init__(self) -> None:
        poly = None if self.footprint is None else _convex_footprint(self.footprint)
        if poly is not None:
            circum = float(np.hypot(poly[:, 0], poly[:, 1]).max())
            if self.radius is not None and not math.isclose(
                finite("radius", self.radius), circum, rel_tol=1e-9
            ):
                raise InvalidInputError(
                    f"radius {self.radius} differs from the footprint's circumscribed radius "
                    f"{circum}; leave radius out"
                )
            object.__setattr__(self, "radius", circum)
            object.__setattr__(self, "footprint", poly)
        elif self.radius is None:
            object.__setattr__(self, "radius", DEFAULT_RADIUS)
        for f in fields(self):
            if f.name == "footprint":
                continue
            value = getattr(self, f.name)
            label = f"robot {f.name}"
            if f.name == "v_min":
                v = finite(label, value)
            elif f.name == "radius":
                v = non_negative(label, value)
            else:
                v = positive(label, value)
            if abs(v) > 1e6:
                raise InvalidInputError(
                    f"robot {f.name} must be within 1e6 {f.metadata['unit']}, got {v}"
                )
            object.__setattr__(self, f.name, v)
        if self.v_min > 0.0:
            raise InvalidInputError(f"v_min must be <= 0 (0: no reversing), got {self.v_min}")
        top, turn = self.top_speed, self.top_turn_rate
        if self.v_max > top * (1 + 1e-12) or -self.v_min > top * (1 + 1e-12):
            raise InvalidInputError(
                f"v_max {self.v_max} and -v_min {-self.v_min} m/s must not exceed the wheels' top "
                f"speed wheel_radius * max_wheel_speed = {top} m/s"
            )
        if self.omega_max > turn * (1 + 1e-12):
            raise InvalidInputError(
                f"omega_max {self.omega_max} rad/s must not exceed the wheels' top turn rate "
                f"2 * wheel_radius * max_wheel_speed / wheel_base = {turn} rad/s"
            )

    # --- derived quantities ---------------------------------------------------------------

    @property
    def top_speed(self) -> float:
        """Linear speed (m/s) with both wheels at full speed."""
        return self.wheel_radius * self.max_wheel_speed

    @property
    def top_turn_rate(self) -> float:
        """Turn rate (rad/s) with the wheels at full speed in opposite directions."""
        return 2.0 * self.wheel_radius * self.max_wheel_speed / self.wheel_base

    @property
    def inscribed_radius(self) -> float:
        """Radius (m) of the largest disk about the centre inside the outline."""
        if self.footprint is None:
            return self.radius
        p = self.footprint
        q = np.roll(p, -1, axis=0)
        edge = q - p
        # Distance from the origin to each edge's line (the polygon is convex and holds it).
        cross = np.abs(p[:, 0] * edge[:, 1] - p[:, 1] * edge[:, 0])
        return float((cross / np.hypot(edge[:, 0], edge[:, 1])).min())

    def outline(self, samples: int = 48) -> NDArray[np.float64]:
        """The outline ``(k, 2)`` in the robot frame: the footprint, or a polygon of
        `samples` points on the disk (for drawing)."""
        if self.footprint is not None:
            return self.footprint
        a = np.linspace(0.0, 2.0 * math.pi, samples, endpoint=False)
        return self.radius * np.column_stack((np.cos(a), np.sin(a)))

    # --- equality and the file form --------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Robot):
            return NotImplemented
        same = all(getattr(self, n) == getattr(other, n) for n in ROBOT_FIELDS)
        if self.footprint is None or other.footprint is None:
            return same and self.footprint is None and other.footprint is None
        return same and bool(np.array_equal(self.footprint, other.footprint))

    def __hash__(self) -> int:
        fp = None if self.footprint is None else tuple(self.footprint.ravel().tolist())
        return hash((tuple(getattr(self, n) for n in ROBOT_FIELDS), fp))

    def to_dict(self) -> dict[str, Any]:
        """Plain numbers (and the footprint as a list of ``[x, y]``, when there is one)."""
        out: dict[str, Any] = {n: float(getattr(self, n)) for n in ROBOT_FIELDS}
        if self.footprint is not None:
            out["footprint"] = self.footprint.tolist()
            del out["radius"]
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Robot:
        """The robot of a mapping of field names to values (unknown names are refused)."""
        if not isinstance(data, Mapping):
            raise InvalidInputError(f"robot must be a mapping of fields, got {type(data).__name__}")
        known = set(ROBOT_FIELDS) | {"footprint"}
        unknown = [k for k in data if k not in known]
        if unknown:
            raise InvalidInputError(
                f"unknown robot fields {unknown}; the fields are {sorted(known)}"
            )
        return cls(**data)

    def with_values(self, **changes: Any) -> Robot:
        """A copy with some fields changed; a new footprint brings its own radius."""
        if "footprint" in changes and "radius" not in changes:
            changes["radius"] = None
        return replace(self, **changes)


class RobotView:
    """Read-only views of the robot a configuration serves (``self.robot``, else the default
    robot): its limits, lags and radius. The values live in the :class:`Robot` alone."""

    robot: Robot | None

    @property
    def _the_robot(self) -> Robot:
        return self.robot if self.robot is not None else Robot()

    @property
    def v_min(self) -> float:
        """The robot's slowest linear velocity (m/s)."""
        return self._the_robot.v_min

    @property
    def v_max(self) -> float:
        """The robot's fastest linear velocity (m/s)."""
        return self._the_robot.v_max

    @property
    def omega_max(self) -> float:
        """The robot's largest angular velocity (rad/s)."""
        return self._the_robot.omega_max

    @property
    def accel_v(self) -> float:
        """The robot's linear acceleration limit (m/s^2)."""
        return self._the_robot.accel_v

    @property
    def accel_omega(self) -> float:
        """The robot's angular acceleration limit (rad/s^2)."""
        return self._the_robot.accel_omega

    @property
    def tau_v(self) -> float:
        """The robot's linear velocity lag (s)."""
        return self._the_robot.tau_v

    @property
    def tau_omega(self) -> float:
        """The robot's angular velocity lag (s)."""
        return self._the_robot.tau_omega


#: The numeric fields of :class:`Robot`, in declaration order.
ROBOT_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(Robot) if f.name != "footprint")


def _convex_footprint(value: Any) -> NDArray[np.float64]:
    """A read-only ``(k, 2)`` convex polygon, counter-clockwise, holding the origin."""
    poly = float_array("footprint", value, (None, 2)).copy()
    if len(poly) < 3:
        raise InvalidInputError(f"footprint needs at least 3 vertices, got {len(poly)}")
    if np.abs(poly).max() > 1e3:
        raise InvalidInputError("footprint vertices must be within 1e3 m of the robot centre")
    x, y = poly[:, 0], poly[:, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if area2 < 0.0:
        poly = poly[::-1].copy()
    elif area2 == 0.0:
        raise InvalidInputError("footprint has zero area")
    e = np.roll(poly, -1, axis=0) - poly
    turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    if (turn < 0.0).any():
        raise InvalidInputError("footprint must be convex")
    # The centre must lie strictly inside, so that the robot's position is on the robot.
    side = e[:, 0] * (0.0 - poly[:, 1]) - e[:, 1] * (0.0 - poly[:, 0])
    if (side <= 0.0).any():
        raise InvalidInputError("footprint must contain the robot centre (0, 0) inside it")
    poly.setflags(write=False)
    return poly
