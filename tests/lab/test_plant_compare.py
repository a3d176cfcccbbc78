"""trajectory_deviation against exact answers (a run and a shifted or delayed copy of it),
and the MuJoCo plant's error where mujoco does not import (these run without mujoco)."""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

import trinav as tn
from trinav.lab.plant_compare import trajectory_deviation
from trinav.sim.mujoco_plant import MujocoUnavailableError


@pytest.fixture(scope="module")
def run():
    world = tn.World([[3.0, 1.2, 0.3]], (0.0, 6.0, 0.0, 3.0))
    sc = tn.Scenario(world, (0.7, 1.5, 0.0), (5.3, 1.5), name="corridor")
    return tn.Navigator(tn.NavConfig(sensor=None)).run(sc)


def test_a_run_against_itself_and_a_shifted_copy(run):
    d = trajectory_deviation(run, run)
    assert all(v == 0.0 for v in d.values())
    states = run.states.copy()
    states[:, :2] += (0.03, -0.04)  # 0.05 m away everywhere
    shifted = dataclasses.replace(run, states=states)
    d = trajectory_deviation(run, shifted)
    assert d["max"] == pytest.approx(0.05) and d["rms"] == pytest.approx(0.05)
    assert d["final"] == pytest.approx(0.05)
    assert d["path_max"] <= 0.05 + 1e-12  # the paths are nearer than the same-time points
    assert d["duration"] == 0.0


def test_a_delayed_copy_differs_in_time_not_in_path(run):
    """The same path driven 10 steps later: the same-time gap is the distance covered in
    those steps, the path gap is 0, the duration 10 steps longer."""
    k = 10
    states = np.vstack([np.repeat(run.states[:1], k, axis=0), run.states])
    dt = run.times[1] - run.times[0]
    times = np.arange(len(states)) * dt
    late = dataclasses.replace(run, states=states, times=times)
    d = trajectory_deviation(run, late)
    n = len(run.states)
    gap = np.hypot(*(run.states[:, :2] - states[:n, :2]).T)
    assert d["max"] == pytest.approx(gap.max())
    assert d["path_max"] == pytest.approx(0.0, abs=1e-12)
    assert d["duration"] == pytest.approx(k * dt)


def test_bad_inputs(run):
    with pytest.raises(tn.InvalidInputError, match="NavResult"):
        trajectory_deviation(run, "run")
    other = dataclasses.replace(run, times=run.times * 2.0)
    with pytest.raises(tn.InvalidInputError, match="times"):
        trajectory_deviation(run, other)


def test_without_mujoco_the_plant_says_how_to_install_it(monkeypatch, run):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    config = tn.NavConfig(plant="mujoco")  # the settings need no mujoco
    sc = tn.scenarios.seed()
    with pytest.raises(MujocoUnavailableError, match=r"trinav\[mujoco\]"):
        tn.Navigator(config).run(sc)
    assert issubclass(MujocoUnavailableError, tn.TrinavError)
