"""tn.scenarios: the reference scenario, the seeded generators (forest, corridor gap, U-trap,
suites) and their guarantees, and scenario files (YAML/JSON) with their validation."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.spatial import Delaunay

import trinav as tn
from trinav import scenarios as S

REPO_ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = REPO_ROOT / "scenarios"
EXPECTED_EXAMPLES = ("seed.yaml", "forest.yaml", "gap.yaml", "utrap.yaml")
RES = 0.25

seeds = st.integers(0, 2**32 - 1)
FAST = settings(max_examples=25, deadline=None)


def grid_for(sc, inflation):
    return tn.OccupancyGrid.from_world(sc.world, RES, inflation)


def assert_generator_invariants(sc, robot_radius=0.3, margin=S.DEFAULT_MARGIN):
    """The guarantees of every generator, checked with exact geometry and A*."""
    assert isinstance(sc, tn.Scenario)
    assert sc.robot_radius == robot_radius
    xmin, xmax, ymin, ymax = sc.world.bounds
    for x, y in (sc.start_xy, sc.goal):
        assert xmin <= x <= xmax and ymin <= y <= ymax
        # World.distance covers circles and walls.
        assert sc.world.distance((x, y)) >= robot_radius + margin
        # Independent brute force (circles only).
        c = sc.world.circles
        if len(c):
            assert (np.hypot(c[:, 0] - x, c[:, 1] - y) - c[:, 2]).min() >= robot_radius + margin
    # A path on the grid inflated by the robot radius, and by the navigator's default extra.
    for inflation in (robot_radius, robot_radius + 0.05):
        path = tn.astar(grid_for(sc, inflation), sc.start_xy, sc.goal)
        assert len(path) >= 2
    # The start heads at the goal.
    gx, gy = sc.goal
    sx, sy, theta = sc.start
    assert math.isclose(theta, math.atan2(gy - sy, gx - sx), abs_tol=1e-12)


# --- Scenario and seed() ----------------------------------------------------------------------


def test_seed_is_the_reference_scenario():
    sc = S.seed()
    assert sc.name == "seed"
    assert sc.start == (0.0, 0.0, math.pi / 2)
    assert sc.goal == (9.0, 10.0)
    assert sc.world.bounds == (-3.0, 20.0, -3.0, 14.0)
    assert len(sc.world) == 25
    np.testing.assert_array_equal(sc.world.circles, S.SEED_CIRCLES)
    assert sc.robot_radius is None
    assert tn.scenarios.seed(goal=(1.0, 2.0)).goal == (1.0, 2.0)
    assert S.seed(robot_radius=0.3).robot_radius == 0.3


def test_scenario_positional_api_and_validation():
    w = tn.World(None, (0, 5, 0, 5))
    sc = tn.Scenario(w, (1, 2, 0), (3, 4))
    assert sc.start == (1.0, 2.0, 0.0) and sc.goal == (3.0, 4.0) and sc.name == "scenario"
    assert sc.start_xy == (1.0, 2.0)
    with pytest.raises(tn.InvalidInputError, match="robot radius"):
        tn.Scenario(w, (1, 2, 0), (3, 4), robot_radius=-0.1)
    with pytest.raises(tn.InvalidInputError, match="start"):
        tn.Scenario(w, (1, 2), (3, 4))
    with pytest.raises(tn.InvalidInputError, match="goal"):
        tn.Scenario(w, (1, 2, 0), (3, math.nan))


def test_equality_is_by_value():
    a, b = S.seed(), S.seed()
    assert a == b and hash(a) == hash(b)
    assert a != S.seed(name="other")
    assert a != S.seed(goal=(9.0, 10.5))
    assert a != S.seed(start=(0.0, 0.0, 0.0))
    assert a != S.seed(robot_radius=0.3)
    assert a != S.seed(world=tn.World(S.SEED_CIRCLES[:-1], S.SEED_BOUNDS))
    moved = S.SEED_CIRCLES.copy()
    moved[3, 2] = np.nextafter(moved[3, 2], 1.0)
    assert a != S.seed(world=tn.World(moved, S.SEED_BOUNDS))
    assert a != S.seed(world=tn.World(S.SEED_CIRCLES, (-3.0, 20.0, -3.0, 14.5)))
    assert a != "seed"


def test_scenario_error_hierarchy():
    from trinav import errors

    assert tn.ScenarioError is errors.ScenarioError is S.ScenarioError
    assert issubclass(tn.ScenarioError, tn.InvalidInputError)
    assert issubclass(tn.ScenarioError, ValueError)
    assert "ScenarioError" in tn.__all__ and "ScenarioError" in errors.__all__


# --- generators: determinism ----------------------------------------------------------------

GENERATORS = {
    "forest": lambda s: S.random_forest(seed=s),
    "dense_forest": lambda s: S.random_forest(0.25, seed=s),
    "gap": lambda s: S.corridor_gap(seed=s),
    "utrap": lambda s: S.u_trap(seed=s),
}


@pytest.mark.parametrize("kind", sorted(GENERATORS))
@FAST
@given(a=seeds, b=seeds)
def test_generators_deterministic_and_seed_dependent(kind, a, b):
    make = GENERATORS[kind]
    sa = make(a)
    assert make(a) == sa
    np.testing.assert_array_equal(make(a).world.circles, sa.world.circles)
    assert f"seed{a}" in sa.name
    if a != b:
        sb = make(b)
        assert sa != sb
        assert sa.start != sb.start or not np.array_equal(sa.world.circles, sb.world.circles)


def test_retries_are_deterministic():
    """Some seeds need more than one attempt (a 1 m gap does not fit every grid alignment);
    their result is still a pure function of the seed."""
    retried = []
    for s in range(40):
        try:
            S.corridor_gap(1.0, seed=s, max_attempts=1)
        except tn.ScenarioError:
            retried.append(s)
    assert retried, "expected some seeds to need a retry"
    for s in retried[:5]:
        assert S.corridor_gap(1.0, seed=s) == S.corridor_gap(1.0, seed=s)
        assert_generator_invariants(S.corridor_gap(1.0, seed=s))


# --- generators: invariants -----------------------------------------------------------------


@FAST
@given(
    s=seeds,
    density=st.sampled_from([0.0, 0.05, 0.1, 0.2]),
    size=st.sampled_from([(20, 15), (10, 8), (30, 12.5)]),
    radius_range=st.sampled_from([(0.2, 0.6), (0.5, 0.5), (0.1, 0.8)]),
    robot_radius=st.sampled_from([0.0, 0.2, 0.3, 0.5]),
)
def test_random_forest_invariants(s, density, size, radius_range, robot_radius):
    sc = S.random_forest(density, s, size, radius_range, robot_radius)
    assert_generator_invariants(sc, robot_radius)
    w, h = size
    assert sc.world.bounds == (0.0, w, 0.0, h)
    c = sc.world.circles
    assert len(c) == round(density * w * h)  # density: circles per square metre
    if len(c):
        assert (c[:, 0] >= 0).all() and (c[:, 0] <= w).all()
        assert (c[:, 1] >= 0).all() and (c[:, 1] <= h).all()
        assert (c[:, 2] >= radius_range[0]).all() and (c[:, 2] <= radius_range[1]).all()
    assert sc.start[0] < w / 2 < sc.goal[0]
    for part in (f"density{density:g}", f"robot{robot_radius:g}", f"seed{s}"):
        assert part in sc.name


def wall_of(sc):
    """(x, sorted ys, radius) of a corridor_gap wall."""
    c = sc.world.circles
    assert np.all(c[:, 0] == c[0, 0]), "the wall is one vertical line of circles"
    assert np.all(c[:, 2] == c[0, 2])
    return float(c[0, 0]), np.sort(c[:, 1]), float(c[0, 2])


def sides_connected(grid, x_wall):
    """Whether some 8-connected component of free cells has cells on both sides of x."""
    free = ~grid.occupied
    labels, _ = ndimage.label(free, structure=np.ones((3, 3)))
    cols = np.arange(grid.shape[1])
    xs = grid.origin[0] + (cols + 0.5) * grid.resolution
    left = set(np.unique(labels[:, xs < x_wall - 1.0])) - {0}
    right = set(np.unique(labels[:, xs > x_wall + 1.0])) - {0}
    return bool(left & right)


@FAST
@given(
    s=seeds,
    gap=st.sampled_from([1.0, 1.2, 1.5, 2.5]),
    wall_radius=st.sampled_from([0.25, 0.4, 0.6]),
)
def test_corridor_gap_is_the_only_passage(s, gap, wall_radius):
    rr = 0.3
    sc = S.corridor_gap(gap, s, wall_radius=wall_radius, robot_radius=rr)
    assert_generator_invariants(sc, rr)
    assert f"gap_width{gap:g}" in sc.name and f"seed{s}" in sc.name
    x, ys, rc = wall_of(sc)
    xmin, xmax, ymin, ymax = sc.world.bounds
    assert sc.start[0] < x - rc - rr and sc.goal[0] > x + rc + rr  # opposite sides
    assert ys[0] <= ymin and ys[-1] >= ymax  # the wall spans the map
    steps = np.diff(ys)
    big = np.flatnonzero(steps > rc + 1e-9)
    assert len(big) == 1, "exactly one gap; elsewhere neighbours overlap"
    i = int(big[0])
    assert math.isclose(steps[i] - 2 * rc, gap, rel_tol=0, abs_tol=1e-9)  # clear opening
    # With the gap: the sides are connected on the inflated grid.
    grid = grid_for(sc, rr)
    assert sides_connected(grid, x)
    # Filled: add circles along the gap, every free route between the sides disappears.
    fill_y = np.arange(ys[i] + rc, ys[i + 1], rc)
    filled = np.vstack(
        [
            sc.world.circles,
            np.column_stack([np.full_like(fill_y, x), fill_y, np.full_like(fill_y, rc)]),
        ]
    )
    blocked = tn.Scenario(tn.World(filled, sc.world.bounds), sc.start, sc.goal)
    grid_b = grid_for(blocked, rr)
    assert not sides_connected(grid_b, x)
    with pytest.raises(tn.NoPathError):
        tn.astar(grid_b, sc.start_xy, sc.goal)
    # Even a point robot cannot pass the filled wall.
    assert not sides_connected(grid_for(blocked, 0.0), x)


def segment_hits(circles, a, b):
    """Indices of circles that the segment a-b passes through (strictly)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    t = np.clip(((circles[:, :2] - a) @ d) / (d @ d), 0.0, 1.0)
    nearest = a + t[:, None] * d
    return np.flatnonzero(np.hypot(*(circles[:, :2] - nearest).T) < circles[:, 2])


def greedy_descent(world, start, goal, robot_radius, step=0.05, iters=4000):
    """Move in whichever of 32 directions brings the robot disk closest to the goal while
    staying collision-free; stop when no move gets closer. Returns (final point, reached)."""
    p, g = np.asarray(start, float), np.asarray(goal, float)
    angles = np.linspace(-np.pi, np.pi, 32, endpoint=False)
    dirs = step * np.column_stack((np.cos(angles), np.sin(angles)))
    for _ in range(iters):
        d0 = np.hypot(*(g - p))
        if d0 <= step:
            return p, True
        cand = p + dirs
        dist = np.hypot(*(g - cand).T)
        ok = (np.asarray(world.distance_disk(cand, robot_radius)) >= 0) & (dist < d0 - 1e-12)
        if not ok.any():
            return p, False
        p = cand[np.argmin(np.where(ok, dist, np.inf))]
    return p, False


@FAST
@given(
    s=seeds,
    shape=st.sampled_from([(4.0, 3.0), (3.0, 3.0), (5.0, 4.0), (2.5, 2.0)]),
    robot_radius=st.sampled_from([0.2, 0.3]),
)
def test_u_trap_traps_greedy_motion(s, shape, robot_radius):
    depth, width = shape
    sc = S.u_trap(s, depth, width, robot_radius=robot_radius)
    assert_generator_invariants(sc, robot_radius)
    assert f"depth{depth:g}" in sc.name and f"width{width:g}" in sc.name and f"seed{s}" in sc.name
    c = sc.world.circles
    # The straight line start -> goal runs into the trap's circles.
    assert len(segment_hits(c, sc.start_xy, sc.goal)) > 0
    # The start lies inside the convex hull of the U.
    assert Delaunay(c[:, :2]).find_simplex(np.array([sc.start_xy]))[0] >= 0
    # The goal does not: the U's closed end faces it.
    assert Delaunay(c[:, :2]).find_simplex(np.array([sc.goal]))[0] < 0
    # Greedy motion towards the goal gets stuck inside the U...
    end, reached = greedy_descent(sc.world, sc.start_xy, sc.goal, robot_radius)
    assert not reached
    assert Delaunay(c[:, :2]).find_simplex(np.array([end]))[0] >= 0
    # ...while the global planner escapes (through the opening, away from the goal first).
    path = tn.astar(grid_for(sc, robot_radius), sc.start_xy, sc.goal)
    away = np.hypot(*(path.points - np.asarray(sc.goal)).T)
    assert away.max() > np.hypot(*(np.asarray(sc.start_xy) - sc.goal)) + 0.5


def test_suite():
    every = S.suite("all", n=2, seed=5)
    forests, gaps, traps = S.suite("forest", 2, 5), S.suite("gap", 2, 5), S.suite("utrap", 2, 5)
    assert every == forests + gaps + traps
    assert len(forests) == len(S.SUITE_FOREST_DENSITIES) * 2 == 6
    assert len(gaps) == len(S.SUITE_GAP_WIDTHS) * 2
    assert len(traps) == len(S.SUITE_UTRAP_SHAPES) * 2
    assert len({sc.name for sc in every}) == len(every), "names are unique"
    assert all(sc.name.startswith("forest_") for sc in forests)
    assert all(sc.name.startswith("gap_") for sc in gaps)
    assert all(sc.name.startswith("utrap_") for sc in traps)
    assert sorted({len(sc.world) for sc in forests}) == [15, 30, 60]  # three densities
    assert {f"seed{s}" for s in (5, 6)} == {sc.name.rsplit("_", 1)[1] for sc in every}
    for sc in every:
        assert_generator_invariants(sc)
    assert S.suite() == S.suite("all", 1, 0)
    assert len(S.suite("gap", robot_radius=0.2)) == 3
    assert all(sc.robot_radius == 0.2 for sc in S.suite("utrap", robot_radius=0.2))


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda: S.random_forest(seed=-1), "seed"),
        (lambda: S.random_forest(seed=1.5), "seed"),
        (lambda: S.random_forest(seed=True), "seed"),
        (lambda: S.random_forest(density=-0.1), "density"),
        (lambda: S.random_forest(density=math.nan), "density"),
        (lambda: S.random_forest(size=(20,)), "size"),
        (lambda: S.random_forest(size=(-20, 15)), "size width"),
        (lambda: S.random_forest(size=(2, 1)), "size"),
        (lambda: S.random_forest(radius_range=(0.6, 0.2)), "radius_range"),
        (lambda: S.random_forest(radius_range=(0.0, 0.2)), "radius_range[0]"),
        (lambda: S.random_forest(robot_radius=-0.3), "robot_radius"),
        (lambda: S.random_forest(margin=-1), "margin"),
        (lambda: S.random_forest(resolution=0), "resolution"),
        (lambda: S.random_forest(max_attempts=0), "max_attempts"),
        (lambda: S.corridor_gap(gap_width=0.5), "gap_width"),
        (lambda: S.corridor_gap(gap_width=-1), "gap_width"),
        (lambda: S.corridor_gap(wall_radius=0), "wall_radius"),
        (lambda: S.u_trap(width=0.8), "width"),
        (lambda: S.u_trap(depth=math.inf), "depth"),
        (lambda: S.suite("maze"), "kind"),
        (lambda: S.suite("all", n=0), "n"),
        (lambda: S.suite(["forest"]), "kind"),
        (lambda: S.suite("all", n=S.MAX_SUITE_N + 1), "n must be in [1, 1000]"),
        (lambda: S.suite("all", n=2, seed=2**32 - 1), "seed + n - 1"),
        (lambda: S.random_forest(max_attempts=S.MAX_ATTEMPTS + 1), "max_attempts"),
        (lambda: S.random_forest(1e9), "MAX_OBSTACLES"),
        (lambda: S.random_forest(size=(1e300, 1e300), density=0), "MAX_GRID_CELLS"),
        (lambda: S.random_forest(resolution=1e-6), "MAX_GRID_CELLS"),
        (lambda: S.random_forest(size=list(range(10**6))), "size"),
        (lambda: S.corridor_gap(1.0, wall_radius=1e-6, max_attempts=1), "MAX_OBSTACLES"),
        (lambda: S.u_trap(0, depth=1e9), "MAX_OBSTACLES"),
        (lambda: S.u_trap(0, width=1e300, wall_radius=1e-300), "MAX_OBSTACLES"),
    ],
)
def test_generator_arguments_validated(call, fragment):
    with pytest.raises(tn.InvalidInputError) as info:
        call()
    assert type(info.value) is tn.InvalidInputError
    assert fragment in str(info.value)


def test_obstacle_counts_are_bounded_by_their_estimates():
    """The count charged against MAX_OBSTACLES (before building) is never below the count
    built, and a forest one over the bound is refused."""
    n = S.MAX_OBSTACLES
    with pytest.raises(tn.InvalidInputError, match="MAX_OBSTACLES"):
        S.random_forest((n + 1) / 300.0, size=(20, 15), max_attempts=1)
    # corridor_gap: the bound charges h / rc + 4 circles, at least as many as are made.
    for rc in (0.4, 0.25, 0.13):
        sc = S.corridor_gap(1.0, wall_radius=rc)
        assert len(sc.world) <= sc.world.bounds[3] / rc + 4
    for depth, width, rc in ((4.0, 3.0, 0.3), (3.0, 3.0, 0.2), (5.0, 4.0, 0.45)):
        sc = S.u_trap(1, depth, width, wall_radius=rc)
        assert len(sc.world) <= (width + 2 * rc) / rc + 2 * (depth + rc) / rc + 5


REPORTED = """
import trinav as tn
for call in ("tn.scenarios.random_forest(1e9)", "tn.scenarios.u_trap(0, depth=1e9)",
             "tn.scenarios.corridor_gap(1.0, wall_radius=1e-6, max_attempts=1)"):
    try:
        eval(call)
    except tn.InvalidInputError as exc:
        assert "MAX_OBSTACLES" in str(exc), exc
        print(type(exc).__name__, exc)
    else:
        raise AssertionError(call + " made a scenario")
"""


def test_reported_sizes_are_refused_before_allocating(run_ok):
    """These used to raise numpy's MemoryError or exhaust memory making millions of circles."""
    out = run_ok(REPORTED, timeout=60).stdout
    assert out.count("InvalidInputError") == 3, out


ANY_ARGUMENTS = """
import math
import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st
import trinav as tn
from trinav import scenarios as S

wild = st.one_of(
    st.none(), st.booleans(), st.text(max_size=4), st.just([]), st.just(()),
    st.integers(-3, 5), st.integers(-(2**70), 2**70), st.just(10**400), st.just(-(10**400)),
    st.floats(), st.sampled_from([0.0, -0.0, 1e-300, 1e-9, 1e9, 1e300, math.inf, math.nan]),
    st.tuples(st.floats(), st.floats()), st.lists(st.floats(-1e3, 1e3), max_size=3),
    st.just(np.array([1.0, 2.0])), st.just(object()),
)

def arg(plausible, *edge):
    # Mostly a plausible value (so that calls get past the first checks), sometimes an
    # edge of the bounds, sometimes anything.
    # (one_of would flatten `wild` into its many branches and draw mostly those.)
    choices = [plausible] * 6 + ([st.sampled_from(edge)] if edge else []) + [wild]
    return st.integers(0, len(choices) - 1).flatmap(lambda k: choices[k])

seed = arg(st.integers(0, 2**32 - 1), 2**32, -1)
length = arg(st.floats(0.05, 8), 1e-9, 1e9, 1e300)
size = arg(st.tuples(st.floats(0.5, 60), st.floats(0.5, 60)), (1e4, 1e4), (1e300, 1), (3, 1e9))
radii = arg(st.tuples(st.floats(0.01, 3), st.floats(0.01, 3)), (1e-300, 1e300), (0.1, 1e9))
robot = arg(st.floats(0, 1), 1e9)
margin = arg(st.floats(0, 0.5), 1e9, 1e300)
resolution = arg(st.floats(0.05, 1), 1e-6, 1e-300, 1e9)
attempts = arg(st.integers(1, 3), 0, S.MAX_ATTEMPTS + 1, 10**9)
wall = arg(st.floats(0.05, 1), 1e-6, 1e-300, 1e300)

def common(d):
    return dict(margin=d(margin), plan_margin=d(margin), resolution=d(resolution),
                max_attempts=d(attempts))

GENERATORS = {{
    "random_forest": lambda d: S.random_forest(
        d(arg(st.floats(0, 2), 1e4, 1e9)), d(seed), d(size), d(radii), d(robot), **common(d)),
    "corridor_gap": lambda d: S.corridor_gap(
        d(length), d(seed), d(size), d(wall), d(robot), **common(d)),
    "u_trap": lambda d: S.u_trap(
        d(seed), d(length), d(length), d(size), d(wall), d(robot), **common(d)),
    "suite": lambda d: S.suite(
        d(arg(st.sampled_from(S.SUITE_KINDS))), d(arg(st.just(1), 0, S.MAX_SUITE_N + 1)),
        d(seed), d(arg(st.floats(0, 0.4)))),
}}

@settings(max_examples={n}, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
@given(kind=st.sampled_from(sorted(GENERATORS)), data=st.data())
def check(kind, data):
    try:
        out = GENERATORS[kind](data.draw)
    except tn.TrinavError as exc:
        assert len(str(exc)) < 1000
        return
    scs = out if isinstance(out, list) else [out]
    assert scs and all(isinstance(sc, tn.Scenario) for sc in scs)
    assert all(len(sc.world) <= S.MAX_OBSTACLES for sc in scs)

check()
print("ok")
"""


def test_any_generator_arguments_give_a_scenario_or_a_trinav_error(run_ok):
    run_ok(ANY_ARGUMENTS.format(n=500), timeout=600)


def test_infeasible_parameters_raise_scenario_error():
    # A 0.8 m gap leaves 0.1 m between the inflated circles: narrower than a 0.25 m cell.
    with pytest.raises(tn.ScenarioError, match="gap_width0.8.*100 attempts"):
        S.corridor_gap(0.8)
    with pytest.raises(tn.ScenarioError, match="forest_density3"):
        S.random_forest(3.0, max_attempts=3)


# --- files: round trip ------------------------------------------------------------------------


def assert_same(a, b):
    assert a == b
    assert a.name == b.name
    assert a.start == b.start and a.goal == b.goal
    assert a.robot_radius == b.robot_radius
    assert a.world.bounds == b.world.bounds
    assert a.world.circles.dtype == b.world.circles.dtype == np.float64
    assert a.world.circles.shape == b.world.circles.shape
    # Bit-exact floats.
    assert a.world.circles.tobytes() == b.world.circles.tobytes()
    assert np.array(a.start).tobytes() == np.array(b.start).tobytes()


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".json", ".YAML"])
@pytest.mark.parametrize(
    "make",
    [S.seed, lambda: S.random_forest(seed=3), lambda: S.corridor_gap(seed=3), S.u_trap],
    ids=["seed", "forest", "gap", "utrap"],
)
def test_round_trip_files(tmp_path, suffix, make):
    sc = make()
    path = S.save(sc, tmp_path / f"scenario{suffix}")
    assert path == tmp_path / f"scenario{suffix}"
    back = S.load(path)
    assert_same(sc, back)
    assert_same(sc, S.load(str(path)))
    assert_same(sc, S.from_dict(sc.to_dict()))
    assert_same(sc, tn.Scenario.from_dict(json.loads(json.dumps(sc.to_dict()))))


def test_file_contents(tmp_path):
    sc = S.seed(robot_radius=0.3)
    S.save(sc, tmp_path / "a.json")
    S.save(sc, tmp_path / "a.yaml")
    as_json = json.loads((tmp_path / "a.json").read_text())
    import yaml

    as_yaml = yaml.safe_load((tmp_path / "a.yaml").read_text())
    want = {
        "name": "seed",
        "start": [0.0, 0.0, math.pi / 2],
        "goal": [9.0, 10.0],
        "world": {"bounds": [-3.0, 20.0, -3.0, 14.0], "circles": S.SEED_CIRCLES.tolist()},
        "robot": tn.Robot(radius=0.3).to_dict(),
    }
    assert as_json == want and as_yaml == want and sc.to_dict() == want
    assert list(as_yaml) == ["name", "start", "goal", "world", "robot"]
    assert "robot_radius" not in S.seed().to_dict()
    assert "[1.2, 10.8, 0.6]" in (tmp_path / "a.json").read_text()  # one circle a line


# Within the World's range: coordinates and radii beyond +-1e9 m are refused.
finite = st.floats(-1e9, 1e9, allow_nan=False, allow_infinity=False)


@st.composite
def scenarios_st(draw):
    x0, x1 = sorted(draw(st.lists(finite, min_size=2, max_size=2, unique=True)))
    y0, y1 = sorted(draw(st.lists(finite, min_size=2, max_size=2, unique=True)))
    # Half-open, like the bounds' cells: a point on xmax or ymax lies outside.
    inside_x = st.floats(x0, x1, allow_nan=False, exclude_max=True)
    inside_y = st.floats(y0, y1, allow_nan=False, exclude_max=True)
    start = (draw(inside_x), draw(inside_y), draw(finite))
    goal = (draw(inside_x), draw(inside_y))
    raw = draw(st.lists(st.tuples(finite, finite, st.floats(0, 1e9, allow_nan=False)), max_size=8))
    circles = [
        c
        for c in raw
        if all(math.hypot(c[0] - p[0], c[1] - p[1]) - c[2] >= 0 for p in (start, goal))
    ]
    name = draw(st.text(st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=20))
    rr = draw(st.one_of(st.none(), st.just(0.0)))
    world = tn.World(np.array(circles, dtype=float).reshape(-1, 3), (x0, x1, y0, y1))
    return tn.Scenario(world, start, goal, name=name, robot_radius=rr)


@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(sc=scenarios_st(), suffix=st.sampled_from([".yaml", ".json"]))
def test_round_trip_exact_floats(tmp_path, sc, suffix):
    path = tmp_path / f"h{suffix}"
    S.save(sc, path)
    assert_same(sc, S.load(path))
    assert_same(sc, S.from_dict(sc.to_dict()))


def test_robot_radius_round_trip(tmp_path):
    sc = S.seed(robot_radius=0.1 + 0.2)  # 0.30000000000000004
    for suffix in (".yaml", ".json"):
        back = S.load(S.save(sc, tmp_path / f"r{suffix}"))
        assert back.robot_radius == 0.1 + 0.2 != 0.3


# --- files: validation ------------------------------------------------------------------------


def base_dict():
    return {
        "name": "t",
        "start": [1.0, 1.0, 0.0],
        "goal": [8.0, 8.0],
        "world": {"bounds": [0.0, 10.0, 0.0, 10.0], "circles": [[5.0, 5.0, 1.0]]},
    }


def mutate(path_keys, value):
    def apply():
        d = base_dict()
        target = d
        for k in path_keys[:-1]:
            target = target[k]
        if value is DELETE:
            del target[path_keys[-1]]
        else:
            target[path_keys[-1]] = value
        return d

    return apply


DELETE = object()

BAD = {
    "missing name": (mutate(["name"], DELETE), "missing field 'name'"),
    "missing start": (mutate(["start"], DELETE), "missing field 'start'"),
    "missing goal": (mutate(["goal"], DELETE), "missing field 'goal'"),
    "missing world": (mutate(["world"], DELETE), "missing field 'world'"),
    "missing bounds": (mutate(["world", "bounds"], DELETE), "missing field 'world.bounds'"),
    "unknown field": (mutate(["robot_radus"], 0.3), "unknown field 'robot_radus'"),
    "unknown world field": (mutate(["world", "trees"], []), "unknown field 'world.trees'"),
    "map and shapes": (mutate(["world", "map"], "m.yaml"), "unknown field 'world.bounds'"),
    "bad box": (mutate(["world", "boxes"], [[1, 2, 3]]), "field 'world.boxes[0]'"),
    "bad wall": (mutate(["world", "walls"], [[1, 2, 3, "x"]]), "field 'world.walls[0][3]'"),
    "bad polygon": (mutate(["world", "polygons"], [[[0, 0], [1, 0]]]), "polygon 0"),
    "name not a string": (mutate(["name"], 7), "field 'name'"),
    "empty name": (mutate(["name"], ""), "field 'name'"),
    "start not a list": (mutate(["start"], "0 0 0"), "field 'start' must be a list [x, y, theta]"),
    "start too short": (mutate(["start"], [1.0, 1.0]), "field 'start' must have 3 numbers"),
    "start x a string": (
        mutate(["start"], ["a", 1.0, 0.0]),
        "field 'start[0]' (x) must be a number",
    ),
    "start y a bool": (
        mutate(["start"], [1.0, True, 0.0]),
        "field 'start[1]' (y) must be a number",
    ),
    "start theta NaN": (
        mutate(["start"], [1.0, 1.0, math.nan]),
        "field 'start[2]' (theta) must be finite",
    ),
    "goal inf": (mutate(["goal"], [math.inf, 1.0]), "field 'goal[0]' (x) must be finite"),
    "goal null": (mutate(["goal"], None), "field 'goal' must be a list [x, y]"),
    "world a list": (mutate(["world"], [0, 10, 0, 10]), "field 'world' must be a mapping"),
    "bounds too long": (
        mutate(["world", "bounds"], [0, 1, 2, 3, 4]),
        "field 'world.bounds' must have 4",
    ),
    "bounds inverted": (
        mutate(["world", "bounds"], [10.0, 0.0, 0.0, 10.0]),
        "field 'world.bounds' must satisfy",
    ),
    "bounds NaN": (
        mutate(["world", "bounds"], [0.0, math.nan, 0.0, 10.0]),
        "field 'world.bounds[1]' (xmax) must be finite",
    ),
    "circles a mapping": (
        mutate(["world", "circles"], {"x": 1}),
        "field 'world.circles' must be a list",
    ),
    "circle too short": (
        mutate(["world", "circles"], [[5.0, 5.0, 1.0], [1.0, 2.0]]),
        "field 'world.circles[1]' must have 3",
    ),
    "circle not a list": (
        mutate(["world", "circles"], [3.0]),
        "field 'world.circles[0]' must be a list [x, y, r]",
    ),
    "circle NaN": (
        mutate(["world", "circles"], [[5.0, math.nan, 1.0]]),
        "field 'world.circles[0][1]' (y) must be finite",
    ),
    "negative radius": (
        mutate(["world", "circles"], [[5.0, 5.0, 1.0], [2.0, 7.0, -0.5]]),
        "field 'world.circles[1][2]' (r) must be >= 0",
    ),
    "negative robot radius": (
        mutate(["robot_radius"], -0.3),
        "field 'robot_radius': robot radius must be >= 0",
    ),
    "robot radius a string": (
        mutate(["robot_radius"], "big"),
        "field 'robot_radius' must be a number",
    ),
    "start outside bounds": (
        mutate(["start"], [-1.0, 1.0, 0.0]),
        "field 'start': (-1.0, 1.0) lies outside world.bounds",
    ),
    "goal outside bounds": (
        mutate(["goal"], [8.0, 10.5]),
        "field 'goal': (8.0, 10.5) lies outside world.bounds",
    ),
    "start inside a circle": (
        mutate(["start"], [5.5, 5.0, 0.0]),
        "field 'start': the point at (5.5, 5.0) overlaps world.circles[0]",
    ),
    "goal inside a circle": (
        mutate(["goal"], [5.0, 4.1]),
        "field 'goal': the point at (5.0, 4.1) overlaps world.circles[0]",
    ),
    "robot disk overlaps a circle": (
        lambda: {**base_dict(), "goal": [5.0, 3.8], "robot_radius": 0.3},
        "field 'goal': the robot disk of radius 0.3 at (5.0, 3.8) overlaps world.circles[0]",
    ),
    "robot disk crosses a wall": (
        lambda: {**base_dict(), "start": [0.2, 1.0, 0.0], "robot_radius": 0.3},
        "field 'start': the robot disk of radius 0.3 at (0.2, 1.0) crosses the world bounds",
    ),
    "top level a list": (lambda: [1, 2, 3], "a scenario must be a mapping"),
    "empty document": (lambda: None, "a scenario must be a mapping"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_dicts(case):
    make, fragment = BAD[case]
    with pytest.raises(tn.ScenarioError) as info:
        S.from_dict(make())
    assert fragment in str(info.value)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_files(tmp_path, case, suffix):
    make, fragment = BAD[case]
    path = tmp_path / f"bad{suffix}"
    data = make()
    if suffix == ".json":
        path.write_text(json.dumps(data))  # NaN / Infinity literals for the non-finite cases
    else:
        import yaml

        path.write_text(yaml.safe_dump(data))  # .nan / .inf
    with pytest.raises(tn.ScenarioError) as info:
        S.load(path)
    msg = str(info.value)
    assert fragment in msg
    assert str(path) in msg


def test_base_dict_is_valid(tmp_path):
    """The bad cases above fail for their mutation, not for the base."""
    sc = S.from_dict(base_dict())
    assert sc.world.circles.tolist() == [[5.0, 5.0, 1.0]]
    assert S.from_dict({**base_dict(), "goal": [5.0, 3.8], "robot_radius": 0.19}).robot_radius
    assert S.from_dict({**base_dict(), "goal": [5.0, 4.0]}).goal == (5.0, 4.0)  # touching
    assert S.from_dict({**base_dict(), "start": [0, 1, 0], "goal": [9.99, 9.99]}).start[0] == 0.0
    # The bounds are half-open, like the cells that cover them.
    with pytest.raises(tn.ScenarioError, match="outside world.bounds"):
        S.from_dict({**base_dict(), "goal": [10, 10]})
    assert S.from_dict({**base_dict(), "robot_radius": None}).robot_radius is None
    assert S.from_dict(mutate(["world", "circles"], [])()).world.circles.shape == (0, 3)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("name: t\nstart: [1, 1, 0\n", "unreadable YAML"),
        ("name: t\n  start: [1, 1, 0]\n bad", "unreadable YAML"),
        ("- [1, 2]\n- {a: b}\n", "a scenario must be a mapping"),
        ("", "a scenario must be a mapping"),
        ("!!python/object:os.system {}\n", "unreadable YAML"),
        (
            "name: t\nstart: [1.0, 1.0, 1e-3]\ngoal: [8, 8]\n"
            "world: {bounds: [0, 10, 0, 10], circles: []}\n",
            "field 'start[2]' (theta) must be a number, got '1e-3' (a string; in YAML",
        ),
    ],
)
def test_unreadable_yaml(tmp_path, text, fragment):
    path = tmp_path / "x.yml"
    path.write_text(text)
    with pytest.raises(tn.ScenarioError) as info:
        S.load(path)
    assert fragment in str(info.value) and str(path) in str(info.value)


@pytest.mark.parametrize("text", ['{"name": "t", ', "", "[1, 2", "{'name': 't'}"])
def test_unreadable_json(tmp_path, text):
    path = tmp_path / "x.json"
    path.write_text(text)
    with pytest.raises(tn.ScenarioError, match="unreadable JSON"):
        S.load(path)


def test_not_utf8(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(tn.ScenarioError, match="not UTF-8"):
        S.load(path)


@pytest.mark.parametrize("name", ["x.txt", "x", "x.yaml.bak", "x.toml"])
def test_unknown_extension(tmp_path, name):
    path = tmp_path / name
    path.write_text(json.dumps(base_dict()))
    with pytest.raises(tn.ScenarioError, match="unknown scenario file extension"):
        S.load(path)
    with pytest.raises(tn.ScenarioError, match="unknown scenario file extension"):
        S.save(S.seed(), tmp_path / ("out_" + name))
    assert not (tmp_path / ("out_" + name)).exists()


def test_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        S.load(tmp_path / "absent.yaml")


def test_validate_and_has_path():
    sc = S.seed()
    S.validate(sc)
    S.validate(sc, robot_radius=0.3, margin=0.2)
    with pytest.raises(tn.ScenarioError, match="field 'start'.*crosses the world bounds"):
        S.validate(S.seed(world=tn.World(None, S.SEED_BOUNDS)), robot_radius=3.5)
    with pytest.raises(tn.ScenarioError, match="field 'start'.*overlaps world.circles.2."):
        S.validate(sc, robot_radius=3.5)
    assert S.has_path(sc)  # a point robot
    # The reference goal (9, 10) sits on a cell corner; its cell reaches within 0.19 m of
    # circle (10, 10.5, 0.6), so inflated by 0.2 m or more the goal cell is occupied and A*
    # needs snap=True.
    assert not S.has_path(sc, 0.3)
    assert S.has_path(sc, 0.3, snap=True)
    assert S.has_path(sc, inflation=0.35, snap=True)
    # Inflated far enough, the goal cell itself is occupied: no path.
    assert not S.has_path(sc, 2.0)
    with pytest.raises(tn.InvalidInputError, match="scenario"):
        S.validate("seed")


# --- the example files ------------------------------------------------------------------------


def test_examples_present():
    names = {p.name for p in EXAMPLES.glob("*") if p.suffix in (".yaml", ".yml", ".json")}
    assert set(EXPECTED_EXAMPLES) <= names, sorted(names)


@pytest.mark.parametrize("name", EXPECTED_EXAMPLES)
def test_examples_load(name):
    sc = S.load(EXAMPLES / name)
    assert sc.name == Path(name).stem
    rr = 0.3 if sc.robot_radius is None else sc.robot_radius
    S.validate(sc, rr)
    assert S.has_path(sc, inflation=rr + 0.05, snap=name == "seed.yaml")
    if name == "seed.yaml":
        assert_same(sc, S.seed())
    else:
        assert sc.robot_radius == 0.3
        assert len(sc.world) <= 40  # small
    if name == "utrap.yaml":
        assert len(segment_hits(sc.world.circles, sc.start_xy, sc.goal)) > 0
        assert Delaunay(sc.world.circles[:, :2]).find_simplex(np.array([sc.start_xy]))[0] >= 0


# --- obstacles the map lacks ------------------------------------------------------------


def _crosses(a, b, walls):
    """Whether segment a-b properly crosses any wall (x1, y1, x2, y2): orientation tests."""

    def orient(p, q, r):
        return np.sign((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    for x1, y1, x2, y2 in walls:
        c, d = (x1, y1), (x2, y2)
        if orient(a, b, c) != orient(a, b, d) and orient(c, d, a) != orient(c, d, b):
            return True
    return False


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("density", [0.05, 0.1])
def test_an_unmapped_forest_hides_obstacles_on_the_mapped_route(density, seed):
    sc = S.unmapped_forest(density, seed)
    again = S.unmapped_forest(density, seed)
    assert sc == again  # deterministic
    assert len(sc.unknown.circles) >= 3 and len(sc.truth) == len(sc.world) + len(sc.unknown)
    # The route a robot that trusts the map takes runs into an unknown circle.
    grid = tn.OccupancyGrid.from_world(sc.world, 0.25, 0.35)
    route = tn.simplify_path(tn.astar(grid, sc.start_xy, sc.goal), grid).points
    s = np.linspace(0.0, 1.0, 400)[:, None]
    samples = np.concatenate([a + s * (b - a) for a, b in zip(route[:-1], route[1:])])
    assert (sc.unknown.distance(samples) < 0.0).any()
    # ... and the truth still has a way through, free start and goal.
    assert S.has_path(sc, inflation=0.35, truth=True)
    assert min(sc.truth.distance(np.array([sc.start_xy, sc.goal]))) >= 0.5


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("shape", S.UNMAPPED_WALL_SHAPES)
def test_unmapped_walls_stand_across_the_way(shape, seed):
    sc = S.unmapped_walls(seed, shape)
    assert len(sc.unknown.walls) == (1 if shape == "wall" else 3)
    assert len(sc.world.walls) == 0  # the map shows none of them
    assert _crosses(sc.start_xy, sc.goal, sc.unknown.walls)
    assert S.has_path(sc, inflation=0.35, truth=True)


def test_the_unmapped_suite_and_bad_arguments():
    out = S.suite("unmapped", n=1)
    assert [s.name.split("_")[1] for s in out] == ["forest", "forest", "wall", "pocket"]
    assert all(s.has_unknown for s in out)
    with pytest.raises(tn.InvalidInputError, match="shape"):
        S.unmapped_walls(0, "maze")
    with pytest.raises(tn.InvalidInputError, match="hidden"):
        S.unmapped_forest(hidden=1.5)
