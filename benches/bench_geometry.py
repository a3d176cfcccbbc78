"""World distance queries and World builds.

Distance of 1024 random points in worlds of 25, 400 and 10,000 circles, convex polygons,
walls, or boxes from a grid map (``World.from_occupancy``), all at the DWA benchmark's
density (12 m^2 per shape), each beside a vectorised NumPy brute force over every shape on
the same points (the same numbers, checked). And the build of a World of 180,000 circles.

    pytest benches/bench_geometry.py --benchmark-json=bench-geometry.json
"""

from __future__ import annotations

import numpy as np
import pytest

import trinav as tn

COUNTS = (25, 400, 10_000)
KINDS = ("circles", "polygons", "walls", "boxmap")
POINTS = 1024
AREA_PER_SHAPE = 12.0  # m^2


def make_world(kind: str, n: int, seed: int = 0) -> tn.World:
    rng = np.random.default_rng(seed)
    half = np.sqrt(n * AREA_PER_SHAPE) / 2
    bounds = (-half, half, -half, half)
    xy = rng.uniform(-half, half, (n, 2))
    if kind == "circles":
        return tn.World(np.column_stack([xy, rng.uniform(0.2, 0.5, n)]), bounds)
    if kind == "polygons":
        polys = []
        for x, y in xy:
            k = int(rng.integers(5, 8))
            a = rng.uniform(0, 2 * np.pi) + (np.arange(k) + 0.5 * rng.random(k)) * 2 * np.pi / k
            s = rng.uniform(0.3, 0.6)
            polys.append(np.column_stack([x + s * np.cos(a), y + 0.7 * s * np.sin(a)]))
        return tn.World(None, bounds, polygons=polys)
    if kind == "walls":
        a, length = rng.uniform(0, 2 * np.pi, n), rng.uniform(0.5, 1.5, n)
        ends = xy + length[:, None] * np.column_stack([np.cos(a), np.sin(a)])
        return tn.World(None, bounds, walls=np.column_stack([xy, ends]))
    # A grid map whose occupied cells merge into about n boxes (10 % random cells).
    side = max(4, int(round(np.sqrt(n / 0.09))))
    res = 2 * half / side
    occ = rng.random((side, side)) < 0.1
    return tn.World.from_occupancy(occ, res, (-half, -half))


def brute(world: tn.World, pts: np.ndarray) -> np.ndarray:
    """Signed clearance by brute force over every shape, vectorised, in chunks of points."""
    xmin, xmax, ymin, ymax = world.bounds
    out = np.empty(len(pts))
    polys = world.polygons
    if polys:
        # All polygons counter-clockwise, their edges stacked.
        ccw = []
        for p in polys:
            area = np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
            ccw.append(p if area > 0 else p[::-1])
        a = np.concatenate(ccw)
        b = np.concatenate([np.roll(p, -1, axis=0) for p in ccw])
        starts = np.cumsum([0] + [len(p) for p in ccw[:-1]])
    for lo in range(0, len(pts), 64):
        p = pts[lo : lo + 64]
        x, y = p[:, :1], p[:, 1:]
        d = np.minimum.reduce([p[:, 0] - xmin, xmax - p[:, 0], p[:, 1] - ymin, ymax - p[:, 1]])
        c = world.circles
        if len(c):
            d = np.minimum(d, (np.hypot(x - c[:, 0], y - c[:, 1]) - c[:, 2]).min(axis=1))
        bx = world.boxes
        if len(bx):
            dx = np.maximum(bx[:, 0] - x, x - bx[:, 1])
            dy = np.maximum(bx[:, 2] - y, y - bx[:, 3])
            sd = np.hypot(np.maximum(dx, 0), np.maximum(dy, 0)) + np.minimum(np.maximum(dx, dy), 0)
            d = np.minimum(d, sd.min(axis=1))
        segs = []
        if len(world.walls):
            segs.append((world.walls[:, :2], world.walls[:, 2:]))
        if polys:
            segs.append((a, b))
        for k, (s0, s1) in enumerate(segs):
            e = s1 - s0
            l2 = np.maximum((e * e).sum(axis=1), 1e-300)
            t = np.clip(((x - s0[:, 0]) * e[:, 0] + (y - s0[:, 1]) * e[:, 1]) / l2, 0, 1)
            dist = np.hypot(x - s0[:, 0] - t * e[:, 0], y - s0[:, 1] - t * e[:, 1])
            if k == len(segs) - 1 and polys:
                cross = e[:, 0] * (y - s0[:, 1]) - e[:, 1] * (x - s0[:, 0])
                near = np.minimum.reduceat(dist, starts, axis=1)
                inside = np.logical_and.reduceat(cross >= 0, starts, axis=1)
                dist = np.where(inside, -near, near)
            d = np.minimum(d, dist.min(axis=1))
        out[lo : lo + 64] = d
    return out


@pytest.fixture(
    scope="module", params=[(k, n) for k in KINDS for n in COUNTS], ids=lambda p: f"{p[0]}-{p[1]}"
)
def case(request):
    kind, n = request.param
    world = make_world(kind, n)
    xmin, xmax, ymin, ymax = world.bounds
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(xmin, xmax, POINTS), rng.uniform(ymin, ymax, POINTS)])
    return kind, n, world, pts


def test_rust(benchmark, case):
    kind, n, world, pts = case
    benchmark.group = f"world-distance-{kind}-{n}"
    got = benchmark(world.distance, pts)
    np.testing.assert_allclose(got, brute(world, pts), rtol=0, atol=1e-9)
    benchmark.extra_info.update(shapes=len(world), points=POINTS)
    if benchmark.stats is not None:  # None under --benchmark-disable
        benchmark.extra_info["ns_per_point"] = benchmark.stats.stats.median / POINTS * 1e9


def test_numpy_brute_force(benchmark, case):
    kind, n, world, pts = case
    benchmark.group = f"world-distance-{kind}-{n}"
    if n >= 10_000:
        benchmark.pedantic(brute, args=(world, pts), rounds=2, iterations=1)
    else:
        benchmark(brute, world, pts)
    benchmark.extra_info.update(shapes=len(world), points=POINTS)
    if benchmark.stats is not None:
        benchmark.extra_info["ns_per_point"] = benchmark.stats.stats.median / POINTS * 1e9


def test_build_180k_circles(benchmark):
    rng = np.random.default_rng(1)
    n = 180_000
    side = np.sqrt(n * AREA_PER_SHAPE)
    circles = np.column_stack([rng.uniform(0, side, (n, 2)), rng.uniform(0.2, 0.5, n)])
    benchmark.group = "world-build"
    world = benchmark.pedantic(tn.World, args=(circles, (0, side, 0, side)), rounds=3, iterations=1)
    stats = world._inner.index_stats()
    benchmark.extra_info.update(
        shapes=n, index_bytes=stats["bytes"], cells=stats["cols"] * stats["rows"]
    )
