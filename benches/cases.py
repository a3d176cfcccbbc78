"""Inputs shared by the benchmarks (and by ``expansion_floor.py``): seeded random grids,
forests of circles at constant density, and the NumPy peer of the batch rollout.

``trinav bench --quick`` sets ``TRINAV_BENCH_QUICK=1``; the benches then use the small
sizes of :data:`QUICK` (for a quick look, not for the README's tables).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix

import trinav as tn

#: True when the benches should run at their small sizes.
QUICK = os.environ.get("TRINAV_BENCH_QUICK") == "1"


def movingai_dir() -> Path:
    """The MovingAI maps: ``TRINAV_MOVINGAI_DIR``, else ``../shared/data/movingai`` beside
    the repository."""
    env = os.environ.get("TRINAV_MOVINGAI_DIR")
    if env:
        return Path(env).expanduser().resolve()
    repo = Path(__file__).resolve().parent.parent
    return (repo / ".." / "shared" / "data" / "movingai").resolve()


def random_grid(n: int, density: float, seed: int) -> np.ndarray:
    """An n x n grid with `density` random blocks and free 3 x 3 corners (seeded)."""
    occ = np.random.default_rng(seed).random((n, n)) < density
    occ[:3, :3] = False
    occ[-3:, -3:] = False
    return occ


def move_graph(free: np.ndarray, step: Any) -> csr_matrix:
    """The 8-connected moves between `free` cells (flat index ``row * cols + col``), no
    corner cutting, as a SciPy sparse matrix, vectorised: the moves of one direction from
    flat cells ``src`` to ``dst`` weigh ``step(src, dst, diagonal)`` (an array)."""
    rows, cols = free.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    src, dst, cost = [], [], []
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if (dr, dc) == (0, 0):
                continue
            r0, r1 = max(0, -dr), rows - max(0, dr)
            c0, c1 = max(0, -dc), cols - max(0, dc)
            here = (slice(r0, r1), slice(c0, c1))
            there = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
            ok = free[here] & free[there]
            if dr and dc:
                ok &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
            src.append(index[here][ok])
            dst.append(index[there][ok])
            cost.append(step(src[-1], dst[-1], bool(dr and dc)))
    src, dst, cost = (np.concatenate(x) for x in (src, dst, cost))
    return csr_matrix((cost, (src, dst)), shape=(rows * cols, rows * cols))


def dwa_forest(n: int, seed: int = 0, area_per_circle: float = 12.0) -> Any:
    """`n` circles (r 0.2..0.5 m) around a free centre at constant density."""
    rng = np.random.default_rng(seed)
    half = np.sqrt(n * area_per_circle) / 2
    circles: list[tuple[float, float, float]] = []
    while len(circles) < n:
        x, y = rng.uniform(-half, half, 2)
        if np.hypot(x, y) > 1.5:
            circles.append((x, y, rng.uniform(0.2, 0.5)))
    return tn.World(np.array(circles), bounds=(-half - 2, half + 2, -half - 2, half + 2))


def numpy_rollout(model: Any, state: np.ndarray, commands: np.ndarray, dt: float) -> np.ndarray:
    """The model vectorised over sequences with NumPy, looped over time: the peer a Python
    user would write."""
    m, n, _ = commands.shape
    out = np.empty((m, n + 1, 5))
    out[:, 0] = state
    x, y, th, v, w = (np.full(m, s) for s in state)
    for k in range(n):
        v = v + (commands[:, k, 0] - v) / model.tau_v * dt
        w = w + (commands[:, k, 1] - w) / model.tau_omega * dt
        x = x + v * np.cos(th) * dt
        y = y + v * np.sin(th) * dt
        th = np.arctan2(np.sin(th + w * dt), np.cos(th + w * dt))
        out[:, k + 1] = np.column_stack((x, y, th, v, w))
    return out


# --- maps of shapes beside circle worlds of the same size --------------------------------------

#: The office grid map and its start and goal (``scenarios/maps/make_office.py``).
OFFICE_YAML = Path(__file__).resolve().parents[1] / "scenarios" / "maps" / "office.yaml"
OFFICE_START = (2.3, 3.0, math.pi / 2)
OFFICE_GOAL = (16.8, 12.0)
#: The maps of the shape benchmarks.
MAPS = ("boxes", "rooms", "office")
#: Circles per square metre of the circle worlds beside them (the box field's boxes).
PEER_DENSITY = 0.06


def map_scenario(name: str) -> Any:
    """``"boxes"``: ``box_field(0.06, seed=0)`` (18 turned rectangles on 20 x 15 m);
    ``"rooms"``: a 2 x 3 floor plan of 5 x 4 m rooms (14 boxes); ``"office"``: the office
    map's occupied cells as boxes (400 x 300 cells at 0.05 m)."""
    if name == "boxes":
        return tn.scenarios.box_field(0.06, seed=0)
    if name == "rooms":
        return tn.scenarios.rooms(0, (2, 3))
    if name == "office":
        m = tn.load_map(OFFICE_YAML)
        world = tn.World.from_occupancy(m.occupied, m.resolution, m.origin)
        return tn.Scenario(world, OFFICE_START, OFFICE_GOAL)
    raise ValueError(f"no map {name!r}")


def circle_peer(name: str) -> Any:
    """The circle world of the same size as map `name`: ``random_forest(0.06, seed=0)``
    over its width and height."""
    xmin, xmax, ymin, ymax = map_scenario(name).world.bounds
    return tn.scenarios.random_forest(PEER_DENSITY, seed=0, size=(xmax - xmin, ymax - ymin))


def map_nav_config(name: str, **kw: Any) -> Any:
    """The navigation config of a map: the office's 0.9 m doors need a planning grid at the
    map's own 0.05 m and no margin beyond the robot radius."""
    if name == "office":
        kw = {"resolution": 0.05, "inflation_margin": 0.0, **kw}
    return tn.NavConfig(**kw)
