"""Pure pursuit along a global path: the "A* alone" architecture's local controller.

It follows the path blindly (no obstacle reaction): the point of comparison that shows
what the reactive layers add.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._validate import positive
from ..kinematics import wrap_angle
from ..robot import Robot


@dataclass(frozen=True)
class PursuitConfig:
    """Pure pursuit parameters (m, s, rad)."""

    lookahead: float = 0.8
    """Distance (m) along the path to the pursued point."""
    speed: float = 0.6
    """Cruise speed (m/s), at most the robot's ``v_max``."""
    slow_radius: float = 1.0
    """Within this distance (m) of the path's end the speed ramps down linearly."""
    turn_in_place: float = 1.2
    """Heading error (rad) above which the robot turns on the spot first."""

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, positive(f.name, getattr(self, f.name)))


def pure_pursuit(
    state: NDArray, path: NDArray, config: PursuitConfig, robot: Robot | None = None
) -> tuple[float, float]:
    """Command ``(v, omega)`` steering `state` along `path` ``(m, 2)`` (m), within the
    robot's ``v_max`` and ``omega_max``."""
    rb = robot if robot is not None else Robot()
    x, y, theta = float(state[0]), float(state[1]), float(state[2])
    pts = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
    (gx, gy), _ = _core.lookahead_point(pts, (x, y), config.lookahead)
    ex, ey = pts[-1, 0] - x, pts[-1, 1] - y
    alpha = wrap_angle(math.atan2(gy - y, gx - x) - theta)
    dist = math.hypot(gx - x, gy - y)
    speed = min(config.speed, rb.v_max) * min(1.0, math.hypot(ex, ey) / config.slow_radius)
    if abs(alpha) > config.turn_in_place:
        return 0.0, math.copysign(rb.omega_max, alpha)
    # Curvature of the arc through the pursued point: 2 sin(alpha) / distance.
    curvature = 2.0 * math.sin(alpha) / dist if dist > 1e-9 else 0.0
    omega = max(-rb.omega_max, min(rb.omega_max, speed * curvature))
    return speed, omega
