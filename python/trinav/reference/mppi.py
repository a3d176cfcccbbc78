"""NumPy twin of the core's MPPI (``trinav-core/src/mppi.rs``): the same clipping, rollouts,
critics, softmax update, smoothing and fallback, vectorised over the samples, fed the same
noise. For parity tests and benchmarks only; production code uses the core."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .dwa import Shapes, lookahead_point

Clearance = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]
F64 = NDArray[np.float64]
PI, TAU = math.pi, 2.0 * math.pi


def wrap(a: F64) -> F64:
    """Angles (rad) wrapped to (-pi, pi] as the core wraps them (in range: unchanged)."""
    out = np.where((a > -PI) & (a <= PI), a, PI - np.mod(PI - a, TAU))
    return np.where(out > -PI, out, PI)


def world_clearance(world: Any) -> Clearance:
    """Signed clearance (m) of points of a :class:`~trinav.World`: circles and bounds in
    NumPy, polygons, boxes and walls by the DWA twin's brute force."""
    circles = np.asarray(world.circles, dtype=np.float64).reshape(-1, 3)
    xmin, xmax, ymin, ymax = map(float, world.bounds)
    others = None
    if len(world.polygons) or len(world.boxes) or len(world.walls):
        others = Shapes(
            [], [q.tolist() for q in world.polygons], world.boxes.tolist(), world.walls.tolist()
        )
        others.bounds = (-math.inf, math.inf, -math.inf, math.inf)

    def clearance(x: F64, y: F64) -> F64:
        d = np.minimum(np.minimum(x - xmin, xmax - x), np.minimum(y - ymin, ymax - y))
        if len(circles):
            dx = x[:, None] - circles[None, :, 0]
            dy = y[:, None] - circles[None, :, 1]
            d = np.minimum(d, (np.sqrt(dx * dx + dy * dy) - circles[None, :, 2]).min(axis=1))
        if others is not None:
            d = np.minimum(d, [others.distance(float(a), float(b)) for a, b in zip(x, y)])
        return d

    return clearance


class ReferenceMPPI:
    """The twin of one core planner, built from the same values mapping."""

    def __init__(self, values: Mapping[str, Any], clearance: Clearance):
        self.v: dict[str, float] = {k: float(v) for k, v in values.items() if k != "weights"}
        self.w = np.asarray(values["weights"], dtype=np.float64)
        self.clearance = clearance

    def _clip(self, state: F64, seq: F64) -> F64:
        v = self.v
        dv, dw = v["accel_v"] * v["dt"], v["accel_omega"] * v["dt"]
        out = np.empty_like(seq)
        pv = np.full(seq.shape[0], state[3])
        pw = np.full(seq.shape[0], state[4])
        for k in range(seq.shape[1]):
            a = np.clip(np.clip(seq[:, k, 0], pv - dv, pv + dv), v["v_min"], v["v_max"])
            b = np.clip(np.clip(seq[:, k, 1], pw - dw, pw + dw), -v["omega_max"], v["omega_max"])
            out[:, k, 0], out[:, k, 1] = a, b
            pv, pw = a, b
        return out

    def _score(self, state, seq, goal, segs, disks) -> tuple[F64, F64, F64]:
        """Critics ``(n, 7)``, smallest clearances ``(n,)`` and rollouts ``(n, T + 1, 5)``."""
        v = self.v
        n, steps = seq.shape[:2]
        dt, radius, margin = v["dt"], v["robot_radius"], v["safety_margin"]
        kv, kw = dt / v["tau_v"], dt / v["tau_omega"]
        # The core computes clearances up to this cap (from the centre) and reports them so.
        fastest = max(abs(v["v_min"]), abs(v["v_max"]), abs(float(state[3])))
        cap = max(v["obstacle_range"], margin + 0.5 * fastest * dt) + radius

        def clear(x: F64, y: F64, k: int) -> F64:
            d = np.minimum(self.clearance(x, y), cap)
            if len(disks):
                t = k * dt
                cx = disks[:, 0] + disks[:, 3] * t
                cy = disks[:, 1] + disks[:, 4] * t
                r = disks[:, 2] + 0.5 * np.hypot(disks[:, 3], disks[:, 4]) * dt
                dd = np.hypot(x[:, None] - cx[None], y[:, None] - cy[None]) - r[None]
                d = np.minimum(d, dd.min(axis=1))
            return d - radius

        st = np.tile(np.asarray(state, dtype=np.float64), (n, 1))
        traj = np.empty((n, steps + 1, 5))
        traj[:, 0] = st
        prev = clear(st[:, 0], st[:, 1], 0)
        min_c = prev.copy()
        collided = prev < margin
        crit = np.zeros((n, 7))
        sv, sw = 1.0 / (v["accel_v"] * dt), 1.0 / (v["accel_omega"] * dt)
        pv, pw = np.full(n, state[3]), np.full(n, state[4])
        rng = v["obstacle_range"]
        for k in range(steps):
            u = seq[:, k]
            vel = st[:, 3] + (u[:, 0] - st[:, 3]) * kv
            om = st[:, 4] + (u[:, 1] - st[:, 4]) * kw
            x = st[:, 0] + vel * np.cos(st[:, 2]) * dt
            y = st[:, 1] + vel * np.sin(st[:, 2]) * dt
            th = wrap(st[:, 2] + om * dt)
            st = np.column_stack([x, y, th, vel, om])
            traj[:, k + 1] = st
            c = clear(x, y, k + 1)
            min_c = np.minimum(min_c, c)
            collided |= np.minimum(prev, c) < margin + 0.5 * np.abs(vel) * dt
            prev = c
            crit[:, 3] += 1.0 - np.clip(c, 0.0, rng) / rng
            crit[:, 0] += np.sqrt((x - goal[0]) ** 2 + (y - goal[1]) ** 2)
            if len(segs):
                ax, ay, dx, dy, inv, head = (segs[:, i][None] for i in range(6))
                t = np.clip(((x[:, None] - ax) * dx + (y[:, None] - ay) * dy) * inv, 0.0, 1.0)
                qx, qy = ax + t * dx - x[:, None], ay + t * dy - y[:, None]
                d2 = qx * qx + qy * qy
                j = np.argmin(d2, axis=1)
                crit[:, 1] += np.sqrt(d2[np.arange(n), j])
                crit[:, 2] += np.abs(wrap(th - segs[j, 5]))
            a, b = (u[:, 0] - pv) * sv, (u[:, 1] - pw) * sw
            crit[:, 5] += a * a + b * b
            crit[:, 6] += np.maximum(-u[:, 0], 0.0)
            pv, pw = u[:, 0], u[:, 1]
        crit /= steps
        crit[:, 4] = collided.astype(np.float64)
        return crit, min_c, traj

    def plan(self, state, goal, path, disks, nominal, noise) -> dict[str, Any]:
        """One plan, returning what the core's binding returns."""
        v = self.v
        state = np.asarray(state, dtype=np.float64)
        steps = int(v["steps"])
        if path is not None:
            p = [list(map(float, q)) for q in np.asarray(path)]
            la = v["lookahead"] + v["lookahead_gain"] * abs(state[3])
            point, _ = lookahead_point(p, (state[0], state[1]), la)
            rows = []
            for a, b in zip(p[:-1], p[1:]):
                dx, dy = b[0] - a[0], b[1] - a[1]
                if dx * dx + dy * dy > 0.0:
                    rows.append([a[0], a[1], dx, dy, 1.0 / (dx * dx + dy * dy), math.atan2(dy, dx)])
            segs = np.asarray(rows, dtype=np.float64).reshape(-1, 6)
        else:
            point, segs = (float(goal[0]), float(goal[1])), np.zeros((0, 6))
        disks = np.zeros((0, 5)) if disks is None else np.asarray(disks, np.float64).reshape(-1, 5)
        nom = (
            np.tile([state[3], state[4]], (steps, 1))
            if nominal is None
            else np.asarray(nominal, dtype=np.float64)
        )
        sampled = self._clip(state, nom[None] + np.asarray(noise, dtype=np.float64))
        critics, _, _ = self._score(state, sampled, point, segs, disks)
        costs = critics @ self.w
        weights = np.exp(-(costs - costs.min()) / v["temperature"])
        weights /= weights.sum()
        mean = np.einsum("i,ijk->jk", weights, sampled)
        h = int(v["smoothing"]) // 2
        smooth = np.array([mean[max(0, k - h) : k + h + 1].mean(axis=0) for k in range(steps)])
        seq = self._clip(state, smooth[None])[0]
        chosen, min_c, traj = self._score(state, seq[None], point, segs, disks)
        fallback = False
        if chosen[0, 4] != 0.0:
            free = np.flatnonzero(critics[:, 4] == 0.0)
            pool = free if len(free) else np.arange(len(costs))
            i = int(pool[np.argmin(costs[pool])])
            seq = sampled[i]
            chosen, min_c, traj = self._score(state, seq[None], point, segs, disks)
            fallback = True
        return {
            "command": seq[0].copy(),
            "sequence": seq,
            "shifted": np.vstack([seq[1:], seq[-1:]]),
            "trajectory": traj[0],
            "costs": costs,
            "critics": critics,
            "weights": weights,
            "chosen_critics": chosen[0],
            "min_clearance": float(min_c[0]),
            "collision_free": bool(chosen[0, 4] == 0.0),
            "fallback": fallback,
            "local_goal": np.asarray(point, dtype=np.float64),
        }
