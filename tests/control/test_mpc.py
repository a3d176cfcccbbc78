"""tn.MPCController: the SLSQP refinement of DWA commands.

Checked against an independent NumPy oracle of the documented cost (rollouts with
tn.UnicycleModel, brute-force clearances), central finite differences of the analytic
gradients and constraint Jacobians, closed-loop runs behind tn.DWAPlanner on random worlds
(never worse than DWA, bounds and rate limits kept), a grid search (converges to the
optimum), and the warm start, fallback, smoothing and validation rules of the module docs.
"""

from __future__ import annotations

import functools
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import trinav as tn
import trinav.control.mpc as mpc_module
from trinav.control.mpc import MPCProblem

PI = math.pi
OFFICE = Path(__file__).resolve().parents[2] / "scenarios" / "maps" / "office.yaml"
PROPERTY = {
    "deadline": None,
    "derandomize": True,
    "suppress_health_check": [HealthCheck.too_slow],
}
TOL = 1e-9  # the feasibility tolerance of the module docs
# Besides the defaults (where dt / tau_v = 1 - dt / tau_v and dt / tau_omega = 1, which hide
# mistakes in the lag sensitivities), slower and faster lags, other weights and ranges.
CONFIGS = {
    "default": {},
    "lags": {
        "tau_v": 0.35,
        "tau_omega": 0.07,
        "w_head": 1.0,
        "w_w": 0.5,
        "w_dw": 1.0,
        "obstacle_range": 0.6,
        "eps": 3e-3,
    },
}


ROBOT_KEYS = {
    "robot_radius": "radius",
    "v_min": "v_min",
    "v_max": "v_max",
    "omega_max": "omega_max",
    "tau_v": "tau_v",
    "tau_omega": "tau_omega",
}


#: Exit modes of an accepted solve, per solver (module docs of trinav.control.mpc).
ACCEPTED = {
    tn.MPCSolver.SCIPY: (0,),
    tn.MPCSolver.CORE: mpc_module._CORE_ACCEPTED,
    tn.MPCSolver.SQP: mpc_module._CORE_ACCEPTED,
}
#: The SciPy solver, for the tests that replace its minimize.
SCIPY = tn.MPCConfig(solver="scipy")


def mpc_config(**kw):
    """An MPCConfig from tuning and robot keywords alike: the robot's go to its Robot; the
    rate limits dv_max and dw_max become its accelerations (limit / period)."""
    robot = {ROBOT_KEYS[k]: kw.pop(k) for k in list(kw) if k in ROBOT_KEYS}
    period = kw.get("period", 0.1)
    for limit, accel in (("dv_max", "accel_v"), ("dw_max", "accel_omega")):
        if limit in kw:
            robot[accel] = kw.pop(limit) / period
    if robot:
        kw["robot"] = tn.Robot(max_wheel_speed=50.0, **robot)
    return tn.MPCConfig(**kw)


# --- an independent oracle of the documented cost --------------------------------------------


def clearances(p, circles, bounds, radius):
    """Robot-disk clearance to every circle and to the four walls (brute force)."""
    xmin, xmax, ymin, ymax = bounds
    d = [math.hypot(p[0] - cx, p[1] - cy) - r - radius for cx, cy, r in circles]
    d += [p[0] - xmin - radius, xmax - p[0] - radius, p[1] - ymin - radius, ymax - p[1] - radius]
    return d


def segment_distances(p, a, b):
    """Distances from p to the segments a[i]-b[i], by projection."""
    d = b - a
    l2 = np.sum(d * d, axis=1)
    t = np.clip(np.sum((p - a) * d, axis=1) / np.where(l2 > 0, l2, 1.0), 0.0, 1.0)
    return np.hypot(*(p - a - t[:, None] * d).T)


def box_verts(b):
    x0, x1, y0, y1 = b
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


@functools.lru_cache(maxsize=16)
def shape_table(world):
    """The polygons and boxes (as polygons) of `world`, in its numbering order, as one table
    of edges (ends, outward unit normal, offset; polygon j's edges from ``first[j]``), and
    its walls."""
    polys = [np.asarray(v, float) for v in world.polygons]
    polys += [box_verts(b) for b in world.boxes]
    a, b, n, c, first = [], [], [], [], []
    for v in polys:
        e = np.roll(v, -1, axis=0) - v
        area = float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
        normal = np.column_stack([e[:, 1], -e[:, 0]]) * (1.0 if area > 0 else -1.0)
        normal /= np.hypot(*normal.T)[:, None]
        first.append(sum(len(x) for x in a))
        a.append(v)
        b.append(np.roll(v, -1, axis=0))
        n.append(normal)
        c.append(np.sum(normal * v, axis=1))
    cat = lambda xs, w: np.concatenate(xs) if xs else np.zeros((0, w))  # noqa: E731
    walls = np.asarray(world.walls, float).reshape(-1, 4)
    return {
        "a": cat(a, 2),
        "b": cat(b, 2),
        "n": cat(n, 2),
        "c": np.concatenate(c) if c else np.zeros(0),
        "first": np.array(first, dtype=int),
        "walls": walls,
    }


def polygon_lines(p, tab):
    """``(edge-line values n . p - c, per-polygon start indices)``."""
    return tab["n"] @ p - tab["c"], tab["first"]


def shape_distances(p, world):
    """Signed distance of p to every polygon, box and wall, in the World's order (brute
    force): a polygon's is its largest edge-line value when p is on the inner side of every
    edge line, else its nearest edge segment; a wall's is its segment distance."""
    p = np.asarray(p, float)[:2]
    tab = shape_table(world)
    out = []
    if len(tab["first"]):
        lines, first = polygon_lines(p, tab)
        inside = np.maximum.reduceat(lines, first)
        nearest = np.minimum.reduceat(segment_distances(p, tab["a"], tab["b"]), first)
        out = np.where(inside <= 0, inside, nearest).tolist()
    w = tab["walls"]
    return out + segment_distances(p, w[:, :2], w[:, 2:]).tolist()


def kink_margin(p, world, delta):
    """How far p is from the points where the nearest-shape distance has no gradient (a
    tie between two shapes, a medial axis inside a polygon, a shape's boundary, a wall),
    or `delta` when farther: the finite differences of a test are valid when it is above
    their step."""
    p = np.asarray(p, float)[:2]
    ds = shape_distances(p, world)
    order = np.argsort(ds, kind="stable")
    best = ds[order[0]]
    margin = min(delta, abs(best))
    if len(ds) > 1:
        margin = min(margin, ds[order[1]] - best)
    tab = shape_table(world)
    j = int(order[0])
    if j < len(tab["first"]) and best < 0:  # inside a polygon or box
        lines, first = polygon_lines(p, tab)
        stop = first[j + 1] if j + 1 < len(first) else len(lines)
        top = np.sort(lines[first[j] : stop])[::-1]
        margin = min(margin, top[0] - top[1])
    return margin


def oracle_cost(cfg, state, traj, v_dwa, omega_dwa, previous, world, commands):
    """The cost of the module docs, written from the formulas."""
    commands = np.asarray(commands, float)
    n = cfg.horizon
    pred = tn.UnicycleModel(cfg.tau_v, cfg.tau_omega).rollout(state, commands, cfg.dt)
    eps = cfg.eps
    total = 0.0
    for k in range(n):
        p, ref = pred[k + 1], traj[k + 1]
        e = math.hypot(p[0] - ref[0], p[1] - ref[1])
        total += cfg.w_pos * (math.sqrt(e * e + eps * eps) - eps)
        a = tn.wrap_angle(p[2] - ref[2])
        total += cfg.w_head * (math.sqrt(a * a + eps * eps) - eps)
        clear = clearances(p, world.circles, world.bounds, cfg.robot_radius)
        shapes = shape_distances(p, world)
        if shapes:  # the nearest polygon, box or wall
            clear.append(min(shapes) - cfg.robot_radius)
        for d in clear:
            total += cfg.w_obs * max(0.0, 1.0 - d / cfg.obstacle_range) ** 2
    prev = np.asarray(previous, float)
    for k in range(n):
        du = commands[k] - prev
        total += cfg.w_dv * du[0] ** 2 + cfg.w_dw * du[1] ** 2
        total += (
            cfg.w_v * (commands[k, 0] - v_dwa) ** 2 + cfg.w_w * (commands[k, 1] - omega_dwa) ** 2
        )
        prev = commands[k]
    return total


def feasible(cfg, commands, previous, tol=TOL):
    """Bounds and rate limits, checked directly."""
    c = np.asarray(commands, float)
    du = np.diff(np.vstack([previous, c]), axis=0)
    return bool(
        (c[:, 0] >= cfg.v_min - tol).all()
        and (c[:, 0] <= cfg.v_max + tol).all()
        and (np.abs(c[:, 1]) <= cfg.omega_max + tol).all()
        and (np.abs(du[:, 0]) <= cfg.dv_max + tol).all()
        and (np.abs(du[:, 1]) <= cfg.dw_max + tol).all()
    )


# --- random cases ------------------------------------------------------------------------------


def random_case(rng, cfg, *, obstacles=True, walls=False):
    """A state, a DWA-like reference (rollout of a random command, plus noise so that the
    tracking errors are not zero), a DWA command, a previous command and a world whose
    obstacles (when asked) sit within obstacle range of the robot's path."""
    theta = rng.uniform(-PI, PI)
    state = np.array([1.0, 2.0, theta, rng.uniform(-0.2, 0.8), rng.uniform(-1.2, 1.2)])
    v_dwa, omega_dwa = rng.uniform(-0.2, 0.8), rng.uniform(-1.2, 1.2)
    model = tn.UnicycleModel(cfg.tau_v, cfg.tau_omega)
    traj = model.rollout(state, np.tile([v_dwa, omega_dwa], (cfg.horizon + 3, 1)), cfg.dt)
    traj[1:, :2] += rng.normal(0, 0.02, (len(traj) - 1, 2))
    traj[1:, 2] = [tn.wrap_angle(t) for t in traj[1:, 2] + rng.normal(0, 0.1, len(traj) - 1)]
    previous = (rng.uniform(-0.2, 0.8), rng.uniform(-1.2, 1.2))
    circles = np.zeros((0, 3))
    if obstacles:
        # Circles whose surface is 0.05 .. 0.3 m beyond the robot disk from the start.
        ang = rng.uniform(-PI, PI, 4)
        r = rng.uniform(0.1, 0.5, 4)
        dist = cfg.robot_radius + r + rng.uniform(0.05, 0.3, 4)
        circles = np.column_stack([1.0 + dist * np.cos(ang), 2.0 + dist * np.sin(ang), r])
    bounds = (0.5, 4.0, 1.6, 5.0) if walls else (-20.0, 20.0, -20.0, 20.0)
    return state, traj, v_dwa, omega_dwa, previous, tn.World(circles, bounds)


def random_z(rng, cfg):
    n = cfg.horizon
    return np.concatenate(
        [rng.uniform(cfg.v_min, cfg.v_max, n), rng.uniform(-cfg.omega_max, cfg.omega_max, n)]
    )


def central_diff(f, z, h=1e-6):
    out = []
    for i in range(len(z)):
        e = np.zeros_like(z)
        e[i] = h
        out.append((np.asarray(f(z + e)) - np.asarray(f(z - e))) / (2 * h))
    return np.array(out)


def problem(cfg, case, **kw) -> MPCProblem:
    state, traj, vd, wd, prev, world = case
    return tn.MPCController(cfg).problem(state, traj, vd, wd, world, previous=prev, **kw)


def forest(seed, n=30):
    """Random circles (r 0.2 .. 0.6 m) in [-1, 12]^2, none within 1 m of the start (0, 0)
    or the goal (10, 10)."""
    rng = np.random.default_rng(seed)
    circles = []
    while len(circles) < n:
        x, y = rng.uniform(-1, 12, 2)
        if math.hypot(x, y) > 1.0 and math.hypot(x - 10, y - 10) > 1.0:
            circles.append((x, y, rng.uniform(0.2, 0.6)))
    return tn.World(np.array(circles), bounds=(-3, 14, -3, 14))


# --- the cost and its gradient -----------------------------------------------------------------


@pytest.mark.parametrize("horizon", [1, 2, 3, 5, 8])
@pytest.mark.parametrize("scene", ["open", "obstacles", "walls"])
@pytest.mark.parametrize("variant", CONFIGS)
def test_cost_matches_the_documented_formula(horizon, scene, variant):
    cfg = mpc_config(horizon=horizon, **CONFIGS[variant])
    rng = np.random.default_rng(horizon * 7 + len(scene))
    for _ in range(20):
        case = random_case(rng, cfg, obstacles=scene != "open", walls=scene == "walls")
        p = problem(cfg, case)
        z = random_z(rng, cfg)
        want = oracle_cost(cfg, *case[:5], case[5], p.commands(z))
        assert p.cost(z) == pytest.approx(want, rel=1e-12, abs=1e-14)
        assert sum(p.terms(z).values()) == pytest.approx(want, rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("horizon", [1, 2, 3, 5, 8, 20])
@pytest.mark.parametrize("scene", ["open", "obstacles", "walls"])
@pytest.mark.parametrize("variant", CONFIGS)
def test_gradient_matches_central_differences(horizon, scene, variant):
    cfg = mpc_config(horizon=horizon, **CONFIGS[variant])
    rng = np.random.default_rng(100 + horizon + len(scene))
    active = 0
    for _ in range(25):
        case = random_case(rng, cfg, obstacles=scene != "open", walls=scene == "walls")
        p = problem(cfg, case)
        z = random_z(rng, cfg)
        active += p.terms(z)["obstacle"] > 0
        for fun in (p.cost_grad, p.cost_grad_vector):
            f, g = fun(z)
            fd = central_diff(lambda q, fun=fun: fun(q)[0], z)
            np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7 * (1 + np.abs(g).max()))
            assert f == pytest.approx(p.cost(z), rel=1e-12, abs=1e-15)
    if scene != "open":
        assert active >= 10, "the obstacle term should be active in most cases"


@pytest.mark.parametrize("horizon", [1, 2, 3, 8, 16])
@pytest.mark.parametrize("variant", CONFIGS)
def test_scalar_and_vector_evaluators_agree(horizon, variant):
    cfg = mpc_config(horizon=horizon, **CONFIGS[variant])
    rng = np.random.default_rng(5)
    for _ in range(50):
        p = problem(cfg, random_case(rng, cfg, walls=True))
        z = random_z(rng, cfg)
        (f1, g1), (f2, g2) = p.cost_grad(z), p.cost_grad_vector(z)
        assert f1 == pytest.approx(f2, rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(g1, g2, rtol=1e-10, atol=1e-13)


def test_heading_error_is_wrapped():
    """A reference heading just across +-pi from the prediction is a small error."""
    cfg = mpc_config(horizon=1, w_pos=0, w_obs=0, w_dv=0, w_dw=0, w_v=0, w_w=0, w_head=1)
    state = np.array([0.0, 0.0, PI - 0.01, 0.0, 0.0])
    traj = np.zeros((2, 5))
    traj[1, 2] = -PI + 0.01  # 0.02 rad ahead once wrapped
    p = tn.MPCController(cfg).problem(state, traj, 0.0, 0.0, tn.World())
    f, g = p.cost_grad(np.array([0.0, 0.0]))
    assert f == pytest.approx(math.sqrt(0.02**2 + cfg.eps**2) - cfg.eps, rel=1e-9)
    assert g[1] < 0  # turning left (towards +pi and across it) is the short way
    np.testing.assert_allclose(g, central_diff(lambda q: p.cost_grad(q)[0], np.zeros(2)))


@pytest.mark.parametrize("horizon", [1, 2, 5])
@pytest.mark.parametrize("variant", CONFIGS)
def test_sensitivities_match_the_model_and_finite_differences(horizon, variant):
    cfg = mpc_config(horizon=horizon, **CONFIGS[variant])
    rng = np.random.default_rng(11)
    model = tn.UnicycleModel(cfg.tau_v, cfg.tau_omega)
    for _ in range(10):
        case = random_case(rng, cfg)
        p = problem(cfg, case)
        z = random_z(rng, cfg)
        states, jac = p.sensitivities(z)
        want = model.rollout(case[0], p.commands(z), cfg.dt)[1:]
        np.testing.assert_allclose(states[:, [0, 1, 3, 4]], want[:, [0, 1, 3, 4]], atol=1e-12)
        gap = np.abs((states[:, 2] - want[:, 2] + PI) % (2 * PI) - PI)
        assert gap.max() < 1e-12
        fd = central_diff(lambda q, p=p: p.sensitivities(q)[0], z)  # (2N, N, 5)
        np.testing.assert_allclose(jac, np.moveaxis(fd, 0, -1), rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("horizon", [2, 5])
def test_obstacle_cutoff_does_not_change_the_cost(horizon):
    cfg = mpc_config(horizon=horizon)
    rng = np.random.default_rng(3)
    world = forest(0, n=200)
    kept = dropped = 0
    for _ in range(40):
        state = np.array(
            [*rng.uniform(0, 11, 2), rng.uniform(-PI, PI), *rng.uniform(-0.2, 0.8, 1), 0]
        )
        traj = tn.UnicycleModel().rollout(state, np.tile([0.5, 0.3], (6, 1)), cfg.dt)
        ctl = tn.MPCController(cfg)
        fast = ctl.problem(state, traj, 0.5, 0.3, world)
        full = ctl.problem(state, traj, 0.5, 0.3, world, cutoff=False)
        kept += len(fast.circles)
        dropped += len(world) - len(fast.circles)
        for _ in range(5):
            z = random_z(rng, cfg)
            (f1, g1), (f2, g2) = fast.cost_grad(z), full.cost_grad(z)
            assert f1 == pytest.approx(f2, rel=1e-13, abs=1e-15)
            np.testing.assert_allclose(g1, g2, rtol=1e-12, atol=1e-15)
    assert kept > 0 and dropped > 10 * kept


# --- polygons, boxes and walls: the shape term -------------------------------------------------

SHAPE_KINDS = ["polygon", "box", "wall", "mixed", "map"]


def convex_polygon(rng, centre, size):
    """A random convex polygon: 3 to 7 points at increasing angles on a turned ellipse."""
    k = int(rng.integers(3, 8))
    ang = (np.arange(k) + 0.8 * rng.random(k)) * 2 * PI / k
    if rng.random() < 0.5:
        ang = ang[::-1]  # clockwise: the World accepts either orientation
    e = np.column_stack([size * np.cos(ang), size * rng.uniform(0.3, 1.0) * np.sin(ang)])
    rot = rng.uniform(-PI, PI)
    c, s_ = math.cos(rot), math.sin(rot)
    return e @ np.array([[c, -s_], [s_, c]]).T + centre


def shape_world(rng, cfg, kind, start=(1.0, 2.0), walls=False):
    """A World of `kind` shapes whose surface is 0.05 .. 0.3 m beyond the robot disk at
    `start` (some of them closer along the way); "mixed" adds circles, "map" is the boxes
    of a random grid map around the start."""
    sx, sy = start
    bounds = (0.5, 4.0, 1.6, 5.0) if walls else (-20.0, 20.0, -20.0, 20.0)
    rr = cfg.robot_radius
    polygons, boxes, segs, circles = [], [], [], []
    kinds = ["polygon", "box", "wall"] if kind == "mixed" else [kind] * 3
    if kind == "map":
        occ = rng.random((40, 40)) < 0.08
        occ[17:23, 17:23] = False  # the start's cell and its neighbours
        return tn.World.from_occupancy(occ, 0.1, (sx - 2.0, sy - 2.0))
    for k in kinds:
        a = rng.uniform(-PI, PI)
        gap = rr + rng.uniform(0.05, 0.3)
        u = np.array([math.cos(a), math.sin(a)])
        size = rng.uniform(0.1, 0.5)
        if k == "polygon":
            poly = convex_polygon(rng, np.array(start) + (gap + size) * u, size)
            polygons.append(poly)
        elif k == "box":
            cx, cy = np.array(start) + (gap + size) * u
            boxes.append([cx - size, cx + size, cy - size * 0.6, cy + size * 0.6])
        else:
            q = np.array(start) + gap * u
            t = np.array([-u[1], u[0]]) * rng.uniform(0.1, 1.0)
            t = t + u * rng.uniform(-0.3, 0.3)
            segs.append([*(q - t * rng.uniform(0.2, 1.0)), *(q + t * rng.uniform(0.2, 1.0))])
    if kind == "mixed":
        ang = rng.uniform(-PI, PI, 2)
        r = rng.uniform(0.1, 0.4, 2)
        dist = rr + r + rng.uniform(0.05, 0.3, 2)
        circles = np.column_stack([sx + dist * np.cos(ang), sy + dist * np.sin(ang), r])
    return tn.World(circles, bounds, polygons=polygons, boxes=boxes, walls=segs)


def shape_case(rng, cfg, kind, walls=False):
    """random_case with the World of `kind` shapes around the start."""
    case = random_case(rng, cfg, obstacles=False)
    return (*case[:5], shape_world(rng, cfg, kind, walls=walls))


@pytest.mark.parametrize("horizon", [1, 2, 5, 8, 20])
@pytest.mark.parametrize("kind", SHAPE_KINDS)
@pytest.mark.parametrize("variant", CONFIGS)
def test_shape_term_matches_the_brute_force(horizon, kind, variant):
    cfg = mpc_config(horizon=horizon, **CONFIGS[variant])
    rng = np.random.default_rng(horizon * 13 + len(kind))
    active = 0
    for i in range(12):
        case = shape_case(rng, cfg, kind, walls=i % 3 == 0)
        p = problem(cfg, case)
        z = random_z(rng, cfg)
        want = oracle_cost(cfg, *case[:5], case[5], p.commands(z))
        for fun in (p.cost_grad, p.cost_grad_vector):
            assert fun(z)[0] == pytest.approx(want, rel=1e-12, abs=1e-14)
        assert sum(p.terms(z).values()) == pytest.approx(want, rel=1e-12, abs=1e-14)
        # The shape term alone: the cost beside the same problem without the shapes.
        bare = tn.World(case[5].circles, case[5].bounds)
        alone = oracle_cost(cfg, *case[:5], case[5], p.commands(z)) - oracle_cost(
            cfg, *case[:5], bare, p.commands(z)
        )
        active += alone > 0
    assert active >= 6, "the shape term should be active in most cases"


@settings(max_examples=80, **PROPERTY)
@given(
    seed=st.integers(0, 2**31 - 1),
    horizon=st.sampled_from([1, 2, 3, 5, 8, 20]),
    kind=st.sampled_from(SHAPE_KINDS),
    variant=st.sampled_from(sorted(CONFIGS)),
)
def test_shape_gradient_matches_central_differences(seed, horizon, kind, variant):
    cfg = mpc_config(horizon=horizon, **CONFIGS[variant])
    rng = np.random.default_rng(seed)
    case = shape_case(rng, cfg, kind, walls=seed % 4 == 0)
    p = problem(cfg, case)
    z = random_z(rng, cfg)
    # Away from the points where the nearest-shape distance has no gradient (measure zero,
    # documented) by more than the differences reach.
    positions = p.sensitivities(z)[0][:, :2]
    assume(min(kink_margin(q, case[5], 1e-4) for q in positions) >= 1e-4)
    for fun in (p.cost_grad, p.cost_grad_vector):
        f, g = fun(z)
        fd = central_diff(lambda q, fun=fun: fun(q)[0], z)
        np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7 * (1 + np.abs(g).max()))
    (f1, g1), (f2, g2) = p.cost_grad(z), p.cost_grad_vector(z)
    assert f1 == pytest.approx(f2, rel=1e-12, abs=1e-15)
    np.testing.assert_allclose(g1, g2, rtol=1e-10, atol=1e-13)


def office_world():
    m = tn.load_map(OFFICE)
    return tn.World.from_occupancy(m.occupied, m.resolution, m.origin)


def polygon_field(seed, n=40):
    """Random turned rectangles and convex polygons and a few walls over [0, 12]^2."""
    rng = np.random.default_rng(seed)
    polygons = [convex_polygon(rng, rng.uniform(0, 12, 2), rng.uniform(0.2, 0.7)) for _ in range(n)]
    polygons += [
        tn.box_polygon(rng.uniform(0, 12, 2), rng.uniform(0.3, 1.2, 2), rng.uniform(-PI, PI))
        for _ in range(n // 2)
    ]
    a = rng.uniform(0, 12, (6, 2))
    walls = np.column_stack([a, a + rng.uniform(-2, 2, (6, 2))])
    return tn.World(None, (-3, 15, -3, 15), polygons=polygons, walls=walls)


@pytest.mark.parametrize("horizon", [2, 20])
@pytest.mark.parametrize("world_name", ["office", "polygons"])
def test_shape_cutoff_changes_nothing(horizon, world_name):
    """The term dropped by the capped query at the start changes no bit of the cost."""
    cfg = mpc_config(horizon=horizon)
    world = office_world() if world_name == "office" else polygon_field(0)
    xmin, xmax, ymin, ymax = world.bounds
    rng = np.random.default_rng(3)
    kept = dropped = 0
    ctl = tn.MPCController(cfg)
    for _ in range(60):
        state = np.array(
            [rng.uniform(xmin, xmax), rng.uniform(ymin, ymax), rng.uniform(-PI, PI), 0.3, 0]
        )
        traj = tn.UnicycleModel().rollout(state, np.tile([0.5, 0.3], (horizon + 1, 1)), cfg.dt)
        fast = ctl.problem(state, traj, 0.5, 0.3, world)
        full = ctl.problem(state, traj, 0.5, 0.3, world, cutoff=False)
        assert full.shapes is world
        if fast.shapes is None:
            dropped += 1
            # Dropped only when no shape is within reach + range of the robot disk.
            reach = ctl._h.reach_v0 * 0.3 + ctl._h.reach_u
            clear = min(shape_distances(state, world)) - cfg.robot_radius
            assert clear >= reach + cfg.obstacle_range
        else:
            kept += 1
        for _ in range(5):
            z = random_z(rng, cfg)
            for a, b in (
                (fast.cost_grad, full.cost_grad),
                (fast.cost_grad_vector, full.cost_grad_vector),
            ):
                (f1, g1), (f2, g2) = a(z), b(z)
                assert f1 == f2
                np.testing.assert_array_equal(g1, g2)
    # The office map has walls within reach nearly everywhere.
    assert kept >= 5 and (dropped >= 5 or world_name == "office")


@pytest.mark.parametrize("horizon", [1, 2, 8, 20])
def test_circle_only_cost_is_unchanged_bit_for_bit(horizon):
    """Shapes out of reach leave the cost of a circle world bit for bit as it is, with or
    without the cutoff (a capped distance adds nothing), in both evaluators."""
    cfg = mpc_config(horizon=horizon)
    rng = np.random.default_rng(17)
    for i in range(20):
        case = random_case(rng, cfg, walls=i % 2 == 0)
        world = case[5]
        far = tn.World(
            world.circles,
            world.bounds,
            polygons=[convex_polygon(rng, np.array([3.9, 4.9]), 0.05)],
            boxes=[[3.8, 3.95, 1.65, 1.7]],
            walls=[[0.55, 4.9, 0.6, 4.95]],
        )
        assert min(shape_distances(case[0], far)) > 2.0  # beyond the reach of any command
        plain = problem(cfg, case)
        for cutoff in (True, False):
            other = problem(cfg, (*case[:5], far), cutoff=cutoff)
            assert (other.shapes is None) is cutoff
            for _ in range(5):
                z = random_z(rng, cfg)
                for name in ("cost_grad", "cost_grad_vector"):
                    (f1, g1), (f2, g2) = getattr(plain, name)(z), getattr(other, name)(z)
                    assert f1 == f2
                    np.testing.assert_array_equal(g1, g2)


@settings(max_examples=40, **PROPERTY)
@given(seed=st.integers(0, 2**31 - 1), horizon=st.sampled_from([1, 2, 2, 5]))
def test_never_worse_than_dwa_on_shape_worlds(seed, horizon):
    """Behind the DWA through polygons, a grid map's boxes and walls: the returned command
    never costs more than the DWA command (by the brute-force oracle), within the limits."""
    rng = np.random.default_rng(seed)
    if seed % 2:
        world, goal = polygon_field(seed), (12.0, 12.0)
        state = np.array([*rng.uniform(0, 9, 2), rng.uniform(-PI, PI), rng.uniform(0, 0.6), 0.0])
    else:
        world, goal = office_world(), (16.8, 12.0)
        state = np.array([2.3, 3.0, PI / 2, rng.uniform(0, 0.6), 0.0])
    cfg = mpc_config(horizon=horizon)
    dwa, mpc = tn.DWAPlanner(), tn.MPCController(cfg)
    model = tn.UnicycleModel()
    for _ in range(6):
        out = dwa.plan(state, goal, world)
        previous = mpc.previous_command or (state[3], state[4])
        res = mpc.solve(state, out.trajectory, out.v, out.omega, world)
        check_result(cfg, res, previous, out.v, out.omega, state)
        dwa_cmds = np.tile([out.v, out.omega], (horizon, 1))
        args = (cfg, state, out.trajectory, out.v, out.omega, previous, world)
        assert res.cost_before == pytest.approx(oracle_cost(*args, dwa_cmds), rel=1e-9, abs=1e-12)
        assert res.cost_after == pytest.approx(
            oracle_cost(*args, res.commands), rel=1e-9, abs=1e-12
        )
        state = model.step(state, (res.v, res.omega), 0.1)


def test_closed_loop_on_the_office_map_refines():
    """Along the office map's corridor the MPC converges, rarely falls back, and changes
    the DWA command where the shape term is active."""
    world = office_world()
    dwa, mpc = tn.DWAPlanner(), tn.MPCController(mpc_config())
    model = tn.UnicycleModel()
    state = np.array([2.3, 3.0, PI / 2, 0.0, 0.0])
    near = improved = 0
    for _ in range(120):
        out = dwa.plan(state, (16.8, 12.0), world)
        near += mpc.problem(state, out.trajectory, out.v, out.omega, world).shapes is not None
        res = mpc.solve(state, out.trajectory, out.v, out.omega, world)
        improved += res.cost_after < res.cost_before - 1e-9
        state = model.step(state, (res.v, res.omega), 0.1)
    assert mpc.fallbacks <= 2
    assert near > 60 and improved > 50


def test_shape_term_pushes_away():
    """With the reference grazing a box's corner, a heavy obstacle weight buys clearance;
    the same with the box as a polygon and as its four walls."""
    cfg = mpc_config(horizon=3, w_obs=20.0)
    state = np.array([0.0, 0.0, 0.0, 0.5, 0.0])
    traj = tn.UnicycleModel().rollout(state, np.tile([0.5, 0.0], (5, 1)), 0.1)
    box = (0.15, 0.35, 0.35, 0.55)
    verts = box_verts(box)
    sides = np.column_stack([verts, np.roll(verts, -1, axis=0)])
    for world in (
        tn.World(None, (-5, 5, -5, 5), boxes=[box]),
        tn.World(None, (-5, 5, -5, 5), polygons=[verts]),
        tn.World(None, (-5, 5, -5, 5), walls=sides),
    ):
        res = tn.MPCController(cfg).solve(state, traj, 0.5, 0.0, world)
        assert res.success
        before = world.distance_disk(traj[1:4, :2], 0.3).min()
        after = world.distance_disk(res.predicted[1:, :2], 0.3).min()
        assert after > before + 1e-3
        assert res.omega < 0  # turning away (the box is on the left)


# --- constraints -------------------------------------------------------------------------------


@pytest.mark.parametrize("horizon", [1, 2, 5])
@pytest.mark.parametrize("variant", CONFIGS)
def test_constraints_and_their_jacobian(horizon, variant):
    cfg = mpc_config(horizon=horizon, **CONFIGS[variant])
    rng = np.random.default_rng(21)
    for _ in range(30):
        case = random_case(rng, cfg)
        p = problem(cfg, case)
        # Points around the feasible set: about half of them violate something.
        z = random_z(rng, cfg) * rng.uniform(0.9, 1.1)
        g = p.constraints(z)
        assert g.shape == (8 * horizon,)
        assert (g.min() >= -TOL) == feasible(cfg, p.commands(z), case[4])
        assert p.violation(z) == pytest.approx(max(0.0, -g.min()))
        fd = central_diff(p.constraints, z).T
        np.testing.assert_allclose(p.constraint_jacobian(z), fd, atol=1e-8)
        # What SLSQP gets: the same function of y, z = start + L y, and exact derivatives.
        start = p.dwa_z()
        fun_y, con, to_z = p.scaled(start)
        y = rng.normal(0, 0.1, 2 * horizon)
        np.testing.assert_allclose(con["fun"](y), p.constraints(to_z(y)), atol=1e-12)
        np.testing.assert_allclose(con["jac"](y), central_diff(con["fun"], y).T, atol=1e-8)
        f, gy = fun_y(y)
        assert f == pytest.approx(p.cost(to_z(y)), rel=1e-12)
        fd = central_diff(lambda q, fun_y=fun_y: fun_y(q)[0], y)
        np.testing.assert_allclose(gy, fd, rtol=1e-5, atol=1e-7 * (1 + np.abs(gy).max()))
        np.testing.assert_array_equal(to_z(np.zeros(2 * horizon)), start)


# --- closed loop behind the DWA ----------------------------------------------------------------


def check_result(cfg, res, previous, v_dwa, omega_dwa, state):
    n = cfg.horizon
    assert res.commands.shape == (n, 2) and res.predicted.shape == (n + 1, 5)
    assert res.start.shape == (n, 2)
    assert (res.v, res.omega) == (res.commands[0, 0], res.commands[0, 1])
    assert res.success is not res.fallback
    assert res.cost_after <= res.cost_before
    if res.fallback:
        np.testing.assert_array_equal(res.commands, np.tile([v_dwa, omega_dwa], (n, 1)))
        assert res.cost_after == res.cost_before
    else:
        # the SQP takes no step from a start that already meets its KKT test
        assert res.status in ACCEPTED[cfg.solver]
        assert res.iterations >= (cfg.solver is not tn.MPCSolver.SQP)
        assert feasible(cfg, res.commands, previous)
    model = tn.UnicycleModel(cfg.tau_v, cfg.tau_omega)
    np.testing.assert_allclose(
        res.predicted, model.rollout(state, res.commands, cfg.dt), atol=1e-12
    )


@settings(max_examples=60, **PROPERTY)
@given(seed=st.integers(0, 2**31 - 1), horizon=st.sampled_from([1, 2, 2, 4]))
def test_never_worse_than_dwa_and_within_limits(seed, horizon):
    rng = np.random.default_rng(seed)
    world = forest(seed, n=40)
    cfg = mpc_config(horizon=horizon)
    dwa, mpc = tn.DWAPlanner(), tn.MPCController(cfg)
    model = tn.UnicycleModel()
    state = np.array([*rng.uniform(0, 9, 2), rng.uniform(-PI, PI), rng.uniform(0, 0.6), 0.0])
    for _ in range(8):
        out = dwa.plan(state, (10.0, 10.0), world)
        previous = mpc.previous_command or (state[3], state[4])
        res = mpc.solve(state, out.trajectory, out.v, out.omega, world)
        check_result(cfg, res, previous, out.v, out.omega, state)
        # cost_before / cost_after are the documented cost of the DWA / returned commands.
        dwa_cmds = np.tile([out.v, out.omega], (horizon, 1))
        args = (cfg, state, out.trajectory, out.v, out.omega, previous, world)
        assert res.cost_before == pytest.approx(oracle_cost(*args, dwa_cmds), rel=1e-9, abs=1e-12)
        assert res.cost_after == pytest.approx(
            oracle_cost(*args, res.commands), rel=1e-9, abs=1e-12
        )
        state = model.step(state, (res.v, res.omega), 0.1)


@pytest.mark.parametrize("solver", list(tn.MPCSolver))
def test_closed_loop_converges_and_rarely_falls_back(solver):
    cfg = mpc_config(solver=solver)
    model = tn.UnicycleModel()
    iterations, improved = [], 0
    for seed in range(3):
        world = forest(seed)
        dwa, mpc = tn.DWAPlanner(), tn.MPCController(cfg)
        state = np.array([0.0, 0.0, PI / 4, 0.0, 0.0])
        for _ in range(100):
            out = dwa.plan(state, (10.0, 10.0), world)
            res = mpc.solve(state, out.trajectory, out.v, out.omega, world)
            assert res.success, res.message
            assert res.status in ACCEPTED[solver]
            iterations.append(res.iterations)
            improved += res.cost_after < res.cost_before - 1e-9
            state = model.step(state, (res.v, res.omega), 0.1)
        assert mpc.solves == 100 and mpc.fallbacks == 0
    # SciPy and the SQP count iterations, the core's SLSQP evaluations (module docs)
    per = 1 if solver is not tn.MPCSolver.CORE else mpc_module.CORE_EVALUATIONS_PER_ITERATION
    assert min(iterations) >= (solver is not tn.MPCSolver.SQP)
    assert np.median(iterations) <= 10 * per
    assert max(iterations) <= cfg.maxiter * per
    assert improved > 50  # the MPC does refine, not just echo the DWA command


@pytest.mark.parametrize("horizon", [1, 2])
def test_solution_is_the_optimum(horizon):
    """A grid search over the feasible commands finds nothing better (N = 1: a 2-D grid;
    N = 2: the solver's own solution perturbed on a 4-D grid)."""
    cfg = mpc_config(horizon=horizon)
    rng = np.random.default_rng(8)
    for _ in range(6):
        state, traj, vd, wd, prev, world = random_case(rng, cfg)
        prev = (
            float(np.clip(vd + rng.uniform(-0.15, 0.15), -0.2, 0.8)),
            wd + rng.uniform(-0.4, 0.4),
        )
        mpc = tn.MPCController(cfg)
        p = mpc.problem(state, traj, vd, wd, world, previous=prev)
        mpc._previous = prev  # the remembered previous command (what a loop would have set)
        res = mpc.solve(state, traj, vd, wd, world)
        assert res.success, res.message
        best = res.cost_after
        if horizon == 1:
            vs = np.linspace(
                max(cfg.v_min, prev[0] - cfg.dv_max), min(cfg.v_max, prev[0] + cfg.dv_max), 101
            )
            lo, hi = (
                max(-cfg.omega_max, prev[1] - cfg.dw_max),
                min(cfg.omega_max, prev[1] + cfg.dw_max),
            )
            ws = np.linspace(lo, hi, 101)
            grid = [np.array([v, w]) for v in vs for w in ws]
        else:
            z0 = p.to_z(res.commands)
            steps = np.linspace(-0.01, 0.01, 7)
            grid = [
                z0 + np.array(d) for d in np.stack(np.meshgrid(*[steps] * 4), -1).reshape(-1, 4)
            ]
        costs = [p.cost(z) for z in grid if p.violation(z) <= 0]
        assert min(costs) >= best - 1e-7


@pytest.mark.parametrize("horizon", [5, 10, 20])
def test_long_horizons_converge(horizon):
    world = forest(1)
    cfg = mpc_config(horizon=horizon)
    dwa, mpc = tn.DWAPlanner(), tn.MPCController(cfg)
    state = np.array([0.0, 0.0, PI / 4, 0.2, 0.0])
    out = dwa.plan(state, (10.0, 10.0), world)
    for _ in range(3):
        res = mpc.solve(state, out.trajectory, out.v, out.omega, world)
        assert res.success, res.message
        assert res.cost_after <= res.cost_before


def test_obstacle_term_pushes_away():
    """With the reference grazing a circle, a heavy obstacle weight buys clearance."""
    cfg = mpc_config(horizon=3, w_obs=20.0)
    state = np.array([0.0, 0.0, 0.0, 0.5, 0.0])
    traj = tn.UnicycleModel().rollout(state, np.tile([0.5, 0.0], (5, 1)), 0.1)
    world = tn.World(np.array([[0.15, 0.45, 0.1]]), bounds=(-5, 5, -5, 5))
    res = tn.MPCController(cfg).solve(state, traj, 0.5, 0.0, world)
    assert res.success
    before = world.distance_disk(traj[1:4, :2], 0.3).min()
    after = world.distance_disk(res.predicted[1:, :2], 0.3).min()
    assert after > before + 1e-3
    assert res.omega < 0  # turning away (the circle is on the left)


# --- warm start ---------------------------------------------------------------------------------


def jump_case():
    """At rest-free cruise (0.4 m/s straight), the DWA command jumps to (0.5, 0.3)."""
    state = np.array([0.0, 0.0, 0.0, 0.4, 0.0])
    traj = tn.UnicycleModel().rollout(state, np.tile([0.5, 0.3], (20, 1)), 0.1)
    return state, traj, 0.5, 0.3, tn.World()


def test_warm_start_is_the_shifted_solution():
    mpc = tn.MPCController(mpc_config(horizon=3))
    assert mpc.warm_start is None and mpc.previous_command is None
    state, traj, vd, wd, world = jump_case()
    first = mpc.solve(state, traj, vd, wd, world)
    assert first.start_kind == "dwa" and first.success
    assert mpc.previous_command == (first.v, first.omega)
    shifted = np.vstack([first.commands[1:], first.commands[-1:]])
    np.testing.assert_array_equal(mpc.warm_start, shifted)
    # Same inputs again: the DWA command (a jump from the previous command) costs more
    # than the shifted solution, which is feasible: the solve starts from it.
    second = mpc.solve(state, traj, vd, wd, world)
    assert second.start_kind == "warm"
    np.testing.assert_array_equal(second.start, shifted)
    assert second.success
    mpc.reset()
    assert mpc.warm_start is None and mpc.previous_command is None
    third = mpc.solve(state, traj, vd, wd, world)
    assert third.start_kind == "dwa"
    np.testing.assert_allclose(third.commands, first.commands, atol=1e-12)
    assert mpc.solves == 3  # reset keeps the counters


def test_warm_start_falls_back_to_dwa():
    state, traj, vd, wd, world = jump_case()
    mpc = tn.MPCController(mpc_config(horizon=2))
    mpc.solve(state, traj, vd, wd, world)
    # An infeasible previous solution (its shift leaves the rate limit of the new previous
    # command): the solve starts from the DWA command.
    mpc._solution = np.array([[0.4, 0.0], [0.8, 0.0]])
    mpc._previous = (0.4, 0.0)
    res = mpc.solve(state, traj, vd, wd, world)
    # The DWA command (0.5, 0.3) is just within the rate limits (0.1, 0.3) of (0.4, 0.0).
    assert res.start_kind == "dwa"
    np.testing.assert_array_equal(res.start, [[0.5, 0.3], [0.5, 0.3]])
    # When the DWA command cannot be reached within one period, the start is clamped.
    mpc.reset()
    mpc._previous = (0.0, 0.0)
    res = mpc.solve(state, traj, vd, wd, world)
    assert res.start_kind == "dwa_clamped"
    np.testing.assert_allclose(res.start, [[0.1, 0.3], [0.2, 0.3]])
    assert feasible(mpc.config, res.commands, (0.0, 0.0)) or res.fallback


def test_warm_start_loses_to_a_cheaper_dwa_command():
    """When the DWA command held is feasible and cheaper than the shifted solution, the
    solve starts from the DWA command."""
    state, traj, vd, wd, world = jump_case()
    mpc = tn.MPCController(mpc_config(horizon=2))
    mpc._previous = (0.5, 0.3)  # the DWA command is then free of smoothness cost
    mpc._solution = np.array([[0.5, 0.3], [0.45, 0.2]])  # shift (0.45, 0.2) x2: feasible
    res = mpc.solve(state, traj, vd, wd, world)
    assert res.start_kind == "dwa"
    assert res.success


# --- fallback ------------------------------------------------------------------------------------


def test_core_limit_ended_point_is_checked_like_any():
    """The core accepts a point its evaluation limit ended (module docs) only when it costs
    no more than the DWA command and keeps the limits."""
    state, traj, vd, wd, world = jump_case()
    for maxiter in (1, 2, 50):
        cfg = mpc_config(maxiter=maxiter, solver="core")
        res = tn.MPCController(cfg).solve(state, traj, vd, wd, world)
        assert res.evaluations <= mpc_module.CORE_EVALUATIONS_PER_ITERATION * maxiter
        assert res.cost_after <= res.cost_before
        if res.success:
            assert res.status in mpc_module._CORE_ACCEPTED
            p = tn.MPCController(mpc_config()).problem(state, traj, vd, wd, world)
            assert p.violation(p.to_z(res.commands)) <= mpc_module.FEASIBILITY_TOL


def test_fallback_when_the_iteration_limit_hits():
    state, traj, vd, wd, world = jump_case()
    mpc = tn.MPCController(mpc_config(maxiter=1, solver="scipy"))
    res = mpc.solve(state, traj, vd, wd, world)
    assert not res.success and res.fallback
    assert (res.v, res.omega) == (vd, wd)
    np.testing.assert_array_equal(res.commands, [[vd, wd], [vd, wd]])
    assert res.status == 9 and res.message.startswith("fallback to DWA (solver failed)")
    assert res.cost_after == res.cost_before
    assert (mpc.solves, mpc.fallbacks) == (1, 1)
    assert mpc.warm_start is None and mpc.previous_command == (vd, wd)
    # The full iteration budget converges on the same input.
    ok = tn.MPCController(SCIPY).solve(state, traj, vd, wd, world)
    assert ok.success and ok.iterations > 1


def test_fallback_when_the_solver_raises(monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(mpc_module, "minimize", broken)
    state, traj, vd, wd, world = jump_case()
    mpc = tn.MPCController(SCIPY)
    res = mpc.solve(state, traj, vd, wd, world)
    assert res.fallback and not res.success and (res.v, res.omega) == (vd, wd)
    assert res.status == -1 and "RuntimeError: boom" in res.message
    assert math.isnan(res.solver_cost)
    assert (mpc.solves, mpc.fallbacks) == (1, 1)


def test_fallback_when_the_solution_costs_more(monkeypatch):
    real = mpc_module.minimize

    def worse(fun, x0, **kwargs):
        res = real(fun, x0, **kwargs)
        res.x = res.x + 5.0  # "converged", somewhere far worse (and infeasible)
        return res

    monkeypatch.setattr(mpc_module, "minimize", worse)
    state, traj, vd, wd, world = jump_case()
    mpc = tn.MPCController(SCIPY)
    res = mpc.solve(state, traj, vd, wd, world)
    assert res.fallback and (res.v, res.omega) == (vd, wd)
    assert "> DWA cost" in res.message and res.solver_cost > res.cost_before
    assert mpc.fallbacks == 1


def test_fallback_when_the_solution_breaks_a_limit(monkeypatch):
    real = mpc_module.minimize

    def unconstrained(fun, x0, **kwargs):
        kwargs.pop("constraints")
        return real(fun, x0, **kwargs)

    monkeypatch.setattr(mpc_module, "minimize", unconstrained)
    state, traj, vd, wd, world = jump_case()
    mpc = tn.MPCController(mpc_config(dv_max=0.01, dw_max=0.01, solver="scipy"))
    res = mpc.solve(state, traj, vd, wd, world)
    assert res.fallback and (res.v, res.omega) == (vd, wd)
    assert "constraint violation" in res.message
    assert res.solver_cost <= res.cost_before
    assert mpc.fallbacks == 1


# --- smoothing ----------------------------------------------------------------------------------


def run_jump(cfg):
    """Cruise at (0.4, 0) for five cycles, then the DWA command jumps to (0.5, 0.3)."""
    model = tn.UnicycleModel(cfg.tau_v, cfg.tau_omega)
    mpc = tn.MPCController(cfg)
    state = np.array([0.0, 0.0, 0.0, 0.4, 0.0])
    out = []
    for vd, wd in [(0.4, 0.0)] * 5 + [(0.5, 0.3)] * 15:
        traj = model.rollout(state, np.tile([vd, wd], (20, 1)), cfg.dt)
        res = mpc.solve(state, traj, vd, wd, tn.World())
        assert res.success, res.message
        out.append((res.v, res.omega))
        state = model.step(state, (res.v, res.omega), cfg.dt)
    return np.array(out)


@pytest.mark.parametrize("horizon", [1, 2, 5])
def test_smoothing_a_jump(horizon):
    u = run_jump(mpc_config(horizon=horizon))
    np.testing.assert_allclose(u[:5], [[0.4, 0.0]] * 5, atol=1e-9)
    step = np.abs(np.diff(u, axis=0))
    # The DWA command jumps by (0.1, 0.3) at once; the MPC command moves less per cycle ...
    assert step[4, 0] < 0.1 * 0.8 and step[4, 1] < 0.3 * 0.8
    assert (step[:, 0] < 0.1 * 0.8).all() and (step[:, 1] < 0.3 * 0.8).all()
    # ... and settles on the DWA command.
    np.testing.assert_allclose(u[-1], [0.5, 0.3], atol=0.03)


def test_without_smoothing_weights_the_jump_passes():
    u = run_jump(mpc_config(w_dv=0.0, w_dw=0.0))
    np.testing.assert_allclose(u[5], [0.5, 0.3], atol=1e-4)


# --- configuration and validation ---------------------------------------------------------------


def test_config_defaults_match_the_dwa():
    cfg, dwa = mpc_config(), tn.DWAConfig()
    assert cfg.horizon == 2 and cfg.dt == dwa.dt
    assert (cfg.v_min, cfg.v_max, cfg.omega_max) == (dwa.v_min, dwa.v_max, dwa.omega_max)
    assert cfg.dv_max == pytest.approx(dwa.accel_v * dwa.period)
    assert cfg.dw_max == pytest.approx(dwa.accel_omega * dwa.period)
    assert (cfg.tau_v, cfg.tau_omega, cfg.robot_radius) == (
        dwa.tau_v,
        dwa.tau_omega,
        dwa.robot_radius,
    )
    other = tn.MPCConfig.from_dwa(
        tn.DWAConfig(robot=tn.Robot(accel_v=2.0, radius=0.2), period=0.05, dt=0.05), horizon=4
    )
    assert other.dv_max == pytest.approx(0.1) and other.dw_max == pytest.approx(0.15)
    assert (other.robot_radius, other.dt, other.horizon) == (0.2, 0.05, 4)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"horizon": 0}, "horizon"),
        ({"horizon": 51}, "horizon"),
        ({"horizon": 2.0}, "horizon"),
        ({"horizon": True}, "horizon"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.1}, "dt"),
        ({"dt": 0.2}, "2 * min(tau_v, tau_omega)"),
        ({"tau_v": 0.0}, "tau_v"),
        ({"w_pos": -1.0}, "w_pos"),
        ({"w_obs": float("nan")}, "w_obs"),
        ({"w_dw": -0.1}, "w_dw"),
        ({"eps": 0.0}, "eps"),
        ({"eps": -1e-3}, "eps"),
        ({"v_min": 1.0}, "v_min"),
        ({"dv_max": 0.0}, "accel_v"),
        ({"omega_max": -1.0}, "omega_max"),
        ({"obstacle_range": 0.0}, "obstacle_range"),
        ({"maxiter": 0}, "maxiter"),
        ({"ftol": 0.0}, "ftol"),
        ({"kkt_tol": 0.0}, "kkt_tol"),
        ({"kkt_tol": float("nan")}, "kkt_tol"),
        ({"solver": "osqp"}, "solver"),
        ({"robot_radius": float("inf")}, "radius"),
        ({"period": 0.0}, "period"),
        ({"robot": "fast"}, "robot"),
    ],
)
def test_bad_config(kwargs, words):
    with pytest.raises(tn.InvalidInputError, match=re.escape(words)):
        mpc_config(**kwargs)


def test_bad_inputs():
    mpc = tn.MPCController()
    state, traj, vd, wd, world = jump_case()
    bad_state = state.copy()
    bad_state[2] = np.nan
    bad_traj = traj.copy()
    bad_traj[3, 1] = np.inf
    cases = [
        ((bad_state, traj, vd, wd, world), "state theta"),
        ((state[:4], traj, vd, wd, world), "state must have shape"),
        ((state, bad_traj, vd, wd, world), "trajectory y"),
        ((state, traj[:2], vd, wd, world), "at least horizon \\+ 1 = 3 rows"),
        ((state, traj[:, :4], vd, wd, world), "trajectory must have shape"),
        ((state, traj, np.nan, wd, world), "v_dwa"),
        ((state, traj, vd, "fast", world), "omega_dwa"),
        ((state, traj, vd, np.inf, world), "omega_dwa"),
        ((state, traj, vd, wd, None), "world"),
        (([0, 0, 0, 0, "x"], traj, vd, wd, world), "state"),
    ]
    for args, words in cases:
        with pytest.raises(tn.InvalidInputError, match=words):
            mpc.solve(*args)
    assert mpc.solves == 0
    with pytest.raises(tn.InvalidInputError, match="previous v"):
        mpc.problem(state, traj, vd, wd, world, previous=(np.nan, 0.0))
    with pytest.raises(tn.InvalidInputError, match="config"):
        tn.MPCController(tn.DWAConfig())  # type: ignore[arg-type]
    with pytest.raises(tn.InvalidInputError, match="dwa"):
        tn.MPCConfig.from_dwa(tn.MPCConfig())  # type: ignore[arg-type]
    # Lists and integer arrays are accepted like float arrays.
    res = mpc.solve(state.tolist(), traj.tolist(), 0.5, 0, world)
    assert res.success


def test_exports():
    for name in ("MPCConfig", "MPCController", "MPCResult"):
        assert name in tn.__all__ and getattr(tn, name) is getattr(mpc_module, name)


@pytest.mark.parametrize("solver", list(tn.MPCSolver))
def test_a_state_beyond_the_limits_has_a_feasible_start(solver):
    """v = 1.0 against v_max = 0.8: the previous command (the state's velocity) is taken at
    the limit, so the feasible set is never empty and SLSQP needs no more iterations than
    from within the limits (it used to spend 25 on an empty set, then fall back)."""
    world = tn.World(np.zeros((0, 3)), (-10.0, 10.0, -10.0, 10.0))
    mpc = tn.MPCController(tn.MPCConfig(solver=solver))
    model = tn.UnicycleModel()
    # SciPy and the SQP count iterations, the core's SLSQP evaluations (module docs)
    per = 1 if solver is not tn.MPCSolver.CORE else mpc_module.CORE_EVALUATIONS_PER_ITERATION
    for state in (
        [0.0, 0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 0.5, 2.5],
        [0.0, 0.0, 0.0, -0.9, -3.0],
    ):
        mpc.reset()
        traj = model.rollout(state, np.tile((0.7, 0.0), (20, 1)), 0.1)
        p = mpc.problem(state, traj, 0.7, 0.0, world)
        held = p.to_z(np.tile(p.previous, (p.horizon, 1)))
        assert p.violation(held) == 0.0  # the clamped previous command held is feasible
        res = mpc.solve(state, traj, 0.7, 0.0, world)
        assert res.success and not res.fallback, res.message
        assert res.iterations <= 10 * per
        assert p.config.v_min <= res.v <= p.config.v_max
