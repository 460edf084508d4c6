"""CECI models: graph convolutional networks that predict per-room class heatmaps.

Models live in a small registry (``MODELS``) so that variants plug in by name. Every model maps a
``GraphBatch`` to ``L_hat`` ``[rooms, C, S, S]`` in [0, 1]. Model hyper-parameters are plain JSON
values saved with the run (``config.json``), never pickled classes.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from beliefscene.core.grid import DEFAULT_GRID
from beliefscene.learning.batch import COUNT_SCALE, GraphBatch

OUTPUT_BIAS = -4.0
"""Initial output logit: sigmoid(-4) = 0.018, near the mean occupancy, so training starts calibrated."""

SEARCH_HEDGE = 0.25
"""Initial weight of the broad per-class map in the search mixture (learnt per class afterwards)."""

BROAD_GRID = 4
"""The broad per-class search map is learnt on a 4 x 4 grid and upsampled: smooth by construction."""

MODELS: dict[str, Callable[..., nn.Module]] = {}

SHIPPED_ARCHITECTURE = "search"
"""The architecture of the model shipped in the package, and what ``train`` trains by default."""


class ModelOutput(NamedTuple):
    """Both outputs of a model, each ``[rooms, C, S, S]``.

    ``occupancy``: the paper's ``L_hat`` in [0, 1]. ``search``: for each class, a distribution over
    the room's cells (sums to 1) of where an object of the class that was *not* seen stands; the
    ranked search list of a robot. Models without a search head return the occupancy normalised.
    """

    occupancy: torch.Tensor
    search: torch.Tensor


def normalised_maps(heatmaps: torch.Tensor) -> torch.Tensor:
    """``[rooms, C, S, S]`` maps rescaled to sum 1 over each map's cells (a zero map becomes uniform)."""
    flat = heatmaps.clamp(min=0).flatten(2)
    mass = flat.sum(2, keepdim=True)
    uniform = torch.full_like(flat, 1.0 / flat.shape[2])
    return torch.where(mass > 0, flat / mass.clamp(min=1e-12), uniform).view_as(heatmaps)


def register(name: str) -> Callable[[Callable[..., nn.Module]], Callable[..., nn.Module]]:
    def decorator(factory: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
        MODELS[name] = factory
        return factory

    return decorator


def build_model(name: str, **params: Any) -> nn.Module:
    """Instantiate a registered model; ``params`` come from the run's config."""
    from beliefscene.core.errors import BeliefSceneError

    if name not in MODELS:
        raise BeliefSceneError(f"unknown model {name!r} (known: {', '.join(sorted(MODELS))})")
    return MODELS[name](**params)


class NormalisedGCNConv(nn.Module):
    """PyG's ``GCNConv`` (Kipf and Welling) taking the edges already normalised (``gcn_norm``, self
    loops added; computed once per forward for all layers) and computed in the cheaper order:
    ``A_hat (x W) + b`` when the layer narrows, ``(A_hat x) W + b`` when it widens (the last layer:
    C*S*S = 8 960 channels), so the messages always carry the narrow side. The same function,
    parameters (``lin.weight``, ``bias``), state-dict keys and initialisation as ``GCNConv``
    (``tests/test_train_evaluate.py`` compares them), written on plain torch so that inference does not
    import PyG's package (about 1.7 s of a cold ``search``: its datasets, LLM and compiler parts).

    ``rows``: only the first ``rows`` nodes' outputs (the rooms; the building nodes come last).
    ``extra_bias`` ``[out]``: added to the bias inside the product (no extra pass over the output)."""

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()
        self.in_channels, self.out_channels = in_channels, out_channels
        self.lin = nn.Linear(in_channels, out_channels, bias=False)
        self.bias = nn.Parameter(torch.zeros(out_channels))
        nn.init.xavier_uniform_(self.lin.weight)  # PyG's "glorot"

    def forward(
        self,
        x: torch.Tensor,
        edge_index: torch.Tensor,
        edge_weight: torch.Tensor,
        rows: int | None = None,
        extra_bias: torch.Tensor | None = None,
    ) -> torch.Tensor:
        if self.in_channels > self.out_channels:
            out = aggregate(self.lin(x), edge_index, edge_weight, rows)
            bias = self._bias(extra_bias)
            return out + bias if bias is not None else out
        return self.project(aggregate(x, edge_index, edge_weight, rows), extra_bias)

    def project(self, aggregated: torch.Tensor, extra_bias: torch.Tensor | None = None) -> torch.Tensor:
        """``(A_hat x) W + b`` ``[rows, out]`` from the aggregated input ``A_hat x`` ``[rows, in]``: row by
        row, so a caller may project the rows in chunks (``CECI.predict_search``)."""
        return F.linear(aggregated, self.lin.weight, self._bias(extra_bias))

    def _bias(self, extra_bias: torch.Tensor | None) -> torch.Tensor | None:
        return self.bias if extra_bias is None or self.bias is None else self.bias + extra_bias


def gcn_norm(edge_index: torch.Tensor, num_nodes: int, dtype: torch.dtype) -> tuple[torch.Tensor, torch.Tensor]:
    """PyG's ``gcn_norm`` for unweighted edges ``[2, E]``: every self loop replaced by one per node, then
    the weights ``D^-1/2 A D^-1/2`` (degrees counted at the target). Returns the edges ``[2, E' + N]``
    and their weights ``[E' + N]``."""
    loops = torch.arange(num_nodes, device=edge_index.device).expand(2, -1)
    edges = torch.cat([edge_index[:, edge_index[0] != edge_index[1]], loops], dim=1)
    ones = torch.ones(edges.shape[1], dtype=dtype, device=edges.device)
    degree = torch.zeros(num_nodes, dtype=dtype, device=edges.device).index_add_(0, edges[1], ones)
    scale = degree.pow(-0.5).masked_fill(degree == 0, 0.0)
    return edges, scale[edges[0]] * scale[edges[1]]


def aggregate(h: torch.Tensor, edge_index: torch.Tensor, edge_weight: torch.Tensor, rows: int | None) -> torch.Tensor:
    """``A_hat h`` ``[rows, D]`` for normalised edges (``gcn_norm``): the first ``rows`` nodes' sums."""
    messages = h[edge_index[0]] * edge_weight.to(h.dtype).unsqueeze(1)
    return torch.zeros_like(h).index_add_(0, edge_index[1], messages)[:rows]


class GCNStack(nn.Module):
    """``layers`` GCNConv layers; all but the last are followed by batch norm, ReLU and dropout.
    ``rows`` and ``extra_bias`` go to the last layer (``NormalisedGCNConv``)."""

    def __init__(self, in_dim: int, hidden: int, out_dim: int, layers: int, dropout: float):
        super().__init__()
        dims = [in_dim] + [hidden] * (layers - 1) + [out_dim]
        self.convs = nn.ModuleList(NormalisedGCNConv(a, b) for a, b in itertools.pairwise(dims))
        self.norms = nn.ModuleList(nn.BatchNorm1d(hidden) for _ in range(layers - 1))
        self.dropout = nn.Dropout(dropout)

    def forward(
        self,
        x: torch.Tensor,
        edge_index: torch.Tensor,
        rows: int | None = None,
        extra_bias: torch.Tensor | None = None,
    ) -> torch.Tensor:
        x, edges, weight = self._inner(x, edge_index)
        return self.convs[-1](x, edges, weight, rows, extra_bias)

    def last_input(self, x: torch.Tensor, edge_index: torch.Tensor, rows: int | None = None) -> torch.Tensor:
        """``[rows, hidden]``: the last layer's aggregated input ``A_hat h``, for ``NormalisedGCNConv.project``
        of the rows in chunks (the output of a widening last layer is rows x C*S*S)."""
        x, edges, weight = self._inner(x, edge_index)
        return aggregate(x, edges, weight, rows)

    def _inner(self, x: torch.Tensor, edge_index: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """All layers but the last, and the normalised edges with their weights."""
        edges, weight = gcn_norm(edge_index, x.size(0), x.dtype)
        for conv, norm in zip(self.convs[:-1], self.norms, strict=True):
            x = self.dropout(torch.relu(norm(conv(x, edges, weight))))
        return x, edges, weight


class SpatialBranch(nn.Module):
    """Per-room CNN: maps ``[rooms, M, S, S]`` and per-room features ``[rooms, F]`` (as if broadcast
    over the cells) -> ``[rooms, out, S, S]``. A 1x1 convolution in (``in_channels = M + F``), three
    dilated 3x3 (receptive field 15 cells), a 1x1 out initialised to zero (the branch starts as a
    no-op). ``separable``: each 3x3 is a per-channel 3x3 followed by a 1x1 (about 1/7 of the
    multiply-adds at 32 channels). ``forward`` is ``head(hidden(...))`` plus the output bias; CECI
    calls the two parts itself to add the output into its own logits without extra passes."""

    def __init__(self, in_channels: int, channels: int, out_channels: int, separable: bool = False):
        super().__init__()
        layers: list[nn.Module] = [nn.Conv2d(in_channels, channels, 1), nn.ReLU(inplace=True)]
        for dilation in (1, 2, 4):
            if separable:
                layers += [
                    nn.Conv2d(channels, channels, 3, padding=dilation, dilation=dilation, groups=channels),
                    nn.Conv2d(channels, channels, 1),
                ]
            else:
                layers += [nn.Conv2d(channels, channels, 3, padding=dilation, dilation=dilation)]
            layers += [nn.ReLU(inplace=True)]
        head = nn.Conv2d(channels, out_channels, 1)
        nn.init.zeros_(head.weight)
        assert head.bias is not None
        nn.init.zeros_(head.bias)
        self.net = nn.Sequential(*layers, head)

    def forward(self, maps: torch.Tensor, room_features: torch.Tensor) -> torch.Tensor:
        size = maps.shape[2]
        out = self.head(self.hidden(maps, room_features)) + self.head_bias().flatten(1)
        return out.view(maps.shape[0], -1, size, size)

    def hidden(self, maps: torch.Tensor, room_features: torch.Tensor) -> torch.Tensor:
        """``[rooms, channels, S*S]``: everything before the 1x1 out (a transposed channels-last view)."""
        first = self.net[0]
        assert isinstance(first, nn.Conv2d) and first.bias is not None
        rooms, m, size = maps.shape[0], maps.shape[1], maps.shape[2]
        # the 1x1 convolution in is a batched matrix product that reads the default layout and writes
        # channels-last, where the 3x3s run (oneDNN's fast kernels on CPU): no layout copies. The
        # features constant over a room's cells enter as a per-room bias, not broadcast channels.
        bias = room_features @ first.weight[:, m:, 0, 0].T + first.bias  # [rooms, channels]
        weight = first.weight[:, :m, 0, 0].T.expand(rooms, -1, -1)  # a batched product reads it without copies
        x = torch.baddbmm(bias[:, None], maps.flatten(2).transpose(1, 2), weight)  # [rooms, S*S, ch]
        x = x.view(rooms, size, size, -1).permute(0, 3, 1, 2)  # [rooms, ch, S, S], channels-last
        return self.net[1:-1](x).permute(0, 2, 3, 1).reshape(rooms, size * size, -1).transpose(1, 2)

    def head(
        self, hidden: torch.Tensor, channels: slice = slice(None), base: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``[rooms, n, S*S]``: the 1x1 out's ``channels`` of ``hidden`` ``[rooms, channels, S*S]``,
        without the output bias (``head_bias``), added in place to ``base`` (same shape) if given."""
        head = self.net[-1]
        assert isinstance(head, nn.Conv2d)
        weight = head.weight[channels, :, 0, 0].to(hidden.dtype).expand(hidden.shape[0], -1, -1)  # (autocast)
        return torch.bmm(weight, hidden) if base is None else base.baddbmm_(weight, hidden)

    def head_bias(self) -> torch.Tensor:
        """``[out, 1, 1]``: the output bias that ``head`` leaves out, for the caller to fold into a
        per-channel term it adds anyway (one more sum over all cells costs as much as the product)."""
        bias = self.net[-1].bias
        assert isinstance(bias, torch.Tensor)
        return bias[:, None, None]


class CECI(nn.Module):
    """CECI: a GCN over a building's rooms (and its building node) predicting ``L_hat`` per room.

    BASE (paper): 5 GCN layers on node features ``L''`` flattened and counts ``O``; the paper's
    Fig. 2 puts batch norm, ReLU and dropout after every layer, here the output layer ends in a
    sigmoid instead so that ``L_hat`` lies in [0, 1] (MSE against the occupancy targets).

    ``residual`` (our improvement, model ``res``): the paper's GCN squeezes 8 960 input cells through
    a narrow hidden layer and cannot copy the observed objects back to the output. Here the output
    logits are ``GCN(x) + alpha_c * L'' + b_{c,cell}`` (a learnt per-class skip from the input and a
    learnt per-class, per-cell bias, i.e. a prior map), and the features also carry the blind-node
    counts ``O - observed`` and the room's log extent in metres.

    ``spatial_channels`` > 0 (model ``conv``, with ``residual``): a small dilated CNN over each
    room's grid (inputs: ``L''`` and the blind counts broadcast over the cells) adds its logits, so
    that relations between neighbouring cells (a nightstand beside the bed's head, chairs around a
    table) are modelled by translation-equivariant filters instead of the GCN's flattened weights.

    ``search_head`` (ours, the shipped model): a second output, the search distribution of
    ``ModelOutput``. Its logits are the occupancy logits scaled per class plus C more channels of the
    spatial branch; the distribution is a mixture ``(1 - w_c) softmax(logits) + w_c B_c`` with a
    broad per-class map ``B_c`` (a softmax on a 4 x 4 grid, upsampled) and a learnt weight ``w_c``,
    so that no cell the data make plausible gets near-zero mass. It is trained on where the hidden
    objects of a sample are (``search_loss``), not on the full-room occupancy.

    ``ontology_matrix`` (BASE+ONT, models ``ont`` and ``conv-ont``): Omega ``[T, C]`` (room types x
    classes). The BSG does not say a room's type, so the network infers it: a naive-Bayes room-type
    posterior ``p(t | room) ~ softmax(scale * mean_c log P(present_c | t))`` from which classes the
    counts ``O`` contain, with ``P(present_c | t) = Omega[t, c]`` clipped to [0.05, 0.95] and a
    learnt ``scale``. The posterior ``[T]`` and the expected presence ``posterior @ Omega`` ``[C]``
    are appended to every room's features (building node: their mean).
    """

    omega: torch.Tensor

    def __init__(
        self,
        num_classes: int = 35,
        grid: int = DEFAULT_GRID,
        hidden: int = 256,
        layers: int = 5,
        dropout: float = 0.1,
        residual: bool = False,
        ontology_matrix: list[list[float]] | None = None,
        ontology_rooms: list[str] | None = None,
        ontology_source: str = "shipped",
        spatial_channels: int = 0,
        separable: bool = False,
        search_head: bool = False,
    ):
        super().__init__()
        self.num_classes, self.grid, self.residual = num_classes, grid, residual
        self.ontology_source = ontology_source  # provenance only: the matrix itself is the input
        cells = num_classes * grid * grid
        in_dim = cells + num_classes + (num_classes + 2 if residual else 0)
        if ontology_matrix is not None:
            omega = torch.tensor(ontology_matrix, dtype=torch.float32).clamp(0.05, 0.95)
            if omega.ndim != 2 or omega.shape[1] != num_classes:
                raise ValueError(f"ontology matrix {tuple(omega.shape)} does not have {num_classes} columns")
            self.register_buffer("omega", omega)
            self.log_scale = nn.Parameter(torch.tensor(2.0))  # exp(2) = 7.4: a moderately sharp posterior
            in_dim += omega.shape[0] + num_classes
        self.has_ontology = ontology_matrix is not None
        self.gcn = GCNStack(in_dim, hidden, cells, layers, dropout)
        last = self.gcn.convs[-1]
        assert isinstance(last, NormalisedGCNConv)
        nn.init.constant_(last.bias, 0.0 if residual else OUTPUT_BIAS)
        if residual:
            self.skip = nn.Parameter(torch.full((num_classes, 1, 1), 5.0))  # sigmoid(5 - 4) = 0.73 on seen cells
            self.cell_bias = nn.Parameter(torch.full((num_classes, grid, grid), OUTPUT_BIAS))
        self.search_head = search_head
        if search_head and not (residual and spatial_channels):
            raise ValueError("the search head needs a residual model with a spatial branch (model 'conv')")
        out_maps = 2 * num_classes if search_head else num_classes
        self.spatial = (
            SpatialBranch(2 * num_classes, spatial_channels, out_maps, separable) if spatial_channels else None
        )
        if search_head:
            self.search_gain = nn.Parameter(torch.ones(num_classes, 1, 1))
            self.search_skip = nn.Parameter(torch.zeros(num_classes, 1, 1))
            self.broad_logits = nn.Parameter(torch.zeros(num_classes, BROAD_GRID, BROAD_GRID))
            hedge = torch.full((num_classes,), SEARCH_HEDGE)
            self.hedge_logit = nn.Parameter(torch.log(hedge / (1 - hedge)))

    def init_from_prior(self, prior: np.ndarray) -> None:
        """Start the per-cell bias at the logit of the training prior ``[C, S, S]`` (residual models)."""
        if self.residual:
            p = torch.as_tensor(prior, dtype=torch.float32).clamp(1e-3, 0.999)
            with torch.no_grad():
                self.cell_bias.copy_(torch.log(p / (1 - p)))

    def room_type_posterior(self, counts: torch.Tensor) -> torch.Tensor:
        """``[rooms, T]`` from counts ``[rooms, C]`` (ontology models only)."""
        present = (counts > 0).float()
        loglik = present @ self.omega.log().T + (1 - present) @ (1 - self.omega).log().T
        return torch.softmax(self.log_scale.exp() * loglik / counts.shape[1], dim=1)

    def features(self, batch: GraphBatch) -> torch.Tensor:
        """Node features ``[rooms + graphs, D]``: ``GraphBatch.node_features`` with the model's extra columns."""
        extra = []
        if self.residual:
            extra += [(batch.counts - batch.observed) / COUNT_SCALE, batch.room_size.clamp(min=0.1).log()]
        if self.has_ontology:
            posterior = self.room_type_posterior(batch.counts)
            extra += [posterior, posterior @ self.omega]
        return batch.node_features(extra)

    def broad_maps(self) -> torch.Tensor:
        """``[C, S, S]``: the broad per-class search map ``B_c`` (each sums to 1)."""
        coarse = torch.softmax(self.broad_logits.flatten(1), dim=1).view_as(self.broad_logits)
        fine = F.interpolate(coarse[None], size=(self.grid, self.grid), mode="bilinear", align_corners=False)[0]
        return fine / fine.sum(dim=(1, 2), keepdim=True)

    def forward(self, batch: GraphBatch, with_search: bool = False) -> Any:
        """``L_hat`` ``[rooms, C, S, S]``; with ``with_search``, a ``ModelOutput`` with both outputs.

        Written for one core: the constant terms fold into the GCN's last bias, the spatial branch's
        output is added inside its product and the per-class terms are added in place, so each
        ``[rooms, C, S*S]`` tensor is written about once (about 17 ms for 50 rooms, not 24)."""
        out = self.gcn(self.features(batch), batch.edge_index, rows=batch.num_rooms, extra_bias=self._out_bias())
        return self._decode(out, batch.inputs, batch.counts - batch.observed, with_search)

    def predict_search(self, batch: GraphBatch, columns: Sequence[int], chunk: int) -> torch.Tensor:
        """The search maps of the classes ``columns`` ``[rooms, k, S, S]``: ``forward(batch, True).search[:,
        columns]`` (to float tolerance: the same sums, blocked differently), with the per-room part run on
        ``chunk`` rooms at a time, so that no ``[rooms, C, S, S]`` tensor is made (the GCN's layers run
        over the whole graph: every room reaches every other through the building node)."""
        hidden = self.gcn.last_input(self.features(batch), batch.edge_index, rows=batch.num_rooms)
        last, bias = self.gcn.convs[-1], self._out_bias()
        assert isinstance(last, NormalisedGCNConv)
        blind = batch.counts - batch.observed
        parts = [
            self._decode(last.project(hidden[i : i + chunk], bias), batch.inputs[i : i + chunk],
                         blind[i : i + chunk], with_search=True).search[:, list(columns)]
            for i in range(0, batch.num_rooms, chunk)
        ]  # fmt: skip
        return torch.cat(parts) if parts else batch.inputs.new_zeros(0, len(columns), self.grid, self.grid)

    def _out_bias(self) -> torch.Tensor | None:
        """``[C*S*S]``: the constant terms folded into the GCN's last bias (residual models; else None)."""
        if not self.residual:
            return None
        cell_bias: torch.Tensor = self.cell_bias
        if self.spatial is not None:
            cell_bias = cell_bias + self.spatial.head_bias()[: self.num_classes]
        return cell_bias.flatten()

    def _decode(self, out: torch.Tensor, maps: torch.Tensor, blind: torch.Tensor, with_search: bool) -> Any:
        """``forward``'s per-room part: the outputs from the GCN's ``out`` ``[rooms, C*S*S]``, the rooms' input
        maps ``L''`` ``[rooms, C, S, S]`` and blind-node counts ``[rooms, C]``."""
        rooms, classes, size = out.shape[0], self.num_classes, self.grid
        if not self.residual:
            occupancy = torch.sigmoid(out).view(rooms, classes, size, size)
            return ModelOutput(occupancy, normalised_maps(occupancy)) if with_search else occupancy
        logits, inputs = out.view(rooms, classes, size * size), maps.flatten(2)
        if self.spatial is not None:
            hidden = self.spatial.hidden(maps, blind / COUNT_SCALE)
            logits = self.spatial.head(hidden, slice(0, classes), base=logits)
        logits = logits.addcmul_(self.skip.view(classes, 1), inputs)
        # without autograd the last large tensors are reused in place (a fresh 2 MB buffer costs
        # as much as the arithmetic on it: the pages are new)
        in_place = not torch.is_grad_enabled()
        search = None
        if with_search and self.search_head:
            assert self.spatial is not None  # the constructor demands it of a search head
            # the search channels' output bias is constant over a room's cells: the softmax cancels it
            search_logits = self.spatial.head(hidden, slice(classes, 2 * classes))
            search_logits.addcmul_(self.search_gain.view(classes, 1), logits)
            search_logits.addcmul_(self.search_skip.view(classes, 1), inputs)
            cells = torch.softmax(search_logits, dim=2)
            hedge = torch.sigmoid(self.hedge_logit)[:, None]
            broad = hedge * self.broad_maps().flatten(1)
            search = cells.mul_(1 - hedge).add_(broad) if in_place else torch.addcmul(broad, cells, 1 - hedge)
        occupancy = (logits.sigmoid_() if in_place else torch.sigmoid(logits)).view(rooms, classes, size, size)
        if not with_search:
            return occupancy
        if search is None:
            return ModelOutput(occupancy, normalised_maps(occupancy))
        return ModelOutput(occupancy, search.view(rooms, classes, size, size))


def search_loss(search: torch.Tensor, batch: GraphBatch) -> torch.Tensor:
    """Mean over the batch's hidden objects of ``-log q(footprint)``: the negative log probability
    that one draw from the class's search distribution ``[rooms, C, S, S]`` lands on the object.
    Zero (with a gradient path) when the batch hides nothing."""
    if len(batch.hidden_room) == 0:
        return search.sum() * 0.0
    rooms = torch.as_tensor(batch.hidden_room, device=search.device)
    classes = torch.as_tensor(batch.hidden_class, device=search.device)
    masks = torch.as_tensor(batch.hidden_masks, device=search.device).flatten(1).float()
    mass = (search[rooms, classes].flatten(1) * masks).sum(1)
    return -torch.log(mass.clamp(min=1e-12)).mean()


SIZES: dict[str, dict[str, Any]] = {
    "conv": {"spatial_channels": 48, "hidden": 128},
    "conv-ont": {"spatial_channels": 48, "hidden": 128},
    # separable 3x3s and a 64-wide GCN: both outputs of a 50-room building in under 20 ms on one core
    "search": {"spatial_channels": 32, "hidden": 64, "separable": True},
}
"""Default sizes of the models of ours; ``train`` writes them into the run's config, so a run never
depends on these defaults later."""


PARAMS_ADDED_LATER: dict[str, Any] = {"separable": False}
"""Size parameters added after runs were first written, with the value every earlier run used: a
run whose config lacks one is built with it (not with today's default of ``SIZES``)."""


def default_params(name: str) -> dict[str, Any]:
    """The size parameters a model ``name`` is built with unless its config says otherwise."""
    return dict(SIZES.get(name, {}))


@register("base")
def _base(**params: Any) -> nn.Module:
    """the paper's CECI: a 5-layer GCN on the flattened maps and counts"""
    return CECI(**params)


@register("ont")
def _ont(**params: Any) -> nn.Module:
    """the paper's BASE+ONT: base plus the ontology's room-type posterior"""
    if params.get("ontology_matrix") is None:
        raise ValueError("model 'ont' needs an ontology matrix")
    return CECI(**params)


@register("res")
def _res(**params: Any) -> nn.Module:
    """base plus a per-class skip from the input and a per-cell prior bias"""
    return CECI(**{**params, "residual": True})


@register("conv")
def _conv(**params: Any) -> nn.Module:
    """res plus a per-room CNN, version 1's shipped model"""
    return CECI(**{**SIZES["conv"], **params, "residual": True})


@register("search")
def _search(**params: Any) -> nn.Module:
    """conv plus the hedged search output, the shipped model"""
    return CECI(**{**SIZES["search"], **params, "residual": True, "search_head": True})


@register("conv-ont")
def _conv_ont(**params: Any) -> nn.Module:
    """conv plus the ontology features of ont"""
    if params.get("ontology_matrix") is None:
        raise ValueError("model 'conv-ont' needs an ontology matrix")
    return CECI(**{**SIZES["conv-ont"], **params, "residual": True})
