"""Paired comparison of the planning cycles of `benches/bench_navigation.py` between two
checkouts of TriNav, for a loaded machine.

Two worker processes, one per checkout (``--base``: the ``python/`` folder of the other
checkout, with its built ``trinav/_core`` in place; the other worker imports the installed
TriNav), each set up the benchmark's cycles (sensing on ``unmapped_forest(0.1, 0)``, 10
tracked movers on ``crowd(0, n=10)``, each beside the map-only cycle on the same states, with
either MPC solver) and then run bursts of cycles on demand, one worker at a time, in
alternating order. Both see the same load, so the ratios hold even where the machine's
other work makes the absolute times swing; quantiles per cycle of every burst together.

    python benches/cycle_ab.py --base /path/to/old/checkout/python --reps 8
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import time
from dataclasses import replace

KEYS = [
    f"{scenario}-{sensing}-{solver}"
    for scenario in ("movers", "sensing")
    for sensing in ("on", "map")
    for solver in ("core", "scipy")
]


def worker() -> None:
    import trinav as tn
    from trinav.sim.navigator import NavConfig, Navigator

    scenarios = {
        "movers": tn.scenarios.crowd(0, n=10),
        "sensing": tn.scenarios.unmapped_forest(0.1, 0),
    }
    every = round(NavConfig().control_rate / NavConfig().planning_rate)
    runs = {}
    for name, sc in scenarios.items():
        runs[name] = (sc, Navigator(NavConfig()).run(sc).states[::every])

    def make(name: str, sensing: bool, solver: str):
        # As bench_navigation.cycles: a fresh episode each lap of the logged states.
        sc, states = runs[name]
        cfg = NavConfig() if sensing else NavConfig(sensor=None)
        cfg = replace(cfg, mpc=tn.MPCConfig.from_dwa(cfg.dwa_config(), solver=solver))
        steps = itertools.cycle(enumerate(states))
        holder: dict = {}

        def one() -> None:
            k, s = next(steps)
            if k == 0 or "ep" not in holder:
                holder["ep"] = Navigator(cfg).episode(sc)
            ep = holder["ep"]
            ep.state = ep.truth = s
            if cfg.sensor is not None:
                ep.sense(0.1 * k)
            disks = ep.disks if len(ep.disks) else None
            out = ep.dwa.plan(s, sc.goal, sc.world, disks=disks)
            ep.mpc.solve(s, out.trajectory, out.v, out.omega, sc.world, disks=disks)

        return one

    cases = {
        f"{n}-{'on' if se else 'map'}-{so}": make(n, se, so)
        for n in scenarios
        for se in (True, False)
        for so in ("core", "scipy")
    }
    for f in cases.values():  # warm up
        for _ in range(50):
            f()
    print("ready", flush=True)
    for line in sys.stdin:
        key, n = line.split()
        f, out = cases[key], []
        for _ in range(int(n)):
            t0 = time.perf_counter()
            f()
            out.append(time.perf_counter() - t0)
        print(json.dumps(out), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", required=True, help="the other checkout's python/ folder")
    ap.add_argument("--reps", type=int, default=8, help="bursts per cycle and checkout")
    ap.add_argument("--burst", type=int, default=60, help="cycles per burst")
    args = ap.parse_args()

    def spawn(path: str | None) -> subprocess.Popen:
        env = dict(os.environ)
        env.pop("PYTHONPATH", None)
        if path:
            env["PYTHONPATH"] = path
        p = subprocess.Popen(
            [sys.executable, __file__, "--worker"],
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        assert p.stdin is not None and p.stdout is not None
        if p.stdout.readline().strip() != "ready":
            raise SystemExit("a worker failed to start")
        return p

    workers = {"base": spawn(args.base), "new": spawn(None)}
    times: dict[str, dict[str, list[float]]] = {k: {"base": [], "new": []} for k in KEYS}
    print("load average at the start", os.getloadavg())
    for rep in range(args.reps):
        for key in KEYS:
            for which in ("base", "new") if rep % 2 == 0 else ("new", "base"):
                p = workers[which]
                assert p.stdin is not None and p.stdout is not None
                p.stdin.write(f"{key} {args.burst}\n")
                p.stdin.flush()
                times[key][which] += json.loads(p.stdout.readline())
    print("load average at the end", os.getloadavg())

    def q(a: list[float], f: float) -> float:
        return sorted(a)[int(f * (len(a) - 1))] * 1e3

    print(f"{'cycle (ms)':22s} {'base min/p25/median':>22s} {'new min/p25/median':>22s}  ratio")
    for key in KEYS:
        b, n = times[key]["base"], times[key]["new"]
        bs = "/".join(f"{q(b, f):.2f}" for f in (0, 0.25, 0.5))
        ns = "/".join(f"{q(n, f):.2f}" for f in (0, 0.25, 0.5))
        print(f"{key:22s} {bs:>22s} {ns:>22s}  {q(n, 0.5) / q(b, 0.5):.2f}")
    for p in workers.values():
        assert p.stdin is not None
        p.stdin.close()
        p.wait()


if __name__ == "__main__":
    if "--worker" in sys.argv:
        worker()
    else:
        main()
