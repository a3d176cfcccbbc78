"""The MPC's defaults on closed loops: the full stack over the unmapped and movers suites
with the core's or SciPy's SLSQP and two clearance weights, one record per run.

Closed loops are chaotic (a 1e-6 difference in one command grows into another path), so the
solver and the weight are judged on many seeded scenarios, not on one. Writes one JSON line
per run (scenario, variant, outcome, time to goal, linear command variation, clearance) to
OUT and prints the successes per variant and suite kind:

    python benches/mpc_defaults.py --kinds unmapped movers --n 8 --out mpc-defaults.jsonl
"""

from __future__ import annotations

import argparse
import collections
import itertools
import json
import multiprocessing as mp
import time

import trinav as tn
from trinav.lab import scenarios as S
from trinav.lab.compare import scenario_kind

VARIANTS = {
    "core": {"solver": "core", "w_obs": 0.5},
    "core_wobs0.2": {"solver": "core", "w_obs": 0.2},
    "scipy": {"solver": "scipy", "w_obs": 0.5},
    "scipy_wobs0.2": {"solver": "scipy", "w_obs": 0.2},
}


def one(task: tuple[dict, str]) -> dict:
    data, variant = task
    sc = tn.Scenario.from_dict(data)
    cfg = tn.NavConfig(mpc=tn.MPCConfig(**VARIANTS[variant]))
    t0 = time.perf_counter()
    r = tn.Navigator(cfg).run(sc)
    m = r.metrics
    return {
        "scenario": sc.name,
        "variant": variant,
        "outcome": r.outcome.value,
        "time_to_goal": m["time_to_goal"],
        "mpc_tv_v": m["mpc_tv_v"],
        "min_clearance": m["min_clearance"],
        "wall": time.perf_counter() - t0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kinds", nargs="+", default=["unmapped", "movers"])
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="mpc-defaults.jsonl")
    args = ap.parse_args()
    scs = [sc for k in args.kinds for sc in S.suite(k, n=args.n, seed=args.seed)]
    tasks = list(itertools.product([sc.to_dict() for sc in scs], args.variants))
    wins: collections.Counter[tuple[str, str]] = collections.Counter()
    total: collections.Counter[tuple[str, str]] = collections.Counter()
    with mp.Pool(args.workers) as pool, open(args.out, "w") as f:
        for rec in pool.imap_unordered(one, tasks):
            f.write(json.dumps(rec) + "\n")
            key = (rec["variant"], scenario_kind(rec["scenario"]))
            total[key] += 1
            wins[key] += rec["outcome"] == "goal"
    for key in sorted(total):
        print(f"{key[0]:>14} {key[1]:>10}: {wins[key]}/{total[key]} reached the goal")


if __name__ == "__main__":
    main()
