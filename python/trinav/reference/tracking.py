"""Reference twin of ``trinav-core/src/sensing/tracking.rs``: the clusters of a scan and
their circles, vectorised over points and clusters in NumPy. Same rules in the same order
(see that file and :mod:`trinav.sensing.tracking`): a stable sort by bearing, splits on
range-adaptive gaps with the wrap-around, clusters kept by size and extent, a radius from the
angle subtended, the Gauss-Newton fit with that radius as prior, clamping, the fallback to
the start for a failed fit, and the fixed-radius refit; and the tracks' constant-velocity
Kalman filters (:class:`CvFilters`), batched over tracks."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FIT_STEPS = 4
REFIT_STEPS = 2
EPS = 1e-12
DAMPING = 1e-9


def cluster(
    points: NDArray[np.float64],
    origin: NDArray[np.float64],
    gap: float,
    gap_per_range: float,
    min_points: int,
    radius_min: float,
    radius_max: float,
    range_std: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """``(circles (m, 3) world frame, points (p, 2) relative to origin, offsets (m + 1,))``
    as the core's ``cluster``."""
    n = len(points)
    empty = (np.zeros((0, 3)), np.zeros((0, 2)), np.zeros(1, dtype=np.int64))
    if n < min_points:
        return empty
    rel = points - origin
    bearing = np.arctan2(rel[:, 1], rel[:, 0])
    order = np.argsort(bearing, kind="stable")
    rel, bearing = rel[order], bearing[order]
    rng = np.hypot(rel[:, 0], rel[:, 1])
    nxt = np.roll(np.arange(n), -1)
    gaps = np.hypot(rel[nxt, 0] - rel[:, 0], rel[nxt, 1] - rel[:, 1])
    split = gaps > gap + gap_per_range * np.minimum(rng, rng[nxt])
    if not split.any():
        split[int(np.argmax(gaps))] = True
    first = int(np.flatnonzero(split)[0]) + 1
    if first != n:
        rel, bearing, rng, split = (np.roll(a, -first, axis=0) for a in (rel, bearing, rng, split))
    ends = np.flatnonzero(split)
    starts = np.concatenate(([0], ends[:-1] + 1))
    counts = ends - starts + 1
    head = rel[np.repeat(starts, counts)]  # each point's cluster's first point
    extent = np.maximum.reduceat(np.hypot(rel[:, 0] - head[:, 0], rel[:, 1] - head[:, 1]), starts)
    keep = (counts >= min_points) & (extent <= 2.0 * radius_max)
    if not keep.any():
        return empty
    cnt = counts[keep]
    m = len(cnt)
    sel = np.repeat(keep, counts)
    rel, bearing, rng = rel[sel], bearing[sel], rng[sel]
    label = np.repeat(np.arange(m), cnt)
    offsets = np.concatenate(([0], np.cumsum(cnt))).astype(np.int64)
    first_pt, last_pt = offsets[:-1], offsets[1:] - 1
    span = np.mod(bearing[last_pt] - bearing[first_pt], 2.0 * math.pi)
    step = span / (cnt - 1)
    half = np.minimum(0.5 * (span + step), 0.5 * math.pi - 1e-6)
    near = np.minimum.reduceat(rng, first_pt)
    s = np.sin(half)
    r_angle = np.clip(near * s / (1.0 - s), radius_min, radius_max)
    sigma = np.maximum(0.5 * near * step, 1e-3)
    weight = (range_std / sigma) ** 2
    mean = np.add.reduceat(rel, first_pt, axis=0) / cnt[:, None]
    away = mean / np.maximum(np.hypot(mean[:, 0], mean[:, 1]), EPS)[:, None]
    start = mean + r_angle[:, None] * away
    with np.errstate(all="ignore"):
        c, r = _gauss_newton(rel, first_pt, label, start, r_angle, weight, FIT_STEPS)
        clamped = (r < radius_min) | (r > radius_max)
        r = np.clip(r, radius_min, radius_max)
        ahead = np.einsum("ij,ij->i", c - mean, away)
        bad = ~(np.isfinite(c).all(axis=1) & np.isfinite(r)) | ~(ahead > 0.0)
    c[bad], r[bad] = start[bad], r_angle[bad]
    again = clamped & ~bad
    if again.any():
        c2, _ = _gauss_newton(rel, first_pt, label, c, r, None, REFIT_STEPS)
        c[again] = c2[again]
    circles = np.column_stack((c + origin, r))
    return circles, rel, offsets


def refit(
    rel: NDArray[np.float64],
    offsets: NDArray[np.int64],
    circles: NDArray[np.float64],
    origin: NDArray[np.float64],
    radii: NDArray[np.float64],
) -> NDArray[np.float64]:
    """World-frame centres of the clusters for new `radii`, as the core's ``refit_all``."""
    m = len(circles)
    if m == 0:
        return np.zeros((0, 2))
    cnt = np.diff(offsets)
    label = np.repeat(np.arange(m), cnt)
    c, _ = _gauss_newton(
        rel, offsets[:-1], label, circles[:, :2] - origin, radii, None, REFIT_STEPS
    )
    return c + origin


def _gauss_newton(
    rel: NDArray[np.float64],
    starts: NDArray[np.int64],
    label: NDArray[np.int64],
    centres: NDArray[np.float64],
    radii: NDArray[np.float64],
    weight: NDArray[np.float64] | None,
    steps: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """`steps` Gauss-Newton steps on ``sum (|p - c| - r)^2 + w (r - r0)^2`` per cluster
    (``r0`` the starting radius); `weight` None: the radius stays fixed."""
    c, r, r0 = centres.copy(), radii.copy(), radii
    cnt = np.diff(np.append(starts, len(rel))).astype(np.float64)
    sums = np.empty((len(rel), 8))
    for _ in range(steps):
        d = rel - c[label]
        dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), EPS)
        ux, uy = d[:, 0] / dist, d[:, 1] / dist
        e = dist - r[label]
        sums[:, 0], sums[:, 1], sums[:, 2] = ux * ux, ux * uy, uy * uy
        sums[:, 3], sums[:, 4] = ux, uy
        sums[:, 5], sums[:, 6], sums[:, 7] = ux * e, uy * e, e
        S = np.add.reduceat(sums, starts, axis=0)
        axx, axy, ayy = S[:, 0] + DAMPING * cnt, S[:, 1], S[:, 2] + DAMPING * cnt
        if weight is None:
            det = axx * ayy - axy * axy
            c = c + np.column_stack(
                ((ayy * S[:, 5] - axy * S[:, 6]) / det, (axx * S[:, 6] - axy * S[:, 5]) / det)
            )
            continue
        A = np.empty((len(c), 3, 3))
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2] = axx, axy, S[:, 3]
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2] = axy, ayy, S[:, 4]
        A[:, 2, 0], A[:, 2, 1], A[:, 2, 2] = S[:, 3], S[:, 4], cnt + weight
        g = np.column_stack((S[:, 5], S[:, 6], S[:, 7] - weight * (r - r0)))
        step = np.linalg.solve(A, g[:, :, None])[:, :, 0]
        c = c + step[:, :2]
        r = r + step[:, 2]
    return c, r


class CvFilters:
    """The core's ``CvFilters``: one constant-velocity Kalman filter per track on ``(x, y,
    vx, vy)``, white acceleration noise `accel_psd` (m^2/s^3), position measurements with
    `measurement_std` (m), births at rest with `initial_speed_std` (m/s); Joseph-form
    updates."""

    def __init__(self, accel_psd: float, measurement_std: float, initial_speed_std: float):
        self.q = accel_psd
        self.r = measurement_std**2
        self.v0 = initial_speed_std**2
        self.R = np.diag([self.r, self.r])
        self.x = np.zeros((0, 4))
        self.P = np.zeros((0, 4, 4))

    def __len__(self) -> int:
        return len(self.x)

    def predict(self, dt: float) -> None:
        if dt == 0.0:
            return
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        a, b, c = self.q * dt**3 / 3.0, self.q * dt * dt / 2.0, self.q * dt
        Q = np.array([[a, 0, b, 0], [0, a, 0, b], [b, 0, c, 0], [0, b, 0, c]])
        self.x[:, 0] += dt * self.x[:, 2]
        self.x[:, 1] += dt * self.x[:, 3]
        self.P = F @ self.P @ F.T + Q

    def costs(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        sxx = self.P[:, 0, 0, None] + self.r
        sxy = self.P[:, 0, 1, None]
        syy = self.P[:, 1, 1, None] + self.r
        dx = z[None, :, 0] - self.x[:, 0, None]
        dy = z[None, :, 1] - self.x[:, 1, None]
        det = sxx * syy - sxy * sxy
        return np.asarray((syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / det)

    def correct(self, idx: NDArray[np.int64], z: NDArray[np.float64]) -> None:
        P = self.P[idx]
        K = P[:, :, :2] @ np.linalg.inv(P[:, :2, :2] + self.R)  # (k, 4, 2)
        self.x[idx] += (K @ (z - self.x[idx, :2])[:, :, None])[:, :, 0]
        A = np.tile(np.eye(4), (len(idx), 1, 1))
        A[:, :, :2] -= K
        P = A @ P @ A.transpose(0, 2, 1) + K @ self.R @ K.transpose(0, 2, 1)
        self.P[idx] = 0.5 * (P + P.transpose(0, 2, 1))

    def retain(self, keep: NDArray[np.bool_]) -> None:
        self.x, self.P = self.x[keep], self.P[keep]

    def birth(self, z: NDArray[np.float64]) -> None:
        k = len(z)
        x = np.zeros((k, 4))
        x[:, :2] = z
        P = np.zeros((k, 4, 4))
        P[:, 0, 0] = P[:, 1, 1] = self.r
        P[:, 2, 2] = P[:, 3, 3] = self.v0
        self.x = np.concatenate((self.x, x))
        self.P = np.concatenate((self.P, P))

    def states(self) -> NDArray[np.float64]:
        return self.x.copy()

    def covariances(self) -> NDArray[np.float64]:
        return self.P.copy()
