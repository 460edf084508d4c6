"""CECI models: graph convolutional networks that predict per-room class heatmaps.

Models live in a small registry (``MODELS``) so that variants plug in by name. Every model maps a
``GraphBatch`` to ``L_hat`` ``[rooms, C, S, S]`` in [0, 1]. Model hyper-parameters are plain JSON
values saved with the run (``config.json``), never pickled classes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import nn
from torch_geometric.nn import GCNConv

from beliefscene.graph import GraphBatch

OUTPUT_BIAS = -4.0
"""Initial output logit: sigmoid(-4) = 0.018, near the mean occupancy, so training starts calibrated."""

MODELS: dict[str, Callable[..., nn.Module]] = {}


def register(name: str) -> Callable[[Callable[..., nn.Module]], Callable[..., nn.Module]]:
    def decorator(factory: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
        MODELS[name] = factory
        return factory

    return decorator


def build_model(name: str, **params: Any) -> nn.Module:
    """Instantiate a registered model; ``params`` come from the run's config."""
    from beliefscene.errors import BeliefSceneError

    if name not in MODELS:
        raise BeliefSceneError(f"unknown model {name!r} (known: {', '.join(sorted(MODELS))})")
    return MODELS[name](**params)


class GCNStack(nn.Module):
    """``layers`` GCNConv layers; all but the last are followed by batch norm, ReLU and dropout."""

    def __init__(self, in_dim: int, hidden: int, out_dim: int, layers: int, dropout: float):
        super().__init__()
        dims = [in_dim] + [hidden] * (layers - 1) + [out_dim]
        self.convs = nn.ModuleList(GCNConv(a, b) for a, b in zip(dims[:-1], dims[1:]))
        self.norms = nn.ModuleList(nn.BatchNorm1d(hidden) for _ in range(layers - 1))
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor, edge_index: torch.Tensor) -> torch.Tensor:
        for conv, norm in zip(self.convs[:-1], self.norms):
            x = self.dropout(torch.relu(norm(conv(x, edge_index))))
        return self.convs[-1](x, edge_index)


class CECIBase(nn.Module):
    """CECI BASE (paper): 5 GCN layers on room nodes with input ``L''`` flattened and counts ``O``.

    The paper's Fig. 2 applies batch norm, ReLU and dropout after every layer; the output layer here
    ends in a sigmoid instead so that ``L_hat`` lies in [0, 1] (MSE against occupancy).
    """

    def __init__(self, num_classes: int = 35, grid: int = 16, hidden: int = 256, layers: int = 5, dropout: float = 0.1):
        super().__init__()
        self.num_classes, self.grid = num_classes, grid
        cells = num_classes * grid * grid
        self.gcn = GCNStack(self.input_dim(cells, num_classes), hidden, cells, layers, dropout)
        nn.init.constant_(self.gcn.convs[-1].bias, OUTPUT_BIAS)

    def input_dim(self, cells: int, num_classes: int) -> int:
        return cells + num_classes

    def features(self, batch: GraphBatch) -> torch.Tensor:
        return batch.node_features()

    def forward(self, batch: GraphBatch) -> torch.Tensor:
        out = self.gcn(self.features(batch), batch.edge_index)[: batch.num_rooms]
        return torch.sigmoid(out).view(-1, self.num_classes, self.grid, self.grid)


@register("base")
def _base(**params: Any) -> nn.Module:
    return CECIBase(**params)


class CECIOntology(CECIBase):
    """BASE+ONT: CECI with the spatial ontology Omega ``[T, C]`` (room types x classes) as prior knowledge.

    The BSG does not say a room's type, so the network infers it: a naive-Bayes room-type posterior
    ``p(t | room) ~ softmax(scale * mean_c log P(present_c | t))`` from which classes the room's
    counts ``O`` contain (observed and blind), with ``P(present_c | t) = Omega[t, c]`` clipped to
    [0.05, 0.95] and a learnt ``scale``. The posterior ``[T]`` and the expected class presence
    ``posterior @ Omega`` ``[C]`` are appended to every room's features (building node: their mean).
    """

    def __init__(
        self,
        ontology_matrix: list[list[float]],
        ontology_rooms: list[str],
        num_classes: int = 35,
        grid: int = 16,
        hidden: int = 256,
        layers: int = 5,
        dropout: float = 0.1,
        ontology_source: str = "shipped",
    ):
        self.ontology_source = ontology_source  # provenance only: the matrix itself is the input
        self.num_room_types = len(ontology_rooms)
        super().__init__(num_classes, grid, hidden, layers, dropout)
        omega = torch.tensor(ontology_matrix, dtype=torch.float32).clamp(0.05, 0.95)
        if omega.shape != (len(ontology_rooms), num_classes):
            raise ValueError(f"ontology matrix {tuple(omega.shape)} does not match {len(ontology_rooms)} x {num_classes}")
        self.register_buffer("omega", omega)
        self.log_scale = nn.Parameter(torch.tensor(2.0))  # exp(2) = 7.4: a moderately sharp posterior

    def input_dim(self, cells: int, num_classes: int) -> int:  # type: ignore[override]
        return cells + num_classes + self.num_room_types + num_classes

    def room_type_posterior(self, counts: torch.Tensor) -> torch.Tensor:
        """``[rooms, T]`` from counts ``[rooms, C]``."""
        present = (counts > 0).float()
        loglik = present @ self.omega.log().T + (1 - present) @ (1 - self.omega).log().T
        return torch.softmax(self.log_scale.exp() * loglik / counts.shape[1], dim=1)

    def features(self, batch: GraphBatch) -> torch.Tensor:
        posterior = self.room_type_posterior(batch.counts)
        rooms = torch.cat([posterior, posterior @ self.omega], dim=1)
        sums = torch.zeros(batch.num_graphs, rooms.shape[1], device=rooms.device).index_add_(0, batch.room_building, rooms)
        sizes = torch.bincount(batch.room_building, minlength=batch.num_graphs).clamp(min=1).unsqueeze(1)
        return torch.cat([batch.node_features(), torch.cat([rooms, sums / sizes], dim=0)], dim=1)


@register("ont")
def _ont(**params: Any) -> nn.Module:
    return CECIOntology(**params)
