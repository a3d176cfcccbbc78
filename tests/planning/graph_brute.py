"""The independent solver of the A* tests: the 8-connected move graph of a grid built with a
plain loop over cells and moves, as a SciPy sparse matrix for
``scipy.sparse.csgraph.dijkstra``; nothing of TriNav is used to build it."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.sparse import csr_matrix

OFFSETS = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0)]

Cell = tuple[int, int]


def move_graph(
    blocked: np.ndarray, step: Callable[[Cell, Cell], float], corner_cutting: bool = False
) -> csr_matrix:
    """Directed move graph of the cells not `blocked` (flat index row * cols + col), a move
    from cell `a` to its neighbour `b` weighing ``step(a, b)`` (m, > 0: a zero weight would
    read as "no edge" in a sparse matrix).

    A diagonal move from (r, c) by (dr, dc) passes between (r + dr, c) and (r, c + dc): it
    needs both unblocked, or with `corner_cutting` at least one.
    """
    rows, cols = blocked.shape
    src, dst, weight = [], [], []
    for r in range(rows):
        for c in range(cols):
            if blocked[r, c]:
                continue
            for dr, dc in OFFSETS:
                nr, nc = r + dr, c + dc
                if not (0 <= nr < rows and 0 <= nc < cols) or blocked[nr, nc]:
                    continue
                if dr and dc:
                    a, b = not blocked[nr, c], not blocked[r, nc]
                    if not ((a or b) if corner_cutting else (a and b)):
                        continue
                src.append(r * cols + c)
                dst.append(nr * cols + nc)
                weight.append(step((r, c), (nr, nc)))
    n = rows * cols
    return csr_matrix((weight, (src, dst)), shape=(n, n))
