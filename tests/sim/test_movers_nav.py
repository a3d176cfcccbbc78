"""Driving among movers: the stack tracks them from the lidar, predicts them at constant
velocity and avoids them in time. Collisions are judged here from the logged robot states and
the movers' known motion (``position + velocity * t``, written out in the test), at every
logged time and between them; the map-only and "no prediction" ablations collide on the
same scenarios."""

from __future__ import annotations

import math

import numpy as np
import pytest

import trinav as tn
from trinav.sim.navigator import NavConfig, Navigator


def mover_gaps(scenario: tn.Scenario, times: np.ndarray, states: np.ndarray, radius: float):
    """Smallest gap (m) between the robot disk and any mover over the run: at the logged
    times and at 4 points between each two (the robot's centre and every mover moving
    linearly in between), from the movers' own position and velocity."""
    k = np.linspace(0.0, 1.0, 5)[:-1]
    t = (times[:-1, None] + k * np.diff(times)[:, None]).ravel()
    t = np.append(t, times[-1])
    p = np.column_stack([np.interp(t, times, states[:, 0]), np.interp(t, times, states[:, 1])])
    low = math.inf
    for m in scenario.movers:
        assert type(m) is tn.MovingCircle
        cx = m.position[0] + m.velocity[0] * t
        cy = m.position[1] + m.velocity[1] * t
        low = min(low, float((np.hypot(p[:, 0] - cx, p[:, 1] - cy) - m.radius - radius).min()))
    return low


CASES = [
    *(("crossing", s) for s in range(4)),
    *(("head_on", s) for s in range(4)),
]


def run(kind: str, seed: int, **cfg):
    scenario = getattr(tn.scenarios, kind)(seed)
    result = Navigator(NavConfig(**cfg)).run(scenario)
    gap = mover_gaps(scenario, result.times, result.states, result.robot.radius)
    return scenario, result, gap


@pytest.mark.parametrize("kind, seed", CASES)
def test_tracked_movers_are_avoided(kind, seed):
    scenario, result, gap = run(kind, seed)
    assert result.success, result.reason
    assert gap > 0.0, gap
    # The stack's own record agrees with the judgement made here.
    assert result.metrics["min_mover_clearance"] == pytest.approx(
        mover_gaps(scenario, result.times, result.states, result.robot.radius), abs=0.02
    )
    # The tracker saw the mover: a confirmed track near it, moving as it does.
    mover = scenario.movers[0]
    seen = [
        tr
        for t, tracks in result.tracks
        for tr in tracks
        if math.dist(tr.position, mover.at(t)[:2]) < 0.3
    ]
    assert seen, "the mover was never tracked"
    err = min(math.dist(tr.velocity, mover.velocity) for tr in seen)
    assert err < 0.1, err


@pytest.mark.parametrize("kind, seed", CASES)
def test_the_map_only_stack_collides_with_the_movers(kind, seed):
    _, result, gap = run(kind, seed, sensor=None)
    assert result.collided and result.outcome is tn.Outcome.COLLISION
    assert gap < 0.02  # judged here too (the last logged state touches the mover)


@pytest.mark.parametrize("seed", range(4))
def test_without_prediction_the_crossing_mover_hits(seed):
    """The "no prediction" ablation: the same tracks, each a disk at rest where it is now."""
    _, result, gap = run("crossing", seed, movers="static")
    assert result.collided, result.reason
    assert gap < 0.02


@pytest.mark.parametrize("seed", range(2))
def test_the_oracle_ablation_reaches_the_goal(seed):
    _, result, gap = run("crossing", seed, movers="oracle")
    assert result.success and gap > 0.0
    assert result.tracks == []  # the truth, no tracker


@pytest.mark.parametrize("seed", range(2))
def test_beams_on_a_tracked_mover_mark_nothing(seed):
    """Marks from a tracked mover do not stay. The head-on world has no static obstacles,
    so every mark would be the mover's: the run ends with none, while the same logged scans
    fed to a costmap without the mask mark hundreds of cells on the way and keep some."""
    scenario, result, _ = run("head_on", seed)
    assert len(result.sensed) == 0
    plain = tn.Costmap(scenario.world, result.robot.inscribed_radius, NavConfig().costmap)
    peak = 0
    for ranges, pose in zip(result.scans, result.scan_poses):
        plain.update(pose, ranges, result.beam_angles, NavConfig().sensor.range_max)
        peak = max(peak, len(plain.sensed_points()))
    assert peak > 100 and len(plain.sensed_points()) > 0


def test_bad_mover_source_is_refused():
    with pytest.raises(tn.InvalidInputError, match="movers must be one of"):
        NavConfig(movers="psychic")
    assert NavConfig(movers="oracle").movers is tn.MoverSource.ORACLE
