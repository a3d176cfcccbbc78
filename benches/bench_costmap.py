"""Costmap update: one 360-beam 8 m scan into a 20 x 20 m costmap at 0.05 m (400 x 400
cells), in steady state, among 60 circles of which half are not on the prior map.

The robot drives a loop through the map, 0.05 m per scan (1 m/s at 20 Hz), the costmap
having taken one lap already. Rust (recomputing inflation only around changed marks) beside
the pure-Python twin (recomputes everything), Rust followed by a full rebuild (what the
region saves), a peer recomputing the whole inflation with
``scipy.ndimage.distance_transform_edt`` from the same marks, and a stationary robot (the
same scan again: nothing changes).

    pytest benches/bench_costmap.py --benchmark-json=bench-costmap.json
"""

from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from cases import QUICK

import trinav as tn

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "sensing"))
from circle_scan import circle_scan  # noqa: E402

GROUP = "costmap-update-400x400-360beams"
SIZE = 10.0 if QUICK else 20.0
BEAMS, RANGE_MAX, RADIUS = 360, 8.0, 0.3
CONFIG = tn.CostmapConfig()


def forest(n: int, seed: int = 0) -> np.ndarray:
    """`n` circles (r 0.2..0.5 m) away from the robot's loop."""
    rng = np.random.default_rng(seed)
    out: list[tuple[float, float, float]] = []
    while len(out) < n:
        x, y = rng.uniform(0.5, SIZE - 0.5, 2)
        ring = abs(math.hypot(x - SIZE / 2, y - SIZE / 2) - SIZE / 4)
        if ring > 1.0:
            out.append((x, y, rng.uniform(0.2, 0.5)))
    return np.array(out)


@pytest.fixture(scope="module")
def case():
    truth = forest(60 if not QUICK else 15)
    bounds = (0.0, SIZE, 0.0, SIZE)
    world = tn.World(truth[::2], bounds=bounds)  # the prior map lacks every other circle
    angles = np.arange(BEAMS) * 2 * math.pi / BEAMS
    steps = int(2 * math.pi * SIZE / 4 / 0.05)
    scans = []
    for k in range(steps):
        a = 2 * math.pi * k / steps
        pose = (
            SIZE / 2 + SIZE / 4 * math.cos(a),
            SIZE / 2 + SIZE / 4 * math.sin(a),
            a + math.pi / 2,
        )
        scans.append((pose, circle_scan(truth, bounds, pose, angles, RANGE_MAX)))
    return world, angles, scans


def steady(case, backend: str = "rust") -> tuple[tn.Costmap, itertools.cycle]:
    world, angles, scans = case
    cm = tn.Costmap(world, RADIUS, CONFIG, backend=backend)
    for pose, ranges in scans:  # one lap
        cm.update(pose, ranges, angles, RANGE_MAX)
    return cm, itertools.cycle(scans)


def test_rust(benchmark, case):
    benchmark.group = GROUP
    cm, scans = steady(case)
    angles = case[1]

    def step():
        pose, ranges = next(scans)
        return cm.update(pose, ranges, angles, RANGE_MAX)

    benchmark(step)


def test_rust_stationary(benchmark, case):
    benchmark.group = GROUP
    cm, scans = steady(case)
    pose, ranges = next(scans)
    cm.update(pose, ranges, case[1], RANGE_MAX)
    assert not benchmark(cm.update, pose, ranges, case[1], RANGE_MAX)


def test_rust_full_rebuild(benchmark, case):
    benchmark.group = GROUP
    cm, scans = steady(case)
    angles = case[1]

    def step():
        pose, ranges = next(scans)
        cm.update(pose, ranges, angles, RANGE_MAX)
        return cm._impl.rebuild()

    assert not benchmark(step)  # the update left nothing for the rebuild to change


def test_python_twin(benchmark, case):
    benchmark.group = GROUP
    world, angles, scans = case
    rust, _ = steady(case)
    twin = tn.Costmap(world, RADIUS, CONFIG, backend="python")
    twin._impl._marked[...] = rust.obstacles  # the same steady state, without a slow lap
    twin._impl.rebuild()
    cycle = itertools.cycle(scans)

    def step():
        pose, ranges = next(cycle)
        return twin.update(pose, ranges, angles, RANGE_MAX)

    benchmark.pedantic(step, rounds=5, iterations=1)


def scipy_full(static: np.ndarray, marked: np.ndarray) -> np.ndarray:
    """The master costs from scratch: a Euclidean distance transform of the marks, the
    cost formula over every cell, the larger of it and the static cost."""
    from scipy.ndimage import distance_transform_edt

    d = distance_transform_edt(~marked) * CONFIG.resolution
    with np.errstate(over="ignore"):
        decay = np.floor(252.0 * np.exp(-CONFIG.cost_scaling * (d - RADIUS)))
    cost = np.where(
        d <= 0, 254, np.where(d < RADIUS, 253, np.where(d <= CONFIG.inflation_radius, decay, 0))
    )
    return np.maximum(static, cost.astype(np.uint8))


def test_scipy_edt_full_recompute(benchmark, case):
    pytest.importorskip("scipy")
    benchmark.group = GROUP
    cm, _ = steady(case)
    static, marked = cm.static_costs, cm.obstacles
    out = benchmark(scipy_full, static, marked)
    # The same costs, except where the NumPy exp and the C library's round apart.
    assert np.mean(out == cm.costs) > 0.999
