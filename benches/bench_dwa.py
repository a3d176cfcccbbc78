"""One DWA planning step: 800 candidates (20 x 40 samples) x 40 steps (dt 0.1 s, 4 s).

Random forests of 25, 100 and 400 circles at the same density (the map grows with the
count), the robot at the centre heading to a goal 8 m away: the cost per simulated state
should stay flat as obstacles are added, which the nearest-circle index of ``tn.World``
makes so. Rust beside the pure-Python twin; the robot as the default disk (radius 0.3 m)
and, on the same forests, as a rectangular footprint (0.8 m x 0.44 m, the centre 0.2 m from
the rear: each state's clearance is then a footprint query, see ``docs/footprint.md``).

Maps of other shapes (``cases.MAPS``: a box field of turned rectangles, a floor plan of
rooms, the office grid map as boxes), each beside the circle world of the same size, from
the map's start at 0.4 m/s towards its goal: what a step costs per simulated state when the
obstacles are polygons and boxes.

    pytest benches/bench_dwa.py --benchmark-json=bench-dwa.json
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from cases import MAPS, QUICK, circle_peer, dwa_forest, map_scenario

import trinav as tn

CONFIG = tn.DWAConfig(n_v=20, n_omega=40, predict_time=4.0, dt=0.1)
COUNTS = (25,) if QUICK else (25, 100, 400)
AREA_PER_CIRCLE = 12.0  # m^2, about the reference scenario's clutter
#: 0.8 m long, 0.44 m wide, the centre between the wheels 0.2 m from the rear.
RECTANGLE = tn.Robot(footprint=[[0.6, 0.22], [-0.2, 0.22], [-0.2, -0.22], [0.6, -0.22]])
FOOTPRINT_CONFIG = replace(CONFIG, robot=RECTANGLE, robot_radius=None)


@pytest.fixture(scope="module", params=COUNTS, ids=lambda n: f"{n}circles")
def case(request):
    world = dwa_forest(request.param, area_per_circle=AREA_PER_CIRCLE)
    state = np.array([0.0, 0.0, 0.3, 0.4, 0.0])
    goal = (8.0 * np.cos(0.3), 8.0 * np.sin(0.3))
    return request.param, world, state, goal


def simulated_states(planner, state, goal, world) -> int:
    """States the planner simulates: each candidate's rollout up to its first collision
    (the chord rule of ``trinav.control.dwa``: the disk's, or the footprint's with the
    turn's term)."""
    cfg, robot = planner.config, planner.robot
    out = planner.plan(state, goal, world, return_candidates=True)
    model = tn.UnicycleModel(robot.tau_v, robot.tau_omega)
    steps = round(cfg.predict_time / cfg.dt)
    total = 0
    for u in out.candidates.commands:
        traj = model.rollout(state, np.tile(u, (steps, 1)), cfg.dt)
        if robot.footprint is None:
            clear = world.distance(traj[:, :2]) - robot.radius
            reach = np.abs(traj[1:, 3])
        else:
            clear = world.footprint_distance(traj[:, :3], robot.footprint)
            reach = np.abs(traj[1:, 3]) + robot.radius * np.abs(traj[1:, 4])
        chord = reach * cfg.dt / 2 + cfg.safety_margin
        bad = np.flatnonzero(np.minimum(clear[:-1], clear[1:]) < chord)
        total += int(bad[0] + 1) if bad.size else steps
    return total


def run_rust(benchmark, case, config, outline):
    n, world, state, goal = case
    benchmark.group = f"dwa-800x40-{n}circles"
    planner = tn.DWAPlanner(config)
    out = benchmark(planner.plan, state, goal, world)
    states = simulated_states(planner, state, goal, world)
    benchmark.extra_info.update(outline=outline, states=states, n_feasible=out.n_feasible)
    if benchmark.stats is not None:  # None under --benchmark-disable
        benchmark.extra_info["ns_per_state"] = benchmark.stats.stats.median / states * 1e9


def test_rust(benchmark, case):
    run_rust(benchmark, case, CONFIG, "disk")


def test_rust_footprint(benchmark, case):
    run_rust(benchmark, case, FOOTPRINT_CONFIG, "rectangle")


def test_python_twin(benchmark, case):
    n, world, state, goal = case
    benchmark.group = f"dwa-800x40-{n}circles"
    planner = tn.DWAPlanner(CONFIG, backend="python")
    benchmark.pedantic(planner.plan, args=(state, goal, world), rounds=1, iterations=1)


def test_python_twin_footprint(benchmark, case):
    n, world, state, goal = case
    if n != COUNTS[0]:
        pytest.skip("the twin's footprint query is plain Python: the smallest forest only")
    benchmark.group = f"dwa-800x40-{n}circles"
    planner = tn.DWAPlanner(FOOTPRINT_CONFIG, backend="python")
    benchmark.pedantic(planner.plan, args=(state, goal, world), rounds=1, iterations=1)


@pytest.fixture(
    scope="module",
    params=[(m, k) for m in MAPS for k in ("shapes", "circles")],
    ids=lambda p: f"{p[0]}-{p[1]}",
)
def map_case(request):
    name, kind = request.param
    sc = map_scenario(name) if kind == "shapes" else circle_peer(name)
    state = np.array([*sc.start, 0.4, 0.0])
    return name, kind, sc.world, state, sc.goal


def test_rust_map(benchmark, map_case):
    """One step on a map of shapes or on its circle peer (one group per map)."""
    name, kind, world, state, goal = map_case
    benchmark.group = f"dwa-800x40-{name}"
    planner = tn.DWAPlanner(CONFIG)
    out = benchmark(planner.plan, state, goal, world)
    states = simulated_states(planner, state, goal, world)
    benchmark.extra_info.update(world=kind, states=states, n_feasible=out.n_feasible)
    if benchmark.stats is not None:
        benchmark.extra_info["ns_per_state"] = benchmark.stats.stats.median / states * 1e9
