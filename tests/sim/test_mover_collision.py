"""Collisions with movers and the mover metrics, judged outside the stack: the robot's disk
or footprint against each mover's disk where the mover is at each logged time, by the NumPy
brute force of ``tests/footprint_brute.py`` (and by Shapely where it is installed); whole
runs that drive into waypoint movers; the closest approach and the time spent yielding."""

from __future__ import annotations

import math

import footprint_brute as fb
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import trinav as tn
from trinav.sim import metrics
from trinav.sim.navigator import NavConfig, Navigator

RECTANGLE = [[0.6, 0.22], [-0.2, 0.22], [-0.2, -0.22], [0.6, -0.22]]
ROOM = (0.0, 12.0, 0.0, 6.0)


def scenario(movers, robot=None):
    world = tn.World(None, ROOM)
    return tn.Scenario(world, (1.0, 3.0, 0.0), (11.0, 3.0), robot=robot, movers=movers)


def brute_clearance(states, times, movers, robot):
    """Each state's clearance to the nearest mover, mover by mover and state by state,
    the mover's centre from its own at(t)."""
    out = []
    for s, t in zip(states, times):
        best = math.inf
        for m in movers:
            cx, cy, r = m.at(float(t))
            if robot.footprint is None:
                d = math.hypot(cx - s[0], cy - s[1]) - robot.radius - r
            else:
                d = float(fb.footprint_clearance(robot.footprint, s[None, :3], [(cx, cy, r)])[0])
            best = min(best, d)
        out.append(best)
    return np.array(out)


def random_movers(rng, k):
    out = []
    for i in range(k):
        r = rng.uniform(0.1, 0.6)
        if i % 2:
            out.append(tn.MovingCircle(tuple(rng.uniform(0, 8, 2)), tuple(rng.normal(0, 1, 2)), r))
        else:
            pts = rng.uniform(0, 8, (int(rng.integers(2, 5)), 2))
            out.append(
                tn.WaypointMover(
                    pts,
                    rng.uniform(0.1, 2),
                    r,
                    loop=bool(rng.integers(2)),
                    start_time=rng.uniform(-5, 5),
                )  # fmt: skip
            )
    return out


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), shape=st.sampled_from(["disk", "rectangle"]))
def test_mover_clearance_is_exact_at_the_logged_times(seed, shape):
    rng = np.random.default_rng(seed)
    robot = tn.Robot(radius=0.3) if shape == "disk" else tn.Robot(footprint=RECTANGLE)
    movers = random_movers(rng, int(rng.integers(1, 5)))
    n = 40
    states = np.column_stack(
        [rng.uniform(0, 8, (n, 2)), rng.uniform(-np.pi, np.pi, n), np.zeros((n, 2))]
    )
    times = np.sort(rng.uniform(0, 30, n))
    got = metrics.mover_clearance(states, times, scenario(movers), robot)
    np.testing.assert_allclose(got, brute_clearance(states, times, movers, robot), atol=1e-9)


def test_mover_clearance_agrees_with_shapely():
    from shapely.affinity import rotate, translate
    from shapely.geometry import Point, Polygon

    rng = np.random.default_rng(7)
    robot = tn.Robot(footprint=RECTANGLE)
    for _ in range(200):
        movers = random_movers(rng, 3)
        s = np.array([[*rng.uniform(0, 8, 2), rng.uniform(-np.pi, np.pi), 0.0, 0.0]])
        t = rng.uniform(0, 20)
        body = translate(rotate(Polygon(RECTANGLE), s[0, 2], origin=(0, 0), use_radians=True),
                         s[0, 0], s[0, 1])  # fmt: skip
        got = metrics.mover_clearance(s, np.array([t]), scenario(movers), robot)[0]
        hits = [body.intersects(Point(*m.at(t)[:2]).buffer(m.radius, 256)) for m in movers]
        gaps = [body.distance(Point(*m.at(t)[:2])) - m.radius for m in movers]
        # Outside: the gap (the disk's buffer is a polygon, so compare its centre's distance).
        if not any(hits):
            assert got == pytest.approx(min(gaps), abs=1e-9)
        else:
            assert got <= 1e-3  # overlap (up to the buffer's polygon approximation)


@pytest.mark.parametrize("shape", ["disk", "rectangle"])
def test_a_run_into_a_waypoint_mover_ends_at_the_first_overlap(shape):
    # A map-only robot drives the straight line while a waypoint mover walks down it
    # towards the robot and then turns away: the run stops as a collision at the first
    # logged time the exact geometry says they overlap, and not before.
    robot = tn.Robot(radius=0.3) if shape == "disk" else tn.Robot(footprint=RECTANGLE)
    mover = tn.WaypointMover([(10.5, 3.2), (5.0, 3.0), (5.0, 0.5)], speed=0.6, radius=0.4)
    sc = scenario([mover], robot)
    run = Navigator(NavConfig(architecture="astar", sensor=None)).run(sc)
    assert run.collided and run.outcome is tn.Outcome.COLLISION
    gap = brute_clearance(run.states, run.times, [mover], robot)
    assert gap[-1] < 0.0 and (gap[:-1] >= 0.0).all()
    assert run.metrics["min_mover_clearance"] == pytest.approx(gap.min(), abs=1e-9)


def test_a_mover_that_turns_away_in_time_is_no_collision():
    # The same mover turning off the line 4 m before the robot's would-be meeting point.
    mover = tn.WaypointMover([(10.5, 3.0), (9.0, 3.0), (9.0, 5.5)], speed=0.6, radius=0.4)
    run = Navigator(NavConfig(architecture="astar", sensor=None)).run(scenario([mover]))
    gap = brute_clearance(run.states, run.times, [mover], tn.Robot(radius=0.3))
    assert run.success and not run.collided and gap.min() > 0.0
    assert run.metrics["min_mover_clearance"] == pytest.approx(gap.min(), abs=1e-9)


def brute_yielding(states, times, gap, speed, distance):
    total = 0.0
    for i in range(len(states) - 1):
        if abs(states[i, 3]) < speed and gap[i] <= distance:
            total += times[i + 1] - times[i]
    return total


def test_time_yielding_counts_stops_near_a_mover():
    # The robot drives, stops for 3 s while a mover passes 1 m in front, then goes on.
    times = np.arange(0.0, 10.0 + 1e-9, 0.02)
    v = np.where((times >= 4.0) & (times < 7.0), 0.0, 0.5)
    x = 1.0 + np.concatenate([[0.0], np.cumsum(v[:-1] * 0.02)])
    states = np.column_stack([x, np.full_like(x, 3.0), np.zeros_like(x), v, np.zeros_like(x)])
    mover = tn.MovingCircle((x[200] + 1.3, 0.0), (0.0, 1.0), 0.3)
    sc = scenario([mover])
    robot = tn.Robot(radius=0.3)
    gap = brute_clearance(states, times, [mover], robot)
    got = metrics.time_yielding(states, times, sc, robot)
    assert got == pytest.approx(brute_yielding(states, times, gap, 0.05, 1.5), abs=1e-9)
    assert 0.0 < got < 3.0 + 1e-9  # only the part of the stop with the mover near
    # The thresholds are the documented defaults and can be changed.
    assert metrics.YIELD_SPEED == 0.05 and metrics.YIELD_DISTANCE == 1.5
    wide = metrics.time_yielding(states, times, sc, robot, distance=100.0)
    assert wide == pytest.approx(3.0, abs=1e-9)  # the whole stop
    assert metrics.time_yielding(states, times, sc, robot, speed=0.0) == 0.0
    assert math.isnan(metrics.time_yielding(states, times, scenario([]), robot))


def test_runs_without_movers_have_no_mover_metrics():
    run = Navigator(NavConfig(architecture="astar", sensor=None)).run(scenario([]))
    assert math.isnan(run.metrics["min_mover_clearance"])
    assert math.isnan(run.metrics["time_yielding"])
