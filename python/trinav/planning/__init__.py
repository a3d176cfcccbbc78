"""Global planning: the world and its shapes, occupancy grids, A* and path simplification,
map files."""

from .maps import GridMap, load_map, save_map

__all__ = ["GridMap", "load_map", "save_map"]
