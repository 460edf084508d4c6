"""Matterport3D house segmentations (``.house``, ASCII 1.1) -> SceneGraph.

Read: ``L`` levels, ``R`` regions (rooms: box, type code, level), ``S``/``V`` floor surfaces and their
vertices (the room polygon), ``C`` categories (raw name with ``#`` for spaces, mpcat40 name) and ``O``
objects (oriented boxes). Panorama/portal ``P``, image ``I`` and segment ``E`` lines are skipped.

An object's label is its class by the raw category, else by its mpcat40 name, else the raw name itself
(unknown: kept, ignored by the model, counted). Objects without region or category are skipped with
a warning; so is every malformed line (wrong field count, a value that is not a number), naming the
file and line number. ``R``, ``S`` and ``C`` lines that repeat an index are one warning per line type
(the later line is kept). Only a regular file of at most ``MAX_INPUT_BYTES`` is read.
``Issues(strict=True)`` raises instead.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from beliefscene.core.errors import BeliefSceneError, Issues
from beliefscene.core.files import read_input_bytes
from beliefscene.core.labels import map_label_first, map_room_type
from beliefscene.core.limits import bounded_label
from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph, Vec3
from beliefscene.io.common import adjacency_edges, canonical_yaw
from beliefscene.io.scene_json import validate_scene

FIELDS = {"H": 29, "L": 18, "R": 20, "S": 22, "V": 13, "C": 11, "O": 24}
"""Fields per line (tag included) of the line types that are read; more fields are tolerated."""
DECLARED = {"V": (5, "vertices"), "S": (6, "surfaces"), "O": (8, "objects"), "C": (9, "categories"),
            "R": (10, "regions"), "L": (12, "levels")}  # fmt: skip
"""Line types whose number the ``H`` line declares: (field index in the ``H`` line, what they are)."""
JUNK_REGION = "Z"
"""Region code of junk regions (mirror reflections, floating points): skipped with their objects."""


@dataclass
class _Category:
    raw: str
    mpcat40: str


@dataclass
class _Parsed:
    """The lines of one file that matter, by index."""

    name: str = "-"
    regions: dict[int, tuple[int, str, Bounds]] = field(default_factory=dict)  # index -> (level, code, box)
    surfaces: dict[int, int] = field(default_factory=dict)  # surface index -> region index
    vertices: dict[int, list[tuple[float, float]]] = field(default_factory=lambda: defaultdict(list))
    categories: dict[int, _Category] = field(default_factory=dict)
    objects: list[tuple[int, int, int, list[float], int]] = field(default_factory=list)
    # (object index, region index, category index, 12 box numbers, line number)
    declared: dict[str, int] = field(default_factory=dict)  # line tag -> count the H line declares
    seen: Counter[str] = field(default_factory=Counter)  # line tag -> lines of that tag in the file
    header_line: int = 2


def _declared_counts(tokens: list[str]) -> dict[str, int]:
    """The line counts an ``H`` line declares (empty when they are not integers)."""
    try:
        return {tag: int(tokens[index]) for tag, (index, _what) in DECLARED.items()}
    except (ValueError, IndexError):
        return {}


def _check_counts(parsed: _Parsed, path: Path, issues: Issues) -> None:
    """Warn when the file holds fewer lines of a kind than its ``H`` line declares (a file cut off)."""
    short = [
        f"{parsed.seen[tag]} of the {parsed.declared[tag]} {what}"
        for tag, (_index, what) in DECLARED.items()
        if tag in parsed.declared and parsed.seen[tag] < parsed.declared[tag]
    ]
    if short:
        problem = f"the file holds only {', '.join(short)} its H line declares: cut off or damaged?"
        issues.report("truncated file", problem, path, f"line {parsed.header_line}")


def _numbers(tokens: list[str]) -> list[float]:
    values = [float(t) for t in tokens]
    if not all(math.isfinite(v) for v in values):
        raise ValueError("NaN or infinite value")
    return values


def _parse_line(tokens: list[str], parsed: _Parsed, number: int, duplicates: dict[str, list[tuple[int, int]]]) -> None:
    """Store one tokenised line (``number``: its line number); raises ValueError when it is malformed. An
    ``R``, ``S`` or ``C`` line whose index an earlier one had goes to ``duplicates`` (and replaces it)."""
    tag = tokens[0]
    if tag == "H":
        parsed.name = tokens[1]
        parsed.declared, parsed.header_line = _declared_counts(tokens), number
    elif tag == "R":
        index, level = int(tokens[1]), int(tokens[2])
        box = _numbers(tokens[9:15])
        if index in parsed.regions:
            duplicates[tag].append((index, number))
        parsed.regions[index] = (level, tokens[5], Bounds((box[0], box[1], box[2]), (box[3], box[4], box[5])))
    elif tag == "S":
        if int(tokens[1]) in parsed.surfaces:
            duplicates[tag].append((int(tokens[1]), number))
        parsed.surfaces[int(tokens[1])] = int(tokens[2])
    elif tag == "V":
        x, y = _numbers(tokens[4:6])
        parsed.vertices[int(tokens[2])].append((x, y))
    elif tag == "C":
        index, _mapping, _mpcat40 = (int(t) for t in (tokens[1], tokens[2], tokens[4]))
        if index in parsed.categories:
            duplicates[tag].append((index, number))
        parsed.categories[index] = _Category(bounded_label(tokens[3].replace("#", " ")), bounded_label(tokens[5]))
    elif tag == "O":
        parsed.objects.append((int(tokens[1]), int(tokens[2]), int(tokens[3]), _numbers(tokens[4:16]), number))
    elif tag == "L":
        _numbers(tokens[4:13])


def parse_house(path: str | Path, issues: Issues) -> _Parsed:
    """Read the lines of a ``.house`` file that the loader uses (malformed ones reported and skipped)."""
    path = Path(path)
    lines = read_input_bytes(path, ".house").decode("utf-8", errors="replace").splitlines()
    if not lines or not lines[0].startswith("ASCII"):
        raise BeliefSceneError("not a Matterport3D .house file (the first line is not 'ASCII 1.1')", path, "line 1")
    parsed = _Parsed()
    duplicates: dict[str, list[tuple[int, int]]] = defaultdict(list)  # tag -> (index, line number)
    for number, line in enumerate(lines[1:], start=2):
        tag = line[:1]
        if tag not in FIELDS:
            continue
        parsed.seen[tag] += 1
        tokens = line.split()
        expected = FIELDS[tag]
        where = f"line {number}"
        if len(tokens) < expected:
            issues.report("malformed line", f"{tag} line has {len(tokens)} fields, expected {expected}", path, where)
            continue
        try:
            _parse_line(tokens, parsed, number, duplicates)
        except ValueError as error:
            issues.report("malformed line", f"{tag} line: {error}", path, where)
    _check_counts(parsed, path, issues)
    _report_duplicates(duplicates, path, issues)
    return parsed


def _report_duplicates(duplicates: dict[str, list[tuple[int, int]]], path: Path, issues: Issues) -> None:
    """One warning per line type whose indices repeat (the later line is the one kept)."""
    for tag, repeats in duplicates.items():
        first = ", ".join(f"{index} (line {number})" for index, number in repeats[:3])
        more = ", ..." if len(repeats) > 3 else ""
        problem = f"{len(repeats)} {tag} lines repeat an earlier line's index; the later ones are kept: {first}{more}"
        issues.report("duplicate line", problem, path)


def object_box(box: list[float]) -> tuple[Vec3, Vec3, float]:
    """Centre, full size ``(dx, dy, dz)`` in the object's frame and yaw (rad, about z) of an ``O`` box.

    ``box`` is ``px py pz a0x a0y a0z a1x a1y a1z r0 r1 r2``: centre, two box axes (the third is
    ``a0 x a1``) and the half extents along the three axes. The axis closest to z is the vertical one;
    the other two give the footprint, and the yaw is canonical (see ``common.canonical_yaw``).
    """
    centre = (box[0], box[1], box[2])
    a0, a1 = box[3:6], box[6:9]
    a2 = [a0[1] * a1[2] - a0[2] * a1[1], a0[2] * a1[0] - a0[0] * a1[2], a0[0] * a1[1] - a0[1] * a1[0]]
    axes, radii = [a0, a1, a2], box[9:12]
    vertical = max(range(3), key=lambda k: abs(axes[k][2]) / (math.hypot(*axes[k]) or 1.0))
    first, second = (k for k in range(3) if k != vertical)
    yaw, dx, dy = canonical_yaw(math.atan2(axes[first][1], axes[first][0]), 2 * radii[first], 2 * radii[second])
    return centre, (dx, dy, 2 * radii[vertical]), yaw


def _polygon(parsed: _Parsed, region: int) -> tuple[tuple[float, float], ...] | None:
    """The floor polygon of a region when it has exactly one surface with at least three vertices."""
    surfaces = [s for s, r in parsed.surfaces.items() if r == region]
    if len(surfaces) != 1 or len(parsed.vertices.get(surfaces[0], [])) < 3:
        return None
    return tuple(parsed.vertices[surfaces[0]])


def _objects_by_region(parsed: _Parsed, path: Path, issues: Issues) -> dict[int, list[ObjectNode]]:
    by_region: dict[int, list[ObjectNode]] = defaultdict(list)
    for index, region, category, box, number in parsed.objects:
        where = f"line {number}, object {index}"
        if region < 0:
            issues.report("object without region", "object has no region (-1); skipped", path, where)
            continue
        if category < 0:
            issues.report("object without category", "object has no category (-1); skipped", path, where)
            continue
        if region not in parsed.regions or category not in parsed.categories:
            what = "region" if region not in parsed.regions else "category"
            number_ = region if what == "region" else category
            issues.report("bad reference", f"object refers to {what} {number_}, which the file lacks", path, where)
            continue
        cat = parsed.categories[category]
        centre, size, yaw = object_box(box)
        label = map_label_first(cat.raw, cat.mpcat40) or cat.raw
        by_region[region].append(ObjectNode(f"o{index}", label, centre, size, yaw, raw_label=cat.raw))
    return by_region


def load_house(path: str | Path, issues: Issues | None = None) -> SceneGraph:
    """Load a Matterport3D ``.house`` file as a validated SceneGraph (rooms ``r<i>``, objects ``o<i>``)."""
    path = Path(path)
    issues = issues if issues is not None else Issues()
    parsed = parse_house(path, issues)
    objects = _objects_by_region(parsed, path, issues)
    rooms = []
    for index, (level, code, bounds) in sorted(parsed.regions.items()):
        if code == JUNK_REGION:
            issues.report("junk region", f"junk region with {len(objects.get(index, []))} objects skipped", path,
                          f"region {index}")  # fmt: skip
            continue
        room = Room(f"r{index}", bounds, map_room_type(code), level, tuple(objects.get(index, [])),
                    polygon=_polygon(parsed, index))  # fmt: skip
        rooms.append(room)
    name = parsed.name if parsed.name not in ("-", "") else path.stem
    scene = SceneGraph(name, tuple(rooms), source="mp3d", edges=adjacency_edges(rooms), meta={"path": str(path)})
    return validate_scene(scene, path, issues)
