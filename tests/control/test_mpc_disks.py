"""tn.MPCController's `disks`: circles the obstacle term counts besides the world's, at rest
or moving at constant velocity, each measured where it is at the time of the predicted state.
Checked against the same circles in the world, against the cost written here from the
formula, against central differences, and between the two evaluators."""

from __future__ import annotations

import math

import numpy as np
import pytest
import test_mpc as base

import trinav as tn

PI = math.pi


def moving_disks(rng, state, n=4):
    """Disks whose surface passes near the robot within the horizon."""
    ang = rng.uniform(-PI, PI, n)
    r = rng.uniform(0.1, 0.4, n)
    dist = 0.3 + r + rng.uniform(0.05, 0.6, n)
    heading, speed = rng.uniform(-PI, PI, n), rng.uniform(0.0, 1.5, n)
    return np.column_stack(
        [
            state[0] + dist * np.cos(ang),
            state[1] + dist * np.sin(ang),
            r,
            speed * np.cos(heading),
            speed * np.sin(heading),
        ]
    )


def disk_cost(cfg, state, commands, disks):
    """The obstacle term of the disks alone, from the formula: each predicted state ``k``
    (time ``(k + 1) dt``) against each disk where it is then."""
    pred = tn.UnicycleModel(cfg.tau_v, cfg.tau_omega).rollout(state, commands, cfg.dt)
    total = 0.0
    for k in range(cfg.horizon):
        t = (k + 1) * cfg.dt
        for x, y, r, vx, vy in disks:
            d = math.hypot(pred[k + 1, 0] - (x + vx * t), pred[k + 1, 1] - (y + vy * t))
            gap = d - r - cfg.robot_radius
            total += cfg.w_obs * max(0.0, 1.0 - gap / cfg.obstacle_range) ** 2
    return total


@pytest.mark.parametrize("horizon", [1, 2, 5, 20])
def test_fixed_disks_cost_as_the_same_circles_in_the_world(horizon):
    cfg = base.mpc_config(horizon=horizon)
    rng = np.random.default_rng(horizon)
    for _ in range(20):
        state, traj, vd, wd, prev, world = base.random_case(rng, cfg)
        ctl = tn.MPCController(cfg)
        whole = ctl.problem(state, traj, vd, wd, world, previous=prev)
        empty = tn.World(np.zeros((0, 3)), world.bounds)
        split = ctl.problem(state, traj, vd, wd, empty, previous=prev, disks=world.circles)
        z = base.random_z(rng, cfg)
        pairs = (
            (whole.cost_grad, split.cost_grad),
            (whole.cost_grad_vector, split.cost_grad_vector),
        )
        for a, b in pairs:
            (fa, ga), (fb, gb) = a(z), b(z)
            assert fa == pytest.approx(fb, rel=1e-12, abs=1e-15)
            np.testing.assert_allclose(ga, gb, rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("horizon", [1, 2, 3, 8, 20])
def test_moving_disks_cost_gradient_and_evaluators(horizon):
    cfg = base.mpc_config(horizon=horizon)
    rng = np.random.default_rng(50 + horizon)
    active = 0
    for _ in range(20):
        state, traj, vd, wd, prev, world = base.random_case(rng, cfg, obstacles=False)
        disks = moving_disks(rng, state)
        ctl = tn.MPCController(cfg)
        plain = ctl.problem(state, traj, vd, wd, world, previous=prev)
        p = ctl.problem(state, traj, vd, wd, world, previous=prev, disks=disks)
        full = ctl.problem(state, traj, vd, wd, world, previous=prev, disks=disks, cutoff=False)
        z = base.random_z(rng, cfg)
        want = disk_cost(cfg, state, p.commands(z), disks)
        active += want > 0
        assert p.cost(z) - plain.cost(z) == pytest.approx(want, rel=1e-9, abs=1e-12)
        assert full.cost(z) == pytest.approx(p.cost(z), rel=1e-12, abs=1e-15)
        (f1, g1), (f2, g2) = p.cost_grad(z), p.cost_grad_vector(z)
        assert f1 == pytest.approx(f2, rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(g1, g2, rtol=1e-10, atol=1e-13)
        fd = base.central_diff(lambda q, p=p: p.cost_grad(q)[0], z)
        np.testing.assert_allclose(g1, fd, rtol=1e-5, atol=1e-7 * (1 + np.abs(g1).max()))
    assert active >= 10


def test_a_disk_coming_at_the_robot_pushes_the_refinement_away():
    cfg = base.mpc_config()
    state = np.array([0.0, 0.0, 0.0, 0.5, 0.0])
    model = tn.UnicycleModel(cfg.tau_v, cfg.tau_omega)
    traj = model.rollout(state, np.tile([0.5, 0.0], (cfg.horizon + 3, 1)), cfg.dt)
    world = tn.World(np.zeros((0, 3)), (-10, 10, -10, 10))
    # Ahead and a little to the left, coming straight down the robot's line.
    disk = np.array([[0.9, 0.15, 0.3, -1.0, 0.0]])
    free = tn.MPCController(cfg).solve(state, traj, 0.5, 0.0, world)
    busy = tn.MPCController(cfg).solve(state, traj, 0.5, 0.0, world, disks=disk)
    # Slower and turning right, away from it: its term is lower than on the free answer.
    assert busy.success and busy.v < free.v - 1e-3 and busy.omega < free.omega
    assert disk_cost(cfg, state, busy.commands, disk) < disk_cost(cfg, state, free.commands, disk)


def test_bad_disks_are_refused():
    cfg = base.mpc_config()
    state = np.zeros(5)
    traj = np.zeros((cfg.horizon + 1, 5))
    world = tn.World(np.zeros((0, 3)), (-5, 5, -5, 5))
    for bad in ([[0.0, 1.0]], [[1.0, 0.0, 0.3, math.nan, 0.0]], [[1.0, 0.0, -1.0]]):
        with pytest.raises(tn.InvalidInputError, match="disks"):
            tn.MPCController(cfg).solve(state, traj, 0.0, 0.0, world, disks=bad)
