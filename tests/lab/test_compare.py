"""Architecture comparison (tn.compare, trinav compare): shapes of the table and JSON,
failures counted with their reasons (never raised), the same numbers whatever the number of
worker processes, the command line."""

from __future__ import annotations

import importlib
import json
import multiprocessing
import os
import pickle
import re
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
import pytest

import trinav as tn
from trinav.control.tracker import PursuitConfig
from trinav.lab.cli import main
from trinav.lab.compare import OUTCOMES, Comparison, _config_summary, run_one
from trinav.sim.navigator import NavConfig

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


class PanicException(BaseException):
    """Looks like pyo3's PanicException: a BaseException, so `except Exception` misses it."""


@dataclass(frozen=True)
class Sabotaged(NavConfig):
    """A test-only NavConfig whose DWA set-up, which the navigator calls inside the run (so
    in the worker process), misbehaves for the `target` architecture: raises SystemExit or a
    PanicException, or kills its process. With `once` (a file path), only the first run to
    create that file misbehaves."""

    action: str = ""
    target: str = "dwa"
    once: str = ""

    def dwa_config(self):
        if self.architecture == self.target and self._first():
            if self.action == "exit":
                sys.exit(3)
            if self.action == "panic":
                raise PanicException("called `Option::unwrap()` on a `None` value")
            if self.action == "kill":
                os.kill(os.getpid(), signal.SIGKILL)
            if self.action == "os_exit":
                os._exit(7)
        return super().dwa_config()

    def _first(self) -> bool:
        if not self.once:
            return True
        try:
            os.close(os.open(self.once, os.O_CREAT | os.O_EXCL))
        except FileExistsError:
            return False
        return True


def few():
    return [open_field("a"), open_field("b", goal=(4.0, 3.0)), open_field("c", goal=(3.0, 1.0))]


@pytest.mark.parametrize("kind", ["exit", "panic"])
def test_system_exit_and_panics_become_records_in_process(monkeypatch, kind):
    class Broken:
        def __init__(self, config):
            self.config = config

        def run(self, scenario):
            if self.config.architecture == "dwa":
                if kind == "exit":
                    raise SystemExit(3)
                raise PanicException("rust panicked\nat src/lib.rs")
            return tn.Navigator(self.config).run(scenario)

    monkeypatch.setattr(compare_module, "Navigator", Broken)
    out = tn.compare(few()[:2], ("dwa", "astar"), workers=1, progress=False)
    want = "error: SystemExit: 3" if kind == "exit" else "error: PanicException: rust panicked"
    assert [r["reason"] for r in out.of("dwa")] == [want] * 2
    assert all(r["success"] for r in out.of("astar"))
    assert json.dumps(pickle.loads(pickle.dumps(out.records))) == json.dumps(out.records)


@pytest.mark.parametrize("kind", ["exit", "panic"])
def test_system_exit_and_panics_become_records_in_a_pool(kind):
    """With a pool these used to abort the sweep (a PanicException with a PicklingError)."""
    cfg = Sabotaged(action=kind, timeout=40.0)
    out = tn.compare(few(), ("dwa", "astar"), config=cfg, workers=2, progress=False)
    want = "error: SystemExit: 3" if kind == "exit" else "error: PanicException: called"
    assert all(r["reason"].startswith(want) for r in out.of("dwa")), out.failures()
    assert all(r["success"] for r in out.of("astar"))


@pytest.mark.parametrize("how", ["kill", "os_exit"])
def test_a_killed_worker_is_retried(tmp_path, how):
    """A worker killed inside a run (SIGKILL, os._exit) used to turn the runs it held, and
    those queued behind them, into error records. Now they are rerun: the same records as a
    sweep where nothing died."""
    marker = tmp_path / "died"
    cfg = Sabotaged(action=how, once=str(marker), timeout=40.0)
    archs = ("dwa", "astar", "full")
    out = tn.compare(few(), archs, config=cfg, workers=2, progress=False)
    assert marker.exists(), "no worker died: the test tests nothing"
    assert [r["outcome"] for r in out.records] == ["goal"] * 9, out.failures()
    clean = tn.compare(few(), archs, config={"timeout": 40.0}, workers=1, progress=False)
    assert without_timing(out) == without_timing(clean)


def test_a_run_that_always_kills_its_worker_spares_the_others():
    """Retried alone, a run that kills its worker again gets an error record; the runs that
    were lost with it the first time finish."""
    cfg = Sabotaged(action="kill", timeout=40.0)
    out = tn.compare(few(), ("dwa", "astar"), config=cfg, workers=2, progress=False)
    for r in out.of("dwa"):
        assert r["outcome"] == "error"
        assert r["reason"].startswith("error: BrokenProcessPool")
        assert r["reason"].endswith("(also on the retry, alone on a fresh pool)")
    assert [r["outcome"] for r in out.of("astar")] == ["goal"] * 3


def test_runs_lost_by_a_given_executor_are_rerun(tmp_path):
    marker = tmp_path / "died"
    cfg = Sabotaged(action="kill", once=str(marker), timeout=40.0)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        out = tn.compare(few(), ("dwa", "astar"), config=cfg, executor=pool, progress=False)
    assert marker.exists()
    assert [r["outcome"] for r in out.records] == ["goal"] * 6, out.failures()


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


def test_progress_bar_goes_to_the_given_stream(capsys):
    import io

    buf = io.StringIO()
    tn.compare([open_field(), walled_in_goal()], ("astar",), workers=1, progress=buf)
    final = buf.getvalue().rstrip("\n").rsplit("\r", 1)[-1]  # tqdm redraws with \r
    assert "2/2" in final and "1 failed" in final and "astar" in final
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


def test_the_config_summary_names_only_what_differs():
    cfg = tn.NavConfig(mpc=tn.MPCConfig(horizon=5, solver="scipy"), safety="cbf", sensor=None)
    assert _config_summary(cfg) == {
        "sensor": None,
        "mpc": {"horizon": 5, "solver": "scipy"},
        "safety": "cbf",
    }
    assert _config_summary(tn.NavConfig()) == {}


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


def trinav_compare(*args, **popen):
    """``trinav compare ARGS`` in its own process group (as a terminal runs it)."""
    return subprocess.Popen(
        [sys.executable, "-c", "import sys; from trinav.lab.cli import main; sys.exit(main())",
         "compare", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, **popen,
    )  # fmt: skip


@pytest.mark.parametrize("workers", ["2", "1"])
def test_ctrl_c_stops_promptly_and_writes_the_finished_runs(tmp_path, workers):
    """Ctrl-C used to leave a traceback and no results. Now: exit 130, no traceback, the
    runs finished so far in runs.json and a table that says it is partial; no process left."""
    out = tmp_path / "cmp"
    proc = trinav_compare(
        "--suite", "all", "--n", "2", "--workers", workers, "--out", str(out), "--progress"
    )  # fmt: skip
    err = bytearray()

    def read():
        for chunk in iter(lambda: proc.stderr.read1(1 << 16), b""):
            err.extend(chunk)

    reader = threading.Thread(target=read)
    reader.start()
    try:
        deadline = time.monotonic() + 120
        while not re.search(rb"\b([3-9]|\d\d)/72\b", err):  # a few runs done, most to go
            assert proc.poll() is None and time.monotonic() < deadline, err.decode()[-2000:]
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)  # the whole group, as a terminal's Ctrl-C
        code = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        reader.join(timeout=10)
    stdout = proc.stdout.read().decode()
    text = err.decode()
    assert code == 130, text[-2000:]
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text[-3000:]
    assert "trinav: interrupted:" in text and "(partial)" in text
    data = json.loads((out / "runs.json").read_text())
    assert data["complete"] is False and data["planned"] == 72
    assert 3 <= len(data["runs"]) < 72
    assert all(r["outcome"] != "error" for r in data["runs"]), "a run cut short was recorded"
    table = (out / "table.md").read_text()
    assert table.startswith("**PARTIAL: the sweep was interrupted after") and table in stdout
    assert Comparison.load(out / "runs.json").table() == table
    assert not (out / "metrics.png").exists()
    for _ in range(100):  # the terminated workers are gone too
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("processes of the sweep are still alive")


def test_unwritable_out_is_reported_before_any_run(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    proc = trinav_compare("--suite", "utrap", "--n", "1", "--out", str(blocker / "sub"))
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1
    text = stderr.decode()
    assert "Traceback" not in text
    assert f"--out {blocker / 'sub'} is not a writable folder" in text
    assert "scenarios x" not in text and "runs:" not in text  # nothing ran
    assert stdout == b""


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
