"""tn.OccupancyGrid: conservative rasterisation of worlds, construction from arrays, cell and
world coordinates, the Euclidean distance field and nearest_free."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy import ndimage

import trinav as tn

HALF_DIAG = math.sqrt(2.0) / 2.0
TOL = 1e-9


# --- an independent NumPy rasteriser -------------------------------------------------------------


def cells_along(lo, hi, res):
    """Cells of `res` from `lo` that cover up to `hi`: the fewest `n` with
    ``lo + n * res >= hi`` in floating point (a plain ceil of ``(hi - lo) / res`` can count
    one more, a column that starts at `hi` itself)."""
    n = max(1, math.ceil((hi - lo) / res))
    while n > 1 and lo + (n - 1) * res >= hi:
        n -= 1
    while lo + n * res < hi:
        n += 1
    return n


def reference_raster(circles, bounds, res, infl):
    """The rule of grid.rs, vectorised: returns (occupied, ambiguous).

    A cell is occupied when its closed square comes strictly closer than r + inflation to a
    circle centre, or when it reaches within `inflation` of a wall (or past it). `ambiguous`
    marks cells whose verdict hinges on a comparison within TOL of its threshold.
    """
    xmin, xmax, ymin, ymax = bounds
    cols = cells_along(xmin, xmax, res)
    rows = cells_along(ymin, ymax, res)
    xlo = xmin + np.arange(cols, dtype=float) * res
    xhi = xmin + np.arange(1, cols + 1, dtype=float) * res
    ylo = ymin + np.arange(rows, dtype=float) * res
    yhi = ymin + np.arange(1, rows + 1, dtype=float) * res
    # Each condition "a < b" as a margin b - a: true when > 0.
    margins = [
        np.broadcast_to((ymin + infl - ylo)[:, None], (rows, cols)),
        np.broadcast_to((yhi - (ymax - infl))[:, None], (rows, cols)),
        np.broadcast_to((xmin + infl - xlo)[None, :], (rows, cols)),
        np.broadcast_to((xhi - (xmax - infl))[None, :], (rows, cols)),
    ]
    scales = [1.0] * 4
    for cx, cy, r in circles:
        reach2 = (r + infl) ** 2
        dx = np.clip(cx, xlo, xhi) - cx
        dy = np.clip(cy, ylo, yhi) - cy
        d2 = dy[:, None] ** 2 + dx[None, :] ** 2
        margins.append(reach2 - d2)
        scales.append(max(1.0, reach2))
    sure_true = np.zeros((rows, cols), bool)
    unsure = np.zeros((rows, cols), bool)
    for m, s in zip(margins, scales):
        sure_true |= m > TOL * s
        unsure |= np.abs(m) <= TOL * s
    occupied = sure_true.copy()
    ambiguous = unsure & ~sure_true
    return occupied, ambiguous


def cell_centres(grid):
    rows, cols = grid.shape
    rr, cc = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    return grid.cells_to_points(np.column_stack([rr.ravel(), cc.ravel()])).reshape(rows, cols, 2)


@st.composite
def rasterised_worlds(draw):
    xmin = draw(st.floats(-10.0, 10.0))
    ymin = draw(st.floats(-10.0, 10.0))
    w = draw(st.floats(0.5, 7.0))
    h = draw(st.floats(0.5, 7.0))
    res = draw(st.one_of(st.sampled_from([0.1, 0.25, 0.5, 1.0 / 3.0]), st.floats(0.08, 1.2)))
    infl = draw(st.one_of(st.sampled_from([0.0, 0.3]), st.floats(0.0, 0.6)))
    n = draw(st.integers(0, 6))
    circles = np.array(
        [
            [
                draw(st.floats(xmin - 2.0, xmin + w + 2.0)),
                draw(st.floats(ymin - 2.0, ymin + h + 2.0)),
                draw(st.floats(0.0, 1.5)),
            ]
            for _ in range(n)
        ],
        dtype=float,
    ).reshape(n, 3)
    bounds = (xmin, xmin + w, ymin, ymin + h)
    assume(bounds[0] < bounds[1] and bounds[2] < bounds[3])
    return tn.World(circles, bounds=bounds), res, infl


def far_from_centres(points, circles, tol=1e-6):
    """Mask of points not within `tol` of any circle centre (a known World defect there)."""
    ok = np.ones(points.shape[:-1], bool)
    for cx, cy, _ in circles:
        ok &= np.hypot(points[..., 0] - cx, points[..., 1] - cy) > tol
    return ok


@settings(max_examples=250, deadline=None)
@given(rasterised_worlds())
def test_from_world_shape_and_origin(case):
    world, res, infl = case
    grid = tn.OccupancyGrid.from_world(world, resolution=res, inflation=infl)
    xmin, xmax, ymin, ymax = world.bounds
    assert grid.shape == (cells_along(ymin, ymax, res), cells_along(xmin, xmax, res))
    assert grid.occupied.shape == grid.shape
    assert grid.occupied.dtype == np.bool_
    assert grid.origin == (xmin, ymin)
    assert grid.resolution == res
    ex = grid.extent
    assert ex[0] == xmin and ex[2] == ymin
    # Whole cells cover the bounds, with less than one cell of overhang.
    assert xmax <= ex[1] + 1e-12 and ex[1] - xmax < res + 1e-12
    assert ymax <= ex[3] + 1e-12 and ex[3] - ymax < res + 1e-12


@settings(max_examples=250, deadline=None)
@given(rasterised_worlds())
def test_from_world_matches_independent_rasteriser(case):
    world, res, infl = case
    grid = tn.OccupancyGrid.from_world(world, resolution=res, inflation=infl)
    want, ambiguous = reference_raster(world.circles, world.bounds, res, infl)
    assert want.shape == grid.shape
    differ = (grid.occupied != want) & ~ambiguous
    assert not differ.any(), f"cells differ: {np.argwhere(differ)[:10].tolist()}"


@settings(max_examples=250, deadline=None)
@given(rasterised_worlds())
def test_from_world_is_conservative_and_tight(case):
    world, res, infl = case
    grid = tn.OccupancyGrid.from_world(world, resolution=res, inflation=infl)
    centres = cell_centres(grid)
    clearance = world.distance(centres.reshape(-1, 2)).reshape(grid.shape)
    occ = grid.occupied
    # Conservative: a centre closer than the inflation to an obstacle is in an occupied cell.
    too_close = clearance < infl - TOL
    assert occ[too_close].all(), np.argwhere(too_close & ~occ)[:5].tolist()
    # Tight: occupied cells are no further out than half a cell diagonal.
    trusted = far_from_centres(centres, world.circles)
    over = occ & trusted & (clearance >= infl + res * HALF_DIAG + TOL)
    assert not over.any(), np.argwhere(over)[:5].tolist()


@settings(max_examples=150, deadline=None)
@given(rasterised_worlds(), st.integers(0, 2**32 - 1))
def test_every_point_of_a_free_cell_has_inflation_clearance(case, seed):
    world, res, infl = case
    grid = tn.OccupancyGrid.from_world(world, resolution=res, inflation=infl)
    free = np.argwhere(~grid.occupied)
    if len(free) == 0:
        return
    rng = np.random.default_rng(seed)
    ox, oy = grid.origin
    lo = np.column_stack([ox + free[:, 1] * res, oy + free[:, 0] * res])
    # Random interior points plus the four corners and edge midpoints of every free cell.
    offsets = np.concatenate(
        [
            rng.uniform(0.0, 1.0, size=(6, 2)),
            [[0, 0], [0, 1], [1, 0], [1, 1], [0.5, 0], [0, 0.5], [1, 0.5], [0.5, 1]],
        ]
    )
    pts = (lo[:, None, :] + offsets[None, :, :] * res).reshape(-1, 2)
    d = world.distance(pts)
    worst = int(np.argmin(d))
    assert d[worst] >= infl - TOL, f"point {pts[worst]} in a free cell has clearance {d[worst]}"


@pytest.mark.parametrize("seed", range(4))
def test_from_world_cluttered_worlds(seed):
    """A realistic map: 40 circles in 20 m x 15 m at the default resolution and inflation."""
    rng = np.random.default_rng(seed)
    bounds = (-3.0, 17.0, 2.0, 17.0)
    circles = np.column_stack(
        [rng.uniform(-4, 18, 40), rng.uniform(1, 18, 40), rng.uniform(0.05, 1.2, 40)]
    )
    world = tn.World(circles, bounds=bounds)
    grid = tn.OccupancyGrid.from_world(world)
    assert grid.shape == (60, 80)
    want, ambiguous = reference_raster(circles, bounds, 0.25, 0.3)
    assert 0.1 < want.mean() < 0.9
    assert ambiguous.sum() < 5
    np.testing.assert_array_equal(grid.occupied[~ambiguous], want[~ambiguous])
    clearance = world.distance(cell_centres(grid).reshape(-1, 2)).reshape(grid.shape)
    assert grid.occupied[clearance < 0.3].all()
    assert not (grid.occupied & (clearance >= 0.3 + 0.25 * HALF_DIAG)).any()


def test_from_world_hand_examples():
    # 3 x 3 cells of 1 m, inflation 0.5: only the middle cell keeps 0.5 m from the walls.
    empty = tn.World(None, bounds=(0.0, 3.0, 0.0, 3.0))
    g = tn.OccupancyGrid.from_world(empty, resolution=1.0, inflation=0.5)
    want = np.ones((3, 3), bool)
    want[1, 1] = False
    np.testing.assert_array_equal(g.occupied, want)
    # No inflation: nothing touches a wall "strictly closer than 0".
    g0 = tn.OccupancyGrid.from_world(empty, resolution=1.0, inflation=0.0)
    assert not g0.occupied.any()
    # A point obstacle in the middle cell: with zero reach nothing is strictly closer than 0,
    # with a little inflation exactly that cell is occupied...
    dot = tn.World([[10.5, 7.5, 0.0]], bounds=(0.0, 30.0, 0.0, 20.0))
    g1 = tn.OccupancyGrid.from_world(dot, resolution=1.0, inflation=0.0)
    assert not g1.occupied.any()
    g1 = tn.OccupancyGrid.from_world(dot, resolution=1.0, inflation=0.4)
    assert g1.occupied[[0, -1], :].all() and g1.occupied[:, [0, -1]].all()  # walls
    assert np.argwhere(g1.occupied[1:-1, 1:-1]).tolist() == [[6, 9]]  # cell (7, 10)
    # ... and a cell whose square only touches the inflated circle stays free (strict <).
    touch = tn.World([[1.5, 1.5, 0.5]], bounds=(0.0, 3.0, 0.0, 3.0))
    g2 = tn.OccupancyGrid.from_world(touch, resolution=1.0, inflation=0.0)
    np.testing.assert_array_equal(g2.occupied, ~want)
    # Bounds that are not a whole number of cells: the overhanging column is occupied.
    g3 = tn.OccupancyGrid.from_world(
        tn.World(None, bounds=(0.0, 1.1, 0.0, 1.0)), resolution=0.25, inflation=0.0
    )
    assert g3.shape == (4, 5)
    assert g3.occupied[:, 4].all() and not g3.occupied[:, :4].any()
    # The documented defaults: resolution 0.25, inflation 0.3.
    g4 = tn.OccupancyGrid.from_world(tn.World([[2.3, 1.7, 0.4]], bounds=(0, 5, 0, 4)))
    assert g4.shape == (16, 20) and g4.resolution == 0.25
    # Huge inflation: everything is occupied.
    g5 = tn.OccupancyGrid.from_world(empty, resolution=0.5, inflation=10.0)
    assert g5.occupied.all()


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"resolution": 0.0}, "resolution"),
        ({"resolution": -0.25}, "resolution"),
        ({"resolution": math.nan}, "resolution"),
        ({"resolution": math.inf}, "resolution"),
        ({"inflation": -0.1}, "inflation"),
        ({"inflation": math.nan}, "inflation"),
        ({"resolution": 1e-7}, "cells"),
    ],
)
def test_from_world_bad_arguments(kwargs, fragment):
    world = tn.World([[1.0, 1.0, 0.5]], bounds=(0.0, 1000.0, 0.0, 1000.0))
    with pytest.raises(tn.InvalidInputError) as info:
        tn.OccupancyGrid.from_world(world, **kwargs)
    assert fragment in str(info.value)


def test_from_world_requires_a_world():
    with pytest.raises(tn.InvalidInputError):
        tn.OccupancyGrid.from_world(np.zeros((3, 3)))


# --- construction from arrays --------------------------------------------------------------------


@pytest.mark.parametrize("dtype", [np.bool_, np.int8, np.uint8, np.int32, np.int64, np.uint16])
def test_array_grid_accepts_bool_and_01_ints(dtype):
    rng = np.random.default_rng(5)
    occ = rng.random((7, 9)) < 0.3
    grid = tn.OccupancyGrid(occ.astype(dtype), resolution=0.5, origin=(-1.0, 2.0))
    assert grid.occupied.dtype == np.bool_
    np.testing.assert_array_equal(grid.occupied, occ)
    assert grid.shape == (7, 9)
    assert grid.resolution == 0.5
    assert grid.origin == (-1.0, 2.0)
    assert grid.extent == (-1.0, 3.5, 2.0, 5.5)


def test_array_grid_defaults_lists_and_views():
    grid = tn.OccupancyGrid([[0, 1, 0], [1, 0, 0]])
    assert grid.resolution == 1.0 and grid.origin == (0.0, 0.0)
    np.testing.assert_array_equal(grid.occupied, [[False, True, False], [True, False, False]])
    assert grid.is_free(0, 0) and not grid.is_free(0, 1)
    assert not grid.is_free(-1, 0) and not grid.is_free(0, 3) and not grid.is_free(2, 0)
    # Non-contiguous views keep their logical layout.
    rng = np.random.default_rng(6)
    big = rng.random((10, 12)) < 0.5
    for view in (big.T, big[::2, 1::3], big[::-1]):
        np.testing.assert_array_equal(tn.OccupancyGrid(view).occupied, view)


def test_array_grid_copies_and_is_read_only():
    occ = np.zeros((4, 4), bool)
    grid = tn.OccupancyGrid(occ)
    occ[1, 1] = True
    assert not grid.occupied[1, 1]
    with pytest.raises(ValueError):
        grid.occupied[0, 0] = True
    assert occ.flags.writeable


@pytest.mark.parametrize(
    ("occupied", "fragment"),
    [
        (np.zeros((3, 3), dtype=float), "float64"),
        (np.ones((3, 3), dtype=np.float32), "float32"),
        (np.array([[0, 2], [1, 0]]), "0/1"),
        (np.array([[0, -1], [1, 0]]), "0/1"),
        (np.zeros((2, 3, 4), bool), "(2, 3, 4)"),
        (np.zeros(5, bool), "(5,)"),
        (np.zeros((0, 3), bool), "(0, 3)"),
        (np.zeros((3, 0), bool), "(3, 0)"),
        (np.array([["a", "b"]]), "dtype"),
    ],
)
def test_array_grid_rejects_bad_arrays(occupied, fragment):
    with pytest.raises(tn.InvalidInputError) as info:
        tn.OccupancyGrid(occupied)
    assert fragment in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"resolution": 0.0}, "resolution"),
        ({"resolution": -1.0}, "resolution"),
        ({"resolution": math.nan}, "resolution"),
        ({"resolution": "fine"}, "resolution"),
        ({"origin": (math.nan, 0.0)}, "origin"),
        ({"origin": (0.0, math.inf)}, "origin"),
        ({"origin": (0.0, 1.0, 2.0)}, "origin"),
    ],
)
def test_array_grid_rejects_bad_resolution_and_origin(kwargs, fragment):
    with pytest.raises(tn.InvalidInputError) as info:
        tn.OccupancyGrid(np.zeros((2, 2), bool), **kwargs)
    assert fragment in str(info.value)


# --- coordinates ---------------------------------------------------------------------------------


@st.composite
def grids_and_cells(draw):
    rows = draw(st.integers(1, 40))
    cols = draw(st.integers(1, 40))
    res = draw(st.floats(0.01, 5.0))
    origin = (draw(st.floats(-100.0, 100.0)), draw(st.floats(-100.0, 100.0)))
    grid = tn.OccupancyGrid(np.zeros((rows, cols), bool), resolution=res, origin=origin)
    cells = draw(
        st.lists(st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1)), min_size=1)
    )
    return grid, cells


@settings(max_examples=150, deadline=None)
@given(grids_and_cells())
def test_cell_centre_round_trip(case):
    grid, cells = case
    ox, oy = grid.origin
    res = grid.resolution
    pts = grid.cells_to_points(np.array(cells))
    assert pts.shape == (len(cells), 2)
    for (row, col), p in zip(cells, pts):
        centre = grid.cell_center(row, col)
        assert centre == pytest.approx((ox + (col + 0.5) * res, oy + (row + 0.5) * res))
        assert tuple(p) == pytest.approx(centre, abs=1e-12)
        assert grid.world_to_cell(*centre) == (row, col)
        assert grid.world_to_cell(*p) == (row, col)


@settings(max_examples=200, deadline=None)
@given(
    grids_and_cells(),
    st.one_of(st.floats(-0.2, 1.2), st.sampled_from([0.0, 1.0])),
    st.one_of(st.floats(-0.2, 1.2), st.sampled_from([0.0, 1.0])),
    st.sampled_from([-1, 0, 1]),
)
def test_world_to_cell_contains_the_point(case, fx, fy, nudge):
    """Inside the half-open extent [xmin, xmax) x [ymin, ymax) every point gets the cell whose
    square holds it (to rounding); outside it, OutOfGridError."""
    grid, _ = case
    xmin, xmax, ymin, ymax = grid.extent
    x = xmin + fx * (xmax - xmin)
    y = ymin + fy * (ymax - ymin)
    if nudge:  # one ulp off, to probe the edges
        x = float(np.nextafter(x, nudge * np.inf))
    inside = xmin <= x < xmax and ymin <= y < ymax
    if not inside:
        with pytest.raises(tn.OutOfGridError):
            grid.world_to_cell(x, y)
        return
    row, col = grid.world_to_cell(x, y)
    rows, cols = grid.shape
    assert 0 <= row < rows and 0 <= col < cols
    res = grid.resolution
    eps = 1e-9 * max(1.0, abs(x), abs(y))
    xlo, ylo = grid.origin[0] + col * res, grid.origin[1] + row * res
    assert xlo - eps <= x <= xlo + res + eps
    assert ylo - eps <= y <= ylo + res + eps


def test_world_to_cell_edges_and_outside():
    grid = tn.OccupancyGrid(np.zeros((3, 4), bool), resolution=0.5, origin=(-1.0, 2.0))
    assert grid.world_to_cell(-1.0, 2.0) == (0, 0)  # lower corner is inside (half-open)
    assert grid.world_to_cell(0.9, 3.4) == (2, 3)
    assert grid.world_to_cell(-0.5, 2.5) == (1, 1)  # shared corner goes to the upper cell
    # An ulp inside the upper edges still gets the last cell.
    assert grid.world_to_cell(np.nextafter(1.0, 0.0), np.nextafter(3.5, 0.0)) == (2, 3)
    for x, y in [(1.0, 3.0), (1.0, 2.5), (0.0, 3.5), (-1.0001, 2.5), (0.0, 1.99), (50, 50)]:
        with pytest.raises(tn.OutOfGridError) as info:
            grid.world_to_cell(x, y)
        assert isinstance(info.value, tn.InvalidInputError)
    for x, y in [(math.nan, 2.5), (0.0, math.inf)]:
        with pytest.raises(tn.InvalidInputError):
            grid.world_to_cell(x, y)
    for row, col in [(3, 0), (0, 4), (-1, 0), (0, -1)]:
        with pytest.raises(tn.OutOfGridError):
            grid.cell_center(row, col)


# --- distance field ------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(12))
def test_distance_field_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    rows, cols = (int(v) for v in rng.integers(1, 60, size=2))
    density = float(rng.choice([0.002, 0.02, 0.1, 0.4, 0.8]))
    occ = rng.random((rows, cols)) < density
    occ[rng.integers(rows), rng.integers(cols)] = True  # at least one occupied cell
    res = float(rng.uniform(0.05, 2.0))
    grid = tn.OccupancyGrid(occ, resolution=res, origin=tuple(rng.uniform(-5, 5, 2)))
    got = grid.distance_field()
    want = ndimage.distance_transform_edt(~occ) * res
    assert got.shape == occ.shape and got.dtype == np.float64
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert (got[occ] == 0).all()


def test_distance_field_degenerate_grids_and_cache():
    free = tn.OccupancyGrid(np.zeros((5, 7), bool))
    assert np.isinf(free.distance_field()).all()
    full = tn.OccupancyGrid(np.ones((4, 3), bool), resolution=0.5)
    assert (full.distance_field() == 0).all()
    line = np.zeros((1, 9), bool)
    line[0, 2] = True
    np.testing.assert_allclose(
        tn.OccupancyGrid(line, resolution=0.5).distance_field()[0],
        0.5 * np.abs(np.arange(9) - 2),
    )
    g = tn.OccupancyGrid(np.eye(6, dtype=bool), resolution=0.25)
    d = g.distance_field()
    assert d is g.distance_field()  # cached
    with pytest.raises(ValueError):
        d[0, 0] = 1.0
    brute = min(math.hypot(0 - k, 5 - k) for k in range(6)) * 0.25
    assert d[0, 5] == pytest.approx(brute, abs=1e-12)


# --- nearest_free --------------------------------------------------------------------------------


def brute_nearest_free(grid, x, y):
    rows, cols = grid.shape
    best = None
    for row in range(rows):
        for col in range(cols):
            if grid.occupied[row, col]:
                continue
            cx, cy = grid.cell_center(row, col)
            d2 = (cx - x) ** 2 + (cy - y) ** 2
            if best is None or d2 < best[0]:
                best = (d2, (row, col))
    return None if best is None else best[1]


@settings(max_examples=150, deadline=None)
@given(
    st.integers(1, 9),
    st.integers(1, 9),
    st.integers(0, 2**32 - 1),
    st.integers(-8, 48),
    st.integers(-8, 48),
)
def test_nearest_free_exact_ties(rows, cols, seed, qx, qy):
    """On a unit grid, query points on a quarter-cell lattice make every distance exact, so
    ties are real ties and must go to the lowest row, then the lowest column."""
    occ = np.random.default_rng(seed).random((rows, cols)) < 0.6
    grid = tn.OccupancyGrid(occ, resolution=1.0)
    x, y = qx / 4.0, qy / 4.0
    assert grid.nearest_free(x, y) == brute_nearest_free(grid, x, y)


@pytest.mark.parametrize("seed", range(6))
def test_nearest_free_random_grids(seed):
    rng = np.random.default_rng(100 + seed)
    occ = rng.random((15, 11)) < 0.7
    grid = tn.OccupancyGrid(occ, resolution=0.3, origin=(1.0, -2.0))
    xmin, xmax, ymin, ymax = grid.extent
    for x, y in rng.uniform([xmin - 2, ymin - 2], [xmax + 2, ymax + 2], size=(40, 2)):
        got = grid.nearest_free(x, y)
        want = brute_nearest_free(grid, x, y)
        assert got is not None and not occ[got]
        dg = math.dist(grid.cell_center(*got), (x, y))
        dw = math.dist(grid.cell_center(*want), (x, y))
        assert dg == pytest.approx(dw, abs=1e-12)


def test_nearest_free_none_and_bad_input():
    grid = tn.OccupancyGrid(np.ones((3, 3), bool))
    assert grid.nearest_free(1.0, 1.0) is None
    free = tn.OccupancyGrid(np.zeros((3, 3), bool))
    assert free.nearest_free(1.2, 2.9) == (2, 1)
    with pytest.raises(tn.InvalidInputError):
        free.nearest_free(math.nan, 0.0)


# --- reliability: every public method answers right or raises InvalidInputError -----------------


@pytest.mark.parametrize("bad", [0.5, 0.9, 1.0, "1", None, True, np.float64(1.0), (0,)])
def test_cells_must_be_integers(bad):
    grid = tn.OccupancyGrid(np.zeros((3, 3), bool))
    for call in (grid.is_free, grid.cell_center):
        for args, name in (((bad, 0), "row"), ((0, bad), "col")):
            with pytest.raises(tn.InvalidInputError, match=name) as info:
                call(*args)
            assert type(info.value) is tn.InvalidInputError
    # NumPy integers are integers.
    assert grid.is_free(np.int64(2), np.uint8(1))
    assert grid.cell_center(np.int32(2), np.int64(1)) == (1.5, 2.5)
    assert not grid.is_free(2**70, 0) and not grid.is_free(-1, 0)


@pytest.mark.parametrize(
    "occupied",
    [[[0, 1], [1]], [[True], [False, True]], [[0, 1], 1], [[0, None], [1, 0]], "ab", None],
)
def test_malformed_occupied_is_invalid_input(occupied):
    with pytest.raises(tn.InvalidInputError, match="occupied"):
        tn.OccupancyGrid(occupied)


def test_grid_extent_must_be_finite():
    with pytest.raises(tn.InvalidInputError, match="extent"):
        tn.OccupancyGrid(np.zeros((2, 3), bool), resolution=1e308)
    with pytest.raises(tn.InvalidInputError, match="extent"):
        tn.OccupancyGrid(np.zeros((2, 3), bool), origin=(1.7e308, 0.0), resolution=1e307)
    assert tn.OccupancyGrid(np.zeros((2, 3), bool), resolution=1e300).extent[1] == 3e300


@pytest.mark.parametrize(
    ("cells", "fragment"),
    [
        ([[0.5, 1.0]], "integers"),
        (np.zeros((3,), np.int64), "(n, 2)"),
        (np.zeros((2, 3), np.int64), "(n, 2)"),
        ([[0, 1], [2]], "(n, 2)"),
        (np.array([[2**63, 0]], np.uint64), "int64"),
        ([[2**70, 0]], "integers"),
        ([[2**62, 0]], "finite"),
    ],
)
def test_cells_to_points_rejects_bad_cells(cells, fragment):
    grid = tn.OccupancyGrid(np.zeros((3, 3), bool), resolution=1e300)
    with pytest.raises(tn.InvalidInputError) as info:
        grid.cells_to_points(cells)
    assert fragment in str(info.value)
    assert grid.cells_to_points([]).shape == (0, 2)


def test_occupied_is_a_read_only_view_that_stays_read_only():
    occ = np.random.default_rng(8).random((6, 7)) < 0.4
    grid = tn.OccupancyGrid(occ)
    view = grid.occupied
    np.testing.assert_array_equal(view, occ)
    assert not view.flags.writeable and not view.flags.owndata
    for arr in (view, grid._inner.occupied()):
        with pytest.raises(ValueError):
            arr.setflags(write=True)
        with pytest.raises(ValueError):
            arr[0, 0] = not arr[0, 0]
    # The view keeps the cells alive after the grid is gone.
    del grid
    np.testing.assert_array_equal(view, occ)


def _exact_squared_distances(grid, x, y):
    """Exact squared distances (cell units, as Fractions) from the point to every free cell,
    the point taken in cell units as the core rounds it: ``(x - ox) / res - 0.5``."""
    from fractions import Fraction

    ox, oy = grid.origin
    u = Fraction((x - ox) / grid.resolution - 0.5)
    v = Fraction((y - oy) / grid.resolution - 0.5)
    return {
        (int(r), int(c)): (c - u) ** 2 + (r - v) ** 2 for r, c in np.argwhere(~grid.occupied)
    }, max(abs(u), abs(v))


@settings(max_examples=300, deadline=None)
@given(
    st.integers(1, 7),
    st.integers(1, 7),
    st.integers(0, 2**32 - 1),
    st.sampled_from([1.0, 1e3, 1e6, 1e9, 1e12, 1e15]),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
)
def test_nearest_free_far_away(rows, cols, seed, scale, fx, fy):
    """Far from the grid the squared distances of a column's cells round to one number in
    floats. The answer is the exact nearest cell (lowest row, then column, on exact ties)
    whenever the candidates share a row or a column, and otherwise a cell whose exact
    squared distance is within rounding of the best: 1e-12 of the point's distance times
    the grid's size, in cells squared (the naive sum erred by the distance squared)."""
    occ = np.random.default_rng(seed).random((rows, cols)) < 0.5
    grid = tn.OccupancyGrid(occ, resolution=0.5, origin=(-1.0, 2.0))
    x, y = fx * scale, fy * scale + 3.0
    got = grid.nearest_free(x, y)
    d2, far = _exact_squared_distances(grid, x, y)
    if not d2:
        assert got is None
        return
    best = min(d2.values())
    if rows == 1 or cols == 1:
        assert got == min(cell for cell, d in d2.items() if d == best)
    else:
        assert d2[got] - best <= 1e-12 * (1 + far) * (rows + cols), (got, d2)


def test_nearest_free_at_huge_magnitudes():
    grid = tn.OccupancyGrid(np.zeros((10, 10), bool))
    assert grid.nearest_free(1e15, 9.5) == (9, 9)
    assert grid.nearest_free(9.5, -1e15) == (0, 9)
    for x, y in [(1e150, 9.5), (9.5, -1e16), (1e300, 1e300)]:
        with pytest.raises(tn.InvalidInputError, match="2\\^53"):
            grid.nearest_free(x, y)


OVERSIZED = """
import numpy as np, trinav as tn
for shape in [(100000, 100000), (40000, 40000), (16385, 16384)]:
    for value in (np.False_, np.int8(0)):
        try:
            tn.OccupancyGrid(np.broadcast_to(value, shape))
        except tn.InvalidInputError as exc:
            assert str(shape) in str(exc) and "cells" in str(exc), exc
        else:
            raise SystemExit(f"{shape} accepted")
print("refused")
"""


def test_oversized_arrays_are_refused_before_any_copy(run_capped):
    """Shape checked first: a 100000 x 100000 view (no memory of its own) is refused within
    a 1 GB address space, where a single copy of it would need 10 GB."""
    out = run_capped(OVERSIZED, memory_mb=1000, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "refused", out.stderr


COPY_ONCE = """
import numpy as np, trinav as tn
def peak():
    return next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM")) << 10
occ = np.zeros((4096, 8192), bool)  # 32 MiB of bools, every page touched
occ[::3] = True
with open("/proc/self/clear_refs", "w") as f:  # the peak restarts from the current size
    f.write("5")
before = peak()
grid = tn.OccupancyGrid(occ)
print((peak() - before) / occ.nbytes)
"""


def test_an_array_grid_copies_its_cells_once(run_capped):
    """A C-contiguous bool array is copied once, into the core; `occupied` is a view of it.
    (Three copies were made before: NumPy's, the binding's and the Python view's.)"""
    out = run_capped(COPY_ONCE, memory_mb=1500, timeout=60)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout) < 1.5, out.stdout
