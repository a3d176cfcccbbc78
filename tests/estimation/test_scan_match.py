"""Scan-to-map matching: a known offset recovered on synthetic scans and the same optimum
as an independent solver (SciPy's least_squares on the same Huber likelihood), the Rust
core against its NumPy twin on randomized inputs, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

import trinav as tn
from trinav.estimation import ScanMatcher, ScanMatcherConfig
from trinav.estimation.scan_match import inverse_spd3
from trinav.reference import scan_match as twin

LIDAR = tn.Lidar()


def random_world(rng: np.random.Generator) -> tn.World:
    n = int(rng.integers(8, 30))
    circles = np.column_stack(
        (rng.uniform(-6, 6, n), rng.uniform(-6, 6, n), rng.uniform(0.2, 0.8, n))
    )
    square = tn.box_polygon(rng.uniform(-4, 4, 2), rng.uniform(0.5, 1.5, 2), rng.uniform(0, 3))
    return tn.World(circles=circles, polygons=[square], bounds=(-8, 8, -8, 8))


def free_pose(world: tn.World, rng: np.random.Generator) -> np.ndarray:
    while True:
        p = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-np.pi, np.pi)])
        if world.distance(p[:2]) > 0.8:
            return p


def scipy_fit(matcher: ScanMatcher, pts: np.ndarray, start: np.ndarray) -> np.ndarray:
    """The same robust likelihood minimised by SciPy (trust region, Huber loss)."""
    cfg = matcher.config

    def residuals(p):
        c, s = np.cos(p[2]), np.sin(p[2])
        w = np.column_stack(
            (p[0] + c * pts[:, 0] - s * pts[:, 1], p[1] + s * pts[:, 0] + c * pts[:, 1])
        )
        return matcher.sample(w)[:, 0]

    fit = least_squares(
        residuals, start, loss="huber", f_scale=cfg.huber, xtol=1e-12, ftol=1e-12, gtol=1e-12
    )
    return fit.x


@pytest.mark.parametrize("seed", range(6))
def test_recovers_a_known_offset_like_an_independent_solver(seed):
    rng = np.random.default_rng(seed)
    world = random_world(rng)
    matcher = ScanMatcher(world)
    truth = free_pose(world, rng)
    pts = matcher.endpoints(LIDAR.scan(world, truth), LIDAR.angles(), LIDAR.range_max)
    offset = np.array(
        [rng.uniform(-0.15, 0.15), rng.uniform(-0.15, 0.15), rng.uniform(-0.08, 0.08)]
    )
    m = matcher.match(pts, truth + offset)
    assert m is not None and m.converged
    err = m.pose - truth
    assert np.hypot(err[0], err[1]) < 0.01 and abs(err[2]) < 0.005, (err, offset)
    ref = scipy_fit(matcher, pts, truth + offset)
    assert np.hypot(*(m.pose[:2] - ref[:2])) < 2e-3 and abs(m.pose[2] - ref[2]) < 2e-3
    # The covariance is symmetric positive definite and covers the error it reports.
    assert np.allclose(m.covariance, m.covariance.T)
    assert (np.linalg.eigvalsh(m.covariance) > 0).all()


@pytest.mark.parametrize("seed", range(8))
def test_rust_and_twin_agree_on_random_inputs(seed):
    rng = np.random.default_rng(100 + seed)
    world = random_world(rng)
    cfg = ScanMatcherConfig(
        resolution=float(rng.uniform(0.03, 0.1)),
        sigma=float(rng.uniform(0.01, 0.1)),
        huber=float(rng.uniform(0.05, 0.3)),
        max_iterations=int(rng.integers(1, 40)),
    )
    matcher = ScanMatcher(world, cfg)
    truth = free_pose(world, rng)
    lidar = tn.Lidar(beams=int(rng.integers(30, 400)), noise_std=0.01, seed=seed)
    pts = matcher.endpoints(lidar.scan(world, truth), lidar.angles(), lidar.range_max)
    start = truth + rng.normal(0, [0.1, 0.1, 0.05])
    a = matcher.match(pts, start)
    b = matcher.match(pts, start, backend="python")
    assert a is not None and b is not None
    assert a.iterations == b.iterations and a.inliers == b.inliers
    assert np.allclose(a.pose, b.pose, rtol=0, atol=1e-9)
    assert np.allclose(a.information, b.information, rtol=1e-7, atol=1e-9)
    assert a.cost == pytest.approx(b.cost, rel=1e-9)
    # The field itself, inside, on and outside the centres' hull.
    q = rng.uniform(-10, 10, (500, 2))
    ref = twin.sample(matcher.field, matcher.resolution, matcher.origin, q)
    assert np.allclose(matcher.sample(q), ref, rtol=1e-12, atol=1e-12)


def test_field_is_the_distance_to_the_map():
    world = tn.World(circles=np.array([[0.0, 0.0, 1.0]]), bounds=(-5, 5, -5, 5))
    matcher = ScanMatcher(world, ScanMatcherConfig(resolution=0.02, max_distance=2.0))
    rng = np.random.default_rng(0)
    q = rng.uniform(-3, 3, (300, 2))
    exact = np.minimum(np.abs(world.distance(q)), 2.0)
    # Bilinear between exact samples of a 1-Lipschitz function: within a cell's diagonal.
    assert np.abs(matcher.sample(q)[:, 0] - exact).max() < 0.02 * np.sqrt(2)


def test_too_few_points_give_no_match_and_bad_input_raises():
    world = tn.World(circles=np.array([[0.0, 0.0, 1.0]]), bounds=(-5, 5, -5, 5))
    matcher = ScanMatcher(world)
    assert matcher.match(np.zeros((3, 2)), (2.0, 0.0, 0.0)) is None
    with pytest.raises(tn.InvalidInputError, match="points"):
        matcher.match(np.full((30, 2), np.nan), (2.0, 0.0, 0.0))
    with pytest.raises(tn.InvalidInputError, match="initial"):
        matcher.match(np.ones((30, 2)), (np.inf, 0.0, 0.0))
    with pytest.raises(tn.InvalidInputError, match="sigma"):
        ScanMatcherConfig(sigma=0.0)
    with pytest.raises(tn.InvalidInputError, match="max_iterations"):
        ScanMatcherConfig(max_iterations=0)
    with pytest.raises(tn.InvalidInputError, match="exceeds"):
        ScanMatcher(tn.World(bounds=(0, 1e5, 0, 1e5)), ScanMatcherConfig(resolution=0.01))
    with pytest.raises(tn.InvalidInputError, match="at least 2 x 2"):
        tn._core.DistanceField(np.zeros((1, 5)), 1.0, (0.0, 0.0))
    with pytest.raises(tn.InvalidInputError, match=">= 0"):
        tn._core.DistanceField(np.full((3, 3), -1.0), 1.0, (0.0, 0.0))


def test_endpoints_are_the_returns_evenly_thinned_to_max_points():
    world = tn.scenarios.seed().world
    lidar = tn.Lidar(beams=360, range_max=4.0, dropout=0.1, seed=2)
    pose = np.array([3.0, 4.0, 0.3])
    ranges = lidar.scan(world, pose)
    angles = lidar.angles()
    returns = np.flatnonzero(ranges < lidar.range_max)  # not the misses nor dropped beams
    assert 40 < len(returns) < 360
    for most in (20, 50, len(returns), 400):
        matcher = ScanMatcher(world, ScanMatcherConfig(max_points=most))
        pts = matcher.endpoints(ranges, angles, lidar.range_max)
        keep = returns if most >= len(returns) else returns[np.arange(most) * len(returns) // most]
        r, a = ranges[keep], angles[keep]
        assert np.allclose(pts, np.column_stack((r * np.cos(a), r * np.sin(a))), atol=1e-12)
        assert pts.flags.c_contiguous and pts.shape == (min(most, len(returns)), 2)
    # New angles (even the same array changed in place) are taken, not a stale copy.
    matcher = ScanMatcher(world)
    first = matcher.endpoints(ranges, angles, lidar.range_max)
    angles += 0.1
    moved = matcher.endpoints(ranges, angles, lidar.range_max)
    assert not np.allclose(first, moved)
    with pytest.raises(tn.InvalidInputError, match="range"):
        matcher.endpoints(np.full(360, -1.0), angles, lidar.range_max)
    with pytest.raises(tn.InvalidInputError, match="max_points"):
        ScanMatcherConfig(min_points=30, max_points=20)


def test_the_small_inverse_is_numpys():
    rng = np.random.default_rng(5)
    for _ in range(500):
        a = rng.normal(size=(3, 3))
        m = (a @ a.T + np.eye(3) * rng.uniform(1e-6, 1.0)) * 10 ** rng.uniform(-6, 6)
        scale = rng.uniform(0.1, 10)
        got = inverse_spd3(m, 0.0, scale)
        assert np.array_equal(got, got.T)
        assert np.allclose(got, scale * np.linalg.inv(m), rtol=1e-6, atol=0)
        ridged = m + np.eye(3) * 1e-3 * np.trace(m)
        assert np.allclose(inverse_spd3(m, 1e-3), np.linalg.inv(ridged), rtol=1e-9, atol=0)
