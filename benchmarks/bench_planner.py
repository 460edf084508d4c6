"""Time the search planner on synthetic buildings: rooms on a grid, joined by doors, searched for one target.

A building of R rooms (4 x 4 m, on a grid 10 rooms wide) whose doors form a random spanning tree of the grid
plus 30 % of the other walls; travel runs in straight lines inside a room and through doors between rooms
(shortest door-to-door paths). Every room gets a 16 x 16 heatmap of a few Gaussian blobs, covered by
``room_spots`` at a 1 m sensing radius; room probabilities are sparse (Dirichlet 0.3, a fifth of the rooms
at zero). Planning time includes the travel queries. Prints the median and max of each case (wall clock and
CPU time), E[D] under the default time budget over the exact plan's, and a cold ``beliefscene search`` (a
fresh process: imports, model, plan), and writes ``benchmarks/results/bench_planner.json``.

    python benchmarks/bench_planner.py [--runs 20] [--seed 0] [--cold-runs 2]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from beliefscene.navigation.beliefs import with_shares
from beliefscene.navigation.hedging import check_orders
from beliefscene.navigation.planner import ORDERS, TIME_BUDGET_MS, RoomBelief, Vec3, plan_independent, plan_orders
from beliefscene.navigation.spots import room_spots

RESULTS = Path(__file__).resolve().parent / "results" / "bench_planner.json"
ROOM = 4.0  # metres, the side of every room
COLUMNS = 10  # rooms per grid row
GRID = 16  # heatmap cells per side
RADIUS = 1.0  # sensing radius, metres
# name, rooms, share of rooms without probability, orders planned together (``plan_orders``; "search": the two
# rounds of ``plan_independent`` on presence probabilities; "checked": that plan checked against planner-even
# and latency-ontology, ``hedging.check_orders``, as ``beliefscene search`` plans)
CASES = (
    ("50 rooms, search", 50, 0.2, ("search",)),
    ("50 rooms, checked", 50, 0.2, ("checked",)),
    ("13 rooms, checked", 13, 0.0, ("checked",)),
    ("15 rooms, search", 15, 0.0, ("search",)),
    ("13 rooms, search", 13, 0.0, ("search",)),
    ("50 rooms, heuristic", 50, 0.2, ("optimal",)),
    ("50 rooms, all orders", 50, 0.2, ORDERS),
)
QUALITY_ROOMS = (8, 10, 12, 14, 16)
"""Buildings on which the plan under the default budget is compared with the exact one (E[D] ratio)."""


class DoorTravel:
    """Straight lines inside a room, and through the doors between rooms (door-to-door shortest paths)."""

    def __init__(self, lows: dict[str, NDArray[np.float64]], doors: Sequence[tuple[str, str, Vec3]]) -> None:
        self.lows = lows
        points = np.array([d[2] for d in doors], np.float64)
        self.points = points
        rooms = {room: [i for i, d in enumerate(doors) if room in d[:2]] for room in lows}
        width = max(len(v) for v in rooms.values())
        self.doors = {room: np.array(v + [-1] * (width - len(v)), np.intp) for room, v in rooms.items()}
        weights = np.zeros((len(doors), len(doors)))
        for indices in rooms.values():
            for i in indices:
                for j in indices:
                    weights[i, j] = np.linalg.norm(points[i] - points[j]) if i != j else 0.0
        self.between = dijkstra(csr_matrix(weights), directed=False)

    def _to_doors(self, pairs: Sequence[tuple[Vec3, str]]) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """Door indices ``[m, w]`` of each pair's room (-1: none) and the straight distances to them."""
        index = np.stack([self.doors[room] for _, room in pairs])
        points = np.array([p for p, _ in pairs], np.float64)
        distance = np.linalg.norm(points[:, None, :] - self.points[index], axis=2)
        return index, np.where(index >= 0, distance, np.inf)

    def distances(
        self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]
    ) -> NDArray[np.float64]:
        """``[len(sources), len(targets)]`` metres."""
        source_doors, source_legs = self._to_doors(sources)
        target_doors, target_legs = self._to_doors(targets)
        to_door = np.min(source_legs[:, :, None] + self.between[source_doors], axis=1)  # [m, doors]
        via = np.min(to_door[:, target_doors] + target_legs[None], axis=2)
        a = np.array([p for p, _ in sources], np.float64)
        b = np.array([p for p, _ in targets], np.float64)
        same = np.array([r for _, r in sources])[:, None] == np.array([r for _, r in targets])[None, :]
        return np.where(same, np.linalg.norm(a[:, None] - b[None], axis=2), via)

    def legs(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> NDArray[np.float64]:
        """``[n]`` metres from each source to the target beside it."""
        return np.array([self.distances([s], [t])[0, 0] for s, t in zip(sources, targets, strict=True)])


def building(
    rng: np.random.Generator, count: int, zero: float, presence: bool = False
) -> tuple[DoorTravel, list[RoomBelief]]:
    """A grid building of ``count`` rooms with its travel model and one target's beliefs (a share ``zero`` of
    the rooms without probability; ``presence``: independent room probabilities, Beta(0.4, 2), not shares)."""
    cells = [(i // COLUMNS, i % COLUMNS) for i in range(count)]
    lows = {f"r{i}": np.array([c * ROOM, r * ROOM]) for i, (r, c) in enumerate(cells)}
    walls = [
        (i, j) for i in range(count) for j in range(i + 1, count) if abs(np.subtract(cells[i], cells[j])).sum() == 1
    ]
    parent = list(range(count))

    def root(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    doors: list[tuple[str, str, Vec3]] = []
    for k in rng.permutation(len(walls)):
        i, j = walls[k]
        if root(i) != root(j) or rng.random() < 0.3:
            parent[root(i)] = root(j)
            (ri, ci), (rj, cj) = cells[i], cells[j]
            along = rng.uniform(0.5, ROOM - 0.5)
            if ri == rj:
                point = (max(ci, cj) * ROOM, ri * ROOM + along, 0.0)
            else:
                point = (ci * ROOM + along, max(ri, rj) * ROOM, 0.0)
            doors.append((f"r{i}", f"r{j}", point))
    if presence:
        probability = rng.beta(0.4, 2.0, count) * (rng.random(count) >= zero)
    else:
        probability = rng.dirichlet(np.full(count, 0.3)) * (rng.random(count) >= zero)
        probability /= probability.sum()
    rows, cols = np.mgrid[0:GRID, 0:GRID]
    beliefs = []
    for i, room in enumerate(lows):
        heat = np.zeros((GRID, GRID))
        for _ in range(int(rng.integers(1, 4))):
            centre, spread = rng.uniform(0, GRID, 2), rng.uniform(1.0, 4.0)
            heat += np.exp(-((rows - centre[0]) ** 2 + (cols - centre[1]) ** 2) / (2 * spread**2))
        spots, probs = room_spots(lows[room], lows[room] + ROOM, 0.0, heat, RADIUS)
        beliefs.append(RoomBelief(room, float(probability[i]), spots, probs))
    return DoorTravel(lows, doors), beliefs


START = (ROOM / 2, ROOM / 2, 0.0)


def time_case(
    rng: np.random.Generator, rooms: int, zero: float, orders: Sequence[str], runs: int
) -> tuple[list[float], list[float]]:
    """Planning milliseconds on ``runs`` fresh buildings (``orders`` planned together on each): wall clock and
    this process's CPU time (on a shared machine the CPU time is the better measure of one core's work)."""
    wall, cpu = [], []
    for _ in range(runs):
        search = orders in (("search",), ("checked",))
        travel, beliefs = building(rng, rooms, zero, presence=search)
        even = [replace(b, spot_probability=np.full(len(b.spots), 1.0 / len(b.spots))) for b in beliefs]
        prior = with_shares(even, rng.dirichlet(np.ones(rooms)))  # Omega's room shares stand-in
        presence = np.array([b.probability for b in beliefs])
        start, start_cpu = time.perf_counter(), time.process_time()
        if orders == ("checked",):
            check_orders(START, "r0", presence, beliefs, even, prior, travel)
        elif search:
            plan_independent(START, "r0", beliefs, travel)
        else:
            plan_orders(START, "r0", beliefs, travel, orders)
        wall.append((time.perf_counter() - start) * 1e3)
        cpu.append((time.process_time() - start_cpu) * 1e3)
    return wall, cpu


def quality(rng: np.random.Generator, rooms: int, runs: int) -> dict[str, float]:
    """E[D] of the search plan under the default budget over the exact one (budget unbounded), and how often
    the default chose the exact programme."""
    ratios, exact = [], []
    for _ in range(runs):
        travel, beliefs = building(rng, rooms, 0.0, presence=True)
        budget = plan_independent(START, "r0", beliefs, travel)
        best = plan_independent(START, "r0", beliefs, travel, time_budget_ms=math.inf)
        ratios.append(budget.expected_distance / best.expected_distance)
        exact.append(budget.method == "exact")
    return {"rooms": rooms, "mean_ratio": round(float(np.mean(ratios)), 5),
            "max_ratio": round(float(np.max(ratios)), 5), "exact_share": float(np.mean(exact))}  # fmt: skip


COLD_SCENE = Path(__file__).resolve().parents[2] / "shared" / "data" / "gibson3dsg" / "3DSceneGraph_Allensville.npz"
"""The building of the cold-start case (``--cold-scene``), searched for a sink (one of the 35 classes)."""


def cold_search(scene: Path, runs: int) -> dict[str, float]:
    """Seconds of a cold ``beliefscene search`` in a fresh process (imports, model, plan, file): the median
    wall clock and CPU time (user + system, from ``wait4``) of ``runs``."""
    wall, cpu = [], []
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(runs):
            command = [sys.executable, "-c", "from beliefscene.cli.main import main; main()", "search", str(scene),
                       "--target", "sink", "--out", str(Path(folder) / "plan.json")]  # fmt: skip
            began = time.perf_counter()
            process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            _pid, status, usage = os.wait4(process.pid, 0)
            if status != 0:
                raise RuntimeError(f"search failed on {scene}")
            wall.append(time.perf_counter() - began)
            cpu.append(usage.ru_utime + usage.ru_stime)
    return {"runs": runs, "wall_s": round(float(np.median(wall)), 2), "cpu_s": round(float(np.median(cpu)), 2)}


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and ``os.replace``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(handle, "w") as file:
        file.write(text)
    os.replace(temporary, path)


def main() -> None:
    """Run the benchmark and write the JSON results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cold-runs", type=int, default=2, help="cold CLI searches (0: none)")
    parser.add_argument("--cold-scene", type=Path, default=COLD_SCENE)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    time_case(rng, 50, 0.2, ("search",), 2)  # warm-up: the caches of move tables and permutations
    results = {}
    for name, rooms, zero, orders in CASES:
        wall, cpu = time_case(rng, rooms, zero, orders, args.runs)
        results[name] = {"rooms": rooms, "orders": list(orders)}
        for key, ms in (("", wall), ("cpu_", cpu)):
            results[name][f"{key}median_ms"] = round(float(np.median(ms)), 2)
            results[name][f"{key}max_ms"] = round(float(np.max(ms)), 2)
        entry = results[name]
        print(f"{name:22s} median {entry['median_ms']:7.2f} ms  max {entry['max_ms']:7.2f} ms  "
              f"(CPU {entry['cpu_median_ms']:.2f} / {entry['cpu_max_ms']:.2f} ms)")  # fmt: skip
    scores = [quality(rng, rooms, max(3, args.runs // 4)) for rooms in QUALITY_ROOMS]
    for score in scores:
        print(f"{score['rooms']:2d} rooms: E[D] default budget / exact {score['mean_ratio']:.4f} "
              f"(max {score['max_ratio']:.4f}), exact in {score['exact_share']:.0%}")  # fmt: skip
    cold = cold_search(args.cold_scene, args.cold_runs) if args.cold_runs and args.cold_scene.exists() else None
    if cold is not None:
        print(f"cold search (sink, {args.cold_scene.name}): wall {cold['wall_s']:.2f} s, CPU {cold['cpu_s']:.2f} s")
    report = {
        "runs": args.runs,
        "cold_search": cold,
        "time_budget_ms": TIME_BUDGET_MS,
        "quality": scores,
        "seed": args.seed,
        "sensing_radius": RADIUS,
        "cases": results,
        "machine": {
            "python": platform.python_version(),
            "cpu": platform.processor() or platform.machine(),
            "load_average": os.getloadavg()[0],
        },
    }
    write_atomic(RESULTS, json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
