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
