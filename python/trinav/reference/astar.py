"""Reference twin of ``trinav-core/src/astar.rs``: optimal 8-connected A* with the same
ordering rules (open list by ``(f, d2, flat index)`` where d2 is the squared cell distance to
the goal, saturated at 2**32 - 1; neighbours in the order of MOVES)."""

from __future__ import annotations

import heapq
import math

from ..errors import InvalidInputError, NoPathError, OccupiedCellError, OutOfGridError

MOVES = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
SQRT_2 = math.sqrt(2.0)
HEURISTICS = ("euclidean", "octile", "zero")
D2_MAX = 2**32 - 1


def check_endpoints(
    occupied: list[list[bool]], start: tuple[int, int], goal: tuple[int, int]
) -> None:
    """Raise unless `start` and `goal` are inside the grid and free."""
    rows, cols = len(occupied), len(occupied[0])
    for what, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < rows and 0 <= c < cols):
            raise OutOfGridError(f"{what} cell ({r}, {c}) is outside the {rows} x {cols} grid")
        if occupied[r][c]:
            raise OccupiedCellError(f"{what} cell ({r}, {c}) is occupied")


def heuristic_fn(heuristic: str, resolution: float, goal: tuple[int, int]):
    """``(h, d2)`` of a cell ``(row, col)`` as a function: the heuristic (m) and the
    saturated squared cell distance to the goal that breaks ties among equal f."""
    gr, gc = goal

    def h(r: int, c: int) -> tuple[float, int]:
        dr, dc = abs(r - gr), abs(c - gc)
        d2 = min(dr * dr + dc * dc, D2_MAX)
        if heuristic == "euclidean":
            return resolution * math.sqrt(dr * dr + dc * dc), d2
        if heuristic == "octile":
            return resolution * (max(dr, dc) + (SQRT_2 - 1.0) * min(dr, dc)), d2
        return 0.0, d2

    return h


def astar_cells(
    occupied: list[list[bool]],
    resolution: float,
    start: tuple[int, int],
    goal: tuple[int, int],
    heuristic: str = "euclidean",
    allow_corner_cutting: bool = False,
) -> tuple[list[tuple[int, int]], float, int]:
    """Shortest path between cells ``(row, col)``: ``(cells, cost_m, expanded)``."""
    if heuristic not in HEURISTICS:
        raise InvalidInputError(
            f"heuristic must be 'euclidean', 'octile' or 'zero', got {heuristic!r}"
        )
    check_endpoints(occupied, start, goal)
    rows, cols = len(occupied), len(occupied[0])
    occ = [bool(v) for row in occupied for v in row]
    straight, diagonal = resolution, resolution * SQRT_2
    h_of = heuristic_fn(heuristic, resolution, goal)

    n = rows * cols
    s, t = start[0] * cols + start[1], goal[0] * cols + goal[1]
    g = [math.inf] * n
    closed = [False] * n
    parent = [-1] * n
    g[s] = 0.0
    hs, ds = h_of(*start)
    open_list = [(hs, ds, s)]
    expanded = 0
    while open_list:
        _, _, i = heapq.heappop(open_list)
        if closed[i]:
            continue
        closed[i] = True
        expanded += 1
        if i == t:
            break
        r, c = divmod(i, cols)
        gi = g[i]
        for k, (dr, dc) in enumerate(MOVES):
            nr, nc = r + dr, c + dc
            if nr < 0 or nc < 0 or nr >= rows or nc >= cols:
                continue
            j = nr * cols + nc
            if occ[j] or closed[j]:
                continue
            if dr != 0 and dc != 0:
                side_a = not occ[nr * cols + c]
                side_b = not occ[r * cols + nc]
                ok = (side_a or side_b) if allow_corner_cutting else (side_a and side_b)
                if not ok:
                    continue
                step = diagonal
            else:
                step = straight
            ng = gi + step
            if ng < g[j]:
                g[j] = ng
                parent[j] = k
                hj, dj = h_of(nr, nc)
                heapq.heappush(open_list, (ng + hj, dj, j))
    if not closed[t]:
        raise NoPathError(f"no path from start cell {tuple(start)} to goal cell {tuple(goal)}")
    cells = [tuple(goal)]
    cur = goal
    while cur != start:
        dr, dc = MOVES[parent[cur[0] * cols + cur[1]]]
        cur = (cur[0] - dr, cur[1] - dc)
        cells.append(cur)
    cells.reverse()
    return cells, g[t], expanded
