"""Reference twin of ``trinav-core/src/simplify.rs``: exact integer supercover test and the
collision-aware Ramer-Douglas-Peucker simplification."""

from __future__ import annotations

import math

from ..errors import InvalidInputError


def segment_is_free(occupied: list[list[bool]], a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether the segment between the centres of cells `a` and `b` touches only free cells."""
    rows, cols = len(occupied), len(occupied[0])

    def free(x: int, y: int) -> bool:
        return 0 <= y < rows and 0 <= x < cols and not occupied[y][x]

    inside_a = 0 <= a[0] < rows and 0 <= a[1] < cols
    inside_b = 0 <= b[0] < rows and 0 <= b[1] < cols
    if not (inside_a and inside_b):
        return False
    x, y = a[1], a[0]
    dx, dy = b[1] - x, b[0] - y
    nx, ny = abs(dx), abs(dy)
    sx, sy = (dx > 0) - (dx < 0), (dy > 0) - (dy < 0)
    if not free(x, y):
        return False
    ix = iy = 0
    while ix < nx or iy < ny:
        decision = (1 + 2 * ix) * ny - (1 + 2 * iy) * nx
        if decision == 0:
            if not free(x + sx, y) or not free(x, y + sy):
                return False
            x += sx
            y += sy
            ix += 1
            iy += 1
        elif decision < 0:
            x += sx
            ix += 1
        else:
            y += sy
            iy += 1
        if not free(x, y):
            return False
    return True


def simplify_cells(
    occupied: list[list[bool]],
    resolution: float,
    cells: list[tuple[int, int]],
    epsilon: float,
) -> list[int]:
    """Indices of `cells` kept by the collision-aware RDP (first and last always kept)."""
    if math.isnan(epsilon) or epsilon < 0.0:
        raise InvalidInputError(f"epsilon must be >= 0, got {epsilon}")
    if not cells:
        raise InvalidInputError("path has no cells")
    rows, cols = len(occupied), len(occupied[0])
    for i, (r, c) in enumerate(cells):
        if not (0 <= r < rows and 0 <= c < cols):
            raise InvalidInputError(f"path cell {i} ({r}, {c}) is outside the {rows} x {cols} grid")
    n = len(cells)
    keep = [False] * n
    keep[0] = keep[n - 1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j < i + 2:
            continue
        ar, ac = cells[i]
        dr, dc = cells[j][0] - ar, cells[j][1] - ac
        len2 = dr * dr + dc * dc
        far_k, far_score = i + 1, -1
        for k in range(i + 1, j):
            er, ec = cells[k][0] - ar, cells[k][1] - ac
            score = er * er + ec * ec if len2 == 0 else abs(dc * er - dr * ec)
            if score > far_score:
                far_k, far_score = k, score
        if len2 == 0:
            deviation = math.sqrt(far_score) * resolution
        else:
            deviation = far_score / math.sqrt(len2) * resolution
        if deviation <= epsilon and segment_is_free(occupied, cells[i], cells[j]):
            continue
        keep[far_k] = True
        stack.append((far_k, j))
        stack.append((i, far_k))
    return [k for k in range(n) if keep[k]]
