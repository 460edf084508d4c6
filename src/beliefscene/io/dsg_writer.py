"""Belief Scene Graphs as ``spark_dsg.DynamicSceneGraph`` (Hydra's graphs). Needs the ``[dsg]`` extra.

``add_predictions`` adds one OBJECTS-layer node per placed blind node of a completed scene to a
graph, leaving every node, edge, attribute, layer, mesh and metadata entry of the graph as it was,
with three documented exceptions (and an OBJECTS layer added to a graph without one): the OBJECTS
labelspace gains the classes it lacks, the graph's
metadata gains the key ``"beliefscene"``, and predicted nodes of an earlier run of beliefscene (ours:
symbol ``PREDICTED_SYMBOL``, ``is_predicted``, metadata ``"beliefscene"``) are replaced. ``scene_to_dsg``
builds a graph from a scene (``beliefscene convert scene.json --out graph.sparkdsg``). Node ids,
attributes and metadata keys: ``docs/dsg.md``.
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.classes import CLASS_SIZE_M, DEFAULT_SIZE_M
from beliefscene.core.completion import Maps
from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.files import atomic_write_bytes
from beliefscene.core.labels import map_label
from beliefscene.core.scene import BlindNode, Bounds, Room, SceneGraph, Vec3
from beliefscene.io.dsg import METADATA_KEY, labelspace_key, labelspace_names, spark
from beliefscene.io.kinds import DSG_SUFFIX

PREDICTED_SYMBOL = "Z"
"""Node symbol category of predicted objects (``Z0``, ``Z1``, ...). Hydra uses ``O`` for objects, ``p`` /
``P`` / ``Q`` / ``S`` for places, ``R`` rooms, ``B`` buildings, lower-case robot prefixes for agents;
an id already taken in the input graph is skipped, so a predicted node never replaces one of its nodes."""
FORMAT = "beliefscene.dsg/1"
"""``metadata["beliefscene"]["format"]`` of a graph written by beliefscene."""
MAP_DECIMALS = 5
"""Heatmap values in node metadata are rounded to this many decimals."""


def symbol_name(symbol: Any) -> str:
    """``NodeSymbol('R', 3)`` -> ``"R3"`` (the room ids of scenes read from a graph)."""
    return f"{symbol.category}{symbol.category_id}"


def is_ours(node: Any) -> bool:
    """Whether a node is a predicted object written by beliefscene."""
    attrs = node.attributes
    return (
        node.id.category == PREDICTED_SYMBOL
        and bool(getattr(attrs, "is_predicted", False))
        and METADATA_KEY in attrs.metadata.get()
    )


def _vec(values: Sequence[float]) -> NDArray[np.float64]:
    return np.asarray([float(v) for v in values], dtype=np.float64)


def _box(spark_dsg: Any, size: Vec3, centre: Vec3, yaw: float = 0.0) -> Any:
    dims, middle = np.asarray(size, np.float32), np.asarray(centre, np.float32)
    return spark_dsg.BoundingBox(dims, middle, float(yaw)) if yaw else spark_dsg.BoundingBox(dims, middle)


def _centre(bounds: Bounds) -> Vec3:
    lo, hi = bounds.min, bounds.max
    return ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2)


def _bounds_dict(bounds: Bounds) -> dict[str, list[float]]:
    return {"min": [round(v, 4) for v in bounds.min], "max": [round(v, 4) for v in bounds.max]}


def label_ids(graph: Any, classes: Sequence[str]) -> dict[str, int]:
    """The OBJECTS-layer semantic label of each class: the lowest label whose category is the class
    or maps to it through the synonym table (``fridge`` -> refrigerator); a class with none gets a new
    label (one past the largest) and the graph's labelspace is updated with it, where the graph keeps it
    (``dsg.labelspace_key``)."""
    spark_dsg = spark()
    key = labelspace_key(graph, spark_dsg.DsgLayers.OBJECTS)  # the layer's name, or its id as Hydra sets it
    names = labelspace_names(graph, spark_dsg.DsgLayers.OBJECTS)
    found: dict[str, int] = {}
    for label in sorted(names):
        for name in (names[label], map_label(names[label])):
            if name is not None and name in classes and name not in found:
                found[name] = label
    missing = [name for name in dict.fromkeys(classes) if name not in found]
    if missing:
        start = max(names, default=-1) + 1
        for offset, name in enumerate(missing):
            found[name] = start + offset
            names[start + offset] = name
        graph.set_labelspace(spark_dsg.Labelspace(names), key)
    return found


def room_symbols(graph: Any) -> dict[str, Any]:
    """Scene room id -> ROOMS-layer node symbol (the ids ``sources.dsg.from_dsg`` gives rooms)."""
    spark_dsg = spark()
    return {symbol_name(node.id): node.id for node in graph.get_layer(spark_dsg.DsgLayers.ROOMS).nodes}


def remove_predictions(graph: Any) -> int:
    """Remove the predicted nodes an earlier run of beliefscene added (and their edges); their number."""
    spark_dsg = spark()
    if not graph.has_layer(spark_dsg.DsgLayers.OBJECTS):
        return 0
    ours = [node.id for node in graph.get_layer(spark_dsg.DsgLayers.OBJECTS).nodes if is_ours(node)]
    for symbol in ours:
        graph.remove_node(symbol)
    return len(ours)


def rounded(values: NDArray[np.floating], decimals: int = MAP_DECIMALS) -> NDArray[np.float64]:
    """``round(v, decimals)`` of every value (Python's correctly rounded decimal rounding), vectorised.

    ``rint(v * 10**decimals) / 10**decimals`` is the same number except where ``v * 10**decimals`` lies
    within 1e-6 of a half-integer (the product's rounding could flip the tie) or is large or not finite:
    those few values are rounded by ``round`` itself."""
    x = np.asarray(values, np.float64)
    scale = 10.0**decimals
    scaled = x * scale
    out = np.rint(scaled) / scale
    unsure = ~(np.abs(scaled) < 2.0**20) | ~(np.abs(scaled - np.floor(scaled) - 0.5) > 1e-6)
    if unsure.any():
        out[unsure] = [round(v, decimals) for v in x[unsure].tolist()]
    return out


def _map(values: NDArray[np.floating]) -> list[list[float]]:
    out: list[list[float]] = rounded(values).tolist()
    return out


def _node_metadata(blind: BlindNode, room: Room, index: int, maps: Maps | None, instance: int) -> dict[str, Any]:
    data: dict[str, Any] = {"class": blind.label, "room": room.id, "instance": instance,
                            "room_bounds": _bounds_dict(room.bounds)}  # fmt: skip
    if blind.probability is not None:
        data["expected_probability"] = round(float(blind.probability), 4)
    if blind.cell is not None:
        data["cell"] = list(blind.cell)
    data["candidates"] = [
        {"position": [round(v, 4) for v in c.position], "cell": list(c.cell), "probability": round(c.probability, 6)}
        for c in blind.candidates
    ]
    if maps is not None and blind.label in maps.classes:
        k = maps.classes.index(blind.label)
        data["grid"] = int(maps.occupancy.shape[-1])
        data["occupancy"] = _map(maps.occupancy[index, k])
        if maps.search is not None:
            data["search"] = _map(maps.search[index, k])
    return data


PRESENCE_DECIMALS = 3
"""Presence probabilities in the graph's metadata are rounded to this many decimals."""


def presence_entry(completed: SceneGraph, maps: Maps, rooms: Mapping[str, Any]) -> dict[str, dict[str, float]]:
    """``{room symbol: {class: P(an unseen one is in the room)}}`` of the graph's rooms, the classes whose
    rounded probability is above 0 (``metadata["beliefscene"]["presence"]``, ``docs/dsg.md``)."""
    assert maps.presence is not None
    out: dict[str, dict[str, float]] = {}
    for room, row in zip(completed.rooms, np.asarray(maps.presence, np.float64), strict=True):
        if room.id in rooms:
            values = {c: round(float(p), PRESENCE_DECIMALS) for c, p in zip(maps.classes, row, strict=True)}
            out[symbol_name(rooms[room.id])] = {c: p for c, p in values.items() if p > 0}
    return out


def add_predictions(
    graph: Any, completed: SceneGraph, maps: Maps | None = None, rooms: Mapping[str, Any] | None = None
) -> list[Any]:
    """Add one OBJECTS-layer node per placed blind node of ``completed`` to ``graph`` (in place) and
    return their symbols. ``rooms`` maps scene room ids to the graph's room symbols (default: the
    ROOMS layer's, named as ``from_dsg`` names them); a room missing from the graph gets no nodes.

    Each node: symbol ``Z<n>``, ``is_predicted = True``, ``name`` = the class, ``semantic_label`` from
    the OBJECTS labelspace, ``position``, a ``bounding_box`` of the box it was placed as (its ``size`` and
    ``yaw``; a node without one: the class's typical size ``CLASS_SIZE_M``, axis-aligned), a parent edge from
    its room, and ``metadata["beliefscene"]`` (``docs/dsg.md``)."""
    spark_dsg = spark()
    remove_predictions(graph)
    rooms = room_symbols(graph) if rooms is None else rooms
    placed = [(i, room, blind) for i, room in enumerate(completed.rooms) for blind in room.blind
              if blind.position is not None and room.id in rooms]  # fmt: skip
    if placed and not graph.has_layer(spark_dsg.DsgLayers.OBJECTS):  # a graph read without one: add it
        layer = spark_dsg.DynamicSceneGraph().get_layer_key(spark_dsg.DsgLayers.OBJECTS).layer
        graph.add_layer(layer, 0, spark_dsg.DsgLayers.OBJECTS)
    labels = label_ids(graph, sorted({blind.label for _, _, blind in placed}))
    symbols: list[Any] = []
    next_id = 0
    counts: dict[tuple[str, str], int] = {}
    for index, room, blind in placed:
        while graph.has_node(spark_dsg.NodeSymbol(PREDICTED_SYMBOL, next_id)):
            next_id += 1
        symbol = spark_dsg.NodeSymbol(PREDICTED_SYMBOL, next_id)
        next_id += 1
        position = blind.position
        assert position is not None
        instance = counts[(room.id, blind.label)] = counts.get((room.id, blind.label), -1) + 1
        attrs = spark_dsg.ObjectNodeAttributes()
        attrs.name = blind.label
        attrs.semantic_label = labels[blind.label]
        attrs.position = _vec(position)
        size = blind.size or CLASS_SIZE_M.get(blind.label, DEFAULT_SIZE_M)  # the placed box, else the typical one
        attrs.bounding_box = _box(spark_dsg, size, position, blind.yaw)
        attrs.is_predicted = True
        attrs.metadata.set({METADATA_KEY: _node_metadata(blind, room, index, maps, instance)})
        graph.add_node(spark_dsg.DsgLayers.OBJECTS, symbol, attrs)
        graph.insert_edge(rooms[room.id], symbol)
        symbols.append(symbol)
    unplaced = {room.id: [{"label": b.label, "count": b.count} for b in room.blind if b.position is None]
                for room in completed.rooms}  # fmt: skip
    summary: dict[str, Any] = {
        "format": FORMAT,
        "symbol": PREDICTED_SYMBOL,
        "predicted": [symbol_name(s) for s in symbols],
        "unplaced": {room: blinds for room, blinds in unplaced.items() if blinds},
    }
    if maps is not None:
        summary["grid"] = int(maps.occupancy.shape[-1])
        summary["classes"] = list(maps.classes)
        if maps.presence is not None:
            summary["presence"] = presence_entry(completed, maps, rooms)
    graph.metadata.add({METADATA_KEY: summary})
    return symbols


def scene_to_dsg(scene: SceneGraph) -> tuple[Any, dict[str, Any]]:
    """A new graph of a scene and the symbol of each room id: a building node ``B0``, rooms ``R<i>`` (``name``
    = room type, box = bounds, ``metadata["beliefscene"]``: the scene's ``id``, ``level`` and ``polygon``
    when the room has one), objects ``O<j>`` with a parent edge
    from their room (``name`` = label, ``semantic_label`` in an OBJECTS labelspace of their labels, box
    from size and yaw when known), room-room edges. Blind nodes are not included (``add_predictions``)."""
    spark_dsg = spark()
    layers, symbol = spark_dsg.DsgLayers, spark_dsg.NodeSymbol
    graph = spark_dsg.DynamicSceneGraph()
    labels: dict[str, int] = {}
    for room in scene.rooms:
        for obj in room.objects:
            labels.setdefault(obj.raw_label or obj.label, len(labels))
    graph.set_labelspace(spark_dsg.Labelspace({i: name for name, i in labels.items()}), layers.OBJECTS)
    rooms: dict[str, Any] = {}
    object_index = 0
    for i, room in enumerate(scene.rooms):
        attrs = spark_dsg.RoomNodeAttributes()
        attrs.name = room.type or ""
        centre = _centre(room.bounds)
        attrs.position = _vec(centre)
        attrs.bounding_box = _box(spark_dsg, room.bounds.size, centre)
        entry: dict[str, Any] = {"id": room.id, "level": room.level}
        if room.polygon is not None:
            entry["polygon"] = [[round(x, 4), round(y, 4)] for x, y in room.polygon]
        attrs.metadata.set({METADATA_KEY: entry})
        rooms[room.id] = symbol("R", i)
        graph.add_node(layers.ROOMS, rooms[room.id], attrs)
        for obj in room.objects:
            o = spark_dsg.ObjectNodeAttributes()
            o.name = obj.raw_label or obj.label
            o.semantic_label = labels[obj.raw_label or obj.label]
            o.position = _vec(obj.position)
            if obj.size is not None and all(math.isfinite(v) and v > 0 for v in obj.size):
                o.bounding_box = _box(spark_dsg, obj.size, obj.position, obj.yaw)
            o.metadata.set({METADATA_KEY: {"id": obj.id}})
            graph.add_node(layers.OBJECTS, symbol("O", object_index), o)
            graph.insert_edge(rooms[room.id], symbol("O", object_index))
            object_index += 1
    for a, b in scene.edges:
        if a in rooms and b in rooms:
            graph.insert_edge(rooms[a], rooms[b])
    _add_building(graph, scene, rooms)
    return graph, rooms


def _add_building(graph: Any, scene: SceneGraph, rooms: Mapping[str, Any]) -> None:
    """The BUILDINGS-layer node ``B0`` Hydra's graphs have: ``name`` = the scene's id, at the centre of the
    rooms' boxes, the parent of every room."""
    spark_dsg = spark()
    attrs = spark_dsg.SemanticNodeAttributes()
    attrs.name = scene.id
    if scene.rooms:
        low = np.min([r.bounds.min for r in scene.rooms], axis=0)
        high = np.max([r.bounds.max for r in scene.rooms], axis=0)
        attrs.position = (low + high) / 2
    building = spark_dsg.NodeSymbol("B", 0)
    graph.add_node(spark_dsg.DsgLayers.BUILDINGS, building, attrs)
    for room in rooms.values():
        graph.insert_edge(building, room)


def dsg_bytes(graph: Any, suffix: str = DSG_SUFFIX) -> bytes:
    """The file ``graph.save`` writes for ``suffix`` (``.sparkdsg`` binary or ``.json``), mesh included."""
    with tempfile.TemporaryDirectory(prefix="beliefscene-dsg-") as folder:
        path = Path(folder) / f"graph{suffix}"
        graph.save(str(path), include_mesh=True)
        return path.read_bytes()


def save_dsg(graph: Any, path: str | Path) -> Path:
    """Write a graph atomically as ``.sparkdsg`` (binary) or ``.json`` (Spark-DSG JSON), by suffix."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (DSG_SUFFIX, ".json"):
        raise BeliefSceneError(f"a Spark-DSG graph is written as .sparkdsg or .json, not {suffix or 'no suffix'}",
                               path)  # fmt: skip
    return atomic_write_bytes(path, dsg_bytes(graph, suffix))


def predicted_nodes(graph: Any) -> list[dict[str, Any]]:
    """The predicted objects of a completed graph as plain dicts: ``id`` (``"Z0"``), ``label``, ``room``
    (the parent's id), ``position``, ``size`` and ``metadata`` (the node's ``"beliefscene"`` entry)."""
    spark_dsg = spark()
    nodes = []
    for node in graph.get_layer(spark_dsg.DsgLayers.OBJECTS).nodes:
        if not is_ours(node):
            continue
        attrs = node.attributes
        parent = node.get_parent()
        nodes.append({
            "id": symbol_name(node.id),
            "label": attrs.name,
            "room": symbol_name(spark_dsg.NodeSymbol(parent)) if parent is not None else None,
            "position": [float(v) for v in attrs.position],
            "size": [float(v) for v in attrs.bounding_box.dimensions],
            "metadata": json.loads(json.dumps(dict(attrs.metadata.get()).get(METADATA_KEY, {}))),
        })  # fmt: skip
    return nodes
