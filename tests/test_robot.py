"""tn.Robot: the one home of the robot's size and limits. Every parameter, set once through
the API, a scenario file or the command line, is the value every layer uses: read back from
the layers of a run (the Rust DWA core's own configuration, the MPC, the PID loops, the
plant, the A* inflation, the metrics) and from what the run reports."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import trinav as tn
from trinav.lab import scenarios as S
from trinav.lab.cli import main

#: A new value for every numeric robot field (each valid with the others' defaults).
CHANGED = {
    "radius": 0.25,
    "wheel_base": 0.45,
    "wheel_radius": 0.1,
    "max_wheel_speed": 15.0,
    "motor_tau": 0.04,
    "v_min": -0.1,
    "v_max": 0.7,
    "omega_max": 1.0,
    "accel_v": 0.8,
    "accel_omega": 2.5,
    "tau_v": 0.25,
    "tau_omega": 0.12,
}
#: Which layers read which field (the DWA core's name where it differs).
DWA_CORE = {
    "radius": "robot_radius",
    "v_min": "v_min",
    "v_max": "v_max",
    "omega_max": "omega_max",
    "accel_v": "accel_v",
    "accel_omega": "accel_omega",
    "tau_v": "tau_v",
    "tau_omega": "tau_omega",
}
MPC = ("radius", "v_min", "v_max", "omega_max", "accel_v", "accel_omega", "tau_v", "tau_omega")
WHEELS = ("wheel_base", "wheel_radius", "max_wheel_speed", "motor_tau")


def test_every_field_is_covered():
    assert set(CHANGED) == set(tn.robot.ROBOT_FIELDS)
    for name, value in CHANGED.items():
        assert getattr(tn.Robot(), name) != value


def short_scenario(robot=None):
    """A 6 m corridor, driven for a few seconds."""
    world = tn.World([[3.0, 1.0, 0.3]], (0.0, 6.0, 0.0, 3.0))
    return tn.Scenario(world, (0.7, 1.5, 0.0), (5.3, 1.5), name="corridor", robot=robot)


def check_layers(episode, result, name, value):
    """Every layer that uses robot field `name` holds `value`."""
    robot = episode.robot
    assert getattr(robot, name) == value
    assert getattr(result.robot, name) == value
    assert getattr(episode.plant.robot, name) == value
    assert getattr(episode.controller.robot, name) == value
    if name in DWA_CORE:
        assert episode.dwa.core_values()[DWA_CORE[name]] == value
        assert getattr(episode.dwa.robot, name) == value
    if name in MPC:
        cfg = episode.mpc.config
        want = {"radius": cfg.robot_radius, "accel_v": cfg.dv_max / cfg.period,
                "accel_omega": cfg.dw_max / cfg.period}.get(name)  # fmt: skip
        got = want if want is not None else getattr(cfg, name)
        assert got == pytest.approx(value, rel=1e-12)
    if name == "radius":
        assert episode.inflation == value + episode.cfg.inflation_margin
        assert result.metrics["robot_radius"] == value
        clear = episode.scenario.world.distance(result.states[:, :2]) - value
        assert result.metrics["min_clearance"] == pytest.approx(clear.min())
    if name in WHEELS:
        # Feedforward 1 holds the robot's top speed: it follows the wheels.
        assert episode.plant.top_speed == robot.top_speed
        assert episode.controller.linear.config.kff == pytest.approx(1.0 / robot.top_speed)
        assert episode.controller.angular.config.kff == pytest.approx(1.0 / robot.top_turn_rate)
    if name in ("tau_v", "tau_omega", "motor_tau"):
        lin, ang = episode.cfg.pid_config().gains(robot)
        assert episode.controller.linear.config.setpoint_alpha == lin.setpoint_alpha
        assert episode.controller.angular.config.setpoint_alpha == ang.setpoint_alpha


def run_episode(config, scenario):
    episode = tn.Navigator(config).episode(scenario)
    return episode, episode.run()


@pytest.mark.parametrize("name", sorted(CHANGED))
def test_set_in_the_api_is_the_value_everywhere(name):
    robot = tn.Robot(**{name: CHANGED[name]})
    episode, result = run_episode(tn.NavConfig(robot=robot, timeout=3.0), short_scenario())
    check_layers(episode, result, name, CHANGED[name])


@pytest.mark.parametrize("name", sorted(CHANGED))
def test_set_in_a_scenario_file_is_the_value_everywhere(name, tmp_path):
    sc = short_scenario(tn.Robot(**{name: CHANGED[name]}))
    path = S.save(sc, tmp_path / "sc.yaml")
    loaded = S.load(path)
    assert loaded.robot == sc.robot
    episode, result = run_episode(tn.NavConfig(timeout=3.0), loaded)
    check_layers(episode, result, name, CHANGED[name])


@pytest.mark.parametrize("name", sorted(CHANGED))
def test_set_on_the_command_line_is_the_value_everywhere(name, tmp_path, capsys, monkeypatch):
    seen = {}
    real = tn.sim.navigator.Navigator.episode

    def spy(self, scenario, **kw):
        seen["episode"] = episode = real(self, scenario, **kw)
        return episode

    monkeypatch.setattr(tn.sim.navigator.Navigator, "episode", spy)
    path = S.save(short_scenario(), tmp_path / "sc.json")
    flag = "--" + name.replace("_", "-")
    code = main(["run", str(path), flag, str(CHANGED[name]), "--timeout", "3", "--out",
                 str(tmp_path / "out"), "--quiet"])  # fmt: skip
    assert code in (0, 3)
    episode = seen["episode"]
    record = json.loads((tmp_path / "out" / "corridor-full.json").read_text())
    assert record["robot"][name] == CHANGED[name]
    assert getattr(episode.robot, name) == CHANGED[name]
    # The layers the run was made of hold it too (rebuilt from the episode's config).
    check_layers(*run_episode(episode.cfg, episode.scenario), name, CHANGED[name])


def test_a_radius_set_on_the_config_is_the_one_simulated():
    """NavConfig(robot_radius=r) once planned for r but simulated the default 0.3 m."""
    episode, result = run_episode(tn.NavConfig(robot_radius=0.5, timeout=3.0), short_scenario())
    check_layers(episode, result, "radius", 0.5)


def test_the_config_robot_wins_over_the_scenarios():
    sc = short_scenario(tn.Robot(radius=0.2))
    assert tn.NavConfig().robot_for(sc).radius == 0.2
    assert tn.NavConfig(robot=tn.Robot(radius=0.35)).robot_for(sc).radius == 0.35
    assert tn.NavConfig(robot_radius=0.35).robot_for(sc).radius == 0.35


def test_one_robot_named_twice_must_agree():
    a, b = tn.Robot(radius=0.2), tn.Robot(radius=0.4)
    assert tn.NavConfig(dwa=tn.DWAConfig(robot=a)).robot == a
    with pytest.raises(tn.InvalidInputError, match="once"):
        tn.NavConfig(robot=b, dwa=tn.DWAConfig(robot=a))
    with pytest.raises(tn.InvalidInputError, match="once"):
        tn.NavConfig(dwa=tn.DWAConfig(robot=a), mpc=tn.MPCConfig(robot=b))
    assert tn.NavConfig(robot=a, dwa=tn.DWAConfig(robot=a)).robot == a


def test_a_faster_robot_drives_faster():
    """Behaviour, not just bookkeeping: the DWA's and the plant's speed limit is v_max."""
    slow = tn.Navigator(tn.NavConfig(robot=tn.Robot(v_max=0.4))).run(short_scenario())
    fast = tn.Navigator(tn.NavConfig(robot=tn.Robot(v_max=0.8))).run(short_scenario())
    assert slow.success and fast.success
    assert slow.states[:, 3].max() <= 0.4 + 0.02
    assert fast.states[:, 3].max() > 0.6
    assert fast.metrics["time_to_goal"] < slow.metrics["time_to_goal"]


# --- the record itself -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"radius": -0.1}, "radius"),
        ({"wheel_base": 0.0}, "wheel_base"),
        ({"wheel_radius": math.nan}, "wheel_radius"),
        ({"max_wheel_speed": math.inf}, "max_wheel_speed"),
        ({"v_min": 0.2}, "v_min"),
        ({"v_max": 1.5}, "top speed"),
        ({"v_min": -1.5}, "top speed"),
        ({"omega_max": 6.0}, "turn rate"),
        ({"tau_v": 0.0}, "tau_v"),
        ({"accel_omega": -1.0}, "accel_omega"),
        ({"v_max": "fast"}, "v_max"),
        ({"footprint": [[0, 0], [1, 0]]}, "3 vertices"),
        ({"footprint": [[1, 1], [2, 1], [2, 2], [1, 2]]}, "centre"),
        ({"footprint": [[1, 0], [-1, 0.5], [0, 0], [-1, -0.5]]}, "convex"),
        (
            {"footprint": [[0.3, 0.2], [-0.3, 0.2], [-0.3, -0.2], [0.3, -0.2]], "radius": 0.3},
            "circumscribed",
        ),
    ],
)
def test_bad_robots(kwargs, words):
    with pytest.raises(tn.InvalidInputError, match=words):
        tn.Robot(**kwargs)


def test_footprint_sets_the_radius_and_round_trips():
    box = [[0.4, 0.25], [-0.2, 0.25], [-0.2, -0.25], [0.4, -0.25]]
    r = tn.Robot(footprint=box)
    assert r.radius == pytest.approx(math.hypot(0.4, 0.25))
    assert r.inscribed_radius == pytest.approx(0.2)
    clockwise = tn.Robot(footprint=box[::-1])
    np.testing.assert_array_equal(clockwise.footprint, r.footprint)
    assert tn.Robot.from_dict(r.to_dict()) == r
    assert hash(tn.Robot.from_dict(r.to_dict())) == hash(r)
    assert r.with_values(footprint=None, radius=0.3) == tn.Robot()


@settings(max_examples=60, deadline=None)
@given(
    radius=st.floats(0.0, 2.0),
    v_max=st.floats(0.05, 1.0),
    tau_v=st.floats(1e-3, 10.0),
    wheel_radius=st.floats(0.01, 1.0),
)
def test_file_form_round_trips_exactly(radius, v_max, tau_v, wheel_radius):
    r = tn.Robot(radius=radius, v_max=v_max, tau_v=tau_v, wheel_radius=wheel_radius,
                 max_wheel_speed=100.0)  # fmt: skip
    back = tn.Robot.from_dict(json.loads(json.dumps(r.to_dict())))
    assert back == r


def test_unknown_file_fields_are_refused():
    with pytest.raises(tn.InvalidInputError, match="unknown robot fields"):
        tn.Robot.from_dict({"radius": 0.3, "mass": 20.0})
