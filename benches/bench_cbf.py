"""CBF safety filter: one filter call, and its QP by Clarabel against OSQP and SLSQP.

Inputs: states next to the obstacles of a circle forest (with two sensed disks, one
moving), commanded at full speed into them, so that the filter intervenes; and the same
states with commands that need no change (the pass-through: constraints built, no solver).
The QP alone is timed for the solvers on the same constraints (the exact enumeration, what
the filter uses by default; Clarabel, its ``solver="clarabel"`` and its fallback for a
problem with no feasible command; OSQP, polished; SciPy's SLSQP).

    pytest benches/bench_cbf.py --benchmark-json=bench-cbf.json
    python benches/bench_cbf.py            # timeit medians and ratios, one run
"""

from __future__ import annotations

import math
import timeit

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import minimize

import trinav as tn
from trinav.control.cbf import CBFFilter

ROBOT = tn.Robot()
FILTER = CBFFilter(robot=ROBOT)
BOX_A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
BOX_B = np.array([ROBOT.v_max, -ROBOT.v_min, ROBOT.omega_max, ROBOT.omega_max])


def _forest(seed: int = 0, n: int = 30) -> tn.World:
    rng = np.random.default_rng(seed)
    circles = [(*rng.uniform(-1, 12, 2), rng.uniform(0.2, 0.6)) for _ in range(n)]
    return tn.World(np.array(circles), bounds=(-3, 14, -3, 14))


WORLD = _forest()


def cases(n: int = 50) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``(state, command, disks)`` next to a circle, heading at it, at full speed."""
    rng = np.random.default_rng(1)
    out: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    k = 0
    while len(out) < n:
        cx, cy, r = WORLD.circles[k % len(WORLD.circles)]
        k += 1
        ang = rng.uniform(-math.pi, math.pi)
        # The barrier h (m) where it binds at 0.4 m/s and the lagged speed can still
        # meet it (0.07 m to 0.085 m ahead).
        d = r + ROBOT.radius + 2 * FILTER.config.lookahead + FILTER.config.margin
        d += rng.uniform(0.07, 0.085)
        s = np.array([cx - d * math.cos(ang), cy - d * math.sin(ang), ang, 0.4, 0.0])
        disks = np.array(
            [[s[0] + 0.9, s[1] + 0.4, 0.1, 0.0, 0.3], [s[0] - 0.5, s[1] - 0.6, 0.1, 0.0, 0.0]]
        )
        if (FILTER.constraints(s, WORLD, disks).h >= 0.05).all():  # nothing else that near
            out.append((s, np.array([ROBOT.v_max, 0.1]), disks))
    return out


CASES = cases()
QPS = [(FILTER.constraints(s, WORLD, d), u) for s, u, d in CASES]
QPS = [(c, u) for c, u in QPS if not (c.G @ u >= c.b).all()]


def run_filter() -> int:
    hits = 0
    for s, u, d in CASES:
        hits += FILTER._filter(s, u, WORLD, d).intervened
    return hits


def run_pass_through() -> int:
    # The same places at rest, told to stay: every constraint holds, no solver runs.
    for s, _, d in CASES:
        FILTER._filter(s * (1, 1, 1, 0, 0), np.array([0.0, 0.0]), WORLD, d)
    return len(CASES)


def run_constraints() -> int:
    for s, _, d in CASES:
        FILTER._constraints(s, WORLD, d)
    return len(CASES)


def _exact(con, u_ref):
    return FILTER._solve_exact(con, u_ref)[0]


def _clarabel(con, u_ref):
    return FILTER._solve(con, u_ref)[0]


def _osqp(con, u_ref):
    import osqp

    w = FILTER.weights
    A = sp.csc_matrix(np.vstack([con.G, np.eye(2)]))
    lo = np.concatenate([con.b, [ROBOT.v_min, -ROBOT.omega_max]])
    hi = np.concatenate([np.full(len(con.b), np.inf), [ROBOT.v_max, ROBOT.omega_max]])
    m = osqp.OSQP()
    m.setup(
        sp.csc_matrix(np.diag(2 * w)),
        -2 * w * u_ref,
        A,
        lo,
        hi,
        verbose=False,
        polishing=True,
        eps_abs=1e-8,
        eps_rel=1e-8,
    )
    return m.solve(raise_error=False).x


def _slsqp(con, u_ref):
    w = FILTER.weights
    cons = [
        {"type": "ineq", "fun": lambda u: con.G @ u - con.b, "jac": lambda u: con.G},
        {"type": "ineq", "fun": lambda u: BOX_B - BOX_A @ u, "jac": lambda u: -BOX_A},
    ]
    return minimize(
        lambda u: float(w @ (u - u_ref) ** 2),
        np.array([0.0, 0.0]),
        jac=lambda u: 2 * w * (u - u_ref),
        constraints=cons,
        method="SLSQP",
    ).x


SOLVERS = {"exact": _exact, "clarabel": _clarabel, "osqp": _osqp, "slsqp": _slsqp}


def run_qp(name: str) -> int:
    solve = SOLVERS[name]
    for con, u in QPS:
        solve(con, u)
    return len(QPS)


@pytest.mark.parametrize("what", ["filter", "pass_through", "constraints"])
def test_filter_call(benchmark, what):
    fn = {"filter": run_filter, "pass_through": run_pass_through, "constraints": run_constraints}
    benchmark.extra_info["calls"] = len(CASES)
    benchmark(fn[what])


@pytest.mark.parametrize("solver", list(SOLVERS))
def test_qp(benchmark, solver):
    if solver == "osqp":
        pytest.importorskip("osqp")
    benchmark.extra_info["calls"] = len(QPS)
    benchmark(run_qp, solver)


def main() -> None:
    feasible = sum(FILTER._filter(s, u, WORLD, d).feasible for s, u, d in CASES)
    print(f"{len(CASES)} states, {run_filter()} interventions ({feasible} feasible)")
    rows = {}
    for name, fn, n in (
        ("filter call (intervening)", run_filter, len(CASES)),
        ("filter call (pass-through)", run_pass_through, len(CASES)),
        ("constraints only", run_constraints, len(CASES)),
        *((f"QP {s}", (lambda s=s: run_qp(s)), len(QPS)) for s in SOLVERS),
    ):
        t = min(timeit.repeat(fn, number=5, repeat=7)) / 5 / n
        rows[name] = t
        print(f"{name:30s} {t * 1e6:8.1f} us per call")
    base = rows["QP exact"]
    for s in ("clarabel", "osqp", "slsqp"):
        print(f"QP {s} / exact: {rows[f'QP {s}'] / base:.2f}")
    print(f"clarabel version {clarabel.__version__}")


if __name__ == "__main__":
    main()
