"""Saved runs on the command line (trinav run --save, trinav plot) and kept sweeps
(compare(save_dir=...), Comparison.from_runs, trinav compare --save-dir / --from-runs):
the figures redrawn from a saved run are the run's own, byte for byte, and a kept sweep
re-analysed without running gives the live sweep's records and tables."""

from __future__ import annotations

import json

import numpy as np
import pytest

import trinav as tn
from trinav.lab.cli import main
from trinav.lab.compare import Comparison, run_file_name

SHORT = {"timeout": 30.0}


def test_run_save_then_plot_redraws_the_same_figure(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "--timeout", "4", "--out", str(out), "--save", str(out / "seed.npz"),
                 "--quiet"])  # fmt: skip
    assert code == 3  # the 4 s timeout: a failed run is still saved
    assert "saved the run to" in capsys.readouterr().out
    loaded = tn.load_result(out / "seed.npz")
    assert loaded.scenario == tn.scenarios.seed() and loaded.reason == "timeout"
    assert main(["plot", str(out / "seed.npz"), "--out", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again" / "seed.png").read_bytes() == (out / "seed-full.png").read_bytes()


def test_plot_refuses_a_file_that_is_not_a_run(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    np.savez(bad, x=np.zeros(3))
    assert main(["plot", str(bad), "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert str(bad) in err and "no header" in err and "Traceback" not in err
    assert main(["run", "--save", str(tmp_path / "no" / "such" / "x.npz")]) == 1
    assert "its folder does not exist" in capsys.readouterr().err


def scenarios():
    return [tn.scenarios.u_trap(seed=1, depth=4.0, width=3.0), tn.scenarios.suite("forest")[0]]


def without_wall(records):
    """Records as text without the measured wall time (NaN == NaN there)."""
    out = []
    for r in records:
        r = dict(r)
        r["timing"] = {k: v for k, v in r["timing"].items() if k != "wall"}
        out.append(r)
    return json.dumps(out)


@pytest.fixture(scope="module")
def kept(tmp_path_factory):
    d = tmp_path_factory.mktemp("kept")
    live = tn.compare(scenarios(), ("dwa", "full"), config=SHORT, workers=2, progress=False,
                      save_dir=d)  # fmt: skip
    return d, live


def test_a_kept_sweep_is_reanalysed_to_the_same_records(kept):
    d, live = kept
    names = [r["scenario"] for r in live.records]
    expected = sorted(
        run_file_name(i, n, a) for i, n in enumerate(dict.fromkeys(names)) for a in ("dwa", "full")
    )
    assert sorted(p.name for p in d.glob("*.npz")) == expected
    assert (d / "runs.json").is_file() and (d / "table.md").is_file()
    again = Comparison.from_runs(d)
    assert again.architectures == live.architectures and again.mode == "saved runs"
    assert without_wall(again.records) == without_wall(live.records)
    assert again.table() == live.table()
    assert [s["name"] for s in again.scenarios] == [s["name"] for s in live.scenarios]
    # The metrics were recomputed from the saved logs, not copied: a changed log changes them.
    run = tn.load_result(d / expected[0])
    run.states[:, 3] *= 2.0
    assert tn.sim.metrics.compute(run, run.scenario, run.robot)["max_speed"] != pytest.approx(
        run.metrics["max_speed"]
    )


def test_a_kept_sweep_keeps_its_records_identical_to_one_that_keeps_nothing(kept):
    _, live = kept
    plain = tn.compare(scenarios(), ("dwa", "full"), config=SHORT, workers=1, progress=False)
    assert json.dumps([{k: v for k, v in r.items() if k != "timing"} for r in plain.records]) == (
        json.dumps([{k: v for k, v in r.items() if k != "timing"} for r in live.records])
    )


def test_cli_compare_save_dir_then_from_runs(tmp_path, capsys):
    keep, out, again = tmp_path / "keep", tmp_path / "out", tmp_path / "again"
    code = main(["compare", "--scenarios", *map(str, write(tmp_path)), "--architectures",
                 "astar", "dwa", "--workers", "1", "--timeout", "20", "--out", str(out),
                 "--save-dir", str(keep), "--no-figures", "--quiet"])  # fmt: skip
    assert code == 0 and len(list(keep.glob("*.npz"))) == 4
    assert main(["compare", "--from-runs", str(keep), "--out", str(again)]) == 0
    assert (again / "table.md").read_text() == (out / "table.md").read_text()
    assert (again / "overlays.png").stat().st_size > 0  # the scenarios came with the runs
    assert "4 saved runs re-analysed" in capsys.readouterr().err
    assert main(["compare", "--from-runs", str(tmp_path / "empty"), "--out", str(again)]) == 1


def write(folder):
    paths = []
    for sc in scenarios():
        p = folder / f"{sc.name}.yaml"
        tn.scenarios.save(sc, p)
        paths.append(p)
    return paths


def test_a_sweep_drives_the_scenarios_own_robot():
    """The sweep's config (no robot) leaves each scenario's robot in charge."""
    from trinav.lab.compare import run_one
    from trinav.sim import runfile

    sc = tn.scenarios.u_trap(seed=1, depth=4.0, width=3.0)
    small = tn.Scenario(sc.world, sc.start, sc.goal, name="small", robot=tn.Robot(radius=0.22))
    rec = run_one(small.to_dict(), "dwa", tn.NavConfig(timeout=2.0), keep=True)
    run = runfile.from_bytes(rec["run_file"])
    assert run.robot == small.robot and run.config.robot is None
