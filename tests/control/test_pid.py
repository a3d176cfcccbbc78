"""tn.PID and tn.VelocityController: step tracking on the simulated plant, output bounds under
arbitrary inputs, anti-windup against plain integration, the setpoint and derivative filters
against closed forms and scipy's lfilter, feedforward, reset, and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import lfilter

import trinav as tn
from trinav.control.pid import matched_setpoint_alpha

DT = 0.02


def closed_loop(setpoints, controller=None, plant=None, seconds=2.0):
    """Run the controller on the plant at 50 Hz; `setpoints` is a pair or a function of
    time. Returns times (n,), plant states (n, 5) after each step and motor signals (n, 2)."""
    plant = plant if plant is not None else tn.DifferentialDrive()
    controller = controller if controller is not None else tn.VelocityController()
    sp = setpoints if callable(setpoints) else (lambda _t: setpoints)
    state = plant.state
    times, states, signals = [], [], []
    for k in range(round(seconds / DT)):
        u = controller.step(sp(k * DT), (state[3], state[4]))
        state = plant.step(u, DT)
        times.append((k + 1) * DT)
        states.append(state)
        signals.append(u)
    return np.array(times), np.array(states), np.array(signals)


def settling_time(t, y, target, tol=0.05):
    """First time after which |y - target| stays within tol * |target|."""
    outside = np.flatnonzero(np.abs(y - target) > tol * abs(target))
    if len(outside) == 0:
        return 0.0
    if outside[-1] == len(y) - 1:
        return math.inf
    return float(t[outside[-1] + 1])


# --- tracking on the plant ---------------------------------------------------------------------


def test_linear_step_settles():
    t, s, u = closed_loop((0.5, 0.0))
    ts = settling_time(t, s[:, 3], 0.5)
    assert 0.1 < ts < 1.0, ts  # ~0.4 s with the defaults; not instantaneous (smoothing)
    assert s[:, 3].max() < 0.5 * 1.05  # no overshoot beyond the band
    assert abs(s[-1, 3] - 0.5) < 1e-3
    np.testing.assert_allclose(s[:, 4], 0.0, atol=1e-12)
    # Feedforward: the steady motor signal is setpoint / top speed.
    assert u[-1, 0] == pytest.approx(0.5 / tn.Robot().top_speed, abs=2e-3)


def test_angular_step_settles():
    t, s, u = closed_loop((0.0, 1.0))
    ts = settling_time(t, s[:, 4], 1.0)
    assert 0.05 < ts < 0.5, ts  # ~0.2 s
    assert s[:, 4].max() < 1.05
    assert abs(s[-1, 4] - 1.0) < 1e-3
    assert u[-1, 1] == pytest.approx(1.0 / tn.Robot().top_turn_rate, abs=2e-3)


def test_combined_steps_and_reversal():
    def sp(t):
        return (0.6, 0.8) if t < 1.5 else (-0.3, -1.2)

    t, s, _ = closed_loop(sp, seconds=3.0)
    after = t > 1.5
    ts_v = settling_time(t[after] - 1.5, s[after, 3], -0.3)
    ts_w = settling_time(t[after] - 1.5, s[after, 4], -1.2)
    assert ts_v < 1.0 and ts_w < 0.5, (ts_v, ts_w)
    assert settling_time(t[~after], s[~after, 3], 0.6) < 1.0


def test_closed_loop_resembles_the_planner_model():
    """The default smoothing makes the loops respond roughly like UnicycleModel's lags."""
    t, s, _ = closed_loop((0.5, 1.0), seconds=1.0)
    t63_v = float(np.interp(0.632, s[:, 3] / 0.5, t))
    t63_w = float(np.interp(0.632, s[:, 4] / 1.0, t))
    assert 0.13 < t63_v < 0.23, t63_v  # model: tau_v = 0.2 s
    assert 0.06 < t63_w < 0.12, t63_w  # model: tau_omega = 0.1 s
    ref = tn.UnicycleModel().rollout(np.zeros(5), np.tile((0.5, 1.0), (len(t), 1)), DT)[1:]
    assert np.sqrt(np.mean((s[:, 3] - ref[:, 3]) ** 2)) < 0.03  # m/s, for a 0.5 m/s step
    assert np.sqrt(np.mean((s[:, 4] - ref[:, 4]) ** 2)) < 0.06  # rad/s, for 1 rad/s


def test_feedback_removes_slip_error():
    """With 20 % random slip, feedforward alone is ~5 % slow; the PI removes the bias."""
    noisy = tn.PlantConfig(slip_fraction=0.2, velocity_noise_std=0.01)
    ff_only = tn.VelocityControllerConfig(
        linear=tn.LoopGains(kp=0.0, ki=0.0), angular=tn.LoopGains(kp=0.0, ki=0.0)
    )
    _, s_ff, _ = closed_loop(
        (0.5, 0.5), tn.VelocityController(ff_only), tn.DifferentialDrive(noisy, seed=5), 4.0
    )
    _, s_pi, _ = closed_loop((0.5, 0.5), None, tn.DifferentialDrive(noisy, seed=5), 4.0)
    assert s_ff[50:, 3].mean() < 0.5 * 0.97
    assert abs(s_pi[50:, 3].mean() - 0.5) < 0.005
    assert abs(s_pi[50:, 4].mean() - 0.5) < 0.02


def test_the_robot_scales_feedforward():
    robot = tn.Robot(max_wheel_speed=25.0)  # top speed 2 m/s, 10 rad/s
    plant = tn.DifferentialDrive(robot=robot)
    ctrl = tn.VelocityController(robot=robot)
    assert ctrl.top_speed == pytest.approx(2.0)
    assert ctrl.top_turn_rate == pytest.approx(10.0)
    assert ctrl.linear.config.kff == pytest.approx(0.5)
    t, s, u = closed_loop((1.5, 0.0), ctrl, plant)
    assert settling_time(t, s[:, 3], 1.5) < 1.0
    assert u[-1, 0] == pytest.approx(0.75, abs=2e-3)
    # The robot named by the config is the same robot.
    via_config = tn.VelocityController(tn.VelocityControllerConfig(robot=robot))
    assert via_config.robot == robot and via_config.linear.config == ctrl.linear.config


def test_smoothing_follows_the_robots_lags():
    """The default gains match each loop to the robot's lag: a slower tau_v smooths more."""
    fast = tn.VelocityController(robot=tn.Robot(tau_v=0.2))
    slow = tn.VelocityController(robot=tn.Robot(tau_v=0.5))
    assert slow.linear.config.setpoint_alpha < fast.linear.config.setpoint_alpha
    assert slow.linear.config.setpoint_alpha == pytest.approx(
        matched_setpoint_alpha(DT, 0.5, 0.05, 1.0)
    )


def test_turn_priority_keeps_the_mixing_unsaturated():
    """(0.9 m/s, 1.5 rad/s) needs |u_f| + |u_t| = 1.2: turning wins, speed gives way, and
    the linear loop does not wind up while it is limited."""
    plant = tn.DifferentialDrive()
    t, s, u = closed_loop((0.9, 1.5), None, plant, seconds=2.0)
    assert (np.abs(u).sum(axis=1) <= 1.0 + 1e-12).all()
    assert abs(s[-1, 4] - 1.5) < 1e-3
    assert s[-1, 3] == pytest.approx(1.0 - 1.5 / 5.0, abs=1e-3)  # what is left: 0.7 m/s
    # Without priority the outer wheel saturates: both fall short.
    cfg = tn.VelocityControllerConfig(turn_priority=False)
    _, s2, _ = closed_loop((0.9, 1.5), tn.VelocityController(cfg), seconds=2.0)
    assert abs(s2[-1, 4] - 1.5) > 0.01
    # Limited for 2 s, then a reachable setpoint: settles as fast as from rest.
    ctrl = tn.VelocityController()
    plant = tn.DifferentialDrive()

    def sp(time):
        return (0.9, 1.5) if time < 2.0 else (0.4, 0.0)

    t, s, _ = closed_loop(sp, ctrl, plant, seconds=3.0)
    after = t > 2.0
    assert settling_time(t[after] - 2.0, s[after, 3], 0.4) < 1.0


# --- bounds ------------------------------------------------------------------------------------

huge = st.floats(-1e308, 1e308, allow_nan=False, allow_infinity=False)
moderate = st.floats(-100, 100, allow_nan=False)


@st.composite
def pid_configs(draw):
    lo = draw(st.floats(-1.0, 0.9))
    hi = draw(st.floats(lo + 0.05, 1.0))
    mode = draw(st.sampled_from(tn.control.pid.ANTI_WINDUP))
    return tn.PIDConfig(
        kp=draw(st.floats(0, 1e6)),
        ki=draw(st.floats(0, 1e6)),
        kd=draw(st.floats(0, 1e6)),
        dt=draw(st.floats(1e-4, 0.5)),
        output_limits=(lo, hi),
        setpoint_alpha=draw(st.floats(1e-3, 1.0)),
        derivative_tau=draw(st.floats(0, 1.0)),
        anti_windup=mode,
        kff=draw(st.floats(-1e6, 1e6)),
    )


@settings(max_examples=150, deadline=None)
@given(pid_configs(), st.lists(st.tuples(st.one_of(huge, moderate), st.one_of(huge, moderate))))
def test_output_always_within_limits(config, inputs):
    pid = tn.PID.from_config(config)
    lo, hi = config.output_limits
    for s, m in inputs:
        u = pid.step(s, m)
        assert math.isfinite(u) and lo <= u <= hi
        assert math.isfinite(pid.integral) and math.isfinite(pid.derivative)
        assert math.isfinite(pid.filtered_setpoint)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(huge, huge, huge, huge), min_size=1, max_size=30))
def test_velocity_controller_outputs_bounded(inputs):
    ctrl = tn.VelocityController()
    for vs, ws, vm, wm in inputs:
        uf, ut = ctrl.step((vs, ws), (vm, wm))
        assert -1.0 <= uf <= 1.0 and -1.0 <= ut <= 1.0
        assert abs(uf) + abs(ut) <= 1.0 + 1e-12  # turn priority
        assert (uf, ut) == ctrl.output


def test_nan_and_inf_inputs_are_rejected():
    pid = tn.PID(1.0, 1.0, 0.1, dt=DT)
    pid.step(0.5, 0.1)
    before = pid.state
    with pytest.raises(tn.InvalidInputError, match="setpoint"):
        pid.step(math.nan, 0.0)
    with pytest.raises(tn.InvalidInputError, match="measured"):
        pid.step(0.0, math.inf)
    with pytest.raises(tn.InvalidInputError, match="setpoint"):
        pid.step("fast", 0.0)
    assert pid.state == before  # a rejected call changes nothing
    ctrl = tn.VelocityController()
    with pytest.raises(tn.InvalidInputError, match="setpoint omega"):
        ctrl.step((0.0, math.nan), (0.0, 0.0))
    with pytest.raises(tn.InvalidInputError, match="measured v"):
        ctrl.step((0.0, 0.0), np.array([-math.inf, 0.0]))
    with pytest.raises(tn.InvalidInputError, match="measured"):
        ctrl.step((0.0, 0.0), (0.0, 0.0, 0.0))


# --- anti-windup -------------------------------------------------------------------------------


def steps_to_leave_saturation(anti_windup):
    """Saturate for 5 s (setpoint 1, measured 0), then flip the error's sign (measured 1.5):
    how many steps until the output leaves the upper limit."""
    pid = tn.PID(0.5, 5.0, 0.0, dt=DT, anti_windup=anti_windup)
    out = [pid.step(1.0, 0.0) for _ in range(250)]
    assert out[0] == 0.5 and out[10:] == [1.0] * 240
    for k in range(1, 1000):
        if pid.step(1.0, 1.5) < 1.0:
            return k, pid
    return math.inf, pid


def test_anti_windup_leaves_saturation_promptly():
    k_none, wound = steps_to_leave_saturation("none")
    k_cond, cond = steps_to_leave_saturation("conditional")
    k_back, back = steps_to_leave_saturation("back_calculation")
    assert k_cond <= 2 and k_back <= 2, (k_cond, k_back)
    # Plain integration stored ~5 s * 5/s * 1 = 25 of integral, which takes ~10 s to unwind.
    assert k_none > 100, k_none
    assert abs(cond.integral) < 1.0 and abs(back.integral) < 1.0


def test_conditional_integration_freezes_only_in_the_pushing_direction():
    # The feedforward (2 * setpoint) holds the output above the upper limit.
    pid = tn.PID(0.1, 5.0, 0.0, dt=DT, anti_windup="conditional", kff=2.0)
    pid.step(0.3, 0.2)  # not saturated: integrates
    assert not pid.saturated
    assert pid.integral == pytest.approx(5.0 * 0.1 * DT)
    i0 = pid.integral
    for _ in range(10):
        assert pid.step(1.0, 0.8) == 1.0  # saturated high, error > 0 pushes further: frozen
        assert pid.integral == i0 and pid.saturated
    assert pid.step(1.0, 1.2) == 1.0  # still saturated, but the error reversed: integrates
    assert pid.integral == pytest.approx(i0 - 5.0 * 0.2 * DT)
    for _ in range(10):
        assert pid.step(-1.0, -0.8) == -1.0  # saturated low, error < 0: frozen
    assert pid.integral == pytest.approx(i0 - 5.0 * 0.2 * DT)


def test_back_calculation_bleeds_the_excess():
    pid = tn.PID(0.5, 5.0, 0.0, dt=DT, anti_windup="back_calculation", kaw=10.0)
    pid.step(4.0, 0.0)  # P = 2, u = 1: excess 1
    # I = 5 * 4 * dt + 10 * dt * (1 - 2) = 0.4 - 0.2
    assert pid.integral == pytest.approx(0.2)
    assert pid.config.back_calculation_gain == 10.0
    assert tn.PIDConfig(kp=0.5, ki=5.0).back_calculation_gain == pytest.approx(10.0)


def test_anti_windup_on_the_plant():
    """An unreachable 1.5 m/s for 3 s, then 0.5 m/s: without anti-windup the robot stays
    at full speed for seconds."""

    def sp(t):
        return (1.5, 0.0) if t < 3.0 else (0.5, 0.0)

    def run(mode):
        cfg = tn.VelocityControllerConfig(linear=tn.LoopGains(anti_windup=mode))
        t, s, _ = closed_loop(sp, tn.VelocityController(cfg), seconds=8.0)
        after = t > 3.0
        return settling_time(t[after] - 3.0, s[after, 3], 0.5), s[after, 3]

    t_cond, v_cond = run("conditional")
    t_back, v_back = run("back_calculation")
    t_none, v_none = run("none")
    assert t_cond < 0.5, t_cond  # ~0.26 s: the smoothing's own delay
    # Back-calculation (~1 s) also unwinds the proportional and feedforward excess, so
    # the integral goes negative while saturated and the speed undershoots after.
    assert t_back < 1.5, t_back
    assert v_back.min() > 0.15
    assert t_none > 3.0, t_none  # ~25 of stored integral: seconds flat out
    assert (v_none[:50] > 0.99).all()


# --- filters -----------------------------------------------------------------------------------


@pytest.mark.parametrize("alpha", [1.0, 0.5, 0.125, 0.01])
def test_setpoint_smoothing_is_an_exponential_filter(alpha):
    # kp = ki = kd = 0, kff = 1: the output is the filtered setpoint.
    pid = tn.PID(0.0, 0.0, 0.0, dt=DT, setpoint_alpha=alpha, kff=1.0)
    out = np.array([pid.step(0.8, 0.0) for _ in range(40)])
    k = np.arange(1, 41)
    np.testing.assert_allclose(out, 0.8 * (1 - (1 - alpha) ** k), rtol=0, atol=1e-12)
    # Arbitrary setpoints: the recursion y[k] = (1 - alpha) y[k-1] + alpha s[k] from y = m0.
    rng = np.random.default_rng(int(alpha * 1000))
    s = rng.uniform(-0.9, 0.9, 60)
    pid = tn.PID(0.0, 0.0, 0.0, dt=DT, setpoint_alpha=alpha, kff=1.0)
    out = np.array([pid.step(x, 0.3) for x in s])
    want, _ = lfilter([alpha], [1, -(1 - alpha)], s, zi=[(1 - alpha) * 0.3])
    np.testing.assert_allclose(out, want, rtol=0, atol=1e-12)
    assert pid.filtered_setpoint == pytest.approx(want[-1])
    # Its time constant: -dt / ln(1 - alpha).
    if alpha < 1:
        tau = -DT / math.log(1 - alpha)
        n = tau / DT
        assert 1 - (1 - alpha) ** n == pytest.approx(1 - math.exp(-1))


@pytest.mark.parametrize("tau", [0.0, 0.02, 0.1])
def test_derivative_filter(tau):
    # kd = 1 alone: the output is minus the filtered derivative of the measurement.
    pid = tn.PID(0.0, 0.0, 1.0, dt=DT, derivative_tau=tau, output_limits=(-1, 1))
    rate = 0.5  # measurement ramp (units / s)
    out = np.array([pid.step(0.0, rate * k * DT) for k in range(30)])
    beta = tau / (tau + DT)
    k = np.arange(30)
    want = -rate * (1 - beta**k)  # 0 at the first step, then a first-order rise
    np.testing.assert_allclose(out, want, rtol=0, atol=1e-12)
    assert pid.derivative == pytest.approx(-want[-1])
    # A noisy measurement: the filter's output is the lfilter of the raw differences.
    rng = np.random.default_rng(3)
    m = rng.normal(0, 0.01, 200)
    pid = tn.PID(0.0, 0.0, 1.0, dt=DT, derivative_tau=tau)
    d = []
    for x in m:
        u = pid.step(0.0, x)
        assert u == min(1.0, max(-1.0, -pid.derivative))
        d.append(pid.derivative)
    raw = np.diff(m, prepend=m[0]) / DT
    want, _ = lfilter([1 - beta], [1, -beta], raw, zi=[0.0])
    np.testing.assert_allclose(d, want, rtol=0, atol=1e-12)


def test_derivative_filter_attenuates_noise():
    rng = np.random.default_rng(9)
    m = rng.normal(0, 0.001, 500)

    def spread(tau):
        pid = tn.PID(0.0, 0.0, 1.0, dt=DT, derivative_tau=tau)
        d = []
        for x in m:
            pid.step(0.0, x)
            d.append(pid.derivative)
        return np.std(d[10:])

    # White measurement noise of std sigma: the raw difference has std sqrt(2) sigma / dt;
    # after the low-pass of pole beta = tau / (tau + dt) the std is
    # sigma (1 - beta) / dt * sqrt(2 / (1 + beta)) (12 % of it for tau = 0.1 s).
    sigma, beta = 0.001, 0.1 / (0.1 + DT)
    assert spread(0.0) == pytest.approx(math.sqrt(2) * sigma / DT, rel=0.1)
    want = sigma * (1 - beta) / DT * math.sqrt(2 / (1 + beta))
    assert spread(0.1) == pytest.approx(want, rel=0.1)


def test_no_derivative_kick_on_setpoint_steps():
    pid = tn.PID(0.0, 0.0, 5.0, dt=DT, derivative_tau=0.0)
    outs = [pid.step(sp, 0.2) for sp in (0.0, 1.0, -1.0, 0.5)]
    assert outs == [0.0, 0.0, 0.0, 0.0]  # constant measurement: no derivative action


def test_feedforward_term():
    pid = tn.PID(0.0, 0.0, 0.0, dt=DT, kff=0.4)
    assert pid.step(2.0, 0.0) == pytest.approx(0.8)
    assert pid.step(5.0, 0.0) == 1.0  # clipped
    st_ = pid.state
    assert st_.ff_term == pytest.approx(2.0) and st_.saturated and st_.unclipped_output == 2.0


# --- state and reset ---------------------------------------------------------------------------


def test_reset_is_deterministic():
    rng = np.random.default_rng(21)
    seq = rng.uniform(-1, 1, (80, 2))
    pid = tn.PID(1.2, 4.0, 0.05, dt=DT, setpoint_alpha=0.3, derivative_tau=0.03, kff=0.5)
    fresh = pid.state
    a = [pid.step(s, m) for s, m in seq]
    assert pid.steps == 80 and pid.state != fresh
    pid.reset()
    assert pid.state == fresh and pid.steps == 0
    b = [pid.step(s, m) for s, m in seq]
    assert a == b
    ctrl = tn.VelocityController()
    a = [ctrl.step(s, m) for s, m in zip(seq, seq[::-1])]
    ctrl.reset()
    assert ctrl.output == (0.0, 0.0)
    assert a == [ctrl.step(s, m) for s, m in zip(seq, seq[::-1])]


def test_state_terms_add_up():
    pid = tn.PID(0.8, 3.0, 0.02, dt=DT, kff=0.5, derivative_tau=0.02)
    for k in range(20):
        pid.step(0.6, 0.02 * k)
        st_ = pid.state
        total = st_.p_term + st_.i_term + st_.d_term + st_.ff_term
        assert total == pytest.approx(st_.unclipped_output, abs=1e-15)
        assert st_.output == min(1.0, max(-1.0, total))
        assert st_.error == pytest.approx(st_.filtered_setpoint - 0.02 * k)
        assert st_.p_term == pytest.approx(0.8 * st_.error)
        assert pid.output == st_.output and pid.error == st_.error


def test_first_step_is_bumpless():
    """Starting at the setpoint speed (the feedforward holds it) keeps it, smoothing or not."""
    pid = tn.PID(1.0, 5.0, 0.0, dt=DT, setpoint_alpha=0.1, kff=1.0)
    assert pid.step(0.5, 0.5) == pytest.approx(0.5)
    assert pid.filtered_setpoint == 0.5


def test_matched_setpoint_alpha():
    assert matched_setpoint_alpha(0.02, 0.2, 0.05) == pytest.approx(1 - math.exp(-0.02 / 0.15))
    assert matched_setpoint_alpha(0.02, 0.2, 0.05, kp=1.0) == pytest.approx(
        1 - math.exp(-0.02 / 0.175)
    )
    assert matched_setpoint_alpha(0.02, 0.03, 0.05) == 1.0
    lin, ang = tn.VelocityControllerConfig().gains(tn.Robot())
    assert lin.setpoint_alpha == pytest.approx(0.108, abs=1e-3)
    assert ang.setpoint_alpha == pytest.approx(0.234, abs=1e-3)
    with pytest.raises(tn.InvalidInputError, match="response_tau"):
        matched_setpoint_alpha(0.02, -1.0, 0.05)


# --- configuration -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"kp": -1.0}, "kp"),
        ({"kp": 1.0, "ki": math.nan}, "ki"),
        ({"kp": 1.0, "kd": -0.1}, "kd"),
        ({"kp": 1.0, "dt": 0.0}, "dt"),
        ({"kp": 1.0, "setpoint_alpha": 0.0}, "setpoint_alpha"),
        ({"kp": 1.0, "setpoint_alpha": 1.5}, "setpoint_alpha"),
        ({"kp": 1.0, "derivative_tau": -0.01}, "derivative_tau"),
        ({"kp": 1.0, "output_limits": (-2.0, 1.0)}, "output_limits"),
        ({"kp": 1.0, "output_limits": (0.5, 0.5)}, "output_limits"),
        ({"kp": 1.0, "output_limits": 1.0}, "output_limits"),
        ({"kp": 1.0, "anti_windup": "clamp"}, "anti_windup"),
        ({"kp": 1.0, "kaw": 0.0}, "kaw"),
        ({"kp": 1.0, "kaw": 60.0}, "kaw"),
        ({"kp": 1.0, "kff": math.inf}, "kff"),
    ],
)
def test_bad_pid_config(kwargs, match):
    with pytest.raises(tn.InvalidInputError, match=match):
        tn.PIDConfig(**kwargs)
    kp = kwargs.pop("kp")
    dt = kwargs.pop("dt", DT)
    with pytest.raises(tn.InvalidInputError, match=match):
        tn.PID(kp, dt=dt, **kwargs)


def test_bad_controller_config():
    with pytest.raises(tn.InvalidInputError, match="dt"):
        tn.VelocityControllerConfig(dt=0.0)
    with pytest.raises(tn.InvalidInputError, match="robot"):
        tn.VelocityControllerConfig(robot="fast")
    with pytest.raises(tn.InvalidInputError, match="linear"):
        tn.VelocityControllerConfig(linear={"kp": 1.0})
    with pytest.raises(tn.InvalidInputError, match="setpoint_alpha"):
        tn.LoopGains(setpoint_alpha=0.0)
    with pytest.raises(tn.InvalidInputError, match="kaw"):
        tn.VelocityControllerConfig(angular=tn.LoopGains(kaw=0.9), dt=2.0)
    with pytest.raises(tn.InvalidInputError, match="config"):
        tn.VelocityController("fast")
    with pytest.raises(tn.InvalidInputError, match="robot"):
        tn.VelocityController(robot=tn.PlantConfig())
    with pytest.raises(tn.InvalidInputError, match="config"):
        tn.PID.from_config({"kp": 1.0})
