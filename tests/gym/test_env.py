"""The Gymnasium environment: the checker, registration, seeded determinism, termination
against an independent geometry library, and a classical baseline that reaches the goal."""

from __future__ import annotations

import functools
import math
import pickle
import subprocess
import sys
import warnings

import numpy as np
import pytest

import trinav as tn

gymnasium = pytest.importorskip("gymnasium")
tgym = pytest.importorskip("trinav.gym")
from gymnasium.utils.env_checker import check_env  # noqa: E402

FOREST = functools.partial(tn.scenarios.random_forest, 0.1, size=(12, 9))
NOISY = tgym.EnvConfig(
    nav=tn.NavConfig(
        plant=tn.PlantConfig(velocity_noise_std=0.02, slip_fraction=0.05),
        sensor=tn.Lidar(beams=64, noise_std=0.01, dropout=0.02),
    )
)


def _check(env):
    with warnings.catch_warnings():
        # Gymnasium suggests [-1, 1] actions; these are the robot's own limits (m/s, rad/s).
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize("source", ["fixed", "generator", "name", "pool"])
def test_check_env_passes(source):
    scenario = {
        "fixed": tn.scenarios.seed(),
        "generator": FOREST,
        "name": "corridor_gap",
        "pool": [tn.scenarios.seed(), FOREST(seed=4)],
    }[source]
    _check(tgym.NavEnv(scenario, NOISY))


def test_gymnasium_make_knows_the_env():
    env = gymnasium.make("trinav/Nav-v0", scenario=tn.scenarios.seed())
    assert isinstance(env.unwrapped, tgym.NavEnv)
    _check(env.unwrapped)  # re-made from its spec: the scenario deep-copies
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    by_module = gymnasium.make("trinav.gym:trinav/Nav-v0")
    by_module.reset(seed=0)
    assert by_module.unwrapped.scenario.name == "seed"  # the default scenario
    vec = gymnasium.make_vec(
        "trinav/Nav-v0", 3, vectorization_mode="vector_entry_point", scenario=FOREST
    )
    assert isinstance(vec, tgym.VecNavEnv) and vec.num_envs == 3


def test_the_module_form_imports_trinav_gym_itself():
    code = (
        "import sys, gymnasium; env = gymnasium.make('trinav.gym:trinav/Nav-v0'); "
        "env.reset(seed=0); assert 'trinav.gym' in sys.modules; print(type(env.unwrapped).__name__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "NavEnv"


def test_spaces_follow_the_robot_and_lidar():
    robot = tn.Robot(radius=0.25, v_max=0.6, v_min=-0.1, omega_max=1.0)
    cfg = tgym.EnvConfig(nav=tn.NavConfig(robot=robot, sensor=tn.Lidar(beams=30, range_max=5.0)))
    env = tgym.NavEnv(tn.scenarios.seed(), cfg)
    np.testing.assert_array_equal(env.action_space.low, np.float32([-0.1, -1.0]))
    np.testing.assert_array_equal(env.action_space.high, np.float32([0.6, 1.0]))
    assert env.observation_space.shape == (34,)
    assert env.observation_space.high[29] == np.float32(5.0)
    obs, _ = env.reset(seed=0)
    # Goal in the robot frame: the seed scenario starts at (0, 0) heading +y, goal (9, 10).
    assert obs[30] == pytest.approx(10.0, abs=1e-5) and obs[31] == pytest.approx(-9.0, abs=1e-5)
    # Out-of-range actions are clipped to the robot's limits, not refused.
    env.step(np.array([5.0, -5.0]))
    assert env.setpoint[0] <= 0.6 and env.setpoint[1] >= -1.0


def _rollout(env, seed, steps):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    states = [env.state]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        out.append(obs)
        states.append(env.state)
        if term or trunc:
            obs, _ = env.reset()
            out.append(obs)
            states.append(env.state)
    return np.stack(out), np.stack(states)


def test_same_seed_same_trajectory_bit_for_bit():
    a = _rollout(tgym.NavEnv(FOREST, NOISY), 7, 120)
    b = _rollout(tgym.NavEnv(FOREST, NOISY), 7, 120)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    c = _rollout(tgym.NavEnv(FOREST, NOISY), 8, 120)
    assert not np.array_equal(a[1][:5], c[1][:5])  # another seed, another forest


def test_seeded_resets_draw_scenarios_deterministically():
    env = tgym.NavEnv(FOREST)
    names = []
    for s in (1, 2, 1):
        env.reset(seed=s)
        names.append(env.scenario.name)
    assert names[0] == names[2] != names[1]
    env.reset(seed=1)
    follow = [env.reset()[1]["scenario"] for _ in range(3)]
    env.reset(seed=1)
    assert [env.reset()[1]["scenario"] for _ in range(3)] == follow
    forced = tn.scenarios.seed()
    env.reset(options={"scenario": forced})
    assert env.scenario is forced


def _shapely_obstacles(world):
    from shapely.geometry import LinearRing, LineString, Polygon, box
    from shapely.ops import unary_union

    xmin, xmax, ymin, ymax = world.bounds
    parts = [LinearRing([(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)])]
    parts += [Polygon(p) for p in world.polygons]
    parts += [box(b[0], b[2], b[1], b[3]) for b in world.boxes]
    parts += [LineString([(w[0], w[1]), (w[2], w[3])]) for w in world.walls]
    return unary_union(parts)


def test_collision_termination_matches_shapely():
    from shapely.geometry import Point

    world = tn.World(
        bounds=(-1.0, 8.0, -3.0, 3.0),
        polygons=[tn.box_polygon((4.0, 0.3), (1.0, 2.0), angle=0.4)],
        walls=np.array([[2.0, -2.5, 2.5, -1.0]]),
    )
    sc = tn.Scenario(world, (0.0, 0.0, 0.0), (7.0, 0.0))
    env = tgym.NavEnv(sc, tgym.EnvConfig(nav=tn.NavConfig(sensor=tn.Lidar(beams=16))))
    obstacles = _shapely_obstacles(world)
    radius = env.robot.radius
    env.reset(seed=0)
    clearances = []
    for _ in range(200):
        _, reward, term, trunc, info = env.step(np.array([0.8, 0.05]))
        clearances.append(obstacles.distance(Point(env.state[:2])) - radius)
        if term or trunc:
            break
    assert term and info["collided"] and not info["reached"]
    assert reward < 0.0
    # Every state before the last is clear; the last is the contact, on the surface.
    assert min(clearances[:-1]) > 0.0
    assert abs(clearances[-1]) < 1e-6
    hit = env.collision
    assert hit is not None and obstacles.distance(Point(hit.state[:2])) == pytest.approx(
        radius, abs=1e-6
    )


def test_goal_termination_and_reward():
    from shapely.geometry import Point

    world = tn.World(bounds=(-2.0, 6.0, -2.0, 2.0))
    sc = tn.Scenario(world, (0.0, 0.0, 0.0), (3.0, 0.0))
    cfg = tgym.EnvConfig(nav=tn.NavConfig(sensor=tn.Lidar(beams=8)), step_penalty=0.01)
    env = tgym.NavEnv(sc, cfg)
    env.reset(seed=0)
    goal, tol = Point(sc.goal), cfg.nav.goal_tolerance
    gaps, total = [Point(env.state[:2]).distance(goal)], 0.0
    for _ in range(200):
        _, reward, term, trunc, info = env.step(np.array([0.5, 0.0]))
        total += reward
        gaps.append(Point(env.state[:2]).distance(goal))
        if term or trunc:
            break
    assert term and info["reached"] and not info["collided"]
    assert gaps[-1] <= tol < min(gaps[:-1])
    steps = len(gaps) - 1
    expected = (gaps[0] - gaps[-1]) * cfg.progress_reward + cfg.goal_reward - 0.01 * steps
    assert total == pytest.approx(expected, abs=1e-9)


def test_time_limit_truncates():
    cfg = tgym.EnvConfig(nav=tn.NavConfig(timeout=1.0, sensor=tn.Lidar(beams=8)))
    env = tgym.NavEnv(tn.scenarios.seed(), cfg)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2))[2:4] for _ in range(10)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    assert env.time == pytest.approx(1.0)


def test_movers_collide():
    world = tn.World(bounds=(-1.0, 10.0, -3.0, 3.0))
    mover = tn.MovingCircle(position=(6.0, 0.0), velocity=(-1.0, 0.0), radius=0.4)
    sc = tn.Scenario(world, (0.0, 0.0, 0.0), (9.0, 0.0), movers=[mover])
    env = tgym.NavEnv(sc, tgym.EnvConfig(nav=tn.NavConfig(sensor=tn.Lidar(beams=8))))
    env.reset(seed=0)
    for _ in range(100):
        *_, term, trunc, info = env.step(np.zeros(2))
        if term or trunc:
            break
    assert info["collided"]
    centre = mover.at(env.time)[:2]
    assert math.hypot(*(env.state[:2] - centre)) < env.robot.radius + mover.radius


@pytest.mark.parametrize("architecture", ["astar_dwa", "full"])
def test_a_classical_baseline_reaches_the_goal(architecture):
    env = gymnasium.make("trinav/Nav-v0", scenario=tn.scenarios.seed())
    policy = tgym.ArchitecturePolicy(architecture)
    env.reset(seed=0)
    for _ in range(1200):
        _, _, term, trunc, info = env.step(policy(env))
        if term or trunc:
            break
    assert info["reached"] and not info["collided"], info
    # The next episode starts the layers afresh.
    env.reset(seed=1)
    policy(env)
    assert policy.episode is not None and len(policy.episode.plan_times) == 1


def test_bad_input_is_refused():
    with pytest.raises(tn.InvalidInputError, match="scenario"):
        tgym.NavEnv(42)
    with pytest.raises(tn.InvalidInputError, match="generator"):
        tgym.NavEnv("no_such_generator")
    with pytest.raises(tn.InvalidInputError, match="sensor"):
        tgym.EnvConfig(nav=tn.NavConfig(sensor=None))
    with pytest.raises(tn.InvalidInputError, match="goal_range"):
        tgym.EnvConfig(goal_range=0.0)
    env = tgym.NavEnv()
    with pytest.raises(tn.InvalidInputError, match="reset"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    with pytest.raises(tn.InvalidInputError, match="action"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(tn.InvalidInputError, match="num_envs"):
        tgym.VecNavEnv(0)


def test_worlds_and_scenarios_pickle():
    sc = tn.scenarios.unmapped_walls(3)
    back = pickle.loads(pickle.dumps(sc))
    assert back == sc
    pts = np.random.default_rng(0).uniform(-1, 15, (50, 2))
    np.testing.assert_array_equal(back.truth.distance(pts), sc.truth.distance(pts))
