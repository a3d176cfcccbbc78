"""A* on occupancy grids: optimality against an independent solver, Rust/Python parity,
properties, and errors; for plain A* (``method="astar"``) and jump point search
(``method="jps"``, which has no corner-cutting variant).

The independent solver builds the 8-connected move graph (no corner cutting, or corner
cutting) as a SciPy sparse matrix with a plain loop over cells and moves, and runs
``scipy.sparse.csgraph.dijkstra``; nothing of TriNav is used to build it.

Both methods return an optimal path, but not necessarily the same one of the equally short
paths, so paths are compared between methods only by cost; between the Rust and Python
backends of one method they must be identical.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import graph_brute
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

import trinav as tn
from trinav import _core
from trinav.reference import astar as reference

SQRT_2 = math.sqrt(2.0)
BACKENDS = ("rust", "python")
HEURISTICS = ("auto", "euclidean", "octile", "zero", "bfs")
METHODS = ("astar", "jps")
# (method, allow_corner_cutting): jump point search exists only without corner cutting;
# "auto" runs it without, plain A* with.
MODES = [("astar", False), ("astar", True), ("jps", False), ("auto", False), ("auto", True)]
RESOLUTIONS = (0.25, 1.0, 0.5, 0.1, 2.0, 0.3)
# Property tests are derandomized so that CI runs are reproducible.
PROPERTY = settings(
    max_examples=300,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)


# --------------------------------------------------------------------------- helpers


def move_graph(occ: np.ndarray, res: float, corner_cutting: bool) -> csr_matrix:
    """Directed move graph of the free cells, weights in m: `res` a straight move, `res`
    times sqrt(2) a diagonal one (see :func:`graph_brute.move_graph`)."""

    def step(a, b) -> float:
        return res * SQRT_2 if a[0] != b[0] and a[1] != b[1] else res

    return graph_brute.move_graph(occ, step, corner_cutting)


def random_grid(rng: np.random.Generator, max_side: int = 30) -> tn.OccupancyGrid:
    rows, cols = (int(v) for v in rng.integers(2, max_side + 1, size=2))
    density = float(rng.uniform(0.0, 0.5))
    occ = rng.random((rows, cols)) < density
    res = float(rng.choice(RESOLUTIONS))
    origin = (float(rng.uniform(-10, 10)), float(rng.uniform(-10, 10)))
    return tn.OccupancyGrid(occ, resolution=res, origin=origin)


def random_free_cell(rng: np.random.Generator, grid: tn.OccupancyGrid) -> tuple[int, int]:
    free = np.argwhere(~grid.occupied)
    r, c = free[rng.integers(len(free))]
    return int(r), int(c)


def point_in_cell(rng: np.random.Generator, grid: tn.OccupancyGrid, cell) -> tuple[float, float]:
    """A random world point well inside `cell` (not only its centre)."""
    r, c = cell
    fx, fy = rng.uniform(0.05, 0.95, size=2)
    ox, oy = grid.origin
    res = grid.resolution
    return (ox + (c + fx) * res, oy + (r + fy) * res)


def centre(grid: tn.OccupancyGrid, cell) -> tuple[float, float]:
    x, y = grid.cells_to_points([cell])[0]
    return float(x), float(y)


def grid_from_rows(rows: list[str], **kw) -> tn.OccupancyGrid:
    return tn.OccupancyGrid(np.array([[ch == "#" for ch in r] for r in rows]), **kw)


def plan(grid, start_cell, goal_cell, **kw):
    return tn.astar(grid, centre(grid, start_cell), centre(grid, goal_cell), **kw)


def min_expanded(path, method: str) -> int:
    """A lower bound on ``path.expanded``: plain A* expands every path cell; JPS expands at
    least the start, the goal and every cell where the path changes direction (the path
    between two consecutive jump points is one straight or diagonal run). For "auto", the
    method the path reports."""
    assert path.method == method or method == "auto", (path.method, method)
    if path.method == "astar":
        return len(path)
    d = np.diff(np.asarray(path.cells), axis=0)
    turns = int((d[1:] != d[:-1]).any(axis=1).sum())
    return 1 + (len(path) > 1) + turns


def outcome(fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` as ('ok', path) or ('err', type, message)."""
    try:
        return ("ok", fn(*args, **kwargs))
    except tn.TrinavError as exc:
        return ("err", type(exc), str(exc))


# --------------------------------------------------------------------------- hand-made cases


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("heuristic", HEURISTICS)
def test_open_grid_is_octile_distance(backend, heuristic, method, check_path):
    grid = tn.OccupancyGrid(np.zeros((4, 6), bool), resolution=0.5, origin=(-1.0, 2.0))
    for goal in [(3, 5), (0, 5), (3, 0), (2, 4), (0, 1)]:
        path = plan(grid, (0, 0), goal, heuristic=heuristic, method=method, backend=backend)
        dr, dc = goal
        expect = 0.5 * (max(dr, dc) - min(dr, dc) + SQRT_2 * min(dr, dc))
        assert path.cost == pytest.approx(expect, abs=1e-12)
        assert len(path) == max(dr, dc) + 1  # a shortest path here has no wasted cell
        check_path(grid, path, (0, 0), goal)


@pytest.mark.parametrize("backend", BACKENDS)
def test_corner_cutting_rule(backend, check_path):
    one_corner = grid_from_rows([".#", ".."])
    path = plan(one_corner, (0, 0), (1, 1), backend=backend)
    assert path.cost == 2.0 and len(path) == 3
    check_path(one_corner, path, (0, 0), (1, 1))
    cut = plan(one_corner, (0, 0), (1, 1), backend=backend, allow_corner_cutting=True)
    assert cut.cost == SQRT_2
    assert cut.cells.tolist() == [[0, 0], [1, 1]]
    # Never squeeze between two occupied cells, with or without corner cutting.
    pinch = grid_from_rows([".#", "#."])
    for cutting in (False, True):
        with pytest.raises(tn.NoPathError):
            plan(pinch, (0, 0), (1, 1), backend=backend, allow_corner_cutting=cutting)
    # The other diagonal orientation too, in a larger grid.
    g = grid_from_rows(["...", ".#.", "..."], resolution=0.25)
    p = plan(g, (0, 1), (1, 2), backend=backend)
    assert p.cost == pytest.approx(0.5)
    p = plan(g, (0, 1), (1, 2), backend=backend, allow_corner_cutting=True)
    assert p.cost == pytest.approx(0.25 * SQRT_2)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_wall_with_gap_and_corridor(backend, method, check_path):
    g = grid_from_rows(
        [
            ".....",
            "####.",
            ".....",
        ]
    )
    path = plan(g, (0, 0), (2, 0), backend=backend, method=method)
    # The diagonals (0,3)->(1,4) and (1,4)->(2,3) would cut the wall cell (1,3): round it.
    assert path.cost == pytest.approx(4 + 2 + 4)
    check_path(g, path, (0, 0), (2, 0))
    if method == "astar":
        cut = plan(g, (0, 0), (2, 0), backend=backend, allow_corner_cutting=True)
        assert cut.cost == pytest.approx(3 + 2 * SQRT_2 + 3)
    corridor = tn.OccupancyGrid(np.zeros((1, 9), bool), resolution=0.5)
    p = plan(corridor, (0, 8), (0, 0), backend=backend, method=method)
    assert p.cost == 4.0
    assert p.cells.tolist() == [[0, c] for c in range(8, -1, -1)]
    column = tn.OccupancyGrid(np.zeros((7, 1), bool), resolution=2.0)
    p = plan(column, (1, 0), (6, 0), backend=backend, method=method)
    assert p.cost == 10.0 and len(p) == 6
    assert p.cells.tolist() == [[r, 0] for r in range(1, 7)]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_single_cell_grid(backend, method):
    g = tn.OccupancyGrid(np.zeros((1, 1), bool), resolution=0.5, origin=(3.0, -2.0))
    p = tn.astar(g, (3.1, -1.9), (3.4, -1.6), backend=backend, method=method)
    assert p.cost == 0.0 and p.cells.tolist() == [[0, 0]]
    assert p.points.tolist() == [[3.25, -1.75]]
    assert p.expanded == 1


@pytest.mark.parametrize("backend", BACKENDS)
def test_jps_expands_only_jump_points(backend, check_path):
    """Hand-traced searches: `expanded` counts the jump points, and the runs between them
    are filled in cell by cell."""
    # A corridor: the start's scan west reaches the goal, so start and goal only.
    corridor = tn.OccupancyGrid(np.zeros((1, 9), bool), resolution=0.5)
    p = plan(corridor, (0, 8), (0, 0), method="jps", backend=backend)
    assert p.expanded == 2 and p.cost == 4.0
    assert p.cells.tolist() == [[0, c] for c in range(8, -1, -1)]
    assert plan(corridor, (0, 8), (0, 0), method="astar", backend=backend).expanded == 9
    # An open 4 x 6 grid: the start's only jump point is (3, 3), found by the diagonal
    # scan (its scan east hits the goal); then the goal.
    open_grid = tn.OccupancyGrid(np.zeros((4, 6), bool))
    p = plan(open_grid, (0, 0), (3, 5), method="jps", backend=backend)
    assert p.expanded == 3
    assert p.cells.tolist() == [[0, 0], [1, 1], [2, 2], [3, 3], [3, 4], [3, 5]]
    assert p.cost == pytest.approx(3 * SQRT_2 + 2, abs=1e-12)
    check_path(open_grid, p, (0, 0), (3, 5))
    # Around a blocked centre: the start's jump points are (0, 2) and (2, 0) (forced
    # neighbours, equal f); from whichever pops first the scan reaches the goal.
    ring = grid_from_rows(["...", ".#.", "..."])
    p = plan(ring, (0, 0), (2, 2), method="jps", backend=backend)
    assert p.expanded == 3 and p.cost == 4.0
    assert p.cells.tolist() in (
        [[0, 0], [0, 1], [0, 2], [1, 2], [2, 2]],
        [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2]],
    )
    # A goal next to the start: the start's scan east stops on it at once.
    p = plan(ring, (0, 0), (0, 1), method="jps", backend=backend)
    assert p.cells.tolist() == [[0, 0], [0, 1]] and p.expanded == 2


# --------------------------------------------------------------------------- ties


def _tie_grids():
    """Searches where many cells share one f: free grids with mirror-image shortest paths,
    and a long 3-row strip where, with the octile heuristic, every cell of every shortest
    path has the same f (d2 exceeds 2**32 there too)."""
    strip = tn.OccupancyGrid(np.zeros((3, 65600), bool))
    return [
        (tn.OccupancyGrid(np.zeros((2, 3), bool)), (0, 0), (1, 2), "euclidean"),
        (grid_from_rows(["...", ".#.", "..."]), (0, 0), (2, 2), "euclidean"),
        (tn.OccupancyGrid(np.zeros((9, 9), bool), resolution=0.5), (4, 0), (4, 8), "octile"),
        (tn.OccupancyGrid(np.zeros((9, 9), bool), resolution=0.5), (0, 0), (8, 8), "zero"),
        (strip, (1, 0), (2, 65599), "octile"),
    ]


@pytest.mark.parametrize("method", METHODS)
def test_ties_are_broken_the_same_by_both_backends(method, check_path):
    """Which of the equally short paths comes out is the open list's business (the tests do
    not pin it), but it is deterministic and the same for both backends."""
    for grid, s, t, h in _tie_grids():
        rust = plan(grid, s, t, heuristic=h, method=method, backend="rust")
        py = plan(grid, s, t, heuristic=h, method=method, backend="python")
        assert np.array_equal(rust.cells, py.cells), (grid.shape, s, t)
        assert rust.cost == py.cost and rust.expanded == py.expanded, (grid.shape, s, t)
        check_path(grid, rust, s, t)
        dr, dc = abs(t[0] - s[0]), abs(t[1] - s[1])
        free_cost = grid.resolution * (max(dr, dc) - min(dr, dc) + SQRT_2 * min(dr, dc))
        if not grid.occupied.any():
            assert rust.cost == pytest.approx(free_cost, rel=1e-12)
        again = plan(grid, s, t, heuristic=h, method=method, backend="rust")
        assert np.array_equal(again.cells, rust.cells) and again.expanded == rust.expanded


# --------------------------------------------------------------------------- exact solver


def _dijkstra_cases():
    rng = np.random.default_rng(20240601)
    for k in range(300):
        grid = random_grid(rng)
        if not (~grid.occupied).any():
            continue
        pairs = []
        for _ in range(3):
            s = random_free_cell(rng, grid)
            t = s if rng.random() < 0.05 else random_free_cell(rng, grid)
            pairs.append((s, point_in_cell(rng, grid, s), t, point_in_cell(rng, grid, t)))
        yield k, grid, pairs


DIJKSTRA_CASES = list(_dijkstra_cases())


def test_dijkstra_cases_cover_what_they_should():
    """Guard the generator: sizes, densities, resolutions and outcomes are varied."""
    assert len(DIJKSTRA_CASES) >= 290
    shapes = {g.shape for _, g, _ in DIJKSTRA_CASES}
    assert min(min(s) for s in shapes) == 2 and max(max(s) for s in shapes) == 30
    assert {g.resolution for _, g, _ in DIJKSTRA_CASES} == set(RESOLUTIONS)
    n_unreachable = 0
    for _, grid, pairs in DIJKSTRA_CASES[:100]:
        graph = move_graph(grid.occupied, grid.resolution, False)
        for s, _, t, _ in pairs:
            cols = grid.shape[1]
            d = dijkstra(graph, indices=s[0] * cols + s[1])
            n_unreachable += bool(np.isinf(d[t[0] * cols + t[1]]))
    assert 10 <= n_unreachable <= 250, n_unreachable


@pytest.mark.parametrize("method", [*METHODS, "auto"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_optimal_against_scipy_dijkstra(backend, method, check_path):
    checked = unreachable = 0
    for k, grid, pairs in DIJKSTRA_CASES:
        res, cols = grid.resolution, grid.shape[1]
        # Jump point search has no corner-cutting variant (see test_jps_rejects_corner_cutting).
        cuttings = (False, True) if k % 3 == 0 and method != "jps" else (False,)
        for cutting in cuttings:
            graph = move_graph(grid.occupied, res, cutting)
            for s, s_xy, t, t_xy in pairs:
                dist = dijkstra(graph, directed=True, indices=s[0] * cols + s[1])
                want = dist[t[0] * cols + t[1]]
                costs = {}
                for h in HEURISTICS:
                    kw = dict(
                        heuristic=h, allow_corner_cutting=cutting, method=method, backend=backend
                    )
                    if np.isinf(want):
                        with pytest.raises(tn.NoPathError):
                            tn.astar(grid, s_xy, t_xy, **kw)
                        continue
                    path = tn.astar(grid, s_xy, t_xy, **kw)
                    check_path(grid, path, s, t, allow_corner_cutting=cutting)
                    assert abs(path.cost - want) <= 1e-9 * res, (k, s, t, h, cutting)
                    assert path.expanded >= min_expanded(path, method), (k, s, t, h)
                    costs[h] = path.cost
                if np.isinf(want):
                    unreachable += 1
                else:
                    checked += 1
                    assert max(costs.values()) - min(costs.values()) <= 1e-9 * res
    assert checked > 500 and unreachable > 20


def _jps_cases():
    """Random grids up to 60 x 60 (larger than DIJKSTRA_CASES, so the jumps are long): free
    ones (the most ties), sparse and dense ones; one start and four goals each."""
    rng = np.random.default_rng(4242)
    cases = []
    for k in range(120):
        rows, cols = (int(v) for v in rng.integers(2, 61, size=2))
        density = 0.0 if k % 8 == 0 else float(rng.uniform(0.0, 0.45))
        occ = rng.random((rows, cols)) < density
        if occ.all():
            continue
        res = float(rng.choice(RESOLUTIONS))
        grid = tn.OccupancyGrid(occ, resolution=res, origin=(float(rng.uniform(-5, 5)), 0.0))
        s = random_free_cell(rng, grid)
        goals = [random_free_cell(rng, grid) for _ in range(4)]
        cases.append((k, grid, s, goals))
    return cases


JPS_CASES = _jps_cases()


@pytest.mark.parametrize("heuristic", HEURISTICS)
def test_jps_agrees_with_astar_on_random_grids(heuristic, check_path):
    """JPS finds a legal path of the same (optimal) cost as plain A*, or neither finds one.
    The paths themselves may differ, and JPS may expand more cells than A* or fewer: neither
    is asserted."""
    n_ok = n_none = 0
    for k, grid, s, goals in JPS_CASES:
        cols = grid.shape[1]
        dist = dijkstra(
            move_graph(grid.occupied, grid.resolution, False), indices=s[0] * cols + s[1]
        )
        for t in goals:
            want = dist[t[0] * cols + t[1]]
            ref = outcome(plan, grid, s, t, heuristic=heuristic)
            jps = outcome(plan, grid, s, t, heuristic=heuristic, method="jps")
            assert jps[0] == ref[0], (k, s, t, ref, jps)
            if jps[0] == "err":
                assert jps[1] is ref[1] is tn.NoPathError, (k, s, t, jps)
                assert np.isinf(want)
                n_none += 1
                continue
            n_ok += 1
            path = jps[1]
            check_path(grid, path, s, t)
            assert math.isclose(path.cost, ref[1].cost, rel_tol=1e-9, abs_tol=1e-12), (k, s, t)
            assert abs(path.cost - want) <= 1e-9 * max(want, grid.resolution), (k, s, t)
            assert path.expanded >= min_expanded(path, "jps")
    assert n_ok >= 300 and n_none >= 15, (n_ok, n_none)


def test_corner_cutting_never_longer():
    rng = np.random.default_rng(5)
    for _ in range(100):
        grid = random_grid(rng, max_side=20)
        s, t = random_free_cell(rng, grid), random_free_cell(rng, grid)
        strict = outcome(plan, grid, s, t)
        loose = outcome(plan, grid, s, t, allow_corner_cutting=True)
        if strict[0] == "ok":
            assert loose[0] == "ok"
            assert loose[1].cost <= strict[1].cost + 1e-12


# --------------------------------------------------------------------------- Rust vs Python


def _twin_cases():
    rng = np.random.default_rng(777)
    cases = []
    for k in range(100):
        if k < 10:  # empty grids: the most ties
            rows, cols = (int(v) for v in rng.integers(5, 41, size=2))
            grid = tn.OccupancyGrid(np.zeros((rows, cols), bool), float(rng.choice(RESOLUTIONS)))
        else:
            grid = random_grid(rng, max_side=40 if k % 10 == 0 else 25)
        if not (~grid.occupied).any():
            continue
        s = random_free_cell(rng, grid)
        t = random_free_cell(rng, grid)
        cases.append((k, grid, point_in_cell(rng, grid, s), point_in_cell(rng, grid, t)))
    return cases


TWIN_CASES = _twin_cases()


@pytest.mark.parametrize("method, cutting", MODES)
@pytest.mark.parametrize("heuristic", HEURISTICS)
def test_rust_and_python_twins_agree(heuristic, method, cutting):
    n_ok = n_err = 0
    for k, grid, s_xy, t_xy in TWIN_CASES:
        kw = dict(heuristic=heuristic, allow_corner_cutting=cutting, method=method)
        rust = outcome(tn.astar, grid, s_xy, t_xy, backend="rust", **kw)
        py = outcome(tn.astar, grid, s_xy, t_xy, backend="python", **kw)
        assert rust[0] == py[0], (k, rust, py)
        if rust[0] == "ok":
            n_ok += 1
            a, b = rust[1], py[1]
            assert np.array_equal(a.cells, b.cells), k
            assert a.cells.dtype == b.cells.dtype == np.int64
            assert a.cost == b.cost, (k, a.cost, b.cost)
            assert a.expanded == b.expanded, (k, a.expanded, b.expanded)
            assert np.array_equal(a.points, b.points)
        else:
            n_err += 1
            assert rust[1:] == py[1:], (k, rust, py)
    assert n_ok >= 50 and n_err >= 3, (n_ok, n_err)


def test_twins_agree_on_errors():
    g = grid_from_rows(["..#..", "###..", "....."], resolution=0.5, origin=(1.0, 1.0))
    cases = [
        ((1.25, 1.25), (3.25, 1.25), {}),  # unreachable: NoPathError
        ((2.25, 1.25), (1.25, 1.25), {}),  # occupied start
        ((1.25, 1.25), (1.75, 1.75), {}),  # occupied goal
        ((0.0, 1.25), (1.25, 1.25), {}),  # start outside
        ((1.25, 1.25), (1.25, 9.0), {}),  # goal outside
        ((2.25, 1.25), (3.25, 2.25), {"snap": True}),  # snapped start, then NoPath
        ((float("nan"), 1.25), (1.25, 1.25), {}),
        ((1.25, 1.25), (1.25, 1.25), {"heuristic": "manhattan"}),
        ((1.25, 1.25), (3.25, 1.25), {"method": "jps"}),  # unreachable
        ((2.25, 1.25), (1.25, 1.25), {"method": "jps"}),  # occupied start
        ((1.25, 1.25), (1.25, 9.0), {"method": "jps"}),  # goal outside
        ((1.25, 1.25), (1.25, 1.25), {"method": "jps", "heuristic": "manhattan"}),
        ((1.25, 1.25), (1.25, 1.25), {"method": "jps", "allow_corner_cutting": True}),
        ((1.25, 1.25), (2.25, 2.25), {"method": "dijkstra"}),
    ]
    for s, t, kw in cases:
        rust = outcome(tn.astar, g, s, t, backend="rust", **kw)
        py = outcome(tn.astar, g, s, t, backend="python", **kw)
        assert rust[0] == py[0] == "err", (s, t, rust, py)
        assert rust[1:] == py[1:], (s, t, rust, py)
    err = outcome(tn.astar, g, (1.25, 1.25), (3.25, 1.25), backend="python")
    assert err[1] is tn.NoPathError
    assert "(0, 0)" in err[2] and "(0, 4)" in err[2]


@pytest.mark.parametrize("method", METHODS)
def test_deterministic_repeat(method):
    rng = np.random.default_rng(3)
    grid = tn.OccupancyGrid(rng.random((40, 40)) < 0.2, resolution=0.25)
    free = np.argwhere(~grid.occupied)
    s, t = centre(grid, free[0]), centre(grid, free[-1])
    first = tn.astar(grid, s, t, method=method)
    for backend in BACKENDS:
        again = tn.astar(grid, s, t, method=method, backend=backend)
        assert np.array_equal(first.cells, again.cells)
        assert first.cost == again.cost and first.expanded == again.expanded


def test_searches_sharing_a_grid_from_threads():
    """A grid lends its search memory to one search at a time: searches from four threads
    at once on one grid (the GIL released), mixing methods, heuristics and unreachable
    goals, return exactly what each returns on a fresh grid."""
    rng = np.random.default_rng(11)
    occ = rng.random((120, 160)) < 0.25
    occ[:, 80] = True  # a wall with one gap, so that some goals are cut off by the next line
    occ[60, 80] = False
    occ[10:14, 150:154] = True
    occ[11:13, 151:153] = False  # a walled-in pocket: no path to it
    grid = tn.OccupancyGrid(occ)
    free = np.argwhere(~occ)
    picks = rng.choice(len(free), size=(24, 2))
    queries = [(free[a], free[b]) for a, b in picks] + [(free[0], np.array([11, 151]))]
    kinds = [("astar", "euclidean"), ("jps", "octile"), ("astar", "octile")]

    def plan(q, kind, on=grid):
        (s, t), (method, h) = q, kind
        try:
            p = tn.astar(on, centre(on, s), centre(on, t), method=method, heuristic=h)
        except tn.NoPathError:
            return None
        return p.cells.tolist(), p.cost, p.expanded

    jobs = [(q, kind) for q in queries for kind in kinds]
    # Each on a grid of its own: nothing is reused there.
    alone = [plan(q, kind, tn.OccupancyGrid(occ)) for q, kind in jobs]
    assert alone[-1] is None and sum(r is None for r in alone) < len(alone)
    with ThreadPoolExecutor(max_workers=4) as pool:
        together = list(pool.map(lambda job: plan(*job), jobs * 3))
    assert together == alone * 3


# --------------------------------------------------------------------------- the default


def numpy_openness(occ: np.ndarray) -> tuple[int, int]:
    """Free cells, and free cells with a blocked 8-neighbour (off the grid counts as free),
    by NumPy shifts: independent of both backends' counts."""
    free = ~occ
    padded = np.pad(free, 1, constant_values=True)
    rows, cols = occ.shape
    open8 = np.ones_like(free)
    for dr, dc in [(0, 0), *graph_brute.OFFSETS]:
        open8 &= padded[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
    return int(free.sum()), int((free & ~open8).sum())


def _threshold_grids():
    """Random grids, and grids built to sit one cell either side of the threshold (a quarter
    of the free cells touching a blocked one): a free grid with k isolated blocked cells."""
    rng = np.random.default_rng(31)
    grids = [
        rng.random((int(rng.integers(1, 70)), int(rng.integers(1, 70)))) < d
        for d in rng.uniform(0.0, 0.6, size=60)
    ]
    for n in (20, 33, 64):
        for k in range(1, 40):
            occ = np.zeros((n, n), bool)
            # Isolated cells on a lattice of step 3: each makes 8 free cells edge cells.
            spots = [(r, c) for r in range(1, n - 1, 3) for c in range(1, n - 1, 3)][:k]
            for r, c in spots:
                occ[r, c] = True
            grids.append(occ)
    return grids


THRESHOLD_GRIDS = _threshold_grids()


def test_auto_choice_twins_agree_around_the_threshold():
    """Both backends count the same statistic as an independent NumPy count and make the
    same choice, on grids on both sides of the threshold and exactly on it."""
    sides = set()
    for occ in THRESHOLD_GRIDS:
        grid = tn.OccupancyGrid(occ)
        free, edge = numpy_openness(occ)
        assert grid._inner.openness() == (free, edge)
        assert reference.openness(occ.tolist()) == (free, edge)
        cluttered = free > 0 and 4 * edge >= free
        sides.add((cluttered, 4 * edge == free))
        for h, m, cut in [
            ("auto", "auto", False),
            ("auto", "auto", True),
            ("euclidean", "auto", False),
            ("auto", "astar", False),
            ("zero", "jps", False),
        ]:
            rust = _core.search_choice(grid._inner, h, cut, m)
            assert rust == reference.resolve(occ.tolist(), h, m, cut)
            want_h = ("bfs" if cluttered else "octile") if h == "auto" else h
            want_m = ("astar" if cut else "jps") if m == "auto" else m
            assert rust == (want_h, want_m), (occ.shape, free, edge, h, m, cut)
    # Open, cluttered and exactly-on-the-threshold grids were all seen.
    assert {(False, False), (True, False), (True, True)} <= sides


@pytest.mark.parametrize("backend", BACKENDS)
def test_default_call_is_the_auto_choice(backend, check_path):
    """The default is heuristic="auto", method="auto"; the path says what ran; open grids
    get octile jump point search, cluttered ones the bfs bound, corner cutting plain A*;
    naming a search still runs exactly that one."""
    open_grid = tn.OccupancyGrid(np.zeros((30, 40), bool), resolution=0.5)
    occ = np.zeros((31, 41), bool)
    occ[1::2, 1::2] = True  # pillars: every free cell touches one
    pillars = tn.OccupancyGrid(occ, resolution=0.5)
    for grid, want in [(open_grid, ("octile", "jps")), (pillars, ("bfs", "jps"))]:
        rows, cols = grid.shape
        ends = (0, 0), (rows - 1, cols - 1)
        default = plan(grid, *ends, backend=backend)
        explicit = plan(grid, *ends, heuristic="auto", method="auto", backend=backend)
        assert (default.heuristic, default.method) == want
        assert np.array_equal(default.cells, explicit.cells) and default.cost == explicit.cost
        check_path(grid, default, *ends)
        named = plan(grid, *ends, heuristic=want[0], method=want[1], backend=backend)
        assert np.array_equal(named.cells, default.cells) and named.expanded == default.expanded
        cut = plan(grid, *ends, allow_corner_cutting=True, backend=backend)
        assert (cut.heuristic, cut.method) == (want[0], "astar")
        euclid = plan(grid, *ends, heuristic="euclidean", method="astar", backend=backend)
        assert (euclid.heuristic, euclid.method) == ("euclidean", "astar")
        assert euclid.cost == default.cost


# --------------------------------------------------------------------------- properties


@st.composite
def grid_and_cells(draw, max_side=12):
    rows = draw(st.integers(1, max_side))
    cols = draw(st.integers(1, max_side))
    occ = draw(hnp.arrays(np.bool_, (rows, cols)))
    start = (draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1)))
    goal = (draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1)))
    occ[start] = False
    occ[goal] = False
    res = draw(st.sampled_from(RESOLUTIONS))
    origin = (
        draw(st.floats(-100, 100, allow_nan=False)),
        draw(st.floats(-100, 100, allow_nan=False)),
    )
    return tn.OccupancyGrid(occ, resolution=res, origin=origin), start, goal


@pytest.mark.parametrize("method, cutting", MODES)
@PROPERTY
@given(
    case=grid_and_cells(),
    backend=st.sampled_from(BACKENDS),
    heuristic=st.sampled_from(HEURISTICS),
)
def test_property_path_is_legal(case, backend, heuristic, method, cutting, check_path):
    grid, s, t = case
    kw = dict(heuristic=heuristic, allow_corner_cutting=cutting, method=method, backend=backend)
    res = outcome(plan, grid, s, t, **kw)
    cols = grid.shape[1]
    dist = dijkstra(move_graph(grid.occupied, grid.resolution, cutting), indices=s[0] * cols + s[1])
    want = dist[t[0] * cols + t[1]]
    if res[0] == "err":
        assert res[1] is tn.NoPathError, res
        assert np.isinf(want)
        return
    path = res[1]
    check_path(grid, path, s, t, allow_corner_cutting=cutting)
    assert abs(path.cost - want) <= 1e-9 * grid.resolution
    assert np.array_equal(path.points, grid.cells_to_points(path.cells))
    assert path.length == pytest.approx(path.cost, rel=1e-12, abs=1e-12)
    assert len(path) == len(path.cells) == len(path.points)
    assert path.expanded >= min_expanded(path, method)


@pytest.mark.parametrize("method", METHODS)
@PROPERTY
@given(case=grid_and_cells(), backend=st.sampled_from(BACKENDS))
def test_property_start_equals_goal(case, backend, method):
    grid, s, _ = case
    path = plan(grid, s, s, method=method, backend=backend)
    assert len(path) == 1 and path.cost == 0.0
    assert path.cells.tolist() == [list(s)]
    assert path.cells.shape == (1, 2) and path.points.shape == (1, 2)
    np.testing.assert_array_equal(path.points, grid.cells_to_points([s]))
    assert path.expanded == 1


@pytest.mark.parametrize("method, cutting", MODES)
@PROPERTY
@given(case=grid_and_cells(), backend=st.sampled_from(BACKENDS))
def test_property_cost_is_symmetric(case, backend, method, cutting):
    grid, s, t = case
    kw = dict(backend=backend, allow_corner_cutting=cutting, method=method)
    there = outcome(plan, grid, s, t, **kw)
    back = outcome(plan, grid, t, s, **kw)
    assert there[0] == back[0]
    if there[0] == "ok":
        assert abs(there[1].cost - back[1].cost) <= 1e-9 * grid.resolution


@pytest.mark.parametrize("method", METHODS)
@PROPERTY
@given(case=grid_and_cells(), shift=st.tuples(st.floats(-50, 50), st.floats(-50, 50)))
def test_property_origin_changes_nothing_but_points(case, shift, method):
    grid, s, t = case
    moved = tn.OccupancyGrid(
        grid.occupied,
        resolution=grid.resolution,
        origin=(grid.origin[0] + shift[0], grid.origin[1] + shift[1]),
    )
    a, b = outcome(plan, grid, s, t, method=method), outcome(plan, moved, s, t, method=method)
    assert a[0] == b[0]
    if a[0] == "ok":
        assert np.array_equal(a[1].cells, b[1].cells)
        assert a[1].cost == b[1].cost and a[1].expanded == b[1].expanded


@pytest.mark.parametrize("method", METHODS)
@PROPERTY
@given(case=grid_and_cells(), data=st.data())
def test_property_freeing_a_cell_never_lengthens(case, data, method):
    grid, s, t = case
    occupied = np.argwhere(grid.occupied)
    assume(len(occupied) > 0)
    r, c = occupied[data.draw(st.integers(0, len(occupied) - 1))]
    occ = grid.occupied.copy()
    occ[r, c] = False
    freer = tn.OccupancyGrid(occ, resolution=grid.resolution, origin=grid.origin)
    before = outcome(plan, grid, s, t, method=method)
    after = outcome(plan, freer, s, t, method=method)
    if before[0] == "ok":
        assert after[0] == "ok"
        assert after[1].cost <= before[1].cost + 1e-9 * grid.resolution


@pytest.mark.parametrize("method", METHODS)
@PROPERTY
@given(case=grid_and_cells(), data=st.data())
def test_property_any_point_in_cell_plans_the_same(case, data, method):
    grid, s, t = case
    res = grid.resolution
    ox, oy = grid.origin
    fx, fy, gx, gy = (data.draw(st.floats(0.01, 0.99)) for _ in range(4))
    s_xy = (ox + (s[1] + fx) * res, oy + (s[0] + fy) * res)
    t_xy = (ox + (t[1] + gx) * res, oy + (t[0] + gy) * res)
    assert grid.world_to_cell(*s_xy) == s
    a = outcome(plan, grid, s, t, method=method)
    b = outcome(tn.astar, grid, s_xy, t_xy, method=method)
    assert a[0] == b[0]
    if a[0] == "ok":
        assert np.array_equal(a[1].cells, b[1].cells) and a[1].cost == b[1].cost


# --------------------------------------------------------------------------- errors


@pytest.fixture
def small_grid():
    #   row 0: . . # .
    #   row 1: . # # .
    #   row 2: . . . .
    return grid_from_rows(["..#.", ".##.", "...."], resolution=0.5, origin=(-1.0, 2.0))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["start", "goal"])
@pytest.mark.parametrize(
    "point",
    [(-1.01, 2.25), (1.0, 2.25), (5.0, 2.25), (-0.75, 1.99), (-0.75, 3.5), (-50.0, 80.0)],
)
def test_out_of_grid(small_grid, backend, which, point):
    inside = (-0.75, 2.25)
    s, t = (point, inside) if which == "start" else (inside, point)
    with pytest.raises(tn.OutOfGridError) as info:
        tn.astar(small_grid, s, t, backend=backend)
    msg = str(info.value)
    assert which in msg
    assert f"({float(point[0])}, {float(point[1])})" in msg, msg
    assert isinstance(info.value, tn.InvalidInputError)
    assert isinstance(info.value, ValueError) and isinstance(info.value, tn.TrinavError)
    # The outside also stays outside with snap=True.
    with pytest.raises(tn.OutOfGridError):
        tn.astar(small_grid, s, t, backend=backend, snap=True)


@pytest.mark.parametrize("backend", BACKENDS)
def test_grid_edges_are_half_open(small_grid, backend):
    # xmin and ymin belong to the grid; the lower-left corner is cell (0, 0).
    p = tn.astar(small_grid, (-1.0, 2.0), (-0.5, 2.0), backend=backend)
    assert p.cells.tolist() == [[0, 0], [0, 1]]
    # Just inside the far corner is cell (2, 3).
    p = tn.astar(small_grid, (0.9999, 3.4999), (0.9999, 3.4999), backend=backend)
    assert p.cells.tolist() == [[2, 3]]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["start", "goal"])
def test_occupied_endpoint(small_grid, backend, which):
    blocked, free = (0.1, 2.7), (-0.75, 3.25)  # cell (1, 2) is occupied; (2, 0) is free
    s, t = (blocked, free) if which == "start" else (free, blocked)
    with pytest.raises(tn.OccupiedCellError) as info:
        tn.astar(small_grid, s, t, backend=backend)
    msg = str(info.value)
    assert which in msg and "(1, 2)" in msg and "snap" in msg
    assert isinstance(info.value, tn.InvalidInputError)


def _brute_force_nearest_free(grid, x, y):
    free = np.argwhere(~grid.occupied)  # row-major: lowest row, then col first
    pts = grid.cells_to_points(free)
    d2 = (pts[:, 0] - x) * (pts[:, 0] - x) + (pts[:, 1] - y) * (pts[:, 1] - y)
    return tuple(int(v) for v in free[np.argmin(d2)])  # argmin: first of the ties


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_snap_moves_to_nearest_free_cell(backend, method, check_path):
    rng = np.random.default_rng(99)
    n_snapped = 0
    for _ in range(60):
        grid = random_grid(rng, max_side=15)
        occupied, free = np.argwhere(grid.occupied), np.argwhere(~grid.occupied)
        if len(occupied) == 0 or len(free) == 0:
            continue
        bad = tuple(occupied[rng.integers(len(occupied))])
        good = random_free_cell(rng, grid)
        bad_xy = point_in_cell(rng, grid, bad)
        want = _brute_force_nearest_free(grid, *bad_xy)
        with pytest.raises(tn.OccupiedCellError):
            tn.astar(grid, bad_xy, centre(grid, good), method=method, backend=backend)
        for as_start in (True, False):
            s, t = (bad_xy, centre(grid, good)) if as_start else (centre(grid, good), bad_xy)
            res = outcome(tn.astar, grid, s, t, snap=True, method=method, backend=backend)
            ref = outcome(plan, grid, *((want, good) if as_start else (good, want)), method=method)
            assert res[0] == ref[0]
            if res[0] == "err":
                assert res[1] is tn.NoPathError
                continue
            n_snapped += 1
            path = res[1]
            snapped = tuple(path.cells[0] if as_start else path.cells[-1])
            assert snapped == want
            check_path(grid, path, *((want, good) if as_start else (good, want)))
            assert path.cost == ref[1].cost
    assert n_snapped > 30


@pytest.mark.parametrize("backend", BACKENDS)
def test_snap_ties_and_no_op(backend):
    # Centre cell blocked; its four edge neighbours are equally near: lowest (row, col) wins.
    g = grid_from_rows(["...", ".#.", "..."])
    p = tn.astar(g, (1.5, 1.5), (0.5, 2.5), snap=True, backend=backend)
    assert p.cells[0].tolist() == [0, 1]
    # A free start is not moved by snap.
    a = tn.astar(g, (0.5, 0.5), (2.5, 2.5), snap=True, backend=backend)
    b = tn.astar(g, (0.5, 0.5), (2.5, 2.5), backend=backend)
    assert np.array_equal(a.cells, b.cells) and a.cost == b.cost


@pytest.mark.parametrize("backend", BACKENDS)
def test_all_blocked_grid(backend):
    g = tn.OccupancyGrid(np.ones((3, 4), bool))
    with pytest.raises(tn.OccupiedCellError):
        tn.astar(g, (0.5, 0.5), (3.5, 2.5), backend=backend)
    with pytest.raises(tn.NoPathError, match="no free cell"):
        tn.astar(g, (0.5, 0.5), (3.5, 2.5), snap=True, backend=backend)


@pytest.mark.parametrize("backend", BACKENDS)
def test_walled_off_goal(backend):
    g = grid_from_rows(["..#..", "..#..", "..#.."])
    with pytest.raises(tn.NoPathError) as info:
        tn.astar(g, (0.5, 0.5), (4.5, 2.5), backend=backend)
    assert "(0, 0)" in str(info.value) and "(2, 4)" in str(info.value)
    assert not isinstance(info.value, ValueError)
    # A pinhole diagonal does not open it, even with corner cutting.
    g = grid_from_rows(["..#..", "..#..", "...#."])
    with pytest.raises(tn.NoPathError):
        tn.astar(g, (0.5, 0.5), (4.5, 2.5), backend=backend, allow_corner_cutting=True)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("which", ["start", "goal"])
@pytest.mark.parametrize(
    "bad, word",
    [
        ((float("nan"), 0.5), "nan"),
        ((0.5, float("nan")), "nan"),
        ((float("inf"), 0.5), "inf"),
        ((0.5, -float("inf")), "inf"),
        (np.array([np.nan, np.inf]), "nan"),
    ],
)
def test_non_finite_endpoint(backend, which, bad, word):
    g = tn.OccupancyGrid(np.zeros((3, 3), bool))
    s, t = (bad, (0.5, 0.5)) if which == "start" else ((0.5, 0.5), bad)
    with pytest.raises(tn.InvalidInputError) as info:
        tn.astar(g, s, t, backend=backend)
    assert not isinstance(info.value, tn.OutOfGridError)
    msg = str(info.value).lower()
    assert word in msg and which in msg, msg


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("bad", [(1.0, 2.0, 3.0), (1.0,), "ab", None, [[0.5, 0.5]]])
def test_malformed_endpoint(backend, bad):
    g = tn.OccupancyGrid(np.zeros((3, 3), bool))
    with pytest.raises(tn.InvalidInputError, match="start"):
        tn.astar(g, bad, (0.5, 0.5), backend=backend)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("heuristic", ["manhattan", "Euclidean", "", "octile ", None, 3])
def test_bad_heuristic(backend, heuristic, method):
    g = tn.OccupancyGrid(np.zeros((3, 3), bool))
    with pytest.raises(tn.InvalidInputError, match="heuristic") as info:
        tn.astar(g, (0.5, 0.5), (2.5, 2.5), heuristic=heuristic, method=method, backend=backend)
    assert repr(heuristic) in str(info.value)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", ["JPS", "Jps", "a*", "A*", "", "jps ", "dijkstra", None, 3])
def test_bad_method(backend, method):
    g = tn.OccupancyGrid(np.zeros((3, 3), bool))
    with pytest.raises(tn.InvalidInputError, match="method") as info:
        tn.astar(g, (0.5, 0.5), (2.5, 2.5), method=method, backend=backend)
    assert repr(method) in str(info.value)
    assert not isinstance(info.value, (tn.OutOfGridError, tn.OccupiedCellError))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("heuristic", HEURISTICS)
def test_jps_rejects_corner_cutting(backend, heuristic):
    """JPS's pruning assumes no corner cutting: asking for both is an input error, whatever
    the endpoints (even start == goal, or an unreachable goal), never a silent fallback."""
    g = grid_from_rows(["..#..", "..#..", "...#."], resolution=0.5)
    cases = [
        ((0.25, 0.25), (0.75, 1.25), "ok"),  # reachable
        ((0.25, 0.25), (0.25, 0.25), "ok"),  # start == goal
        ((0.25, 0.25), (2.25, 0.25), "err"),  # walled off (the pinhole is no way through)
    ]
    for s, t, expect in cases:
        kw = dict(heuristic=heuristic, backend=backend)
        with pytest.raises(tn.InvalidInputError, match=r"corner[ _]cutting") as info:
            tn.astar(g, s, t, method="jps", allow_corner_cutting=True, **kw)
        assert type(info.value) is tn.InvalidInputError
        assert "jump point" in str(info.value)
        # The same request without corner cutting, or by plain A*, is searched.
        for other in (dict(method="jps"), dict(allow_corner_cutting=True)):
            res = outcome(tn.astar, g, s, t, **other, **kw)
            assert res[0] == expect, (s, t, other, res)
            assert res[0] == "ok" or res[1] is tn.NoPathError


@pytest.mark.parametrize("backend", ["cuda", "Rust", "", "numpy", None])
def test_bad_backend(backend):
    g = tn.OccupancyGrid(np.zeros((3, 3), bool))
    with pytest.raises(tn.InvalidInputError, match="backend") as info:
        tn.astar(g, (0.5, 0.5), (2.5, 2.5), backend=backend)
    assert repr(backend) in str(info.value)


@pytest.mark.parametrize(
    "not_a_grid",
    [
        np.zeros((3, 3), bool),
        [[False, False], [False, False]],
        None,
        _core.OccupancyGrid(np.zeros((2, 2), bool), 1.0, (0.0, 0.0)),
    ],
    ids=["ndarray", "list", "None", "core-grid"],
)
@pytest.mark.parametrize("backend", BACKENDS)
def test_wrong_grid_type(not_a_grid, backend):
    with pytest.raises(tn.InvalidInputError, match="OccupancyGrid") as info:
        tn.astar(not_a_grid, (0.5, 0.5), (1.5, 1.5), backend=backend)
    assert type(not_a_grid).__name__ in str(info.value)


def test_error_hierarchy():
    for cls in (tn.OutOfGridError, tn.OccupiedCellError):
        assert issubclass(cls, tn.InvalidInputError)
    assert issubclass(tn.InvalidInputError, ValueError)
    assert issubclass(tn.InvalidInputError, tn.TrinavError)
    assert issubclass(tn.NoPathError, tn.TrinavError)
    assert not issubclass(tn.NoPathError, ValueError)


def test_path_arrays():
    g = tn.OccupancyGrid(np.zeros((5, 5), bool), resolution=0.25, origin=(1.0, -1.0))
    p = tn.astar(g, (1.1, -0.9), (2.2, 0.2), method="astar")
    assert p.cells.dtype == np.int64 and p.points.dtype == np.float64
    assert isinstance(p.cost, float) and isinstance(p.expanded, int)
    assert p.points[0].tolist() == [1.125, -0.875]
    assert p.points[-1].tolist() == [2.125, 0.125]
    assert p.expanded >= len(p) == 5


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ["allow_corner_cutting", "snap"])
@pytest.mark.parametrize("bad", ["no", "False", 0.5, 1, None, [True]])
def test_flags_must_be_bools(backend, name, bad):
    g = tn.OccupancyGrid(np.zeros((3, 3), bool))
    with pytest.raises(tn.InvalidInputError, match=name):
        tn.astar(g, (0.5, 0.5), (2.5, 2.5), backend=backend, **{name: bad})
    assert tn.astar(g, (0.5, 0.5), (2.5, 2.5), backend=backend, **{name: np.bool_(True)})


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ["heuristic", "method", "backend"])
def test_option_names_must_be_strings(backend, name):
    """An array or a list is refused with the usual error, not an ambiguous-truth crash."""
    g = tn.OccupancyGrid(np.zeros((3, 3), bool))
    for bad in (np.array(["auto", "jps"]), ["auto"], b"auto"):
        kw = {"backend": backend, name: bad}
        with pytest.raises(tn.InvalidInputError, match=name):
            tn.astar(g, (0.5, 0.5), (2.5, 2.5), **kw)


def test_path_cost_checks_its_arguments():
    assert tn.planning.astar.path_cost([[0, 0], [1, 1], [1, 2]], 0.5) == pytest.approx(
        0.5 * (SQRT_2 + 1)
    )
    assert tn.planning.astar.path_cost(np.zeros((0, 2), np.int64), 1.0) == 0.0
    for cells, res in [([[0.5, 0]], 1.0), ([0, 1, 2], 1.0), ([[0, 0]], 0.0), ([[0, 0]], "x")]:
        with pytest.raises(tn.InvalidInputError):
            tn.planning.astar.path_cost(cells, res)


INTERRUPT = """
import sys, time
import numpy as np
import trinav as tn
n = {n}
occ = np.random.default_rng(3).random((n, n)) < {density}
occ[:2, :2] = False
occ[-3:, -3:] = True
occ[-1, -1] = False  # a walled-in goal: the search visits every cell it can reach
grid = tn.OccupancyGrid(occ)
print("ready", flush=True)
try:
    tn.astar(grid, (0.5, 0.5), (n - 0.5, n - 0.5), heuristic="zero", method={method!r})
except KeyboardInterrupt:
    print("interrupted", time.monotonic(), flush=True)
except tn.NoPathError:
    print("finished", time.monotonic(), flush=True)
"""


@pytest.mark.parametrize("method, density", [("astar", 0.0), ("jps", 0.3)])
def test_ctrl_c_stops_a_long_search(method, density, interrupt_when_ready):
    """SIGINT half a second into a search that runs 10 s to 15 s uninterrupted (Dijkstra
    over 36 million cells, the GIL released) raises KeyboardInterrupt out of tn.astar
    within a second of the signal. In a capped subprocess, as crash-prone cases are."""
    code = INTERRUPT.format(n=6000, density=density, method=method)
    out, err, sent = interrupt_when_ready(code)  # well into the search
    word, when = out.split()
    assert word == "interrupted", (out, err)
    assert float(when) - sent < 1.0, float(when) - sent
