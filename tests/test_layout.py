"""The layers of the package, read from its imports: no cycles, none upward; every string registry resolves."""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "beliefscene"

LAYERS = (
    "core",
    "procedural",
    "io",
    "data",
    "composition",
    "ontology",
    "learning",
    "navigation",
    "figures",
    "pipeline",
    "lab",
    "cli",
)
"""Sub-packages from the bottom up: a module may import its own sub-package and the ones before it."""


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports() -> dict[str, set[str]]:
    """Module -> the beliefscene modules it imports (anywhere in the file, lazy imports included)."""
    modules = {_module_name(path): path for path in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text("utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("beliefscene"):
                for alias in node.names:  # ``from beliefscene.io import dsg`` imports the module io.dsg
                    sub = f"{node.module}.{alias.name}"
                    targets.add(sub if sub in modules else node.module)
            elif isinstance(node, ast.Import):
                targets.update(a.name for a in node.names if a.name.startswith("beliefscene."))
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else None


def test_every_module_sits_in_a_layer() -> None:
    loose = [m for m in _imports() if m != "beliefscene" and _layer(m) not in LAYERS]
    assert loose == [], f"modules outside the layers {LAYERS}: {loose}"


def test_no_module_imports_from_a_layer_above_it() -> None:
    upward = []
    for module, targets in _imports().items():
        if module == "beliefscene":  # the package face hands the public API on
            continue
        rank = LAYERS.index(_layer(module) or "")
        below = [t for t in targets if t != "beliefscene"]  # ``__version__`` only
        upward += [f"{module} -> {t}" for t in below if LAYERS.index(_layer(t) or "") > rank]
    assert upward == []


def test_no_import_cycles() -> None:
    graph = _imports()
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for target in sorted(graph[node]):
            if target == "beliefscene":
                continue
            if state.get(target) == 1:
                cycles.append([*stack[stack.index(target) :], target])
            elif target not in state:
                visit(target, [*stack, target])
        state[node] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert cycles == []


def test_the_import_reader_sees_imports_across_layers() -> None:
    """The rules are not vacuous: the reader finds top-level and lazy imports across layers."""
    graph = _imports()
    assert "beliefscene.core.scene" in graph["beliefscene.io.gibson"]
    assert any(_layer(t) == "learning" for t in graph["beliefscene.pipeline.complete"])


def _resolve(path: str) -> object:
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


def test_every_cli_handler_resolves() -> None:
    from beliefscene.cli.main import HANDLERS

    for command, path in HANDLERS.items():
        assert callable(_resolve(path)), command


def test_every_cli_registry_resolves() -> None:
    text = (PACKAGE / "cli" / "parser.py").read_text("utf-8")
    paths = re.findall(r'"(beliefscene\.[a-z_.]+:[A-Z_]+)"', text)
    assert len(paths) >= 8
    for path in paths:
        registry = _resolve(path)
        assert isinstance(registry, (dict, tuple)) and len(registry) > 0, path


def test_every_source_loader_resolves() -> None:
    from beliefscene.io.registry import SOURCES

    for kind, source in SOURCES.items():
        assert callable(_resolve(source.loader)), kind


@pytest.mark.parametrize("name", sorted(importlib.import_module("beliefscene").__all__))
def test_every_public_name_resolves(name: str) -> None:
    import beliefscene

    assert getattr(beliefscene, name) is not None
