"""The environments' Rust step (``trinav_core::sim``) against the Python PID loops and plant
the navigator runs (the reference): the loops bit for bit, one plant step and whole
episodes (noise, collisions, footprints, movers) within 1e-12, on randomized inputs."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import trinav as tn
from trinav import _core
from trinav.control.pid import LoopGains, VelocityController, VelocityControllerConfig
from trinav.sim import metrics

gymnasium = pytest.importorskip("gymnasium")
tgym = pytest.importorskip("trinav.gym")
from trinav.gym.batch import core_values  # noqa: E402

FOOTPRINT = np.array([[0.35, 0.2], [-0.25, 0.2], [-0.25, -0.2], [0.35, -0.2]])


class _Given:
    """Stands in for a plant's NumPy generator: hands out given draws in the order
    ``DifferentialDrive.step`` asks for them (``random(2)``, then ``standard_normal(2)``)."""

    def __init__(self, rows):
        self.rows = iter(np.asarray(rows, dtype=np.float64).reshape(-1, 4))
        self.row = None

    def random(self, k):
        assert k == 2
        self.row = next(self.rows)
        return self.row[:2]

    def standard_normal(self, k):
        assert k == 2
        return self.row[2:]


def _controller_configs(rng, count):
    out = []
    for k in range(count):
        gains = [
            LoopGains(
                kp=float(rng.uniform(0, 3)),
                ki=float(rng.uniform(0, 8)),
                kd=float(rng.choice([0.0, rng.uniform(0, 0.5)])),
                kff=float(rng.uniform(0.5, 1.2)),
                setpoint_alpha=float(rng.choice([1.0, rng.uniform(0.05, 1.0)])),
                derivative_tau=float(rng.uniform(0, 0.1)),
                anti_windup=("conditional", "back_calculation", "none")[k % 3],
            )
            for _ in range(2)
        ]
        out.append(
            VelocityControllerConfig(
                dt=0.02, linear=gains[0], angular=gains[1], turn_priority=bool(k % 2)
            )
        )
    return out + [VelocityControllerConfig()]


def test_pid_loops_match_the_python_loops_bit_for_bit():
    rng = np.random.default_rng(4)
    robot = tn.Robot()
    for cfg in _controller_configs(rng, 9):
        ctrl = VelocityController(cfg, robot=robot)
        linear, angular, priority, _ = core_values(ctrl, robot, tn.PlantConfig())
        k = 300
        sp = np.column_stack((rng.uniform(-1.5, 1.5, k), rng.uniform(-4, 4, k)))
        sp[::37] *= 1e6  # far beyond the limits: saturation and anti-windup
        ms = np.column_stack((rng.uniform(-1, 1, k), rng.uniform(-3, 3, k)))
        want = np.array([ctrl.step(s, m) for s, m in zip(sp, ms)])
        got = _core.pid_steps(linear, angular, priority, sp, ms)
        np.testing.assert_array_equal(got, want)


def _world():
    return tn.World(
        circles=np.array([[1.5, 0.0, 0.5], [-1.0, 1.5, 0.4]]),
        polygons=[tn.box_polygon((0.0, -1.6), (1.2, 0.6), angle=0.3)],
        walls=np.array([[-2.0, -0.5, -1.2, -1.5]]),
        bounds=(-3.0, 3.0, -3.0, 3.0),
    )


@pytest.mark.parametrize("footprint", [None, FOOTPRINT])
def test_a_plant_step_matches_the_python_plant(footprint):
    rng = np.random.default_rng(9 if footprint is None else 10)
    robot = tn.Robot() if footprint is None else tn.Robot(footprint=footprint)
    config = tn.PlantConfig(velocity_noise_std=0.05, slip_fraction=0.2)
    world = _world()
    _, _, _, plant = core_values(VelocityController(robot=robot), robot, config)
    hits = 0
    for trial in range(300):
        # Start clear but near an obstacle; steps long enough (up to 0.6 s: over 64
        # substeps too) to reach it often.
        while True:
            xy = rng.uniform(-2.6, 2.6, 2)
            gap = world.distance(xy) - robot.radius
            if 0.05 < gap < 0.3:
                break
        heading = rng.uniform(-4, 4)
        u = (float(rng.uniform(-1.5, 1.5)), float(rng.uniform(-1.5, 1.5)))
        if trial % 2:  # half of them aimed at the obstacle, forward
            g = world.distance_gradient(xy)[1]
            heading = math.atan2(-g[1], -g[0]) + rng.uniform(-0.5, 0.5)
            u = (float(rng.uniform(0.3, 1.5)), u[1] / 4)
        state = np.array([*xy, heading, rng.uniform(-0.8, 0.8), rng.uniform(-2, 2)])
        dt = float(rng.choice([0.02, 0.013, 0.1, 0.6]))
        draws = np.concatenate((rng.random(2), rng.standard_normal(2)))
        with_world = trial % 5 != 0
        ref = tn.DifferentialDrive(config, robot=robot, state=state)
        ref._rng = _Given(draws)
        want = ref.step(u, dt, world if with_world else None)
        got, wheels, angles, contact = _core.plant_step(
            plant, state, u, dt, draws, world._inner if with_world else None, robot.footprint
        )
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
        np.testing.assert_allclose(wheels, ref.wheel_speeds, rtol=0, atol=1e-12)
        np.testing.assert_allclose(angles, ref.wheel_angles, rtol=0, atol=1e-12)
        assert (contact is None) == (ref.collision is None)
        if contact is not None:
            hits += 1
            assert contact[0] == pytest.approx(ref.collision.time, abs=1e-12)
            np.testing.assert_allclose(contact[1], ref.collision.state, rtol=0, atol=1e-12)
            assert contact[2] == pytest.approx(ref.collision.clearance, abs=1e-12)
    assert hits > 30  # the contact search was exercised


def _reference_episode(env, steps, actions):
    """The environment's episode re-run on the Python loops and plant (the old per-env
    loop), fed the same plant noise the core drew: ``(states, flags)`` per step."""
    d, robot, nav = env.driver, env.robot, env.config.nav
    sc = env.scenario
    plant = tn.DifferentialDrive(nav.plant, robot=robot, state=np.array([*sc.start, 0.0, 0.0]))
    if nav.plant.noisy:
        count = steps * d.per_step
        plant._rng = _Given(_core.plant_noise(d.plant_seed, count))
    ctrl = VelocityController(nav.pid_config(), robot=robot)
    lo, hi = np.array([robot.v_min, -robot.omega_max]), np.array([robot.v_max, robot.omega_max])
    states, flags, k = [], [], 0
    for a in actions[:steps]:
        sp = np.clip(np.asarray(a, dtype=np.float64), lo, hi)
        collided = reached = False
        for _ in range(d.per_step):
            s = plant.state
            u = ctrl.step((sp[0], sp[1]), (s[3], s[4]))
            s = plant.step(u, d.dt, sc.truth)
            k += 1
            hit = plant.collided
            if sc.movers and not hit:
                hit = bool(
                    metrics.mover_clearance(s[None, :], np.array([k * d.dt]), sc, robot)[0] < 0
                )
            if hit:
                collided = True
                break
            if math.hypot(s[0] - sc.goal[0], s[1] - sc.goal[1]) <= nav.goal_tolerance:
                reached = True
                break
            if k >= d.max_steps:
                break
        states.append(plant.state)
        flags.append((collided, reached, k >= d.max_steps and not (collided or reached)))
        if collided or reached or k >= d.max_steps:
            break
    return np.array(states), flags


def _movers_scenario(seed):
    sc = tn.scenarios.random_forest(0.15, size=(8, 6), seed=seed)
    mover = tn.MovingCircle(position=(4.0, 3.0), velocity=(-0.4, -0.2), radius=0.4)
    return tn.Scenario(sc.world, sc.start, sc.goal, movers=[mover])


@pytest.mark.parametrize(
    "footprint,noisy,movers",
    [(False, False, False), (False, True, True), (True, True, False), (True, False, True)],
)
def test_episodes_match_the_python_loops_and_plant(footprint, noisy, movers):
    robot = tn.Robot(footprint=FOOTPRINT) if footprint else tn.Robot()
    plant = tn.PlantConfig(velocity_noise_std=0.03, slip_fraction=0.1) if noisy else None
    nav = tn.NavConfig(
        robot=robot, sensor=tn.Lidar(beams=16), timeout=4.0, **({"plant": plant} if plant else {})
    )
    source = (
        _movers_scenario
        if movers
        else functools.partial(tn.scenarios.random_forest, 0.25, size=(8, 6))
    )
    env = tgym.NavEnv(source, tgym.EnvConfig(nav=nav))
    rng = np.random.default_rng(3)
    ends = set()
    for episode in range(6):
        env.reset(seed=100 + episode)
        actions = np.column_stack((rng.uniform(0.2, 0.8, 40), rng.uniform(-1, 1, 40)))
        got, flags = [], []
        for a in actions:
            _, _, term, trunc, info = env.step(a)
            got.append(env.state)
            flags.append((info["collided"], info["reached"], trunc))
            if term or trunc:
                break
        want, want_flags = _reference_episode(env, len(got), actions)
        assert flags == want_flags
        np.testing.assert_allclose(np.array(got), want, rtol=0, atol=1e-12)
        ends.add(flags[-1])
    assert (True, False, False) in ends  # some episodes ended on a collision


def test_noise_streams_are_seeded():
    a, b = _core.plant_noise(5, 100), _core.plant_noise(5, 100)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, _core.plant_noise(6, 100))
    assert ((a[:, :2] >= 0) & (a[:, :2] < 1)).all()
    # Standard normal draws: mean ~0, std ~1 over many.
    big = _core.plant_noise(1, 20_000)[:, 2:]
    assert abs(big.mean()) < 0.03 and abs(big.std() - 1.0) < 0.03


def test_bad_inputs_raise_trinav_errors():
    robot = tn.Robot()
    linear, angular, priority, plant = core_values(
        VelocityController(robot=robot), robot, tn.PlantConfig()
    )
    with pytest.raises(tn.InvalidInputError, match="count"):
        _core.plant_noise(0, 1 << 40)  # refused before allocating
    with pytest.raises(tn.InvalidInputError, match="finite"):
        _core.plant_step(plant, [0, 0, 0, 0, 0], (math.nan, 0.0), 0.02, [0, 0, 0, 0])
    with pytest.raises(tn.InvalidInputError, match="dt"):
        _core.plant_step(plant, [0, 0, 0, 0, 0], (0.0, 0.0), 50.0, [0, 0, 0, 0])
    with pytest.raises(tn.InvalidInputError, match="kp"):
        _core.pid_steps(
            {**linear, "kp": math.nan}, angular, priority, np.zeros((1, 2)), np.zeros((1, 2))
        )
    with pytest.raises(tn.InvalidInputError, match="anti_windup"):
        _core.pid_steps(
            {**linear, "anti_windup": "x"}, angular, priority, np.zeros((1, 2)), np.zeros((1, 2))
        )
    env = {
        "per_step": 5, "max_steps": 100, "goal_tolerance": 0.2, "v_min": -0.2, "v_max": 0.8,
        "omega_max": 1.2, "goal_range": 50.0, "top_speed": 1.0, "top_turn_rate": 5.0,
    }  # fmt: skip
    for n in (0, _core.MAX_ENVS + 1, 1 << 62):
        with pytest.raises(tn.InvalidInputError, match="num_envs"):
            _core.EnvBatch(n, linear, angular, priority, plant, env, (16, 8.0, 2 * math.pi))
    with pytest.raises(tn.InvalidInputError, match="ranges"):
        _core.EnvBatch(1 << 16, linear, angular, priority, plant, env, (1 << 20, 8.0, 2 * math.pi))
    with pytest.raises(tn.InvalidInputError, match="per_step"):
        _core.EnvBatch(1, linear, angular, priority, plant, {**env, "per_step": 0.5}, (4, 8.0, 1.0))
    with pytest.raises(tn.InvalidInputError, match="motor_tau"):
        _core.EnvBatch(
            1, linear, angular, priority, {**plant, "motor_tau": -1.0}, env, (4, 8.0, 1.0)
        )


INTERRUPT = """
import math, time
import numpy as np
import trinav as tn
from trinav import _core
from trinav.control.pid import VelocityController
from trinav.gym.batch import core_values

robot = tn.Robot()
ctrl = VelocityController(robot=robot)
linear, angular, priority, plant = core_values(ctrl, robot, tn.PlantConfig())
env = {"per_step": 2000, "max_steps": 10**9, "goal_tolerance": 0.2, "v_min": -0.2, "v_max": 0.8,
       "omega_max": 1.2, "goal_range": 50.0, "top_speed": 1.0, "top_turn_rate": 5.0}
n = 6000  # about 30 s uninterrupted
batch = _core.EnvBatch(n, linear, angular, priority, plant, env, (8, 8.0, 2 * math.pi))
world = tn.World(bounds=(-50.0, 50.0, -50.0, 50.0))
for i in range(n):
    batch.reset(i, (0.0, 0.0, 0.0), (40.0, 40.0), i)
print("ready", flush=True)
try:
    batch.step(np.tile([0.1, 0.5], (n, 1)), np.ones(n, bool), [world._inner] * n)
    print("finished", time.monotonic(), flush=True)
except KeyboardInterrupt:
    print("interrupted", time.monotonic(), flush=True)
"""


def test_ctrl_c_stops_a_long_batch(interrupt_when_ready):
    """SIGINT half a second into a batch step of about 30 s (6000 environments of 2000
    control steps each, the GIL released) raises KeyboardInterrupt within a second."""
    out, err, sent = interrupt_when_ready(INTERRUPT)
    word, when = out.split()
    assert word == "interrupted", (out, err)
    assert float(when) - sent < 1.0, float(when) - sent
