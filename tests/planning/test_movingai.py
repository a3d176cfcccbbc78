"""MovingAI grid benchmarks: the readers, and A* (plain and jump point search) against the
published optimal lengths.

The data (``shared/data/movingai``, see its SOURCES.md) is part of the project's contract:
when it is missing these tests fail, they do not skip. Every map file in the folder is
checked; the expected facts below (sizes, row counts, 'T' counts) are copied from SOURCES.md.
"""

from __future__ import annotations

import math
import zlib
from pathlib import Path

import numpy as np
import pytest

import trinav as tn

# name -> (width, height, scen rows), from SOURCES.md. Tests taking the `movingai_map`
# fixture run on each of these and on any other map found in the folder (conftest.py).
EXPECTED = {
    "arena2.map": (281, 209, 910),
    "AR0011SR.map": (512, 512, 2180),
    "Berlin_0_256.map": (256, 256, 930),
    "Boston_0_512.map": (512, 512, 1890),
    "Berlin_0_1024.map": (1024, 1024, 3850),
    "maze512-1-0.map": (512, 512, 12120),
    "maze512-32-0.map": (512, 512, 6170),
    "random512-10-0.map": (512, 512, 1780),
    "8room_000.map": (512, 512, 2140),
}
# Cells marked 'T' (trees, blocked), from SOURCES.md.
T_COUNTS = {"arena2.map": 3271, "8room_000.map": 589, "random512-10-0.map": 30}
# CRLF maps -> whether the file ends with a newline. SOURCES.md says none of the three
# does, but Boston_0_512.map ends with CRLF (516 CRLFs = 4 header + 512 rows; 263,209 bytes).
CRLF_MAPS = {"Berlin_0_256.map": False, "Boston_0_512.map": True, "Berlin_0_1024.map": False}
PASSABLE = ".GS"
SQRT_2 = math.sqrt(2.0)

# Rows per map checked with A* and with JPS: every row of the longest bucket, every
# start == goal row, then seeded random rows up to this many.
ROWS_PER_MAP = 60
OCTILE_ROWS_PER_MAP = 12
TOLERANCE = 1e-4  # SOURCES.md: lengths are printed with 8 decimals, float error <= ~3e-7


EXPECTED_MAPS = tuple(EXPECTED)


def _read_text_grid(path: Path) -> tuple[dict[str, str], list[str]]:
    """Independent parse of a .map file: header dict and the grid rows (no line endings)."""
    text = path.read_bytes().decode("ascii")
    lines = text.splitlines()  # handles \n, \r\n and a missing final newline
    k = next(i for i, line in enumerate(lines) if line.strip() == "map")
    header = dict(line.split() for line in lines[:k])
    return header, lines[k + 1 :]


def _read_text_scen(path: Path) -> list[list[str]]:
    lines = path.read_bytes().decode("ascii").splitlines()
    assert lines[0].strip() == "version 1"
    return [line.split("\t") for line in lines[1:] if line.strip()]


@pytest.fixture(scope="module")
def loaded(movingai_dir):
    """Cache: map name -> (grid, scenarios)."""
    cache: dict[str, tuple[tn.OccupancyGrid, list]] = {}

    def get(name: str):
        if name not in cache:
            map_path = movingai_dir / name
            scen_path = movingai_dir / (name + ".scen")
            assert map_path.is_file(), f"missing map file {map_path}"
            assert scen_path.is_file(), f"missing scenario file {scen_path}"
            cache[name] = (tn.movingai.load_map(map_path), tn.movingai.load_scenarios(scen_path))
        return cache[name]

    return get


# --------------------------------------------------------------------------- the folder


def test_folder_holds_every_expected_file(movingai_dir):
    maps = {p.name for p in movingai_dir.glob("*.map")}
    scens = {p.name for p in movingai_dir.glob("*.map.scen")}
    assert set(EXPECTED) <= maps, f"missing maps: {sorted(set(EXPECTED) - maps)}"
    assert {m + ".scen" for m in maps} == scens, "every map needs its .scen and vice versa"


# --------------------------------------------------------------------------- .map reader


def test_map_matches_file_text(movingai_map, movingai_dir, loaded):
    """Shape equals the header, and occupied[y, x] is exactly 'character not in .GS'."""
    name = movingai_map
    header, rows = _read_text_grid(movingai_dir / name)
    height, width = int(header["height"]), int(header["width"])
    if name in EXPECTED:
        assert (width, height) == EXPECTED[name][:2]
    assert header["type"] == "octile"
    assert len(rows) == height and all(len(r) == width for r in rows)

    grid, _ = loaded(name)
    assert grid.shape == (height, width)
    assert grid.occupied.shape == (height, width)
    assert grid.occupied.dtype == np.bool_
    assert grid.resolution == 1.0 and tuple(grid.origin) == (0.0, 0.0)
    chars = np.array([list(r) for r in rows])
    expected = ~np.isin(chars, list(PASSABLE))
    mismatch = np.argwhere(grid.occupied != expected)
    assert len(mismatch) == 0, f"{len(mismatch)} cells differ, first (y, x) = {mismatch[:5]}"


@pytest.mark.parametrize("name", sorted(T_COUNTS))
def test_trees_are_blocked(name, movingai_dir, loaded):
    text = (movingai_dir / name).read_bytes().decode("ascii")
    grid_text = text.split("map", 1)[1]  # after the header ('type octile' has no 'map')
    assert grid_text.count("T") == T_COUNTS[name]
    grid, _ = loaded(name)
    n_blocked = grid_text.count("@") + grid_text.count("T")
    assert set(grid_text) <= set(".@T\r\n"), "these maps only use . @ T"
    assert int(grid.occupied.sum()) == n_blocked
    # The world point of a 'T' cell's centre is not free.
    _, rows = _read_text_grid(movingai_dir / name)
    y = next(i for i, r in enumerate(rows) if "T" in r)
    x = rows[y].index("T")
    assert not grid.is_free(y, x)
    assert grid.world_to_cell(x + 0.5, y + 0.5) == (y, x)


@pytest.mark.parametrize("name, final_newline", CRLF_MAPS.items())
def test_street_maps_crlf(name, final_newline, movingai_dir, loaded):
    raw = (movingai_dir / name).read_bytes()
    width, height, _ = EXPECTED[name]
    # Guard the premise: every line ends in CRLF; the Berlin maps lack the final one.
    assert raw.count(b"\r\n") == raw.count(b"\n") == 4 + height - (not final_newline)
    assert raw.endswith(b"\r\n") == final_newline
    grid, _ = loaded(name)
    assert grid.shape == (height, width)
    lines = raw.decode("ascii").split("\r\n")
    first_row, last_row = lines[4], lines[3 + height]
    assert len(first_row) == len(last_row) == width
    np.testing.assert_array_equal(grid.occupied[0], [ch not in PASSABLE for ch in first_row])
    np.testing.assert_array_equal(grid.occupied[-1], [ch not in PASSABLE for ch in last_row])


SMALL_MAP_ROWS = [".@GS", "OTW.", "..X."]  # X: unknown characters are blocked too
SMALL_MAP_OCC = np.array(
    [[0, 1, 0, 0], [1, 1, 1, 0], [0, 0, 1, 0]],
    dtype=bool,
)


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
@pytest.mark.parametrize("final_newline", [True, False])
def test_small_map_line_endings(tmp_path, newline, final_newline):
    lines = ["type octile", "height 3", "width 4", "map", *SMALL_MAP_ROWS]
    text = newline.join(lines) + (newline if final_newline else "")
    path = tmp_path / "small.map"
    path.write_bytes(text.encode("ascii"))
    grid = tn.movingai.load_map(path)
    assert grid.shape == (3, 4)
    np.testing.assert_array_equal(grid.occupied, SMALL_MAP_OCC)
    # Also accepts a str path.
    np.testing.assert_array_equal(tn.movingai.load_map(str(path)).occupied, SMALL_MAP_OCC)


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode("ascii"))
    return path


@pytest.mark.parametrize(
    "text",
    [
        pytest.param("map\n....\n....\n", id="no-header"),
        pytest.param("type octile\nwidth 4\nmap\n....\n....\n", id="no-height"),
        pytest.param("type octile\nheight 2\nmap\n....\n....\n", id="no-width"),
        pytest.param("type octile\nheight two\nwidth 4\nmap\n....\n....\n", id="bad-height"),
        pytest.param("", id="empty-file"),
    ],
)
def test_map_bad_header(tmp_path, text):
    path = _write(tmp_path, "bad.map", text)
    with pytest.raises(tn.InvalidInputError, match="height"):
        tn.movingai.load_map(path)


@pytest.mark.parametrize(
    "text",
    [
        pytest.param("type octile\nheight 3\nwidth 4\nmap\n....\n....\n", id="too-few-rows"),
        pytest.param("type octile\nheight 2\nwidth 4\nmap\n....\n...\n", id="short-row"),
        pytest.param("type octile\nheight 2\nwidth 4\n....\n....\n", id="no-map-line"),
        pytest.param("type octile\r\nheight 3\r\nwidth 2\r\nmap\r\n..\r\n..", id="crlf-few"),
        # A CR must not count as a grid character: "...\r" is a short row, not 4 cells.
        pytest.param(
            "type octile\r\nheight 2\r\nwidth 4\r\nmap\r\n....\r\n...\r\n", id="crlf-short"
        ),
    ],
)
def test_map_bad_rows(tmp_path, text):
    path = _write(tmp_path, "bad.map", text)
    with pytest.raises(tn.InvalidInputError, match="rows") as info:
        tn.movingai.load_map(path)
    assert "bad.map" in str(info.value)


# --------------------------------------------------------------------------- .scen reader


def test_scenarios_match_file_text(movingai_map, movingai_dir, loaded):
    name = movingai_map
    fields = _read_text_scen(movingai_dir / (name + ".scen"))
    grid, scens = loaded(name)
    if name in EXPECTED:
        assert len(scens) == EXPECTED[name][2]
    assert len(scens) == len(fields)
    height, width = grid.shape
    for s, f in zip(scens, fields):
        assert len(f) == 9
        assert isinstance(s, tn.movingai.MovingAIScenario)
        assert s.bucket == int(f[0])
        assert s.map_name == f[1] == name
        assert (s.width, s.height) == (int(f[2]), int(f[3])) == (width, height)
        assert s.start == (int(f[4]), int(f[5]))
        assert s.goal == (int(f[6]), int(f[7]))
        assert s.optimal_length == float(f[8])
        assert s.bucket == math.floor(s.optimal_length / 4)
        assert s.start_xy == (s.start[0] + 0.5, s.start[1] + 0.5)
        assert s.goal_xy == (s.goal[0] + 0.5, s.goal[1] + 0.5)
    # start/goal are (x, y) = (col, row) of passable cells, and the world centres map back.
    sx = np.array([s.start for s in scens])
    gx = np.array([s.goal for s in scens])
    assert not grid.occupied[sx[:, 1], sx[:, 0]].any()
    assert not grid.occupied[gx[:, 1], gx[:, 0]].any()
    s0 = scens[-1]
    assert grid.world_to_cell(*s0.start_xy) == (s0.start[1], s0.start[0])


def test_arena2_first_rows(movingai_dir, loaded):
    _, scens = loaded("arena2.map")
    first = scens[0]
    assert first.bucket == 0 and first.map_name == "arena2.map"
    assert (first.width, first.height) == (281, 209)
    assert first.start == (99, 159) and first.goal == (101, 162)
    assert first.optimal_length == pytest.approx(3.82842712, abs=1e-12)


SCEN_OK_ROW = "0\tm.map\t4\t3\t0\t0\t3\t2\t3.82842712"


@pytest.mark.parametrize("final_newline", [True, False])
@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_small_scen_line_endings(tmp_path, newline, final_newline):
    text = newline.join(["version 1", SCEN_OK_ROW, SCEN_OK_ROW.replace("\t3\t2\t", "\t1\t1\t")])
    path = _write(tmp_path, "m.map.scen", text + (newline if final_newline else ""))
    scens = tn.movingai.load_scenarios(path)
    assert len(scens) == 2
    assert scens[0].start == (0, 0) and scens[0].goal == (3, 2)
    assert scens[1].goal == (1, 1)
    assert scens[0].optimal_length == 3.82842712
    assert (scens[0].width, scens[0].height) == (4, 3)


@pytest.mark.parametrize(
    "row, nfields",
    [
        pytest.param("0\tm.map\t4\t3\t0\t0\t3\t2", 8, id="eight-fields"),
        pytest.param(SCEN_OK_ROW + "\t7", 10, id="ten-fields"),
        pytest.param("0\tm.map", 2, id="two-fields"),
    ],
)
def test_scen_wrong_field_count(tmp_path, row, nfields):
    path = _write(tmp_path, "bad.map.scen", f"version 1\n{SCEN_OK_ROW}\n{row}\n")
    with pytest.raises(tn.InvalidInputError, match=f"expected 9 fields, got {nfields}") as info:
        tn.movingai.load_scenarios(path)
    assert "bad.map.scen:3" in str(info.value)  # file and line number


@pytest.mark.parametrize(
    "row",
    [
        pytest.param("0\tm.map\t4\t3\tzero\t0\t3\t2\t3.8", id="non-integer-x"),
        pytest.param("0\tm.map\t4\t3\t0\t0\t3\t2\tlong", id="non-float-length"),
        pytest.param("b\tm.map\t4\t3\t0\t0\t3\t2\t3.8", id="non-integer-bucket"),
    ],
)
def test_scen_bad_values(tmp_path, row):
    path = _write(tmp_path, "bad.map.scen", f"version 1\n{row}\n")
    with pytest.raises(tn.InvalidInputError) as info:
        tn.movingai.load_scenarios(path)
    assert "bad.map.scen:2" in str(info.value)


# --------------------------------------------------------------------------- A* on the maps


def _sample_rows(scens: list, name: str) -> list[int]:
    """Indices: the longest bucket, every zero-length row, then seeded random rows."""
    top = max(s.bucket for s in scens)
    chosen = [i for i, s in enumerate(scens) if s.bucket == top]
    chosen += [i for i, s in enumerate(scens) if s.start == s.goal and i not in chosen]
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    rest = np.setdiff1d(np.arange(len(scens)), chosen)
    n_more = max(0, ROWS_PER_MAP - len(chosen))
    chosen += sorted(rng.choice(rest, size=min(n_more, len(rest)), replace=False).tolist())
    return chosen


@pytest.mark.parametrize("method", ["astar", "jps"])
def test_astar_matches_optimal_lengths(movingai_map, method, loaded, check_path):
    """Both methods on the same sampled rows; the published lengths are for no corner
    cutting, the only mode JPS has."""
    name = movingai_map
    grid, scens = loaded(name)
    rows = _sample_rows(scens, name)
    assert len(rows) >= ROWS_PER_MAP
    longest = max(range(len(scens)), key=lambda i: scens[i].optimal_length)
    assert longest in rows
    octile_rows = [longest] + [i for i in rows if i != longest][: OCTILE_ROWS_PER_MAP - 1]

    failures = []
    for i in rows:
        s = scens[i]
        heuristics = ["euclidean", "octile", "bfs"] if i in octile_rows else ["euclidean"]
        for h in heuristics:
            path = tn.astar(grid, s.start_xy, s.goal_xy, heuristic=h, method=method)
            start_cell, goal_cell = (s.start[1], s.start[0]), (s.goal[1], s.goal[0])
            n_straight, n_diag = check_path(grid, path, start_cell, goal_cell)
            if abs(path.cost - s.optimal_length) >= TOLERANCE:
                failures.append((i, h, s.start, s.goal, s.optimal_length, path.cost))
            # Exact move-count arithmetic agrees with the published length too.
            assert abs(n_straight + n_diag * SQRT_2 - s.optimal_length) < TOLERANCE
            # The points are the scen's world cell centres at both ends.
            assert tuple(path.points[0]) == s.start_xy
            assert tuple(path.points[-1]) == s.goal_xy
            if s.start == s.goal:
                assert len(path) == 1 and path.cost == 0.0 and path.expanded == 1
    assert not failures, (
        f"rows where the {method} cost differs from optimal_length (row, heuristic, start, "
        f"goal, expected, got): {failures}"
    )


@pytest.mark.parametrize("method", ["astar", "jps"])
def test_longest_arena2_row_python_backend_agrees(method, loaded):
    """The reference twin on a real map: same path, cost and expansions as Rust."""
    grid, scens = loaded("arena2.map")
    s = max(scens, key=lambda s: s.optimal_length)
    rust = tn.astar(grid, s.start_xy, s.goal_xy, method=method, backend="rust")
    py = tn.astar(grid, s.start_xy, s.goal_xy, method=method, backend="python")
    assert abs(rust.cost - s.optimal_length) < TOLERANCE
    assert np.array_equal(rust.cells, py.cells)
    assert rust.cost == py.cost
    assert rust.expanded == py.expanded


def test_jps_python_twin_agrees_on_longest_row(movingai_map, loaded):
    """The JPS reference twin is fast enough for the longest row of every map (the plain
    A* twin is checked on arena2 only): same path, cost and expansions as Rust."""
    grid, scens = loaded(movingai_map)
    s = max(scens, key=lambda s: s.optimal_length)
    rust = tn.astar(grid, s.start_xy, s.goal_xy, method="jps", backend="rust")
    py = tn.astar(grid, s.start_xy, s.goal_xy, method="jps", backend="python")
    assert abs(rust.cost - s.optimal_length) < TOLERANCE
    assert np.array_equal(rust.cells, py.cells)
    assert rust.cost == py.cost
    assert rust.expanded == py.expanded


def test_corner_cutting_never_longer_on_real_map(loaded, check_path):
    """Allowing corner cutting relaxes the move set: never longer, and still legal (plain
    A* only: JPS refuses corner cutting)."""
    grid, scens = loaded("arena2.map")
    rng = np.random.default_rng(11)
    for i in rng.choice(len(scens), size=10, replace=False):
        s = scens[i]
        cut = tn.astar(grid, s.start_xy, s.goal_xy, allow_corner_cutting=True)
        check_path(
            grid,
            cut,
            (s.start[1], s.start[0]),
            (s.goal[1], s.goal[0]),
            allow_corner_cutting=True,
        )
        assert cut.cost <= s.optimal_length + TOLERANCE


def test_default_search_matches_optimal_lengths(movingai_map, loaded, check_path):
    """The default call (heuristic and method "auto") on the sampled rows of every map:
    legal paths of the published optimal length, by the search the twin's choice names."""
    from trinav.reference import astar as reference

    name = movingai_map
    grid, scens = loaded(name)
    choice = reference.resolve(grid.occupied.tolist(), "auto", "auto", False)
    failures = []
    for i in _sample_rows(scens, name):
        s = scens[i]
        path = tn.astar(grid, s.start_xy, s.goal_xy)
        assert (path.heuristic, path.method) == choice
        check_path(grid, path, (s.start[1], s.start[0]), (s.goal[1], s.goal[0]))
        if abs(path.cost - s.optimal_length) >= TOLERANCE:
            failures.append((i, s.start, s.goal, s.optimal_length, path.cost))
    assert not failures, failures


@pytest.mark.parametrize(
    "text, fragment",
    [
        pytest.param("type octile\nheight 0\nwidth 4\nmap\n", ">= 1", id="zero-height"),
        pytest.param("type octile\nheight -2\nwidth 4\nmap\n....\n", ">= 1", id="negative"),
        pytest.param("type octile\nheight 20000\nwidth 20000\nmap\n", "cells", id="too-big"),
    ],
)
def test_map_bad_sizes(tmp_path, text, fragment):
    path = _write(tmp_path, "bad.map", text)
    with pytest.raises(tn.InvalidInputError, match=fragment) as info:
        tn.movingai.load_map(path)
    assert "bad.map" in str(info.value)


@pytest.mark.parametrize(
    "row, fragment",
    [
        pytest.param("0\tm.map\t4\t3\t0\t0\t3\t2\tnan", "optimal_length", id="nan-length"),
        pytest.param("0\tm.map\t4\t3\t0\t0\t3\t2\tinf", "optimal_length", id="inf-length"),
        pytest.param("0\tm.map\t4\t3\t0\t0\t3\t2\t-1.5", "optimal_length", id="negative"),
        pytest.param("0\tm.map\t4\t3\t-1\t0\t3\t2\t3.8", "coordinates", id="negative-x"),
        pytest.param("0\tm.map\t0\t3\t0\t0\t3\t2\t3.8", "sizes", id="zero-width"),
    ],
)
def test_scen_bad_numbers(tmp_path, row, fragment):
    path = _write(tmp_path, "bad.map.scen", f"version 1\n{SCEN_OK_ROW}\n{row}\n")
    with pytest.raises(tn.InvalidInputError, match=fragment) as info:
        tn.movingai.load_scenarios(path)
    assert "bad.map.scen:3" in str(info.value)


@pytest.mark.parametrize("reader", ["load_map", "load_scenarios"])
def test_readers_take_paths_only(tmp_path, reader):
    read = getattr(tn.movingai, reader)
    for bad in (None, 3, ["a.map"]):
        with pytest.raises(tn.InvalidInputError, match="path"):
            read(bad)
    with pytest.raises(FileNotFoundError):
        read(tmp_path / "missing.map")
