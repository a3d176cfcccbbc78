"""The core's SLSQP beside SciPy's on the same MPC cycles, N = 2 .. 30: time per solve, the
cost each reaches, fallbacks and exit statuses.

The cycles are those of ``bench_mpc.loop_cases`` (DWA + MPC driving the unicycle model
through random forests of 30 circles, 4 seeds x 100 cycles); each is solved by both solvers
from the same controller memory (previous command, warm start).

    python benches/mpc_solvers.py            # the table (markdown)
"""

from __future__ import annotations

import time

import numpy as np
from bench_mpc import loop_cases

import trinav as tn

HORIZONS = (2, 5, 10, 20, 30)


def solve_all(horizon: int, solver: str, cases: list[tuple]) -> dict[str, np.ndarray]:
    mpc = tn.MPCController(tn.MPCConfig(horizon=horizon, solver=solver))
    times, costs, before, ok, evals = [], [], [], [], []
    for world, state, out, previous, solution in cases:
        mpc._previous, mpc._solution = previous, solution
        t = time.perf_counter()
        res = mpc.solve(state, out.trajectory, out.v, out.omega, world)
        times.append(time.perf_counter() - t)
        costs.append(res.cost_after)
        before.append(res.cost_before)
        ok.append(res.success)
        evals.append(res.evaluations)
    return {
        "time": np.array(times),
        "cost": np.array(costs),
        "before": np.array(before),
        "ok": np.array(ok),
        "evals": np.array(evals),
    }


def main() -> None:
    print(
        "| N | core median (us) | SciPy median (us) | SciPy / core | core cost - SciPy cost: "
        "median, max | core lower or equal | fallbacks core / SciPy | evaluations core / SciPy |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for n in HORIZONS:
        cases = loop_cases(n)
        core = solve_all(n, "core", cases)
        sci = solve_all(n, "scipy", cases)
        diff = core["cost"] - sci["cost"]
        tc, ts = np.median(core["time"]) * 1e6, np.median(sci["time"]) * 1e6
        print(
            f"| {n} | {tc:.0f} | {ts:.0f} | {ts / tc:.1f} | {np.median(diff):.2e}, "
            f"{diff.max():.2e} | {np.mean(diff <= 1e-9):.0%} | "
            f"{(~core['ok']).sum()} / {(~sci['ok']).sum()} | "
            f"{np.median(core['evals']):.0f} / {np.median(sci['evals']):.0f} |"
        )


if __name__ == "__main__":
    main()
