"""tn.DWAPlanner: the Dynamic Window Approach of ``trinav-core/src/dwa.rs``, checked against a
brute-force NumPy oracle written from its documented semantics (window, samples, rollouts
with the one kinematic model, polyline collision rule, braking rule, critics, selection,
recovery, lookahead), and between the Rust core and its pure-Python twin."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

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
        # round(predict_time / dt); the strategies keep the ratio away from half-integers.
        return max(int(math.floor(self.cfg.predict_time / self.cfg.dt + 0.5)), 1)

    @property
    def model(self) -> tn.UnicycleModel:
        return tn.UnicycleModel(self.cfg.tau_v, self.cfg.tau_omega)

    def plan(self, backend="rust", **kw):
        planner = tn.DWAPlanner(self.cfg, backend=backend)
        return planner.plan(self.state, self.goal, self.world, self.path, **kw)


@st.composite
def configs(draw, n_max=(11, 21), max_predict=3.0, **fixed):
    tau_v = draw(st.floats(0.08, 0.5))
    tau_omega = draw(st.floats(0.05, 0.4))
    dt = min(draw(st.floats(0.02, 0.2)), 1.9 * min(tau_v, tau_omega))
    predict_time = draw(st.floats(dt, max_predict))
    frac = (predict_time / dt) % 1.0
    # (predict_time / dt exactly at a half-integer: see the report; the twins round apart.)
    assume(abs(frac - 0.5) > 1e-6)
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
        lookahead=draw(st.floats(0.1, 2.0)),
        lookahead_gain=draw(st.floats(0.0, 1.5)),
        recovery_v=draw(st.floats(-0.4, -0.05)),
        recovery_omega=draw(st.floats(0.2, 1.5)),
        weights={name: draw(st.floats(0.0, 3.0)) for name in tn.CRITICS},
        tau_v=tau_v,
        tau_omega=tau_omega,
    )
    kw.update(fixed)
    return tn.DWAConfig(**kw)


def make_case(cfg, seed, *, path_mode="random", touching=0.08, outside_limits=False) -> Case:
    """A random forest of circles in random bounds, a start whose robot disk does not
    collide (sometimes just outside an obstacle, sometimes closer than the margin), a goal
    and optionally a global path."""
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
        np.linspace(w_lo, w_hi, cfg.n_omega)
        if cfg.n_omega > 1
        else np.array([0.5 * (w_lo + w_hi)])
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


def brute_force(case, commands) -> Brute:
    """Every candidate recomputed from the documented semantics: rollout with the one model,
    clearance by brute force, the chord rule (both ends of a chord of length l need
    margin + l / 2), braking at the end, the critics of the table and the weighted score."""
    cfg, s = case.cfg, case.state
    r, margin = cfg.robot_radius, cfg.safety_margin
    if case.path is None:
        lg, path_dir = np.asarray(case.goal, float), None
    else:
        d = cfg.lookahead + cfg.lookahead_gain * abs(s[3])
        lg, path_dir, _, _ = lookahead(case.path, s[:2], d)
    signed = np.array([SIGNS[n] * cfg.weights[n] for n in tn.CRITICS])
    model, steps = case.model, case.steps
    n = len(commands)
    out = Brute(
        np.zeros(n, bool), np.zeros(n, bool), np.zeros(n), np.zeros((n, 5)), np.zeros(n), lg
    )
    for k, u in enumerate(commands):
        traj = model.rollout(s, np.tile(u, (steps, 1)), cfg.dt)
        c = world_dist(case.circles, case.bounds, traj[:, :2]) - r
        chord = np.hypot(*np.diff(traj[:, :2], axis=0).T)
        need = np.concatenate([[margin], margin + 0.5 * chord])
        have = np.concatenate([[c[0]], np.minimum(c[:-1], c[1:])])
        bad = np.flatnonzero(have < need)
        hit = int(bad[0]) if len(bad) else None
        last = steps if hit is None else hit
        gaps = list(np.abs(have[: last + 1] - need[: last + 1]))
        end = traj[last]
        feasible = hit is None
        if feasible:
            braking = end[3] ** 2 / (2.0 * cfg.accel_v)
            gaps.append(abs(c[last] - braking))
            feasible = braking <= c[last]
        min_c = c[: last + 1].min()
        g = lg - end[:2]
        dist = float(np.hypot(*g))
        heading = math.cos(end[2] - math.atan2(g[1], g[0])) if dist > 0 else 1.0
        obstacle = 1.0 - np.clip(min_c, 0.0, cfg.obstacle_range) / cfg.obstacle_range
        path = 0.0 if path_dir is None else abs(wrap(end[2] - path_dir))
        critics = np.array([-dist, u[0], heading, obstacle, path])
        out.feasible[k] = feasible
        out.knife[k] = min(gaps) < KNIFE
        out.min_clearance[k] = min_c
        out.critics[k] = critics
        out.scores[k] = float(critics @ signed) if feasible else -math.inf
    return out


def chosen_index(out) -> int:
    """Index of the chosen candidate: the first feasible one with the chosen command."""
    cands = out.candidates
    hits = np.flatnonzero(
        cands.feasible & (cands.commands[:, 0] == out.v) & (cands.commands[:, 1] == out.omega)
    )
    assert len(hits), "the chosen command is not a feasible candidate"
    return int(hits[0])


# --- 1. safety with exact geometry -----------------------------------------------------------


@settings(max_examples=400, **PROPERTY)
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
    if out.recovery:
        assert out.score == -math.inf
        return
    need = cfg.robot_radius + cfg.safety_margin
    xy = out.trajectory[:, :2]
    c = world_dist(case.circles, case.bounds, xy)
    assert c.min() >= need - 1e-9, c.min() - need
    chord = np.hypot(*np.diff(xy, axis=0).T)
    ends = np.minimum(c[:-1], c[1:])
    assert (ends >= need + 0.5 * chord - 1e-9).all(), (ends - need - 0.5 * chord).min()
    # Every point of every chord, exactly.
    along = segment_clearance(case.circles, case.bounds, xy[:-1], xy[1:])
    assert (along >= need - 1e-9).all(), along.min() - need
    # And the robot could brake within the free space left at the end.
    end_v = out.trajectory[-1, 3]
    assert end_v**2 / (2.0 * cfg.accel_v) <= c[-1] - cfg.robot_radius + 1e-9
    assert math.isfinite(out.score)


# --- 2. the best-scoring feasible candidate, by brute force ----------------------------------


@settings(max_examples=300, **PROPERTY)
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
    # The argmax among the feasible, the first one on ties.
    assert (cands.scores[:j] < cands.scores[j]).all()
    assert (cands.scores[j:] <= cands.scores[j]).all()
    # ... also by the brute-force scores.
    assert bf.scores[j] >= bf.scores[fe & ok].max(initial=-math.inf) - 1e-9


def test_brute_force_on_a_hand_made_case():
    # One circle ahead-left of a robot moving forward: some candidates collide, some not.
    cfg = tn.DWAConfig(n_v=3, n_omega=5, predict_time=2.0, dt=0.1)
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
        # Only a near tie may be decided differently.
        j = chosen_index(rust)
        best = pc.scores[pc.feasible].max()
        assert pc.feasible[j] and pc.scores[j] >= best - 1e-9, (pc.scores[j], best)
    else:
        assert rust.score == pytest.approx(py.score, abs=1e-9)
    if (rust.v, rust.omega) == (py.v, py.omega):
        np.testing.assert_allclose(rust.trajectory, py.trajectory, rtol=0, atol=1e-9)
    return rust


@settings(max_examples=150, **PROPERTY)
@given(cases(n_max=(3, 5), max_predict=2.0, touching=0.3))
def test_rust_and_python_twins_agree(case):
    assert_twins_agree(case)


def test_twins_agree_on_recoveries():
    seen = 0
    for seed in range(40):
        cfg = tn.DWAConfig(n_v=3, n_omega=5, safety_margin=0.05)
        case = make_case(cfg, seed, touching=1.0)
        seen += assert_twins_agree(case).recovery
    assert seen >= 5, seen
