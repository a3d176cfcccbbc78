"""tn.Lidar: both backends against an analytic ray caster written here (plain math, one beam
at a time), Rust/twin parity on random worlds, the edge cases (a tangent beam, a beam along
a wall, a sensor on a surface, inside an obstacle, on or outside the bounds, movers at time
t), noise and dropout determinism and statistics, and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import trinav as tn

TAU = 2.0 * math.pi
BACKENDS = ("rust", "python")


# The oracle: the first t >= 0 where the beam meets a closed obstacle, by plain algebra.
def ray_circle(o, d, c):
    wx, wy = c[0] - o[0], c[1] - o[1]
    b = wx * d[0] + wy * d[1]
    disc = b * b - (wx * wx + wy * wy - c[2] * c[2])
    if disc < 0:
        return math.inf
    t = b - math.sqrt(disc)
    return t if t >= 0 else math.inf


def ray_segment(o, d, a, b):
    ex, ey = b[0] - a[0], b[1] - a[1]
    wx, wy = a[0] - o[0], a[1] - o[1]
    den = d[0] * ey - d[1] * ex
    if den == 0:
        if wx * d[1] - wy * d[0] != 0:
            return math.inf
        t1 = wx * d[0] + wy * d[1]
        t2 = (b[0] - o[0]) * d[0] + (b[1] - o[1]) * d[1]
        return min(t1, t2) if t1 >= 0 and t2 >= 0 else math.inf
    t = (wx * ey - wy * ex) / den
    s = (wx * d[1] - wy * d[0]) / den
    return t if t >= 0 and 0 <= s <= 1 else math.inf


def outlines(world, movers):
    circles = [tuple(c) for c in world.circles] + [tuple(m) for m in movers]
    segs = []

    def ring(v):
        segs.extend((tuple(v[i]), tuple(v[(i + 1) % len(v)])) for i in range(len(v)))

    for v in world.polygons:
        ring(np.asarray(v))
    xmin, xmax, ymin, ymax = world.bounds
    for x0, x1, y0, y1 in list(world.boxes) + [(xmin, xmax, ymin, ymax)]:
        ring([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
    segs.extend(((w[0], w[1]), (w[2], w[3])) for w in world.walls)
    return circles, segs


def oracle(world, pose, beams, range_max, fov, movers=()):
    """Ranges and, per beam, whether it grazes something (within 1e-7 of a tangent or of a
    segment end), where the first hit is ill-conditioned. The sensor is not in the solid."""
    circles, segs = outlines(world, movers)
    with np.errstate(all="ignore"):  # a nearly parallel segment's quotient overflows to inf
        return _oracle(circles, segs, pose, beams, range_max, fov)


def _oracle(circles, segs, pose, beams, range_max, fov):
    out, graze = [], []
    for k in range(beams):
        rel = k * TAU / beams if fov == TAU else -0.5 * fov + k * fov / (beams - 1)
        a = pose[2] + rel
        d = (math.cos(a), math.sin(a))
        o = (pose[0], pose[1])
        t, g = range_max, False
        for c in circles:
            t = min(t, ray_circle(o, d, c))
            g |= abs(abs((c[0] - o[0]) * d[1] - (c[1] - o[1]) * d[0]) - c[2]) < 1e-7
        for a_, b_ in segs:
            t = min(t, ray_segment(o, d, a_, b_))
            for p in (a_, b_):
                g |= abs((p[0] - o[0]) * d[1] - (p[1] - o[1]) * d[0]) < 1e-7
        out.append(t)
        graze.append(g)
    return np.array(out), np.array(graze)


def check_against_oracle(world, pose, lidar, t=0.0, movers=()):
    placed = [m.at(t) for m in movers]
    want, graze = oracle(world, pose, lidar.beams, lidar.range_max, lidar.fov, placed)
    for be in BACKENDS:
        got = lidar.scan(world, pose, t=t, movers=movers, backend=be)
        assert got.shape == (lidar.beams,) and got.dtype == np.float64
        bad = (np.abs(got - want) > 1e-9) & ~graze
        assert not bad.any(), (be, np.flatnonzero(bad), got[bad], want[bad])
    return want


BOUNDS = (-10.0, 10.0, -8.0, 8.0)
WORLDS = {
    "circles": tn.World(
        circles=np.array([[3.0, 0.5, 1.0], [-2.0, 2.0, 0.5], [0.5, -4.0, 2.0]]), bounds=BOUNDS
    ),
    "polygons": tn.World(
        circles=np.zeros((0, 3)),
        bounds=BOUNDS,
        polygons=[
            np.array([[2.0, -1.0], [4.0, -1.5], [3.5, 2.0]]),
            tn.box_polygon((-3.0, -2.0), (1.5, 0.8), angle=0.7),
        ],
    ),
    "boxes": tn.World.from_occupancy(
        np.array([[1, 0, 0, 1], [0, 0, 0, 0], [0, 1, 1, 0], [0, 0, 0, 0]], dtype=bool),
        resolution=2.0,
        origin=(-4.0, -4.0),
    ),
    "walls": tn.World(
        circles=np.zeros((0, 3)),
        bounds=BOUNDS,
        walls=np.array([[1.0, -3.0, 1.0, 3.0], [-5.0, 4.0, 5.0, 5.0], [-2.0, -1.0, -4.0, -5.0]]),
    ),
    "bounds": tn.World(circles=np.zeros((0, 3)), bounds=BOUNDS),
}


@pytest.mark.parametrize("name", sorted(WORLDS))
@pytest.mark.parametrize(
    "lidar",
    [tn.Lidar(), tn.Lidar(beams=37, range_max=30.0, fov=2.5), tn.Lidar(beams=1, range_max=4.0)],
    ids=["full", "partial", "one"],
)
def test_ranges_equal_analytic_ray_casting(name, lidar):
    world = WORLDS[name]
    rng = np.random.default_rng(1)
    xmin, xmax, ymin, ymax = world.bounds
    checked = 0
    while checked < 6:
        pose = (rng.uniform(xmin, xmax), rng.uniform(ymin, ymax), rng.uniform(-4, 4))
        if world.distance(pose[:2]) <= 0:
            continue
        want = check_against_oracle(world, pose, lidar)
        checked += 1
    assert np.isfinite(want).all()


def test_movers_are_seen_where_they_are_at_time_t():
    world = WORLDS["bounds"]
    mover = tn.MovingCircle(position=(2.0, -3.0), velocity=(0.0, 1.5), radius=0.5)
    lidar = tn.Lidar(beams=4, range_max=9.0)
    for t in (0.0, 1.0, 2.0, 3.5):
        check_against_oracle(world, (0.0, 0.0, 0.0), lidar, t=t, movers=[mover])
    # At t = 2 its centre is at (2, 0): 1.5 m ahead; at t = 0 the beam passes under it.
    assert lidar.scan(world, (0.0, 0.0, 0.0), t=2.0, movers=[mover])[0] == pytest.approx(
        1.5, abs=1e-12
    )
    assert lidar.scan(world, (0.0, 0.0, 0.0), t=0.0, movers=[mover])[0] == 9.0


def test_waypoint_movers_are_seen_where_they_are_at_time_t():
    # A patrol across the beam straight ahead and a loop behind the sensor, with a
    # constant-velocity mover beside them.
    world = WORLDS["circles"]
    patrol = tn.WaypointMover([(1.5, -2.0), (1.5, 2.0)], speed=1.0, radius=0.4, loop=True)
    ring = tn.WaypointMover([(-1, -1), (-1, 1), (-3, 1), (-3, -1)], 0.8, 0.3, loop=True)
    line = tn.MovingCircle((0.0, 5.0), (0.2, -0.5), 0.5)
    lidar = tn.Lidar(beams=90, range_max=9.0)
    for t in (0.0, 1.0, 2.0, 3.3, 6.0, 11.7):
        check_against_oracle(world, (0.0, 0.5, 0.0), lidar, t=t, movers=[patrol, ring, line])
    # At t = 2.5 the patrol is at (1.5, 0.5), on its way up: its rim 1.1 m ahead.
    assert lidar.scan(world, (0.0, 0.5, 0.0), t=2.5, movers=[patrol])[0] == pytest.approx(
        1.1, abs=1e-12
    )


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_tangent_beam_reads_the_tangent_point(backend):
    lidar = tn.Lidar(beams=4, range_max=9.0)
    world = tn.World(circles=np.array([[5.0, 1.0, 1.0]]), bounds=(-10, 10, -10, 10))
    assert lidar.scan(world, (0, 0, 0), backend=backend)[0] == 5.0
    off = tn.World(circles=np.array([[5.0, 1.0 + 1e-9, 1.0]]), bounds=(-10, 10, -10, 10))
    assert lidar.scan(off, (0, 0, 0), backend=backend)[0] == 9.0


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("wall", [[2.0, 0.0, 5.0, 0.0], [5.0, 0.0, 2.0, 0.0]])
def test_a_beam_along_a_wall_reads_its_nearer_end(backend, wall):
    # Beam 0 of heading 0 is exactly (1, 0): on the wall's line.
    world = tn.World(circles=np.zeros((0, 3)), bounds=(-10, 10, -10, 10), walls=np.array([wall]))
    assert tn.Lidar(beams=4, range_max=9.0).scan(world, (0, 0, 0), backend=backend)[0] == 2.0


EDGE_WORLD = tn.World(
    circles=np.array([[3.0, 0.0, 1.0]]),
    bounds=(-10, 10, -10, 10),
    polygons=[np.array([[-5.0, -1.0], [-3.0, -1.0], [-4.0, 1.0]])],
    walls=np.array([[0.0, 3.0, 4.0, 3.0]]),
)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "where",
    [
        (2.0, 0.0),  # on the circle
        (3.2, 0.1),  # inside it
        (-4.0, -1.0),  # on the polygon's edge
        (-4.0, 0.0),  # inside it
        (2.0, 3.0),  # on the wall
        (4.0, 3.0),  # on its end
        (10.0, 0.0),  # on the bounds
        (12.0, 0.0),  # outside them
    ],
)
def test_a_sensor_on_a_surface_or_inside_reads_zero(backend, where):
    r = tn.Lidar(beams=16).scan(EDGE_WORLD, (*where, 0.3), backend=backend)
    np.testing.assert_array_equal(r, np.zeros(16))


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_sensor_on_a_movers_rim_at_time_t_reads_zero(backend):
    mover = tn.MovingCircle(position=(0.0, -6.0), velocity=(0.0, 1.0), radius=1.0)
    lidar = tn.Lidar(beams=8)
    np.testing.assert_array_equal(
        lidar.scan(EDGE_WORLD, (0, -4, 0), t=1.0, movers=[mover], backend=backend), 0.0
    )
    assert lidar.scan(EDGE_WORLD, (0, -4, 0), t=0.0, movers=[mover], backend=backend).min() > 0


@st.composite
def random_scenes(draw):
    size = draw(st.floats(2.0, 30.0))
    n = draw(st.integers(0, 25))
    coord = st.floats(0.0, size)
    circles = np.array(
        [[draw(coord), draw(coord), draw(st.floats(0.0, 2.0))] for _ in range(n)]
    ).reshape(-1, 3)
    polys = []
    for _ in range(draw(st.integers(0, 4))):
        polys.append(
            tn.box_polygon(
                (draw(coord), draw(coord)),
                (draw(st.floats(0.05, 3.0)), draw(st.floats(0.05, 3.0))),
                angle=draw(st.floats(-4, 4)),
            )
        )
    walls = np.array(
        [[draw(coord) for _ in range(4)] for _ in range(draw(st.integers(0, 4)))]
    ).reshape(-1, 4)
    walls = walls[np.hypot(walls[:, 2] - walls[:, 0], walls[:, 3] - walls[:, 1]) > 0]
    world = tn.World(
        circles=circles, bounds=(-1.0, size + 1.0, -1.0, size + 1.0), polygons=polys, walls=walls
    )
    pose = (draw(coord), draw(coord), draw(st.floats(-10, 10)))
    movers = [
        tn.MovingCircle(
            position=(draw(coord), draw(coord)), velocity=(draw(st.floats(-2, 2)), 0.5), radius=0.4
        )
        for _ in range(draw(st.integers(0, 3)))
    ]
    lidar = tn.Lidar(
        beams=draw(st.integers(2, 200)),
        range_max=draw(st.floats(0.1, 50.0)),
        fov=draw(st.sampled_from([TAU, 1.0, 3.0, 6.0])),
    )
    return world, pose, movers, lidar, draw(st.floats(0.0, 5.0))


# Derandomized, as the other property tests: coordinates on a coarse grid put sensors
# exactly on polygon edges and walls, where the core's ray cast and the twin's closed form
# can disagree in the last bits about a range of 0 (docs/lidar-speed.md).
@settings(max_examples=200, deadline=None, derandomize=True)
@given(random_scenes())
def test_rust_and_the_twin_agree_on_random_worlds(scene):
    world, pose, movers, lidar, t = scene
    rust = lidar.scan(world, pose, t=t, movers=movers)
    twin = lidar.scan(world, pose, t=t, movers=movers, backend="python")
    if (rust == 0).all() or (twin == 0).all():
        np.testing.assert_array_equal(rust, twin)  # the sensor is in the solid
        return
    assert (rust >= 0).all() and (rust <= lidar.range_max).all()
    _, graze = oracle(
        world, pose, lidar.beams, lidar.range_max, lidar.fov, [m.at(t) for m in movers]
    )
    bad = (np.abs(rust - twin) > 1e-9) & ~graze
    assert not bad.any(), (np.flatnonzero(bad), rust[bad], twin[bad])


def test_angles_follow_the_design():
    np.testing.assert_allclose(
        tn.Lidar(beams=8).angles(), np.arange(8) * TAU / 8, rtol=0, atol=1e-15
    )
    a = tn.Lidar(beams=5, fov=1.0).angles()
    assert a[0] == -0.5 and a[-1] == 0.5 and a[2] == 0.0
    np.testing.assert_allclose(np.diff(a), 0.25, rtol=0, atol=1e-15)


def test_endpoints_lie_on_the_surfaces_hit():
    lidar = tn.Lidar(beams=90, dropout=0.2, seed=3)
    pose = (0.5, 0.2, 0.4)
    world = WORLDS["circles"]
    r = lidar.scan(world, pose)
    pts = lidar.endpoints(pose, r)
    dropped = np.isnan(r)
    assert dropped.any() and np.isnan(pts[dropped]).all()
    hit = ~dropped & (r < lidar.range_max)
    assert np.abs(world.distance(pts[hit])).max() < 1e-9  # on a circle or the bounds


def noisy(**kw):
    return tn.Lidar(beams=2000, range_max=30.0, **kw)


def test_noise_is_a_function_of_seed_and_time():
    world, pose = WORLDS["walls"], (0.0, 0.0, 0.1)
    lidar = noisy(noise_std=0.05, dropout=0.1, seed=4)
    a = lidar.scan(world, pose, t=1.25)
    np.testing.assert_array_equal(a, lidar.scan(world, pose, t=1.25))
    np.testing.assert_array_equal(
        a, noisy(noise_std=0.05, dropout=0.1, seed=4).scan(world, pose, t=1.25)
    )
    for other in (
        lidar.scan(world, pose, t=1.25001),
        noisy(noise_std=0.05, dropout=0.1, seed=5).scan(world, pose, t=1.25),
    ):
        assert not np.array_equal(np.isnan(a), np.isnan(other))
    assert not np.array_equal(lidar.scan(world, pose, t=-1.25), a)


def test_noise_and_dropout_statistics():
    world, pose = WORLDS["bounds"], (1.0, -2.0, 0.3)  # every beam hits a side within 30 m
    exact = tn.Lidar(beams=2000, range_max=30.0).scan(world, pose)
    assert (exact < 30.0).all()
    std, p = 0.05, 0.2
    errs, drops = [], []
    for t in np.arange(10) * 0.1:
        r = noisy(noise_std=std, dropout=p, seed=9).scan(world, pose, t=t)
        drops.append(np.isnan(r))
        errs.append((r - exact)[~np.isnan(r)])
    e = np.concatenate(errs)
    n = e.size
    assert abs(e.mean()) < 5 * std / math.sqrt(n)
    assert abs(e.std() / std - 1) < 5 / math.sqrt(2 * n)
    k = np.concatenate(drops)
    assert abs(k.mean() - p) < 5 * math.sqrt(p * (1 - p) / k.size)


def test_noisy_ranges_stay_within_zero_and_range_max():
    world = tn.World(circles=np.array([[0.3, 0.0, 0.1]]), bounds=(-5, 5, -5, 5))
    lidar = tn.Lidar(beams=720, range_max=3.0, noise_std=1.0, seed=2)
    exact = tn.Lidar(beams=720, range_max=3.0).scan(world, (0, 0, 0))
    r = lidar.scan(world, (0, 0, 0))
    assert (r >= 0).all() and (r <= 3.0).all() and (r == 0).any() and (r == 3.0).any()
    # Beams that met nothing stay at range_max.
    np.testing.assert_array_equal(r[exact == 3.0], 3.0)


@pytest.mark.parametrize(
    "kw",
    [
        {"beams": 0},
        {"beams": -3},
        {"beams": 2.0},
        {"beams": True},
        {"beams": 10**9},
        {"range_max": 0.0},
        {"range_max": math.nan},
        {"range_max": math.inf},
        {"fov": 0.0},
        {"fov": 7.0},
        {"beams": 1, "fov": 1.0},
        {"noise_std": -0.1},
        {"noise_std": math.nan},
        {"dropout": 1.5},
        {"dropout": -0.1},
        {"seed": -1},
        {"seed": 1.5},
    ],
)
def test_bad_settings_are_refused(kw):
    with pytest.raises(tn.InvalidInputError, match=next(iter(kw))):
        tn.Lidar(**kw)


@pytest.mark.parametrize(
    "call, what",
    [
        (lambda s, w: s.scan("world", (0, 0, 0)), "world"),
        (lambda s, w: s.scan(w, (0, 0)), "pose"),
        (lambda s, w: s.scan(w, (0, math.nan, 0)), "pose y"),
        (lambda s, w: s.scan(w, (0, 0, math.inf)), "pose theta"),
        (lambda s, w: s.scan(w, (2e9, 0, 0)), "pose x"),
        (lambda s, w: s.scan(w, (0, 0, 0), t=math.nan), "t"),
        (lambda s, w: s.scan(w, (0, 0, 0), movers=[(1, 1, 1)]), "movers"),
        (lambda s, w: s.scan(w, (0, 0, 0), movers=tn.MovingCircle((1, 1))), "movers"),
        (lambda s, w: s.scan(w, (0, 0, 0), movers=tn.WaypointMover([(1, 1), (2, 2)])), "movers"),
        (lambda s, w: s.scan(w, (0, 0, 0), movers=3), "movers"),
        (lambda s, w: s.scan(w, (0, 0, 0), backend="c"), "backend"),
        (lambda s, w: s.endpoints((0, 0, 0), np.zeros(3)), "ranges"),
        (lambda s, w: s.endpoints((0, 0, 0), np.full(8, np.inf)), "ranges"),
        (lambda s, w: s.endpoints((0, 0, 0), -np.ones(8)), "ranges"),
        (lambda s, w: s.endpoints((0, 0), np.ones(8)), "pose"),
    ],
)
def test_bad_arguments_are_refused(call, what):
    with pytest.raises(tn.InvalidInputError, match=what):
        call(tn.Lidar(beams=8), WORLDS["bounds"])
