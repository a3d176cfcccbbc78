"""Global planning: the world and its shapes, occupancy grids, A* and path simplification,
map files."""
