"""The ``beliefscene`` command line (``docs/design.md`` section 9): which handler runs each command
(``HANDLERS``), outputs checked before any work, and errors turned into one clear line and a non-zero exit.
The parser is ``cli.parser.build_parser``; each command's work lives in its stage's module."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

from beliefscene.cli.arguments import check_arguments
from beliefscene.cli.parser import build_parser
from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, escape

# command -> "module:function"; the function takes the parsed arguments and returns an exit code
HANDLERS = {
    "generate": "beliefscene.cli.commands:cli_generate",
    "convert": "beliefscene.cli.commands:cli_convert",
    "info": "beliefscene.cli.commands:cli_info",
    "train": "beliefscene.cli.commands:cli_train",
    "evaluate": "beliefscene.cli.commands:cli_evaluate",
    "predict": "beliefscene.cli.commands:cli_predict",
    "live": "beliefscene.cli.commands:cli_live",
    "ontology build": "beliefscene.cli.commands:cli_ontology_build",
    "ontology export": "beliefscene.cli.commands:cli_ontology_export",
    "demo": "beliefscene.cli.commands:cli_demo",
    "search": "beliefscene.cli.commands:cli_search",
    "evaluate-search": "beliefscene.cli.commands:cli_evaluate_search",
    "bag": "beliefscene.cli.ros:cli_bag",
    "view": "beliefscene.cli.ros:cli_view",
    "lab": "beliefscene.cli.lab:cli_lab",
}


OUTPUT_FILES = {"convert", "evaluate", "predict", "ontology build", "ontology export", "search", "evaluate-search"}
"""Commands whose ``--out`` is a file; the others (generate, train, demo) write a folder."""
OUTPUT_SUFFIXES = {"convert": (".json", ".sparkdsg"), "predict": (".json", ".sparkdsg")}
"""File suffixes an ``--out`` may have (commands not listed write JSON whatever the name)."""


def _handler_key(args: argparse.Namespace) -> str:
    if args.command == "ontology":
        return f"ontology {args.ontology_command}"
    return str(args.command)


def check_outputs(args: argparse.Namespace) -> None:
    """Fail before any work when an output cannot be written (a folder where a file goes, below a file,
    read-only): ``--out`` of every command and ``predict --figures``."""
    from beliefscene.core.files import check_output_file, check_output_folder

    out = getattr(args, "out", None)
    allowed = OUTPUT_SUFFIXES.get(_handler_key(args))
    if out is not None and allowed and Path(out).suffix.lower() not in allowed:
        raise BeliefSceneError(f"--out must end in {' or '.join(allowed)} (the kind of file written)", out)
    if getattr(args, "figure", None) and Path(args.figure).suffix.lower() != ".png":
        raise BeliefSceneError("--figure must end in .png", args.figure)
    if out is not None:
        is_file = _handler_key(args) in OUTPUT_FILES
        check: Callable[[str], object] = check_output_file if is_file else check_output_folder
        check(out)
    if getattr(args, "figures", None):
        check_output_folder(args.figures)
    if getattr(args, "figure", None):
        check_output_file(args.figure)


BROKEN_PIPE_EXIT = 141
"""Exit code when the reader of the output went away (``beliefscene ... | head``): 128 + SIGPIPE, the
code of a Unix tool stopped by a closed pipe, and no message."""


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so the flush at exit of what is still buffered does not fail again."""
    with contextlib.suppress(OSError, ValueError):  # ValueError: no real file descriptor (captured output)
        null = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(null, sys.stdout.fileno())
        finally:
            os.close(null)


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # --help, --version and argument errors (already printed)
        return stop.code if isinstance(stop.code, int) else 2
    module_name, function_name = HANDLERS[_handler_key(args)].split(":")
    warnings.simplefilter("default", BeliefSceneWarning)
    warnings.formatwarning = lambda message, category, *_rest, **_kw: f"warning: {escape(str(message))}\n"
    try:
        check_arguments(args)
        check_outputs(args)
        handler = getattr(importlib.import_module(module_name), function_name)
        code = int(handler(args))
        sys.stdout.flush()  # a closed pipe shows here, not as a traceback at exit
        return code
    except BrokenPipeError:  # `beliefscene ... | head`: stop quietly, as Unix tools do
        _silence_stdout()
        return BROKEN_PIPE_EXIT
    except BeliefSceneError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
