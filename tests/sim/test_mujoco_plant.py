"""tn.MujocoPlant (NavConfig(plant="mujoco")): contacts against the exact geometry, the motor
lag and the odometry against TriNav's own plant, and the reference scenario driven on both
plants (the MuJoCo run reaches the goal without collision, the two paths stay close)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import trinav as tn
from trinav.lab.cli import main
from trinav.lab.plant_compare import compare_plants
from trinav.sim.mujoco_plant import WALL_HALF_THICKNESS, wheel_odometry

mujoco = pytest.importorskip("mujoco", reason="the MuJoCo plant needs mujoco (trinav[mujoco])")

CFG = tn.MujocoPlantConfig()
H = CFG.timestep
#: What one physics step can move the robot (m) at the speeds of these tests, plus the
#: convex solver's tolerance: the resolution at which MuJoCo's contact distance is compared
#: with the exact clearance.
STEP_TOL = 0.5 * H + 1e-4

SQUARE = np.array([[0.25, 0.2], [-0.2, 0.2], [-0.2, -0.2], [0.25, -0.2]])


def clearance(world, robot, state):
    """The exact clearance (m) of `robot` at `state` in `world`."""
    if robot.footprint is None:
        return float(world.distance(state[:2])) - robot.radius
    return float(world.footprint_distance(state[:3], robot.footprint))


# Each world has one obstacle straight ahead of a robot at (0, 0) heading along +x.
OBSTACLES = {
    "wall": (tn.World(bounds=(-3, 6, -3, 3), walls=[[2.0, -1.0, 2.0, 1.0]]), WALL_HALF_THICKNESS),
    "oblique wall": (
        tn.World(bounds=(-3, 6, -3, 3), walls=[[1.5, -1.0, 2.5, 1.5]]),
        WALL_HALF_THICKNESS,
    ),
    "circle": (tn.World([[2.0, 0.1, 0.4]], bounds=(-3, 6, -3, 3)), 0.0),
    "box": (tn.World(bounds=(-3, 6, -3, 3), boxes=[[1.8, 2.6, -0.7, 0.4]]), 0.0),
    "polygon": (
        tn.World(bounds=(-3, 6, -3, 3), polygons=[[[1.8, 0.3], [2.6, -0.9], [3.0, 1.0]]]),
        0.0,
    ),
    "bounds": (tn.World(bounds=(-3, 1.2, -3, 3)), 0.0),
}


@pytest.mark.parametrize("name", list(OBSTACLES))
@pytest.mark.parametrize("footprint", [None, SQUARE], ids=["disk", "footprint"])
def test_contact_exactly_when_the_geometry_touches(name, footprint):
    """Driving into an obstacle, MuJoCo reports a contact exactly when the exact clearance is
    within the contact margin (and its distance is that clearance), and the robot collides
    exactly when the clearance reaches 0: all to the distance of one physics step, and a
    wall's half thickness (MuJoCo's walls are boxes)."""
    world, extra = OBSTACLES[name]
    robot = tn.Robot(footprint=footprint) if footprint is not None else tn.Robot()
    plant = tn.MujocoPlant(CFG, robot=robot, world=world)
    plant.reset([0.0, 0.0, 0.0, 0.4, 0.0])
    tol = STEP_TOL + extra
    margin = CFG.contact_margin
    seen = 0
    for _ in range(round(6.0 / H)):
        before = plant.state
        gap = clearance(world, robot, before)
        plant.step((0.4 / robot.top_speed, 0.0), H)
        reported = plant.contact_distance  # at the start of the step: at `before`
        if gap > margin + tol:
            assert reported is None, (gap, reported)
        elif gap < margin - tol:
            assert reported is not None and abs(reported - gap) <= tol, (gap, reported)
            seen += 1
        if plant.collided:
            break
        assert gap >= -tol, "drove into the obstacle without a collision"
    assert plant.collided, "never collided"
    assert seen >= 3  # the margin band was crossed in several steps
    hit = plant.collision
    assert -tol <= hit.clearance <= tol
    assert hit.clearance == pytest.approx(clearance(world, robot, hit.state), abs=1e-12)
    # It stays where it hit, at rest, and the clock runs on.
    t = plant.time
    for _ in range(5):
        s = plant.step((1.0, 0.5), 0.02)
    np.testing.assert_allclose(s[:2], hit.state[:2], atol=1e-12)
    assert s[3] == s[4] == 0.0
    assert plant.time == pytest.approx(t + 0.1)


def test_motor_lag_and_odometry_match_the_trinav_plant():
    """Gentle signals (within the floor's traction): the wheel speeds follow the same
    first-order motor lag as TriNav's plant (the velocity servo's gain is matched to
    motor_tau), the odometry of the joint speeds is the body's velocity, and the wheel
    angles integrate the speeds."""
    robot = tn.Robot()
    mj = tn.MujocoPlant(robot=robot)
    ref = tn.DifferentialDrive(robot=robot)
    mj.reset([0, 0, 0.3, 0.2, 0.0])
    ref.reset([0, 0, 0.3, 0.2, 0.0])
    dt, angle, last = 0.02, 0.0, mj.wheel_speeds[0]
    for k in range(150):
        u = (0.25 + 0.15 * math.sin(k * dt), 0.08 * math.sin(0.7 * k * dt))
        a, b = mj.step(u, dt), ref.step(u, dt)
        wl, wr = mj.wheel_speeds
        angle += 0.5 * dt * (last + wl)  # the trapezoid of the left wheel's speed
        last = wl
        # The motor lag: wheel speeds within 1% of the top speed of the closed-form plant's.
        np.testing.assert_allclose(mj.wheel_speeds, ref.wheel_speeds, atol=0.01 * 12.5)
        v, w = wheel_odometry(mj.wheel_speeds, robot)
        assert v == pytest.approx(a[3], abs=5e-3)
        assert w == pytest.approx(a[4], abs=2e-2)
        del b
    # (The trapezoid over the control steps is itself good to about 0.3% here.)
    assert mj.wheel_angles[0] == pytest.approx(angle, rel=1e-2)
    gap = np.hypot(*(mj.state[:2] - ref.state[:2]))
    assert gap < 0.02 * 3.0  # within 2% of the ~3 m driven


def test_interface_and_selection():
    """Both plants are a tn.Plant; NavConfig(plant=...) takes a kind, its value or the
    settings; bad values are refused, naming them."""
    assert isinstance(tn.MujocoPlant(), tn.Plant)
    assert isinstance(tn.DifferentialDrive(), tn.Plant)
    assert isinstance(tn.NavConfig(plant="mujoco").plant, tn.MujocoPlantConfig)
    assert isinstance(tn.NavConfig(plant=tn.PlantKind.MUJOCO).plant, tn.MujocoPlantConfig)
    assert isinstance(tn.NavConfig().plant, tn.PlantConfig)
    cfg = tn.MujocoPlantConfig(body_mass=20.0)
    assert tn.NavConfig(plant=cfg).plant is cfg
    with pytest.raises(tn.InvalidInputError, match="plant"):
        tn.NavConfig(plant="gazebo")
    with pytest.raises(tn.InvalidInputError, match="body_mass"):
        tn.MujocoPlantConfig(body_mass=-1.0)
    with pytest.raises(tn.InvalidInputError, match="multiple"):
        tn.MujocoPlant().step((0.1, 0.0), 0.003)
    with pytest.raises(tn.InvalidInputError, match="motor_signals"):
        tn.MujocoPlant().step((math.nan, 0.0), 0.02)


def test_reference_scenario_on_both_plants(capsys):
    """The reference scenario, full stack: the MuJoCo run reaches the goal without
    collision, and its path stays within DEVIATION of TriNav's plant's at the same times
    (the smallest clearance the stack keeps on this scenario is 0.118 m: a gap below
    DEVIATION cannot turn that clearance into contact) and within PATH_DEVIATION of it
    regardless of timing (one cell of the costmap the planners plan on, 0.05 m: both runs
    see the same cells)."""
    sc = tn.scenarios.seed()
    c = compare_plants(sc, tn.NavConfig(architecture="full"))
    trinav_run, mujoco_run = c.results
    assert trinav_run.success and not trinav_run.collided
    assert mujoco_run.success and not mujoco_run.collided, mujoco_run.reason
    deviation, path_deviation = 0.1, tn.CostmapConfig().resolution
    assert c.deviation["max"] < deviation, c.deviation
    assert c.deviation["path_max"] < path_deviation, c.deviation
    # The metrics see the MuJoCo run's states against the exact geometry too.
    assert mujoco_run.metrics["min_clearance"] > 0.0
    print("\n".join(c.lines()))


def test_cli_plant_options(capsys, tmp_path):
    """``trinav run --plant mujoco`` drives on MuJoCo and ``--against-plant`` prints the
    deviation; the trinav plant's noise options are refused with MuJoCo (usage error)."""
    code = main(["run", "--plant", "mujoco", "--noise", "0.1", "--out", str(tmp_path), "--quiet"])
    out, err = capsys.readouterr()
    assert code == 2 and "--noise" in err
    world = tn.World([[3.0, 1.2, 0.3]], (0.0, 6.0, 0.0, 3.0))
    sc = tn.Scenario(world, (0.7, 1.5, 0.0), (5.3, 1.5), name="corridor")
    path = tn.scenarios.save(sc, tmp_path / "corridor.yaml")
    argv = ["run", str(path), "--plant", "mujoco", "--against-plant", "trinav"]
    code = main([*argv, "--out", str(tmp_path), "--quiet"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "plant deviation max" in out
    record = json.loads((tmp_path / "corridor-full.json").read_text())
    assert record["plant"] == "mujoco"
    assert record["plant_deviation"]["against"] == "trinav"
    assert record["plant_deviation"]["max"] >= 0.0
