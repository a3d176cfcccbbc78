"""Tracker.update with 10 movers in view of a 360-beam, 1 cm-noise lidar in a walled room
with a few mapped obstacles (the map explains the walls and obstacles; the 10 movers are
tracked, confirmed): one update of a 10 Hz sequence, the scans precomputed, the tracker
warmed up on the first second (10 scans). The Rust core's clustering beside its NumPy twin;
and the pieces of the cycle alone (the map's distance query that explains points, the
lidar scan the tracker consumes), to see where the time goes.

    pytest benches/bench_tracking.py --benchmark-json=bench-tracking.json
    python benches/report.py bench-tracking.json
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

import trinav as tn

RATE = 10.0
LIDAR = tn.Lidar(beams=360, range_max=8.0, noise_std=0.01, seed=1)
WORLD = tn.World(
    circles=np.array([[3.0, 3.0, 0.4], [-3.5, 2.5, 0.5], [2.5, -3.5, 0.3], [-2.0, -3.0, 0.4]]),
    bounds=(-6.0, 6.0, -6.0, 6.0),
)


def movers(n: int = 10, seed: int = 2) -> list[tn.MovingCircle]:
    """`n` movers on a ring of radius 2 to 4.5 m around the origin, walking slowly enough
    to stay in view (and apart) for the benchmark's few seconds."""
    rng = np.random.default_rng(seed)
    ang = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    rad = rng.uniform(2.0, 4.5, n)
    return [
        tn.MovingCircle(
            (float(r * math.cos(a)), float(r * math.sin(a))),
            tuple(rng.uniform(-0.3, 0.3, 2)),
            float(rng.uniform(0.2, 0.35)),
        )
        for a, r in zip(ang, rad)
    ]


@pytest.fixture(scope="module")
def scans():
    ms = movers()
    out = []
    for k in range(12):
        t = k / RATE
        pose = (0.1 * t, 0.0, 0.2 * t)
        ranges = LIDAR.scan(WORLD, pose, t, ms)
        out.append((t, tn.scan_points(ranges, pose, LIDAR.angles(), LIDAR.range_max), pose))
    return out


def _extra(benchmark, **info):
    benchmark.extra_info.update(info)
    if benchmark.stats is not None:  # None under --benchmark-disable
        benchmark.extra_info["us_per_call"] = benchmark.stats.stats.median * 1e6


@pytest.mark.parametrize("backend", ["rust", "python"])
def test_update_10_movers(benchmark, scans, backend):
    """One update from the same warmed-up state every round (a copy made outside the
    timing): 10 confirmed tracks, each matched to its cluster."""
    base = tn.Tracker(backend=backend)
    for t, pts, pose in scans[:10]:
        base.update(t, pts, pose, known=WORLD)
    assert len(base.confirmed) == 10
    t, pts, pose = scans[10]

    def setup():
        return (copy.deepcopy(base),), {}

    def step(tracker):
        return tracker.update(t, pts, pose, known=WORLD)

    assert sum(tr.hits == 11 for tr in step(copy.deepcopy(base))) == 10  # all matched
    benchmark.pedantic(step, setup=setup, rounds=500)
    _extra(benchmark, movers=10, beams=LIDAR.beams, backend=backend)


@pytest.mark.parametrize("backend", ["rust", "python"])
def test_clusters_alone(benchmark, scans, backend):
    """The segmentation and circle fits of one scan's unexplained points (the hot loop of
    the update): the Rust core beside its NumPy twin."""
    _, pts, pose = scans[10]
    pts = pts[WORLD.distance(pts) > tn.TrackerConfig().known_tolerance]
    tracker = tn.Tracker(backend=backend)
    circles, _ = tracker._clusters(pts, np.asarray(pose[:2]))
    assert len(circles) == 10
    benchmark(tracker._clusters, pts, np.asarray(pose[:2]))
    _extra(benchmark, points=len(pts), backend=backend)


def test_known_distance_alone(benchmark, scans):
    """The map query the update makes to explain points (part of the update's time)."""
    _, pts, _ = scans[10]
    benchmark(WORLD.distance, pts)
    _extra(benchmark, points=len(pts))


def test_lidar_scan_alone(benchmark):
    """The scan the cycle starts from (not part of the update's time)."""
    ms = movers()
    benchmark(LIDAR.scan, WORLD, (0.0, 0.0, 0.0), 1.0, ms)
    _extra(benchmark, movers=10, beams=LIDAR.beams)
