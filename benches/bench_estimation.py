"""State estimation: one scan-to-map match (the reference scenario's map, a 360-beam
lidar of 2 cm noise, the fit started 10 cm and 3 degrees off) in the Rust core beside its
NumPy twin, the whole lidar update the navigator runs (endpoints, match, gated EKF update)
from that far start and from a start where the EKF's prediction puts it, and one EKF
control step (prediction, odometry and gyro updates).

    pytest benches/bench_estimation.py --benchmark-json=bench-estimation.json
    python benches/report.py bench-estimation.json
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

import trinav as tn
from trinav.estimation import EKF, EKFConfig, ScanMatcher

LIDAR = tn.Lidar(beams=360, range_max=8.0, noise_std=0.02, seed=3)
TRUTH = np.array([3.0, 4.0, 0.3])
START = TRUTH + np.array([0.08, -0.06, math.radians(3.0)])
PREDICTED = TRUTH + np.array([0.005, -0.004, math.radians(0.1)])


@pytest.fixture(scope="module")
def setup():
    world = tn.scenarios.seed().world
    matcher = ScanMatcher(world)
    ranges = LIDAR.scan(world, TRUTH)
    pts = matcher.endpoints(ranges, LIDAR.angles(), LIDAR.range_max)
    return matcher, ranges, pts


def _extra(benchmark, **info):
    benchmark.extra_info.update(info)
    if benchmark.stats is not None:  # None under --benchmark-disable
        benchmark.extra_info["us_per_call"] = benchmark.stats.stats.median * 1e6


@pytest.mark.parametrize("backend", ["rust", "python"])
def test_scan_match(benchmark, setup, backend):
    """The Gauss-Newton fit of one scan (the hot loop)."""
    matcher, _, pts = setup
    m = matcher.match(pts, START, backend=backend)
    assert m is not None and np.hypot(*(m.pose[:2] - TRUTH[:2])) < 0.02
    benchmark(matcher.match, pts, START, backend=backend)
    _extra(benchmark, points=len(pts), iterations=m.iterations, backend=backend)


@pytest.mark.parametrize("start", ["far", "predicted"])
def test_lidar_update(benchmark, setup, start):
    """What the navigator does per lidar update: endpoints, match, gated EKF update; the
    fit started 10 cm and 3 degrees off (``far``) or where the EKF's prediction puts a
    robot between two scans (``predicted``: 6 mm and 0.1 degree off)."""
    matcher, ranges, _ = setup
    p0, std = (START, 0.1) if start == "far" else (PREDICTED, 0.01)
    base = EKF(tn.Robot(), EKFConfig(initial_std=(std, std, std / 2, 0.1, 0.1)), state=[*p0, 0, 0])
    angles = LIDAR.angles()

    def update(ekf):
        pts = matcher.endpoints(ranges, angles, LIDAR.range_max)
        m = matcher.match(pts, ekf.state[:3])
        assert m is not None
        return ekf.update_pose(0.0, m)

    assert update(copy.deepcopy(base))
    benchmark.pedantic(update, setup=lambda: ((copy.deepcopy(base),), {}), rounds=300)
    m = matcher.match(matcher.endpoints(ranges, angles, LIDAR.range_max), p0)
    assert m is not None
    _extra(benchmark, beams=LIDAR.beams, points=m.points, iterations=m.iterations)


def test_ekf_control_step(benchmark):
    """One control step of the filter: prediction, odometry and gyro updates."""
    ekf = EKF(tn.Robot(), state=[0.0, 0.0, 0.0, 0.5, 0.2], slip_fraction=0.2)

    def step():
        ekf.predict((0.6, 0.3), 0.02)
        ekf.update_odometry(0.12, 0.13, 0.02)
        ekf.update_gyro(0.21, 0.02)

    benchmark(step)
    _extra(benchmark)
