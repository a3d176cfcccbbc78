"""Architecture comparison: every architecture on every scenario, in parallel, summarised.

:func:`compare` runs :class:`~trinav.sim.navigator.Navigator` for each ``(scenario,
architecture)`` pair and returns a :class:`Comparison`: one record per run, sorted by
(scenario, architecture) in the order given, and the tables and figures built from them.

Parallelism: each run is one task of a :class:`concurrent.futures.Executor`. The task,
:func:`run_one`, is a module-level function of plain arguments (the scenario as
:meth:`Scenario.to_dict`, the architecture name, a :class:`NavConfig`), so it pickles under
``fork``, ``spawn`` and ``forkserver`` and can be shipped by any executor: pass
``executor=`` (e.g. ``dask.distributed.Client(...).get_executor()``) to spread a sweep over a
cluster; otherwise a :class:`~concurrent.futures.ProcessPoolExecutor` of `workers` processes
is used, and ``workers=1`` runs everything in this process. A task returns only the metrics,
the timings and a downsampled trajectory (for the overlay figure), a few kB.

Failures never stop the sweep. A run that fails has ``success`` False, its navigator reason
(``"timeout"``, ``"no progress for 16 s"``, ``"collision"``, ``"no global path: ..."``) and
an ``outcome`` class (:data:`OUTCOMES`); an exception inside a run, of any kind but
KeyboardInterrupt (``SystemExit``, a Rust ``PanicException``, which are BaseExceptions),
becomes a record with reason ``"error: <type>: <message>"`` and outcome ``"error"``.

A worker process that dies (``os._exit``, a signal, the kernel's OOM killer) breaks the
process pool and loses the runs it held. Those runs are retried once, each alone on a fresh
pool, so that a run lost because another one killed the pool finishes, and only a run that
kills its worker again gets an error record (``"error: BrokenProcessPool: ... (also on the
retry, alone on a fresh pool)"``). The default pool keeps no more runs in flight than it
has workers, so a dead worker costs at most that many retries. Runs lost by a given
``executor=`` (which cannot tell the runs that were running from those merely queued) are
rerun on the default pool under the same rule.

Ctrl-C (KeyboardInterrupt in the calling process) stops the sweep at once: queued runs are
cancelled, the default pool's workers (which ignore SIGINT, so that a terminal's Ctrl-C
reaches only this process) are terminated, and :func:`compare` raises
:class:`SweepInterrupted`, a KeyboardInterrupt that carries the :class:`Comparison` of the
runs finished so far (``complete`` False; its table says it is partial).

Progress is a tqdm bar on stderr (``progress=False``: none).

Determinism: the navigator is deterministic and the scenario dicts round-trip floats
exactly, so every record's ``metrics`` (and reason, outcome, trajectory) is identical
whatever the number of workers or the executor. Each run uses one BLAS thread
(threadpoolctl): the MPC's SLSQP sums in another order with more, which changes the last
bits of a run, and engines differ in the thread count they give their workers. Only
``timing`` (measured compute and wall times) varies from run to run.

Table conventions (:meth:`Comparison.table`): each cell is the **median [p10, p90] over
scenarios**. Time to goal, path length ratio, RMS jerks and command total variation are
taken over the architecture's *successful* runs (a failed run has no time to goal, and a
trapped robot's path or commands say little about smoothness); success, collisions, the
smallest clearance and the compute time over *all* its runs, and so, in sweeps with movers
(the columns are left out without), the closest approach to a mover and the time spent
yielding to one (``min_mover_clearance``, ``time_yielding``). A second table restricts the
same columns to the scenarios that *every* compared architecture reached, so that
architectures are compared on the same scenarios.

Metrics (see :mod:`trinav.sim.metrics`): path length ratio is the driven length over the
simplified A* path's length from the start; RMS jerk is that of the measured linear
velocity (m/s^3), angular jerk that of the measured angular velocity (rad/s^3); command
total variation (``cmd_tv_omega``, rad/s) is the summed absolute change of the angular
command *actually sent* to the velocity loops, planning cycle to planning cycle: the MPC's
stream for ``dwa_mpc`` and ``full`` (recovery commands included, they bypass the MPC), the
DWA's for ``dwa`` and ``astar_dwa``, pure pursuit's for ``astar``. ``rms_jerk_cruise``
and ``rms_angular_jerk_cruise`` (JSON only) are the RMS jerks without the first and last
:data:`CRUISE_EDGE` (3) seconds of the run, i.e. without start-up and arrival. Compute per planning
cycle (``timing.per_cycle``, s) is the time spent in the architecture's planning layers
(the lidar scan and costmap update with a sensor; A* including replans, for the
architectures that use a global path; DWA; MPC) divided by
the number of planning cycles. The navigator plans A* once for every architecture (its
length is the yardstick of the path length ratio); that plan is not counted for ``dwa``
and ``dwa_mpc``, which do not use it. Pure pursuit (``astar``) is not timed by the
navigator; it costs a few microseconds per cycle.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib
import json
import math
import numbers
import os
import re
import signal
import sys
import threading
import time
from collections import Counter, deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, is_dataclass, replace
from enum import Enum
from os import PathLike
from pathlib import Path as FsPath
from typing import Any, Callable, TextIO, Union, cast

import numpy as np
import threadpoolctl

from .._validate import short
from ..errors import InvalidInputError
from ..sim import metrics as _metrics
from ..sim import runfile
from ..sim.architecture import Outcome
from ..sim.navigator import NavConfig, Navigator
from ..sim.plant import PlantConfig
from ..sim.result import NavResult
from ..sim.scenario import Scenario
from ._folders import writable_folder
from ._json import json_safe

__all__ = [
    "compare",
    "run_one",
    "Comparison",
    "SweepInterrupted",
    "DEFAULT_ARCHITECTURES",
    "OUTCOMES",
    "TABLE_METRICS",
]

DEFAULT_ARCHITECTURES = ("astar", "dwa", "dwa_mpc", "full")

#: Outcome classes of a run (:class:`~trinav.sim.architecture.Outcome` values), in table order.
OUTCOMES: tuple[str, ...] = tuple(o.value for o in Outcome)

#: Metrics copied from :attr:`NavResult.metrics` into a record (all deterministic).
RECORD_METRICS = (
    "time_to_goal",
    "sim_time",
    "path_length",
    "astar_length",
    "path_length_ratio",
    "min_clearance",
    "min_mover_clearance",
    "time_yielding",
    "mean_speed",
    "max_speed",
    "rms_jerk",
    "rms_angular_jerk",
    "dwa_tv_v",
    "dwa_tv_omega",
    "mpc_tv_v",
    "mpc_tv_omega",
    "final_position_error",
    "replans",
    "recoveries",
    "mpc_fallbacks",
    "planning_cycles",
    "estimate_rms_position_error",
    "estimate_final_position_error",
    "estimate_nees",
)

#: Noisy conditions for a sweep (:func:`noisy_config`): the plant's slip and ground-speed
#: noise and the gyro's noise and bias; the stack then drives on an estimate.
NOISE_LEVELS: dict[str, dict[str, float]] = {
    "slip": {"slip_fraction": 0.2, "velocity_noise_std": 0.0},
    "slip_noise": {"slip_fraction": 0.2, "velocity_noise_std": 0.02},
}

#: Columns of the tables: (key, header, scale, format, over successful runs only).
#: Keys are record metrics, except ``per_cycle`` (from the timing) and ``cmd_tv_omega``.
TABLE_METRICS: tuple[tuple[str, str, float, str, bool], ...] = (
    ("time_to_goal", "time to goal (s)", 1.0, "{:.1f}", True),
    ("path_length_ratio", "path length ratio", 1.0, "{:.3f}", True),
    ("min_clearance", "min clearance (m)", 1.0, "{:.3f}", False),
    ("rms_jerk", "RMS jerk (m/s³)", 1.0, "{:.2f}", True),
    ("rms_angular_jerk", "RMS angular jerk (rad/s³)", 1.0, "{:.1f}", True),
    ("cmd_tv_omega", "angular command TV (rad/s)", 1.0, "{:.2f}", True),
    ("per_cycle", "compute / cycle (ms)", 1e3, "{:.3f}", False),
    ("min_mover_clearance", "closest mover (m)", 1.0, "{:.3f}", False),
    ("time_yielding", "yielding (s)", 1.0, "{:.1f}", False),
)
#: Columns about movers, left out of the tables and figures of sweeps without any.
MOVER_METRICS = ("min_mover_clearance", "time_yielding")

TRAJECTORY_POINTS = 150
#: Seconds left out at each end of a run by the ``*_cruise`` jerk metrics.
CRUISE_EDGE = 3.0
#: Architecture colours: none of the outcome colours (green, red, olive, orange, grey, black)
#: below, so a colour means one thing in the comparison figures.
_COLORS = {
    "astar": "tab:blue",
    "dwa": "tab:purple",
    "dwa_mpc": "tab:brown",
    "full": "tab:pink",
    "astar_dwa": "tab:cyan",
}
_OUTCOME_COLORS = {
    "goal": "tab:green",
    "collision": "tab:red",
    "timeout": "tab:olive",
    "no progress": "tab:orange",
    "no path": "tab:gray",
    "error": "k",
}

PathArg = Union[str, "PathLike[str]"]
Record = dict[str, Any]


#: Kinds of scenario the tables count apart, by the prefix of the generators' names.
SCENARIO_KINDS = ("forest", "gap", "utrap", "boxes", "rooms", "unmapped", "movers", "other")


def scenario_kind(name: str) -> str:
    """The kind (one of :data:`SCENARIO_KINDS`) of a generator's scenario name."""
    for kind in SCENARIO_KINDS[:-1]:
        if name.startswith(kind + "_"):
            return kind
    return "other"


# --- one run (the worker task) ----------------------------------------------------------------


def run_one(
    scenario: Mapping[str, Any],
    architecture: str,
    config: NavConfig | None = None,
    trajectory_points: int = TRAJECTORY_POINTS,
    keep: bool = False,
) -> Record:
    """Run one architecture on one scenario (given as :meth:`Scenario.to_dict`) and return
    its record: ``scenario``, ``kind``, ``architecture``, ``success``, ``collided``,
    ``reason``, ``outcome``, ``metrics`` (deterministic), ``timing`` (measured) and
    ``trajectory`` (at most `trajectory_points` ``[x, y]``, 1e-4 m). Never raises but
    KeyboardInterrupt: any other exception (SystemExit and a Rust PanicException included)
    becomes a record with reason ``"error: <type>: <message>"``, plain strings that pickle.
    With `keep`, the record also holds the whole run as ``run_file``: the bytes of its
    saved-run file (:mod:`trinav.sim.runfile`, about 1 MB for a 20 s run with a lidar)."""
    name = "?"
    t0 = time.perf_counter()
    try:
        if isinstance(scenario, Mapping) and isinstance(scenario.get("name"), str):
            name = scenario["name"]
        sc = Scenario.from_dict(scenario)
        base = config if config is not None else NavConfig()
        # robot_radius=None: replace() would otherwise pass the config's robot_radius
        # property on as the init-only short form, setting a default robot over the
        # scenario's own.
        cfg = replace(base, architecture=architecture, robot_radius=None)
        # One BLAS thread: SLSQP's sums then come out the same whatever the thread count
        # the engine gives its workers (Dask's set OPENBLAS_NUM_THREADS=1, a process pool's
        # inherit this process's), and parallel runs do not oversubscribe the cores.
        with threadpoolctl.threadpool_limits(limits=1, user_api="blas"):
            result = Navigator(cfg).run(sc)
        rec = _record(name, architecture, result, time.perf_counter() - t0, trajectory_points)
        if keep:
            rec["run_file"] = runfile.to_bytes(result)
        return rec
    except KeyboardInterrupt:  # Ctrl-C stops the sweep, not just this run
        raise
    except BaseException as exc:  # noqa: BLE001 - a failed run must not stop the sweep
        return error_record(name, architecture, exc)


#: Longest error message kept in a record's reason (characters).
REASON_CHARS = 300


def error_record(scenario: str, architecture: str, exc: BaseException, note: str = "") -> Record:
    """The record of a run that raised `exc` (or whose worker failed): reason
    ``"error: <type>: <first line of the message>"`` (at most :data:`REASON_CHARS` of it),
    then `note` in parentheses."""
    try:
        text = str(exc).strip()
    except Exception:  # noqa: BLE001 - a broken __str__ must not lose the record
        text = ""
    message = text.splitlines()[0][:REASON_CHARS] if text else ""
    reason = f"error: {type(exc).__name__}" + (f": {message}" if message else "")
    if note:
        reason += f" ({note})"
    return {
        "scenario": scenario,
        "kind": scenario_kind(scenario),
        "architecture": architecture,
        "success": False,
        "collided": False,
        "reason": reason,
        "outcome": "error",
        "metrics": {},
        "timing": {},
        "trajectory": [],
    }


def _record(name: str, architecture: str, result: NavResult, wall: float, points: int) -> Record:
    m = result.metrics
    metrics: dict[str, Any] = {k: _plain(m[k]) for k in RECORD_METRICS}
    layers_used = result.architecture
    sent = "mpc" if layers_used.uses_mpc else "dwa"
    metrics["cmd_tv_v"] = metrics[f"{sent}_tv_v"]
    metrics["cmd_tv_omega"] = metrics[f"{sent}_tv_omega"]
    metrics["rms_jerk_cruise"] = _cruise_jerk(result.times, result.states[:, 3])
    metrics["rms_angular_jerk_cruise"] = _cruise_jerk(result.times, result.states[:, 4])
    layers = {k: float(np.sum(v)) for k, v in result.layer_times.items()}
    counted = ("sense", "dwa", "mpc", "mppi") + (("astar",) if layers_used.global_path else ())
    cycles = len(result.plan_times)
    planning = sum(layers.get(k, 0.0) for k in counted)
    timing = {
        "wall": wall,
        "per_cycle": planning / cycles if cycles else math.nan,
        "layers_total": layers,
        "layers": m.get("time_per_layer", {}),
    }
    xy = result.states[:, :2]
    if len(xy) > points:
        idx = np.unique(np.linspace(0, len(xy) - 1, max(2, points)).round().astype(int))
        xy = xy[idx]
    return {
        "scenario": name,
        "kind": scenario_kind(name),
        "architecture": architecture,
        "success": bool(result.success),
        "collided": bool(result.collided),
        "reason": result.reason,
        "outcome": result.outcome.value,
        "metrics": metrics,
        "timing": timing,
        "trajectory": np.round(xy, 4).tolist(),
    }


def _cruise_jerk(times: Any, values: Any, edge: float = CRUISE_EDGE) -> float:
    """RMS jerk (as :func:`trinav.sim.metrics.rms_jerk`) leaving out the first and last `edge`
    seconds of the run (start-up and arrival); NaN for runs shorter than 2 edges + 1 s."""
    if len(times) < 3 or times[-1] - times[0] < 2 * edge + 1.0:
        return math.nan
    keep = (times >= times[0] + edge) & (times <= times[-1] - edge)
    return float(_metrics.rms_jerk(times[keep], values[keep]))


def noisy_config(level: str, estimator: str = "ekf", base: NavConfig | None = None) -> NavConfig:
    """`base` (default :class:`NavConfig`) under the noise of :data:`NOISE_LEVELS`
    ``[level]`` (20 % slip; with ``"slip_noise"`` also 0.02 m/s of ground-speed noise per
    wheel; the gyro at 0.02 rad/s of noise and 0.01 rad/s of bias spread), driving on
    `estimator` (``"ekf"``, ``"odometry"``, or ``"none"`` for the truth): the noisy suites
    are any suite run under this config, ``compare(suite(...), config=noisy_config(...))``."""
    if level not in NOISE_LEVELS:
        raise InvalidInputError(f"level must be one of {tuple(NOISE_LEVELS)}, got {short(level)}")
    cfg = base if base is not None else NavConfig()
    if not isinstance(cfg.plant, PlantConfig):
        raise InvalidInputError("the noisy suites need TriNav's plant (its slip and noise)")
    return replace(
        cfg,
        plant=replace(cfg.plant, **NOISE_LEVELS[level]),
        sensors=replace(cfg.sensors, gyro_noise_std=0.02, gyro_bias_std=0.01),
        estimator=None if estimator == "none" else estimator,
    )


def _plain(value: Any) -> Any:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    return value


# --- the sweep --------------------------------------------------------------------------------


def compare(
    scenarios: Iterable[Scenario | Mapping[str, Any]],
    architectures: Sequence[str] = DEFAULT_ARCHITECTURES,
    *,
    config: NavConfig | Mapping[str, Any] | None = None,
    workers: int | None = None,
    executor: cf.Executor | None = None,
    progress: bool | TextIO = True,
    trajectory_points: int = TRAJECTORY_POINTS,
    save_dir: PathArg | None = None,
) -> Comparison:
    """Run every architecture on every scenario; see the module docs.

    `scenarios`: :class:`Scenario` objects or their dicts. `config`: the base
    :class:`NavConfig` (its architecture is replaced per run) or a mapping of NavConfig
    field overrides, e.g. ``{"timeout": 30.0}``. `workers`: processes of the default
    ProcessPoolExecutor (None: the CPU count; 1: run in this process). `executor`: any
    :class:`concurrent.futures.Executor` to use instead (not shut down here). `progress`:
    True draws a tqdm progress bar on stderr, or give a text stream; False is silent.
    `save_dir`: a folder to keep every run in, one saved-run file each (see
    :func:`run_file_name`; written as the runs finish, by this process, whatever the
    executor), and the records (``runs.json``, ``table.md``) at the end or on Ctrl-C;
    :meth:`Comparison.from_runs` re-analyses them without running anything.

    Raises :class:`SweepInterrupted` (a KeyboardInterrupt holding the partial comparison)
    on Ctrl-C.
    """
    scs = [s if isinstance(s, Scenario) else Scenario.from_dict(s) for s in scenarios]
    if not scs:
        raise InvalidInputError("scenarios must not be empty")
    if isinstance(architectures, str):
        architectures = (architectures,)
    archs = tuple(architectures)
    if not archs or not all(isinstance(a, str) for a in archs):
        raise InvalidInputError(
            f"architectures must be a non-empty list of names, got {short(archs)}"
        )
    if len(set(archs)) != len(archs):
        raise InvalidInputError(f"architectures must not repeat, got {short(archs)}")
    base = _base_config(config)
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, numbers.Integral) or workers < 1
    ):
        raise InvalidInputError(f"workers must be an integer >= 1, got {short(workers)}")
    keep_dir = None if save_dir is None else writable_folder(save_dir, "save_dir")
    dicts = [s.to_dict() for s in scs]
    names = [d["name"] for d in dicts]
    tasks = [(i, j) for i in range(len(dicts)) for j in range(len(archs))]
    stream: TextIO | None = sys.stderr if progress is True else (progress or None)
    bar = _Progress(len(tasks), stream)
    results: dict[tuple[int, int], Record] = {}
    n_workers = workers if workers is not None else _cpu_count()
    pool_size = min(n_workers, len(tasks))
    t0 = time.perf_counter()

    def done(key: tuple[int, int], rec: Record) -> None:
        i, j = key
        rec["scenario"], rec["architecture"] = names[i], archs[j]  # trust the task list
        data = rec.pop("run_file", None)
        if keep_dir is not None and isinstance(data, bytes):
            _write_run(keep_dir / run_file_name(i, names[i], archs[j]), data)
        results[key] = rec
        bar.update(rec)

    keep = keep_dir is not None
    sweep = _Sweep(dicts, names, archs, base, trajectory_points, done, keep)
    interrupted = False
    mode = "in-process" if executor is None and n_workers == 1 else f"{pool_size} processes"
    try:
        if executor is None and n_workers == 1:
            for key in tasks:
                done(key, run_one(dicts[key[0]], archs[key[1]], base, trajectory_points, keep))
        elif executor is None:
            _pool_sweep(sweep, pool_size, tasks)
        else:
            mode = type(executor).__name__
            lost = _drain(executor, tasks, sweep)
            if lost:  # rerun on the default pool, under its rules
                _pool_sweep(sweep, min(pool_size, len(lost)), lost)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    result = Comparison(
        records=[results[key] for key in tasks if key in results],
        architectures=archs,
        scenarios=dicts,
        config=_config_summary(base),
        elapsed=time.perf_counter() - t0,
        mode=mode,
        planned=len(tasks),
    )
    if keep_dir is not None:
        previous = _ignore_sigint()  # let the records be written
        try:
            result.save(keep_dir, figures=False)
        finally:
            _restore_sigint(previous)
    if interrupted:
        raise SweepInterrupted(result)
    return result


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`compare`. A KeyboardInterrupt (so that it stops the program
    like any Ctrl-C) carrying, as `comparison`, the runs finished before it
    (``comparison.complete`` is False)."""

    def __init__(self, comparison: Comparison):
        super().__init__(
            f"sweep interrupted after {len(comparison.records)} of {comparison.planned} runs"
        )
        self.comparison = comparison


def _cpu_count() -> int:
    """CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on every platform
        return os.cpu_count() or 1


Key = tuple[int, int]  # (scenario index, architecture index)


@dataclass
class _Sweep:
    """What every run of a sweep shares, and where its records go."""

    dicts: list[dict[str, Any]]
    names: list[str]
    archs: tuple[str, ...]
    base: NavConfig
    points: int
    done: Callable[[Key, Record], None]
    keep: bool = False

    def submit(self, executor: cf.Executor, key: Key) -> cf.Future[Record]:
        i, j = key
        d, arch = self.dicts[i], self.archs[j]
        return executor.submit(run_one, d, arch, self.base, self.points, self.keep)

    def error(self, key: Key, exc: BaseException, note: str = "") -> None:
        self.done(key, error_record(self.names[key[0]], self.archs[key[1]], exc, note))

    def finish(self, key: Key, fut: cf.Future[Record]) -> None:
        """Record a finished future that did not lose its worker."""
        exc = fut.exception()  # returned, not raised: a run's own KeyboardInterrupt too
        if exc is not None:  # e.g. an unpicklable argument or result
            self.error(key, exc)
            return
        rec = fut.result()
        if isinstance(rec, dict):
            self.done(key, rec)
        else:
            self.error(key, TypeError(f"the task returned {type(rec).__name__}, not a record"))


def _drain(executor: cf.Executor, tasks: list[Key], sweep: _Sweep) -> list[Key]:
    """Run `tasks` on a given executor, all submitted at once; returns the runs lost to a
    broken executor (a dead worker), for a retry. On KeyboardInterrupt the runs not yet
    started are cancelled (the executor is the caller's: it is not shut down)."""
    futures: dict[cf.Future[Record], Key] = {}
    lost: list[Key] = []
    try:
        for key in tasks:
            try:
                futures[sweep.submit(executor, key)] = key
            except cf.BrokenExecutor:
                lost.append(key)
            except Exception as exc:  # noqa: BLE001 - an executor that refuses the task
                sweep.error(key, exc)
        for fut in cf.as_completed(futures):
            if isinstance(fut.exception(), cf.BrokenExecutor):
                lost.append(futures[fut])
            else:
                sweep.finish(futures[fut], fut)
    except KeyboardInterrupt:
        for fut in futures:
            fut.cancel()
        raise
    return sorted(lost)


def _pool_sweep(sweep: _Sweep, workers: int, tasks: list[Key]) -> None:
    """Run `tasks` on a process pool of `workers`, at most `workers` in flight. The runs
    lost to a dead worker are retried one at a time, alone on a fresh pool, so that a
    second loss is their own doing: those get an error record. A broken pool is replaced by
    a fresh one. On KeyboardInterrupt the pool is shut down without waiting and its workers
    terminated."""
    todo: deque[Key] = deque(tasks)
    retry: deque[Key] = deque()
    pool: cf.ProcessPoolExecutor | None = None
    flight: dict[cf.Future[Record], tuple[Key, bool]] = {}  # future -> (run, is its retry)
    try:
        while todo or retry or flight:
            if pool is None:
                pool = cf.ProcessPoolExecutor(max_workers=workers, initializer=_worker_init)
            broken = False
            try:
                if retry:
                    if not flight:
                        flight[sweep.submit(pool, retry[0])] = (retry[0], True)
                        retry.popleft()
                else:
                    while todo and len(flight) < workers:
                        flight[sweep.submit(pool, todo[0])] = (todo[0], False)
                        todo.popleft()
            except cf.BrokenExecutor:  # broke before this run was queued: it is not lost
                broken = True
            finished: set[cf.Future[Record]] = set()
            if flight and not broken:
                finished = cf.wait(flight, return_when=cf.FIRST_COMPLETED).done
                broken = any(isinstance(f.exception(), cf.BrokenExecutor) for f in finished)
            if broken:  # every run in flight is lost with it: collect them all
                finished = cf.wait(flight).done
            for fut in finished:
                key, retried = flight.pop(fut)
                exc = fut.exception()
                if not isinstance(exc, cf.BrokenExecutor):
                    sweep.finish(key, fut)
                elif retried:
                    sweep.error(key, exc, "also on the retry, alone on a fresh pool")
                else:
                    retry.append(key)
            if broken:
                pool.shutdown(wait=True)
                pool = None
    except KeyboardInterrupt:
        if pool is not None:
            _stop(pool)
            pool = None
        raise
    finally:
        if pool is not None:
            pool.shutdown(wait=True)


def run_file_name(index: int, scenario: str, architecture: str) -> str:
    """The file name of a kept run: ``<scenario index>-<architecture>-<scenario name>.npz``
    (index 4 digits, the name with characters other than letters, digits, ``._-`` as ``_``,
    at most 80 of them)."""
    slug = re.sub(r"[^A-Za-z0-9._-]+", "_", scenario)[:80]
    return f"{index:04d}-{architecture}-{slug}.npz"


def _write_run(path: FsPath, data: bytes) -> None:
    """Write a run file whole (beside its name, then moved into place)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _ignore_sigint() -> Any:
    """Ignore SIGINT while files are written (only in the main thread, where it can be)."""
    if threading.current_thread() is threading.main_thread():
        return signal.signal(signal.SIGINT, signal.SIG_IGN)
    return None


def _restore_sigint(previous: Any) -> None:
    if previous is not None:
        signal.signal(signal.SIGINT, previous)


def _worker_init() -> None:
    """Workers ignore SIGINT: a terminal's Ctrl-C, which reaches the whole process group,
    is the parent's to handle (it terminates them)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop(pool: cf.ProcessPoolExecutor) -> None:
    """Shut `pool` down now: cancel the queued runs and terminate the running ones (their
    records are not wanted, and a run can take a while)."""
    pool.shutdown(wait=False, cancel_futures=True)
    # The executor offers no way to stop running tasks; its processes are a private
    # attribute, read defensively.
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()


def _base_config(config: NavConfig | Mapping[str, Any] | None) -> NavConfig:
    if config is None:
        return NavConfig()
    if isinstance(config, NavConfig):
        return config
    if not isinstance(config, Mapping):
        raise InvalidInputError(
            f"config must be a NavConfig or a mapping of its fields, got {type(config).__name__}"
        )
    known = {f.name for f in fields(NavConfig)} - {"architecture"}
    unknown = sorted(set(config) - known)
    if unknown:
        raise InvalidInputError(
            f"config: unknown NavConfig field(s) {unknown} (architecture is set per run)"
        )
    return NavConfig(**dict(config))


def _config_summary(cfg: NavConfig) -> dict[str, Any]:
    """The NavConfig fields that differ from the defaults (architecture aside)."""
    default = NavConfig(architecture=cfg.architecture)
    out: dict[str, Any] = {}
    for f in fields(NavConfig):
        if f.name == "architecture":
            continue
        value, base = getattr(cfg, f.name), getattr(default, f.name)
        if value != base:
            out[f.name] = _summary_value(value, base)
    return out


def _summary_value(value: Any, base: Any) -> Any:
    """`value` for the JSON summary: an enum's value, a plain scalar, the fields of a
    config record that differ from `base` (its defaults when `base` is None), else repr."""
    if value is None:
        return None
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, (int, float, str, bool)):
        return value
    if is_dataclass(value) and not isinstance(value, type):
        if type(base) is not type(value):
            try:
                base = type(value)()
            except (TypeError, ValueError):
                return repr(value)
        return {
            f.name: _summary_value(getattr(value, f.name), getattr(base, f.name))
            for f in fields(value)
            if getattr(value, f.name) != getattr(base, f.name)
        }
    return repr(value)


class _Progress:
    """A tqdm bar ``runs: 37/180 [00:12<01:02, 2.4run/s, 2 failed, full forest_...]`` on
    `stream`, or nothing when `stream` is None."""

    def __init__(self, total: int, stream: TextIO | None):
        tqdm = importlib.import_module("tqdm").tqdm  # untyped: tqdm ships no stubs

        class Bar(tqdm):  # type: ignore[misc,valid-type]
            monitor_interval = 0  # no monitor thread: the pool forks this process

        self.failed = 0
        self.bar = Bar(
            total=total, desc="runs", unit="run", file=stream, disable=stream is None, leave=True
        )

    def update(self, rec: Record) -> None:
        self.failed += not rec["success"]
        self.bar.set_postfix_str(
            f"{self.failed} failed, {rec['architecture']} {rec['scenario'][:40]}", refresh=False
        )
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


# --- the result -------------------------------------------------------------------------------


def _spread(values: Sequence[float]) -> dict[str, float]:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if len(v) == 0:
        nan = math.nan
        return {"n": 0, "median": nan, "p10": nan, "p90": nan, "mean": nan, "std": nan}
    p10, p50, p90 = np.percentile(v, [10, 50, 90])
    return {
        "n": int(len(v)),
        "median": float(p50),
        "p10": float(p10),
        "p90": float(p90),
        "mean": float(v.mean()),
        "std": float(v.std()),
    }


def _value(rec: Record, key: str) -> float:
    if key == "per_cycle":
        return float(rec.get("timing", {}).get("per_cycle", math.nan))
    value = rec.get("metrics", {}).get(key, math.nan)
    return math.nan if value is None else float(value)


@dataclass
class Comparison:
    """The records of a sweep (sorted by scenario, then architecture, in the given order)
    and what is built from them."""

    records: list[Record]
    architectures: tuple[str, ...]
    scenarios: list[dict[str, Any]]
    config: dict[str, Any] = field(default_factory=dict)
    elapsed: float = 0.0
    mode: str = ""
    planned: int | None = None
    """Runs the sweep was to make (None: as many as it has records)."""

    def __post_init__(self) -> None:
        if self.planned is None:
            self.planned = len(self.records)

    @property
    def complete(self) -> bool:
        """Whether every planned run has a record (False after Ctrl-C)."""
        return len(self.records) >= (self.planned or 0)

    def of(self, architecture: str) -> list[Record]:
        """The records of one architecture, in scenario order."""
        return [r for r in self.records if r["architecture"] == architecture]

    def outcomes(self) -> dict[str, dict[str, int]]:
        """Per architecture: the count of each outcome class (all of :data:`OUTCOMES`)."""
        out = {}
        for arch in self.architectures:
            c = Counter(r["outcome"] for r in self.of(arch))
            out[arch] = {k: int(c.get(k, 0)) for k in OUTCOMES}
        return out

    def failures(self) -> dict[str, dict[str, int]]:
        """Per architecture: the count of each failure reason, as the navigator gave it."""
        return {
            arch: dict(
                sorted(Counter(r["reason"] for r in self.of(arch) if not r["success"]).items())
            )
            for arch in self.architectures
        }

    def common_successes(self) -> list[str]:
        """Scenarios that every compared architecture reached."""
        ok: dict[str, int] = Counter(r["scenario"] for r in self.records if r["success"])
        n = len(self.architectures)
        return [d["name"] for d in self.scenarios if ok.get(d["name"], 0) == n]

    def summary(self, scenarios: Sequence[str] | None = None) -> dict[str, dict[str, Any]]:
        """Per architecture: runs, successes, collisions, outcomes and the spread
        (:func:`median`, p10, p90, mean, std, n) of each :data:`TABLE_METRICS` key, over
        the runs said in the module docs; restricted to `scenarios` when given."""
        keep = None if scenarios is None else set(scenarios)
        out: dict[str, dict[str, Any]] = {}
        for arch in self.architectures:
            recs = [r for r in self.of(arch) if keep is None or r["scenario"] in keep]
            ok = [r for r in recs if r["success"]]
            entry: dict[str, Any] = {
                "runs": len(recs),
                "successes": len(ok),
                "success_rate": len(ok) / len(recs) if recs else math.nan,
                "collisions": sum(bool(r["collided"]) for r in recs),
                "outcomes": {k: sum(r["outcome"] == k for r in recs) for k in OUTCOMES},
            }
            for key, _, _, _, success_only in TABLE_METRICS:
                entry[key] = _spread([_value(r, key) for r in (ok if success_only else recs)])
            out[arch] = entry
        return out

    def by_kind(self) -> dict[str, dict[str, tuple[int, int]]]:
        """Per architecture and scenario kind: (successes, runs)."""
        kinds = [k for k in SCENARIO_KINDS if any(r["kind"] == k for r in self.records)]
        return {
            arch: {
                k: (
                    sum(r["success"] for r in self.of(arch) if r["kind"] == k),
                    sum(r["kind"] == k for r in self.of(arch)),
                )
                for k in kinds
            }
            for arch in self.architectures
        }

    def pairs(self, metric: str, a: str, b: str) -> list[tuple[str, float, float]]:
        """``(scenario, value of a, value of b)`` of `metric` over the scenarios both
        architectures reached (`metric` a record metric or ``per_cycle``)."""
        va = {r["scenario"]: r for r in self.of(a) if r["success"]}
        vb = {r["scenario"]: r for r in self.of(b) if r["success"]}
        return [
            (name, _value(va[name], metric), _value(vb[name], metric))
            for name in (d["name"] for d in self.scenarios)
            if name in va and name in vb
        ]

    # --- text ---------------------------------------------------------------------------------

    def table(self) -> str:
        """The markdown tables (see the module docs for what each cell is)."""
        n_sc, n_ar = len(self.scenarios), len(self.architectures)
        lines = []
        if not self.complete:
            lines += [
                f"**PARTIAL: the sweep was interrupted after {len(self.records)} of "
                f"{self.planned} runs; the tables below cover the finished runs only.**",
                "",
            ]
        lines += [
            f"{n_sc} scenarios x {n_ar} architectures = {self.planned} runs. "
            "Cells: median [p10, p90] over scenarios; time to goal, path length ratio, jerks "
            "and command TV over each architecture's successful runs, clearance and compute "
            "over all its runs." + (f" NavConfig overrides: {self.config}." if self.config else ""),
            "",
        ]
        lines += self._metric_table(self.summary(), with_counts=True)
        common = self.common_successes()
        lines += [
            "",
            "Outcomes (runs per class; failure reasons as the navigator gave them):",
            "",
        ]
        lines += self._outcome_table()
        kinds = self.by_kind()
        kind_names = list(next(iter(kinds.values())).keys()) if kinds else []
        lines += ["", "Success by scenario kind:", ""]
        lines.append("| architecture | " + " | ".join(kind_names) + " |")
        lines.append("|---|" + "---:|" * len(kind_names))
        for arch, row in kinds.items():
            cells = [f"{s}/{n}" for s, n in row.values()]
            lines.append(f"| {arch} | " + " | ".join(cells) + " |")
        lines += [
            "",
            f"Same columns over the {len(common)} scenarios that all {n_ar} architectures reached:",
            "",
        ]
        if common:
            lines += self._metric_table(self.summary(common), with_counts=False)
        else:
            lines.append("(none)")
        return "\n".join(lines) + "\n"

    def _metric_table(self, summary: dict[str, dict[str, Any]], with_counts: bool) -> list[str]:
        heads = ["architecture"]
        if with_counts:
            heads += ["success", "collisions"]
        columns = self._columns()
        heads += [h for _, h, _, _, _ in columns]
        out = ["| " + " | ".join(heads) + " |", "|---|" + "---:|" * (len(heads) - 1)]
        for arch, s in summary.items():
            cells = [arch]
            if with_counts:
                rate = 100 * s["success_rate"] if s["runs"] else math.nan
                cells += [f"{s['successes']}/{s['runs']} ({rate:.0f} %)", str(s["collisions"])]
            for key, _, scale, fmt, _ in columns:
                st = s[key]
                if st["n"] == 0:
                    cells.append("n/a")
                    continue
                f = [fmt.format(st[k] * scale) for k in ("median", "p10", "p90")]
                cells.append(f"{f[0]} [{f[1]}, {f[2]}]")
            out.append("| " + " | ".join(cells) + " |")
        return out

    def _columns(self) -> tuple[tuple[str, str, float, str, bool], ...]:
        """:data:`TABLE_METRICS`, without the :data:`MOVER_METRICS` when no run had movers."""
        movers = any(math.isfinite(_value(r, MOVER_METRICS[0])) for r in self.records)
        return tuple(c for c in TABLE_METRICS if movers or c[0] not in MOVER_METRICS)

    def _outcome_table(self) -> list[str]:
        counts = self.outcomes()
        used = [k for k in OUTCOMES if k == "goal" or any(c[k] for c in counts.values())]
        out = ["| architecture | " + " | ".join(used) + " | failure reasons |"]
        out.append("|---|" + "---:|" * len(used) + "---|")
        fails = self.failures()
        for arch in self.architectures:
            reasons = "; ".join(f"{reason} x{n}" for reason, n in fails[arch].items()) or "-"
            cells = [str(counts[arch][k]) for k in used]
            out.append(f"| {arch} | " + " | ".join(cells) + f" | {_md(reasons)} |")
        return out

    def to_json(self, trajectories: bool = False) -> dict[str, Any]:
        """Everything as plain JSON types (NaN as null); trajectories only on request."""
        runs = [
            {k: v for k, v in r.items() if trajectories or k != "trajectory"} for r in self.records
        ]
        return json_safe(
            {
                "architectures": list(self.architectures),
                "scenarios": [d["name"] for d in self.scenarios],
                "config": self.config,
                "mode": self.mode,
                "elapsed": self.elapsed,
                "planned": self.planned,
                "complete": self.complete,
                "summary": self.summary(),
                "runs": runs,
            }
        )

    # --- files --------------------------------------------------------------------------------

    def save(
        self, out: PathArg, *, figures: bool = True, overlays: Sequence[str] | None = None
    ) -> dict[str, FsPath]:
        """Write ``table.md``, ``runs.json`` and (with `figures`) ``metrics.png`` and
        ``overlays.png`` into the folder `out`; returns the paths by kind."""
        d = FsPath(out)
        d.mkdir(parents=True, exist_ok=True)
        paths = {"table": d / "table.md", "json": d / "runs.json"}
        paths["table"].write_text(self.table(), encoding="utf-8")
        paths["json"].write_text(_dump(self.to_json()), encoding="utf-8")
        if figures:
            paths["metrics"] = self.plot_metrics(d / "metrics.png")
            paths["overlays"] = self.plot_overlays(d / "overlays.png", overlays)
        return paths

    @classmethod
    def load(cls, path: PathArg) -> Comparison:
        """A comparison back from its ``runs.json``, for the tables, :meth:`summary` and
        :meth:`pairs` (the JSON holds no worlds or trajectories, so no figures)."""
        data = json.loads(FsPath(path).read_text(encoding="utf-8"))
        records = []
        for r in data["runs"]:
            rec = dict(r)
            rec["metrics"] = {k: math.nan if v is None else v for k, v in r["metrics"].items()}
            rec["timing"] = {k: math.nan if v is None else v for k, v in r["timing"].items()}
            rec.setdefault("trajectory", [])
            records.append(rec)
        return cls(
            records=records,
            architectures=tuple(data["architectures"]),
            scenarios=[{"name": n} for n in data["scenarios"]],
            config=data.get("config", {}),
            elapsed=float(data.get("elapsed", 0.0)),
            mode=str(data.get("mode", "")),
            planned=data.get("planned"),
        )

    @classmethod
    def from_runs(cls, folder: PathArg, trajectory_points: int = TRAJECTORY_POINTS) -> Comparison:
        """The comparison re-analysed from the runs a sweep kept (``compare(save_dir=...)``):
        each saved run is loaded and its record rebuilt, the metrics recomputed from its
        logs (:func:`trinav.sim.metrics.compute`), so nothing is run again. The records
        equal the live sweep's but for ``timing["wall"]`` (not kept: NaN); the tables and
        figures are the same (the scenarios come with the runs). Runs that raised have no
        file: their records are taken from the folder's ``runs.json`` when it is there,
        which also gives the architectures' order and the sweep's elapsed time."""
        d = FsPath(folder)
        files = sorted(d.glob("*.npz"))
        if not files:
            raise InvalidInputError(f"{d}: no saved runs (*.npz) in this folder")
        listed: dict[str, Any] = {}
        if (d / "runs.json").is_file():
            listed = json.loads((d / "runs.json").read_text(encoding="utf-8"))
        archs: list[str] = list(listed.get("architectures", []))
        names: list[str] = list(listed.get("scenarios", []))
        scenarios: dict[str, dict[str, Any]] = {}
        records: dict[tuple[str, str], Record] = {}
        config: NavConfig | None = None
        for f in files:
            result = runfile.load(f)
            config = config or result.config
            sc = result.scenario
            if sc is None:
                raise runfile.RunFileError(f"{f}: the run carries no scenario to re-analyse")
            arch = result.architecture.name
            result.metrics = _metrics.compute(result, sc, result.robot)
            records[(sc.name, arch)] = _record(sc.name, arch, result, math.nan, trajectory_points)
            scenarios.setdefault(sc.name, sc.to_dict())
            if arch not in archs:
                archs.append(arch)
            if sc.name not in names:
                names.append(sc.name)
        for r in listed.get("runs", []):
            if r.get("outcome") == "error":
                records.setdefault((r["scenario"], r["architecture"]), {**r, "trajectory": []})
        return cls(
            records=[records[(n, a)] for n in names for a in archs if (n, a) in records],
            architectures=tuple(archs),
            scenarios=[scenarios.get(n, {"name": n}) for n in names],
            config=_config_summary(config or NavConfig()),
            elapsed=float(listed.get("elapsed", 0.0)),
            mode="saved runs",
            planned=listed.get("planned"),
        )

    def plot_metrics(self, path: PathArg) -> FsPath:
        """Bar charts: outcomes per architecture (stacked), then one panel per table metric
        (bar at the median, whiskers p10..p90, over the runs said in the module docs)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        summary = self.summary()
        archs = list(self.architectures)
        x = np.arange(len(archs))
        columns = self._columns()
        panels = 1 + len(columns)
        ncol = 4
        nrow = math.ceil(panels / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.9 * nrow), squeeze=False)
        colors = [_COLORS.get(a, "0.4") for a in archs]
        ax = axes[0][0]
        bottom = np.zeros(len(archs))
        for kind in OUTCOMES:
            h = np.array([summary[a]["outcomes"][kind] for a in archs], dtype=float)
            if h.any():
                ax.bar(x, h, bottom=bottom, color=_OUTCOME_COLORS[kind], label=kind)
                bottom += h
        ax.set_title("outcomes (runs)", fontsize=9)
        ax.legend(fontsize=6, loc="lower left")
        for k, (key, head, scale, _, success_only) in enumerate(columns, start=1):
            ax = axes[k // ncol][k % ncol]
            med = np.array([summary[a][key]["median"] for a in archs]) * scale
            lo = np.array([summary[a][key]["p10"] for a in archs]) * scale
            hi = np.array([summary[a][key]["p90"] for a in archs]) * scale
            ok = np.isfinite(med)
            err = np.vstack([np.where(ok, med - lo, 0), np.where(ok, hi - med, 0)])
            ax.bar(x, np.where(ok, med, 0), color=colors, yerr=err, capsize=3)
            ax.set_title(head + (" (successes)" if success_only else ""), fontsize=9)
        for k in range(panels, nrow * ncol):
            axes[k // ncol][k % ncol].axis("off")
        for row in axes:
            for ax in row:
                ax.set_xticks(x)
                ax.set_xticklabels(archs, fontsize=7, rotation=20)
                ax.tick_params(axis="y", labelsize=7)
        fig.suptitle(f"{len(self.scenarios)} scenarios: median, whiskers p10..p90", fontsize=10)
        fig.tight_layout()
        p = FsPath(path)
        fig.savefig(p, dpi=90)
        plt.close(fig)
        return p

    def overlay_scenarios(self, count: int = 3) -> list[str]:
        """A few scenarios for the overlay: per kind (forest, gap, utrap, other), the first
        with the most failed architectures, up to `count`."""
        picks: list[str] = []
        for kind in SCENARIO_KINDS:
            names = [d["name"] for d in self.scenarios if scenario_kind(d["name"]) == kind]
            if not names:
                continue
            fails = Counter(
                r["scenario"] for r in self.records if not r["success"] and r["kind"] == kind
            )
            picks.append(max(names, key=lambda n: (fails.get(n, 0), -names.index(n))))
        return picks[:count]

    def plot_overlays(self, path: PathArg, scenarios: Sequence[str] | None = None) -> FsPath:
        """The architectures' trajectories overlaid on a few scenarios (one panel each),
        drawn with :func:`trinav.lab.plot.trajectory`; a cross marks where a failed run ended."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from . import plot

        names = list(scenarios) if scenarios is not None else self.overlay_scenarios()
        by_name = {d["name"]: d for d in self.scenarios}
        for n in names:
            if n not in by_name:
                raise InvalidInputError(f"no scenario named {short(n)} in this comparison")
        fig, axes = plt.subplots(
            1, max(1, len(names)), figsize=(5.2 * max(1, len(names)), 4.6), squeeze=False
        )
        for ax, name in zip(axes[0], names):
            sc = Scenario.from_dict(by_name[name])
            recs = {r["architecture"]: r for r in self.records if r["scenario"] == name}
            handles: dict[str, Any] = {}
            for arch in self.architectures:
                rec = recs.get(arch)
                if rec is None or len(rec["trajectory"]) == 0:
                    continue
                label = f"{arch}: {rec['reason'][:24]}"
                plot.trajectory(ax, _trace(rec["trajectory"]), sc, fans=False, label=label)
                line = next(ln for ln in reversed(ax.get_lines()) if ln.get_label() == label)
                line.set_color(_COLORS.get(arch, "0.3"))
                line.set_linewidth(1.4)
                handles[label] = line
                if not rec["success"]:
                    end = rec["trajectory"][-1]
                    ax.plot(*end, "x", color=line.get_color(), ms=9, mew=2, zorder=5)
            for ln in ax.get_lines():
                if ln.get_label() in ("start", "goal"):
                    handles.setdefault(ln.get_label(), ln)
            ax.legend(handles.values(), handles.keys(), fontsize=6, loc="best")
            ax.set_title(name[:60], fontsize=8)
        fig.tight_layout()
        p = FsPath(path)
        fig.savefig(p, dpi=80)
        plt.close(fig)
        return p


class _Trace:
    """Just a driven path, in the shape :func:`trinav.lab.plot.trajectory` reads from a
    :class:`NavResult` (no global path, no DWA/MPC predictions, no fans)."""

    def __init__(self, points: Sequence[Sequence[float]]):
        xy = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        self.states = np.zeros((len(xy), 5))
        self.states[:, :2] = xy
        self.global_path = np.zeros((0, 2))
        self.simplified_path = np.zeros((0, 2))
        self.dwa_trajectories: list[Any] = []
        self.mpc_trajectories: list[Any] = []
        self.fan: list[Any] = []
        self.sensed = np.zeros((0, 3))
        self.scans = np.zeros((0, 0))
        self.paths: list[Any] = []


def _trace(points: Sequence[Sequence[float]]) -> NavResult:
    return cast(NavResult, _Trace(points))


def _dump(data: dict[str, Any]) -> str:
    """JSON text with one run per line."""
    head = json.dumps({k: v for k, v in data.items() if k != "runs"}, indent=1, allow_nan=False)
    runs = ",\n".join("  " + json.dumps(r, allow_nan=False) for r in data["runs"])
    return head[:-2] + ',\n "runs": [\n' + runs + "\n ]\n}\n"


def _md(text: str) -> str:
    return text.replace("|", "\\|")
