"""Driving on what the robot senses: a lidar scanning the truth, a costmap that learns the
obstacles the map lacks, A* on its costs, replanning when it blocks the path. Collisions
are judged from the logged states by geometry computed here (not by the stack's World),
and the map-only ablation shows that the sensing is what makes the difference."""

from __future__ import annotations

import math

import numpy as np
import pytest

import trinav as tn
from trinav.sim.navigator import NavConfig, Navigator


def _segment_distance(p: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """``(n, m)`` distances from points ``p (n, 2)`` to segments ``seg (m, 4)``."""
    a, b = seg[None, :, :2], seg[None, :, 2:]
    d = b - a
    rel = p[:, None, :] - a
    t = np.clip((rel * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0.0, 1.0)
    return np.hypot(*np.moveaxis(rel - t[..., None] * d, -1, 0))


def _polygon_edges(poly: np.ndarray) -> np.ndarray:
    return np.hstack([poly, np.roll(poly, -1, axis=0)])


def truth_clearance(scenario: tn.Scenario, states: np.ndarray, radius: float) -> np.ndarray:
    """Clearance (m) of the robot disk at each state to every shape of the truth (map and
    unknown), the bounds as walls: circles analytically, polygons, boxes and walls as edges
    with an inside test."""
    p = states[:, :2]
    xmin, xmax, ymin, ymax = scenario.world.bounds
    out = np.min([p[:, 0] - xmin, xmax - p[:, 0], p[:, 1] - ymin, ymax - p[:, 1]], axis=0)
    for w in (scenario.world, scenario.unknown):
        c = w.circles
        if len(c):
            d = np.hypot(p[:, None, 0] - c[None, :, 0], p[:, None, 1] - c[None, :, 1]) - c[:, 2]
            out = np.minimum(out, d.min(axis=1))
        if len(w.walls):
            out = np.minimum(out, _segment_distance(p, w.walls).min(axis=1))
        polys = list(w.polygons) + [
            np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) for x0, x1, y0, y1 in w.boxes
        ]
        for poly in polys:
            d = _segment_distance(p, _polygon_edges(poly)).min(axis=1)
            e = np.roll(poly, -1, axis=0) - poly
            cross = e[None, :, 0] * (p[:, None, 1] - poly[None, :, 1]) - e[None, :, 1] * (
                p[:, None, 0] - poly[None, :, 0]
            )
            inside = (cross >= 0).all(axis=1) | (cross <= 0).all(axis=1)
            out = np.minimum(out, np.where(inside, -d, d))
    return out - radius


UNMAPPED = [
    *(tn.scenarios.unmapped_forest(d, s) for d in (0.05, 0.1) for s in range(3)),
    *(tn.scenarios.unmapped_walls(s, shape) for shape in ("wall", "pocket") for s in range(3)),
]


@pytest.fixture(scope="module")
def unmapped_runs():
    out = {}
    for sc in UNMAPPED:
        out[sc.name] = (
            sc,
            Navigator(NavConfig(architecture="full")).run(sc),
            Navigator(NavConfig(architecture="full", sensor=None)).run(sc),
        )
    return out


@pytest.mark.parametrize("name", [sc.name for sc in UNMAPPED])
def test_unmapped_obstacles_are_sensed_and_avoided(unmapped_runs, name):
    sc, sensed, _ = unmapped_runs[name]
    assert sensed.success, sensed.reason
    assert truth_clearance(sc, sensed.states, sc.robot.radius).min() >= 0.0
    # What the map lacks was seen: the local planners avoided circles over it.
    assert len(sensed.sensed) > 0
    assert len(sensed.scans) == len(sensed.scan_times) > 0


@pytest.mark.parametrize("name", [sc.name for sc in UNMAPPED])
def test_the_map_only_ablation_runs_into_what_the_map_lacks(unmapped_runs, name):
    sc, _, blind = unmapped_runs[name]
    assert blind.collided and not blind.success
    # Judged here: the last logged state touches an unmapped obstacle.
    assert truth_clearance(sc, blind.states[-1:], sc.robot.radius)[0] <= 1e-6
    assert len(blind.scans) == 0 and len(blind.sensed) == 0


@pytest.mark.parametrize("solver", ["scipy", "core"])
def test_the_mpc_restarts_from_the_measured_speed_after_a_recovery(solver):
    """In this pocket the robot meets an unmapped wall at 0.7 m/s; the DWA finds nothing
    feasible and brakes (recovery commands, which bypass the MPC) for a second. The MPC
    used to resume from its last command of 0.7 m/s, its rate limits let it command 0.63
    against the DWA's 0.12, and the robot hit the wall (with either solver)."""
    sc = tn.scenarios.unmapped_walls(5, "pocket")
    cfg = NavConfig(architecture="full", mpc=tn.MPCConfig(solver=solver))
    result = Navigator(cfg).run(sc)
    assert not result.collided, result.reason
    assert truth_clearance(sc, result.states, sc.robot.radius).min() >= 0.0


def test_the_unmapped_wall_forces_a_logged_replan(unmapped_runs):
    sc, run, _ = unmapped_runs[tn.scenarios.unmapped_walls(0, "wall").name]
    blocked = [t for t, why in run.replan_log if why == "blocked"]
    assert blocked and all(0.0 < t < run.times[-1] for t in blocked)
    assert len(run.paths) >= 2 and run.paths[0][0] == 0.0
    # The first path went through the wall; the last one does not.
    walls = sc.unknown.walls
    first, last = run.paths[0][1], run.paths[-1][1]
    assert _crosses(first, walls)
    assert not _crosses(last, walls)
    assert _segment_distance(_dense(last), walls).min() > sc.robot.radius - 0.05


def _crosses(path: np.ndarray, walls: np.ndarray) -> bool:
    """Whether the polyline `path` properly crosses a wall (orientation tests)."""

    def orient(p, q, r):
        return np.sign((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    for a, b in zip(path[:-1], path[1:]):
        for x1, y1, x2, y2 in walls:
            c, d = (x1, y1), (x2, y2)
            if orient(a, b, c) != orient(a, b, d) and orient(c, d, a) != orient(c, d, b):
                return True
    return False


def _dense(path: np.ndarray, step: float = 0.02) -> np.ndarray:
    pts = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, math.ceil(np.hypot(*(b - a)) / step))
        pts.append(a + np.outer(np.arange(1, n + 1) / n, b - a))
    return np.concatenate(pts)


def _gap_world(width: float, angle: float) -> tn.Scenario:
    """A wall of two long boxes across a 12 x 12 m room, turned by `angle` about the centre,
    with a gap of `width` (m) between them at the centre."""
    c, s = math.cos(angle), math.sin(angle)
    half = width / 2
    polys = []
    for lo, hi in ((half, 9.0), (-9.0, -half)):
        pts = np.array([[-0.1, lo], [0.1, lo], [0.1, hi], [-0.1, hi]])
        polys.append(pts @ np.array([[c, s], [-s, c]]) + 6.0)
    world = tn.World(None, (0.0, 12.0, 0.0, 12.0), polygons=polys)
    start = (6.0 - 4.0 * c, 6.0 - 4.0 * s, angle)
    goal = (6.0 + 4.0 * c, 6.0 + 4.0 * s)
    return tn.Scenario(world, start, goal, name=f"gap{width:g}_{angle:.2f}", robot_radius=0.3)


@pytest.mark.parametrize("angle", [0.0, 0.35, math.pi / 4, 1.2])
def test_a_gap_of_two_radii_plus_a_decimetre_is_planned_through_and_driven(angle):
    sc = _gap_world(2 * 0.3 + 0.1, angle)
    run = Navigator(NavConfig(architecture="full")).run(sc)
    assert run.success, run.reason
    assert truth_clearance(sc, run.states, 0.3).min() >= 0.0
    # The robot went through the gap (the wall has no other way round within the room).
    assert np.hypot(*(run.states[:, :2] - 6.0).T).min() < 0.3


def test_the_map_only_grid_declares_that_gap_closed():
    run = Navigator(NavConfig(architecture="full", sensor=None)).run(_gap_world(0.7, 0.0))
    assert run.outcome is tn.Outcome.NO_PATH


def test_paths_keep_clearance_where_there_is_room():
    # One circle in the middle of an open room, start and goal on a line through it: the
    # costmap's cost keeps the path off the inscribed boundary.
    world = tn.World(np.array([[6.0, 6.0, 1.0]]), (0.0, 12.0, 0.0, 12.0))
    sc = tn.Scenario(world, (1.0, 6.0, 0.0), (11.0, 6.0), robot_radius=0.3)
    ep = Navigator(NavConfig(architecture="astar_dwa")).episode(sc)
    ep.sense(0.0)
    raw, _ = ep.plan_global(sc.start_xy)
    gaps = np.hypot(*(raw - 6.0).T) - 1.0 - 0.3
    assert gaps.min() > 0.25


def test_periodic_replanning_is_logged():
    sc = tn.scenarios.unmapped_walls(1, "wall")
    run = Navigator(NavConfig(architecture="astar_dwa", replan_period=2.0)).run(sc)
    periodic = [t for t, why in run.replan_log if why == "periodic"]
    assert len(periodic) >= int(run.times[-1] / 2.0) - 1
    assert np.all(np.diff(periodic) >= 2.0 - 1e-9)


def test_a_sensor_must_be_a_lidar():
    with pytest.raises(tn.InvalidInputError, match="sensor"):
        NavConfig(sensor="lidar")
    with pytest.raises(tn.InvalidInputError, match="cost_weight"):
        NavConfig(cost_weight=-1.0)
    with pytest.raises(tn.InvalidInputError, match="replan_period"):
        NavConfig(replan_period=math.nan)


def test_a_mover_is_in_the_scan_and_in_the_collision_check():
    # An empty room and a mover coming head-on along the robot's route: the lidar sees it
    # where it is at the scan's time, and a robot that does not look (map only) runs into
    # it, judged here from the logged state and the mover's position then.
    world = tn.World(None, (0.0, 12.0, 0.0, 6.0))
    mover = tn.MovingCircle((11.5, 3.0), (-1.0, 0.0), 0.4)
    sc = tn.Scenario(world, (1.0, 3.0, 0.0), (11.0, 3.0), robot_radius=0.3, movers=[mover])
    run = Navigator(NavConfig(architecture="full")).run(sc)
    k = int(np.argmin(np.abs(run.scan_times - 3.0)))
    x, y, th = run.scan_poses[k]
    cx, cy, r = mover.at(run.scan_times[k])
    bearing = math.atan2(cy - y, cx - x) - th
    beam = int(round((bearing % (2 * math.pi)) / (2 * math.pi) * 360)) % 360
    assert run.scans[k][beam] == pytest.approx(math.hypot(cx - x, cy - y) - r, abs=0.02)
    blind = Navigator(NavConfig(architecture="full", sensor=None)).run(sc)
    assert blind.collided and blind.outcome is tn.Outcome.COLLISION
    t, p = blind.times[-1], blind.states[-1, :2]
    assert math.hypot(*(p - mover.at(t)[:2])) <= 0.3 + 0.4 + 1e-9
    assert blind.metrics["min_clearance"] <= 1e-9
