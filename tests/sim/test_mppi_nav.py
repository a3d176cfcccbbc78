"""The ``astar_mppi`` architecture end to end: the reference scenario and generated forests,
gaps and U-traps reached with zero collisions, judged from the logged states against the
circles and bounds (brute force, written here)."""

from __future__ import annotations

import numpy as np
import pytest

import trinav as tn
from trinav.lab import scenarios as gen
from trinav.sim.navigator import NavConfig, Navigator


def logged_clearance(scenario: tn.Scenario, states: np.ndarray, radius: float) -> float:
    """Smallest clearance (m) of the robot disk over the logged states, by brute force on
    the circles and the bounds (the generated scenarios here have nothing else)."""
    w = scenario.world
    assert not (len(w.polygons) or len(w.walls) or len(w.boxes))
    p = states[:, :2]
    xmin, xmax, ymin, ymax = w.bounds
    d = np.min([p[:, 0] - xmin, xmax - p[:, 0], p[:, 1] - ymin, ymax - p[:, 1]], axis=0)
    c = w.circles
    if len(c):
        dc = np.hypot(p[:, None, 0] - c[None, :, 0], p[:, None, 1] - c[None, :, 1]) - c[None, :, 2]
        d = np.minimum(d, dc.min(axis=1))
    return float(d.min() - radius)


SCENARIOS = {
    "seed": tn.scenarios.seed,
    "forest-0": lambda: gen.random_forest(density=0.1, seed=0),
    "forest-2": lambda: gen.random_forest(density=0.1, seed=2),
    "gap-1": lambda: gen.corridor_gap(seed=1),
    "utrap-0": lambda: gen.u_trap(seed=0),
    "utrap-2": lambda: gen.u_trap(seed=2),
}


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_astar_mppi_reaches_the_goal_without_collision(name):
    scenario = SCENARIOS[name]()
    cfg = NavConfig(architecture="astar_mppi")
    result = Navigator(cfg).run(scenario)
    assert result.success, result.reason
    assert not result.collided
    assert logged_clearance(scenario, result.states, result.robot.radius) >= 0.0
    assert np.hypot(*(result.states[-1, :2] - scenario.goal)) < cfg.goal_tolerance
    assert len(result.layer_times["mppi"]) == len(result.dwa_commands) > 0
