"""Driving with a noisy lidar: returns of the mapped obstacles that the range noise pushes
beside them are explained by the map and mark nothing, so the gaps between mapped
obstacles stay open; what the map lacks is still sensed and avoided. Collisions are judged
from the logged states by geometry computed outside the stack, and the costmap without its
noise tolerance (``noise_sigmas=0``, the costmap as it was) marks cells beside the mapped
obstacles on the same runs: the ablation that shows the tolerance is what makes the
difference in the map the planners read."""

from __future__ import annotations

import math

import pytest
from test_sensing import truth_clearance

import trinav as tn
from trinav.lab.compare import noisy_config
from trinav.sensing.costmap import CostmapConfig

SCENARIOS = {"seed": tn.scenarios.seed, "forest": lambda: tn.scenarios.unmapped_forest(0.05, 2)}
#: ``(scenario, estimator, lidar range noise (m))``: the reference scenario under the noisy
#: suites' conditions (``noisy_config("slip")``: 20 % wheel slip, a noisy and biased gyro)
#: on the truth and on the EKF, an unmapped forest of the sensing suites on the truth (no
#: slip) and on the EKF (with slip).
CASES = [
    ("seed", None, 0.02),
    ("seed", "ekf", 0.02),
    ("forest", None, 0.05),
    ("forest", "ekf", 0.03),
]


def config(name: str, estimator: str | None, sigma: float, noise_sigmas: float = 5.0):
    base = tn.NavConfig(
        sensor=tn.Lidar(noise_std=sigma, seed=1), costmap=CostmapConfig(noise_sigmas=noise_sigmas)
    )
    if estimator is None and name == "forest":
        return base
    return noisy_config("slip", "none" if estimator is None else estimator, base)


@pytest.mark.parametrize("name, estimator, sigma", CASES)
def test_a_noisy_lidar_run_arrives_without_collision(name, estimator, sigma):
    sc = SCENARIOS[name]()
    cfg = config(name, estimator, sigma)
    result = tn.Navigator(cfg).run(sc)
    assert result.success, result.reason
    assert not result.collided
    assert truth_clearance(sc, result.states, cfg.robot_for(sc).radius).min() >= 0.0


@pytest.mark.parametrize("name, estimator, sigma", CASES[:3])
def test_without_the_noise_tolerance_marks_pile_up_beside_the_map(name, estimator, sigma):
    """The costmap's rule, judged at the end of the run by exact distances to the map: every
    cell the sensor marked lies farther from the map than the explained distance (half a cell
    diagonal plus five sigmas); without the tolerance (``noise_sigmas=0``, the costmap as
    it was) cells inside that band are marked, beside the mapped obstacles. (With the MPC's
    former defaults those marks closed gaps and these runs timed out; the current stack
    squeezes past them.)"""
    sc = SCENARIOS[name]()
    band = CostmapConfig().resolution * math.sqrt(0.5) + 5.0 * sigma
    for noise_sigmas, beside in ((5.0, False), (0.0, True)):
        result = tn.Navigator(config(name, estimator, sigma, noise_sigmas)).run(sc)
        centres = result.sensed[:, :2]
        near = [sc.world.distance(c) <= band for c in centres]
        assert any(near) is beside, (noise_sigmas, sum(near), len(centres))
