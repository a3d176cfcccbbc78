"""The stack driving on an estimate: dead reckoning drifts, the EKF does not and arrives;
the EKF is consistent (NEES within the chi-square bounds over a seeded suite); a
kidnapped robot is reported; the default still drives on the truth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

import trinav as tn
from trinav.estimation import SensorConfig
from trinav.sim import metrics

NOISY = tn.PlantConfig(slip_fraction=0.2)
GYRO = SensorConfig(gyro_noise_std=0.02, gyro_bias_std=0.01)


def config(estimator, seed=0, **kw):
    return tn.NavConfig(estimator=estimator, plant=NOISY, sensors=GYRO, seed=seed, **kw)


@pytest.fixture(scope="module")
def scenario():
    return tn.scenarios.seed()


def test_dead_reckoning_drifts_and_the_ekf_does_not(scenario):
    dr = tn.Navigator(config("odometry", seed=1)).run(scenario)
    assert dr.metrics["estimate_final_position_error"] > 0.3
    assert not dr.success  # it stops where it believes the goal is: judged on the truth
    ekf = tn.Navigator(config("ekf")).run(scenario)
    assert ekf.success and not ekf.collided, ekf.reason
    assert ekf.metrics["estimate_rms_position_error"] < 0.05
    assert ekf.estimator_events == []
    # The log keeps both: the truth (judged) and the estimate (driven on), one per step.
    assert ekf.estimates.shape == ekf.states.shape and ekf.covariances.shape[1:] == (5, 5)
    err = np.hypot(*(ekf.estimates[:, :2] - ekf.states[:, :2]).T)
    assert math.sqrt(np.mean(err**2)) == pytest.approx(ekf.metrics["estimate_rms_position_error"])
    # Success is the truth's: within the tolerance of the goal.
    assert np.hypot(*(ekf.states[-1, :2] - scenario.goal)) < 0.2


RUNS = 6


def test_the_ekf_is_consistent_over_a_seeded_suite(scenario):
    """Average NEES of the pose (3 dof) over RUNS seeded runs and all their logged steps,
    against the 95 % interval of an RUNS-run average: chi2(3 RUNS) / RUNS (docs/estimation.md
    explains the test)."""
    per_run = []
    for seed in range(RUNS):
        r = tn.Navigator(config("ekf", seed=seed)).run(scenario)
        assert r.success, r.reason
        per_run.append(metrics.nees(r.states, r.estimates, r.covariances).mean())
    lo, hi = chi2.ppf([0.025, 0.975], 3 * RUNS) / RUNS
    assert lo < np.mean(per_run) < hi, (per_run, lo, hi)


def test_a_kidnapped_robot_is_reported(scenario):
    ep = tn.Navigator(config("ekf")).episode(scenario)
    step, jumped = ep.plant.step, []

    def kidnap(u, dt, world=None):
        if ep.plant.time >= 6.0 and not jumped:
            x, y, th = ep.plant.pose
            ep.plant.teleport((x + 1.2, y - 0.8, th + 0.6))
            jumped.append(ep.plant.time)
        return step(u, dt, world)

    ep.plant.step = kidnap
    result = ep.run()
    assert jumped
    kinds = [(e.time, e.kind) for e in result.estimator_events]
    assert kinds and kinds[0][1] == "kidnapped", kinds
    # Detected after the jump, within a second of scans.
    assert jumped[0] <= kinds[0][0] <= jumped[0] + 1.0


def test_the_default_drives_on_the_truth(scenario):
    r = tn.Navigator(tn.NavConfig()).run(scenario)
    assert r.estimates.shape == (0, 5) and r.estimator_events == []
    assert math.isnan(r.metrics["estimate_nees"])
    with pytest.raises(tn.InvalidInputError, match="estimator"):
        tn.NavConfig(estimator="gps")
    with pytest.raises(tn.InvalidInputError, match="needs a sensor"):
        tn.NavConfig(estimator="ekf", sensor=None)
    with pytest.raises(tn.InvalidInputError, match="odometry_rate"):
        tn.NavConfig(estimator="odometry", sensors=SensorConfig(odometry_rate=30.0))
    assert tn.NavConfig(estimator="ekf").estimator is tn.Estimator.EKF
