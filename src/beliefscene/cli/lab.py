"""``beliefscene lab NAME [ARGS]``: run one experiment that rebuilds a shipped resource (``beliefscene.lab``)."""

from __future__ import annotations

import argparse
import importlib

from beliefscene.lab import COMMANDS


def cli_lab(args: argparse.Namespace) -> int:
    """Hand ``ARGS`` to the ``main`` of the lab command ``NAME``."""
    module = importlib.import_module(COMMANDS[args.experiment].module)
    return int(module.main(list(args.lab_args)))
