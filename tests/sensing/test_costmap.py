"""The layered costmap: marking and clearing, the inflation cost profile against the formula,
the static layer against exact distances, narrow gaps kept open, Rust/twin parity on random
scans, dropped beams, and the validation of every argument."""

from __future__ import annotations

import math

import numpy as np
import pytest
from circle_scan import circle_scan
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

import trinav as tn
from trinav.sensing.costmap import INSCRIBED, LETHAL

BACKENDS = ("rust", "python")


def formula(d: float, radius: float, inflation_radius: float, cost_scaling: float) -> int:
    """The cost of a cell centre `d` m from the nearest obstacle, as the issue states it."""
    if d <= 0:
        return 254
    if d < radius:
        return 253
    if d <= inflation_radius:
        return math.floor(252 * math.exp(-cost_scaling * (d - radius)))
    return 0


def near_step(d: float, *args: float) -> bool:
    """Whether `d` is within rounding of a change of the formula's value."""
    return formula(d - 1e-9, *args) != formula(d + 1e-9, *args)


def centres(cm: tn.Costmap) -> np.ndarray:
    rows, cols = cm.shape
    (ox, oy), res = cm.origin, cm.resolution
    xs, ys = ox + (np.arange(cols) + 0.5) * res, oy + (np.arange(rows) + 0.5) * res
    return np.stack(np.meshgrid(xs, ys), axis=-1)  # (rows, cols, 2)


def marked_at(cm: tn.Costmap, x: float, y: float) -> bool:
    return bool(cm.obstacles[cm.world_to_cell(x, y)])


@pytest.mark.parametrize("backend", BACKENDS)
def test_marking_and_clearing_on_hand_made_scans(backend):
    cm = tn.Costmap(tn.World(bounds=(0, 10, 0, 10)), 0.2, backend=backend)
    pose = (1.025, 5.025, 0.0)
    # Three returns straight ahead, the farthest first: marks at x = 5, 4 and 3 m.
    for r in (4.0, 3.0, 2.0):
        assert cm.update(pose, [r], [0.0], 8.0)
    assert all(marked_at(cm, x, 5.025) for x in (3.025, 4.025, 5.025))
    assert cm.obstacles.sum() == 3
    # A return at 3.5 m clears the marks it passes (3 and 4 m), marks its endpoint, and
    # leaves the one behind it.
    assert cm.update(pose, [3.5], [0.0], 8.0)
    assert [marked_at(cm, x, 5.025) for x in (3.025, 4.025, 4.525, 5.025)] == [
        False,
        False,
        True,
        True,
    ]
    # The same scan again changes nothing.
    assert not cm.update(pose, [3.5], [0.0], 8.0)
    # A miss clears up to range_max (4 m: up to x = 5.025, that cell included).
    assert cm.update(pose, [4.0], [0.0], 4.0)
    assert cm.obstacles.sum() == 0
    assert np.array_equal(cm.costs, cm.static_costs)
    # A beam sideways: the cell of (1.025, 7.025), 2 m along +y.
    assert cm.update(pose, [2.0], [math.pi / 2], 8.0)
    assert np.argwhere(cm.obstacles).tolist() == [list(cm.world_to_cell(1.025, 7.025))]


@pytest.mark.parametrize("backend", BACKENDS)
def test_clearing_never_lowers_the_static_layer(backend):
    world = tn.World(np.array([[5.0, 5.0, 0.5]]), bounds=(0, 10, 0, 10))
    cm = tn.Costmap(world, 0.2, backend=backend)
    static = cm.static_costs
    # A (false) miss straight through the known circle.
    cm.update((2.0, 5.0, 0.0), [8.0], [0.0], 6.0)
    assert np.array_equal(cm.costs, static)
    assert cm.costs[cm.world_to_cell(5.0, 5.0)] == LETHAL


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_inflation_profile_of_one_mark_follows_the_formula(backend):
    radius, config = 0.3, tn.CostmapConfig(inflation_radius=0.9, cost_scaling=3.0)
    cm = tn.Costmap(tn.World(bounds=(0, 8, 0, 8)), radius, config, backend=backend)
    assert cm.update((1.025, 4.025, 0.0), [3.0], [0.0], 8.0)
    (mr, mc) = cm.world_to_cell(4.025, 4.025)
    assert np.argwhere(cm.obstacles).tolist() == [[mr, mc]]
    costs = cm.costs
    seen = set()
    for row in range(mr - 25, mr + 26):
        for col in range(mc - 25, mc + 26):
            d = 0.05 * math.hypot(row - mr, col - mc)  # centre to centre
            want = formula(d, radius, 0.9, 3.0)
            assert costs[row, col] == want, (row, col, d)
            seen.add(want)
    # The profile covers every regime: lethal, inscribed, the decay, zero.
    assert {254, 253, 0} <= seen and len(seen) > 50


def test_the_static_profile_around_a_circle_follows_the_formula():
    radius, infl, k = 0.25, 1.0, 4.0
    world = tn.World(np.array([[3.0, 3.0, 0.6]]), bounds=(0, 6, 0, 6))
    cm = tn.Costmap(world, radius, tn.CostmapConfig(inflation_radius=infl, cost_scaling=k))
    p = centres(cm)
    d_circle = np.hypot(p[..., 0] - 3.0, p[..., 1] - 3.0) - 0.6
    d_bounds = np.minimum.reduce([p[..., 0], 6 - p[..., 0], p[..., 1], 6 - p[..., 1]])
    d = np.minimum(d_circle, d_bounds)
    costs = cm.costs
    for (row, col), dist in np.ndenumerate(d):
        args = (float(dist), radius, infl, k)
        assert costs[row, col] == formula(*args) or near_step(*args), (row, col, dist)


def test_the_static_layer_is_the_cost_of_the_exact_distance():
    world = tn.World(
        np.array([[2.0, 2.0, 0.5], [6.1, 1.3, 0.3]]),
        bounds=(0.0, 8.02, 0.0, 5.0),
        polygons=[tn.box_polygon((4.0, 3.5), (1.2, 0.5), angle=0.4)],
        boxes=np.array([[6.5, 7.2, 3.0, 4.4]]),
        walls=np.array([[1.0, 4.2, 3.3, 3.6]]),
    )
    radius, config = 0.3, tn.CostmapConfig(resolution=0.05)
    cm = tn.Costmap(world, radius, config)
    grid = tn.OccupancyGrid.from_world(world, 0.05, 0.0)
    assert cm.shape == grid.occupied.shape and cm.origin == grid.origin
    d = world.distance(centres(cm).reshape(-1, 2)).reshape(cm.shape)
    want = np.vectorize(lambda v: formula(v, radius, 0.6, 5.0), otypes=[np.uint8])(d)
    static = cm.static_costs
    # The wall, of zero thickness, makes the cells it crosses lethal; only cells whose
    # closed square it meets (crossed, or touched at an edge or corner) differ from the
    # cost of their centre's distance.
    x1, y1, x2, y2 = 1.0, 4.2, 3.3, 3.6
    t = np.linspace(0, 1, 20_001)
    xs, ys = x1 + t * (x2 - x1), y1 + t * (y2 - y1)
    crossed = {cm.world_to_cell(x, y) for x, y in zip(xs, ys)}
    touched = {
        (math.floor((y + ey) / 0.05), math.floor((x + ex) / 0.05))
        for x, y in zip(xs, ys)
        for ex in (-1e-9, 1e-9)
        for ey in (-1e-9, 1e-9)
    }
    differ = {tuple(c) for c in np.argwhere(static != want).tolist()}
    assert differ <= touched
    assert all(static[c] == LETHAL for c in crossed)
    # Cells whose centre is past the bounds are lethal (the last column: centres at 8.025 m).
    assert (static[:, -1] == LETHAL).all() and d[0, -1] < 0


@pytest.mark.parametrize("angle", [0.0, 0.3, math.pi / 4, 1.1, math.pi / 2, 2.5])
def test_a_gap_of_two_radii_and_a_tenth_keeps_a_passable_band(angle):
    radius = 0.3
    cm_ok = gap_costmap(angle, 2 * radius + 0.1, radius)
    cm_shut = gap_costmap(angle, 2 * radius - 0.05, radius)
    for cm, want in ((cm_ok, True), (cm_shut, False)):
        free, s, n = gap_cells(cm, angle)
        inside = free & (np.abs(n) < 2 * radius) & (np.abs(s) < 2.0)
        labels, count = ndimage.label(inside)  # 4-connected
        through = any(
            ((labels == k) & (s < -1.5)).any() and ((labels == k) & (s > 1.5)).any()
            for k in range(1, count + 1)
        )
        assert through == want, (angle, want)


def gap_costmap(angle: float, gap: float, radius: float) -> tn.Costmap:
    """Two 5 x 1 m boxes along direction `angle` through (5, 5), `gap` m apart."""
    u = np.array([math.cos(angle), math.sin(angle)])
    nrm = np.array([-u[1], u[0]])
    boxes = [
        tn.box_polygon(
            tuple(np.array([5.0, 5.0]) + side * (gap / 2 + 0.5) * nrm), (5.0, 1.0), angle
        )
        for side in (-1, 1)
    ]
    world = tn.World(None, bounds=(0, 10, 0, 10), polygons=boxes)
    return tn.Costmap(world, radius)


def gap_cells(cm: tn.Costmap, angle: float):
    """Cells below INSCRIBED, and each centre's coordinates along and across the gap."""
    p = centres(cm) - 5.0
    s = p[..., 0] * math.cos(angle) + p[..., 1] * math.sin(angle)
    n = -p[..., 0] * math.sin(angle) + p[..., 1] * math.cos(angle)
    return cm.costs < INSCRIBED, s, n


CIRCLES = st.lists(
    st.tuples(st.floats(0.5, 5.5), st.floats(0.5, 4.5), st.floats(0.05, 0.6)),
    min_size=1,
    max_size=8,
)


@settings(max_examples=25, deadline=None)
@given(
    circles=CIRCLES,
    known=st.integers(0, 8),
    poses=st.lists(
        st.tuples(st.floats(0.0, 6.0), st.floats(0.0, 5.0), st.floats(-4.0, 4.0)),
        min_size=1,
        max_size=4,
    ),
    beams=st.integers(1, 120),
    seed=st.integers(0, 2**32 - 1),
    obstacle_range=st.one_of(st.none(), st.floats(0.5, 4.0)),
    sigma=st.sampled_from([0.0, 0.01, 0.02, 0.05]),
)
def test_rust_and_the_twin_agree_on_random_scans(
    circles, known, poses, beams, seed, obstacle_range, sigma
):
    rng = np.random.default_rng(seed)
    truth = np.array(circles)
    bounds = (0.0, 6.0, 0.0, 5.0)
    world = tn.World(truth[:known], bounds=bounds)
    config = tn.CostmapConfig(
        resolution=0.1, inflation_radius=0.5, cost_scaling=4.0, obstacle_range=obstacle_range
    )
    maps = [tn.Costmap(world, 0.2, config, range_noise_std=sigma, backend=b) for b in BACKENDS]
    assert np.array_equal(maps[0].static_costs, maps[1].static_costs)
    angles = np.sort(rng.uniform(-math.pi, math.pi, beams))
    for pose in poses:
        ranges = circle_scan(truth, bounds, pose, angles, 3.0)
        ranges[rng.random(beams) < 0.1] = np.nan
        ranges += rng.normal(0, 0.02, beams)
        ranges = np.abs(ranges)
        flags = [m.update(pose, ranges, angles, 3.0) for m in maps]
        assert flags[0] == flags[1]
        assert np.array_equal(maps[0].obstacles, maps[1].obstacles)
        assert np.array_equal(maps[0].costs, maps[1].costs)
    assert np.array_equal(maps[0].sensed_points(), maps[1].sensed_points())


@pytest.mark.parametrize("backend", BACKENDS)
def test_dropped_beams_are_skipped(backend):
    world = tn.World(np.array([[4.0, 4.0, 0.5]]), bounds=(0, 8, 0, 8))
    angles = np.arange(90) * 2 * math.pi / 90
    ranges = circle_scan(
        np.array([[4.0, 4.0, 0.5], [2.0, 6.0, 0.3]]), world.bounds, (2, 2, 0), angles, 5.0
    )
    dropped = ranges.copy()
    dropped[::3] = np.nan
    dropped[1::7] = np.inf
    a = tn.Costmap(world, 0.2, backend=backend)
    b = tn.Costmap(world, 0.2, backend=backend)
    a.update((2, 2, 0), dropped, angles, 5.0)
    keep = np.isfinite(dropped)
    b.update((2, 2, 0), ranges[keep], angles[keep], 5.0)
    assert np.array_equal(a.obstacles, b.obstacles) and np.array_equal(a.costs, b.costs)
    c = tn.Costmap(world, 0.2, backend=backend)
    assert not c.update((2, 2, 0), np.full(90, np.nan), angles, 5.0)
    assert c.obstacles.sum() == 0


def test_sensed_points_are_what_the_map_lacks():
    known = np.array([[3.0, 3.0, 0.5]])
    unknown = np.array([[6.0, 5.0, 0.4]])
    world = tn.World(known, bounds=(0, 9, 0, 8))
    cm = tn.Costmap(world, 0.25)
    angles = np.arange(720) * 2 * math.pi / 720
    pose = (4.5, 2.0, 0.3)
    ranges = circle_scan(np.vstack([known, unknown]), world.bounds, pose, angles, 20.0)
    cm.update(pose, ranges, angles, 20.0)
    pts = cm.sensed_points()
    half_diag = cm.resolution * math.sqrt(0.5)
    # Each one is a cell centre next to some surface, and none is inside the map's obstacles.
    truth = tn.World(np.vstack([known, unknown]), bounds=world.bounds)
    assert (np.abs(truth.distance(pts)) <= half_diag + 1e-9).all()
    assert (world.distance(pts) > 0).all()
    # The unknown circle's visible side is there, about half its circumference in cells.
    near_unknown = np.abs(np.hypot(pts[:, 0] - 6.0, pts[:, 1] - 5.0) - 0.4) <= half_diag
    assert near_unknown.sum() >= 0.4 * math.pi * 0.4 / cm.resolution
    # lethal(): the cells at or above the threshold, same resolution and origin.
    grid = cm.lethal()
    assert grid.resolution == cm.resolution and grid.origin == cm.origin
    assert np.array_equal(grid.occupied, cm.costs >= INSCRIBED)
    assert np.array_equal(cm.lethal(LETHAL).occupied, cm.costs == LETHAL)
    # near=(x, y, radius): exactly the points within radius of (x, y), in the same order,
    # wherever the window falls (inside, across an edge, off the map).
    for x, y, radius in [(6.0, 5.0, 0.7), (4.5, 2.0, 3.0), (0.2, 7.9, 2.5), (30.0, 30.0, 5.0)]:
        want = pts[np.hypot(pts[:, 0] - x, pts[:, 1] - y) <= radius]
        assert np.array_equal(cm.sensed_points(near=(x, y, radius)), want)
    with pytest.raises(tn.InvalidInputError, match="near"):
        cm.sensed_points(near=(1.0, math.nan, 2.0))


def test_the_costs_are_a_read_only_copy():
    cm = tn.Costmap(tn.World(bounds=(0, 2, 0, 2)), 0.2)
    costs = cm.costs
    assert costs.dtype == np.uint8 and not costs.flags.writeable
    with pytest.raises(ValueError):
        costs[0, 0] = 0
    assert cm.obstacles.dtype == np.bool_
    assert cm.shape == (40, 40) and cm.world_to_cell(0.07, 1.99) == (39, 1)
    assert cm.cell_center(39, 1) == pytest.approx((0.075, 1.975))
    assert (tn.Costmap.LETHAL, tn.Costmap.INSCRIBED) == (LETHAL, INSCRIBED) == (254, 253)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "call, match",
    [
        (lambda cm: cm.update((1.0, np.nan, 0.0), [1.0], [0.0], 5.0), "pose y"),
        (lambda cm: cm.update((1.0, 1.0), [1.0], [0.0], 5.0), "pose"),
        (lambda cm: cm.update((1.0, 1.0, 0.0), [1.0, 2.0], [0.0], 5.0), "ranges"),
        (lambda cm: cm.update((1.0, 1.0, 0.0), [-1.0], [0.0], 5.0), "range 0"),
        (lambda cm: cm.update((1.0, 1.0, 0.0), [1.0], [np.inf], 5.0), "angles"),
        (lambda cm: cm.update((1.0, 1.0, 0.0), [1.0], [0.0], 0.0), "range_max"),
        (lambda cm: cm.update((1.0, 1.0, 0.0), [1.0], [0.0], np.nan), "range_max"),
        (lambda cm: cm.update((2e9, 1.0, 0.0), [1.0], [0.0], 5.0), "pose x"),
        (lambda cm: cm.update((1.0, 1.0, 0.0), ["a"], [0.0], 5.0), "ranges"),
        (lambda cm: cm.lethal(0), "threshold"),
        (lambda cm: cm.lethal(1.5), "threshold"),
        (lambda cm: cm.world_to_cell(5.0, 1.0), "outside"),
        (lambda cm: cm.cell_center(0, 400), "outside"),
    ],
)
def test_bad_calls_are_refused_naming_the_value(backend, call, match):
    cm = tn.Costmap(tn.World(bounds=(0, 4, 0, 4)), 0.2, backend=backend)
    before = cm.costs
    with pytest.raises(tn.TrinavError, match=match):
        call(cm)
    assert np.array_equal(cm.costs, before)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: tn.CostmapConfig(resolution=0.0), "resolution"),
        (lambda: tn.CostmapConfig(inflation_radius=-0.1), "inflation_radius"),
        (lambda: tn.CostmapConfig(cost_scaling=np.nan), "cost_scaling"),
        (lambda: tn.CostmapConfig(obstacle_range=0.0), "obstacle_range"),
        (lambda: tn.CostmapConfig(noise_sigmas=-1.0), "noise_sigmas"),
        (lambda: tn.Costmap(tn.World(), 0.2, range_noise_std=-0.01), "range_noise_std"),
        (lambda: tn.Costmap(tn.World(), 0.2, range_noise_std=np.nan), "range_noise_std"),
        (lambda: tn.Costmap(tn.World(), -0.2), "radius"),
        (lambda: tn.Costmap("map", 0.2), "world"),
        (lambda: tn.Costmap(tn.World(), 0.2, config={"resolution": 0.1}), "config"),
        (lambda: tn.Costmap(tn.World(), 0.2, backend="c"), "backend"),
        (lambda: tn.Costmap(tn.World(), 0.2, tn.CostmapConfig(resolution=1e-4)), "cells"),
        (
            lambda: tn.Costmap(
                tn.World(), 0.2, tn.CostmapConfig(resolution=1e-4), backend="python"
            ),
            "cells",
        ),
    ],
)
def test_bad_construction_is_refused_naming_the_value(make, match):
    with pytest.raises(tn.InvalidInputError, match=match):
        make()


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("angle", [0.0, 0.4, math.pi / 4])
def test_returns_from_what_the_map_shows_mark_nothing(backend, angle):
    # Scans of known obstacles from both sides of a narrow known gap: the map explains every
    # return, so no cell is marked and the gap's costs stay the static layer's.
    world = tn.World(
        None,
        bounds=(0, 10, 0, 10),
        polygons=[
            tn.box_polygon(
                tuple(
                    np.array([5.0, 5.0]) + s * 0.85 * np.array([-math.sin(angle), math.cos(angle)])
                ),
                (5.0, 1.0),
                angle,
            )
            for s in (-1, 1)
        ],
    )
    cm = tn.Costmap(world, 0.3, backend=backend)
    lidar = tn.Lidar(beams=720)
    static = cm.static_costs
    u = np.array([math.cos(angle), math.sin(angle)])
    for side in (-1.0, 1.0):
        for along in (-3.0, 0.0, 3.0):
            x, y = 5.0 + along * u - side * 1.5 * np.array([-u[1], u[0]])
            ranges = lidar.scan(world, (x, y, 0.3))
            assert (ranges < lidar.range_max).any()
            cm.update((x, y, 0.3), ranges, lidar.angles(), lidar.range_max)
    assert not cm.obstacles.any() and len(cm.sensed_points()) == 0
    assert np.array_equal(cm.costs, static)


SCAN_VALUES = st.one_of(
    st.floats(-2.0, 1e10),
    st.sampled_from([math.nan, math.inf, -math.inf, -0.0, 1e9, -1e9, 1e9 * (1 + 1e-15)]),
)


@settings(max_examples=300, deadline=None)
@given(
    pose=st.lists(SCAN_VALUES, min_size=3, max_size=3),
    pose_kind=st.sampled_from(["tuple", "list", "array"]),
    ranges=st.lists(SCAN_VALUES, min_size=0, max_size=6),
    angles=st.lists(SCAN_VALUES, min_size=0, max_size=6),
    range_max=SCAN_VALUES,
)
def test_the_fast_path_takes_exactly_the_scans_the_checks_pass(
    pose, pose_kind, ranges, angles, range_max
):
    from trinav.errors import InvalidInputError
    from trinav.sensing.costmap import _checked_scan, _plain_scan

    p = {"tuple": tuple(pose), "list": list(pose), "array": np.array(pose)}[pose_kind]
    args = (p, np.array(ranges, dtype=np.float64), np.array(angles, dtype=np.float64), range_max)
    plain = _plain_scan(*args)
    try:
        checked = _checked_scan(*args)
    except InvalidInputError:
        assert plain is None
        return
    if len(ranges) == len(angles):
        assert plain is not None  # a valid scan in the core's form takes the fast path
    if plain is not None:
        assert plain[0] == checked[0] and plain[3] == checked[3]
        assert np.array_equal(plain[1], checked[1], equal_nan=True)
        assert np.array_equal(plain[2], checked[2])


def _segments_distance(p: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """``(n,)`` distance (m) from points ``p (n, 2)`` to the nearest segment ``(m, 4)``."""
    if len(seg) == 0:
        return np.full(len(p), np.inf)
    a, d = seg[None, :, :2], seg[None, :, 2:] - seg[None, :, :2]
    rel = p[:, None, :] - a
    t = np.clip((rel * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0.0, 1.0)
    return np.hypot(*np.moveaxis(rel - t[..., None] * d, -1, 0)).min(axis=1)


def exact_clearance(p: np.ndarray, circles, polygons, walls, bounds) -> np.ndarray:
    """Unsigned distance (m) from points ``p (n, 2)`` to the nearest surface among circles,
    convex polygons (0 inside), walls and the bounds, by geometry computed here."""
    xmin, xmax, ymin, ymax = bounds
    edges = [np.asarray(walls, dtype=float).reshape(-1, 4)]
    edges += [np.hstack([q, np.roll(q, -1, axis=0)]) for q in polygons]
    out = np.minimum.reduce([p[:, 0] - xmin, xmax - p[:, 0], p[:, 1] - ymin, ymax - p[:, 1]])
    out = np.minimum(out, _segments_distance(p, np.vstack(edges)))
    for q in polygons:
        e = np.roll(q, -1, axis=0) - q
        cross = e[None, :, 0] * (p[:, None, 1] - q[None, :, 1]) - e[None, :, 1] * (
            p[:, None, 0] - q[None, :, 0]
        )
        out = np.where((cross >= 0).all(axis=1) | (cross <= 0).all(axis=1), 0.0, out)
    c = np.asarray(circles, dtype=float).reshape(-1, 3)
    if len(c):
        d = np.hypot(p[:, None, 0] - c[:, 0], p[:, None, 1] - c[:, 1]) - c[:, 2]
        out = np.minimum(out, np.abs(d).min(axis=1))
    return out


NOISY_BOUNDS = (0.0, 12.0, 0.0, 10.0)
NOISY_CIRCLES = np.array([[3.0, 3.0, 0.6], [8.5, 2.5, 0.4], [6.0, 7.5, 0.8], [9.5, 7.0, 0.3]])
NOISY_POLYGONS = [
    tn.box_polygon((5.5, 4.2), (1.4, 0.6), 0.5),
    np.array([[1.0, 6.5], [2.6, 6.8], [1.8, 8.4]]),
]
NOISY_WALLS = np.array([[10.5, 1.0, 10.5, 4.5], [0.5, 9.2, 4.0, 9.2]])


def noisy_scans(world: tn.World, sigma: float, seed: int, n: int):
    """`n` noisy 360-beam scans of `world` from seeded free poses at distinct times (the
    lidar's noise is drawn from its seed and the time)."""
    rng = np.random.default_rng(seed)
    lidar = tn.Lidar(beams=360, range_max=6.0, noise_std=sigma, seed=seed)
    k = 0
    while k < n:
        pose = np.array([rng.uniform(0.5, 11.5), rng.uniform(0.5, 9.5), rng.uniform(-3, 3)])
        if world.distance(pose[:2]) < 0.5:
            continue
        yield pose, lidar.scan(world, pose, t=0.1 * k), lidar
        k += 1


@pytest.mark.parametrize("sigma", [0.02, 0.05])
@pytest.mark.parametrize("seed", [0, 1])
def test_a_noisy_lidar_marks_nothing_beside_mapped_shapes(sigma, seed):
    world = tn.World(NOISY_CIRCLES, polygons=NOISY_POLYGONS, walls=NOISY_WALLS, bounds=NOISY_BOUNDS)
    fixed = tn.Costmap(world, 0.3, range_noise_std=sigma)
    # The same scans into a costmap told of no noise: the noise band around the map.
    naive = tn.Costmap(world, 0.3)
    assert fixed.explained_distance == pytest.approx(0.05 * math.sqrt(0.5) + 5.0 * sigma)
    static = fixed.static_costs
    ever = np.zeros(fixed.shape, dtype=bool)
    for pose, ranges, lidar in noisy_scans(world, sigma, seed, 150):
        fixed.update(pose, ranges, lidar.angles(), lidar.range_max)
        naive.update(pose, ranges, lidar.angles(), lidar.range_max)
        assert not fixed.obstacles.any()
        assert (fixed.costs >= static).all()
        ever |= naive.obstacles
    assert np.array_equal(fixed.costs, static)
    # Without the tolerance the noise marks cells beside the map: every one of them lies
    # within the noise band of a mapped surface (exact geometry), none beyond it.
    marks = centres(naive)[ever]
    assert len(marks) > 20
    d = exact_clearance(marks, NOISY_CIRCLES, NOISY_POLYGONS, NOISY_WALLS, NOISY_BOUNDS)
    assert (d > 0.05 * math.sqrt(0.5)).any() and (d <= fixed.explained_distance).all()


@pytest.mark.parametrize("sigma", [0.02, 0.05])
def test_a_noisy_lidar_still_marks_what_the_map_lacks(sigma):
    unknown = np.array([[4.5, 6.0, 0.3], [8.0, 5.0, 0.4], [1.5, 1.2, 0.25]])
    truth = tn.World(
        np.vstack([NOISY_CIRCLES, unknown]),
        polygons=NOISY_POLYGONS,
        walls=NOISY_WALLS,
        bounds=NOISY_BOUNDS,
    )
    world = tn.World(NOISY_CIRCLES, polygons=NOISY_POLYGONS, walls=NOISY_WALLS, bounds=NOISY_BOUNDS)
    cm = tn.Costmap(world, 0.3, range_noise_std=sigma)
    for pose, ranges, lidar in noisy_scans(truth, sigma, 7, 60):
        cm.update(pose, ranges, lidar.angles(), lidar.range_max)
    marks = centres(cm)[cm.obstacles]
    to_unknown = np.abs(
        np.hypot(marks[:, None, 0] - unknown[:, 0], marks[:, None, 1] - unknown[:, 1])
        - unknown[:, 2]
    )
    # Every mark is a return of an unmapped circle (within the noise and a cell of its
    # surface), and each unmapped circle is marked all around.
    assert (to_unknown.min(axis=1) <= 6 * sigma + 0.05).all()
    for j, (x, y, _r) in enumerate(unknown):
        near = marks[to_unknown[:, j] <= 6 * sigma + 0.05]
        bearings = np.arctan2(near[:, 1] - y, near[:, 0] - x)
        assert len(np.unique(np.floor((bearings + math.pi) / (math.pi / 4)))) >= 4, j
