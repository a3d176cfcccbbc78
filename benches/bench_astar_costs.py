"""A* on a cost grid: a 400 x 400 costmap of inflated random circles, corner to corner.

``tn.astar(cost_grid, start, goal)`` (Rust, cost_weight 1) beside its pure-Python twin,
SciPy's Dijkstra on the same weighted move graph (built outside the timing; it settles
every cell, it has no target), and pyastar2d where installed (``pip install .[peers]``).

pyastar2d solves a nearby problem, not this one: a move costs the weight of the cell it
enters (here ``1 + cost / 252``, so weights >= 1 as it requires; blocked cells ``inf``),
a diagonal move costs the same as a straight one, and corners may be cut. Its paths are
not optimal for TriNav's cost; it is a speed reference only.

    pytest benches/bench_astar_costs.py --benchmark-json=bench-costs.json
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cases import QUICK, move_graph
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

import trinav as tn

GROUP = "astar-costs-400x400"
SQRT_2 = math.sqrt(2.0)


def inflated_costmap(n: int, seed: int, circles: int, inscribed: float = 2.0) -> np.ndarray:
    """Nav2-like costs of `circles` random circles on an n x n grid (cells): 254 inside,
    253 within `inscribed` cells of one, then ``252 * exp(-0.3 (d - inscribed))``; the two
    corner regions free of obstacles. Radii and the corners' room scale with ``n / 400``
    (the quick size keeps the full size's shape)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    d = np.full((n, n), np.inf)
    scale = n / 400
    for cx, cy, r in rng.uniform([0, 0, 3 * scale], [n, n, 12 * scale], size=(circles, 3)):
        if min(math.hypot(cx, cy), math.hypot(n - cx, n - cy)) < r + 20 * scale:
            continue
        d = np.minimum(d, np.hypot(xx - cx, yy - cy) - r)
    cost = 252.0 * np.exp(-0.3 * np.maximum(d - inscribed, 0.0))
    out = np.where(d <= 0, 254, np.where(d <= inscribed, 253, np.floor(cost)))
    return out.astype(np.uint8)


def cost_graph(costs: np.ndarray, lethal: int, weight: float) -> csr_matrix:
    """The 8-connected weighted move graph of TriNav's step cost (resolution 1), vectorised."""
    c = costs.astype(np.float64).ravel()

    def step(src: np.ndarray, dst: np.ndarray, diagonal: bool) -> np.ndarray:
        length = SQRT_2 if diagonal else 1.0
        return length * (1.0 + weight * (c[src] + c[dst]) / 504.0)

    return move_graph(costs < lethal, step)


@pytest.fixture(scope="module")
def costmap():
    n = 100 if QUICK else 400
    costs = inflated_costmap(n, seed=4, circles=n // 4)
    grid = tn.CostGrid(costs)
    start, goal = (0.5, 0.5), (n - 0.5, n - 0.5)
    path = tn.astar(grid, start, goal)  # raises if this seed had no path
    return costs, grid, start, goal, path


def test_rust(benchmark, costmap):
    benchmark.group = GROUP
    _, grid, start, goal, _ = costmap
    path = benchmark(tn.astar, grid, start, goal)
    benchmark.extra_info.update(cost=path.cost, length=path.length, expanded=path.expanded)


def test_python_twin(benchmark, costmap):
    benchmark.group = GROUP
    _, grid, start, goal, want = costmap
    path = benchmark.pedantic(
        tn.astar, args=(grid, start, goal), kwargs={"backend": "python"}, rounds=2, iterations=1
    )
    assert path.cost == want.cost
    benchmark.extra_info.update(cost=path.cost, expanded=path.expanded)


def test_scipy_dijkstra(benchmark, costmap):
    """Single source to every cell (SciPy's Dijkstra has no target to stop at)."""
    benchmark.group = GROUP
    costs, _, _, _, want = costmap
    n = costs.shape[0]
    graph = cost_graph(costs, 253, 1.0)
    dist = benchmark.pedantic(dijkstra, args=(graph,), kwargs={"indices": 0}, rounds=3)
    assert dist[n * n - 1] == pytest.approx(want.cost, rel=1e-9)
    benchmark.extra_info.update(cost=float(dist[n * n - 1]))


def test_pyastar2d(benchmark, costmap):
    pyastar2d = pytest.importorskip("pyastar2d", reason="peer benchmark: pip install .[peers]")
    benchmark.group = GROUP
    costs, _, _, _, want = costmap
    n = costs.shape[0]
    weights = np.where(costs >= 253, np.inf, 1.0 + costs / 252.0).astype(np.float32)
    path = benchmark(pyastar2d.astar_path, weights, (0, 0), (n - 1, n - 1), allow_diagonal=True)
    cells = [tuple(int(v) for v in p) for p in path]
    # Its path under TriNav's cost (it may cut corners; that is not counted here).
    ours = sum(
        (SQRT_2 if a[0] != b[0] and a[1] != b[1] else 1.0)
        * (1.0 + (int(costs[a]) + int(costs[b])) / 504.0)
        for a, b in zip(cells, cells[1:])
    )
    benchmark.extra_info.update(cells=len(cells), trinav_cost_of_its_path=ours, optimum=want.cost)
