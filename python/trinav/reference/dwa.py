"""Reference twin of ``trinav-core/src/dwa.rs``: the same window, samples, rollouts,
critics, selection and recovery, in plain Python, with the robot's clearance by brute force
over every obstacle (circles, convex polygons, boxes, walls and the bounds): the disk's from
the point distance of its centre, a footprint's from its signed distance to each obstacle
(separating axes over the edges of both, then the closest vertex-edge pair)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from .kinematics import advance, wrap_angle

CRITICS = ("goal", "speed", "heading", "obstacle", "path")

Point = tuple[float, float]
#: An edge of a convex polygon: start vertex, edge vector, outward unit normal, offset
#: ``n . v`` of its line, ``1 / |e|^2``.
Edge = tuple[Point, Point, Point, float, float]


# --- shapes ------------------------------------------------------------------------------


def _edge(a: Point, b: Point) -> Edge:
    ex, ey = b[0] - a[0], b[1] - a[1]
    len2 = ex * ex + ey * ey
    length = math.sqrt(len2)
    n = (ey / length, -ex / length)
    return a, (ex, ey), n, n[0] * a[0] + n[1] * a[1], 1.0 / len2


def _box_edge(v: Point, e: Point, n: Point) -> Edge:
    return v, e, n, n[0] * v[0] + n[1] * v[1], 1.0 / (e[0] * e[0] + e[1] * e[1])


def _ccw(vertices: Sequence[Sequence[float]]) -> list[Point]:
    """The vertices counter-clockwise (reversed when given clockwise)."""
    v = [(float(p[0]), float(p[1])) for p in vertices]
    k = len(v)
    area2 = 0.0
    for i in range(k):
        a, b = v[i], v[(i + 1) % k]
        area2 += a[0] * b[1] - a[1] * b[0]
    return v[::-1] if area2 < 0.0 else v


def _edges(v: list[Point]) -> list[Edge]:
    return [_edge(v[i], v[(i + 1) % len(v)]) for i in range(len(v))]


def _box_edges(b: Sequence[float]) -> list[Edge]:
    """A box's edges, counter-clockwise, with axis normals (no rounding)."""
    x0, x1, y0, y1 = b
    w, h = x1 - x0, y1 - y0
    return [
        _box_edge((x0, y0), (w, 0.0), (0.0, -1.0)),
        _box_edge((x1, y0), (0.0, h), (1.0, 0.0)),
        _box_edge((x1, y1), (-w, 0.0), (0.0, 1.0)),
        _box_edge((x0, y1), (0.0, -h), (-1.0, 0.0)),
    ]


def _offset(e: Edge, p: Point) -> Point:
    """``p - q`` for the point ``q`` of the edge segment nearest to ``p``."""
    (vx, vy), (ex, ey) = e[0], e[1]
    wx, wy = p[0] - vx, p[1] - vy
    t = min(max((wx * ex + wy * ey) * e[4], 0.0), 1.0)
    return wx - t * ex, wy - t * ey


def _side(e: Edge, p: Point) -> float:
    return e[2][0] * p[0] + e[2][1] * p[1] - e[3]


def polygon_sd(edges: list[Edge], p: Point) -> float:
    """Signed distance of ``p`` to the convex polygon: the nearest facing edge outside,
    the largest edge-line distance (negative) inside."""
    hmax, d2 = -math.inf, math.inf
    for e in edges:
        h = _side(e, p)
        hmax = max(hmax, h)
        if h > 0.0:
            o = _offset(e, p)
            d2 = min(d2, o[0] * o[0] + o[1] * o[1])
    return math.sqrt(d2) if hmax > 0.0 else hmax


def _segment_offset(a: Point, b: Point, p: Point) -> Point:
    ex, ey = b[0] - a[0], b[1] - a[1]
    wx, wy = p[0] - a[0], p[1] - a[1]
    len2 = ex * ex + ey * ey
    t = min(max((wx * ex + wy * ey) / len2, 0.0), 1.0) if len2 > 0.0 else 0.0
    return wx - t * ex, wy - t * ey


def _box_sd(b: Sequence[float], p: Point) -> float:
    x0, x1, y0, y1 = b
    dx = max(x0 - p[0], p[0] - x1)
    dy = max(y0 - p[1], p[1] - y1)
    ox, oy = max(dx, 0.0), max(dy, 0.0)
    return math.sqrt(ox * ox + oy * oy) + min(max(dx, dy), 0.0)


def _wall_distance(bounds, p: Point) -> float:
    xmin, xmax, ymin, ymax = bounds
    return min(min(p[0] - xmin, xmax - p[0]), min(p[1] - ymin, ymax - p[1]))


def convex_pair_sd(a: list[Edge], b: list[Edge]) -> float:
    """Signed distance of two convex sets given by their edges (a segment has two opposite
    edges): when an edge line of either has the other wholly beyond it, they are apart and
    the answer is the closest vertex-edge pair; otherwise minus the smallest overlap over
    all edge normals (the penetration depth)."""
    sep = -math.inf
    for s, t in ((a, b), (b, a)):
        for e in s:
            n = e[2]
            lo = min(n[0] * f[0][0] + n[1] * f[0][1] for f in t)
            gap = lo - e[3]
            if gap > 0.0:
                return _vertex_edge_distance(a, b)
            sep = max(sep, gap)
    return sep


def _vertex_edge_distance(a: list[Edge], b: list[Edge]) -> float:
    d2 = math.inf
    for s, t in ((a, b), (b, a)):
        for v in s:
            for e in t:
                o = _offset(e, v[0])
                d2 = min(d2, o[0] * o[0] + o[1] * o[1])
    return math.sqrt(d2)


class Shapes:
    """The obstacles of a world, numbered as the World numbers them (circles, polygons,
    boxes, walls), with brute-force distances."""

    def __init__(self, circles=(), polygons=(), boxes=(), walls=(), bounds=(-10, 10, -10, 10)):
        self.circles = [tuple(map(float, c)) for c in circles]
        self.polygons = [_edges(_ccw(p)) for p in polygons]
        self.boxes = [tuple(map(float, b)) for b in boxes]
        self.walls = [tuple(map(float, w)) for w in walls]
        self.bounds = tuple(map(float, bounds))
        # Every non-circle obstacle as edges, for the footprint (a wall: its two opposite
        # edges; a wall of no length: its point, as None edges).
        self._convex: list[tuple[list[Edge] | None, Point]] = [
            (e, (0.0, 0.0)) for e in self.polygons
        ]
        self._convex += [(_box_edges(b), (0.0, 0.0)) for b in self.boxes]
        for x1, y1, x2, y2 in self.walls:
            p, q = (x1, y1), (x2, y2)
            self._convex.append(([_edge(p, q), _edge(q, p)] if p != q else None, p))

    # --- points (the disk) ------------------------------------------------------------

    def distance(self, x: float, y: float) -> float:
        """Signed clearance (m) of the point: nearest obstacle surface or wall."""
        p = (x, y)
        d = _wall_distance(self.bounds, p)
        for cx, cy, r in self.circles:
            dx, dy = x - cx, y - cy
            d = min(d, math.sqrt(dx * dx + dy * dy) - r)
        for edges in self.polygons:
            d = min(d, polygon_sd(edges, p))
        for b in self.boxes:
            d = min(d, _box_sd(b, p))
        for x1, y1, x2, y2 in self.walls:
            o = _segment_offset((x1, y1), (x2, y2), p)
            d = min(d, math.sqrt(o[0] * o[0] + o[1] * o[1]))
        return d

    def _gradients(self, p: Point):
        """(distance, gradient) of every obstacle, in their order."""
        x, y = p
        for cx, cy, r in self.circles:
            dx, dy = x - cx, y - cy
            n = math.sqrt(dx * dx + dy * dy)
            yield n - r, ((dx / n, dy / n) if n > 0.0 else (0.0, 0.0))
        for edges in self.polygons:
            yield _polygon_gradient(edges, p)
        for x0, x1, y0, y1 in self.boxes:
            sides = [
                (x0 - x, (-1.0, 0.0)),
                (x - x1, (1.0, 0.0)),
                (y0 - y, (0.0, -1.0)),
                (y - y1, (0.0, 1.0)),
            ]
            dx, dy = max(sides[0][0], sides[1][0]), max(sides[2][0], sides[3][0])
            if dx > 0.0 or dy > 0.0:
                ox, oy = max(dx, 0.0), max(dy, 0.0)
                d = math.sqrt(ox * ox + oy * oy)
                sx = -1.0 if x < x0 else 1.0
                sy = -1.0 if y < y0 else 1.0
                yield d, (sx * ox / d, sy * oy / d)
            else:
                best = sides[0]
                for s in sides[1:]:
                    if s[0] > best[0]:
                        best = s
                yield best
        for x1, y1, x2, y2 in self.walls:
            o = _segment_offset((x1, y1), (x2, y2), p)
            d = math.sqrt(o[0] * o[0] + o[1] * o[1])
            if d > 0.0:
                yield d, (o[0] / d, o[1] / d)
            else:
                ex, ey = x2 - x1, y2 - y1
                length = math.sqrt(ex * ex + ey * ey)
                yield d, ((-ey / length, ex / length) if length > 0.0 else (0.0, 0.0))

    def escape_direction(self, x: float, y: float) -> Point | None:
        """Unit vector of steepest clearance increase at the point (the nearest obstacle's
        gradient, the first of equally near ones, the bounds losing ties), or None where it
        is zero."""
        xmin, xmax, ymin, ymax = self.bounds
        sides = [
            (x - xmin, (1.0, 0.0)),
            (xmax - x, (-1.0, 0.0)),
            (y - ymin, (0.0, 1.0)),
            (ymax - y, (0.0, -1.0)),
        ]
        best = sides[0]
        for s in sides[1:]:
            if s[0] < best[0]:
                best = s
        nearest = None
        for d, g in self._gradients((x, y)):
            if nearest is None or d < nearest[0]:
                nearest = (d, g)
        if nearest is not None and nearest[0] <= best[0]:
            best = nearest
        gx, gy = best[1]
        n = math.sqrt(gx * gx + gy * gy)
        return (gx / n, gy / n) if n > 0.0 else None

    # --- footprints -------------------------------------------------------------------

    def footprint_distance(self, footprint: list[Point], pose: Sequence[float]) -> float:
        """Signed distance (m) between the convex `footprint` (counter-clockwise, robot
        frame) at `pose` and the world: gap, or minus the penetration depth; for the bounds
        the signed bounds distance of the worst vertex."""
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        placed = [(x + c * vx - s * vy, y + s * vx + c * vy) for vx, vy in footprint]
        edges = _edges(placed)
        d = min(_wall_distance(self.bounds, v) for v in placed)
        for cx, cy, r in self.circles:
            d = min(d, polygon_sd(edges, (cx, cy)) - r)
        for other, point in self._convex:
            d = min(d, polygon_sd(edges, point) if other is None else convex_pair_sd(edges, other))
        return d


def _footprint_circles(footprint: list[Point], pose: Sequence[float], circles) -> float:
    """Smallest signed distance (m) between the footprint at `pose` and the `circles`
    ``(x, y, r)``; +inf without circles."""
    if not circles:
        return math.inf
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    edges = _edges([(x + c * vx - s * vy, y + s * vx + c * vy) for vx, vy in footprint])
    return min(polygon_sd(edges, (cx, cy)) - r for cx, cy, r in circles)


def _polygon_gradient(edges: list[Edge], p: Point):
    hmax, inside_n, d2, off = -math.inf, (0.0, 0.0), math.inf, (0.0, 0.0)
    for e in edges:
        h = _side(e, p)
        if h > hmax:
            hmax, inside_n = h, e[2]
        if h > 0.0:
            o = _offset(e, p)
            q = o[0] * o[0] + o[1] * o[1]
            if q < d2:
                d2, off = q, o
    if hmax > 0.0:
        d = math.sqrt(d2)
        return d, (off[0] / d, off[1] / d)
    return hmax, inside_n


# --- the planner -------------------------------------------------------------------------


def lookahead_point(path, p, distance):
    """Point `distance` (m) along `path` beyond its point nearest to `p`, and the direction
    (rad) of the segment it lies on (None for a single-point path)."""
    if len(path) < 2:
        return list(path[0]), None
    best, seg, frac = math.inf, 0, 0.0
    for k in range(len(path) - 1):
        (ax, ay), (bx, by) = path[k], path[k + 1]
        dx, dy = bx - ax, by - ay
        len2 = dx * dx + dy * dy
        t = min(max(((p[0] - ax) * dx + (p[1] - ay) * dy) / len2, 0.0), 1.0) if len2 > 0 else 0.0
        qx, qy = ax + t * dx, ay + t * dy
        d2 = (p[0] - qx) * (p[0] - qx) + (p[1] - qy) * (p[1] - qy)
        if d2 < best:
            best, seg, frac = d2, k, t
    left, k, t = distance, seg, frac
    while True:
        a, b = path[k], path[k + 1]
        dx, dy = b[0] - a[0], b[1] - a[1]
        length = math.sqrt(dx * dx + dy * dy)
        remaining = (1.0 - t) * length
        if left <= remaining or k + 2 == len(path):
            u = min(t + left / length, 1.0) if length > 0 else 1.0
            heading = math.atan2(dy, dx) if length > 0 else None
            return [a[0] + u * dx, a[1] + u * dy], heading
        left -= remaining
        k += 1
        t = 0.0


def _clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


class ReferenceDWA:
    """The DWA of ``trinav-core``, statement by statement. Takes the mapping that
    ``trinav._core.DwaPlanner`` is built from (already validated there)."""

    def __init__(self, values: dict[str, Any]):
        # The same mapping the core is built from (``DWAConfig.core_values``); its numbers
        # read as attributes of the same name.
        self._values = dict(values)
        self.n_v, self.n_omega = int(values["n_v"]), int(values["n_omega"])
        self.weights = tuple(values["weights"])
        flat = values.get("footprint")
        self.footprint: list[Point] | None = None
        self.rho = 0.0
        if flat is not None:
            self.footprint = _ccw([(flat[i], flat[i + 1]) for i in range(0, len(flat), 2)])
            self.rho = max(math.hypot(vx, vy) for vx, vy in self.footprint)

    def __getattr__(self, name: str) -> float:
        try:
            return float(self.__dict__["_values"][name])
        except KeyError:
            raise AttributeError(name) from None

    def window(self, v: float, w: float):
        dv, dw = self.accel_v * self.period, self.accel_omega * self.period
        v_lo = _clamp(v - dv, self.v_min, self.v_max)
        v_hi = max(_clamp(v + dv, self.v_min, self.v_max), v_lo)
        w_lo = _clamp(w - dw, -self.omega_max, self.omega_max)
        w_hi = max(_clamp(w + dw, -self.omega_max, self.omega_max), w_lo)
        return v_lo, v_hi, w_lo, w_hi

    def sample_commands(self, v: float, w: float):
        v_lo, v_hi, w_lo, w_hi = self.window(v, w)

        def lin(lo, hi, n, k):
            return 0.5 * (lo + hi) if n == 1 else min(lo + (hi - lo) * k / (n - 1), hi)

        out = [
            [lin(v_lo, v_hi, self.n_v, i), lin(w_lo, w_hi, self.n_omega, j)]
            for i in range(self.n_v)
            for j in range(self.n_omega)
        ]
        for extra in (
            [_clamp(v, v_lo, v_hi), _clamp(w, w_lo, w_hi)],
            [_clamp(0.0, v_lo, v_hi), _clamp(0.0, w_lo, w_hi)],
        ):
            if extra not in out:
                out.append(extra)
        return out

    def steps(self) -> int:
        return max(math.floor(self.predict_time / self.dt + 0.5), 1)

    def clearance_cap(self, v0: float, w0: float) -> float:
        """Clearance (m) beyond which no decision changes; clearances are capped at it."""
        fastest = max(max(abs(self.v_min), abs(self.v_max)), abs(v0))
        if self.footprint is None:
            return max(
                max(self.obstacle_range, self.safety_margin + 0.5 * fastest * self.dt),
                fastest * fastest / (2.0 * self.accel_v),
            )

        def peak(x0, lo, hi, tau):
            # The lag overshoots when dt > tau: each step reflects the gap to the command.
            far = (
                max(abs(2.0 * lo - x0), abs(2.0 * hi - x0))
                if self.dt > tau
                else max(abs(lo), abs(hi))
            )
            return max(far, abs(x0))

        rho = self.rho
        fastest = peak(v0, self.v_min, self.v_max, self.tau_v)
        turn = peak(w0, -self.omega_max, self.omega_max, self.tau_omega)
        return max(
            max(self.obstacle_range, self.safety_margin + 0.5 * (fastest + rho * turn) * self.dt),
            fastest * fastest / (2.0 * self.accel_v) + rho * turn * turn / (2.0 * self.accel_omega),
        )

    def reach(self, v: float, w: float) -> float:
        """Largest speed (m/s) of a point of the robot: the chord rule's motion bound."""
        return abs(v) if self.footprint is None else abs(v) + self.rho * abs(w)

    def braking(self, v: float, w: float) -> float:
        linear = v * v / (2.0 * self.accel_v)
        if self.footprint is None:
            return linear
        return linear + self.rho * w * w / (2.0 * self.accel_omega)

    def disks_at(self, disks, t: float) -> list[tuple[float, float, float]]:
        """The disks ``(x, y, r, vx, vy)`` as circles at time `t` (s), each radius grown by
        the chord term ``speed * dt / 2``."""
        out = []
        for x, y, r, vx, vy in disks:
            speed = math.sqrt(vx * vx + vy * vy)
            out.append((x + vx * t, y + vy * t, r + 0.5 * speed * self.dt))
        return out

    def plan(self, state, goal, shapes: Shapes, path, disks=()):
        kv, kw = self.dt / self.tau_v, self.dt / self.tau_omega
        footprint = self.footprint
        if footprint is None:
            r = self.robot_radius
            cap = self.clearance_cap(state[3], state[4]) + r

            def clearance(s, t):
                d = min(shapes.distance(s[0], s[1]), cap)
                for cx, cy, cr in self.disks_at(disks, t):
                    d = min(d, math.hypot(s[0] - cx, s[1] - cy) - cr)
                return d - r

        else:
            cap = self.clearance_cap(state[3], state[4])

            def clearance(s, t):
                d = min(shapes.footprint_distance(footprint, s[:3]), cap)
                return min(d, _footprint_circles(footprint, s[:3], self.disks_at(disks, t)))

        if path is not None:
            dist = self.lookahead + self.lookahead_gain * abs(state[3])
            local, path_heading = lookahead_point(path, (state[0], state[1]), dist)
        else:
            local, path_heading = [goal[0], goal[1]], None
        steps = self.steps()
        arrive2 = self.arrival_radius * self.arrival_radius
        w = self.weights
        signed = (w[0], w[1], w[2], -w[3], -w[4])
        commands = self.sample_commands(state[3], state[4])
        out = dict(commands=commands, critics=[], scores=[], min_clearance=[], feasible=[])
        best = None
        for k, u in enumerate(commands):
            st = list(state)
            prev = clearance(st, 0.0)
            min_c = prev
            collided = min_c < self.safety_margin
            check_c, check_v, check_w = prev, st[3], st[4]
            if not collided:
                arrived = False
                for step in range(1, steps + 1):
                    st = advance(st, u, self.dt, kv, kw)
                    if arrived:
                        continue  # past the goal: the end moves on, nothing is checked
                    c = clearance(st, step * self.dt)
                    min_c = min(min_c, c)
                    # Both ends of each chord need the margin plus half the most any point
                    # of the robot moves along it.
                    if min(prev, c) < self.safety_margin + 0.5 * self.reach(st[3], st[4]) * self.dt:
                        collided = True
                        check_c, check_v, check_w = c, st[3], st[4]
                        break
                    prev = check_c = c
                    check_v, check_w = st[3], st[4]
                    # A rollout that arrives at the goal is checked no further.
                    ax, ay = st[0] - goal[0], st[1] - goal[1]
                    arrived = ax * ax + ay * ay <= arrive2
            end_c = check_c
            feasible = not collided and self.braking(check_v, check_w) <= end_c
            gx, gy = local[0] - st[0], local[1] - st[1]
            d = math.sqrt(gx * gx + gy * gy)
            heading = (math.cos(st[2]) * gx + math.sin(st[2]) * gy) / d if d > 0 else 1.0
            obstacle = 1.0 - _clamp(min_c, 0.0, self.obstacle_range) / self.obstacle_range
            path_term = 0.0 if path_heading is None else abs(wrap_angle(st[2] - path_heading))
            critics = [-d, u[0], heading, obstacle, path_term]
            score = -math.inf
            if feasible:
                score = 0.0
                for c, wt in zip(critics, signed):
                    score += c * wt
                if best is None or score > best[1]:
                    best = (k, score)
            out["critics"].append(critics)
            out["scores"].append(score)
            out["min_clearance"].append(min_c)
            out["feasible"].append(feasible)
        if best is not None:
            command, recovery = commands[best[0]], False
        else:
            command, recovery = self.recovery_command(state, shapes, disks), True
        traj = [list(state)]
        for _ in range(steps):
            traj.append(advance(traj[-1], command, self.dt, kv, kw))
        out.update(
            command=list(command),
            best=None if best is None else best[0],
            recovery=recovery,
            trajectory=traj,
            local_goal=local,
            path_heading=path_heading,
        )
        return out

    def recovery_command(self, state, shapes: Shapes, disks=()):
        v_lo, v_hi, w_lo, w_hi = self.window(state[3], state[4])
        if self.footprint is not None:
            v, turn = self.footprint_recovery(state, shapes, disks)
            return [_clamp(v, v_lo, v_hi), _clamp(turn, w_lo, w_hi)]
        away = shapes.escape_direction(state[0], state[1])
        # Away from the nearest disk instead when it is nearer than every obstacle.
        nearest = None
        for cx, cy, cr in self.disks_at(disks, 0.0):
            dx, dy = state[0] - cx, state[1] - cy
            n = math.hypot(dx, dy)
            if n > 0.0 and (nearest is None or n - cr < nearest[0]):
                nearest = (n - cr, (dx / n, dy / n))
        if nearest is not None and nearest[0] < shapes.distance(state[0], state[1]):
            away = nearest[1]
        if away is None:
            return [_clamp(self.recovery_v, v_lo, v_hi), _clamp(self.recovery_omega, w_lo, w_hi)]
        bearing = wrap_angle(math.atan2(-away[1], -away[0]) - state[2])
        # Back off an obstacle in front, drive off one behind; turn the front away.
        v = self.recovery_v if abs(bearing) <= math.pi / 2 else -self.recovery_v
        turn = -self.recovery_omega if bearing > 0.0 else self.recovery_omega
        return [_clamp(v, v_lo, v_hi), _clamp(turn, w_lo, w_hi)]

    def footprint_recovery(self, state, shapes: Shapes, disks=()):
        """Along the slope of the footprint's clearance, by central differences."""
        x, y, th = state[0], state[1], state[2]
        h = 1e-6 * max(max(abs(x), abs(y)), 1.0)
        ht = 1e-6
        fp = self.footprint
        now = self.disks_at(disks, 0.0)

        def f(dx, dy, dt):
            pose = (x + dx, y + dy, th + dt)
            return min(shapes.footprint_distance(fp, pose), _footprint_circles(fp, pose, now))

        gx = f(h, 0.0, 0.0) - f(-h, 0.0, 0.0)
        gy = f(0.0, h, 0.0) - f(0.0, -h, 0.0)
        gt = f(0.0, 0.0, ht) - f(0.0, 0.0, -ht)
        if gx == 0.0 and gy == 0.0 and gt == 0.0:
            return self.recovery_v, self.recovery_omega
        sin_t, cos_t = math.sin(th), math.cos(th)
        ahead = gx * cos_t + gy * sin_t
        left = -gx * sin_t + gy * cos_t
        v = self.recovery_v if ahead <= 0.0 else -self.recovery_v
        turn = (
            self.recovery_omega if gt > 0.0 or (gt == 0.0 and left >= 0.0) else -self.recovery_omega
        )
        return v, turn
