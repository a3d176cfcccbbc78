"""The MPC's solvers on the same cycles, N = 2 .. 30: the SQP (``solver="sqp"``, its QPs by
the dual active-set method, and with Clarabel's interior point, ``sqp_qp="clarabel"``)
beside the core's SLSQP and SciPy's: time per solve, the cost each reaches, convergence,
fallbacks; then where the SQP's time goes (its steps, QP solves and their time, cost
evaluations, the core's call against the whole controller solve).

The cycles are those of ``bench_mpc.loop_cases`` (DWA + MPC driving the unicycle model
through random forests of 30 circles, 4 seeds x 100 cycles); each is solved by every solver
from the same controller memory (previous command, warm start). "N = 2 held": SLSQP's N = 2
answer on the same cycle (same previous command, cold), its second command held to N steps,
priced under the N-step cost; the SQP's cost at N against it says what the longer horizon
gains.

    python benches/mpc_solvers.py            # the tables (markdown)
    python benches/mpc_solvers.py 10 30      # only these horizons
    python benches/mpc_solvers.py --tails    # the SQP's percentiles, wall and thread CPU time
    python benches/mpc_solvers.py --overhead # the controller's Python around the core's call
    python benches/mpc_solvers.py --slow 30  # what the SQP's slowest cycles spend
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
from bench_mpc import loop_cases

import trinav as tn
from trinav.control.mpc import CORE_EVALUATIONS_PER_ITERATION as EVALS

HORIZONS = (2, 5, 10, 20, 30)
#: Column name -> MPCConfig overrides.
SOLVERS = {
    "sqp": {"solver": "sqp"},
    "sqp-clarabel": {"solver": "sqp", "sqp_qp": "clarabel"},
    "core": {"solver": "core"},
    "scipy": {"solver": "scipy"},
}


def solve_all(horizon: int, solver: str, cases: list[tuple]) -> dict[str, np.ndarray]:
    mpc = tn.MPCController(tn.MPCConfig(horizon=horizon, **SOLVERS[solver]))
    times, costs, ok, status, its, nfev, starts = [], [], [], [], [], [], []
    for world, state, out, previous, solution in cases:
        mpc._previous, mpc._solution = previous, solution
        t = time.perf_counter()
        res = mpc.solve(state, out.trajectory, out.v, out.omega, world)
        times.append(time.perf_counter() - t)
        costs.append(res.cost_after)
        ok.append(res.success)
        status.append(res.status)
        its.append(res.iterations)
        nfev.append(res.evaluations)
        starts.append(res.start)
    return {
        "time": np.array(times),
        "cost": np.array(costs),
        "ok": np.array(ok),
        "status": np.array(status),
        "its": np.array(its),
        "nfev": np.array(nfev),
        "starts": starts,
    }


def breakdown(horizon: int, solver: str, cases: list[tuple], run: dict) -> dict[str, float]:
    """Medians per solve of the SQP's parts: the core call alone (from the controller's
    start on the same problem), its QP solves, their inner steps and time, evaluations."""
    mpc = tn.MPCController(tn.MPCConfig(horizon=horizon, **SOLVERS[solver]))
    c = mpc.config
    core, qps, steps, qp_time = [], [], [], []
    for (world, state, out, previous, _), start in zip(cases, run["starts"]):
        p = mpc.problem(state, out.trajectory, out.v, out.omega, world, previous=previous)
        t = time.perf_counter()
        res = p._core.solve_sqp(p.A, p.bvec, p.to_z(start), c.kkt_tol, c.maxiter, c.sqp_qp)
        core.append(time.perf_counter() - t)
        solves, inner, seconds = res[8][:3]
        qps.append(solves)
        steps.append(inner)
        qp_time.append(seconds)
    return {
        "total": float(np.median(run["time"])),
        "core": float(np.median(core)),
        "qp": float(np.median(qp_time)),
        "qps": float(np.median(qps)),
        "steps": float(np.median(steps)),
        "steps_max": float(np.max(steps)),
        "its": float(np.median(run["its"])),
        "nfev": float(np.median(run["nfev"])),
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


def tails(horizons: tuple[int, ...]) -> None:
    """Percentiles of the SQP's controller solve, in wall-clock time and in the thread's CPU
    time (the Rust solve runs on the calling thread): on a loaded machine the wall-clock
    tail is mostly the scheduler's."""
    print("| N | clock | median | p90 | p99 | max (us) |")
    print("|---|---|---|---|---|---|")
    for n in horizons:
        cases = loop_cases(n)
        mpc = tn.MPCController(tn.MPCConfig(horizon=n, **SOLVERS["sqp"]))
        for name, clock in (("wall", time.perf_counter), ("thread CPU", time.thread_time)):
            ts = []
            for world, state, out, previous, solution in cases:
                mpc._previous, mpc._solution = previous, solution
                t = clock()
                mpc.solve(state, out.trajectory, out.v, out.omega, world)
                ts.append(clock() - t)
            q = np.percentile(np.array(ts) * 1e6, [50, 90, 99, 100])
            print(f"| {n} | {name} | " + " | ".join(f"{v:.0f}" for v in q) + " |")


def overhead(rounds: int = 5) -> None:
    """The Python around the core's call, in thread CPU time: the controller's whole solve
    against the core's solve alone (from the controller's start, on the problem it built),
    at N = 2 (the core's SLSQP, the default) and N = 10, 30 (the SQP), on the loop cycles."""
    print("| N | solver | controller solve (us) | core call (us) | the Python around it (us) |")
    print("|---|---|---|---|---|")
    for n, solver in ((2, "core"), (10, "sqp"), (30, "sqp")):
        cases = loop_cases(n)
        mpc = tn.MPCController(tn.MPCConfig(horizon=n, **SOLVERS[solver]))
        c = mpc.config
        whole, core = [], []
        for _ in range(rounds):
            for world, state, out, previous, solution in cases:
                mpc._previous, mpc._solution = previous, solution
                t = time.thread_time_ns()
                res = mpc.solve(state, out.trajectory, out.v, out.omega, world)
                whole.append(time.thread_time_ns() - t)
                mpc._previous = previous  # the memory the solve started from
                p = mpc.problem(state, out.trajectory, out.v, out.omega, world)
                z0 = p.to_z(res.start)
                t = time.thread_time_ns()
                if solver == "sqp":
                    p._core.solve_sqp(p.A, p.bvec, z0, c.kkt_tol, c.maxiter, c.sqp_qp)
                else:
                    p._core.solve(p.A, p.bvec, z0, p._h.L, c.ftol, EVALS * c.maxiter)
                core.append(time.thread_time_ns() - t)
        w, k = np.median(whole) / 1e3, np.median(core) / 1e3
        print(f"| {n} | {solver} | {w:.0f} | {k:.0f} | {w - k:.0f} |", flush=True)


def slow(horizon: int, rounds: int = 3) -> None:
    """What the SQP's slow cycles spend: the core's solve alone (thread CPU time, the best
    of ``rounds``) on each loop cycle from the controller's start, the cycles grouped by
    that time (below the median, median to p90, p90 to p99, above p99); per group the
    medians of the SQP steps, line-search backtracks (evaluations beyond the accepted
    points), QP inner steps (rows added or dropped), the QP time and the rest (the cost
    evaluations with and without the Hessian, the step cut, the KKT tests)."""
    cases = loop_cases(horizon)
    mpc = tn.MPCController(tn.MPCConfig(horizon=horizon, **SOLVERS["sqp"]))
    c = mpc.config
    rows = []
    for world, state, out, previous, solution in cases:
        mpc._previous, mpc._solution = previous, solution
        res = mpc.solve(state, out.trajectory, out.v, out.omega, world)
        mpc._previous = previous
        p = mpc.problem(state, out.trajectory, out.v, out.omega, world)
        z0 = p.to_z(res.start)
        best = None
        for _ in range(rounds):
            t = time.thread_time_ns()
            r = p._core.solve_sqp(p.A, p.bvec, z0, c.kkt_tol, c.maxiter, c.sqp_qp)
            dt = (time.thread_time_ns() - t) / 1e3
            best = dt if best is None else min(best, dt)
        _, _, status, nit, nfev, _, _, _, (solves, inner, qp_s, *guessed) = r
        # 1 evaluation with the Hessian at the start and after each step, the rest the
        # line search's trials: one per step when the full (cut) step is accepted.
        backtracks = nfev - 1 - 2 * nit
        rows.append((best, nit, backtracks, solves, inner, qp_s * 1e6, status, sum(guessed)))
    a = np.array(rows)
    t = a[:, 0]
    q50, q90, q99 = np.percentile(t, [50, 90, 99])
    print(
        f"N = {horizon}: core call p50 {q50:.0f} us, p90 {q90:.0f}, p99 {q99:.0f}, "
        f"max {t.max():.0f}"
    )
    print(
        "| cycles (core call) | count | core call (us) | SQP steps | backtracks "
        "| QP solves | QPs answered by their guess | QP inner steps | QP time (us) | rest (us) "
        "| converged |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    groups = (
        ("below p50", t < q50),
        ("p50-p90", (t >= q50) & (t < q90)),
        ("p90-p99", (t >= q90) & (t < q99)),
        ("above p99", t >= q99),
    )
    for name, sel in groups:
        g = a[sel]
        med = np.median(g, axis=0)
        print(
            f"| {name} | {len(g)} | {med[0]:.0f} | {med[1]:.0f} | {med[2]:.0f} | {med[3]:.0f} "
            f"| {med[7]:.0f} | {med[4]:.0f} | {med[5]:.0f} | {med[0] - med[5]:.0f} "
            f"| {np.mean(g[:, 6] == 0):.0%} |"
        )
    top = a[np.argsort(-t)[:8]]
    print()
    print(
        "The slowest cycles: core call (us), steps, backtracks, QP inner steps, QPs guessed, "
        "QP time (us)"
    )
    for r in top:
        print(f"  {r[0]:.0f}  {r[1]:.0f}  {r[2]:.0f}  {r[4]:.0f}  {r[7]:.0f}  {r[5]:.0f}")


def main() -> None:
    if sys.argv[1:2] == ["--slow"]:
        print(f"load average at the start: {os.getloadavg()}")
        for n in tuple(int(a) for a in sys.argv[2:]) or (30,):
            slow(n)
        print(f"load average at the end: {os.getloadavg()}")
        return
    if sys.argv[1:2] == ["--overhead"]:
        print(f"load average at the start: {os.getloadavg()}")
        overhead()
        print(f"load average at the end: {os.getloadavg()}")
        return
    if sys.argv[1:2] == ["--tails"]:
        print(f"load average at the start: {os.getloadavg()}")
        tails(tuple(int(a) for a in sys.argv[2:]) or (10, 30))
        print(f"load average at the end: {os.getloadavg()}")
        return
    horizons = tuple(int(a) for a in sys.argv[1:]) or HORIZONS
    print(f"load average at the start: {os.getloadavg()}")
    names = list(SOLVERS)
    print(
        "| N | median time (us): " + " / ".join(names) + " | SQP - core cost: median, max "
        "| SQP - SciPy cost: median, max | SQP - SQP-Clarabel cost: median, max "
        "| SQP <= best SLSQP + 1e-6 | SQP <= N = 2 held + 1e-6 (median gain) "
        "| converged SQP / SQP-Clarabel | SQP steps median, max "
        "| fallbacks " + " / ".join(names) + " |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    parts = []
    for n in horizons:
        cases = loop_cases(n)
        r = {s: solve_all(n, s, cases) for s in names}
        sqp = r["sqp"]
        d_core = sqp["cost"] - r["core"]["cost"]
        d_sci = sqp["cost"] - r["scipy"]["cost"]
        d_cl = sqp["cost"] - r["sqp-clarabel"]["cost"]
        best = np.minimum(r["core"]["cost"], r["scipy"]["cost"])
        times = " / ".join(f"{np.median(r[s]['time']) * 1e6:.0f}" for s in names)
        if n > 2:
            gain = held_costs(n, cases) - sqp["cost"]
            held = f"{np.mean(gain >= -1e-6):.0%} ({np.median(gain):.2e})"
        else:
            held = "-"
        conv = " / ".join(f"{np.mean(r[s]['status'] == 0):.0%}" for s in ("sqp", "sqp-clarabel"))
        print(
            f"| {n} | {times} | {np.median(d_core):.1e}, {d_core.max():.1e} "
            f"| {np.median(d_sci):.1e}, {d_sci.max():.1e} "
            f"| {np.median(d_cl):.1e}, {d_cl.max():.1e} "
            f"| {np.mean(sqp['cost'] <= best + 1e-6):.0%} | {held} | {conv} "
            f"| {np.median(sqp['its']):.0f}, {sqp['its'].max()} "
            f"| {' / '.join(str((~r[s]['ok']).sum()) for s in names)} |",
            flush=True,
        )
        for s in ("sqp", "sqp-clarabel"):
            parts.append((n, s, breakdown(n, s, cases, r[s])))
    print(f"load average at the end of the first table: {os.getloadavg()}")
    print()
    print(
        "| N | QP method | controller solve (us) | core call (us) | QP time (us) "
        "| SQP steps | QP solves | QP inner steps median, max | evaluations |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for n, s, b in parts:
        print(
            f"| {n} | {'dual' if s == 'sqp' else 'Clarabel'} | {b['total'] * 1e6:.0f} "
            f"| {b['core'] * 1e6:.0f} | {b['qp'] * 1e6:.0f} | {b['its']:.0f} | {b['qps']:.0f} "
            f"| {b['steps']:.0f}, {b['steps_max']:.0f} | {b['nfev']:.0f} |"
        )
    print(f"load average at the end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
