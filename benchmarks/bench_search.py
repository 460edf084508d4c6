"""Time the building search on a 50-room procedural building: the planner alone, and the whole ``plan_search``;
and the connectivity of Matterport navigation graphs of 50 / 200 / 1 000 viewpoints.

The generator's largest buildings have about 25 rooms, so the 50-room building is two procedural offices
side by side (the second 60 m east, its room ids prefixed ``b``), with a door mid-wall between every two
touching rooms (``portals.box_portal``: the generator leaves some rooms without a door, and a timing
wants every room reachable) and one walkway joining the two buildings' hallways. The target is a class the
building does not show (or the least common one). Prints the median and max over ``--runs`` and writes
``benchmarks/results/bench_search.json`` (with the planner's expected distance, so that a faster planner
can be checked for plans as good).

Navigation graphs (``--viewpoints``): a generated house of 4 m rooms in a square grid, ten viewpoints a room,
every viewpoint walkable from every other (the worst case: ``V (V - 1) / 2`` lines, most between rooms), read
by ``connectivity_for`` (the house's panoramas, the JSON graph, the bounded passages, the joining rules), and the
``TravelModel`` built on it; best of ``--graph-runs``.

    python benchmarks/bench_search.py [--runs 20] [--seed 0] [--viewpoints 50,200,1000]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import tempfile
import time
import warnings
from dataclasses import replace
from pathlib import Path

from beliefscene.core.files import atomic_write_text
from beliefscene.core.labels import CLASSES
from beliefscene.core.scene import Bounds, Room, SceneGraph
from beliefscene.io.common import adjacency_edges
from beliefscene.io.mp3d import load_house
from beliefscene.learning.inference import load_run
from beliefscene.navigation.beliefs import (
    half_size,
    presence_probabilities,
    room_beliefs,
    search_maps,
    with_presence,
)
from beliefscene.navigation.connectivity import connectivity_for
from beliefscene.navigation.planner import plan_independent
from beliefscene.navigation.portals import Connectivity, Portal, box_portal
from beliefscene.navigation.search import plan_search
from beliefscene.navigation.travel import TravelModel
from beliefscene.ontology import default_ontology
from beliefscene.procedural import generate_building

RESULTS = Path(__file__).resolve().parent / "results" / "bench_search.json"
OFFSET_M = 60.0
ROOM_M = 4.0
"""Side of a generated navigation-graph house's rooms."""
PER_ROOM = 10
"""Viewpoints a room of the generated navigation-graph house holds."""


def _shifted(room: Room, prefix: str, dx: float) -> Room:
    def move(box: Bounds) -> Bounds:
        return Bounds((box.min[0] + dx, box.min[1], box.min[2]), (box.max[0] + dx, box.max[1], box.max[2]))

    objects = tuple(
        replace(o, id=prefix + o.id, position=(o.position[0] + dx, o.position[1], o.position[2])) for o in room.objects
    )
    polygon = None if room.polygon is None else tuple((x + dx, y) for x, y in room.polygon)
    return replace(room, id=prefix + room.id, bounds=move(room.bounds), objects=objects, polygon=polygon)


def _office(rooms: int, seed: int) -> SceneGraph:
    """The first procedural office of at least ``rooms`` rooms from ``seed`` on."""
    while len((building := generate_building(seed, "office")).rooms) < rooms:
        seed += 1
    return building


def campus(seed: int, rooms: int = 50) -> tuple[SceneGraph, Connectivity]:
    """Two procedural offices joined by a walkway: ``rooms`` rooms in all, and their connectivity."""
    first = _office(rooms // 2, seed)
    second = _office(rooms - len(first.rooms), seed + 1000)
    second_rooms = tuple(_shifted(r, "b", OFFSET_M) for r in second.rooms[: rooms - len(first.rooms)])
    scene = SceneGraph(f"campus-{seed}", first.rooms + second_rooms, source="procedural")
    by_id = {room.id: room for room in scene.rooms}
    portals = [box_portal(by_id[x], by_id[y], "door") for x, y in adjacency_edges(scene.rooms)]
    a = next(r for r in first.rooms if r.type == "hallway")
    b = next(r for r in second_rooms if r.type == "hallway")
    ends = tuple((r.bounds.max[0] if r is a else r.bounds.min[0], (r.bounds.min[1] + r.bounds.max[1]) / 2,
                  r.bounds.min[2]) for r in (a, b))  # fmt: skip
    walkway = Portal((a.id, b.id), (ends[0], ends[1]), "passage", math.dist(ends[0], ends[1]))
    return scene, Connectivity((*portals, walkway), "procedural", False)


def navigation_house(folder: Path, viewpoints: int, rooms: int | None = None) -> Path:
    """A ``.house`` of ``rooms`` rooms (default ``viewpoints / PER_ROOM``; a square grid of ``ROOM_M`` rooms) and
    its navigation graph beside it, the viewpoints spread over the rooms. ``rooms`` given: every viewpoint
    walkable from every other (issue 32's case); else from those of its own room and the four next to it."""
    dense = rooms is not None
    rooms = rooms if rooms is not None else max(1, viewpoints // PER_ROOM)
    side = math.ceil(math.sqrt(rooms))
    size = side * ROOM_M
    extent = f"0 0 0  {size} {size} 2.5  0 0 0 0 0"
    lines = ["ASCII 1.1", f"H  nav  -  0 0 0 {rooms} 0 {viewpoints} 0 0 0  1  0 0 0 0 0  {extent}",
             f"L  0  {rooms}  -  0 0 1.25  {extent}"]  # fmt: skip
    for r in range(rooms):
        x0, y0 = (r % side) * ROOM_M, (r // side) * ROOM_M
        box = f"{x0} {y0} 0  {x0 + ROOM_M} {y0 + ROOM_M} 2.5"
        lines.append(f"R  {r} 0  0 0  b  {x0 + 2} {y0 + 2} 0  {box}  2.5  0 0 0 0")
    room_of = [v * rooms // viewpoints for v in range(viewpoints)]
    per_room = [room_of.count(r) for r in range(rooms)]
    graph = []
    for v, r in enumerate(room_of):
        k, n = v - room_of.index(r), per_room[r]
        x = (r % side) * ROOM_M + 0.4 + 3.2 * (k + 0.5) / n
        y = (r // side) * ROOM_M + 0.4 + 3.2 * ((k * 7) % n + 0.5) / n
        lines.append(f"P  p{v} {v} {r} 0  {x:.3f} {y:.3f} 1.5  0 0 0 0 0")
        pose = [1, 0, 0, round(x, 3), 0, 1, 0, round(y, 3), 0, 0, 1, 1.5, 0, 0, 0, 1]
        near = {r, r - side, r + side} | ({r - 1} if r % side else set()) | ({r + 1} if (r + 1) % side else set())
        walkable = [u != v and (dense or room_of[u] in near) for u in range(viewpoints)]
        graph.append({"image_id": f"p{v}", "pose": pose, "included": True, "unobstructed": walkable, "height": 1.5})
    house = folder / f"nav{viewpoints}-{rooms}.house"
    house.write_text("\n".join(lines) + "\n", encoding="utf-8")
    (folder / f"nav{viewpoints}-{rooms}_connectivity.json").write_text(json.dumps(graph), encoding="utf-8")
    return house


def navigation_graphs(sizes: list[int], runs: int) -> dict[str, dict[str, float]]:
    """Seconds (best of ``runs``) to read each navigation graph's connectivity and to build its travel model: a
    grid house of ``PER_ROOM`` viewpoints a room ("grid-V") and a 10-room house where all V are mutually
    walkable ("dense-V")."""
    out = {}
    with tempfile.TemporaryDirectory() as folder:
        for name, size, rooms in [(f"{kind}-{v}", v, 10 if kind == "dense" else None)
                                  for v in sizes for kind in ("grid", "dense")]:  # fmt: skip
            house = navigation_house(Path(folder), size, rooms)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                scene = load_house(house)
                read, build = [], []
                for _ in range(runs):
                    began = time.perf_counter()
                    connectivity = connectivity_for(scene, scene_path=house)
                    read.append(time.perf_counter() - began)
                    began = time.perf_counter()
                    TravelModel(scene, connectivity)
                    build.append(time.perf_counter() - began)
            out[name] = {"viewpoints": size, "rooms": len(scene.rooms), "portals": len(connectivity.portals),
                         "connectivity_s": round(min(read), 3), "travel_model_s": round(min(build), 3)}  # fmt: skip
            print(f"navigation graph {name}: {len(scene.rooms)} rooms, {len(connectivity.portals)} portals, "
                  f"connectivity {min(read):.2f} s, travel model {min(build):.2f} s")  # fmt: skip
    return out


def _target(scene: SceneGraph) -> str:
    seen = [o.class_name for room in scene.rooms for o in room.objects]
    missing = [c for c in CLASSES if c not in seen and c not in ("door", "window")]
    return missing[0] if missing else min(set(seen) - {None, "door", "window"}, key=seen.count) or "towel"


def _times(work: object, runs: int) -> list[float]:
    out = []
    for _ in range(runs):
        began = time.perf_counter()
        work()  # type: ignore[operator]
        out.append((time.perf_counter() - began) * 1000.0)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--viewpoints", default="50,200,1000", help="navigation-graph sizes (empty: none)")
    parser.add_argument("--graph-runs", type=int, default=3)
    args = parser.parse_args()
    sizes = [int(v) for v in args.viewpoints.split(",") if v.strip()]
    graphs = navigation_graphs(sizes, args.graph_runs)
    scene, connectivity = campus(args.seed)
    target = _target(scene)
    predictor, ontology = load_run(None), default_ontology()
    travel = TravelModel(scene, connectivity)
    presence = presence_probabilities(scene, target, ontology)
    maps = search_maps(scene, target, predictor)
    beliefs = with_presence(room_beliefs(scene, presence, maps, 1.0, predictor.grid, half_size(target)), presence)
    room = scene.rooms[0]
    start = ((room.bounds.min[0] + room.bounds.max[0]) / 2, (room.bounds.min[1] + room.bounds.max[1]) / 2, 0.0)
    cases = {
        "planner (plan_independent, beliefs given)": lambda: plan_independent(start, room.id, beliefs, travel),
        "plan_search (beliefs, model, planner)": lambda: plan_search(
            scene, target, room.id, predictor=predictor, ontology=ontology, connectivity=connectivity
        ),
    }
    results = {}
    for name, work in cases.items():
        work()  # warm-up
        times = _times(work, args.runs)
        results[name] = {"median_ms": round(statistics.median(times), 2), "max_ms": round(max(times), 2)}
        print(f"{name}: median {results[name]['median_ms']:.1f} ms, max {results[name]['max_ms']:.1f} ms")
    expected = plan_independent(start, room.id, beliefs, travel).expected_distance
    report = {"rooms": len(scene.rooms), "portals": len(connectivity.portals), "target": target, "runs": args.runs,
              "seed": args.seed, "machine": platform.processor() or platform.machine(), "cases": results,
              "planner_expected_distance_m": round(expected, 2), "navigation_graphs": graphs}  # fmt: skip
    RESULTS.parent.mkdir(exist_ok=True)
    atomic_write_text(RESULTS, json.dumps(report, indent=1) + "\n")
    print(f"{len(scene.rooms)} rooms, {len(connectivity.portals)} portals, target {target}; written {RESULTS}")


if __name__ == "__main__":
    main()
