"""``beliefscene ontology build`` and ``beliefscene ontology export``."""

from __future__ import annotations

import argparse
import shlex
import sys

from beliefscene.ontology.build import build_ontology
from beliefscene.ontology.cache import QueryCache, default_cache_path
from beliefscene.ontology.core import Ontology, default_ontology, save_ontology
from beliefscene.ontology.providers import make_provider


def _summary(ontology: Ontology) -> str:
    source = ontology.provenance
    return (
        f"{len(ontology.rooms)} room types x {len(ontology.classes)} classes, mean {ontology.matrix.mean():.2f}, "
        f"provider {source.get('provider')} ({source.get('model')})"
    )


def cli_build(args: argparse.Namespace) -> int:
    """Build an ontology with ``--provider`` and write it to ``--out``."""
    provider = make_provider(args.provider, args.model, args.base_url)
    cache = QueryCache(args.cache or default_cache_path())
    command = shlex.join(["beliefscene", *sys.argv[1:]])
    ontology = build_ontology(provider, cache=cache, command=command)
    path = save_ontology(ontology, args.out)
    print(f"wrote {path}: {_summary(ontology)}; {cache.misses} queries, {cache.hits} from cache {cache.path}")
    return 0


def cli_export(args: argparse.Namespace) -> int:
    """Write the shipped default ontology to ``--out``."""
    ontology = default_ontology()
    path = save_ontology(ontology, args.out)
    print(f"wrote {path}: {_summary(ontology)}")
    return 0
