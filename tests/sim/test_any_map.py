"""Any map, driven end to end: polygons, boxes and walls, and grid maps in every format
(ROS map_server YAML with PGM or PNG, an image alone, a NumPy array, MovingAI), each
reaching its goal with no collision, judged outside the stack: the logged states against a
brute force over the map's own cells or the world's shapes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import trinav as tn
from trinav.lab import scenarios as S

REPO = Path(__file__).resolve().parents[2]
RADIUS = 0.3


# --- brute-force clearance ---------------------------------------------------------------


def cells_clearance(points, occupied, resolution, origin):
    """Distance (m) from each point to the nearest occupied cell square (0 inside one), by a
    scan over every occupied cell: the map's own cells, no index."""
    rows, cols = np.nonzero(occupied)
    x0 = origin[0] + cols * resolution
    y0 = origin[1] + rows * resolution
    out = np.empty(len(points))
    for i, (px, py) in enumerate(points):
        dx = np.maximum(np.maximum(x0 - px, px - (x0 + resolution)), 0.0)
        dy = np.maximum(np.maximum(y0 - py, py - (y0 + resolution)), 0.0)
        out[i] = np.sqrt(dx * dx + dy * dy).min()
    return out


def segment_distance(p, a, b):
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(ab @ ab, 1e-300), 0.0, 1.0)
    return float(np.hypot(*(p - (a + t * ab))))


def polygon_distance(p, poly):
    """Signed distance from `p` to a convex polygon (negative inside)."""
    edges = [segment_distance(p, poly[i], poly[(i + 1) % len(poly)]) for i in range(len(poly))]
    d = min(edges)
    e = np.roll(poly, -1, axis=0) - poly
    cross = e[:, 0] * (p[1] - poly[:, 1]) - e[:, 1] * (p[0] - poly[:, 0])
    inside = (cross >= 0).all() or (cross <= 0).all()
    return -d if inside else d


def shapes_clearance(points, world):
    """Signed clearance of each point to every shape of `world` and its bounds, brute force."""
    xmin, xmax, ymin, ymax = world.bounds
    out = []
    for p in np.asarray(points, dtype=float):
        best = min(p[0] - xmin, xmax - p[0], p[1] - ymin, ymax - p[1])
        for x, y, r in world.circles:
            best = min(best, math.hypot(p[0] - x, p[1] - y) - r)
        for poly in world.polygons:
            best = min(best, polygon_distance(p, poly))
        for bx0, bx1, by0, by1 in world.boxes:
            box = np.array([[bx0, by0], [bx1, by0], [bx1, by1], [bx0, by1]])
            best = min(best, polygon_distance(p, box))
        for x1, y1, x2, y2 in world.walls:
            best = min(best, segment_distance(p, np.array([x1, y1]), np.array([x2, y2])))
        out.append(best)
    return np.array(out)


def assert_drives_clear_of_the_cells(scenario, grid_map, architecture="full"):
    result = tn.Navigator(tn.NavConfig(architecture=architecture)).run(scenario)
    assert result.success and not result.collided, result.reason
    clear = cells_clearance(
        result.states[:, :2], grid_map.occupied, grid_map.resolution, grid_map.origin
    )
    # Clearance to the map's own cells (and the extent, a wall), judged by brute force.
    xmin, xmax, ymin, ymax = grid_map.extent
    x, y = result.states[:, 0], result.states[:, 1]
    clear = np.minimum(clear, np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y]))
    assert clear.min() >= RADIUS, clear.min()
    np.testing.assert_allclose(clear.min() - RADIUS, result.metrics["min_clearance"], atol=1e-9)
    return result


# --- a small floor plan, written in every format ------------------------------------------


def floor_plan():
    """A 10 x 6 m room at 0.1 m: a wall across the middle with a 1.2 m door, a pillar, a few
    unknown cells in a corner. Returns (occupied, unknown), row 0 at the bottom."""
    occ = np.zeros((60, 100), dtype=bool)
    occ[:, 48:52] = True  # the wall, 0.4 m thick at x = 4.8 .. 5.2 m
    occ[24:36, 48:52] = False  # the door: y = 2.4 .. 3.6 m
    occ[10:16, 20:26] = True  # a pillar
    occ[0, :] = occ[-1, :] = True
    occ[:, 0] = occ[:, -1] = True
    unknown = np.zeros_like(occ)
    unknown[52:58, 90:98] = True  # SLAM's grey, top right
    return occ, unknown


START, GOAL = (1.5, 1.5, 0.0), (8.5, 4.0)


def grey_image(occ, unknown):
    """ROS map_server grey levels, image row 0 at the top: free 254, occupied 0, unknown 205."""
    img = np.where(occ, 0, 254).astype(np.uint8)
    img[unknown] = 205
    return img[::-1]


def write_map(tmp_path, fmt):
    occ, unknown = floor_plan()
    if fmt == "ros-pgm":
        return tn.save_map(tn.GridMap(occ, 0.1, (-1.0, 2.0), unknown=unknown), tmp_path / "m.yaml")
    if fmt in ("ros-png", "ros-png-negate"):
        img = grey_image(occ, unknown)
        negate = fmt.endswith("negate")
        Image.fromarray(255 - img if negate else img).save(tmp_path / "m.png")
        (tmp_path / "m.yaml").write_text(
            "image: m.png\nresolution: 0.1\norigin: [-1.0, 2.0, 0.0]\n"
            f"negate: {int(negate)}\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
        )
        return tmp_path / "m.yaml"
    if fmt == "png":
        Image.fromarray(grey_image(occ, unknown)).save(tmp_path / "m.png")
        return tmp_path / "m.png"
    if fmt == "npy":
        cells = np.where(occ, 100, 0).astype(np.int16)
        cells[unknown] = -1
        np.save(tmp_path / "m.npy", cells)
        return tmp_path / "m.npy"
    if fmt == "movingai":
        rows = [
            "".join("@" if o or u else "." for o, u in zip(ro, ru)) for ro, ru in zip(occ, unknown)
        ]
        text = f"type octile\nheight {occ.shape[0]}\nwidth {occ.shape[1]}\nmap\n" + "\n".join(rows)
        (tmp_path / "m.map").write_text(text + "\n")
        return tmp_path / "m.map"
    raise ValueError(fmt)


FORMATS = {
    # format: (keywords of load_map, resolution, origin)
    "ros-pgm": ({}, 0.1, (-1.0, 2.0)),
    "ros-png": ({}, 0.1, (-1.0, 2.0)),
    "ros-png-negate": ({}, 0.1, (-1.0, 2.0)),
    "png": ({"resolution": 0.1, "origin": (-1.0, 2.0)}, 0.1, (-1.0, 2.0)),
    "npy": ({"resolution": 0.1, "origin": (-1.0, 2.0)}, 0.1, (-1.0, 2.0)),
    "movingai": ({}, 1.0, (0.0, 0.0)),
}


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_every_map_format_loads_the_same_cells_and_drives_to_its_goal(tmp_path, fmt):
    kwargs, res, origin = FORMATS[fmt]
    path = write_map(tmp_path, fmt)
    gm = tn.load_map(path, **kwargs)
    occ, unknown = floor_plan()
    np.testing.assert_array_equal(gm.occupied, occ | unknown)
    assert gm.resolution == res and gm.origin == origin
    if fmt == "movingai":
        # Cells of 1 m: the same plan at ten times the size, the robot ten times the margin.
        scale = 10.0
        start, goal = (START[0] * scale, START[1] * scale, 0.0), (GOAL[0] * scale, GOAL[1] * scale)
    else:
        start = (START[0] + origin[0], START[1] + origin[1], 0.0)
        goal = (GOAL[0] + origin[0], GOAL[1] + origin[1])
    sc = tn.Scenario(gm, start, goal, name=fmt)
    assert sc.grid_map is gm and sc.world.bounds == gm.extent
    assert_drives_clear_of_the_cells(sc, gm)


def test_the_office_map_drives_from_its_scenario_file():
    sc = S.load(REPO / "scenarios" / "office.yaml")
    assert sc.grid_map is not None and sc.grid_map.source.name == "office.yaml"
    for arch in ("full", "astar_dwa"):
        assert_drives_clear_of_the_cells(sc, sc.grid_map, arch)


def test_a_map_scenario_file_names_its_map_relative_to_itself(tmp_path):
    (tmp_path / "maps").mkdir()
    path = write_map(tmp_path / "maps", "ros-pgm")
    sc = tn.Scenario(tn.load_map(path), (0.5, 3.5, 0.0), (7.5, 6.0), name="rel")
    saved = S.save(sc, tmp_path / "sc.yaml")
    assert "map: maps/m.yaml" in saved.read_text()
    back = S.load(saved)
    np.testing.assert_array_equal(back.grid_map.occupied, sc.grid_map.occupied)
    assert back.grid_map.origin == sc.grid_map.origin and back.start == sc.start
    # A missing map is a ScenarioError naming the field, not a traceback.
    (tmp_path / "maps" / "m.yaml").unlink()
    with pytest.raises(tn.ScenarioError, match="world.map"):
        S.load(saved)


def test_a_map_alone_is_not_a_scenario(tmp_path):
    path = write_map(tmp_path, "ros-pgm")
    with pytest.raises(tn.ScenarioError, match="is a map"):
        S.load(path)
    with pytest.raises(tn.ScenarioError, match="start"):
        S.scenario_from(path)
    sc = S.scenario_from(path, (0.5, 3.5, 0.0), (7.5, 6.0))
    assert sc.grid_map is not None


# --- shapes ------------------------------------------------------------------------------


def shape_world():
    polygons = [
        tn.box_polygon((4.0, 3.2), (1.2, 0.8), 0.5),
        np.array([[7.0, 1.0], [8.2, 1.4], [7.6, 2.6]]),
    ]
    boxes = np.array([[10.0, 10.6, 0.0, 3.4], [10.0, 10.6, 4.6, 6.0]])  # a door at y 3.4..4.6
    walls = np.array([[2.0, 5.0, 6.0, 5.0], [12.5, 1.0, 12.5, 3.0]])
    circles = np.array([[5.5, 1.2, 0.4]])
    return tn.World(circles, (0.0, 14.0, 0.0, 6.0), polygons=polygons, boxes=boxes, walls=walls)


@pytest.mark.parametrize("architecture", ["full", "astar_dwa", "dwa_mpc"])
def test_polygons_boxes_and_walls_are_driven_clear_of_by_brute_force(architecture):
    world = shape_world()
    sc = tn.Scenario(world, (0.8, 2.0, 0.0), (13.2, 4.0), name="shapes")
    result = tn.Navigator(tn.NavConfig(architecture=architecture)).run(sc)
    assert result.success and not result.collided, result.reason
    clear = shapes_clearance(result.states[:, :2], world) - RADIUS
    assert clear.min() >= 0.0
    np.testing.assert_allclose(clear.min(), result.metrics["min_clearance"], atol=1e-9)
    # The World's own distances are the brute force's, state by state.
    np.testing.assert_allclose(world.distance(result.states[:, :2]) - RADIUS, clear, atol=1e-9)


def test_shape_scenario_files_round_trip(tmp_path):
    sc = tn.Scenario(shape_world(), (0.8, 2.0, 0.0), (13.2, 4.0), name="shapes")
    for suffix in (".yaml", ".json"):
        back = S.load(S.save(sc, tmp_path / f"s{suffix}"))
        assert back == sc
        np.testing.assert_array_equal(back.world.boxes, sc.world.boxes)
        np.testing.assert_array_equal(back.world.walls, sc.world.walls)
        for p, q in zip(back.world.polygons, sc.world.polygons):
            np.testing.assert_array_equal(p, q)


@pytest.mark.parametrize("make", [lambda: S.box_field(0.06, 1), lambda: S.rooms(2, (2, 3))])
def test_generated_shape_worlds_are_driven(make):
    sc = make()
    result = tn.Navigator(tn.NavConfig()).run(sc)
    assert result.success and not result.collided, (sc.name, result.reason)
    clear = shapes_clearance(result.states[::5, :2], sc.world) - RADIUS
    assert clear.min() >= 0.0
