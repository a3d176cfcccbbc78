"""tn.DifferentialDrive / tn.PlantConfig: mixing and saturation, steady states in closed form,
the motor lag, convergence against an independent ODE solution, collision against exact
geometry, seeded noise, and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import trinav as tn
from trinav.sim.plant import mix

CFG = tn.PlantConfig()
ROBOT = tn.Robot()
R, L, TAU, WMAX = ROBOT.wheel_radius, ROBOT.wheel_base, ROBOT.motor_tau, ROBOT.max_wheel_speed
DT = 0.02


def clip(u):
    return min(1.0, max(-1.0, u))


def drive(plant, signals, seconds, dt=DT, world=None):
    """Hold `signals` for `seconds`; the states after each step, (n, 5)."""
    return np.array([plant.step(signals, dt, world) for _ in range(round(seconds / dt))])


def angle_gap(a, b):
    return abs(math.remainder(a - b, 2 * math.pi))


# --- an independent reference: the ODE solved by scipy ----------------------------------------


def ode_reference(state0, signals, dt, cfg=ROBOT):
    """States after each control step, integrating (x, y, theta, w_left, w_right) with
    DOP853 at tight tolerances, signals held over each step."""
    r, half = cfg.wheel_radius, cfg.wheel_base / 2
    x, y, th, v, w = state0
    z = np.array([x, y, th, (v - w * half) / r, (v + w * half) / r])
    out = []
    for uf, ut in signals:
        ul, ur = clip(clip(uf) - clip(ut)), clip(clip(uf) + clip(ut))
        cl, cr = ul * cfg.max_wheel_speed, ur * cfg.max_wheel_speed

        def f(_t, s, cl=cl, cr=cr):
            v = r * (s[3] + s[4]) / 2
            return [
                v * math.cos(s[2]),
                v * math.sin(s[2]),
                r * (s[4] - s[3]) / cfg.wheel_base,
                (cl - s[3]) / cfg.motor_tau,
                (cr - s[4]) / cfg.motor_tau,
            ]

        z = solve_ivp(f, (0, dt), z, method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
        v, w = r * (z[3] + z[4]) / 2, r * (z[4] - z[3]) / cfg.wheel_base
        out.append([z[0], z[1], z[2], v, w])
    return np.array(out)


# --- configuration -----------------------------------------------------------------------------


def test_defaults_and_top_speeds():
    assert ROBOT.top_speed == pytest.approx(1.0)
    assert ROBOT.top_turn_rate == pytest.approx(5.0)
    p = tn.DifferentialDrive()
    assert p.top_speed == pytest.approx(R * WMAX)
    assert p.top_turn_rate == pytest.approx(2 * R * WMAX / L)
    np.testing.assert_array_equal(p.state, np.zeros(5))
    assert p.time == 0.0 and not p.collided and p.collision is None
    faster = tn.Robot(max_wheel_speed=25.0, wheel_base=0.5)
    assert faster.top_speed == pytest.approx(2.0)
    assert faster.top_turn_rate == pytest.approx(8.0)
    assert tn.DifferentialDrive(robot=faster).top_speed == pytest.approx(2.0)


# --- mixing and saturation ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "signals, wheels",
    [
        ((0.5, 0.0), (0.5, 0.5)),
        ((0.0, 0.4), (-0.4, 0.4)),
        ((0.8, 0.5), (0.3, 1.0)),  # right wheel saturates
        ((-0.5, -0.7), (0.2, -1.0)),
        ((2.0, 0.0), (1.0, 1.0)),  # signals are clipped first
        ((1.0, 3.0), (0.0, 1.0)),
        ((-1.0, -1.0), (0.0, -1.0)),
    ],
)
def test_mixing_and_saturation(signals, wheels):
    assert mix(*signals) == pytest.approx(wheels, abs=1e-15)
    p = tn.DifferentialDrive()
    p.step(signals, DT)
    assert p.wheel_commands == pytest.approx(wheels, abs=1e-15)
    # Steady state after 20 motor time constants follows the saturated wheel commands.
    s = drive(p, signals, 1.0)[-1]
    ul, ur = wheels
    assert s[3] == pytest.approx(R * WMAX * (ur + ul) / 2, abs=1e-7)
    assert s[4] == pytest.approx(R * WMAX * (ur - ul) / L, abs=1e-7)
    assert p.wheel_speeds == pytest.approx((ul * WMAX, ur * WMAX), abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3))
def test_wheel_commands_stay_in_range(uf, ut):
    ul, ur = mix(uf, ut)
    assert -1.0 <= ul <= 1.0 and -1.0 <= ur <= 1.0
    assert (ul, ur) == (clip(clip(uf) - clip(ut)), clip(clip(uf) + clip(ut)))
    p = tn.DifferentialDrive()
    s = drive(p, (uf, ut), 0.2)
    assert np.abs(s[:, 3]).max() <= ROBOT.top_speed + 1e-12
    assert np.abs(s[:, 4]).max() <= ROBOT.top_turn_rate + 1e-12


# --- steady states -----------------------------------------------------------------------------


@pytest.mark.parametrize("uf", [1.0, 0.5, 0.1, -0.3])
def test_pure_forward_steady_speed(uf):
    p = tn.DifferentialDrive(state=(1.0, -2.0, 0.7, 0.0, 0.0))
    s = drive(p, (uf, 0.0), 1.5)
    assert s[-1, 3] == pytest.approx(R * WMAX * uf, rel=1e-8)
    np.testing.assert_allclose(s[:, 4], 0.0, atol=1e-15)
    np.testing.assert_allclose(s[:, 2], 0.7, atol=1e-15)  # heading never changes
    # It moves along its heading.
    d = s[-1, :2] - (1.0, -2.0)
    assert abs(d[0] * math.sin(0.7) - d[1] * math.cos(0.7)) < 1e-12
    assert np.sign(d @ (math.cos(0.7), math.sin(0.7))) == np.sign(uf)


@pytest.mark.parametrize("ut", [1.0, 0.4, -0.25])
def test_pure_turning_rate(ut):
    p = tn.DifferentialDrive(state=(2.0, 3.0, 0.0, 0.0, 0.0))
    s = drive(p, (0.0, ut), 1.0)
    assert s[-1, 4] == pytest.approx(2 * R * WMAX * ut / L, rel=1e-8)
    np.testing.assert_allclose(s[:, 3], 0.0, atol=1e-15)
    np.testing.assert_allclose(s[:, :2], np.tile((2.0, 3.0), (len(s), 1)), atol=1e-12)
    # The heading is the integral of the lagged turn rate (exact closed form).
    w = 2 * R * WMAX * ut / L
    t = 1.0
    want = w * (t - TAU * (1 - math.exp(-t / TAU)))
    assert angle_gap(s[-1, 2], want) < 1e-10


@pytest.mark.parametrize("signals", [(0.5, 0.1), (0.3, -0.2), (-0.4, 0.3)])
def test_circle_radius_for_constant_signals(signals):
    uf, ut = signals
    p = tn.DifferentialDrive()
    drive(p, signals, 1.0)  # 20 tau: the speeds are steady
    ul, ur = mix(uf, ut)
    radius = L / 2 * (ur + ul) / (ur - ul)  # signed: > 0 turning left
    x, y, th, v, w = p.state
    assert v / w == pytest.approx(radius, rel=1e-7)
    centre = np.array([x - radius * math.sin(th), y + radius * math.cos(th)])
    # A full turn and a bit more.
    s = drive(p, signals, 1.2 * 2 * math.pi / abs(w))
    dist = np.hypot(*(s[:, :2] - centre).T)
    np.testing.assert_allclose(dist, abs(radius), rtol=0, atol=1e-7)
    # ... and it goes all the way round.
    ang = np.unwrap(np.arctan2(*(s[:, :2] - centre).T[::-1]))
    assert abs(ang[-1] - ang[0]) > 2 * math.pi


# --- the motor lag -----------------------------------------------------------------------------


def test_motor_lag_time_constant():
    p = tn.DifferentialDrive()
    s = p.step((1.0, 0.0), TAU)
    assert s[3] / ROBOT.top_speed == pytest.approx(1 - math.exp(-1), abs=1e-12)  # 63.2 %
    assert p.wheel_speeds[0] / WMAX == pytest.approx(1 - math.exp(-1), abs=1e-12)
    # Down from full speed: 36.8 % left after one tau, 13.5 % after two.
    p.reset((0, 0, 0, ROBOT.top_speed, 0))
    assert p.step((0.0, 0.0), TAU)[3] == pytest.approx(math.exp(-1), abs=1e-12)
    assert p.step((0.0, 0.0), TAU)[3] == pytest.approx(math.exp(-2), abs=1e-12)
    # Distance covered from rest: the integral of the exponential rise.
    p.reset()
    p.step((1.0, 0.0), 4 * TAU)
    assert p.state[0] == pytest.approx(4 * TAU - TAU * (1 - math.exp(-4)), abs=1e-10)


def test_step_partition_does_not_matter():
    """Holding signals for 0.1 s in one call or in five gives the same state."""
    a, b = tn.DifferentialDrive(), tn.DifferentialDrive()
    a.step((0.7, 0.3), 0.1)
    for _ in range(5):
        b.step((0.7, 0.3), 0.02)
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=1e-11)
    assert a.time == pytest.approx(b.time)
    # A long step (250 substeps, summed panel by panel rather than by the weight matrix).
    a.step((-0.2, 0.6), 0.5)
    for _ in range(25):
        b.step((-0.2, 0.6), 0.02)
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=1e-11)
    # ... and a long step stops at a collision like short ones.
    world = tn.World(np.array([[2.5, 0.0, 0.5]]), bounds=(-10, 10, -10, 10))
    c = tn.DifferentialDrive()
    c.step((1.0, 0.0), 5.0, world)
    assert c.collided and c.state[0] == pytest.approx(1.7, abs=1e-9)


# --- integration accuracy ----------------------------------------------------------------------


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_fine_integration_converges(seed):
    rng = np.random.default_rng(seed)
    signals = rng.uniform(-1.2, 1.2, (50, 2))  # 1 s of random signals at 50 Hz
    start = (0.3, -0.2, rng.uniform(-3, 3), rng.uniform(-1, 1), rng.uniform(-4, 4))

    def run(substep):
        p = tn.DifferentialDrive(tn.PlantConfig(substep=substep), state=start)
        return np.array([p.step(u, DT) for u in signals])

    fine, finer = run(0.002), run(0.001)
    assert np.abs(fine[:, :2] - finer[:, :2]).max() < 1e-6
    assert max(angle_gap(a, b) for a, b in zip(fine[:, 2], finer[:, 2])) < 1e-12
    ref = ode_reference(start, signals, DT)
    assert np.abs(fine[:, :2] - ref[:, :2]).max() < 1e-7
    assert max(angle_gap(a, b) for a, b in zip(fine[:, 2], ref[:, 2])) < 1e-8
    np.testing.assert_allclose(fine[:, 3:], ref[:, 3:], rtol=0, atol=1e-8)


# --- collision ---------------------------------------------------------------------------------


def test_drive_into_a_circle():
    world = tn.World(np.array([[3.0, 0.0, 0.5]]), bounds=(-10, 10, -10, 10))
    p = tn.DifferentialDrive()
    free = tn.DifferentialDrive()
    for _ in range(300):
        s = p.step((1.0, 0.0), DT, world)
        f = free.step((1.0, 0.0), DT)
        if p.collided:
            break
        np.testing.assert_array_equal(s, f)  # the check does not change the motion
    assert p.collided
    c = p.collision
    assert c is not None
    # Contact when the centre is robot_radius from the surface: x = 3 - 0.5 - 0.3.
    assert c.state[0] == pytest.approx(2.2, abs=1e-9)
    assert -ROBOT.top_speed * CFG.substep <= c.clearance <= 0.0
    assert abs(c.clearance) < 1e-9
    # The contact time solves t - tau (1 - exp(-t / tau)) = 2.2 (the exponential rise).
    t = c.time
    assert t - TAU * (1 - math.exp(-t / TAU)) == pytest.approx(2.2, abs=1e-9)
    assert c.state[3] == pytest.approx(1 - math.exp(-t / TAU), abs=1e-9)
    # The robot stopped there and stays.
    final = p.state
    np.testing.assert_allclose(final[:3], c.state[:3], atol=0)
    assert final[3] == final[4] == 0.0
    assert float(world.distance(final[:2])) - ROBOT.radius == pytest.approx(0, abs=1e-9)
    t_end = p.time
    for _ in range(10):
        np.testing.assert_array_equal(p.step((1.0, 0.5), DT, world), final)
    assert p.time == pytest.approx(t_end + 10 * DT)
    p.reset()
    assert not p.collided and p.collision is None


def test_collision_with_the_walls():
    world = tn.World(np.zeros((0, 3)), bounds=(-2, 2, -2, 2))
    p = tn.DifferentialDrive(state=(0, 0, math.pi / 2, 0, 0))
    drive(p, (0.8, 0.0), 5.0, world=world)
    assert p.collided
    assert p.state[1] == pytest.approx(2 - ROBOT.radius, abs=1e-9)


def test_start_in_collision_stops_at_once():
    world = tn.World(np.array([[0.2, 0.0, 0.5]]), bounds=(-10, 10, -10, 10))
    p = tn.DifferentialDrive()
    s = p.step((1.0, 0.0), DT, world)
    assert p.collided and p.collision.time == 0.0
    assert p.collision.clearance == pytest.approx(-0.5 - 0.3 + 0.2)
    np.testing.assert_array_equal(s, np.zeros(5))


def step_to(plant, signals, t):
    """Step a collision-free copy to time `t` exactly (whole DT steps, then the rest)."""
    n = int(t // DT)
    for _ in range(n):
        plant.step(signals, DT)
    rest = t - n * DT
    if rest > 0:
        plant.step(signals, rest)
    return plant.state


@settings(max_examples=20, deadline=None)
@given(
    cx=st.floats(1.0, 4.0),
    cy=st.floats(-1.5, 1.5),
    r=st.floats(0.1, 0.8),
    uf=st.floats(0.2, 1.0),
    turn=st.floats(-0.05, 0.05),
    v0=st.floats(0.0, 1.0),
)
def test_collision_against_exact_geometry(cx, cy, r, uf, turn, v0):
    ut = turn * uf  # turning radius >= 4 m: the robot meets the circle or a wall
    world = tn.World(np.array([[cx, cy, r]]), bounds=(-4, 4, -4, 4))
    start = (0.0, 0.0, 0.0, v0, 0.0)
    radius = ROBOT.radius
    if float(world.distance((0.0, 0.0))) < radius:
        return  # starting inside is another test
    p = tn.DifferentialDrive(state=start)
    one_substep = ROBOT.top_speed * CFG.substep
    for _ in range(1500):
        s = p.step((uf, ut), DT, world)
        assert float(world.distance(s[:2])) - radius >= -one_substep
        if p.collided:
            break
    assert p.collided
    c = p.collision
    assert -one_substep <= c.clearance <= 0.0 and abs(c.clearance) < 1e-9
    # The contact pose is where the free robot is at the contact time ...
    free = step_to(tn.DifferentialDrive(state=start), (uf, ut), c.time)
    np.testing.assert_allclose(free[:2], c.state[:2], rtol=0, atol=1e-9)
    assert angle_gap(free[2], c.state[2]) < 1e-9
    np.testing.assert_allclose(free[3:], c.state[3:], rtol=0, atol=1e-9)
    # ... and the free robot, sampled every 1 ms over the last 0.2 s, touched nothing before
    # it (earlier, every substep end was checked above).
    probe = tn.DifferentialDrive(state=start)
    t0 = max(0.0, c.time - 0.2)
    step_to(probe, (uf, ut), t0)
    for _ in range(int((c.time - t0) / 1e-3) - 1):
        q = probe.step((uf, ut), 1e-3)
        assert float(world.distance(q[:2])) - radius > -1e-6


# --- noise -------------------------------------------------------------------------------------

NOISY = tn.PlantConfig(velocity_noise_std=0.05, slip_fraction=0.2)


def noisy_run(seed, config=NOISY, n=100):
    p = tn.DifferentialDrive(config, seed=seed)
    rng = np.random.default_rng(7)
    return np.array([p.step(u, DT) for u in rng.uniform(-1, 1, (n, 2))])


def test_noise_is_seeded_and_reproducible():
    a, b, c = noisy_run(3), noisy_run(3), noisy_run(4)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-3
    # A Generator works like its seed, and is not consumed.
    g = np.random.default_rng(3)
    p = tn.DifferentialDrive(NOISY, seed=g)
    rng = np.random.default_rng(7)
    got = np.array([p.step(u, DT) for u in rng.uniform(-1, 1, (100, 2))])
    np.testing.assert_array_equal(got, a)
    assert g.random() == np.random.default_rng(3).random()
    # reset restarts the noise; reset(seed=...) reseeds.
    p.reset()
    rng = np.random.default_rng(7)
    again = np.array([p.step(u, DT) for u in rng.uniform(-1, 1, (100, 2))])
    np.testing.assert_array_equal(again, a)
    p.reset(seed=4)
    rng = np.random.default_rng(7)
    np.testing.assert_array_equal(
        np.array([p.step(u, DT) for u in rng.uniform(-1, 1, (100, 2))]), c
    )


def test_zero_noise_is_deterministic_and_seed_free():
    a, b = noisy_run(1, CFG), noisy_run(2, CFG)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - noisy_run(1)).max() > 1e-3  # noise does change the motion


def test_noise_statistics():
    # At rest with zero signals the body speed is the mean of the two wheel noises.
    p = tn.DifferentialDrive(tn.PlantConfig(velocity_noise_std=0.05), seed=11)
    s = drive(p, (0.0, 0.0), 2000 * DT)
    assert s[:, 3].std() == pytest.approx(0.05 / math.sqrt(2), rel=0.1)
    assert s[:, 4].std() == pytest.approx(2 * 0.05 / math.sqrt(2) / L, rel=0.1)
    assert abs(s[:, 3].mean()) < 0.005
    # Slip uniform in [0, 0.2] costs 10 % of the speed on average.
    p = tn.DifferentialDrive(tn.PlantConfig(slip_fraction=0.2), seed=12)
    s = drive(p, (1.0, 0.0), 2000 * DT)
    assert s[100:, 3].mean() == pytest.approx(0.9 * ROBOT.top_speed, rel=0.01)
    assert s[100:, 3].max() <= ROBOT.top_speed + 1e-12
    # Each wheel slips on its own: driving straight, the turn rate scatters with the
    # difference of two U(0, 0.2) slips: std = top_speed * 0.2 / sqrt(6) / L.
    assert s[100:, 4].std() == pytest.approx(ROBOT.top_speed * 0.2 / math.sqrt(6) / L, rel=0.1)


# --- state and reset ---------------------------------------------------------------------------


def test_reset_sets_state_and_wheels():
    p = tn.DifferentialDrive()
    s = p.reset((1.0, 2.0, 4.0, 0.5, 1.0))
    assert s[2] == pytest.approx(4.0 - 2 * math.pi)  # wrapped to (-pi, pi]
    assert p.pose == (1.0, 2.0, s[2])
    assert p.wheel_speeds == pytest.approx(((0.5 - 0.2) / R, (0.5 + 0.2) / R))
    # Signals that hold (v, omega) keep it exactly.
    s = p.step((0.5, 1.0 / ROBOT.top_turn_rate), DT)
    assert s[3] == pytest.approx(0.5, abs=1e-12) and s[4] == pytest.approx(1.0, abs=1e-12)
    assert p.time == pytest.approx(DT)
    state = p.state
    state[0] = 99.0  # a copy
    assert p.state[0] != 99.0
    assert "DifferentialDrive" in repr(p)


def test_thetas_stay_wrapped():
    p = tn.DifferentialDrive()
    s = drive(p, (0.0, 1.0), 3.0)
    assert (s[:, 2] > -math.pi).all() and (s[:, 2] <= math.pi).all()


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"substep": 0.0}, "substep"),
        ({"substep": 1e-9}, "substep"),
        ({"velocity_noise_std": -1.0}, "velocity_noise_std"),
        ({"slip_fraction": 1.0}, "slip_fraction"),
        ({"slip_fraction": "lots"}, "slip_fraction"),
    ],
)
def test_bad_config(kwargs, match):
    with pytest.raises(tn.InvalidInputError, match=match):
        tn.PlantConfig(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"wheel_radius": 0.0}, "wheel_radius"),
        ({"wheel_base": -1.0}, "wheel_base"),
        ({"motor_tau": math.nan}, "motor_tau"),
        ({"max_wheel_speed": math.inf}, "max_wheel_speed"),
        ({"radius": -0.1}, "radius"),
    ],
)
def test_bad_robot_for_the_plant(kwargs, match):
    with pytest.raises(tn.InvalidInputError, match=match):
        tn.Robot(**kwargs)
    with pytest.raises(tn.InvalidInputError, match="robot"):
        tn.DifferentialDrive(robot={"radius": 0.3})


def test_bad_step_and_reset_inputs():
    p = tn.DifferentialDrive()
    with pytest.raises(tn.InvalidInputError, match="u_forward"):
        p.step((math.nan, 0.0), DT)
    with pytest.raises(tn.InvalidInputError, match="u_turn"):
        p.step(np.array([0.0, math.inf]), DT)
    with pytest.raises(tn.InvalidInputError, match="motor_signals"):
        p.step((1.0, 0.0, 0.0), DT)
    with pytest.raises(tn.InvalidInputError, match="motor_signals"):
        p.step("ab", DT)
    for dt in (0.0, -0.02, math.nan, None, 1e300, 10.5):
        with pytest.raises(tn.InvalidInputError, match="dt"):
            p.step((0.0, 0.0), dt)
    with pytest.raises(tn.InvalidInputError, match="world"):
        p.step((0.0, 0.0), DT, world=np.zeros((1, 3)))
    with pytest.raises(tn.InvalidInputError, match="state theta"):
        p.reset((0.0, 0.0, math.nan, 0.0, 0.0))
    with pytest.raises(tn.InvalidInputError, match="state"):
        p.reset((0.0, 0.0))
    with pytest.raises(tn.InvalidInputError, match="seed"):
        tn.DifferentialDrive(seed=-1)
    with pytest.raises(tn.InvalidInputError, match="seed"):
        tn.DifferentialDrive(seed=1.5)
    with pytest.raises(tn.InvalidInputError, match="config"):
        tn.DifferentialDrive({"wheel_radius": 0.1})
    # Nothing moved.
    np.testing.assert_array_equal(p.state, np.zeros(5))
    assert p.time == 0.0
    assert issubclass(tn.InvalidInputError, ValueError)
