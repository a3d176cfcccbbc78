"""Reference twin of ``trinav-core/src/astar.rs``: optimal 8-connected A* with the same
rules: neighbours in the order of MOVES, and the open list of :class:`OpenList`."""

from __future__ import annotations

import heapq
import math

from ..errors import InvalidInputError, NoPathError, OccupiedCellError, OutOfGridError

MOVES = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
SQRT_2 = math.sqrt(2.0)
HEURISTICS = ("euclidean", "octile", "zero")


class OpenList:
    """Twin of ``trinav-core/src/open_list.rs``: pops the lowest ``f`` first and, among equal
    ``f``, the entry pushed last; an entry never ranks below the ``f`` popped before it was
    pushed. Rust keeps that order with a stack and a bucket queue, this twin with heapq."""

    __slots__ = ("_heap", "_seq", "_current")

    def __init__(self, f: float, first: int):
        self._heap: list[tuple[float, int, int]] = []
        self._seq = 0
        self._current = f
        self.push(f, first)

    def push(self, f: float, cell: int) -> None:
        self._seq += 1
        heapq.heappush(self._heap, (max(f, self._current), -self._seq, cell))

    def pop(self) -> int | None:
        if not self._heap:
            return None
        f, _, cell = heapq.heappop(self._heap)
        self._current = f
        return cell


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
    """The heuristic (m) of a cell ``(row, col)`` as a function; raises for unknown names."""
    if heuristic not in HEURISTICS:
        raise InvalidInputError(
            f"heuristic must be 'euclidean', 'octile' or 'zero', got {heuristic!r}"
        )
    gr, gc = goal

    def h(r: int, c: int) -> float:
        dr, dc = abs(r - gr), abs(c - gc)
        if heuristic == "euclidean":
            return resolution * math.sqrt(dr * dr + dc * dc)
        if heuristic == "octile":
            return resolution * (max(dr, dc) + (SQRT_2 - 1.0) * min(dr, dc))
        return 0.0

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
    h_of = heuristic_fn(heuristic, resolution, goal)
    check_endpoints(occupied, start, goal)
    rows, cols = len(occupied), len(occupied[0])
    occ = [bool(v) for row in occupied for v in row]
    straight, diagonal = resolution, resolution * SQRT_2

    n = rows * cols
    s, t = start[0] * cols + start[1], goal[0] * cols + goal[1]
    g = [math.inf] * n
    closed = [False] * n
    parent = [-1] * n
    g[s] = 0.0
    open_list = OpenList(h_of(*start), s)
    expanded = 0
    while (i := open_list.pop()) is not None:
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
                open_list.push(ng + h_of(nr, nc), j)
    if not closed[t]:
        raise NoPathError(f"no path from start cell {tuple(start)} to goal cell {tuple(goal)}")
    cells: list[tuple[int, int]] = [(goal[0], goal[1])]
    cur = goal
    while cur != start:
        dr, dc = MOVES[parent[cur[0] * cols + cur[1]]]
        cur = (cur[0] - dr, cur[1] - dc)
        cells.append(cur)
    cells.reverse()
    return cells, g[t], expanded
