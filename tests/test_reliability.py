"""Only trinav's own exceptions escape: every public entry point, fed values drawn from a
strategy of hostile inputs (None, NaN, infinities, huge and tiny numbers, huge integers,
strings, ragged lists, arrays of the wrong shape or dtype), either answers or raises a
``tn.TrinavError`` (a ``ValueError`` subclass for bad values). Never an IndexError, a
TypeError, a numpy MemoryError, a Rust PanicException, a hang or an abort.

The property runs in a child process under an address-space cap and a timeout, so that an
abort or a runaway allocation fails this test instead of killing the run; the child prints
every escaping exception with the call that raised it.
"""

from __future__ import annotations

import pytest

CHILD = r"""
import math, sys, traceback, warnings
import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st
from hypothesis.extra import numpy as hnp
import trinav as tn
from trinav.lab import scenarios as S

warnings.simplefilter("ignore")
EXAMPLES = int(sys.argv[1]) if len(sys.argv) > 1 else 60
bad = []

scalars = st.one_of(
    st.none(), st.booleans(),
    st.integers(-10**30, 10**30), st.integers(-5, 5),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e12, 1e12), st.floats(-3, 3),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1e300, 2.0**53, 1e9 + 1, 1e150]),
    st.text(max_size=4),
)
def arrays(max_rows=6, cols=(1, 2, 3, 4, 5)):
    dtypes = st.sampled_from([np.float64, np.float32, np.int64, np.bool_, np.uint8])
    shapes = st.one_of(
        st.tuples(st.integers(0, max_rows), st.sampled_from(cols)),
        st.tuples(st.integers(0, 4)),
        st.tuples(st.integers(0, 3), st.integers(0, 3), st.integers(0, 3)),
    )
    return st.one_of(
        hnp.arrays(dtypes, shapes, elements=None),
        hnp.arrays(np.float64, st.tuples(st.integers(0, max_rows), st.sampled_from(cols)),
                   elements=st.floats(allow_nan=True, allow_infinity=True, width=64)),
    )
nested = st.recursive(scalars, lambda c: st.lists(c, max_size=4), max_leaves=12)
values = st.one_of(scalars, arrays(), nested)
kwargs = st.dictionaries(st.sampled_from(["resolution", "inflation", "radius", "dt", "epsilon",
                                          "heuristic", "method", "snap", "backend"]), values,
                         max_size=3)

WORLD = tn.World([[2.0, 2.0, 0.5]], (0.0, 6.0, 0.0, 4.0),
                 polygons=[[[3.5, 0.5], [4.5, 0.5], [4.0, 1.5]]], walls=[[5.0, 3.0, 5.0, 3.8]])
GRID = tn.OccupancyGrid.from_world(WORLD, 0.25, 0.3)
PATH = tn.astar(GRID, (0.6, 0.6), (5.4, 0.6))
MODEL = tn.UnicycleModel()
DWA = tn.DWAPlanner(tn.DWAConfig(n_v=3, n_omega=5))
MPC = tn.MPCController()
TRAJ = MODEL.rollout(np.zeros(5), np.tile((0.3, 0.0), (20, 1)), 0.1)

def ok(e):
    return isinstance(e, tn.TrinavError)

def call(name, fn, *args, **kw):
    try:
        fn(*args, **kw)
    except BaseException as e:
        if isinstance(e, (KeyboardInterrupt, SystemExit)):
            raise
        if not ok(e):
            bad.append(f"{name}{tuple(map(repr, args))[:3]} {kw!r}: {type(e).__name__}: {e}"[:400])

ENTRY = {
    "World": lambda a, b, c: tn.World(a, b, polygons=c if isinstance(c, list) else None),
    "World.boxes": lambda a, b, c: tn.World(None, b, boxes=a, walls=c),
    "World.from_occupancy": lambda a, b, c: tn.World.from_occupancy(a, b, c),
    "World.distance": lambda a, b, c: WORLD.distance(a),
    "World.distance_disk": lambda a, b, c: WORLD.distance_disk(a, b),
    "World.distance_gradient": lambda a, b, c: WORLD.distance_gradient(a),
    "World.footprint_distance": lambda a, b, c: WORLD.footprint_distance(a, b),
    "World.escape_direction": lambda a, b, c: WORLD.escape_direction(a),
    "OccupancyGrid": lambda a, b, c: tn.OccupancyGrid(a, b, c),
    "OccupancyGrid.from_world": lambda a, b, c: tn.OccupancyGrid.from_world(WORLD, a, b),
    "grid.world_to_cell": lambda a, b, c: GRID.world_to_cell(a, b),
    "grid.cell_center": lambda a, b, c: GRID.cell_center(a, b),
    "grid.is_free": lambda a, b, c: GRID.is_free(a, b),
    "grid.nearest_free": lambda a, b, c: GRID.nearest_free(a, b),
    "astar": lambda a, b, c: tn.astar(GRID, a, b),
    "astar.options": lambda a, b, c: tn.astar(GRID, (0.6, 0.6), (5.4, 0.6), heuristic=a, method=b, snap=c),
    "astar.grid": lambda a, b, c: tn.astar(a, b, c),
    "simplify_path": lambda a, b, c: tn.simplify_path(PATH, GRID, epsilon=a),
    "simplify_path.types": lambda a, b, c: tn.simplify_path(a, b),
    "UnicycleModel": lambda a, b, c: tn.UnicycleModel(a, b),
    "rollout": lambda a, b, c: MODEL.rollout(a, b, c),
    "rollout_batch": lambda a, b, c: MODEL.rollout_batch(a, b, c),
    "DWAConfig": lambda a, b, c: tn.DWAPlanner(tn.DWAConfig(**{k: v for k, v in {"predict_time": a, "dt": b, "n_v": c}.items()})),
    "DWAConfig.weights": lambda a, b, c: tn.DWAConfig(weights=a),
    "DWA.plan": lambda a, b, c: DWA.plan(a, b, WORLD, c),
    "MPCConfig": lambda a, b, c: tn.MPCController(tn.MPCConfig(horizon=a, dt=b, maxiter=c)),
    "MPC.solve": lambda a, b, c: MPC.solve(a, TRAJ, b, c, WORLD),
    "Robot": lambda a, b, c: tn.Robot(radius=a, v_max=b, footprint=c),
    "NavConfig": lambda a, b, c: tn.NavConfig(timeout=a, replan_distance=b, architecture=c),
    "NavConfig.parts": lambda a, b, c: tn.NavConfig(dwa=a, pursuit=b, seed=c),
    "Scenario": lambda a, b, c: tn.Scenario(WORLD, a, b, name="x"),
    "Scenario.world": lambda a, b, c: tn.Scenario(a, b, c),
    "random_forest": lambda a, b, c: S.random_forest(a, seed=0, size=(4, 3), max_attempts=1),
    "corridor_gap": lambda a, b, c: S.corridor_gap(a, 0, wall_radius=b, max_attempts=1),
    "u_trap": lambda a, b, c: S.u_trap(0, depth=a, width=b, max_attempts=1),
    "box_field": lambda a, b, c: S.box_field(a, 0, side_range=b, max_attempts=1),
    "rooms": lambda a, b, c: S.rooms(0, a, room_size=b, door_width=c, max_attempts=1),
    "suite": lambda a, b, c: S.suite(a, n=b, seed=c),
    "from_dict": lambda a, b, c: S.from_dict({"name": "x", "start": a, "goal": b, "world": c}),
    "PID": lambda a, b, c: tn.PID(a, b, dt=c).step(a, b),
    "VelocityController.step": lambda a, b, c: tn.VelocityController().step(a, b),
    "DifferentialDrive.step": lambda a, b, c: tn.DifferentialDrive().step(a, b, c if isinstance(c, tn.World) else None),
    "Navigator.run": lambda a, b, c: tn.Navigator(tn.NavConfig(timeout=2.0)).run(tn.Scenario(WORLD, a, b)),
}

def check(name, fn):
    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(values, values, values)
    def prop(a, b, c):
        call(name, fn, a, b, c)
    prop()
    print(f"{name}: {EXAMPLES} examples", flush=True)

for name, fn in ENTRY.items():
    check(name, fn)

if bad:
    print("ESCAPED:\n" + "\n".join(sorted(set(bad))[:60]))
    sys.exit(1)
"""


@pytest.mark.parametrize("examples", [150])
def test_only_trinav_errors_escape_any_public_entry_point(run_capped, tmp_path, examples):
    script = tmp_path / "hostile.py"
    script.write_text(CHILD)
    proc = run_capped(
        f"import runpy, sys\nsys.argv = ['hostile', '{examples}']\n"
        f"runpy.run_path({str(script)!r}, run_name='__main__')\n",
        timeout=900.0,
        memory=3 << 30,
    )
    assert proc.returncode == 0, (proc.stdout[-6000:], proc.stderr[-4000:])
