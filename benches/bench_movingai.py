"""The default call beside plain A* and jump point search on the MovingAI maps (octile and
bfs heuristics): the 30 longest queries of each map's ``.scen`` file, timed as one batch,
beside pyastar2d where installed (its paths are not optimal: unit diagonals, corner
cutting).

Random clutter (the 1024 x 1024 benchmark) is JPS's worst case; maps with rooms, streets or
wide corridors are where it pays. The data are the project's MovingAI files
(``../shared/data/movingai`` beside the checkout, or ``$TRINAV_MOVINGAI_DIR``).

    pytest benches/bench_movingai.py --benchmark-json=bench-movingai.json
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cases import movingai_dir

import trinav as tn
from trinav import movingai

GROUP_PREFIX = "movingai-30-longest"
QUERIES = 30


MAPS = sorted(p.name for p in movingai_dir().glob("*.map"))


@pytest.fixture(scope="module", params=MAPS or [None])
def queries(request):
    if request.param is None:
        pytest.skip(f"no MovingAI maps in {movingai_dir()} (set TRINAV_MOVINGAI_DIR)")
    path = movingai_dir() / request.param
    grid = movingai.load_map(path)
    rows = movingai.load_scenarios(Path(f"{path}.scen"))[-QUERIES:]
    return request.param, grid, rows


@pytest.mark.parametrize("method, heuristic", [("auto", "auto")])
def test_rust_default(benchmark, queries, method, heuristic):
    """``tn.astar(grid, start, goal)``, what a user calls (the choice is in extra_info)."""
    test_rust(benchmark, queries, method, heuristic)


@pytest.mark.parametrize("method", ["astar", "jps"])
@pytest.mark.parametrize("heuristic", ["octile", "bfs"])
def test_rust(benchmark, queries, method, heuristic):
    name, grid, rows = queries
    benchmark.group = f"{GROUP_PREFIX}-{name}"

    def plan_all():
        return [
            tn.astar(grid, r.start_xy, r.goal_xy, heuristic=heuristic, method=method) for r in rows
        ]

    paths = benchmark(plan_all)
    # The timed searches are the optimal ones the tests check against the .scen file.
    for path, row in zip(paths, rows):
        assert abs(path.cost - row.optimal_length) < 1e-4, (name, row)
    benchmark.extra_info.update(
        map=name,
        cells=grid.occupied.size,
        expanded=sum(p.expanded for p in paths),
        chose=f"{paths[0].heuristic}/{paths[0].method}",
    )


def test_pyastar2d(benchmark, queries):
    pyastar2d = pytest.importorskip("pyastar2d", reason="peer benchmark: pip install .[peers]")
    name, grid, rows = queries
    benchmark.group = f"{GROUP_PREFIX}-{name}"
    weights = np.where(grid.occupied, np.inf, 1.0).astype(np.float32)
    cells = [(grid.world_to_cell(*r.start_xy), grid.world_to_cell(*r.goal_xy)) for r in rows]

    def plan_all():
        return [pyastar2d.astar_path(weights, s, g, allow_diagonal=True) for s, g in cells]

    paths = benchmark(plan_all)
    assert all(p is not None for p in paths)
