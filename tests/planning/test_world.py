"""tn.World: exact signed clearance to circles, polygons, boxes and walls (against an
independent NumPy brute force), gradients, escape directions, footprint distances, input
validation, and the cases that once crashed or exhausted memory (in capped subprocesses)."""

from __future__ import annotations

import math

import geometry_brute as gb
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
    # Circle centres among the points: the distance there is exactly minus the radius.
    if n and draw(st.booleans()):
        points[0] = circles[0, :2]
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


# --- every shape ---------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("n", [1, 4, 13, 60, 400])
def test_distance_of_every_shape_matches_brute_force(seed, n):
    world, shapes, bounds = gb.random_world(seed, n=n, span=10.0 + n / 4)
    assert len(world) == n
    pts = gb.sample_points(seed + 100, bounds)
    want = gb.world_sd(shapes, bounds, pts)
    got = world.distance(pts)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * (1 + n))
    np.testing.assert_allclose(world.distance_disk(pts, 0.3), want - 0.3, rtol=0, atol=1e-9)
    # Signs: negative exactly inside a solid shape or outside the bounds.
    inside = np.zeros(len(pts), bool)
    for kind, sh in shapes:
        if kind != "wall":
            inside |= gb.obstacle_sd((kind, sh), pts) < -1e-9
    outside = gb.bounds_sd(bounds, pts) < -1e-9
    assert np.all(got[inside | outside] < 0)
    clear = ~inside & ~outside & (np.abs(want) > 1e-9)
    assert np.all(got[clear] > 0)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 30))
def test_gradient_matches_finite_differences(seed, n):
    world, shapes, bounds = gb.random_world(seed, n=n)
    pts = gb.sample_points(seed, bounds, n=300)
    d, g = world.distance_gradient(pts)
    np.testing.assert_allclose(d, world.distance(pts), rtol=0, atol=0)
    norms = np.hypot(*g.T)
    assert np.all((np.abs(norms - 1) < 1e-12) | (norms == 0))
    # Away from ties, boundaries, medial axes and corners the distance is smooth: its slope
    # by central differences of the brute force is the gradient.
    h = 1e-6
    fd = np.column_stack(
        [
            (gb.world_sd(shapes, bounds, pts + [h, 0]) - gb.world_sd(shapes, bounds, pts - [h, 0]))
            / (2 * h),
            (gb.world_sd(shapes, bounds, pts + [0, h]) - gb.world_sd(shapes, bounds, pts - [0, h]))
            / (2 * h),
        ]
    )
    smooth = np.abs(np.hypot(*fd.T) - 1) < 1e-6
    err = np.hypot(*(fd - g).T)
    assert np.all(err[smooth] < 1e-5), pts[smooth][np.argmax(err[smooth])]
    assert smooth.mean() > 0.8


KIND_SETS = [
    ("circle", "polygon", "box", "wall"),
    ("polygon", "box", "wall"),
    ("polygon",),
    ("box",),
    ("wall",),
    ("circle", "wall"),
    (),
]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 30), st.sampled_from(KIND_SETS))
def test_nearest_of_kinds_matches_brute_force(seed, n, kinds):
    world, shapes, bounds = gb.random_world(seed, n=n)
    pts = gb.sample_points(seed, bounds, n=300)
    kind_of = ["circle"] * len(world.circles) + ["polygon"] * len(world.polygons)
    kind_of += ["box"] * len(world.boxes) + ["wall"] * len(world.walls)
    chosen = [s for s, k in zip(shapes, kind_of) if k in kinds]
    want = np.full(len(pts), np.inf)
    for shape in chosen:
        want = np.minimum(want, gb.obstacle_sd(shape, pts))
    d, g = world.nearest_of(pts, kinds)
    np.testing.assert_allclose(d, want, rtol=0, atol=1e-12 * (1 + n))
    cap = float(np.random.default_rng(seed).uniform(-0.5, 3.0))
    dc, gc = world.nearest_of(pts, kinds, cap)
    np.testing.assert_array_equal(dc, np.minimum(d, cap))
    np.testing.assert_array_equal(gc[d <= cap], g[d <= cap])
    assert not gc[d > cap].any()
    # Distance and gradient are those of a World of these shapes alone, in bounds so far
    # out that they never decide (its numbering keeps the order, so ties agree too).
    sub = tn.World(
        world.circles if "circle" in kinds else None,
        (-1e6, 1e6, -1e6, 1e6),
        polygons=world.polygons if "polygon" in kinds else None,
        boxes=world.boxes if "box" in kinds else None,
        walls=world.walls if "wall" in kinds else None,
    )
    if len(chosen):
        ds, gs = sub.distance_gradient(pts)
        np.testing.assert_array_equal(d, ds)
        np.testing.assert_array_equal(g, gs)
    else:
        assert not g.any()


def test_nearest_of_single_point_and_bad_arguments():
    world = tn.World([[0.0, 0.0, 1.0]], (-2, 10, -10, 10), boxes=[[3.0, 4.0, -1.0, 1.0]])
    # The circle (0.5 m) and the bounds (1.5 m) are left out: the box's left side.
    d, g = world.nearest_of([1.5, 0.0], ("box",))
    assert d == 1.5 and np.array_equal(g, [-1.0, 0.0])
    assert world.nearest_of([1.5, 0.0], "box", 1.0)[0] == 1.0
    assert world.nearest_of([1.5, 0.0])[0] == 0.5  # every kind: the circle
    assert world.nearest_of([1.5, 0.0], ())[0] == math.inf
    for kinds in (("boxes",), 5, None, [1]):
        with pytest.raises(tn.InvalidInputError, match="kinds"):
            world.nearest_of([1.0, 0.0], kinds)
    for cap in (math.nan, "x", True):
        with pytest.raises(tn.InvalidInputError, match="cap"):
            world.nearest_of([1.0, 0.0], "box", cap)
    with pytest.raises(tn.InvalidInputError, match="point"):
        world.nearest_of([1.0, math.nan], "box")


def test_gradient_and_escape_at_special_points():
    square = gb.box_vertices((4.0, 6.0, -1.0, 1.0))
    world = tn.World(
        [[0.0, 0.0, 1.0]], (-10, 10, -10, 10), polygons=[square], walls=[[-3.0, 3.0, -3.0, 5.0]]
    )
    # A circle's centre: the distance is minus the radius, the gradient zero, no escape.
    d, g = world.distance_gradient([0.0, 0.0])
    assert d == -1.0 and np.array_equal(g, [0.0, 0.0])
    assert world.escape_direction([0.0, 0.0]) is None
    # On the wall (running up): its left normal, -x.
    d, g = world.distance_gradient([-3.0, 4.0])
    assert d == 0.0 and np.array_equal(g, [-1.0, 0.0])
    # Inside the square, nearer its right side: +x; on its medial axis, the first edge
    # counter-clockwise from the first vertex (the bottom one): -y.
    d, g = world.distance_gradient([5.8, 0.0])
    assert d == pytest.approx(-0.2) and np.allclose(g, [1.0, 0.0])
    d, g = world.distance_gradient([5.0, 0.0])
    assert d == -1.0 and np.allclose(g, [0.0, -1.0])
    # Equally near the circle and the square (1.5 m each): the circle, numbered first.
    d, g = world.distance_gradient([2.5, 0.0])
    assert d == 1.5 and np.allclose(g, [1.0, 0.0])
    e = world.escape_direction(np.array([[7.0, 0.0], [0.0, 0.0], [0.0, 9.5]]))
    np.testing.assert_allclose(e[0], [1.0, 0.0])
    assert np.isnan(e[1]).all()
    np.testing.assert_allclose(e[2], [0.0, -1.0])


def test_escape_direction_points_away_from_the_nearest_shape():
    world, shapes, bounds = gb.random_world(5, n=40)
    pts = gb.sample_points(5, bounds, n=2000)
    e = world.escape_direction(pts)
    d = world.distance(pts)
    ok = ~np.isnan(e[:, 0])
    assert ok.mean() > 0.99
    # A small step along it gains clearance (where the distance is smooth there).
    step = world.distance(pts[ok] + 1e-4 * e[ok]) - d[ok]
    assert np.mean(step > 0.5e-4) > 0.95


# --- footprints ----------------------------------------------------------------------------------

FOOTPRINT = np.array([[0.5, 0.0], [0.2, 0.35], [-0.4, 0.3], [-0.4, -0.3], [0.2, -0.35]])


@pytest.mark.parametrize("seed", range(3))
def test_footprint_distance_matches_brute_force(seed):
    world, shapes, bounds = gb.random_world(seed, n=24)
    rng = np.random.default_rng(seed)
    xmin, xmax, ymin, ymax = bounds
    poses = np.column_stack(
        [
            rng.uniform(xmin - 1, xmax + 1, 60),
            rng.uniform(ymin - 1, ymax + 1, 60),
            rng.uniform(-np.pi, np.pi, 60),
        ]
    )
    got = world.footprint_distance(poses, FOOTPRINT)
    for pose, value in zip(poses, got):
        want, tol = gb.footprint_sd(shapes, bounds, FOOTPRINT, pose)
        # The sampled penetration depth is from above: the truth lies in [want, want + tol].
        assert want - 1e-9 <= value <= want + tol, (pose, value, want)
    # Either orientation of the footprint, one pose at a time.
    assert world.footprint_distance(poses[0], FOOTPRINT[::-1]) == pytest.approx(got[0], abs=1e-12)


def test_footprint_distance_is_zero_at_touching_and_continuous():
    world = tn.World(None, (-5, 5, -5, 5), boxes=[[1.0, 2.0, -1.0, 1.0]])
    sq = gb.box_vertices((-0.5, 0.5, -0.5, 0.5))
    xs = np.linspace(0.0, 1.0, 1001)
    poses = np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)])
    d = world.footprint_distance(poses, sq)
    np.testing.assert_allclose(d, 0.5 - xs, atol=1e-12)  # gap, then minus the depth
    assert world.footprint_distance([0.5, 0.0, 0.0], sq) == 0.0
    assert np.max(np.abs(np.diff(d))) <= 1.0001e-3  # 1-Lipschitz along x
    # The bounds: the worst vertex's signed distance.
    assert world.footprint_distance([-4.25, 0.0, 0.0], sq) == pytest.approx(0.25)
    assert world.footprint_distance([-4.75, 0.0, 0.0], sq) == pytest.approx(-0.25)
    assert world.footprint_distance([-4.25, 0.0, np.pi / 4], sq) == pytest.approx(
        0.75 - np.sqrt(0.5)
    )


@pytest.mark.parametrize(
    ("footprint", "fragment"),
    [
        ([[0, 0], [1, 0]], "footprint has 2 vertices"),
        ([[0, 0], [2, 1], [4, 0], [2, 3]], "footprint is not convex"),
        ([[0, 0], [1, 1], [2, 2]], "footprint is degenerate"),
        ([[0, 0], [1, 0], [np.nan, 1]], "nan"),
        (np.zeros((3, 3)), "(3, 3)"),
    ],
)
def test_bad_footprints_rejected(footprint, fragment):
    world = tn.World([[1.0, 1.0, 0.5]], BOUNDS)
    with pytest.raises(tn.InvalidInputError) as info:
        world.footprint_distance([5.0, 5.0, 0.0], footprint)
    assert fragment in str(info.value)


# --- construction, accessors and bad shapes ------------------------------------------------------


def test_shapes_accessors_and_copies():
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    walls = np.array([[2.0, 2.0, 3.0, 3.0]])
    boxes = np.array([[5.0, 6.0, 5.0, 7.0]])
    world = tn.World(
        circles=[[8.0, 1.0, 0.5]], polygons=[tri], walls=walls, boxes=boxes, bounds=(0, 10, 0, 10)
    )
    assert len(world) == 4
    assert "1 polygons" in repr(world) and "1 walls" in repr(world) and "1 boxes" in repr(world)
    np.testing.assert_array_equal(world.polygons[0], tri)
    np.testing.assert_array_equal(world.walls, walls)
    np.testing.assert_array_equal(world.boxes, boxes)
    for a in (world.circles, world.walls, world.boxes, world.polygons[0]):
        with pytest.raises(ValueError):
            a[0, 0] = 1.0
    world.polygons.append(tri)  # a new list each time
    assert len(world.polygons) == 1
    # The caller's arrays are copied: changing them later changes nothing.
    before = world.distance([2.5, 2.0])
    tri[0] = [9.0, 9.0]
    walls[0] = 0.0
    assert world.distance([2.5, 2.0]) == before
    assert world.distance([0.2, 0.2]) < 0


def test_box_polygon():
    p = tn.box_polygon((1.0, 2.0), (4.0, 2.0), angle=np.pi / 2)
    assert p.shape == (4, 2)
    np.testing.assert_allclose(np.sort(p[:, 0]), [0, 0, 2, 2], atol=1e-12)
    np.testing.assert_allclose(np.sort(p[:, 1]), [0, 0, 4, 4], atol=1e-12)
    world = tn.World(None, (-10, 10, -10, 10), polygons=[p])
    assert world.distance([1.0, 2.0]) == pytest.approx(-1.0)
    with pytest.raises(tn.InvalidInputError, match="width"):
        tn.box_polygon((0, 0), (0.0, 1.0))


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"polygons": [[[0, 0], [2, 1], [4, 0], [2, 3]]]}, "polygon 0 is not convex"),
        ({"polygons": [[[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0]]]}, "polygon 1 has 2 vertices"),
        ({"polygons": [[[0, 0], [1, 1], [2, 2]]]}, "polygon 0 is degenerate"),
        ({"polygons": [[[0, 0], [1, 0], [1, 0], [0, 1]]]}, "polygon 0 is degenerate"),
        ({"polygons": [[[0, 0], [1, 0], [0, np.inf]]]}, "inf"),
        ({"polygons": [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]}, "polygons[0]"),
        ({"polygons": "square"}, "polygons"),
        ({"walls": [[0, 0, 1]]}, "walls"),
        ({"walls": [[0, 0, np.nan, 1]]}, "nan"),
        ({"boxes": [[0, 1, 0, 1], [3, 2, 0, 1]]}, "box 1 must satisfy"),
        ({"boxes": [[0, 1, 0, 2e9]]}, "box 0 ymax must be within +-1e9 m"),
        ({"walls": [[0, 0, -3e9, 1]]}, "wall 0 x2 must be within +-1e9 m"),
        ({"circles": [[1e200, 0.0, 1e200]]}, "circle 0 x must be within +-1e9 m, got 1e200"),
        ({"circles": [[0.0, 0.0, 2e9]]}, "circle 0 radius"),
        ({"circles": [[0, 0, 1]], "bounds": (-1e308, 1e308, -1, 1)}, "bounds xmin must be within"),
        ({"polygons": [[[0, 0], [1, 0], [0, 1e10]]]}, "polygon 0 vertex 2 y"),
    ],
)
def test_bad_shapes_rejected(kwargs, fragment):
    kwargs = {"bounds": BOUNDS, **kwargs}
    with pytest.raises(tn.InvalidInputError) as info:
        tn.World(**kwargs)
    assert fragment in str(info.value)


def test_magnitudes_within_range_are_right():
    # A circle of radius 5e8 through the origin (the 1e200 case, within range).
    world = tn.World([[5e8, 0.0, 5e8]], (-1, 1, -1, 1))
    assert world.distance((0.0, 0.0)) == 0.0
    assert world.distance((-0.5, 0.0)) == pytest.approx(0.5, abs=1e-6)
    big = tn.World([[0.0, 0.0, 1.0]], (-1e9, 1e9, -1e9, 1e9))
    assert big.distance((3.0, 0.0)) == 2.0
    assert big.distance((1e300, 0.0)) == 1e9 - 1e300  # any finite query point
    assert np.isfinite(big.distance_gradient((1e300, -1e300))[1]).all()


# --- reproductions, each in a subprocess with a memory cap and a timeout -------------------------


def test_identical_circles_build_in_bounded_memory():
    r = gb.run_limited(
        """
        import numpy as np, trinav as tn
        w = tn.World(np.tile([[5, 5, 1]], (6000, 1)))
        assert len(w) == 6000 and w._inner.index_stats()["distinct"] == 1
        assert w.distance((5.0, 7.0)) == 1.0 and w.distance((5.0, 5.0)) == -1.0
        print("ok")
        """,
        timeout=60,
        memory_mb=1024,
    )
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]


def test_near_identical_circles_stay_exact_and_bounded():
    r = gb.run_limited(
        """
        import numpy as np, trinav as tn
        n = 6000
        c = np.column_stack([5 + np.arange(n) * 1e-13, np.full(n, 5.0), 1 + np.arange(n) * 1e-13])
        w = tn.World(c)
        s = w._inner.index_stats()
        assert s["entries"] <= 12 * s["cols"] * s["rows"], s
        p = np.random.default_rng(0).uniform(-10, 10, (300, 2))
        want = np.min(np.hypot(p[:, 0, None] - c[:, 0], p[:, 1, None] - c[:, 1]) - c[:, 2], axis=1)
        walls = np.minimum.reduce([p[:, 0] + 10, 10 - p[:, 0], p[:, 1] + 10, 10 - p[:, 1]])
        assert np.allclose(w.distance(p), np.minimum(want, walls), rtol=0, atol=1e-12)
        print("ok")
        """,
        timeout=120,
        memory_mb=1024,
    )
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]


@pytest.mark.parametrize(
    ("code", "fragment"),
    [
        ("tn.World([[0, 0, 1]], (-1e308, 1e308, -1, 1))", "bounds xmin must be within +-1e9 m"),
        ("tn.World([[1e200, 0, 1e200]], (-1, 1, -1, 1)).distance((0, 0))", "circle 0 x"),
        ("tn.World(polygons=[np.zeros((3, 2))])", "polygon 0 is degenerate"),
    ],
)
def test_old_crashes_raise_invalid_input(code, fragment):
    r = gb.run_limited(
        f"""
        import numpy as np, trinav as tn
        try:
            {code}
        except tn.InvalidInputError as e:
            print("InvalidInputError:", e)
        """,
        timeout=60,
        memory_mb=1024,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.startswith("InvalidInputError:") and fragment in r.stdout, r.stdout


def test_a_large_world_builds_in_bounded_memory():
    """180,000 circles and a 1024 x 1024 map of boxes: exact, within a memory cap (and the
    subprocess's timeout guards against a runaway build; the speed is in the benches)."""
    r = gb.run_limited(
        """
        import numpy as np, trinav as tn
        rng = np.random.default_rng(1)
        n = 180_000
        side = (n * 12.0) ** 0.5
        c = np.column_stack(
            [rng.uniform(0, side, n), rng.uniform(0, side, n), rng.uniform(0.2, 0.5, n)]
        )
        w = tn.World(c, (0, side, 0, side))
        p = rng.uniform(0, side, (200, 2))
        d = w.distance(p)
        want = np.min(np.hypot(p[:, 0, None] - c[:, 0], p[:, 1, None] - c[:, 1]) - c[:, 2], axis=1)
        walls = np.minimum.reduce([p[:, 0], side - p[:, 0], p[:, 1], side - p[:, 1]])
        assert np.allclose(d, np.minimum(want, walls), rtol=0, atol=1e-9)
        occ = rng.random((1024, 1024)) < 0.2
        m = tn.World.from_occupancy(occ, 0.05, (-3.0, 2.0))
        assert len(m) > 100_000
        print("ok")
        """,
        timeout=300,
        memory_mb=2048,
    )
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]
