"""Batch rollout of 1000 command sequences x 40 steps (dt = 0.05 s) from one state.

Rust beside the pure-Python twin, and a vectorised NumPy version (same equations) as a
peer: the honest alternative a Python user would write.

    pytest benches/bench_rollout.py --benchmark-json=bench-rollout.json
"""

from __future__ import annotations

import numpy as np
import pytest
from cases import QUICK, numpy_rollout

import trinav as tn

GROUP = "rollout-1000x40"
M, N, DT = (200 if QUICK else 1000), 40, 0.05


@pytest.fixture(scope="module")
def case():
    rng = np.random.default_rng(0)
    commands = np.column_stack(
        (rng.uniform(-0.2, 1.0, M * N), rng.uniform(-1.5, 1.5, M * N))
    ).reshape(M, N, 2)
    state = np.array([0.0, 0.0, 0.3, 0.2, 0.0])
    return tn.UnicycleModel(), state, commands


def test_rust(benchmark, case):
    benchmark.group = GROUP
    model, state, commands = case
    out = benchmark(model.rollout_batch, state, commands, DT)
    assert out.shape == (M, N + 1, 5)


def test_python_twin(benchmark, case):
    benchmark.group = GROUP
    model, state, commands = case
    benchmark.pedantic(
        model.rollout_batch,
        args=(state, commands, DT),
        kwargs=dict(backend="python"),
        rounds=5,
        iterations=1,
    )


def test_numpy_vectorised(benchmark, case):
    benchmark.group = GROUP
    model, state, commands = case
    out = benchmark(numpy_rollout, model, state, commands, DT)
    assert np.allclose(out[:, :, :2], model.rollout_batch(state, commands, DT)[:, :, :2])
