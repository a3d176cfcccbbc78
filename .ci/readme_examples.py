"""Type-check and run the README's Python examples, so that the user's manual stays true.

    python .ci/readme_examples.py [README.md]

Each fenced ``python`` block becomes a module in a temporary folder; mypy checks them all
(with the project's settings), then each runs as a fresh process from the repository's root
(as the README says to); files it writes there are removed afterwards. Exits non-zero on the
first failure, naming the block's first line in the README.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
from pathlib import Path

FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def main() -> int:
    readme = Path(sys.argv[1] if len(sys.argv) > 1 else "README.md").resolve()
    root = readme.parent
    text = readme.read_text(encoding="utf-8")
    blocks = [(text[: m.start()].count("\n") + 1, m.group(1)) for m in FENCE.finditer(text)]
    if not blocks:
        print(f"{readme}: no python examples", file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        for line, code in blocks:
            f = Path(tmp) / f"readme_line_{line}.py"
            f.write_text(code, encoding="utf-8")
            files.append((line, f))
        cmd = [sys.executable, "-m", "mypy", "--config-file", str(root / "pyproject.toml")]
        done = subprocess.run(cmd + [str(f) for _, f in files], cwd=tmp)
        if done.returncode:
            print("README examples: mypy failed", file=sys.stderr)
            return 1
        for line, f in files:
            before = set(root.iterdir())
            run = subprocess.run([sys.executable, str(f)], cwd=root, capture_output=True, text=True)
            for new in set(root.iterdir()) - before:
                if new.is_file():
                    new.unlink()
            if run.returncode:
                tail = run.stderr[-3000:]
                print(f"README example at line {line} failed:\n{tail}", file=sys.stderr)
                return 1
            print(f"README example at line {line}: ran")
    return 0


if __name__ == "__main__":
    sys.exit(main())
