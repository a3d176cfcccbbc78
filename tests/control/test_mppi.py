"""tn MPPI planner: the Rust core against its NumPy twin on the same noise, seeded
determinism, limits, collision-freedom of the optimal rollout against exact geometry
(shapely, written here), and refused bad input (tests/sim/test_mppi_nav.py drives it)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import trinav as tn
from trinav.control.mppi import CRITICS, MPPIConfig, MPPIPlanner
from trinav.reference.mppi import ReferenceMPPI, world_clearance

BOOLS = ("collision_free", "fallback")


def random_case(seed: int):
    """A random world of circles, a state, a goal, maybe a path, disks and a nominal."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 12))
    circles = np.column_stack(
        [rng.uniform(-1, 7, n), rng.uniform(-4, 4, n), rng.uniform(0.1, 0.6, n)]
    )
    circles = circles[np.hypot(circles[:, 0], circles[:, 1]) > circles[:, 2] + 0.4]
    world = tn.World(circles=circles.reshape(-1, 3), bounds=(-3.0, 9.0, -5.0, 5.0))
    state = np.array(
        [0.0, 0.0, rng.uniform(-math.pi, math.pi), rng.uniform(-0.2, 0.8), rng.uniform(-1, 1)]
    )
    goal = (float(rng.uniform(4, 8)), float(rng.uniform(-3, 3)))
    path = None
    if seed % 2:
        mid = rng.uniform([1, -3], [4, 3], (int(rng.integers(1, 4)), 2))
        path = np.vstack([[0.0, 0.0], mid, goal])
    disks = None
    if seed % 3 == 0:
        m = int(rng.integers(1, 4))
        disks = np.column_stack(
            [
                rng.uniform(1, 5, m),
                rng.uniform(-3, 3, m),
                rng.uniform(0.1, 0.4, m),
                rng.uniform(-1, 1, m),
                rng.uniform(-1, 1, m),
            ]
        )
    cfg = MPPIConfig(
        samples=int(rng.integers(1, 90)),
        steps=int(rng.integers(1, 30)),
        smoothing=int(rng.choice([1, 3, 5, 7])),
        temperature=float(rng.uniform(0.01, 1.0)),
        seed=seed,
    )
    planner = MPPIPlanner(cfg)
    nominal = None
    if seed % 4 == 1:
        nominal = rng.uniform([-0.3, -1.5], [1.0, 1.5], (cfg.steps, 2))
    return planner, world, state, goal, path, disks, nominal


@pytest.mark.parametrize("seed", range(40))
def test_core_and_twin_agree_on_the_same_noise(seed):
    planner, world, state, goal, path, disks, nominal = random_case(seed)
    noise = planner.noise(seed)
    a = planner._core.plan(state, goal, world._inner, path, disks, nominal, noise, 0)
    twin = ReferenceMPPI(planner.core_values(), world_clearance(world))
    b = twin.plan(state, goal, path, disks, nominal, noise)
    assert set(a) == set(b)
    for key in a:
        if key in BOOLS:
            assert a[key] == b[key], key
        else:
            np.testing.assert_allclose(
                np.asarray(a[key], dtype=np.float64),
                np.asarray(b[key], dtype=np.float64),
                rtol=1e-9,
                atol=1e-9,
                err_msg=key,
            )


def test_python_backend_gives_the_core_answer():
    _, world, state, goal, path, disks, _ = random_case(3)
    cfg = MPPIConfig(samples=64, steps=15, seed=4)
    ra, rb = MPPIPlanner(cfg), MPPIPlanner(cfg, backend="python")
    for _ in range(3):  # the warm start too
        a = ra.plan(state, goal, world, path, disks=disks)
        b = rb.plan(state, goal, world, path, disks=disks)
        np.testing.assert_allclose(a.sequence, b.sequence, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(a.costs, b.costs, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("seed", [3, 6])
def test_plans_do_not_depend_on_the_threads_and_match_the_twin(seed):
    """Several blocks of samples (301: not a multiple of the core's lanes or blocks), on 1, 2
    and 3 threads: the same noise and the same plans, bit for bit, over warm-started
    cycles; and the twin's answer on that noise."""
    _, world, state, goal, path, disks, _ = random_case(seed)
    runs = []
    for threads in (1, 2, 3):
        p = MPPIPlanner(MPPIConfig(samples=301, steps=25, seed=seed, threads=threads))
        assert p.core_values()["threads"] == threads
        runs.append((p.noise(5), [p.plan(state, goal, world, path, disks=disks) for _ in range(3)]))
    for noise, plans in runs[1:]:
        np.testing.assert_array_equal(noise, runs[0][0])
        for x, y in zip(plans, runs[0][1]):
            for key in ("sequence", "trajectory", "costs", "critics", "weights"):
                np.testing.assert_array_equal(getattr(x, key), getattr(y, key), err_msg=key)
    p = MPPIPlanner(MPPIConfig(samples=301, steps=25, seed=seed, threads=2))
    noise = p.noise(seed)
    a = p._core.plan(state, goal, world._inner, path, disks, None, noise, 0)
    b = ReferenceMPPI(p.core_values(), world_clearance(world)).plan(
        state, goal, path, disks, None, noise
    )
    for key in ("sequence", "trajectory", "costs", "critics", "weights"):
        np.testing.assert_allclose(a[key], b[key], rtol=1e-9, atol=1e-9, err_msg=key)


def test_noise_is_seeded_and_sample_zero_is_the_nominal():
    p = MPPIPlanner(MPPIConfig(samples=50, steps=10, seed=9))
    a, b = p.noise(3), p.noise(3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, p.noise(4))
    assert not np.array_equal(a, MPPIPlanner(MPPIConfig(samples=50, steps=10)).noise(3))
    assert a.shape == (50, 10, 2) and not a[0].any()


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**130), cycle=st.integers(0, 2**70))
def test_cycle_seeds_are_numpys_seed_sequence(seed, cycle):
    """The core's hash is NumPy's SeedSequence((seed, cycle)) word for word, on seeds and
    cycles of one to five 32-bit words."""
    planner = MPPIPlanner(MPPIConfig(seed=seed, samples=2, steps=2))
    want = np.random.SeedSequence((seed, cycle)).generate_state(1, np.uint64)[0]
    assert planner.cycle_seed(cycle) == int(want)


def test_cycle_seed_refuses_bad_cycles():
    planner = MPPIPlanner()
    for bad in (-1, 1.0, "3", True):
        with pytest.raises(tn.InvalidInputError, match="cycle"):
            planner.cycle_seed(bad)


def test_plans_are_deterministic_and_warm_started():
    _, world, state, goal, path, disks, _ = random_case(5)

    def run():
        p = MPPIPlanner(MPPIConfig(samples=200, seed=2))
        return [p.plan(state, goal, world, path, disks=disks) for _ in range(3)]

    a, b = run(), run()
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.sequence, y.sequence)
        np.testing.assert_array_equal(x.costs, y.costs)
    # The second cycle samples around the first's result shifted by a step: its sample 0
    # (zero noise) is that shifted sequence, clipped from the state.
    c0 = MPPIPlanner(MPPIConfig(samples=200, seed=2))
    first = c0.plan(state, goal, world, path, disks=disks)
    shifted = np.vstack([first.sequence[1:], first.sequence[-1:]])
    assert c0._nominal is not None
    np.testing.assert_array_equal(c0._nominal, shifted)


def test_sequences_keep_the_robot_limits():
    robot = tn.Robot(v_max=0.6, omega_max=0.9, accel_v=0.8, accel_omega=2.0)
    cfg = MPPIConfig(samples=300, noise_v=1.0, noise_omega=2.0, robot=robot)
    p = MPPIPlanner(cfg)
    world = tn.World(circles=np.zeros((0, 3)), bounds=(-10, 10, -10, 10))
    state = np.array([0.0, 0.0, 0.0, 0.3, -0.2])
    out = p.plan(state, (5.0, 5.0), world)
    u = out.sequence
    assert (u[:, 0] >= robot.v_min - 1e-12).all() and (u[:, 0] <= robot.v_max + 1e-12).all()
    assert (np.abs(u[:, 1]) <= robot.omega_max + 1e-12).all()
    prev = np.vstack([state[3:5], u[:-1]])
    assert (np.abs(u[:, 0] - prev[:, 0]) <= robot.accel_v * cfg.dt + 1e-12).all()
    assert (np.abs(u[:, 1] - prev[:, 1]) <= robot.accel_omega * cfg.dt + 1e-12).all()
    assert out.weights.sum() == pytest.approx(1.0)
    assert out.critics.shape == (300, len(CRITICS))


def test_the_optimal_rollout_is_collision_free_against_exact_geometry():
    from shapely.geometry import LineString, Point, box
    from shapely.ops import unary_union

    checked = 0
    for seed in range(30):
        planner, world, state, goal, path, _, _ = random_case(seed)
        planner = MPPIPlanner(MPPIConfig(samples=200, seed=seed))
        out = planner.plan(state, goal, world, path)
        if not out.collision_free:
            # Only when the robot starts too close for any rollout.
            assert world.distance(state[:2]) - planner.robot.radius < 0.2
            continue
        r = planner.robot.radius + planner.config.safety_margin
        xy = out.trajectory[:, :2]
        # Circumscribed polygons: shapely's distance never exceeds the true one.
        k = math.cos(math.pi / 256)
        obstacles = unary_union([Point(c[:2]).buffer(c[2] / k, 64) for c in world.circles])
        line = LineString(xy) if len(xy) > 1 and np.ptp(xy, axis=0).any() else Point(xy[0])
        if not obstacles.is_empty:
            assert line.distance(obstacles) >= r - 1e-9, seed
        xmin, xmax, ymin, ymax = world.bounds
        assert box(xmin + r, ymin + r, xmax - r, ymax - r).buffer(1e-9).contains(line), seed
        checked += 1
    assert checked >= 20


@pytest.mark.parametrize(
    "bad",
    [
        {"samples": 0},
        {"steps": 0},
        {"temperature": 0.0},
        {"temperature": math.nan},
        {"smoothing": 4},
        {"noise_v": -1.0},
        {"samples": 1 << 20, "steps": 1000},
        {"weights": {"goal": -1.0}},
        {"weights": {"nope": 1.0}},
        {"dt": 0.5},
        {"samples": 1.5},
        {"threads": -1},
        {"threads": 1000},
    ],
)
def test_bad_config_is_refused(bad):
    with pytest.raises(tn.InvalidInputError):
        MPPIPlanner(MPPIConfig(**bad))


def test_bad_plan_input_is_refused():
    p = MPPIPlanner(MPPIConfig(samples=8, steps=5))
    world = tn.World(circles=np.zeros((0, 3)), bounds=(-5, 5, -5, 5))
    s = np.zeros(5)
    for call in (
        lambda: p.plan([math.nan, 0, 0, 0, 0], (1, 1), world),
        lambda: p.plan(s, (math.inf, 1), world),
        lambda: p.plan(s, (1, 1), "world"),
        lambda: p.plan(s, (1, 1), world, path=np.zeros((0, 2))),
        lambda: p.plan(s, (1, 1), world, disks=[[1, 1, -0.1]]),
        lambda: p._core.plan(s, (1, 1), world._inner, None, None, None, np.zeros((8, 4, 2)), 0),
        lambda: p._core.plan(s, (1, 1), world._inner, None, None, np.zeros((4, 2)), None, 0),
        lambda: p._core.plan(
            s, (1, 1), world._inner, None, None, None, np.full((8, 5, 2), math.nan), 0
        ),
    ):
        with pytest.raises(tn.InvalidInputError):
            call()
