"""Lidar scans: 360 beams, 8 m, full circle, among 100 and 400 random circles (radius 0.1 to
0.4 m) in a 20 m square, from 16 free poses in turn: the Rust core beside the NumPy twin
(every beam against every shape; the same ranges, checked) and IR-SIM's ``Lidar2D`` (its
circles are 64-gons, its broad phase a Shapely STRtree), the same scene handed to it as its
environment would (``env_param.objects`` and ``env_param.GeometryTree``).

    pytest benches/bench_lidar.py --benchmark-json=bench-lidar.json
    python benches/report.py bench-lidar.json
"""

from __future__ import annotations

import itertools
import math
import types

import numpy as np
import pytest

import trinav as tn

COUNTS = (100, 400)
SIDE = 20.0
LIDAR = tn.Lidar(beams=360, range_max=8.0)


def scene(n: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    circles = np.column_stack([rng.uniform(0, SIDE, (n, 2)), rng.uniform(0.1, 0.4, n)])
    world = tn.World(circles, (0.0, SIDE, 0.0, SIDE))
    poses = []
    while len(poses) < 16:
        p = (*rng.uniform(0, SIDE, 2), rng.uniform(-math.pi, math.pi))
        if world.distance(p[:2]) > 0.05:
            poses.append(p)
    return world, poses


@pytest.fixture(scope="module", params=COUNTS, ids=lambda n: f"{n}-circles")
def case(request):
    return (request.param, *scene(request.param))


def _extra(benchmark, n):
    benchmark.extra_info.update(obstacles=n, beams=LIDAR.beams)
    if benchmark.stats is not None:  # None under --benchmark-disable
        benchmark.extra_info["us_per_scan"] = benchmark.stats.stats.median * 1e6


def test_rust(benchmark, case):
    n, world, poses = case
    benchmark.group = f"lidar-360-{n}"
    cycle = itertools.cycle(poses)
    benchmark(lambda: LIDAR.scan(world, next(cycle)))
    for p in poses:
        np.testing.assert_allclose(
            LIDAR.scan(world, p), LIDAR.scan(world, p, backend="python"), atol=1e-9
        )
    _extra(benchmark, n)


def test_numpy_twin(benchmark, case):
    n, world, poses = case
    benchmark.group = f"lidar-360-{n}"
    cycle = itertools.cycle(poses)
    benchmark(lambda: LIDAR.scan(world, next(cycle), backend="python"))
    _extra(benchmark, n)


def test_irsim_lidar2d(benchmark, case):
    pytest.importorskip("irsim")
    import shapely
    from irsim.config import env_param
    from irsim.world.sensors.lidar2d import Lidar2D

    n, world, poses = case
    benchmark.group = f"lidar-360-{n}"
    # The stand-ins carry what Lidar2D reads of an IR-SIM object; a circle's geometry is
    # made as IR-SIM makes it (geometry_handler: Point(center).buffer(radius)).
    objects = [
        types.SimpleNamespace(
            _id=i + 1,
            _geometry=shapely.Point(x, y).buffer(r),
            _geometry_valid=True,
            unobstructed=False,
            shape="circle",
            velocity_xy=np.zeros((2, 1)),
        )
        for i, (x, y, r) in enumerate(world.circles)
    ]
    xmin, xmax, ymin, ymax = world.bounds
    bounds = types.SimpleNamespace(
        _id=n + 1,
        _geometry=shapely.LinearRing([(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]),
        _geometry_valid=True,
        unobstructed=False,
        shape="linestring",
        velocity_xy=np.zeros((2, 1)),
    )
    objects.append(bounds)
    saved = (env_param.objects, env_param.GeometryTree)
    env_param.objects = objects
    env_param.GeometryTree = shapely.STRtree([o._geometry for o in objects])
    try:
        lidar = Lidar2D(
            state=np.c_[[*poses[0]]], obj_id=0, range_max=8.0, angle_range=2 * math.pi, number=360
        )
        cycle = itertools.cycle(poses)
        benchmark(lambda: lidar.step(np.c_[[*next(cycle)]]))
        # Its ranges agree with ours to the polygonisation of the circles (beam angles
        # differ: its 360 beams run from -pi to pi inclusive).
        p = poses[0]
        lidar.step(np.c_[[*p]])
        ours = tn.Lidar(beams=360, range_max=8.0, fov=2 * math.pi - 1e-12).scan(world, p)
        angles = np.asarray(lidar.angle_list)
        near = np.abs(angles - tn.Lidar(beams=360, fov=2 * math.pi - 1e-12).angles()) < 1e-9
        assert near.all()
        assert np.median(np.abs(lidar.range_data - ours)) < 0.01
    finally:
        env_param.objects, env_param.GeometryTree = saved
    _extra(benchmark, n)
