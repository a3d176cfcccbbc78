"""Draw ``office.yaml`` + ``office.pgm``: a ROS map_server map of an office floor as a SLAM
run would leave it, deterministically (run ``python scenarios/maps/make_office.py``).

400 x 300 cells at 0.05 m (20 x 15 m), origin (-1, -1): a building from (0, 0) to (18, 13)
with 0.25 m outer walls and 0.15 m inner walls; a 2 m corridor along it, entered from the
west by a 1 m door (a patch of free space seen outside it); four offices south of it behind
0.9 m doors; an open-plan room (two 1 m doors, six desk clusters) and a meeting room (a 1 m
door, a table) north of it. Outside the building is unknown (grey 205), as in SLAM maps, and
so are two unseen corners inside; a few isolated cells of sensor noise (occupied or unknown)
are scattered where they close no passage.

A robot of radius ``ROBOT_RADIUS`` = 0.3 m can drive from ``START`` (office A, south-west,
facing north) to ``GOAL`` (meeting room, north-east): ``main()`` checks it with
:func:`trinav.astar` on the map's grid with every cell closer than the radius plus a cell
diagonal (centre to centre) to an occupied cell blocked; ``tests/planning/test_maps.py``
checks it again.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage

import trinav as tn

HERE = Path(__file__).resolve().parent
RESOLUTION = 0.05
ORIGIN = (-1.0, -1.0)
SHAPE = (300, 400)  # rows (y), cols (x)
START = (2.3, 3.0, math.pi / 2)  # x, y (m), heading (rad)
GOAL = (16.8, 12.0)  # x, y (m)
ROBOT_RADIUS = 0.3
SEED = 7

OUTER, INNER = 0.25, 0.15  # wall thickness (m)


def _cells(x0: float, x1: float, y0: float, y1: float) -> tuple[slice, slice]:
    """Rows and columns of the cells inside the world box [x0, x1] x [y0, y1] (m)."""

    def index(v: float, o: float) -> int:
        return int(round((v - o) / RESOLUTION))

    return (
        slice(index(y0, ORIGIN[1]), index(y1, ORIGIN[1])),
        slice(index(x0, ORIGIN[0]), index(x1, ORIGIN[0])),
    )


def build() -> tn.GridMap:
    """The office map (deterministic)."""
    occupied = np.zeros(SHAPE, dtype=bool)
    unknown = np.ones(SHAPE, dtype=bool)  # nothing seen yet

    def see(x0: float, x1: float, y0: float, y1: float) -> None:
        unknown[_cells(x0, x1, y0, y1)] = False

    def solid(x0: float, x1: float, y0: float, y1: float) -> None:
        occupied[_cells(x0, x1, y0, y1)] = True
        unknown[_cells(x0, x1, y0, y1)] = False

    def door(x0: float, x1: float, y0: float, y1: float) -> None:
        occupied[_cells(x0, x1, y0, y1)] = False

    # The building, walls and all, is seen; outside only the patch by the entrance.
    see(0.0, 18.0, 0.0, 13.0)
    see(-0.9, 0.0, 5.6, 7.4)
    # Outer walls.
    solid(0.0, 18.0, 0.0, OUTER)
    solid(0.0, 18.0, 13.0 - OUTER, 13.0)
    solid(0.0, OUTER, 0.0, 13.0)
    solid(18.0 - OUTER, 18.0, 0.0, 13.0)
    door(0.0, OUTER, 6.0, 7.0)  # the entrance, into the corridor's west end
    # The corridor (y 5.5 .. 7.5) and its walls.
    solid(0.0, 18.0, 5.5 - INNER, 5.5)
    solid(0.0, 18.0, 7.5, 7.5 + INNER)
    # South: offices A..D, their walls and doors (0.9 m).
    for x in (4.5, 9.0, 13.5):
        solid(x, x + INNER, 0.0, 5.5)
    for x0 in (1.9, 6.4, 10.9, 15.2):
        door(x0, x0 + 0.9, 5.5 - INNER, 5.5)
    # North: the open-plan room (two 1 m doors) and the meeting room (one).
    solid(11.0, 11.0 + INNER, 7.5, 13.0)
    for x0 in (3.0, 8.0, 14.0):
        door(x0, x0 + 1.0, 7.5, 7.5 + INNER)
    # Furniture.
    solid(OUTER, 1.85, OUTER, 1.05)  # office A: desk
    solid(3.9, 4.5, 3.8, 5.5 - INNER)  # office A: cabinet
    solid(4.5 + INNER, 5.05, 1.5, 4.5)  # office B: bookshelf
    solid(7.2, 8.8, OUTER, 1.05)  # office B: desk
    solid(9.0 + INNER, 10.75, OUTER, 1.05)  # office C: desks
    solid(11.9, 13.5, OUTER, 1.05)
    solid(14.8, 16.4, 2.0, 2.8)  # office D: desk
    for x0, x1 in ((1.2, 3.6), (4.6, 7.0), (8.0, 10.2)):  # open plan: desk clusters
        solid(x0, x1, 8.8, 10.0)
        solid(x0, x1, 11.0, 12.0)
    solid(12.8, 16.0, 9.2, 10.8)  # meeting room: table
    solid(12.0, 12.6, 7.0, 7.5)  # corridor: printer
    # Unseen corners: office D's south-east one, the meeting room's north-west one.
    unknown[_cells(17.0, 18.0 - OUTER, OUTER, 1.0)] = True
    unknown[_cells(11.0 + INNER, 11.8, 12.2, 13.0 - OUTER)] = True
    # Sensor noise: isolated cells far (> 1 m) from everything and from the start and goal.
    rng = np.random.default_rng(SEED)
    clear = ndimage.distance_transform_edt(~(occupied | unknown)) * RESOLUTION > 1.0
    rows, cols = np.nonzero(clear)
    centres = np.column_stack(
        (ORIGIN[0] + (cols + 0.5) * RESOLUTION, ORIGIN[1] + (rows + 0.5) * RESOLUTION)
    )
    far = (np.hypot(*(centres - START[:2]).T) > 1.0) & (np.hypot(*(centres - GOAL).T) > 1.0)
    pick = rng.choice(np.flatnonzero(far), size=40, replace=False)
    occupied[rows[pick[:25]], cols[pick[:25]]] = True
    unknown[rows[pick[25:]], cols[pick[25:]]] = True
    return tn.GridMap(occupied, RESOLUTION, ORIGIN, unknown=unknown, name="office")


def drivable(grid_map: tn.GridMap, radius: float) -> tn.OccupancyGrid:
    """`grid_map`'s grid with every cell whose centre is within ``radius`` plus a cell
    diagonal of an occupied cell's centre blocked: a disk of `radius` on any path of the
    remaining cells stays clear of every occupied cell."""
    res = grid_map.resolution
    clearance = ndimage.distance_transform_edt(~grid_map.occupied) * res
    return tn.OccupancyGrid(clearance <= radius + res * math.sqrt(2.0), res, grid_map.origin)


def main(out_dir: Path = HERE) -> Path:
    grid_map = build()
    path = tn.astar(drivable(grid_map, ROBOT_RADIUS), START[:2], GOAL)
    yaml_path = tn.save_map(grid_map, Path(out_dir) / "office.yaml")
    print(f"{grid_map}\nwrote {yaml_path}; START -> GOAL: {path.cost:.2f} m for r = 0.3 m")
    return yaml_path


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
