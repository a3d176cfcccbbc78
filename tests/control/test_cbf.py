"""The CBF safety filter: its QP answer against KKT and an independent solver, the
barrier constraints against exact geometry, doing nothing when nothing is near, and
keeping a robot driven straight at an obstacle clear of it in the real plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

import trinav as tn
from trinav.control.cbf import SOLVERS, CBFConfig, CBFFilter
from trinav.control.pid import VelocityController, VelocityControllerConfig
from trinav.sim.plant import PlantConfig

ROBOT = tn.Robot()
WORLD = tn.World(
    circles=np.array([[2.0, 0.0, 0.5], [0.0, 2.5, 0.4]]),
    polygons=[tn.box_polygon((-2.0, -1.0), (0.8, 0.6), angle=0.3)],
    walls=np.array([[1.0, -2.0, 3.0, -2.0]]),
    bounds=(-4.0, 5.0, -3.0, 4.0),
)
BOX_A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
BOX_B = np.array([ROBOT.v_max, -ROBOT.v_min, ROBOT.omega_max, ROBOT.omega_max])


def _near_states(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """States close to the first circle, heading roughly at it, moving."""
    out = []
    for _ in range(n):
        gap = rng.uniform(0.0, 0.2)
        ang = rng.uniform(-1.0, 1.0)
        cx, cy, r = WORLD.circles[0]
        d = r + ROBOT.radius + 0.25 + gap  # h = gap when heading at it
        x, y = cx - d * math.cos(ang), cy - d * math.sin(ang)
        th = ang + rng.uniform(-0.4, 0.4)
        out.append(np.array([x, y, th, rng.uniform(0.2, 0.6), rng.uniform(-0.5, 0.5)]))
    return out


def _slsqp(con, u_ref, w):
    """The same QP by SciPy's SLSQP, from the box's centre."""
    cons = [{"type": "ineq", "fun": lambda u: con.G @ u - con.b, "jac": lambda u: con.G}]
    cons.append({"type": "ineq", "fun": lambda u: BOX_B - BOX_A @ u, "jac": lambda u: -BOX_A})
    res = minimize(
        lambda u: float(w @ (u - u_ref) ** 2),
        np.array([0.3, 0.0]),
        jac=lambda u: 2.0 * w * (u - u_ref),
        constraints=cons,
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert res.success, res.message
    return res.x


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("lag", [True, False])
def test_kkt_and_independent_solve(lag, solver):
    rng = np.random.default_rng(7)
    f = CBFFilter(CBFConfig(lag=lag, solver=solver), robot=ROBOT)
    w = f.weights
    disks = np.array([[2.0, 1.5, 0.1, 0.0, -0.2], [3.3, -0.6, 0.1, 0.0, 0.0]])
    solved = 0
    for s in _near_states(rng, 200):
        u_ref = np.array([ROBOT.v_max, rng.uniform(-0.3, 0.3)])
        out = f.filter(s, u_ref, WORLD, disks)
        con = f.constraints(s, WORLD, disks)
        if not out.intervened:
            assert (con.G @ u_ref >= con.b - 1e-12).all()
            continue
        if not out.feasible:
            continue
        solved += 1
        u = np.array([out.v, out.omega])
        lam, mu = out.multipliers, out.box_multipliers
        # Primal and dual feasibility.
        assert (con.G @ u - con.b >= -1e-6).all()
        assert (BOX_B - BOX_A @ u >= -1e-6).all()
        assert (lam >= -1e-6).all() and (mu >= -1e-6).all()
        # Stationarity of 0.5 u'Pu + q'u - lam'(Gu - b) + mu'(A u - c).
        grad = 2.0 * w * (u - u_ref) - con.G.T @ lam + BOX_A.T @ mu
        assert np.abs(grad).max() < 1e-6
        # Complementarity.
        assert np.abs(lam * (con.G @ u - con.b)).max() < 1e-6
        assert np.abs(mu * (BOX_B - BOX_A @ u)).max() < 1e-6
        # The same answer as an independent solver.
        assert np.allclose(u, _slsqp(con, u_ref, w), atol=1e-5)
    assert solved >= 20  # the cases drive the filter into its constraints


@pytest.mark.parametrize("solver", SOLVERS)
def test_brute_force_grid(solver):
    """The QP's minimum against a fine grid over the box (the grid never does better)."""
    f = CBFFilter(CBFConfig(solver=solver), robot=ROBOT)
    s = np.array([0.85, 0.05, 0.1, 0.5, 0.0])
    u_ref = np.array([0.8, 0.0])
    out = f.filter(s, u_ref, WORLD)
    con = f.constraints(s, WORLD)
    assert out.intervened and out.feasible
    vs, ws = np.meshgrid(
        np.linspace(ROBOT.v_min, ROBOT.v_max, 801),
        np.linspace(-ROBOT.omega_max, ROBOT.omega_max, 801),
    )
    grid = np.column_stack([vs.ravel(), ws.ravel()])
    ok = (grid @ con.G.T >= con.b).all(axis=1)
    cost = ((grid - u_ref) ** 2 * f.weights).sum(axis=1)
    best = cost[ok].min()
    got = float((f.weights * (np.array([out.v, out.omega]) - u_ref) ** 2).sum())
    assert got <= best + 1e-9
    assert best <= got + 1e-3  # and the grid comes close to it


def test_unchanged_far_from_obstacles():
    f = CBFFilter(robot=ROBOT)
    rng = np.random.default_rng(3)
    open_world = tn.World(circles=np.array([[20.0, 20.0, 0.5]]), bounds=(-30, 30, -30, 30))
    for _ in range(50):
        s = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-3, 3), rng.uniform(-0.2, 0.8), 0.0])
        u = np.array([rng.uniform(ROBOT.v_min, ROBOT.v_max), rng.uniform(-1.2, 1.2)])
        out = f.filter(s, u, open_world, np.array([[10.0, 10.0, 0.3, 0.0, 0.0]]))
        assert not out.intervened
        assert (out.v, out.omega) == (u[0], u[1])
        assert out.active == ()


def test_linearised_barrier_is_conservative():
    """Where the linearised constraint holds, the exact one-step barrier holds too, for
    the model's next state and exact geometry (the world's distance, disks' centres)."""
    rng = np.random.default_rng(11)
    cfg = CBFConfig()
    f = CBFFilter(cfg, robot=ROBOT)
    disk = np.array([[1.0, 1.2, 0.2, 0.1, -0.3]])
    R = ROBOT.radius + cfg.lookahead + cfg.margin
    model = tn.UnicycleModel(tau_v=ROBOT.tau_v, tau_omega=ROBOT.tau_omega)
    checked = 0
    for s in _near_states(rng, 40):
        con = f.constraints(s, WORLD, disk)
        for _ in range(20):
            u = np.array([rng.uniform(ROBOT.v_min, ROBOT.v_max), rng.uniform(-1.2, 1.2)])
            if not (con.G @ u >= con.b).all():
                continue
            nxt = model.rollout(s, u[None, :], dt=cfg.dt)[-1]

            def look(z):
                return z[:2] + cfg.lookahead * np.array([math.cos(z[2]), math.sin(z[2])])

            for lab, h in zip(con.labels, con.h):
                if lab.startswith("disk"):
                    c0, c1 = disk[0, :2], disk[0, :2] + disk[0, 3:5] * cfg.dt
                    h1 = np.hypot(*(look(nxt) - c1)) - disk[0, 2] - R
                    h0 = np.hypot(*(look(s) - c0)) - disk[0, 2] - R
                    assert math.isclose(h0, h, abs_tol=1e-12)
                    assert h1 >= (1 - cfg.gamma) * h0 - 1e-12
                elif lab == "circle":
                    h1 = WORLD.distance(look(nxt)) - R
                    assert h1 >= (1 - cfg.gamma) * h - 1e-12
                    checked += 1
    assert checked > 50


@settings(max_examples=200, deadline=None)
@given(
    x=st.floats(-1.5, 1.5),
    y=st.floats(-1.5, 1.5),
    th=st.floats(-math.pi, math.pi),
    v=st.floats(ROBOT.v_min, ROBOT.v_max),
    om=st.floats(-1.2, 1.2),
    uv=st.floats(-2.0, 2.0),
    uw=st.floats(-3.0, 3.0),
    dx=st.floats(-1.0, 1.0),
    dy=st.floats(-1.0, 1.0),
    vx=st.floats(-0.5, 0.5),
)
def test_filtered_command_meets_every_constraint(x, y, th, v, om, uv, uw, dx, dy, vx):
    f = CBFFilter(robot=ROBOT)  # the default solver
    s = np.array([x, y, th, v, om])
    disks = np.array([[x + 0.6 + dx, y + dy, 0.1, vx, 0.0], [1.5, 1.0, 0.2, 0.0, 0.0]])
    out = f.filter(s, (uv, uw), WORLD, disks)
    u = np.array([out.v, out.omega])
    assert (BOX_A @ u <= BOX_B + 1e-7).all()
    con = f.constraints(s, WORLD, disks)
    if out.feasible:
        assert (con.G @ u >= con.b - 1e-7).all()
    assert out.intervened == bool(np.abs(u - (uv, uw)).max() > 1e-9)


@pytest.mark.parametrize(
    "bad",
    [
        {"gamma": 0.0},
        {"gamma": 1.5},
        {"lookahead": 0.0},
        {"margin": -0.1},
        {"weight_v": math.nan},
        {"dt": -1.0},
        {"lag": "yes"},
        {"solver": "cvxpy"},
    ],
)
def test_bad_config(bad):
    with pytest.raises(tn.InvalidInputError):
        CBFConfig(**bad)


def test_bad_input():
    f = CBFFilter(robot=ROBOT)
    with pytest.raises(tn.InvalidInputError, match="state"):
        f.filter([0, 0, math.nan, 0, 0], (0.5, 0.0), WORLD)
    with pytest.raises(tn.InvalidInputError, match="command"):
        f.filter([0, 0, 0, 0, 0], (0.5,), WORLD)
    with pytest.raises(tn.InvalidInputError, match="disks"):
        f.filter([0, 0, 0, 0, 0], (0.5, 0.0), WORLD, np.ones((2, 4)))


def _drive(filtered: bool, world: tn.World, steps: int = 400):
    """A robot in the real plant and PID loops, commanded straight ahead at full speed
    (a planner that does not see the obstacle), with or without the filter."""
    dt = 0.02
    plant = PlantConfig().build(robot=ROBOT, world=world, seed=0)
    state = plant.reset(np.array([0.0, 0.0, 0.0, 0.0, 0.0]))
    pid = VelocityController(VelocityControllerConfig(dt=dt), robot=ROBOT)
    f = CBFFilter(CBFConfig(dt=dt), robot=ROBOT)
    states = [state]
    for _ in range(steps):
        cmd = (ROBOT.v_max, 0.05)
        if filtered:
            out = f.filter(state, cmd, world)
            cmd = (out.v, out.omega)
        state = plant.step(pid.step(cmd, (state[3], state[4])), dt, world)
        states.append(state)
        if plant.collided:
            break
    return np.array(states), plant.collided


def test_straight_into_an_obstacle_the_planner_missed():
    world = tn.World(circles=np.array([[3.0, 0.1, 0.5]]), bounds=(-2.0, 8.0, -3.0, 3.0))
    _, collided = _drive(False, world)
    assert collided
    states, collided = _drive(True, world)
    assert not collided
    # Exact geometry, outside the stack: the robot's disk never overlaps the circle.
    gap = np.hypot(states[:, 0] - 3.0, states[:, 1] - 0.1) - 0.5 - ROBOT.radius
    assert gap.min() >= 0.0
    assert states[-1, 0] > 1.5  # it drove up to the obstacle, not stopped at the start


@pytest.mark.parametrize("solver", SOLVERS)
def test_too_late_returns_the_least_violation(solver):
    """At full speed just short of a circle no command meets the barrier: the answer is
    in the box, says so, and violates the rows no more than any command of a grid."""
    f = CBFFilter(CBFConfig(solver=solver), robot=ROBOT)
    s = np.array([0.9, 0.0, 0.0, 0.8, 0.0])  # look-ahead disk 0.05 m from the circle
    out = f.filter(s, (0.8, 0.0), WORLD)
    con = f.constraints(s, WORLD)
    assert not out.feasible and out.intervened
    u = np.array([out.v, out.omega])
    assert (BOX_A @ u <= BOX_B + 1e-7).all()
    vs, ws = np.meshgrid(np.linspace(ROBOT.v_min, ROBOT.v_max, 201), np.linspace(-1.2, 1.2, 201))
    grid = np.column_stack([vs.ravel(), ws.ravel()])
    worst = (con.b[None, :] - grid @ con.G.T).max(axis=1)
    assert float((con.b - con.G @ u).max()) <= worst.min() + 1e-6
