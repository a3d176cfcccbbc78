"""The command line: exit codes (0 reached, 1 bad input, 2 usage, 3 run failed, 130
interrupted), a message naming what was wrong and never a traceback for a user's mistake,
and the files it says it wrote."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import trinav as tn
from trinav.lab import cli
from trinav.lab import scenarios as S
from trinav.lab.cli import main


def run_cli(argv, capsys):
    """``main(argv)``: (exit code, stdout, stderr); SystemExit (argparse) counts as its code."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 2
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


@pytest.fixture
def corridor(tmp_path):
    world = tn.World([[3.0, 1.0, 0.3]], (0.0, 6.0, 0.0, 3.0))
    sc = tn.Scenario(world, (0.7, 1.5, 0.0), (5.3, 1.5), name="corridor")
    return S.save(sc, tmp_path / "corridor.yaml")


def test_help_documents_the_exit_codes(capsys):
    for argv in (["--help"], ["run", "--help"], ["plan", "--help"]):
        code, out, _ = run_cli(argv, capsys)
        assert code == 0
        for line in ("0 ", "1 ", "2 ", "3 ", "130"):
            assert "exit codes" in out and line in out


def test_run_reaches_the_goal_and_names_its_files(corridor, tmp_path, capsys):
    out_dir = tmp_path / "out"
    code, out, _ = run_cli(["run", str(corridor), "--out", str(out_dir), "--quiet"], capsys)
    assert code == cli.EXIT_OK == 0
    assert str(out_dir.resolve()) in out
    for name in ("corridor-full.png", "corridor-full.json"):
        assert name in out and (out_dir / name).stat().st_size > 0
    record = json.loads((out_dir / "corridor-full.json").read_text())
    assert record["outcome"] == "goal" and record["robot"]["radius"] == 0.3


def test_a_failed_run_exits_3(corridor, tmp_path, capsys):
    code, _, err = run_cli(["run", str(corridor), "--timeout", "1", "--out", str(tmp_path)],
                           capsys)  # fmt: skip
    assert code == cli.EXIT_FAILED == 3
    assert "run failed: timeout" in err


def test_the_movers_option_picks_what_the_planners_know(tmp_path, capsys):
    # The crossing file: tracked, the robot arrives; tracked but not predicted, it is hit.
    crossing = str(Path(__file__).parents[2] / "scenarios" / "crossing.yaml")
    base = ["run", crossing, "--out", str(tmp_path), "--quiet"]
    assert run_cli(base, capsys)[0] == cli.EXIT_OK
    code, _, err = run_cli([*base, "--movers", "static"], capsys)
    assert code == cli.EXIT_FAILED and "collision" in err
    code, _, err = run_cli([*base, "--movers", "psychic"], capsys)
    assert code == cli.EXIT_USAGE and "--movers" in err


def test_the_stack_options_set_the_config_fields():
    """--safety, --estimator, --mpc-horizon and --mpc-solver become NavConfig's fields, for
    run and compare alike; unset, the defaults stand."""
    parser = cli.build_parser()
    for command in (["run", "x.yaml"], ["compare"]):
        args = parser.parse_args(
            [*command, "--safety", "cbf", "--estimator", "ekf", "--mpc-horizon", "7",
             "--mpc-solver", "scipy"]
        )  # fmt: skip
        cfg = tn.NavConfig(**cli._stack_settings(args))
        assert cfg.safety is tn.Safety.CBF and cfg.estimator is tn.Estimator.EKF
        assert cfg.mpc.horizon == 7 and cfg.mpc.solver is tn.MPCSolver.SCIPY
        assert cfg.mpc.w_obs == tn.MPCConfig().w_obs  # the rest of the MPC's tuning kept
        assert cli._stack_settings(parser.parse_args(command)) == {}
    # A horizon beyond the DWA's 2 s rollout lengthens the rollout to cover it.
    long = cli._stack_settings(parser.parse_args(["compare", "--mpc-horizon", "30"]))
    assert long["dwa"].predict_time == pytest.approx(3.0)
    tn.NavConfig(**long)  # consistent


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--radius", "-1"], "radius"),
        (["--v-max", "5"], "top speed"),
        (["--timeout", "nan"], "timeout"),
        (["--resolution", "0"], "resolution"),
        (["--slip", "1.5"], "slip_fraction"),
        (["--noise", "-0.1"], "velocity_noise_std"),
        (["--mpc-horizon", "0"], "horizon"),
        (["--radius", "1.6"], "robot disk"),  # the start no longer fits
    ],
)
def test_bad_values_exit_1_naming_the_value(corridor, tmp_path, capsys, extra, words):
    code, _, err = run_cli(["run", str(corridor), "--out", str(tmp_path), *extra], capsys)
    assert code == cli.EXIT_BAD_INPUT == 1, err
    assert err.startswith("trinav: error:") and words in err


def test_bad_files_exit_1(tmp_path, capsys):
    missing = tmp_path / "nope.yaml"
    code, _, err = run_cli(["run", str(missing), "--out", str(tmp_path)], capsys)
    assert code == 1 and "nope.yaml" in err
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "name: x\nstart: [0, 0]\ngoal: [1, 1]\nworld: {bounds: [0, 2, 0, 2], circles: []}\n"
    )
    code, _, err = run_cli(["run", str(bad), "--out", str(tmp_path)], capsys)
    assert code == 1 and "field 'start'" in err
    wrong = tmp_path / "scenario.txt"
    wrong.write_text("{}")
    code, _, err = run_cli(["plan", str(wrong)], capsys)
    assert code == 1 and "extension" in err


def test_an_unwritable_out_is_refused_before_running(corridor, tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    ran = []
    monkeypatch.setattr(tn.sim.navigator.Navigator, "run", lambda *a, **k: ran.append(1))
    code, _, err = run_cli(["run", str(corridor), "--out", str(blocker / "sub")], capsys)
    assert code == 1 and "--out" in err and not ran


def test_usage_errors_exit_2(corridor, capsys):
    for argv in (
        ["drive"],
        ["run", "--architecture", "fastest"],
        ["run", "--radius", "big"],
        ["run", str(corridor), "--footprint", "0.3", "0.2", "-0.3"],
        ["plan", "--start", "1"],
    ):
        code, _, err = run_cli(argv, capsys)
        assert code == cli.EXIT_USAGE == 2, argv
        assert "usage:" in err


def test_plan_exit_codes(corridor, capsys):
    code, out, _ = run_cli(["plan", str(corridor)], capsys)
    assert code == 0 and "simplified:" in out
    code, _, err = run_cli(["plan", str(corridor), "--goal", "50", "1"], capsys)
    assert code == 1 and "outside the grid" in err
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ring = np.column_stack((4.5 + np.cos(a), 1.5 + np.sin(a), np.full(24, 0.3)))
    walled = tn.Scenario(tn.World(ring, (0.0, 6.0, 0.0, 3.0)), (1.0, 1.5, 0.0), (4.5, 1.5),
                         name="walled")  # fmt: skip
    path = S.save(walled, corridor.parent / "walled.json")
    code, _, err = run_cli(["plan", str(path), "--radius", "0.2"], capsys)
    assert code == 3 and "no path" in err


def test_plan_uses_the_robot(corridor, capsys):
    _, small, _ = run_cli(["plan", str(corridor), "--radius", "0.1"], capsys)
    _, big, _ = run_cli(["plan", str(corridor), "--radius", "0.5"], capsys)
    assert "inflation 0.15 m" in small and "inflation 0.55 m" in big


def test_bench_without_the_benches_says_so(capsys, monkeypatch):
    monkeypatch.setattr(cli, "_find_benches", lambda: None)
    code, _, err = run_cli(["bench"], capsys)
    assert code == 1 and "benches/" in err


def test_bench_quick_runs_the_benches_and_writes_the_json(tmp_path):
    """The real thing, in a subprocess with a timeout, run from the repository as the
    README says (the package may be installed elsewhere): every group of the quick run
    lands in bench.json and in the printed table."""
    repo = Path(__file__).resolve().parents[2]
    done = subprocess.run(
        [sys.executable, "-m", "trinav.lab.cli", "bench", "--quick", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=900, cwd=repo,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert "Traceback" not in done.stderr
    data = json.loads((tmp_path / "bench.json").read_text())
    groups = {b["group"] for b in data["benchmarks"]}
    assert any("rollout" in g for g in groups) and any("dwa" in g for g in groups)
    assert len(data["benchmarks"]) >= 8
    assert "|" in done.stdout


def test_ctrl_c_exits_130_without_a_traceback(tmp_path):
    # 600 m to drive: minutes of simulated time, many seconds of wall time.
    sc = tn.Scenario(tn.World(None, (0.0, 602.0, 0.0, 4.0)), (1.0, 2.0, 0.0), (601.0, 2.0),
                     name="long")  # fmt: skip
    path = S.save(sc, tmp_path / "long.yaml")
    # The signal is sent once the CLI is imported and about to run (on a loaded machine
    # the import alone can take seconds, and a signal then would test the import instead).
    argv = ["run", str(path), "--timeout", "3000", "--out", str(tmp_path)]
    code = (
        "import sys\nfrom trinav.lab import cli\nprint('ready', flush=True)\n"
        f"sys.exit(cli.main({argv!r}))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == cli.EXIT_INTERRUPTED == 130, err
    assert "Traceback" not in err and "interrupted" in err
