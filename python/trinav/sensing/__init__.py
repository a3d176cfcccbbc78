"""Sensing: what the robot measures of the world (a lidar) and the map it builds from it
(a layered costmap)."""

from .costmap import Costmap, CostmapConfig
from .lidar import Lidar

__all__ = ["Costmap", "CostmapConfig", "Lidar"]
