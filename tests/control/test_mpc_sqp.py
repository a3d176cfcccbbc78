"""MPCSolver.SQP, the long-horizon solver, on closed-loop MPC cycles.

The cycles: DWA (rollouts of 3 s, so that they cover N = 30 steps) + MPC N = 2 (the core's
SLSQP) driving the unicycle model through random forests; at each cycle the state, the
DWA's plan and the controller's previous command are kept. Every cycle is then solved
cold (no warm start, the same previous command) by:

* SLSQP at N = 2, its two commands extended to N steps by holding the second, and that
  sequence priced under the N-step cost (``held``): what N = 2 would command over N steps;
* the SQP at N (5 .. 30), and the core's SLSQP at the same N.

Asserted: the SQP converges (KKT residual within ``kkt_tol``, checked anew here from the
cost's gradient, its NumPy twin and the returned multipliers), its costs never rise, it ends
feasible and no costlier than the DWA command held; its cost is no higher than ``held``'s
and than SLSQP's at the same N on the same cycle (up to 1e-6) on nearly every cycle, and
in the median strictly lower than ``held``'s (the longer horizon is used). Both are local
methods on a non-convex cost, so "nearly every" (at least 95 %) rather than every: the
misses are counted and bounded, not hidden.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import trinav as tn
import trinav.control.mpc as mpc_module
from trinav import _core

PI = math.pi
GOAL = (10.0, 10.0)
SLACK = 1e-6


def forest(seed: int, n: int = 30) -> tn.World:
    rng = np.random.default_rng(seed)
    circles: list[tuple[float, float, float]] = []
    while len(circles) < n:
        x, y = rng.uniform(-1, 12, 2)
        if math.hypot(x, y) > 1.0 and math.hypot(x - 10, y - 10) > 1.0:
            circles.append((x, y, rng.uniform(0.2, 0.6)))
    return tn.World(np.array(circles), bounds=(-3, 14, -3, 14))


@functools.cache
def cycles() -> list[tuple]:
    """``(world, state, dwa_result, previous_command)`` of 2 loops x 40 cycles."""
    out = []
    model = tn.UnicycleModel()
    dwa_cfg = tn.DWAConfig(predict_time=3.0)
    for seed in range(2):
        world = forest(seed)
        dwa = tn.DWAPlanner(dwa_cfg)
        mpc = tn.MPCController(tn.MPCConfig(horizon=2, solver="core"))
        state = np.array([0.0, 0.0, PI / 4, 0.0, 0.0])
        for _ in range(40):
            plan = dwa.plan(state, GOAL, world)
            out.append((world, state, plan, mpc.previous_command))
            res = mpc.solve(state, plan.trajectory, plan.v, plan.omega, world)
            state = model.step(state, (res.v, res.omega), 0.1)
    return out


def solve(horizon: int, solver: str, case: tuple) -> tuple[tn.MPCResult, tn.MPCProblem]:
    """The cycle solved cold by a controller with the cycle's previous command, and the
    problem it solved."""
    world, state, plan, previous = case
    mpc = tn.MPCController(tn.MPCConfig(horizon=horizon, solver=solver))
    mpc._previous = previous
    p = mpc.problem(state, plan.trajectory, plan.v, plan.omega, world)
    return mpc.solve(state, plan.trajectory, plan.v, plan.omega, world), p


def check_kkt(p: tn.MPCProblem, res: tn.MPCResult, tol: float) -> None:
    """The KKT conditions of ``min cost s.t. A z + b >= 0`` at the result, recomputed."""
    z = p.to_z(res.commands)
    lam = res.multipliers
    assert lam is not None and lam.shape == (8 * p.horizon,)
    assert (lam >= 0).all()
    c = p.constraints(z)
    assert c.min() >= -1e-9
    for grad in (p.cost_grad(z)[1], p.cost_grad_vector(z)[1]):
        stationarity = np.abs(grad - p.A.T @ lam).max()
        assert stationarity <= tol + 1e-9, stationarity
    assert np.abs(lam * c).max() <= tol


@pytest.mark.parametrize("horizon", [5, 10, 20, 30])
def test_sqp_converges_and_is_no_costlier_than_n2_or_slsqp(horizon):
    cases = cycles()
    vs_held, vs_slsqp, gains = [], [], []
    converged = 0
    for case in cases:
        res, p = solve(horizon, "sqp", case)
        assert res.success, res.message
        tol = p.config.kkt_tol
        # Its costs never rise, its answer is the cost at its commands and within limits.
        assert all(b <= a for a, b in zip(res.costs, res.costs[1:]))
        assert res.costs[-1] == res.cost_after == pytest.approx(p.cost(p.to_z(res.commands)))
        assert res.cost_after <= res.cost_before
        assert p.violation(p.to_z(res.commands)) <= 1e-9
        if res.status == 0:
            converged += 1
            assert res.kkt <= tol
            check_kkt(p, res, tol)
        two = solve(2, "core", case)[0]
        held = np.vstack([two.commands, np.repeat(two.commands[-1:], horizon - 2, axis=0)])
        cost_held = p.cost(p.to_z(held))
        assert p.violation(p.to_z(held)) <= 1e-9  # holding a command keeps the rate limits
        slsqp = solve(horizon, "core", case)[0]
        vs_held.append(res.cost_after - cost_held)
        vs_slsqp.append(res.cost_after - slsqp.cost_after)
        gains.append(cost_held - res.cost_after)
    n = len(cases)
    assert converged >= 0.98 * n, f"{converged} of {n} converged"
    vs_held, vs_slsqp = np.array(vs_held), np.array(vs_slsqp)
    assert np.mean(vs_held <= SLACK) >= 0.95, np.sort(vs_held)[-5:]
    assert np.mean(vs_slsqp <= SLACK) >= 0.95, np.sort(vs_slsqp)[-5:]
    assert np.median(gains) > 0.0


def test_sqp_agrees_with_slsqp_at_n2():
    """At N = 2 both find the same minimum on the same cycles (to the solvers' tolerances)."""
    diffs = []
    for case in cycles():
        sqp = solve(2, "sqp", case)[0]
        ref = solve(2, "core", case)[0]
        assert sqp.success and ref.success
        diffs.append(sqp.cost_after - ref.cost_after)
    diffs = np.array(diffs)
    assert np.mean(np.abs(diffs) <= 1e-7) >= 0.95
    assert diffs.max() <= 1e-5


def test_warm_started_loop_converges():
    """In the loop (warm start from the shifted solution) at N = 30: every cycle accepted,
        at least 90 % converged (the others end stalled or at the step limit, accepted by the
        controller's checks), the warm start used (the controller prefers the DWA command held
    when that is feasible and cheaper, its rule for every solver)."""
    world = forest(3)
    dwa = tn.DWAPlanner(tn.DWAConfig(predict_time=3.0))
    mpc = tn.MPCController(tn.MPCConfig(horizon=30, solver="sqp"))
    model = tn.UnicycleModel()
    state = np.array([0.0, 0.0, PI / 4, 0.0, 0.0])
    kinds, statuses = [], []
    for _ in range(40):
        plan = dwa.plan(state, GOAL, world)
        res = mpc.solve(state, plan.trajectory, plan.v, plan.omega, world)
        assert res.success, res.message
        kinds.append(res.start_kind)
        statuses.append(res.status)
        state = model.step(state, (res.v, res.omega), 0.1)
    assert mpc.fallbacks == 0
    assert statuses.count(0) >= 36, statuses
    assert "warm" in kinds


def test_sqp_binding_refuses_bad_input():
    _, p = solve(5, "sqp", cycles()[5])
    z0 = p.to_z(np.tile(p.previous, (5, 1)))  # feasible
    with pytest.raises(tn.InvalidInputError, match="columns"):
        p._core.solve_sqp(p.A[:, :-1].copy(), p.bvec, z0, 1e-7, 50)
    with pytest.raises(tn.InvalidInputError, match="start"):
        p._core.solve_sqp(p.A, p.bvec, z0[:-1].copy(), 1e-7, 50)
    with pytest.raises(tn.InvalidInputError, match="tolerance"):
        p._core.solve_sqp(p.A, p.bvec, z0, 0.0, 50)
    with pytest.raises(tn.InvalidInputError, match="max_iterations"):
        p._core.solve_sqp(p.A, p.bvec, z0, 1e-7, 0)
    with pytest.raises(tn.InvalidInputError, match="finite"):
        p._core.solve_sqp(p.A, p.bvec, np.full_like(z0, np.nan), 1e-7, 50)
    far = z0.copy()
    far[0] = 10.0
    with pytest.raises(tn.InvalidInputError, match="breaks a constraint"):
        p._core.solve_sqp(p.A, p.bvec, far, 1e-7, 50)
    with pytest.raises(tn.InvalidInputError, match="qp must be"):
        p._core.solve_sqp(p.A, p.bvec, z0, 1e-7, 50, "osqp")
    with pytest.raises(tn.InvalidInputError, match="sqp_qp"):
        tn.MPCConfig(solver="sqp", sqp_qp="osqp")
    assert isinstance(_core.MpcCost, type)


@pytest.mark.parametrize("horizon", [10, 30])
def test_dual_qp_sqp_is_no_costlier_than_the_clarabel_reference(horizon):
    """The SQP with its QPs solved exactly (Goldfarb-Idnani, the default) against the same
    SQP with Clarabel's interior point (the reference) on the same cycles and starts: it
    converges at least as often and never ends costlier (to 1e-9); its QP statistics are
    counted."""
    converged = {"dual": 0, "clarabel": 0}
    for case in cycles()[::2]:
        world, state, plan, previous = case
        out = {}
        for qp in ("dual", "clarabel"):
            mpc = tn.MPCController(tn.MPCConfig(horizon=horizon, solver="sqp", sqp_qp=qp))
            mpc._previous = previous
            out[qp] = mpc.solve(state, plan.trajectory, plan.v, plan.omega, world)
            assert out[qp].success, out[qp].message
            converged[qp] += out[qp].status == 0
        assert out["dual"].cost_after <= out["clarabel"].cost_after + 1e-9
        # the same start, so the same first QP's problem; the binding's statistics
        p = mpc.problem(state, plan.trajectory, plan.v, plan.omega, world, previous=previous)
        *_, (solves, steps, seconds, guessed) = p._core.solve_sqp(
            p.A, p.bvec, p.to_z(out["dual"].start), 1e-7, 50, "dual"
        )
        assert 1 <= solves <= out["dual"].iterations + 1 and steps >= 0 and seconds >= 0
        assert 0 <= guessed <= solves
    assert converged["dual"] >= converged["clarabel"]


def test_sqp_falls_back_when_no_start_is_feasible(monkeypatch):
    """A start the SQP refuses (its error) is a fallback to the DWA command, as for the
    SLSQPs: the controller answers."""
    case = cycles()[7]
    world, state, plan, previous = case
    mpc = tn.MPCController(tn.MPCConfig(horizon=10, solver="sqp"))
    mpc._previous = previous
    monkeypatch.setattr(mpc_module, "_clamp", lambda p, z: np.full_like(z, 10.0))
    # a DWA command far beyond the limits: neither it nor the clamp is feasible
    res = mpc.solve(state, plan.trajectory, 5.0, plan.omega, world)
    assert res.fallback and not res.success
    assert "InvalidInputError" in res.message
    assert mpc.fallbacks == 1
