"""NumPy twin of the Rust scan matcher (``trinav_core::estimation::scan_match``): the same
bilinear field, Huber-reweighted Gauss-Newton with step halving (each trial pose
linearised in full, the accepted one kept as the next model), in vectorised NumPy."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

MAX_HALVINGS = 8
MIN_DECREASE = 1e-5


def sample(
    field: NDArray[np.float64],
    resolution: float,
    origin: tuple[float, float],
    points: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``(n, 3)`` bilinear value and gradient of `field` at `points` ``(n, 2)`` (m); the
    border value outside the centres (gradient 0 across the border)."""
    rows, cols = field.shape
    inv = 1.0 / resolution

    def axis(u: NDArray[np.float64], n: int):
        last = n - 1.0
        inside = (u > 0.0) & (u < last)
        c = np.where(inside, np.minimum(np.floor(np.where(inside, u, 0.0)), n - 2), 0.0)
        c = np.where(u >= last, n - 2, c)
        f = np.where(inside, u - c, np.where(u >= last, 1.0, 0.0))
        return c.astype(np.int64), f, inside.astype(np.float64)

    c, fu, du = axis((points[:, 0] - origin[0]) * inv - 0.5, cols)
    r, fv, dv = axis((points[:, 1] - origin[1]) * inv - 0.5, rows)
    f00, f01 = field[r, c], field[r, c + 1]
    f10, f11 = field[r + 1, c], field[r + 1, c + 1]
    bottom = f00 + fu * (f01 - f00)
    top = f10 + fu * (f11 - f10)
    d = bottom + fv * (top - bottom)
    gx = du * ((1.0 - fv) * (f01 - f00) + fv * (f11 - f10)) * inv
    gy = dv * (top - bottom) * inv
    return np.column_stack((d, gx, gy))


def _wrap(a: float) -> float:
    """The core's ``wrap_angle``: to (-pi, pi], in-range angles unchanged."""
    if -math.pi < a <= math.pi:
        return a
    r = math.pi - (math.pi - a) % (2.0 * math.pi)
    return r if r > -math.pi else math.pi


def _world(pose, points):
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rx = c * points[:, 0] - s * points[:, 1]
    ry = s * points[:, 0] + c * points[:, 1]
    return rx, ry


def _cost(e: NDArray[np.float64], k: float) -> float:
    a = np.abs(e)
    return float(np.where(a <= k, 0.5 * e * e, k * a - 0.5 * k * k).sum())


def match_scan(
    field, resolution, origin, points, initial, sigma, huber, max_iterations, tol, min_decrease
):
    """``(pose, information, cost, iterations, converged, inliers)`` as the core's
    ``match_scan``."""
    k = huber
    inv_var = 1.0 / (sigma * sigma)
    pose = [float(initial[0]), float(initial[1]), _wrap(float(initial[2]))]

    def linearise(p):
        rx, ry = _world(p, points)
        s = sample(field, resolution, origin, np.column_stack((p[0] + rx, p[1] + ry)))
        e, gx, gy = s[:, 0], s[:, 1], s[:, 2]
        j = np.column_stack((gx, gy, -gx * ry + gy * rx))
        a = np.abs(e)
        w = np.where(a <= k, 1.0, k / np.maximum(a, 1e-300))
        return _cost(e, k), j.T @ (w * e), (j * w[:, None]).T @ j, int((a <= k).sum())

    cost, g, h, inliers = linearise(pose)
    iterations, converged, scale = 0, len(points) == 0, 1.0
    while not converged and iterations < max_iterations:
        iterations += 1
        ridge = 1e-12 * (np.trace(h) + 1e-12)
        try:
            np.linalg.cholesky(h + np.eye(3) * ridge)
        except np.linalg.LinAlgError:
            converged = True
            break
        step = -np.linalg.solve(h + np.eye(3) * ridge, g) * scale
        accepted = None
        for _ in range(MAX_HALVINGS + 1):
            trial = [pose[0] + step[0], pose[1] + step[1], _wrap(pose[2] + step[2])]
            lin = linearise(trial)
            if lin[0] < cost:
                accepted = trial
                break
            step = step * 0.5
            scale *= 0.5
        scale = min(scale * 2.0, 1.0)
        if accepted is None:
            converged = True
            break
        pose = accepted
        before = cost
        cost, g, h, inliers = lin
        gain = before - cost
        if (
            math.hypot(step[0], step[1]) + abs(step[2]) < tol
            or gain <= MIN_DECREASE * before
            or gain * inv_var < min_decrease
        ):
            converged = True
    return tuple(pose), h * inv_var, cost * inv_var, iterations, converged, inliers
