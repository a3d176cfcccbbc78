"""The command line: ``trinav run``, ``plan``, ``compare``, ``plot`` and ``bench``.

``trinav run [SCENARIO]`` drives a scenario (the reference scenario by default) with the
robot of the scenario file, changed by any robot option given, prints the metrics and writes
the report figure (PNG), the metrics and the run's settings (JSON) and, with ``--gif``, an
animation into ``--out``. ``trinav plan [SCENARIO]`` only plans the global path.
``trinav compare`` runs architectures over a suite of scenarios (here, or on a Dask cluster)
and writes a table, a JSON of every run and figures, and with ``--save-dir`` every run
whole. ``trinav plot RESULT`` redraws the figures of a saved run. ``trinav bench`` runs the
speed comparison of the repository's ``benches/``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..control.dwa import DWAConfig
from ..control.mpc import MPCConfig, MPCSolver
from ..errors import NoPathError, TrinavError
from ..planning.astar import HEURISTICS, METHODS, astar
from ..planning.grid import OccupancyGrid
from ..planning.simplify import simplify_path
from ..robot import ROBOT_FIELDS, Robot
from ..sim.architecture import ARCHITECTURES, Estimator, MoverSource, Safety
from ..sim.plants import PlantKind
from ..sim.scenario import Scenario
from . import scenarios
from ._folders import writable_folder
from ._json import json_safe

#: Exit codes, as ``--help`` documents them.
EXIT_OK, EXIT_BAD_INPUT, EXIT_USAGE, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130

EPILOG = """exit codes:
  0    success (run: the goal was reached)
  1    bad input: an unreadable or invalid file or value (the message names it)
  2    usage: unknown command or option, or a malformed option value
  3    the run failed: collision, timeout, no progress, or no path
  130  interrupted (Ctrl-C)
"""


class UsageError(Exception):
    """A malformed option value found after parsing (exit code 2)."""


# --- shared pieces -----------------------------------------------------------------------------


def _robot_options(parser: argparse.ArgumentParser) -> None:
    """One option per :class:`~trinav.robot.Robot` field (``--radius``, ``--v-max``, ...),
    documented from the field itself; unset options keep the scenario's robot."""
    group = parser.add_argument_group(
        "robot",
        "the robot's size and limits (default: the scenario file's robot, else the "
        "reference robot); every layer reads them",
    )
    for f in fields(Robot):
        flag = "--" + f.name.replace("_", "-")
        if f.name == "footprint":
            group.add_argument(
                flag,
                type=float,
                nargs="+",
                metavar="X Y",
                help="convex outline in the robot frame, as x y pairs (m); sets the radius",
            )
        else:
            group.add_argument(
                flag,
                type=float,
                default=None,
                metavar=f.metadata["unit"].upper(),
                help=f"{f.metadata['doc']} ({f.metadata['unit']})",
            )


def _robot(args: argparse.Namespace, scenario: Scenario) -> Robot:
    """The scenario's robot (or the default one) with the options given on the command line."""
    changes: dict[str, Any] = {
        n: getattr(args, n) for n in ROBOT_FIELDS if getattr(args, n) is not None
    }
    if args.footprint is not None:
        if len(args.footprint) % 2:
            raise UsageError("--footprint takes x y pairs: an even count of numbers")
        changes["footprint"] = np.reshape(args.footprint, (-1, 2))
    base = scenario.robot if scenario.robot is not None else Robot()
    return base.with_values(**changes) if changes else base


def _scenario(path: str | None, start: Any = None, goal: Any = None) -> Scenario:
    """The scenario of a scenario file or a map file (then `start` and `goal` are needed),
    or the reference scenario; `start`/`goal` replace the file's."""
    if path:
        return scenarios.scenario_from(path, start, goal)
    sc = scenarios.seed()
    if start is None and goal is None:
        return sc
    return Scenario(sc.world, start or sc.start, goal or sc.goal, name=sc.name)


# --- trinav plan -------------------------------------------------------------------------------


def _plan(args: argparse.Namespace) -> int:
    # A map file needs a start and a goal; a theta is not needed to plan.
    start3 = None if args.start is None else (args.start[0], args.start[1], 0.0)
    sc = _scenario(args.scenario, start3, args.goal)
    robot = _robot(args, sc)
    start, goal = sc.start_xy, sc.goal
    inflation = robot.inscribed_radius + args.margin
    # A grid map is planned on at its own cells unless a resolution is asked for.
    default = sc.grid_map.resolution if sc.grid_map is not None else 0.25
    resolution = default if args.resolution is None else args.resolution
    t0 = time.perf_counter()
    grid = OccupancyGrid.from_world(sc.world, resolution, inflation)
    t1 = time.perf_counter()
    try:
        path = astar(
            grid,
            start,
            goal,
            heuristic=args.heuristic,
            method=args.method,
            snap=True,
            backend=args.backend,
        )
    except NoPathError as exc:
        print(f"trinav: no path: {exc}", file=sys.stderr)
        return EXIT_FAILED
    t2 = time.perf_counter()
    short = simplify_path(path, grid, backend=args.backend)
    t3 = time.perf_counter()
    rows, cols = grid.shape
    print(
        f"trinav {__version__}: {sc.name}, {len(sc.world)} obstacles, robot radius {robot.radius} m"
    )
    print(
        f"grid {rows} x {cols} at {grid.resolution:g} m, inflation {inflation:g} m, "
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
    return EXIT_OK


# --- trinav run --------------------------------------------------------------------------------


def _run(args: argparse.Namespace) -> int:
    from ..sim.navigator import NavConfig, Navigator
    from ..sim.plant import PlantConfig
    from . import plot

    out = writable_folder(args.out, "--out")
    if args.save is not None and not Path(args.save).resolve().parent.is_dir():
        raise OSError(f"--save {args.save}: its folder does not exist")
    sc = _scenario(args.scenario, args.start, args.goal)
    robot = _robot(args, sc)
    settings: dict[str, Any] = {}
    for name in ("timeout", "resolution", "replan_period"):
        if getattr(args, name) is not None:
            settings[name] = getattr(args, name)
    if args.map_only:
        settings["sensor"] = None
    if args.movers is not None:
        settings["movers"] = args.movers
    settings.update(_stack_settings(args))
    plant: Any = PlantConfig(velocity_noise_std=args.noise, slip_fraction=args.slip)
    if args.plant != PlantKind.TRINAV.value:
        if args.noise or args.slip:
            raise UsageError("--noise and --slip are settings of the trinav plant")
        plant = args.plant
    config = NavConfig(
        architecture=args.architecture, robot=robot, seed=args.seed, plant=plant, **settings
    )
    t0 = time.perf_counter()
    result = Navigator(config).run(sc)
    wall = time.perf_counter() - t0
    deviation = None
    if args.against_plant is not None:
        from dataclasses import replace

        from .plant_compare import trajectory_deviation

        other = Navigator(replace(config, plant=args.against_plant)).run(sc)
        deviation = trajectory_deviation(other, result)
    m = result.metrics
    print(f"trinav {__version__}: {sc.name}, architecture {args.architecture}")
    print(f"{'result':<24} {result.reason}")
    for key, value in m.items():
        if key in ("time_per_layer", "reason", "outcome"):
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
    if deviation is not None:
        print(f"{'against plant':<24} {args.against_plant}: {other.reason}")
        for key, value in deviation.items():
            print(f"{'plant deviation ' + key:<24} {value:.4f}")
    stem = f"{sc.name}-{args.architecture}"
    written = [out / f"{stem}.png"]
    plot.report(result, sc, written[0])
    if args.gif:
        written.append(out / f"{stem}.gif")
        plot.animate(result, sc, written[-1], progress=_progress(args))
    written.append(out / f"{stem}.json")
    record = {
        "scenario": sc.name,
        "architecture": args.architecture,
        "robot": robot.to_dict(),
        "seed": args.seed,
        "noise": args.noise,
        "slip": args.slip,
        "plant": args.plant,
        **m,
    }
    if deviation is not None:
        record["plant_deviation"] = {"against": args.against_plant, **deviation}
    written[-1].write_text(json.dumps(json_safe(record), indent=2))
    print(f"wrote to {out.resolve()}: " + ", ".join(p.name for p in written))
    if args.save is not None:
        print(f"saved the run to {result.save(args.save).resolve()}")
    if not result.success:
        print(f"trinav: run failed: {result.reason}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _plot(args: argparse.Namespace) -> int:
    """Redraw the figures of a saved run."""
    from ..sim.runfile import RunFileError, load
    from . import plot

    out = writable_folder(args.out, "--out")
    result = load(args.result)
    if result.scenario is None:
        raise RunFileError(f"{args.result}: the run carries no scenario to draw")
    sc = result.scenario
    stem = Path(args.result).stem
    written = [out / f"{stem}.png"]
    plot.report(result, sc, written[0])
    if args.gif:
        written.append(out / f"{stem}.gif")
        plot.animate(result, sc, written[-1], progress=_progress(args))
    print(f"trinav {__version__}: {sc.name}, architecture {result.architecture}: {result.reason}")
    print(f"wrote to {out.resolve()}: " + ", ".join(p.name for p in written))
    return EXIT_OK


def _progress(args: argparse.Namespace) -> bool:
    """A progress bar for a person watching (stderr a terminal) or when asked for
    (``--progress``), never with ``--quiet``."""
    return not args.quiet and (getattr(args, "progress", False) or sys.stderr.isatty())


def _compare(args: argparse.Namespace) -> int:
    from .compare import Comparison, SweepInterrupted, compare

    out = writable_folder(args.out, "--out")  # before any run: a sweep may take hours
    if args.from_runs is not None:
        again = Comparison.from_runs(args.from_runs)
        paths = again.save(out, figures=not args.no_figures)
        print(again.table())
        print(
            f"{len(again.records)} saved runs re-analysed from {args.from_runs}; "
            f"wrote {', '.join(str(p) for p in paths.values())}",
            file=sys.stderr,
        )
        return EXIT_OK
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
    if args.timeout is not None:
        overrides["timeout"] = args.timeout
    if args.progress_timeout is not None:
        overrides["progress_timeout"] = args.progress_timeout
    if args.map_only:
        overrides["sensor"] = None
    if args.movers is not None:
        overrides["movers"] = args.movers
    if args.plant != PlantKind.TRINAV.value:
        overrides["plant"] = args.plant
    overrides.update(_stack_settings(args))
    archs = tuple(args.architectures)
    client = None
    if args.dask is not None or args.scheduler_file is not None:
        from .executors import dask_client

        client = dask_client(args.dask, args.scheduler_file)
    print(
        f"trinav {__version__}: {what}: {len(scs)} scenarios x {len(archs)} architectures "
        f"({', '.join(archs)})",
        file=sys.stderr,
    )
    try:
        result = compare(
            scs,
            archs,
            config=overrides,
            workers=args.workers,
            executor=None if client is None else client.get_executor(),
            progress=_progress(args),
            save_dir=args.save_dir,
        )
    except SweepInterrupted as stop:
        partial = stop.comparison
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # let the files be written
        try:
            paths = partial.save(out, figures=False)
            print(partial.table())
        finally:
            signal.signal(signal.SIGINT, previous)
        print(
            f"trinav: interrupted: {len(partial.records)} of {partial.planned} runs finished; "
            f"wrote {', '.join(str(p) for p in paths.values())} (partial)",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    finally:
        if client is not None:
            client.close()
    paths = result.save(out, figures=not args.no_figures)
    print(result.table())
    errors = sum(r["outcome"] == "error" for r in result.records)
    print(
        f"{len(result.records)} runs in {result.elapsed:.1f} s ({result.mode}); "
        f"{errors} raised; wrote {', '.join(str(p) for p in paths.values())}",
        file=sys.stderr,
    )
    return 0


def _bench(args: argparse.Namespace) -> int:
    """pytest-benchmark over the repository's ``benches/``, then its report table."""
    import importlib.util

    benches = _find_benches()
    if benches is None:
        raise OSError(
            "trinav bench runs the benchmarks of a source checkout: no benches/ folder in the "
            "working folder or beside the package; run it from the repository"
        )
    if importlib.util.find_spec("pytest_benchmark") is None:
        raise OSError('trinav bench needs pytest-benchmark: pip install ".[bench]"')
    out = writable_folder(args.out, "--out")
    report = out / "bench.json"
    env = dict(os.environ)
    if args.quick:
        env["TRINAV_BENCH_QUICK"] = "1"
    files = [str(benches / f) for f in BENCH_FILES]
    cmd = [
        sys.executable,
        "-m",
        "pytest",
        *files,
        "-p",
        "no:cacheprovider",
        f"--benchmark-json={report}",
        "--benchmark-columns=median,min,rounds",
    ]
    print("running: " + " ".join(cmd), file=sys.stderr)
    done = subprocess.run(cmd, env=env, cwd=benches.parent)
    if done.returncode != 0:
        print(f"trinav: benchmarks failed (pytest exit code {done.returncode})", file=sys.stderr)
        return EXIT_FAILED
    table = subprocess.run(
        [sys.executable, str(benches / "report.py"), str(report)], capture_output=True, text=True
    )
    print(table.stdout)
    print(f"wrote {report.resolve()}", file=sys.stderr)
    return EXIT_OK if table.returncode == 0 else EXIT_FAILED


#: The benchmark files ``trinav bench`` runs.
BENCH_FILES = ("bench_astar.py", "bench_rollout.py", "bench_dwa.py", "bench_navigation.py")


def _find_benches() -> Path | None:
    """``benches/`` in the working folder, else beside the package's source (an editable
    install run from elsewhere); None when neither has it."""
    for root in (Path.cwd(), Path(__file__).resolve().parents[3]):
        d = root / "benches"
        if all((d / f).is_file() for f in BENCH_FILES):
            return d
    return None


def _plant_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--plant",
        choices=[k.value for k in PlantKind],
        default=PlantKind.TRINAV.value,
        help="the simulated robot: TriNav's own (trinav, the default) or MuJoCo's (mujoco, "
        'pip install "trinav[mujoco]")',
    )


def _stack_options(parser: argparse.ArgumentParser) -> None:
    """The layers' switches shared by ``run`` and ``compare`` (NavConfig's fields)."""
    parser.add_argument(
        "--map-only",
        action="store_true",
        help="no lidar: the planners see the scenario's map alone (obstacles it lacks hit)",
    )
    parser.add_argument(
        "--movers",
        choices=[m.value for m in MoverSource],
        default=None,
        help="how the planners learn of movers: tracked from the lidar (track, the default), "
        "tracked but not predicted (static) or the truth (oracle)",
    )
    parser.add_argument(
        "--safety",
        choices=[s.value for s in Safety],
        default=None,
        help="the safety filter before the PID loops: none (the default) or cbf",
    )
    parser.add_argument(
        "--estimator",
        choices=[e.value for e in Estimator],
        default=None,
        help="drive on an estimate instead of the truth: ekf (odometry, gyro, scan matching) "
        "or odometry (dead reckoning); default: the truth",
    )
    parser.add_argument(
        "--mpc-horizon",
        type=int,
        default=None,
        metavar="N",
        help=f"the MPC's horizon in steps (default {MPCConfig.horizon}); beyond the DWA's "
        "rollout, the rollout is lengthened to cover it",
    )
    parser.add_argument(
        "--mpc-solver",
        choices=[s.value for s in MPCSolver],
        default=None,
        help=f"the MPC's solver (default {MPCConfig.solver.value})",
    )


def _stack_settings(args: argparse.Namespace) -> dict[str, Any]:
    """NavConfig fields from :func:`_stack_options` (only those given)."""
    settings: dict[str, Any] = {}
    if args.safety is not None:
        settings["safety"] = args.safety
    if args.estimator is not None:
        settings["estimator"] = args.estimator
    mpc: dict[str, Any] = {}
    if args.mpc_horizon is not None:
        mpc["horizon"] = args.mpc_horizon
    if args.mpc_solver is not None:
        mpc["solver"] = args.mpc_solver
    if mpc:
        settings["mpc"] = MPCConfig(**mpc)
        reach = settings["mpc"].horizon * settings["mpc"].dt
        if reach > DWAConfig.predict_time:  # the MPC tracks the DWA's rollout: cover it
            settings["dwa"] = DWAConfig(predict_time=reach)
    return settings


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``trinav``."""
    fmt = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(
        prog="trinav", description=__doc__, epilog=EPILOG, formatter_class=fmt
    )
    parser.add_argument("--version", action="version", version=f"trinav {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    r = sub.add_parser(
        "run",
        help="drive a scenario (default: the reference scenario)",
        epilog=EPILOG,
        formatter_class=fmt,
    )
    r.add_argument(
        "scenario",
        nargs="?",
        help="scenario file (.yaml, .yml, .json), or a map file (ROS map .yaml, .png, .pgm, "
        ".npy, MovingAI .map) with --start and --goal",
    )
    r.add_argument(
        "--start", type=float, nargs=3, metavar=("X", "Y", "THETA"), help="start pose (m, rad)"
    )
    r.add_argument("--goal", type=float, nargs=2, metavar=("X", "Y"), help="goal (m)")
    r.add_argument("--architecture", default="full", choices=tuple(ARCHITECTURES))
    r.add_argument(
        "--timeout", type=float, default=None, help="simulated time limit (s; default 120)"
    )
    r.add_argument(
        "--resolution",
        type=float,
        default=None,
        help="A* grid cell size with --map-only (m; default 0.25)",
    )
    r.add_argument(
        "--replan-period",
        type=float,
        default=None,
        help="also replan every this many seconds (s; default: only when the path is blocked)",
    )
    r.add_argument("--noise", type=float, default=0.0, help="wheel ground-speed noise std (m/s)")
    r.add_argument("--slip", type=float, default=0.0, help="largest wheel slip fraction (0 .. 1)")
    r.add_argument("--seed", type=int, default=0, help="seed of the noise and slip")
    _plant_option(r)
    _stack_options(r)
    r.add_argument(
        "--against-plant",
        choices=[k.value for k in PlantKind],
        default=None,
        help="also drive on this plant and print how far the two trajectories differ (m)",
    )
    r.add_argument("--out", default=".", help="folder for the figure, JSON and GIF (default: .)")
    r.add_argument("--gif", action="store_true", help="also write an animation (GIF)")
    r.add_argument(
        "--save",
        metavar="PATH",
        default=None,
        help="also save the whole run (every log, the scenario and the config) to this NPZ "
        "file, for trinav plot and tn.load_result",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    _robot_options(r)
    r.set_defaults(func=_run)

    g = sub.add_parser(
        "plot",
        help="redraw the figures of a saved run (trinav run --save)",
        epilog=EPILOG,
        formatter_class=fmt,
    )
    g.add_argument("result", help="a saved run (.npz, from trinav run --save or result.save)")
    g.add_argument("--out", default=".", help="folder for the figure and GIF (default: .)")
    g.add_argument("--gif", action="store_true", help="also write an animation (GIF)")
    g.add_argument("--quiet", action="store_true", help="no progress bar")
    g.set_defaults(func=_plot)

    p = sub.add_parser(
        "plan", help="plan the global path of a scenario", epilog=EPILOG, formatter_class=fmt
    )
    p.add_argument(
        "scenario",
        nargs="?",
        help="scenario file, or a map file with --start and --goal (default: the reference "
        "scenario)",
    )
    p.add_argument(
        "--start",
        type=float,
        nargs=2,
        metavar=("X", "Y"),
        help="start (m; default: the scenario's)",
    )
    p.add_argument(
        "--goal", type=float, nargs=2, metavar=("X", "Y"), help="goal (m; default: the scenario's)"
    )
    p.add_argument(
        "--resolution",
        type=float,
        default=None,
        help="grid cell size (m; default 0.25, a map's own cell size for a map)",
    )
    p.add_argument(
        "--margin", type=float, default=0.05, help="inflation beyond the robot radius (m)"
    )
    p.add_argument("--heuristic", default="auto", choices=HEURISTICS)
    p.add_argument("--method", default="auto", choices=METHODS)
    p.add_argument("--backend", default="rust", choices=("rust", "python"))
    _robot_options(p)
    p.set_defaults(func=_plan)

    c = sub.add_parser(
        "compare",
        help="compare architectures on a suite of scenarios",
        description="Run architectures on a suite of scenarios (or scenario files) in "
        "parallel; write table.md, runs.json and figures into --out. Failed runs are results "
        "(in the table), not errors; on Ctrl-C the runs finished so far are written (table.md "
        "says it is partial; no figures). --out is checked before the first run.",
        epilog=EPILOG,
        formatter_class=fmt,
    )
    c.add_argument("--suite", default="all", choices=scenarios.SUITE_KINDS)
    c.add_argument("--n", type=int, default=10, help="seeds per suite parameter")
    c.add_argument("--seed", type=int, default=0, help="first seed of the suite")
    c.add_argument("--scenarios", nargs="+", metavar="FILE", help="scenario files (no suite)")
    c.add_argument(
        "--architectures",
        nargs="+",
        default=["astar", "dwa", "dwa_mpc", "full"],
        choices=tuple(ARCHITECTURES),
    )
    c.add_argument("--workers", type=int, default=None, help="processes (default: CPU count)")
    c.add_argument("--radius", type=float, default=None, help="robot radius (m; default 0.3)")
    c.add_argument("--timeout", type=float, default=None, help="run timeout (s)")
    c.add_argument("--progress-timeout", type=float, default=None, help="no-progress timeout (s)")
    _plant_option(c)
    _stack_options(c)
    c.add_argument("--out", default="compare", help="folder for the table, JSON and figures")
    c.add_argument("--no-figures", action="store_true", help="write the table and JSON only")
    c.add_argument(
        "--save-dir",
        metavar="DIR",
        default=None,
        help="also keep every run whole, one NPZ file each (as trinav run --save), and the "
        "records (runs.json, table.md) in DIR, for --from-runs",
    )
    c.add_argument(
        "--from-runs",
        metavar="DIR",
        default=None,
        help="run nothing: re-analyse the runs a sweep kept with --save-dir and write the "
        "table, JSON and figures into --out",
    )
    engine = c.add_mutually_exclusive_group()
    engine.add_argument(
        "--dask",
        metavar="ADDRESS",
        default=None,
        help="send the runs to the Dask cluster whose scheduler is at ADDRESS "
        '(tcp://host:port; pip install "trinav[dask]")',
    )
    engine.add_argument(
        "--scheduler-file",
        metavar="FILE",
        default=None,
        help="send the runs to the Dask cluster of this scheduler file",
    )
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.add_argument(
        "--progress",
        action="store_true",
        help="draw the progress bar on stderr even when it is not a terminal (a log file)",
    )
    c.set_defaults(func=_compare)

    b = sub.add_parser(
        "bench",
        help="time the Rust hot loops beside their Python twins and peers",
        epilog=EPILOG,
        formatter_class=fmt,
    )
    b.add_argument("--quick", action="store_true", help="small sizes, for a quick look")
    b.add_argument("--out", default=".", help="folder for bench.json")
    b.set_defaults(func=_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``trinav`` with `argv` (default: the process's arguments); returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)  # exits with 2 on usage errors
    try:
        return int(args.func(args))
    except UsageError as exc:
        parser.print_usage(sys.stderr)
        print(f"trinav: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (TrinavError, OSError) as exc:
        print(f"trinav: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("trinav: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
