"""A robot with a polygon footprint through the whole stack: the plant's collisions, the
metrics and whole runs, judged outside the stack by the NumPy brute force of
``tests/footprint_brute.py`` (separating axes over polygon edges and box sides).

The doorway: a rectangle 0.8 m long and 0.44 m wide (the centre between the wheels 0.2 m
from the rear, so its circumscribed radius is 0.64 m and its inscribed radius 0.2 m) drives
through a gap in a wall narrower than its circumscribed diameter (1.28 m) but wider than
its width; a disk robot of the same circumscribed radius finds no path at all."""

from __future__ import annotations

import math

import footprint_brute as fb
import numpy as np
import pytest

import trinav as tn

#: 0.8 m long, 0.44 m wide, the centre between the wheels 0.2 m from the rear.
RECTANGLE = [[0.6, 0.22], [-0.2, 0.22], [-0.2, -0.22], [0.6, -0.22]]
PLANT_DT = 0.02  # s, the navigator's control period at its default 50 Hz


def world_parts(world: tn.World):
    """(circles, convex shapes, bounds) of a World, for the brute force."""
    convex = [np.asarray(p, float) for p in world.polygons]
    convex += [fb.box_vertices(b) for b in world.boxes]
    convex += [np.asarray(w, float).reshape(2, 2) for w in world.walls]
    return world.circles, convex, world.bounds


def clearance(world: tn.World, footprint, poses) -> np.ndarray:
    circles, convex, bounds = world_parts(world)
    return fb.footprint_clearance(footprint, poses, circles, convex, bounds)


def drive_until_hit(plant, signals, world, steps: int = 400):
    """Hold `signals` for up to `steps` plant steps of PLANT_DT in `world`, stopping at the
    first contact; the plant's collision (None if none)."""
    for _ in range(steps):
        plant.step(signals, PLANT_DT, world)
        if plant.collided:
            break
    return plant.collision


def check_run_never_collides(result, world, robot):
    """The logged states and everything between them keep the footprint clear, by brute
    force. Between two logged states the wheel speeds move monotonically (first-order
    motors), so the centre moves at most ``max |v| dt`` and the heading at most
    ``max |omega| dt``: every point of the footprint moves at most ``L = dt (max |v| + rho
    max |omega|)`` and the clearance there is at least ``(c_k + c_k+1 - L) / 2``."""
    s = result.states
    c = clearance(world, robot.footprint, s[:, :3])
    assert c.min() > 0.0, c.min()
    # The run's own metric is the footprint's clearance at the logged states.
    assert result.metrics["min_clearance"] == pytest.approx(c.min(), abs=1e-9)
    dt = np.diff(result.times)
    speed = np.maximum(np.abs(s[:-1, 3]), np.abs(s[1:, 3]))
    turn = np.maximum(np.abs(s[:-1, 4]), np.abs(s[1:, 4]))
    reach = dt * (speed + robot.radius * turn)
    between = 0.5 * (c[:-1] + c[1:] - reach)
    assert between.min() > 0.0, between.min()
    return c


# --- the plant ---------------------------------------------------------------------------


def test_plant_stops_where_the_nose_meets_a_box():
    robot = tn.Robot(footprint=RECTANGLE)
    world = tn.World(None, (-5, 5, -5, 5), boxes=[[2.0, 3.0, -1.0, 1.0]])
    hit = drive_until_hit(tn.DifferentialDrive(robot=robot), (0.6, 0.0), world)
    assert hit is not None
    # The front face (0.6 m ahead of the centre) touches the box's face x = 2.
    assert hit.state[0] == pytest.approx(2.0 - 0.6, abs=1e-9)
    assert hit.state[1] == pytest.approx(0.0, abs=1e-12)
    assert hit.clearance == pytest.approx(0.0, abs=1e-9) and hit.clearance <= 0.0
    assert hit.clearance == world.footprint_distance(hit.state[:3], RECTANGLE)
    # A disk of the footprint's circumscribed radius would have stopped 0.04 m earlier.
    disk = tn.DifferentialDrive(robot=tn.Robot(radius=robot.radius))
    disk_hit = drive_until_hit(disk, (0.6, 0.0), world)
    assert disk_hit.state[0] == pytest.approx(2.0 - robot.radius, abs=1e-9)


@pytest.mark.parametrize("turn", [-0.5, 0.5])
def test_plant_catches_a_turning_corner(turn):
    # Turning in place 0.02 m from a box ahead: a front corner swings into it. The contact
    # heading solves 0.6 cos(theta) + 0.22 |sin(theta)| = 0.62 (the corner's x).
    robot = tn.Robot(footprint=RECTANGLE)
    world = tn.World(None, (-5, 5, -5, 5), boxes=[[0.62, 1.5, -2.0, 2.0]])
    hit = drive_until_hit(tn.DifferentialDrive(robot=robot), (0.0, turn), world, 200)
    assert hit is not None
    theta = abs(hit.state[2])
    assert 0.6 * math.cos(theta) + 0.22 * math.sin(theta) == pytest.approx(0.62, abs=1e-9)
    assert np.sign(hit.state[2]) == np.sign(turn)
    assert hit.state[:2] == pytest.approx([0.0, 0.0], abs=1e-12)
    assert abs(hit.clearance) < 1e-9
    # The disk of the same radius overlaps the box from the start, the footprint does not.
    assert world.distance((0.0, 0.0)) < robot.radius
    assert world.footprint_distance((0.0, 0.0, 0.0), RECTANGLE) == pytest.approx(0.02)


def test_plant_without_a_footprint_keeps_the_disk():
    world = tn.World(None, (-5, 5, -5, 5), boxes=[[2.0, 3.0, -1.0, 1.0]])
    hit = drive_until_hit(tn.DifferentialDrive(robot=tn.Robot(radius=0.3)), (0.6, 0.0), world)
    assert hit is not None
    assert hit.state[0] == pytest.approx(2.0 - 0.3, abs=1e-9)
    assert hit.clearance == float(world.distance(hit.state[:2])) - 0.3


# --- the doorway -------------------------------------------------------------------------

#: (gap width, its centre y, navigator options): the default grid, and a finer one for the
#: tighter gap (inflated by the inscribed radius 0.2 m plus the margin, a 0.25 m cell does
#: not fit through 0.6 m).
DOORWAYS = {
    "0.8m": (0.8, 0.125, {}),
    "0.6m": (0.6, 0.05, {"resolution": 0.1, "inflation_margin": 0.02}),
}


def doorway(gap: float, centre: float) -> tn.Scenario:
    """A wall of two boxes across the map at x in [3, 3.2] with a gap of `gap` metres
    centred at y = `centre`; start on one side, goal on the other, off the gap's axis."""
    boxes = [[3.0, 3.2, -4.0, centre - gap / 2], [3.0, 3.2, centre + gap / 2, 4.0]]
    world = tn.World(None, (-1.0, 7.0, -4.0, 4.0), boxes=boxes)
    return tn.Scenario(world, (0.5, 1.0, 0.0), (5.5, -0.5), name=f"doorway-{gap}")


@pytest.mark.parametrize("door", sorted(DOORWAYS))
@pytest.mark.parametrize("architecture", ["full", "astar_dwa"])
def test_rectangle_drives_through_a_doorway_the_disk_cannot(door, architecture):
    gap, centre, options = DOORWAYS[door]
    robot = tn.Robot(footprint=RECTANGLE)
    assert 2 * robot.inscribed_radius < 0.44 < gap < 2 * robot.radius
    scenario = doorway(gap, centre)
    config = tn.NavConfig(architecture=architecture, robot=robot, **options)
    episode = tn.Navigator(config).episode(scenario)
    # A* plans on the grid inflated by the inscribed radius (plus the margin).
    assert episode.inflation == robot.inscribed_radius + config.inflation_margin
    result = episode.run()
    assert result.success and not result.collided, result.reason
    # It went through the gap: its centre crossed the wall within the gap.
    x, y = result.states[:, 0], result.states[:, 1]
    inside = (x >= 3.0) & (x <= 3.2)
    assert inside.any() and (np.abs(y[inside] - centre) < gap / 2).all()
    assert x[0] < 3.0 < 3.2 < x[-1]
    check_run_never_collides(result, scenario.world, robot)
    # The disk of the same circumscribed radius finds no path: the doorway is shut to it.
    disk = tn.Navigator(
        tn.NavConfig(architecture=architecture, robot_radius=robot.radius, **options)
    ).run(scenario)
    assert disk.outcome is tn.Outcome.NO_PATH and not disk.success


def test_a_disk_robot_plans_on_its_radius():
    config = tn.NavConfig(robot_radius=0.35)
    episode = tn.Navigator(config).episode(doorway(2.0, 0.0))
    assert episode.robot.inscribed_radius == episode.robot.radius == 0.35
    assert episode.inflation == 0.35 + config.inflation_margin


# --- random footprints in random worlds --------------------------------------------------


def random_footprint(rng) -> np.ndarray:
    """A convex footprint: a few angles on an ellipse about a point near the centre."""
    while True:
        k = int(rng.integers(3, 8))
        a = rng.uniform(0.2, 0.55)
        b = a * rng.uniform(0.35, 1.0)
        angles = (np.arange(k) + 0.6 * rng.random(k)) * 2 * np.pi / k
        pts = np.column_stack([a * np.cos(angles), b * np.sin(angles)])
        pts += rng.uniform(-0.25, 0.25, 2) * b
        try:
            return tn.Robot(footprint=pts).footprint
        except tn.InvalidInputError:
            continue


def random_world(rng) -> tn.World:
    """Circles, boxes, convex polygons and walls scattered over the middle of a 12 m x 8 m
    map (x in [3.2, 8.8]), no shape reaching within 2 m of x = 1 (the start) or x = 11
    (the goal), so any footprint here stands clear there."""
    bounds = (0.0, 12.0, -4.0, 4.0)

    def spot():
        return rng.uniform([3.2, -3.5], [8.8, 3.5])

    circles = [[*spot(), rng.uniform(0.1, 0.5)] for _ in range(int(rng.integers(4, 12)))]
    boxes = []
    for _ in range(int(rng.integers(2, 7))):
        p, s = spot(), rng.uniform(0.1, 0.8, 2)
        boxes.append([p[0], p[0] + s[0], p[1], p[1] + s[1]])
    polygons = []
    for _ in range(int(rng.integers(0, 5))):
        k, r = int(rng.integers(3, 7)), rng.uniform(0.15, 0.6)
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        if np.diff(np.concatenate([ang, [ang[0] + 2 * np.pi]])).max() >= np.pi:
            continue
        polygons.append(spot() + r * np.column_stack([np.cos(ang), np.sin(ang)]))
    walls = []
    for _ in range(int(rng.integers(1, 5))):
        p, a = spot(), rng.uniform(0, 2 * np.pi)
        walls.append([*p, *(p + rng.uniform(0.3, 1.2) * np.array([np.cos(a), np.sin(a)]))])
    return tn.World(circles, bounds, boxes=boxes, polygons=polygons, walls=walls)


@pytest.mark.parametrize("architecture", ["astar", "astar_dwa", "dwa"])
def test_plant_and_brute_force_agree_on_random_footprint_runs(architecture):
    # Pure pursuit ("astar") follows a path planned for the inscribed radius and checks
    # nothing, so some of its runs collide: the plant must then stop exactly where the brute
    # force sees contact. Runs that do not collide keep every logged state clear.
    outcomes = []
    for seed in range(10):
        rng = np.random.default_rng(1000 * seed + len(architecture))
        robot = tn.Robot(footprint=random_footprint(rng))
        world = random_world(rng)
        start, goal = (1.0, rng.uniform(-2.0, 2.0), 0.0), (11.0, rng.uniform(-2.0, 2.0))
        config = tn.NavConfig(architecture=architecture, robot=robot, timeout=50.0)
        episode = tn.Navigator(config).episode(tn.Scenario(world, start, goal))
        result = episode.run()
        outcomes.append(result.outcome)
        if result.outcome is tn.Outcome.NO_PATH:
            continue
        c = clearance(world, robot.footprint, result.states[:, :3])
        if result.collided:
            # Every state before the contact is clear; the contact state touches.
            assert (c[:-1] >= 0.0).all(), (seed, c[:-1].min())
            assert abs(c[-1]) < 1e-6, (seed, c[-1])
            hit = episode.plant.collision
            np.testing.assert_array_equal(hit.state[:3], result.states[-1, :3])
            assert hit.clearance == pytest.approx(c[-1], abs=1e-9)
        else:
            assert c.min() >= 0.0, (seed, c.min())
            assert result.metrics["min_clearance"] == pytest.approx(c.min(), abs=1e-9)
    assert outcomes.count(tn.Outcome.GOAL) >= 5, outcomes


def test_plant_and_brute_force_agree_on_random_drives():
    # Random motor signals in random worlds until something is hit (or 8 s pass): every
    # logged state before the contact is clear, the contact touches, and a run that never
    # collides stays clear throughout.
    hits = 0
    for seed in range(16):
        rng = np.random.default_rng(seed)
        robot = tn.Robot(footprint=random_footprint(rng))
        world = random_world(rng)
        plant = tn.DifferentialDrive(robot=robot)
        plant.reset([1.0, rng.uniform(-2.0, 2.0), rng.uniform(-0.5, 0.5), 0.0, 0.0])
        states = [plant.state]
        signals = np.array([0.5, 0.0])
        for _ in range(400):
            signals = np.clip(signals + rng.normal(0.0, [0.05, 0.15]), [-0.3, -0.8], [1.0, 0.8])
            states.append(plant.step(signals, PLANT_DT, world))
            if plant.collided:
                break
        c = clearance(world, robot.footprint, np.array(states)[:, :3])
        if plant.collided:
            hits += 1
            assert (c[:-1] >= 0.0).all(), (seed, c[:-1].min())
            assert abs(c[-1]) < 1e-6 and plant.collision.clearance == pytest.approx(c[-1])
        else:
            assert c.min() >= 0.0, (seed, c.min())
    assert 4 <= hits <= 14, hits
