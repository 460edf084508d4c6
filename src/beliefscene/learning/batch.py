"""Graph conversion: building samples -> PyTorch Geometric graphs, and back.

Node layout of one building graph: its R rooms (nodes 0..R-1, the nodes of interest) followed by
one building node (node R). Edges, all in both directions: every room <-> the building node (the
descendant edges of the scene graph, so every pair of rooms is two hops apart and a room can use the
style of the other rooms), plus room <-> room adjacency where the source has it. GCNConv adds
self-loops. Node features ``x`` are ``[R + 1, C*S*S + C]``: the input heatmaps ``L''`` flattened,
then the counts ``O``; the building node gets the mean of its rooms' features. Targets ``y`` are
``L`` flattened ``[R + 1, C*S*S]`` (zero for the building node, masked by ``room_mask``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch
from numpy.typing import NDArray

from beliefscene.core.heatmaps import scene_footprints
from beliefscene.core.labels import CLASS_INDEX, CLASSES
from beliefscene.core.scene import BlindNode, Bounds, Room, SceneGraph
from beliefscene.data.dataset import HeatmapDataset

if TYPE_CHECKING:
    from torch_geometric.data import Data

COUNT_SCALE = 4.0
"""Counts enter the network as O / COUNT_SCALE (a room rarely has more than 4 objects of a class)."""


@dataclass(frozen=True)
class GraphBatch:
    """Several building samples as one disjoint graph (what PyG's ``Batch`` holds), plus evaluation data.

    ``inputs``/``targets`` are ``[rooms, C, S, S]`` over the batch's rooms; ``hidden_*`` describe the
    hidden objects (room index within the batch, class, footprint ``[h, S, S]``).
    """

    inputs: torch.Tensor
    counts: torch.Tensor  # [rooms, C] all objects O (observed + blind)
    observed: torch.Tensor  # [rooms, C] observed objects only (so counts - observed = blind nodes)
    room_size: torch.Tensor  # [rooms, 2] XY extent in metres
    targets: torch.Tensor
    edge_index: torch.Tensor  # [2, E] over rooms + building nodes
    room_building: torch.Tensor  # [rooms] which graph of the batch
    num_graphs: int
    hidden_room: NDArray[np.int64]
    hidden_class: NDArray[np.int64]
    hidden_masks: NDArray[np.bool_]
    room_global: NDArray[np.int64]  # dataset room index of each batch room

    @property
    def num_rooms(self) -> int:
        return int(self.inputs.shape[0])

    def node_features(self, extra: Sequence[torch.Tensor] = ()) -> torch.Tensor:
        """``[rooms + graphs, C*S*S + C + E]``: per room the flattened maps, the counts and the
        ``extra`` features ``[rooms, *]`` (E columns in all), then one building node per graph (the
        mean of its rooms). Written into one buffer: no intermediate copies of the 9 000 columns."""
        columns = [self.inputs.flatten(1), self.counts / COUNT_SCALE, *extra]
        rooms, width = self.num_rooms, sum(column.shape[1] for column in columns)
        nodes = torch.empty(rooms + self.num_graphs, width, dtype=self.inputs.dtype, device=self.inputs.device)
        start = 0
        for column in columns:  # slice assignments: one copy each, and autograd follows them
            stop = start + column.shape[1]
            nodes[:rooms, start:stop] = column
            nodes[rooms:, start:stop] = building_means(column, self.room_building, self.num_graphs)
            start = stop
        return nodes


def building_means(rooms: torch.Tensor, room_building: torch.Tensor, num_graphs: int) -> torch.Tensor:
    """``[graphs, D]``: per graph the mean of its rooms' features ``[rooms, D]`` (the one rule for
    building-node features; a graph without rooms gets zeros)."""
    sums = torch.zeros(num_graphs, rooms.shape[1], dtype=rooms.dtype, device=rooms.device)
    sums.index_add_(0, room_building, rooms)
    sizes = torch.bincount(room_building, minlength=num_graphs).clamp(min=1).unsqueeze(1)
    return sums / sizes


def _edges(num_rooms: int, room_building: NDArray[np.int64], adjacency: NDArray[np.int64]) -> torch.Tensor:
    building_node = num_rooms + room_building
    rooms = np.arange(num_rooms)
    src = np.concatenate([rooms, building_node, adjacency[:, 0], adjacency[:, 1]])
    dst = np.concatenate([building_node, rooms, adjacency[:, 1], adjacency[:, 0]])
    return torch.from_numpy(np.stack([src, dst]).astype(np.int64))


class BatchBuilder:
    """Materialises building samples of a dataset into ``GraphBatch`` objects, vectorised."""

    def __init__(self, dataset: HeatmapDataset):
        a = dataset.arrays
        self.dataset = dataset
        self.grid = dataset.grid
        self.num_classes = len(dataset.classes)
        self.room_start = a["building_room_start"]
        self.object_start = a["room_object_start"]
        self.gt_start = np.searchsorted(a["gt_room"], np.arange(self.room_start[-1] + 1))
        edges = a["edges"]
        self.edges = edges[np.argsort(edges[:, 0], kind="stable")] if len(edges) else edges.reshape(0, 2)
        self.edge_start = np.searchsorted(self.edges[:, 0], np.arange(self.room_start[-1] + 1))
        self.footprints = torch.from_numpy(
            np.unpackbits(a["object_footprint"], axis=1, count=self.grid * self.grid).astype(np.float32)
        )

    def build(self, samples: NDArray[np.int64] | list[int]) -> GraphBatch:
        """The ``GraphBatch`` of the given sample indices (a building may appear several times)."""
        a = self.dataset.arrays
        s, c = self.grid, self.num_classes
        samples = np.asarray(samples, np.int64)
        buildings = a["sample_building"][samples].astype(np.int64)
        first, last = self.room_start[buildings], self.room_start[buildings + 1]
        rooms, room_building = _ranges(first, last)
        batch_first = np.concatenate([[0], np.cumsum(last - first)[:-1]])
        objects, object_room = _ranges(self.object_start[rooms], self.object_start[rooms + 1])
        hidden_ids, hidden_graph = _ranges(a["sample_hidden_start"][samples], a["sample_hidden_start"][samples + 1])
        total = len(a["object_class"]) + 1
        hidden_key = hidden_graph * total + a["sample_hidden"][hidden_ids]
        hidden = np.isin(room_building[object_room] * total + objects, hidden_key)
        classes = a["object_class"][objects].astype(np.int64)
        visible = ~hidden
        inputs = torch.zeros(len(rooms) * c, s * s)
        key = torch.from_numpy(object_room[visible] * c + classes[visible])
        inputs.index_add_(0, key, self.footprints[torch.from_numpy(objects[visible])])
        inputs = inputs.clamp_(max=1.0).view(len(rooms), c, s, s)
        targets = torch.zeros(len(rooms) * c, s, s)
        gt_rows, gt_room_local = _ranges(self.gt_start[rooms], self.gt_start[rooms + 1])
        if len(gt_rows):
            gt_key = torch.from_numpy(gt_room_local * c + a["gt_class"][gt_rows].astype(np.int64))
            targets[gt_key] = torch.from_numpy(a["gt_values"][gt_rows].astype(np.float32) / 255.0)
        edge_rows, edge_graph = _ranges(self.edge_start[first], self.edge_start[last])
        adjacency = self.edges[edge_rows].astype(np.int64) + (batch_first - first)[edge_graph, None]
        observed = np.zeros((len(rooms), c), np.float32)
        np.add.at(observed, (object_room[visible], classes[visible]), 1.0)
        bounds = a["room_bounds"][rooms]
        return GraphBatch(
            inputs=inputs,
            counts=torch.from_numpy(a["room_counts"][rooms].astype(np.float32)),
            observed=torch.from_numpy(observed),
            room_size=torch.from_numpy((bounds[:, 3:5] - bounds[:, 0:2]).astype(np.float32)),
            targets=targets.view(len(rooms), c, s, s),
            edge_index=_edges(len(rooms), room_building, adjacency),
            room_building=torch.from_numpy(room_building),
            num_graphs=len(buildings),
            hidden_room=object_room[hidden],
            hidden_class=classes[hidden],
            hidden_masks=self.footprints[torch.from_numpy(objects[hidden])].numpy().astype(bool).reshape(-1, s, s),
            room_global=rooms,
        )


def _ranges(starts: NDArray[np.int64], ends: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Concatenated ``arange(start, end)`` for each pair, and for each element the index of its pair."""
    lengths = (ends - starts).astype(np.int64)
    owner = np.repeat(np.arange(len(lengths)), lengths)
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    return np.arange(int(lengths.sum())) - offsets[owner] + starts[owner], owner


def to_data(batch: GraphBatch) -> Data:
    """A PyG ``Data`` (one building sample, or a disjoint batch) with ``x``, ``edge_index``, ``y``, ``room_mask``."""
    from torch_geometric.data import Data  # PyG's package import takes about 1.7 s: only for this export

    x = batch.node_features()
    num_nodes = x.shape[0]
    y = torch.zeros(num_nodes, batch.targets[0].numel())
    y[: batch.num_rooms] = batch.targets.flatten(1)
    room_mask = torch.zeros(num_nodes, dtype=torch.bool)
    room_mask[: batch.num_rooms] = True
    return Data(x=x, edge_index=batch.edge_index, y=y, room_mask=room_mask, num_nodes=num_nodes)


def sample_to_data(dataset: HeatmapDataset, sample: int) -> Data:
    """One building sample of a dataset as a PyG ``Data``."""
    return to_data(BatchBuilder(dataset).build([sample]))


# ----------------------------------------------------------------------------- scene graphs


def scene_to_batch(scene: SceneGraph, grid: int) -> GraphBatch:
    """A (Belief) Scene Graph as a one-graph batch: observed objects -> ``L''``, observed + blind -> ``O``."""
    c = len(CLASSES)
    inputs = np.zeros((len(scene.rooms), c, grid, grid), np.float32)
    counts = np.zeros((len(scene.rooms), c), np.float32)
    observed = np.zeros((len(scene.rooms), c), np.float32)
    room_index, classes, masks = scene_footprints(scene.rooms, grid)  # every room's objects in one call
    if len(classes):
        np.maximum.at(inputs, (room_index, classes), masks.astype(np.float32))
    observed[:] = np.bincount(room_index * c + classes, minlength=len(scene.rooms) * c).reshape(-1, c)
    counts[:] = observed
    for r, room in enumerate(scene.rooms):
        for blind in room.blind:
            label = blind.class_name
            if label is not None:
                counts[r, CLASS_INDEX[label]] += blind.count
    index = {room.id: i for i, room in enumerate(scene.rooms)}
    adjacency = np.array([(index[a], index[b]) for a, b in scene.edges], np.int64).reshape(-1, 2)
    room_building = np.zeros(len(scene.rooms), np.int64)
    sizes = [[room.bounds.size[0], room.bounds.size[1]] for room in scene.rooms]
    return GraphBatch(
        inputs=torch.from_numpy(inputs),
        counts=torch.from_numpy(counts),
        observed=torch.from_numpy(observed),
        room_size=torch.tensor(sizes, dtype=torch.float32).reshape(-1, 2),
        targets=torch.zeros(len(scene.rooms), c, grid, grid),
        edge_index=_edges(len(scene.rooms), room_building, adjacency),
        room_building=torch.from_numpy(room_building),
        num_graphs=1,
        hidden_room=np.zeros(0, np.int64),
        hidden_class=np.zeros(0, np.int64),
        hidden_masks=np.zeros((0, grid, grid), bool),
        room_global=np.arange(len(scene.rooms)),
    )


def batch_to_scene(dataset: HeatmapDataset, batch: GraphBatch, graph: int = 0) -> SceneGraph:
    """The inverse for dataset samples: graph ``graph`` of a batch as a Belief Scene Graph.

    Rooms get their stored ids, bounds and types; each hidden object becomes a blind node of its
    class (count 1). Observed objects are not stored individually in a dataset (only their
    footprints), so they are returned in ``SceneGraph.meta["observed_heatmaps"]`` ``[R, C, S, S]``.
    """
    a = dataset.arrays
    members = np.flatnonzero(batch.room_building.numpy() == graph)
    rooms = []
    for local in members:
        g = int(batch.room_global[local])
        lo, hi = a["room_bounds"][g][:3], a["room_bounds"][g][3:]
        type_index = int(a["room_type"][g])
        blind = tuple(BlindNode(label=CLASSES[int(k)], count=1) for k in batch.hidden_class[batch.hidden_room == local])
        rooms.append(
            Room(
                id=str(a["room_ids"][g]),
                bounds=Bounds(tuple(map(float, lo)), tuple(map(float, hi))),  # type: ignore[arg-type]
                type=dataset.meta["room_types"][type_index] if type_index >= 0 else None,
                blind=blind,
            )
        )
    building = int(np.searchsorted(a["building_room_start"], batch.room_global[members[0]], side="right") - 1)
    ids = {int(batch.room_global[m]): str(a["room_ids"][batch.room_global[m]]) for m in members}
    edges = tuple((ids[int(x)], ids[int(y)]) for x, y in a["edges"] if int(x) in ids and int(y) in ids)
    return SceneGraph(
        id=str(a["building_ids"][building]),
        rooms=tuple(rooms),
        source=str(dataset.meta.get("source", "dataset")),
        edges=edges,
        meta={"observed_heatmaps": batch.inputs[members].numpy()},
    )
