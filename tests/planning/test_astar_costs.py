"""A* on a cost grid (``tn.astar(tn.CostGrid(...), ...)``): optimality against an independent
solver, path validity, Rust/Python parity, the binary search at weight 0, errors.

The independent solver builds the 8-connected move graph of the unblocked cells (no corner
cutting) with the weighted step cost, from the formula of the docstring and a plain loop
over cells and moves, as a SciPy sparse matrix, and runs
``scipy.sparse.csgraph.dijkstra``; nothing of TriNav is used to build it.
"""

from __future__ import annotations

import math

import graph_brute
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

import trinav as tn

SQRT_2 = math.sqrt(2.0)
BACKENDS = ("rust", "python")
PROPERTY = settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)


def step_cost(costs: np.ndarray, a, b, res: float, weight: float) -> float:
    """The step cost of the docstring between neighbours `a` and `b` (m)."""
    length = res * (SQRT_2 if a[0] != b[0] and a[1] != b[1] else 1.0)
    return length * (1.0 + weight * (int(costs[a]) + int(costs[b])) / (2 * 252))


def cost_graph(costs: np.ndarray, lethal: int, res: float, weight: float) -> csr_matrix:
    """Directed move graph of the unblocked cells (flat index row * cols + col); a diagonal
    needs both cells it passes between unblocked. Costs are >= a step's length, so no weight
    is zero."""
    return graph_brute.move_graph(costs >= lethal, lambda a, b: step_cost(costs, a, b, res, weight))


def centre(grid, cell) -> tuple[float, float]:
    x, y = grid.cells_to_points([cell])[0]
    return float(x), float(y)


def check_cost_path(grid: tn.CostGrid, path: tn.Path, start, goal, weight: float) -> None:
    """Consecutive 8-neighbours, no blocked cell, no corner cut, points at cell centres, and
    the cost recomputed step by step equals ``path.cost``."""
    costs = grid.costs
    blocked = costs >= grid.lethal
    cells = [tuple(int(v) for v in c) for c in path.cells]
    assert cells[0] == tuple(start) and cells[-1] == tuple(goal)
    np.testing.assert_array_equal(path.points, grid.cells_to_points(path.cells))
    total = 0.0
    for a, b in zip(cells, cells[1:]):
        dr, dc = b[0] - a[0], b[1] - a[1]
        assert max(abs(dr), abs(dc)) == 1, (a, b)
        assert not blocked[b]
        if dr and dc:
            assert not blocked[a[0] + dr, a[1]] and not blocked[a[0], a[1] + dc], (a, b)
        total += step_cost(costs, a, b, grid.resolution, weight)
    assert not blocked[cells[0]]
    assert total == pytest.approx(path.cost, rel=1e-12, abs=1e-12)


def random_costs(rng: np.random.Generator, rows: int, cols: int) -> np.ndarray:
    """Costs 0..252 at random, with 30 % of the cells 253, 254 or 255 and 15 % of 0."""
    kind = rng.random((rows, cols))
    costs = rng.integers(0, 253, size=(rows, cols)).astype(np.uint8)
    costs[kind < 0.15] = 254
    costs[(kind >= 0.15) & (kind < 0.2)] = 253
    costs[(kind >= 0.2) & (kind < 0.3)] = 255
    costs[(kind >= 0.3) & (kind < 0.45)] = 0
    return costs


@st.composite
def cost_cases(draw):
    """A random cost grid (free cells of random costs, some blocked), a weight, two cells."""
    rows = draw(st.integers(1, 12))
    cols = draw(st.integers(1, 12))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    costs = random_costs(rng, rows, cols)
    lethal = draw(st.sampled_from([253, 254, 255, 100]))
    res = draw(st.sampled_from([1.0, 0.25, 0.05, 2.0]))
    weight = draw(st.sampled_from([0.0, 0.5, 1.0, 4.0, 50.0]))
    grid = tn.CostGrid(
        costs, resolution=res, origin=(rng.uniform(-5, 5), rng.uniform(-5, 5)), lethal=lethal
    )
    free = np.argwhere(costs < lethal)
    if len(free) == 0:
        return grid, None, None, weight
    s = tuple(int(v) for v in free[draw(st.integers(0, len(free) - 1))])
    g = tuple(int(v) for v in free[draw(st.integers(0, len(free) - 1))])
    return grid, s, g, weight


# --------------------------------------------------------------------------- optimality


@PROPERTY
@given(case=cost_cases())
def test_optimal_against_scipy_dijkstra(case):
    grid, s, g, weight = case
    if s is None:
        return
    rows, cols = grid.shape
    graph = cost_graph(grid.costs, grid.lethal, grid.resolution, weight)
    want = dijkstra(graph, indices=s[0] * cols + s[1])[g[0] * cols + g[1]]
    for backend in BACKENDS:
        if math.isinf(want):
            with pytest.raises(tn.NoPathError):
                tn.astar(
                    grid, centre(grid, s), centre(grid, g), cost_weight=weight, backend=backend
                )
            continue
        path = tn.astar(grid, centre(grid, s), centre(grid, g), cost_weight=weight, backend=backend)
        assert path.cost == pytest.approx(want, rel=1e-9, abs=1e-12)
        check_cost_path(grid, path, s, g, weight)
        assert path.length <= path.cost * (1 + 1e-12) + 1e-12
        assert (path.heuristic, path.method) == ("octile", "astar")


def test_dijkstra_cases_have_paths_and_dead_ends():
    """The grids of the property above meet both answers, so neither branch is vacuous."""
    reached = unreached = 0
    rng = np.random.default_rng(0)
    for _ in range(200):
        costs = random_costs(rng, 8, 8)
        grid = tn.CostGrid(costs)
        free = np.argwhere(costs < 253)
        s, g = (tuple(int(v) for v in free[i]) for i in rng.integers(len(free), size=2))
        try:
            tn.astar(grid, centre(grid, s), centre(grid, g))
            reached += 1
        except tn.NoPathError:
            unreached += 1
    assert reached > 20 and unreached > 20


def test_costs_steer_the_path():
    """A band of high cost in the middle row: at weight 0 the path goes straight through it,
    at weight 1 it goes round through the free rows; both agree with the step formula."""
    costs = np.zeros((5, 9), np.uint8)
    costs[2, 1:8] = 252
    costs[1, 4] = 254
    costs[3, 4] = 254
    grid = tn.CostGrid(costs, resolution=0.5)
    for backend in BACKENDS:
        flat = tn.astar(
            grid, centre(grid, (2, 0)), centre(grid, (2, 8)), cost_weight=0.0, backend=backend
        )
        assert flat.cost == pytest.approx(4.0)
        assert flat.cells[:, 0].tolist() == [2] * 9
        steered = tn.astar(grid, centre(grid, (2, 0)), centre(grid, (2, 8)), backend=backend)
        check_cost_path(grid, steered, (2, 0), (2, 8), 1.0)
        # The band costs 1.5x per step at weight 1; going round over rows 0 and 4 is cheaper.
        assert steered.cost < flat.length * 1.5
        assert steered.length > flat.length
        assert not (steered.cells[1:-1, 0] == 2).any()


# --------------------------------------------------------------------------- parity, weight 0


@PROPERTY
@given(case=cost_cases())
def test_rust_and_python_twins_agree(case):
    grid, s, g, weight = case
    if s is None:
        return
    out = []
    for backend in BACKENDS:
        try:
            p = tn.astar(
                grid, centre(grid, s), centre(grid, g), cost_weight=weight, backend=backend
            )
            out.append((p.cells.tolist(), p.cost, p.expanded))
        except tn.NoPathError as exc:
            out.append(("no path", str(exc)))
    assert out[0] == out[1]


@PROPERTY
@given(case=cost_cases())
def test_weight_zero_is_the_binary_optimum(case):
    """With ``cost_weight=0`` the cost is the octile length: the optimum of the binary A* on
    ``blocked()`` (MovingAI rules, no corner cutting)."""
    grid, s, g, _ = case
    if s is None:
        return
    blocked = grid.blocked()
    a, b = centre(grid, s), centre(grid, g)
    try:
        want = tn.astar(blocked, a, b).cost
    except tn.NoPathError:
        with pytest.raises(tn.NoPathError):
            tn.astar(grid, a, b, cost_weight=0.0)
        return
    got = tn.astar(grid, a, b, cost_weight=0.0)
    assert got.cost == pytest.approx(want, rel=1e-12)
    assert got.length == pytest.approx(want, rel=1e-12)


def test_larger_grid_against_dijkstra_and_twin():
    """An inflated-looking 60 x 60 costmap: both backends equal the exact optimum."""
    rng = np.random.default_rng(3)
    yy, xx = np.mgrid[0:60, 0:60]
    d = np.full((60, 60), np.inf)
    for cx, cy, r in rng.uniform([0, 0, 2], [60, 60, 6], size=(12, 3)):
        d = np.minimum(d, np.hypot(xx - cx, yy - cy) - r)
    costs = np.where(d <= 0, 254, np.where(d < 1, 253, 252 * np.exp(-0.5 * np.maximum(d - 1, 0))))
    costs = costs.astype(np.uint8)
    costs[0, 0] = costs[59, 59] = 0
    grid = tn.CostGrid(costs, resolution=0.1)
    graph = cost_graph(costs, 253, 0.1, 2.0)
    want = dijkstra(graph, indices=0)[59 * 60 + 59]
    paths = [
        tn.astar(grid, centre(grid, (0, 0)), centre(grid, (59, 59)), cost_weight=2.0, backend=b)
        for b in BACKENDS
    ]
    assert paths[0].cost == pytest.approx(want, rel=1e-9)
    assert paths[0].cells.tolist() == paths[1].cells.tolist()
    assert paths[0].cost == paths[1].cost
    check_cost_path(grid, paths[0], (0, 0), (59, 59), 2.0)


# --------------------------------------------------------------------------- the grid


def test_cost_grid_properties():
    costs = np.array([[0, 10, 253], [254, 255, 252]], np.uint8)
    grid = tn.CostGrid(costs, resolution=0.5, origin=(1.0, -2.0))
    assert grid.shape == (2, 3) and grid.resolution == 0.5 and grid.origin == (1.0, -2.0)
    assert grid.lethal == 253
    np.testing.assert_array_equal(grid.costs, costs)
    assert not grid.costs.flags.writeable
    with pytest.raises(ValueError):
        grid.costs.setflags(write=True)
    costs[0, 0] = 99  # the grid holds a copy
    assert grid.costs[0, 0] == 0
    blocked = grid.blocked()
    assert isinstance(blocked, tn.OccupancyGrid)
    np.testing.assert_array_equal(blocked.occupied, [[0, 0, 1], [1, 1, 0]])
    assert (blocked.resolution, blocked.origin) == (0.5, (1.0, -2.0))
    assert grid.world_to_cell(2.2, -1.6) == (0, 2) == blocked.world_to_cell(2.2, -1.6)
    assert grid.cell_center(1, 2) == (2.25, -1.25)
    np.testing.assert_array_equal(grid.cells_to_points([[1, 2]]), [[2.25, -1.25]])
    high = tn.CostGrid(np.array([[254, 255]]), lethal=255)
    assert high.blocked().occupied.tolist() == [[False, True]]
    assert "CostGrid(2 x 3" in repr(grid)
    # simplify_path works on the blocked grid
    path = tn.astar(tn.CostGrid(np.zeros((5, 5), np.uint8)), (0.5, 0.5), (4.5, 4.5))
    short = tn.simplify_path(path, tn.CostGrid(np.zeros((5, 5), np.uint8)).blocked())
    assert len(short) == 2


@pytest.mark.parametrize(
    "bad, word",
    [
        (np.zeros((0, 3), np.uint8), "at least one cell"),
        (np.zeros(4, np.uint8), "2-D"),
        (np.array([[1.0, 2.0]]), "integer"),
        (np.array([[True, False]]), "integer"),
        (np.array([[0, 256]]), "0..255"),
        (np.array([[-1, 0]]), "0..255"),
        ([[1, 2], [3]], "costs"),
    ],
)
def test_bad_costs(bad, word):
    with pytest.raises(tn.InvalidInputError, match=word):
        tn.CostGrid(bad)


@pytest.mark.parametrize("lethal, word", [(256, "0..255"), (-1, "0..255"), (2.5, "integer")])
def test_bad_lethal(lethal, word):
    with pytest.raises(tn.InvalidInputError, match=word):
        tn.CostGrid(np.zeros((2, 2), np.uint8), lethal=lethal)


def test_int_costs_accepted():
    grid = tn.CostGrid(np.array([[0, 255], [12, 3]], np.int64))
    assert grid.costs.dtype == np.uint8 and grid.costs.tolist() == [[0, 255], [12, 3]]


# --------------------------------------------------------------------------- errors


@pytest.fixture
def walled():
    costs = np.zeros((3, 5), np.uint8)
    costs[:, 2] = 254
    return tn.CostGrid(costs)


@pytest.mark.parametrize("backend", BACKENDS)
def test_errors(walled, backend):
    with pytest.raises(tn.NoPathError):
        tn.astar(walled, (0.5, 0.5), (4.5, 0.5), backend=backend)
    with pytest.raises(tn.OccupiedCellError, match="snap"):
        tn.astar(walled, (2.5, 0.5), (0.5, 0.5), backend=backend)
    with pytest.raises(tn.OutOfGridError, match="goal"):
        tn.astar(walled, (0.5, 0.5), (5.5, 0.5), backend=backend)
    with pytest.raises(tn.InvalidInputError, match="start"):
        tn.astar(walled, (math.nan, 0.5), (0.5, 0.5), backend=backend)
    for weight in (-1.0, math.inf, math.nan, "one", [1.0]):
        with pytest.raises(tn.InvalidInputError, match="cost_weight"):
            tn.astar(walled, (0.5, 0.5), (1.5, 0.5), cost_weight=weight, backend=backend)
    for kw in (
        {"heuristic": "octile"},
        {"heuristic": "bfs"},
        {"method": "jps"},
        {"method": "astar"},
        {"allow_corner_cutting": True},
    ):
        with pytest.raises(tn.InvalidInputError, match=next(iter(kw))):
            tn.astar(walled, (0.5, 0.5), (1.5, 0.5), backend=backend, **kw)
    with pytest.raises(tn.InvalidInputError, match="backend"):
        tn.astar(walled, (0.5, 0.5), (1.5, 0.5), backend="c")


@pytest.mark.parametrize("backend", BACKENDS)
def test_snap_moves_to_nearest_unblocked_cell(walled, backend):
    path = tn.astar(walled, (2.4, 1.5), (0.5, 0.5), snap=True, backend=backend)
    assert path.cells[0].tolist() == [1, 1]
    every = tn.CostGrid(np.full((2, 2), 254, np.uint8))
    with pytest.raises(tn.NoPathError, match="snapped"):
        tn.astar(every, (0.5, 0.5), (1.5, 1.5), snap=True, backend=backend)


def test_cost_weight_needs_a_cost_grid():
    grid = tn.OccupancyGrid(np.zeros((2, 2), bool))
    with pytest.raises(tn.InvalidInputError, match="cost_weight"):
        tn.astar(grid, (0.5, 0.5), (1.5, 1.5), cost_weight=1.0)


def test_the_core_refuses_bad_weights_itself(walled):
    """The binding's own check, behind the Python one."""
    from trinav import _core

    with pytest.raises(tn.InvalidInputError, match="cost_weight"):
        _core.cost_astar(walled._inner, (0, 0), (0, 1), -1.0)
    with pytest.raises(tn.OutOfGridError):
        _core.cost_astar(walled._inner, (0, 0), (9, 1), 1.0)


INTERRUPT = """
import time
import numpy as np
import trinav as tn
n = {n}
costs = np.full((n, n), 100, np.uint8)
costs[-3:, -3:] = 254
costs[-1, -1] = 0  # a walled-in goal: the search expands every cell it can reach
grid = tn.CostGrid(costs)
print("ready", flush=True)
try:
    tn.astar(grid, (0.5, 0.5), (n - 0.5, n - 0.5))
except KeyboardInterrupt:
    print("interrupted", time.monotonic(), flush=True)
except tn.NoPathError:
    print("finished", time.monotonic(), flush=True)
"""


def test_ctrl_c_stops_a_long_cost_search(interrupt_when_ready):
    """SIGINT half a second into a search over 16 million cells (seconds uninterrupted, the
    GIL released) raises KeyboardInterrupt out of tn.astar within a second of the signal.
    In a capped subprocess, as crash-prone cases are."""
    out, err, sent = interrupt_when_ready(INTERRUPT.format(n=4000))  # well into the search
    word, when = out.split()
    assert word == "interrupted", (out, err)
    assert float(when) - sent < 1.0, float(when) - sent
