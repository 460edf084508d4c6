"""A weighted ensemble of Omega sources on one scale: standardised scores, averaged, squashed once.

Each member (a provider, or a nested ``Blend`` such as the phrasings of one language model) gives
``[rooms, classes]`` standardised scores through its ``zscore`` (NaN where it knows nothing). The
blend is the weighted mean over the members that know a cell, standardised again, then
``sigmoid(slope * z + offset)``; a cell no member knows gets ``NEUTRAL``. Weights need not sum to 1.

``DEFAULT_WEIGHTS`` are the shipped ontology's: chosen by ``scripts/ontology_auc.py`` on the real
buildings in ``../shared/data`` (grid search over the weights maximising the smallest ROC AUC, the
data used to choose the weights only, never as a source). The search gives the language models
weight 0: on top of the generator's rules (``procedural``) they lower the smallest AUC.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from beliefscene.ontology.core import NEUTRAL
from beliefscene.ontology.providers import PHRASINGS, LlamaCppProvider
from beliefscene.ontology.scores import PMI_OFFSET, PMI_SLOPE, Provider, standard_z


@dataclass(frozen=True)
class Blend:
    """Members with weights; ``name`` and ``model`` describe it in the provenance."""

    members: tuple[tuple[Provider | Blend, float], ...]
    name: str = "blend"
    slope: float = PMI_SLOPE
    offset: float = PMI_OFFSET

    def __post_init__(self) -> None:
        if not self.members or any(w < 0 for _, w in self.members) or sum(w for _, w in self.members) <= 0:
            raise ValueError("a blend needs members with non-negative weights, not all zero")

    @property
    def model(self) -> str:
        return " + ".join(f"{w:g} * {m.name}:{m.model}" for m, w in self.members)

    @property
    def prompt(self) -> str:
        return " | ".join(dict.fromkeys(m.prompt for m, _ in self.members))

    def sources(self) -> list[dict[str, object]]:
        """Every member, its weight, model and prompt (nested blends listed with their own members)."""
        out: list[dict[str, object]] = []
        for member, weight in self.members:
            entry: dict[str, object] = {"provider": member.name, "weight": weight, "model": member.model}
            if isinstance(member, Blend):
                entry["members"] = member.sources()
            else:
                entry["prompt"] = member.prompt
            out.append(entry)
        return out


def combine(zs: Sequence[np.ndarray], weights: Sequence[float]) -> np.ndarray:
    """Weighted mean of standardised ``[rooms, classes]`` scores over the members that know each cell
    (NaN: unknown), standardised again; NaN where no member knows the cell."""
    total = np.zeros(np.shape(zs[0]))
    weight = np.zeros_like(total)
    for z, w in zip(zs, weights, strict=True):
        known = np.isfinite(z)
        total += np.where(known, w * np.nan_to_num(z), 0.0)
        weight += np.where(known, w, 0.0)
    mean = np.divide(total, weight, out=np.full_like(total, np.nan), where=weight > 0)
    return standard_z(mean)


def squash(z: np.ndarray, slope: float = PMI_SLOPE, offset: float = PMI_OFFSET) -> np.ndarray:
    """Omega values ``sigmoid(slope * z + offset)``; ``NEUTRAL`` where ``z`` is NaN."""
    z = np.asarray(z, dtype=np.float64)
    values = 1.0 / (1.0 + np.exp(-(slope * np.nan_to_num(z) + offset)))
    return np.where(np.isfinite(z), values, NEUTRAL)


def phrasings(provider: LlamaCppProvider, templates: Sequence[tuple[str, str]] = PHRASINGS) -> Blend:
    """One language model asked with several phrasings, equally weighted (its PMI scores averaged)."""
    members = tuple((provider.rephrased(prefix, continuation), 1.0) for prefix, continuation in templates)
    return Blend(members, name=f"{provider.name}-phrasings")


SMOLLM_PHRASINGS = 1
GEMMA_PHRASINGS = 1
"""Phrasings (the first of ``PHRASINGS``) asked of each model in the blend. Gemma 3 is about 5 times
slower than SmolLM2 (its 262k-token vocabulary); all four phrasings: ``phrasings(provider)``."""

DEFAULT_WEIGHTS: dict[str, float] = {
    "procthor": 0.5,
    "smollm2": 0.0,
    "gemma3": 0.0,
    "embedding": 0.5,
    "procedural": 2.0,
}
"""Weights of the shipped blend's sources (see the module docstring for how they were chosen)."""


def default_blend(weights: dict[str, float] | None = None) -> Blend:
    """The shipped ontology's recipe: ProcTHOR annotations, SmolLM2 (``SMOLLM_PHRASINGS``) and Gemma 3
    (``GEMMA_PHRASINGS``), double-centred PMI, and the embedding similarity; sources of weight 0
    are not loaded."""
    from beliefscene.ontology.annotations import AnnotationProvider
    from beliefscene.ontology.procedural import ProceduralProvider
    from beliefscene.ontology.providers import EmbeddingProvider, gemma_gguf

    weights = dict(DEFAULT_WEIGHTS if weights is None else weights)
    factories: dict[str, Callable[[], Provider | Blend]] = {
        "procthor": lambda: AnnotationProvider(),
        "smollm2": lambda: phrasings(LlamaCppProvider(), PHRASINGS[:SMOLLM_PHRASINGS]),
        "gemma3": lambda: phrasings(LlamaCppProvider(gemma_gguf()), PHRASINGS[:GEMMA_PHRASINGS]),
        "embedding": lambda: EmbeddingProvider(),
        "procedural": lambda: ProceduralProvider(),
    }
    unknown = sorted(set(weights) - set(factories))
    if unknown:
        raise ValueError(f"unknown blend sources {unknown} (choose from {', '.join(factories)})")
    members = tuple((factories[name](), w) for name, w in weights.items() if w > 0)
    return Blend(members)


class EnsembleProvider:
    """The mean of the calibrated matrices of its members (default: llama-cpp and embedding)."""

    name = "ensemble"

    def __init__(self, members: Sequence[Provider]):
        self.members = tuple(members)
        self.model = " + ".join(f"{m.name}:{m.model}" for m in self.members)
        self.prompt = " | ".join(m.prompt for m in self.members)
