"""tn.Tracker on synthetic scans of the real tn.Lidar (10 Hz, 1 cm range noise, seeded):
velocity of a mover within the issue's 0.05 m/s after one second over headings, speeds,
radii and a moving sensor; the circle fit against scipy's least squares; the Kalman filter
against the batch least-squares posterior it must equal; crossing movers keeping their ids;
static unknown obstacles; map surfaces explained away; the M-of-N and coasting rules;
invariants under hypothesis; tn.scan_points; and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares

import trinav as tn

RATE = 10.0  # Hz
OPEN = tn.World(np.zeros((0, 3)), (-12.0, 12.0, -12.0, 12.0))


def run(
    movers,
    *,
    seconds=1.0,
    world=OPEN,
    truth=None,
    known="world",
    sensor_velocity=(0.0, 0.0),
    lidar=None,
    config=None,
    seed=0,
    heading=0.3,
):
    """Scan at RATE from a sensor moving at `sensor_velocity` and update a tracker; yields
    ``(t, pose, tracks)`` after each update."""
    lidar = lidar or tn.Lidar(noise_std=0.01, seed=seed)
    truth = truth or world
    angles = lidar.angles()
    tracker = tn.Tracker(config or tn.TrackerConfig())
    for k in range(int(round(seconds * RATE)) + 1):
        t = k / RATE
        pose = (sensor_velocity[0] * t, sensor_velocity[1] * t, heading)
        ranges = lidar.scan(truth, pose, t, movers)
        pts = tn.scan_points(ranges, pose, angles, lidar.range_max)
        tracks = tracker.update(t, pts, pose, known=world if known == "world" else known)
        yield t, pose, tracks


def final(gen):
    *_, last = gen
    return last


# --- the bar --------------------------------------------------------------------------


@pytest.mark.parametrize("speed", [0.5, 0.3, 1.0])
@pytest.mark.parametrize("heading", np.linspace(0.0, 2.0 * math.pi, 6, endpoint=False))
@pytest.mark.parametrize("radius", [0.2, 0.35, 0.6])
@pytest.mark.parametrize("sensor_velocity", [(0.0, 0.0), (0.4, -0.2)])
def test_velocity_within_5_cm_per_s_after_one_second(speed, heading, radius, sensor_velocity):
    v = np.array([math.cos(heading), math.sin(heading)]) * speed
    mover = tn.MovingCircle((3.0, 1.0), tuple(v), radius)
    seed = int(speed * 10 + heading * 100 + radius * 1000)
    t, _, tracks = final(run([mover], sensor_velocity=sensor_velocity, seed=seed))
    assert len(tracks) == 1 and tracks[0].confirmed
    tr = tracks[0]
    assert np.linalg.norm(tr.velocity - v) <= 0.05
    truth = mover.at(t)
    assert np.linalg.norm(tr.position - truth[:2]) <= 0.05
    assert abs(tr.radius - radius) <= 0.05
    assert np.allclose(tr.at(t + 2.0)[:2], tr.position + 2.0 * tr.velocity)


@pytest.mark.parametrize("seed", range(5))
def test_velocity_stays_within_bar_while_tracking(seed):
    """After the first second the estimate stays within the bar for the next three."""
    mover = tn.MovingCircle((-3.0, 2.5), (0.45, -0.2), 0.3)
    for t, _, tracks in run([mover], seconds=4.0, seed=seed, sensor_velocity=(0.2, 0.1)):
        if t >= 1.0:
            assert len(tracks) == 1
            assert np.linalg.norm(tracks[0].velocity - mover.velocity) <= 0.05, t


# --- the pieces against independent solvers ------------------------------------------------


def test_centre_fit_is_the_least_squares_circle_of_the_given_radius():
    """With the radius pinned (radius_min = radius_max), a new track's position is the
    fitted centre: the minimiser of sum (|p - c| - r)^2, as scipy finds it."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        r = rng.uniform(0.15, 0.7)
        c = rng.uniform(-5.0, 5.0, 2)
        if np.linalg.norm(c) < r + 0.5:
            continue
        lidar = tn.Lidar(noise_std=0.02, seed=int(rng.integers(1 << 30)))
        pose = (0.0, 0.0, 0.0)
        ranges = lidar.scan(OPEN, pose, 0.0, [tn.MovingCircle(tuple(c), radius=r)])
        pts = tn.scan_points(ranges, pose, lidar.angles(), lidar.range_max)
        pts = pts[OPEN.distance(pts) > 0.1]
        fit_r = r * rng.uniform(1.0, 1.2)  # radius_max >= r: the arc is not too wide
        cfg = tn.TrackerConfig(radius_min=fit_r, radius_max=fit_r)
        (tr,) = tn.Tracker(cfg).update(0.0, pts, pose[:2], known=OPEN)
        ref = least_squares(
            lambda q, pts=pts, fit_r=fit_r: np.hypot(*(pts - q).T) - fit_r,
            c + 0.1,
            xtol=1e-12,
            ftol=1e-12,
        )
        assert np.allclose(tr.position, ref.x, atol=1e-6), (tr.position, ref.x)
        assert tr.radius == pytest.approx(fit_r)


def test_kalman_filter_equals_the_batch_least_squares_posterior():
    """Noise-free scans and a pinned radius make every measurement the exact centre plus
    nothing; with (almost) no process noise the filter's state and covariance must be the
    Gaussian posterior of the straight-line fit: prior N((z0, 0), diag(s^2, s^2, v0^2,
    v0^2)) on the state at t0 and measurements z_k of x0 + v (t_k - t0) with std s."""
    r = 0.3
    mover = tn.MovingCircle((2.0, -1.5), (0.4, 0.25), r)
    s, v0 = 0.05, 0.8
    cfg = tn.TrackerConfig(
        radius_min=r, radius_max=r, accel_psd=1e-12, measurement_std=s, initial_speed_std=v0
    )
    noise = np.random.default_rng(1).normal(0.0, 0.02, (12, 2))
    tracker = tn.Tracker(cfg)
    times, zs = [], []
    for k in range(12):
        t = 0.1 * k + 0.013 * k * k  # uneven steps
        pose = (0.0, 0.0, 0.0)
        ranges = tn.Lidar().scan(OPEN, pose, t, [mover])
        pts = tn.scan_points(ranges, pose, tn.Lidar().angles(), 8.0)
        pts = pts[OPEN.distance(pts) > 0.1] + noise[k]  # the whole cluster shifts
        (tr,) = tracker.update(t, pts, (0.0, 0.0))
        times.append(t)
        zs.append(mover.at(t)[:2] + noise[k])
    # Batch posterior of the state at the last time T: x_T = x0 + v (T - t0).
    T = times[-1]
    rows, rhs, w = [], [], []
    for k, (tk, z) in enumerate(zip(times, zs)):
        for ax in range(2):
            row = np.zeros(4)
            row[ax], row[2 + ax] = 1.0, tk - T  # position at t_k from the state at T
            rows.append(row)
            rhs.append(z[ax])
            w.append(1.0 / s**2)
            if k == 0:  # the prior on the velocity, taken at the birth
                row = np.zeros(4)
                row[2 + ax] = 1.0
                rows.append(row)
                rhs.append(0.0)
                w.append(1.0 / v0**2)
    A, b, W = np.array(rows), np.array(rhs), np.diag(w)
    info = A.T @ W @ A
    cov = np.linalg.inv(info)
    mean = cov @ A.T @ W @ b
    assert np.allclose(np.r_[tr.position, tr.velocity], mean, atol=1e-7)
    assert np.allclose(tr.covariance, cov, rtol=1e-6, atol=1e-12)


# --- multiple targets --------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("offset", [2.5, -2.5])
def test_crossing_movers_keep_their_ids(seed, offset):
    """Two movers on crossing paths, one reaching the crossing `offset` seconds before the
    other (their centres always at least 1 m apart, 0.4 m between their rims): each keeps
    one id throughout."""
    speed = 0.6
    a = tn.MovingCircle((-2.0, 3.0), (speed, 0.0), 0.3)  # crosses (1, 3) at t = 5
    b = tn.MovingCircle((1.0, 3.0 - speed * (5.0 + offset)), (0.0, speed), 0.3)
    ts = np.linspace(0.0, 10.0, 1001)
    gap = np.min(np.hypot(*(np.array([a.at(t)[:2] - b.at(t)[:2] for t in ts]).T)))
    assert gap > 1.0
    owner: dict[str, int] = {}
    for t, _, tracks in run([a, b], seconds=10.0, seed=seed, sensor_velocity=(0.05, 0.0)):
        conf = [tr for tr in tracks if tr.confirmed]
        if t < 0.5:
            continue
        assert len(conf) == 2, (t, len(conf))
        for name, m in (("a", a), ("b", b)):
            near = min(conf, key=lambda tr: np.linalg.norm(tr.position - m.at(t)[:2]))
            assert np.linalg.norm(near.position - m.at(t)[:2]) < 0.15
            assert owner.setdefault(name, near.id) == near.id, (t, name)
    assert owner["a"] != owner["b"]


def test_ten_movers_ten_tracks():
    rng = np.random.default_rng(7)
    ang = np.linspace(0.0, 2.0 * math.pi, 10, endpoint=False)
    movers = [
        tn.MovingCircle(
            (4.0 * math.cos(a), 4.0 * math.sin(a)),
            tuple(rng.uniform(-0.5, 0.5, 2)),
            float(rng.uniform(0.2, 0.4)),
        )
        for a in ang
    ]
    t, _, tracks = final(run(movers, seconds=1.5, seed=3))
    conf = [tr for tr in tracks if tr.confirmed]
    assert len(conf) == 10
    for m in movers:
        near = min(conf, key=lambda tr: np.linalg.norm(tr.position - m.at(t)[:2]))
        assert np.linalg.norm(near.velocity - m.velocity) <= 0.08


# --- what is not a mover -----------------------------------------------------------------------


def test_static_unknown_circle_is_a_still_track():
    truth = tn.World(np.array([[2.5, -1.0, 0.4]]), OPEN.bounds)
    t, _, tracks = final(run([], truth=truth, seconds=1.5, sensor_velocity=(0.3, 0.2), seed=2))
    (tr,) = tracks
    assert tr.confirmed
    assert np.linalg.norm(tr.velocity) <= 0.05
    assert np.linalg.norm(tr.position - (2.5, -1.0)) <= 0.05
    assert abs(tr.radius - 0.4) <= 0.05


def test_map_surfaces_give_no_tracks():
    """Circles, polygons, boxes, walls and the bounds of the map: known, so never tracked;
    the same scans without the map do give tracks (the filter is doing the work)."""
    world = tn.World(
        circles=np.array([[2.0, 1.0, 0.3], [-1.5, 2.0, 0.5], [0.5, -2.5, 0.2]]),
        polygons=[tn.box_polygon((-2.5, -1.5), (0.6, 0.4), 0.5)],
        walls=np.array([[3.5, -3.0, 3.5, 3.0], [-4.0, 3.5, 1.0, 3.5]]),
        bounds=(-5.0, 5.0, -4.0, 4.5),
    )
    seen_without_map = 0
    for known in ("world", None):
        for _t, _, tracks in run(
            [], world=world, known=known, seconds=2.0, sensor_velocity=(0.3, 0.1)
        ):
            if known == "world":
                assert tracks == []
            else:
                seen_without_map = max(seen_without_map, len(tracks))
    assert seen_without_map >= 3


def test_known_as_callable_and_grid_map():
    world = tn.World(np.array([[2.0, 1.0, 0.3]]), OPEN.bounds)
    for known in (world.distance, lambda p: world.distance(p)):
        *_, tracks = final(run([], world=world, known=known))
        assert tracks == []
    mover = tn.MovingCircle((-2.0, 0.0), (0.5, 0.0), 0.3)
    *_, tracks = final(run([mover], world=world, known=world.distance))
    assert len(tracks) == 1


def test_known_grid_map():
    """A grid map explains the scan of its own cells (a block of 4 x 4 cells)."""
    occ = np.zeros((40, 40), dtype=bool)
    occ[24:28, 24:28] = True
    grid_map = tn.GridMap(occ, resolution=0.25, origin=(-5.0, -5.0))
    world = grid_map.world()
    *_, tracks = final(run([], world=world, known=grid_map))
    assert tracks == []
    *_, tracks = final(run([], world=world, known=None))
    assert len(tracks) == 1  # the block, seen without the map


def test_wall_not_in_the_map_gives_no_track():
    """A long unknown wall is a large shape, not a mover."""
    truth = tn.World(np.zeros((0, 3)), OPEN.bounds, walls=np.array([[3.0, -3.0, 3.0, 3.0]]))
    for _t, _, tracks in run([], truth=truth, seconds=1.0):
        assert tracks == []


def test_ring_around_the_sensor_gives_no_track():
    """The beams that met nothing, kept at range_max, ring the sensor: a closed cluster whose
    first and last points are neighbours, far too wide for a mover."""
    lidar = tn.Lidar(range_max=5.0)
    for t in (0.0, 0.1, 0.2):
        ranges = lidar.scan(OPEN, (0.0, 0.0, 0.0), t)
        pts = tn.scan_points(ranges, (0.0, 0.0, 0.0), lidar.angles())  # misses kept
        assert np.allclose(np.hypot(*pts.T), 5.0)
        for backend in ("rust", "python"):
            for ring in (pts, pts[5:]):  # closed, and open
                assert tn.Tracker(backend=backend).update(t, ring, (0.0, 0.0)) == []


# --- birth, confirmation, deletion --------------------------------------------------------------


@pytest.mark.parametrize(("m", "n"), [(3, 5), (1, 1), (2, 2), (4, 6)])
def test_confirmed_only_after_m_hits(m, n):
    mover = tn.MovingCircle((2.0, 1.0), (0.3, 0.1), 0.3)
    cfg = tn.TrackerConfig(confirm_hits=m, confirm_window=n)
    for k, (_t, _, tracks) in enumerate(run([mover], config=cfg, seconds=1.0)):
        (tr,) = tracks
        assert tr.hits == k + 1
        assert tr.confirmed == (k + 1 >= m)


def scans_of(circles_by_scan, seed=0):
    """Point sets of circles ``(x, y, r)`` seen from the origin, one per scan."""
    lidar = tn.Lidar(noise_std=0.01, seed=seed)
    out = []
    for k, circles in enumerate(circles_by_scan):
        movers = [tn.MovingCircle((c[0], c[1]), radius=c[2]) for c in circles]
        ranges = lidar.scan(OPEN, (0.0, 0.0, 0.0), k / RATE, movers)
        pts = tn.scan_points(ranges, (0.0, 0.0, 0.0), lidar.angles(), lidar.range_max)
        out.append(pts[OPEN.distance(pts) > 0.1])
    return out


@pytest.mark.parametrize(("m", "n"), [(3, 5), (2, 4), (3, 3)])
def test_tentative_track_deleted_when_m_of_n_is_out_of_reach(m, n):
    """A blob seen once: gone after n - m + 1 misses; seen m times with gaps within the
    first n scans: confirmed."""
    blob = [(2.0, 1.0, 0.3)]
    cfg = tn.TrackerConfig(confirm_hits=m, confirm_window=n)
    tracker = tn.Tracker(cfg)
    scans = scans_of([blob] + [[]] * (n - m + 1))
    counts = [len(tracker.update(k / RATE, p, (0.0, 0.0))) for k, p in enumerate(scans)]
    assert counts == [1] * (n - m + 1) + [0]
    # Hits at scans 0, 2, 4, ... until m of them: confirmed if that is within n scans.
    pattern = [k % 2 == 0 for k in range(n)]
    tracker.reset()
    scans = scans_of([blob if hit else [] for hit in pattern])
    for k, p in enumerate(scans):
        tracks = tracker.update(k / RATE, p, (0.0, 0.0))
    first = [tr for tr in tracks if tr.id == 0]
    # The first blob's track survives, confirmed, exactly when its misses before its m-th
    # hit stay within n - m.
    misses_before_mth_hit = m - 1
    if misses_before_mth_hit <= n - m:
        assert first and first[0].confirmed
    else:
        assert not first


@pytest.mark.parametrize("coast", [0.5, 1.0, 2.0])
def test_mover_leaving_the_field_of_view_is_deleted_after_coast_time(coast):
    """A mover walks out of a 90 degree field of view: its track coasts (predicted along its
    velocity) while unseen for up to coast_time, then is gone."""
    lidar = tn.Lidar(beams=91, fov=math.pi / 2, noise_std=0.01, seed=5)
    mover = tn.MovingCircle((3.0, 0.0), (0.0, 1.0), 0.3)  # leaves the fov near t = 3.3
    cfg = tn.TrackerConfig(coast_time=coast)
    last_seen = None
    gone_at = None
    prev = None
    for t, _, tracks in run(
        [mover], lidar=lidar, config=cfg, seconds=3.5 + coast + 1.0, heading=0.0
    ):
        if tracks:
            (tr,) = tracks
            assert t - tr.last_seen <= coast + 1e-9
            if t - tr.last_seen > 0.0:  # coasting: the constant-velocity prediction
                assert np.allclose(tr.at(t), prev.at(t), atol=1e-12)
                assert np.array_equal(tr.velocity, prev.velocity)
                assert np.linalg.norm(tr.position - mover.at(t)[:2]) < 0.05 + 0.15 * (
                    t - tr.last_seen
                )
            last_seen, prev = tr.last_seen, tr
        elif last_seen is not None and gone_at is None:
            gone_at = t
    assert last_seen is not None and gone_at is not None
    assert 2.8 < last_seen < 3.6
    assert gone_at - last_seen > coast
    assert gone_at - last_seen <= coast + 1.0 / RATE + 1e-9


@pytest.mark.parametrize("limit", [1, 4, 10])
def test_max_tracks_keeps_the_nearest(limit):
    """Ten still circles at 1.5 to 6 m: at most `limit` tracks, those of the nearest."""
    circles = [
        (r * math.cos(a), r * math.sin(a), 0.25)
        for r, a in zip(np.linspace(1.5, 6.0, 10), np.linspace(0.0, 5.5, 10))
    ]
    cfg = tn.TrackerConfig(max_tracks=limit)
    for backend in ("rust", "python"):
        tracker = tn.Tracker(cfg, backend=backend)
        for k, pts in enumerate(scans_of([circles] * 5)):
            tracks = tracker.update(k / RATE, pts, (0.0, 0.0))
            assert len(tracks) == limit
            want = np.array(circles[:limit])[:, :2]
            got = np.array(sorted((tr.position for tr in tracks), key=np.linalg.norm))
            assert np.allclose(got, want, atol=0.05)
            assert all(tr.hits == k + 1 for tr in tracks)


def test_reset_forgets():
    mover = tn.MovingCircle((2.0, 1.0), (0.3, 0.1), 0.3)
    tracker = tn.Tracker()
    (pts,) = scans_of([[(2.0, 1.0, 0.3)]])
    tracker.update(0.0, pts, (0.0, 0.0))
    assert len(tracker.tracks) == 1 and tracker.time == 0.0
    tracker.reset()
    assert tracker.tracks == [] and tracker.time is None
    (tr,) = tracker.update(0.0, pts, (0.0, 0.0))
    assert tr.id == 0
    del mover


def test_same_inputs_same_tracks():
    mover = tn.MovingCircle((2.0, 1.0), (0.3, 0.1), 0.3)
    a = final(run([mover], seed=9))[2]
    b = final(run([mover], seed=9))[2]
    assert len(a) == len(b) == 1
    assert np.array_equal(a[0].position, b[0].position)
    assert np.array_equal(a[0].covariance, b[0].covariance)


def test_track_records_are_read_only_and_as_mover_agrees():
    mover = tn.MovingCircle((2.0, 1.0), (0.3, 0.1), 0.3)
    t, _, (tr,) = final(run([mover]))
    with pytest.raises(ValueError):
        tr.position[0] = 1.0
    m = tr.as_mover()
    for tq in (0.0, t, t + 3.0):
        assert np.allclose(m.at(tq), tr.at(tq))


# --- invariants --------------------------------------------------------------------------------

circle = st.tuples(st.floats(-6.0, 6.0), st.floats(-6.0, 6.0), st.floats(0.1, 0.7)).filter(
    lambda c: math.hypot(c[0], c[1]) > c[2] + 0.3
)


@settings(max_examples=40, deadline=None)
@given(
    scans=st.lists(
        st.tuples(st.lists(circle, max_size=6), st.floats(0.0, 0.5), st.floats(-2.0, 2.0)),
        min_size=1,
        max_size=8,
    ),
    seed=st.integers(0, 2**16),
)
def test_invariants(scans, seed):
    """Whatever it sees: at most (previous tracks + clusters) tracks, clusters at most
    points / min_points; unique ids never reused; covariances symmetric positive definite;
    ages and last-seen times consistent."""
    lidar = tn.Lidar(noise_std=0.01, seed=seed, dropout=0.05)
    tracker = tn.Tracker()
    t = 0.0
    prev: list[tn.Track] = []
    ids_ever: set[int] = set()
    for circles, dt, sx in scans:
        t += dt
        movers = [tn.MovingCircle((c[0], c[1]), radius=c[2]) for c in circles]
        pose = (sx, 0.0, 0.0)
        ranges = lidar.scan(OPEN, pose, t, movers)
        pts = tn.scan_points(ranges, pose, lidar.angles(), lidar.range_max)
        tracks = tracker.update(t, pts, pose, known=OPEN)
        new_ids = {tr.id for tr in tracks} - {tr.id for tr in prev}
        assert not new_ids & ids_ever
        assert len(tracks) <= len(prev) + len(pts) // tracker.config.min_points
        assert len(tracks) <= tracker.config.max_tracks
        assert len({tr.id for tr in tracks}) == len(tracks)
        for tr in tracks:
            P = tr.covariance
            assert np.array_equal(P, P.T)
            assert np.linalg.eigvalsh(P).min() > 0.0
            assert tr.time == t and tr.last_seen <= t and 0.0 <= tr.age <= t
            assert tracker.config.radius_min <= tr.radius <= tracker.config.radius_max
        # The confirmed tracks in one array: the records' numbers, in the same order.
        rows = [[*tr.position, tr.radius, *tr.velocity] for tr in tracker.confirmed]
        assert tracker.confirmed_circles().tolist() == rows
        ids_ever |= {tr.id for tr in tracks}
        prev = tracks


# --- scan_points -------------------------------------------------------------------------------


def test_scan_points_matches_the_beams():
    lidar = tn.Lidar(beams=37, range_max=5.0, dropout=0.2, seed=1)
    world = tn.World(np.array([[1.5, 0.5, 0.4]]), (-3.0, 3.0, -2.0, 6.0))
    pose = (0.3, -0.2, 1.1)
    ranges = lidar.scan(world, pose, 0.4)
    pts = tn.scan_points(ranges, pose, lidar.angles())
    assert np.array_equal(pts, lidar.endpoints(pose, ranges), equal_nan=True)
    for k, a in enumerate(lidar.angles()):
        want = (
            pose[0] + ranges[k] * math.cos(pose[2] + a),
            pose[1] + ranges[k] * math.sin(pose[2] + a),
        )
        assert np.allclose(pts[k], want, equal_nan=True)
    hits = tn.scan_points(ranges, pose, lidar.angles(), lidar.range_max)
    keep = np.isfinite(ranges) & (ranges < lidar.range_max)
    assert np.array_equal(hits, pts[keep])
    assert np.allclose(world.distance(hits), 0.0, atol=1e-9)


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value", "fragment"),
    [
        ("cluster_gap", -0.1, "cluster_gap"),
        ("cluster_gap", math.nan, "cluster_gap"),
        ("cluster_gap_per_range", -1.0, "cluster_gap_per_range"),
        ("min_points", 1, "min_points"),
        ("min_points", 3.0, "min_points"),
        ("radius_min", 0.0, "radius_min"),
        ("radius_max", -0.5, "radius_max"),
        ("radius_min", 2.0, "radius_min"),
        ("known_tolerance", -0.01, "known_tolerance"),
        ("gate", 0.0, "gate"),
        ("accel_psd", -1.0, "accel_psd"),
        ("measurement_std", math.inf, "measurement_std"),
        ("initial_speed_std", 0.0, "initial_speed_std"),
        ("confirm_hits", 0, "confirm_hits"),
        ("confirm_hits", 9, "confirm_hits"),
        ("confirm_window", 0, "confirm_window"),
        ("coast_time", -1.0, "coast_time"),
        ("radius_smoothing", 1.5, "radius_smoothing"),
        ("max_tracks", 0, "max_tracks"),
        ("radius_smoothing", 0.0, "radius_smoothing"),
    ],
)
def test_bad_config(field, value, fragment):
    with pytest.raises(tn.InvalidInputError, match=fragment):
        tn.TrackerConfig(**{field: value})


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"points": np.array([[1.0, 2.0], [math.nan, 0.0]])}, "points must be finite, got nan"),
        ({"points": np.array([[1.0, math.inf]])}, "points must be finite"),
        ({"points": np.zeros((4, 3))}, "points must have shape (n, 2)"),
        ({"points": np.zeros(4)}, "points must have shape"),
        ({"points": [["a", "b"]]}, "points must hold real numbers"),
        ({"sensor": (0.0,)}, "sensor"),
        ({"sensor": (0.0, math.nan)}, "sensor y must be finite"),
        ({"sensor": np.array([0.0, math.nan])}, "sensor must be finite"),
        ({"sensor": (0.0, 0.0, math.inf)}, "sensor theta must be finite"),
        ({"sensor": (0.0, "a")}, "sensor y must be a number"),
        ({"sensor": np.zeros(4)}, "sensor must be (x, y) or (x, y, theta)"),
        ({"t": math.nan}, "t must be finite"),
        ({"t": 0.5}, "t must not be before"),
        ({"known": "map"}, "known must be"),
        ({"known": "map", "points": np.zeros((0, 2))}, "known must be"),
        ({"known": lambda p: 1 / 0 if False else "x"}, "known must return"),
        ({"known": lambda p: np.zeros(len(p) + 2)}, "known must return distances of shape"),
        ({"known": lambda p: np.full(len(p), math.nan)}, "known returned nan"),
    ],
)
def test_bad_update(kwargs, fragment):
    tracker = tn.Tracker()
    tracker.update(1.0, np.zeros((0, 2)), (0.0, 0.0))
    args = {
        "t": 1.0,
        "points": np.array([[2.0, 0.0], [2.0, 0.1], [2.0, 0.2]]),
        "sensor": (0.0, 0.0),
    }
    args.update(kwargs)
    with pytest.raises(tn.InvalidInputError) as info:
        tracker.update(args["t"], args["points"], args["sensor"], known=args.get("known"))
    assert fragment in str(info.value)


def test_bad_tracker_and_track_arguments():
    with pytest.raises(tn.InvalidInputError, match="config"):
        tn.Tracker(config={"gate": 3.0})  # type: ignore[arg-type]
    (pts,) = scans_of([[(2.0, 1.0, 0.3)]])
    (tr,) = tn.Tracker().update(0.0, pts, (0.0, 0.0))
    with pytest.raises(tn.InvalidInputError, match="t must be finite"):
        tr.at(math.nan)
    with pytest.raises(tn.InvalidInputError, match="scan_points|ranges"):
        tn.scan_points(np.zeros(3), (0.0, 0.0, 0.0), np.zeros(4))
    with pytest.raises(tn.InvalidInputError, match="range_max"):
        tn.scan_points(np.zeros(4), (0.0, 0.0, 0.0), np.zeros(4), range_max=-1.0)
    with pytest.raises(tn.InvalidInputError, match="covariance"):
        tn.Track(0, 0.0, (0, 0), (0, 0), 0.3, np.eye(3), True, 0.0, 0.0, 1)


# --- Rust core against its NumPy twin ---------------------------------------------------------


def random_points(rng, n_circles, wall=True, noise=0.01):
    """Scan points of random circles (and a wall) seen from a random sensor, shuffled."""
    circles = np.column_stack(
        [rng.uniform(-6.0, 6.0, (n_circles, 2)), rng.uniform(0.1, 0.7, n_circles)]
    )
    sensor = rng.uniform(-1.0, 1.0, 2)
    circles = circles[np.hypot(*(circles[:, :2] - sensor).T) > circles[:, 2] + 0.3]
    walls = np.array([[5.0, -4.0, 5.0, 4.0]]) if wall else np.zeros((0, 4))
    world = tn.World(np.zeros((0, 3)), (-12.0, 12.0, -12.0, 12.0), walls=walls)
    movers = [tn.MovingCircle((c[0], c[1]), radius=c[2]) for c in circles]
    lidar = tn.Lidar(noise_std=noise, seed=int(rng.integers(1 << 30)), dropout=0.05)
    pose = (*sensor, rng.uniform(-3.0, 3.0))
    pts = tn.scan_points(lidar.scan(world, pose, 0.0, movers), pose, lidar.angles(), 8.0)
    pts = pts[np.abs(np.abs(pts).max(axis=1) - 12.0) > 1e-6]  # not the bounds
    return rng.permutation(pts), sensor


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 12), wall=st.booleans())
def test_clusters_rust_matches_twin(seed, n, wall):
    from trinav import _core
    from trinav.reference import tracking as twin

    rng = np.random.default_rng(seed)
    pts, sensor = random_points(rng, n, wall)
    args = (0.2, 0.05, 3, 0.05, 0.8, 0.02)
    found = _core.tracking_clusters(pts, (float(sensor[0]), float(sensor[1])), *args)
    circles, rel, offsets = twin.cluster(pts, sensor, *args)
    assert np.allclose(found.circles(), circles, rtol=0.0, atol=1e-9)
    radii = rng.uniform(0.05, 0.8, len(circles))
    got = found.refit(radii)
    want = twin.refit(rel, offsets, circles, sensor, radii)
    assert np.allclose(got, want, rtol=0.0, atol=1e-9)


def test_filters_rust_match_twin():
    from trinav import _core
    from trinav.reference import tracking as twin

    rng = np.random.default_rng(5)
    a, b = _core.CvFilters(0.3, 0.04, 1.5), twin.CvFilters(0.3, 0.04, 1.5)
    for step in range(300):
        op = rng.integers(4)
        if op == 0 or len(a) == 0:
            z = rng.uniform(-5.0, 5.0, (int(rng.integers(1, 4)), 2))
            a.birth(z)
            b.birth(z)
        elif op == 1:
            dt = float(rng.uniform(0.0, 0.3))
            a.predict(dt)
            b.predict(dt)
        elif op == 2:
            idx = rng.permutation(len(a))[: int(rng.integers(1, len(a) + 1))].astype(np.int64)
            z = rng.uniform(-5.0, 5.0, (len(idx), 2))
            a.correct(idx, z)
            b.correct(idx, z)
        else:
            keep = rng.random(len(a)) < 0.8
            a.retain(keep)
            b.retain(keep)
        assert len(a) == len(b)
        assert np.allclose(a.states(), b.states(), rtol=1e-9, atol=1e-9), step
        assert np.allclose(a.covariances(), b.covariances(), rtol=1e-9, atol=1e-12), step
        z = rng.uniform(-5.0, 5.0, (3, 2))
        assert np.allclose(a.costs(z), b.costs(z), rtol=1e-9), step


@pytest.mark.parametrize("seed", range(3))
def test_tracker_backends_agree(seed):
    movers = [
        tn.MovingCircle((3.0, 1.0), (-0.4, 0.2), 0.3),
        tn.MovingCircle((-2.0, -2.5), (0.5, 0.3), 0.45),
        tn.MovingCircle((0.5, 4.0), (0.0, -0.6), 0.25),
    ]
    truth = tn.World(np.array([[-3.0, 3.0, 0.4]]), OPEN.bounds)  # an unknown static one
    runs = []
    for backend in ("rust", "python"):
        lidar = tn.Lidar(noise_std=0.01, seed=seed, dropout=0.02)
        tracker = tn.Tracker(backend=backend)
        out = []
        for k in range(40):
            t = k / RATE
            pose = (0.1 * t, 0.05 * t, 0.1 * t)
            pts = tn.scan_points(lidar.scan(truth, pose, t, movers), pose, lidar.angles(), 8.0)
            out.append(tracker.update(t, pts, pose, known=OPEN))
        runs.append(out)
    for a, b in zip(*runs):
        assert [tr.id for tr in a] == [tr.id for tr in b]
        for x, y in zip(a, b):
            assert x.confirmed == y.confirmed and x.hits == y.hits
            assert np.allclose(x.position, y.position, rtol=0.0, atol=1e-8)
            assert np.allclose(x.velocity, y.velocity, rtol=0.0, atol=1e-8)
            assert x.radius == pytest.approx(y.radius, abs=1e-9)
    assert len([tr for tr in runs[0][-1] if tr.confirmed]) == 4


def test_bad_backend():
    with pytest.raises(tn.InvalidInputError, match="backend"):
        tn.Tracker(backend="c")
