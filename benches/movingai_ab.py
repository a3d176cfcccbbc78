"""The default ``tn.astar`` against pyastar2d on the MovingAI maps, interleaved in one
process: each round times the 30 longest queries of a map's ``.scen`` with one, then the
other, so that the load of a shared machine enters both alike; medians over the rounds.
Every cost of the default is checked against the ``.scen`` file.

    TRINAV_MOVINGAI_DIR=... python benches/movingai_ab.py [--rounds 5] [map names ...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np
import pyastar2d

import trinav as tn
from trinav import movingai

QUERIES = 30


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("maps", nargs="*", help="map file names (default: every *.map)")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    folder = Path(os.environ.get("TRINAV_MOVINGAI_DIR", "../shared/data/movingai"))
    names = args.maps or sorted(p.name for p in folder.glob("*.map"))
    print("| map | default (ms) | pyastar2d (ms) | ratio | chose |")
    print("|---|---:|---:|---:|---|")
    for name in names:
        grid = movingai.load_map(folder / name)
        rows = movingai.load_scenarios(folder / f"{name}.scen")[-QUERIES:]
        weights = np.where(grid.occupied, np.inf, 1.0).astype(np.float32)
        cells = [(grid.world_to_cell(*r.start_xy), grid.world_to_cell(*r.goal_xy)) for r in rows]

        def ours(grid=grid, rows=rows):
            return [tn.astar(grid, r.start_xy, r.goal_xy) for r in rows]

        def peer(weights=weights, cells=cells):
            return [pyastar2d.astar_path(weights, s, g, allow_diagonal=True) for s, g in cells]

        paths = ours()
        for p, r in zip(paths, rows):
            assert abs(p.cost - r.optimal_length) < 1e-4, (name, r)
        peer()
        a, b = [], []
        for _ in range(args.rounds):
            t = time.perf_counter()
            ours()
            a.append(time.perf_counter() - t)
            t = time.perf_counter()
            peer()
            b.append(time.perf_counter() - t)
        ma, mb = statistics.median(a) * 1e3, statistics.median(b) * 1e3
        chose = f"{paths[0].heuristic}/{paths[0].method}"
        print(f"| {name} | {ma:.1f} | {mb:.1f} | {ma / mb:.2f} | {chose} |", flush=True)


if __name__ == "__main__":
    main()
