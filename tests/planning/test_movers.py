"""Movers: the constant-velocity circle and the waypoint mover, their common interface,
their exact time parameterisation (against an independent walk along the polyline) and the
checks of their inputs."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import trinav as tn
from trinav.planning.world import movers_at


def walk(waypoints, speed, loop, start_time, t):
    """Independent reference: where a walker is at time t, stepping segment by segment in
    plain Python (no arc-length table, no searchsorted)."""
    pts = [tuple(map(float, p)) for p in waypoints]
    if loop:
        pts = pts + [pts[0]]
    segs = [(a, b) for a, b in zip(pts[:-1], pts[1:]) if a != b]
    total = sum(math.dist(a, b) for a, b in segs)
    s = speed * max(0.0, t - start_time)
    if loop:
        s = math.fmod(s, total)
    elif s >= total:
        return pts[-1], (0.0, 0.0)
    for a, b in segs:
        d = math.dist(a, b)
        if s < d:
            f = s / d
            v = ((b[0] - a[0]) / d * speed, (b[1] - a[1]) / d * speed)
            if t < start_time:
                v = (0.0, 0.0)
            return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])), v
        s -= d
    a, b = segs[-1]  # rounding left a sliver of the last segment
    d = math.dist(a, b)
    return b, ((b[0] - a[0]) / d * speed, (b[1] - a[1]) / d * speed)


coords = st.floats(-20.0, 20.0, allow_nan=False)
polylines = st.lists(st.tuples(coords, coords), min_size=2, max_size=6).filter(
    lambda p: len(set(p)) >= 2
)


@settings(max_examples=150, deadline=None)
@given(
    pts=polylines,
    speed=st.floats(0.05, 3.0),
    loop=st.booleans(),
    start=st.floats(-30.0, 30.0),
    times=st.lists(st.floats(-50.0, 200.0), min_size=1, max_size=20),
)
def test_a_waypoint_mover_is_where_a_walk_along_its_polyline_puts_it(
    pts, speed, loop, start, times
):
    m = tn.WaypointMover(pts, speed=speed, radius=0.4, loop=loop, start_time=start)
    got = m.positions(times)
    vel = m.velocities(times)
    for k, t in enumerate(times):
        want, v = walk(pts, speed, loop, start, t)
        np.testing.assert_allclose(got[k], want, atol=1e-9 * (1 + speed * abs(t - start)))
        # at() takes the scalar path of the same operations: bit for bit.
        assert m.at(t).tolist() == [*got[k].tolist(), 0.4]
        assert np.allclose(m.velocity_at(t), vel[k])
        walked = speed * (t - start)
        if loop or abs(walked - m.length) > 1e-9 * (1 + m.length):  # not at the arrival
            assert math.hypot(*vel[k]) == pytest.approx(0.0 if v == (0.0, 0.0) else speed)


@settings(max_examples=100, deadline=None)
@given(pts=polylines, speed=st.floats(0.05, 3.0), loop=st.booleans(), t=st.floats(0.0, 100.0))
def test_a_mover_moves_no_faster_than_its_speed_and_a_loop_repeats(pts, speed, loop, t):
    m = tn.WaypointMover(pts, speed=speed, loop=loop)
    dt = 1e-3
    a, b = m.positions([t, t + dt])
    assert math.dist(a, b) <= speed * dt * (1 + 1e-6) + 1e-9
    if loop:
        np.testing.assert_allclose(m.at(t + m.period)[:2], m.at(t)[:2], atol=1e-7)
        assert m.resting_point is None
    else:
        assert m.resting_point == m.waypoints[-1]
        late = m.period + 1.0 + t
        assert tuple(m.at(late)[:2]) == m.waypoints[-1]  # exactly, and it stays
        assert tuple(m.velocity_at(late)) == (0.0, 0.0)


def test_waypoint_timing_at_the_vertices():
    m = tn.WaypointMover([(0.0, 0.0), (3.0, 0.0), (3.0, 4.0)], speed=0.5, radius=0.3)
    assert m.length == 7.0 and m.period == 14.0
    # Waits at the first waypoint before it starts; moving at once from its start time.
    late = tn.WaypointMover(m.waypoints, speed=0.5, start_time=2.0)
    assert tuple(late.at(1.0)[:2]) == (0.0, 0.0) and tuple(late.velocity_at(1.0)) == (0.0, 0.0)
    assert tuple(late.velocity_at(2.0)) == (0.5, 0.0)
    # At the corner (t = 6 s) the velocity is the next segment's (right-continuous).
    assert tuple(m.at(6.0)[:2]) == (3.0, 0.0)
    assert tuple(m.velocity_at(6.0)) == (0.0, 0.5)
    assert tuple(m.at(10.0)[:2]) == (3.0, 2.0)
    # Arrival: the last waypoint, at rest.
    assert tuple(m.at(14.0)[:2]) == (3.0, 4.0) and tuple(m.velocity_at(14.0)) == (0.0, 0.0)
    # Closed: back to the first waypoint along the closing side (5 m), then again.
    ring = tn.WaypointMover(m.waypoints, speed=0.5, loop=True)
    assert ring.length == 12.0 and ring.period == 24.0
    np.testing.assert_allclose(ring.at(19.0)[:2], (1.5, 2.0))
    np.testing.assert_allclose(ring.at(24.0 + 10.0)[:2], (3.0, 2.0))
    np.testing.assert_allclose(ring.velocity_at(19.0), (-0.3, -0.4))


def test_a_patrol_of_two_waypoints_goes_back_and_forth():
    m = tn.WaypointMover([(0.0, 0.0), (2.0, 0.0)], speed=1.0, loop=True)
    xs = m.positions(np.arange(0.0, 8.5, 0.5))[:, 0]
    np.testing.assert_allclose(xs, [0, 0.5, 1, 1.5, 2, 1.5, 1, 0.5] * 2 + [0])


def test_repeated_waypoints_are_skipped():
    a = tn.WaypointMover([(0, 0), (0, 0), (2, 0), (2, 0), (2, 2)], speed=1.0, loop=True)
    b = tn.WaypointMover([(0, 0), (2, 0), (2, 2)], speed=1.0, loop=True)
    t = np.linspace(-1.0, 20.0, 211)
    assert np.array_equal(a.positions(t), b.positions(t))
    assert np.array_equal(a.velocities(t), b.velocities(t))
    assert a.waypoints[1] == (0.0, 0.0)  # kept as given (the file form round-trips)
    # A closed loop whose last point repeats the first has no zero-length closing side.
    c = tn.WaypointMover([(0, 0), (2, 0), (2, 2), (0, 0)], speed=1.0, loop=True)
    assert np.array_equal(c.positions(t), b.positions(t))


def test_a_moving_circle_keeps_its_closed_form():
    m = tn.MovingCircle((1.0, 2.0), (0.3, -0.1), 0.5)
    t = np.array([0.0, 0.7, 13.25])
    want = np.column_stack([1.0 + 0.3 * t, 2.0 + -0.1 * t])
    assert np.array_equal(m.positions(t), want)  # bit for bit
    assert np.array_equal(m.at(0.7), [1.0 + 0.3 * 0.7, 2.0 - 0.1 * 0.7, 0.5])
    assert tuple(m.velocity_at(5.0)) == (0.3, -0.1)
    assert m.resting_point is None and tn.MovingCircle((1, 2)).resting_point == (1.0, 2.0)


def test_every_mover_is_a_mover_and_movers_at_takes_a_mix():
    ring = tn.WaypointMover([(0, 0), (4, 0)], speed=2.0, radius=0.2, loop=True)
    line = tn.MovingCircle((0.0, 1.0), (1.0, 0.0), 0.3)
    assert isinstance(ring, tn.Mover) and isinstance(line, tn.Mover)
    np.testing.assert_array_equal(movers_at([ring, line], 1.5), [[3.0, 0.0, 0.2], [1.5, 1.0, 0.3]])
    assert movers_at([], 0.0).shape == (0, 3)
    with pytest.raises(tn.InvalidInputError, match=r"movers\[1\].*Mover"):
        movers_at([ring, (1.0, 2.0, 0.3)], 0.0)
    with pytest.raises(tn.InvalidInputError, match="t must be finite"):
        ring.at(math.nan)
    with pytest.raises(tn.InvalidInputError, match="t must be finite"):
        line.velocity_at(math.inf)


def test_movers_compare_and_hash_by_value():
    a = tn.WaypointMover(np.array([[0.0, 0.0], [1.0, 1.0]]), 0.5, 0.3, loop=True)
    b = tn.WaypointMover([(0, 0), (1, 1)], speed=0.5, radius=0.3, loop=True)
    assert a == b and hash(a) == hash(b)
    assert a != tn.WaypointMover([(0, 0), (1, 1)], speed=0.5, radius=0.3)
    assert a != tn.WaypointMover([(0, 0), (1, 1)], speed=0.5, radius=0.3, loop=True, start_time=1)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(waypoints=[(0, 0)]), "at least 2 points"),
        (dict(waypoints=[(1, 1), (1, 1), (1, 1)]), "two different points"),
        (dict(waypoints=[(0, 0), (math.nan, 1)]), "waypoints x must be finite"),
        (dict(waypoints=[(0, 0), (1, math.inf)]), "waypoints y must be finite"),
        (dict(waypoints=[(0, 0, 0), (1, 1, 1)]), r"shape \(n, 2\)"),
        (dict(waypoints="ab"), "waypoints"),
        (dict(waypoints=[(0, 0), (2e9, 0)]), "1e9"),
        (dict(speed=0.0), "speed"),
        (dict(speed=-1.0), "speed"),
        (dict(speed=math.nan), "speed"),
        (dict(radius=0.0), "radius"),
        (dict(loop="yes"), "loop"),
        (dict(start_time=math.inf), "start_time"),
    ],
)
def test_bad_waypoint_movers_are_refused(kwargs, match):
    args = dict(waypoints=[(0.0, 0.0), (1.0, 0.0)], speed=1.0) | kwargs
    with pytest.raises(tn.InvalidInputError, match=match):
        tn.WaypointMover(**args)


@pytest.mark.parametrize("loop", [False, True])
def test_a_step_below_the_arcs_rounding_gives_finite_positions(loop):
    """A last waypoint 1e-173 m from the one before adds nothing to the arc length: that
    segment's length is 0, and the positions on it must not divide 0 by 0."""
    pts = [(0.0, 1.0), (0.0, 0.0), (0.0, 9.8e-173)]
    m = tn.WaypointMover(pts, speed=1.0, loop=loop, start_time=-1.0)
    times = np.linspace(-2.0, 2 * m.period + 1.0, 4001)
    times = np.concatenate([times, [0.0, m.period - 1.0, m.period, 2 * m.period - 1.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = m.positions(times)
        scalar = [m.at(t)[:2].tolist() for t in times]
    assert np.isfinite(got).all()
    assert got.tolist() == scalar
    for k, t in enumerate(times):
        want, _ = walk(pts, 1.0, loop, -1.0, t)
        np.testing.assert_allclose(got[k], want, atol=1e-9 * (1 + abs(t + 1.0)))
