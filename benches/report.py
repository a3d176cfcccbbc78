"""Turn pytest-benchmark JSON files into the markdown tables of the README.

    python benches/report.py bench-*.json

Per group: each case's median and min, and its median as a multiple of the group's fastest
Rust case (so ratios come from one run), plus the extra numbers a case recorded.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict


def _fmt_time(seconds: float) -> str:
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds / 1e-9:.3g} ns"


def tables(paths: list[str]) -> str:
    groups: dict[str, list[dict]] = defaultdict(list)
    machine = None
    for path in paths:
        with open(path) as fh:
            data = json.load(fh)
        machine = machine or data.get("machine_info", {})
        for bench in data["benchmarks"]:
            groups[bench["group"] or "ungrouped"].append(bench)
    out = []
    if machine:
        cpu = machine.get("cpu", {}).get("brand_raw", "?")
        out.append(
            f"Machine: {cpu}, {machine.get('cpu', {}).get('count', '?')} cores, "
            f"Python {machine.get('python_version', '?')}.\n"
        )
    for group, benches in groups.items():
        rust = [b["stats"]["median"] for b in benches if "rust" in b["name"]]
        base = min(rust) if rust else min(b["stats"]["median"] for b in benches)
        out.append(f"**{group}**\n")
        out.append("| case | median | min | median / fastest Rust | notes |")
        out.append("|---|---:|---:|---:|---|")
        for b in sorted(benches, key=lambda b: b["stats"]["median"]):
            extra = ", ".join(
                f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                for k, v in b.get("extra_info", {}).items()
            )
            name = b["name"].replace("test_", "")
            out.append(
                f"| {name} | {_fmt_time(b['stats']['median'])} | {_fmt_time(b['stats']['min'])}"
                f" | {b['stats']['median'] / base:.3g} | {extra} |"
            )
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    print(tables(sys.argv[1:]))
