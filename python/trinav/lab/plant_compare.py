"""How far the same scenario drives apart on two plants: :func:`trajectory_deviation` of
two runs and :func:`compare_plants`, which drives a scenario on each plant and measures it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError
from ..sim.navigator import NavConfig, Navigator
from ..sim.plants import PlantKind, plant_settings
from ..sim.result import NavResult
from ..sim.scenario import Scenario

__all__ = ["trajectory_deviation", "compare_plants", "PlantComparison"]

_CHUNK = 4096  # points per block of the point-to-polyline distances (bounds the memory)


def _to_polyline(points: NDArray[np.float64], line: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance (m) from each point ``(n, 2)`` to the polyline ``(m, 2)``."""
    if len(line) == 1:
        return np.hypot(*(points - line[0]).T)
    a, d = line[:-1], np.diff(line, axis=0)
    seg2 = np.maximum((d * d).sum(axis=1), 1e-300)
    out = np.empty(len(points))
    step = max(1, _CHUNK * 64 // max(len(a), 1))
    for i in range(0, len(points), step):
        p = points[i : i + step, None, :]
        t = np.clip(((p - a) * d).sum(axis=2) / seg2, 0.0, 1.0)
        q = a + t[..., None] * d
        out[i : i + step] = np.hypot(*(p - q).transpose(2, 0, 1)).min(axis=1)
    return out


def trajectory_deviation(a: NavResult, b: NavResult) -> dict[str, float]:
    """How far run `b`'s driven path lies from run `a`'s (m, s):

    * ``max``, ``rms``: the distance between the two positions at the same time, over the
      times both runs lasted (their control steps share a clock);
    * ``path_max`` (the Hausdorff distance of the two driven polylines), ``path_rms``
      (over the points of both, each to the other polyline): the distance between the
      paths regardless of when each was where;
    * ``final``: between the end positions; ``duration``: `b`'s duration minus `a`'s.
    """
    for name, r in (("a", a), ("b", b)):
        if not isinstance(r, NavResult):
            raise InvalidInputError(f"{name} must be a NavResult, got {type(r).__name__}")
    pa, pb = a.states[:, :2], b.states[:, :2]
    n = min(len(pa), len(pb))
    if n == 0:
        raise InvalidInputError("both runs need at least one logged state")
    if not np.allclose(a.times[:n], b.times[:n], rtol=0.0, atol=1e-9):
        raise InvalidInputError("the runs' logged times differ: drive both at the same rates")
    gap = np.hypot(*(pa[:n] - pb[:n]).T)
    ab, ba = _to_polyline(pa, pb), _to_polyline(pb, pa)
    both = np.concatenate([ab, ba])
    return {
        "max": float(gap.max()),
        "rms": float(math.sqrt(np.mean(gap**2))),
        "path_max": float(both.max()),
        "path_rms": float(math.sqrt(np.mean(both**2))),
        "final": float(np.hypot(*(pa[-1] - pb[-1]))),
        "duration": float(b.times[-1] - a.times[-1]),
    }


@dataclass(frozen=True, eq=False)
class PlantComparison:
    """One scenario driven on two plants: the runs and :func:`trajectory_deviation` of the
    second from the first."""

    plants: tuple[str, str]
    results: tuple[NavResult, NavResult]
    deviation: dict[str, float]

    def lines(self) -> list[str]:
        """A few lines of text: each run's outcome, then the deviation."""
        out = []
        for name, r in zip(self.plants, self.results):
            out.append(f"plant {name:<8} {r.reason}, {r.times[-1]:.2f} s, collided {r.collided}")
        d = self.deviation
        out.append(
            f"{self.plants[1]} vs {self.plants[0]}: same-time position gap max {d['max']:.4f} m, "
            f"rms {d['rms']:.4f} m; path gap max {d['path_max']:.4f} m, rms {d['path_rms']:.4f} m; "
            f"end gap {d['final']:.4f} m; duration {d['duration']:+.2f} s"
        )
        return out


def compare_plants(
    scenario: Scenario,
    config: NavConfig | None = None,
    plants: tuple[Any, Any] = (PlantKind.TRINAV, PlantKind.MUJOCO),
) -> PlantComparison:
    """Drive `scenario` under `config` (default :class:`NavConfig`) on each of `plants`
    (kinds, their values or plant settings: the first is the reference) and measure how far
    the second run's path lies from the first's."""
    cfg = config if config is not None else NavConfig()
    if not isinstance(cfg, NavConfig):
        raise InvalidInputError(f"config must be a NavConfig, got {type(cfg).__name__}")
    settings = [plant_settings(p) for p in plants]
    if len(settings) != 2:
        raise InvalidInputError(f"plants must name two plants, got {len(settings)}")
    runs = [Navigator(replace(cfg, plant=s)).run(scenario) for s in settings]
    names = (settings[0].kind, settings[1].kind)
    return PlantComparison(names, (runs[0], runs[1]), trajectory_deviation(runs[0], runs[1]))
