"""The type stubs of the Rust extension (``trinav/_core.pyi``) match what it defines:
mypy's stubtest compares the stub's names, signatures and classes with the compiled module.
Needs mypy (``pip install ".[dev]"``); skipped without it."""

from __future__ import annotations

import subprocess
import sys

import pytest


def test_core_stubs_match_the_extension():
    pytest.importorskip("mypy.stubtest", reason="stubtest comes with mypy: pip install .[dev]")
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "trinav._core"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
