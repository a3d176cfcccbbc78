"""Metrics of a navigation run, computed from its logs (never from the navigator's flags).

Units: s, m, m/s, rad. Clearance (``min_clearance``) is the robot's at the logged states:
its disk's, or its footprint's signed distance at each pose, to the truth (the map's
obstacles, those the map lacks, and the movers where they are at each logged time). Jerk
is the second time derivative of the robot's measured linear velocity (m/s^3); angular jerk
that of its angular velocity (rad/s^3); both RMS over the run. Total variation of a
command stream is the sum of the absolute changes between consecutive planning cycles, per
component.

With movers: ``min_mover_clearance`` is the closest approach, the least clearance (m)
between the robot (disk or footprint) and any mover's disk over the logged states
(:func:`mover_clearance`; NaN without movers); ``time_yielding`` (s) is the time the robot
spends nearly stopped while a mover is near (:func:`time_yielding`: ``|v| <``
:data:`YIELD_SPEED` = 0.05 m/s while the clearance to some mover is at most
:data:`YIELD_DISTANCE` = 1.5 m; NaN without movers).

With an estimator (:func:`estimation_errors`): ``estimate_rms_position_error`` (m) and
``estimate_rms_heading_error`` (rad) of the estimate against the truth over the logged
states, ``estimate_final_position_error`` and ``estimate_final_heading_error`` at the last,
``estimate_nees`` the mean normalised estimation error squared of the pose (3 degrees of
freedom: about 3 for a consistent filter) and ``estimator_events`` their count; NaN (0
events) without an estimator."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..kinematics import wrap_angle
from ..robot import Robot

if TYPE_CHECKING:
    from .result import NavResult
    from .scenario import Scenario


def clearance(
    states: NDArray[np.float64],
    scenario: Scenario,
    robot: Robot,
    times: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """Clearance (m) of the robot at each logged state, from exact geometry: the disk's
    (the centre's clearance minus the radius), or with a footprint its signed distance at the
    state's pose ``(x, y, theta)``, to :attr:`Scenario.truth` and, given the states'
    `times` (s), to the movers where they are then."""
    if len(states) == 0:
        return np.zeros(0)
    truth = scenario.truth
    if robot.footprint is not None:
        out = np.atleast_1d(truth.footprint_distance(states[:, :3], robot.footprint))
    else:
        out = np.atleast_1d(truth.distance(states[:, :2])) - robot.radius
    if times is not None and scenario.movers:
        out = np.minimum(out, mover_clearance(states, times, scenario, robot))
    return out


#: A robot slower than this (m/s, ``|v|``) counts as stopped for :func:`time_yielding`.
YIELD_SPEED = 0.05
#: A mover at most this far (m, clearance between robot and mover) counts as near.
YIELD_DISTANCE = 1.5


def mover_clearance(
    states: NDArray[np.float64], times: NDArray[np.float64], scenario: Scenario, robot: Robot
) -> NDArray[np.float64]:
    """Clearance (m) of the robot at each state to the nearest mover at the state's time
    (s); +inf without movers. Exact at those times: the distance between the robot's disk
    (centre distance minus both radii) or its footprint (the signed distance of the mover's
    centre to the placed polygon, negative inside, minus the mover's radius) and each
    mover's disk; negative when they overlap."""
    out = np.full(len(states), np.inf)
    t = np.asarray(times, dtype=np.float64)
    for m in scenario.movers:
        centre = m.positions(t)
        if robot.footprint is None:
            d = np.hypot(*(centre - states[:, :2]).T) - robot.radius
        else:
            d = footprint_point_distance(states[:, :3], centre, robot.footprint)
        out = np.minimum(out, d - m.radius)
    return out


def time_yielding(
    states: NDArray[np.float64],
    times: NDArray[np.float64],
    scenario: Scenario,
    robot: Robot,
    *,
    speed: float = YIELD_SPEED,
    distance: float = YIELD_DISTANCE,
) -> float:
    """Time (s) the robot spends yielding to movers: the sum of the logged steps
    ``times[i + 1] - times[i]`` whose first state ``i`` has ``|v| < speed`` (m/s; the
    linear speed, turning in place counts as stopped) while the robot's clearance to some
    mover (:func:`mover_clearance`) is at most `distance` (m). 0 with fewer than two
    states; NaN without movers (nothing to yield to)."""
    if not scenario.movers:
        return math.nan
    if len(states) < 2:
        return 0.0
    t = np.asarray(times, dtype=np.float64)
    near = mover_clearance(states[:-1], t[:-1], scenario, robot) <= distance
    slow = np.abs(states[:-1, 3]) < speed
    return float(np.diff(t)[near & slow].sum())


def footprint_point_distance(
    poses: NDArray[np.float64], points: NDArray[np.float64], footprint: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Signed distance (m) from ``points[i]`` to the convex `footprint` (robot frame
    vertices) placed at ``poses[i] = (x, y, theta)``: negative inside."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    dx, dy = points[:, 0] - poses[:, 0], points[:, 1] - poses[:, 1]
    local = np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)  # into the robot frame
    a = np.asarray(footprint, dtype=np.float64)
    b = np.roll(a, -1, axis=0)
    e = b - a
    rel = local[:, None, :] - a[None, :, :]
    u = np.clip((rel * e).sum(axis=2) / (e * e).sum(axis=1), 0.0, 1.0)
    gap = rel - u[:, :, None] * e
    dist = np.hypot(gap[..., 0], gap[..., 1]).min(axis=1)
    cross = e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0]
    inside = (cross >= 0).all(axis=1) | (cross <= 0).all(axis=1)
    return np.where(inside, -dist, dist)


def pose_errors(states: NDArray[np.float64], estimates: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(T, 3)`` pose errors ``estimate - truth`` ``(dx, dy, dtheta)`` (m, m, rad; the
    heading's wrapped to (-pi, pi])."""
    e = np.asarray(estimates, dtype=np.float64)[:, :3] - np.asarray(states)[:, :3]
    e[:, 2] = np.angle(np.exp(1j * e[:, 2]))
    return e


def nees(
    states: NDArray[np.float64],
    estimates: NDArray[np.float64],
    covariances: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``(T,)`` normalised estimation error squared of the pose: ``e^T P^-1 e`` with ``e``
    the pose error (:func:`pose_errors`) and ``P`` the pose block of each covariance. For a
    consistent filter each is chi-square with 3 degrees of freedom (mean 3)."""
    e = pose_errors(states, estimates)
    p = np.asarray(covariances, dtype=np.float64)[:, :3, :3]
    return np.einsum("ti,ti->t", e, np.linalg.solve(p, e[:, :, None])[:, :, 0])


def estimation_errors(result: NavResult) -> dict[str, float]:
    """The estimate's metrics (see the module docs); NaN without an estimator."""
    states, est = result.states, result.estimates
    names = (
        "rms_position_error",
        "rms_heading_error",
        "final_position_error",
        "final_heading_error",
        "nees",
    )
    if len(est) == 0 or len(est) != len(states):
        out = {f"estimate_{n}": math.nan for n in names}
    else:
        e = pose_errors(states, est)
        pos = np.hypot(e[:, 0], e[:, 1])
        out = {
            "estimate_rms_position_error": float(np.sqrt(np.mean(pos**2))),
            "estimate_rms_heading_error": float(np.sqrt(np.mean(e[:, 2] ** 2))),
            "estimate_final_position_error": float(pos[-1]),
            "estimate_final_heading_error": float(abs(e[-1, 2])),
            "estimate_nees": float(np.mean(nees(states, est, result.covariances))),
        }
    out["estimator_events"] = len(result.estimator_events)
    return out


def total_variation(commands: NDArray[np.float64]) -> tuple[float, float]:
    """Sum of |change| of (v, omega) between consecutive commands."""
    if len(commands) < 2:
        return 0.0, 0.0
    tv = np.abs(np.diff(commands, axis=0)).sum(axis=0)
    return float(tv[0]), float(tv[1])


def rms_jerk(times: NDArray[np.float64], values: NDArray[np.float64]) -> float:
    """RMS of the second derivative of `values` over `times` (uniform steps)."""
    if len(values) < 3:
        return 0.0
    dt = float(np.median(np.diff(times)))
    second = np.diff(values, n=2) / (dt * dt)
    return float(np.sqrt(np.mean(second**2)))


def timing_summary(samples: NDArray[np.float64]) -> dict[str, float]:
    """Mean, median and 99th percentile (s) of per-call compute times."""
    if len(samples) == 0:
        return {"mean": 0.0, "p50": 0.0, "p99": 0.0}
    return {
        "mean": float(np.mean(samples)),
        "p50": float(np.percentile(samples, 50)),
        "p99": float(np.percentile(samples, 99)),
    }


def compute(result: NavResult, scenario: Scenario, robot: Robot) -> dict[str, Any]:
    """The metrics of one run (see the module docs for definitions)."""
    states, times = result.states, result.times
    steps = np.diff(states[:, :2], axis=0) if len(states) > 1 else np.zeros((0, 2))
    length = float(np.hypot(steps[:, 0], steps[:, 1]).sum())
    clear = clearance(states, scenario, robot, times)
    movers = mover_clearance(states, times, scenario, robot) if scenario.movers else None
    goal = np.asarray(scenario.goal)
    final = states[-1] if len(states) else np.array([*scenario.start, 0.0, 0.0])
    ref_heading = result.final_path_heading
    dwa_tv = total_variation(result.dwa_commands)
    mpc_tv = total_variation(result.mpc_commands)
    astar_length = result.astar_length
    return {
        "success": result.success,
        "collided": result.collided,
        "outcome": result.outcome.value,
        "reason": result.reason,
        "robot_radius": robot.radius,
        "time_to_goal": float(times[-1]) if result.success and len(times) else math.nan,
        "sim_time": float(times[-1]) if len(times) else 0.0,
        "path_length": length,
        "astar_length": astar_length,
        "path_length_ratio": length / astar_length if astar_length else math.nan,
        "min_clearance": float(clear.min()) if len(clear) else math.nan,
        "min_mover_clearance": float(movers.min())
        if movers is not None and len(movers)
        else math.nan,
        "time_yielding": time_yielding(states, times, scenario, robot),
        "mean_speed": float(np.mean(np.abs(states[:, 3]))) if len(states) else 0.0,
        "max_speed": float(np.max(np.abs(states[:, 3]))) if len(states) else 0.0,
        "rms_jerk": rms_jerk(times, states[:, 3]) if len(states) else 0.0,
        "rms_angular_jerk": rms_jerk(times, states[:, 4]) if len(states) else 0.0,
        "dwa_tv_v": dwa_tv[0],
        "dwa_tv_omega": dwa_tv[1],
        "mpc_tv_v": mpc_tv[0],
        "mpc_tv_omega": mpc_tv[1],
        "final_position_error": float(np.hypot(*(final[:2] - goal))),
        "final_heading_error": abs(wrap_angle(float(final[2]) - ref_heading))
        if ref_heading is not None
        else math.nan,
        "replans": result.replans,
        "recoveries": result.recoveries,
        "mpc_fallbacks": result.mpc_fallbacks,
        "cbf_interventions": len(result.cbf_interventions),
        "planning_cycles": len(result.plan_times),
        "time_per_layer": {k: timing_summary(v) for k, v in result.layer_times.items()},
        **estimation_errors(result),
    }
