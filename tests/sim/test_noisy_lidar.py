"""Driving with a noisy lidar: returns of the mapped obstacles that the range noise pushes
beside them are explained by the map and mark nothing, so the gaps between mapped
obstacles stay open; what the map lacks is still sensed and avoided. Collisions are judged
from the logged states by geometry computed outside the stack, and the costmap without its
noise tolerance (``noise_sigmas=0``, the costmap as it was) times out on the same runs:
the ablation that shows the tolerance is what makes the difference."""

from __future__ import annotations

import pytest
from test_sensing import truth_clearance

import trinav as tn
from trinav.lab.compare import noisy_config
from trinav.sensing.costmap import CostmapConfig

SCENARIOS = {"seed": tn.scenarios.seed, "forest": lambda: tn.scenarios.unmapped_forest(0.05, 2)}
#: ``(scenario, estimator, lidar range noise (m))``: the reference scenario under the noisy
#: suites' conditions (``noisy_config("slip")``: 20 % wheel slip, a noisy and biased gyro)
#: on the truth and on the EKF, an unmapped forest of the sensing suites on the truth (no
#: slip) and on the EKF (with slip). All but the last time out without the tolerance.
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
def test_without_the_noise_tolerance_the_run_times_out(name, estimator, sigma):
    result = tn.Navigator(config(name, estimator, sigma, noise_sigmas=0.0)).run(SCENARIOS[name]())
    assert not result.success and result.reason == "timeout", result.reason
