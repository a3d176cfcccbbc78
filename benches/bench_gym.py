"""Gymnasium environment steps per second: one :class:`trinav.gym.NavEnv` and a
:class:`trinav.gym.VecNavEnv` of 1, 8 and 64 environments (every sub-environment's PID
loops, plant and scan in one Rust call per step), the same vectorised step the way it was
done before (``python_plant_vec``: the Python PID loops and plant per sub-environment, only
the scans in one Rust call, :meth:`trinav.Lidar.scan_many`), beside IR-SIM stepping the same
world (the reference scenario's 25 circles and its bounds as a closed line, a 0.3 m
differential-drive disk, a 360-beam 8 m lidar, 0.1 s steps, headless), all driving the same
slow arc. Every case records ``env_steps`` (episode steps per call): steps per second are
``env_steps / time``.

    pytest benches/bench_gym.py --benchmark-json=bench-gym.json
    python benches/report.py bench-gym.json

One TriNav step is one planning period (0.1 s): five 50 Hz PID and plant steps (the plant
integrating and checking collisions on 2 ms substeps), then a 360-beam scan.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cases import QUICK

import trinav as tn
from trinav.control.pid import VelocityController

gymnasium = pytest.importorskip("gymnasium")
tgym = pytest.importorskip("trinav.gym")

ARC = (0.3, 0.4)  # (v, omega): a circle of 0.75 m radius, clear of the seed's obstacles
SIZES = (1, 4) if QUICK else (1, 8, 64)


def _config():
    return tgym.EnvConfig(nav=tn.NavConfig(sensor=tn.Lidar(beams=360, range_max=8.0)))


def test_rust_navenv_single(benchmark):
    env = tgym.NavEnv(tn.scenarios.seed(), _config())
    env.reset(seed=0)
    action = np.array(ARC, dtype=np.float32)

    def step():
        *_, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset()

    benchmark.group = "gym-steps"
    benchmark.extra_info["env_steps"] = 1
    benchmark(step)


@pytest.mark.parametrize("n", SIZES)
def test_rust_vecnavenv(benchmark, n):
    vec = tgym.VecNavEnv(n, tn.scenarios.seed(), _config())
    vec.reset(seed=0)
    actions = np.tile(np.array(ARC, dtype=np.float32), (n, 1))
    benchmark.group = "gym-steps"
    benchmark.extra_info["env_steps"] = n
    benchmark(vec.step, actions)


class _PythonPlantVec:
    """The vectorised step as it was before the core simulated it: per sub-environment the
    Python PID loops and plant (the navigator's), the scans of all in one Rust call, the
    observations and rewards assembled per sub-environment. Noise-free, no movers: what
    the arc benchmark needs."""

    def __init__(self, n, scenario, config):
        nav = config.nav
        self.robot = nav.robot_for()
        self.dt = 1.0 / nav.control_rate
        self.per_step = round(nav.control_rate / nav.planning_rate)
        self.scenario, self.config, self.lidar = scenario, config, config.lidar
        self.plants = [tn.DifferentialDrive(nav.plant, robot=self.robot) for _ in range(n)]
        self.ctrls = [VelocityController(nav.pid_config(), robot=self.robot) for _ in range(n)]
        start = np.array([*scenario.start, 0.0, 0.0])
        self.states = [p.reset(start) for p in self.plants]
        self.steps = [0] * n
        rb = self.robot
        self.lo, self.hi = np.array([rb.v_min, -rb.omega_max]), np.array([rb.v_max, rb.omega_max])

    def step(self, actions):
        sc, cfg, lid, rb = self.scenario, self.config, self.lidar, self.robot
        gx, gy = sc.goal
        rewards = np.zeros(len(self.plants))
        for i, (plant, ctrl) in enumerate(zip(self.plants, self.ctrls)):
            a = np.clip(np.asarray(actions[i], dtype=np.float64), self.lo, self.hi)
            before = math.hypot(self.states[i][0] - gx, self.states[i][1] - gy)
            for _ in range(self.per_step):
                s = self.states[i]
                u = ctrl.step((float(a[0]), float(a[1])), (s[3], s[4]))
                self.states[i] = plant.step(u, self.dt, sc.truth)
                self.steps[i] += 1
                if plant.collided:
                    break
            s = self.states[i]
            rewards[i] = cfg.progress_reward * (before - math.hypot(s[0] - gx, s[1] - gy))
        poses = np.array([s[:3] for s in self.states])
        ranges = lid.scan_many(sc.truth, poses, np.array(self.steps) * self.dt)
        obs = np.empty((len(self.plants), lid.beams + 4), dtype=np.float32)
        for i, s in enumerate(self.states):
            x, y, th, v, w = (float(c) for c in s)
            c, sn = math.cos(th), math.sin(th)
            dx, dy = gx - x, gy - y
            obs[i, : lid.beams] = np.clip(ranges[i], 0.0, lid.range_max)
            obs[i, lid.beams :] = (
                c * dx + sn * dy,
                -sn * dx + c * dy,
                min(max(v, -rb.top_speed), rb.top_speed),
                min(max(w, -rb.top_turn_rate), rb.top_turn_rate),
            )
        return obs, rewards


@pytest.mark.parametrize("n", SIZES)
def test_python_plant_vec(benchmark, n):
    vec = _PythonPlantVec(n, tn.scenarios.seed(), _config())
    actions = np.tile(np.array(ARC, dtype=np.float32), (n, 1))
    vec.step(actions)
    benchmark.group = "gym-steps"
    benchmark.extra_info["env_steps"] = n
    benchmark(vec.step, actions)


def test_irsim_step(benchmark, tmp_path):
    irsim = pytest.importorskip("irsim", reason="IR-SIM (pip install ir-sim) is not installed")
    yaml = pytest.importorskip("yaml")
    sc = tn.scenarios.seed()
    xmin, xmax, ymin, ymax = sc.world.bounds
    ring = [[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax], [xmin, ymin]]
    world = {
        "world": {
            "height": ymax - ymin,
            "width": xmax - xmin,
            "offset": [xmin, ymin],
            "step_time": 0.1,
            "sample_time": 0.1,
            "collision_mode": "stop",
        },
        "robot": [
            {
                "kinematics": {"name": "diff"},
                "shape": {"name": "circle", "radius": 0.3},
                "state": [*sc.start],
                "goal": [*sc.goal, 0.0],
                "sensors": [
                    {
                        "type": "lidar2d",
                        "range_min": 0.0,
                        "range_max": 8.0,
                        "angle_range": 2 * np.pi,
                        "number": 360,
                    }
                ],
            }
        ],
        "obstacle": [
            {"shape": {"name": "circle", "radius": float(r)}, "state": [float(x), float(y), 0.0]}
            for x, y, r in sc.world.circles
        ]
        + [{"shape": {"name": "linestring", "vertices": ring}, "state": [0.0, 0.0, 0.0]}],
    }
    path = tmp_path / "seed.yaml"
    path.write_text(yaml.safe_dump(world))
    env = irsim.make(str(path), headless=True, log_level="ERROR")
    action = np.array([[ARC[0]], [ARC[1]]])

    def step():
        env.step(action)
        return env.get_lidar_scan()["ranges"]

    benchmark.group = "gym-steps"
    benchmark.extra_info["env_steps"] = 1
    ranges = benchmark(step)
    assert len(ranges) == 360
