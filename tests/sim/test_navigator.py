"""The navigation loop end to end: reached, collision-free (judged from the logged states
against exact geometry, not from the navigator's own flags), deterministic, and measured."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import trinav as tn
from trinav.lab.cli import main
from trinav.lab.plot import report
from trinav.sim.navigator import NavConfig, Navigator
from trinav.sim.plant import PlantConfig

RADIUS = 0.3


def clearance(scenario: tn.Scenario, states: np.ndarray) -> np.ndarray:
    """Clearance (m) of the robot disk at every logged state, by brute force."""
    p = states[:, :2]
    c = scenario.world.circles
    xmin, xmax, ymin, ymax = scenario.world.bounds
    walls = np.min([p[:, 0] - xmin, xmax - p[:, 0], p[:, 1] - ymin, ymax - p[:, 1]], axis=0)
    if len(c) == 0:
        return walls - RADIUS
    d = np.hypot(p[:, None, 0] - c[None, :, 0], p[:, None, 1] - c[None, :, 1]) - c[None, :, 2]
    return np.minimum(walls, d.min(axis=1)) - RADIUS


def assert_reached_safely(scenario: tn.Scenario, result) -> None:
    assert result.success, result.reason
    assert clearance(scenario, result.states).min() >= 0.0
    assert np.hypot(*(result.states[-1, :2] - scenario.goal)) < NavConfig().goal_tolerance


@pytest.fixture(scope="module")
def seed_runs():
    sc = tn.scenarios.seed()
    return sc, {a: Navigator(NavConfig(architecture=a)).run(sc) for a in ("full", "astar_dwa")}


def test_reference_scenario_is_reached_without_collision(seed_runs):
    sc, runs = seed_runs
    result = runs["full"]
    assert_reached_safely(sc, result)
    assert not result.collided
    assert result.metrics["min_clearance"] == pytest.approx(
        clearance(sc, result.states).min(), abs=1e-12
    )
    # The report's envelope: linear velocity within 0..v_max, angular within the limits.
    v, w = result.states[:, 3], result.states[:, 4]
    assert v.min() >= -1e-9 and v.max() <= NavConfig().dwa_config().v_max + 0.02
    assert np.abs(w).max() <= NavConfig().dwa_config().omega_max + 0.05


def test_full_stack_reaches_a_suite_of_forests_gaps_and_traps():
    suite = tn.scenarios.suite("all", n=2, seed=11)
    assert len(suite) == 18
    for sc in suite:
        assert_reached_safely(sc, Navigator(NavConfig()).run(sc))


def test_dwa_alone_is_trapped_where_the_full_stack_escapes():
    sc = tn.scenarios.u_trap(seed=1, depth=4.0, width=3.0)
    assert not Navigator(NavConfig(architecture="dwa")).run(sc).success
    assert_reached_safely(sc, Navigator(NavConfig()).run(sc))


def test_mpc_commands_are_smoother_than_dwa_at_the_same_pace(seed_runs):
    sc, runs = seed_runs
    full, no_mpc = runs["full"], runs["astar_dwa"]
    m = full.metrics
    assert m["mpc_tv_omega"] < m["dwa_tv_omega"]
    assert m["mpc_fallbacks"] == 0
    assert (
        abs(m["time_to_goal"] - no_mpc.metrics["time_to_goal"])
        <= 0.05 * no_mpc.metrics["time_to_goal"]
    )
    for sc in tn.scenarios.suite("forest", n=1, seed=2):
        m = Navigator(NavConfig()).run(sc).metrics
        assert m["mpc_tv_omega"] < m["dwa_tv_omega"]


def test_runs_are_deterministic_for_a_seed():
    sc = tn.scenarios.random_forest(density=0.1, seed=4)
    noisy = PlantConfig(velocity_noise_std=0.01, slip_fraction=0.05)
    runs = [Navigator(NavConfig(plant=noisy, seed=s)).run(sc) for s in (7, 7, 8)]
    assert np.array_equal(runs[0].states, runs[1].states)
    assert np.array_equal(runs[0].mpc_commands, runs[1].mpc_commands)
    assert not np.array_equal(runs[0].states, runs[2].states)


def test_metrics_follow_their_definitions(seed_runs):
    sc, runs = seed_runs
    r = runs["full"]
    m = r.metrics
    steps = np.diff(r.states[:, :2], axis=0)
    assert m["path_length"] == pytest.approx(np.hypot(*steps.T).sum(), rel=1e-12)
    assert m["path_length_ratio"] == pytest.approx(m["path_length"] / m["astar_length"])
    tv = np.abs(np.diff(r.mpc_commands, axis=0)).sum(axis=0)
    assert (m["mpc_tv_v"], m["mpc_tv_omega"]) == pytest.approx(tuple(tv))
    dt = 1.0 / NavConfig().control_rate
    jerk = np.diff(r.states[:, 3], n=2) / dt**2
    assert m["rms_jerk"] == pytest.approx(math.sqrt(np.mean(jerk**2)))
    assert m["time_to_goal"] == pytest.approx(r.times[-1])
    assert m["final_position_error"] == pytest.approx(np.hypot(*(r.states[-1, :2] - sc.goal)))
    assert len(r.dwa_commands) == len(r.mpc_commands) == len(r.plan_times)
    assert len(r.states) == len(r.times) == len(r.motor_signals) + 1
    assert np.abs(r.motor_signals).max() <= 1.0
    for layer in ("astar", "dwa", "mpc", "pid", "plant"):
        t = m["time_per_layer"][layer]
        assert 0 < t["p50"] <= t["p99"]


def test_layers_used_by_each_architecture():
    sc = tn.scenarios.seed()
    for arch, path, mpc in (
        ("astar", True, False),
        ("dwa", False, False),
        ("dwa_mpc", False, True),
        ("full", True, True),
    ):
        r = Navigator(NavConfig(architecture=arch, timeout=5.0)).run(sc)
        assert (len(r.simplified_path) > 0) == path, arch
        assert (len(r.mpc_commands) > 0) == mpc, arch
        assert len(r.dwa_commands) == len(r.plan_times) > 0


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"architecture": "teleport"}, "teleport"),
        ({"planning_rate": 0.0}, "planning_rate"),
        ({"timeout": float("nan")}, "timeout"),
        ({"control_rate": 45.0}, "multiple"),
        ({"goal_tolerance": -1.0}, "goal_tolerance"),
        # The MPC tracks the DWA's rollout: 30 steps of 0.1 s need 3 s of it, not 2.
        ({"mpc": tn.MPCConfig(horizon=30)}, "predict_time=3"),
        ({"mpc": tn.MPCConfig(dt=0.05)}, "same dt"),
    ],
)
def test_bad_configs_raise(kwargs, word):
    with pytest.raises(tn.InvalidInputError, match=word):
        NavConfig(**kwargs)


def test_bad_arguments_raise():
    with pytest.raises(tn.InvalidInputError):
        Navigator(NavConfig()).run("seed")
    with pytest.raises(tn.InvalidInputError):
        Navigator("full")


def test_cli_run_writes_figure_and_metrics(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "goal reached" in printed
    data = json.loads((tmp_path / "seed-full.json").read_text())
    assert data["success"] is True and data["collided"] is False
    assert (tmp_path / "seed-full.png").stat().st_size > 10_000


def test_cli_run_fails_with_the_reason(tmp_path, capsys):
    trap = tn.scenarios.u_trap(seed=1, depth=4.0, width=3.0)
    path = tn.scenarios.save(trap, tmp_path / "trap.yaml")
    code = main(["run", str(path), "--architecture", "dwa", "--out", str(tmp_path)])
    assert code != 0
    assert "no progress" in capsys.readouterr().err


def test_report_figure_has_every_panel(seed_runs, tmp_path):
    sc, runs = seed_runs
    fig = report(runs["full"], sc, tmp_path / "r.png")
    titles = " ".join(ax.get_title() for ax in fig.axes)
    for word in ("heading", "velocities", "motor signals", "linear command", "angular command"):
        assert word in titles
    labels = fig.axes[0].get_legend_handles_labels()[1]
    for name in ("A* path", "simplified path", "actual path", "start", "goal", "robot (end)"):
        assert name in labels
    assert (tmp_path / "r.png").stat().st_size > 10_000


def test_animation_has_a_frame_per_step_shown(seed_runs, tmp_path):
    from PIL import Image

    from trinav.lab.plot import animate

    sc, runs = seed_runs
    frames = animate(runs["full"], sc, tmp_path / "run.gif", fps=5, speedup=10.0, max_frames=40)
    with Image.open(tmp_path / "run.gif") as gif:
        assert gif.n_frames == frames
    # 10 simulated seconds per animated second at 5 fps: one frame per 2 s of the run (100
    # control steps of 0.02 s), and the last state.
    n = len(runs["full"].states)
    assert frames == math.ceil(n / 100) + (0 if (n - 1) % 100 == 0 else 1)


def test_full_stack_does_not_stall_before_a_goal_near_a_wall():
    """An empty 10 x 3 m corridor, the goal 0.5 m from the end wall: every architecture
    arrives without a recovery, the full stack about as fast as without the MPC (it used to
    stall 0.3 m short of the goal, recover after 8 s and arrive after 23 s)."""
    sc = tn.Scenario(tn.World(None, (0.0, 10.0, 0.0, 3.0)), (0.5, 1.5, 0.0), (9.5, 1.5))
    runs = {a: Navigator(NavConfig(architecture=a)).run(sc) for a in tn.ARCHITECTURES}
    for arch, r in runs.items():
        assert r.success and not r.collided and r.recoveries == 0, (arch, r.reason)
        assert r.metrics["min_clearance"] >= 0.0
    full, plain = runs["full"].metrics["time_to_goal"], runs["astar_dwa"].metrics["time_to_goal"]
    assert full <= 1.2 * plain
    # 9 m at 0.8 m/s is 11.25 s; accelerating and braking add a little.
    assert full < 15.0


def test_start_at_the_goal_draws_without_warnings(tmp_path):
    import warnings

    from trinav.lab.plot import animate

    sc = tn.Scenario(tn.World(None, (0.0, 5.0, 0.0, 5.0)), (2.0, 2.0, 0.0), (2.0, 2.0))
    result = Navigator(NavConfig()).run(sc)
    assert result.success and result.metrics["time_to_goal"] == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        report(result, sc, tmp_path / "r.png")
        assert animate(result, sc, tmp_path / "r.gif") == 1


@pytest.mark.parametrize("architecture", ["astar", "dwa", "astar_dwa", "full"])
def test_figures_say_which_layers_ran(seed_runs_all, architecture, tmp_path):
    sc, runs = seed_runs_all
    fig = report(runs[architecture], sc, tmp_path / "r.png")
    titles = [ax.get_title() for ax in fig.axes]
    texts = " ".join(t.get_text() for ax in fig.axes for t in ax.texts)
    has_mpc = tn.ARCHITECTURES[architecture].uses_mpc
    assert any("vs MPC" in t for t in titles) == has_mpc
    if not has_mpc:
        assert "no MPC in this architecture" in texts and "mpc_tv_omega: n/a" in texts
    if architecture == "astar":
        assert any("pure pursuit" in t for t in titles)
    for ax in fig.axes[1:]:
        if ax.get_visible() and ax.axison and ax.get_lines():
            assert ax.get_xlabel() and ax.get_ylabel(), ax.get_title()


@pytest.fixture(scope="module")
def seed_runs_all():
    sc = tn.scenarios.seed()
    return sc, {
        a: Navigator(NavConfig(architecture=a)).run(sc)
        for a in ("astar", "dwa", "astar_dwa", "full")
    }


#: A 2 x 2 floor plan of 5 x 4 m rooms (walls 0.15 m thick, 1.2 m doors) where the robot
#: starts 0.7 m below a wall, 0.45 m right of the door's centre line.
BESIDE_A_DOOR = dict(
    bounds=(0.0, 10.0, 0.0, 8.0),
    boxes=[
        [4.925, 5.075, 0.0, 2.32562301],
        [4.925, 5.075, 3.52562301, 4.0],
        [4.925, 5.075, 4.0, 4.86704302],
        [4.925, 5.075, 6.06704302, 8.0],
        [0.0, 2.26101853, 3.925, 4.075],
        [3.46101853, 5.0, 3.925, 4.075],
        [5.0, 7.87136929, 3.925, 4.075],
        [9.07136929, 10.0, 3.925, 4.075],
    ],
    start=(3.299476129533191, 3.1215263253243704, 0.6267844103243797),
    goal=(8.833456501976674, 7.129241598431658),
)


@pytest.mark.parametrize("architecture", ["full", "astar_dwa"])
def test_the_robot_turns_to_a_door_beside_it(architecture):
    """The stacks with a global path drive through the door above the start (with a heavier
    path-alignment critic the robot stopped facing the wall beside the door: turning
    towards the door scored worse than staying, until the run timed out)."""
    c = BESIDE_A_DOOR
    world = tn.World(None, c["bounds"], boxes=c["boxes"])
    sc = tn.Scenario(world, c["start"], c["goal"])
    r = Navigator(NavConfig(architecture=architecture)).run(sc)
    assert r.success and not r.collided, r.reason
    assert r.metrics["min_clearance"] > 0.0
    # It left the first room through the door in the wall at y = 4 (x from 2.26 to 3.46).
    x, y = r.states[:, 0], r.states[:, 1]
    k = int(np.argmax(y > 4.0))
    assert y[k] > 4.0 and 2.26 < x[k] < 3.46
