"""The MPC's solvers on the same cycles, N = 2 .. 30: the SQP (``solver="sqp"``) beside the
core's SLSQP and SciPy's: time per solve, the cost each reaches, convergence, fallbacks.

The cycles are those of ``bench_mpc.loop_cases`` (DWA + MPC driving the unicycle model
through random forests of 30 circles, 4 seeds x 100 cycles); each is solved by every solver
from the same controller memory (previous command, warm start). "N = 2 held": SLSQP's N = 2
answer on the same cycle (same previous command, cold), its second command held to N steps,
priced under the N-step cost; the SQP's cost at N against it says what the longer horizon
gains.

    python benches/mpc_solvers.py            # the table (markdown)
"""

from __future__ import annotations

import time

import numpy as np
from bench_mpc import loop_cases

import trinav as tn

HORIZONS = (2, 5, 10, 20, 30)
SOLVERS = ("sqp", "core", "scipy")


def solve_all(horizon: int, solver: str, cases: list[tuple]) -> dict[str, np.ndarray]:
    mpc = tn.MPCController(tn.MPCConfig(horizon=horizon, solver=solver))
    times, costs, ok, status, its = [], [], [], [], []
    for world, state, out, previous, solution in cases:
        mpc._previous, mpc._solution = previous, solution
        t = time.perf_counter()
        res = mpc.solve(state, out.trajectory, out.v, out.omega, world)
        times.append(time.perf_counter() - t)
        costs.append(res.cost_after)
        ok.append(res.success)
        status.append(res.status)
        its.append(res.iterations)
    return {
        "time": np.array(times),
        "cost": np.array(costs),
        "ok": np.array(ok),
        "status": np.array(status),
        "its": np.array(its),
    }


def held_costs(horizon: int, cases: list[tuple]) -> np.ndarray:
    """The N-step cost of SLSQP's N = 2 answer held to N steps, per cycle."""
    two = tn.MPCController(tn.MPCConfig(horizon=2, solver="core"))
    long = tn.MPCController(tn.MPCConfig(horizon=horizon))
    out_costs = []
    for world, state, out, previous, _ in cases:
        two._previous, two._solution, long._previous = previous, None, previous
        p = long.problem(state, out.trajectory, out.v, out.omega, world)
        res = two.solve(state, out.trajectory, out.v, out.omega, world)
        held = np.vstack([res.commands, np.repeat(res.commands[-1:], horizon - 2, axis=0)])
        out_costs.append(p.cost(p.to_z(held)))
    return np.array(out_costs)


def main() -> None:
    print(
        "| N | median time (us): SQP / core / SciPy | SQP - core cost: median, max "
        "| SQP - SciPy cost: median, max | SQP <= best SLSQP + 1e-6 | SQP <= N = 2 held "
        "+ 1e-6 (median gain) | SQP converged | SQP steps median, max "
        "| fallbacks SQP / core / SciPy |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for n in HORIZONS:
        cases = loop_cases(n)
        r = {s: solve_all(n, s, cases) for s in SOLVERS}
        sqp = r["sqp"]
        d_core = sqp["cost"] - r["core"]["cost"]
        d_sci = sqp["cost"] - r["scipy"]["cost"]
        best = np.minimum(r["core"]["cost"], r["scipy"]["cost"])
        times = " / ".join(f"{np.median(r[s]['time']) * 1e6:.0f}" for s in SOLVERS)
        if n > 2:
            gain = held_costs(n, cases) - sqp["cost"]
            held = f"{np.mean(gain >= -1e-6):.0%} ({np.median(gain):.2e})"
        else:
            held = "-"
        print(
            f"| {n} | {times} | {np.median(d_core):.1e}, {d_core.max():.1e} "
            f"| {np.median(d_sci):.1e}, {d_sci.max():.1e} "
            f"| {np.mean(sqp['cost'] <= best + 1e-6):.0%} | {held} "
            f"| {np.mean(sqp['status'] == 0):.0%} "
            f"| {np.median(sqp['its']):.0f}, {sqp['its'].max()} "
            f"| {' / '.join(str((~r[s]['ok']).sum()) for s in SOLVERS)} |"
        )


if __name__ == "__main__":
    main()
