"""tn.load_map, tn.save_map and tn.GridMap: every format against an expectation written from
the ROS map_server rules, the conventions (vertical flip, origin), every refusal, a save/load
round trip, the office map, and huge headers refused without decoding.

The expectation (`ros_value`) is a scalar, per-pixel transcription of the rules of
``nav2_map_server``'s ``map_io.cpp`` as ``docs/maps.md`` quotes them; the test images are
written by hand (PGM) or by Pillow (PNG) and read back by the loader.
"""

from __future__ import annotations

import importlib.util
import math
import re
import struct
import subprocess
import sys
import tempfile
import textwrap
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from scipy import ndimage

import trinav as tn
from trinav.planning import maps as maps_module

REPO = Path(__file__).resolve().parents[2]
OFFICE_DIR = REPO / "scenarios" / "maps"


# --------------------------------------------------------------------------- expectations


def ros_value(
    channels: tuple[int, ...],
    *,
    mode: str = "trinary",
    negate: bool = False,
    occ_th: float = 0.65,
    free_th: float = 0.25,
    has_alpha: bool = False,
    maxval: int = 255,
) -> int:
    """What map_server publishes for one pixel: -1, 0..100. `channels` are (grey,),
    (grey, alpha), (r, g, b) or (r, g, b, alpha)."""
    colour = list(channels[:3]) if len(channels) >= 3 else [channels[0]] * 3
    alpha = channels[-1] if has_alpha else None
    if mode == "trinary" and alpha is not None:
        colour.append(alpha)  # ROS averages the alpha in, in trinary mode
    mean = sum(colour) / len(colour)
    if mode == "raw":
        v = math.floor(mean / maxval * 255 + 0.5)
        return v if v <= 100 else -1
    if mode == "scale" and alpha is not None and alpha != maxval:
        return -1
    p = mean / maxval if negate else (maxval - mean) / maxval
    if p > occ_th:
        return 100
    if p < free_th:
        return 0
    if mode == "trinary":
        return -1
    return round((p - free_th) / (occ_th - free_th) * 100)  # rint: half to even


def expected_cells(pixels: np.ndarray, **rules) -> tuple[np.ndarray, np.ndarray]:
    """(occupied, unknown) in grid order from an image array (rows, cols[, channels])."""
    h, w = pixels.shape[:2]
    values = np.empty((h, w), dtype=int)
    for i in range(h):
        for j in range(w):
            px = pixels[i, j]
            values[i, j] = ros_value(tuple(int(c) for c in np.atleast_1d(px)), **rules)
    values = values[::-1]  # image row 0 is the top of the map
    return values != 0, values == -1


def assert_cells(m: tn.GridMap, occupied: np.ndarray, unknown: np.ndarray) -> None:
    np.testing.assert_array_equal(m.occupied, occupied)
    if unknown.any():
        assert m.unknown is not None
        np.testing.assert_array_equal(m.unknown, unknown)
    else:
        assert m.unknown is None


# --------------------------------------------------------------------------- writers


def write_pgm(path: Path, pixels: np.ndarray, *, plain: bool = False, maxval: int = 255) -> Path:
    """A PGM written by hand: P5 (binary, big-endian for 16 bits) or P2 (plain text)."""
    h, w = pixels.shape
    header = f"P{2 if plain else 5}\n# written by test_maps\n{w} {h}\n{maxval}\n".encode()
    if plain:
        body = "\n".join(" ".join(str(int(v)) for v in row) for row in pixels).encode() + b"\n"
    else:
        body = pixels.astype(">u2" if maxval > 255 else np.uint8).tobytes()
    path.write_bytes(header + body)
    return path


def write_png(path: Path, pixels: np.ndarray, mode: str | None = None) -> Path:
    im = Image.fromarray(pixels)
    if mode is not None:
        im = im.convert(mode)
    im.save(path, format="PNG")
    return path


def write_yaml(path: Path, **fields) -> Path:
    base = {
        "resolution": 0.05,
        "origin": "[0.0, 0.0, 0.0]",
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.25,
    }
    base.update(fields)
    lines = [f"{k}: {v}" for k, v in base.items() if v is not None]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


GREY_LEVELS = np.arange(256, dtype=np.uint8).reshape(16, 16)


def P(v: int) -> float:
    """The occupancy probability of grey level v (not negated), as the rule computes it."""
    return (255 - v) / 255


# --------------------------------------------------------------------------- trinary, grey

THRESHOLDS = [
    pytest.param(0.65, 0.25, id="nav2-defaults"),
    pytest.param(0.65, 0.196, id="ros1-defaults"),
    pytest.param(P(89), P(200), id="at-pixels-89-200"),
    # For grey 68 (90), 1 - v/255 (nav2's arithmetic) is one ulp above (below) (255 - v)/255:
    # these pin the documented formula, under which both levels are unknown.
    pytest.param(P(68), P(90), id="at-pixels-68-90"),
    pytest.param(200 / 255, 89 / 255, id="at-negated-200-89"),
    pytest.param(1.0, 0.0, id="all-unknown"),
    pytest.param(0.5, 0.4999, id="narrow"),
]


@pytest.mark.parametrize("occ_th, free_th", THRESHOLDS)
@pytest.mark.parametrize("negate", [0, 1])
@pytest.mark.parametrize("fmt", ["P5", "P2", "png"])
@pytest.mark.parametrize("via", ["yaml", "image"])
def test_grey_levels_trinary(tmp_path, via, fmt, negate, occ_th, free_th):
    """Every grey level 0..255 under each threshold pair, cell by cell."""
    if fmt == "png":
        image = write_png(tmp_path / "m.png", GREY_LEVELS)
    else:
        image = write_pgm(tmp_path / "m.pgm", GREY_LEVELS, plain=fmt == "P2")
    rules = dict(negate=bool(negate), occ_th=occ_th, free_th=free_th)
    if via == "yaml":
        path = write_yaml(
            tmp_path / "m.yaml",
            image=image.name,
            negate=negate,
            occupied_thresh=repr(occ_th),
            free_thresh=repr(free_th),
        )
        m = tn.load_map(path)
    else:
        m = tn.load_map(image, negate=negate, occupied_thresh=occ_th, free_thresh=free_th)
    assert m.shape == (16, 16)
    assert_cells(m, *expected_cells(GREY_LEVELS, **rules))


def _cell_of_grey(v: int) -> tuple[int, int]:
    """Grid (row, col) of grey level v in GREY_LEVELS (flipped)."""
    return 15 - v // 16, v % 16


@pytest.mark.parametrize(
    "negate, occ_th, free_th, facts",
    [
        # (grey level, occupied, unknown), written from the ROS rules by hand.
        (0, 0.65, 0.196, [(0, True, False), (254, False, False), (205, True, True)]),
        # nav2's default free_thresh 0.25 reads SLAM's unknown grey 205 (p = 0.196) as free.
        (0, 0.65, 0.25, [(205, False, False), (191, True, True), (192, False, False)]),
        # Strict comparisons: p == threshold is neither occupied nor free.
        (0, P(89), P(200), [(88, True, False), (89, True, True), (200, True, True)]),
        (0, P(89), P(200), [(201, False, False), (255, False, False)]),
        (0, P(68), P(90), [(67, True, False), (68, True, True), (90, True, True)]),
        (0, P(68), P(90), [(91, False, False)]),
        (1, 0.65, 0.25, [(255, True, False), (0, False, False), (166, True, False)]),
        (1, 0.65, 0.25, [(165, True, True), (64, True, True), (63, False, False)]),
    ],
)
def test_grey_level_facts(tmp_path, negate, occ_th, free_th, facts):
    image = write_pgm(tmp_path / "g.pgm", GREY_LEVELS)
    m = tn.load_map(image, negate=negate, occupied_thresh=occ_th, free_thresh=free_th)
    for v, occupied, unknown in facts:
        r, c = _cell_of_grey(v)
        assert m.occupied[r, c] == occupied, v
        assert (m.unknown is not None and bool(m.unknown[r, c])) == unknown, v


# --------------------------------------------------------------------------- colour, modes


def _rng_pixels(shape, seed=3):
    rng = np.random.default_rng(seed)
    px = rng.integers(0, 256, size=shape).astype(np.uint8)
    if len(shape) == 3 and shape[2] in (2, 4):
        # alpha: mostly opaque, some transparent, some in between
        alpha = rng.choice([255, 255, 0, 128, 254], size=shape[:2]).astype(np.uint8)
        px[..., -1] = alpha
    return px


@pytest.mark.parametrize("mode", ["trinary", "scale", "raw"])
@pytest.mark.parametrize("image_mode", ["L", "LA", "RGB", "RGBA"])
def test_colour_and_alpha(tmp_path, mode, image_mode):
    channels = {"L": (), "LA": (2,), "RGB": (3,), "RGBA": (4,)}[image_mode]
    pixels = _rng_pixels((20, 24, *channels))
    image = write_png(tmp_path / "c.png", pixels)
    assert Image.open(image).mode == image_mode  # the premise
    path = write_yaml(tmp_path / "c.yaml", image="c.png", mode=mode)
    m = tn.load_map(path)
    rules = dict(mode=mode, has_alpha=image_mode in ("LA", "RGBA"))
    assert_cells(m, *expected_cells(pixels, **rules))


@pytest.mark.parametrize("suffix, fmt", [(".bmp", "BMP"), (".ppm", "PPM"), (".pnm", "PPM")])
def test_bmp_and_ppm(tmp_path, suffix, fmt):
    pixels = _rng_pixels((7, 9, 3), seed=11)
    pixels[0, :3] = [[0, 0, 0], [205, 205, 205], [254, 254, 254]]
    Image.fromarray(pixels).save(tmp_path / f"c{suffix}", format=fmt)
    m = tn.load_map(tmp_path / f"c{suffix}", free_thresh=0.196)
    assert_cells(m, *expected_cells(pixels, free_th=0.196))
    assert m.occupied[-1, :3].tolist() == [True, True, False]
    assert m.unknown is not None and m.unknown[-1, :3].tolist() == [False, True, False]


def test_scale_mode_facts(tmp_path):
    """scale: graded cells (ROS 1..100) are occupied, a rint of 0 is free, any transparency
    is unknown (nav2), even on a white pixel."""
    pixels = np.array([[[191, 191, 191, 255], [150, 150, 150, 255], [255, 255, 255, 254]]])
    write_png(tmp_path / "s.png", pixels.astype(np.uint8))
    m = tn.load_map(write_yaml(tmp_path / "s.yaml", image="s.png", mode="scale"))
    # 191: p = 64/255 = 0.25098, (p - 0.25) / 0.4 * 100 = 0.245 -> 0: free.
    assert m.occupied.tolist() == [[False, True, True]]
    assert m.unknown is not None and m.unknown.tolist() == [[False, False, True]]


def test_raw_mode_facts(tmp_path):
    """raw: the grey level is the value: 0 free, 1..100 occupied, above 100 unknown."""
    pixels = np.array([[0, 1, 100, 101, 255]], dtype=np.uint8)
    write_pgm(tmp_path / "r.pgm", pixels)
    m = tn.load_map(write_yaml(tmp_path / "r.yaml", image="r.pgm", mode="raw"))
    assert m.occupied.tolist() == [[False, True, True, True, True]]
    assert m.unknown is not None and m.unknown.tolist() == [[False, False, False, True, True]]


def test_trinary_alpha_is_averaged_in(tmp_path):
    """A white, fully transparent pixel: mean (255 * 3 + 0) / 4 = 191.25, p = 0.25, not
    below free_thresh 0.25: unknown; opaque white is free."""
    pixels = np.array([[[255, 255, 255, 0], [255, 255, 255, 255]]], dtype=np.uint8)
    write_png(tmp_path / "a.png", pixels)
    m = tn.load_map(tmp_path / "a.png")
    assert m.occupied.tolist() == [[True, False]]
    assert m.unknown is not None and m.unknown.tolist() == [[True, False]]


def test_palette_and_bilevel_images(tmp_path):
    palette = [0, 0, 0, 255, 255, 255, 205, 205, 205, 255, 255, 255]
    idx = np.array([[0, 1, 2, 3], [3, 2, 1, 0]], dtype=np.uint8)
    im = Image.new("P", (4, 2))
    im.putpalette(palette)
    im.putdata(idx.ravel().tolist())
    im.save(tmp_path / "p.png", transparency=3)
    m = tn.load_map(tmp_path / "p.png", free_thresh=0.196)
    rgba = np.array(palette, dtype=np.uint8).reshape(-1, 3)[idx]
    alpha = np.where(idx == 3, 0, 255).astype(np.uint8)[..., None]
    pixels = np.concatenate([rgba, alpha], axis=2)
    assert_cells(m, *expected_cells(pixels, free_th=0.196, has_alpha=True))

    bits = np.array([[True, False, True], [False, False, True]])
    write_png(tmp_path / "b.png", bits)
    assert Image.open(tmp_path / "b.png").mode == "1"
    m = tn.load_map(tmp_path / "b.png")
    np.testing.assert_array_equal(m.occupied, ~bits[::-1])  # black (False) is occupied
    assert m.unknown is None


@pytest.mark.parametrize("fmt", ["png", "P5", "P2"])
def test_sixteen_bit_grey(tmp_path, fmt):
    rng = np.random.default_rng(5)
    pixels = rng.integers(0, 65536, size=(9, 11)).astype(np.uint16)
    # The boundaries: p = (65535 - v) / 65535 around 0.65 and 0.25.
    pixels[0, :4] = [22937, 22938, 49151, 49152]
    if fmt == "png":
        write_png(tmp_path / "w.png", pixels)
        image = tmp_path / "w.png"
    else:
        image = write_pgm(tmp_path / "w.pgm", pixels, plain=fmt == "P2", maxval=65535)
    m = tn.load_map(image, free_thresh=0.25)
    assert_cells(m, *expected_cells(pixels, maxval=65535))
    assert m.occupied[-1, :4].tolist() == [True, True, True, False]
    assert m.unknown is not None and m.unknown[-1, :4].tolist() == [False, True, True, False]


# --------------------------------------------------------------------------- conventions


def test_flip_origin_and_world_points(tmp_path):
    """Image row 0 is the top; origin is the lower-left pixel's outer corner."""
    pixels = np.full((3, 4), 254, dtype=np.uint8)
    pixels[0, 3] = 0  # top right: occupied
    pixels[2, 0] = 205  # bottom left: unknown (with free_thresh 0.196)
    write_pgm(tmp_path / "f.pgm", pixels)
    path = write_yaml(
        tmp_path / "f.yaml",
        image="f.pgm",
        resolution=0.1,
        origin="[-1.5, 2.25, 0.0]",
        free_thresh=0.196,
    )
    m = tn.load_map(path)
    assert m.shape == (3, 4) and m.resolution == 0.1 and m.origin == (-1.5, 2.25)
    assert m.extent == pytest.approx((-1.5, -1.1, 2.25, 2.55))
    assert np.argwhere(m.occupied).tolist() == [[0, 0], [2, 3]]
    assert m.unknown is not None and np.argwhere(m.unknown).tolist() == [[0, 0]]
    assert not m.occupied.flags.writeable and not m.unknown.flags.writeable
    grid = m.grid()
    # The centre of the top-right pixel, in world coordinates, is in cell (2, 3).
    assert grid.world_to_cell(-1.5 + 3.5 * 0.1, 2.25 + 2.5 * 0.1) == (2, 3)
    assert grid.world_to_cell(-1.5 + 0.5 * 0.1, 2.25 + 0.5 * 0.1) == (0, 0)
    assert not grid.is_free(2, 3) and not grid.is_free(0, 0) and grid.is_free(1, 1)


def test_image_path_relative_absolute_and_keyword_overrides(tmp_path):
    (tmp_path / "img").mkdir()
    pixels = np.array([[0, 254], [205, 254]], dtype=np.uint8)
    image = write_pgm(tmp_path / "img" / "x.pgm", pixels)
    rel = tn.load_map(write_yaml(tmp_path / "rel.yaml", image="img/x.pgm"))
    (tmp_path / "other").mkdir()
    absolute = tn.load_map(write_yaml(tmp_path / "other" / "abs.yaml", image=str(image)))
    for m in (rel, absolute):
        assert m.occupied.tolist() == [[False, False], [True, False]]  # 205 free at 0.25
    assert rel.source == tmp_path / "rel.yaml" and rel.name == "rel"
    # Keywords override the file's fields.
    m = tn.load_map(
        tmp_path / "rel.yaml", free_thresh=0.196, resolution=0.5, origin=(1.0, 2.0), negate=1
    )
    assert (m.resolution, m.origin) == (0.5, (1.0, 2.0))
    # negated: 0 -> p = 0 free; 254 -> occupied; 205 -> p = 0.804 occupied
    assert m.occupied.tolist() == [[True, True], [False, True]]
    assert m.unknown is None


def test_yaml_field_forms(tmp_path):
    """mode is optional (trinary); negate may be a bool; numbers may be strings, as yaml-cpp
    reads them ('5e-2' is a string to PyYAML); a .yml suffix works."""
    write_pgm(tmp_path / "x.pgm", np.array([[0, 205, 254]], dtype=np.uint8))
    path = write_yaml(
        tmp_path / "x.yml", image="x.pgm", negate="false", resolution="5e-2", free_thresh=0.196
    )
    m = tn.load_map(path)
    assert m.resolution == 0.05
    assert m.occupied.tolist() == [[True, True, False]]
    assert m.unknown is not None and m.unknown.tolist() == [[False, True, False]]


def test_image_defaults(tmp_path):
    write_pgm(tmp_path / "d.pgm", np.array([[0, 205, 254]], dtype=np.uint8))
    m = tn.load_map(tmp_path / "d.pgm")
    assert (m.resolution, m.origin) == (0.05, (0.0, 0.0))
    # free_thresh 0.196 (ROS 1's): SLAM's unknown grey 205 stays unknown, so occupied.
    assert m.occupied.tolist() == [[True, True, False]]
    assert m.unknown is not None and m.unknown.tolist() == [[False, True, False]]
    assert tn.load_map(tmp_path / "d.pgm", free_thresh=0.25).occupied.tolist() == [
        [True, False, False]
    ]
    assert m.source == tmp_path / "d.pgm" and m.name == "d"


# --------------------------------------------------------------------------- npy


def test_npy_bool_and_flags(tmp_path):
    occ = np.array([[True, False, False], [False, False, True]])
    np.save(tmp_path / "b.npy", occ)
    m = tn.load_map(tmp_path / "b.npy")
    np.testing.assert_array_equal(m.occupied, occ)  # row 0 is the bottom: no flip
    assert m.unknown is None and (m.resolution, m.origin) == (0.05, (0.0, 0.0))
    np.save(tmp_path / "i.npy", occ.astype(np.int32))
    m = tn.load_map(tmp_path / "i.npy", resolution=0.25, origin=(-2, 3))
    np.testing.assert_array_equal(m.occupied, occ)
    assert m.unknown is None and (m.resolution, m.origin) == (0.25, (-2.0, 3.0))
    assert m.grid().world_to_cell(-2 + 2.5 * 0.25, 3 + 1.5 * 0.25) == (1, 2)
    np.save(tmp_path / "f.npy", np.asfortranarray(occ))
    np.testing.assert_array_equal(tn.load_map(tmp_path / "f.npy").occupied, occ)


@pytest.mark.parametrize("dtype", [np.int8, np.int16, np.int64])
def test_npy_occupancy_values(tmp_path, dtype):
    """The nav_msgs/OccupancyGrid convention: -1 unknown, 0 free, 1..100 occupied."""
    values = np.array([[-1, 0, 1], [50, 100, 0]], dtype=dtype)
    np.save(tmp_path / "o.npy", values)
    m = tn.load_map(tmp_path / "o.npy")
    assert m.occupied.tolist() == [[True, False, True], [True, True, False]]
    assert m.unknown is not None and m.unknown.tolist() == [[True, False, False]] + [[False] * 3]


def test_npy_unsigned(tmp_path):
    np.save(tmp_path / "u.npy", np.array([[0, 100], [7, 0]], dtype=np.uint8))
    m = tn.load_map(tmp_path / "u.npy")
    assert m.occupied.tolist() == [[False, True], [True, False]] and m.unknown is None


@pytest.mark.parametrize(
    "array, match",
    [
        pytest.param(np.zeros((2, 2)), "dtype float64", id="float"),
        pytest.param(np.zeros((2, 2, 2), dtype=bool), "2-D", id="3-d"),
        pytest.param(np.zeros((0, 3), dtype=bool), "between 1 and", id="empty"),
        pytest.param(np.array([[0, 101]]), r"got 101 at \(row, col\) \(0, 1\)", id="101"),
        pytest.param(np.array([[-2, 0]]), "got -2", id="minus-2"),
        pytest.param(np.array([[255, 0]], dtype=np.uint8), "got 255", id="uint8-255"),
        pytest.param(np.array([["a"]]), "dtype <U1", id="str"),
    ],
)
def test_npy_refused(tmp_path, array, match):
    np.save(tmp_path / "bad.npy", array)
    with pytest.raises(tn.InvalidInputError, match=match) as info:
        tn.load_map(tmp_path / "bad.npy")
    assert "bad.npy" in str(info.value)


def test_npy_object_truncated_and_keywords(tmp_path):
    np.save(tmp_path / "obj.npy", np.array([[None, 1]], dtype=object), allow_pickle=True)
    with pytest.raises(tn.InvalidInputError, match="dtype object"):
        tn.load_map(tmp_path / "obj.npy")
    np.save(tmp_path / "t.npy", np.zeros((40, 40), dtype=bool))
    raw = (tmp_path / "t.npy").read_bytes()
    (tmp_path / "t.npy").write_bytes(raw[:-10])
    with pytest.raises(tn.InvalidInputError, match="truncated"):
        tn.load_map(tmp_path / "t.npy")
    (tmp_path / "n.npy").write_bytes(b"not numpy at all")
    with pytest.raises(tn.InvalidInputError, match="not a readable .npy"):
        tn.load_map(tmp_path / "n.npy")
    np.save(tmp_path / "ok.npy", np.zeros((2, 2), dtype=bool))
    for kw in ({"negate": 1}, {"occupied_thresh": 0.7}, {"free_thresh": 0.1}):
        with pytest.raises(tn.InvalidInputError, match=f"{next(iter(kw))} does not apply"):
            tn.load_map(tmp_path / "ok.npy", **kw)


# --------------------------------------------------------------------------- movingai


SMALL_MAP = "type octile\nheight 3\nwidth 4\nmap\n.@GS\nOTW.\n..X.\n"


def test_movingai_matches_reader(tmp_path, movingai_dir):
    small = tmp_path / "small.map"
    small.write_text(SMALL_MAP)
    for path in (small, movingai_dir / "arena2.map"):
        m = tn.load_map(path)
        ref = tn.movingai.load_map(path)
        np.testing.assert_array_equal(m.occupied, ref.occupied)
        assert (m.resolution, m.origin, m.unknown) == (1.0, (0.0, 0.0), None)
        assert m.name == path.stem
    scen = tn.movingai.load_scenarios(movingai_dir / "arena2.map.scen")[0]
    assert m.grid().world_to_cell(*scen.start_xy) == (scen.start[1], scen.start[0])
    for kw in ({"resolution": 0.1}, {"origin": (0, 0)}, {"negate": 0}):
        with pytest.raises(tn.InvalidInputError, match="does not apply to a MovingAI"):
            tn.load_map(small, **kw)


# --------------------------------------------------------------------------- refusals


GOOD_FIELDS = dict(image="g.pgm")


@pytest.mark.parametrize(
    "fields, match",
    [
        ({"resolution": None}, "missing field 'resolution'"),
        ({"origin": None}, "missing field 'origin'"),
        ({"negate": None}, "missing field 'negate'"),
        ({"occupied_thresh": None}, "missing field 'occupied_thresh'"),
        ({"free_thresh": None}, "missing field 'free_thresh'"),
        ({"resolution": "abc"}, "field 'resolution' must be a number, got 'abc'"),
        ({"resolution": "true"}, "field 'resolution' must be a number, got True"),
        ({"resolution": -0.05}, "field 'resolution' must be > 0"),
        ({"resolution": 0}, "field 'resolution' must be > 0"),
        ({"resolution": ".nan"}, "field 'resolution' must be finite"),
        ({"resolution": ".inf"}, "field 'resolution' must be finite"),
        ({"origin": "[0.0, 0.0]"}, r"field 'origin' must be \[x, y, yaw\]"),
        ({"origin": "7"}, r"field 'origin' must be \[x, y, yaw\]"),
        ({"origin": "[0.0, .nan, 0.0]"}, "field 'origin' y must be finite"),
        ({"origin": "[0.0, 0.0, 0.5]"}, "yaw must be 0"),
        ({"origin": "[0.0, x, 0.0]"}, "field 'origin' y must be a number"),
        ({"occupied_thresh": 1.5}, r"field 'occupied_thresh' must be in \[0, 1\]"),
        ({"free_thresh": -0.1}, r"field 'free_thresh' must be in \[0, 1\]"),
        ({"free_thresh": 0.65}, "free_thresh .* must be smaller than occupied_thresh"),
        ({"free_thresh": 0.7}, "free_thresh .* must be smaller than occupied_thresh"),
        ({"negate": 2}, "field 'negate' must be 0 or 1, got 2"),
        ({"negate": "'0'"}, "field 'negate' must be 0 or 1"),
        ({"mode": "ternary"}, "field 'mode' must be one of"),
        ({"mode": "raw", "negate": 1}, "negate 1 with mode raw is ambiguous"),
        ({"image": "''"}, "field 'image' must be a file name"),
        ({"image": "[a.pgm]"}, "field 'image' must be a file name"),
        ({"image": "missing.pgm"}, "missing.pgm.*no such file"),
        ({"image": "notes.txt"}, "notes.txt.*cannot read image"),
        ({"image": "short.pgm"}, "short.pgm.*cannot decode image"),
    ],
)
def test_yaml_refused(tmp_path, fields, match):
    write_pgm(tmp_path / "g.pgm", np.zeros((2, 2), dtype=np.uint8))
    (tmp_path / "notes.txt").write_text("not an image\n")
    (tmp_path / "short.pgm").write_bytes(b"P5\n10 10\n255\n" + bytes(30))  # truncated
    path = write_yaml(tmp_path / "bad.yaml", **{**GOOD_FIELDS, **fields})
    with pytest.raises(tn.InvalidInputError, match=match) as info:
        tn.load_map(path)
    assert "bad.yaml" in str(info.value)


@pytest.mark.parametrize(
    "text, match",
    [
        ("- image: a.pgm\n", "expected a mapping with an 'image' field"),
        ("world:\n  bounds: [0, 1, 0, 1]\n", "expected a mapping with an 'image' field"),
        ("", "expected a mapping"),
        ("image: [unclosed\n", "unreadable YAML"),
    ],
)
def test_yaml_not_a_map(tmp_path, text, match):
    (tmp_path / "bad.yaml").write_text(text)
    with pytest.raises(tn.InvalidInputError, match=match):
        tn.load_map(tmp_path / "bad.yaml")


def test_yaml_too_large_and_not_utf8(tmp_path):
    path = write_yaml(tmp_path / "big.yaml", image="g.pgm")
    path.write_text(path.read_text() + "#" * (1 << 20) + "\n")
    with pytest.raises(tn.InvalidInputError, match="larger than 1048576 bytes"):
        tn.load_map(path)
    (tmp_path / "latin.yaml").write_bytes(b"image: caf\xe9.pgm\n")
    with pytest.raises(tn.InvalidInputError, match="not UTF-8"):
        tn.load_map(tmp_path / "latin.yaml")


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"resolution": float("nan")}, "keyword resolution must be finite"),
        ({"resolution": -1}, "keyword resolution must be > 0"),
        ({"resolution": "fine"}, "keyword resolution must be a number"),
        ({"origin": (math.inf, 0.0)}, "keyword origin x must be finite"),
        ({"origin": (0.0, 0.0, 0.0)}, r"keyword origin must be \(x, y\)"),
        ({"occupied_thresh": 2.0}, r"keyword occupied_thresh must be in \[0, 1\]"),
        ({"free_thresh": 0.9}, "must be smaller than occupied_thresh"),
        ({"negate": 3}, "keyword negate must be 0 or 1"),
    ],
)
def test_keywords_refused(tmp_path, kw, match):
    write_pgm(tmp_path / "g.pgm", np.zeros((2, 2), dtype=np.uint8))
    with pytest.raises(tn.InvalidInputError, match=match) as info:
        tn.load_map(tmp_path / "g.pgm", **kw)
    assert "g.pgm" in str(info.value)


def test_bad_files(tmp_path):
    (tmp_path / "m.jpg").write_bytes(b"\xff\xd8\xff")
    with pytest.raises(tn.InvalidInputError, match="unknown map file extension '.jpg'"):
        tn.load_map(tmp_path / "m.jpg")
    (tmp_path / "fake.png").write_text("hello")
    with pytest.raises(tn.InvalidInputError, match="fake.png: cannot read image"):
        tn.load_map(tmp_path / "fake.png")
    (tmp_path / "zero.pgm").write_bytes(b"P5\n0 3\n255\n")
    with pytest.raises(tn.InvalidInputError, match="zero.pgm"):
        tn.load_map(tmp_path / "zero.pgm")
    with pytest.raises(tn.InvalidInputError, match="path must be a str or os.PathLike"):
        tn.load_map(3)  # type: ignore[arg-type]
    with pytest.raises(tn.InvalidInputError, match="path must be a str or os.PathLike"):
        tn.save_map(tn.GridMap(np.zeros((1, 1), bool), 1.0), None)  # type: ignore[arg-type]
    for name in ("none.yaml", "none.pgm", "none.npy", "none.map"):
        with pytest.raises(FileNotFoundError):
            tn.load_map(tmp_path / name)


# --------------------------------------------------------------------------- GridMap


def test_gridmap_record():
    occ = np.array([[0, 1, 0], [0, 0, 0]])
    unk = np.array([[1, 0, 0], [0, 0, 0]], dtype=bool)
    m = tn.GridMap(occ, 0.5, (1.0, -1.0), unknown=unk, name="t")
    assert m.occupied.tolist() == [[True, True, False], [False, False, False]]  # or-ed in
    assert not m.occupied.flags.writeable and not m.unknown.flags.writeable
    assert occ.flags.writeable and unk.flags.writeable  # the caller's arrays are untouched
    assert m.extent == (1.0, 2.5, -1.0, 0.0)
    assert "'t'" in repr(m) and "2 x 3 cells" in repr(m) and "(1 unknown)" in repr(m)
    g = m.grid()
    assert isinstance(g, tn.OccupancyGrid)
    np.testing.assert_array_equal(g.occupied, m.occupied)
    assert (g.resolution, g.origin) == (0.5, (1.0, -1.0))
    with pytest.raises(AttributeError):
        m.resolution = 1.0  # type: ignore[misc]
    assert tn.GridMap(occ, 1.0, unknown=np.zeros((2, 3), bool)).unknown is None
    for kwargs, match in [
        ({"occupied": np.zeros((2, 2)), "resolution": 1.0}, "bool array"),
        ({"occupied": np.zeros(3, bool), "resolution": 1.0}, "2-D"),
        ({"occupied": occ, "resolution": 0.0}, "resolution must be > 0"),
        ({"occupied": occ, "resolution": 1.0, "origin": (0, math.nan)}, "origin"),
        ({"occupied": occ, "resolution": 1.0, "unknown": np.zeros((3, 2), bool)}, "shape"),
        ({"occupied": occ, "resolution": 1.0, "name": 3}, "name must be a str"),
    ]:
        with pytest.raises(tn.InvalidInputError, match=match):
            tn.GridMap(**kwargs)


def test_exports():
    assert tn.load_map is tn.planning.load_map is maps_module.load_map
    assert tn.save_map is tn.planning.save_map and tn.GridMap is tn.planning.GridMap
    assert {"load_map", "save_map", "GridMap"} <= set(tn.__all__)


# --------------------------------------------------------------------------- save


@settings(max_examples=60, deadline=None)
@given(
    shape=st.tuples(st.integers(1, 12), st.integers(1, 12)),
    data=st.data(),
    resolution=st.floats(1e-4, 1e3, allow_nan=False),
    origin=st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6)),
)
def test_save_load_round_trip(shape, data, resolution, origin):
    bits = st.lists(st.booleans(), min_size=shape[0] * shape[1], max_size=shape[0] * shape[1])
    occ = np.array(data.draw(bits), dtype=bool).reshape(shape)
    unk = np.array(data.draw(bits), dtype=bool).reshape(shape)
    m = tn.GridMap(occ, resolution, origin, unknown=unk, name="rt")
    with tempfile.TemporaryDirectory() as tmp:
        path = tn.save_map(m, Path(tmp) / "rt.yaml")
        # The image, read independently: grey 254 free, 0 occupied, 205 unknown, top row first.
        with Image.open(Path(tmp) / "rt.pgm") as im:
            assert im.format == "PPM" and im.mode == "L"
            px = np.asarray(im)[::-1]
        expect = np.where(unk, 205, np.where(occ, 0, 254))
        np.testing.assert_array_equal(px, expect)
        back = tn.load_map(path)
    np.testing.assert_array_equal(back.occupied, occ | unk)
    assert_cells(back, occ | unk, unk)
    assert back.resolution == resolution and back.origin == origin
    assert back.shape == shape


def test_save_refuses(tmp_path):
    m = tn.GridMap(np.zeros((2, 2), bool), 1.0)
    with pytest.raises(tn.InvalidInputError, match=".yaml or .yml"):
        tn.save_map(m, tmp_path / "m.pgm")
    with pytest.raises(tn.InvalidInputError, match="must be a trinav.GridMap"):
        tn.save_map(np.zeros((2, 2), bool), tmp_path / "m.yaml")  # type: ignore[arg-type]


# --------------------------------------------------------------------------- the office map


def _office_module():
    spec = importlib.util.spec_from_file_location("make_office", OFFICE_DIR / "make_office.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def office():
    return _office_module(), tn.load_map(OFFICE_DIR / "office.yaml")


def test_office_files_are_the_script_output(tmp_path, office):
    module, m = office
    module.main(tmp_path)
    for name in ("office.yaml", "office.pgm"):
        assert (tmp_path / name).read_bytes() == (OFFICE_DIR / name).read_bytes(), name
    assert (OFFICE_DIR / "office.pgm").stat().st_size < 150_000
    assert m.shape == (300, 400) and m.resolution == 0.05 and m.origin == (-1.0, -1.0)
    assert m.unknown is not None and m.unknown.sum() > 1000  # outside the building
    assert m.unknown[0, 0] and m.unknown[-1, -1]  # the corners are outside
    # Doors are 0.9-1.0 m wide: in the corridor's south wall (y 5.35..5.5), the free runs.
    r = m.grid().world_to_cell(5.0, 5.42)[0]
    run_lengths = np.diff(np.flatnonzero(np.diff(np.r_[1, m.occupied[r], 1].astype(int))))[::2]
    assert sorted(run_lengths.tolist()) == [18, 18, 18, 18]


def _disk_clearance(points: np.ndarray, occupied: np.ndarray, res: float, origin) -> np.ndarray:
    """Exact distance (m) from each point to the nearest occupied cell square."""
    rows, cols = np.nonzero(occupied)
    cx = origin[0] + (cols + 0.5) * res
    cy = origin[1] + (rows + 0.5) * res
    out = np.empty(len(points))
    for i, (x, y) in enumerate(points):
        dx = np.maximum(np.abs(cx - x) - res / 2, 0.0)
        dy = np.maximum(np.abs(cy - y) - res / 2, 0.0)
        out[i] = np.sqrt(dx * dx + dy * dy).min()
    return out


def test_office_start_and_goal_connected(office):
    """The documented start and goal are free for a 0.3 m robot and connected: A* on the
    grid with every cell within r + 1.5 cells of an occupied cell blocked (this test's own
    dilation), then the path checked against the exact cell squares."""
    module, m = office
    radius, res = module.ROBOT_RADIUS, m.resolution
    assert radius == 0.3
    yy, xx = np.mgrid[-8:9, -8:9]
    disk = np.hypot(xx, yy) * res <= radius + 1.5 * res  # centres within r + 1.5 cells
    blocked = ndimage.binary_dilation(m.occupied, structure=disk)
    grid = tn.OccupancyGrid(blocked, res, m.origin)
    start, goal = module.START[:2], module.GOAL
    path = tn.astar(grid, start, goal)
    assert path.cost > math.dist(start, goal)
    # Every point of the path, and between its points, keeps the radius from every
    # occupied (or unknown) cell.
    pts = path.points
    fine = np.concatenate([pts[:-1] + t * (pts[1:] - pts[:-1]) for t in (0, 0.25, 0.5, 0.75)])
    fine = np.vstack([fine, pts[-1:]])
    clearance = _disk_clearance(fine, m.occupied, res, m.origin)
    assert clearance.min() > radius
    assert _disk_clearance(np.array([start, goal]), m.occupied, res, m.origin).min() > 0.6
    # Start and goal are in different rooms: blocking the corridor's doors cuts them apart.
    cut = blocked.copy()
    cut[grid.world_to_cell(2.3, 5.42)[0], :] = True
    with pytest.raises(tn.NoPathError):
        tn.astar(tn.OccupancyGrid(cut, res, m.origin), start, goal)


# --------------------------------------------------------------------------- huge headers


def png_header_only(width: int, height: int) -> bytes:
    """A PNG that announces width x height 8-bit grey pixels and holds almost no data."""

    def chunk(tag: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(tag + data)
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", crc)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(b"\x00" * 64))
        + chunk(b"IEND", b"")
    )


MEMORY_CAP = 1 << 30  # 1 GiB of address space; `import trinav` takes about 0.33


def run_capped(code: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    """Run `code` in a fresh interpreter with its address space capped."""
    prelude = textwrap.dedent(
        f"""
        import resource
        resource.setrlimit(resource.RLIMIT_AS, ({MEMORY_CAP}, {MEMORY_CAP}))
        import trinav as tn
        """
    )
    return subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.parametrize(
    "name, content, setup, match",
    [
        pytest.param(
            "huge.png", png_header_only(100_000, 100_000), "", "too large", id="png-pillow-limit"
        ),
        pytest.param(
            "huge.png",
            png_header_only(60_000, 60_000),
            "import PIL.Image; PIL.Image.MAX_IMAGE_PIXELS = None",
            "60000 x 60000 pixels; a map must have between 1 and 268435456 cells",
            id="png-grid-limit",
        ),
        pytest.param(
            "huge.pgm",
            b"P5\n60000 60000\n255\n" + bytes(64),
            "import PIL.Image; PIL.Image.MAX_IMAGE_PIXELS = None",
            "60000 x 60000 pixels",
            id="pgm-grid-limit",
        ),
        pytest.param(
            "huge.npy",
            b"\x93NUMPY\x01\x00v\x00"
            + b"{'descr': '|b1', 'fortran_order': False, 'shape': (60000, 60000), }".ljust(
                117, b" "
            )
            + b"\n"
            + bytes(64),
            "",
            r"shape \(60000, 60000\)",
            id="npy",
        ),
        pytest.param(
            "huge.map",
            b"type octile\nheight 60000\nwidth 60000\nmap\n....\n",
            "",
            "exceeds the grid limit of 268435456 cells",
            id="movingai",
        ),
    ],
)
def test_huge_header_refused_without_decoding(tmp_path, name, content, setup, match):
    """The dimensions are checked on the header: decoding would need 3.6 GB or more, far
    over the cap, and would take far longer than the timeout."""
    path = tmp_path / name
    path.write_bytes(content)
    yaml_path = write_yaml(tmp_path / "huge.yaml", image=name)
    targets = [path, yaml_path] if name.endswith((".png", ".pgm")) else [path]
    for target in targets:
        done = run_capped(
            f"""
            {setup}
            try:
                tn.load_map({str(target)!r})
            except tn.InvalidInputError as exc:
                print("REFUSED", exc)
            """
        )
        assert done.returncode == 0, done.stderr[-2000:]
        assert done.stdout.startswith("REFUSED"), done.stdout + done.stderr[-2000:]
        assert name in done.stdout
        assert re.search(match, done.stdout), done.stdout
