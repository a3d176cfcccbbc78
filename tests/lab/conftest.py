"""A runner for the cases that could hang, abort or eat the machine's memory: Python code in
a fresh process under an address-space cap (``RLIMIT_AS``) and a timeout, so that such a
failure fails the test instead of killing the run."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

#: Address space of a capped child (bytes): NumPy, SciPy and the extension take about
#: 0.5 GB of it at import; the reported failures took 2.4 and 2.9 GB.
CAP = 1536 << 20


def _run_capped(
    code: str, *, timeout: float = 120.0, memory: int = CAP, cwd: str | None = None
) -> subprocess.CompletedProcess[str]:
    prologue = f"import resource\nresource.setrlimit(resource.RLIMIT_AS, ({memory}, {memory}))\n"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", PYTHONFAULTHANDLER="1")
    try:
        return subprocess.run(
            [sys.executable, "-c", prologue + textwrap.dedent(code)],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
            cwd=cwd,
        )
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"no answer within {timeout} s; output so far: {exc.stderr!r}"[-2000:])


@pytest.fixture(scope="session")
def run_capped():
    """``run_capped(code, timeout=120, memory=CAP, cwd=None)``: run `code` with ``python -c``
    under the cap; returns the CompletedProcess (text), fails the test on a timeout."""
    return _run_capped


@pytest.fixture(scope="session")
def run_ok(run_capped):
    """Like `run_capped`, and assert that the child exited 0 (else show its stderr)."""

    def run(code: str, **kw):
        proc = run_capped(code, **kw)
        assert proc.returncode == 0, (proc.returncode, proc.stdout[-3000:], proc.stderr[-3000:])
        return proc

    return run
