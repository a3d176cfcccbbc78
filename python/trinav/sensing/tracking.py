"""Multi-target tracking from lidar points: the movers (and unknown static obstacles) that
the prior map does not explain, as circles with a constant-velocity Kalman filter each.

One :meth:`Tracker.update` per scan (design notes and numbers: ``docs/tracking.md``):

1. **Explain.** Points within :attr:`TrackerConfig.known_tolerance` of the prior map's
   surface (or inside it) are dropped.
2. **Segment.** The rest, ordered by bearing from the sensor, split where two neighbours
   are farther apart than ``cluster_gap + cluster_gap_per_range * range``; the first and
   last segments join across the wrap-around. Segments of fewer than ``min_points`` points
   are noise; segments with a point farther than ``2 * radius_max`` from their first
   point are walls or other large shapes (or a ring around the sensor), not movers.
3. **Fit.** The lidar sees only the near side of a circle: a short arc, on which a free
   circle fit is poorly conditioned. The angle the segment subtends and its nearest range
   give a radius (``sin(half angle) = r / (d + r)``, good to half a beam step in angle);
   the geometric least-squares fit of centre and radius (Gauss-Newton, started behind the
   points, away from the sensor) takes that radius as a prior, weighed by ``range_std``.
   The radius is clamped to ``[radius_min, radius_max]``; a centre in front of the
   points falls back to the start.
4. **Associate.** Every track is predicted to the scan's time; cluster centres are matched
   to tracks by :func:`scipy.optimize.linear_sum_assignment` on the squared Mahalanobis
   distance of the innovation, pairs beyond ``gate`` refused.
5. **Filter.** A constant-velocity Kalman filter per track on ``(x, y, vx, vy)``, white
   acceleration noise of spectral density ``accel_psd``, measurements the fitted centres
   with ``measurement_std`` per axis (Joseph-form update: the covariance stays symmetric
   positive definite). A rigid object keeps its radius: the track's radius is the running
   mean of its measurements (the newest weighing at least ``radius_smoothing``), and the
   matched centre is refitted with it before the filter takes it.
6. **Manage.** An unmatched cluster starts a tentative track (velocity 0, standard
   deviation ``initial_speed_std`` per axis). A tentative track is confirmed at its
   ``confirm_hits``-th hit within its first ``confirm_window`` scans and deleted as soon as
   that can no longer happen; a confirmed track is deleted once it has gone unseen for
   longer than ``coast_time``. At most ``max_tracks`` tracks: only the ``max_tracks``
   clusters nearest the sensor take part, and births stop at the limit.

Steps 2 and 3 (the per-point work) and the Kalman filters run in the Rust core
(``trinav-core``'s ``sensing::tracking``; ``backend="python"``: their NumPy twins in
``trinav.reference.tracking``); the association is
:func:`scipy.optimize.linear_sum_assignment`, the bookkeeping plain Python over the few
tracks. A :class:`Tracker` holds its tracks and nothing else; nothing is random.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment  # type: ignore[import-untyped,unused-ignore]

from .. import _core
from .._validate import backend as check_backend
from .._validate import finite, float_array, integer, non_negative, positive, short
from ..errors import InvalidInputError
from ..planning.maps import GridMap
from ..planning.world import MovingCircle, World

__all__ = ["Known", "Track", "Tracker", "TrackerConfig"]

Known = Union[World, GridMap, Callable[[NDArray[np.float64]], ArrayLike]]
"""The static prior map for :meth:`Tracker.update`: a :class:`~trinav.World`, a
:class:`~trinav.GridMap`, or a callable taking ``(k, 2)`` points and returning their
``(k,)`` signed distances (m) to the map's surface (negative inside)."""


@dataclass(frozen=True)
class TrackerConfig:
    """Parameters of a :class:`Tracker` (all checked on creation)."""

    cluster_gap: float = 0.2
    """Neighbouring points (in bearing order) farther apart than this (m), plus the
    range-proportional part below, start a new cluster."""
    cluster_gap_per_range: float = 0.05
    """Growth of the split distance with the nearer point's range (m per m): neighbouring
    beams drift apart with range (1 degree beams: 0.017 m per m, more on oblique
    surfaces)."""
    min_points: int = 3
    """Clusters with fewer points are dropped as noise (>= 2)."""
    radius_min: float = 0.05
    """Smallest radius a fit may return (m, > 0)."""
    radius_max: float = 0.8
    """Largest radius a fit may return (m); a cluster wider than twice this (a point
    farther from its first point) is a wall or another large shape and starts no track."""
    range_std: float = 0.02
    """Standard deviation (m) of a point along its beam, as the circle fit assumes it: it
    weighs the points against the radius the cluster's angular width gives."""
    known_tolerance: float = 0.1
    """Points whose signed distance to the prior map is at most this (m) are explained by
    the map and skipped (a few range-noise standard deviations)."""
    gate: float = 13.8
    """Largest squared Mahalanobis distance of an association (chi-square, 2 degrees of
    freedom: 9.21 is the 99 % gate, 13.8 the 99.9 % one)."""
    accel_psd: float = 0.1
    """Spectral density of the white acceleration noise of the constant-velocity model
    (m^2/s^3): how hard a mover may change its velocity."""
    measurement_std: float = 0.03
    """Standard deviation (m) of a fitted centre, per axis."""
    initial_speed_std: float = 1.0
    """Standard deviation (m/s) of a new track's velocity (0) per axis."""
    confirm_hits: int = 3
    """Hits that confirm a track (M of M-of-N)."""
    confirm_window: int = 5
    """Scans from a track's birth within which it must collect `confirm_hits` hits (N),
    or be deleted."""
    coast_time: float = 1.0
    """A confirmed track unseen for longer than this (s) is deleted."""
    max_tracks: int = 64
    """At most this many tracks at once (>= 1): of a scan's clusters only the `max_tracks`
    nearest the sensor take part, and births stop at the limit (nearest first). It bounds
    the work and memory of a scan whatever the points."""
    radius_smoothing: float = 0.1
    """Weight of a new radius measurement in the track's radius (in ``(0, 1]``; 1 = no
    smoothing)."""

    def __post_init__(self) -> None:
        for name in (
            "cluster_gap",
            "radius_min",
            "radius_max",
            "gate",
            "accel_psd",
            "measurement_std",
            "range_std",
            "initial_speed_std",
            "coast_time",
            "radius_smoothing",
        ):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        for name in ("cluster_gap_per_range", "known_tolerance"):
            object.__setattr__(self, name, non_negative(name, getattr(self, name)))
        for name, low in (
            ("min_points", 2),
            ("confirm_hits", 1),
            ("confirm_window", 1),
            ("max_tracks", 1),
        ):
            v = integer(name, getattr(self, name))
            if v < low:
                raise InvalidInputError(f"{name} must be >= {low}, got {v}")
            object.__setattr__(self, name, v)
        if self.radius_min > self.radius_max:
            raise InvalidInputError(
                f"radius_min must be at most radius_max = {self.radius_max}, got {self.radius_min}"
            )
        if self.confirm_hits > self.confirm_window:
            raise InvalidInputError(
                f"confirm_hits must be at most confirm_window = {self.confirm_window}, "
                f"got {self.confirm_hits}"
            )
        if self.radius_smoothing > 1.0:
            raise InvalidInputError(
                f"radius_smoothing must be in (0, 1], got {self.radius_smoothing}"
            )


def _explainer(known: Any) -> Callable[[NDArray[np.float64]], Any]:
    """The signed-distance function of `known` (a :data:`Known`), or raise."""
    if isinstance(known, GridMap):
        known = known.world()
    if isinstance(known, World):
        # The points are checked already (finite float64 (k, 2), C-contiguous): the core's
        # query directly, as World.distance makes it after the same checks.
        return known._inner.distance
    if callable(known):
        return known
    raise InvalidInputError(
        f"known must be a trinav.World, a trinav.GridMap or a callable, got {short(known)}"
    )


def _sensor(sensor: Any) -> NDArray[np.float64]:
    """The ``(2,)`` position of `sensor`, an ``(x, y)`` or ``(x, y, theta)``, or raise."""
    if isinstance(sensor, (tuple, list)) and len(sensor) in (2, 3):
        names = ("x", "y", "theta")[: len(sensor)]
        vals = [finite(f"sensor {n}", v) for n, v in zip(names, sensor)]
        return np.array(vals[:2])
    s = float_array("sensor", sensor, (None,))
    if s.shape[0] not in (2, 3):
        raise InvalidInputError(f"sensor must be (x, y) or (x, y, theta), got shape {s.shape}")
    return s[:2]


def _points(points: Any) -> NDArray[np.float64]:
    """`points` as a finite C-contiguous float64 ``(k, 2)`` array, or raise; an array that
    already is one is taken as it is (the check the scan's points take every cycle)."""
    if (
        type(points) is np.ndarray
        and points.dtype == np.float64
        and points.ndim == 2
        and points.shape[1] == 2
        and points.flags.c_contiguous
        and np.isfinite(points).all()
    ):
        return points
    return float_array("points", points, (None, 2))


def _frozen(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.array(a, dtype=np.float64)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class Track:
    """One tracked object, its state at :attr:`time`: a circle of `radius` (m) whose centre
    is at `position` (m) and moves at `velocity` (m/s), with the ``(4, 4)`` `covariance` of
    ``(x, y, vx, vy)`` (m, m/s). `confirmed` once it passed the M-of-N rule; `age` (s) since
    its birth, `last_seen` (s) the time of its last associated cluster, `hits` the scans it
    was associated in. Arrays are read-only copies."""

    id: int
    time: float
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    radius: float
    covariance: NDArray[np.float64]
    confirmed: bool
    age: float
    last_seen: float
    hits: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", integer("id", self.id))
        object.__setattr__(self, "time", finite("time", self.time))
        object.__setattr__(self, "position", _frozen(float_array("position", self.position, (2,))))
        object.__setattr__(self, "velocity", _frozen(float_array("velocity", self.velocity, (2,))))
        object.__setattr__(self, "radius", positive("radius", self.radius))
        cov = float_array("covariance", self.covariance, (4, 4))
        object.__setattr__(self, "covariance", _frozen(cov))
        object.__setattr__(self, "confirmed", bool(self.confirmed))
        object.__setattr__(self, "age", non_negative("age", self.age))
        object.__setattr__(self, "last_seen", finite("last_seen", self.last_seen))
        object.__setattr__(self, "hits", integer("hits", self.hits))

    def at(self, t: float) -> NDArray[np.float64]:
        """The predicted circle ``(x, y, r)`` (m) at time `t` (s), at constant velocity (like
        :meth:`trinav.MovingCircle.at`)."""
        dt = finite("t", t) - self.time
        return np.array(
            [
                self.position[0] + self.velocity[0] * dt,
                self.position[1] + self.velocity[1] * dt,
                self.radius,
            ]
        )

    def as_mover(self) -> MovingCircle:
        """The track as a :class:`trinav.MovingCircle` (whose clock starts at 0): the same
        circle at every time."""
        p = self.position - self.velocity * self.time
        return MovingCircle(
            (float(p[0]), float(p[1])),
            (float(self.velocity[0]), float(self.velocity[1])),
            self.radius,
        )


class Tracker:
    """Tracks of the objects a lidar sees that the prior map does not explain (see the
    module documentation for the steps). ``Tracker(config)``; one :meth:`update` per scan,
    in time order. The segmentation, circle fits and Kalman filters run in the Rust core;
    ``backend="python"`` runs their NumPy reference twins instead."""

    def __init__(self, config: TrackerConfig | None = None, *, backend: str = "rust") -> None:
        self._backend = check_backend(backend)
        cfg = TrackerConfig() if config is None else config
        if not isinstance(cfg, TrackerConfig):
            raise InvalidInputError(
                f"config must be a trinav.TrackerConfig, got {type(cfg).__name__}"
            )
        self._config = cfg
        self.reset()

    @property
    def config(self) -> TrackerConfig:
        """The parameters."""
        return self._config

    def reset(self) -> None:
        """Forget every track (ids start again at 0)."""
        self._time: float | None = None
        self._next_id = 0
        cfg = self._config
        args = (cfg.accel_psd, cfg.measurement_std, cfg.initial_speed_std)
        if self._backend == "rust":
            self._kf: Any = _core.CvFilters(*args)
        else:
            from ..reference import tracking as twin

            self._kf = twin.CvFilters(*args)
        # Per track, in the filters' order:
        self._ids: list[int] = []
        self._radius: list[float] = []  # m, the running mean
        self._born: list[float] = []  # s
        self._seen: list[float] = []  # s, the last hit
        self._hits: list[int] = []
        self._misses: list[int] = []
        self._confirmed: list[bool] = []
        self._tracks: list[Track] = []
        self._states = np.zeros((0, 4))  # the filters' states at the last update

    @property
    def tracks(self) -> list[Track]:
        """Every current track (tentative ones too), by id, at the last update's time."""
        return list(self._tracks)

    @property
    def confirmed(self) -> list[Track]:
        """The confirmed tracks, by id (what a planner should avoid)."""
        return [tr for tr in self._tracks if tr.confirmed]

    def confirmed_circles(self) -> NDArray[np.float64]:
        """The confirmed tracks, by id, as a new ``(k, 5)`` array of rows ``(x, y, r, vx,
        vy)`` (m, m/s) at the last update's time: :attr:`confirmed` in one array (what a
        planner takes as moving disks)."""
        x = self._states
        circles = np.empty((len(x), 5))
        circles[:, :2], circles[:, 2], circles[:, 3:] = x[:, :2], self._radius, x[:, 2:]
        return circles[np.array(self._confirmed, dtype=bool)]

    @property
    def time(self) -> float | None:
        """Time (s) of the last update (None before the first)."""
        return self._time

    def update(
        self,
        t: float,
        points: ArrayLike,
        sensor: ArrayLike,
        known: Known | None = None,
    ) -> list[Track]:
        """Take one scan at time `t` (s, not before the previous update's): `points`
        ``(k, 2)`` the world-frame points (m) of the beams that hit something (finite; see
        :func:`trinav.scan_points` with ``range_max``), `sensor` the sensor's position
        ``(x, y)`` or pose ``(x, y, theta)`` (m; only the position is used), `known` the
        static prior map whose surfaces explain points (a :data:`Known`; None: nothing is
        explained). Returns :attr:`tracks`, every current track by id (filter on
        ``confirmed`` for the ones to avoid)."""
        tt = finite("t", t)
        if self._time is not None and tt < self._time:
            raise InvalidInputError(
                f"t must not be before the previous update's time {self._time}, got {tt}"
            )
        pts = _points(points)
        origin = _sensor(sensor)
        if known is not None:
            explain = _explainer(known)
            if len(pts):
                pts = pts[~self._explained(pts, explain)]
        circles, refit = self._clusters(pts, origin)
        near = np.arange(len(circles))
        if len(circles) > self._config.max_tracks:  # the nearest take part
            dist = np.hypot(circles[:, 0] - origin[0], circles[:, 1] - origin[1])
            near = np.sort(np.argsort(dist, kind="stable")[: self._config.max_tracks])
        dt = 0.0 if self._time is None else tt - self._time
        self._kf.predict(dt)
        self._time = tt
        self._associate_and_update(tt, origin, circles, near, refit)
        self._tracks = self._snapshot(tt)
        return list(self._tracks)

    # --- the steps ---------------------------------------------------------------------------

    def _explained(
        self, pts: NDArray[np.float64], explain: Callable[[NDArray[np.float64]], Any]
    ) -> NDArray[np.bool_]:
        try:
            d = np.asarray(explain(pts), dtype=np.float64)
        except InvalidInputError:
            raise
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"known must return (k,) distances for (k, 2) points: {short(exc, 120)}"
            ) from None
        if d.shape != (len(pts),):
            raise InvalidInputError(
                f"known must return distances of shape ({len(pts)},), got {d.shape}"
            )
        if np.isnan(d).any():
            raise InvalidInputError("known returned nan distances")
        return np.asarray(d <= self._config.known_tolerance)

    def _clusters(
        self, pts: NDArray[np.float64], origin: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], Callable[[NDArray[np.float64]], NDArray[np.float64]]]:
        """The circles ``(m, 3)`` of the clusters of `pts` seen from `origin`, and the refit
        of their centres for new radii."""
        cfg = self._config
        args = (
            cfg.cluster_gap,
            cfg.cluster_gap_per_range,
            cfg.min_points,
            cfg.radius_min,
            cfg.radius_max,
            cfg.range_std,
        )
        if self._backend == "rust":
            found = _core.tracking_clusters(pts, (float(origin[0]), float(origin[1])), *args)
            return found.circles(), found.refit
        from ..reference import tracking as twin

        circles, rel, offsets = twin.cluster(pts, origin, *args)
        return circles, lambda radii: twin.refit(rel, offsets, circles, origin, radii)

    def _associate_and_update(
        self,
        t: float,
        origin: NDArray[np.float64],
        found: NDArray[np.float64],
        near: NDArray[np.int64],
        refit: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    ) -> None:
        """Match the clusters `found[near]` (the ones that take part) to the tracks, update,
        delete and start tracks. The bookkeeping is plain Python over the few tracks (NumPy
        calls on arrays of ten cost more than the work)."""
        cfg = self._config
        circles = found[near]
        n, m = len(self._ids), len(circles)
        rows: list[int] = []
        cols: list[int] = []
        if n and m:
            d2 = self._kf.costs(np.ascontiguousarray(circles[:, :2]))
            cost = np.where(d2 <= cfg.gate, d2, 1e12)
            r, c = linear_sum_assignment(cost)
            ok = cost[r, c] <= cfg.gate
            rows, cols = r[ok].tolist(), c[ok].tolist()
        circ = circles.tolist()
        if rows:
            # The radius of a rigid object does not change: average its measurements (the
            # newest weighing at least radius_smoothing), then refit the matched centres with
            # it. A one-scan radius moves by a beam's width as the count of beams on the
            # object changes, and the centre with it, along the line of sight.
            radii = found[:, 2].copy()
            which = near[cols]
            for i, j, k in zip(rows, cols, which.tolist()):
                a = max(1.0 / (self._hits[i] + 1.0), cfg.radius_smoothing)
                self._radius[i] += a * (circ[j][2] - self._radius[i])
                radii[k] = self._radius[i]
                self._seen[i] = t
            z = np.ascontiguousarray(refit(radii)[which])
            self._kf.correct(np.asarray(rows, dtype=np.int64), z)
        hit = set(rows)
        keep = []
        for i in range(n):
            if i in hit:
                self._hits[i] += 1
            else:
                self._misses[i] += 1
            if self._hits[i] >= cfg.confirm_hits:
                self._confirmed[i] = True
            # Tentative: deleted once confirm_hits is out of reach within confirm_window
            # scans. Confirmed: deleted once unseen for longer than coast_time.
            if self._confirmed[i]:
                keep.append(t - self._seen[i] <= cfg.coast_time)
            else:
                keep.append(self._misses[i] <= cfg.confirm_window - cfg.confirm_hits)
        if not all(keep):
            self._drop(keep)
        matched = set(cols)
        new = [j for j in range(m) if j not in matched]
        room = max(cfg.max_tracks - len(self._ids), 0)
        if len(new) > room:  # the nearest first
            ox, oy = float(origin[0]), float(origin[1])
            by_range = sorted(new, key=lambda j: math.hypot(circ[j][0] - ox, circ[j][1] - oy))
            new = sorted(by_range[:room])
        self._birth(t, [circ[j] for j in new])

    def _drop(self, keep: list[bool]) -> None:
        self._kf.retain(np.asarray(keep, dtype=bool))
        for name in ("_ids", "_radius", "_born", "_seen", "_hits", "_misses", "_confirmed"):
            setattr(self, name, [v for v, k in zip(getattr(self, name), keep) if k])

    def _birth(self, t: float, circles: list[list[float]]) -> None:
        k = len(circles)
        if not k:
            return
        self._kf.birth(np.array([c[:2] for c in circles], dtype=np.float64))
        self._ids.extend(range(self._next_id, self._next_id + k))
        self._next_id += k
        self._radius.extend(c[2] for c in circles)
        self._born.extend([t] * k)
        self._seen.extend([t] * k)
        self._hits.extend([1] * k)
        self._misses.extend([0] * k)
        self._confirmed.extend([1 >= self._config.confirm_hits] * k)

    def _snapshot(self, t: float) -> list[Track]:
        """The tracks as records (built without re-checking: the filter made them)."""
        x = self._kf.states()
        P = self._kf.covariances()
        self._states = x
        x.flags.writeable = False
        P.flags.writeable = False
        rows = zip(
            self._ids, x, P, self._radius, self._confirmed, self._born, self._seen, self._hits
        )
        out = []
        for ident, xi, Pi, radius, confirmed, born, seen, hits in rows:
            tr = object.__new__(Track)
            tr.__dict__.update(
                id=ident,
                time=t,
                position=xi[:2],
                velocity=xi[2:],
                radius=radius,
                covariance=Pi,
                confirmed=confirmed,
                age=t - born,
                last_seen=seen,
                hits=hits,
            )
            out.append(tr)
        return out
