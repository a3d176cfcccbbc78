"""Gymnasium environment steps per second: one :class:`trinav.gym.NavEnv`, a
:class:`trinav.gym.VecNavEnv` of 16 and of 64 environments (their scans in one Rust call per
step), beside IR-SIM stepping the same world (the reference scenario's 25 circles and its
bounds as a closed line, a 0.3 m differential-drive disk, a 360-beam 8 m lidar, 0.1 s steps,
headless), all driving the same slow arc. Every case records ``env_steps`` (episode steps
per call): steps per second are ``env_steps / time``.

    pytest benches/bench_gym.py --benchmark-json=bench-gym.json
    python benches/report.py bench-gym.json

One TriNav step is one planning period (0.1 s): five 50 Hz PID and plant steps (the plant
integrating and checking collisions on 2 ms substeps), then a 360-beam scan.
"""

from __future__ import annotations

import numpy as np
import pytest
from cases import QUICK

import trinav as tn

gymnasium = pytest.importorskip("gymnasium")
tgym = pytest.importorskip("trinav.gym")

ARC = (0.3, 0.4)  # (v, omega): a circle of 0.75 m radius, clear of the seed's obstacles
SIZES = (4,) if QUICK else (16, 64)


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
