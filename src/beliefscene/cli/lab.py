"""``beliefscene lab NAME [ARGS]``: run one experiment that rebuilds a shipped resource (``beliefscene.lab``)."""

from __future__ import annotations

import argparse
import importlib

from beliefscene.lab import COMMANDS


def cli_lab(args: argparse.Namespace) -> int:
    """Hand ``ARGS`` to the ``main`` of the lab command ``NAME``; its ``--help`` returns 0 as the other commands'."""
    module = importlib.import_module(COMMANDS[args.experiment].module)
    try:
        return int(module.main(list(args.lab_args)))
    except SystemExit as stop:  # argparse's exit after --help (errors are BeliefSceneError: one line, exit 2)
        return stop.code if isinstance(stop.code, int) else 0
