"""Speed comparison of the Rust hot loops against their pure-Python twins (``trinav bench``).

Two runners time the same cases:

- ``"pytest"``: a thin wrapper over the pytest-benchmark suite of the repository. It runs
  ``python -m pytest benches/bench_astar.py benches/bench_rollout.py benches/bench_dwa.py
  benches/bench_navigation.py --benchmark-json=...`` in a subprocess (``benches/`` beside the
  package, i.e. a source checkout with ``pip install -e .``), keeps that JSON
  (``bench-pytest.json``) and reads the medians from it.
- ``"builtin"``: a small ``time.perf_counter`` runner over copies of the same cases (same
  sizes, seeds and configurations), for an installed package without the repository or
  without pytest-benchmark. Each case is called repeatedly for about ``min_time`` (at least
  `min_rounds`, at most `max_rounds` calls; the slow twins one to three calls) and the median
  and minimum of the single-call times are reported.

``runner="auto"`` (the default) picks pytest when ``benches/`` and pytest-benchmark are both
there, else the built-in runner. ``quick=True`` always uses the built-in runner, at smaller
sizes (A* on 256 x 256 instead of 1024 x 1024, rollout 200 instead of 1000 sequences, DWA on
the 25-circle forest only, the full-stack episode only): the pytest suite's sizes are fixed
in its files.

Cases (groups): A* (the default call; Rust plain and jump point search with Euclidean,
octile and bfs heuristics, the Python twin of each search with octile; the twin is compared
with the Rust case of the same method and heuristic), batch rollout (Rust, Python twin,
vectorised NumPy), one DWA step (Rust, Python twin) in forests of 25, 100 and 400 circles,
the planning cycle on the reference scenario (DWA + MPC, DWA only, MPC solve) and whole
reference episodes. The pytest suite has no Python twin of the full planning cycle; the
``planning-cycle-twin`` group (DWA Rust + MPC against DWA Python twin + MPC, on the same
logged states) is always timed by the built-in runner, in both modes, so that its ratio
comes from one runner.

The report (also written as JSON) lists every case (group, name, implementation, median,
min, rounds, extra numbers) and, per Python case, its median over the matching Rust case's.
"""

from __future__ import annotations

import importlib.util
import itertools
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from functools import partial
from os import PathLike
from pathlib import Path as FsPath
from typing import Any, Callable, Union

import numpy as np

PathArg = Union[str, "PathLike[str]"]
Case = dict[str, Any]

BENCH_FILES = ("bench_astar.py", "bench_rollout.py", "bench_dwa.py", "bench_navigation.py")
RUNNERS = ("auto", "pytest", "builtin")


def find_benches() -> FsPath | None:
    """The ``benches/`` folder with the four benchmark files: in the working folder (a
    checkout, with the package installed from it either way), else beside the package's
    source (an editable install run from elsewhere); None when neither has it."""
    for root in (FsPath.cwd(), FsPath(__file__).resolve().parent.parent.parent):
        d = root / "benches"
        if all((d / f).is_file() for f in BENCH_FILES):
            return d
    return None


def run(
    *,
    quick: bool = False,
    runner: str = "auto",
    out: PathArg | None = None,
    groups: Sequence[str] | None = None,
    min_time: float | None = None,
) -> dict[str, Any]:
    """Time the cases and return the report; with `out` (a folder) also write
    ``bench.json`` there (and ``bench-pytest.json`` with the pytest runner). `groups`
    (built-in runner only) keeps some case families: ``"astar"``, ``"rollout"``, ``"dwa"``,
    ``"planning-cycle"``, ``"planning-cycle-twin"``, ``"episode"``."""
    if runner not in RUNNERS:
        raise ValueError(f"runner must be one of {RUNNERS}, got {runner!r}")
    benches = find_benches()
    has_plugin = importlib.util.find_spec("pytest_benchmark") is not None
    if runner == "pytest" and quick:
        raise ValueError("quick=True uses the built-in runner (the pytest sizes are fixed)")
    if runner == "pytest" and (benches is None or not has_plugin):
        raise RuntimeError(
            "the pytest runner needs benches/ beside the package (a source checkout) and "
            "pytest-benchmark (pip install '.[bench]')"
        )
    use_pytest = runner == "pytest" or (
        runner == "auto" and not quick and benches is not None and has_plugin
    )
    t0 = time.perf_counter()
    out_dir = FsPath(out) if out is not None else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    pytest_json: FsPath | None = None
    if use_pytest:
        assert benches is not None
        with tempfile.TemporaryDirectory() as tmp:
            target = (out_dir / "bench-pytest.json") if out_dir else FsPath(tmp) / "bench.json"
            cases = run_pytest(benches, target)
            pytest_json = target if out_dir else None
        cases += builtin_cases(quick=False, groups=("planning-cycle-twin",), min_time=min_time)
    else:
        cases = builtin_cases(quick=quick, groups=groups, min_time=min_time)
    report = {
        "runner": "pytest" if use_pytest else "builtin",
        "quick": bool(quick),
        "machine": machine(),
        "elapsed": time.perf_counter() - t0,
        "pytest_json": str(pytest_json) if pytest_json else None,
        "cases": cases,
        "ratios": ratios(cases),
    }
    if out_dir is not None:
        path = out_dir / "bench.json"
        path.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
        report["json"] = str(path)
    return report


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    import trinav

    cpu = platform.processor() or platform.machine()
    try:
        for line in FsPath("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "trinav": trinav.__version__,
        "platform": platform.platform(),
    }


# --- the pytest runner ------------------------------------------------------------------------


def run_pytest(benches: FsPath, json_path: FsPath) -> list[Case]:
    """Run the pytest-benchmark files of `benches` in a subprocess, writing `json_path`."""
    cmd = [
        sys.executable,
        "-m",
        "pytest",
        *[str(benches / f) for f in BENCH_FILES],
        f"--benchmark-json={json_path}",
        "-q",
        "-p",
        "no:cacheprovider",
        "--benchmark-disable-gc",
    ]
    proc = subprocess.run(cmd, cwd=benches.parent, capture_output=True, text=True)
    if proc.returncode != 0 or not json_path.is_file():
        tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-30:])
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{tail}")
    return cases_from_pytest(json.loads(json_path.read_text()))


def _implementation(name: str) -> str:
    if "python_twin" in name:
        return "python"
    if "numpy" in name:
        return "numpy"
    if "rust" in name:
        return "rust"
    if "pyastar2d" in name:
        return "peer"
    return "stack"


def cases_from_pytest(data: dict[str, Any]) -> list[Case]:
    """The cases of a pytest-benchmark JSON."""
    out = []
    for b in data["benchmarks"]:
        name = b["name"].replace("test_", "", 1)
        out.append(
            {
                "group": b.get("group") or "ungrouped",
                "name": name,
                "implementation": _implementation(b["name"]),
                "params": b.get("params") or {},
                "median": b["stats"]["median"],
                "min": b["stats"]["min"],
                "rounds": b["stats"]["rounds"],
                "extra": b.get("extra_info", {}),
            }
        )
    return out


# --- ratios and the table ---------------------------------------------------------------------


def _match(case: Case, rusts: list[Case]) -> Case | None:
    """The Rust case doing the same work as the Python/NumPy `case`: same group, params
    including the case's; the twins of A* run the octile heuristic."""
    p = case.get("params", {})
    cands = [r for r in rusts if all(r.get("params", {}).get(k) == v for k, v in p.items())]
    if not cands:
        return None
    octile = [r for r in cands if r.get("params", {}).get("heuristic") == "octile"]
    return (octile or cands)[0]


def ratios(cases: list[Case]) -> list[dict[str, Any]]:
    """Per Python, NumPy or peer case: its median over the matching Rust case's."""
    out = []
    for c in cases:
        if c["implementation"] not in ("python", "numpy", "peer"):
            continue
        rusts = [r for r in cases if r["group"] == c["group"] and r["implementation"] == "rust"]
        r = _match(c, rusts)
        if r is not None:
            out.append(
                {
                    "group": c["group"],
                    "case": c["name"],
                    "rust": r["name"],
                    "ratio": c["median"] / r["median"],
                }
            )
    return out


def fmt_time(seconds: float) -> str:
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds / 1e-9:.3g} ns"


def table(report: dict[str, Any]) -> str:
    """Markdown: per group, each case's median and min, and the Python cases' ratios."""
    m = report["machine"]
    lines = [
        f"runner: {report['runner']}{' (quick sizes)' if report['quick'] else ''}; "
        f"{m['cpu']}, {m['cores']} cores, Python {m['python']}, NumPy {m['numpy']}; "
        f"{report['elapsed']:.0f} s",
        "",
        "| group | case | median | min | rounds | vs Rust |",
        "|---|---|---:|---:|---:|---:|",
    ]
    ratio = {(r["group"], r["case"]): r for r in report["ratios"]}
    for group in dict.fromkeys(c["group"] for c in report["cases"]):
        for c in sorted(
            (c for c in report["cases"] if c["group"] == group), key=lambda c: c["median"]
        ):
            r = ratio.get((group, c["name"]))
            versus = f"{r['ratio']:.3g}x {r['rust']}" if r else ""
            if c["implementation"] == "rust" and any(
                x["rust"] == c["name"] and x["group"] == group for x in report["ratios"]
            ):
                versus = "1"
            lines.append(
                f"| {group} | {c['name']} | {fmt_time(c['median'])} | {fmt_time(c['min'])} "
                f"| {c['rounds']} | {versus} |"
            )
    return "\n".join(lines) + "\n"


# --- the built-in runner ----------------------------------------------------------------------


def _time(
    fn: Callable[[], Any],
    *,
    min_time: float,
    min_rounds: int = 5,
    max_rounds: int = 1000,
    warmup: bool = True,
) -> dict[str, Any]:
    """Median and min (s) of single calls of `fn`."""
    if warmup:
        fn()
    times: list[float] = []
    start = time.perf_counter()
    while len(times) < max_rounds and (
        len(times) < min_rounds or time.perf_counter() - start < min_time
    ):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return {"median": float(np.median(times)), "min": float(min(times)), "rounds": len(times)}


def random_grid(n: int, density: float, seed: int) -> np.ndarray:
    """An n x n grid with `density` random blocks and free 3 x 3 corners (seeded); the
    benchmark suite in ``benches/`` uses this one too."""
    occ = np.random.default_rng(seed).random((n, n)) < density
    occ[:3, :3] = False
    occ[-3:, -3:] = False
    return occ


def dwa_forest(n: int, seed: int = 0, area_per_circle: float = 12.0) -> Any:
    """`n` circles (r 0.2..0.5 m) around a free centre at constant density (shared with
    ``benches/bench_dwa.py``)."""
    import trinav as tn

    rng = np.random.default_rng(seed)
    half = np.sqrt(n * area_per_circle) / 2
    circles: list[tuple[float, float, float]] = []
    while len(circles) < n:
        x, y = rng.uniform(-half, half, 2)
        if np.hypot(x, y) > 1.5:
            circles.append((x, y, rng.uniform(0.2, 0.5)))
    return tn.World(np.array(circles), bounds=(-half - 2, half + 2, -half - 2, half + 2))


def builtin_cases(
    *,
    quick: bool = False,
    groups: Sequence[str] | None = None,
    min_time: float | None = None,
) -> list[Case]:
    """Time the cases with the built-in runner (see the module docs and :func:`run`)."""
    import trinav as tn
    from trinav.sim.navigator import NavConfig, Navigator

    budget = min_time if min_time is not None else (0.2 if quick else 1.0)
    out: list[Case] = []

    def want(family: str) -> bool:
        return groups is None or family in groups

    def add(group: str, name: str, impl: str, stats: dict[str, Any], **kw: Any) -> None:
        params = kw.pop("params", {})
        out.append(
            {"group": group, "name": name, "implementation": impl, "params": params}
            | stats
            | {"extra": kw}
        )

    def fast(fn: Callable[[], Any]) -> dict[str, Any]:
        return _time(fn, min_time=budget)

    def slow(fn: Callable[[], Any], rounds: int) -> dict[str, Any]:
        return _time(fn, min_time=0.0, min_rounds=rounds, warmup=False)

    if want("astar"):
        # Corner to corner on a random grid (the seed is advanced until a path exists).
        n = 256 if quick else 1024
        group = f"astar-{n}x{n}-20pct"
        grid, start, goal, seed = _astar_case(n)
        plan = partial(tn.astar, grid, start, goal)
        path = plan()
        add(group, "rust[default]", "rust", fast(plan), params={"heuristic": "auto"},
            cost=path.cost, expanded=path.expanded, chose=f"{path.heuristic}-{path.method}",
            grid_seed=seed)  # fmt: skip
        for method in ("astar", "jps"):
            for h in ("euclidean", "octile", "bfs"):
                plan = partial(tn.astar, grid, start, goal, heuristic=h, method=method)
                path = plan()
                params = {"heuristic": h, "method": method}
                add(group, f"rust[{h}-{method}]", "rust", fast(plan), params=params,
                    cost=path.cost, expanded=path.expanded, grid_seed=seed)  # fmt: skip
        for method in ("astar", "jps"):
            plan = partial(
                tn.astar, grid, start, goal, heuristic="octile", method=method, backend="python"
            )
            stats = slow(plan, 1 if quick else 3)
            add(group, f"python_twin[{method}]", "python", stats, params={"method": method})

    if want("rollout"):
        # Batch rollout: m sequences x 40 steps from one state, dt = 0.05 s.
        m = 200 if quick else 1000
        group = f"rollout-{m}x40"
        model, state, commands = _rollout_case(m)
        add(group, "rust", "rust", fast(partial(model.rollout_batch, state, commands, 0.05)))
        twin_rollout = partial(model.rollout_batch, state, commands, 0.05, backend="python")
        add(group, "python_twin", "python", slow(twin_rollout, 3 if quick else 5))
        vec = partial(numpy_rollout, model, state, commands, 0.05)
        add(group, "numpy_vectorised", "numpy", fast(vec))

    if want("dwa"):
        # One DWA step: 800 candidates (20 x 40) x 40 steps in forests at constant density.
        config = tn.DWAConfig(n_v=20, n_omega=40, predict_time=4.0, dt=0.1)
        for count in (25,) if quick else (25, 100, 400):
            group = f"dwa-800x40-{count}circles"
            world = dwa_forest(count)
            state = np.array([0.0, 0.0, 0.3, 0.4, 0.0])
            goal = (8.0 * np.cos(0.3), 8.0 * np.sin(0.3))
            rust = tn.DWAPlanner(config)
            twin = tn.DWAPlanner(config, backend="python")
            add(group, "rust", "rust", fast(partial(rust.plan, state, goal, world)))
            add(group, "python_twin", "python", slow(partial(twin.plan, state, goal, world), 1))

    if want("planning-cycle") or want("planning-cycle-twin"):
        # The reference scenario, from states logged along a real run of the full stack.
        sc = tn.scenarios.seed()
        nav = NavConfig()
        logged = Navigator(nav).run(sc).states[:: round(nav.control_rate / nav.planning_rate)]
        states = logged[5:-5]
        if want("planning-cycle"):
            group = "planning-cycle"
            dwa = tn.DWAPlanner(nav.dwa_config())
            mpc = tn.MPCController(nav.mpc_config())
            add(group, "dwa_plus_mpc_cycle", "stack", fast(_cycle(dwa, mpc, states, sc)))
            add(group, "dwa_only_cycle", "stack", fast(_cycle(dwa, None, states, sc)))
            outs = [(s, dwa.plan(s, sc.goal, sc.world)) for s in states]
            add(group, "mpc_solve", "stack", fast(_solves(nav, outs, sc)))
        if want("planning-cycle-twin"):
            # DWA (Rust, or its Python twin) then the MPC, over the same 20 logged states:
            # each state once for the twin, five times for Rust.
            group = "planning-cycle-twin"
            some = states[:: max(1, len(states) // 20)]
            for backend, name, passes in (("rust", "rust", 5), ("python", "python_twin", 1)):
                dwa = tn.DWAPlanner(nav.dwa_config(), backend=backend)
                mpc = tn.MPCController(nav.mpc_config())
                rounds = passes * len(some)
                stats = _time(
                    _cycle(dwa, mpc, some, sc),
                    min_time=0.0,
                    min_rounds=rounds,
                    max_rounds=rounds,
                    warmup=False,
                )
                add(group, f"{name}_dwa_plus_mpc_cycle", backend, stats, states=len(some))

    if want("episode"):
        # Whole reference episodes (about 23 s simulated).
        sc = tn.scenarios.seed()
        for arch in ("full",) if quick else ("full", "astar_dwa", "astar"):
            navigator = Navigator(NavConfig(architecture=arch))
            result = navigator.run(sc)
            add("episode", f"reference_episode[{arch}]", "stack",
                slow(partial(navigator.run, sc), 2 if quick else 5),
                params={"architecture": arch}, simulated_s=result.metrics["sim_time"],
                success=result.success)  # fmt: skip
    return out


def _astar_case(n: int) -> tuple[Any, tuple[float, float], tuple[float, float], int]:
    import trinav as tn

    start, goal = (0.5, 0.5), (n - 0.5, n - 0.5)
    for seed in range(1, 100):
        grid = tn.OccupancyGrid(random_grid(n, 0.2, seed))
        try:
            tn.astar(grid, start, goal, heuristic="octile")
        except tn.NoPathError:
            continue
        return grid, start, goal, seed
    raise RuntimeError(f"no {n} x {n} grid with a corner-to-corner path")


def _solves(nav: Any, outs: list[tuple[Any, Any]], sc: Any) -> Callable[[], Any]:
    import trinav as tn

    mpc = tn.MPCController(nav.mpc_config())
    it = itertools.cycle(outs)

    def solve() -> Any:
        s, o = next(it)
        return mpc.solve(s, o.trajectory, o.v, o.omega, sc.world)

    return solve


def _cycle(dwa: Any, mpc: Any, states: Any, sc: Any) -> Callable[[], Any]:
    """One planning cycle per call, cycling over the logged `states` (no MPC if None)."""
    it = itertools.cycle(states)

    def one_cycle() -> Any:
        s = next(it)
        o = dwa.plan(s, sc.goal, sc.world)
        return o if mpc is None else mpc.solve(s, o.trajectory, o.v, o.omega, sc.world)

    return one_cycle


def _rollout_case(m: int) -> tuple[Any, np.ndarray, np.ndarray]:
    """As ``benches/bench_rollout.py`` (seed 0), with `m` sequences of 40 steps."""
    import trinav as tn

    rng = np.random.default_rng(0)
    commands = np.column_stack(
        (rng.uniform(-0.2, 1.0, m * 40), rng.uniform(-1.5, 1.5, m * 40))
    ).reshape(m, 40, 2)
    return tn.UnicycleModel(), np.array([0.0, 0.0, 0.3, 0.2, 0.0]), commands


def numpy_rollout(model: Any, state: np.ndarray, commands: np.ndarray, dt: float) -> np.ndarray:
    """The model vectorised over sequences with NumPy, looped over time: the peer a Python
    user would write (shared with ``benches/bench_rollout.py``)."""
    m, n, _ = commands.shape
    out = np.empty((m, n + 1, 5))
    out[:, 0] = state
    x, y, th, v, w = (np.full(m, s) for s in state)
    for k in range(n):
        v = v + (commands[:, k, 0] - v) / model.tau_v * dt
        w = w + (commands[:, k, 1] - w) / model.tau_omega * dt
        x = x + v * np.cos(th) * dt
        y = y + v * np.sin(th) * dt
        th = np.arctan2(np.sin(th + w * dt), np.cos(th + w * dt))
        out[:, k + 1] = np.column_stack((x, y, th, v, w))
    return out
