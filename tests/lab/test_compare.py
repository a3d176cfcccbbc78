"""Architecture comparison (tn.compare, trinav compare): shapes of the table and JSON,
failures counted with their reasons (never raised), the same numbers whatever the number of
worker processes, the command line."""

from __future__ import annotations

import importlib
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

import trinav as tn
from trinav.control.tracker import PursuitConfig
from trinav.lab.cli import main
from trinav.lab.compare import OUTCOMES, Comparison, run_one

# `tn.compare` is the function; the module is reached through importlib.
compare_module = importlib.import_module("trinav.lab.compare")

SHORT = {"timeout": 40.0}


def open_field(name: str = "open", goal: tuple[float, float] = (4.0, 2.0)) -> tn.Scenario:
    """No obstacles, 3 m to drive: a run takes a few milliseconds."""
    world = tn.World(np.zeros((0, 3)), bounds=(0.0, 5.0, 0.0, 4.0))
    return tn.Scenario(world, (1.0, 2.0, 0.0), goal, name=name, robot_radius=0.3)


def walled_in_goal() -> tn.Scenario:
    """The goal inside a closed ring of circles: no global path for anyone."""
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ring = np.column_stack((6.0 + 1.2 * np.cos(a), 2.0 + 1.2 * np.sin(a), np.full(24, 0.4)))
    world = tn.World(ring, bounds=(0.0, 8.0, 0.0, 4.0))
    return tn.Scenario(world, (1.0, 2.0, 0.0), (6.0, 2.0), name="walled", robot_radius=0.3)


@pytest.fixture(scope="module")
def tiny():
    """A U-trap where DWA alone is trapped (the full stack escapes) and a sparse forest."""
    scs = [tn.scenarios.u_trap(seed=1, depth=4.0, width=3.0), tn.scenarios.suite("forest")[0]]
    return scs, tn.compare(scs, ("dwa", "full"), config=SHORT, workers=1, progress=False)


def without_timing(result: Comparison) -> str:
    """The records but their measured times, as text (NaN == NaN there)."""
    return json.dumps([{k: v for k, v in r.items() if k != "timing"} for r in result.records])


def test_records_table_and_json_shape(tiny):
    scs, result = tiny
    assert [(r["scenario"], r["architecture"]) for r in result.records] == [
        (sc.name, arch) for sc in scs for arch in ("dwa", "full")
    ]
    for rec in result.records:
        assert set(rec) == {
            "scenario", "kind", "architecture", "success", "collided", "reason", "outcome",
            "metrics", "timing", "trajectory",
        }  # fmt: skip
        assert rec["outcome"] in OUTCOMES
        for key in ("time_to_goal", "path_length_ratio", "min_clearance", "rms_jerk",
                    "rms_angular_jerk", "cmd_tv_omega"):  # fmt: skip
            assert key in rec["metrics"]
        assert rec["timing"]["per_cycle"] > 0
        assert 2 <= len(rec["trajectory"]) <= compare_module.TRAJECTORY_POINTS
    # The command stream actually sent: the MPC's with the MPC, the DWA's without.
    for rec in result.records:
        sent = "mpc" if rec["architecture"] == "full" else "dwa"
        assert rec["metrics"]["cmd_tv_omega"] == rec["metrics"][f"{sent}_tv_omega"]
    text = result.table()
    lines = text.splitlines()
    header = next(ln for ln in lines if ln.startswith("| architecture | success"))
    assert "time to goal (s)" in header and "compute / cycle (ms)" in header
    assert "angular command TV (rad/s)" in header and "RMS jerk" in header
    assert sum(ln.startswith("| dwa |") for ln in lines) >= 2  # main, outcome, kind tables
    assert "median [p10, p90]" in text
    data = json.loads(json.dumps(result.to_json(), allow_nan=False))
    assert data["architectures"] == ["dwa", "full"]
    assert data["scenarios"] == [sc.name for sc in scs]
    assert len(data["runs"]) == 4 and "trajectory" not in data["runs"][0]
    assert data["runs"][0]["metrics"]["time_to_goal"] is None  # trapped: NaN -> null
    assert data["summary"]["full"]["successes"] == 2
    assert data["config"] == {"timeout": 40.0}


def test_failures_are_counted_with_their_reasons(tiny):
    _, result = tiny
    trapped = result.records[0]
    assert trapped["architecture"] == "dwa" and not trapped["success"]
    assert trapped["outcome"] == "no progress"
    assert trapped["reason"].startswith("no progress for")
    assert result.records[1]["success"]  # the full stack escapes the same trap
    counts = result.outcomes()
    assert counts["dwa"]["goal"] == 1 and counts["dwa"]["no progress"] == 1
    assert counts["full"]["goal"] == 2 and sum(counts["full"].values()) == 2
    assert result.failures()["dwa"] == {trapped["reason"]: 1}
    assert result.failures()["full"] == {}
    assert f"{trapped['reason']} x1" in result.table()
    s = result.summary()
    assert s["dwa"]["success_rate"] == 0.5 and s["full"]["success_rate"] == 1.0
    # Time to goal only over successes; clearance over all runs.
    assert s["dwa"]["time_to_goal"]["n"] == 1 and s["dwa"]["min_clearance"]["n"] == 2
    assert result.common_successes() == [result.records[2]["scenario"]]


def test_timeout_no_path_and_collision_are_classified():
    base = open_field()
    out = tn.compare([base], ("astar", "full"), config={"timeout": 1.0}, workers=1,
                     progress=False)  # fmt: skip
    assert [r["reason"] for r in out.records] == ["timeout", "timeout"]
    assert out.outcomes()["astar"]["timeout"] == 1
    out = tn.compare([walled_in_goal()], ("dwa",), workers=1, progress=False)
    assert out.records[0]["outcome"] == "no path"
    assert out.records[0]["reason"].startswith("no global path")
    # Pure pursuit with a long lookahead cuts the corner around a circle: it collides.
    blocked = tn.Scenario(tn.World([[3.0, 2.5, 0.8]], (0.0, 8.0, 0.0, 4.0)), (1.0, 2.0, 0.0),
                          (7.0, 2.0), name="blocked", robot_radius=0.3)  # fmt: skip
    cutting = {"pursuit": PursuitConfig(lookahead=3.0)}
    out = tn.compare([blocked], ("astar", "full"), config=cutting, workers=1, progress=False)
    by = {r["architecture"]: r for r in out.records}
    assert by["astar"]["outcome"] == "collision" and by["astar"]["collided"]
    assert by["full"]["outcome"] == "goal"
    assert out.summary()["astar"]["collisions"] == 1


def test_an_exception_becomes_a_failed_record():
    out = tn.compare([open_field()], ("full", "bogus"), workers=1, progress=False)
    ok, bad = out.records
    assert ok["success"]
    assert bad["outcome"] == "error" and not bad["success"]
    assert bad["reason"].startswith("error: InvalidInputError: architecture must be one of")
    assert out.outcomes()["bogus"]["error"] == 1
    assert "error" in out.table()


def test_a_raising_navigator_does_not_stop_the_sweep(monkeypatch):
    class Broken:
        def __init__(self, config):
            self.config = config

        def run(self, scenario):
            if self.config.architecture == "dwa":
                raise RuntimeError("boom\nsecond line")
            return tn.Navigator(self.config).run(scenario)

    monkeypatch.setattr(compare_module, "Navigator", Broken)
    scs = [open_field("a"), open_field("b", goal=(4.0, 3.0))]
    out = tn.compare(scs, ("dwa", "astar"), workers=1, progress=False)
    assert [r["reason"] for r in out.records if r["architecture"] == "dwa"] == [
        "error: RuntimeError: boom"
    ] * 2
    assert all(r["success"] for r in out.records if r["architecture"] == "astar")
    assert out.summary()["dwa"]["time_to_goal"]["n"] == 0
    assert "n/a" in out.table()


def test_run_one_never_raises():
    rec = run_one({"name": "x", "start": [0, 0]}, "full")
    assert rec["outcome"] == "error" and rec["reason"].startswith("error: ScenarioError")
    assert rec["scenario"] == "x"


def test_same_numbers_with_one_and_two_worker_processes(tiny):
    scs, serial = tiny
    forked = tn.compare(scs, ("dwa", "full"), config=SHORT, workers=2, progress=False)
    assert forked.mode == "2 processes"
    assert without_timing(forked) == without_timing(serial)
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(2, mp_context=spawn) as pool:
        spawned = tn.compare(scs, ("dwa", "full"), config=SHORT, executor=pool, progress=False)
    assert spawned.mode == "ProcessPoolExecutor"
    assert without_timing(spawned) == without_timing(serial)
    assert spawned.table().count("|") == serial.table().count("|")


def test_progress_line_goes_to_the_given_stream(capsys):
    import io

    buf = io.StringIO()
    tn.compare([open_field()], ("astar",), workers=1, progress=buf)
    assert "[1/1]" in buf.getvalue() and "astar" in buf.getvalue()
    tn.compare([open_field()], ("astar",), workers=1, progress=False)
    assert capsys.readouterr().err == ""


def test_bad_arguments_raise_before_running():
    with pytest.raises(tn.InvalidInputError, match="unknown NavConfig"):
        tn.compare([open_field()], config={"timeuot": 3.0})
    with pytest.raises(tn.InvalidInputError, match="architecture is set per run"):
        tn.compare([open_field()], config={"architecture": "dwa"})
    with pytest.raises(tn.InvalidInputError, match="workers"):
        tn.compare([open_field()], workers=0)
    with pytest.raises(tn.InvalidInputError, match="empty"):
        tn.compare([])
    with pytest.raises(tn.InvalidInputError, match="repeat"):
        tn.compare([open_field()], ("dwa", "dwa"))


def test_outcomes_are_the_results_enum():
    """A record's outcome is the result's Outcome, not parsed from its reason."""
    assert OUTCOMES == tuple(o.value for o in tn.Outcome)
    sc = open_field()
    rec = run_one(sc.to_dict(), "dwa", tn.NavConfig(timeout=1.0))
    result = tn.Navigator(tn.NavConfig(architecture="dwa", timeout=1.0)).run(sc)
    assert rec["outcome"] == result.outcome.value == "timeout"


def test_cli_compare_writes_the_files(tmp_path, capsys):
    out = tmp_path / "cmp"
    code = main(
        ["compare", "--suite", "utrap", "--n", "1", "--architectures", "dwa", "full",
         "--workers", "1", "--timeout", "40", "--out", str(out), "--quiet"]
    )  # fmt: skip
    assert code == 0
    for name in ("table.md", "runs.json", "metrics.png", "overlays.png"):
        assert (out / name).stat().st_size > 0, name
    for name in ("metrics.png", "overlays.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (out / name).stat().st_size < 300_000
    data = json.loads((out / "runs.json").read_text())
    assert len(data["runs"]) == 6 and data["architectures"] == ["dwa", "full"]
    assert {r["kind"] for r in data["runs"]} == {"utrap"}
    # The JSON gives the same tables back.
    assert Comparison.load(out / "runs.json").table() == (out / "table.md").read_text()
    printed = capsys.readouterr()
    assert "| full |" in printed.out
    assert (out / "table.md").read_text() in printed.out
    assert "6 runs" in printed.err


def test_overlay_picks_the_most_failed_scenario_per_kind(tiny, tmp_path):
    _, result = tiny
    assert result.overlay_scenarios() == [
        result.records[2]["scenario"],
        result.records[0]["scenario"],
    ]
    path = result.plot_overlays(tmp_path / "o.png", [result.records[0]["scenario"]])
    assert path.stat().st_size > 0
    with pytest.raises(tn.InvalidInputError, match="no scenario named"):
        result.plot_overlays(tmp_path / "x.png", ["nope"])
