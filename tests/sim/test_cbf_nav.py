"""The CBF safety filter in the navigation loop: a stack that does not react to movers
(A* with pure pursuit) hits a crossing mover, and with ``safety="cbf"`` it does not.
Clearances are judged here, outside the stack, from the logged states against the movers'
own motion (``position + velocity * t``) and the true map's exact distances."""

from __future__ import annotations

import math

import numpy as np
import pytest

import trinav as tn


def gaps(scenario: tn.Scenario, result: tn.NavResult) -> tuple[float, float]:
    """Smallest gap (m) of the robot disk to the movers (at the logged times and three
    points between each two) and to the true static world (at the logged states)."""
    times, states, radius = result.times, result.states, result.robot.radius
    k = np.linspace(0.0, 1.0, 4)[:-1]
    t = np.append((times[:-1, None] + k * np.diff(times)[:, None]).ravel(), times[-1])
    p = np.column_stack([np.interp(t, times, states[:, 0]), np.interp(t, times, states[:, 1])])
    low = math.inf
    for m in scenario.movers:
        assert type(m) is tn.MovingCircle
        cx = m.position[0] + m.velocity[0] * t
        cy = m.position[1] + m.velocity[1] * t
        low = min(low, float((np.hypot(p[:, 0] - cx, p[:, 1] - cy) - m.radius - radius).min()))
    static = float(np.min(scenario.truth.distance_disk(states[:, :2], radius)))
    return low, static


@pytest.mark.parametrize("movers", ["oracle", "track"])
@pytest.mark.parametrize("seed", [0, 1])
def test_cbf_keeps_clear_of_a_mover_pure_pursuit_hits(seed, movers):
    scenario = tn.scenarios.crossing(seed)
    plain = tn.Navigator(tn.NavConfig(architecture="astar", movers=movers)).run(scenario)
    assert plain.collided and gaps(scenario, plain)[0] < 0.0
    assert plain.metrics["cbf_interventions"] == 0 and len(plain.cbf_interventions) == 0
    cfg = tn.NavConfig(architecture="astar", movers=movers, safety="cbf")
    safe = tn.Navigator(cfg).run(scenario)
    mover_gap, static_gap = gaps(scenario, safe)
    assert not safe.collided
    assert mover_gap >= 0.0 and static_gap >= 0.0
    assert safe.metrics["cbf_interventions"] == len(safe.cbf_interventions) > 0
    assert set(safe.cbf_interventions) <= set(safe.times)


def test_cbf_changes_nothing_where_nothing_is_near():
    """Open ground: the filtered run is the unfiltered one, bit for bit."""
    world = tn.World(circles=np.array([[9.0, 9.0, 0.3]]), bounds=(-2.0, 10.0, -2.0, 10.0))
    scenario = tn.Scenario(world, start=(0.0, 0.0, 0.0), goal=(5.0, 0.0))
    runs = [tn.Navigator(tn.NavConfig(safety=s, sensor=None)).run(scenario) for s in (None, "cbf")]
    assert runs[1].success and len(runs[1].cbf_interventions) == 0
    assert np.array_equal(runs[0].states, runs[1].states)


def test_safety_option():
    assert tn.NavConfig().safety is tn.Safety.NONE
    assert tn.NavConfig(safety="cbf").safety is tn.Safety.CBF
    assert tn.NavConfig(safety=tn.Safety.CBF).safety is tn.Safety.CBF
    with pytest.raises(tn.InvalidInputError, match="safety"):
        tn.NavConfig(safety="cbf2")
    with pytest.raises(tn.InvalidInputError, match="cbf"):
        tn.NavConfig(cbf=0.1)


def test_interventions_saved_and_plotted(tmp_path):
    scenario = tn.scenarios.crossing(0)
    result = tn.Navigator(tn.NavConfig(architecture="astar", safety="cbf")).run(scenario)
    back = tn.load_result(result.save(tmp_path / "run.npz"))
    assert np.array_equal(back.cbf_interventions, result.cbf_interventions)
    assert back.config.safety is tn.Safety.CBF
    fig = tn.plot.report(result, scenario, tmp_path / "run.png")
    labels = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().texts]
    assert f"CBF interventions ({len(result.cbf_interventions)})" in labels
