"""tn.simplify_path and tn.segment_is_free: collision-aware RDP on A* paths, checked against an
exact rational supercover test, exact world geometry, and the pure-Python twin."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

import trinav as tn
from trinav.reference import simplify as reference

HALF = Fraction(1, 2)


# --- an independent exact supercover -------------------------------------------------------------


def segment_touches_cell(a, b, cell) -> bool:
    """Whether the closed segment between the centres of cells `a` and `b` meets the closed
    square of `cell` (cell-index coordinates: centres on integers, squares of side 1).
    Exact Liang-Barsky clipping in rationals."""
    t_lo, t_hi = Fraction(0), Fraction(1)
    for axis in (0, 1):
        p0, d = Fraction(a[axis]), Fraction(b[axis] - a[axis])
        lo, hi = cell[axis] - HALF, cell[axis] + HALF
        if d == 0:
            if not lo <= p0 <= hi:
                return False
            continue
        t1, t2 = (lo - p0) / d, (hi - p0) / d
        t_lo, t_hi = max(t_lo, min(t1, t2)), min(t_hi, max(t1, t2))
    return t_lo <= t_hi


def supercover(a, b) -> set[tuple[int, int]]:
    """Every cell whose closed square the closed segment a-b touches."""
    rows = range(min(a[0], b[0]) - 1, max(a[0], b[0]) + 2)
    cols = range(min(a[1], b[1]) - 1, max(a[1], b[1]) + 2)
    return {(r, c) for r in rows for c in cols if segment_touches_cell(a, b, (r, c))}


def expected_segment_free(occ: np.ndarray, a, b) -> bool:
    rows, cols = occ.shape
    inside = all(0 <= p[0] < rows and 0 <= p[1] < cols for p in (a, b))
    return inside and all(
        0 <= r < rows and 0 <= c < cols and not occ[r, c] for r, c in supercover(a, b)
    )


def test_supercover_checker_itself():
    assert supercover((0, 0), (0, 0)) == {(0, 0)}
    assert supercover((0, 0), (0, 3)) == {(0, 0), (0, 1), (0, 2), (0, 3)}
    # A diagonal passes exactly through the corners: the side cells touch it.
    assert supercover((0, 0), (1, 1)) == {(0, 0), (0, 1), (1, 0), (1, 1)}
    # Its midpoint (row 1, col 1.5) lies on the edge between cells (1, 1) and (1, 2).
    assert supercover((0, 0), (2, 3)) == {(0, 0), (0, 1), (1, 1), (1, 2), (2, 2), (2, 3)}


# --- segment_is_free -----------------------------------------------------------------------------


@settings(max_examples=80, deadline=None)
@given(
    st.tuples(st.integers(0, 11), st.integers(0, 11)),
    st.tuples(st.integers(0, 11), st.integers(0, 11)),
)
def test_segment_is_free_sees_exactly_the_supercover(a, b):
    """One occupied probe cell at a time around the segment's bounding box: the segment is
    blocked exactly when the probe is in the exact supercover."""
    cover = supercover(a, b)
    rows = range(max(0, min(a[0], b[0]) - 1), min(12, max(a[0], b[0]) + 2))
    cols = range(max(0, min(a[1], b[1]) - 1), min(12, max(a[1], b[1]) + 2))
    occ = np.zeros((12, 12), bool)
    assert tn.segment_is_free(tn.OccupancyGrid(occ), a, b)
    for r in rows:
        for c in cols:
            occ[r, c] = True
            grid = tn.OccupancyGrid(occ)
            want = (r, c) not in cover
            assert tn.segment_is_free(grid, a, b) == want, (a, b, (r, c))
            assert tn.segment_is_free(grid, b, a) == want, (b, a, (r, c))
            occ[r, c] = False


@pytest.mark.parametrize("seed", range(10))
def test_segment_is_free_random_grids(seed):
    rng = np.random.default_rng(seed)
    rows, cols = (int(v) for v in rng.integers(1, 25, size=2))
    occ = rng.random((rows, cols)) < rng.uniform(0.0, 0.3)
    grid = tn.OccupancyGrid(occ, resolution=0.25)
    free_count = 0
    for _ in range(150):
        a = (int(rng.integers(rows)), int(rng.integers(cols)))
        b = (int(rng.integers(rows)), int(rng.integers(cols)))
        want = expected_segment_free(occ, a, b)
        free_count += want
        assert tn.segment_is_free(grid, a, b) == want, (a, b)
        assert reference.segment_is_free(occ.tolist(), a, b) == want, (a, b)
    # Out-of-grid endpoints are never free.
    assert not tn.segment_is_free(grid, (0, 0), (rows, 0))
    assert not tn.segment_is_free(grid, (0, cols), (0, 0))


def test_segment_is_free_hand_cases():
    g = tn.OccupancyGrid([[0, 1], [0, 0]])
    assert not tn.segment_is_free(g, (0, 0), (1, 1))  # side cell (0, 1) touches the corner
    assert tn.segment_is_free(g, (0, 0), (1, 0))
    assert not tn.segment_is_free(g, (0, 1), (0, 1))  # an occupied end
    g = tn.OccupancyGrid([[0, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 0]])
    assert not tn.segment_is_free(g, (0, 0), (2, 3))
    assert tn.segment_is_free(g, (0, 0), (0, 3))
    assert tn.segment_is_free(g, (2, 0), (1, 3)) is False  # passes through (1, 2)
    assert tn.segment_is_free(g, (2, 0), (2, 3)) is True


# --- simplify_path on A* paths -------------------------------------------------------------------


def plan(grid, a, b):
    return tn.astar(grid, grid.cell_center(*a), grid.cell_center(*b))


def pick_reachable(occ, rng):
    """Two free cells in the same 4-connected component (hence connected for A*), or None."""
    labels, n = ndimage.label(~occ)
    if n == 0:
        return None
    sizes = np.bincount(labels.ravel())[1:]
    comp = int(np.argmax(sizes)) + 1
    cells = np.argwhere(labels == comp)
    i, j = rng.integers(len(cells), size=2)
    return tuple(int(v) for v in cells[i]), tuple(int(v) for v in cells[j])


def polyline_length(points):
    return float(np.hypot(*np.diff(points, axis=0).T).sum())


def subsequence_indices(sub, full):
    """Indices of `sub`'s rows in `full`, strictly increasing, or None if not a subsequence."""
    out, k = [], 0
    for row in sub:
        while k < len(full) and not np.array_equal(full[k], row):
            k += 1
        if k == len(full):
            return None
        out.append(k)
        k += 1
    return out


def check_simplified(path, short, grid, epsilon):
    cells, kept = path.cells, short.cells
    assert kept.dtype == np.int64 and kept.shape[1] == 2
    np.testing.assert_array_equal(kept[0], cells[0])
    np.testing.assert_array_equal(kept[-1], cells[-1])
    np.testing.assert_array_equal(short.points[0], path.points[0])
    np.testing.assert_array_equal(short.points[-1], path.points[-1])
    idx = subsequence_indices(kept, cells)
    assert idx is not None and idx[0] == 0 and idx[-1] == len(cells) - 1
    np.testing.assert_allclose(short.points, grid.cells_to_points(kept), atol=1e-12)
    assert short.cost == pytest.approx(polyline_length(short.points), abs=1e-9)
    assert short.cost <= path.cost + 1e-9
    assert short.expanded == path.expanded
    for (i, j), (a, b) in zip(zip(idx, idx[1:]), zip(kept, kept[1:])):
        assert tn.segment_is_free(grid, tuple(a), tuple(b)), (a, b)
        # Every dropped cell lies within epsilon of its chord's line.
        if epsilon is not None and j > i + 1:
            d = (b - a).astype(float)
            e = (cells[i + 1 : j] - a).astype(float)
            n = math.hypot(*d)
            dev = np.abs(d[1] * e[:, 0] - d[0] * e[:, 1]) / n if n else np.hypot(*e.T)
            assert dev.max() * grid.resolution <= epsilon + 1e-9
    return idx


@st.composite
def world_plans(draw):
    w = draw(st.floats(3.0, 9.0))
    h = draw(st.floats(3.0, 9.0))
    n = draw(st.integers(0, 10))
    circles = [
        [draw(st.floats(0.0, w)), draw(st.floats(0.0, h)), draw(st.floats(0.05, 1.2))]
        for _ in range(n)
    ]
    res = draw(st.sampled_from([0.1, 0.2, 0.25, 0.3]))
    infl = draw(st.sampled_from([0.0, 0.15, 0.3, 0.45]))
    seed = draw(st.integers(0, 2**32 - 1))
    eps = draw(st.one_of(st.none(), st.floats(0.0, 2.0)))
    return tn.World(np.array(circles).reshape(-1, 3), bounds=(0.0, w, 0.0, h)), res, infl, seed, eps


@settings(max_examples=120, deadline=None)
@given(world_plans())
def test_simplified_world_paths_are_safe_and_shorter(case):
    world, res, infl, seed, eps = case
    grid = tn.OccupancyGrid.from_world(world, resolution=res, inflation=infl)
    ends = pick_reachable(grid.occupied, np.random.default_rng(seed))
    if ends is None:
        return
    path = plan(grid, *ends)
    for backend in ("rust", "python"):
        short = tn.simplify_path(path, grid, epsilon=eps, backend=backend)
        check_simplified(path, short, grid, eps)
        # Exact geometry: the robot disk of radius `inflation` is collision-free along every
        # simplified segment, not just at the cell centres.
        pts = short.points
        for a, b in zip(pts, pts[1:]):
            k = int(math.ceil(math.dist(a, b) / (res / 16.0))) + 2
            t = np.linspace(0.0, 1.0, k)[:, None]
            d = world.distance(a + t * (b - a))
            assert d.min() >= infl - 1e-9, f"segment {a}-{b} has clearance {d.min()} < {infl}"


@pytest.mark.parametrize("seed", range(8))
def test_simplify_cluttered_world(seed):
    rng = np.random.default_rng(seed)
    circles = np.column_stack(
        [rng.uniform(0, 20, 45), rng.uniform(0, 14, 45), rng.uniform(0.1, 1.0, 45)]
    )
    world = tn.World(circles, bounds=(0.0, 20.0, 0.0, 14.0))
    grid = tn.OccupancyGrid.from_world(world, resolution=0.25, inflation=0.3)
    a, b = pick_reachable(grid.occupied, rng)
    path = plan(grid, a, b)
    prev = None
    for eps in (0.0, 0.1, 0.3, 1.0, None):
        short = tn.simplify_path(path, grid, epsilon=eps)
        idx = check_simplified(path, short, grid, eps)
        if prev is not None:
            assert set(idx) <= prev  # a larger epsilon keeps a subset
        prev = set(idx)
        for p, q in zip(short.points, short.points[1:]):
            t = np.linspace(0.0, 1.0, int(math.dist(p, q) / 0.01) + 2)[:, None]
            assert world.distance(p + t * (q - p)).min() >= 0.3 - 1e-9
    if len(path) > 2:
        assert len(prev) < len(path)  # the unbounded version does shortcut something here


def turning_points(cells):
    steps = np.diff(cells, axis=0)
    return {0, len(cells) - 1} | {
        k + 1 for k in range(len(steps) - 1) if not np.array_equal(steps[k], steps[k + 1])
    }


@pytest.mark.parametrize("seed", range(12))
def test_zero_epsilon_keeps_exactly_the_corners_of_astar_paths(seed):
    rng = np.random.default_rng(1000 + seed)
    rows, cols = (int(v) for v in rng.integers(4, 35, size=2))
    occ = rng.random((rows, cols)) < rng.uniform(0.0, 0.35)
    grid = tn.OccupancyGrid(occ, resolution=0.5)
    ends = pick_reachable(occ, rng)
    if ends is None:
        pytest.skip("no free cell")
    path = plan(grid, *ends)
    for backend in ("rust", "python"):
        short = tn.simplify_path(path, grid, epsilon=0.0, backend=backend)
        idx = check_simplified(path, short, grid, 0.0)
        assert set(idx) == turning_points(path.cells)


def test_staircase_and_straight_lines():
    grid = tn.OccupancyGrid(np.zeros((10, 10), bool), resolution=0.5)
    stairs = np.array([(k // 2, (k + 1) // 2) for k in range(13)])  # (0,0),(0,1),(1,1).. (6,6)
    path = tn.Path(grid.cells_to_points(stairs), 0.5 * 12, stairs)
    for backend in ("rust", "python"):
        every = tn.simplify_path(path, grid, epsilon=0.0, backend=backend)
        np.testing.assert_array_equal(every.cells, stairs)
        # The outer stair corners lie res / sqrt 2 = 0.354 m from the diagonal chord.
        tight = tn.simplify_path(path, grid, epsilon=0.35, backend=backend)
        assert len(tight) > 2
        check_simplified(path, tight, grid, 0.35)
        loose = tn.simplify_path(path, grid, epsilon=0.36, backend=backend)
        np.testing.assert_array_equal(loose.cells, stairs[[0, -1]])
        free = tn.simplify_path(path, grid, backend=backend)
        np.testing.assert_array_equal(free.cells, stairs[[0, -1]])
        assert free.cost == pytest.approx(0.5 * math.hypot(6, 6))
    line = np.array([(3, c) for c in range(8)])
    straight = tn.Path(grid.cells_to_points(line), 3.5, line)
    np.testing.assert_array_equal(
        tn.simplify_path(straight, grid, epsilon=0.0).cells, line[[0, -1]]
    )
    # An obstacle off the path but touching the diagonal chord (at a corner) forces a corner
    # to stay.
    occ = np.zeros((10, 10), bool)
    occ[3, 2] = True
    blocked = tn.OccupancyGrid(occ, resolution=0.5)
    around = tn.simplify_path(path, blocked)
    assert len(around) > 2
    check_simplified(path, around, blocked, None)


def test_single_and_two_cell_paths():
    grid = tn.OccupancyGrid(np.zeros((4, 4), bool), resolution=0.25)
    for cells in ([(1, 2)], [(1, 2), (2, 3)]):
        c = np.array(cells)
        p = tn.Path(grid.cells_to_points(c), 0.0, c)
        for backend in ("rust", "python"):
            np.testing.assert_array_equal(
                tn.simplify_path(p, grid, epsilon=0.0, backend=backend).cells, c
            )
    p = plan(grid, (2, 2), (2, 2))
    assert len(tn.simplify_path(p, grid)) == 1


# --- Rust vs the Python twin ---------------------------------------------------------------------


@st.composite
def grids_and_cell_lists(draw):
    rows = draw(st.integers(1, 14))
    cols = draw(st.integers(1, 14))
    density = draw(st.sampled_from([0.0, 0.1, 0.3, 0.6]))
    seed = draw(st.integers(0, 2**32 - 1))
    occ = np.random.default_rng(seed).random((rows, cols)) < density
    cells = draw(
        st.lists(
            st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1)), min_size=1, max_size=40
        )
    )
    eps = draw(st.one_of(st.none(), st.floats(0.0, 5.0), st.sampled_from([0.0, 0.5, 1.0])))
    res = draw(st.sampled_from([0.25, 0.5, 1.0, 0.3]))
    return occ, np.array(cells, dtype=np.int64), eps, res


@settings(max_examples=300, deadline=None)
@given(grids_and_cell_lists())
def test_rust_and_python_twins_agree_on_arbitrary_cell_lists(case):
    occ, cells, eps, res = case
    grid = tn.OccupancyGrid(occ, resolution=res)
    path = tn.Path(grid.cells_to_points(cells), 0.0, cells)
    rust = tn.simplify_path(path, grid, epsilon=eps, backend="rust")
    python = tn.simplify_path(path, grid, epsilon=eps, backend="python")
    np.testing.assert_array_equal(rust.cells, python.cells)
    assert rust.cost == python.cost
    # The kept indices themselves (the cells may repeat here), from both cores.
    e = math.inf if eps is None else eps
    keep = tn._core.simplify_cells(grid._inner, cells, e).tolist()
    assert keep == reference.simplify_cells(
        occ.tolist(), res, [tuple(c) for c in cells.tolist()], e
    )
    assert keep[0] == 0 and keep[-1] == len(cells) - 1 and keep == sorted(set(keep))
    np.testing.assert_array_equal(rust.cells, cells[keep])
    # A larger epsilon keeps a subset of the cells kept by a smaller one.
    looser = tn._core.simplify_cells(grid._inner, cells, e + 0.4).tolist()
    assert set(looser) <= set(keep)


@pytest.mark.parametrize("seed", range(6))
def test_rust_and_python_twins_agree_on_astar_paths(seed):
    rng = np.random.default_rng(50 + seed)
    occ = rng.random((40, 40)) < 0.25
    grid = tn.OccupancyGrid(occ, resolution=0.25)
    for _ in range(5):
        path = plan(grid, *pick_reachable(occ, rng))
        for eps in (None, 0.0, 0.2, float(rng.uniform(0, 1))):
            r = tn.simplify_path(path, grid, epsilon=eps, backend="rust")
            p = tn.simplify_path(path, grid, epsilon=eps, backend="python")
            np.testing.assert_array_equal(r.cells, p.cells)


# --- bad input -----------------------------------------------------------------------------------


@pytest.fixture
def small():
    grid = tn.OccupancyGrid(np.zeros((5, 5), bool), resolution=0.5)
    cells = np.array([(0, 0), (1, 1), (2, 1)])
    return grid, tn.Path(grid.cells_to_points(cells), 1.0, cells)


@pytest.mark.parametrize("backend", ["rust", "python"])
@pytest.mark.parametrize(
    ("epsilon", "fragment"),
    [(-0.1, "-0.1"), (math.nan, "nan"), (-math.inf, "epsilon"), ("wide", "epsilon")],
)
def test_bad_epsilon_rejected(small, backend, epsilon, fragment):
    grid, path = small
    with pytest.raises(tn.InvalidInputError) as info:
        tn.simplify_path(path, grid, epsilon=epsilon, backend=backend)
    assert fragment in str(info.value)


@pytest.mark.parametrize("backend", ["rust", "python"])
def test_bad_path_and_grid_rejected(small, backend):
    grid, path = small
    for not_a_path in (path.points, path.cells.tolist(), None):
        with pytest.raises(tn.InvalidInputError) as info:
            tn.simplify_path(not_a_path, grid, backend=backend)
        assert "Path" in str(info.value)
    with pytest.raises(tn.InvalidInputError) as info:
        tn.simplify_path(path, grid.occupied, backend=backend)
    assert "OccupancyGrid" in str(info.value)
    for cells in ([(0, 0), (5, 1)], [(0, 0), (-1, 1)], np.zeros((0, 2), np.int64)):
        c = np.array(cells, dtype=np.int64).reshape(-1, 2)
        bad = tn.Path(np.zeros((len(c), 2)), 0.0, c)
        with pytest.raises(tn.InvalidInputError):
            tn.simplify_path(bad, grid, backend=backend)
    # Cells that are not (n, 2) integers are refused, not cast or reshaped.
    for cells in (np.array([[0.0, 0.0], [1.4, 1.0]]), np.array([0, 0, 1]), [[0, 0], [1]]):
        bad = tn.Path(np.zeros((2, 2)), 0.0, cells)
        with pytest.raises(tn.InvalidInputError, match="cells"):
            tn.simplify_path(bad, grid, backend=backend)


@pytest.mark.parametrize("backend", ["rust", "python"])
def test_out_of_grid_cells_get_the_same_error(small, backend):
    """Both backends name the first cell outside the grid, negative or too large, alike."""
    grid, _ = small
    for cells in ([(0, 0), (-1, 1), (9, 9)], [(0, 0), (5, 1)]):
        c = np.array(cells, dtype=np.int64)
        bad = tn.Path(np.zeros((len(c), 2)), 0.0, c)
        with pytest.raises(tn.InvalidInputError) as info:
            tn.simplify_path(bad, grid, backend=backend)
        assert f"path cell 1 {tuple(cells[1])} is outside the 5 x 5 grid" in str(info.value)


def test_segment_is_free_checks_its_cells(small):
    grid, _ = small
    for bad in ([0, 1, 2], [[0, 1]], [0.5, 1], "ab", [[0], [1, 2]]):
        with pytest.raises(tn.InvalidInputError, match="a must be"):
            tn.segment_is_free(grid, bad, (1, 1))
    assert tn.segment_is_free(grid, np.array([0, 0]), (4, 4))
    assert not tn.segment_is_free(grid, (0, 0), (2**40, 0))  # outside the grid
    with pytest.raises(tn.InvalidInputError, match="b must be"):
        tn.segment_is_free(grid, (0, 0), (2**70, 0))  # no integer type holds it


def test_bad_backend_rejected(small):
    grid, path = small
    with pytest.raises(tn.InvalidInputError) as info:
        tn.simplify_path(path, grid, backend="fortran")
    assert "fortran" in str(info.value)
