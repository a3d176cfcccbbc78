"""The scenario record's world the map does not show: unknown obstacles and movers, the
truth they make with the map, and their file form."""

from __future__ import annotations

import numpy as np
import pytest

import trinav as tn

BOUNDS = (0.0, 10.0, 0.0, 6.0)


def make(**kw):
    world = tn.World(np.array([[3.0, 3.0, 0.5]]), BOUNDS)
    return tn.Scenario(world, (1.0, 1.0, 0.0), (9.0, 5.0), **kw)


def test_the_truth_is_the_map_and_what_it_lacks():
    walls = np.array([[6.0, 0.0, 6.0, 4.0]])
    sc = make(unknown=tn.World(np.array([[5.0, 5.0, 0.4]]), (-1, 1, -1, 1), walls=walls))
    assert sc.unknown.bounds == BOUNDS  # the unknown shapes live in the map's bounds
    assert np.array_equal(sc.truth.circles, [[3.0, 3.0, 0.5], [5.0, 5.0, 0.4]])
    assert np.array_equal(sc.truth.walls, walls)
    assert len(sc.world) == 1 and sc.has_unknown
    # A point beside the unknown wall is near an obstacle in the truth, not on the map.
    p = (6.1, 2.0)
    assert sc.truth.distance(p) == pytest.approx(0.1)
    assert sc.world.distance(p) > 1.0


def test_without_unknowns_the_truth_is_the_world():
    sc = make()
    assert sc.truth is sc.world and not sc.has_unknown and len(sc.unknown) == 0


def test_movers_make_a_scenario_have_unknowns_and_are_checked():
    m = tn.MovingCircle((5.0, 1.0), (0.0, 0.5), 0.3)
    sc = make(movers=[m])
    assert sc.has_unknown and sc.movers == (m,)
    assert np.allclose(m.at(2.0), [5.0, 2.0, 0.3])
    with pytest.raises(tn.InvalidInputError, match=r"movers\[0\]"):
        make(movers=[(5.0, 1.0)])
    with pytest.raises(tn.InvalidInputError, match="movers"):
        make(movers=m)
    with pytest.raises(tn.InvalidInputError, match="radius"):
        tn.MovingCircle((0.0, 0.0), radius=0.0)
    with pytest.raises(tn.InvalidInputError, match="velocity"):
        tn.MovingCircle((0.0, 0.0), (np.inf, 0.0))


def test_bad_unknowns_are_refused():
    with pytest.raises(tn.InvalidInputError, match="unknown"):
        make(unknown="trees")
    with pytest.raises(tn.InvalidInputError, match="radius"):
        make(unknown=[[1.0, 2.0, -1.0]])


def test_a_start_inside_an_unknown_obstacle_is_refused():
    sc = make(unknown=[[1.0, 1.2, 0.3]])
    with pytest.raises(tn.ScenarioError, match=r"start.*unknown\.circles\[0\]"):
        tn.scenarios.validate(sc)


def test_the_file_form_keeps_unknowns_and_movers():
    sc = make(
        unknown=tn.World(np.array([[5.0, 5.0, 0.4]]), BOUNDS, walls=[[6.0, 0.0, 6.0, 4.0]]),
        movers=[tn.MovingCircle((5.0, 1.0), (0.25, -0.5), 0.35)],
    )
    back = tn.Scenario.from_dict(sc.to_dict())
    assert back == sc and back.movers == sc.movers
    assert np.array_equal(back.truth.walls, sc.truth.walls)
    assert back != make()


@pytest.mark.parametrize(
    "unknown, movers, match",
    [
        ({"circle": []}, None, r"unknown field 'unknown\.circle'"),
        ([[5.0, 5.0, -1.0]], None, r"unknown\.circles\[0\]\[2\]"),
        ({"walls": [[1.0, 2.0, 3.0]]}, None, r"unknown\.walls\[0\]"),
        (None, [{"position": [1.0, 2.0], "speed": 1.0}], r"movers\[0\]\.speed"),
        (None, [{"velocity": [1.0, 2.0]}], r"movers\[0\]\.position"),
        (None, [{"position": [1.0, 2.0], "radius": 0.0}], r"movers\[0\]\.radius"),
        (None, {"position": [1.0, 2.0]}, "movers"),
    ],
)
def test_bad_file_fields_are_named(unknown, movers, match):
    data = make().to_dict()
    if unknown is not None:
        data["unknown"] = unknown
    if movers is not None:
        data["movers"] = movers
    with pytest.raises(tn.ScenarioError, match=match):
        tn.Scenario.from_dict(data)


def test_a_bare_list_of_circles_is_the_short_file_form():
    data = make().to_dict()
    data["unknown"] = [[5.0, 5.0, 0.4]]
    assert np.array_equal(tn.Scenario.from_dict(data).unknown.circles, [[5.0, 5.0, 0.4]])


# --- waypoint movers ----------------------------------------------------------------------


def mixed_movers():
    return [
        tn.MovingCircle((5.0, 1.0), (0.25, -0.5), 0.35),
        tn.WaypointMover([(2.0, 4.0), (8.0, 4.0), (8.0, 2.0)], speed=0.4, radius=0.3),
        tn.WaypointMover([(6.0, 5.0), (7.0, 1.5)], 0.7, 0.25, loop=True, start_time=-2.5),
    ]


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_both_kinds_of_mover_round_trip_through_files(tmp_path, suffix):
    sc = make(movers=mixed_movers())
    data = sc.to_dict()
    assert data["movers"][1] == {
        "waypoints": [[2.0, 4.0], [8.0, 4.0], [8.0, 2.0]],
        "speed": 0.4,
        "radius": 0.3,
        "loop": False,
    }
    assert data["movers"][2]["start_time"] == -2.5 and data["movers"][2]["loop"] is True
    back = tn.scenarios.load(tn.scenarios.save(sc, tmp_path / f"s{suffix}"))
    assert back == sc and back.movers == sc.movers
    assert [type(m) for m in back.movers] == [type(m) for m in sc.movers]
    t = np.linspace(0.0, 30.0, 61)
    for a, b in zip(back.movers, sc.movers):
        assert np.array_equal(a.positions(t), b.positions(t))


def test_the_waypoint_file_form_has_defaults():
    data = make().to_dict()
    data["movers"] = [{"waypoints": [[2.0, 4.0], [8.0, 4.0]], "speed": 0.5}]
    (m,) = tn.Scenario.from_dict(data).movers
    assert m == tn.WaypointMover([(2.0, 4.0), (8.0, 4.0)], speed=0.5, radius=0.3, loop=False)


@pytest.mark.parametrize(
    "mover, match",
    [
        ({"waypoints": [[1.0, 2.0], [3.0, 4.0]]}, r"missing field 'movers\[0\]\.speed'"),
        ({"waypoints": [[1.0, 2.0], [3.0, 4.0]], "speed": 1, "position": [0, 0]},
         r"unknown field 'movers\[0\]\.position'"),
        ({"waypoints": [[1.0, 2.0]], "speed": 1.0}, r"movers\[0\]\.waypoints.*at least 2"),
        ({"waypoints": "a line", "speed": 1.0}, r"movers\[0\]\.waypoints"),
        ({"waypoints": [[1.0, 2.0], [3.0]], "speed": 1.0}, r"movers\[0\]\.waypoints\[1\]"),
        ({"waypoints": [[1.0, 2.0], [3.0, ".4"]], "speed": 1.0},
         r"movers\[0\]\.waypoints\[1\]\[1\]' \(y\)"),
        ({"waypoints": [[1.0, 2.0], [1.0, 2.0]], "speed": 1.0},
         r"movers\[0\]\.waypoints'.*two different points"),
        ({"waypoints": [[1.0, 2.0], [3.0, 4.0]], "speed": 0.0}, r"movers\[0\]\.speed' must be > 0"),
        ({"waypoints": [[1.0, 2.0], [3.0, 4.0]], "speed": True}, r"movers\[0\]\.speed"),
        ({"waypoints": [[1.0, 2.0], [3.0, 4.0]], "speed": 1.0, "radius": -1.0},
         r"movers\[0\]\.radius"),
        ({"waypoints": [[1.0, 2.0], [3.0, 4.0]], "speed": 1.0, "loop": "yes"},
         r"movers\[0\]\.loop"),
        ({"waypoints": [[1.0, 2.0], [3.0, 4.0]], "speed": 1.0, "loop": 1}, r"movers\[0\]\.loop"),
        ({"waypoints": [[1.0, 2.0], [3.0, 4.0]], "speed": 1.0, "start_time": float("nan")},
         r"movers\[0\]\.start_time"),
    ],
)  # fmt: skip
def test_bad_waypoint_fields_are_named(mover, match):
    data = make().to_dict()
    data["movers"] = [mover]
    with pytest.raises(tn.ScenarioError, match=match):
        tn.Scenario.from_dict(data)


def test_a_mover_on_the_start_or_resting_on_the_goal_is_refused():
    on_start = tn.MovingCircle((1.2, 1.0), (1.0, 0.0), 0.3)
    with pytest.raises(tn.ScenarioError, match=r"'start'.*movers\[1\] at time 0"):
        tn.scenarios.validate(make(movers=[mixed_movers()[0], on_start], robot_radius=0.3))
    rests = tn.WaypointMover([(5.0, 5.0), (9.0, 4.8)], speed=1.0, radius=0.3)
    with pytest.raises(tn.ScenarioError, match=r"'goal'.*movers\[0\] for ever"):
        tn.scenarios.validate(make(movers=[rests], robot_radius=0.3))
    parked = tn.MovingCircle((9.0, 5.2), radius=0.3)
    with pytest.raises(tn.ScenarioError, match=r"'goal'.*movers\[0\]"):
        tn.scenarios.validate(make(movers=[parked]))
    # Passing over the goal, or looping across it, or leaving the start, is fine.
    passing = tn.MovingCircle((9.0, 5.0), (0.0, 1.0), 0.3)
    ring = tn.WaypointMover([(9.0, 5.0), (5.0, 5.0)], speed=1.0, radius=0.3, loop=True)
    leaving = tn.MovingCircle((1.0, 1.7), (0.0, 1.0), 0.3)
    tn.scenarios.validate(make(movers=[passing, ring, leaving], robot_radius=0.3))
    # The navigator runs the same check.
    with pytest.raises(tn.ScenarioError, match="movers"):
        tn.Navigator(tn.NavConfig(sensor=None)).run(make(movers=[on_start], robot_radius=0.3))
