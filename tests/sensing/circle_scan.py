"""Closed-form lidar ranges among circles inside rectangular bounds, for the costmap's tests
and benchmark (the lidar of ``trinav.sensing`` is not needed to make a scan)."""

from __future__ import annotations

import numpy as np


def circle_scan(
    circles: np.ndarray,
    bounds: tuple[float, float, float, float],
    pose: tuple[float, float, float],
    angles: np.ndarray,
    range_max: float,
) -> np.ndarray:
    """Range (m) of each beam from ``pose = (x, y, theta)`` at ``theta + angles`` to the
    first circle ``(x, y, r)`` or side of `bounds` it meets, `range_max` where it meets
    nothing nearer. A sensor inside a circle reads 0."""
    x, y, theta = pose
    a = theta + np.asarray(angles, dtype=np.float64)
    d = np.stack([np.cos(a), np.sin(a)], axis=1)  # (B, 2)
    best = np.full(len(a), float(range_max))
    c = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    if len(c):
        f = np.array([x, y]) - c[:, :2]  # (n, 2)
        b = d @ f.T  # (B, n)
        q = np.sum(f * f, axis=1) - c[:, 2] ** 2  # (n,)
        disc = b * b - q
        with np.errstate(invalid="ignore"):
            t = -b - np.sqrt(disc)
        t = np.where(q <= 0, 0.0, t)  # inside a circle
        t = np.where((disc >= 0) & (t >= 0), t, np.inf)
        best = np.minimum(best, t.min(axis=1))
    xmin, xmax, ymin, ymax = bounds
    with np.errstate(divide="ignore", invalid="ignore"):
        for lo, hi, p, dv in ((xmin, xmax, x, d[:, 0]), (ymin, ymax, y, d[:, 1])):
            t = np.where(dv > 0, (hi - p) / dv, np.where(dv < 0, (lo - p) / dv, np.inf))
            best = np.minimum(best, t)
    return best
