"""A* on a 4096 x 4096 grid (20 % random blocks), corner to corner: time and memory.

Memory is the peak resident set of a fresh process during the plan, minus what it held
just before planning (the interpreter, NumPy and the grid itself), read from
``/proc/self/status`` (VmHWM, VmRSS). Target: within 1 s and 500 MB.

    pytest benches/bench_astar_large.py --benchmark-json=bench-large.json
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from conftest import random_grid

import trinav as tn

GROUP = "astar-4096x4096-20pct"
N = 4096

CHILD = """
import json, sys, time
sys.path.insert(0, {benches!r})
import trinav as tn
from conftest import random_grid

def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) / 1024
    raise KeyError(key)

grid = tn.OccupancyGrid(random_grid({n}, 0.2, seed=4))
before = status("VmRSS:")
t = time.perf_counter()
path = tn.astar(grid, (0.5, 0.5), ({n} - 0.5, {n} - 0.5), method={method!r},
                heuristic={heuristic!r})
seconds = time.perf_counter() - t
print(json.dumps(dict(seconds=seconds, before_mb=before, peak_mb=status("VmHWM:"),
                      extra_mb=status("VmHWM:") - before, cost=path.cost,
                      expanded=path.expanded)))
"""


def measure_memory(method: str, heuristic: str) -> dict:
    code = CHILD.format(benches=os.path.dirname(__file__), n=N, method=method, heuristic=heuristic)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


@pytest.fixture(scope="module")
def grid_4096():
    return tn.OccupancyGrid(random_grid(N, 0.2, seed=4))


@pytest.mark.parametrize("method", ["astar", "jps"])
@pytest.mark.parametrize("heuristic", ["euclidean", "octile", "bfs"])
def test_rust_4096(benchmark, grid_4096, method, heuristic):
    benchmark.group = GROUP
    start, goal = (0.5, 0.5), (N - 0.5, N - 0.5)
    benchmark.pedantic(
        tn.astar,
        args=(grid_4096, start, goal),
        kwargs=dict(method=method, heuristic=heuristic),
        rounds=3,
    )
    mem = measure_memory(method, heuristic)
    benchmark.extra_info.update(mem)
