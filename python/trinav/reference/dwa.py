"""Reference twin of ``trinav-core/src/dwa.rs``: the same window, samples, rollouts,
critics, selection and recovery, in plain Python (exact circle distances by brute force)."""

from __future__ import annotations

import math
from typing import Any

from .kinematics import advance, wrap_angle

CRITICS = ("goal", "speed", "heading", "obstacle", "path")


def world_distance(circles, bounds, x: float, y: float) -> float:
    """Signed clearance (m) of point (x, y): nearest circle surface or wall."""
    xmin, xmax, ymin, ymax = bounds
    d = min(min(x - xmin, xmax - x), min(y - ymin, ymax - y))
    for cx, cy, r in circles:
        dx, dy = x - cx, y - cy
        d = min(d, math.sqrt(dx * dx + dy * dy) - r)
    return d


def escape_direction(circles, bounds, x: float, y: float):
    """Unit vector from the nearest obstacle towards (x, y), or None on a circle centre."""
    xmin, xmax, ymin, ymax = bounds
    wall = min(min(x - xmin, xmax - x), min(y - ymin, ymax - y))
    nearest = None
    for i, (cx, cy, r) in enumerate(circles):
        dx, dy = x - cx, y - cy
        d = math.sqrt(dx * dx + dy * dy) - r
        if nearest is None or d < nearest[1]:
            nearest = (i, d)
    if nearest is not None and nearest[1] <= wall:
        cx, cy, _ = circles[nearest[0]]
        ax, ay = x - cx, y - cy
        n = math.sqrt(ax * ax + ay * ay)
        return (ax / n, ay / n) if n > 0.0 else None
    options = [
        (x - xmin, (1.0, 0.0)),
        (xmax - x, (-1.0, 0.0)),
        (y - ymin, (0.0, 1.0)),
        (ymax - y, (0.0, -1.0)),
    ]
    best = options[0]
    for o in options[1:]:
        if o[0] < best[0]:
            best = o
    return best[1]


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

    def clearance_cap(self, v0: float) -> float:
        """Clearance (m) beyond which no decision changes; clearances are capped at it."""
        fastest = max(max(abs(self.v_min), abs(self.v_max)), abs(v0))
        return max(
            max(self.obstacle_range, self.safety_margin + 0.5 * fastest * self.dt),
            fastest * fastest / (2.0 * self.accel_v),
        )

    def plan(self, state, goal, circles, bounds, path):
        kv, kw = self.dt / self.tau_v, self.dt / self.tau_omega
        r = self.robot_radius
        cap = self.clearance_cap(state[3]) + r

        def clearance(s):
            return min(world_distance(circles, bounds, s[0], s[1]), cap) - r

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
            prev = clearance(st)
            min_c = prev
            collided = min_c < self.safety_margin
            check_c, check_v = prev, st[3]
            if not collided:
                arrived = False
                for _ in range(steps):
                    st = advance(st, u, self.dt, kv, kw)
                    if arrived:
                        continue  # past the goal: the end moves on, nothing is checked
                    c = clearance(st)
                    min_c = min(min_c, c)
                    # Both ends of each chord need the margin plus half its length.
                    if min(prev, c) < self.safety_margin + 0.5 * abs(st[3]) * self.dt:
                        collided = True
                        check_c, check_v = c, st[3]
                        break
                    prev = check_c = c
                    check_v = st[3]
                    # A rollout that arrives at the goal is checked no further.
                    ax, ay = st[0] - goal[0], st[1] - goal[1]
                    arrived = ax * ax + ay * ay <= arrive2
            end_c = check_c
            braking = check_v * check_v / (2.0 * self.accel_v)
            feasible = not collided and braking <= end_c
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
            command, recovery = self.recovery_command(state, circles, bounds), True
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

    def recovery_command(self, state, circles, bounds):
        v_lo, v_hi, w_lo, w_hi = self.window(state[3], state[4])
        away = escape_direction(circles, bounds, state[0], state[1])
        if away is None:
            return [_clamp(self.recovery_v, v_lo, v_hi), _clamp(self.recovery_omega, w_lo, w_hi)]
        bearing = wrap_angle(math.atan2(-away[1], -away[0]) - state[2])
        # Back off an obstacle in front, drive off one behind; turn the front away.
        v = self.recovery_v if abs(bearing) <= math.pi / 2 else -self.recovery_v
        turn = -self.recovery_omega if bearing > 0.0 else self.recovery_omega
        return [_clamp(v, v_lo, v_hi), _clamp(turn, w_lo, w_hi)]
