"""Language-enabled spatial ontology: Omega, the room-type x class matrix (paper section III-F).

Use ``default_ontology()`` (shipped, see its ``provenance``) or ``load_ontology(path)``, then
``.aligned(CLASSES)`` for the ``[rooms, classes]`` matrix in the model's class order and ``.rooms``.
"""

from beliefscene.ontology.build import build_ontology
from beliefscene.ontology.cache import QueryCache, default_cache_path
from beliefscene.ontology.core import (
    NEUTRAL,
    ROOMS,
    Ontology,
    cooccurrence_ontology,
    default_ontology,
    load_ontology,
    save_ontology,
    scene_room_counts,
)
from beliefscene.ontology.quality import agreement_auc, plot_ontology, roc_auc
from beliefscene.ontology.registry import PROVIDERS, make_provider
from beliefscene.ontology.scores import Provider

__all__ = [
    "NEUTRAL",
    "PROVIDERS",
    "ROOMS",
    "Ontology",
    "Provider",
    "QueryCache",
    "agreement_auc",
    "build_ontology",
    "cooccurrence_ontology",
    "default_cache_path",
    "default_ontology",
    "load_ontology",
    "make_provider",
    "plot_ontology",
    "roc_auc",
    "save_ontology",
    "scene_room_counts",
]
