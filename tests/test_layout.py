"""The package's layers as folders: a module imports only its own layer and those below
(top level < planning < sensing < estimation < control < sim < lab < gym), and production
code never imports a reference twin at import time (only inside the function that runs it,
when a caller asks for ``backend="python"``)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import trinav

PACKAGE = Path(trinav.__file__).resolve().parent
LAYERS = {"planning": 1, "sensing": 2, "estimation": 3, "control": 4, "sim": 5, "lab": 6, "gym": 7}
TOP = 0  # robot, kinematics, errors, _validate, _core


def layer(module: str) -> int | None:
    """Rank of ``trinav.<...>`` module `module`; None for the reference twins."""
    parts = module.split(".")
    if len(parts) < 2:
        return TOP
    if parts[1] == "reference":
        return None
    return LAYERS.get(parts[1], TOP)


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path, module_level: bool = False) -> list[str]:
    """Every ``trinav`` module `path` imports (relative imports resolved); with
    `module_level`, only those run at import time (not inside a function)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    if module_level:
        functions = (ast.FunctionDef, ast.AsyncFunctionDef)
        for f in [n for n in ast.walk(tree) if isinstance(n, functions)]:
            f.body = []
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names if a.name.split(".")[0] == "trinav"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "trinav":
                continue
            # `from . import scenarios` names a module too.
            out += [target] + [f"{target}.{a.name}" for a in node.names if node.module is None]
    return out


PRODUCTION = sorted(
    p
    for p in PACKAGE.rglob("*.py")
    if "reference" not in p.relative_to(PACKAGE).parts and p != PACKAGE / "__init__.py"
)


def test_the_layers_are_found():
    assert {module_name(p).split(".")[1] for p in PRODUCTION if "." in module_name(p)} >= set(
        LAYERS
    )


@pytest.mark.parametrize("path", PRODUCTION, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_go_down_the_layers_and_never_to_a_twin(path):
    own = layer(module_name(path))
    assert own is not None
    for target in imports(path):
        rank = layer(target)
        if rank is not None:
            assert rank <= own, f"{module_name(path)} (layer {own}) imports {target} ({rank})"
    for target in imports(path, module_level=True):
        assert layer(target) is not None, f"{module_name(path)} imports the twin {target}"
