"""Sweeps on distributed engines: tn.compare(executor=...) on a Dask LocalCluster (its
client's concurrent.futures executor) and on Ray (trinav.lab.executors.RayExecutor) give
the process pool's records; ``trinav compare --dask ADDRESS`` and ``--scheduler-file``
send a sweep to a running cluster. The Dask cluster is started once for the module."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import trinav as tn

distributed = pytest.importorskip("dask.distributed")

SHORT = {"timeout": 30.0}
ARCHS = ("dwa", "full")


def scenarios():
    return [tn.scenarios.u_trap(seed=1, depth=4.0, width=3.0), tn.scenarios.suite("forest")[0]]


def records(result) -> str:
    """The records but their measured times, as text (NaN == NaN there)."""
    return json.dumps([{k: v for k, v in r.items() if k != "timing"} for r in result.records])


@pytest.fixture(scope="module")
def pool_sweep():
    return tn.compare(scenarios(), ARCHS, config=SHORT, workers=2, progress=False)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """``(cluster, client, scheduler_file)``. The scheduler file is written before any task
    runs: distributed's ``write_scheduler_file`` dumps ``scheduler_info()``, whose worker
    metrics gain tuple keys once tasks have run, and JSON refuses those."""
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as lc,
        distributed.Client(lc) as client,
    ):
        scheduler_file = tmp_path_factory.mktemp("dask") / "scheduler.json"
        client.write_scheduler_file(str(scheduler_file))
        yield lc, client, scheduler_file


def test_dask_executor_gives_the_process_pools_records(cluster, pool_sweep, tmp_path):
    _, client, _ = cluster
    out = tn.compare(
        scenarios(), ARCHS, config=SHORT, executor=client.get_executor(), progress=False,
        save_dir=tmp_path,
    )  # fmt: skip
    assert out.mode == "ClientExecutor" and out.complete
    assert records(out) == records(pool_sweep)
    # The runs ran on the cluster's workers, and came back whole.
    assert len(list(tmp_path.glob("*.npz"))) == 4
    assert len(client.scheduler_info()["workers"]) == 2


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "trinav.lab.cli", "compare", *args],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def scenario_files(folder):
    paths = []
    for sc in scenarios():
        p = folder / f"{sc.name}.yaml"
        tn.scenarios.save(sc, p)
        paths.append(str(p))
    return paths


@pytest.mark.parametrize("how", ["address", "scheduler-file"])
def test_cli_sends_a_sweep_to_a_running_cluster(cluster, pool_sweep, tmp_path, how):
    lc, _, scheduler_file = cluster
    if how == "address":
        target = ["--dask", lc.scheduler_address]
    else:
        target = ["--scheduler-file", str(scheduler_file)]
    files = scenario_files(tmp_path)
    done = cli("--scenarios", *files, "--architectures", *ARCHS, "--timeout", "30",
               "--out", str(tmp_path / "out"), "--no-figures", *target)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "ClientExecutor" in done.stderr
    assert "runs:" not in done.stderr  # not a terminal: no progress bar
    runs = json.loads((tmp_path / "out" / "runs.json").read_text())["runs"]
    expected = json.loads(json.dumps(pool_sweep.to_json()["runs"]))
    strip = lambda rs: [{k: v for k, v in r.items() if k != "timing"} for r in rs]  # noqa: E731
    assert strip(runs) == strip(expected)


def test_cli_names_an_unreachable_scheduler(tmp_path):
    done = subprocess.run(
        [sys.executable, "-c",
         "import sys; import trinav.lab.executors as e; e.CONNECT_TIMEOUT = 2.0;"
         "from trinav.lab.cli import main; sys.exit(main(sys.argv[1:]))",
         "compare", "--suite", "gap", "--n", "1", "--out", str(tmp_path),
         "--dask", "tcp://127.0.0.1:9"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 1, done.stderr
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in done.stderr
    assert "Traceback" not in done.stderr


def test_ray_executor_gives_the_process_pools_records(pool_sweep):
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'trinav[ray]')")
    from trinav.lab.executors import RayExecutor

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        executor = RayExecutor(num_cpus=1)
        out = tn.compare(scenarios(), ARCHS, config=SHORT, executor=executor, progress=False)
        executor.shutdown()
    finally:
        ray.shutdown()
    assert out.mode == "RayExecutor" and out.complete
    assert records(out) == records(pool_sweep)
