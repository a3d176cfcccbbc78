"""Sensing: what the robot measures of the world (a lidar) and the map it builds from it
(a layered costmap), and the tracks of what moves in it."""

from .costmap import Costmap, CostmapConfig
from .lidar import Lidar, scan_points
from .tracking import Track, Tracker, TrackerConfig

__all__ = ["Costmap", "CostmapConfig", "Lidar", "Track", "Tracker", "TrackerConfig", "scan_points"]
