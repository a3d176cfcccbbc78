"""Navigation scenarios: a world, a start pose and a goal; and the reference scenario."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import finite, point
from .errors import InvalidInputError
from .world import World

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


@dataclass(frozen=True)
class Scenario:
    """A start pose ``(x, y, theta)`` (m, m, rad) and a goal ``(x, y)`` (m) in a world."""

    world: World
    start: tuple[float, float, float]
    goal: tuple[float, float]
    name: str = "scenario"

    def __post_init__(self) -> None:
        if not isinstance(self.world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {type(self.world)}")
        s = tuple(self.start)
        if len(s) != 3:
            raise InvalidInputError(f"start must be (x, y, theta), got {self.start!r}")
        start = (finite("start x", s[0]), finite("start y", s[1]), finite("start theta", s[2]))
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", point("goal", self.goal))

    @property
    def start_xy(self) -> tuple[float, float]:
        """The start position (m)."""
        return self.start[0], self.start[1]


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
