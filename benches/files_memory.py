"""Peak memory and wall time of reading scenario files, each case in a fresh process:
the 180,000-circle file of ``bench_files.py`` (parse, then the circle checks of
``from_dict``; the World build is left out, see docs/files.md) and hostile files (a billion
laughs, 10,000 levels of nesting), read by :func:`trinav.scenarios.load`. Prints the numbers
quoted in docs/files.md. Linux only (peak RSS from ``/proc/self/status``, reset at the
child's start).

    python benches/files_memory.py [--old] [--world]

``--old`` adds the way files were read before (``yaml.safe_load`` or ``json.loads``, then a
per-entry loop), which takes a minute or more for the YAML file; ``--world`` adds ``load()``
of the big files end to end, World build included (another minute or more each).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = """
import json, sys, time
import numpy as np
import yaml
import trinav as tn
from trinav.lab import _bounded, scenarios as S
from trinav.sim import scenario as M

def status(key):  # kB
    line = next(ln for ln in open("/proc/self/status") if ln.startswith(key + ":"))
    return int(line.split()[1])

case, path = sys.argv[1], sys.argv[2]
# Reset the peak (ru_maxrss would still hold the parent's size at the fork).
open("/proc/self/clear_refs", "w").write("5")
base = status("VmRSS")
t0 = time.perf_counter()
text = open(path, encoding="utf-8").read()
outcome = "ok"
if case == "new-yaml":
    c = M._circles(_bounded.read_yaml(text, S.MAX_DEPTH, S.MAX_NODES)["world"]["circles"])
elif case == "new-json":
    c = M._circles(_bounded.read_json(text, S.MAX_DEPTH)["world"]["circles"])
elif case.startswith("old-"):
    data = yaml.safe_load(text) if case == "old-yaml" else json.loads(text)
    out = []
    for i, e in enumerate(data["world"]["circles"]):
        out.append(M._numbers(f"world.circles[{i}]", e, ("x", "y", "r")))
    c = np.array(out)
else:  # load() end to end: a hostile file, or the big one with its World build
    try:
        tn.scenarios.load(path)
    except tn.ScenarioError as exc:
        outcome = "ScenarioError: " + str(exc).split(": ", 1)[1][:60].replace("\\n", " ")
wall = time.perf_counter() - t0
peak = status("VmHWM")
print(json.dumps({"case": case, "wall_s": round(wall, 2), "peak_rss_mb": round(peak / 1024),
                  "above_import_mb": round((peak - base) / 1024), "outcome": outcome}))
"""


def write_files(folder: Path) -> dict[str, Path]:
    import numpy as np

    from trinav.lab import scenarios as S

    rng = np.random.default_rng(0)
    n = 180_000
    c = np.column_stack(
        (rng.uniform(0, 1000, n), rng.uniform(0, 1000, n), rng.uniform(0.05, 0.5, n))
    ).round(3)
    data = {
        "name": "big",
        "start": [1.0, 1.0, 0.0],
        "goal": [999.0, 999.0],
        "world": {"bounds": [0.0, 1000.0, 0.0, 1000.0], "circles": c.tolist()},
    }
    laughs = "".join(
        f"{a}: &{a} [" + ",".join([f"*{b}"] * 9 if b else ['"lol"'] * 9) + "]\n"
        for a, b in zip("abcdefghi", [None, *"abcdefgh"])
    )
    paths = {
        "big.yaml": S._dump_yaml(data),
        "big.json": S._dump_json(data),
        "laughs.yaml": laughs,
        "deep.yaml": "[" * 10_000 + "]" * 10_000,
        "deep.json": "[" * 10_000 + "]" * 10_000,
    }
    out = {}
    for name, text in paths.items():
        out[name] = folder / name
        out[name].write_text(text)
    out["huge.yaml"] = folder / "huge.yaml"  # 34 MB, sparse
    with open(out["huge.yaml"], "wb") as f:
        f.truncate(34 * 10**6)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--old", action="store_true", help="also the old way (slow)")
    parser.add_argument("--world", action="store_true", help="also load() end to end (slow)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        files = write_files(Path(tmp))
        cases = [
            ("new-yaml", "big.yaml"),
            ("new-json", "big.json"),
            ("hostile", "laughs.yaml"),
            ("hostile", "deep.yaml"),
            ("hostile", "deep.json"),
            ("hostile", "huge.yaml"),
        ]
        if args.old:
            cases += [("old-yaml", "big.yaml"), ("old-json", "big.json")]
        if args.world:
            cases += [("load", "big.yaml"), ("load", "big.json")]
        for case, name in cases:
            size = files[name].stat().st_size
            out = subprocess.run(
                [sys.executable, "-c", CHILD, case, str(files[name])],
                capture_output=True,
                text=True,
                check=True,
            ).stdout
            row = json.loads(out)
            print(f"{name:12} {size:>9} B  {case:9} {row['wall_s']:7.2f} s  "
                  f"peak RSS {row['peak_rss_mb']:5} MB (+{row['above_import_mb']} MB)  "
                  f"{row['outcome']}")  # fmt: skip


if __name__ == "__main__":
    main()
