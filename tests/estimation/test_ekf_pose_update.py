"""The EKF's scan-match update, written out for ``H = [I 0]``, against the general Joseph
update on random states and covariances."""

from __future__ import annotations

import numpy as np
import pytest

import trinav as tn
from trinav.estimation import EKF
from trinav.estimation.scan_match import ScanMatch


def random_spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    a = rng.normal(size=(n, n)) * scale
    return a @ a.T + np.eye(n) * scale**2 * 0.1


@pytest.mark.parametrize("seed", range(20))
def test_the_pose_update_is_the_joseph_update(seed):
    rng = np.random.default_rng(seed)
    state = [*rng.uniform(-5, 5, 2), rng.uniform(-3, 3), *rng.uniform(-1, 1, 2)]
    ekf = EKF(tn.Robot(), state=state)
    ekf.P = random_spd(rng, 6, 0.05)
    ref = EKF(tn.Robot(), state=state)
    ref.P = ekf.P.copy()
    cov = random_spd(rng, 3, 0.02)
    pose = ekf.x[:3] + rng.normal(0, 0.02, 3)
    pose[2] = (pose[2] + np.pi) % (2 * np.pi) - np.pi
    match = ScanMatch(pose, cov, np.linalg.inv(cov), 1.0, 3, True, 100, 100)
    assert ekf.update_pose(0.0, match)
    h = np.hstack([np.eye(3), np.zeros((3, 3))])
    nu = pose - ref.x[:3]
    nu[2] = (nu[2] + np.pi) % (2 * np.pi) - np.pi
    ref._update(h, nu, cov)
    assert np.allclose(ekf.x, ref.x, rtol=0, atol=1e-12)
    assert np.allclose(ekf.P, ref.P, rtol=1e-9, atol=1e-15)
    assert np.array_equal(ekf.P, ekf.P.T)
