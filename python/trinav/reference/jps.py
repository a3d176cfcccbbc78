"""Reference twin of ``trinav-core/src/search/jps.rs``: jump point search with the pruning rules
of the no-corner-cutting variant, the same open list and the same direction order."""

from __future__ import annotations

import math

from ..errors import InvalidInputError
from .astar import (
    DIAGONAL,
    LOW,
    MOVES,
    SQRT_2,
    STRAIGHT,
    OpenList,
    estimate_for,
    no_path,
    plan,
)


def jps_cells(
    occupied: list[list[bool]],
    resolution: float,
    start: tuple[int, int],
    goal: tuple[int, int],
    heuristic: str = "auto",
    allow_corner_cutting: bool = False,
) -> tuple[list[tuple[int, int]], float, int]:
    """Shortest path between cells by jump point search: ``(cells, cost_m, expanded)``."""
    if allow_corner_cutting:
        raise InvalidInputError(
            "jump point search needs allow_corner_cutting = false; use plain A* to cut corners"
        )
    return plan(
        occupied,
        resolution,
        start,
        goal,
        heuristic,
        "jps",
        False,
        lambda h, limit: _jps_once(occupied, resolution, start, goal, h, limit),
    )


def _jps_once(
    occupied: list[list[bool]],
    resolution: float,
    start: tuple[int, int],
    goal: tuple[int, int],
    heuristic: str,
    limit: float | None,
) -> tuple[list[tuple[int, int]], float, int, float | None]:
    """One search of :func:`jps_cells` with the count's `limit`: ``(cells, cost_m,
    expanded, kept)``."""
    f_of, kept = estimate_for(heuristic, occupied, start, goal, False, limit)
    rows, cols = len(occupied), len(occupied[0])
    w = cols + 2
    # Padded by one blocked cell per side; padded indices order cells like flat indices.
    blocked = [True] * ((rows + 2) * w)
    for r, line in enumerate(occupied):
        for c, o in enumerate(line):
            blocked[(r + 1) * w + c + 1] = bool(o)

    def rc(p: int) -> tuple[int, int]:
        return p // w - 1, p % w - 1

    s = (start[0] + 1) * w + start[1] + 1
    t = (goal[0] + 1) * w + goal[1] + 1

    def forced(n: int, d: int, side: int) -> bool:
        return (not blocked[n + side] and blocked[n - d + side]) or (
            not blocked[n - side] and blocked[n - d - side]
        )

    def straight(p: int, d: int, side: int):
        n, k = p, 0
        while True:
            n += d
            k += 1
            if blocked[n]:
                return None
            if n == t or forced(n, d, side):
                return n, k

    def diagonal(p: int, dr: int, dc: int):
        vert, horiz = dr * w, dc
        n, k = p, 0
        while True:
            if blocked[n + vert] or blocked[n + horiz]:
                return None
            n += vert + horiz
            k += 1
            if blocked[n]:
                return None
            if n == t or straight(n, vert, 1) is not None or straight(n, horiz, w) is not None:
                return n, k

    def jump(p: int, k: int):
        dr, dc = MOVES[k]
        if dr == 0:
            return straight(p, dc, w)
        if dc == 0:
            return straight(p, dr * w, 1)
        return diagonal(p, dr, dc)

    def successors(n: int, arrival: int) -> int:
        if arrival < 0:
            return 0xFF
        dr, dc = MOVES[arrival]
        mask = 1 << arrival
        if dr != 0 and dc != 0:
            mask |= 1 << MOVES.index((dr, 0)) | 1 << MOVES.index((0, dc))
        else:
            d = dr * w + dc
            sides = ((1, 0), (-1, 0)) if dr == 0 else ((0, 1), (0, -1))
            for sr, sc in sides:
                sd = sr * w + sc
                if not blocked[n + sd] and blocked[n - d + sd]:
                    mask |= 1 << MOVES.index((sr, sc)) | 1 << MOVES.index((sr + dr, sc + dc))
        return mask

    best: dict[int, float] = {s: 0.0}
    parent: dict[int, int] = {}
    arrival: dict[int, int] = {}
    closed: set[int] = set()
    open_list = OpenList(f_of(0, *rc(s)), s, 0)
    expanded = 0
    while (popped := open_list.pop()) is not None:
        i, gi = popped
        if i in closed:
            continue
        closed.add(i)
        expanded += 1
        if i == t:
            break
        mask = successors(i, arrival.get(i, -1))
        found = []
        for k in range(8):
            if mask & (1 << k):
                hit = jump(i, k)
                if hit is not None:
                    found.append((hit[0], hit[1], k))
        for j, steps, k in found:
            if j in closed:
                continue
            dr, dc = MOVES[k]
            ng = gi + steps * (DIAGONAL if dr != 0 and dc != 0 else STRAIGHT)
            via = (ng >> 32) + (ng & LOW) * SQRT_2  # its length in cells
            if via < best.get(j, math.inf):
                best[j] = via
                parent[j] = i
                arrival[j] = k
                open_list.push(f_of(ng, *rc(j)), j, ng)
    if t not in closed:
        raise no_path(start, goal)
    cells: list[tuple[int, int]] = [(goal[0], goal[1])]
    cur = t
    while cur != s:
        p = parent[cur]
        (r, c), (r0, c0) = rc(cur), rc(p)
        dr, dc = (r0 > r) - (r0 < r), (c0 > c) - (c0 < c)
        while (r, c) != (r0, c0):
            r, c = r + dr, c + dc
            cells.append((r, c))
        cur = p
    cells.reverse()
    return cells, best[t] * resolution, expanded, kept
