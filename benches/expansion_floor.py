"""How many cells any A* must expand on the benchmark grid, per heuristic: the cells whose
``f = g + h`` is below the optimal cost, counted with SciPy's shortest paths (nothing of
TriNav's search is used). Prints the numbers quoted in the README's design notes.

    python benches/expansion_floor.py [--n 1024] [--density 0.2] [--seed 1]

Heuristics: octile, and the bound of ``heuristic="bfs"``: with ``K`` the fewest moves to the
goal (a breadth-first search under the no-corner-cutting rule) and ``M`` the Manhattan
distance, ``K`` when ``K >= M``, else ``(2K - M) + (M - K) sqrt 2``.
"""

from __future__ import annotations

import argparse

import numpy as np
from cases import move_graph, random_grid
from scipy.sparse.csgraph import dijkstra


def unit_moves(diagonal_cost: float):
    """Straight moves cost 1, diagonal ones `diagonal_cost` (a :func:`cases.move_graph` step)."""
    return lambda src, dst, diagonal: np.full(len(src), diagonal_cost if diagonal else 1.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=1024)
    parser.add_argument("--density", type=float, default=0.2)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    n = args.n
    free = ~random_grid(n, args.density, args.seed)
    start, goal = 0, n * n - 1
    g = dijkstra(move_graph(free, unit_moves(np.sqrt(2.0))), indices=start)
    best = g[goal]
    moves = dijkstra(move_graph(free, unit_moves(1.0)), indices=goal, unweighted=True)
    rows, cols = np.divmod(np.arange(n * n), n)
    dr, dc = np.abs(rows - (n - 1)), np.abs(cols - (n - 1))
    octile = np.maximum(dr, dc) + (np.sqrt(2.0) - 1) * np.minimum(dr, dc)
    k, m = np.maximum(moves, np.maximum(dr, dc)), dr + dc
    with np.errstate(invalid="ignore"):  # cells cut off from the goal: k is inf
        bound = np.where(k >= m, k, (2 * k - m) + (m - k) * np.sqrt(2.0))
    print(f"{n} x {n}, {args.density:.0%} blocks, seed {args.seed}: optimum {best:.4f}")
    for name, h in (("octile", octile), ("bfs", bound)):
        below = int(np.sum(np.isfinite(g) & (g + h < best - 1e-9)))
        print(f"  {name:6}: h(start) {h[start]:.4f}, cells with f below the optimum {below}")


if __name__ == "__main__":
    main()
