"""What the default search (``heuristic="auto"``, ``method="auto"``) is chosen from: every
exact search, timed beside pyastar2d, on every MovingAI map (the 30 longest queries of its
``.scen`` file, one batch) and on random grids (corner to corner), with the grid statistics
the choice could be made from.

    python benches/search_choice.py [--repeat 7] [--json out.json]

Prints one row per map: the statistics, the median time of each search and of pyastar2d
(and of the default call), the fastest search and the one the default picks. Needs the
``peers`` extra for pyastar2d (``pip install .[peers]``) and the MovingAI data
(``$TRINAV_MOVINGAI_DIR``, or ``../shared/data/movingai`` beside the checkout).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np
from cases import movingai_dir, random_grid

import trinav as tn
from trinav import movingai

SEARCHES = [(h, m) for m in ("astar", "jps") for h in ("octile", "bfs")]
QUERIES = 30


def grid_statistics(grid: tn.OccupancyGrid) -> dict[str, float]:
    """The statistic of the choice (``edge``: the share of free cells with a blocked
    8-neighbour, cells beyond the border not counting as blocked, as the core counts it)
    and two others that were candidates: the share of blocked cells and the mean length of
    the horizontal and vertical runs of free cells."""
    occ = grid.occupied
    free = ~occ
    n_free, n_edge = grid._inner.openness()
    starts_h = int((free & ~np.pad(free, ((0, 0), (1, 0)))[:, :-1]).sum())
    starts_v = int((free & ~np.pad(free, ((1, 0), (0, 0)))[:-1, :]).sum())
    return {
        "blocked": float(occ.mean()),
        "edge": n_edge / n_free,
        "run": 2 * n_free / (starts_h + starts_v),
    }


def median_times(fns: dict, repeat: int) -> dict[str, float]:
    """Median time of each of `fns`, timed round robin (one call of each per round), so
    that the load of a shared machine drifts over all of them alike."""
    for fn in fns.values():
        fn()  # warm up: builds the grid's search memory, as a replanning navigator has
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeat):
        for key, fn in fns.items():
            t = time.perf_counter()
            fn()
            times[key].append(time.perf_counter() - t)
    return {k: statistics.median(v) for k, v in times.items()}


def measure(name, grid, pairs, repeat, optimal=None):
    occ = grid.occupied
    row = {"map": name, "size": f"{occ.shape[0]} x {occ.shape[1]}", **grid_statistics(grid)}
    fns = {}
    for h, m in [*SEARCHES, ("auto", "auto")]:

        def plan_all(h=h, m=m):
            return [tn.astar(grid, s, g, heuristic=h, method=m) for s, g in pairs]

        paths = plan_all()
        if optimal is not None:
            for p, want in zip(paths, optimal):
                assert abs(p.cost - want) < 1e-4, (name, h, m, p.cost, want)
        fns[f"{h}/{m}"] = plan_all
        if h == "auto":
            row["picked"] = f"{paths[0].heuristic}/{paths[0].method}"
    try:
        import pyastar2d
    except ImportError:
        row["pyastar2d"] = float("nan")
    else:
        weights = np.where(occ, np.inf, 1.0).astype(np.float32)
        cells = [(grid.world_to_cell(*s), grid.world_to_cell(*g)) for s, g in pairs]

        def peer():
            return [pyastar2d.astar_path(weights, s, g, allow_diagonal=True) for s, g in cells]

        fns["pyastar2d"] = peer
    row.update(median_times(fns, repeat))
    row["fastest"] = min((f"{h}/{m}" for h, m in SEARCHES), key=lambda k: row[k])
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    rows = []
    for path in sorted(movingai_dir().glob("*.map")):
        grid = movingai.load_map(path)
        scen = movingai.load_scenarios(Path(f"{path}.scen"))[-QUERIES:]
        pairs = [(r.start_xy, r.goal_xy) for r in scen]
        rows.append(measure(path.name, grid, pairs, args.repeat, [r.optimal_length for r in scen]))
        print_row(rows[-1], header=len(rows) == 1)
    for n, density, seed in [(1024, 0.2, 1), (1024, 0.1, 2), (1024, 0.3, 3), (512, 0.05, 5)]:
        occ = random_grid(n, density, seed=seed)
        grid = tn.OccupancyGrid(occ)
        pairs = [((0.5, 0.5), (n - 0.5, n - 0.5))]
        try:
            tn.astar(grid, *pairs[0], heuristic="octile")
        except tn.NoPathError:
            continue
        rows.append(measure(f"random{n}-{round(density * 100)}-s{seed}", grid, pairs, args.repeat))
        print_row(rows[-1])
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


def print_row(row: dict, header: bool = False) -> None:
    keys = [f"{h}/{m}" for h, m in SEARCHES] + ["auto/auto", "pyastar2d"]
    if header:
        print(
            f"{'map':22} {'size':12} {'blocked':>7} {'edge':>6} {'run':>6} "
            + " ".join(f"{k:>12}" for k in keys)
            + "  fastest       picked      auto/peer"
        )
    print(
        f"{row['map']:22} {row['size']:12} {row['blocked']:7.3f} {row['edge']:6.3f} "
        f"{row['run']:6.1f} "
        + " ".join(f"{row[k] * 1e3:10.2f}ms" for k in keys)
        + f"  {row['fastest']:13} {row['picked']:11} {row['auto/auto'] / row['pyastar2d']:.2f}",
        flush=True,
    )


if __name__ == "__main__":
    main()
