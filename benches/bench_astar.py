"""A* on a 1024 x 1024 grid with 20 % random blocks, corner to corner.

The default call (``heuristic="auto"``, ``method="auto"``: what it picks is in
``extra_info``), Rust plain A* and jump point search with the Euclidean, octile and bfs
heuristics, beside the pure-Python twin, and beside pyastar2d where installed
(``pip install .[peers]``).
pyastar2d solves an easier problem: diagonal steps cost 1 (not sqrt 2) and corners may be
cut, so its paths are not length-optimal; it is here as a speed reference only.

    pytest benches/bench_astar.py --benchmark-json=bench-astar.json
"""

from __future__ import annotations

import numpy as np
import pytest

import trinav as tn

GROUP = "astar-1024x1024-20pct"


def test_rust_default(benchmark, grid_1024):
    """``tn.astar(grid, start, goal)``: the call a user makes."""
    benchmark.group = GROUP
    _, grid, start, goal = grid_1024
    path = benchmark(tn.astar, grid, start, goal)
    benchmark.extra_info.update(
        cost=path.cost, expanded=path.expanded, chose=f"{path.heuristic}/{path.method}"
    )


@pytest.mark.parametrize("method", ["astar", "jps"])
@pytest.mark.parametrize("heuristic", ["euclidean", "octile", "bfs"])
def test_rust(benchmark, grid_1024, method, heuristic):
    benchmark.group = GROUP
    _, grid, start, goal = grid_1024
    path = benchmark(tn.astar, grid, start, goal, heuristic=heuristic, method=method)
    benchmark.extra_info.update(cost=path.cost, expanded=path.expanded)


@pytest.mark.parametrize("method", ["astar", "jps"])
def test_python_twin(benchmark, grid_1024, method):
    benchmark.group = GROUP
    _, grid, start, goal = grid_1024
    path = benchmark.pedantic(
        tn.astar,
        args=(grid, start, goal),
        kwargs=dict(heuristic="octile", method=method, backend="python"),
        rounds=3,
        iterations=1,
    )
    benchmark.extra_info.update(cost=path.cost, expanded=path.expanded)


def test_pyastar2d(benchmark, grid_1024):
    pyastar2d = pytest.importorskip("pyastar2d", reason="peer benchmark: pip install .[peers]")
    benchmark.group = GROUP
    occ, _, _, _ = grid_1024
    weights = np.where(occ, np.inf, 1.0).astype(np.float32)
    n = occ.shape[0]
    path = benchmark(pyastar2d.astar_path, weights, (0, 0), (n - 1, n - 1), allow_diagonal=True)
    steps = np.abs(np.diff(path, axis=0))
    benchmark.extra_info.update(
        cells=len(path), octile_length=float(np.where(steps.sum(axis=1) == 2, np.sqrt(2), 1).sum())
    )


@pytest.mark.parametrize("heuristic", ["auto", "octile", "bfs"])
def test_rust_first_search(benchmark, grid_1024, heuristic):
    """The first search on a fresh grid: it also builds the grid's search memory (the cases
    above reuse it, as replanning on one grid does). The grid is made outside the timing."""
    benchmark.group = GROUP
    occ, _, start, goal = grid_1024

    # A named heuristic runs with plain A*: the first search beside the reused rust[...-astar].
    method = "auto" if heuristic == "auto" else "astar"

    def fresh_grid():
        return (tn.OccupancyGrid(occ), start, goal), {"heuristic": heuristic, "method": method}

    path = benchmark.pedantic(tn.astar, setup=fresh_grid, rounds=15, iterations=1)
    benchmark.extra_info.update(cost=path.cost, expanded=path.expanded)
