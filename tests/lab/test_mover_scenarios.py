"""The moving-obstacle generators (crossing, head-on, overtaking, crowd), their suite and
the example files: deterministic per seed, valid in the truth with the movers, and the
movers do what each kind promises, judged from their known motion."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import trinav as tn
from trinav import scenarios as S
from trinav.lab.compare import scenario_kind

EXAMPLES = Path(__file__).resolve().parents[2] / "scenarios"
KINDS = {"crossing": S.crossing, "head_on": S.head_on, "overtaking": S.overtaking,
         "crowd": S.crowd}  # fmt: skip
SEEDS = range(5)


def segment_distance(p, a, b):
    """Distance (m) of points p (n, 2) to the segment a-b, and where along it (0..1)."""
    d = b - a
    s = np.clip(((p - a) @ d) / (d @ d), 0.0, 1.0)
    return np.hypot(*(p - (a + s[:, None] * d)).T), s


def horizon(sc):
    """What a run gets: twice the straight line at the generators' nominal speed."""
    return 2.0 * math.dist(sc.start_xy, sc.goal) / S.MOVER_NOMINAL_SPEED


def track(m, sc, dt=0.01):
    t = np.arange(0.0, horizon(sc) + dt, dt)
    return t, m.positions(t)


def check_valid(sc, rr=0.3, margin=S.DEFAULT_MARGIN):
    """Start and goal free in the truth, a path, no mover near the start early, none
    resting on the goal: checked here without the generators' helpers."""
    clear = rr + margin
    for p in (sc.start_xy, sc.goal):
        assert sc.truth.distance(p) >= clear
    assert S.has_path(sc, inflation=rr + 0.05, truth=True)
    start, goal = np.array(sc.start_xy), np.array(sc.goal)
    for m in sc.movers:
        t = np.arange(0.0, S.MOVER_START_FREE_TIME + 1e-9, 1e-3)
        gap = np.hypot(*(m.positions(t) - start).T) - m.radius
        assert gap.min() >= clear - 1e-9
        late = m.positions([1e6])[0]  # where it is long after
        if isinstance(m, tn.WaypointMover) and not m.loop:
            assert math.dist(late, goal) >= m.radius + clear
        if isinstance(m, tn.MovingCircle):
            assert math.hypot(*m.velocity) > 0.0  # never parked
    S.validate(sc, rr, margin)


@pytest.mark.parametrize("kind", list(KINDS))
@pytest.mark.parametrize("seed", SEEDS)
def test_mover_generators_are_deterministic_and_valid(kind, seed):
    sc = KINDS[kind](seed)
    assert sc == KINDS[kind](seed) and sc != KINDS[kind](seed + 1)
    assert sc.name.startswith(f"movers_{'crowd6' if kind == 'crowd' else kind}_")
    assert scenario_kind(sc.name) == "movers"
    assert sc.robot_radius == 0.3 and len(sc.world) == 0 and len(sc.unknown) == 0
    assert len(sc.movers) == (6 if kind == "crowd" else 1)
    check_valid(sc)
    # The movers start inside the bounds.
    xmin, xmax, ymin, ymax = sc.world.bounds
    for m in sc.movers:
        x, y, r = m.at(0.0)
        assert xmin + r <= x <= xmax - r and ymin + r <= y <= ymax - r
    # Round trip through the file form.
    assert tn.Scenario.from_dict(sc.to_dict()) == sc


@pytest.mark.parametrize("seed", SEEDS)
def test_the_crossing_mover_meets_the_nominal_robot_near_the_middle(seed):
    sc = S.crossing(seed)
    (m,) = sc.movers
    start, goal = np.array(sc.start_xy), np.array(sc.goal)
    length = math.dist(start, goal)
    t, xy = track(m, sc)
    # It crosses the straight line: its centre changes side, within the horizon.
    n = np.array([-(goal - start)[1], (goal - start)[0]]) / length
    side = (xy - start) @ n
    k = int(np.flatnonzero(np.sign(side[1:]) != np.sign(side[:-1]))[0])
    _, along = segment_distance(xy[k : k + 1], start, goal)
    assert 0.4 - 0.02 <= along[0] <= 0.6 + 0.02
    # ... when a robot driving the line at the nominal speed is there too.
    robot = start + np.minimum(t * S.MOVER_NOMINAL_SPEED, length)[:, None] * (goal - start) / length
    assert np.hypot(*(robot[k] - xy[k])) < 0.1
    # From the side: at time 0 it is at least 2 m off the line.
    assert abs(side[0]) >= 2.0 * math.cos(S.CROSSING_MAX_ANGLE) - 1e-9
    lo, hi = S.MOVER_SPEED_RANGE
    assert lo - 1e-12 <= math.hypot(*m.velocity) <= hi + 1e-12


@pytest.mark.parametrize("seed", SEEDS)
def test_the_head_on_mover_comes_down_the_path(seed):
    sc = S.head_on(seed)
    (m,) = sc.movers
    start, goal = np.array(sc.start_xy), np.array(sc.goal)
    t, xy = track(m, sc)
    d, along = segment_distance(xy, start, goal)
    # Towards the robot: its velocity points from the goal's end to the start's.
    assert np.dot(m.velocity, goal - start) < 0.0
    assert along[0] >= 0.7 - 1e-9 and d[0] <= 0.3 + 1e-9
    # On the robot's way: all along, a robot disk on the line would overlap it, and within
    # the horizon it comes down past the middle.
    ahead = along > 0.0
    assert (d[ahead] <= 0.3 + 1e-9).all() and (d[ahead] < m.radius + sc.robot_radius).all()
    assert along.min() <= 0.5


@pytest.mark.parametrize("seed", SEEDS)
def test_the_overtaking_mover_is_ahead_and_slower(seed):
    sc = S.overtaking(seed)
    (m,) = sc.movers
    start, goal = np.array(sc.start_xy), np.array(sc.goal)
    u = (goal - start) / math.dist(start, goal)
    v = np.asarray(m.velocity)
    assert (
        np.dot(v, u) > 0 and abs(u[0] * v[1] - u[1] * v[0]) < 1e-9
    )  # along the line, the same way
    assert 0.3 * S.MOVER_NOMINAL_SPEED - 1e-12 <= math.hypot(*v) <= 0.6 * S.MOVER_NOMINAL_SPEED
    gap = np.dot(np.asarray(m.position) - start, u) - m.radius - 0.3 - S.DEFAULT_MARGIN
    assert 1.5 - 1e-9 <= gap <= 3.0 + 1e-9
    t, xy = track(m, sc)
    d, along = segment_distance(xy, start, goal)
    assert d[along < 1.0].max() <= 0.2 + 1e-9  # on the robot's way until it passes the goal


@pytest.mark.parametrize("seed", SEEDS)
def test_a_crowd_mixes_crossers_and_waypoint_loops(seed):
    sc = S.crowd(seed, n=5)
    kinds = [type(m) for m in sc.movers]
    assert kinds == [tn.MovingCircle, tn.WaypointMover] * 2 + [tn.MovingCircle]
    assert all(m.loop for m in sc.movers if isinstance(m, tn.WaypointMover))
    check_valid(sc)
    # Some mover comes near the straight line within the horizon (a crowd in the way).
    start, goal = np.array(sc.start_xy), np.array(sc.goal)
    near = [segment_distance(track(m, sc)[1], start, goal)[0].min() < m.radius + 0.3
            for m in sc.movers]  # fmt: skip
    assert any(near)


def test_static_obstacles_keep_off_the_line_and_options_are_checked():
    sc = S.crossing(3, density=0.1)
    assert len(sc.world.circles) > 0 and sc.name.endswith("_density0.1")
    d, _ = segment_distance(sc.world.circles[:, :2], np.array(sc.start_xy), np.array(sc.goal))
    assert (d - sc.world.circles[:, 2] >= 0.5 + 0.5).all()
    check_valid(sc)
    with pytest.raises(tn.InvalidInputError, match="unknown option"):
        S.crossing(0, speed=1.0)
    with pytest.raises(tn.InvalidInputError, match="nominal_speed"):
        S.head_on(0, nominal_speed=0.0)
    with pytest.raises(tn.InvalidInputError, match="speed_range"):
        S.crossing(0, speed_range=(0.5, 0.1))
    with pytest.raises(tn.InvalidInputError, match="n must be"):
        S.crowd(0, n=0)
    with pytest.raises(tn.InvalidInputError, match="too small"):
        S.crowd(0, size=(3, 3))
    with pytest.raises(tn.InvalidInputError, match="seed"):
        S.overtaking(-1)


def test_the_movers_suite():
    out = S.suite("movers", n=2, seed=4)
    names = [s.name for s in out]
    assert [n.split("_seed")[0].split("_size")[0] for n in names[::2]] == [
        "movers_crossing", "movers_head_on", "movers_overtaking", "movers_crowd6"
    ]  # fmt: skip
    assert out[0] == S.crossing(4) and out[1] == S.crossing(5) and out[7] == S.crowd(5)
    assert "movers" in S.SUITE_KINDS and all(s.movers for s in out)


@pytest.mark.parametrize("name", ["crossing.yaml", "head_on.yaml"])
def test_the_mover_example_files(name):
    sc = S.load(EXAMPLES / name)
    assert sc.name == Path(name).stem and sc.robot_radius == 0.3 and len(sc.movers) == 1
    check_valid(sc)
    (m,) = sc.movers
    start, goal = np.array(sc.start_xy), np.array(sc.goal)
    d, along = segment_distance(track(m, sc)[1], start, goal)
    # The mover's disk covers the robot's straight way somewhere within the horizon.
    assert (d[(along > 0.1) & (along < 0.9)] < m.radius).any()
