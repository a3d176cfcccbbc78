"""tn.UnicycleModel and tn.wrap_angle: the lagged unicycle model, checked
against an independent NumPy integration, closed forms, and between the two backends."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import trinav as tn
from trinav import _core

PI = math.pi
BACKENDS = ("rust", "python")


# --- an independent NumPy model ------------------------------------------------------------------


def np_wrap(a):
    """(-pi, pi]: identity inside, ``pi - ((pi - a) mod 2 pi)`` outside.

    Wrapping is only defined up to rounding; different formulas differ by an ulp of ``a``,
    and with large ``omega * dt`` those differences accumulate in theta and then in x, y
    (through ``v dt``) beyond 1e-12. So this uses the same formula as the core.
    """
    a = np.asarray(a, dtype=float)
    inside = (a > -PI) & (a <= PI)
    return np.where(inside, a, PI - np.mod(PI - a, 2 * PI))


def np_rollout_batch(states, commands, dt, tau_v, tau_omega):
    """The model, vectorised over sequences: states (m, 5), commands (m, n, 2)."""
    states = np.asarray(states, float)
    commands = np.asarray(commands, float)
    m, n = commands.shape[:2]
    out = np.empty((m, n + 1, 5))
    out[:, 0] = states
    x, y, th, v, w = (states[:, i].copy() for i in range(5))
    for k in range(n):
        v = v + (commands[:, k, 0] - v) / tau_v * dt
        w = w + (commands[:, k, 1] - w) / tau_omega * dt
        x = x + v * np.cos(th) * dt
        y = y + v * np.sin(th) * dt
        th = np_wrap(th + w * dt)
        out[:, k + 1] = np.column_stack([x, y, th, v, w])
    return out


def angle_gap(a, b):
    """|a - b| modulo 2 pi."""
    return np.abs(np_wrap(np.asarray(a) - np.asarray(b)))


def assert_states_close(got, want, tol=1e-12):
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape
    for i in (0, 1, 3, 4):
        np.testing.assert_allclose(got[..., i], want[..., i], rtol=tol, atol=tol)
    assert angle_gap(got[..., 2], want[..., 2]).max(initial=0.0) <= tol


# --- strategies ----------------------------------------------------------------------------------


@st.composite
def model_cases(draw, max_steps=30, batch=None, huge_theta=False, max_dt=math.inf):
    """Models, start states, command sequences and stable time steps.

    Every stable dt (up to 2 min(tau), where the lags oscillate) is drawn unless `max_dt`
    caps it: with steps of seconds and omega * dt of tens of radians a rounding difference
    of one ulp in theta grows past 1e-12 in x, y within a few steps, so comparisons with an
    independently rounded model use realistic steps (dt <= 0.2 s, still up to 2 tau for
    fast lags).
    """
    tau_v = draw(st.floats(0.02, 1.0))
    tau_omega = draw(st.floats(0.02, 1.0))
    dt = draw(st.floats(0.001, 0.999)) * min(max_dt, 2.0 * min(tau_v, tau_omega))
    m = batch if batch is not None else draw(st.integers(1, 9))
    n = draw(st.integers(1, max_steps))
    state = st.tuples(
        st.floats(-100, 100),
        st.floats(-100, 100),
        st.floats(-10, 10) | st.floats(-1e12, 1e12) if huge_theta else st.floats(-10, 10),
        st.floats(-3, 3),
        st.floats(-6, 6),
    )
    states = np.array(draw(st.lists(state, min_size=m, max_size=m)), float)
    cmd = st.tuples(st.floats(-3, 3), st.floats(-8, 8))
    commands = np.array(
        draw(st.lists(st.lists(cmd, min_size=n, max_size=n), min_size=m, max_size=m)), float
    )
    return tn.UnicycleModel(tau_v, tau_omega), states, commands, dt


# --- the update equations ------------------------------------------------------------------------


@settings(max_examples=250, deadline=None)
@given(model_cases(batch=1, max_dt=0.2))
def test_rollout_matches_numpy_model(case):
    model, states, commands, dt = case
    want = np_rollout_batch(states, commands, dt, model.tau_v, model.tau_omega)[0]
    for backend in BACKENDS:
        traj = model.rollout(states[0], commands[0], dt, backend=backend)
        assert traj.shape == (commands.shape[1] + 1, 5) and traj.dtype == np.float64
        np.testing.assert_array_equal(traj[0], states[0])  # the first row is the state itself
        assert_states_close(traj, want)


@settings(max_examples=200, deadline=None)
@given(model_cases(huge_theta=True))
def test_rust_and_python_backends_agree(case):
    # (Unwrapped start headings up to 1e12 rad: the two backends wrap with the same formula.)
    model, states, commands, dt = case
    rust = model.rollout_batch(states, commands, dt, backend="rust")
    python = model.rollout_batch(states, commands, dt, backend="python")
    assert rust.shape == python.shape == (len(states), commands.shape[1] + 1, 5)
    assert_states_close(rust, python)
    for k in range(len(states)):
        assert_states_close(
            model.rollout(states[k], commands[k], dt, backend="rust"),
            model.rollout(states[k], commands[k], dt, backend="python"),
        )


@settings(max_examples=100, deadline=None)
@given(model_cases())
def test_batch_equals_single_rollouts(case):
    model, states, commands, dt = case
    for backend in BACKENDS:
        batch = model.rollout_batch(states, commands, dt, backend=backend)
        shared = model.rollout_batch(states[0], commands, dt, backend=backend)
        for k in range(len(states)):
            np.testing.assert_array_equal(
                batch[k], model.rollout(states[k], commands[k], dt, backend=backend)
            )
            np.testing.assert_array_equal(
                shared[k], model.rollout(states[0], commands[k], dt, backend=backend)
            )


@settings(max_examples=100, deadline=None)
@given(model_cases(max_steps=5, batch=1, max_dt=0.2))
def test_step_is_one_rollout_step(case):
    model, states, commands, dt = case
    s, u = states[0], commands[0, 0]
    for backend in BACKENDS:
        nxt = model.step(s, u, dt, backend=backend)
        assert nxt.shape == (5,)
        np.testing.assert_array_equal(nxt, model.rollout(s, u[None], dt, backend=backend)[1])
    want = np_rollout_batch(states[:1], commands[:1, :1], dt, model.tau_v, model.tau_omega)
    assert_states_close(model.step(s, u, dt), want[0, 1])


def test_hand_computed_step():
    model = tn.UnicycleModel(tau_v=0.2, tau_omega=0.1)
    s = np.array([1.0, 2.0, PI / 2, 0.5, 0.0])
    nxt = model.step(s, [1.5, 2.0], 0.05)
    v = 0.5 + (1.5 - 0.5) / 0.2 * 0.05  # 0.75
    w = 0.0 + 2.0 / 0.1 * 0.05  # 1.0
    np.testing.assert_allclose(
        nxt,
        [1.0 + v * math.cos(PI / 2) * 0.05, 2.0 + v * 0.05, PI / 2 + w * 0.05, v, w],
        atol=1e-15,
    )
    assert v == 0.75 and w == 1.0


# --- closed forms --------------------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.floats(0.02, 1.0),
    st.floats(0.02, 1.0),
    st.floats(0.001, 0.999),
    st.integers(1, 60),
)
def test_velocity_lag_closed_form(v0, v_cmd, tau_v, tau_omega, frac, n):
    model = tn.UnicycleModel(tau_v, tau_omega)
    dt = frac * 2.0 * min(tau_v, tau_omega)
    state = np.array([0.0, 0.0, 0.3, v0, -v0])
    commands = np.tile([v_cmd, -v_cmd], (n, 1))
    k = np.arange(n + 1)
    scale = max(1.0, abs(v0), abs(v_cmd))
    for backend in BACKENDS:
        traj = model.rollout(state, commands, dt, backend=backend)
        np.testing.assert_allclose(
            traj[:, 3], v_cmd + (v0 - v_cmd) * (1 - dt / tau_v) ** k, rtol=0, atol=1e-12 * scale
        )
        np.testing.assert_allclose(
            traj[:, 4],
            -v_cmd + (-v0 + v_cmd) * (1 - dt / tau_omega) ** k,
            rtol=0,
            atol=1e-12 * scale,
        )


def test_velocity_converges_and_straight_line():
    model = tn.UnicycleModel()
    traj = model.rollout(np.zeros(5), np.tile([1.0, 0.0], (300, 1)), 0.01)
    assert traj[-1, 3] == pytest.approx(1.0, abs=1e-6)
    assert (traj[:, 1] == 0).all() and (traj[:, 2] == 0).all()
    assert np.all(np.diff(traj[:, 0]) > 0)
    # Distance covered lags the command by about tau_v * v_cmd.
    assert traj[-1, 0] == pytest.approx(3.0 - 0.2, abs=0.02)


def fit_circle(xy):
    """Algebraic (Kasa) least-squares circle: centre, radius."""
    x, y = xy[:, 0], xy[:, 1]
    a = np.column_stack([x, y, np.ones_like(x)])
    b = -(x**2 + y**2)
    (d, e, f), *_ = np.linalg.lstsq(a, b, rcond=None)
    c = np.array([-d / 2, -e / 2])
    return c, math.sqrt(c @ c - f)


@settings(max_examples=25, deadline=None)
@given(
    st.floats(0.1, 2.0),
    st.floats(0.5, 3.0),
    st.sampled_from([1.0, -1.0]),
    st.floats(-PI, PI),
    st.sampled_from(BACKENDS),
)
def test_constant_command_traces_a_circle(v, w_abs, sign, theta0, backend):
    w, dt = sign * w_abs, 1e-3
    model = tn.UnicycleModel()
    n = int(math.ceil(2 * PI / (w_abs * dt))) + 10
    state = np.array([1.0, -2.0, theta0, v, w])  # already at steady state
    traj = model.rollout(state, np.tile([v, w], (n, 1)), dt, backend=backend)
    assert np.all(traj[:, 3] == v) and np.all(traj[:, 4] == w)
    centre, radius = fit_circle(traj[:, :2])
    # The discrete polygon is inscribed in a circle of radius v dt / (2 sin(w dt / 2)) ...
    exact = v * dt / (2 * math.sin(w_abs * dt / 2))
    assert radius == pytest.approx(exact, rel=1e-9)
    np.testing.assert_allclose(np.hypot(*(traj[:, :2] - centre).T), exact, rtol=1e-8)
    # ... which tends to v / omega, the centre on the left of the heading for omega > 0.
    assert radius == pytest.approx(v / w_abs, rel=1e-3)
    left = np.array([-math.sin(theta0), math.cos(theta0)]) * sign
    np.testing.assert_allclose(centre, traj[0, :2] + left * v / w_abs, atol=1e-2 * v / w_abs)


def test_circle_reached_from_rest():
    model = tn.UnicycleModel()
    dt, v, w = 0.002, 0.8, 1.6
    traj = model.rollout(np.zeros(5), np.tile([v, w], (6000, 1)), dt)
    tail = traj[2000:]  # after 4 s, i.e. 20 time constants
    _, radius = fit_circle(tail[:, :2])
    assert radius == pytest.approx(v / w, rel=2e-3)


@pytest.mark.parametrize("seed", range(5))
def test_theta_stays_wrapped(seed):
    rng = np.random.default_rng(seed)
    model = tn.UnicycleModel(0.2, 0.1)
    m, n = 20, 200
    states = np.column_stack(
        [rng.normal(size=(m, 2)), rng.uniform(-20, 20, m), rng.normal(size=m), rng.normal(size=m)]
    )
    commands = np.column_stack([rng.uniform(-2, 2, m * n), rng.uniform(-30, 30, m * n)])
    commands = commands.reshape(m, n, 2)
    for backend in BACKENDS:
        traj = model.rollout_batch(states, commands, 0.15, backend=backend)
        np.testing.assert_array_equal(traj[:, 0], states)  # row 0 is not wrapped
        th = traj[:, 1:, 2]
        assert np.all(th > -PI) and np.all(th <= PI)
        # theta advances by omega * dt modulo 2 pi
        gap = angle_gap(traj[:, 1:, 2] - traj[:, :-1, 2], traj[:, 1:, 4] * 0.15)
        assert gap.max() < 1e-12


def test_degenerate_lengths():
    model = tn.UnicycleModel()
    s = np.array([1.0, 2.0, 3.0, 0.1, 0.2])
    for backend in BACKENDS:
        np.testing.assert_array_equal(
            model.rollout(s, np.zeros((0, 2)), 0.1, backend=backend), s[None]
        )
        out = model.rollout_batch(s, np.zeros((3, 0, 2)), 0.1, backend=backend)
        assert out.shape == (3, 1, 5)
        np.testing.assert_array_equal(out[:, 0], np.tile(s, (3, 1)))
        assert model.rollout_batch(s, np.zeros((0, 4, 2)), 0.1, backend=backend).shape == (
            0,
            5,
            5,
        )


def test_inputs_are_not_modified_and_lists_work():
    model = tn.UnicycleModel()
    s = np.array([0.0, 0.0, 3.0, 1.0, 2.0])
    u = np.array([[1.0, 5.0]] * 4)
    before = (s.copy(), u.copy())
    a = model.rollout(s, u, 0.1)
    np.testing.assert_array_equal(s, before[0])
    np.testing.assert_array_equal(u, before[1])
    assert s.flags.writeable and u.flags.writeable
    np.testing.assert_array_equal(model.rollout(s.tolist(), u.tolist(), 0.1), a)
    np.testing.assert_array_equal(model.rollout(s, u.astype(np.float32), 0.1), a)
    np.testing.assert_array_equal(model.rollout([0, 0, 3, 1, 2], u, 0.1), a)
    assert model.tau_v == 0.2 and model.tau_omega == 0.1
    assert "tau_v=0.2" in repr(model)


# --- wrap_angle ----------------------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e4, 1e4))
def test_wrap_angle_properties(a):
    w = tn.wrap_angle(a)
    assert -PI < w <= PI
    assert tn.wrap_angle(w) == w
    turns = (a - w) / (2 * PI)
    assert abs(turns - round(turns)) < 1e-9
    if -PI < a <= PI:
        assert w == a


def test_wrap_angle_values():
    assert tn.wrap_angle(PI) == PI
    assert tn.wrap_angle(-PI) == PI
    assert tn.wrap_angle(3 * PI) == pytest.approx(PI)
    assert tn.wrap_angle(1.5 * PI) == pytest.approx(-0.5 * PI)
    assert tn.wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * PI)
    assert tn.wrap_angle(0.0) == 0.0
    assert tn.wrap_angle(2 * PI) == pytest.approx(0.0, abs=1e-15)


# --- bad input -----------------------------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    ("taus", "dt"),
    [
        ((0.2, 0.1), 0.2),
        ((0.2, 0.1), 1.0),
        ((0.2, 0.1), 0.25),
        ((0.3, 0.05), 0.1),
        ((0.04, 0.5), 0.08),
    ],
)
def test_unstable_dt_rejected(backend, taus, dt):
    model = tn.UnicycleModel(*taus)
    with pytest.raises(tn.InvalidInputError) as info:
        model.rollout(np.zeros(5), np.zeros((3, 2)), dt, backend=backend)
    msg = str(info.value)
    assert "dt" in msg and str(dt) in msg and str(2 * min(taus)) in msg
    with pytest.raises(tn.InvalidInputError):
        model.rollout_batch(np.zeros(5), np.zeros((2, 3, 2)), dt, backend=backend)
    with pytest.raises(tn.InvalidInputError):
        model.step(np.zeros(5), np.zeros(2), dt, backend=backend)
    # Just below the limit is fine.
    ok = model.rollout(np.zeros(5), np.ones((3, 2)), 0.999 * 2 * min(taus), backend=backend)
    assert np.isfinite(ok).all()


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("dt", [0.0, -0.01, math.nan, math.inf, -math.inf, "fast", None])
def test_bad_dt_rejected(backend, dt):
    model = tn.UnicycleModel()
    with pytest.raises(tn.InvalidInputError) as info:
        model.rollout(np.zeros(5), np.zeros((3, 2)), dt, backend=backend)
    assert "dt" in str(info.value)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("component", range(5))
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_state_rejected(backend, component, bad):
    model = tn.UnicycleModel()
    s = np.zeros(5)
    s[component] = bad
    with pytest.raises(tn.InvalidInputError) as info:
        model.rollout(s, np.zeros((2, 2)), 0.05, backend=backend)
    assert "state" in str(info.value)
    states = np.zeros((3, 5))
    states[1, component] = bad
    with pytest.raises(tn.InvalidInputError) as info:
        model.rollout_batch(states, np.zeros((3, 2, 2)), 0.05, backend=backend)
    assert "state" in str(info.value)


@pytest.mark.parametrize("component", list(enumerate(["x", "y", "theta", "v", "omega"])))
def test_core_names_the_bad_state_component(component):
    i, name = component
    s = np.zeros(5)
    s[i] = math.nan
    with pytest.raises(tn.InvalidInputError) as info:
        _core.UnicycleModel(0.2, 0.1).rollout(s, np.zeros((2, 2)), 0.05)
    assert f"state {name} " in str(info.value)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_commands_rejected(backend, bad):
    model = tn.UnicycleModel()
    u = np.zeros((4, 2))
    u[2, 1] = bad
    with pytest.raises(tn.InvalidInputError) as info:
        model.rollout(np.zeros(5), u, 0.05, backend=backend)
    assert "commands" in str(info.value) and "(2, 1)" in str(info.value)
    with pytest.raises(tn.InvalidInputError):
        model.rollout_batch(np.zeros(5), u[None], 0.05, backend=backend)
    with pytest.raises(tn.InvalidInputError):
        model.step(np.zeros(5), u[2], 0.05, backend=backend)


@pytest.mark.parametrize("backend", BACKENDS)
def test_wrong_shapes_rejected(backend):
    model = tn.UnicycleModel()
    good_u = np.zeros((3, 2))
    for s in (np.zeros(4), np.zeros(6), np.zeros((1, 5)), np.zeros(0), 0.0):
        with pytest.raises(tn.InvalidInputError) as info:
            model.rollout(s, good_u, 0.05, backend=backend)
        assert "state" in str(info.value)
    for u in (np.zeros((3, 3)), np.zeros(2), np.zeros((1, 3, 2)), [[1.0, 2.0], [3.0]]):
        with pytest.raises(tn.InvalidInputError) as info:
            model.rollout(np.zeros(5), u, 0.05, backend=backend)
        assert "commands" in str(info.value)
    with pytest.raises(tn.InvalidInputError):
        model.step(np.zeros(5), np.zeros(3), 0.05, backend=backend)
    # Batches: commands must be (m, n, 2), states (5,) or (m, 5).
    for u in (np.zeros((3, 2)), np.zeros((2, 3, 3))):
        with pytest.raises(tn.InvalidInputError) as info:
            model.rollout_batch(np.zeros(5), u, 0.05, backend=backend)
        assert "commands" in str(info.value)
    for s in (np.zeros((3, 5)), np.zeros((2, 4)), np.zeros((2, 5, 1))):
        with pytest.raises(tn.InvalidInputError) as info:
            model.rollout_batch(s, np.zeros((2, 3, 2)), 0.05, backend=backend)
        assert "states" in str(info.value)
    with pytest.raises(tn.InvalidInputError):
        model.rollout(np.array(["a"] * 5), good_u, 0.05, backend=backend)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"tau_v": 0.0}, "tau_v"),
        ({"tau_v": -0.1}, "tau_v"),
        ({"tau_v": math.nan}, "tau_v"),
        ({"tau_v": math.inf}, "tau_v"),
        ({"tau_omega": 0.0}, "tau_omega"),
        ({"tau_omega": -1.0}, "tau_omega"),
        ({"tau_omega": "slow"}, "tau_omega"),
    ],
)
def test_bad_time_constants_rejected(kwargs, name):
    with pytest.raises(tn.InvalidInputError) as info:
        tn.UnicycleModel(**kwargs)
    assert name in str(info.value)
    args = {"tau_v": 0.2, "tau_omega": 0.1, **kwargs}
    if isinstance(args[name], float):  # the core itself checks too
        with pytest.raises(tn.InvalidInputError) as info:
            _core.UnicycleModel(args["tau_v"], args["tau_omega"])
        assert name in str(info.value)


def test_bad_backend_rejected():
    with pytest.raises(tn.InvalidInputError) as info:
        tn.UnicycleModel().rollout(np.zeros(5), np.zeros((1, 2)), 0.05, backend="gpu")
    assert "gpu" in str(info.value)
