"""What the configurations of the sampling planners (:class:`~trinav.control.dwa.DWAConfig`,
:class:`~trinav.control.mppi.MPPIConfig`) share: critic weights by name, integer counts and
numbers checked the same way, and the mapping their core planner is built from."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

import numpy as np

from .._validate import short
from ..errors import InvalidInputError
from ..robot import Robot

#: The core planners' fields that come from the :class:`~trinav.robot.Robot`, by robot field.
FROM_ROBOT = {
    "robot_radius": "radius",
    "v_min": "v_min",
    "v_max": "v_max",
    "omega_max": "omega_max",
    "accel_v": "accel_v",
    "accel_omega": "accel_omega",
}


def check_tuning(
    config: Any,
    critics: tuple[str, ...],
    default_weights: Mapping[str, float],
    counts: tuple[str, ...],
    least: int,
    most: int | None = None,
) -> None:
    """Check a frozen dataclass `config` in place: ``robot`` a Robot or None; ``weights`` a
    mapping of some of `critics` to numbers, stored merged over `default_weights`; the
    fields named in `counts` integers in ``[least, most]`` (no upper bound without `most`),
    stored as ``int``; every other field a number."""
    if config.robot is not None and not isinstance(config.robot, Robot):
        raise InvalidInputError(f"robot must be a trinav.Robot, got {short(config.robot)}")
    if not isinstance(config.weights, Mapping):
        raise InvalidInputError(
            f"weights must be a mapping of critic names, got {short(config.weights)}"
        )
    unknown = set(config.weights) - set(critics)
    if unknown:
        raise InvalidInputError(
            f"unknown critic weights {sorted(map(str, unknown))}; the critics are {critics}"
        )
    merged = {**default_weights, **config.weights}
    for key, value in merged.items():
        if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
            raise InvalidInputError(f"weight {key} must be a number, got {short(value)}")
    object.__setattr__(config, "weights", merged)
    for f in fields(config):
        value = getattr(config, f.name)
        if f.name in ("weights", "robot"):
            continue
        if f.name in counts:
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
                raise InvalidInputError(
                    f"{f.name} must be an integer >= {least}, got {short(value)}"
                )
            if most is not None and value > most:
                raise InvalidInputError(f"{f.name} must be <= {most}, got {value!r}")
            object.__setattr__(config, f.name, int(value))
        elif isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
            raise InvalidInputError(f"{f.name} must be a number, got {short(value)}")


def weight_vector(weights: Mapping[str, float], critics: tuple[str, ...]) -> tuple[float, ...]:
    """`weights` in the order of `critics`."""
    return tuple(float(weights[name]) for name in critics)


def core_values(config: Any, field_names: Any, robot: Robot) -> dict[str, Any]:
    """The core planner's fields `field_names`: those of :data:`FROM_ROBOT` from `robot`,
    the others from `config`; and `robot`'s lags (``tau_v``, ``tau_omega``)."""
    values: dict[str, Any] = {
        name: getattr(config, name) for name in field_names if name not in FROM_ROBOT
    }
    values.update({core: getattr(robot, mine) for core, mine in FROM_ROBOT.items()})
    values.update(tau_v=robot.tau_v, tau_omega=robot.tau_omega)
    return values
