"""Hydra / Spark-DSG scene graphs (``spark_dsg.DynamicSceneGraph``) -> SceneGraph. Needs the ``[dsg]`` extra.

Rooms come from the ROOMS layer, objects from the OBJECTS layer. An object belongs to the room that
is its nearest ancestor through parent edges (Hydra links objects to places and places to rooms;
a direct room -> object edge works too); an object without one goes to the room whose box contains
it, else it is skipped with a warning. A room's box is its bounding box when valid, else the box
around its descendants (places and objects) grown by ``ROOM_MARGIN_M``. Labels come from the layer's
labelspace (``semantic_label`` -> category name) and fall back to the node's ``name``. Room-room edges
are the ROOMS layer's own edges, or computed from the boxes when it has none. Objects with
``is_predicted`` set (the nodes ``beliefscene predict`` adds, ``io.dsg_writer``) are not observations and
are left out.

Untrusted input: a graph without nodes is an empty building (an error); a missing ROOMS or OBJECTS
layer is read as an empty one (a warning); the room and object counts are checked against the scene
limits (``io.scene_json``) before any other work. Files are checked by ``io.dsg_guard`` before spark_dsg
decodes them, and every failure of the decoder is one ``BeliefSceneError`` naming the file.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from beliefscene.core.errors import BeliefSceneError, Issues
from beliefscene.core.files import one_line, read_input_bytes
from beliefscene.core.labels import map_label, map_room_type
from beliefscene.core.limits import bounded_label
from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph, Vec3
from beliefscene.io.common import adjacency_edges, canonical_yaw
from beliefscene.io.dsg_guard import bounded_memory, check_json_depth
from beliefscene.io.scene_json import MAX_OBJECTS_PER_ROOM, MAX_ROOMS, validate_scene

METADATA_KEY = "beliefscene"
"""Key of beliefscene's entry in the metadata of a graph and of the nodes it writes (``io.dsg_writer``)."""
MAX_POLYGON_POINTS = 10_000
"""Vertices a room polygon read from a graph's metadata may have (more: the polygon is ignored)."""
ROOM_MARGIN_M = 0.25
"""Margin around a room's descendants when the room has no valid bounding box."""


def spark() -> Any:
    """The ``spark_dsg`` module (read here, written by ``io.dsg_writer``), or one clear error when the
    ``[dsg]`` extra is not installed."""
    try:
        import spark_dsg
    except ImportError:
        raise BeliefSceneError("Spark-DSG graphs need spark_dsg: pip install 'beliefscene[dsg]'") from None
    return spark_dsg


def _node_id(symbol: Any) -> str:
    """``NodeSymbol('R', 3)`` -> ``"R3"``."""
    return f"{symbol.category}{symbol.category_id}"


def _vec3(values: Any) -> Vec3:
    return (float(values[0]), float(values[1]), float(values[2]))


def labelspace_key(graph: Any, layer: str) -> str | int:
    """Where a layer's labelspace is stored: under the layer's name, or under its numeric id when only that
    one holds labels (Hydra calls ``set_labelspace(labels, 2)``); the name when neither does."""
    if graph.get_labelspace(layer).labels_to_names:
        return layer
    try:
        number = int(graph.get_layer(layer).id)
    except (IndexError, KeyError, RuntimeError, ValueError):
        return layer
    return number if graph.get_labelspace(number).labels_to_names else layer


def labelspace_names(graph: Any, layer: str) -> dict[int, str]:
    """A layer's labelspace, label -> name, by its name or its numeric id (``labelspace_key``; read once per
    graph, not once per node)."""
    space = graph.get_labelspace(labelspace_key(graph, layer))
    return {int(label): str(name) for label, name in space.labels_to_names.items()}


def _category(names: dict[int, str], attrs: Any) -> str | None:
    """The labelspace name (``names``: ``labelspace_names``) of a node's ``semantic_label`` (None when unset or
    unknown)."""
    if attrs.semantic_label == attrs.NO_SEMANTIC_LABEL:
        return None
    return names.get(int(attrs.semantic_label)) or None


def _box_and_yaw(box: Any) -> tuple[Vec3 | None, float]:
    """Full size ``(dx, dy, dz)`` in the box frame and yaw (rad) of a bounding box; ``(None, 0)`` if invalid."""
    if not box.is_valid():
        return None, 0.0
    dx, dy, dz = _vec3(box.dimensions)
    rotation = box.world_R_center
    yaw, dx, dy = canonical_yaw(math.atan2(float(rotation[1][0]), float(rotation[0][0])), dx, dy)
    return (dx, dy, dz), yaw


def _room_of(graph: Any, node: Any, rooms_key: Any, depth: int = 4) -> int | None:
    """The id (int) of the nearest ancestor of ``node`` in the ROOMS layer, following parent edges."""
    current = node
    for _ in range(depth):
        parent = current.get_parent()
        if parent is None:
            return None
        current = graph.get_node(parent)
        if current.layer == rooms_key:
            return int(parent)
    return None


def _descendant_box(graph: Any, node: Any, depth: int = 3) -> Bounds | None:
    """The box around a node's descendants (positions and valid bounding boxes), grown by the margin."""
    points: list[Vec3] = []
    frontier = [node]
    for _ in range(depth):
        children = [graph.get_node(c) for n in frontier for c in n.children()]
        for child in children:
            box = child.attributes.bounding_box
            points.extend([_vec3(box.min), _vec3(box.max)] if box.is_valid() else [_vec3(child.attributes.position)])
        frontier = children
    if not points:
        return None
    lo = tuple(min(p[k] for p in points) - ROOM_MARGIN_M for k in range(3))
    hi = tuple(max(p[k] for p in points) + ROOM_MARGIN_M for k in range(3))
    return Bounds((lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2]))


def _layer(graph: Any, name: str, path: str | Path, issues: Issues) -> Any:
    """The layer ``name`` of ``graph``, or None (a warning: read as an empty layer) when the graph lacks it."""
    if graph.has_layer(name):
        return graph.get_layer(name)
    issues.report("missing layer", f"the graph has no {name} layer; read as an empty one", path)
    return None


def _check_size(rooms: Any, objects: Any, path: str | Path) -> None:
    """Refuse a graph past the scene limits (``MAX_ROOMS``; ``MAX_OBJECTS_PER_ROOM`` per room) before any
    work; ``rooms`` and ``objects`` are layers or None."""
    num_rooms = rooms.num_nodes() if rooms is not None else 0
    num_objects = objects.num_nodes() if objects is not None else 0
    if num_rooms > MAX_ROOMS:
        raise BeliefSceneError(f"{num_rooms} rooms: more than the limit of {MAX_ROOMS} per building", path)
    if num_objects > MAX_OBJECTS_PER_ROOM * max(1, num_rooms):
        limit = f"{MAX_OBJECTS_PER_ROOM} per room"
        raise BeliefSceneError(f"{num_objects} objects in {num_rooms} rooms: more than the limit of {limit}", path)


def _rooms(graph: Any, layer: Any, spark: Any, path: str | Path, issues: Issues) -> dict[int, Room]:
    rooms: dict[int, Room] = {}
    if layer is None:
        return rooms
    names = labelspace_names(graph, spark.DsgLayers.ROOMS)
    for node in layer.nodes:
        attrs = node.attributes
        box = attrs.bounding_box
        bounds = Bounds(_vec3(box.min), _vec3(box.max)) if box.is_valid() else _descendant_box(graph, node)
        if bounds is None:
            issues.report("room without extent", "room has no bounding box and no descendants", path,
                          f"room {_node_id(node.id)}")  # fmt: skip
            continue
        raw_type = bounded_label(attrs.name or _category(names, attrs) or "")
        room_type = map_room_type(raw_type) or map_room_type(bounded_label(_category(names, attrs) or ""))
        level, polygon = _written_by_us(attrs)
        rooms[int(node.id.value)] = Room(_node_id(node.id), bounds, room_type, level, polygon=polygon)
    return rooms


def _written_by_us(attrs: Any) -> tuple[int, tuple[tuple[float, float], ...] | None]:
    """(level, floor polygon) of a room node from its ``metadata["beliefscene"]`` (``scene_to_dsg`` writes
    them); (0, None) where absent or not well formed (the metadata is the sender's, not trusted)."""
    try:
        entry = attrs.metadata.get().get(METADATA_KEY, {})
    except (RuntimeError, ValueError, AttributeError):
        return 0, None
    entry = entry if isinstance(entry, dict) else {}
    level = entry.get("level", 0)
    level = level if isinstance(level, int) and not isinstance(level, bool) and abs(level) < 1000 else 0
    points = entry.get("polygon")
    if not isinstance(points, list) or not 3 <= len(points) <= MAX_POLYGON_POINTS:
        return level, None
    try:
        polygon = tuple((float(x), float(y)) for x, y in points)
    except (TypeError, ValueError):
        return level, None
    return level, polygon if all(math.isfinite(v) for xy in polygon for v in xy) else None


def _object(names: dict[int, str], node: Any) -> ObjectNode:
    attrs = node.attributes
    raw = bounded_label(_category(names, attrs) or attrs.name or f"class {attrs.semantic_label}")
    size, yaw = _box_and_yaw(attrs.bounding_box)
    return ObjectNode(_node_id(node.id), map_label(raw) or raw, _vec3(attrs.position), size, yaw, raw_label=raw)


def from_dsg(graph: Any, name: str = "dsg", path: str | Path = "<dsg>", issues: Issues | None = None) -> SceneGraph:
    """Convert an in-memory ``spark_dsg.DynamicSceneGraph`` into a validated SceneGraph (``source="dsg"``)."""
    spark_dsg = spark()  # ``path`` stays as given: a live source such as tcp://HOST:PORT is no file path
    issues = issues if issues is not None else Issues()
    if graph.num_nodes() == 0:
        raise BeliefSceneError("empty building: the scene graph has no nodes", path)
    room_layer = _layer(graph, spark_dsg.DsgLayers.ROOMS, path, issues)
    object_layer = _layer(graph, spark_dsg.DsgLayers.OBJECTS, path, issues)
    _check_size(room_layer, object_layer, path)
    rooms = _rooms(graph, room_layer, spark_dsg, path, issues)
    rooms_key = room_layer.key if room_layer is not None else None
    objects: dict[int, list[ObjectNode]] = {key: [] for key in rooms}
    names = labelspace_names(graph, spark_dsg.DsgLayers.OBJECTS) if object_layer is not None else {}
    if (
        not names
        and object_layer is not None
        and any(n.attributes.semantic_label != n.attributes.NO_SEMANTIC_LABEL for n in object_layer.nodes)
    ):
        issues.report("no labelspace", "objects carry semantic labels but the graph has no OBJECTS labelspace (by "
                      "name or by layer id); their names are used", path, "labelspace")  # fmt: skip
    for node in object_layer.nodes if object_layer is not None else ():
        if getattr(node.attributes, "is_predicted", False):  # a belief (e.g. beliefscene's own), not an observation
            continue
        obj = _object(names, node)
        room = _room_of(graph, node, rooms_key)
        if room not in rooms:
            room = next((k for k, r in rooms.items() if r.bounds.contains_xy(obj.position[0], obj.position[1])), None)
        if room is None:
            issues.report("object without room", "object has no room ancestor and lies in no room", path,
                          f"object {obj.id}")  # fmt: skip
            continue
        objects[room].append(obj)
    room_list = [replace(r, objects=tuple(objects[k])) for k, r in rooms.items()]
    ids = {key: room.id for key, room in rooms.items()}
    layer_edges = room_layer.edges if room_layer is not None else ()
    edges = tuple((ids[e.source], ids[e.target]) for e in layer_edges if e.source in ids and e.target in ids)
    scene = SceneGraph(name, tuple(room_list), source="dsg", edges=edges or adjacency_edges(room_list),
                       meta={"path": str(path)})  # fmt: skip
    return validate_scene(scene, path, issues)


def decode_error(error: Exception) -> str:
    """One line on why spark_dsg could not decode a graph (``error``: anything its decoder raised)."""
    if isinstance(error, MemoryError):
        return "it declares more data than it holds (out of memory while decoding)"
    return one_line(f"{type(error).__name__}: {str(error).strip() or 'no details'}")


BINARY_HEADER = b"\xdd\x09\x00\x00\x00SPARK_DSG"
"""How a Spark-DSG binary file (spark_dsg >= 1.0.4) starts: the string ``SPARK_DSG``, msgpack-encoded."""


def content_problem(data: bytes, json_file: bool) -> str | None:
    """What is wrong with a file's bytes as a Spark-DSG graph, judged before the decoder sees them (None:
    nothing seen): a JSON file that is not a JSON object, a binary file that holds text."""
    if json_file:
        start = data.lstrip()[:1]
        return None if start == b"{" else "not a Spark-DSG JSON graph: the file does not hold a JSON object"
    if data.startswith(BINARY_HEADER):
        return None
    head = data[:512]
    if not head:
        return "empty file: not a Spark-DSG graph"
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError as error:
        if error.start < len(head) - 3:  # not a character cut at the end: binary without the header, perhaps
            return None  # an older spark_dsg file, left to the decoder
        text = head[: error.start].decode("utf-8")
    if all(c.isprintable() or c.isspace() for c in text):
        return "not a Spark-DSG binary graph: the file holds text (a .sparkdsg file starts with the SPARK_DSG header)"
    return None


def load_graph(path: str | Path) -> Any:
    """Read a Spark-DSG file (``.json`` or ``.sparkdsg``) with spark_dsg, after ``io.dsg_guard``'s checks;
    every failure is one clear error naming the file."""
    spark_dsg = spark()
    path = Path(path)
    data = read_input_bytes(path, "Spark-DSG")
    check_json_depth(data, path)
    if problem := content_problem(data, path.suffix.lower() == ".json"):
        raise BeliefSceneError(problem, path)
    try:
        with bounded_memory(len(data)):
            return spark_dsg.DynamicSceneGraph.load(str(path))
    except Exception as error:  # the C++ decoder raises ValueError, IndexError, RuntimeError, MemoryError, ...
        raise BeliefSceneError(f"not a readable Spark-DSG scene graph ({decode_error(error)})", path) from None


def load_dsg(path: str | Path, issues: Issues | None = None) -> SceneGraph:
    """Load a Spark-DSG file (``.json`` or ``.sparkdsg``, as written by Hydra) as a SceneGraph."""
    return from_dsg(load_graph(path), Path(path).stem, path, issues)
