"""Imports go one way: every module of the package imports only its own group, or groups of
lower layers (docs/architecture.md). Groups of the same layer stay independent of each other
(io does not measure, the viewer does not run experiments). Imports inside functions count.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "cardiokin"

#: Bottom to top: each layer's groups and the modules (or packages) they hold. The same
#: order as docs/architecture.md.
LAYERS: list[dict[str, tuple[str, ...]]] = [
    {"foundation": ("cardiokin._core", "cardiokin._version", "cardiokin.errors", "cardiokin.labels",
                    "cardiokin.params", "cardiokin.checks", "cardiokin.limits",
                    "cardiokin.signals", "cardiokin.documents", "cardiokin.data",
                    "cardiokin.units")},
    {"mesh primitives": ("cardiokin.mesh", "cardiokin.axes", "cardiokin.ordering"),
     "curves": ("cardiokin.curves",)},
    {"model": ("cardiokin.model",)},
    {"model building": ("cardiokin.geometry", "cardiokin.fibers", "cardiokin.landmarks",
                        "cardiokin.timing", "cardiokin.activation"),
     "simulation": ("cardiokin.simulation", "cardiokin.supports"),
     "scenario": ("cardiokin.scenario", "cardiokin.scenario_overrides"),
     "quality": ("cardiokin.quality",),
     "oracle": ("cardiokin.oracle",),
     "physics": ("cardiokin.physics",)},
    {"io": ("cardiokin.io",),
     "measures": ("cardiokin.measures",)},
    {"anatomy": ("cardiokin.geometry.anatomy",)},
    {"assembly": ("cardiokin.assembly", "cardiokin.regional"),
     "figures": ("cardiokin.figures",),
     "bench": ("cardiokin.bench",)},
    {"experiments": ("cardiokin.experiments", "cardiokin.sweep", "cardiokin.fit"),
     "viewer": ("cardiokin.viewer",)},
    {"front-ends": ("cardiokin.cli", "cardiokin.__main__", "cardiokin")},
]


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p
           for p in sorted(PACKAGE.rglob("*.py")) + sorted(PACKAGE.glob("*.pyi"))}


def place(module: str) -> tuple[int, str]:
    """(layer index, group) of a cardiokin module: the longest matching prefix wins."""
    best: tuple[int, int, str] | None = None
    for layer, groups in enumerate(LAYERS):
        for group, prefixes in groups.items():
            for prefix in prefixes:
                if (module == prefix or module.startswith(prefix + ".")) and (
                        best is None or len(prefix) > best[0]):
                    best = (len(prefix), layer, group)
    assert best is not None, f"{module} is in no layer of LAYERS; add it"
    return best[1], best[2]


def imported(tree: ast.Module, module: str, is_package: bool) -> list[tuple[int, str]]:
    """(line, module) of every cardiokin import, `from X import name` resolved to X.name
    where that is a module of the package."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = module.split(".")[: len(module.split(".")) - node.level + is_package]
                base = ".".join([*parts, base] if base else parts)
            for a in node.names:
                target = f"{base}.{a.name}"
                out.append((node.lineno, target if target in MODULES else base))
    return [(line, name) for line, name in out
            if name == "cardiokin" or name.startswith("cardiokin.")]


def violations() -> list[str]:
    found = []
    for module, path in MODULES.items():
        layer, group = place(module)
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for line, target in imported(tree, module, path.name == "__init__.py"):
            their_layer, their_group = place(target)
            if their_layer > layer or (their_layer == layer and their_group != group):
                found.append(f"{path.relative_to(PACKAGE.parent)}:{line}: {module} "
                             f"({group}) imports {target} ({their_group}, "
                             f"{'a layer above' if their_layer > layer else 'a peer'})")
    return found


def test_no_module_imports_a_layer_above_it_or_a_peer() -> None:
    found = violations()
    assert not found, "imports against the layers:\n" + "\n".join(found)


def test_every_module_has_a_layer() -> None:
    for module in MODULES:
        place(module)  # raises naming a module that no layer holds


def test_the_check_sees_an_upward_import_inside_a_function() -> None:
    # The test's own machinery on a made-up module: a lazy import of the CLI from the model.
    tree = ast.parse("def f():\n    from cardiokin.cli import main\n")
    (line, target), = imported(tree, "cardiokin.model", False)
    assert (line, target) == (2, "cardiokin.cli")
    assert place(target)[0] > place("cardiokin.model")[0]
