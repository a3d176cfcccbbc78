"""What the MPC adds, measured: the full stack against the same stack without the MPC
(``astar_dwa``) on a seeded suite. Prints the numbers quoted in the README's Results.

    python benches/mpc_smoothness.py [--n 5] [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np

import trinav as tn


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=5, help="scenarios per suite entry")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    suite = tn.scenarios.suite("all", n=args.n, seed=args.seed)
    rows = []
    for sc in suite:
        full = tn.Navigator(tn.NavConfig()).run(sc).metrics
        bare = tn.Navigator(tn.NavConfig(architecture="astar_dwa")).run(sc).metrics
        rows.append((full, bare))
    ok = [(f, b) for f, b in rows if f["success"] and b["success"]]
    smoother = sum(f["mpc_tv_omega"] < f["dwa_tv_omega"] for f, _ in rows)
    ratio = np.mean([f["mpc_tv_omega"] / f["dwa_tv_omega"] for f, _ in rows if f["dwa_tv_omega"]])
    pace = np.array([f["time_to_goal"] / b["time_to_goal"] for f, b in ok])
    print(f"{len(suite)} scenarios (suite 'all', n={args.n}, seed={args.seed})")
    print(
        f"full stack reached {sum(f['success'] for f, _ in rows)}, "
        f"collisions {sum(f['collided'] for f, _ in rows)}; "
        f"without MPC reached {sum(b['success'] for _, b in rows)}"
    )
    print(
        f"MPC angular total variation below the DWA's (same run): {smoother} of {len(rows)}, "
        f"mean ratio {ratio:.3f}"
    )
    print(
        f"time to goal, full / without MPC: mean {pace.mean():.4f}, "
        f"min {pace.min():.4f}, max {pace.max():.4f}"
    )


if __name__ == "__main__":
    main()
