"""tn.MPCController.solve against the way it was written before its Python was cut: the
problem's pieces (the core cost's arguments, the constraint offsets, the twin's free
response) and every field of the result, bit for bit, on randomized cycles of DWA plans
through random circle worlds, with boxes (the shape term) and disks, random previous
commands (beyond the limits too) and warm starts (feasible or not), for the core's SLSQP,
the SQP and SciPy's SLSQP."""

from __future__ import annotations

import math

import numpy as np
import pytest

import trinav as tn
from trinav import _core
from trinav.control import mpc as m
from trinav.control.mpc import FEASIBILITY_TOL, MPCProblem


def reference_core(p: MPCProblem) -> tuple[_core.MpcCost, np.ndarray]:
    """The core cost and the constraint offsets ``b`` as the controller built them before:
    every argument from the config and the problem's own arrays."""
    c, h = p.config, p._h
    bvec = h.b0.copy()
    bvec[0] += p.previous[0]
    bvec[1] -= p.previous[0]
    bvec[2] += p.previous[1]
    bvec[3] -= p.previous[1]
    cost = _core.MpcCost(
        (c.dt, c.dt / c.tau_v, c.dt / c.tau_omega, c.eps, c.robot_radius, c.obstacle_range),
        tuple(getattr(c, w) for w in m._WEIGHTS),
        np.ascontiguousarray(p.state, dtype=np.float64),
        np.ascontiguousarray(p.reference),
        p.previous,
        (p.v_dwa, p.omega_dwa),
        p.circles,
        np.ascontiguousarray(np.asarray(p.disks, dtype=np.float64).reshape(-1, 5)),
        np.array(p.walls, dtype=np.float64).reshape(-1, 3),
        None if p.shapes is None else p.shapes._inner,
    )
    return cost, bvec


def reference_solve(mpc: tn.MPCController, state, traj, vd, wd, world, disks) -> dict:
    """:meth:`MPCController.solve` as written before (its fields as a dict); advances the
    controller's memory the same way."""
    p = mpc.problem(state, traj, vd, wd, world, disks=disks)
    core, bvec = reference_core(p)
    fun, A, c = core.cost_grad, p.A, mpc.config
    z_dwa = np.array([p.v_dwa] * p.horizon + [p.omega_dwa] * p.horizon)
    cost_before = fun(z_dwa)[0]
    dwa_ok = -float((A @ z_dwa + bvec).min()) <= FEASIBILITY_TOL
    start, kind = z_dwa, "dwa"
    if mpc._solution is not None:
        sol = mpc._solution
        zw = np.concatenate([sol[1:, 0], sol[-1:, 0], sol[1:, 1], sol[-1:, 1]])
        if -float((A @ zw + bvec).min()) <= FEASIBILITY_TOL and not (
            dwa_ok and cost_before < fun(zw)[0]
        ):
            start, kind = zw, "warm"
    if kind == "dwa" and not dwa_ok:
        clamped = m._clamp(p, z_dwa)
        if clamped is not None:
            start, kind = clamped, "dwa_clamped"
    core_cost, kkt, multipliers, costs = None, math.nan, None, ()
    if c.solver is tn.MPCSolver.SQP:
        z, core_cost, status, nit, nfev, kkt, multipliers, cl, _ = core.solve_sqp(
            A, bvec, start, c.kkt_tol, c.maxiter, c.sqp_qp
        )
        costs, ok, message = tuple(cl), status in m._CORE_ACCEPTED, m._SQP_MESSAGES[status]
    elif c.solver is tn.MPCSolver.CORE:
        z, core_cost, status, nfev = core.solve(
            A, bvec, start, p._h.L, c.ftol, m.CORE_EVALUATIONS_PER_ITERATION * c.maxiter
        )
        nit, ok, message = nfev, status in m._CORE_ACCEPTED, m._CORE_MESSAGES[status]
    else:
        fun_y, constraint, to_z = p.scaled(start)
        res = m.minimize(
            fun_y,
            np.zeros(len(start)),
            jac=True,
            method="SLSQP",
            constraints=(constraint,),
            options={"ftol": c.ftol, "maxiter": c.maxiter},
        )
        z = to_z(np.asarray(res.x, dtype=np.float64))
        nit, status, message = int(res.nit), int(res.status), str(res.message)
        nfev, ok = int(res.nfev), bool(res.success)
    finite_z = bool(np.isfinite(z).all())
    solver_cost = (core_cost if core_cost is not None else fun(z)[0]) if finite_z else math.nan
    reason = None
    if not ok:
        reason = "solver failed"
    elif not solver_cost <= cost_before:
        reason = f"cost {solver_cost:.6g} > DWA cost {cost_before:.6g}"
    else:
        viol = max(0.0, -float((A @ z + bvec).min())) if finite_z else math.inf
        if not viol <= FEASIBILITY_TOL:
            reason = f"constraint violation {viol:.3g}"
    keep = reason is None
    commands = np.asarray(z if keep else z_dwa).reshape(2, p.horizon).T.copy()
    mpc._solution = commands if keep else None
    if not keep:
        message = f"fallback to DWA ({reason}): {message}"
    v, w = float(commands[0, 0]), float(commands[0, 1])
    mpc._previous = (v, w)
    return {
        "v": v,
        "omega": w,
        "success": keep,
        "commands": commands,
        "predicted": mpc._model._inner.rollout(p.state, commands, c.dt),
        "iterations": nit,
        "status": status,
        "message": message,
        "cost_before": cost_before,
        "cost_after": solver_cost if keep else cost_before,
        "fallback": not keep,
        "solver_cost": solver_cost,
        "evaluations": nfev,
        "start": start.reshape(2, p.horizon).T.copy(),
        "start_kind": kind,
        "kkt": kkt,
        "multipliers": multipliers,
        "costs": costs,
    }


def same(a, b) -> bool:
    """Equal to the bit (arrays: dtype, shape and bytes; floats: nan is nan)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if isinstance(a, float) and isinstance(b, float):
        return a.hex() == b.hex() if not (math.isnan(a) and math.isnan(b)) else True
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def random_world(rng, boxes: bool) -> tn.World:
    circles = np.column_stack(
        [rng.uniform(-1, 6, 25), rng.uniform(-1, 6, 25), rng.uniform(0.1, 0.5, 25)]
    )
    circles = circles[np.hypot(circles[:, 0], circles[:, 1]) > circles[:, 2] + 0.5]
    kw = {}
    if boxes:  # rows (xmin, xmax, ymin, ymax), clear of the start
        lo, size = rng.uniform(-1, 5, (6, 2)), rng.uniform(0.2, 0.8, (6, 2))
        box = np.column_stack([lo[:, 0], lo[:, 0] + size[:, 0], lo[:, 1], lo[:, 1] + size[:, 1]])
        kw["boxes"] = box[np.hypot(lo[:, 0], lo[:, 1]) > 0.8]
    return tn.World(circles, bounds=(-2.0, 7.0, -2.0, 7.0), **kw)


CASES = [
    (1, "core"),
    (2, "core"),
    (5, "core"),
    (13, "core"),
    (2, "sqp"),
    (10, "sqp"),
    (30, "sqp"),
    (2, "scipy"),
]


@pytest.mark.parametrize(("horizon", "solver"), CASES)
def test_solve_is_the_former_solve_bit_for_bit(horizon, solver):
    rng = np.random.default_rng(100 * horizon + len(solver))
    cfg = tn.MPCConfig(horizon=horizon, solver=solver)
    new, old = tn.MPCController(cfg), tn.MPCController(cfg)
    dwa = tn.DWAPlanner(tn.DWAConfig(predict_time=max(2.0, 0.1 * horizon)))
    model = tn.UnicycleModel()
    fields = [f.name for f in m.fields(tn.MPCResult)]
    kinds, runs = set(), 6 if solver == "scipy" else 12
    for run in range(runs):
        world = random_world(rng, boxes=run % 3 == 2)
        state = np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi), 0.0, 0.0])
        new.reset()
        old.reset()
        for step in range(15):
            plan = dwa.plan(state, (5.0, 5.0), world)
            disks = None
            if step % 4 == 1:
                disks = np.column_stack(
                    [state[:2] + rng.uniform(-1, 1, (3, 2)), rng.uniform(0.1, 0.3, 3)]
                )
                if step % 8 == 5:
                    disks = np.column_stack([disks, rng.uniform(-1, 1, (3, 2))])
            if step % 5 == 3:  # a remembered command far off, or a warm start far off
                prev = (float(rng.uniform(-1.5, 1.5)), float(rng.uniform(-3, 3)))
                sol = rng.uniform(-1, 1, (horizon, 2)) if rng.random() < 0.5 else None
                for ctl in (new, old):
                    ctl._previous, ctl._solution = prev, sol
            a = new.solve(state, plan.trajectory, plan.v, plan.omega, world, disks=disks)
            b = reference_solve(old, state, plan.trajectory, plan.v, plan.omega, world, disks)
            for f in fields:
                assert same(getattr(a, f), b[f]), (f, getattr(a, f), b[f])
            assert same(new._previous, old._previous)
            assert same(new._solution, old._solution) or new._solution is old._solution is None
            kinds.add(a.start_kind)
            state = model.step(state, (a.v, a.omega), 0.1)
    assert {"warm", "dwa"} <= kinds  # both starts were exercised


@pytest.mark.parametrize("horizon", [1, 2, 7])
def test_problem_pieces_are_the_former(horizon):
    """The core cost's arguments, the offsets ``b`` and the twin's free response, as built
    before, on random problems (with disks and boxes)."""
    rng = np.random.default_rng(horizon)
    cfg = tn.MPCConfig(horizon=horizon)
    ctl = tn.MPCController(cfg)
    h = ctl._h
    for i in range(30):
        world = random_world(rng, boxes=i % 2 == 1)
        state = np.array([*rng.uniform(-1, 1, 2), rng.uniform(-3, 3), *rng.uniform(-1, 1, 2)])
        traj = rng.uniform(-1, 1, (horizon + 3, 5))
        disks = None if i % 3 else rng.uniform(0.1, 1.0, (4, 5))
        prev = (float(rng.uniform(-1, 1)), float(rng.uniform(-2, 2)))
        p = ctl.problem(state, traj, 0.3, 0.1, world, previous=prev, disks=disks)
        core, bvec = reference_core(p)
        assert p.bvec.tobytes() == bvec.tobytes()
        v0, w0, th0 = state[3], state[4], state[2]
        assert p._vfree.tobytes() == (v0 * h.decay_v).tobytes()
        assert p._wfree.tobytes() == (w0 * h.decay_w).tobytes()
        assert p._thfree.tobytes() == (th0 + w0 * h.theta_w).tobytes()
        for _ in range(3):
            z = rng.uniform(-1, 1, 2 * horizon)
            f, g = p.cost_grad(z)
            f0, g0 = core.cost_grad(z)
            assert f.hex() == f0.hex() and g.tobytes() == g0.tobytes()


def test_array_fast_path_answers_as_the_checks():
    """The fast path of the inputs' checks returns what ``float_array`` returns, and leaves
    every non-finite array to it (the same error)."""
    big = np.array([1e308, 1e308, 0.0, 0.0, 0.0])  # finite entries (an infinite sum)
    assert m._array("state", big, (5,)) is not None
    np.testing.assert_array_equal(m._array("state", big, (5,)), big)
    for bad in (np.inf, -np.inf, np.nan):
        for shape in ((5,), (None, 5)):
            arr = np.zeros((5,) if shape == (5,) else (3, 5))
            arr.flat[3] = bad
            with pytest.raises(tn.InvalidInputError) as fast:
                m._array("state", arr, shape)
            with pytest.raises(tn.InvalidInputError) as slow:
                m.float_array("state", arr, shape, m.STATE)
            assert str(fast.value) == str(slow.value)
    for wrong in (np.zeros(4), np.zeros((3, 4)), np.zeros(5, dtype=np.float32), [0.0] * 5):
        shape = (None, 5) if np.ndim(wrong) == 2 else (5,)
        try:
            want = m.float_array("state", wrong, shape, m.STATE)
        except tn.InvalidInputError as exc:
            with pytest.raises(tn.InvalidInputError) as fast:
                m._array("state", wrong, shape)
            assert str(fast.value) == str(exc)
        else:
            np.testing.assert_array_equal(m._array("state", wrong, shape), want)
