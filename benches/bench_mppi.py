"""One MPPI cycle: 1000 samples x 40 steps (dt 0.05 s, 2 s), beside its NumPy twin and the
DWA step of the same forest.

Random forests of 25 and 100 circles (``cases.dwa_forest``), the robot at the centre at
0.4 m/s heading to a goal 8 m away along a straight path. ``rust`` is a whole cycle as the
navigator runs it (noise drawn in the core, warm start kept) on one thread per core
(``threads=0``), ``rust_1_thread`` the same on the calling thread alone (the default);
``rust_hot_loop`` the cycle with the noise handed in (sampling, clipping, rollouts, critics,
softmax, smoothing); ``rust_noise`` the noise alone; ``numpy_twin`` the twin on the same noise.

    pytest benches/bench_mppi.py --benchmark-json=bench-mppi.json

On a shared machine the one-thread cases are steadier in CPU time:
``--benchmark-timer time.process_time`` (it counts every thread of the process, so the
``threads=0`` case then adds up its threads' time).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from cases import QUICK, dwa_forest

import trinav as tn
from trinav.control.mppi import MPPIConfig, MPPIPlanner
from trinav.reference.mppi import ReferenceMPPI, world_clearance

COUNTS = (25,) if QUICK else (25, 100)
CONFIG = MPPIConfig(samples=1000, steps=40, threads=0)


@pytest.fixture(scope="module", params=COUNTS, ids=lambda n: f"{n}circles")
def case(request):
    world = dwa_forest(request.param, area_per_circle=12.0)
    state = np.array([0.0, 0.0, 0.3, 0.4, 0.0])
    goal = (8.0 * np.cos(0.3), 8.0 * np.sin(0.3))
    path = np.array([[0.0, 0.0], goal])
    return request.param, world, state, goal, path


def test_rust(benchmark, case):
    n, world, state, goal, path = case
    planner = MPPIPlanner(CONFIG)
    benchmark.group = f"mppi-1000x40-{n}circles"
    out = benchmark(planner.plan, state, goal, world, path)
    benchmark.extra_info.update(collision_free=out.collision_free, fallback=out.fallback)


def test_rust_1_thread(benchmark, case):
    n, world, state, goal, path = case
    planner = MPPIPlanner(replace(CONFIG, threads=1))
    benchmark.group = f"mppi-1000x40-{n}circles"
    benchmark(planner.plan, state, goal, world, path)


def test_rust_hot_loop(benchmark, case):
    n, world, state, goal, path = case
    planner = MPPIPlanner(CONFIG)
    noise = planner.noise(0)
    benchmark.group = f"mppi-1000x40-{n}circles"
    benchmark(planner._core.plan, state, goal, world._inner, path, None, None, noise, 0)


def test_rust_noise(benchmark, case):
    n = case[0]
    planner = MPPIPlanner(CONFIG)
    benchmark.group = f"mppi-1000x40-{n}circles"
    benchmark(planner.noise, 0)


def test_numpy_twin(benchmark, case):
    n, world, state, goal, path = case
    planner = MPPIPlanner(CONFIG)
    noise = planner.noise(0)
    twin = ReferenceMPPI(planner.core_values(), world_clearance(world))
    benchmark.group = f"mppi-1000x40-{n}circles"
    benchmark.pedantic(
        twin.plan, args=(state, goal, path, None, None, noise), rounds=3, iterations=1
    )


def test_dwa_peer(benchmark, case):
    """The default DWA step (231 candidates x 20 steps) on the same forest."""
    n, world, state, goal, path = case
    planner = tn.DWAPlanner(tn.DWAConfig())
    benchmark.group = f"mppi-1000x40-{n}circles"
    benchmark(planner.plan, state, goal, world, path)
