"""``beliefscene bag`` and ``beliefscene view``: ROS 2 bags in and out, and the Foxglove view (``docs/ros2.md``).
Their parsers are added by ``add_ros`` (``cli.parser``); the handlers import the ``[ros]`` extra lazily."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from beliefscene.core.errors import BeliefSceneError, Issues, escape


def add_ros(
    sub: Any,
    positive_int: Callable[[str], int],
    positive_float: Callable[[str], float],
) -> None:
    """``beliefscene`` subcommands: ``bag`` and ``view`` (the argparse types are ``cli.parser``'s)."""
    bag = sub.add_parser("bag", help="complete the scene graphs of a Hydra-ROS bag into a new ROS 2 bag")
    bag.add_argument("bag_in", metavar="IN", help="rosbag2 folder (MCAP or SQLite) with hydra_msgs/msg/DsgUpdate")
    bag.add_argument("--out", required=True, help="rosbag2 folder to write (new, empty or an earlier output)")
    bag.add_argument("--target", default=None, metavar="LABEL", help="also plan the search for LABEL per version")
    every = bag.add_mutually_exclusive_group()
    every.add_argument("--every", type=positive_int, default=None, metavar="N", help="complete every N-th version")
    every.add_argument("--period", type=positive_float, default=None, metavar="S",
                       help="complete at most one version per S seconds of bag time")  # fmt: skip
    bag.add_argument("--topic", action="append", default=[], help="graph topic to read (default: every DsgUpdate)")
    bag.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="storage of the output bag")
    bag.add_argument("--run", default=None, help="run folder (default: the shipped model)")
    bag.add_argument("--no-progress", action="store_true", help="no progress bar")

    view = sub.add_parser("view", help="show a Belief Scene Graph in Foxglove (WebSocket server, MCAP recording)")
    source = view.add_mutually_exclusive_group(required=True)
    source.add_argument("scene", nargs="?", default=None, help="scene file (any input predict reads)")
    source.add_argument("--sub", default=None, metavar="URL", help="ZMQ URL of a Hydra graph publisher (connects)")
    view.add_argument("--mcap", default=None, metavar="FILE", help="also record the stream into FILE (.mcap)")
    view.add_argument("--class", dest="heatmap_class", default=None, metavar="CLASS", help="heatmap class to show")
    view.add_argument("--target", default=None, metavar="LABEL", help="show the search plan for LABEL")
    view.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1)")
    view.add_argument("--port", type=int, default=8765, help="WebSocket port (default 8765; 0: any free port)")
    view.add_argument("--frame", default="map", help="frame id of the scene entities (default map)")
    view.add_argument("--strict-labels", action="store_true",
                      help="ignore labels outside the synonym table (do not map them by meaning)")  # fmt: skip
    view.add_argument("--duration", type=positive_float, default=None, metavar="S", help="stop after S seconds")
    view.add_argument("--run", default=None, help="run folder (default: the shipped model)")


def cli_bag(args: argparse.Namespace) -> int:
    """``beliefscene bag IN --out OUT [--target LABEL] [--every N | --period S] [--topic T] [--storage S]``."""
    from beliefscene.pipeline.bag import check_bag_arguments, complete_bag

    check_bag_arguments(args.bag_in, args.out, args.target)
    from beliefscene.learning.inference import load_run  # torch: seconds to import, so after the checks

    predictor = load_run(args.run)
    run = complete_bag(args.bag_in, args.out, predictor, args.target, args.every, args.period, args.storage,
                       args.topic, progress=not args.no_progress)  # fmt: skip
    written = ", ".join(f"{topic} {count}" for topic, count in sorted(run.written.items())) or "nothing"
    print(escape(f"{run.versions} graph versions read, {run.completed} completed, {run.skipped} not completed; "
                 f"{len(run.seen)} distinct warnings"))  # fmt: skip
    print(escape(f"bag -> {args.out} ({written})"))
    return 0


def cli_view(args: argparse.Namespace) -> int:
    """``beliefscene view SCENE | --sub URL [--mcap FILE] [--class C] [--target LABEL] [--port P]``."""
    from beliefscene.learning.inference import load_run
    from beliefscene.pipeline.view import Viewer, foxglove_module, run_view, run_view_stream

    foxglove_module()
    if args.mcap is not None and not str(args.mcap).lower().endswith(".mcap"):
        raise BeliefSceneError("--mcap must end in .mcap", args.mcap)
    predictor = load_run(args.run)
    if args.heatmap_class is not None and args.heatmap_class not in predictor.classes:
        raise BeliefSceneError(f"--class {args.heatmap_class!r} is not one of the model's classes")
    completion = None
    if args.scene is not None:
        from beliefscene.io.registry import load_any
        from beliefscene.pipeline.complete import complete_scene

        scene = load_any(args.scene, Issues())
        completion = complete_scene(scene, predictor, source=args.scene, open_vocabulary=not args.strict_labels)
    viewer = Viewer(args.host, args.port, args.mcap)
    try:
        if completion is not None:
            return run_view(viewer, completion, args.target, args.heatmap_class, predictor, args.frame, args.duration)
        return run_view_stream(viewer, args.sub, args.target, args.heatmap_class, predictor, args.frame, args.duration)
    finally:
        viewer.close()
