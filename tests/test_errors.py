"""The exception hierarchy, errors raised from inside the Rust core arriving as trinav classes
(never as a pyo3 PanicException), and the Rust core releasing the GIL while it works."""

from __future__ import annotations

import math
import sys
import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from raising import raised_by

import trinav as tn
from trinav import _core


def test_hierarchy():
    assert issubclass(tn.TrinavError, Exception)
    assert issubclass(tn.InvalidInputError, tn.TrinavError)
    assert issubclass(tn.InvalidInputError, ValueError)
    for cls in (tn.OutOfGridError, tn.OccupiedCellError):
        assert issubclass(cls, tn.InvalidInputError)
        assert issubclass(cls, ValueError)
        assert issubclass(cls, tn.TrinavError)
    assert issubclass(tn.NoPathError, tn.TrinavError)
    assert not issubclass(tn.NoPathError, ValueError)
    assert not issubclass(tn.OutOfGridError, tn.OccupiedCellError)
    assert not issubclass(tn.OccupiedCellError, tn.OutOfGridError)
    assert not issubclass(tn.TrinavError, ValueError)
    # One definition: the package-level names are the classes of trinav.errors.
    from trinav import errors

    for name in ("TrinavError", "InvalidInputError", "OutOfGridError", "OccupiedCellError"):
        assert getattr(tn, name) is getattr(errors, name)
    assert tn.NoPathError is errors.NoPathError


def expect(cls, fragment, fn, *args, **kwargs):
    exc = raised_by(fn, *args, **kwargs)
    assert type(exc) is cls, f"expected {cls.__name__}, got {type(exc).__name__}: {exc}"
    assert fragment in str(exc), str(exc)


# --- errors raised by the core itself (through trinav._core, bypassing the Python checks) --------

MODEL = _core.UnicycleModel(0.2, 0.1)
WORLD = _core.World(np.array([[1.0, 1.0, 0.5]]), (0.0, 5.0, 0.0, 5.0))


def core_grid(occ, res=1.0, origin=(0.0, 0.0)):
    return _core.OccupancyGrid(np.ascontiguousarray(occ, dtype=bool), res, origin)


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda: MODEL.rollout(np.zeros(5), np.zeros((3, 2)), 1.0), "dt"),
        (lambda: MODEL.rollout(np.zeros(5), np.zeros((3, 2)), 0.2), "dt = 0.2"),
        (lambda: MODEL.rollout(np.zeros(5), np.zeros((3, 2)), 0.0), "dt"),
        (lambda: MODEL.rollout(np.zeros(5), np.zeros((3, 2)), math.nan), "dt"),
        (lambda: MODEL.rollout(np.array([0, 0, math.nan, 0, 0.0]), np.zeros((1, 2)), 0.1), "theta"),
        (lambda: MODEL.rollout(np.zeros(5), np.array([[0.0, math.inf]]), 0.1), "command 0"),
        (lambda: MODEL.rollout(np.zeros(4), np.zeros((1, 2)), 0.1), "state"),
        (lambda: MODEL.rollout(np.zeros(10)[::2], np.zeros((1, 2)), 0.1), "contiguous"),
        (lambda: MODEL.rollout(np.zeros(5), np.zeros((1, 3)), 0.1), "commands"),
        (lambda: MODEL.rollout_batch(np.zeros((2, 5)), np.zeros((3, 4, 2)), 0.1), "3"),
        (lambda: MODEL.rollout_batch(np.zeros((1, 5)), np.zeros((2, 0, 2)), 0.1), "step"),
        (lambda: MODEL.rollout_batch(np.zeros((1, 5)), np.zeros((2, 4, 2)), 0.5), "dt"),
        (lambda: _core.UnicycleModel(0.0, 0.1), "tau_v"),
        (lambda: _core.UnicycleModel(0.2, math.nan), "tau_omega"),
        (lambda: _core.World(np.array([[math.nan, 0.0, 1.0]]), (0, 1, 0, 1)), "circle 0 x"),
        (
            lambda: _core.World(np.array([[0.0, 0.0, 1.0], [0, 0, -1.0]]), (0, 1, 0, 1)),
            "circle 1 radius",
        ),
        (lambda: _core.World(np.zeros((1, 3)), (1.0, 0.0, 0.0, 1.0)), "xmin < xmax"),
        (lambda: _core.World(np.zeros((1, 3)), (0.0, math.inf, 0.0, 1.0)), "xmax"),
        (lambda: _core.World(np.zeros((2, 2)), (0, 1, 0, 1)), "length 3"),
        (lambda: WORLD.distance_disk(np.zeros((2, 2)), -1.0), "radius"),
        (lambda: WORLD.distance(np.zeros((2, 3))), "points"),
        (lambda: core_grid(np.zeros((0, 3))), "at least one cell"),
        (lambda: core_grid(np.zeros((2, 2)), res=-1.0), "resolution"),
        (lambda: core_grid(np.zeros((2, 2)), origin=(math.nan, 0.0)), "origin"),
        (lambda: _core.OccupancyGrid(np.zeros((4, 4), bool)[:, ::2], 1.0, (0, 0)), "contiguous"),
        (lambda: _core.OccupancyGrid.from_world(WORLD, 0.0, 0.3), "resolution"),
        (lambda: _core.OccupancyGrid.from_world(WORLD, 1e-9, 0.3), "cells"),
        (lambda: _core.OccupancyGrid.from_world(WORLD, 0.25, -0.3), "inflation"),
        (
            lambda: _core.simplify_cells(
                core_grid(np.zeros((3, 3))), np.zeros((2, 2), np.int64), math.nan
            ),
            "epsilon",
        ),
        (
            lambda: _core.simplify_cells(
                core_grid(np.zeros((3, 3))), np.zeros((0, 2), np.int64), 1.0
            ),
            "no cells",
        ),
        (
            lambda: _core.simplify_cells(
                core_grid(np.zeros((3, 3))), np.array([[0, 0], [3, 1]], np.int64), 1.0
            ),
            "outside",
        ),
        (
            lambda: _core.simplify_cells(
                core_grid(np.zeros((3, 3))), np.array([[0, 0], [-1, 1]], np.int64), 1.0
            ),
            "path cell 1 (-1, 1) is outside the 3 x 3 grid",
        ),
        (
            lambda: _core.astar(core_grid(np.zeros((3, 3))), (0, 0), (2, 2), "manhattan"),
            "manhattan",
        ),
    ],
)
def test_core_errors_are_invalid_input(call, fragment):
    exc = raised_by(call)
    assert isinstance(exc, tn.InvalidInputError), f"{type(exc).__name__}: {exc}"
    assert isinstance(exc, ValueError) and isinstance(exc, tn.TrinavError)
    assert fragment in str(exc), str(exc)


def test_core_astar_error_classes():
    occ = np.zeros((4, 4), bool)
    occ[:, 2] = True
    grid = core_grid(occ)
    expect(tn.OutOfGridError, "(4, 0)", _core.astar, grid, (4, 0), (0, 0))
    expect(tn.OutOfGridError, "goal", _core.astar, grid, (0, 0), (0, 9))
    expect(tn.OccupiedCellError, "(0, 2)", _core.astar, grid, (0, 2), (0, 0))
    expect(tn.NoPathError, "no path", _core.astar, grid, (0, 0), (0, 3))
    exc = raised_by(_core.astar, grid, (0, 0), (0, 3))
    assert not isinstance(exc, ValueError)


def test_public_api_errors_are_trinav_classes():
    occ = np.zeros((5, 5), bool)
    occ[:, 2] = True
    grid = tn.OccupancyGrid(occ, resolution=0.5)
    expect(tn.NoPathError, "no path", tn.astar, grid, (0.25, 0.25), (2.25, 0.25))
    expect(tn.OccupiedCellError, "occupied", tn.astar, grid, (1.25, 0.25), (0.25, 0.25))
    expect(tn.OutOfGridError, "outside", tn.astar, grid, (-1.0, 0.25), (0.25, 0.25))
    expect(tn.OutOfGridError, "outside", grid.world_to_cell, 9.0, 9.0)
    expect(
        tn.InvalidInputError, "dt", tn.UnicycleModel().rollout, np.zeros(5), np.zeros((1, 2)), 1.0
    )
    expect(tn.InvalidInputError, "radius", tn.World, [[0.0, 0.0, -1.0]])
    # `except ValueError` catches bad input, but not an unreachable goal.
    with pytest.raises(ValueError):
        tn.World([[0.0, 0.0, math.nan]])
    with pytest.raises(tn.NoPathError):
        try:
            tn.astar(grid, (0.25, 0.25), (2.25, 0.25))
        except ValueError:  # pragma: no cover - would be a hierarchy bug
            pytest.fail("NoPathError must not be a ValueError")


# --- fuzzing the public entry points with hostile values -----------------------------------------

HOSTILE = st.sampled_from(
    [math.nan, math.inf, -math.inf, -1.0, 0.0, 1e308, -1e308, 5e-324, 1e-300, 3.0]
)


def hostile_arrays(shape_options):
    @st.composite
    def build(draw):
        shape = draw(st.sampled_from(shape_options))
        size = int(np.prod(shape))
        vals = draw(st.lists(st.one_of(HOSTILE, st.floats(-10, 10)), min_size=size, max_size=size))
        return np.array(vals, dtype=float).reshape(shape)

    return build()


@settings(max_examples=150, deadline=None)
@given(
    hostile_arrays([(0, 3), (1, 3), (3, 3), (2, 2), (3,), (1, 3, 1)]),
    hostile_arrays([(4,), (3,), (2, 2)]),
    hostile_arrays([(2,), (3, 2), (0, 2), (2, 3)]),
    st.one_of(HOSTILE, st.floats(0.01, 2.0)),
    st.one_of(HOSTILE, st.floats(0.0, 1.0)),
)
def test_world_and_grid_never_panic(circles, bounds, points, res, infl):
    for fn in (
        lambda: tn.World(circles, bounds=bounds).distance(points),
        lambda: tn.World(circles, bounds=bounds).distance_disk(points, infl),
        lambda: tn.OccupancyGrid.from_world(tn.World(circles, bounds=bounds), res, infl),
    ):
        try:
            fn()
        except tn.TrinavError:
            pass
        except BaseException as exc:  # noqa: B036
            pytest.fail(f"{type(exc).__name__}: {exc}")


@settings(max_examples=150, deadline=None)
@given(
    hostile_arrays([(5,), (4,), (2, 5), (1, 5)]),
    hostile_arrays([(3, 2), (0, 2), (2, 3, 2), (2,), (3, 3)]),
    st.one_of(HOSTILE, st.floats(0.001, 0.3)),
    st.one_of(HOSTILE, st.floats(0.01, 1.0)),
    st.sampled_from(["rust", "python"]),
)
def test_kinematics_never_panic(state, commands, dt, tau, backend):
    for fn in (
        lambda: tn.UnicycleModel(tau, 0.1).rollout(state, commands, dt, backend=backend),
        lambda: tn.UnicycleModel(0.2, tau).rollout_batch(state, commands, dt, backend=backend),
        lambda: tn.UnicycleModel().step(state, commands, dt, backend=backend),
    ):
        try:
            out = fn()
        except tn.TrinavError:
            continue
        except BaseException as exc:  # noqa: B036
            pytest.fail(f"{type(exc).__name__}: {exc}")
        assert out.dtype == np.float64


# --- the GIL -------------------------------------------------------------------------------------


def counts_while_inside(work):
    """Run `work` in a thread; count the main thread's loop iterations while it is inside."""
    state = {"inside": False, "done": False, "error": None}
    count = 0

    def run():
        try:
            state["inside"] = True
            work()
        except BaseException as exc:  # noqa: B036 - reported in the main thread
            state["error"] = exc
        finally:
            state["inside"] = False
            state["done"] = True

    thread = threading.Thread(target=run)
    thread.start()
    while not state["done"]:
        if state["inside"]:
            count += 1
    thread.join()
    if state["error"] is not None:
        raise state["error"]
    return count


@pytest.mark.skipif(
    not getattr(sys, "_is_gil_enabled", lambda: True)(), reason="free-threaded build: no GIL"
)
def test_rust_calls_release_the_gil():
    rng = np.random.default_rng(2024)
    occ = rng.random((1500, 1500)) < 0.2
    occ[0, 0] = occ[-1, -1] = False
    grid = tn.OccupancyGrid(occ, resolution=1.0)
    start, goal = grid.cell_center(0, 0), grid.cell_center(1499, 1499)

    def plan():
        try:
            tn.astar(grid, start, goal)
        except tn.NoPathError:  # still a full search; the timing is what matters here
            pass

    during_astar = counts_while_inside(plan)
    # Control: a C call of similar length that holds the GIL. The main thread only gets a
    # switch interval or two around it, whatever its length.
    during_gil_holder = counts_while_inside(lambda: sum(range(30_000_000)))
    assert during_astar > 1000
    assert during_astar > 3 * during_gil_holder, (during_astar, during_gil_holder)
