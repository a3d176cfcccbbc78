"""Readers for the MovingAI grid benchmark formats (https://movingai.com/benchmarks/).

``.map``: a header (``type``, ``height``, ``width``, ``map``) then `height` rows of `width`
characters; ``.`` ``G`` ``S`` are passable, ``@`` ``O`` ``T`` ``W`` (and anything else) are
blocked. ``.scen``: ``version 1`` then tab-separated rows
``bucket map width height start_x start_y goal_x goal_y optimal_length``. Both tolerate
CRLF line endings and a missing final newline. Malformed content raises
:class:`~trinav.errors.InvalidInputError` naming the file (and line); OS errors (a missing
file) propagate. Files are read whole, so their size is bounded first: a map file may hold
at most twice the grid cell limit in bytes (plus 1 MiB), a scenario file 64 MiB.

Grids come back with resolution 1 and origin (0, 0), ``occupied[y, x]``: the file's row y is
grid row y (so the picture is flipped vertically in world coordinates, which changes no
path length). The centre of the map's cell ``(x, y)`` is world point ``(x + 0.5, y + 0.5)``.
:func:`trinav.load_map` reads a ``.map`` file the same way, as a :class:`~trinav.GridMap`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from os import PathLike
from pathlib import Path as FsPath

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._validate import short
from ..errors import InvalidInputError
from .grid import MAX_CELLS, OccupancyGrid

PASSABLE = b".GS"  # every other character (byte) is blocked
#: Largest ``.map`` file read (bytes): the largest grid, a line break per row, a header.
MAX_MAP_BYTES = 2 * _core.MAX_CELLS + (1 << 20)
#: Largest ``.scen`` file read (bytes).
MAX_SCEN_BYTES = 64 << 20


@dataclass(frozen=True)
class MovingAIScenario:
    """One row of a ``.scen`` file; coordinates are map cells (x = column, y = row)."""

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float

    @property
    def start_xy(self) -> tuple[float, float]:
        """World coordinates of the start cell centre on a grid from :func:`load_map`."""
        return (self.start[0] + 0.5, self.start[1] + 0.5)

    @property
    def goal_xy(self) -> tuple[float, float]:
        """World coordinates of the goal cell centre on a grid from :func:`load_map`."""
        return (self.goal[0] + 0.5, self.goal[1] + 0.5)


def _checked(path: str | PathLike[str], limit: int) -> FsPath:
    """`path` as a Path, refused when it is not a path or its file exceeds `limit` bytes."""
    try:
        p = FsPath(path)
    except TypeError:
        raise InvalidInputError(f"path must be a str or os.PathLike, got {short(path)}") from None
    size = p.stat().st_size
    if size > limit:
        raise InvalidInputError(f"{p}: {size} bytes, more than the {limit} this reader takes")
    return p


def _lines(path: str | PathLike[str], limit: int) -> list[str]:
    text = _checked(path, limit).read_text(encoding="ascii", errors="replace")
    return [line.rstrip("\r") for line in text.split("\n")]


def read_cells(path: str | PathLike[str]) -> NDArray[np.bool_]:
    """The blocked cells of a MovingAI ``.map`` file, ``occupied[y, x]`` (file row y = row y).

    A few bytes per cell beyond the file itself; a header asking for more than
    :data:`~trinav.planning.grid.MAX_CELLS` cells is refused before the rows are read.
    """
    # Bytes, not text: a byte that is not ASCII is one (blocked) cell, as it would be one
    # replacement character after decoding.
    data = _checked(path, MAX_MAP_BYTES).read_bytes()
    lines = [line.rstrip(b"\r") for line in data.split(b"\n")]
    header: dict[bytes, bytes] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != b"map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        i += 1
    try:
        height, width = int(header[b"height"]), int(header[b"width"])
    except (KeyError, ValueError):
        raise InvalidInputError(f"{path}: missing or bad 'height'/'width' header") from None
    if height < 1 or width < 1:
        raise InvalidInputError(f"{path}: 'height' and 'width' must be >= 1, got {height}, {width}")
    if height * width > MAX_CELLS:
        raise InvalidInputError(
            f"{path}: height {height} x width {width} exceeds the grid limit of {MAX_CELLS} cells"
        )
    rows = lines[i + 1 : i + 1 + height]
    if len(rows) != height or any(len(r) < width for r in rows):
        raise InvalidInputError(
            f"{path}: expected {height} rows of {width} characters after 'map', "
            f"got {len(rows)} rows"
        )
    chars = np.frombuffer(b"".join(r[:width] for r in rows), dtype=np.uint8)
    passable = np.isin(chars, np.frombuffer(PASSABLE, dtype=np.uint8))
    return ~passable.reshape(height, width)


def load_map(path: str | PathLike[str]) -> OccupancyGrid:
    """Read a MovingAI ``.map`` file as an :class:`OccupancyGrid` (resolution 1)."""
    return OccupancyGrid(read_cells(path), resolution=1.0, origin=(0.0, 0.0))


def load_scenarios(path: str | PathLike[str]) -> list[MovingAIScenario]:
    """Read every row of a MovingAI ``.scen`` file (version 1). Sizes must be positive,
    coordinates and lengths non-negative, lengths finite."""
    out = []
    for n, line in enumerate(_lines(path, MAX_SCEN_BYTES)):
        if not line.strip() or line.lower().startswith("version"):
            continue
        f = line.split("\t") if "\t" in line else line.split()
        if len(f) != 9:
            raise InvalidInputError(f"{path}:{n + 1}: expected 9 fields, got {len(f)}")
        try:
            row = MovingAIScenario(
                bucket=int(f[0]),
                map_name=f[1],
                width=int(f[2]),
                height=int(f[3]),
                start=(int(f[4]), int(f[5])),
                goal=(int(f[6]), int(f[7])),
                optimal_length=float(f[8]),
            )
        except ValueError as exc:
            raise InvalidInputError(f"{path}:{n + 1}: {exc}") from None
        if row.width < 1 or row.height < 1 or min(*row.start, *row.goal) < 0:
            raise InvalidInputError(
                f"{path}:{n + 1}: sizes must be >= 1 and coordinates >= 0, got width "
                f"{row.width}, height {row.height}, start {row.start}, goal {row.goal}"
            )
        if not (math.isfinite(row.optimal_length) and row.optimal_length >= 0.0):
            raise InvalidInputError(
                f"{path}:{n + 1}: optimal_length must be finite and >= 0, got {short(f[8])}"
            )
        out.append(row)
    return out
