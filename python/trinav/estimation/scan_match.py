"""Scan-to-map matching: the pose at which a lidar scan fits the prior map best.

The map becomes a likelihood field once: the distance (m) from each cell centre of a grid
over the map's bounds (plus a margin) to the map's nearest surface, ``|world.distance|``
(exact, signed clearance made unsigned) clipped at ``max_distance``. Between centres the
field is bilinear. :meth:`ScanMatcher.match` then fits the pose ``(x, y, theta)`` that
minimises ``sum_i rho(d(T(pose) p_i)) / sigma^2`` over the scan's endpoints ``p_i`` (robot
frame), ``rho`` the Huber function of threshold ``huber`` (returns off what the map shows,
such as unmapped obstacles and movers, are down-weighted), by Gauss-Newton with reweighted
residuals and step halving, from the filter's predicted pose, until a step is short or
gains less than ``min_decrease`` in log-likelihood. The fit's information
matrix (the Gauss-Newton Hessian ``sum w_i J_i^T J_i / sigma^2``) gives its covariance:
its inverse, times the fit's variance factor (the residuals' own spread against ``sigma``,
``2 C / (n - 3)``, at least ``(sigma_floor / sigma)^2``), times ``covariance_scale``
(neighbouring beams' errors are correlated, which a sum over independent beams does not
know). The loop runs in the Rust core
(``trinav_core::estimation::scan_match``); ``backend="python"`` runs the NumPy twin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._validate import backend as check_backend
from .._validate import float_array, integer, non_negative, positive
from .._validate import ranges as check_ranges
from ..errors import InvalidInputError
from ..planning.world import World

__all__ = ["ScanMatcherConfig", "ScanMatch", "ScanMatcher", "MAX_FIELD_CELLS", "inverse_spd3"]

#: Most cells of a likelihood field (16 million: 128 MB of float64).
MAX_FIELD_CELLS = 1 << 24
_MAX_ITERATIONS = 1000  # the core's limit


def inverse_spd3(m: NDArray[np.float64], ridge: float = 0.0, scale: float = 1.0):
    """``scale * (m + ridge * trace(m) * I)^-1`` of a symmetric positive (semi-)definite
    ``(3, 3)`` matrix `m`, from its upper triangle, symmetric by construction: the
    adjugate over the determinant, in floats (a tenth of the time of
    ``numpy.linalg.inv`` on so small a matrix; its accuracy is ample for the
    covariances it inverts)."""
    (a, b, c), (_, d, e), (_, _, f) = m.tolist()
    r = ridge * max(a + d + f, 1e-300)
    a, d, f = a + r, d + r, f + r
    c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
    det = a * c00 + b * c01 + c * c02
    k = scale / det
    return np.array(
        [
            [c00 * k, c01 * k, c02 * k],
            [c01 * k, (a * f - c * c) * k, (b * c - a * e) * k],
            [c02 * k, (b * c - a * e) * k, (a * d - b * b) * k],
        ]
    )


@dataclass(frozen=True)
class ScanMatcherConfig:
    """Tuning of :class:`ScanMatcher` (m, rad)."""

    resolution: float = 0.05
    """Cell size (m) of the likelihood field."""
    max_distance: float = 1.0
    """Field values are clipped here (m): farther than this from every surface reads the
    same (no gradient)."""
    sigma: float = 0.05
    """Standard deviation (m) of an endpoint's distance to the map's surface (the lidar's
    range noise and the field's interpolation error together)."""
    huber: float = 0.1
    """Huber threshold (m): endpoints farther from the map count linearly, not
    quadratically."""
    max_iterations: int = 30
    """Most Gauss-Newton iterations per scan."""
    tolerance: float = 1e-4
    """A step shorter than this (m, plus rad) ends the fit."""
    min_decrease: float = 0.01
    """A step lowering the cost (a negative log-likelihood, :attr:`ScanMatch.cost`) by
    less than this ends the fit: it moved the pose by at most about ``sqrt(2 *
    min_decrease)`` standard deviations of the likelihood."""
    sigma_floor: float = 0.002
    """The least residual spread (m) the covariance assumes, however well a scan fits."""
    covariance_scale: float = 1.0
    """Factor on the fit's covariance: beams are not independent (docs/estimation.md
    measures it)."""
    min_points: int = 20
    """Fewer returns than this give no match."""
    max_points: int = 120
    """:meth:`ScanMatcher.endpoints` keeps at most this many returns, evenly spaced
    among a scan's returns: the fit's cost grows with the points, its accuracy only with
    their square root, and neighbouring beams' errors are correlated anyway
    (``docs/estimation-speed.md`` measures it)."""

    def __post_init__(self) -> None:
        for name in (
            "resolution",
            "max_distance",
            "sigma",
            "sigma_floor",
            "huber",
            "covariance_scale",
        ):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        object.__setattr__(self, "tolerance", non_negative("tolerance", self.tolerance))
        object.__setattr__(self, "min_decrease", non_negative("min_decrease", self.min_decrease))
        it = integer("max_iterations", self.max_iterations)
        if not 1 <= it <= _MAX_ITERATIONS:
            raise InvalidInputError(f"max_iterations must be in 1..{_MAX_ITERATIONS}, got {it}")
        object.__setattr__(self, "max_iterations", it)
        mp = integer("min_points", self.min_points)
        if mp < 1:
            raise InvalidInputError(f"min_points must be >= 1, got {mp}")
        object.__setattr__(self, "min_points", mp)
        xp = integer("max_points", self.max_points)
        if xp < mp:
            raise InvalidInputError(f"max_points must be >= min_points ({mp}), got {xp}")
        object.__setattr__(self, "max_points", xp)


@dataclass(frozen=True, eq=False)
class ScanMatch:
    """One fit: ``pose`` ``(x, y, theta)`` (m, m, rad), its ``covariance`` ``(3, 3)``
    (scaled, see :attr:`ScanMatcherConfig.covariance_scale`) and ``information`` (the
    unscaled inverse), the robust ``cost``, ``iterations``, ``converged``, and how many of
    the ``points`` returns lie within the Huber threshold (``inliers``)."""

    pose: NDArray[np.float64]
    covariance: NDArray[np.float64]
    information: NDArray[np.float64]
    cost: float
    iterations: int
    converged: bool
    inliers: int
    points: int

    @property
    def inlier_fraction(self) -> float:
        """``inliers / points`` (0 without points)."""
        return self.inliers / self.points if self.points else 0.0


class ScanMatcher:
    """Matches scans against `world`, the prior map (see the module docs)."""

    def __init__(self, world: World, config: ScanMatcherConfig | None = None):
        if not isinstance(world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {type(world).__name__}")
        self.config = config if config is not None else ScanMatcherConfig()
        if not isinstance(self.config, ScanMatcherConfig):
            raise InvalidInputError(
                f"config must be a ScanMatcherConfig, got {type(config).__name__}"
            )
        cfg = self.config
        xmin, xmax, ymin, ymax = world.bounds
        res = cfg.resolution
        # A margin of a few cells: endpoints on the bounds (noise pushes some beyond) stay
        # inside the centres' hull, where the field has a gradient.
        margin = 4 * res
        cols = math.ceil((xmax - xmin + 2 * margin) / res)
        rows = math.ceil((ymax - ymin + 2 * margin) / res)
        if rows * cols > MAX_FIELD_CELLS:
            raise InvalidInputError(
                f"a likelihood field of {rows} x {cols} cells at {res} m exceeds "
                f"{MAX_FIELD_CELLS} cells: choose a coarser resolution"
            )
        self.origin = (xmin - margin, ymin - margin)
        xs = self.origin[0] + (np.arange(cols) + 0.5) * res
        ys = self.origin[1] + (np.arange(rows) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys)
        d = np.abs(world.distance(np.column_stack((gx.ravel(), gy.ravel()))))
        self.field = np.minimum(d, cfg.max_distance).reshape(rows, cols)
        self.field.setflags(write=False)
        """``(rows, cols)`` likelihood field (m), read-only."""
        self._inner = _core.DistanceField(self.field, res, self.origin)
        # The beam angles of the last scan and their cosines and sines: a lidar's angles
        # do not change from scan to scan.
        self._angles = np.zeros(0)
        self._cos_sin = np.zeros((0, 2))
        self._cov_floor = (cfg.sigma_floor / cfg.sigma) ** 2

    @property
    def resolution(self) -> float:
        """Cell size (m) of the field."""
        return self.config.resolution

    def sample(self, points: ArrayLike) -> NDArray[np.float64]:
        """``(n, 3)`` field values and gradients ``(d, dd/dx, dd/dy)`` at world `points`
        ``(n, 2)`` (m)."""
        pts = float_array("points", points, (None, 2))
        return self._inner.sample(np.ascontiguousarray(pts))

    def endpoints(
        self, ranges: ArrayLike, beam_angles: ArrayLike, range_max: float
    ) -> NDArray[np.float64]:
        """``(k, 2)`` robot-frame endpoints (m) of the returns of a scan: the beams whose
        range is finite and below `range_max` (m), at most ``config.max_points`` of them
        evenly spaced among the returns (in beam order)."""
        a = beam_angles
        if not (
            type(a) is np.ndarray
            and a.dtype == np.float64
            and a.shape == self._angles.shape
            and np.array_equal(a, self._angles)
        ):
            a = float_array("beam_angles", beam_angles, (None,)).copy()
            self._angles = a
            self._cos_sin = np.column_stack((np.cos(a), np.sin(a)))
        r = ranges
        if not (
            type(r) is np.ndarray
            and r.dtype == np.float64
            and r.shape == a.shape
            and not (r < 0.0).any()
            and not np.isinf(r).any()
        ):
            r = check_ranges(ranges, a.shape[0], like="beam_angles")
        rmax = range_max if type(range_max) is float and range_max > 0.0 else None
        keep = np.flatnonzero(r < (positive("range_max", range_max) if rmax is None else rmax))
        n, most = keep.size, self.config.max_points
        if n > most:
            keep = keep[(np.arange(most) * n) // most]
        return self._cos_sin[keep] * r[keep, None]

    def match(
        self, points: ArrayLike, initial: ArrayLike, *, backend: str = "rust"
    ) -> ScanMatch | None:
        """Fit the robot-frame endpoints `points` ``(k, 2)`` (m) from the pose `initial`
        ``(x, y, theta)``; None with fewer than ``min_points`` points.
        ``backend="python"`` runs the NumPy twin."""
        cfg = self.config
        pts = points
        if backend == "rust" and type(pts) is np.ndarray and type(initial) is np.ndarray:
            # What the navigator hands in: the core checks the values (finite points and
            # pose, their number) itself and names them.
            if not (
                pts.dtype == np.float64
                and pts.ndim == 2
                and pts.shape[1] == 2
                and pts.flags.c_contiguous
            ):
                pts = float_array("points", points, (None, 2))
            if initial.dtype != np.float64 or initial.shape != (3,):
                initial = float_array("initial", initial, (3,), ("x", "y", "theta"))
            if len(pts) < cfg.min_points:
                return None
            x0, y0, t0 = initial.tolist()
            pose, info, cost, its, conv, inl = self._inner.match_scan(
                pts,
                (x0, y0, t0),
                cfg.sigma,
                cfg.huber,
                cfg.max_iterations,
                cfg.tolerance,
                cfg.min_decrease,
            )
        else:
            be = check_backend(backend)
            pts = np.ascontiguousarray(float_array("points", points, (None, 2)))
            p0 = float_array("initial", initial, (3,), ("x", "y", "theta"))
            if len(pts) < cfg.min_points:
                return None
            args = (cfg.sigma, cfg.huber, cfg.max_iterations, cfg.tolerance, cfg.min_decrease)
            if be == "rust":
                pose, info, cost, its, conv, inl = self._inner.match_scan(
                    pts, (float(p0[0]), float(p0[1]), float(p0[2])), *args
                )
            else:
                from ..reference import scan_match as twin

                pose, info, cost, its, conv, inl = twin.match_scan(
                    self.field, cfg.resolution, self.origin, pts, p0, *args
                )
            info = np.asarray(info, dtype=np.float64)
        # The residuals' own spread (the variance factor of the fit, 2 cost / (n - 3) in
        # units of sigma^2, exact when every return is an inlier) rescales the likelihood's
        # sigma: a noiseless scan is trusted more, a noisy one less.
        factor = max(2.0 * float(cost) / max(len(pts) - 3, 1), self._cov_floor)
        # Regularised inverse of the final Hessian (no second pass over the points): a
        # direction the scan does not constrain (a corridor) gets a large variance
        # instead of an error.
        cov = inverse_spd3(info, 1e-9, factor * cfg.covariance_scale)
        return ScanMatch(
            pose=np.array(pose, dtype=np.float64),
            covariance=cov,
            information=info,
            cost=float(cost),
            iterations=int(its),
            converged=bool(conv),
            inliers=int(inl),
            points=len(pts),
        )
