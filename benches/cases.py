"""Inputs shared by the benchmarks (and by ``expansion_floor.py``): seeded random grids,
forests of circles at constant density, and the NumPy peer of the batch rollout.

``trinav bench --quick`` sets ``TRINAV_BENCH_QUICK=1``; the benches then use the small
sizes of :data:`QUICK` (for a quick look, not for the README's tables).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

import trinav as tn

#: True when the benches should run at their small sizes.
QUICK = os.environ.get("TRINAV_BENCH_QUICK") == "1"


def random_grid(n: int, density: float, seed: int) -> np.ndarray:
    """An n x n grid with `density` random blocks and free 3 x 3 corners (seeded)."""
    occ = np.random.default_rng(seed).random((n, n)) < density
    occ[:3, :3] = False
    occ[-3:, -3:] = False
    return occ


def dwa_forest(n: int, seed: int = 0, area_per_circle: float = 12.0) -> Any:
    """`n` circles (r 0.2..0.5 m) around a free centre at constant density."""
    rng = np.random.default_rng(seed)
    half = np.sqrt(n * area_per_circle) / 2
    circles: list[tuple[float, float, float]] = []
    while len(circles) < n:
        x, y = rng.uniform(-half, half, 2)
        if np.hypot(x, y) > 1.5:
            circles.append((x, y, rng.uniform(0.2, 0.5)))
    return tn.World(np.array(circles), bounds=(-half - 2, half + 2, -half - 2, half + 2))


def numpy_rollout(model: Any, state: np.ndarray, commands: np.ndarray, dt: float) -> np.ndarray:
    """The model vectorised over sequences with NumPy, looped over time: the peer a Python
    user would write."""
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
