"""Shared fixtures: the MovingAI data folder, a checker for A* paths, and a runner for the
cases that could hang, abort or eat the machine's memory (Python code in a fresh process
under an address-space cap, ``RLIMIT_AS``, and a timeout, so that such a failure fails the
test instead of killing the run).

The MovingAI benchmark files are part of the project's contract (``shared/data/movingai``
beside the repository, see ``shared/data/movingai/SOURCES.md``). Tests that need them fail,
never skip, when the folder is missing. Set ``TRINAV_MOVINGAI_DIR`` to use another copy.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
MOVINGAI_ENV = "TRINAV_MOVINGAI_DIR"
SQRT_2 = math.sqrt(2.0)


def movingai_dir_path() -> Path:
    """Where the MovingAI files are expected (whether or not they exist)."""
    env = os.environ.get(MOVINGAI_ENV)
    if env:
        return Path(env).expanduser().resolve()
    return (REPO_ROOT / ".." / "shared" / "data" / "movingai").resolve()


@pytest.fixture(scope="session")
def movingai_dir() -> Path:
    """The MovingAI data folder; fails the requesting test loudly when it is absent."""
    path = movingai_dir_path()
    if not path.is_dir() or not any(path.glob("*.map")):
        pytest.fail(
            f"MovingAI benchmark data not found at {path} (no *.map files). It is part of the "
            f"project's contract: expected <repo>/../shared/data/movingai, or set "
            f"{MOVINGAI_ENV} to the folder.",
            pytrace=False,
        )
    return path


def pytest_generate_tests(metafunc):
    """Parametrize `movingai_map` over the map file names: the module's ``EXPECTED_MAPS``
    plus every ``*.map`` in the folder (an expected file that is missing then fails)."""
    if "movingai_map" in metafunc.fixturenames:
        names = set(getattr(metafunc.module, "EXPECTED_MAPS", ()))
        folder = movingai_dir_path()
        if folder.is_dir():
            names.update(p.name for p in folder.glob("*.map"))
        if not names:
            names = {"<no MovingAI maps found>"}
        metafunc.parametrize("movingai_map", sorted(names, key=str.lower))


def _check_path(grid, path, start_cell, goal_cell, *, allow_corner_cutting=False):
    """Assert that `path` is a legal 8-connected move sequence on `grid` from `start_cell` to
    `goal_cell` (both ``(row, col)``), and that its cost is the recount of its moves.

    Returns ``(n_straight, n_diagonal)``.
    """
    cells = np.asarray(path.cells)
    occ = np.asarray(grid.occupied)
    rows, cols = occ.shape
    res = grid.resolution
    assert cells.dtype == np.int64, cells.dtype
    assert cells.ndim == 2 and cells.shape[1] == 2 and len(cells) >= 1, cells.shape
    assert tuple(cells[0]) == tuple(start_cell), (cells[0], start_cell)
    assert tuple(cells[-1]) == tuple(goal_cell), (cells[-1], goal_cell)
    r, c = cells[:, 0], cells[:, 1]
    assert ((r >= 0) & (r < rows) & (c >= 0) & (c < cols)).all(), "cell outside the grid"
    assert not occ[r, c].any(), f"path visits occupied cells {cells[occ[r, c]].tolist()}"

    d = np.diff(cells, axis=0)
    adr, adc = np.abs(d[:, 0]), np.abs(d[:, 1])
    assert (np.maximum(adr, adc) == 1).all(), "consecutive cells are not distinct 8-neighbours"
    diag = (adr == 1) & (adc == 1)
    if diag.any():
        r0, c0 = r[:-1][diag], c[:-1][diag]
        r1, c1 = r[1:][diag], c[1:][diag]
        side_a = ~occ[r1, c0]  # (r + dr, c)
        side_b = ~occ[r0, c1]  # (r, c + dc)
        ok = (side_a | side_b) if allow_corner_cutting else (side_a & side_b)
        bad = np.flatnonzero(diag)[~ok]
        assert ok.all(), f"diagonal steps cut a corner at path indices {bad.tolist()}"
    # A path never revisits a cell (it would not be shortest).
    flat = r * cols + c
    assert len(np.unique(flat)) == len(flat), "path revisits a cell"

    n_diag = int(diag.sum())
    n_straight = len(d) - n_diag
    recount = res * (n_straight + n_diag * SQRT_2)
    assert math.isclose(path.cost, recount, rel_tol=1e-12, abs_tol=1e-12 * res), (
        path.cost,
        recount,
    )

    # points are the cell centres: origin + ((col + 0.5) res, (row + 0.5) res).
    pts = np.asarray(path.points)
    assert pts.dtype == np.float64 and pts.shape == cells.shape
    ox, oy = grid.origin
    np.testing.assert_allclose(pts[:, 0], ox + (c + 0.5) * res, rtol=0, atol=1e-9 * res)
    np.testing.assert_allclose(pts[:, 1], oy + (r + 0.5) * res, rtol=0, atol=1e-9 * res)
    return n_straight, n_diag


@pytest.fixture(scope="session")
def check_path():
    """The path checker (see ``_check_path``), as a fixture so test modules need no import."""
    return _check_path


#: Address space of a capped child (bytes): NumPy, SciPy and the extension take about
#: 0.5 GB of it at import; the reported failures took 2.4 and 2.9 GB.
CAP = 1536 << 20


def _run_capped(
    code: str,
    *,
    timeout: float = 120.0,
    memory: int | None = None,
    memory_mb: int | None = None,
    cwd: str | None = None,
    **popen,
) -> subprocess.CompletedProcess[str]:
    """Run `code` (dedented) in a fresh Python with its address space capped at `memory`
    bytes (or `memory_mb` MiB; default :data:`CAP`) and a wall-clock `timeout` (s): a crash,
    a runaway allocation or a hang then fails the calling test instead of the whole run.
    Returns the CompletedProcess (text output); a timeout fails the test."""
    limit = memory if memory is not None else (memory_mb << 20 if memory_mb else CAP)
    prologue = f"import resource\nresource.setrlimit(resource.RLIMIT_AS, ({limit}, {limit}))\n"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", PYTHONFAULTHANDLER="1")
    try:
        return subprocess.run(
            [sys.executable, "-c", prologue + textwrap.dedent(code)],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
            cwd=cwd,
            **popen,
        )
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"no answer within {timeout} s; output so far: {exc.stderr!r}"[-2000:])


@pytest.fixture(scope="session")
def run_capped():
    """``run_capped(code, timeout=120, memory=CAP, cwd=None)``: run `code` with ``python -c``
    under the cap; returns the CompletedProcess (text), fails the test on a timeout."""
    return _run_capped


def _interrupt_when_ready(code: str, *, wait: float = 0.5) -> tuple[str, str, float]:
    """Start `code` in a fresh Python under a 3 GiB address-space cap; once it prints
    ``ready``, wait `wait` s and send SIGINT. Returns its ``(stdout, stderr)`` after it
    exits (within 60 s) and the monotonic time the signal was sent."""
    import signal
    import time

    def cap():
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))

    child = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ, OPENBLAS_NUM_THREADS="1"),
        preexec_fn=cap,
    )
    try:
        assert child.stdout is not None and child.stderr is not None
        assert child.stdout.readline().strip() == "ready", child.stderr.read()
        time.sleep(wait)
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
    finally:
        child.kill()
    return out, err, sent


@pytest.fixture(scope="session")
def interrupt_when_ready():
    """``interrupt_when_ready(code, wait=0.5) -> (stdout, stderr, sent)``: run `code` capped,
    SIGINT it `wait` s after it prints ``ready`` (for the Ctrl-C tests of long searches)."""
    return _interrupt_when_ready


@pytest.fixture(scope="session")
def run_ok(run_capped):
    """Like `run_capped`, and assert that the child exited 0 (else show its stderr)."""

    def run(code: str, **kw):
        proc = run_capped(code, **kw)
        assert proc.returncode == 0, (proc.returncode, proc.stdout[-3000:], proc.stderr[-3000:])
        return proc

    return run
