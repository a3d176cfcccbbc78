"""Reference twin of ``trinav-core/src/astar.rs``: optimal 8-connected A* with the same
rules: costs as exact step counts, neighbours in the order of MOVES, and the open list of
:class:`OpenList`."""

from __future__ import annotations

import heapq
import math

from ..errors import InvalidInputError, NoPathError, OccupiedCellError, OutOfGridError

MOVES = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
SQRT_2 = math.sqrt(2.0)
HEURISTICS = ("euclidean", "octile", "zero")

# A path cost as in Rust's `Steps`: straight unit steps times 2**32 plus sqrt(2) steps. Its
# length in cells is `(steps >> 32) + (steps & LOW) * SQRT_2`, the same float operations as
# `Steps::cells`; the searches write that expression out in their hot loops.
STRAIGHT = 1 << 32
DIAGONAL = 1
LOW = (1 << 32) - 1


class OpenList:
    """Twin of ``trinav-core/src/open_list.rs``: pops the lowest ``f`` first and, among equal
    ``f``, the entry pushed last; an entry never ranks below the ``f`` popped before it was
    pushed. Each entry carries a payload (the search keeps its cost there). Rust keeps that
    order with stacks of a bucket ring, this twin with heapq."""

    __slots__ = ("_heap", "_seq", "_current")

    def __init__(self, f: float, first: int, payload: int = 0):
        self._heap: list[tuple[float, int, int, int]] = []
        self._seq = 0
        self._current = f
        self.push(f, first, payload)

    def push(self, f: float, cell: int, payload: int = 0) -> None:
        self._seq += 1
        heapq.heappush(self._heap, (max(f, self._current), -self._seq, cell, payload))

    def pop(self) -> tuple[int, int] | None:
        """The next ``(cell, payload)``, or None when empty."""
        if not self._heap:
            return None
        f, _, cell, payload = heapq.heappop(self._heap)
        self._current = f
        return cell, payload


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


def estimate_fn(heuristic: str, goal: tuple[int, int]):
    """``f(steps, row, col)``: the estimate (cells) of a cell reached at cost ``steps``, as
    Rust's ``Heuristic::f``; raises for unknown heuristic names."""
    if heuristic not in HEURISTICS:
        raise InvalidInputError(
            f"heuristic must be 'euclidean', 'octile' or 'zero', got {heuristic!r}"
        )
    gr, gc = goal

    # One closure per heuristic, the length written out: this runs for every push.
    def euclidean(steps: int, r: int, c: int) -> float:
        dr, dc = r - gr, c - gc
        return (steps >> 32) + (steps & LOW) * SQRT_2 + math.sqrt(dr * dr + dc * dc)

    def octile(steps: int, r: int, c: int) -> float:
        dr, dc = abs(r - gr), abs(c - gc)
        hi, lo = (dr, dc) if dr > dc else (dc, dr)
        total = steps + ((hi - lo) << 32 | lo)
        return (total >> 32) + (total & LOW) * SQRT_2

    def zero(steps: int, r: int, c: int) -> float:
        return (steps >> 32) + (steps & LOW) * SQRT_2

    return {"euclidean": euclidean, "octile": octile, "zero": zero}[heuristic]


def astar_cells(
    occupied: list[list[bool]],
    resolution: float,
    start: tuple[int, int],
    goal: tuple[int, int],
    heuristic: str = "euclidean",
    allow_corner_cutting: bool = False,
) -> tuple[list[tuple[int, int]], float, int]:
    """Shortest path between cells ``(row, col)``: ``(cells, cost_m, expanded)``."""
    f_of = estimate_fn(heuristic, goal)
    check_endpoints(occupied, start, goal)
    rows, cols = len(occupied), len(occupied[0])
    occ = [bool(v) for row in occupied for v in row]

    n = rows * cols
    s, t = start[0] * cols + start[1], goal[0] * cols + goal[1]
    # best[j]: length (cells) of the cheapest cost found for j.
    best = [math.inf] * n
    parent = [-1] * n
    best[s] = 0.0
    open_list = OpenList(f_of(0, *start), s, 0)
    expanded = 0
    while (popped := open_list.pop()) is not None:
        i, gi = popped
        # No closed set, as in Rust: an entry is stale when a cheaper one for its cell was
        # pushed later (and expanded first); a closed cell's cost is optimal, so no step
        # ever improves on it.
        if (gi >> 32) + (gi & LOW) * SQRT_2 > best[i]:
            continue
        expanded += 1
        if i == t:
            break
        r, c = divmod(i, cols)
        for k, (dr, dc) in enumerate(MOVES):
            nr, nc = r + dr, c + dc
            if nr < 0 or nc < 0 or nr >= rows or nc >= cols:
                continue
            j = nr * cols + nc
            if occ[j]:
                continue
            if dr != 0 and dc != 0:
                side_a = not occ[nr * cols + c]
                side_b = not occ[r * cols + nc]
                ok = (side_a or side_b) if allow_corner_cutting else (side_a and side_b)
                if not ok:
                    continue
                ng = gi + DIAGONAL
            else:
                ng = gi + STRAIGHT
            via = (ng >> 32) + (ng & LOW) * SQRT_2
            if via < best[j]:
                best[j] = via
                parent[j] = k
                open_list.push(f_of(ng, nr, nc), j, ng)
    if best[t] == math.inf:
        raise NoPathError(f"no path from start cell {tuple(start)} to goal cell {tuple(goal)}")
    cells: list[tuple[int, int]] = [(goal[0], goal[1])]
    cur = goal
    while cur != start:
        dr, dc = MOVES[parent[cur[0] * cols + cur[1]]]
        cur = (cur[0] - dr, cur[1] - dc)
        cells.append(cur)
    cells.reverse()
    return cells, best[t] * resolution, expanded
