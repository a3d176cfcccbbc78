"""Argument checks shared by the Python front-end and the reference twins.

Each helper returns the value converted to the form the core expects, or raises
:class:`~trinav.errors.InvalidInputError` with a message naming the argument and the value.
"""

from __future__ import annotations

import math
import operator
import reprlib
from enum import Enum
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidInputError

_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = 60
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 8


def short(value: Any, limit: int = 60) -> str:
    """A repr of `value` for an error message, at most `limit` characters; its cost is
    bounded too (a few levels, a few items each), whatever the size of `value`."""
    try:
        text = _REPR.repr(value)
    except Exception:  # a broken __repr__ must not hide the real error
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def finite(name: str, value: Any) -> float:
    """A finite float, or raise."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a number, got {short(value)}") from None
    except OverflowError:  # an integer beyond float range
        x = math.inf if value > 0 else -math.inf
    if not math.isfinite(x):
        raise InvalidInputError(f"{name} must be finite, got {x}")
    return x


def positive(name: str, value: Any) -> float:
    """A finite float > 0, or raise."""
    x = finite(name, value)
    if x <= 0.0:
        raise InvalidInputError(f"{name} must be > 0, got {x}")
    return x


def non_negative(name: str, value: Any) -> float:
    """A finite float >= 0, or raise."""
    x = finite(name, value)
    if x < 0.0:
        raise InvalidInputError(f"{name} must be >= 0, got {x}")
    return x


def as_array(name: str, value: Any) -> NDArray[Any]:
    """``np.asarray(value)``, or raise (ragged lists and the like) naming `name`."""
    try:
        return np.asarray(value)
    except Exception as exc:
        raise InvalidInputError(f"{name} must be an array of numbers: {short(exc, 120)}") from None


def float_array(
    name: str,
    value: Any,
    shape: tuple[int | None, ...],
    components: tuple[str, ...] | None = None,
) -> NDArray[np.float64]:
    """A C-contiguous finite float64 array of `shape` (None = any length), or raise.

    `components` names the entries of the last axis, for messages ("state theta ...").
    """
    # The common case (the loops hand their own arrays back every cycle): such an array
    # is returned as it is, as the checks below would return it, without their overhead.
    if type(value) is np.ndarray and value.dtype is _F64 and value.flags.c_contiguous:
        got = value.shape
        if (
            got == shape
            or (
                len(got) == len(shape)
                and all(want is None or g == want for g, want in zip(got, shape))
            )
        ) and _sum_is_finite(value):
            return value
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged lists and the like
        raise InvalidInputError(f"{name} must be an array of numbers: {exc}") from None
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)
    ):
        raise InvalidInputError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    if arr.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(arr.shape, shape)
    ):
        want_s = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise InvalidInputError(f"{name} must have shape {want_s}, got {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        idx = tuple(int(i) for i in bad)
        if components is not None:
            where = f" at index {idx}" if len(idx) > 1 else ""
            raise InvalidInputError(
                f"{name} {components[idx[-1]]} must be finite, got {arr[idx]}{where}"
            )
        raise InvalidInputError(f"{name} must be finite, got {arr[idx]} at index {idx}")
    return arr


_F64 = np.dtype(np.float64)


def _sum_is_finite(value: NDArray[np.float64]) -> bool:
    """A quick sufficient test that every entry is finite: a non-finite entry makes the sum
    inf or nan. False can also mean finite entries whose sum overflows; the full check
    settles those. A few entries summed as Python floats (which never warn, whatever
    ``np.seterr`` says) cost a third of a ufunc call."""
    if value.size <= 16:
        return math.isfinite(sum(value.tolist() if value.ndim == 1 else value.ravel().tolist()))
    return bool(np.isfinite(value).all())


def finite_pair(name: str, value: Any, components: tuple[str, str]) -> tuple[float, float]:
    """Two finite floats from a length-2 sequence or array, or raise (naming the entry)."""
    if isinstance(value, np.ndarray) and value.shape == (2,) and value.dtype.kind in "fiu":
        a, b = value.tolist()
    elif isinstance(value, (tuple, list)) and len(value) == 2:
        a, b = value
    else:
        arr = float_array(name, value, (2,), components)
        return float(arr[0]), float(arr[1])
    return finite(f"{name} {components[0]}", a), finite(f"{name} {components[1]}", b)


STATE = ("x", "y", "theta", "v", "omega")
COMMAND = ("v", "omega")


_FLOATS = (float, np.float64)


def point(name: str, value: Any) -> tuple[float, float]:
    """A finite 2-D point ``(x, y)``, or raise."""
    if type(value) is tuple and len(value) == 2:  # the common case, a goal as a tuple
        x, y = value
        if type(x) in _FLOATS and type(y) in _FLOATS and math.isfinite(x) and math.isfinite(y):
            return float(x), float(y)
    arr = float_array(name, value, (2,))
    return float(arr[0]), float(arr[1])


def integer(name: str, value: Any) -> int:
    """An integer (Python or NumPy, not a bool), or raise: a float such as 1.0 is refused
    rather than truncated."""
    if isinstance(value, (bool, np.bool_)):
        raise InvalidInputError(f"{name} must be an integer, got {short(value)}")
    try:
        return operator.index(value)
    except TypeError:
        raise InvalidInputError(f"{name} must be an integer, got {short(value)}") from None


def flag(name: str, value: Any) -> bool:
    """A bool (Python or NumPy), or raise: ``"no"`` or ``0.5`` do not silently mean True."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise InvalidInputError(f"{name} must be True or False, got {short(value)}")


def bool_grid(name: str, value: Any, max_cells: int | None = None) -> NDArray[np.bool_]:
    """A non-empty C-contiguous 2-D bool array; integer arrays of 0/1 are accepted. The
    shape is checked against `max_cells` before anything is converted or copied (an array
    already bool and C-contiguous comes back as it is)."""
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:  # ragged nested lists and the like
        raise InvalidInputError(f"{name} must be a 2-D array of 0/1 or bools: {exc}") from None
    if arr.ndim != 2:
        raise InvalidInputError(f"{name} must be a 2-D array, got shape {arr.shape}")
    if arr.size == 0:
        raise InvalidInputError(f"{name} must have at least one cell, got shape {arr.shape}")
    if max_cells is not None and arr.size > max_cells:
        raise InvalidInputError(
            f"{name} of shape {arr.shape} has {arr.size} cells, more than {max_cells}"
        )
    if arr.dtype != np.bool_:
        if not np.issubdtype(arr.dtype, np.integer) or not np.isin(arr, (0, 1)).all():
            raise InvalidInputError(
                f"{name} must be a bool array (or integers 0/1), got dtype {arr.dtype}"
            )
    return np.ascontiguousarray(arr, dtype=np.bool_)


def ranges(value: Any, n: int, *, allow_inf: bool = False, like: str = "") -> NDArray[np.float64]:
    """Lidar ranges (m) as a C-contiguous float64 ``(n,)`` array: values >= 0 or NaN (a
    dropped beam), and infinities too with `allow_inf`. `like` names what fixes the shape
    (for the message)."""
    try:
        arr = np.asarray(value)
    except Exception as exc:
        raise InvalidInputError(f"ranges must be an array of numbers: {short(exc, 120)}") from None
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)
    ):
        raise InvalidInputError(f"ranges must hold real numbers, got dtype {arr.dtype}")
    if arr.shape != (n,):
        hint = f" like {like}" if like else ""
        raise InvalidInputError(f"ranges must have shape ({n},){hint}, got {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    bad = arr < 0.0 if allow_inf else (arr < 0.0) | np.isinf(arr)
    if bad.any():
        k = int(np.argmax(bad))
        rule = ">= 0" if allow_inf else ">= 0 and finite (or nan)"
        raise InvalidInputError(f"ranges: range {k} must be {rule}, got {arr[k]}")
    return arr


#: Names of a disk row's entries (see :func:`disks`).
DISK = ("x", "y", "r", "vx", "vy")
#: Most disks a local planner takes (the core's ``dwa::MAX_DISKS``).
MAX_DISKS = 1 << 16


def disks(value: Any) -> NDArray[np.float64]:
    """Circles a local planner avoids besides its world, as a C-contiguous ``(m, 5)``
    float64 array of rows ``(x, y, r, vx, vy)`` (m, m/s; ``r >= 0``): `value` is None (no
    disks), ``(m, 3)`` rows ``(x, y, r)`` (at rest) or ``(m, 5)`` rows; else raise."""
    if value is None:
        return np.zeros((0, 5))
    arr = as_array("disks", value)
    if arr.ndim == 2 and arr.shape[1] == 3:
        arr = float_array("disks", arr, (None, 3), DISK[:3])
        arr = np.hstack([arr, np.zeros((len(arr), 2))])
    else:
        arr = float_array("disks", arr, (None, 5), DISK)
    if len(arr) > MAX_DISKS:
        raise InvalidInputError(f"disks must hold at most {MAX_DISKS} rows, got {len(arr)}")
    if (arr[:, 2] < 0).any():
        k = int(np.argmax(arr[:, 2] < 0))
        raise InvalidInputError(f"disks radius must be >= 0, got {arr[k, 2]} at row {k}")
    return arr


E = TypeVar("E", bound=Enum)


def member(name: str, value: Any, kind: type[E], *, optional: bool = False) -> E:
    """`value` as a member of the enum `kind` (a member or its value), or raise naming the
    options (``optional``: the message says None is allowed too; the caller handles it)."""
    try:
        return kind(value)
    except ValueError:
        options = ", ".join(repr(m.value) for m in kind)
        either = "None or one of" if optional else "one of"
        raise InvalidInputError(f"{name} must be {either} {options}, got {short(value)}") from None


def choice(name: str, value: Any, options: tuple[str, ...]) -> str:
    """One of `options`, or raise."""
    if not isinstance(value, str) or value not in options:
        raise InvalidInputError(f"{name} must be one of {options}, got {short(value)}")
    return str(value)


BACKENDS = ("rust", "python")


def backend(value: Any) -> str:
    """``"rust"`` or ``"python"``, or raise."""
    return choice("backend", value, BACKENDS)
