"""tn.DWAPlanner's `disks`: circles avoided besides the world, at rest or moving at constant
velocity over the rollouts. Checked against the same circles put in the world, between the
Rust core and its twin, and for collision-freedom against the disks where they are at every
moment of the chosen rollout (dense poses along each chord, geometry written here)."""

from __future__ import annotations

import math

import footprint_brute as fb
import numpy as np
import pytest
import test_dwa as base
from hypothesis import given, settings
from hypothesis import strategies as st

import trinav as tn


def split_case(case, rng):
    """The case with a random part of its circles moved out of the world into disks."""
    keep = rng.random(len(case.circles)) < 0.5
    disks = case.circles[~keep]
    return base.replace(case, circles=case.circles[keep]), disks


@settings(max_examples=150, **base.PROPERTY)
@given(base.cases(n_max=(3, 5), max_predict=2.0, touching=0.3), st.sampled_from(base.BACKENDS))
def test_fixed_disks_plan_as_the_same_circles_in_the_world(case, backend):
    whole = case.plan(backend, return_candidates=True)
    part, disks = split_case(case, np.random.default_rng(len(case.circles)))
    split = part.plan(backend, return_candidates=True, disks=disks)
    a, b = whole.candidates, split.candidates
    np.testing.assert_array_equal(a.feasible, b.feasible)
    np.testing.assert_allclose(a.min_clearance, b.min_clearance, rtol=0, atol=1e-12)
    assert (whole.v, whole.omega, whole.recovery) == (split.v, split.omega, split.recovery)


@settings(max_examples=80, **base.PROPERTY)
@given(base.fp_cases(n_max=(3, 5), max_predict=1.5))
def test_fixed_disks_with_a_footprint_plan_as_the_same_circles(case):
    whole = case.plan(return_candidates=True)
    part, disks = split_case(case, np.random.default_rng(len(case.circles) + 7))
    split = part.plan(return_candidates=True, disks=disks)
    np.testing.assert_array_equal(whole.candidates.feasible, split.candidates.feasible)
    np.testing.assert_allclose(
        whole.candidates.min_clearance, split.candidates.min_clearance, rtol=0, atol=1e-12
    )


def moving_disks(rng, state, n):
    """`n` disks around the robot moving at up to 1.5 m/s in random directions."""
    a, d = rng.uniform(0, 2 * math.pi, n), rng.uniform(0.6, 3.0, n)
    h, s = rng.uniform(0, 2 * math.pi, n), rng.uniform(0, 1.5, n)
    return np.column_stack(
        [
            state[0] + d * np.cos(a),
            state[1] + d * np.sin(a),
            rng.uniform(0.05, 0.4, n),
            s * np.cos(h),
            s * np.sin(h),
        ]
    )


def pairwise_point_sd(polys, q):
    """Signed distance of point ``q[i]`` to convex polygon ``polys[i]`` (n, k, 2): the
    nearest edge segment; inside (on the inner side of every edge line), minus it."""
    nxt = np.roll(polys, -1, axis=1)
    d = fb.seg_dist(q[:, None, :], polys, nxt).min(axis=1)
    e, w = nxt - polys, q[:, None, :] - polys
    cross = e[..., 0] * w[..., 1] - e[..., 1] * w[..., 0]
    inside = (cross >= 0).all(axis=1) | (cross <= 0).all(axis=1)
    return np.where(inside, -d, d)


def disk_gaps(case, poses, times, disks):
    """Smallest clearance of the robot (disk or footprint) at `poses` at `times` (s) from
    the `disks` where they are then."""
    poses, times = np.asarray(poses, float), np.asarray(times, float)
    low = math.inf
    outlines = None
    if isinstance(case, base.FootprintCase):
        outlines = fb.placed(case.footprint, poses)
    for x, y, r, vx, vy in disks:
        centres = np.column_stack([x + vx * times, y + vy * times])
        if outlines is not None:
            gap = pairwise_point_sd(outlines, centres) - r
        else:
            gap = np.hypot(*(centres - poses[:, :2]).T) - r - case.cfg.robot_radius
        low = min(low, float(gap.min()))
    return low


def swept(traj, dt, k=12):
    """Poses (linear in the pose along each chord) and their times."""
    poses, times = [], []
    for i in range(len(traj) - 1):
        a, b = traj[i, :3], traj[i + 1, :3]
        turn = (b[2] - a[2] + math.pi) % (2 * math.pi) - math.pi
        for j in range(k + 1):
            s = j / k
            poses.append((a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * turn))
            times.append((i + s) * dt)
    return poses, times


def check_moving(case, backend="rust"):
    rng = np.random.default_rng(int(abs(case.state[0]) * 1e6) % 2**32)
    disks = moving_disks(rng, case.state, int(rng.integers(1, 6)))
    out = case.plan(backend, return_candidates=True, disks=disks)
    cands = out.candidates
    cfg = case.cfg
    for j in np.flatnonzero(cands.feasible):
        traj = base.checked_part(cands.trajectories[j], case.goal, cfg.arrival_radius)
        poses, times = swept(traj, cfg.dt)
        assert disk_gaps(case, poses, times, disks) >= cfg.safety_margin - 1e-9
    return out, disks


@settings(max_examples=120, **base.PROPERTY)
@given(base.cases(n_max=(3, 5), max_predict=2.0))
def test_feasible_rollouts_keep_the_margin_from_moving_disks(case):
    check_moving(case)


@settings(max_examples=60, **base.PROPERTY)
@given(base.fp_cases(n_max=(3, 5), max_predict=1.5))
def test_footprint_rollouts_keep_the_margin_from_moving_disks(case):
    check_moving(case)


def twins_agree(case, disks):
    """Plan with both backends beside `disks`; the same feasibility, clearances (to 1e-9 m)
    and recovery flag. Returns the two results."""
    rust = case.plan("rust", return_candidates=True, disks=disks)
    py = case.plan("python", return_candidates=True, disks=disks)
    np.testing.assert_array_equal(rust.candidates.feasible, py.candidates.feasible)
    np.testing.assert_allclose(
        rust.candidates.min_clearance, py.candidates.min_clearance, rtol=0, atol=1e-9
    )
    assert rust.recovery == py.recovery
    return rust, py


@settings(max_examples=100, **base.PROPERTY)
@given(base.cases(n_max=(3, 5), max_predict=2.0, touching=0.3))
def test_twins_agree_with_moving_disks(case):
    rng = np.random.default_rng(len(case.circles))
    disks = moving_disks(rng, case.state, 4)
    rust, py = twins_agree(case, disks)
    if rust.recovery:
        assert (rust.v, rust.omega) == (py.v, py.omega)


@settings(max_examples=40, **base.PROPERTY)
@given(base.fp_cases(n_max=(3, 5), max_predict=1.5))
def test_footprint_twins_agree_with_moving_disks(case):
    rng = np.random.default_rng(len(case.circles) + 3)
    twins_agree(case, moving_disks(rng, case.state, 3))


def test_a_disk_crossing_ahead_changes_the_choice():
    # Nothing in the world; a mover crosses 1.5 m ahead from the right, reaching the robot's
    # line about when the robot would: the straight run is no longer taken, and most
    # candidates are out.
    planner = tn.DWAPlanner(tn.DWAConfig(n_v=7, n_omega=15))
    world = tn.World(np.zeros((0, 3)), bounds=(-10, 10, -10, 10))
    state = np.array([0.0, 0.0, 0.0, 0.5, 0.0])
    free = planner.plan(state, (8.0, 0.0), world, return_candidates=True)
    mover = np.array([[1.5, -1.0, 0.3, 0.0, 0.5]])
    busy = planner.plan(state, (8.0, 0.0), world, disks=mover, return_candidates=True)
    assert abs(free.omega) < 1e-9 and abs(busy.omega) > 0.1
    assert busy.n_feasible < free.n_feasible / 4
    # At rest where the mover starts, the disk leaves nearly every candidate feasible.
    parked = planner.plan(state, (8.0, 0.0), world, disks=mover[:, :3])
    assert parked.n_feasible >= free.n_feasible - 2
    # The same disk at rest far behind its path changes nothing.
    still = planner.plan(state, (8.0, 0.0), world, disks=[[-6.0, 6.0, 0.3]])
    assert (still.v, still.omega) == (free.v, free.omega)


@pytest.mark.parametrize(
    "disks, words",
    [
        (np.zeros((2, 4)), "shape"),
        ([[1.0, 0.0, math.nan]], "disks r"),
        ([[1.0, 0.0, 0.3, math.inf, 0.0]], "disks vx"),
        ([[1.0, 0.0, -0.3]], "radius must be >= 0"),
        (np.zeros((tn._validate.MAX_DISKS + 1, 3)), "at most"),
    ],
)
def test_bad_disks_are_refused(disks, words):
    world = tn.World(np.zeros((0, 3)), bounds=(-5, 5, -5, 5))
    with pytest.raises(tn.InvalidInputError, match=words):
        tn.DWAPlanner().plan([0, 0, 0, 0, 0], (3, 0), world, disks=disks)
