"""Build Omega with a provider: one cached query per room type, then calibration to [0, 1]."""

from __future__ import annotations

import shlex
import sys
from collections.abc import Sequence
from datetime import datetime, timezone
from typing import Any

import numpy as np
from tqdm import tqdm

from beliefscene.core.labels import CLASSES
from beliefscene.ontology.cache import QueryCache, cache_key
from beliefscene.ontology.core import ROOMS, Ontology
from beliefscene.ontology.ensemble import Blend, EnsembleProvider, combine, squash
from beliefscene.ontology.scores import Provider


def raw_matrix(
    provider: Provider, rooms: Sequence[str], classes: Sequence[str], cache: QueryCache, progress: bool = True
) -> np.ndarray:
    """``[rooms, classes]`` raw scores; answers come from ``cache`` when present and are stored there."""
    rows = []
    for room in tqdm(rooms, desc=f"ontology ({provider.name})", unit="room", disable=not progress):
        key = cache_key(provider.name, provider.model, provider.query_text(room, classes))
        answer = cache.get(key)
        if answer is None or len(answer) != len(classes):
            answer = provider.score(room, classes)
            cache.put(key, answer)
        rows.append(answer)
    return np.asarray(rows, dtype=np.float64)


def zscores(
    source: Provider | Blend, rooms: Sequence[str], classes: Sequence[str], cache: QueryCache, progress: bool = True
) -> np.ndarray:
    """Standardised ``[rooms, classes]`` scores of a provider or blend (NaN: unknown; see ``ensemble``)."""
    if not isinstance(source, Blend):
        return np.asarray(source.zscore(raw_matrix(source, rooms, classes, cache, progress)), dtype=np.float64)
    zs = [zscores(member, rooms, classes, cache, progress) for member, _ in source.members]
    return combine(zs, [w for _, w in source.members])


def omega(
    provider: Provider | EnsembleProvider | Blend,
    rooms: Sequence[str],
    classes: Sequence[str],
    cache: QueryCache,
    progress: bool = True,
) -> np.ndarray:
    """The calibrated ``[rooms, classes]`` matrix of a provider (an ensemble averages its members)."""
    if isinstance(provider, EnsembleProvider):
        return np.mean([omega(m, rooms, classes, cache, progress) for m in provider.members], axis=0)
    if isinstance(provider, Blend):
        return squash(zscores(provider, rooms, classes, cache, progress), provider.slope, provider.offset)
    return np.clip(provider.calibrate(raw_matrix(provider, rooms, classes, cache, progress)), 0.0, 1.0)


def build_ontology(
    provider: Provider | EnsembleProvider | Blend,
    rooms: Sequence[str] = ROOMS,
    classes: Sequence[str] = CLASSES,
    cache: QueryCache | None = None,
    command: str | None = None,
    progress: bool = True,
) -> Ontology:
    """Omega from ``provider``, with provenance {provider, model, prompt, created, command} (a blend
    adds ``sources``: every member with its weight, model and prompt)."""
    cache = cache if cache is not None else QueryCache()
    matrix = omega(provider, rooms, classes, cache, progress)
    provenance: dict[str, Any] = {
        "provider": provider.name,
        "model": provider.model,
        "prompt": provider.prompt,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": command if command is not None else shlex.join(["beliefscene", *sys.argv[1:]]),
    }
    if isinstance(provider, Blend):
        provenance["sources"] = provider.sources()
    return Ontology(tuple(rooms), tuple(classes), matrix, provenance)
