"""The registry of ontology providers: a name of ``beliefscene ontology build --provider`` -> a provider.

It sits above every provider module and imports them; no provider imports it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from beliefscene.core.errors import BeliefSceneError
from beliefscene.ontology.annotations import AnnotationProvider
from beliefscene.ontology.ensemble import EnsembleProvider, default_blend, phrasings
from beliefscene.ontology.procedural import ProceduralProvider
from beliefscene.ontology.providers import (
    EmbeddingProvider,
    LlamaCppProvider,
    OllamaProvider,
    OpenAIProvider,
    gemma_gguf,
)

PROVIDERS = (
    "llama-cpp", "gemma", "llama-cpp-pmi", "procthor", "procedural", "embedding", "ensemble", "blend", "ollama",
    "openai",
)  # fmt: skip


def make_provider(name: str, model: str | None = None, base_url: str | None = None) -> Any:
    """A provider by its CLI name (``PROVIDERS``): a ``Provider``, an ``EnsembleProvider`` or an ``ensemble.Blend``.

    ``gemma``: ``llama-cpp`` with Gemma 3 270M (``gemma_gguf``); ``llama-cpp-pmi``: a GGUF model
    (default SmolLM2) asked with every phrasing of ``PHRASINGS``, double-centred PMI, averaged;
    ``procthor``: the people-written annotations (``annotations``); ``procedural``: the procedural
    generator's furnishing rules (``ontology.procedural``); ``blend``: the shipped recipe
    (``ensemble.default_blend``).
    """
    factories: dict[str, Callable[[], Any]] = {
        "llama-cpp": lambda: LlamaCppProvider(model),
        "gemma": lambda: LlamaCppProvider(model or gemma_gguf()),
        "llama-cpp-pmi": lambda: phrasings(LlamaCppProvider(model)),
        "procthor": lambda: AnnotationProvider(),
        "procedural": lambda: ProceduralProvider(),
        "ollama": lambda: OllamaProvider(model, base_url),
        "openai": lambda: OpenAIProvider(model, base_url),
        "embedding": lambda: EmbeddingProvider(model),
        "ensemble": lambda: EnsembleProvider([LlamaCppProvider(model), EmbeddingProvider()]),
        "blend": lambda: default_blend(),
    }
    if name not in factories:
        raise BeliefSceneError(f"unknown ontology provider {name!r} (choose from {', '.join(PROVIDERS)})")
    return factories[name]()
