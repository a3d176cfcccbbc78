"""VecNavEnv: n episodes in one step (one Rust call for the scans) match n NavEnvs step for
step, bit for bit, through episode ends and Gymnasium's next-step autoreset."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import trinav as tn

gymnasium = pytest.importorskip("gymnasium")
tgym = pytest.importorskip("trinav.gym")

FOREST = functools.partial(tn.scenarios.random_forest, 0.2, size=(8, 6))


def _config(noisy):
    lidar = tn.Lidar(beams=48, noise_std=0.01, dropout=0.02) if noisy else tn.Lidar(beams=48)
    plant = tn.PlantConfig(velocity_noise_std=0.02, slip_fraction=0.05) if noisy else None
    nav = tn.NavConfig(sensor=lidar, timeout=3.0, **({"plant": plant} if plant else {}))
    return tgym.EnvConfig(nav=nav)


@pytest.mark.parametrize("noisy", [False, True])
def test_vector_matches_single_envs_bit_for_bit(noisy):
    n, seed, steps = 4, 11, 70
    cfg = _config(noisy)
    vec = tgym.VecNavEnv(n, FOREST, cfg)
    singles = [tgym.NavEnv(FOREST, cfg) for _ in range(n)]
    obs, infos = vec.reset(seed=seed)
    for i, env in enumerate(singles):
        o, info = env.reset(seed=seed + i)
        np.testing.assert_array_equal(obs[i], o)
        assert infos["scenario"][i] == info["scenario"]
    assert len(set(infos["scenario"])) == n  # each sub-environment draws its own forest
    rng = np.random.default_rng(0)
    done = np.zeros(n, dtype=bool)
    ends = 0
    for _ in range(steps):
        # Mostly forward, so that some episodes collide or time out and autoreset.
        actions = np.column_stack((rng.uniform(0.3, 0.8, n), rng.uniform(-1.2, 1.2, n)))
        obs, rewards, term, trunc, infos = vec.step(actions)
        for i, env in enumerate(singles):
            if done[i]:
                o, _ = env.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, _ = env.step(actions[i])
            np.testing.assert_array_equal(obs[i], o)
            np.testing.assert_array_equal(vec.states[i], env.state)
            assert (rewards[i], term[i], trunc[i]) == (r, te, tr)
            assert infos["time"][i] == env.time
        done = term | trunc
        ends += int(done.sum())
    assert ends >= n  # the comparison went through resets
    assert vec.observation_space.contains(obs)


def test_vector_spaces_and_seeds():
    vec = tgym.VecNavEnv(3, tn.scenarios.seed(), _config(False))
    assert vec.single_observation_space.shape == (52,)
    assert vec.observation_space.shape == (3, 52) and vec.action_space.shape == (3, 2)
    a, _ = vec.reset(seed=[5, None, 6])
    assert a.shape == (3, 52)
    with pytest.raises(tn.InvalidInputError, match="seed"):
        vec.reset(seed=[1, 2])
    with pytest.raises(tn.InvalidInputError, match="actions"):
        vec.step(np.zeros((2, 2)))


def test_vector_same_seed_same_episodes_bit_for_bit():
    def run():
        vec = tgym.VecNavEnv(3, FOREST, _config(True))
        obs, _ = vec.reset(seed=21)
        rng = np.random.default_rng(1)
        out = [obs]
        for _ in range(40):
            actions = np.column_stack((rng.uniform(0.3, 0.8, 3), rng.uniform(-1.2, 1.2, 3)))
            out.append(vec.step(actions)[0])
            out.append(vec.states)
        return out

    a, b = run(), run()
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_vector_bad_actions_are_refused_before_anything_moves():
    vec = tgym.VecNavEnv(3, tn.scenarios.seed(), _config(False))
    with pytest.raises(tn.InvalidInputError, match="reset"):
        vec.step(np.zeros((3, 2)))
    vec.reset(seed=0)
    before = vec.states
    bad = np.zeros((3, 2))
    bad[2, 1] = np.nan
    with pytest.raises(tn.InvalidInputError, match="action 2"):
        vec.step(bad)
    np.testing.assert_array_equal(vec.states, before)
    with pytest.raises(tn.InvalidInputError, match="actions"):
        vec.step([["a", "b"]] * 3)
    with pytest.raises(tn.InvalidInputError, match="actions"):
        vec.step(np.zeros((3, 3)))
    assert vec.drivers[0].time == 0.0
    env = tgym.NavEnv(tn.scenarios.seed(), _config(False))
    env.reset(seed=0)
    for action in (["a", "b"], np.zeros(3), [np.inf, 0.0]):
        with pytest.raises(tn.InvalidInputError, match="action"):
            env.step(action)
    assert env.time == 0.0


def test_a_refused_step_does_not_autoreset():
    world = tn.World(bounds=(-1.0, 0.6, -1.0, 1.0))
    sc = tn.Scenario(world, (0.0, 0.0, 0.0), (0.3, 0.5))
    cfg = tgym.EnvConfig(nav=tn.NavConfig(sensor=tn.Lidar(beams=8)))
    vec, twin = tgym.VecNavEnv(2, sc, cfg), tgym.VecNavEnv(2, sc, cfg)
    drive = np.array([[0.8, 0.0], [0.0, 0.0]])  # the first into the wall, the second stays
    for v in (vec, twin):
        v.reset(seed=3)
        for _ in range(20):
            _, _, term, _, info = v.step(drive)
            if term[0]:
                break
        assert info["collided"][0] and not term[1]
    steps = vec.drivers[0].steps
    with pytest.raises(tn.InvalidInputError, match="action 1"):
        vec.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    assert vec.drivers[0].collided and vec.drivers[0].steps == steps  # not reset
    # A NaN action of a sub-environment that autoresets is ignored, like its action.
    a, b = vec.step(np.array([[np.nan, 0.0], [0.0, 0.0]])), twin.step(drive)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(vec.states, twin.states)
