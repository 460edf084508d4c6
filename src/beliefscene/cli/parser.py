"""The argument parser of the ``beliefscene`` command line (``build_parser``): one builder per command group,
the argparse types of the options, and ``Registry``, the choices an option reads from a registry of the
package when they are needed (``docs/design.md`` section 9)."""

from __future__ import annotations

import argparse
import importlib
import math
import re
from collections.abc import Callable, Iterator
from typing import Any, NoReturn

from beliefscene.cli.ros import add_ros
from beliefscene.core.grid import DEFAULT_GRID, MAX_GRID, MIN_GRID


class Registry:
    """The choices of an option, read from registries of the package (``"module:NAME"``: a dict keyed by
    name, or a tuple of names) the first time they are needed, so building the parser imports nothing
    heavy and a new registry entry needs no edit here. ``describe`` turns an entry into its ``--help``
    line; ``extra`` adds choices that are not registry entries (name -> line)."""

    def __init__(
        self, *paths: str, describe: Callable[[Any], str] | None = None, extra: dict[str, str] | None = None
    ) -> None:
        self.paths = paths
        self.describe = describe
        self.extra = dict(extra or {})
        self._lines: dict[str, str] | None = None

    def lines(self) -> dict[str, str]:
        """Name -> help line (maybe empty) of every choice, in registry order."""
        if self._lines is None:
            lines: dict[str, str] = {}
            for path in self.paths:
                module, name = path.split(":")
                registry = getattr(importlib.import_module(module), name)
                for key in registry:
                    entry = registry[key] if isinstance(registry, dict) else None
                    lines[key] = self.describe(entry) if self.describe is not None and entry is not None else ""
            self._lines = {**lines, **self.extra}
        return self._lines

    def help(self) -> str:
        """The choices for ``--help``: ``name (line); ...``, or ``name, ...`` when no entry has a line."""
        lines = self.lines()
        if not any(lines.values()):
            return ", ".join(lines)
        return "; ".join(f"{name} ({line})" if line else name for name, line in lines.items())

    def __contains__(self, name: object) -> bool:
        return name in self.lines()

    def __iter__(self) -> Iterator[str]:
        return iter(self.lines())

    def __len__(self) -> int:
        return len(self.lines())


def first_line(entry: Any) -> str:
    """A registry entry's description: the first line of its docstring."""
    return (entry.__doc__ or "").strip().split("\n")[0].rstrip(".")


def values_line(entry: dict[str, Any]) -> str:
    """A preset's description: its values."""
    return ", ".join(f"{key} {value}" for key, value in entry.items())


def registry_argument(
    parser: argparse.ArgumentParser, *flags: str, registry: Registry, choose: bool = True, **kwargs: Any
) -> argparse.Action:
    """``parser.add_argument`` whose choices (unless not ``choose``) and help list come from ``registry``."""
    action = parser.add_argument(*flags, choices=registry if choose else None, **kwargs)
    action.registry = registry  # type: ignore[attr-defined]  # read by HelpFormatter
    return action


class HelpFormatter(argparse.HelpFormatter):
    """Argparse's formatter; an option made by ``registry_argument`` lists its registry's entries."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        registry = getattr(action, "registry", None)
        if registry is None:
            return action.help
        return f"{action.help}: {registry.help().replace('%', '%%')}"


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line ``error: ...`` (exit 2), as every other failure; a value
    such as ``-3.6,1.5,0.1`` (``search --start X,Y,Z`` with x below 0) is a value, not an unknown option."""

    NEGATIVE_VALUE = re.compile(r"^-\d+$|^-\d*\.\d+$|^-\.?\d[\d.]*(,-?\.?\d[\d.]*)+$")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = self.NEGATIVE_VALUE  # argparse's own rule, with points added

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {self.prog}: {message} (see --help)\n")


def _integer(text: str, minimum: int, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, not {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"must be {what}, not {value}")
    return value


def positive_int(text: str) -> int:
    """An argparse type: an integer of at least 1."""
    return _integer(text, 1, "at least 1")


def non_negative_int(text: str) -> int:
    """An argparse type: an integer of at least 0."""
    return _integer(text, 0, "0 or more")


def grid_size(text: str) -> int:
    """An argparse type: cells per side, ``MIN_GRID`` to ``MAX_GRID``."""
    value = _integer(text, MIN_GRID, f"between {MIN_GRID} and {MAX_GRID}")
    if value > MAX_GRID:
        raise argparse.ArgumentTypeError(f"must be between {MIN_GRID} and {MAX_GRID}, not {value}")
    return value


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, not {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, not {text}")
    return value


def positive_float(text: str) -> float:
    """An argparse type: a finite number above 0."""
    value = _number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be above 0, not {text}")
    return value


def non_negative_float(text: str) -> float:
    """An argparse type: a finite number of at least 0."""
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, not {text}")
    return value


def unit_float(text: str) -> float:
    """An argparse type: a finite number in [0, 1]."""
    value = _number(text)
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1, not {text}")
    return value


def device_name(text: str) -> str:
    """An argparse type: ``auto``, ``cpu``, ``cuda``, ``cuda:N`` or ``mps``, and the device must exist."""
    match = re.fullmatch(r"(auto|cpu|cuda|mps)(?::(\d+))?", text)
    if match is None or (match.group(2) is not None and match.group(1) != "cuda"):
        raise argparse.ArgumentTypeError(f"unknown device {text!r} (use auto, cpu, cuda, cuda:N or mps)")
    if match.group(1) == "cuda":
        import torch

        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        index = int(match.group(2) or 0)
        if index >= count:
            found = f"only {count} CUDA devices" if count else "no CUDA device (torch.cuda.is_available() is False)"
            raise argparse.ArgumentTypeError(f"{text} asked for, but this machine has {found}")
    if match.group(1) == "mps":
        import torch

        if not torch.backends.mps.is_available():
            raise argparse.ArgumentTypeError("mps asked for, but this machine has no MPS device")
    return text


Subcommands = argparse._SubParsersAction  # what add_subparsers returns


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="beliefscene",
        description="Commonsense scene composition on Belief Scene Graphs: heatmaps and blind-node placement.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in (
        _add_generate,
        _add_convert_info,
        _add_train,
        _add_evaluate,
        _add_predict_live,
        _add_search,
        _add_ontology,
        _add_demo,
        _add_lab,
    ):
        add(sub)
    add_ros(sub, positive_int, positive_float)
    return parser


def _add_generate(sub: Subcommands) -> None:
    """``beliefscene`` subcommands: a heatmap dataset from scene graphs."""
    gen = sub.add_parser("generate", help="build a heatmap dataset from a source of scene graphs")
    procedural = {"procedural": "the embedded default data: --buildings N generated buildings, no input files"}
    sources = Registry("beliefscene.io.registry:SOURCES", describe=lambda source: source.description, extra=procedural)
    registry_argument(gen, "source", registry=sources, metavar="SOURCE", help="where the scene graphs come from")
    gen.add_argument("inputs", nargs="*", help="input files or folders (not for procedural)")
    gen.add_argument("--out", required=True, help="dataset folder to write")
    gen.add_argument("--buildings", type=positive_int, default=200, help="procedural: number of buildings")
    gen.add_argument(
        "--seed", type=non_negative_int, default=0, help="seed of the buildings, augmentations and samples"
    )
    gen.add_argument("--grid", type=grid_size, default=DEFAULT_GRID, help="heatmap cells per side (S)")
    gen.add_argument("--samples-per-building", type=positive_int, default=4, help="BSG samples drawn per building")
    gen.add_argument("--workers", type=non_negative_int, default=0, help="processes (0 = all cores)")
    gen.add_argument("--strict", action="store_true", help="stop at the first bad object instead of skipping")
    gen.add_argument(
        "--plain",
        action="store_true",
        help="procedural: rule-furnished buildings without the domain randomisation (realism) of the default",
    )


def _add_convert_info(sub: Subcommands) -> None:
    """``beliefscene`` subcommands: scene-file conversion and dataset summaries."""
    conv = sub.add_parser("convert", help="convert a .house / .npz / scene JSON to scene JSON")
    conv.add_argument("input", help=".house, .npz, .json or spark_dsg file")
    conv.add_argument("--out", required=True, help="scene JSON to write (.sparkdsg: a spark_dsg graph)")
    conv.add_argument("--strict", action="store_true", help="stop at the first bad object instead of skipping")

    info = sub.add_parser("info", help="summarise a dataset")
    info.add_argument("data", help="dataset folder")
    info.add_argument("--json", action="store_true", help="print one JSON object")


def _add_train(sub: Subcommands) -> None:
    """``beliefscene`` subcommands: training, its recipe and model."""
    train = sub.add_parser("train", help="train a CECI model")
    train.add_argument("--data", required=True, help="dataset folder written by `beliefscene generate`")
    train.add_argument("--out", required=True, help="run folder")
    models = Registry("beliefscene.learning.models:MODELS", describe=first_line)
    registry_argument(train, "--model", registry=models, default=None, metavar="MODEL",
                      help="model (default: the shipped architecture, models.SHIPPED_ARCHITECTURE)")  # fmt: skip
    presets = Registry("beliefscene.learning.train:PRESETS", describe=values_line)
    registry_argument(train, "--preset", registry=presets, default=None, metavar="PRESET",
                      help="training recipe (default: fast, train.DEFAULT_PRESET)")  # fmt: skip
    train.add_argument("--epochs", type=positive_int, default=None, help="maximum epochs (default: the preset's)")
    train.add_argument(
        "--batch-size", type=positive_int, default=None, help="building samples per batch (default: preset)"
    )
    train.add_argument("--lr", type=positive_float, default=None, help="learning rate (default: the preset's)")
    losses = Registry("beliefscene.learning.train:LOSSES")
    registry_argument(train, "--loss", registry=losses, default=None, metavar="LOSS",
                      help="training loss (default: the preset's)")  # fmt: skip
    train.add_argument("--seed", type=non_negative_int, default=0, help="seed of the initialisation and batch order")
    train.add_argument(
        "--search-weight",
        type=non_negative_float,
        default=None,
        help="weight of the search loss (models with a search head; 0.1)",
    )
    ontology = "ontology JSON for ont / conv-ont, or 'data' for the training split's (default: shipped)"
    train.add_argument("--ontology", default=None, help=ontology)
    train.add_argument(
        "--init",
        default=None,
        help="fine-tune: start from the weights of this run folder, or 'shipped' (the packaged model); "
        "the model and its sizes are that run's",
    )
    train.add_argument("--resume", action="store_true", help="continue an interrupted run in --out")
    train.add_argument("--device", default="auto", type=device_name, help="auto, cpu, cuda, cuda:N")


def _add_evaluate(sub: Subcommands) -> None:
    """``beliefscene`` subcommands: a run against the baselines."""
    ev = sub.add_parser("evaluate", help="evaluate a run against the prior and uniform baselines")
    ev.add_argument("--run", required=True)
    ev.add_argument("--data", required=True)
    splits = Registry("beliefscene.data.dataset:SPLITS", extra={"all": "every sample, e.g. of a held-out dataset"})
    registry_argument(ev, "--split", registry=splits, default="test", metavar="SPLIT", help="samples to evaluate")
    metrics = Registry("beliefscene.learning.metrics:ROOM_METRICS", "beliefscene.learning.metrics:OBJECT_METRICS")
    registry_argument(ev, "--out", registry=metrics, choose=False, required=True,
                      help="report JSON: mean, variance, skewness and kurtosis of each metric")  # fmt: skip


def _add_predict_live(sub: Subcommands) -> None:
    """``beliefscene`` subcommands: completing one scene, or a robot's stream."""
    pred = sub.add_parser("predict", help="complete a scene graph: heatmaps and blind-node positions")
    pred.add_argument("--run", default=None, help="run folder (default: the shipped model)")
    pred.add_argument("scene")
    pred.add_argument("--out", required=True,
                      help="completed scene JSON (.sparkdsg: a spark_dsg graph; docs/dsg.md)")  # fmt: skip
    pred.add_argument("--figures", default=None, help="folder for PNG/HTML figures")
    pred.add_argument("--figures-limit", type=positive_int, default=None, metavar="K",
                      help="per-room figures for up to K rooms (default 50; above it the floor plan only)")  # fmt: skip
    pred.add_argument("--threshold", type=unit_float, default=None, help="figures: the layout's 'empty' threshold")
    propose = Registry("beliefscene.pipeline.complete:PROPOSE_MODES", describe=str)
    registry_argument(pred, "--propose", registry=propose, default="auto", metavar="WHEN",
                      help="propose blind nodes from the ontology")  # fmt: skip
    pred.add_argument("--strict-labels", action="store_true",
                      help="ignore labels outside the synonym table (do not map them by meaning)")  # fmt: skip
    pred.add_argument("--bf16", action="store_true",
                      help="run the model in bfloat16 (about 2x faster on CPUs with AMX or AVX-512 BF16)")  # fmt: skip

    live = sub.add_parser("live", help="complete a robot's spark_dsg graphs as they stream in (ZMQ, Hydra)")
    live.add_argument("--sub", required=True, help="ZMQ URL to receive graphs from (connects), e.g. tcp://HOST:PORT")
    live.add_argument("--pub", required=True, help="ZMQ URL to publish completed graphs on (binds)")
    live.add_argument("--run", default=None, help="run folder (default: the shipped model)")
    live.add_argument("--threads", type=positive_int, default=None, help="torch CPU threads (default: torch's)")
    registry_argument(live, "--propose", registry=propose, default="auto", metavar="WHEN",
                      help="propose blind nodes from the ontology")  # fmt: skip
    live.add_argument("--mesh", action="store_true", help="include the mesh in the published graphs")
    live.add_argument("--max-versions", type=positive_int, default=None,
                      help="stop after N versions (decoded messages; skipped ones do not count)")  # fmt: skip
    live.add_argument("--max-message-bytes", type=positive_int, default=None, metavar="N",
                      help="refuse larger messages (ZMQ_MAXMSGSIZE; default 64 MiB)")  # fmt: skip
    live.add_argument("--curve-keys", default=None, metavar="DIR",
                      help="CURVE on --pub: DIR/server.key_secret, DIR/clients/*.key (docs/dsg.md)")  # fmt: skip
    live.add_argument("--target", default=None, metavar="LABEL",
                      help="plan the search for LABEL on every version (docs/usage.md, live search)")  # fmt: skip
    live.add_argument("--plan-pub", default=None, metavar="URL",
                      help="ZMQ URL to publish the plans on (binds; JSON beliefscene.plan/1)")  # fmt: skip
    live.add_argument("--requests", default=None, metavar="URL",
                      help="ZMQ URL for JSON requests (binds; REQ clients): target, position, status")  # fmt: skip


def start_point(text: str) -> str | tuple[float, float, float]:
    """An argparse type: ``X,Y,Z`` metres, or a room id."""
    parts = text.split(",")
    if len(parts) != 3:
        return text
    try:
        x, y, z = (float(part) for part in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a room id or X,Y,Z in metres, not {text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite point")
    return (x, y, z)


def _add_search(sub: Subcommands) -> None:
    """``beliefscene`` subcommands: finding an object in a building, and evaluating that."""
    se = sub.add_parser("search", help="plan the search for an object in a building (metres, through doors)")
    se.add_argument("scene", help="scene graph: scene JSON, .house, .npz, .sparkdsg / Spark-DSG JSON")
    se.add_argument("--target", required=True, help="what to find: a class, a synonym or any everyday label")
    se.add_argument("--start", type=start_point, default=None, metavar="ROOM_ID|X,Y,Z",
                    help="where the robot is (default: the first room)")  # fmt: skip
    se.add_argument("--connectivity", default=None,
                    help="Gibson building.yaml or Matterport *_connectivity.json (default: beside it)")  # fmt: skip
    se.add_argument("--sensing-radius", type=positive_float, default=None,
                    help="metres (default 1.0, search.SENSING_RADIUS_M)")  # fmt: skip
    se.add_argument("--run", default=None, help="run folder (default: the shipped model)")
    se.add_argument("--time-budget", type=non_negative_float, default=None, metavar="MS",
                    help="planning budget in ms of each order planned (the search checks three): the exact "
                    "order where it fits, else local search (default planner.TIME_BUDGET_MS, 50)")  # fmt: skip
    se.add_argument("--searched", default="", metavar="ROOM,ROOM",
                    help="rooms searched without seeing it (lowered by Bayes' rule, navigation.session)")  # fmt: skip
    se.add_argument("--walked", default=None, metavar="PATH.json",
                    help="JSON list of [x, y, z] positions walked without seeing it (spots near lowered)")  # fmt: skip
    se.add_argument("--out", required=True, help="plan JSON (beliefscene.plan/1)")
    se.add_argument("--figure", default=None, help="PNG of the plan on the floor plan")

    es = sub.add_parser("evaluate-search", help="evaluate the building search against baselines on buildings")
    es.add_argument("--data", nargs="+", required=True, metavar="BUILDING", help="scene graph files")
    es.add_argument("--connectivity", nargs="*", default=None, metavar="FILE",
                    help="one connectivity file per building, in order (default: found beside each)")  # fmt: skip
    es.add_argument("--seeds", type=positive_int, default=3, help="hiding seeds per episode (default 3)")
    es.add_argument("--starts", type=positive_int, default=None, help="start rooms per target (default: all)")
    es.add_argument("--sensing-radius", type=positive_float, default=None,
                    help="metres (default 1.0, search.SENSING_RADIUS_M)")  # fmt: skip
    es.add_argument("--run", default=None, help="run folder (default: the shipped model)")
    es.add_argument("--online", action="store_true",
                    help="also the closed loop: walk, see, replan on entering each room")  # fmt: skip
    registry_argument(es, "--online-view", registry=Registry("beliefscene.navigation.online:VIEWS"), default="path",
                      help="with --online, what the robot sees of the objects besides the target")  # fmt: skip
    es.add_argument("--out", required=True, help="report JSON")
    es.add_argument("--force", action="store_true",
                    help="run even more episodes than the limit (the refusal states both)")  # fmt: skip


def _add_ontology(sub: Subcommands) -> None:
    """``beliefscene`` subcommands: building and exporting Omega."""
    onto = sub.add_parser("ontology", help="spatial ontology (room type x class matrix)")
    onto_sub = onto.add_subparsers(dest="ontology_command", required=True, metavar="ACTION")
    ob = onto_sub.add_parser("build", help="build an ontology with an LLM or embedding provider")
    providers = Registry("beliefscene.ontology.registry:PROVIDERS")
    registry_argument(ob, "--provider", registry=providers, required=True, metavar="PROVIDER", help="scorer")
    ob.add_argument("--model", default=None, help="model name or GGUF path (provider default if omitted)")
    ob.add_argument("--out", required=True)
    ob.add_argument("--base-url", default=None, help="server URL for ollama / openai providers")
    ob.add_argument("--cache", default=None, help="query cache file (default: user cache folder)")
    oe = onto_sub.add_parser("export", help="write the shipped default ontology")
    oe.add_argument("--out", required=True)


def _add_demo(sub: Subcommands) -> None:
    """``beliefscene`` subcommands: the main job end to end."""
    demo = sub.add_parser("demo", help="the main job end to end: data, model, evaluation, one completed building")
    demo.add_argument("--out", default="beliefscene-demo")
    demo.add_argument("--retrain", action="store_true", help="train a model instead of using the shipped one")


def _add_lab(sub: Subcommands) -> None:
    """``beliefscene lab NAME [ARGS]``: the experiments that rebuild what the package ships."""
    lab = sub.add_parser("lab", help="rebuild a shipped table or model (calibration, frequencies, ...)")
    experiments = Registry("beliefscene.lab:COMMANDS", describe=lambda command: command.summary)
    registry_argument(lab, "experiment", registry=experiments, metavar="NAME", help="the experiment")
    lab.add_argument("lab_args", nargs=argparse.REMAINDER, metavar="ARGS", help="its arguments (NAME --help)")


def _version() -> str:
    from beliefscene import __version__

    return __version__
