"""Estimation: what the robot makes of its own sensors. Wheel encoders and a gyro
(:mod:`.sensors`), scan-to-map matching of the lidar against the prior map
(:mod:`.scan_match`, the hot loop in Rust) and an EKF that fuses them (:mod:`.ekf`)."""

from .ekf import EKF, EKFConfig, EstimatorEvent
from .scan_match import ScanMatch, ScanMatcher, ScanMatcherConfig
from .sensors import Gyro, SensorConfig

__all__ = [
    "EKF",
    "EKFConfig",
    "EstimatorEvent",
    "ScanMatch",
    "ScanMatcher",
    "ScanMatcherConfig",
    "Gyro",
    "SensorConfig",
]
