"""Lidar.scan_many: n scans in one Rust call, each row the single scan bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import trinav as tn
from trinav import _core


def _worlds():
    a = tn.World(np.array([[2.0, 1.0, 0.5], [4.0, 3.0, 0.7]]), (-1.0, 7.0, -1.0, 5.0))
    b = tn.World(
        bounds=(-2.0, 6.0, -2.0, 6.0),
        polygons=[tn.box_polygon((3.0, 1.0), (0.8, 0.6), angle=0.3)],
        walls=np.array([[1.0, 4.0, 5.0, 4.5]]),
    )
    return a, b


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_rows_are_the_single_scans(noise):
    a, b = _worlds()
    lidar = tn.Lidar(beams=90, range_max=6.0, noise_std=noise, dropout=noise, seed=3)
    rng = np.random.default_rng(0)
    n = 12
    poses = np.column_stack(
        (rng.uniform(-0.5, 5.5, n), rng.uniform(-0.5, 4.5, n), rng.uniform(-4, 4, n))
    )
    worlds = [a if i % 2 else b for i in range(n)]
    times = rng.uniform(0.0, 5.0, n)
    movers = [
        [tn.MovingCircle((1.0 + i * 0.2, 2.0), (0.3, -0.1), 0.3)] if i % 3 else [] for i in range(n)
    ]
    many = lidar.scan_many(worlds, poses, times, movers)
    single = np.stack([lidar.scan(w, p, t, m) for w, p, t, m in zip(worlds, poses, times, movers)])
    assert many.shape == (n, 90)
    np.testing.assert_array_equal(many, single)  # nan where dropped, in the same places
    shared = lidar.scan_many(a, poses, 1.5)
    np.testing.assert_array_equal(shared, np.stack([lidar.scan(a, p, 1.5) for p in poses]))


def test_empty_batch():
    a, _ = _worlds()
    assert tn.Lidar(beams=8).scan_many(a, np.zeros((0, 3))).shape == (0, 8)


def test_bad_batches_are_refused_before_allocating():
    a, b = _worlds()
    lidar = tn.Lidar(beams=8)
    with pytest.raises(tn.InvalidInputError, match="one per pose"):
        lidar.scan_many([a, b], np.zeros((3, 3)))
    with pytest.raises(tn.InvalidInputError, match="poses"):
        lidar.scan_many(a, np.zeros((3, 2)))
    with pytest.raises(tn.InvalidInputError, match="movers"):
        lidar.scan_many(a, np.zeros((2, 3)), 0.0, [[]])
    with pytest.raises(tn.InvalidInputError, match="worlds"):
        lidar.scan_many("map", np.zeros((2, 3)))
    with pytest.raises(tn.InvalidInputError, match="times"):
        lidar.scan_many(a, np.zeros((2, 3)), [0.0, np.nan])
    # More ranges than the limit: refused at once (not 512 MiB allocated, then freed).
    big = tn.Lidar(beams=_core.MAX_BEAMS)
    n = _core.MAX_SCAN_RANGES // _core.MAX_BEAMS + 1
    with pytest.raises(tn.InvalidInputError, match="limit"):
        big.scan_many(a, np.zeros((n, 3)))
    with pytest.raises(tn.InvalidInputError, match="one per pose"):
        _core.lidar_scan_many([a._inner, b._inner], np.zeros((3, 3)), 8, 8.0, 6.0)
