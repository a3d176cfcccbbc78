"""Independent NumPy brute force for the World tests: signed distances to every shape from
first principles (nearest edge segment, sign by the side of every edge), footprint
distances from vertex-edge pairs and sampled projection directions, the rasterisation rule
over cell squares, and a runner for cases that must not hang or exhaust memory."""

from __future__ import annotations

import resource
import subprocess
import sys
import textwrap

import numpy as np

import trinav as tn


def segment_distance(p, a, b):
    """Distance from points `p` (n, 2) to the segment a-b (a point when a == b)."""
    p = np.asarray(p, float)
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    l2 = float(d @ d)
    t = np.zeros(len(p)) if l2 == 0.0 else np.clip((p - a) @ d / l2, 0.0, 1.0)
    return np.hypot(*(p - a - t[:, None] * d).T)


def polygon_sd(p, verts):
    """Signed distance from points `p` (n, 2) to the convex polygon `verts` (k, 2), either
    orientation: nearest edge segment, negative where every edge has the point on the same
    side."""
    v = np.asarray(verts, float)
    k = len(v)
    d = np.min([segment_distance(p, v[i], v[(i + 1) % k]) for i in range(k)], axis=0)
    e = np.roll(v, -1, axis=0) - v
    w = np.asarray(p, float)[:, None, :] - v[None, :, :]
    cross = e[None, :, 0] * w[:, :, 1] - e[None, :, 1] * w[:, :, 0]
    inside = (cross >= 0).all(axis=1) | (cross <= 0).all(axis=1)
    return np.where(inside, -d, d)


def box_vertices(b):
    x0, x1, y0, y1 = b
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)


def shapes_of(circles=(), polygons=(), boxes=(), walls=()):
    """Every obstacle as ('circle', (x, y, r)) or ('polygon', (k, 2) vertices) or ('wall',
    (2, 2)), numbered as the World numbers them: circles, polygons, boxes, walls."""
    out = [("circle", np.asarray(c, float)) for c in np.asarray(circles, float).reshape(-1, 3)]
    out += [("polygon", np.asarray(p, float)) for p in polygons]
    out += [("polygon", box_vertices(b)) for b in np.asarray(boxes, float).reshape(-1, 4)]
    out += [
        ("wall", np.asarray(w, float).reshape(2, 2))
        for w in np.asarray(walls, float).reshape(-1, 4)
    ]
    return out


def obstacle_sd(shape, p):
    kind, s = shape
    p = np.asarray(p, float)
    if kind == "circle":
        return np.hypot(p[:, 0] - s[0], p[:, 1] - s[1]) - s[2]
    if kind == "polygon":
        return polygon_sd(p, s)
    return segment_distance(p, s[0], s[1])


def bounds_sd(bounds, p):
    xmin, xmax, ymin, ymax = bounds
    p = np.asarray(p, float)
    x, y = p[:, 0], p[:, 1]
    return np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y])


def all_sd(shapes, bounds, p):
    """(n_obstacles + 1, n) signed distances; the last row is the bounds'."""
    rows = [obstacle_sd(s, p) for s in shapes] + [bounds_sd(bounds, p)]
    return np.array(rows).reshape(len(shapes) + 1, len(p))


def world_sd(shapes, bounds, p):
    return all_sd(shapes, bounds, p).min(axis=0)


# --- random worlds -------------------------------------------------------------------------


def ellipse_polygon(rng, cx, cy, size):
    """A random convex polygon: points at increasing angles on a rotated ellipse, in either
    orientation."""
    k = int(rng.integers(3, 9))
    angles = (np.arange(k) + 0.8 * rng.random(k)) * 2 * np.pi / k
    if rng.random() < 0.5:
        angles = angles[::-1]
    rx, ry, rot = size, size * (0.3 + rng.random()), rng.uniform(0, 2 * np.pi)
    e = np.column_stack([rx * np.cos(angles), ry * np.sin(angles)])
    c, s_ = np.cos(rot), np.sin(rot)
    return e @ np.array([[c, -s_], [s_, c]]).T + (cx, cy)


def random_world(seed, n=12, span=10.0):
    """(World, shapes for the brute force, bounds) with circles, polygons, boxes and walls,
    some of them poking out of the bounds."""
    rng = np.random.default_rng(seed)
    bounds = (-0.1 * span, span, -0.2 * span, 0.8 * span)
    circles, polygons, boxes, walls = [], [], [], []
    for i in range(n):
        x, y = rng.uniform(-0.2 * span, 1.1 * span), rng.uniform(-0.3 * span, 0.9 * span)
        size = rng.uniform(0.05, 2.0)
        kind = i % 4
        if kind == 0:
            circles.append([x, y, 0.7 * size])
        elif kind == 1:
            polygons.append(ellipse_polygon(rng, x, y, size))
        elif kind == 2:
            boxes.append([x, x + size, y, y + size * rng.uniform(0.2, 1.2)])
        else:
            a = rng.uniform(0, 2 * np.pi)
            walls.append([x, y, x + 2 * size * np.cos(a), y + 2 * size * np.sin(a)])
    world = tn.World(circles, bounds, polygons=polygons, boxes=boxes, walls=walls)
    shapes = shapes_of(circles, polygons, boxes, walls)
    return world, shapes, bounds


def sample_points(seed, bounds, n=4000):
    rng = np.random.default_rng(seed)
    xmin, xmax, ymin, ymax = bounds
    w, h = xmax - xmin, ymax - ymin
    return np.column_stack(
        [
            rng.uniform(xmin - 0.2 * w, xmax + 0.2 * w, n),
            rng.uniform(ymin - 0.2 * h, ymax + 0.2 * h, n),
        ]
    )


# --- footprints ----------------------------------------------------------------------------


def placed(footprint, pose):
    x, y, t = pose
    c, s = np.cos(t), np.sin(t)
    f = np.asarray(footprint, float)
    return np.column_stack([x + c * f[:, 0] - s * f[:, 1], y + s * f[:, 0] + c * f[:, 1]])


def _gap(a, b, angles):
    n = np.column_stack([np.cos(angles), np.sin(angles)])
    pa, pb = a @ n.T, b @ n.T
    return np.maximum(pb.min(0) - pa.max(0), pa.min(0) - pb.max(0))


def pair_sd(a, b):
    """Signed distance of two convex polygons (b may be a segment or a point) by brute
    force: when some sampled direction separates them, the closest vertex-edge pair; else
    minus the smallest projection overlap over directions sampled and refined around the
    best ones (the penetration depth, seen from above). Returns (value, overlapping)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    coarse = np.linspace(0.0, np.pi, 721)[:-1]
    g = _gap(a, b, coarse)
    best = -np.inf
    step = np.pi / 720
    for k in np.argsort(g)[-4:]:
        lo, hi = coarse[k] - 2 * step, coarse[k] + 2 * step
        for _ in range(4):
            ts = np.linspace(lo, hi, 101)
            gs = _gap(a, b, ts)
            j = int(np.argmax(gs))
            best = max(best, float(gs[j]))
            w = (hi - lo) / 50
            lo, hi = ts[j] - w, ts[j] + w
    if best < 0:
        return best, True
    d = np.inf
    for s, t in ((a, b), (b, a)):
        k = len(t)
        for i in range(k):
            d = min(d, float(segment_distance(s, t[i], t[(i + 1) % k]).min()))
    return d, False


def footprint_sd(shapes, bounds, footprint, pose):
    """(value, tolerance): the footprint's signed distance to the world by brute force, and
    how far above the truth it may be (the sampled penetration depth)."""
    f = placed(footprint, pose)
    best = float(bounds_sd(bounds, f).min())
    tol = 1e-9
    for kind, s in shapes:
        if kind == "circle":
            d = float(polygon_sd(s[None, :2], f)[0]) - s[2]
        else:
            d, overlap = pair_sd(f, s)
            if overlap:
                tol = 1e-6
        best = min(best, d)
    return best, tol


# --- rasterisation -------------------------------------------------------------------------


def cells_along(lo, hi, res):
    n = max(1, int(np.ceil((hi - lo) / res)))
    while n > 1 and lo + (n - 1) * res >= hi:
        n -= 1
    while lo + n * res < hi:
        n += 1
    return n


def clip(poly, x0, x1, y0, y1):
    """Sutherland-Hodgman: the part of the polygon (or segment) `poly` inside the closed
    rectangle, as a vertex list (empty when they do not meet)."""
    pts = [tuple(map(float, v)) for v in poly]
    for axis, bound, keep_below in ((0, x0, False), (0, x1, True), (1, y0, False), (1, y1, True)):

        def inside(q, axis=axis, bound=bound, keep_below=keep_below):
            return q[axis] <= bound if keep_below else q[axis] >= bound

        out = []
        n = len(pts)
        closed = n > 2
        for i in range(n if closed else max(n - 1, 1)):
            a, b = pts[i], pts[(i + 1) % n]
            if n == 1:
                if inside(a):
                    out.append(a)
                break
            ia, ib = inside(a), inside(b)
            if ia:
                out.append(a)
            if ia != ib:
                t = (bound - a[axis]) / (b[axis] - a[axis])
                out.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
            if not closed and ib and i == n - 2:
                out.append(b)
        pts = out
        if not pts:
            return []
    return pts


def area(pts):
    if len(pts) < 3:
        return 0.0
    x = np.array([q[0] for q in pts])
    y = np.array([q[1] for q in pts])
    return 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


def square_sd_min(shape, square):
    """(lowest signed distance to the shape over the closed square (4, 2) when they are
    apart, 0 when they meet; the area of the square's overlap with the shape) by brute
    force: clipping, then the closest vertex-edge pair."""
    kind, s = shape
    x0, y0 = square[0]
    x1, y1 = square[2]
    if kind == "circle":
        dx = np.clip(s[0], x0, x1) - s[0]
        dy = np.clip(s[1], y0, y1) - s[1]
        return float(np.hypot(dx, dy)) - s[2], 0.0
    part = clip(s, x0, x1, y0, y1)
    if part:
        return 0.0, area(part)
    d = np.inf
    for a, b in ((square, s), (s, square)):
        k = len(b)
        for i in range(k if k > 2 else 1):
            d = min(d, float(segment_distance(a, b[i], b[(i + 1) % k]).min()))
    return d, 0.0


def raster_brute(shapes, bounds, res, infl, tol=1e-9):
    """(occupied, ambiguous) by the rule over every cell square: some point of the square
    closer than `infl` to a shape (or, with infl = 0, inside its interior) or reaching within
    `infl` of the bounds; `ambiguous` marks verdicts within `tol` of a threshold."""
    xmin, xmax, ymin, ymax = bounds
    cols, rows = cells_along(xmin, xmax, res), cells_along(ymin, ymax, res)
    occ = np.zeros((rows, cols), bool)
    amb = np.zeros((rows, cols), bool)
    for r in range(rows):
        for c in range(cols):
            x0, x1 = xmin + c * res, xmin + (c + 1) * res
            y0, y1 = ymin + r * res, ymin + (r + 1) * res
            sq = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
            margins = [ymin + infl - y0, y1 - (ymax - infl), xmin + infl - x0, x1 - (xmax - infl)]
            hit = any(m > tol for m in margins)
            unsure = any(abs(m) <= tol for m in margins)
            for shape in shapes:
                if shape[0] == "wall" and infl == 0.0:
                    continue
                d, overlap = square_sd_min(shape, sq)
                if infl == 0.0 and shape[0] == "polygon":
                    # Interiors overlap: a clipped part of positive area.
                    hit |= overlap > tol * res * res
                    unsure |= 0.0 < overlap <= tol * res * res or (overlap == 0.0 and d <= tol)
                else:
                    hit |= d < infl - tol
                    unsure |= abs(d - infl) <= tol
            occ[r, c] = hit
            amb[r, c] = unsure and not hit
    return occ, amb


# --- subprocesses --------------------------------------------------------------------------


def run_limited(code: str, *, timeout: float = 120.0, memory_mb: int = 2048):
    """Runs `code` in a fresh Python under an address-space cap of `memory_mb` and a
    `timeout` (s), so that a hang or a runaway allocation fails the test instead of the run."""
    limit = memory_mb * 1024 * 1024

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=cap,
    )
