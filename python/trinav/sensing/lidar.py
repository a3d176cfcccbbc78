"""A planar lidar: exact ranges by ray casting in the Rust core, optional seeded noise.

Beam ``k`` of ``B`` points at ``theta + k * 2 pi / B`` for a full circle (``fov = 2 pi``, beam
0 straight ahead), otherwise at ``theta - fov/2 + k * fov / (B - 1)`` (both ends are
beams). A range is the distance (m) from the sensor (the robot's centre) to the first point
of the beam inside a closed obstacle: circles, polygons, boxes (boundaries included),
walls, the bounds (their sides are walls and everything outside is solid) and the movers
at the scan's time ``t``; ``range_max`` where nothing is met within it. Consequences:

* a beam tangent to a circle reads the distance to the tangent point;
* a beam running along a wall reads the distance to the wall's nearer end;
* a sensor on a surface (an obstacle's boundary, a wall, a side of the bounds, a mover's
  rim), inside an obstacle or a mover, or outside the bounds reads 0 on every beam.

Noise (``noise_std``, m, Gaussian) is added to the beams that hit something (a beam that
met nothing keeps ``range_max``: out of range stays out of range), and the result is
clipped to ``[0, range_max]``. A dropped beam (probability ``dropout``) reads ``nan``:
"no return"; consumers skip non-finite ranges. Both are drawn from
``np.random.default_rng((seed, |round(t * 1e6)|, t < 0))``: no state is kept, the same
``(seed, t, pose)`` gives the same scan and different times (to the microsecond) draw
differently.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._validate import backend as check_backend
from .._validate import finite, float_array, integer, non_negative, positive, short
from .._validate import ranges as check_ranges
from ..errors import InvalidInputError
from ..planning.world import Mover, World, movers_at

TAU = 2.0 * math.pi
POSE = ("x", "y", "theta")


@dataclass(frozen=True)
class Lidar:
    """A 2-D lidar at the robot's centre (see the module documentation for the beams and
    what a range means).

    ``beams``: number of beams (1 to ``trinav._core.MAX_BEAMS``; at least 2 for a partial
    field of view); ``range_max`` (m, > 0); ``fov`` (rad, in ``(0, 2 pi]``, exactly
    ``2 * math.pi`` for a full circle); ``noise_std`` (m, >= 0) of the Gaussian range
    noise; ``dropout`` (in ``[0, 1]``) the probability that a beam gives no return;
    ``seed`` (integer >= 0) of the noise.
    """

    beams: int = 360
    range_max: float = 8.0
    fov: float = TAU
    noise_std: float = 0.0
    dropout: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        beams = integer("beams", self.beams)
        if not 1 <= beams <= _core.MAX_BEAMS:
            raise InvalidInputError(f"beams must be in 1..{_core.MAX_BEAMS}, got {beams}")
        fov = positive("fov", self.fov)
        if fov > TAU:
            raise InvalidInputError(f"fov must be at most 2 pi, got {fov}")
        if fov < TAU and beams < 2:
            raise InvalidInputError(
                f"a fov below 2 pi spans both its ends and needs at least 2 beams, got {beams}"
            )
        dropout = non_negative("dropout", self.dropout)
        if dropout > 1.0:
            raise InvalidInputError(f"dropout must be a probability in [0, 1], got {dropout}")
        seed = integer("seed", self.seed)
        if seed < 0:
            raise InvalidInputError(f"seed must be >= 0, got {seed}")
        object.__setattr__(self, "beams", beams)
        object.__setattr__(self, "range_max", positive("range_max", self.range_max))
        object.__setattr__(self, "fov", fov)
        object.__setattr__(self, "noise_std", non_negative("noise_std", self.noise_std))
        object.__setattr__(self, "dropout", dropout)
        object.__setattr__(self, "seed", seed)

    def angles(self) -> NDArray[np.float64]:
        """The ``(beams,)`` beam angles (rad) relative to the heading, not wrapped."""
        return _core.lidar_angles(self.beams, self.range_max, self.fov)

    def scan(
        self,
        world: World,
        pose: ArrayLike,
        t: float = 0.0,
        movers: Iterable[Mover] = (),
        *,
        backend: str = "rust",
    ) -> NDArray[np.float64]:
        """The ``(beams,)`` ranges (m) seen from `pose` ``(x, y, theta)`` (m, m, rad) in
        `world` with the `movers` (any :class:`trinav.Mover`) where they are at time `t`
        (s), noise and dropouts included (``nan`` = no return). ``backend="python"`` runs
        the NumPy reference twin."""
        be = check_backend(backend)
        if not isinstance(world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {type(world).__name__}")
        p = float_array("pose", pose, (3,), POSE)
        tt = finite("t", t)
        if isinstance(movers, Mover) or not isinstance(movers, Iterable):
            raise InvalidInputError(
                f"movers must be a sequence of trinav.Mover, got {short(movers)}"
            )
        placed = movers_at(movers, tt)
        if be == "rust":
            ranges = _core.lidar_scan(
                world._inner,
                (float(p[0]), float(p[1]), float(p[2])),
                self.beams,
                self.range_max,
                self.fov,
                placed,
            )
        else:
            from ..reference import lidar as twin

            ranges = twin.scan(world, p, self.beams, self.range_max, self.fov, placed)
        return self._corrupt(ranges, tt)

    def scan_many(
        self,
        worlds: World | Sequence[World],
        poses: ArrayLike,
        times: ArrayLike = 0.0,
        movers: Sequence[Iterable[Mover]] | None = None,
    ) -> NDArray[np.float64]:
        """``(n, beams)`` ranges (m) of `n` scans in one Rust call (the GIL released): row
        ``i`` is ``scan(worlds[i], poses[i], times[i], movers[i])`` bit for bit, noise and
        dropouts included. `worlds` is one World for every pose or a sequence of `n`;
        `poses` ``(n, 3)`` ``(x, y, theta)`` (m, m, rad); `times` (s) one for all or ``(n,)``;
        `movers` None (no movers) or one sequence of :class:`trinav.Mover` per pose. At most
        ``trinav._core.MAX_SCAN_RANGES`` ranges per call."""
        p = float_array("poses", poses, (None, 3), POSE)
        n = p.shape[0]
        if isinstance(worlds, World):
            ws = [worlds]
        elif isinstance(worlds, Sequence) and all(isinstance(w, World) for w in worlds):
            ws = list(worlds)
            if len(ws) != n:
                raise InvalidInputError(
                    f"worlds must be one World or one per pose ({n}), got {len(ws)}"
                )
        else:
            raise InvalidInputError(
                f"worlds must be a trinav.World or a sequence of them, got {short(worlds)}"
            )
        tt = float_array("times", times, (n,)) if np.ndim(times) else None
        t0 = finite("times", times) if tt is None else 0.0
        ts = [t0] * n if tt is None else [float(t) for t in tt]
        placed: list[NDArray[np.float64] | None] | None = None
        if movers is not None:
            if not isinstance(movers, Sequence) or len(movers) != n:
                raise InvalidInputError(
                    f"movers must be None or one sequence of movers per pose ({n}), "
                    f"got {short(movers)}"
                )
            placed = []
            for i, ms in enumerate(movers):
                if isinstance(ms, Mover) or not isinstance(ms, Iterable):
                    raise InvalidInputError(
                        f"movers[{i}] must be a sequence of trinav.Mover, got {short(ms)}"
                    )
                placed.append(movers_at(ms, ts[i]))
        out = _core.lidar_scan_many(
            [w._inner for w in ws], p, self.beams, self.range_max, self.fov, placed
        )
        if self.noise_std != 0.0 or self.dropout != 0.0:
            for i in range(n):
                out[i] = self._corrupt(out[i], ts[i])
        return out

    def _corrupt(self, ranges: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        """Noise and dropouts, drawn from ``(seed, t)`` alone."""
        if self.noise_std == 0.0 and self.dropout == 0.0:
            return ranges
        key = round(t * 1e6)
        rng = np.random.default_rng((self.seed, abs(key), int(key < 0)))
        noise = rng.standard_normal(self.beams) * self.noise_std
        dropped = rng.random(self.beams) < self.dropout
        hit = ranges < self.range_max
        out = np.where(hit, np.clip(ranges + noise, 0.0, self.range_max), ranges)
        out[dropped] = np.nan
        return out

    def endpoints(self, pose: ArrayLike, ranges: ArrayLike) -> NDArray[np.float64]:
        """The ``(beams, 2)`` world points (m) at `ranges` along the beams from `pose`
        ``(x, y, theta)``; ``nan`` rows for dropped beams (``nan`` ranges). A beam that met
        nothing gives its point at ``range_max``: keep ``ranges < range_max`` for the
        returns of surfaces."""
        return scan_points(ranges, pose, self.angles())


def scan_points(
    ranges: ArrayLike,
    pose: ArrayLike,
    beam_angles: ArrayLike,
    range_max: float | None = None,
) -> NDArray[np.float64]:
    """World points (m) of a scan: `ranges` ``(B,)`` (m, ``nan`` = no return) measured
    from `pose` ``(x, y, theta)`` (m, m, rad) along `beam_angles` ``(B,)`` (rad, relative
    to the heading, as :meth:`Lidar.angles`).

    Without `range_max`: ``(B, 2)``, one row per beam, ``nan`` rows for dropped beams.
    With `range_max` (m): only the returns of surfaces, ``(k, 2)`` in beam order: the rows
    of the beams whose range is finite and below `range_max` (what
    :meth:`trinav.Tracker.update` takes).
    """
    p = float_array("pose", pose, (3,), POSE)
    a = float_array("beam_angles", beam_angles, (None,))
    r = check_ranges(ranges, a.shape[0], like="beam_angles")
    if range_max is not None:
        keep = r < positive("range_max", range_max)  # False for nan
        r, a = r[keep], a[keep]
    a = p[2] + a
    return np.column_stack((p[0] + r * np.cos(a), p[1] + r * np.sin(a)))
