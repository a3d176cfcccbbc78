"""Reading a scenario file of 180,000 circles (coordinates to 1 mm: 5.3 MB of YAML, 5.8 MB
of JSON), step by step, each beside the way it was done before in the same run:

* parse (group ``files-parse-yaml``): the bounded reader on libyaml's events
  (``trinav.lab._bounded.read_yaml``), PyYAML's own loader on libyaml
  (``yaml.load(CSafeLoader)``, which builds a node graph first) and ``yaml.safe_load`` (pure
  Python, what :func:`trinav.scenarios.load` used before);
* parse (``files-parse-json``): ``read_json`` (with its depth check) and plain
  ``json.loads``;
* the circle list to a checked array (``files-circles``): the vectorised ``_circles`` of
  ``from_dict`` and the per-entry checks it replaced;
* the ``World`` build from the checked array (``files-world``), which is not this module's
  (see docs/files.md);
* :func:`trinav.scenarios.load` end to end (``files-load``), the World build included;
* writing YAML (``files-dump-yaml``): libyaml's emitter as ``save`` uses it, and the
  pure-Python one.

    pytest benches/bench_files.py --benchmark-json=bench-files.json

The slow peers run once (``pedantic``, one round).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import trinav as tn
from trinav.lab import _bounded
from trinav.lab import scenarios as S
from trinav.sim import scenario as scenario_module

N = 180_000


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The same scenario as YAML and JSON text and files, and its circles."""
    rng = np.random.default_rng(0)
    c = np.column_stack(
        (rng.uniform(0, 1000, N), rng.uniform(0, 1000, N), rng.uniform(0.05, 0.5, N))
    ).round(3)
    keep = (np.hypot(c[:, 0] - 1, c[:, 1] - 1) > c[:, 2] + 0.5) & (
        np.hypot(c[:, 0] - 999, c[:, 1] - 999) > c[:, 2] + 0.5
    )
    c = c[keep]
    data = {
        "name": "big",
        "start": [1.0, 1.0, 0.0],
        "goal": [999.0, 999.0],
        "world": {"bounds": [0.0, 1000.0, 0.0, 1000.0], "circles": c.tolist()},
    }
    folder = tmp_path_factory.mktemp("files")
    text_yaml, text_json = S._dump_yaml(data), S._dump_json(data)
    (folder / "big.yaml").write_text(text_yaml)
    (folder / "big.json").write_text(text_json)
    return {
        "yaml": text_yaml,
        "json": text_json,
        "circles": c,
        "raw": data["world"]["circles"],
        "folder": folder,
    }


def once(benchmark, fn, *args):
    return benchmark.pedantic(fn, args=args, rounds=1, iterations=1)


def test_read_yaml_bounded(benchmark, files):
    benchmark.group = "files-parse-yaml"
    data = benchmark.pedantic(
        _bounded.read_yaml, args=(files["yaml"], S.MAX_DEPTH, S.MAX_NODES), rounds=3
    )
    assert len(data["world"]["circles"]) == len(files["circles"])


def test_pyyaml_csafeloader(benchmark, files):
    benchmark.group = "files-parse-yaml"
    once(benchmark, yaml.load, files["yaml"], yaml.CSafeLoader)


def test_pyyaml_safe_load_pure_python(benchmark, files):
    benchmark.group = "files-parse-yaml"
    once(benchmark, yaml.safe_load, files["yaml"])


def test_read_json_bounded(benchmark, files):
    benchmark.group = "files-parse-json"
    benchmark.pedantic(_bounded.read_json, args=(files["json"], S.MAX_DEPTH), rounds=3)


def test_json_loads(benchmark, files):
    benchmark.group = "files-parse-json"
    benchmark.pedantic(json.loads, args=(files["json"],), rounds=3)


def test_circles_vectorised(benchmark, files):
    benchmark.group = "files-circles"
    out = benchmark.pedantic(scenario_module._circles, args=(files["raw"],), rounds=3)
    assert out.tobytes() == files["circles"].tobytes()


def per_entry(raw):
    """The loop `_circles` replaced: every entry through the per-entry checks."""
    out = []
    for i, c in enumerate(raw):
        x, y, r = scenario_module._numbers(f"world.circles[{i}]", c, ("x", "y", "r"))
        if r < 0.0:
            raise tn.ScenarioError(f"field 'world.circles[{i}][2]' (r) must be >= 0, got {r}")
        out.append((x, y, r))
    return np.array(out, dtype=np.float64).reshape(-1, 3)


def test_circles_per_entry(benchmark, files):
    benchmark.group = "files-circles"
    out = benchmark.pedantic(per_entry, args=(files["raw"],), rounds=1)
    assert out.tobytes() == files["circles"].tobytes()


def test_world_build(benchmark, files):
    benchmark.group = "files-world"
    once(benchmark, tn.World, files["circles"], (0.0, 1000.0, 0.0, 1000.0))


@pytest.mark.parametrize("fmt", ["yaml", "json"])
def test_load_end_to_end(benchmark, files, fmt):
    benchmark.group = "files-load"
    sc = once(benchmark, S.load, files["folder"] / f"big.{fmt}")
    assert sc.world.circles.tobytes() == files["circles"].tobytes()


def test_dump_yaml_libyaml(benchmark, files):
    benchmark.group = "files-dump-yaml"
    data = {"name": "big", "world": {"circles": files["raw"]}}
    assert once(benchmark, S._dump_yaml, data).count("\n") > len(files["raw"])


def test_dump_yaml_pure_python(benchmark, files):
    benchmark.group = "files-dump-yaml"
    data = {"name": "big", "world": {"circles": files["raw"]}}
    kw = dict(sort_keys=False, default_flow_style=None, width=1 << 16, allow_unicode=False)
    assert once(benchmark, lambda: yaml.safe_dump(data, **kw)) == S._dump_yaml(data)
