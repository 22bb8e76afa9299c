"""The layers of ``runner`` (issue 24): what a subpackage may not import.

``runner.config`` turns TOML into a ``Config`` and is the bottom layer: the packages that
consume a config import it, never the reverse. ``runner.evolution`` evolves and scores
controllers; the experiments, the seeing of runs and the Dask scale-out are built on it.
Every import in a module counts, at its top or inside a function: a lazy import is still
a dependency. Read from the source with ``ast``: nothing is imported, no Taichi.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

RUNNER = Path(__file__).resolve().parents[2] / "runner"

FORBIDDEN = {
    "config": ("evolution", "experiments", "see", "measure", "cluster"),
    "evolution": ("experiments", "see", "cluster"),
}


def imported(path: Path, root: Path) -> list[tuple[int, list[str]]]:
    """Per import in ``path``: (line, the dotted modules it may name), relative ones
    resolved. ``from PKG import NAME`` may name ``PKG`` or ``PKG.NAME`` (NAME may be a
    module: ``from runner import evolution``)."""
    package = ["runner", *path.relative_to(root).parent.parts]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, [a.name]) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, *([node.module] if node.module else [])])
            out.append((node.lineno, [module, *(f"{module}.{a.name}" for a in node.names)]))
    return out


def breaks(layer: str, root: Path = RUNNER) -> list[str]:
    """``FILE:LINE: imports MODULE`` for every import of ``<root>/<layer>`` (root: the
    ``runner`` package) that its layer forbids."""
    banned = tuple(f"runner.{name}" for name in FORBIDDEN[layer])
    out = []
    for path in sorted((root / layer).rglob("*.py")):
        for line, names in imported(path, root):
            hit = [m for m in names if any(m == b or m.startswith(b + ".") for b in banned)]
            if hit:
                out.append(f"{path.relative_to(root.parent)}:{line}: imports {hit[0]}")
    return out


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_a_layer_imports_nothing_above_it(layer):
    assert breaks(layer) == []


def test_the_check_sees_every_form_of_import(tmp_path):
    """Top-level, lazy, relative and ``from runner import evolution`` imports all count."""
    root = tmp_path / "runner"
    (root / "config").mkdir(parents=True)
    (root / "config" / "bad.py").write_text(
        "import runner.evolution.genome\n"
        "from runner import evolution\n"
        "from ..experiments import EXPERIMENTS\n"
        "def f():\n"
        "    from runner.see.plotting import plt\n"
        "from runner.config import loader\n"
    )
    assert breaks("config", root) == [
        "runner/config/bad.py:1: imports runner.evolution.genome",
        "runner/config/bad.py:2: imports runner.evolution",
        "runner/config/bad.py:3: imports runner.experiments",
        "runner/config/bad.py:5: imports runner.see.plotting",
    ]
