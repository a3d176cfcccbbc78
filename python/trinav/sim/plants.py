"""Which plant simulates the robot: :class:`PlantKind`, the :class:`Plant` interface both
plants implement, and :func:`plant_settings`, which turns ``NavConfig(plant=...)`` into the
settings of one.

* ``"trinav"``: :class:`~trinav.sim.plant.DifferentialDrive`, TriNav's own model (wheel
  motors in closed form, optional noise and slip, collision by exact geometry); its
  settings are a :class:`~trinav.sim.plant.PlantConfig`. The default.
* ``"mujoco"``: :class:`~trinav.sim.mujoco_plant.MujocoPlant`, the robot as a rigid body
  with wheels on a floor in MuJoCo (``pip install "trinav[mujoco]"``); its settings are a
  :class:`~trinav.sim.mujoco_plant.MujocoPlantConfig`.

A settings record builds its plant (``settings.build(robot=..., world=..., seed=...)``), so
the navigator asks for a plant in one place and never looks at the kind.
"""

from __future__ import annotations

import enum
from typing import Any, Protocol, Union, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import short
from ..errors import InvalidInputError
from ..planning.world import World
from ..robot import Robot
from .mujoco_plant import MujocoPlant, MujocoPlantConfig
from .plant import Collision, PlantConfig

__all__ = [
    "PlantKind",
    "Plant",
    "PlantSettings",
    "plant_settings",
    "MujocoPlant",
    "MujocoPlantConfig",
]

#: The settings of either plant.
PlantSettings = Union[PlantConfig, MujocoPlantConfig]


class PlantKind(str, enum.Enum):
    """The plants a run can drive on."""

    TRINAV = "trinav"
    """TriNav's own :class:`~trinav.sim.plant.DifferentialDrive`."""
    MUJOCO = "mujoco"
    """:class:`~trinav.sim.mujoco_plant.MujocoPlant` (needs the ``mujoco`` extra)."""

    def settings(self) -> PlantSettings:
        """The default settings of this plant."""
        return PlantConfig() if self is PlantKind.TRINAV else MujocoPlantConfig()


@runtime_checkable
class Plant(Protocol):
    """What the navigator (and anything else that drives a robot) needs of a plant."""

    robot: Robot

    def reset(self, state: ArrayLike | None = None) -> NDArray[np.float64]:
        """Put the robot at `state` ``(x, y, theta, v, omega)``, time 0; returns it."""
        ...

    def step(
        self, motor_signals: ArrayLike, dt: float, world: World | None = None
    ) -> NDArray[np.float64]:
        """Hold motor signals ``(u_forward, u_turn)`` for `dt` s; the new true state."""
        ...

    @property
    def state(self) -> NDArray[np.float64]:
        """The true ``(x, y, theta, v, omega)``."""
        ...

    @property
    def time(self) -> float:
        """Simulated time (s) since the reset."""
        ...

    @property
    def wheel_speeds(self) -> tuple[float, float]:
        """Wheel angular speeds ``(left, right)`` (rad/s): the odometry."""
        ...

    @property
    def wheel_angles(self) -> tuple[float, float]:
        """Wheel angles ``(left, right)`` (rad) since the reset: the encoders (the EKF's
        odometry reads their change)."""
        ...

    @property
    def collided(self) -> bool:
        """Whether the robot has hit the world."""
        ...

    @property
    def collision(self) -> Collision | None:
        """When and where it did."""
        ...


def plant_settings(value: Any) -> PlantSettings:
    """The plant settings of `value`: a :class:`PlantKind` or its value (that plant's
    default settings), or settings already (returned as they are)."""
    if isinstance(value, (PlantConfig, MujocoPlantConfig)):
        return value
    try:
        return PlantKind(value).settings()
    except ValueError:
        options = ", ".join(repr(k.value) for k in PlantKind)
        raise InvalidInputError(
            f"plant must be one of {options}, a PlantConfig or a MujocoPlantConfig, "
            f"got {short(value)}"
        ) from None
