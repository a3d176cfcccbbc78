"""Rasterisation of every shape (OccupancyGrid.from_world) against a brute force over cell
squares, and World.from_occupancy: a grid map as boxes that rasterise back to its cells."""

from __future__ import annotations

import geometry_brute as gb
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import trinav as tn


@st.composite
def small_worlds(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(1, 6))
    world, shapes, bounds = gb.random_world(seed, n=n, span=draw(st.floats(2.0, 5.0)))
    res = draw(st.sampled_from([0.25, 0.3, 0.5, 1.0 / 3.0]))
    infl = draw(st.sampled_from([0.0, 0.0, 0.2, 0.37]))
    return world, shapes, bounds, res, infl


@settings(max_examples=40, deadline=None)
@given(small_worlds())
def test_rasterisation_of_every_shape_matches_brute_force(case):
    world, shapes, bounds, res, infl = case
    grid = tn.OccupancyGrid.from_world(world, resolution=res, inflation=infl)
    want, ambiguous = gb.raster_brute(shapes, bounds, res, infl)
    assert grid.shape == want.shape
    differ = (grid.occupied != want) & ~ambiguous
    assert not differ.any(), np.argwhere(differ)[:5].tolist()


@pytest.mark.parametrize("seed", range(3))
def test_free_cells_keep_the_inflation_clearance(seed):
    world, shapes, bounds = gb.random_world(seed, n=30, span=12.0)
    res, infl = 0.25, 0.3
    grid = tn.OccupancyGrid.from_world(world, resolution=res, inflation=infl)
    free = np.argwhere(~grid.occupied)
    rng = np.random.default_rng(seed)
    ox, oy = grid.origin
    lo = np.column_stack([ox + free[:, 1] * res, oy + free[:, 0] * res])
    offsets = np.concatenate([rng.random((6, 2)), [[0, 0], [0, 1], [1, 0], [1, 1], [0.5, 0]]])
    pts = (lo[:, None, :] + offsets[None, :, :] * res).reshape(-1, 2)
    assert world.distance(pts).min() >= infl - 1e-9
    # And every cell whose centre is closer than the inflation is occupied.
    centres = grid.cells_to_points(np.argwhere(np.ones(grid.shape, bool)))
    close = world.distance(centres) < infl - 1e-9
    assert grid.occupied.ravel()[close].all()


def test_hand_examples_of_polygons_and_walls():
    # A square polygon covering cells (1..2, 1..2) exactly: inflation 0 gives those cells.
    world = tn.World(None, (0, 4, 0, 4), polygons=[gb.box_vertices((1.0, 3.0, 1.0, 3.0))])
    g = tn.OccupancyGrid.from_world(world, resolution=1.0, inflation=0.0)
    want = np.zeros((4, 4), bool)
    want[1:3, 1:3] = True
    np.testing.assert_array_equal(g.occupied, want)
    # A wall of zero thickness occupies nothing at inflation 0, its neighbours with some.
    wall = tn.World(None, (0, 4, 0, 4), walls=[[0.5, 2.0, 3.5, 2.0]])
    assert not tn.OccupancyGrid.from_world(wall, 1.0, 0.0).occupied.any()
    g = tn.OccupancyGrid.from_world(wall, 1.0, 0.1)
    want = np.zeros((4, 4), bool)
    want[1:3, :] = True  # rows touching y = 2
    want[[0, -1], :] = want[:, [0, -1]] = True  # the bounds
    np.testing.assert_array_equal(g.occupied, want)


def brute_inflated(occ, res, infl):
    """Cells within `infl` (strictly) of an occupied cell's square or of the map's edge,
    from cell-square-to-cell-square distances in cell units."""
    rows, cols = occ.shape
    out = occ.copy()
    r, c = np.mgrid[0:rows, 0:cols]
    edge = np.minimum.reduce([r, rows - 1 - r, c, cols - 1 - c]) * res
    out |= edge < infl
    for rr, cc in np.argwhere(occ):
        gx = np.maximum(np.abs(c - cc) - 1, 0)
        gy = np.maximum(np.abs(r - rr) - 1, 0)
        out |= np.hypot(gx, gy) * res < infl
    return out


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 40),
    st.integers(1, 40),
    st.floats(0.0, 0.9),
    st.sampled_from([1.0, 0.1, 0.25, 1.0 / 3.0, 0.05]),
    st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    st.integers(0, 2**32 - 1),
)
def test_from_occupancy_rasterises_back(rows, cols, density, res, origin, seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((rows, cols)) < density
    world = tn.World.from_occupancy(occ, res, origin)
    assert world.bounds == (origin[0], origin[0] + cols * res, origin[1], origin[1] + rows * res)
    # Fewer boxes than row runs: equal runs of consecutive rows are merged.
    runs = int((occ & ~np.pad(occ, ((0, 0), (1, 0)))[:, :-1]).sum())
    assert len(world) <= runs
    back = tn.OccupancyGrid.from_world(world, resolution=res, inflation=0.0)
    assert back.origin == tuple(origin) and back.shape == occ.shape
    np.testing.assert_array_equal(back.occupied, occ)
    for k in (0.37, 1.41, 2.3):  # away from the tie distances res * sqrt(a^2 + b^2)
        infl = k * res
        g = tn.OccupancyGrid.from_world(world, resolution=res, inflation=infl)
        np.testing.assert_array_equal(g.occupied, brute_inflated(occ, res, infl), err_msg=f"{k}")


def test_from_occupancy_distances_are_to_the_cells():
    occ = np.zeros((5, 6), bool)
    occ[1:3, 2:5] = True  # one 3 x 2 block: one box
    occ[4, 0] = True
    world = tn.World.from_occupancy(occ, 0.5, (1.0, -1.0))
    assert len(world) == 2
    boxes = world.boxes[np.argsort(world.boxes[:, 0])]
    np.testing.assert_array_equal(boxes, [[1.0, 1.5, 1.0, 1.5], [2.0, 3.5, -0.5, 0.5]])
    assert world.distance((2.75, 0.0)) == -0.5  # inside the block, 0.5 from its top and bottom
    assert world.distance((2.75, 0.5)) == 0.0  # on its top edge
    assert world.distance((1.6, 0.7)) == pytest.approx(np.hypot(0.1, 0.3))  # the single cell
    assert world.circles.shape == (0, 3) and world.polygons == []


def test_from_occupancy_bad_input():
    with pytest.raises(tn.InvalidInputError, match="resolution"):
        tn.World.from_occupancy(np.ones((2, 2), bool), 0.0)
    with pytest.raises(tn.InvalidInputError, match="2-D"):
        tn.World.from_occupancy(np.ones(4, bool))
    with pytest.raises(tn.InvalidInputError, match="origin x must be within"):
        tn.World.from_occupancy(np.ones((2, 2), bool), 1.0, (5e9, 0.0))


def test_raster_too_large_is_refused_before_allocating():
    r = gb.run_limited(
        """
        import trinav as tn
        w = tn.World(None, (-1e9, 1e9, -1e9, 1e9))
        try:
            tn.OccupancyGrid.from_world(w, resolution=1e-3, inflation=0.0)
        except tn.InvalidInputError as e:
            print("refused:", e)
        """,
        timeout=60,
        memory_mb=512,
    )
    assert r.returncode == 0 and r.stdout.startswith("refused:") and "cells" in r.stdout, r.stderr


@pytest.mark.parametrize(
    "call",
    [
        "tn.OccupancyGrid.from_world(tn.World([[0, 0, 1]], (0, 160, 0, 160)), 0.01, 0.3)",
        "tn.World(np.random.default_rng(0).uniform(0, 2000, (600_000, 3)) * [1, 1, 0.001],"
        " (0, 2000, 0, 2000))",
    ],
    ids=["rasterise", "build"],
)
def test_long_calls_are_interruptible(call):
    """A signal handler that raises (as Ctrl-C's does) stops a long build or rasterisation:
    the core checks for it as it goes, with the GIL released."""
    r = gb.run_limited(
        f"""
        import signal, numpy as np, trinav as tn
        def stop(*_):
            raise KeyboardInterrupt
        signal.signal(signal.SIGALRM, stop)
        signal.setitimer(signal.ITIMER_REAL, 0.1)
        try:
            {call}
            print("finished")
        except KeyboardInterrupt:
            print("interrupted")
        """,
        timeout=120,
        memory_mb=2048,
    )
    assert r.returncode == 0 and r.stdout.strip() == "interrupted", (r.stdout, r.stderr[-2000:])
