"""The navigation stack's per-cycle and per-episode cost on the reference scenario.

- one planning cycle: DWA (default config, 231 candidates x 20 steps) then the N=2 MPC, from
  states logged along a real run (so the MPC warm start is what it would be);
- the MPC solve alone, from the same states;
- a whole episode (about 23 s of simulated driving, 10 Hz planning, 50 Hz control);
- one planning cycle with sensing on a scenario whose map lacks obstacles: the lidar scan,
  the costmap update, the DWA and the MPC on the sensed world, from states of a real run
  (with the map-only cycle on the same states beside it);
- one planning cycle among 10 movers: the scan, the tracker, the costmap, the DWA and the
  MPC avoiding the tracks in time, along a real run (beside the same cycle without movers'
  tracking: the map-only stack on the same states).

    pytest benches/bench_navigation.py --benchmark-json=bench-nav.json
"""

from __future__ import annotations

import itertools
from dataclasses import replace

import pytest

import trinav as tn
from trinav.sim.navigator import NavConfig, Navigator

GROUP_CYCLE = "planning-cycle"
GROUP_EPISODE = "episode"


@pytest.fixture(scope="module")
def logged():
    sc = tn.scenarios.seed()
    result = Navigator(NavConfig()).run(sc)
    states = result.states[:: round(NavConfig().control_rate / NavConfig().planning_rate)]
    return sc, states[5:-5]


def test_dwa_plus_mpc_cycle(benchmark, logged):
    sc, states = logged
    benchmark.group = GROUP_CYCLE
    dwa = tn.DWAPlanner(NavConfig().dwa_config())
    mpc = tn.MPCController(NavConfig().mpc_config())
    cycle = itertools.cycle(states)

    def one_cycle():
        s = next(cycle)
        out = dwa.plan(s, sc.goal, sc.world)
        return mpc.solve(s, out.trajectory, out.v, out.omega, sc.world)

    benchmark(one_cycle)


def test_dwa_only_cycle(benchmark, logged):
    sc, states = logged
    benchmark.group = GROUP_CYCLE
    dwa = tn.DWAPlanner(NavConfig().dwa_config())
    cycle = itertools.cycle(states)
    benchmark(lambda: dwa.plan(next(cycle), sc.goal, sc.world))


def test_mpc_solve(benchmark, logged):
    sc, states = logged
    benchmark.group = GROUP_CYCLE
    dwa = tn.DWAPlanner(NavConfig().dwa_config())
    cases = [(s, dwa.plan(s, sc.goal, sc.world)) for s in states]
    mpc = tn.MPCController(NavConfig().mpc_config())
    cycle = itertools.cycle(cases)

    def solve():
        s, out = next(cycle)
        return mpc.solve(s, out.trajectory, out.v, out.omega, sc.world)

    benchmark(solve)
    benchmark.extra_info.update(fallbacks=mpc.fallbacks, solves=mpc.solves)


@pytest.mark.parametrize("architecture", ["full", "astar_dwa", "astar"])
def test_reference_episode(benchmark, architecture):
    benchmark.group = GROUP_EPISODE
    sc = tn.scenarios.seed()
    nav = Navigator(NavConfig(architecture=architecture))
    result = benchmark.pedantic(nav.run, args=(sc,), rounds=5, iterations=1)
    benchmark.extra_info.update(simulated_s=result.metrics["sim_time"], success=result.success)


GROUP_SENSING = "sensing-cycle"


@pytest.fixture(scope="module")
def sensed_run():
    sc = tn.scenarios.unmapped_forest(0.1, 0)
    result = Navigator(NavConfig()).run(sc)
    return sc, result.states[:: round(NavConfig().control_rate / NavConfig().planning_rate)]


def cycles(cfg: NavConfig, sc, states):
    """One planning cycle per call along the logged `states`: the scan (its costmap update,
    tracker and disks) when `cfg` has a sensor, then the DWA and the MPC on the map and the
    disks. A fresh episode each lap, so the episode's clock (and the tracker's) runs forward."""
    steps = itertools.cycle(enumerate(states))
    holder: dict = {}

    def one_cycle():
        k, s = next(steps)
        if k == 0 or "ep" not in holder:
            holder["ep"] = Navigator(cfg).episode(sc)
        ep = holder["ep"]
        ep.state = ep.truth = s  # on the truth (no estimator): the two are one
        if cfg.sensor is not None:
            ep.sense(0.1 * k)
        disks = ep.disks if len(ep.disks) else None
        out = ep.dwa.plan(s, sc.goal, sc.world, disks=disks)
        return ep.mpc.solve(s, out.trajectory, out.v, out.omega, sc.world, disks=disks)

    return one_cycle, holder


def nav_config(sensing: bool, solver: str) -> NavConfig:
    cfg = NavConfig() if sensing else NavConfig(sensor=None)
    return replace(cfg, mpc=tn.MPCConfig.from_dwa(cfg.dwa_config(), solver=solver))


@pytest.mark.parametrize("solver", ["scipy", "core"], ids=["mpc_scipy", "mpc_core"])
@pytest.mark.parametrize("sensing", [True, False], ids=["sensing", "map_only"])
def test_full_stack_cycle_with_sensing(benchmark, sensed_run, sensing, solver):
    """scan + costmap update + DWA + MPC per cycle, along a sensed run (the map plus the
    sensed cells near the robot as disks, as the navigator takes them); the MPC on SciPy's
    SLSQP (the default) or the core's."""
    sc, states = sensed_run
    benchmark.group = GROUP_SENSING
    cfg = nav_config(sensing, solver)
    one_cycle, _ = cycles(cfg, sc, states)
    benchmark(one_cycle)


GROUP_MOVERS = "movers-cycle"


@pytest.fixture(scope="module")
def crowd_run():
    sc = tn.scenarios.crowd(0, n=10)
    result = Navigator(NavConfig()).run(sc)
    return sc, result.states[:: round(NavConfig().control_rate / NavConfig().planning_rate)]


@pytest.mark.parametrize("solver", ["scipy", "core"], ids=["mpc_scipy", "mpc_core"])
@pytest.mark.parametrize("tracking", [True, False], ids=["10_movers_tracked", "map_only"])
def test_full_stack_cycle_among_movers(benchmark, crowd_run, tracking, solver):
    """scan + tracker + costmap update + DWA + MPC per cycle among 10 movers, along a run
    (the episode's clock follows the logged states, so the tracks are the run's)."""
    sc, states = crowd_run
    benchmark.group = GROUP_MOVERS
    cfg = nav_config(tracking, solver)
    one_cycle, holder = cycles(cfg, sc, states)
    benchmark(one_cycle)
    if tracking:
        benchmark.extra_info["most_tracks"] = max(len(tr) for _, tr in holder["ep"].track_log)
