"""Calls that release the GIL never read a caller's array while another thread rewrites it:
each result equals the result of one of the inputs the array held, never a mix of them.

A writer thread flips a NumPy array between two contents as fast as it can while the main
thread calls the core with it; every answer must be one of the two answers computed
beforehand from the unchanging inputs. The core copies its inputs while it holds the GIL,
so a writer that holds the GIL while it writes (Python code, and NumPy assignments of up to
a few hundred elements) can never be seen half-way. (A larger NumPy copy releases the GIL
inside itself, and no reader can exclude a writer then: the arrays here are small for that
reason, and the computations long enough that reading them without a copy would be caught.)
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import trinav as tn

ROUNDS = 1000


def flipping(array: np.ndarray, a: np.ndarray, b: np.ndarray, call: Callable[[], Any]):
    """Results of `call` (which reads `array`) while a thread flips `array` between `a` and
    `b`."""
    stop = threading.Event()

    def writer():
        while not stop.is_set():
            array[...] = a
            array[...] = b

    t = threading.Thread(target=writer, daemon=True)
    t.start()
    try:
        return [call() for _ in range(ROUNDS)]
    finally:
        stop.set()
        t.join()


def one_of(got: np.ndarray, answers: list[np.ndarray]) -> bool:
    return any(g.shape == got.shape and np.array_equal(g, got) for g in answers)


def test_rollout_batch_reads_one_version_of_the_commands():
    rng = np.random.default_rng(1)
    a = rng.uniform(-1.0, 1.0, (5, 40, 2))
    b = rng.uniform(-1.0, 1.0, (5, 40, 2))
    model = tn.UnicycleModel()
    state = np.array([0.0, 0.0, 0.3, 0.2, 0.0])
    answers = [model.rollout_batch(state, a, 0.05), model.rollout_batch(state, b, 0.05)]
    shared = a.copy()
    results = flipping(shared, a, b, lambda: model.rollout_batch(state, shared, 0.05))
    assert all(one_of(r, answers) for r in results)


def test_rollout_reads_one_version_of_the_commands():
    rng = np.random.default_rng(2)
    a = rng.uniform(-1.0, 1.0, (200, 2))
    b = rng.uniform(-1.0, 1.0, (200, 2))
    model = tn.UnicycleModel()
    state = np.zeros(5)
    answers = [model.rollout(state, a, 0.05), model.rollout(state, b, 0.05)]
    shared = a.copy()
    results = flipping(shared, a, b, lambda: model.rollout(state, shared, 0.05))
    assert all(one_of(r, answers) for r in results)


def test_dwa_reads_one_version_of_the_path():
    world = tn.World([[2.0, 1.0, 0.4], [3.5, -1.0, 0.5]], (-2.0, 8.0, -4.0, 4.0))
    a = np.column_stack((np.linspace(0, 6, 200), np.linspace(0, 2.5, 200)))
    b = np.column_stack((np.linspace(0, 6, 200), np.linspace(0, -2.5, 200)))
    planner = tn.DWAPlanner(tn.DWAConfig(n_v=15, n_omega=31))
    state = np.array([0.0, 0.0, 0.0, 0.3, 0.0])

    def plan(path):
        out = planner.plan(state, (6.0, 0.0), world, path)
        return np.array([out.v, out.omega, *out.local_goal])

    answers = [plan(a), plan(b)]
    assert not np.array_equal(*answers)
    shared = a.copy()
    results = flipping(shared, a, b, lambda: plan(shared))
    assert all(one_of(r, answers) for r in results)


@pytest.mark.parametrize("backend", ["rust"])
def test_world_distance_reads_one_version_of_the_points(backend):
    rng = np.random.default_rng(3)
    world = tn.World(rng.uniform([0, 0, 0.1], [20, 20, 0.8], (200, 3)), (0.0, 20.0, 0.0, 20.0))
    a = rng.uniform(0, 20, (200, 2))
    b = rng.uniform(0, 20, (200, 2))
    answers = [world.distance(a), world.distance(b)]
    shared = a.copy()
    results = flipping(shared, a, b, lambda: world.distance(shared))
    assert all(one_of(r, answers) for r in results)
