"""Command line: ``trinav plan`` plans the reference scenario (or a given start/goal)."""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from . import __version__, scenarios
from .astar import astar
from .errors import TrinavError
from .grid import OccupancyGrid
from .simplify import simplify_path


def _plan(args: argparse.Namespace) -> int:
    sc = scenarios.seed()
    start = tuple(args.start) if args.start else sc.start_xy
    goal = tuple(args.goal) if args.goal else sc.goal
    t0 = time.perf_counter()
    grid = OccupancyGrid.from_world(sc.world, args.resolution, args.radius + args.margin)
    t1 = time.perf_counter()
    path = astar(grid, start, goal, heuristic=args.heuristic, snap=True, backend=args.backend)
    t2 = time.perf_counter()
    short = simplify_path(path, grid, backend=args.backend)
    t3 = time.perf_counter()
    rows, cols = grid.shape
    print(f"trinav {__version__}: reference scenario, {len(sc.world)} circles")
    print(
        f"grid {rows} x {cols} at {grid.resolution} m, inflation {args.radius + args.margin} m, "
        f"{int(grid.occupied.sum())} cells occupied ({(t1 - t0) * 1e3:.2f} ms)"
    )
    print(
        f"A* ({args.heuristic}, {args.backend}): {len(path)} cells, cost {path.cost:.4f} m, "
        f"{path.expanded} expanded ({(t2 - t1) * 1e3:.2f} ms)"
    )
    print(
        f"simplified: {len(short)} waypoints, length {short.cost:.4f} m ({(t3 - t2) * 1e3:.2f} ms)"
    )
    clearance = np.atleast_1d(sc.world.distance(short.points))
    print(f"min waypoint clearance {clearance.min():.3f} m")
    for x, y in short.points:
        print(f"  {x:8.3f} {y:8.3f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="trinav", description=__doc__)
    parser.add_argument("--version", action="version", version=f"trinav {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plan", help="plan a global path on the reference scenario")
    p.add_argument("--start", type=float, nargs=2, metavar=("X", "Y"))
    p.add_argument("--goal", type=float, nargs=2, metavar=("X", "Y"))
    p.add_argument("--resolution", type=float, default=0.25, help="grid cell size (m)")
    p.add_argument("--radius", type=float, default=0.3, help="robot radius (m)")
    p.add_argument("--margin", type=float, default=0.05, help="extra inflation (m)")
    p.add_argument("--heuristic", default="euclidean", choices=("euclidean", "octile", "zero"))
    p.add_argument("--backend", default="rust", choices=("rust", "python"))
    p.set_defaults(func=_plan)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except TrinavError as exc:
        print(f"trinav: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
