"""Reference twin of ``trinav-core/src/search/astar.rs``: optimal 8-connected A* with the
same rules: costs as exact step counts, neighbours in the order of MOVES, and the open list
of :class:`OpenList`; with the twins of the heuristics (``search/estimate.rs``,
``search/move_counts.rs``) and of the automatic choice (``search/choice.rs``)."""

from __future__ import annotations

import heapq
import math

from ..errors import InvalidInputError, NoPathError, OccupiedCellError, OutOfGridError

MOVES = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
SQRT_2 = math.sqrt(2.0)
HEURISTICS = ("auto", "euclidean", "octile", "zero", "bfs")
# Move counts of the "bfs" heuristic read at most this, as in Rust's `move_counts::CAP`.
MOVES_CAP = 65534
# As Rust's `choice::EDGE_NUM / EDGE_DEN`: a map is cluttered when at least a quarter of its
# free cells have a blocked 8-neighbour.
EDGE_NUM, EDGE_DEN = 1, 4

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


def no_path(start: tuple[int, int], goal: tuple[int, int]) -> NoPathError:
    """The error of a search that finds no path (the message as Rust's)."""
    return NoPathError(f"no path from start cell {tuple(start)} to goal cell {tuple(goal)}")


def walk_back(
    moves: list[int], cols: int, start: tuple[int, int], goal: tuple[int, int]
) -> list[tuple[int, int]]:
    """The cells from `start` to `goal`, read back from `goal` along ``moves[i]``: the index
    into MOVES of the step that reached flat cell ``i = row * cols + col``."""
    cells: list[tuple[int, int]] = [(goal[0], goal[1])]
    cur = goal
    while cur != start:
        dr, dc = MOVES[moves[cur[0] * cols + cur[1]]]
        cur = (cur[0] - dr, cur[1] - dc)
        cells.append(cur)
    cells.reverse()
    return cells


def check_heuristic(heuristic: str) -> None:
    """Raise unless `heuristic` names one (the message as Rust's)."""
    if heuristic not in HEURISTICS:
        raise InvalidInputError(
            f"heuristic must be 'auto', 'euclidean', 'octile', 'zero' or 'bfs', got {heuristic!r}"
        )


def openness(occupied: list[list[bool]]) -> tuple[int, int]:
    """Twin of Rust's ``Openness::count``: the free cells, and those with a blocked cell
    among their 8 neighbours (cells beyond the border do not count as blocked). Rows are
    Python ints of bits, bit ``c + 1`` = column ``c`` free, with a free column of padding on
    either side, so that a row costs a few big-integer operations."""
    cols = len(occupied[0])
    padded = [
        int("1" + "".join("0" if o else "1" for o in reversed(line)) + "1", 2) for line in occupied
    ]
    full = (1 << (cols + 2)) - 1
    inside = full & ~1 & ~(1 << (cols + 1))
    free = edge = 0
    for r, here in enumerate(padded):
        up = padded[r - 1] if r > 0 else full
        down = padded[r + 1] if r + 1 < len(padded) else full
        v = up & here & down  # free columns of the 3 x 1 block around each cell
        open_ = v & (v << 1) & (v >> 1)  # and of the 3 x 3 block
        cells = here & inside
        free += bin(cells).count("1")
        edge += bin(cells & ~open_).count("1")
    return free, edge


def resolve(
    occupied: list[list[bool]], heuristic: str, method: str, allow_corner_cutting: bool
) -> tuple[str, str]:
    """Twin of Rust's ``search::choice::resolve``: `heuristic` and `method` with each
    ``"auto"`` replaced by the choice for the map (octile jump point search on open maps,
    the bfs bound with jump point search on cluttered ones, plain A* when corners may be
    cut)."""
    if heuristic == "auto" or method == "auto":
        free, edge = openness(occupied)
        cluttered = free > 0 and edge * EDGE_DEN >= free * EDGE_NUM
        if heuristic == "auto":
            heuristic = "bfs" if cluttered else "octile"
        if method == "auto":
            method = "astar" if allow_corner_cutting else "jps"
    return heuristic, method


def octile_cells(dr: int, dc: int) -> float:
    """The octile distance (cells) of a cell `dr` rows and `dc` columns away, as Rust's
    ``Steps::octile(dr, dc).cells()``."""
    hi, lo = (dr, dc) if dr > dc else (dc, dr)
    return (hi - lo) + lo * SQRT_2


def region_test(start: tuple[int, int], goal: tuple[int, int], limit: float):
    """Twin of Rust's ``move_counts::Region``: ``inside(r, c)``, whether cell ``(r, c)``
    has ``octile(start, n) + octile(n, goal) <= limit``, decided per 8 x 8 tile of the
    padded grid as Rust decides it (all of a tile when its corners are inside, none when a
    lower bound over it is outside, else cell by cell)."""
    sr, sc, gr, gc = start[0] + 1, start[1] + 1, goal[0] + 1, goal[1] + 1

    def total(r: int, c: int) -> float:
        return octile_cells(abs(r - sr), abs(c - sc)) + octile_cells(abs(r - gr), abs(c - gc))

    def gap(p: int, lo: int, hi: int) -> int:
        return lo - p if p < lo else max(p - hi, 0)

    tiles: dict[tuple[int, int], int] = {}  # per tile: 1 all inside, 0 none, -1 per cell

    def inside(r: int, c: int) -> bool:
        pr, pc = r + 1, c + 1
        r0, c0 = pr - pr % 8, pc - pc % 8
        kind = tiles.get((r0, c0))
        if kind is None:
            r7, c7 = r0 + 7, c0 + 7
            if all(total(a, b) <= limit for a, b in ((r0, c0), (r0, c7), (r7, c0), (r7, c7))):
                kind = 1
            else:
                low = octile_cells(gap(sr, r0, r7), gap(sc, c0, c7)) + octile_cells(
                    gap(gr, r0, r7), gap(gc, c0, c7)
                )
                kind = 0 if low > limit else -1
            tiles[r0, c0] = kind
        return kind == 1 or (kind == -1 and total(pr, pc) <= limit)

    return inside


def move_counts(
    occupied: list[list[bool]],
    start: tuple[int, int],
    goal: tuple[int, int],
    allow_corner_cutting: bool,
    limit: float | None = None,
) -> tuple[dict[tuple[int, int], int], int] | None:
    """Twin of ``move_counts.rs``: the fewest moves from each cell to `goal` (a
    breadth-first search under the corner rule), level by level until the level that
    reaches `start`, over the cells of :func:`region_test` when `limit` is given. Returns
    the counts of the cells reached and the count of the others (one more than the last
    level), or None when `start` cannot be reached."""
    rows, cols = len(occupied), len(occupied[0])
    inside = None if limit is None else region_test(start, goal, limit)

    def free(r: int, c: int) -> bool:
        return (
            0 <= r < rows
            and 0 <= c < cols
            and not occupied[r][c]
            and (inside is None or inside(r, c))
        )

    counts = {goal: 0}
    frontier = [goal]
    level = 0
    while start not in counts:
        if not frontier:
            return None
        level += 1
        found = []
        for r, c in frontier:
            for dr, dc in MOVES:
                n = (r + dr, c + dc)
                if n in counts or not free(*n):
                    continue
                if dr and dc:
                    a, b = free(r + dr, c), free(r, c + dc)
                    if not ((a or b) if allow_corner_cutting else (a and b)):
                        continue
                counts[n] = level
                found.append(n)
        frontier = found
    return counts, level + 1


def estimate_fn(
    heuristic: str,
    goal: tuple[int, int],
    moves: tuple[dict[tuple[int, int], int], int] | None = None,
):
    """``f(steps, row, col)``: the estimate (cells) of a cell reached at cost ``steps``, as
    Rust's ``Estimate::f``; `moves` is what :func:`move_counts` returned, for ``"bfs"``.
    Raises for unknown heuristic names."""
    check_heuristic(heuristic)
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

    if heuristic != "bfs":
        return {"euclidean": euclidean, "octile": octile, "zero": zero}[heuristic]
    if moves is None:
        raise InvalidInputError("the 'bfs' heuristic needs its move counts")
    counts, beyond = moves
    beyond = min(beyond, MOVES_CAP)

    def bfs(steps: int, r: int, c: int) -> float:
        dr, dc = abs(r - gr), abs(c - gc)
        # The cheapest step mix of k moves covering the Manhattan distance m (see Rust's
        # `move_counts::bound`); k at least the Chebyshev distance.
        k = max(min(counts.get((r, c), beyond), MOVES_CAP), dr, dc)
        m = dr + dc
        total = steps + ((k << 32) if k >= m else ((2 * k - m) << 32 | (m - k)))
        return (total >> 32) + (total & LOW) * SQRT_2

    return bfs


# As Rust's `search::REGION_SLACK`.
REGION_SLACK = 1.1


def estimate_for(
    heuristic: str,
    occupied: list[list[bool]],
    start: tuple[int, int],
    goal: tuple[int, int],
    allow_corner_cutting: bool,
    limit: float | None = None,
):
    """``(estimate, kept)``: the estimate of a search from `start` to `goal` (NoPathError
    when ``"bfs"``'s move count finds `start` cut off from `goal`), and the limit its count
    kept to, as Rust's ``Estimate::counted_within``: for ``"bfs"`` with a `limit`, a count
    over the region of that limit first, over all cells when that one does not reach
    `start` within a bound of at most the limit."""
    if heuristic != "bfs":
        return estimate_fn(heuristic, goal), None
    ends = (start[0], start[1]), (goal[0], goal[1])
    if limit is not None:
        limit = limit * (1.0 + 1e-12) + 1e-9
        moves = move_counts(occupied, *ends, allow_corner_cutting, limit)
        if moves is not None:
            dr, dc = abs(start[0] - goal[0]), abs(start[1] - goal[1])
            k, m = max(moves[1] - 1, dr, dc), dr + dc
            straight, diagonal = (k, 0) if k >= m else (2 * k - m, m - k)
            if straight + diagonal * SQRT_2 <= limit:
                return estimate_fn(heuristic, goal, moves), limit
    moves = move_counts(occupied, *ends, allow_corner_cutting)
    if moves is None:
        raise no_path(start, goal)
    return estimate_fn(heuristic, goal, moves), None


def plan(
    occupied,
    resolution: float,
    start,
    goal,
    heuristic: str,
    method: str,
    allow_corner_cutting: bool,
    search,
):
    """Twin of Rust's ``search::plan`` for `method`: the heuristic checked and resolved,
    the endpoints checked, then :func:`with_retry` of ``search(heuristic, limit)``."""
    check_heuristic(heuristic)
    heuristic, _ = resolve(occupied, heuristic, method, allow_corner_cutting)
    check_endpoints(occupied, start, goal)
    return with_retry(lambda limit: search(heuristic, limit), heuristic, start, goal, resolution)


def with_retry(search, heuristic: str, start, goal, resolution: float):
    """Twin of the loop of Rust's ``search::plan``: ``search(limit)`` returns ``(cells,
    cost_m, expanded, kept)``; for ``"bfs"`` the first limit is the octile distance times
    REGION_SLACK plus two cells, and a path dearer than the kept limit runs again with its
    cost as the limit."""
    limit = None
    if heuristic == "bfs":
        limit = octile_cells(abs(start[0] - goal[0]), abs(start[1] - goal[1])) * REGION_SLACK
        limit += 2.0
    while True:
        cells, cost, expanded, kept = search(limit)
        if kept is not None and cost > kept * resolution:
            limit = cost / resolution * (1.0 + 1e-12)
            continue
        return cells, cost, expanded


def astar_cells(
    occupied: list[list[bool]],
    resolution: float,
    start: tuple[int, int],
    goal: tuple[int, int],
    heuristic: str = "auto",
    allow_corner_cutting: bool = False,
) -> tuple[list[tuple[int, int]], float, int]:
    """Shortest path between cells ``(row, col)``: ``(cells, cost_m, expanded)``."""
    cut = allow_corner_cutting
    return plan(
        occupied,
        resolution,
        start,
        goal,
        heuristic,
        "astar",
        cut,
        lambda h, limit: _astar_once(occupied, resolution, start, goal, h, cut, limit),
    )


def _astar_once(
    occupied: list[list[bool]],
    resolution: float,
    start: tuple[int, int],
    goal: tuple[int, int],
    heuristic: str,
    allow_corner_cutting: bool,
    limit: float | None,
) -> tuple[list[tuple[int, int]], float, int, float | None]:
    """One search of :func:`astar_cells` with the count's `limit`: ``(cells, cost_m,
    expanded, kept)``."""
    f_of, kept = estimate_for(heuristic, occupied, start, goal, allow_corner_cutting, limit)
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
        raise no_path(start, goal)
    return walk_back(parent, cols, start, goal), best[t] * resolution, expanded, kept


# As Rust's `search::costs::MAX_FREE_COST`: the weight of a cost grid is normalised by it.
MAX_FREE_COST = 252


def cost_astar_cells(
    costs: list[list[int]],
    lethal: int,
    resolution: float,
    start: tuple[int, int],
    goal: tuple[int, int],
    cost_weight: float = 1.0,
) -> tuple[list[tuple[int, int]], float, int]:
    """Twin of ``trinav-core/src/search/costs.rs``: the cheapest path between cells
    ``(row, col)`` of a cost grid (blocked from `lethal` up) for the step cost
    ``length * (1 + cost_weight * (c_a + c_b) / (2 * 252))``, no corner cutting, octile
    heuristic; ``(cells, cost_m, expanded)``. The same float operations in the same order
    as Rust, so the same path and cost."""
    if not (math.isfinite(cost_weight) and cost_weight >= 0.0):
        raise InvalidInputError(f"cost_weight must be finite and >= 0, got {cost_weight}")
    rows, cols = len(costs), len(costs[0])
    flat = [c for row in costs for c in row]
    blocked = [c >= lethal for c in flat]
    for what, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < rows and 0 <= c < cols):
            raise OutOfGridError(f"{what} cell ({r}, {c}) is outside the {rows} x {cols} grid")
        if blocked[r * cols + c]:
            raise OccupiedCellError(f"{what} cell ({r}, {c}) is blocked")
    factor = [1.0 + cost_weight * s / (2.0 * MAX_FREE_COST) for s in range(511)]
    gr, gc = goal

    def h(r: int, c: int) -> float:
        dr, dc = abs(r - gr), abs(c - gc)
        hi, lo = (dr, dc) if dr > dc else (dc, dr)
        return (hi - lo) + lo * SQRT_2

    s, t = start[0] * cols + start[1], goal[0] * cols + goal[1]
    best = [math.inf] * (rows * cols)
    parent = [-1] * (rows * cols)
    closed = [False] * (rows * cols)
    best[s] = 0.0
    # The payload is the cost so far, a float here (an int of steps in the binary search).
    open_list = OpenList(h(*start), s, 0.0)  # type: ignore[arg-type]
    expanded = 0
    while (popped := open_list.pop()) is not None:
        i, gi = popped
        if closed[i]:
            continue
        closed[i] = True
        expanded += 1
        if i == t:
            break
        r, c = divmod(i, cols)
        ci = flat[i]
        for k, (dr, dc) in enumerate(MOVES):
            nr, nc = r + dr, c + dc
            if nr < 0 or nc < 0 or nr >= rows or nc >= cols:
                continue
            j = nr * cols + nc
            if blocked[j] or closed[j]:
                continue
            mult = factor[ci + flat[j]]
            if dr != 0 and dc != 0:
                if blocked[nr * cols + c] or blocked[r * cols + nc]:
                    continue
                ng = gi + SQRT_2 * mult
            else:
                ng = gi + mult
            if ng < best[j]:
                best[j] = ng
                parent[j] = k
                open_list.push(ng + h(nr, nc), j, ng)  # type: ignore[arg-type]
    if not closed[t]:
        raise no_path(start, goal)
    return walk_back(parent, cols, start, goal), best[t] * resolution, expanded
