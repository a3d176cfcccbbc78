"""The robot's own sensors besides the lidar: wheel encoders and a gyro.

* **Wheel encoders** read each wheel's rotation (rad) over an odometry period, exactly
  (no quantisation): the plant's motor angles. What they miss is what the ground did:
  the plant's slip and ground-speed noise (:class:`~trinav.sim.plant.PlantConfig`)
  corrupt the odometry made from them, not the reading itself.
* **A gyro** reads the robot's mean turn rate (rad/s) over a gyro period plus a constant
  bias (drawn once per run, ``N(0, gyro_bias_std)``) plus white noise
  (``N(0, gyro_noise_std)`` per reading), from its own seeded generator.

Rates are Hz; each must divide the control rate (whole control steps per reading), and the
scan matching rate the planning rate (the lidar scans at the planning rate).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np

from .._validate import finite, non_negative, positive

__all__ = ["SensorConfig", "Gyro"]

Seed = Union[int, np.integer, np.random.SeedSequence, np.random.Generator]


@dataclass(frozen=True)
class SensorConfig:
    """Rates (Hz) and noise levels of the robot's sensors (see the module docs); the lidar's
    own are on :class:`~trinav.Lidar`."""

    odometry_rate: float = 50.0
    """Encoder readings per second (Hz)."""
    gyro_rate: float = 50.0
    """Gyro readings per second (Hz)."""
    scan_match_rate: float = 10.0
    """Scan-to-map matches per second (Hz): every scan at the default planning rate."""
    gyro_noise_std: float = 0.01
    """White noise of one gyro reading (rad/s)."""
    gyro_bias_std: float = 0.005
    """Spread of the gyro's constant bias (rad/s), drawn once per run."""

    def __post_init__(self) -> None:
        for name in ("odometry_rate", "gyro_rate", "scan_match_rate"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        for name in ("gyro_noise_std", "gyro_bias_std"):
            object.__setattr__(self, name, non_negative(name, getattr(self, name)))


class Gyro:
    """A rate gyro of `config`'s noise and bias, seeded by `seed`."""

    def __init__(self, config: SensorConfig, seed: Seed = 0):
        self.config = config
        self._rng = np.random.default_rng(seed)
        self.bias = float(self._rng.standard_normal()) * config.gyro_bias_std
        """This run's bias (rad/s): the truth, for the logs; the filter estimates it."""

    def read(self, omega: float) -> float:
        """A reading (rad/s) of the mean turn rate `omega` (rad/s) over its period."""
        w = finite("omega", omega)
        return w + self.bias + float(self._rng.standard_normal()) * self.config.gyro_noise_std
