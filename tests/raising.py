"""What a call raises, for the tests of bad input."""

from __future__ import annotations

import pytest


def raised_by(fn, *args, **kwargs) -> BaseException:
    """The exception `fn` raises (failing the test if none), caught as BaseException so that
    a pyo3 PanicException (a BaseException) is reported instead of aborting the run."""
    try:
        fn(*args, **kwargs)
    except BaseException as exc:  # noqa: B036 - we want to see panics too
        assert type(exc).__name__ != "PanicException", f"Rust panic: {exc}"
        return exc
    pytest.fail(f"{getattr(fn, '__name__', fn)} raised nothing")
