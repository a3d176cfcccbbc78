"""Shared cases of the benchmarks: each group holds the Rust core beside its pure-Python
twin (and peers where installed), on the same inputs, so ratios come from one run."""

from __future__ import annotations

import pytest
from cases import QUICK, random_grid

import trinav as tn

__all__ = ["random_grid"]


@pytest.fixture(scope="session")
def grid_1024():
    """1024 x 1024, 20 % random blocks, corner to corner (a path exists for this seed);
    256 x 256 with ``trinav bench --quick``."""
    n = 256 if QUICK else 1024
    occ = random_grid(n, 0.2, seed=1)
    grid = tn.OccupancyGrid(occ)
    start, goal = (0.5, 0.5), (n - 0.5, n - 0.5)
    tn.astar(grid, start, goal, heuristic="octile")  # raises if this seed had no path
    return occ, grid, start, goal
