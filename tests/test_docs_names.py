"""The docs name only what exists: every ``module.name`` in backticks in README.md and docs/*.md resolves.

Every backticked span that starts with a dotted name is read (fenced code blocks left out), but file
names (``meta.json``), format names (``beliefscene.plan/1``), names of other libraries (``FOREIGN``:
``torch.load``) and fields of the package's JSON files (``FIELDS``). A name resolves when some module
of the package whose dotted name ends with a leading part of it (``composition.placement.compose_scene``,
``labels.map_label``, ``beliefscene.__all__``) holds the rest as attributes, or when its first part is a
name some module defines (``Predictor.predict_outputs``).
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "beliefscene"
DOCS = (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))

FENCE = re.compile(r"^```.*?^```", re.M | re.S)
SPAN = re.compile(r"`([^`\n]+)`")
DOTTED = re.compile(r"[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+")
FOREIGN = frozenset({
    "dataclasses", "DynamicSceneGraph", "foxglove", "np", "numpy", "os", "scipy", "spark_dsg", "sys", "torch", "yaml",
    "zmq",
})  # fmt: skip
"""First parts of names of other libraries (``DynamicSceneGraph``: spark_dsg's, named alone)."""
FIELDS = frozenset({"provenance", "header"})
"""First parts of field paths of the package's JSON files and of the ROS messages it writes."""
FILE_SUFFIXES = frozenset(
    {"json", "npz", "pt", "png", "html", "tsv", "yaml", "yml", "py", "md", "house", "sparkdsg", "txt", "csv", "gguf"}
)
KEYS = frozenset({"beliefscene.presence"})
"""Metadata keys the package writes into Spark-DSG graphs."""
FORMAT = re.compile(r"[\w-]*/\d")
"""What follows a format name's dotted part: ``beliefscene.label`` + ``-cache/1``."""


def _modules() -> dict[str, str]:
    """Dotted name below the package (``core.labels``; ``""`` the package) -> full module name."""
    names = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        parts = parts[:-1] if parts[-1] == "__init__" else parts
        names[".".join(parts)] = ".".join(("beliefscene", *parts))
    return names


MODULES = _modules()


def mentioned() -> list[tuple[str, int, str]]:
    """(file, line, dotted name) of every backticked span of the docs that starts with a dotted name of
    the package (fenced code blocks left out)."""
    found = []
    for doc in DOCS:
        text = FENCE.sub(lambda block: "\n" * block.group(0).count("\n"), doc.read_text("utf-8"))
        for span in SPAN.finditer(text):
            match = DOTTED.match(span.group(1))
            if match is None:
                continue
            name = match.group(0)
            parts = name.split(".")
            is_format = FORMAT.match(span.group(1), match.end()) is not None
            if is_format or name in KEYS or parts[0] in FOREIGN | FIELDS or parts[-1] in FILE_SUFFIXES:
                continue
            line = text.count("\n", 0, span.start()) + 1
            found.append((str(doc.relative_to(ROOT)), line, name))
    return found


def _attribute(target: object, parts: list[str]) -> bool:
    """Whether ``target`` holds the attribute path ``parts`` (a dataclass field without default counts)."""
    for k, attribute in enumerate(parts):
        fields = getattr(target, "__dataclass_fields__", {})
        target = getattr(target, attribute, None)
        if target is None:
            return k == len(parts) - 1 and attribute in fields
    return True


def resolves(name: str) -> bool:
    """Whether some package module whose dotted name ends with a leading part of ``name`` holds the rest, or
    some module defines its first part and that holds the rest."""
    parts = name.split(".")
    if parts[0] == "beliefscene":
        candidates = [(".".join(parts[1:k]), k) for k in range(1, len(parts) + 1)]
        pairs = [(MODULES[rel], k) for rel, k in candidates if rel in MODULES]
    else:
        pairs = []
        for k in range(1, len(parts) + 1):
            prefix = ".".join(parts[:k])
            pairs += [(full, k) for rel, full in MODULES.items() if rel == prefix or rel.endswith("." + prefix)]
    if any(_attribute(importlib.import_module(module), parts[k:]) for module, k in pairs):
        return True
    return not pairs and any(_attribute(importlib.import_module(module), parts) for module in MODULES.values())


def test_the_reader_finds_the_package_names_and_leaves_others_out() -> None:
    names = {name for _, _, name in mentioned()}
    assert len(names) > 50
    assert "composition.plans.plan_scores" in names and not names & {"torch.load", "meta.json", "beliefscene.plan"}
    assert resolves("composition.plans.plan_scores") and resolves("labels.map_label")
    assert resolves("beliefscene.__all__") and resolves("learning.inference.Predictor.predict_outputs")
    assert not resolves("composition.plans.no_such_function") and not resolves("labels.nowhere.map_label")
    assert not resolves("graph.GraphBatch")  # a module that is gone
    assert resolves("Connectivity.fallback") and not resolves("Connectivity.nothing")  # a dataclass field


def test_every_name_the_docs_mention_resolves() -> None:
    unresolved = [f"{doc}:{line}: `{name}`" for doc, line, name in mentioned() if not resolves(name)]
    assert unresolved == [], f"{len(unresolved)} names in the docs that the package lacks:\n" + "\n".join(unresolved)
