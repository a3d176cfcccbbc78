"""MPC refinement: one solve (N = 2 .. 30, the SQP beside the core's SLSQP and SciPy's on the
same cycles; the SQP at N = 10 and 30 beside SLSQP at N = 2, the default) and a full DWA +
MPC planning cycle.

Inputs come from closed-loop runs (DWA + MPC driving the unicycle model) through random
forests of 30 circles with the default configs, so each solve sees what it would see in a
navigation loop: the previous command, the warm start, obstacles nearby. "cold" forgets the
warm start before each solve (the DWA command is the SLSQP start).

On maps of other shapes (``cases.MAPS``: box field, rooms, the office grid map), each beside
the circle world of the same size, the inputs are the DWA plans a full-stack episode logged
on that map, solved in order (N = 2 and 10) by a controller that keeps its memory as in the
loop: the cost of the shape term (one core query per evaluation) against circles.

    pytest benches/bench_mpc.py --benchmark-json=bench-mpc.json
    python benches/bench_mpc.py            # timeit medians, no pytest-benchmark needed
"""

from __future__ import annotations

import itertools
import math
import timeit

import numpy as np
import pytest
from cases import MAPS, circle_peer, map_nav_config, map_scenario

import trinav as tn
from trinav.sim.navigator import Navigator

SEEDS = range(4)
STEPS = 100
GOAL = (10.0, 10.0)


def forest(seed: int, n: int = 30) -> tn.World:
    rng = np.random.default_rng(seed)
    circles: list[tuple[float, float, float]] = []
    while len(circles) < n:
        x, y = rng.uniform(-1, 12, 2)
        if math.hypot(x, y) > 1.0 and math.hypot(x - 10, y - 10) > 1.0:
            circles.append((x, y, rng.uniform(0.2, 0.6)))
    return tn.World(np.array(circles), bounds=(-3, 14, -3, 14))


def loop_cases(horizon: int) -> list[tuple]:
    """``(world, state, dwa_result, previous_command, previous_solution)`` per cycle (the
    loop driven by the core's solver). The DWA rolls out 2 s, or the MPC's horizon when that
    is longer (the MPC tracks the rollout step by step)."""
    cases = []
    model = tn.UnicycleModel()
    dwa_cfg = tn.DWAConfig(predict_time=max(2.0, 0.1 * horizon))
    for seed in SEEDS:
        world = forest(seed)
        dwa, mpc = tn.DWAPlanner(dwa_cfg), tn.MPCController(tn.MPCConfig(horizon=horizon))
        state = np.array([0.0, 0.0, math.pi / 4, 0.0, 0.0])
        for _ in range(STEPS):
            out = dwa.plan(state, GOAL, world)
            cases.append((world, state, out, mpc._previous, mpc._solution))
            res = mpc.solve(state, out.trajectory, out.v, out.omega, world)
            state = model.step(state, (res.v, res.omega), 0.1)
    return cases


class Replay:
    """Solves the recorded cycles in turn, restoring each cycle's controller memory."""

    def __init__(self, horizon: int, cold: bool = False, solver: str = "core"):
        self.cases = loop_cases(horizon)
        self.mpc = tn.MPCController(tn.MPCConfig(horizon=horizon, solver=solver))
        self.cold = cold
        self._it = itertools.cycle(self.cases)
        self.iterations: list[int] = []

    def __call__(self):
        world, state, out, previous, solution = next(self._it)
        self.mpc._previous = previous
        self.mpc._solution = None if self.cold else solution
        res = self.mpc.solve(state, out.trajectory, out.v, out.omega, world)
        self.iterations.append(res.iterations)
        return res


class Cycle:
    """One planning cycle of the navigation loop: DWA plan, then MPC refinement."""

    def __init__(self):
        self.world = forest(0)
        self.dwa, self.mpc = tn.DWAPlanner(), tn.MPCController()
        self.model = tn.UnicycleModel()
        self.start = np.array([0.0, 0.0, math.pi / 4, 0.0, 0.0])
        self.state = self.start.copy()
        self.n = 0

    def __call__(self):
        out = self.dwa.plan(self.state, GOAL, self.world)
        res = self.mpc.solve(self.state, out.trajectory, out.v, out.omega, self.world)
        self.state = self.model.step(self.state, (res.v, res.omega), 0.1)
        self.n += 1
        if self.n % STEPS == 0:  # restart the run before it reaches the goal
            self.state = self.start.copy()
            self.mpc.reset()
        return res


@pytest.mark.parametrize("solver", ["sqp", "core", "scipy"])
@pytest.mark.parametrize("horizon", [2, 5, 10, 20, 30])
@pytest.mark.parametrize("mode", ["warm", "cold"])
def test_mpc_solve(benchmark, horizon, mode, solver):
    benchmark.group = f"mpc-solve-N{horizon}"
    replay = Replay(horizon, cold=mode == "cold", solver=solver)
    benchmark.pedantic(replay, rounds=len(replay.cases), iterations=1, warmup_rounds=20)
    its = np.array(replay.iterations)
    benchmark.extra_info.update(
        median_iterations=float(np.median(its)),
        max_iterations=int(its.max()),
        fallbacks=replay.mpc.fallbacks,
    )


@pytest.mark.parametrize(
    ("horizon", "solver"), [(2, "scipy"), (2, "core"), (10, "sqp"), (20, "sqp"), (30, "sqp")]
)
def test_mpc_long_horizon(benchmark, horizon, solver):
    """The long-horizon SQP beside SLSQP at N = 2 (SciPy's, the default, and the core's),
    each on the warm-started loop cycles of its own horizon."""
    benchmark.group = "mpc-long-horizon"
    replay = Replay(horizon, solver=solver)
    benchmark.pedantic(replay, rounds=len(replay.cases), iterations=1, warmup_rounds=20)
    benchmark.extra_info.update(
        median_iterations=float(np.median(replay.iterations)), fallbacks=replay.mpc.fallbacks
    )


class MapReplay:
    """The DWA plans of a full-stack episode on a map (or its circle peer), solved in turn
    by an N-step MPC that keeps its memory as in the loop (restarting with the episode)."""

    def __init__(self, name: str, kind: str, horizon: int):
        sc = map_scenario(name) if kind == "shapes" else circle_peer(name)
        cfg = map_nav_config(name)
        result = Navigator(cfg).run(sc)
        assert result.success, result.reason
        self.world = sc.world
        self.cases = [
            (traj[0], traj, float(u[0]), float(u[1]))
            for traj, u in zip(result.dwa_trajectories, result.dwa_commands)
        ]
        self.mpc = tn.MPCController(tn.MPCConfig.from_dwa(cfg.dwa_config(), horizon=horizon))
        self._i = 0
        self.iterations: list[int] = []
        self.evaluations: list[int] = []
        self.with_shapes = sum(
            self.mpc.problem(s, t, v, w, self.world).shapes is not None for s, t, v, w in self.cases
        )

    def __call__(self):
        if self._i % len(self.cases) == 0:
            self.mpc.reset()
        state, traj, v, w = self.cases[self._i % len(self.cases)]
        self._i += 1
        res = self.mpc.solve(state, traj, v, w, self.world)
        self.iterations.append(res.iterations)
        self.evaluations.append(res.evaluations)
        return res


@pytest.mark.parametrize("horizon", [2, 10])
@pytest.mark.parametrize("kind", ["shapes", "circles"])
@pytest.mark.parametrize("name", MAPS)
def test_mpc_solve_map(benchmark, name, kind, horizon):
    benchmark.group = f"mpc-solve-N{horizon}-{name}"
    replay = MapReplay(name, kind, horizon)
    n = len(replay.cases)
    benchmark.pedantic(replay, rounds=2 * n, iterations=1, warmup_rounds=n)
    benchmark.extra_info.update(
        world=kind,
        solves=n,
        with_shape_term=replay.with_shapes,
        median_iterations=float(np.median(replay.iterations)),
        mean_evaluations=float(np.mean(replay.evaluations)),
        fallbacks=replay.mpc.fallbacks,
    )
    if benchmark.stats is not None:
        benchmark.extra_info["us_per_evaluation"] = (
            benchmark.stats.stats.median / np.median(replay.evaluations) * 1e6
        )


def test_dwa_plus_mpc_cycle(benchmark):
    benchmark.group = "dwa-mpc-cycle"
    cycle = Cycle()
    benchmark.pedantic(cycle, rounds=4 * STEPS, iterations=1, warmup_rounds=20)


def test_dwa_alone(benchmark):
    benchmark.group = "dwa-mpc-cycle"
    world = forest(0)
    dwa = tn.DWAPlanner()
    state = np.array([0.0, 0.0, math.pi / 4, 0.3, 0.0])
    benchmark(dwa.plan, state, GOAL, world)


def _median_us(fn, repeat: int) -> float:
    return float(np.median(timeit.repeat(fn, number=1, repeat=repeat)) * 1e6)


def main() -> None:
    for horizon in (2, 5, 10):
        for cold in (False, True):
            replay = Replay(horizon, cold=cold)
            for _ in range(50):
                replay()
            replay.iterations.clear()
            t = _median_us(replay, 3 * len(replay.cases))
            its = np.median(replay.iterations)
            mode = "cold" if cold else "warm"
            print(f"MPC solve N={horizon:2d} {mode}: median {t:6.0f} us, median nit {its:.0f}")
    cycle = Cycle()
    for _ in range(50):
        cycle()
    print(f"DWA + MPC cycle (N=2): median {_median_us(cycle, 1200):6.0f} us")
    world, dwa = forest(0), tn.DWAPlanner()
    state = np.array([0.0, 0.0, math.pi / 4, 0.3, 0.0])
    t = _median_us(lambda: dwa.plan(state, GOAL, world), 1200)
    print(f"DWA plan alone:        median {t:6.0f} us")


if __name__ == "__main__":
    main()
