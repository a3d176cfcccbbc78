"""tn.DWAPlanner: the Dynamic Window Approach of ``trinav-core/src/dwa.rs``, checked against a
brute-force NumPy oracle written from its documented semantics (window, samples, rollouts
with the one kinematic model, polyline collision rule, braking rule, critics, selection,
recovery, lookahead), and between the Rust core and its pure-Python twin."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import footprint_brute as fb
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from raising import raised_by

import trinav as tn

PI = math.pi
BACKENDS = ("rust", "python")
# Signs with which the score adds the critics, in the order of tn.CRITICS.
SIGNS = {"goal": 1.0, "speed": 1.0, "heading": 1.0, "obstacle": -1.0, "path": -1.0}
# Below this the test's own rounding (np.hypot against the core's norm, chord length against
# |v| dt) could flip a feasibility decision: such knife-edge candidates are not compared.
KNIFE = 1e-9
# Property tests are derandomized so that runs are reproducible.
PROPERTY = {
    "deadline": None,
    "derandomize": True,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.filter_too_much],
}


#: DWAConfig keywords that are the robot's (DWAConfig field name -> Robot field name).
ROBOT_KEYS = {
    "robot_radius": "radius",
    "v_min": "v_min",
    "v_max": "v_max",
    "omega_max": "omega_max",
    "accel_v": "accel_v",
    "accel_omega": "accel_omega",
    "tau_v": "tau_v",
    "tau_omega": "tau_omega",
}


def dwa_config(**kw):
    """A DWAConfig from tuning and robot keywords alike: the robot's go to its Robot (with
    wheels fast enough for any drawn speed limit)."""
    robot = {ROBOT_KEYS[k]: kw.pop(k) for k in list(kw) if k in ROBOT_KEYS}
    if robot:
        kw["robot"] = tn.Robot(max_wheel_speed=50.0, **robot)
    return tn.DWAConfig(**kw)


# --- brute-force geometry --------------------------------------------------------------------


def world_dist(circles, bounds, pts) -> np.ndarray:
    """Signed clearance of points (n, 2): min over circles of |p - c| - r and the four walls."""
    pts = np.atleast_2d(np.asarray(pts, dtype=float))
    xmin, xmax, ymin, ymax = bounds
    x, y = pts[:, 0], pts[:, 1]
    d = np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y])
    for cx, cy, r in np.asarray(circles, dtype=float).reshape(-1, 3):
        d = np.minimum(d, np.hypot(x - cx, y - cy) - r)
    return d


def segment_clearance(circles, bounds, p, q) -> np.ndarray:
    """Exact smallest world clearance over each segment p[i] -> q[i] (arrays (n, 2)): for a
    circle the distance from its centre to the segment minus its radius; walls are linear
    along a segment, so their minimum is at an end."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    xmin, xmax, ymin, ymax = bounds
    ends = np.concatenate([p, q])
    wall = np.minimum.reduce(
        [ends[:, 0] - xmin, xmax - ends[:, 0], ends[:, 1] - ymin, ymax - ends[:, 1]]
    )
    d = np.minimum(wall[: len(p)], wall[len(p) :])
    seg = q - p
    len2 = (seg**2).sum(axis=1)
    for cx, cy, r in np.asarray(circles, dtype=float).reshape(-1, 3):
        c = np.array([cx, cy])
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.where(len2 > 0, ((c - p) * seg).sum(axis=1) / len2, 0.0)
        t = np.clip(t, 0.0, 1.0)
        foot = p + t[:, None] * seg
        d = np.minimum(d, np.hypot(*(foot - c).T) - r)
    return d


def wrap(a: float) -> float:
    """An angle in [-pi, pi) (its absolute value is what the path critic uses)."""
    return (a + PI) % (2.0 * PI) - PI


def polyline_distance(path, p) -> float:
    """Distance from point p to the polyline."""
    path = np.asarray(path, float)
    if len(path) == 1:
        return float(np.hypot(*(path[0] - p)))
    far = (-1e9, 1e9, -1e9, 1e9)
    return float(segment_clearance([[p[0], p[1], 0.0]], far, path[:-1], path[1:]).min())


def lookahead(path, p, distance):
    """Oracle of the local goal: the point `distance` (arc length) beyond the point of `path`
    nearest to `p` (the first of equally near ones), clipped to the end; with the direction
    of the segment it lies on (None for a single point)."""
    path = np.asarray(path, float)
    p = np.asarray(p, float)
    if len(path) == 1:
        return path[0], None, 0.0, 0.0
    a, seg = path[:-1], np.diff(path, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    best, k0, t0 = math.inf, 0, 0.0
    for k in range(len(seg)):
        t = 0.0
        if lengths[k] > 0:
            t = float(np.clip(np.dot(p - a[k], seg[k]) / lengths[k] ** 2, 0.0, 1.0))
        dd = float(np.hypot(*(p - (a[k] + t * seg[k]))))
        if dd < best:
            best, k0, t0 = dd, k, t
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    s0 = cum[k0] + t0 * lengths[k0]
    s = min(s0 + distance, cum[-1])
    for j in range(k0, len(seg)):
        if lengths[j] > 0 and cum[j + 1] >= s:
            u = (s - cum[j]) / lengths[j]
            return a[j] + u * seg[j], math.atan2(seg[j, 1], seg[j, 0]), s0, s
    j = int(np.flatnonzero(lengths > 0)[-1])
    return path[-1], math.atan2(seg[j, 1], seg[j, 0]), s0, s


# --- cases -----------------------------------------------------------------------------------


def steps_of(cfg) -> int:
    """Rollout steps, floor(predict_time / dt + 1/2) and at least 1."""
    return max(int(math.floor(cfg.predict_time / cfg.dt + 0.5)), 1)


@dataclass
class Case:
    cfg: tn.DWAConfig
    state: np.ndarray
    goal: tuple[float, float]
    circles: np.ndarray
    bounds: tuple[float, float, float, float]
    path: np.ndarray | None

    @property
    def world(self) -> tn.World:
        return tn.World(self.circles, bounds=self.bounds)

    @property
    def steps(self) -> int:
        return steps_of(self.cfg)

    @property
    def model(self) -> tn.UnicycleModel:
        return tn.UnicycleModel(self.cfg.tau_v, self.cfg.tau_omega)

    def plan(self, backend="rust", **kw):
        planner = tn.DWAPlanner(self.cfg, backend=backend)
        return planner.plan(self.state, self.goal, self.world, self.path, **kw)


@st.composite
def configs(draw, n_max=(11, 21), max_predict=3.0):
    tau_v = draw(st.floats(0.08, 0.5))
    tau_omega = draw(st.floats(0.05, 0.4))
    dt = min(draw(st.floats(0.02, 0.2)), 1.9 * min(tau_v, tau_omega))
    predict_time = draw(st.floats(dt, max_predict))
    v_min = draw(st.floats(-0.5, 0.0))
    kw = dict(
        robot_radius=draw(st.floats(0.1, 0.45)),
        safety_margin=draw(st.floats(0.0, 0.1)),
        v_min=v_min,
        v_max=draw(st.floats(0.2, 1.2)),
        omega_max=draw(st.floats(0.3, 2.0)),
        accel_v=draw(st.floats(0.3, 3.0)),
        accel_omega=draw(st.floats(0.5, 6.0)),
        period=draw(st.floats(0.05, 0.3)),
        dt=dt,
        predict_time=predict_time,
        n_v=draw(st.integers(1, n_max[0])),
        n_omega=draw(st.integers(1, n_max[1])),
        obstacle_range=draw(st.floats(0.05, 1.0)),
        arrival_radius=draw(st.sampled_from([0.0, 0.0, 0.1, 0.3, 1.0])),
        lookahead=draw(st.floats(0.1, 2.0)),
        lookahead_gain=draw(st.floats(0.0, 1.5)),
        recovery_v=draw(st.floats(-0.4, -0.05)),
        recovery_omega=draw(st.floats(0.2, 1.5)),
        weights={name: draw(st.floats(0.0, 3.0)) for name in tn.CRITICS},
        tau_v=tau_v,
        tau_omega=tau_omega,
    )
    return dwa_config(**kw)


def make_case(cfg, seed, *, path_mode="random", touching=0.08, outside_limits=False) -> Case:
    """A random forest of circles in random bounds, a start whose robot disk does not
    collide (sometimes just outside an obstacle, sometimes closer than the margin), a goal
    and optionally a global path. Start velocities are within the limits unless
    `outside_limits` (known defect, kept out elsewhere: beyond the limits the clearance cap,
    computed from the limits, can make feasible candidates infeasible)."""
    rng = np.random.default_rng(seed)
    r = cfg.robot_radius
    hw, hh = rng.uniform(2.5, 7.0, size=2)
    ox, oy = rng.uniform(-5.0, 5.0, size=2)
    bounds = (ox - hw, ox + hw, oy - hh, oy + hh)
    n = int(rng.integers(0, 30))
    circles = np.column_stack(
        [
            rng.uniform(bounds[0], bounds[1], n),
            rng.uniform(bounds[2], bounds[3], n),
            rng.uniform(0.05, 0.8, n),
        ]
    )
    for _ in range(2000):
        mode = rng.random()
        if n and mode < 0.7:
            cx, cy, cr = circles[rng.integers(n)]
            if mode < touching and cfg.safety_margin > 0:
                gap = rng.uniform(0.0, cfg.safety_margin)
            else:
                gap = rng.uniform(0.0, 0.4)
            ang = rng.uniform(-PI, PI)
            p = np.array([cx, cy]) + (cr + r + gap) * np.array([math.cos(ang), math.sin(ang)])
        else:
            p = np.array([rng.uniform(bounds[0], bounds[1]), rng.uniform(bounds[2], bounds[3])])
        if world_dist(circles, bounds, p)[0] > r:
            break
    else:
        raise AssertionError("no free start found")
    if outside_limits and rng.random() < 0.5:
        v = rng.uniform(cfg.v_min - 1.0, cfg.v_max + 1.0)
        w = rng.uniform(-cfg.omega_max - 2.0, cfg.omega_max + 2.0)
    else:
        v = 0.0 if rng.random() < 0.15 else rng.uniform(cfg.v_min, cfg.v_max)
        w = 0.0 if rng.random() < 0.15 else rng.uniform(-cfg.omega_max, cfg.omega_max)
    state = np.array([p[0], p[1], rng.uniform(-PI, PI), v, w])
    goal = (float(rng.uniform(bounds[0], bounds[1])), float(rng.uniform(bounds[2], bounds[3])))
    path = None
    if path_mode == "always" or (path_mode == "random" and rng.random() < 0.5):
        k = int(rng.integers(0, 5))
        mid = rng.uniform([bounds[0], bounds[2]], [bounds[1], bounds[3]], size=(k, 2))
        start = p + rng.normal(0.0, 0.5, 2)
        path = np.vstack([start, mid, goal]) if rng.random() < 0.9 else np.array([goal])
    return Case(cfg, state, goal, circles, bounds, path)


@st.composite
def cases(draw, n_max=(11, 21), max_predict=3.0, path_mode="random", **kw):
    cfg = draw(configs(n_max=n_max, max_predict=max_predict))
    seed = draw(st.integers(0, 2**32 - 1))
    return make_case(cfg, seed, path_mode=path_mode, **kw)


# --- the oracle ------------------------------------------------------------------------------


def clearance_cap(cfg) -> float:
    """The documented cap of the reported clearances: the largest clearance any decision looks
    at (obstacle range, chord test and braking distance at the fastest limit speed)."""
    fastest = max(abs(cfg.v_min), abs(cfg.v_max))
    return max(
        cfg.obstacle_range,
        cfg.safety_margin + 0.5 * fastest * cfg.dt,
        fastest**2 / (2.0 * cfg.accel_v),
    )


def window(cfg, v, w):
    """The reachable commands within one period, clipped to the limits."""
    dv, dw = cfg.accel_v * cfg.period, cfg.accel_omega * cfg.period
    v_lo = min(max(v - dv, cfg.v_min), cfg.v_max)
    v_hi = max(min(max(v + dv, cfg.v_min), cfg.v_max), v_lo)
    w_lo = min(max(w - dw, -cfg.omega_max), cfg.omega_max)
    w_hi = max(min(max(w + dw, -cfg.omega_max), cfg.omega_max), w_lo)
    return v_lo, v_hi, w_lo, w_hi


def expected_commands(case, got):
    """Check the library's candidate commands `got` against the lattice over the window plus
    the clipped current velocities and a stop (each appended unless present)."""
    cfg, (v0, w0) = case.cfg, case.state[3:5]
    v_lo, v_hi, w_lo, w_hi = window(cfg, v0, w0)
    vs = np.linspace(v_lo, v_hi, cfg.n_v) if cfg.n_v > 1 else np.array([0.5 * (v_lo + v_hi)])
    ws = (
        np.linspace(w_lo, w_hi, cfg.n_omega) if cfg.n_omega > 1 else np.array([0.5 * (w_lo + w_hi)])
    )
    lattice = np.array([[v, w] for v in vs for w in ws])
    m = cfg.n_v * cfg.n_omega
    assert got.shape[1] == 2 and m <= len(got) <= m + 2, (got.shape, m)
    np.testing.assert_allclose(got[:m], lattice, rtol=0, atol=1e-12)
    extras = []
    present = [tuple(c) for c in got[:m]]
    current = (float(np.clip(v0, v_lo, v_hi)), float(np.clip(w0, w_lo, w_hi)))
    stop = (float(np.clip(0.0, v_lo, v_hi)), float(np.clip(0.0, w_lo, w_hi)))
    for e in (current, stop):
        if e not in present:
            extras.append(e)
            present.append(e)
    assert [tuple(c) for c in got[m:]] == extras, (got[m:], extras)


@dataclass
class Brute:
    feasible: np.ndarray
    knife: np.ndarray  # decisions within KNIFE of their threshold
    min_clearance: np.ndarray
    critics: np.ndarray
    scores: np.ndarray
    local_goal: np.ndarray
    trajectories: np.ndarray  # full-horizon rollouts


def brute_force(case, commands) -> Brute:
    """Every candidate recomputed from the documented semantics: rollout with the one model,
    clearance by brute force, the chord rule (both ends of a chord of length l need
    margin + l / 2), the end at arrival within arrival_radius of the goal (unless that state
    collides), braking at the end, the critics of the table and the weighted score.
    For start velocities within the limits the clearance cap changes no decision, so the
    decisions here use exact clearances; only the reported `min_clearance` is capped."""
    trajs = rollouts(case, commands)
    r = case.cfg.robot_radius
    clear = np.array([world_dist(case.circles, case.bounds, t[:, :2]) - r for t in trajs])
    return scored(case, commands, trajs, clear, 0.0, clearance_cap(case.cfg))


def rollouts(case, commands) -> np.ndarray:
    """``(n, steps + 1, 5)``: each command held over the horizon, with the one model."""
    s, steps, dt = case.state, case.steps, case.cfg.dt
    return np.array([case.model.rollout(s, np.tile(u, (steps, 1)), dt) for u in commands])


def scored(case, commands, trajs, clear, rho, cap) -> Brute:
    """The candidates' decisions and critics from their rollouts `trajs` and the robot's
    clearance `clear` ``(n, steps + 1)`` at every state: the chord rule with each chord's
    motion bound (its length plus `rho` times its turn: 0 for a disk), the end at arrival,
    the braking distance (with the turn's term for `rho` > 0), the critics of the table;
    `min_clearance` capped at `cap`."""
    cfg, s = case.cfg, case.state
    margin = cfg.safety_margin
    if case.path is None:
        lg, path_dir = np.asarray(case.goal, float), None
    else:
        d = cfg.lookahead + cfg.lookahead_gain * abs(s[3])
        lg, path_dir, _, _ = lookahead(case.path, s[:2], d)
    signed = np.array([SIGNS[n] * cfg.weights[n] for n in tn.CRITICS])
    steps = case.steps
    n = len(commands)
    out = Brute(
        np.zeros(n, bool),
        np.zeros(n, bool),
        np.zeros(n),
        np.zeros((n, 5)),
        np.zeros(n),
        lg,
        np.zeros((n, steps + 1, 5)),
    )
    for k, u in enumerate(commands):
        traj, c = trajs[k], clear[k]
        chord = np.hypot(*np.diff(traj[:, :2], axis=0).T)
        if rho:
            chord = chord + rho * np.abs([wrap(a) for a in np.diff(traj[:, 2])])
        need = np.concatenate([[margin], margin + 0.5 * chord])
        have = np.concatenate([[c[0]], np.minimum(c[:-1], c[1:])])
        bad = np.flatnonzero(have < need)
        hit = int(bad[0]) if len(bad) else None
        to_goal = np.hypot(*(traj[:, :2] - np.asarray(case.goal, float)).T)
        arrived = np.flatnonzero(to_goal[1:] <= cfg.arrival_radius) + 1
        arrive = int(arrived[0]) if len(arrived) else None
        if arrive is not None and (hit is None or arrive < hit):
            # Checked up to the arrival; the critics read the horizon's end.
            hit, last, end = None, arrive, traj[steps]
        else:
            last = steps if hit is None else hit
            end = traj[last]
        gaps = list(np.abs(have[: last + 1] - need[: last + 1]))
        gaps += list(np.abs(to_goal[1 : last + 1] - cfg.arrival_radius))
        feasible = hit is None
        if feasible:
            v, w = traj[last][3], traj[last][4]
            braking = v**2 / (2.0 * cfg.accel_v)
            if rho:
                braking += rho * w**2 / (2 * cfg.accel_omega)
            gaps.append(abs(c[last] - braking))
            feasible = braking <= c[last]
        min_c = c[: last + 1].min()
        g = lg - end[:2]
        dist = float(np.hypot(*g))
        heading = math.cos(end[2] - math.atan2(g[1], g[0])) if dist > 0 else 1.0
        obstacle = 1.0 - np.clip(min_c, 0.0, cfg.obstacle_range) / cfg.obstacle_range
        path = 0.0 if path_dir is None else abs(wrap(end[2] - path_dir))
        critics = np.array([-dist, u[0], heading, obstacle, path])
        out.trajectories[k] = traj
        out.feasible[k] = feasible
        out.knife[k] = min(gaps) < KNIFE
        out.min_clearance[k] = min(min_c, cap)
        out.critics[k] = critics
        out.scores[k] = float(critics @ signed) if feasible else -math.inf
    return out


def checked_part(traj, goal, arrival_radius) -> np.ndarray:
    """The states of a rollout the DWA checks: up to its arrival within `arrival_radius` of
    the goal (past it the robot stops), else the whole rollout."""
    to_goal = np.hypot(*(traj[:, :2] - np.asarray(goal, float)).T)
    arrived = np.flatnonzero(to_goal[1:] <= arrival_radius) + 1
    return traj[: int(arrived[0]) + 1] if len(arrived) else traj


def chosen_index(out) -> int:
    """Index of the chosen candidate: the first feasible one with the chosen command."""
    cands = out.candidates
    hits = np.flatnonzero(
        cands.feasible & (cands.commands[:, 0] == out.v) & (cands.commands[:, 1] == out.omega)
    )
    assert len(hits), "the chosen command is not a feasible candidate"
    return int(hits[0])


# --- 1. safety with exact geometry -----------------------------------------------------------


@settings(max_examples=1000, **PROPERTY)
@given(cases())
def test_chosen_trajectory_is_safe_with_exact_geometry(case):
    cfg = case.cfg
    out = case.plan()
    assert out.trajectory.shape == (case.steps + 1, 5)
    np.testing.assert_array_equal(out.trajectory[0], case.state)
    # The trajectory is the rollout of the chosen command with the one model.
    want = case.model.rollout(case.state, np.tile([out.v, out.omega], (case.steps, 1)), cfg.dt)
    np.testing.assert_allclose(out.trajectory, want, rtol=0, atol=1e-12)
    # Recovery exactly when nothing is feasible.
    assert out.recovery == (out.n_feasible == 0)
    assert out.n_feasible <= out.n_candidates
    start = world_dist(case.circles, case.bounds, case.state[:2])[0] - cfg.robot_radius
    if case.state[3] == 0.0 and start >= cfg.safety_margin + 1e-9:
        # At rest with the margin kept, the stop (v stays 0) is always feasible.
        assert not out.recovery
    if out.recovery:
        assert out.score == -math.inf
        return
    need = cfg.robot_radius + cfg.safety_margin
    checked = checked_part(out.trajectory, case.goal, cfg.arrival_radius)
    xy = checked[:, :2]
    c = world_dist(case.circles, case.bounds, xy)
    assert c.min() >= need - 1e-9, c.min() - need
    chord = np.hypot(*np.diff(xy, axis=0).T)
    ends = np.minimum(c[:-1], c[1:])
    assert (ends >= need + 0.5 * chord - 1e-9).all(), (ends - need - 0.5 * chord).min()
    # Every point of every chord, exactly.
    along = segment_clearance(case.circles, case.bounds, xy[:-1], xy[1:])
    assert (along >= need - 1e-9).all(), along.min() - need
    # And the robot could brake within the free space left at the end.
    end_v = checked[-1, 3]
    assert end_v**2 / (2.0 * cfg.accel_v) <= c[-1] - cfg.robot_radius + 1e-9
    assert math.isfinite(out.score)


# --- 2. the best-scoring feasible candidate, by brute force ----------------------------------


@settings(max_examples=600, **PROPERTY)
@given(cases(n_max=(3, 5)))
def test_candidates_match_brute_force_and_best_is_chosen(case):
    out = case.plan(return_candidates=True)
    cands = out.candidates
    assert cands is not None and cands.names == tn.CRITICS
    n = out.n_candidates
    assert cands.commands.shape == (n, 2) and cands.critics.shape == (n, 5)
    assert cands.feasible.shape == cands.scores.shape == cands.min_clearance.shape == (n,)
    assert cands.feasible.dtype == np.bool_
    expected_commands(case, cands.commands)
    bf = brute_force(case, cands.commands)
    # Every candidate's rollout over the whole horizon, with the one model.
    assert cands.trajectories.shape == (n, case.steps + 1, 5)
    np.testing.assert_allclose(cands.trajectories, bf.trajectories, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out.local_goal, bf.local_goal, rtol=0, atol=1e-9)
    ok = ~bf.knife
    np.testing.assert_array_equal(cands.feasible[ok], bf.feasible[ok])
    np.testing.assert_allclose(cands.min_clearance[ok], bf.min_clearance[ok], rtol=0, atol=1e-9)
    np.testing.assert_allclose(cands.critics[ok], bf.critics[ok], rtol=0, atol=1e-9)
    fe = cands.feasible
    assert (cands.scores[~fe] == -math.inf).all()
    np.testing.assert_allclose(cands.scores[fe & ok], bf.scores[fe & ok], rtol=0, atol=1e-9)
    assert out.n_feasible == int(fe.sum())
    if not fe.any():
        assert out.recovery and out.score == -math.inf
        return
    assert not out.recovery
    j = chosen_index(out)
    assert out.score == cands.scores[j]
    np.testing.assert_array_equal(out.trajectory, cands.trajectories[j])
    # The argmax among the feasible, the first one on ties.
    assert (cands.scores[:j] < cands.scores[j]).all()
    assert (cands.scores[j:] <= cands.scores[j]).all()
    # ... also by the brute-force scores.
    assert bf.scores[j] >= bf.scores[fe & ok].max(initial=-math.inf) - 1e-9


def test_brute_force_on_a_hand_made_case():
    # One circle ahead-left of a robot moving forward: some candidates collide, some not.
    cfg = dwa_config(n_v=3, n_omega=5, predict_time=2.0, dt=0.1)
    circles = np.array([[1.6, 0.2, 0.3]])
    case = Case(cfg, np.array([0.0, 0.0, 0.0, 0.5, 0.0]), (4.0, 0.0), circles, (-5, 5, -5, 5), None)
    for backend in BACKENDS:
        out = case.plan(backend, return_candidates=True)
        bf = brute_force(case, out.candidates.commands)
        assert 0 < out.n_feasible < out.n_candidates  # the case separates the candidates
        assert not bf.knife.any()
        np.testing.assert_array_equal(out.candidates.feasible, bf.feasible)
        fe = bf.feasible
        np.testing.assert_allclose(out.candidates.scores[fe], bf.scores[fe], rtol=0, atol=1e-9)
        j = chosen_index(out)
        assert j == int(np.argmax(bf.scores))


# --- 3. the twins agree ----------------------------------------------------------------------


def assert_twins_agree(case):
    rust = case.plan("rust", return_candidates=True)
    py = case.plan("python", return_candidates=True)
    rc, pc = rust.candidates, py.candidates
    np.testing.assert_array_equal(rc.commands, pc.commands)
    assert rust.n_candidates == py.n_candidates
    # Feasibility could only differ in the last bits (the core's sin/cos kernel): allowed at
    # knife-edge candidates only.
    knife = brute_force(case, rc.commands).knife
    np.testing.assert_array_equal(rc.feasible[~knife], pc.feasible[~knife])
    ok = ~knife
    np.testing.assert_allclose(rc.min_clearance[ok], pc.min_clearance[ok], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rc.critics[ok], pc.critics[ok], rtol=0, atol=1e-9)
    both = rc.feasible & pc.feasible
    np.testing.assert_allclose(rc.scores[both], pc.scores[both], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rust.local_goal, py.local_goal, rtol=0, atol=1e-12)
    assert rust.recovery == py.recovery
    assert rust.n_feasible == py.n_feasible or knife.any()
    if rust.recovery:
        assert (rust.v, rust.omega) == (py.v, py.omega)
        assert rust.score == py.score == -math.inf
    elif (rust.v, rust.omega) != (py.v, py.omega):
        # Only a near tie may be decided differently; an exact tie in both goes to the first.
        j, k = chosen_index(rust), chosen_index(py)
        best = pc.scores[pc.feasible].max()
        assert pc.feasible[j] and pc.scores[j] >= best - 1e-9, (pc.scores[j], best)
        assert not (rc.scores[j] == rc.scores[k] and pc.scores[j] == pc.scores[k]), (j, k)
    else:
        assert rust.score == pytest.approx(py.score, abs=1e-9)
    if (rust.v, rust.omega) == (py.v, py.omega):
        np.testing.assert_allclose(rust.trajectory, py.trajectory, rtol=0, atol=1e-9)
    return rust


@settings(max_examples=400, **PROPERTY)
@given(cases(n_max=(3, 5), max_predict=2.0, touching=0.3))
def test_rust_and_python_twins_agree(case):
    assert_twins_agree(case)


def test_twins_agree_on_recoveries():
    seen = 0
    for seed in range(40):
        cfg = dwa_config(n_v=3, n_omega=5, safety_margin=0.05)
        case = make_case(cfg, seed, touching=1.0)
        seen += assert_twins_agree(case).recovery
    assert seen >= 5, seen


# --- 4. the dynamic window -------------------------------------------------------------------


@settings(max_examples=300, **PROPERTY)
@given(cases(outside_limits=True))
def test_window_respects_acceleration_and_velocity_limits(case):
    cfg = case.cfg
    v0, w0 = case.state[3:5]
    out = case.plan(return_candidates=True)
    cmd = out.candidates.commands
    v, w = cmd[:, 0], cmd[:, 1]
    # Within 1e-12, not exactly (known defect): the lattice point lo + (hi - lo) * k / (n - 1)
    # at k = n - 1 can overshoot the limit by an ulp, e.g. v_max=0.8, accel_v=5, n_v=7 from
    # v = 0.5 samples v = 0.8000000000000002.
    assert (v >= cfg.v_min - 1e-12).all() and (v <= cfg.v_max + 1e-12).all(), (v.min(), v.max())
    assert (np.abs(w) <= cfg.omega_max + 1e-12).all(), np.abs(w).max()
    dv, dw = cfg.accel_v * cfg.period, cfg.accel_omega * cfg.period
    inside = cfg.v_min <= v0 <= cfg.v_max and abs(w0) <= cfg.omega_max
    if inside:
        assert (np.abs(v - v0) <= dv + 1e-12).all(), np.abs(v - v0).max() - dv
        assert (np.abs(w - w0) <= dw + 1e-12).all(), np.abs(w - w0).max() - dw
        # The current command itself is a candidate.
        assert ((v == v0) & (w == w0)).any()
    else:
        # Beyond the limits: the nearest reachable band.
        gap_v = max(cfg.v_min - v0, v0 - cfg.v_max, 0.0)
        gap_w = max(abs(w0) - cfg.omega_max, 0.0)
        assert (np.abs(v - v0) <= max(dv, gap_v) + 1e-12).all()
        assert (np.abs(w - w0) <= max(dw, gap_w) + 1e-12).all()
    # The stop, clipped into the window, is a candidate.
    v_lo, v_hi, w_lo, w_hi = window(cfg, v0, w0)
    stop = (min(max(0.0, v_lo), v_hi), min(max(0.0, w_lo), w_hi))
    assert ((v == stop[0]) & (w == stop[1])).any(), stop
    # n_v x n_omega lattice spanning the window (v-major), then up to two extras.
    m = cfg.n_v * cfg.n_omega
    assert m <= out.n_candidates <= m + 2
    grid = cmd[:m].reshape(cfg.n_v, cfg.n_omega, 2)
    assert (grid[:, :, 0] == grid[:, :1, 0]).all() and (grid[:, :, 1] == grid[:1, :, 1]).all()
    for axis, (lo, hi, n) in enumerate([(v_lo, v_hi, cfg.n_v), (w_lo, w_hi, cfg.n_omega)]):
        values = grid[:, 0, 0] if axis == 0 else grid[0, :, 1]
        if n == 1:
            assert values[0] == pytest.approx(0.5 * (lo + hi), abs=1e-12)
        else:
            np.testing.assert_allclose(values[[0, -1]], [lo, hi], rtol=0, atol=1e-12)
            np.testing.assert_allclose(np.diff(values), (hi - lo) / (n - 1), rtol=0, atol=1e-12)
    expected_commands(case, cmd)


# --- 5. recovery -----------------------------------------------------------------------------


def nearest_obstacle(circles, bounds, p):
    """(clearance, bearing in the world frame of the nearest point of the nearest obstacle)
    by brute force over circles and walls."""
    xmin, xmax, ymin, ymax = bounds
    options = [
        (p[0] - xmin, PI),
        (xmax - p[0], 0.0),
        (p[1] - ymin, -PI / 2),
        (ymax - p[1], PI / 2),
    ]
    for cx, cy, r in circles:
        options.append((math.hypot(p[0] - cx, p[1] - cy) - r, math.atan2(cy - p[1], cx - p[0])))
    options.sort(key=lambda o: o[0])
    return options[0], options[1]


def boxed_in(rng, cfg, *, ring=False, wall=False):
    """A robot at rest closer than the safety margin to one obstacle (the nearest, at a
    bearing clearly left or right of its heading), possibly among a ring of other ones."""
    r, margin = cfg.robot_radius, cfg.safety_margin
    p = rng.uniform(-1.0, 1.0, 2)
    theta = rng.uniform(-PI, PI)
    side = rng.choice([-1.0, 1.0])
    bearing = side * rng.uniform(0.25, PI - 0.25)
    gap = rng.uniform(0.0, 0.8 * margin)
    circles = []
    bounds = (-6.0, 6.0, -6.0, 6.0)
    if wall:
        # Turn the robot so that the wall x = xmax is at the wanted bearing.
        theta = -bearing
        p[0] = bounds[1] - r - gap
    else:
        cr = rng.uniform(0.1, 0.6)
        a = theta + bearing
        circles.append(
            [p[0] + (r + cr + gap) * math.cos(a), p[1] + (r + cr + gap) * math.sin(a), cr]
        )
    if ring:
        for a in np.linspace(0, 2 * PI, 7)[:-1] + rng.uniform(0, 2 * PI):
            if abs(wrap(a - theta - bearing)) < 0.9:
                continue
            cr = rng.uniform(0.05, 0.3)
            d = r + cr + rng.uniform(gap + 0.01, gap + 0.15)
            circles.append([p[0] + d * math.cos(a), p[1] + d * math.sin(a), cr])
    circles = np.array(circles, float).reshape(-1, 3)
    state = np.array([p[0], p[1], theta, 0.0, 0.0])
    return state, circles, bounds, bearing


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("layout", ["circle", "ring", "wall"])
def test_boxed_in_robot_backs_away_turning_its_front_away(backend, layout):
    rng = np.random.default_rng(sum(map(ord, backend + layout)))
    for _ in range(25):
        cfg = dwa_config(
            n_v=5,
            n_omega=7,
            safety_margin=rng.uniform(0.02, 0.1),
            recovery_v=rng.uniform(-0.3, -0.05),
            recovery_omega=rng.uniform(0.1, 1.0),
        )
        state, circles, bounds, bearing = boxed_in(
            rng, cfg, ring=layout == "ring", wall=layout == "wall"
        )
        (clear, world_bearing), second = nearest_obstacle(circles, bounds, state[:2])
        assert clear - cfg.robot_radius < cfg.safety_margin and second[0] > clear + 0.005
        rel = wrap(world_bearing - state[2])
        assert abs(rel - bearing) < 1e-9
        out = tn.DWAPlanner(cfg, backend=backend).plan(
            state, (5.0, 0.0), tn.World(circles, bounds), return_candidates=True
        )
        assert out.recovery and out.n_feasible == 0 and out.score == -math.inf
        assert not out.candidates.feasible.any()
        assert (out.candidates.scores == -math.inf).all()
        v_lo, v_hi, w_lo, w_hi = window(cfg, 0.0, 0.0)
        # Moves away from the obstacle as fast as the window allows: reversing from one in
        # front, driving on from one behind ...
        away = cfg.recovery_v if abs(bearing) <= PI / 2 else -cfg.recovery_v
        assert (out.v < 0.0) == (abs(bearing) <= PI / 2)
        assert out.v == pytest.approx(min(max(away, v_lo), v_hi), abs=1e-12)
        # ... turning the front away from the obstacle: right (omega < 0) when it is on the
        # left (bearing > 0), and the other way round.
        assert np.sign(out.omega) == -np.sign(bearing), (out.omega, bearing)
        assert abs(out.omega) == pytest.approx(min(cfg.recovery_omega, w_hi), abs=1e-12)
        want = tn.UnicycleModel(cfg.tau_v, cfg.tau_omega).rollout(
            state, np.tile([out.v, out.omega], (steps_of(cfg), 1)), cfg.dt
        )
        np.testing.assert_allclose(out.trajectory, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("behind", [False, True])
def test_recovery_increases_clearance(backend, behind):
    rng = np.random.default_rng((7 if backend == "rust" else 8) + 2 * behind)
    for _ in range(20):
        cfg = dwa_config(n_v=5, n_omega=7, safety_margin=rng.uniform(0.03, 0.1))
        state, circles, bounds, bearing = boxed_in(rng, cfg)
        # Put the obstacle clearly in the front half (reversing moves away) or clearly in
        # the back half (driving on does): both must gain clearance every cycle.
        if behind and abs(bearing) < PI / 2 + 0.2:
            state[2] = wrap(
                state[2] + bearing - np.sign(bearing) * rng.uniform(PI / 2 + 0.25, PI - 0.1)
            )
        if not behind and abs(bearing) > PI / 2 - 0.2:
            state[2] = wrap(state[2] + bearing - np.sign(bearing) * rng.uniform(0.25, 1.2))
        world = tn.World(circles, bounds)
        planner = tn.DWAPlanner(cfg, backend=backend)
        model = tn.UnicycleModel(cfg.tau_v, cfg.tau_omega)
        per_period = max(int(round(cfg.period / cfg.dt)), 1)
        clearances = [world_dist(circles, bounds, state[:2])[0]]
        recoveries = 0
        for _cycle in range(6):
            out = planner.plan(state, (5.0, 5.0), world)
            if not out.recovery:
                break
            recoveries += 1
            state = model.rollout(state, np.tile([out.v, out.omega], (per_period, 1)), cfg.dt)[-1]
            clearances.append(world_dist(circles, bounds, state[:2])[0])
        assert recoveries >= 2
        assert (np.diff(clearances) > 0).all(), clearances


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("max_cycles", [1, 3])
def test_repeated_recovery_counts_cycles_and_flags_stuck(backend, max_cycles):
    cfg = dwa_config(n_v=3, n_omega=5, max_recovery_cycles=max_cycles)
    rng = np.random.default_rng(max_cycles)
    boxed, circles, bounds, _ = boxed_in(rng, cfg)
    world = tn.World(circles, bounds)
    free = np.array([-4.0, -4.0, 0.0, 0.0, 0.0])
    planner = tn.DWAPlanner(cfg, backend=backend)
    other = tn.DWAPlanner(cfg, backend=backend)
    for k in range(1, max_cycles + 4):
        out = planner.plan(boxed, (5.0, 0.0), world)
        assert out.recovery and out.recovery_cycles == k
        assert out.stuck == (k >= max_cycles + 1), (k, out.stuck)
    # Each planner counts its own cycles.
    assert other.plan(boxed, (5.0, 0.0), world).recovery_cycles == 1
    # A feasible plan resets the count.
    out = planner.plan(free, (5.0, 0.0), world)
    assert not out.recovery and out.recovery_cycles == 0 and not out.stuck
    assert planner.plan(boxed, (5.0, 0.0), world).recovery_cycles == 1
    assert planner.plan(boxed, (5.0, 0.0), world).recovery_cycles == 2
    # reset() clears it.
    planner.reset()
    out = planner.plan(boxed, (5.0, 0.0), world)
    assert out.recovery_cycles == 1 and not out.stuck
    for _ in range(max_cycles + 2):
        out = planner.plan(boxed, (5.0, 0.0), world)
    assert out.stuck
    planner.reset()
    assert not planner.plan(boxed, (5.0, 0.0), world).stuck


# --- 6. the weights pull the way their signs say ---------------------------------------------

WEIGHT_GRID = (0.0, 0.05, 0.2, 0.5, 1.0, 2.0, 5.0, 20.0)


@settings(max_examples=400, **PROPERTY)
@given(cases(n_max=(7, 9)), st.sampled_from(tn.CRITICS))
def test_raising_a_weight_moves_the_chosen_critic_its_way(case, name):
    # For a fixed feasible set, a1 = argmax(f + w1 g) and a2 = argmax(f + w2 g) with w1 < w2
    # give (w2 - w1) (g(a2) - g(a1)) >= 0 (add the two optimality inequalities): the chosen
    # g never falls as its weight rises. Critics with sign - are g = -critic.
    col = tn.CRITICS.index(name)
    chosen = []
    for wt in WEIGHT_GRID:
        cfg = replace(case.cfg, weights={**case.cfg.weights, name: wt})
        out = Case(cfg, case.state, case.goal, case.circles, case.bounds, case.path).plan(
            return_candidates=True
        )
        if out.recovery:
            return  # nothing to choose (the feasible set does not depend on the weights)
        chosen.append(out.candidates.critics[chosen_index(out), col])
    pulled = SIGNS[name] * np.array(chosen)
    # (speed: the chosen v never drops; obstacle: the chosen min(min_clearance,
    # obstacle_range) never drops; goal: the chosen end-to-goal distance never grows.)
    assert (np.diff(pulled) >= -1e-9).all(), (name, chosen)


def test_speed_weight_changes_the_choice():
    # A goal right behind the robot: the goal critic pulls back, the speed critic forward.
    cfg = dwa_config(v_min=-0.5, weights={"heading": 0.0, "obstacle": 0.0})
    state = np.array([0.0, 0.0, 0.0, 0.0, 0.0])
    world = tn.World(None, (-10, 10, -10, 10))
    vs = []
    for wt in (0.0, 100.0):
        c = replace(cfg, weights={**cfg.weights, "speed": wt})
        vs.append(tn.DWAPlanner(c).plan(state, (-3.0, 0.0), world).v)
    assert vs[0] < 0.0 < vs[1], vs


# --- 7. local goal and free space ------------------------------------------------------------


@settings(max_examples=300, **PROPERTY)
@given(cases(n_max=(2, 2), path_mode="always"))
def test_local_goal_is_the_lookahead_point_on_the_path(case):
    cfg, s = case.cfg, case.state
    out = case.plan()
    lg = np.array(out.local_goal)
    want, _, s0, s1 = lookahead(case.path, s[:2], cfg.lookahead + cfg.lookahead_gain * abs(s[3]))
    np.testing.assert_allclose(lg, want, rtol=0, atol=1e-9)
    assert polyline_distance(case.path, lg) <= 1e-9
    total = float(np.hypot(*np.diff(case.path, axis=0).T).sum())
    d = cfg.lookahead + cfg.lookahead_gain * abs(s[3])
    assert s1 - s0 == pytest.approx(min(d, total - s0), abs=1e-9)
    # Without a path the local goal is the goal itself.
    no_path = tn.DWAPlanner(cfg).plan(s, case.goal, case.world)
    assert no_path.local_goal == case.goal


@pytest.mark.parametrize("backend", BACKENDS)
def test_local_goal_known_values(backend):
    world = tn.World(None, (-10, 10, -10, 10))
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    cases_ = [
        # (position, v, lookahead, gain, expected local goal): worked out by hand.
        ((0.5, 0.3), 0.0, 1.0, 0.0, (1.5, 0.0)),
        ((1.9, 0.0), 0.0, 1.0, 0.0, (2.0, 0.9)),
        ((0.5, 0.3), 0.6, 1.0, 1.0, (2.0, 0.1)),
        ((0.5, -0.3), -0.5, 0.5, 2.0, (2.0, 0.0)),
        ((0.0, 0.0), 0.0, 100.0, 0.0, (2.0, 2.0)),
        ((-3.0, 1.0), 0.0, 0.5, 0.0, (0.5, 0.0)),
        ((5.0, 5.0), 0.0, 0.5, 0.0, (2.0, 2.0)),
    ]
    for (x, y), v, la, gain, want in cases_:
        cfg = dwa_config(n_v=2, n_omega=2, lookahead=la, lookahead_gain=gain, v_min=-0.5)
        out = tn.DWAPlanner(cfg, backend=backend).plan([x, y, 0.3, v, 0.0], (9, 9), world, path)
        np.testing.assert_allclose(out.local_goal, want, rtol=0, atol=1e-12)
    # Equally near to two segments (out and back): the first one counts.
    cfg = dwa_config(n_v=2, n_omega=2, lookahead=0.5, lookahead_gain=0.0)
    u_turn = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]
    out = tn.DWAPlanner(cfg, backend=backend).plan([1.0, 0.5, 0.0, 0.0, 0.0], (9, 9), world, u_turn)
    np.testing.assert_allclose(out.local_goal, (1.5, 0.0), rtol=0, atol=1e-12)
    # A single-point path is its point.
    out = tn.DWAPlanner(cfg, backend=backend).plan([0, 0, 0, 0, 0], (9, 9), world, [[3.0, -1.0]])
    assert out.local_goal == (3.0, -1.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_free_space_goal_straight_ahead_speeds_up_and_goes_straight(backend):
    rng = np.random.default_rng(11 if backend == "rust" else 12)
    world = tn.World(None, (-50, 50, -50, 50))
    for _ in range(12 if backend == "rust" else 4):
        cfg = dwa_config()
        theta = rng.uniform(-PI, PI)
        v0 = rng.uniform(0.0, cfg.v_max - cfg.accel_v * cfg.period - 0.05)
        p = rng.uniform(-5, 5, 2)
        goal = p + rng.uniform(3.0, 8.0) * np.array([math.cos(theta), math.sin(theta)])
        out = tn.DWAPlanner(cfg, backend=backend).plan([p[0], p[1], theta, v0, 0.0], goal, world)
        assert not out.recovery and out.n_feasible == out.n_candidates
        assert out.v > v0 + 1e-9, (out.v, v0)
        assert abs(out.omega) <= 0.05, out.omega


# --- 8. bad input ----------------------------------------------------------------------------


def expect_invalid(fragment, fn, *args, **kwargs):
    exc = raised_by(fn, *args, **kwargs)
    assert isinstance(exc, tn.InvalidInputError), f"{type(exc).__name__}: {exc}"
    assert isinstance(exc, ValueError)
    assert fragment in str(exc), str(exc)


BAD_CONFIGS = [
    ({"dt": 0.0}, "dt"),
    ({"dt": -0.1}, "dt"),
    ({"dt": math.nan}, "dt"),
    ({"dt": 0.2}, "dt"),  # = 2 * tau_omega: the lag would oscillate
    ({"dt": 0.25, "tau_omega": 0.1}, "dt"),
    ({"predict_time": 0.0}, "predict_time"),
    ({"predict_time": -1.0}, "predict_time"),
    ({"predict_time": 0.05}, "predict_time"),  # < dt
    ({"n_v": 0}, "n_v"),
    ({"n_omega": 0}, "n_omega"),
    ({"n_v": -3}, "n_v"),
    ({"n_v": 2.5}, "n_v"),
    ({"n_omega": "7"}, "n_omega"),
    ({"n_v": True}, "n_v"),
    ({"max_recovery_cycles": 0}, "max_recovery_cycles"),
    ({"accel_v": -1.0}, "accel_v"),
    ({"accel_v": 0.0}, "accel_v"),
    ({"accel_omega": -3.0}, "accel_omega"),
    ({"robot_radius": -0.1}, "radius"),
    ({"safety_margin": -0.01}, "safety_margin"),
    ({"omega_max": -1.0}, "omega_max"),
    ({"v_max": math.inf}, "v_max"),
    ({"v_min": math.nan}, "v_min"),
    ({"v_min": 0.9, "v_max": 0.5}, "v_min"),
    ({"period": 0.0}, "period"),
    ({"obstacle_range": 0.0}, "obstacle_range"),
    ({"lookahead": -1.0}, "lookahead"),
    ({"lookahead_gain": -0.5}, "lookahead_gain"),
    ({"recovery_omega": -0.5}, "recovery_omega"),
    ({"recovery_v": math.inf}, "recovery_v"),
    ({"tau_v": 0.0}, "tau_v"),
    ({"tau_omega": -0.1}, "tau_omega"),
    ({"weights": {"goal": -1.0}}, "goal"),
    ({"weights": {"obstacle": -0.5}}, "obstacle"),
    ({"weights": {"path": math.nan}}, "path"),
    ({"weights": {"speed": math.inf}}, "speed"),
    ({"weights": {"clearance": 1.0}}, "clearance"),
    ({"weights": {"goal": 1.0, "Goal": 1.0}}, "Goal"),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kw, fragment", BAD_CONFIGS)
def test_bad_config_raises_invalid_input(backend, kw, fragment):
    expect_invalid(fragment, lambda: tn.DWAPlanner(dwa_config(**kw), backend=backend))


WORLD = tn.World([[2.0, 2.0, 0.5]], (-5.0, 5.0, -5.0, 5.0))
OK_STATE = [0.0, 0.0, 0.0, 0.1, 0.0]
BAD_PLANS = [
    ((OK_STATE[:2] + [math.nan] + OK_STATE[3:], (1, 1), WORLD, None), "theta"),
    (([math.nan] + OK_STATE[1:], (1, 1), WORLD, None), "state x"),
    ((OK_STATE[:1] + [math.inf] + OK_STATE[2:], (1, 1), WORLD, None), "state y"),
    ((OK_STATE[:3] + [-math.inf, 0.0], (1, 1), WORLD, None), "state v"),
    ((OK_STATE[:4] + [math.nan], (1, 1), WORLD, None), "omega"),
    ((OK_STATE[:4], (1, 1), WORLD, None), "state"),
    ((OK_STATE + [0.0], (1, 1), WORLD, None), "state"),
    ((["a"] * 5, (1, 1), WORLD, None), "state"),
    ((OK_STATE, (math.nan, 1.0), WORLD, None), "goal"),
    ((OK_STATE, (1.0, math.inf), WORLD, None), "goal"),
    ((OK_STATE, (1.0, 2.0, 3.0), WORLD, None), "goal"),
    ((OK_STATE, 1.0, WORLD, None), "goal"),
    ((OK_STATE, (1, 1), WORLD, np.zeros((0, 2))), "path"),
    ((OK_STATE, (1, 1), WORLD, []), "path"),
    ((OK_STATE, (1, 1), WORLD, [[0.0, 0.0], [math.nan, 1.0]]), "path"),
    ((OK_STATE, (1, 1), WORLD, [[0.0, 0.0], [1.0, -math.inf]]), "path"),
    ((OK_STATE, (1, 1), WORLD, np.zeros((3, 3))), "path"),
    ((OK_STATE, (1, 1), WORLD, [1.0, 2.0]), "path"),
    ((OK_STATE, (1, 1), [[2.0, 2.0, 0.5]], None), "world"),
    ((OK_STATE, (1, 1), None, None), "world"),
    ((OK_STATE, (1, 1), WORLD._inner, None), "world"),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("args, fragment", BAD_PLANS)
def test_bad_plan_input_raises_invalid_input(backend, args, fragment):
    planner = tn.DWAPlanner(dwa_config(n_v=2, n_omega=2), backend=backend)
    expect_invalid(fragment, planner.plan, *args)
    # A failed call leaves the planner usable and its recovery count alone.
    assert planner.plan(OK_STATE, (1, 1), WORLD).recovery_cycles == 0


def test_bad_planner_arguments():
    expect_invalid("config", tn.DWAPlanner, {"n_v": 3})
    expect_invalid("backend", tn.DWAPlanner, dwa_config(), backend="cuda")


@settings(max_examples=300, **PROPERTY)
@given(
    st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=5, max_size=5),
    st.tuples(st.floats(allow_nan=False), st.floats(allow_nan=False)),
    st.sampled_from(BACKENDS),
    st.booleans(),
)
def test_extreme_finite_inputs_never_panic(state, goal, backend, with_path):
    # Any finite state and goal either plans or raises InvalidInputError; nothing else.
    planner = tn.DWAPlanner(dwa_config(n_v=3, n_omega=3), backend=backend)
    path = [[0.0, 0.0], list(goal)] if with_path else None
    try:
        out = planner.plan(state, goal, WORLD, path)
    except BaseException as exc:  # noqa: B036 - a panic must show up as a failure
        assert isinstance(exc, tn.InvalidInputError), f"{type(exc).__name__}: {exc}"
        return
    assert out.trajectory.shape == (steps_of(planner.config) + 1, 5)
    assert out.recovery == (out.n_feasible == 0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_half_step_horizons_round_alike(backend):
    # predict_time / dt = 2.5: both backends take floor(2.5 + 1/2) = 3 steps.
    cfg = dwa_config(n_v=3, n_omega=5, dt=0.1, predict_time=0.25)
    world = tn.World([[2.0, 0.3, 0.5]], (-5, 5, -5, 5))
    out = tn.DWAPlanner(cfg, backend=backend).plan([0, 0, 0, 0.3, 0.1], (4.0, 0.0), world)
    assert out.trajectory.shape == (4, 5)


@pytest.mark.parametrize("backend", BACKENDS)
def test_robot_faster_than_the_limits_can_still_brake(backend):
    # Braking room is judged from the rollout's real end speed, which starts above v_max.
    cfg = dwa_config(tau_v=1.0, predict_time=1.0)
    world = tn.World(None, (-20, 20, -20, 20))
    out = tn.DWAPlanner(cfg, backend=backend).plan([0, 0, 0, 1.5, 0], (10.0, 0.0), world)
    assert not out.recovery and out.n_feasible > 0


@pytest.mark.parametrize("backend", BACKENDS)
def test_samples_never_pass_the_limits(backend):
    cfg = dwa_config(v_max=0.8, accel_v=5.0, accel_omega=30.0, n_v=7, n_omega=9)
    world = tn.World(None, (-20, 20, -20, 20))
    out = tn.DWAPlanner(cfg, backend=backend).plan(
        [0, 0, 0, 0.5, 0.3], (10.0, 0.0), world, return_candidates=True
    )
    v, w = out.candidates.commands.T
    assert v.max() <= cfg.v_max and v.min() >= cfg.v_min
    assert np.abs(w).max() <= cfg.omega_max


@pytest.mark.parametrize(
    "kw, words",
    [
        ({"predict_time": 1e308}, "rollout steps"),
        ({"dt": 1e-9}, "rollout steps"),
        ({"predict_time": 2000.0, "dt": 0.1}, "rollout steps"),
        ({"n_v": 1000, "n_omega": 1000}, r"n_v \* n_omega"),
        ({"n_v": 300, "n_omega": 300, "predict_time": 60.0}, "states"),
    ],
)
def test_work_per_step_is_bounded(kw, words):
    """Configurations that would simulate for minutes (or forever) are refused up front."""
    with pytest.raises(tn.InvalidInputError, match=words):
        tn.DWAPlanner(tn.DWAConfig(**kw))


def test_weights_must_be_a_mapping():
    for bad in (None, [1, 2], "goal"):
        with pytest.raises(tn.InvalidInputError, match="weights"):
            tn.DWAConfig(weights=bad)


# --- 9. a robot with a polygon footprint -----------------------------------------------------
#
# The same properties for a robot whose outline is a convex footprint: clearances are the
# footprint's signed distance at each pose, by the independent NumPy oracle of
# tests/footprint_brute.py, in worlds of circles, convex polygons, boxes and walls.


#: A rectangle 0.8 m long and 0.44 m wide, the centre 0.2 m from its rear.
FOOTPRINT = [[0.6, 0.22], [-0.2, 0.22], [-0.2, -0.22], [0.6, -0.22]]


def fp_clearance(case, poses) -> np.ndarray:
    """The footprint's signed distance to the case's world at each pose (n, 3)."""
    return fb.footprint_clearance(
        case.footprint, poses, case.circles, case.convex_shapes(), case.bounds
    )


@dataclass
class FootprintCase(Case):
    footprint: np.ndarray = None  # type: ignore[assignment]  # (k, 2), counter-clockwise
    polygons: list = None  # type: ignore[assignment]
    boxes: np.ndarray = None  # type: ignore[assignment]
    walls: np.ndarray = None  # type: ignore[assignment]

    @property
    def world(self) -> tn.World:
        return tn.World(
            self.circles, self.bounds, polygons=self.polygons, boxes=self.boxes, walls=self.walls
        )

    @property
    def rho(self) -> float:
        return float(np.hypot(*self.footprint.T).max())

    def convex_shapes(self):
        out = [np.asarray(p, float) for p in self.polygons]
        for x0, x1, y0, y1 in self.boxes:
            out.append(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
        out += [np.asarray(w, float).reshape(2, 2) for w in self.walls]
        return out


def ellipse_points(rng, k, a, b, rot, jitter=0.8):
    """Points at increasing angles on a rotated ellipse (a convex polygon)."""
    angles = (np.arange(k) + jitter * rng.random(k)) * 2 * PI / k
    e = np.column_stack([a * np.cos(angles), b * np.sin(angles)])
    c, s = math.cos(rot), math.sin(rot)
    return e @ np.array([[c, -s], [s, c]]).T


@st.composite
def footprints(draw):
    """A random convex footprint: a few angles on an ellipse about a point near the robot
    centre, which it must hold inside."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    for _ in range(100):
        k = int(rng.integers(3, 8))
        a = rng.uniform(0.15, 0.55)
        pts = ellipse_points(rng, k, a, a * rng.uniform(0.3, 1.0), rng.uniform(0, 2 * PI))
        pts = pts + rng.uniform(-0.3, 0.3, 2) * a
        try:
            return tn.Robot(footprint=pts).footprint
        except tn.InvalidInputError:
            continue
    raise AssertionError("no footprint drawn")


def make_fp_case(cfg, seed, *, touching=0.3, overlap=False) -> FootprintCase:
    """A random world of circles, polygons, boxes and walls in random bounds and a start
    pose where the footprint does not collide (often close to something; with `overlap`,
    closer than the margin or overlapping), a goal and optionally a path."""
    fp = cfg.robot.footprint
    rng = np.random.default_rng(seed)
    hw, hh = rng.uniform(2.5, 6.0, size=2)
    ox, oy = rng.uniform(-5.0, 5.0, size=2)
    bounds = (ox - hw, ox + hw, oy - hh, oy + hh)

    def anywhere(n):
        return np.column_stack(
            [rng.uniform(bounds[0], bounds[1], n), rng.uniform(bounds[2], bounds[3], n)]
        )

    nc, npoly, nb, nw = (int(rng.integers(0, m)) for m in (10, 7, 5, 7))
    circles = np.column_stack([anywhere(nc), rng.uniform(0.05, 0.6, nc)])
    polygons = [
        ellipse_points(
            rng, int(rng.integers(3, 8)), s, s * rng.uniform(0.3, 1.0), rng.uniform(0, 7)
        )
        + c
        for c, s in zip(anywhere(npoly), rng.uniform(0.1, 0.8, npoly))
    ]
    corner = anywhere(nb)
    size = rng.uniform(0.05, 1.0, (nb, 2))
    boxes = np.column_stack(
        [corner[:, 0], corner[:, 0] + size[:, 0], corner[:, 1], corner[:, 1] + size[:, 1]]
    ).reshape(-1, 4)
    ends = anywhere(nw)
    ang, length = rng.uniform(0, 2 * PI, nw), rng.uniform(0.0, 1.5, nw)
    walls = np.column_stack(
        [ends, ends + length[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])]
    ).reshape(-1, 4)
    case = FootprintCase(
        cfg, np.zeros(5), (0.0, 0.0), circles, bounds, None, fp, polygons, boxes, walls
    )
    poses = np.column_stack([anywhere(400), rng.uniform(-PI, PI, 400)])
    clear = fp_clearance(case, poses)
    margin = cfg.safety_margin
    if overlap:
        ok = np.flatnonzero((clear > -0.05) & (clear < max(margin, 1e-3)))
    elif rng.random() < touching:
        ok = np.flatnonzero((clear > 0.0) & (clear < margin + 0.3))
    else:
        ok = np.flatnonzero(clear > 0.0)
    if not len(ok):
        ok = np.flatnonzero(clear > 0.0) if not overlap else np.argsort(np.abs(clear))[:1]
    if not len(ok):
        raise AssertionError("no start found")
    x, y, th = poses[int(rng.choice(ok))]
    v = 0.0 if rng.random() < 0.15 else rng.uniform(cfg.v_min, cfg.v_max)
    w = 0.0 if rng.random() < 0.15 else rng.uniform(-cfg.omega_max, cfg.omega_max)
    if overlap:
        v = w = 0.0
    case.state = np.array([x, y, th, v, w])
    case.goal = (float(rng.uniform(bounds[0], bounds[1])), float(rng.uniform(bounds[2], bounds[3])))
    if rng.random() < 0.5:
        mid = rng.uniform(
            [bounds[0], bounds[2]], [bounds[1], bounds[3]], size=(int(rng.integers(0, 4)), 2)
        )
        case.path = np.vstack([[x, y] + rng.normal(0.0, 0.5, 2), mid, case.goal])
    return case


@st.composite
def fp_cases(draw, n_max=(11, 21), max_predict=3.0, **kw):
    cfg = draw(configs(n_max=n_max, max_predict=max_predict))
    # (robot_radius=None: replace would otherwise pass on the disk's radius, read back)
    robot = cfg.robot.with_values(footprint=draw(footprints()))
    cfg = replace(cfg, robot=robot, robot_radius=None)
    return make_fp_case(cfg, draw(st.integers(0, 2**32 - 1)), **kw)


def fp_clearance_cap(case) -> float:
    """The documented cap with a footprint: the chord test and braking distance add the
    turn, for the largest speed and turn rate a rollout reaches (the limits, or beyond them
    where a lag overshoots, dt > tau: up to |2 u - x0| for a command u)."""
    cfg, rho = case.cfg, case.rho
    v0, w0 = case.state[3:5]

    def peak(x0, lo, hi, tau):
        ends = (2 * lo - x0, 2 * hi - x0) if cfg.dt > tau else (lo, hi)
        return max(abs(x0), *map(abs, ends))

    v = peak(v0, cfg.v_min, cfg.v_max, cfg.tau_v)
    w = peak(w0, -cfg.omega_max, cfg.omega_max, cfg.tau_omega)
    return max(
        cfg.obstacle_range,
        cfg.safety_margin + 0.5 * (v + rho * w) * cfg.dt,
        v**2 / (2.0 * cfg.accel_v) + rho * w**2 / (2.0 * cfg.accel_omega),
    )


def fp_brute_force(case, commands) -> Brute:
    """:func:`brute_force` for a footprint: clearances from the oracle at every pose, the
    chord rule with each chord's motion bound (its length plus rho times its turn), the
    braking distance with the turn's term."""
    trajs = rollouts(case, commands)
    n, steps = len(commands), case.steps
    clear = fp_clearance(case, trajs[:, :, :3].reshape(-1, 3)).reshape(n, steps + 1)
    return scored(case, commands, trajs, clear, case.rho, fp_clearance_cap(case))


def swept_poses(traj, per_chord) -> np.ndarray:
    """Poses at `per_chord` fractions along each chord of `traj` (linear in the pose, the
    turn taken the short way), both ends included."""
    s = np.linspace(0.0, 1.0, per_chord + 1)
    a, b = traj[:-1, :3], traj[1:, :3]
    d = b - a
    d[:, 2] = [wrap(t) for t in d[:, 2]]
    return (a[:, None, :] + s[None, :, None] * d[:, None, :]).reshape(-1, 3)


def test_footprint_oracle_matches_the_world():
    # The NumPy oracle and tn.World.footprint_distance are independent; they agree.
    for seed in range(20):
        cfg = tn.DWAConfig(robot=tn.Robot(footprint=FOOTPRINT))
        case = make_fp_case(cfg, seed)
        rng = np.random.default_rng(seed)
        xmin, xmax, ymin, ymax = case.bounds
        poses = np.column_stack(
            [
                rng.uniform(xmin - 1, xmax + 1, 300),
                rng.uniform(ymin - 1, ymax + 1, 300),
                rng.uniform(-PI, PI, 300),
            ]
        )
        want = fp_clearance(case, poses)
        got = case.world.footprint_distance(poses, case.footprint)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_twin_geometry_matches_the_world():
    # The twin's brute-force distances (plain Python over every obstacle) against the World.
    from trinav.reference.dwa import Shapes

    for seed in range(12):
        cfg = tn.DWAConfig(robot=tn.Robot(footprint=FOOTPRINT))
        case = make_fp_case(cfg, seed)
        world = case.world
        shapes = Shapes(
            world.circles.tolist(),
            [p.tolist() for p in world.polygons],
            world.boxes.tolist(),
            world.walls.tolist(),
            world.bounds,
        )
        rng = np.random.default_rng(seed)
        xmin, xmax, ymin, ymax = case.bounds
        pts = rng.uniform([xmin - 1, ymin - 1], [xmax + 1, ymax + 1], (150, 2))
        poses = np.column_stack([pts, rng.uniform(-PI, PI, len(pts))])
        got = [shapes.distance(x, y) for x, y in pts]
        np.testing.assert_allclose(got, world.distance(pts), rtol=0, atol=1e-12)
        fp = case.footprint.tolist()
        got = [shapes.footprint_distance(fp, p) for p in poses]
        np.testing.assert_allclose(got, world.footprint_distance(poses, fp), rtol=0, atol=1e-9)
        for x, y in pts:
            want = world.escape_direction((x, y))
            mine = shapes.escape_direction(x, y)
            assert (want is None) == (mine is None)
            if mine is not None:
                np.testing.assert_allclose(mine, want, rtol=0, atol=1e-9)


@settings(max_examples=200, **PROPERTY)
@given(fp_cases())
def test_footprint_chosen_trajectory_is_safe_with_exact_geometry(case):
    cfg = case.cfg
    out = case.plan()
    assert out.recovery == (out.n_feasible == 0)
    start = fp_clearance(case, case.state[None, :3])[0]
    if case.state[3] == 0.0 and case.state[4] == 0.0 and start >= cfg.safety_margin + 1e-9:
        # At rest with the margin kept, the stop is always feasible.
        assert not out.recovery
    if out.recovery:
        return
    traj = checked_part(out.trajectory, case.goal, cfg.arrival_radius)
    c = fp_clearance(case, traj[:, :3])
    assert c.min() >= cfg.safety_margin - 1e-9, c.min()
    # Every pose between the samples too (linear in the pose, 12 per chord), which the
    # chord rule guarantees.
    along = fp_clearance(case, swept_poses(traj, 12))
    assert along.min() >= cfg.safety_margin - 1e-9, along.min() - cfg.safety_margin
    end = traj[-1]
    braking = end[3] ** 2 / (2 * cfg.accel_v) + case.rho * end[4] ** 2 / (2 * cfg.accel_omega)
    assert braking <= c[-1] + 1e-9


@settings(max_examples=200, **PROPERTY)
@given(fp_cases(n_max=(3, 5)))
def test_footprint_candidates_match_brute_force_and_best_is_chosen(case):
    out = case.plan(return_candidates=True)
    cands = out.candidates
    bf = fp_brute_force(case, cands.commands)
    ok = ~bf.knife
    np.testing.assert_array_equal(cands.feasible[ok], bf.feasible[ok])
    np.testing.assert_allclose(cands.min_clearance[ok], bf.min_clearance[ok], rtol=0, atol=1e-9)
    np.testing.assert_allclose(cands.critics[ok], bf.critics[ok], rtol=0, atol=1e-9)
    fe = cands.feasible
    np.testing.assert_allclose(cands.scores[fe & ok], bf.scores[fe & ok], rtol=0, atol=1e-9)
    if not fe.any():
        assert out.recovery
        return
    j = chosen_index(out)
    assert (cands.scores[:j] < cands.scores[j]).all()
    assert (cands.scores[j:] <= cands.scores[j]).all()
    assert bf.scores[j] >= bf.scores[fe & ok].max(initial=-math.inf) - 1e-9


def assert_fp_twins_agree(case):
    rust = case.plan("rust", return_candidates=True)
    py = case.plan("python", return_candidates=True)
    rc, pc = rust.candidates, py.candidates
    np.testing.assert_array_equal(rc.commands, pc.commands)
    knife = fp_brute_force(case, rc.commands).knife
    ok = ~knife
    np.testing.assert_array_equal(rc.feasible[ok], pc.feasible[ok])
    np.testing.assert_allclose(rc.min_clearance[ok], pc.min_clearance[ok], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rc.critics[ok], pc.critics[ok], rtol=0, atol=1e-9)
    both = rc.feasible & pc.feasible
    np.testing.assert_allclose(rc.scores[both], pc.scores[both], rtol=0, atol=1e-9)
    assert rust.recovery == py.recovery
    if rust.recovery:
        assert (rust.v, rust.omega) == (py.v, py.omega)
    elif (rust.v, rust.omega) != (py.v, py.omega):
        j = chosen_index(rust)
        best = pc.scores[pc.feasible].max()
        assert pc.feasible[j] and pc.scores[j] >= best - 1e-9, (pc.scores[j], best)
    return rust


@settings(max_examples=120, **PROPERTY)
@given(fp_cases(n_max=(3, 5), max_predict=1.5))
def test_footprint_rust_and_python_twins_agree(case):
    assert_fp_twins_agree(case)


def test_footprint_twins_agree_on_recoveries():
    seen = 0
    for seed in range(30):
        rng = np.random.default_rng(seed)
        fp = tn.Robot(
            footprint=ellipse_points(
                rng, int(rng.integers(3, 8)), 0.4, 0.25, rng.uniform(0, 7), jitter=0.3
            )
        ).footprint
        cfg = tn.DWAConfig(n_v=3, n_omega=5, safety_margin=0.05, robot=tn.Robot(footprint=fp))
        case = make_fp_case(cfg, seed, overlap=True)
        seen += assert_fp_twins_agree(case).recovery
    assert seen >= 10, seen


@pytest.mark.parametrize("backend", BACKENDS)
def test_footprint_recovery_backs_off_what_it_touches_and_gains_clearance(backend):
    # The rectangle's nose touches a post ahead (left or right of the centre line): the
    # recovery reverses, turns the way that gains footprint clearance (the half of the
    # front face that touches retreats: towards the post's side), and the clearance grows.
    for side in (-1.0, 1.0):
        robot = tn.Robot(footprint=FOOTPRINT)
        cfg = tn.DWAConfig(robot=robot, n_v=5, n_omega=7, safety_margin=0.05)
        world = tn.World([[0.7, side * 0.15, 0.12]], (-5, 5, -5, 5))
        state = np.array([0.0, 0.0, 0.0, 0.0, 0.0])
        planner = tn.DWAPlanner(cfg, backend=backend)
        model = tn.UnicycleModel(robot.tau_v, robot.tau_omega)
        clear = [world.footprint_distance(state[:3], FOOTPRINT)]
        assert clear[0] < cfg.safety_margin
        for _ in range(4):
            out = planner.plan(state, (4.0, 0.0), world)
            if not out.recovery:
                break
            assert out.v < 0.0 and np.sign(out.omega) == side, (out.v, out.omega)
            turned = state[:3] + [0.0, 0.0, 0.01 * np.sign(out.omega)]
            assert world.footprint_distance(turned, FOOTPRINT) > clear[-1]
            state = model.rollout(state, np.tile([out.v, out.omega], (5, 1)), cfg.dt)[-1]
            clear.append(world.footprint_distance(state[:3], FOOTPRINT))
        assert len(clear) >= 2 and (np.diff(clear) > 0).all(), clear


def test_footprint_is_passed_to_the_core_and_reported_back():
    robot = tn.Robot(footprint=FOOTPRINT)
    planner = tn.DWAPlanner(tn.DWAConfig(robot=robot))
    assert planner.core_values()["footprint"] == robot.footprint.ravel().tolist()
    assert tn.DWAPlanner(tn.DWAConfig()).core_values()["footprint"] is None
    values = tn.DWAConfig().core_values(tn.Robot())
    for bad, words in (
        ([0.1, 0.2, 0.3], "even count"),
        ([0.0, 0.0, 1.0, 0.0], "footprint has 2 vertices"),
        ([0, 0, 1, 0, 1, 1, 0, 1, 0.5, 0.5], "not convex"),
        ("square", "footprint"),
        ([0.0, 0.0, 1.0, math.nan, 1.0, 1.0], "footprint vertex 1 y"),
    ):
        expect_invalid(words, tn._core.DwaPlanner, {**values, "footprint": bad})


def test_footprint_changes_the_decision_where_the_disk_would_not():
    # A long robot facing a gap narrower than its circumscribed diameter but wider than its
    # width: the disk of radius robot.radius cannot move without touching, the footprint can.
    robot = tn.Robot(footprint=FOOTPRINT)
    walls = [[0.9, 0.3, 3.0, 0.3], [0.9, -0.3, 3.0, -0.3]]
    world = tn.World(None, (-5, 5, -5, 5), walls=walls)
    state = [0.4, 0.0, 0.0, 0.3, 0.0]
    disk = tn.DWAPlanner(tn.DWAConfig(robot_radius=robot.radius)).plan(state, (4.0, 0.0), world)
    assert disk.recovery
    out = tn.DWAPlanner(tn.DWAConfig(robot=robot)).plan(state, (4.0, 0.0), world)
    assert not out.recovery and out.v > 0.0
