"""Command line.

``trinav run [SCENARIO.yaml] [--architecture ...] [--out DIR]`` drives a scenario (the
reference scenario by default), prints the metrics, writes the report figure (PNG) and the
metrics (JSON) into DIR, and exits non-zero with the reason when the run fails.
``trinav plan`` only plans the global path.
``trinav compare`` runs several architectures on a suite of scenarios in parallel and writes
a markdown table, a JSON of every run and figures (see ``trinav.lab.compare``).
``trinav bench`` times the Rust hot loops against their pure-Python twins (see
``trinav.bench``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import TrinavError
from ..planning.astar import HEURISTICS, astar
from ..planning.grid import OccupancyGrid
from ..planning.simplify import simplify_path
from . import scenarios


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
        f"A* ({path.heuristic}, {path.method}, {args.backend}): {len(path)} cells, "
        f"cost {path.cost:.4f} m, "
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


def _json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    return value


def _run(args: argparse.Namespace) -> int:
    from ..sim.navigator import NavConfig, Navigator
    from . import plot

    sc = scenarios.load(args.scenario) if args.scenario else scenarios.seed()
    config = NavConfig(architecture=args.architecture, robot_radius=args.radius, seed=args.seed)
    t0 = time.perf_counter()
    result = Navigator(config).run(sc)
    wall = time.perf_counter() - t0
    m = result.metrics
    print(f"trinav {__version__}: {sc.name}, architecture {args.architecture}")
    print(f"{'result':<24} {result.reason}")
    for key, value in m.items():
        if key in ("time_per_layer", "reason"):
            continue
        shown = f"{value:.4f}" if isinstance(value, float) else str(value)
        print(f"{key:<24} {shown}")
    for layer, stats in m["time_per_layer"].items():
        if stats["mean"] > 0:
            print(
                f"{'time ' + layer:<24} mean {stats['mean'] * 1e3:.3f} ms, "
                f"p50 {stats['p50'] * 1e3:.3f} ms, p99 {stats['p99'] * 1e3:.3f} ms"
            )
    print(f"{'wall time':<24} {wall:.3f} s for {m['sim_time']:.1f} s simulated")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"{sc.name}-{args.architecture}"
    figure = out / f"{stem}.png"
    plot.report(result, sc, figure)
    if args.gif:
        gif = out / f"{stem}.gif"
        plot.animate(result, sc, gif)
        print(f"wrote {gif}")
    report = out / f"{stem}.json"
    report.write_text(json.dumps(_json_safe({"scenario": sc.name, **m}), indent=2))
    print(f"wrote {figure} and {report}")
    if not result.success:
        print(f"trinav: run failed: {result.reason}", file=sys.stderr)
        return 2
    return 0


def _compare(args: argparse.Namespace) -> int:
    from ..sim.plant import PlantConfig
    from .compare import compare

    if args.scenarios:
        scs = [scenarios.load(f) for f in args.scenarios]
        what = f"{len(scs)} scenario files"
    else:
        radius = 0.3 if args.radius is None else args.radius
        scs = scenarios.suite(args.suite, n=args.n, seed=args.seed, robot_radius=radius)
        what = f"suite {args.suite}, n = {args.n}, seed {args.seed}"
    overrides: dict[str, object] = {}
    if args.radius is not None:  # the planners' robot and the simulated one
        overrides["robot_radius"] = args.radius
        overrides["plant"] = PlantConfig(robot_radius=args.radius)
    if args.timeout is not None:
        overrides["timeout"] = args.timeout
    if args.progress_timeout is not None:
        overrides["progress_timeout"] = args.progress_timeout
    archs = tuple(args.architectures)
    print(
        f"trinav {__version__}: {what}: {len(scs)} scenarios x {len(archs)} architectures "
        f"({', '.join(archs)})",
        file=sys.stderr,
    )
    result = compare(
        scs,
        archs,
        config=overrides,
        workers=args.workers,
        progress=not args.quiet,
    )
    paths = result.save(args.out, figures=not args.no_figures)
    print(result.table())
    errors = sum(r["outcome"] == "error" for r in result.records)
    print(
        f"{len(result.records)} runs in {result.elapsed:.1f} s ({result.mode}); "
        f"{errors} raised; wrote {', '.join(str(p) for p in paths.values())}",
        file=sys.stderr,
    )
    return 0


def _bench(args: argparse.Namespace) -> int:
    from . import bench

    report = bench.run(quick=args.quick, runner=args.runner, out=args.out)
    print(bench.table(report))
    return 0


def main(argv: list[str] | None = None) -> int:
    from ..sim.navigator import ARCHITECTURES

    parser = argparse.ArgumentParser(prog="trinav", description=__doc__)
    parser.add_argument("--version", action="version", version=f"trinav {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plan", help="plan a global path on the reference scenario")
    p.add_argument("--start", type=float, nargs=2, metavar=("X", "Y"))
    p.add_argument("--goal", type=float, nargs=2, metavar=("X", "Y"))
    p.add_argument("--resolution", type=float, default=0.25, help="grid cell size (m)")
    p.add_argument("--radius", type=float, default=0.3, help="robot radius (m)")
    p.add_argument("--margin", type=float, default=0.05, help="extra inflation (m)")
    p.add_argument("--heuristic", default="auto", choices=HEURISTICS)
    p.add_argument("--backend", default="rust", choices=("rust", "python"))
    p.set_defaults(func=_plan)
    r = sub.add_parser("run", help="drive a scenario (default: the reference scenario)")
    r.add_argument("scenario", nargs="?", help="scenario file (.yaml or .json)")
    r.add_argument("--architecture", default="full", choices=ARCHITECTURES)
    r.add_argument("--radius", type=float, default=0.3, help="robot radius (m)")
    r.add_argument("--seed", type=int, default=0, help="seed of the robot's noise")
    r.add_argument("--out", default=".", help="folder for the figure and the metrics")
    r.add_argument("--gif", action="store_true", help="also write an animation (GIF)")
    r.set_defaults(func=_run)
    c = sub.add_parser("compare", help="compare architectures on a suite of scenarios")
    c.add_argument("--suite", default="all", choices=scenarios.SUITE_KINDS)
    c.add_argument("--n", type=int, default=10, help="seeds per suite parameter")
    c.add_argument("--seed", type=int, default=0, help="first seed of the suite")
    c.add_argument("--scenarios", nargs="+", metavar="FILE", help="scenario files (no suite)")
    c.add_argument(
        "--architectures",
        nargs="+",
        default=["astar", "dwa", "dwa_mpc", "full"],
        choices=ARCHITECTURES,
    )
    c.add_argument("--workers", type=int, default=None, help="processes (default: CPU count)")
    c.add_argument("--radius", type=float, default=None, help="robot radius (m; default 0.3)")
    c.add_argument("--timeout", type=float, default=None, help="run timeout (s)")
    c.add_argument("--progress-timeout", type=float, default=None, help="no-progress timeout (s)")
    c.add_argument("--out", default="compare", help="folder for the table, JSON and figures")
    c.add_argument("--no-figures", action="store_true", help="write the table and JSON only")
    c.add_argument("--quiet", action="store_true", help="no progress line")
    c.set_defaults(func=_compare)
    b = sub.add_parser("bench", help="time the Rust hot loops against their Python twins")
    b.add_argument("--quick", action="store_true", help="smaller sizes (built-in runner)")
    b.add_argument(
        "--runner",
        default="auto",
        choices=("auto", "pytest", "builtin"),
        help="auto: pytest-benchmark on benches/ beside the package if present, else built-in",
    )
    b.add_argument("--out", default=".", help="folder for bench.json")
    b.set_defaults(func=_bench)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (TrinavError, OSError) as exc:
        print(f"trinav: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
