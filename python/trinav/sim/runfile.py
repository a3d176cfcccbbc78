"""Saved runs: a :class:`~trinav.sim.result.NavResult` as one NPZ file, and back.

The file is a NumPy ``.npz`` archive (a zip of ``.npy`` arrays, compressed) that loads with
``allow_pickle=False``: it holds numbers, never Python objects. Its ``header`` member is a
``uint8`` array of UTF-8 JSON text:

- ``format`` (``"trinav-run"``), ``format_version`` (:data:`FORMAT_VERSION`) and
  ``trinav_version``, the version that wrote it;
- ``fields``: how each field of the NavResult is stored (below);
- ``values``: the fields kept in the JSON: the scalars (``success``, ``reason``,
  ``replans``, ...), ``metrics``, ``replan_log``, ``outcome``, ``robot``
  (:meth:`Robot.to_dict`), ``architecture``, ``config`` (the :class:`NavConfig`, every
  field, nested configurations included) and ``scenario`` (:meth:`Scenario.to_dict`);
- ``arrays``: the dtype and shape of every other member, checked on loading.

A field holding an array is a member of its name (``times``, ``states``, ``setpoints``,
..., ``scans``); a mapping of arrays one member per key (``layer_times.dwa``); a list of
arrays (``dwa_trajectories``, ``mpc_trajectories``) is stored flat as ``<name>.data``
(the arrays' elements, concatenated) and ``<name>.shapes`` (one row per array); a list
of ``(time, array)`` (``fan``, ``paths``) as those and ``<name>.times``; the track log
as ``tracks.times``, ``tracks.counts`` (tracks per scan) and one array per
:class:`Track` field (``tracks.position``, ...). Configurations are JSON with tags for
TriNav dataclasses, enums, tuples and arrays (:func:`encode`); only classes of the
``trinav`` package are rebuilt, through their own validating constructors. Floats are
written as they are (binary in the arrays, the shortest round-tripping decimal in the
JSON), so a saved run loads back bit for bit.

Reading is bounded: the archive's members are checked against :data:`MAX_FILE_BYTES`
(uncompressed) before they are read, each array's header against the size its member
holds, and every array against the header's list. A file of another format version, a
damaged or truncated file, or one that is not a saved run raises :class:`RunFileError`
naming the file and the problem.
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import io
import json
import math
import os
import zipfile
import zlib
from collections.abc import Mapping
from os import PathLike
from pathlib import Path
from typing import IO, Any, Union

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from ..errors import InvalidInputError, RunFileError
from ..robot import Robot
from ..sensing.tracking import Track
from .result import NavResult
from .scenario import Scenario

__all__ = ["FORMAT", "FORMAT_VERSION", "MAX_FILE_BYTES", "RunFileError", "save", "load"]

FORMAT = "trinav-run"
#: Version of the file layout; a file of another version is refused.
FORMAT_VERSION = 1
#: Largest uncompressed size (bytes) of a run file that is read (a long run with a
#: 360-beam lidar at 10 Hz writes about 3 kB per simulated second).
MAX_FILE_BYTES = 4 << 30

PathArg = Union[str, "PathLike[str]"]


#: Trailing shapes the navigator's arrays must have on loading (None: any size on that axis).
_SHAPES: dict[str, tuple[int | None, ...]] = {
    "times": (None,),
    "states": (None, 5),
    "setpoints": (None, 2),
    "filtered_setpoints": (None, 2),
    "motor_signals": (None, 2),
    "plan_times": (None,),
    "dwa_commands": (None, 2),
    "mpc_commands": (None, 2),
    "global_path": (None, 2),
    "simplified_path": (None, 2),
    "scan_times": (None,),
    "scan_poses": (None, 3),
    "beam_angles": (None,),
    "sensed": (None, 3),
}
_TRACK_FIELDS = tuple(f.name for f in dataclasses.fields(Track))


# --- writing ----------------------------------------------------------------------------------


def save(result: NavResult, path: PathArg) -> Path:
    """Write `result` to `path` (``.npz`` is not appended); returns the path. The file is
    written beside its final name and moved into place, so a reader never sees half a file."""
    target = Path(os.fspath(path))
    data = to_bytes(result)
    tmp = target.with_name(f"{target.name}.{os.getpid()}.tmp")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def to_bytes(result: NavResult) -> bytes:
    """The run file of `result`, in memory (what :func:`save` writes)."""
    if not isinstance(result, NavResult):
        raise InvalidInputError(f"result must be a trinav.NavResult, got {type(result).__name__}")
    arrays: dict[str, NDArray[Any]] = {}
    kinds: dict[str, str] = {}
    values: dict[str, Any] = {}
    # Every field, by the kind of its value, so that a field added to NavResult is saved too.
    for f in dataclasses.fields(result):
        name, value = f.name, getattr(result, f.name)
        kind = _kind(name, value)
        kinds[name] = kind
        if kind == "array":
            arrays[name] = np.asarray(value)
        elif kind == "arrays":
            values[name] = list(value)
            for key, a in value.items():
                arrays[f"{name}.{key}"] = np.asarray(a)
        elif kind == "list":
            _pack(arrays, name, list(value))
        elif kind == "timed":
            arrays[f"{name}.times"] = np.array([t for t, _ in value], dtype=np.float64)
            _pack(arrays, name, [a for _, a in value])
        elif kind == "tracks":
            _pack_tracks(arrays, value)
        elif kind == "scenario":
            values[name] = value.to_dict()
        else:
            try:
                values[name] = encode(value)
            except InvalidInputError as exc:
                raise InvalidInputError(f"result.{name}: {exc}") from None
    header: dict[str, Any] = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "trinav_version": __version__,
        "fields": kinds,
        "values": values,
        "arrays": {k: [v.dtype.str, list(v.shape)] for k, v in arrays.items()},
    }
    try:
        text = json.dumps(header, allow_nan=True)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"result: cannot write its header: {exc}") from None
    buf = io.BytesIO()
    members: dict[str, Any] = {"header": np.frombuffer(text.encode("utf-8"), dtype=np.uint8)}
    members.update(arrays)
    np.savez_compressed(buf, **members)
    return buf.getvalue()


def _kind(name: str, value: Any) -> str:
    """How a NavResult field is stored: ``array``, ``arrays`` (a mapping of names to
    arrays), ``list`` (of arrays), ``timed`` (``(time, array)`` pairs), ``tracks``,
    ``scenario`` or ``json`` (:func:`encode`)."""
    if isinstance(value, np.ndarray):
        return "array"
    if isinstance(value, Scenario):
        return "scenario"
    if (
        isinstance(value, Mapping)
        and value
        and all(isinstance(v, np.ndarray) for v in value.values())
    ):
        return "arrays"
    if isinstance(value, list) and value:
        if all(isinstance(v, np.ndarray) for v in value):
            return "list"
        pairs = all(isinstance(v, tuple) and len(v) == 2 for v in value)
        if pairs and all(isinstance(a, np.ndarray) for _, a in value):
            return "timed"
        if pairs and all(
            isinstance(ts, list) and all(isinstance(t, Track) for t in ts) for _, ts in value
        ):
            return "tracks"
    return "json"


def _pack(arrays: dict[str, NDArray[Any]], name: str, items: list[Any]) -> None:
    """A list of arrays of one dtype and one number of axes as ``.data`` (their elements
    concatenated) and ``.shapes``."""
    items = [np.asarray(a) for a in items]
    dtypes = {a.dtype for a in items}
    ndims = {a.ndim for a in items}
    if len(dtypes) > 1 or len(ndims) > 1:
        raise InvalidInputError(
            f"result.{name}: the arrays must share a dtype and a number of axes to be saved, "
            f"got {sorted(str(d) for d in dtypes)} and {sorted(ndims)}"
        )
    dtype = dtypes.pop() if dtypes else np.dtype(np.float64)
    ndim = ndims.pop() if ndims else 0
    arrays[f"{name}.shapes"] = np.array([a.shape for a in items], dtype=np.int64).reshape(
        len(items), ndim
    )
    data = [a.ravel() for a in items]
    arrays[f"{name}.data"] = np.concatenate(data) if data else np.zeros(0, dtype)


def _pack_tracks(arrays: dict[str, NDArray[Any]], log: list[tuple[float, list[Track]]]) -> None:
    arrays["tracks.times"] = np.array([t for t, _ in log], dtype=np.float64)
    arrays["tracks.counts"] = np.array([len(ts) for _, ts in log], dtype=np.int64)
    flat = [tr for _, ts in log for tr in ts]
    shapes = {"position": (2,), "velocity": (2,), "covariance": (4, 4)}
    kinds = {"id": np.int64, "hits": np.int64, "confirmed": np.bool_}
    for name in _TRACK_FIELDS:
        shape = shapes.get(name, ())
        values = [getattr(tr, name) for tr in flat]
        dtype = kinds.get(name, np.float64)
        arrays[f"tracks.{name}"] = np.array(values, dtype=dtype).reshape((len(flat), *shape))


# --- reading ----------------------------------------------------------------------------------


def load(path: PathArg) -> NavResult:
    """The :class:`NavResult` saved in `path`; raises :class:`RunFileError` (or
    FileNotFoundError) naming the file."""
    p = Path(os.fspath(path))
    with open(p, "rb") as f:
        return _read(f, str(p))


def from_bytes(data: bytes, name: str = "<bytes>") -> NavResult:
    """The :class:`NavResult` of a run file held in memory (what :func:`to_bytes` gives)."""
    return _read(io.BytesIO(data), name)


def _read(f: IO[bytes], name: str) -> NavResult:
    def fail(problem: str) -> RunFileError:
        return RunFileError(f"{name}: {problem}")

    try:
        zf = zipfile.ZipFile(f)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise fail(f"not a saved trinav run (not an NPZ archive: {exc})") from None
    with zf:
        try:
            members = {i.filename: i for i in zf.infolist()}
            total = sum(i.file_size for i in members.values())
            if total > MAX_FILE_BYTES:
                raise fail(
                    f"holds {total} bytes uncompressed, more than the limit "
                    f"(trinav.sim.runfile.MAX_FILE_BYTES = {MAX_FILE_BYTES})"
                )
            if "header.npy" not in members:
                raise fail("not a saved trinav run (no header)")
            raw = _member(zf, members["header.npy"], fail)
            try:
                header = json.loads(raw.tobytes().decode("utf-8"))
            except (UnicodeDecodeError, ValueError) as exc:
                raise fail(f"damaged header ({exc})") from None
            if not isinstance(header, dict) or header.get("format") != FORMAT:
                raise fail("not a saved trinav run (its header names no trinav-run format)")
            version = header.get("format_version")
            if version != FORMAT_VERSION:
                raise fail(
                    f"format version {version!r}, written by trinav "
                    f"{header.get('trinav_version', '?')}; this trinav ({__version__}) reads "
                    f"version {FORMAT_VERSION}"
                )
            listed = header.get("arrays")
            if not isinstance(listed, dict):
                raise fail("damaged header (no list of arrays)")
            arrays: dict[str, NDArray[Any]] = {}
            for key, spec in listed.items():
                info = members.get(f"{key}.npy")
                if info is None:
                    raise fail(f"damaged: the array {key!r} is missing")
                a = _member(zf, info, fail)
                if [a.dtype.str, list(a.shape)] != spec:
                    raise fail(
                        f"damaged: the array {key!r} is {a.dtype.str} {list(a.shape)}, its "
                        f"header says {spec}"
                    )
                arrays[key] = a
            return _result(header, arrays, fail)
        except RunFileError:
            raise
        except (zipfile.BadZipFile, OSError, EOFError, zlib.error) as exc:
            raise fail(f"damaged ({type(exc).__name__}: {exc})") from None
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise fail(f"damaged or not a saved run ({type(exc).__name__}: {exc})") from None


def _member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, fail: Any) -> NDArray[Any]:
    """One ``.npy`` member, its declared size checked before anything is allocated."""
    with zf.open(info) as fp:
        try:
            version = np.lib.format.read_magic(fp)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(fp)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(fp)
            else:
                raise ValueError(f"npy version {version}")
        except ValueError as exc:
            raise fail(f"damaged: the member {info.filename!r} is not an array ({exc})") from None
        if dtype.hasobject:
            raise fail(f"damaged: the member {info.filename!r} holds Python objects")
        need = math.prod(shape) * dtype.itemsize
        if need > info.file_size:
            raise fail(
                f"damaged: the member {info.filename!r} declares {need} bytes of data in "
                f"{info.file_size}"
            )
    with zf.open(info) as fp:
        return np.lib.format.read_array(fp, allow_pickle=False)


def _result(header: dict[str, Any], arrays: dict[str, NDArray[Any]], fail: Any) -> NavResult:
    kinds, values = header["fields"], header["values"]
    known = {f.name: f for f in dataclasses.fields(NavResult)}
    unknown = sorted(set(kinds) - set(known))
    if unknown:
        raise fail(f"holds fields this trinav's NavResult lacks: {unknown}")
    kwargs: dict[str, Any] = {}
    for name, kind in kinds.items():
        if kind == "array":
            a = arrays[name]
            shape = _SHAPES.get(name)
            if shape is not None and (
                a.ndim != len(shape) or any(n not in (None, s) for n, s in zip(shape, a.shape))
            ):
                raise fail(f"damaged: {name} has shape {a.shape}")
            kwargs[name] = a
        elif kind == "arrays":
            kwargs[name] = {k: arrays[f"{name}.{k}"] for k in values[name]}
        elif kind == "list":
            kwargs[name] = _unpack(arrays, name, fail)
        elif kind == "timed":
            items = _unpack(arrays, name, fail)
            times = arrays[f"{name}.times"]
            if len(times) != len(items):
                raise fail(f"damaged: {name} has {len(items)} arrays and {len(times)} times")
            kwargs[name] = [(float(t), a) for t, a in zip(times, items)]
        elif kind == "tracks":
            kwargs[name] = _unpack_tracks(arrays, fail)
        elif kind == "scenario":
            kwargs[name] = Scenario.from_dict(values[name])
        elif kind == "json":
            kwargs[name] = decode(values[name])
        else:
            raise fail(f"damaged header (field {name!r} of kind {kind!r})")
    missing = [
        n
        for n, f in known.items()
        if n not in kwargs
        and f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING
    ]
    if missing:
        raise fail(f"damaged: the fields {missing} are missing")
    return NavResult(**kwargs)


def _unpack(arrays: dict[str, NDArray[Any]], name: str, fail: Any) -> list[NDArray[Any]]:
    data, shapes = arrays[f"{name}.data"], arrays[f"{name}.shapes"]
    if data.ndim != 1 or shapes.ndim != 2 or shapes.dtype != np.int64 or (shapes < 0).any():
        raise fail(f"damaged: {name} has a bad layout")
    sizes = np.prod(shapes, axis=1, dtype=np.int64)
    if int(sizes.sum()) != len(data):
        raise fail(f"damaged: {name} holds {len(data)} numbers, its shapes {int(sizes.sum())}")
    ends = np.cumsum(sizes)
    return [
        data[e - s : e].reshape(tuple(int(n) for n in shape))
        for s, e, shape in zip(sizes, ends, shapes)
    ]


def _unpack_tracks(arrays: dict[str, NDArray[Any]], fail: Any) -> list[tuple[float, list[Track]]]:
    times, counts = arrays["tracks.times"], arrays["tracks.counts"]
    columns = {n: arrays[f"tracks.{n}"] for n in _TRACK_FIELDS}
    n = int(counts.sum()) if len(counts) else 0
    if len(times) != len(counts) or (counts < 0).any():
        raise fail("damaged: the track log has a bad layout")
    if any(len(c) != n for c in columns.values()):
        raise fail("damaged: the track log's fields differ in length")
    tracks = [
        Track(**{k: (c[i] if c.ndim > 1 else c[i].item()) for k, c in columns.items()})
        for i in range(n)
    ]
    out, start = [], 0
    for t, count in zip(times, counts):
        out.append((float(t), tracks[start : start + int(count)]))
        start += int(count)
    return out


# --- configurations as JSON -------------------------------------------------------------------


def encode(value: Any) -> Any:
    """`value` (a configuration: TriNav dataclasses and enums, numbers, strings, tuples,
    mappings, arrays) as JSON types with tags that :func:`decode` reads back."""
    if isinstance(value, enum.Enum):  # first: a str enum is a str too
        return {"__enum__": _class_name(type(value)), "value": encode(value.value)}
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, Robot):
        return {"__robot__": value.to_dict()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            "__class__": _class_name(type(value)),
            "fields": {
                f.name: encode(getattr(value, f.name)) for f in dataclasses.fields(value) if f.init
            },
        }
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise InvalidInputError("a configuration array must hold numbers, not objects")
        return {"__ndarray__": value.tolist(), "dtype": value.dtype.str, "shape": value.shape}
    if isinstance(value, tuple):
        return {"__tuple__": [encode(v) for v in value]}
    if isinstance(value, list):
        return [encode(v) for v in value]
    if isinstance(value, Mapping):
        if not all(isinstance(k, str) for k in value):
            raise InvalidInputError("a configuration mapping must have string keys")
        return {"__dict__": {k: encode(v) for k, v in value.items()}}
    raise InvalidInputError(f"a configuration value of type {type(value).__name__} cannot be saved")


def decode(data: Any) -> Any:
    """The value :func:`encode` gave `data` for; classes only of the ``trinav`` package."""
    if isinstance(data, list):
        return [decode(v) for v in data]
    if not isinstance(data, dict):
        return data
    if "__robot__" in data:
        return Robot.from_dict(data["__robot__"])
    if "__enum__" in data:
        cls = _class(data["__enum__"])
        if not (isinstance(cls, type) and issubclass(cls, enum.Enum)):
            raise ValueError(f"{data['__enum__']} is not an enum")
        return cls(decode(data["value"]))
    if "__class__" in data:
        cls = _class(data["__class__"])
        if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
            raise ValueError(f"{data['__class__']} is not a dataclass")
        return cls(**{k: decode(v) for k, v in data["fields"].items()})
    if "__ndarray__" in data:
        dtype = np.dtype(data["dtype"])
        if dtype.hasobject:
            raise ValueError("an object array")
        return np.array(data["__ndarray__"], dtype=dtype).reshape(data["shape"])
    if "__tuple__" in data:
        return tuple(decode(v) for v in data["__tuple__"])
    if "__dict__" in data:
        return {k: decode(v) for k, v in data["__dict__"].items()}
    raise ValueError(f"an untagged mapping {sorted(data)[:5]}")


def _class_name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _class(name: Any) -> Any:
    """The class ``module:qualname`` of the trinav package (nothing else is imported)."""
    if not isinstance(name, str) or ":" not in name:
        raise ValueError(f"bad class name {name!r}")
    module, qual = name.split(":", 1)
    if module.split(".")[0] != "trinav" or "reference" in module.split("."):
        raise ValueError(f"class {name!r} is not of the trinav package")
    obj: Any = importlib.import_module(module)
    for part in qual.split("."):
        obj = getattr(obj, part)
    return obj
