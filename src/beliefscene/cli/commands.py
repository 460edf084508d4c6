"""The command handlers: one function ``cli_NAME(args) -> exit code`` per command of ``cli.main``.

Each handler imports the stages it runs when it runs, so building the parser stays light; the library
modules below hold no command-line code.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning, Issues, escape, listed
from beliefscene.core.files import atomic_write_text, staged_outputs

if TYPE_CHECKING:
    from beliefscene.navigation.beliefs import OntologyLike, SearchMapPredictor
    from beliefscene.navigation.evaluation import Building
    from beliefscene.navigation.search import SearchPlan
    from beliefscene.ontology.core import Ontology


def cli_generate(args: argparse.Namespace) -> int:
    """``beliefscene generate SOURCE ...``: build and write a dataset, print its summary."""
    from beliefscene.core.files import check_replaceable_folder
    from beliefscene.data.dataset import DATASET_FILES, build_from_scenes, build_procedural
    from beliefscene.io.registry import iter_source

    check_replaceable_folder(args.out, DATASET_FILES)
    if args.source == "procedural":
        if args.inputs:
            raise BeliefSceneError("generate procedural takes no input files (use --buildings)")
        dataset = build_procedural(
            args.buildings, args.out, args.seed, args.grid, args.samples_per_building, args.workers, not args.plain
        )
        issues = Issues()
    else:
        if not args.inputs:
            raise BeliefSceneError(f"generate {args.source} needs input files or folders")
        issues = Issues(strict=args.strict)
        scenes = iter_source(args.source, list(args.inputs), issues)
        dataset = build_from_scenes(
            scenes, args.out, args.source, args.seed, args.grid, args.samples_per_building, args.workers, issues
        )
    summary = dataset.meta["summary"]
    print(
        f"wrote {args.out}: {summary['buildings']} buildings, {summary['rooms']} rooms, "
        f"{summary['samples']} room samples (train/val/test {summary['splits']['train']}/"
        f"{summary['splits']['val']}/{summary['splits']['test']}), grid {summary['grid']}, "
        f"{summary['disk_bytes'] / 1e6:.1f} MB"
    )
    if issues.summary():
        print(issues.summary())
    return 0


def cli_convert(args: argparse.Namespace) -> int:
    """``beliefscene convert INPUT --out SCENE.json [--strict]``: any source -> scene JSON; ``--out
    GRAPH.sparkdsg``: -> a spark_dsg graph (``io.dsg_writer.scene_to_dsg``; the placed blind nodes of a
    completed scene become predicted objects)."""
    from beliefscene.io.dsg_writer import add_predictions, save_dsg, scene_to_dsg
    from beliefscene.io.kinds import DSG_SUFFIX
    from beliefscene.io.registry import describe, load_any
    from beliefscene.io.scene_json import save_scene

    issues = Issues(strict=bool(getattr(args, "strict", False)))
    scene = load_any(args.input, issues)
    if Path(args.out).suffix.lower() == DSG_SUFFIX:
        graph, rooms = scene_to_dsg(scene)
        add_predictions(graph, scene, rooms=rooms)
        save_dsg(graph, args.out)
    else:
        save_scene(scene, args.out)
    for line in describe(scene):
        print(escape(line))
    if issues.summary():
        print(issues.summary())
    print(f"wrote {args.out}")
    return 0


def cli_info(args: argparse.Namespace) -> int:
    """``beliefscene info DATA [--json]``."""
    from beliefscene.data.dataset import load_dataset, summarise

    dataset = load_dataset(args.data)
    summary = summarise(dataset)
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{summary['path']}: {summary['source']} data, grid {summary['grid']}, {len(summary['classes'])} classes")
    print(f"  {summary['buildings']} buildings, {summary['rooms']} rooms, {summary['objects']} objects")
    print(f"  {summary['samples']} room samples in {summary['graph_samples']} building samples")
    print("  splits (room samples): " + ", ".join(f"{k} {v}" for k, v in summary["splits"].items()))
    top = sorted(summary["objects_per_class"].items(), key=lambda kv: -kv[1])[:10]
    print("  most frequent classes: " + ", ".join(f"{c} {n}" for c, n in top))
    return 0


def cli_train(args: argparse.Namespace) -> int:
    """``beliefscene train --data D --out R [--model M] [--preset P] ...``."""
    import os

    from beliefscene.data.dataset import load_dataset
    from beliefscene.learning.run import RunFolder
    from beliefscene.learning.train import RUN_FLAGS, TrainConfig, pick_device, resume_config, train

    run = Path(args.out)
    rank = int(os.environ.get("RANK", "0"))  # under torchrun only rank 0 writes the run folder
    if args.resume:
        config = resume_config(run, args.data, args.epochs, {flag: vars(args)[flag] for flag in RUN_FLAGS})
    else:
        # only rank 0 looks: a later rank would find the config rank 0 just wrote, stop, and leave rank 0
        # waiting for it forever
        if rank == 0 and RunFolder(run).config.is_file():
            raise BeliefSceneError("a run already exists here; use --resume to continue or another --out", run)
        config = TrainConfig.for_model(
            load_dataset(args.data),
            args.model,
            args.preset,
            seed=args.seed,
            ontology=args.ontology,
            init=args.init,
            epochs=args.epochs,
            batch_size=args.batch_size,
            lr=args.lr,
            loss=args.loss,
            search_weight=args.search_weight,
        )
    summary = train(config, run, resume=args.resume, device=pick_device(args.device))
    if rank == 0:
        print(
            f"run {run}: {summary['epochs']} epochs, best validation {config.loss} {summary['best_val_loss']:.6f} "
            f"at epoch {summary['best_epoch']}; checkpoints best.pt / last.pt, curve training_curve.png"
        )
    return 0


def cli_evaluate(args: argparse.Namespace) -> int:
    """``beliefscene evaluate --run R --data D [--split S] --out REPORT.json``."""
    from beliefscene.learning.evaluate import evaluate_run, format_tables

    report = evaluate_run(args.run, args.data, args.split)
    atomic_write_text(args.out, json.dumps(report, indent=1) + "\n")
    print(format_tables(report))
    print(f"\nreport written to {args.out}")
    return 0


def cli_predict(args: argparse.Namespace) -> int:
    """``beliefscene predict [--run R] SCENE --out OUT.json [--figures DIR] [--threshold T] [--propose P] [--bf16]``."""
    from beliefscene.composition.compose import count_placed
    from beliefscene.composition.proposals import PROPOSAL_PROBABILITY
    from beliefscene.io.completion_file import write_completion, write_dsg_completion
    from beliefscene.io.dsg import from_dsg, load_graph
    from beliefscene.io.kinds import is_dsg_file, writes_dsg
    from beliefscene.io.scene_json import load_scene
    from beliefscene.learning.inference import load_run
    from beliefscene.pipeline.complete import FIGURES_LIMIT, complete_scene, has_blind_nodes, write_figures

    issues = Issues()
    graph = None  # the input spark_dsg graph, kept to write a completed graph (issue 11)
    if is_dsg_file(args.scene):
        graph = load_graph(args.scene)
        scene = from_dsg(graph, Path(args.scene).stem, args.scene, issues)
    else:
        scene = load_scene(args.scene, issues)
    predictor = load_run(args.run, bfloat16=args.bf16)
    completion = complete_scene(  # unknown labels are mapped by meaning there, unless --strict-labels
        scene, predictor, args.propose, source=args.scene, open_vocabulary=not args.strict_labels
    )
    for line in completion.labels:
        print(escape(line))
    if issues.unknown_labels and not completion.labels:
        warnings.warn(f"{args.scene}: {issues.unknown_labels_line()}", BeliefSceneWarning, stacklevel=2)
    if not has_blind_nodes(completion.input):
        if args.propose == "never":
            why = "--propose never"
        else:
            why = f"no class is likely enough to propose (P >= {PROPOSAL_PROBABILITY})"
        message = f"the scene has no blind nodes and {why}: nothing to place; the heatmaps are written"
        warnings.warn(f"{args.scene}: {message}", BeliefSceneWarning, stacklevel=2)
    with staged_outputs():  # the completed scene, its heatmaps and the figures: all of them or none
        if writes_dsg(args.out, args.scene):  # a completed spark_dsg graph (docs/dsg.md) instead of scene JSON
            out, npz = write_dsg_completion(completion, args.out, graph)
        else:
            out, npz = write_completion(completion, args.out)
        if args.figures:
            limit = FIGURES_LIMIT if args.figures_limit is None else args.figures_limit
            figures = write_figures(completion, args.figures, args.threshold, limit)
    placed, unplaced = count_placed(completion.completed)
    rooms = len(completion.completed.rooms)
    proposed = f" ({completion.proposed} proposed)" if completion.proposed else ""
    print(f"completed {rooms} rooms: placed {placed} blind nodes{proposed}, {unplaced} left unplaced")
    print(f"{'graph' if writes_dsg(args.out, args.scene) else 'scene'} -> {out}\nheatmaps -> {npz}")
    if args.figures:
        print(f"figures -> {args.figures} ({len(figures)} files)")
    return 0


def cli_live(args: argparse.Namespace) -> int:
    """``beliefscene live --sub URL --pub URL [--run RUN] [--threads N] [--propose P]
    [--target LABEL] [--plan-pub URL] [--requests URL]``."""
    from beliefscene.io.dsg import spark
    from beliefscene.learning.inference import load_run
    from beliefscene.pipeline.live import MAX_MESSAGE_BYTES, LiveOptions, run_live, warm_up

    spark()
    options = LiveOptions(
        sub=args.sub,
        pub=args.pub,
        propose=args.propose,
        mesh=args.mesh,
        max_versions=args.max_versions,
        max_message_bytes=MAX_MESSAGE_BYTES if args.max_message_bytes is None else args.max_message_bytes,
        curve_keys=None if args.curve_keys is None else Path(args.curve_keys),
    )
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    predictor = load_run(args.run)
    warm_up(predictor)
    search = None
    if args.target is not None or args.requests is not None or args.plan_pub is not None:
        from beliefscene.pipeline.live_process import SearchProcess
        from beliefscene.pipeline.live_search import SearchOptions

        wanted = SearchOptions(args.target, args.plan_pub, args.requests, options.max_message_bytes)
        search = SearchProcess(wanted, args.run, args.threads)
    return run_live(options, predictor, search)


def cli_ontology_build(args: argparse.Namespace) -> int:
    """Build an ontology with ``--provider`` and write it to ``--out``."""
    from beliefscene.ontology.build import build_ontology
    from beliefscene.ontology.cache import QueryCache, default_cache_path
    from beliefscene.ontology.core import save_ontology
    from beliefscene.ontology.registry import make_provider

    provider = make_provider(args.provider, args.model, args.base_url)
    cache = QueryCache(args.cache or default_cache_path())
    command = shlex.join(["beliefscene", *sys.argv[1:]])
    ontology = build_ontology(provider, cache=cache, command=command)
    path = save_ontology(ontology, args.out)
    print(f"wrote {path}: {_summary(ontology)}; {cache.misses} queries, {cache.hits} from cache {cache.path}")
    return 0


def cli_ontology_export(args: argparse.Namespace) -> int:
    """Write the shipped default ontology to ``--out``."""
    from beliefscene.ontology.core import default_ontology, save_ontology

    ontology = default_ontology()
    path = save_ontology(ontology, args.out)
    print(f"wrote {path}: {_summary(ontology)}")
    return 0


def cli_demo(args: argparse.Namespace) -> int:
    """``beliefscene demo [--out DIR] [--retrain]``."""
    from beliefscene.cli.demo import run_demo

    run_demo(args.out, retrain=args.retrain)
    return 0


def _summary(ontology: Ontology) -> str:
    source = ontology.provenance
    return (
        f"{len(ontology.rooms)} room types x {len(ontology.classes)} classes, mean {ontology.matrix.mean():.2f}, "
        f"provider {source.get('provider')} ({source.get('model')})"
    )


def cli_search(args: argparse.Namespace) -> int:
    """``beliefscene search SCENE --target LABEL [--start ROOM|X,Y,Z] [--connectivity F] [--searched R,R]
    [--walked PATH.json] --out PLAN.json``."""
    from beliefscene.io.registry import load_any
    from beliefscene.learning.inference import load_run
    from beliefscene.navigation.planner import TIME_BUDGET_MS
    from beliefscene.navigation.search import SENSING_RADIUS_M, plan_search, plan_to_dict
    from beliefscene.navigation.session import read_walked
    from beliefscene.ontology.resolve import resolve_labels

    walked = [] if args.walked is None else read_walked(args.walked)  # a bad file fails before the slow reads
    searched = [room.strip() for room in args.searched.split(",") if room.strip()]
    scene = load_any(args.scene, Issues())
    scene, _matches = resolve_labels(scene, source=args.scene)
    predictor = None if args.run is None else load_run(args.run)
    radius = SENSING_RADIUS_M if args.sensing_radius is None else args.sensing_radius
    budget = TIME_BUDGET_MS if args.time_budget is None else args.time_budget
    result = plan_search(scene, args.target, args.start, radius, predictor, None, args.connectivity, args.scene, budget,
                         searched=searched, walked=walked)  # fmt: skip
    with staged_outputs():  # the plan and its figure, both or neither: a failed figure keeps the old plan
        atomic_write_text(args.out, json.dumps(plan_to_dict(result), indent=1) + "\n")
        if args.figure:
            from beliefscene.figures.plan import plot_plan

            plot_plan(scene, result, args.figure)
    for line in search_summary(result):
        print(escape(line))
    if args.figure:
        print(f"figure -> {args.figure}")
    print(f"plan -> {args.out}")
    return 0


def search_summary(result: SearchPlan) -> list[str]:
    """The lines ``search`` prints: target, connectivity, where to look first, the expected distance, and the
    rooms no path reaches with the probability they hold."""
    plan = result.plan
    source = result.connectivity.source + (" (guessed: touching boxes)" if result.connectivity.fallback else "")
    if result.connectivity.rules:
        source += "; rooms it leaves apart joined by " + ", ".join(result.connectivity.rules)
    lines = [f"target {result.target!r} -> class {result.target_class}; connectivity: {source}"]
    if result.observed:
        lines.append(f"a {result.target_class} is in the graph: {plan.waypoints[0].distance:.1f} m away in room "
                     f"{plan.waypoints[0].room}")  # fmt: skip
        return lines
    if result.informed:
        ranked = sorted(result.room_probabilities.items(), key=lambda kv: -kv[1])[:5]
        lines.append("most likely rooms: " + ", ".join(f"{room} {p:.2f}" for room, p in ranked))
    else:
        lines.append(f"nothing reads {result.target!r}: no room is likelier than another; uninformed sweep, "
                     "nearest room first")  # fmt: skip
    if result.searched or result.walked:
        rooms = f"rooms {', '.join(result.searched)} searched" if result.searched else "no room searched"
        lines.append(f"covered without seeing it: {rooms}, {result.walked} walked positions (lowered by Bayes' rule, "
                     f"detection {result.detection_probability:g})")  # fmt: skip
    lines.append(f"visit order: {' -> '.join(plan.room_order)}")
    if result.check is not None and result.check.expected_m:  # hedging.check_orders
        judged = ", ".join(f"{name} {m:.1f} m" for name, m in result.check.expected_m.items())
        lines.append(f"order checked: {result.check.chosen} (expected under the check's beliefs: {judged})")
    total = plan.waypoints[-1].distance if plan.waypoints else 0.0
    kind = "exact" if plan.exact else "local-search" if result.informed else "nearest-room sweep"
    method = f"{kind} order in {plan.planning_ms:.0f} ms, budget {plan.time_budget_ms:g} ms"
    part = ""
    if plan.unreachable:
        part = f" for the reachable part, which holds P = {result.reachable_probability:.2f}"
    lines.append(f"expected distance until found {plan.expected_distance:.1f} m{part} ({method}); "
                 f"{len(plan.waypoints)} waypoints, {total:.1f} m to cover every reachable room")  # fmt: skip
    if plan.unreachable:
        held = listed([f"{r} {result.room_probabilities.get(r, 0.0):.2f}" for r in plan.unreachable])
        lines.append(f"unreachable from {result.start_room}: {len(plan.unreachable)} rooms ({held})")
    return lines


MAX_SEARCH_EPISODES = 100_000
"""``evaluate-search`` refuses more episodes without ``--force`` (about a day at ``EPISODE_SECONDS``)."""
EPISODE_SECONDS = 1.2
"""Seconds of one ``evaluate-search`` episode (every method planned once), for the estimate printed before
the run: Allensville, 22 episodes, on a shared 2-core CPU (1.2 s each; larger buildings take longer)."""


def duration(seconds: float) -> str:
    """``seconds`` in the largest unit that keeps it at 1 or more: ``40 s``, ``3.2 min``, ``5.1 h``, ``2.3 days``,
    ``76 years``."""
    for unit, size in (("years", 365 * 86400.0), ("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.2g} {unit}" if seconds < 10 * size else f"{seconds / size:,.0f} {unit}"
    return f"{seconds:.0f} s"


def _online(
    buildings: list[Building],
    predictor: SearchMapPredictor,
    ontology: OntologyLike,
    seeds: list[int],
    radius: float,
    starts: int | None,
    total: int,
    view: str,
) -> dict[str, object]:
    """The report's ``online`` section: every building's episodes in the closed loop (``navigation.online``)."""
    from tqdm import tqdm

    from beliefscene.navigation.online import evaluate_online, online_report

    per_building = {}
    with tqdm(total=total, desc="closed-loop episodes", unit="episode") as bar:
        for b in buildings:
            per_building[b.scene.id] = evaluate_online(b, predictor, ontology, seeds, radius, starts, bar.update, view)
    return online_report(per_building, view)


def cli_evaluate_search(args: argparse.Namespace) -> int:
    """``beliefscene evaluate-search --data BUILDING... [--connectivity F...] --out REPORT.json``."""
    from tqdm import tqdm

    from beliefscene.io.registry import load_any
    from beliefscene.learning.inference import load_run
    from beliefscene.navigation.connectivity import connectivity_for
    from beliefscene.navigation.evaluation import (
        Building,
        episode_count,
        evaluate_building,
        format_report,
        report,
        target_classes,
    )
    from beliefscene.navigation.room_calibration import RoomClaims, calibration_line, calibration_summary, room_claims
    from beliefscene.navigation.search import SENSING_RADIUS_M
    from beliefscene.ontology import default_ontology
    from beliefscene.ontology.resolve import resolve_labels

    radius = SENSING_RADIUS_M if args.sensing_radius is None else args.sensing_radius
    files = list(args.connectivity or [])
    if files and len(files) != len(args.data):
        raise BeliefSceneError(f"--connectivity names {len(files)} files for {len(args.data)} buildings")
    buildings = []
    for i, path in enumerate(args.data):
        scene, _matches = resolve_labels(load_any(path, Issues()), source=path)  # as `search` reads them
        if not target_classes(scene):
            raise BeliefSceneError("no object of a class to search for in the building: no episodes", path)
        buildings.append(Building(scene, connectivity_for(scene, files[i] if files else None, path)))
    total = sum(episode_count(b.scene, args.seeds, args.starts) for b in buildings)
    cost = f"{total:,} episodes, about {duration(total * EPISODE_SECONDS)} (~{EPISODE_SECONDS:g} s per episode)"
    if total > MAX_SEARCH_EPISODES and not args.force:
        raise BeliefSceneError(f"{cost}: more than the limit of {MAX_SEARCH_EPISODES:,}; fewer --seeds or "
                               "--starts, or --force to run them")  # fmt: skip
    print(f"evaluate-search: {len(buildings)} building{'s' * (len(buildings) != 1)}, {cost}", flush=True)
    predictor, ontology = load_run(args.run), default_ontology()
    seeds = list(range(args.seeds))
    per_building = {}
    with tqdm(total=total, desc="search episodes", unit="episode") as bar:
        for building in buildings:
            per_building[building.scene.id] = evaluate_building(
                building, predictor, ontology, seeds, radius, args.starts, progress=bar.update
            )
    result = report(per_building, radius, seeds)
    if args.online:
        result["online"] = _online(buildings, predictor, ontology, seeds, radius, args.starts, total, args.online_view)
    claims = RoomClaims.joined([room_claims(b.scene, ontology, seeds) for b in buildings])
    result["room_calibration"] = calibration_summary(claims)  # P(target in room) against the episodes' rooms
    atomic_write_text(args.out, json.dumps(result, indent=1) + "\n")
    print(format_report(result))
    print(calibration_line(result["room_calibration"]))
    if args.online:
        from beliefscene.navigation.online import format_online

        print("\n" + format_online(result["online"], result["buildings"]))
    print(f"\nreport written to {args.out}")
    return 0
