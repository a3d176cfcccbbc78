"""Occupancy maps from files: ROS ``map_server`` maps (YAML + PGM/PNG image), a PNG or PGM
image alone, a NumPy ``.npy`` array and MovingAI ``.map`` files, read as a :class:`GridMap`;
:func:`save_map` writes a ROS map back.

Every map follows the project's grid convention: ``occupied[row, col]`` with row = y index,
row 0 at the bottom (at `origin`); image row 0 is the top of a picture, so images are flipped
vertically on reading (and on writing).

A cell is free only when ROS ``map_server`` would publish 0 for it; the cells it would
publish as unknown (-1) are in ``unknown`` *and* in ``occupied`` (a robot must not plan
through space nobody has seen), and so are the graded cells of the ``scale`` and ``raw``
modes (1 to 100). The pixel rules are those of ``nav2_map_server`` (``map_io.cpp``); see
``docs/maps.md`` for the exact rules and where ROS 1 differs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from os import PathLike
from pathlib import Path as FsPath
from typing import Any, Union

import numpy as np
from numpy.typing import NDArray

from .._validate import bool_grid, point, positive, short
from ..errors import InvalidInputError
from . import movingai
from .grid import MAX_CELLS, OccupancyGrid
from .world import World

PathArg = Union[str, "PathLike[str]"]

DEFAULT_RESOLUTION = 0.05
"""Resolution (m per cell) of an image or array read without one."""
DEFAULT_OCCUPIED_THRESH = 0.65
"""``occupied_thresh`` of an image read without a YAML file (nav2's map_saver default)."""
DEFAULT_FREE_THRESH = 0.196
"""``free_thresh`` of an image read without a YAML file: ROS 1 map_saver's, which keeps a SLAM
map's unknown grey (205, p = 50/255 = 0.196) unknown. (nav2's map_saver writes 0.25, with
which 205 reads as free: pass ``free_thresh=0.25`` for that.)"""
MAX_YAML_BYTES = 1 << 20
"""Map YAML files larger than this are refused unread."""
MODES = ("trinary", "scale", "raw")

# What save_map writes: the grey levels and thresholds of the ROS 1 map_saver, with which
# the unknown grey reads back as unknown (p(205) = 0.19608 > 0.196).
SAVE_FREE, SAVE_OCCUPIED, SAVE_UNKNOWN = 254, 0, 205
SAVE_OCCUPIED_THRESH, SAVE_FREE_THRESH = 0.65, 0.196

IMAGE_SUFFIXES = (".pgm", ".png", ".ppm", ".pnm", ".bmp")
_PIL_FORMATS = ("PNG", "PPM", "BMP")  # the only decoders Pillow may try
_YAML_SUFFIXES = (".yaml", ".yml")

UNKNOWN = -1  # the ROS occupancy value of an unknown cell (nav_msgs/OccupancyGrid)


@dataclass(frozen=True, eq=False, repr=False)
class GridMap:
    """An occupancy map read from a file: cells, their size and where they lie.

    Attributes:
        occupied: read-only bool ``(rows, cols)``, row = y index, row 0 at the bottom (at
            `origin`). **Unknown cells are occupied too**: a robot must not plan through them
            (an `unknown` given at construction is or-ed in).
        resolution: cell edge length (m).
        origin: world ``(x, y)`` (m) of the outer corner of cell ``(0, 0)``.
        unknown: read-only bool ``(rows, cols)`` of the cells the map marks unknown, or None
            when it marks none.
        source: the file the map was read from, or None.
        name: a label (the file's stem for a map read from a file).

    The centre of cell ``(row, col)`` is ``origin + ((col + 0.5) * resolution,
    (row + 0.5) * resolution)``. The arrays are copies: the caller's are never frozen.
    """

    occupied: NDArray[np.bool_]
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)
    unknown: NDArray[np.bool_] | None = None
    source: FsPath | None = None
    name: str = ""

    def __post_init__(self) -> None:
        occ = np.array(bool_grid("occupied", self.occupied), dtype=np.bool_, copy=True)
        if occ.size > MAX_CELLS:
            raise InvalidInputError(
                f"occupied has {occ.shape[0]} x {occ.shape[1]} cells, more than the grid "
                f"limit of {MAX_CELLS}"
            )
        unk = None
        if self.unknown is not None:
            unk = np.array(bool_grid("unknown", self.unknown), dtype=np.bool_, copy=True)
            if unk.shape != occ.shape:
                raise InvalidInputError(
                    f"unknown must have the shape of occupied {occ.shape}, got {unk.shape}"
                )
            if unk.any():
                occ |= unk
                unk.setflags(write=False)
            else:
                unk = None
        occ.setflags(write=False)
        set_ = object.__setattr__
        set_(self, "occupied", occ)
        set_(self, "unknown", unk)
        set_(self, "resolution", positive("resolution", self.resolution))
        set_(self, "origin", point("origin", self.origin))
        set_(self, "source", None if self.source is None else FsPath(self.source))
        if not isinstance(self.name, str):
            raise InvalidInputError(f"name must be a str, got {short(self.name)}")

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        rows, cols = self.occupied.shape
        return rows, cols

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` (m) covered by the map."""
        rows, cols = self.shape
        ox, oy = self.origin
        return (ox, ox + cols * self.resolution, oy, oy + rows * self.resolution)

    def grid(self) -> OccupancyGrid:
        """A new :class:`OccupancyGrid` of `occupied` (unknown cells included, no inflation)
        at the map's resolution and origin."""
        return OccupancyGrid(self.occupied, self.resolution, self.origin)

    def world(self) -> World:
        """The map as a :class:`~trinav.planning.world.World`: its occupied cells (unknown
        included) as exact boxes, its extent as the bounds (:meth:`World.from_occupancy`).
        Distances, collisions and the lidar then see the map's own cells. Built once."""
        cached = self.__dict__.get("_world")
        if cached is None:
            cached = World.from_occupancy(self.occupied, self.resolution, self.origin)
            object.__setattr__(self, "_world", cached)
        return cached

    def __repr__(self) -> str:
        rows, cols = self.shape
        n_unknown = 0 if self.unknown is None else int(self.unknown.sum())
        source = "" if self.source is None else f", source={str(self.source)!r}"
        return (
            f"GridMap({self.name!r}, {rows} x {cols} cells, resolution={self.resolution} m, "
            f"origin={self.origin}, {int(self.occupied.sum())} occupied "
            f"({n_unknown} unknown){source})"
        )


# --- load ----------------------------------------------------------------------------------


def load_map(
    path: PathArg,
    *,
    resolution: float | None = None,
    origin: Any = None,
    occupied_thresh: float | None = None,
    free_thresh: float | None = None,
    negate: bool | int | None = None,
) -> GridMap:
    """Read an occupancy map, the format chosen by the file's extension.

    - ``.yaml`` / ``.yml``: a ROS ``map_server`` map. Its fields ``image`` (relative to the
      YAML file's folder, or absolute), ``resolution``, ``origin`` ``[x, y, yaw]``,
      ``negate``, ``occupied_thresh``, ``free_thresh`` are required, ``mode`` (``trinary``,
      ``scale``, ``raw``) is optional (``trinary``), as in ROS. A keyword given here
      overrides the file's field. A nonzero ``yaw`` is refused: grids are axis-aligned.
    - ``.pgm`` (P2 or P5, 8 or 16 bits), ``.png`` (grey, grey + alpha, RGB, RGBA, palette,
      8 or 16-bit grey), ``.ppm``, ``.pnm``, ``.bmp``: an image alone, read as a ``trinary``
      ROS map with `resolution` (default 0.05 m), `origin` (default (0, 0)),
      `occupied_thresh` (0.65), `free_thresh` (0.196) and `negate` (0).
    - ``.npy``: a 2-D array, row 0 at the bottom (as ``nav_msgs/OccupancyGrid`` data
      reshaped to ``(height, width)``): bool (True = occupied), or integers -1..100 (0 free,
      -1 unknown, anything else occupied; so 0/1 flags work too). `resolution` (0.05 m) and
      `origin` ((0, 0)) apply; the thresholds and `negate` do not and are refused.
    - ``.map``: a MovingAI map (:func:`trinav.movingai.read_cells`): resolution 1, origin
      (0, 0), file row y = grid row y, so that ``.scen`` coordinates keep working; no keyword
      applies.

    Pixel rules (``nav2_map_server``): a pixel's shade is the mean of its colour channels
    (``trinary`` mode averages the alpha channel in too, as ROS does); ``p = (255 - mean) /
    255`` (``mean / 255`` when negated; 65535 for 16-bit images). ``trinary``: occupied when
    ``p > occupied_thresh``, free when ``p < free_thresh``, else unknown. ``scale``: any
    transparency is unknown, then as trinary, with the cells between the thresholds graded
    1..100 by ROS and occupied here. ``raw``: the shade as a value 0..255: 0 free, 1..100
    occupied, above 100 unknown (thresholds and alpha unused; negate refused: ROS 1 and nav2
    disagree on it).

    Raises :class:`~trinav.errors.InvalidInputError` naming the file and the field or value:
    bad or missing fields, thresholds outside [0, 1] or ``free_thresh >= occupied_thresh``,
    unreadable or truncated images, an image larger than
    :data:`~trinav.planning.grid.MAX_CELLS` cells (checked on the header, before any pixel
    is decoded; Pillow's own decompression-bomb limit, ``PIL.Image.MAX_IMAGE_PIXELS``
    doubled, about 179 M pixels by default, refuses earlier), a YAML file over 1 MB, an
    unknown extension. A missing `path` raises :class:`FileNotFoundError`.
    """
    p = _path(path)
    suffix = p.suffix.lower()
    keywords = {
        "resolution": resolution,
        "origin": origin,
        "occupied_thresh": occupied_thresh,
        "free_thresh": free_thresh,
        "negate": negate,
    }
    given = {k: v for k, v in keywords.items() if v is not None}
    if suffix in _YAML_SUFFIXES:
        return _load_ros(p, given)
    if suffix in IMAGE_SUFFIXES:
        params = _image_params(p, given)
        values = _read_image(p, p, params)
        return _from_values(values, params, p)
    if suffix == ".npy":
        _refuse(p, given, ("occupied_thresh", "free_thresh", "negate"), "a .npy array")
        return _load_npy(p, given)
    if suffix == ".map":
        _refuse(p, given, tuple(keywords), "a MovingAI .map (resolution 1, origin (0, 0))")
        occ = movingai.read_cells(p)
        return _fresh(occ, None, 1.0, (0.0, 0.0), p)
    expected = ", ".join((*_YAML_SUFFIXES, *IMAGE_SUFFIXES, ".npy", ".map"))
    raise InvalidInputError(f"{p}: unknown map file extension {suffix!r} (expected {expected})")


def _path(path: Any) -> FsPath:
    try:
        return FsPath(path)
    except TypeError:
        raise InvalidInputError(f"path must be a str or os.PathLike, got {short(path)}") from None


def _fresh(
    occupied: NDArray[np.bool_],
    unknown: NDArray[np.bool_] | None,
    resolution: float,
    origin: tuple[float, float],
    source: FsPath,
) -> GridMap:
    """A GridMap of arrays the readers just made and hold nowhere else, without the copies
    of the public constructor (they would double the peak memory of a large map). The
    arguments are valid already: ``occupied`` holds ``unknown`` and fits in MAX_CELLS."""
    m = object.__new__(GridMap)
    occupied = np.ascontiguousarray(occupied)
    occupied.setflags(write=False)
    if unknown is not None:
        if unknown.any():
            unknown = np.ascontiguousarray(unknown)
            unknown.setflags(write=False)
        else:
            unknown = None
    fields = dict(occupied=occupied, resolution=resolution, origin=origin, unknown=unknown)
    for name, value in {**fields, "source": source, "name": source.stem}.items():
        object.__setattr__(m, name, value)
    return m


@dataclass(frozen=True)
class _Params:
    resolution: float
    origin: tuple[float, float]
    occupied_thresh: float
    free_thresh: float
    negate: bool
    mode: str


def _refuse(p: FsPath, given: dict[str, Any], names: tuple[str, ...], what: str) -> None:
    bad = [n for n in names if n in given]
    if bad:
        raise InvalidInputError(f"{p}: {', '.join(bad)} does not apply to {what}")


def _number(where: str, value: Any) -> float:
    # YAML scalars: numbers, or strings that read as numbers (yaml-cpp, which ROS uses,
    # parses '1e-3' that PyYAML leaves a string); never booleans.
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, str)):
        raise InvalidInputError(f"{where} must be a number, got {short(value)}")
    try:
        x = float(value)
    except ValueError:
        raise InvalidInputError(f"{where} must be a number, got {short(value)}") from None
    if not math.isfinite(x):
        raise InvalidInputError(f"{where} must be finite, got {short(value)}")
    return x


def _params(p: FsPath, fields: dict[str, Any], src: dict[str, str]) -> _Params:
    """Validate the map parameters; ``src[name]`` says where each came from (messages)."""

    def where(name: str) -> str:
        return f"{p}: {src[name]}"

    res = _number(where("resolution"), fields["resolution"])
    if res <= 0.0:
        raise InvalidInputError(f"{where('resolution')} must be > 0, got {res}")
    raw_origin = fields["origin"]
    n_origin = 3 if src["origin"].startswith("field") else 2
    if isinstance(raw_origin, np.ndarray):
        raw_origin = raw_origin.tolist()
    if not isinstance(raw_origin, (list, tuple)) or len(raw_origin) != n_origin:
        shape = "[x, y, yaw]" if n_origin == 3 else "(x, y)"
        raise InvalidInputError(f"{where('origin')} must be {shape}, got {short(raw_origin)}")
    names = ("x", "y", "yaw")
    org = [_number(f"{where('origin')} {names[i]}", v) for i, v in enumerate(raw_origin)]
    if n_origin == 3 and org[2] != 0.0:
        raise InvalidInputError(
            f"{where('origin')} yaw must be 0 (grids are axis-aligned; rotate the map "
            f"image instead), got {org[2]}"
        )
    occ = _number(where("occupied_thresh"), fields["occupied_thresh"])
    free = _number(where("free_thresh"), fields["free_thresh"])
    for name, t in (("occupied_thresh", occ), ("free_thresh", free)):
        if not 0.0 <= t <= 1.0:
            raise InvalidInputError(f"{where(name)} must be in [0, 1], got {t}")
    if free >= occ:
        raise InvalidInputError(
            f"{p}: free_thresh ({free}) must be smaller than occupied_thresh ({occ})"
        )
    neg = fields["negate"]
    if isinstance(neg, (bool, np.bool_)) or (
        isinstance(neg, (int, np.integer)) and int(neg) in (0, 1)
    ):
        negate = bool(neg)
    else:
        raise InvalidInputError(f"{where('negate')} must be 0 or 1, got {short(neg)}")
    mode = fields["mode"]
    if mode not in MODES:
        raise InvalidInputError(f"{where('mode')} must be one of {MODES}, got {short(mode)}")
    if mode == "raw" and negate:
        raise InvalidInputError(
            f"{p}: negate 1 with mode raw is ambiguous (ROS 1 map_server negates raw "
            "values, nav2 does not); negate the image instead"
        )
    return _Params(res, (org[0], org[1]), occ, free, negate, str(mode))


def _image_params(p: FsPath, given: dict[str, Any]) -> _Params:
    defaults = {
        "resolution": DEFAULT_RESOLUTION,
        "origin": (0.0, 0.0),
        "occupied_thresh": DEFAULT_OCCUPIED_THRESH,
        "free_thresh": DEFAULT_FREE_THRESH,
        "negate": 0,
        "mode": "trinary",
    }
    fields = {**defaults, **given}
    return _params(p, fields, {k: f"keyword {k}" for k in fields})


def _load_ros(p: FsPath, given: dict[str, Any]) -> GridMap:
    yaml = _yaml()
    with open(p, "rb") as f:
        raw = f.read(MAX_YAML_BYTES + 1)
    if len(raw) > MAX_YAML_BYTES:
        raise InvalidInputError(f"{p}: map YAML file larger than {MAX_YAML_BYTES} bytes")
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        doc = yaml.load(raw.decode("utf-8"), Loader=loader)
    except UnicodeDecodeError as exc:
        raise InvalidInputError(f"{p}: not UTF-8 text ({exc})") from None
    except yaml.YAMLError as exc:
        raise InvalidInputError(f"{p}: unreadable YAML: {exc}") from None
    if not isinstance(doc, dict) or "image" not in doc:
        raise InvalidInputError(
            f"{p}: not a ROS map_server map: expected a mapping with an 'image' field"
        )
    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise InvalidInputError(f"{p}: field 'image' must be a file name, got {short(image)}")
    fields: dict[str, Any] = {"mode": "trinary"}
    src = {"mode": "field 'mode'"}
    for name in ("resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"):
        if name in given:
            fields[name], src[name] = given[name], f"keyword {name}"
        elif name in doc:
            fields[name], src[name] = doc[name], f"field {name!r}"
        elif name != "mode":
            raise InvalidInputError(
                f"{p}: missing field {name!r} (required by ROS map_server; or pass {name}=)"
            )
    params = _params(p, fields, src)
    image_path = FsPath(image).expanduser()
    if not image_path.is_absolute():
        image_path = p.parent / image_path
    values = _read_image(image_path, p, params)
    return _from_values(values, params, p)


def _from_values(values: NDArray[np.int8], params: _Params, p: FsPath) -> GridMap:
    # ROS occupancy values in image order -> the project's row order (row 0 at the bottom).
    values = values[::-1]
    unknown = values == UNKNOWN
    return _fresh(values != 0, unknown, params.resolution, params.origin, p)


def _read_image(image_path: FsPath, p: FsPath, params: _Params) -> NDArray[np.int8]:
    """The ROS occupancy value (-1, 0..100) of each pixel, in image order (row 0 on top)."""
    from PIL import Image

    label = str(image_path) if image_path == p else f"image {str(image_path)!r} (field 'image')"
    try:
        im = Image.open(image_path, formats=_PIL_FORMATS)
    except FileNotFoundError:
        if image_path == p:
            raise
        raise InvalidInputError(f"{p}: {label}: no such file") from None
    except Image.DecompressionBombError as exc:
        raise InvalidInputError(f"{p}: {label} is too large: {exc}") from None
    except MemoryError:
        raise
    except Exception as exc:  # Pillow's errors: OSError, SyntaxError, ValueError, ...
        raise InvalidInputError(f"{p}: {label}: cannot read image: {exc}") from None
    with im:
        width, height = im.size
        if width * height > MAX_CELLS or width < 1 or height < 1:
            raise InvalidInputError(
                f"{p}: {label} is {width} x {height} pixels; a map must have between 1 and "
                f"{MAX_CELLS} cells"
            )
        try:
            key, divisor, maxval, alpha = _pixels(im, params.mode == "trinary")
        except InvalidInputError as exc:
            raise InvalidInputError(f"{p}: {label}: {exc}") from None
        except MemoryError:
            raise
        except Exception as exc:
            raise InvalidInputError(f"{p}: {label}: cannot decode image: {exc}") from None
    values = _lut(params, divisor, maxval)[key]
    if params.mode == "scale" and alpha is not None:
        values[alpha != maxval] = UNKNOWN  # nav2: any transparency is unknown in scale mode
    return values


def _pixels(im: Any, alpha_in_mean: bool) -> tuple[NDArray[Any], int, int, NDArray[Any] | None]:
    """Decode `im` into ``key = sum of the channels averaged``, the number of them (the
    pixel's mean is ``key / divisor``), the channel maximum and the alpha channel (or None).
    """
    mode = im.mode
    if mode == "1":
        im, mode = im.convert("L"), "L"
    elif mode == "P":
        has_alpha = "transparency" in im.info
        mode = "RGBA" if has_alpha else "RGB"
        im = im.convert(mode)
    elif mode == "PA":
        im, mode = im.convert("RGBA"), "RGBA"
    if mode.startswith("I"):  # 16-bit grey (Pillow: "I;16*" from PNG, "I" from PGM)
        a = np.asarray(im)
        if a.ndim != 2 or int(a.min()) < 0 or int(a.max()) > 0xFFFF:
            raise InvalidInputError(f"image mode {mode} with values outside 0..65535")
        return a.astype(np.uint16, copy=False), 1, 0xFFFF, None
    if mode not in ("L", "LA", "RGB", "RGBA"):
        raise InvalidInputError(f"unsupported image mode {mode!r}")
    a = np.asarray(im)
    if mode == "L":
        return a, 1, 255, None  # uint8 indexes the table as it is
    # Colour: the mean of R, G, B (grey + alpha: the grey counts for all three, as ROS reads
    # it as RGBA); trinary mode averages the alpha in too (nav2: "to preserve existing
    # behavior"; opaque = 255).
    alpha = a[..., -1] if mode in ("LA", "RGBA") else None
    if mode == "LA":
        key = a[..., 0].astype(np.uint16) * np.uint16(3)
    else:
        key = a[..., 0].astype(np.uint16)
        key += a[..., 1]
        key += a[..., 2]
    divisor = 3
    if alpha is not None and alpha_in_mean:
        key += alpha
        divisor = 4
    return key, divisor, 255, alpha


def _lut(params: _Params, divisor: int, maxval: int) -> NDArray[np.int8]:
    """ROS occupancy value of each channel sum ``0 .. divisor * maxval``."""
    mean = np.arange(divisor * maxval + 1, dtype=np.float64) / divisor
    if params.mode == "raw":
        # nav2: round(shade * 255), kept when 0..100, else unknown; negate is refused.
        pct = np.floor(mean / maxval * 255.0 + 0.5)
        return np.where(pct <= 100.0, pct, UNKNOWN).astype(np.int8)
    occ = mean / maxval if params.negate else (maxval - mean) / maxval
    hi, lo = params.occupied_thresh, params.free_thresh
    if params.mode == "trinary":
        between = np.full(mean.shape, UNKNOWN, dtype=np.float64)
    else:  # scale: graded between the thresholds (free_thresh < occupied_thresh always)
        between = np.rint((occ - lo) / (hi - lo) * 100.0)
    return np.where(occ > hi, 100.0, np.where(occ < lo, 0.0, between)).astype(np.int8)


def _load_npy(p: FsPath, given: dict[str, Any]) -> GridMap:
    fields = {
        "resolution": given.get("resolution", DEFAULT_RESOLUTION),
        "origin": given.get("origin", (0.0, 0.0)),
        "occupied_thresh": DEFAULT_OCCUPIED_THRESH,
        "free_thresh": DEFAULT_FREE_THRESH,
        "negate": 0,
        "mode": "trinary",
    }
    params = _params(p, fields, {k: f"keyword {k}" for k in fields})
    _check_npy_header(p)
    try:
        arr = np.load(p, allow_pickle=False)
    except MemoryError:
        raise
    except Exception as exc:
        raise InvalidInputError(f"{p}: cannot read .npy array: {exc}") from None
    if arr.dtype == np.bool_:
        return _fresh(np.ascontiguousarray(arr), None, params.resolution, params.origin, p)
    # min/max first: no comparison of an unsigned array with -1.
    if int(arr.min()) < UNKNOWN or int(arr.max()) > 100:
        wide = arr.astype(np.int64)
        idx = tuple(int(i) for i in np.argwhere((wide < UNKNOWN) | (wide > 100))[0])
        raise InvalidInputError(
            f"{p}: occupancy values must be -1 (unknown) or 0..100, got {arr[idx]} at "
            f"(row, col) {idx}"
        )
    unknown = arr == UNKNOWN if arr.dtype.kind == "i" else None
    return _fresh(arr != 0, unknown, params.resolution, params.origin, p)


def _check_npy_header(p: FsPath) -> None:
    """Refuse a .npy file by its header (shape, dtype, length) before reading the data."""
    fmt = np.lib.format
    with open(p, "rb") as f:
        try:
            version = fmt.read_magic(f)
            if version == (1, 0):
                shape, _, dtype = fmt.read_array_header_1_0(f)
            elif version == (2, 0):
                shape, _, dtype = fmt.read_array_header_2_0(f)
            else:
                raise ValueError(f"unsupported .npy format version {version}")
        except ValueError as exc:
            raise InvalidInputError(f"{p}: not a readable .npy file: {exc}") from None
        data_start = f.tell()
    if len(shape) != 2:
        raise InvalidInputError(f"{p}: the array must be 2-D, got shape {shape}")
    rows, cols = shape
    if rows * cols > MAX_CELLS or rows < 1 or cols < 1:
        raise InvalidInputError(
            f"{p}: shape {shape}: a map must have between 1 and {MAX_CELLS} cells"
        )
    if dtype.kind not in "biu" or dtype.fields is not None or dtype.subdtype is not None:
        raise InvalidInputError(
            f"{p}: the array must hold bools or integers (-1..100), got dtype {dtype}"
        )
    expected = data_start + rows * cols * dtype.itemsize
    size = p.stat().st_size
    if size != expected:
        raise InvalidInputError(
            f"{p}: file is {size} bytes, its header announces {expected} (truncated or padded)"
        )


def _yaml() -> Any:
    # Imported lazily (and untyped: PyYAML ships no stubs) so `import trinav` stays light.
    import importlib

    return importlib.import_module("yaml")


# --- save ----------------------------------------------------------------------------------


def save_map(grid_map: GridMap, path: PathArg) -> FsPath:
    """Write `grid_map` as a ROS ``map_server`` map: the YAML file `path` (``.yaml`` or
    ``.yml``) and beside it a PGM image (P5, 8-bit) of the same stem, in ``trinary`` mode
    with ROS 1 map_saver's grey levels (free 254, occupied 0, unknown 205) and thresholds
    (0.65, 0.196), so that :func:`load_map` (and ROS) read back the same cells. Returns the
    YAML path. Overwrites both files.
    """
    from PIL import Image

    if not isinstance(grid_map, GridMap):
        raise InvalidInputError(f"grid_map must be a trinav.GridMap, got {type(grid_map).__name__}")
    p = _path(path)
    if p.suffix.lower() not in _YAML_SUFFIXES:
        raise InvalidInputError(f"{p}: a map is saved as a .yaml or .yml file")
    image_path = p.with_suffix(".pgm")
    pixels = np.full(grid_map.shape, SAVE_FREE, dtype=np.uint8)
    pixels[grid_map.occupied] = SAVE_OCCUPIED
    if grid_map.unknown is not None:
        pixels[grid_map.unknown] = SAVE_UNKNOWN
    Image.fromarray(np.ascontiguousarray(pixels[::-1])).save(image_path, format="PPM")
    x, y = grid_map.origin
    meta = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": grid_map.resolution,
        "origin": [x, y, 0.0],
        "negate": 0,
        "occupied_thresh": SAVE_OCCUPIED_THRESH,
        "free_thresh": SAVE_FREE_THRESH,
    }
    # PyYAML writes floats with repr() (adding '.0' to a bare exponent), so they read back
    # exactly.
    text = _yaml().safe_dump(meta, sort_keys=False, default_flow_style=None, width=1 << 16)
    p.write_text(text, encoding="utf-8")
    return p
