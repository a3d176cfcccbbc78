"""tn.World: exact signed clearance to circles and walls, and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import trinav as tn

coord = st.floats(-30.0, 30.0, allow_nan=False, allow_infinity=False)


def brute_distance(circles: np.ndarray, bounds, points: np.ndarray) -> np.ndarray:
    """Signed clearance by brute force: min over circles of |p - c| - r and the four walls."""
    xmin, xmax, ymin, ymax = bounds
    x, y = points[:, 0], points[:, 1]
    d = np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y])
    for cx, cy, r in circles:
        d = np.minimum(d, np.hypot(x - cx, y - cy) - r)
    return d


@st.composite
def worlds_and_points(draw):
    xmin = draw(st.floats(-20.0, 20.0))
    ymin = draw(st.floats(-20.0, 20.0))
    w = draw(st.floats(0.01, 25.0))
    h = draw(st.floats(0.01, 25.0))
    bounds = (xmin, xmin + w, ymin, ymin + h)
    assume(bounds[0] < bounds[1] and bounds[2] < bounds[3])
    n = draw(st.integers(0, 8))
    circles = np.array(
        [[draw(coord), draw(coord), draw(st.floats(0.0, 6.0))] for _ in range(n)], dtype=float
    ).reshape(n, 3)
    k = draw(st.integers(1, 12))
    points = np.array([[draw(coord), draw(coord)] for _ in range(k)], dtype=float)
    # Points exactly on a circle centre are a known library defect (see the lead's report):
    # keep them a little away from every centre.
    for cx, cy, _ in circles:
        assume(np.all(np.hypot(points[:, 0] - cx, points[:, 1] - cy) > 1e-6))
    return circles, bounds, points


@settings(max_examples=300, deadline=None)
@given(worlds_and_points())
def test_distance_matches_brute_force(data):
    circles, bounds, points = data
    world = tn.World(circles, bounds=bounds)
    got = world.distance(points)
    assert isinstance(got, np.ndarray)
    assert got.shape == (len(points),)
    assert got.dtype == np.float64
    want = brute_distance(circles, bounds, points)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    # A single point gives a plain float, the same value as in the batch.
    for p, d in zip(points, got):
        single = world.distance(p)
        assert isinstance(single, float)
        assert single == pytest.approx(d, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(worlds_and_points(), st.floats(0.0, 5.0))
def test_distance_disk_is_distance_minus_radius(data, radius):
    circles, bounds, points = data
    world = tn.World(circles, bounds=bounds)
    got = world.distance_disk(points, radius)
    want = brute_distance(circles, bounds, points) - radius
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got, world.distance(points) - radius, rtol=0, atol=1e-12)
    assert isinstance(world.distance_disk(points[0], radius), float)


def test_distance_known_values():
    world = tn.World(np.array([[0.0, 0.0, 1.0], [5.0, 0.0, 0.5]]), bounds=(-10, 10, -8, 8))
    pts = np.array(
        [
            [2.0, 0.0],  # 1 m from the unit circle
            [0.5, 0.0],  # inside it: -0.5
            [0.0, -0.6],  # inside it: -0.4
            [3.0, 0.0],  # 2 m from circle 0, 1.5 from circle 1
            [9.5, 7.0],  # 0.5 from the right wall
            [0.0, 7.75],  # 0.25 from the top wall
            [11.0, 0.0],  # outside the bounds: -1
            [-10.0, 3.0],  # on the left wall
            [5.0, 0.5],  # on circle 1's surface
        ]
    )
    want = [1.0, -0.5, -0.4, 1.5, 0.5, 0.25, -1.0, 0.0, 0.0]
    np.testing.assert_allclose(world.distance(pts), want, atol=1e-12)
    np.testing.assert_allclose(world.distance_disk(pts, 0.3), np.array(want) - 0.3, atol=1e-12)


def test_empty_world_is_walls_only():
    rng = np.random.default_rng(3)
    bounds = (-2.0, 3.0, 1.0, 4.0)
    pts = rng.uniform(-4, 6, size=(200, 2))
    for circles in (None, [], np.zeros((0, 3))):
        world = tn.World(circles, bounds=bounds)
        assert len(world) == 0
        assert world.circles.shape == (0, 3)
        np.testing.assert_allclose(
            world.distance(pts), brute_distance(np.zeros((0, 3)), bounds, pts), atol=1e-12
        )


def test_zero_radius_circle_is_a_point_obstacle():
    world = tn.World([[1.0, 1.0, 0.0]], bounds=(-10, 10, -10, 10))
    assert world.distance([4.0, 5.0]) == pytest.approx(5.0, abs=1e-12)
    assert world.distance([1.0, 1.5]) == pytest.approx(0.5, abs=1e-12)


def test_accessors_and_read_only_circles():
    circles = np.array([[1.0, 2.0, 0.5], [3.0, -1.0, 1.0]])
    world = tn.World(circles, bounds=[0, 5, -3, 4])
    assert world.bounds == (0.0, 5.0, -3.0, 4.0)
    assert all(isinstance(b, float) for b in world.bounds)
    assert len(world) == 2
    np.testing.assert_array_equal(world.circles, circles)
    assert world.circles.dtype == np.float64
    with pytest.raises(ValueError):
        world.circles[0, 0] = 9.0
    # Integer and list inputs are accepted.
    w2 = tn.World([[1, 2, 1]], bounds=(0, 5, 0, 5))
    assert w2.distance([1, 4]) == pytest.approx(1.0)
    assert "2 circles" in repr(world)


# --- bad input -----------------------------------------------------------------------------------

BOUNDS = (0.0, 10.0, 0.0, 10.0)


@pytest.mark.parametrize(
    ("circles", "fragment"),
    [
        ([[1.0, 2.0, -0.5]], "-0.5"),
        ([[1.0, 2.0, 1.0], [3.0, 3.0, -2.0]], "circle 1"),
        ([[np.nan, 2.0, 1.0]], "nan"),
        ([[1.0, np.inf, 1.0]], "inf"),
        ([[1.0, 2.0, -np.inf]], "inf"),
        (np.zeros((4, 2)), "(4, 2)"),
        (np.zeros((3,)), "(3,)"),
        (np.zeros((2, 3, 1)), "(2, 3, 1)"),
        ([[1.0, 2.0, 3.0], [1.0, 2.0]], "circles"),
        (np.array([["a", "b", "c"]]), "dtype"),
        pytest.param(
            np.array([[1 + 2j, 0, 1]]),
            "complex",
            marks=pytest.mark.filterwarnings("ignore:Casting complex"),
        ),
        ([[None, 1.0, 1.0]], "circles"),
    ],
)
def test_bad_circles_rejected(circles, fragment):
    with pytest.raises(tn.InvalidInputError) as info:
        tn.World(circles, bounds=BOUNDS)
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, tn.TrinavError)
    assert fragment in str(info.value)


@pytest.mark.parametrize(
    ("bounds", "fragment"),
    [
        ((1.0, 1.0, 0.0, 5.0), "xmin < xmax"),
        ((2.0, 1.0, 0.0, 5.0), "(2.0, 1.0, 0.0, 5.0)"),
        ((0.0, 1.0, 5.0, -5.0), "(0.0, 1.0, 5.0, -5.0)"),
        ((0.0, np.nan, 0.0, 1.0), "nan"),
        ((0.0, 1.0, -np.inf, 1.0), "inf"),
        ((0.0, 1.0, 0.0), "(3,)"),
        ((0.0, 1.0, 0.0, 1.0, 2.0), "(5,)"),
        (("a", "b", "c", "d"), "dtype"),
    ],
)
def test_bad_bounds_rejected(bounds, fragment):
    with pytest.raises(tn.InvalidInputError) as info:
        tn.World([[1.0, 1.0, 0.5]], bounds=bounds)
    assert fragment in str(info.value)


@pytest.mark.parametrize(
    ("points", "fragment"),
    [
        ([np.nan, 0.0], "nan"),
        ([1.0, np.inf], "inf"),
        ([[0.0, 1.0], [2.0, np.nan]], "nan"),
        (np.zeros((3, 3)), "(3, 3)"),
        (np.zeros(3), "(3,)"),
        (np.zeros((2, 2, 2)), "(2, 2, 2)"),
        (["x", "y"], "dtype"),
    ],
)
def test_bad_points_rejected(points, fragment):
    world = tn.World([[1.0, 1.0, 0.5]], bounds=BOUNDS)
    for query in (world.distance, lambda p: world.distance_disk(p, 0.2)):
        with pytest.raises(tn.InvalidInputError) as info:
            query(points)
        assert fragment in str(info.value)


@pytest.mark.parametrize("radius", [-0.1, np.nan, np.inf, "wide"])
def test_bad_disk_radius_rejected(radius):
    world = tn.World([[1.0, 1.0, 0.5]], bounds=BOUNDS)
    with pytest.raises(tn.InvalidInputError) as info:
        world.distance_disk([5.0, 5.0], radius)
    assert "radius" in str(info.value)


def test_clearance_is_one_lipschitz():
    """|d(p) - d(q)| <= |p - q|: the clearance of a random world is 1-Lipschitz."""
    rng = np.random.default_rng(11)
    circles = np.column_stack(
        [rng.uniform(-5, 5, 15), rng.uniform(-5, 5, 15), rng.uniform(0, 1.5, 15)]
    )
    world = tn.World(circles, bounds=(-6, 6, -6, 6))
    p = rng.uniform(-7, 7, size=(2000, 2))
    q = p + rng.normal(scale=0.2, size=p.shape)
    lhs = np.abs(world.distance(p) - world.distance(q))
    assert np.all(lhs <= np.hypot(*(p - q).T) + 1e-12)
    assert math.isfinite(float(lhs.max()))
