"""Choose the hedged planner's settings (``navigation.hedging``: mixes, temper, order check) by leave one building out.

    python scripts/hedge_planner.py [--seeds 1] [--starts 2] [--out benchmarks/results/hedge_planner.json]
        [--table src/beliefscene/resources/room_calibration.json]

On the 20 given buildings (``scripts/room_calibration.py``), on ``evaluate-search``'s episodes (same hiding,
start rooms and scoring), the planner plans with every setting of a grid: the room probabilities raw (the
evidence, as before) or calibrated (``hedging.calibrated_presence``) and mixed with the uninformed mean by
``ROOM_MIX``, the model's in-room maps mixed with even ones by ``SPOT_MIX``; the baselines run beside.
Episodes no method can finish (the target unreachable for the oracle too) are left out. For each building
the setting is chosen on the other 19 (the smallest mean of their mean distances); the report gives, per
building, the planner before (raw, no mix), after (the setting chosen without it) and the best baseline,
with the paired 95 % bootstrap interval of the difference. ``--table`` writes the setting chosen on all 20.
``--grid check``: the planner's plan checked against ``planner-even`` and ``latency-ontology``
(``hedging.check_orders``) with each Omega weight of ``CHECK_WEIGHTS``, and unchecked (``raw 0.0 0.0``);
``--split S ...``: besides, the planner on rooms split into their likely part of share S and the rest
(``hedging.split_rooms``, each of its ``SPLIT_MODES``: ``split S``, ``split-even S``, ``split-unlikely S``) and
the check with it as a fourth candidate (``check W split S``). ``--only STEM ...``: a subset of the given buildings.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from beliefscene.core.scene import SceneGraph
from beliefscene.lab.given import PROCEDURAL_SEED, given_buildings, load_given
from beliefscene.navigation.beliefs import OntologyLike, SearchMapPredictor
from beliefscene.navigation.hedging import SPLIT_MODES

ROOM_MIX = (0.0, 0.25, 0.5, 0.75, 1.0)
SPOT_MIX = (0.0, 0.5, 1.0)
TEMPER = (0.5, 1.0, 1.5, 2.5)
PRIOR_MIX = (0.25, 0.5)
CHECK_WEIGHTS = (0.0, 0.1, 0.2, 0.3, 0.5, 0.7)
SPLIT_SHARES: tuple[float, ...] = ()
SPLIT_RULES: tuple[str, ...] = ()
GRID = "mix"
ROOT = Path(__file__).resolve().parents[1]
BASELINES = ("ontology", "nearest", "greedy", "latency-ontology")


def episodes(
    path: Path | SceneGraph, seeds: range, starts: int, ontology: OntologyLike, predictor: SearchMapPredictor
) -> dict[str, list[float]]:
    """Per method or setting, metres until found on every reachable episode of one building (a scene file, or
    a procedural building with its generator's doors)."""
    from beliefscene.core.labels import CLASSES
    from beliefscene.navigation import evaluation as ev
    from beliefscene.navigation.beliefs import (
        half_size,
        ontology_probabilities,
        presence_probabilities,
        room_beliefs,
        search_maps,
        with_presence,
        with_shares,
    )
    from beliefscene.navigation.connectivity import connectivity_for
    from beliefscene.navigation.hedging import calibrated_presence, mixed_maps, room_groups, trusted_types
    from beliefscene.navigation.planner import plan_independent, plan_rooms
    from beliefscene.navigation.travel import TravelModel

    scene = path if isinstance(path, SceneGraph) else load_given(path)
    connectivity = connectivity_for(scene, None, None if isinstance(path, SceneGraph) else path)
    travel = TravelModel(scene, connectivity)
    groups = room_groups(scene, ontology)
    out: dict[str, list[float]] = {}
    radius = ev.SENSING_RADIUS_M
    for seed in seeds:
        for target in ev.target_classes(scene):
            seen = ev.episode_scene(scene, target, np.random.default_rng([seed, CLASSES.index(target)]))
            instances = [(o, r.id) for r in scene.rooms for o in r.objects if o.class_name == target]
            raw = presence_probabilities(seen, target, ontology)
            trusted = presence_probabilities(trusted_types(seen, ontology), target, ontology)
            cal = calibrated_presence(trusted, groups)
            maps = search_maps(seen, target, predictor)
            size = half_size(target)
            spot_sets = {b: room_beliefs(seen, raw, mixed_maps(seen, maps, b), radius, predictor.grid, size)
                         for b in (*SPOT_MIX, 0.25)}  # fmt: skip
            prior = with_shares(spot_sets[1.0], ontology_probabilities(seen, target, ontology))
            for room in ev.start_rooms(scene, seed, target, starts):
                start = ev._start(room)
                if not math.isfinite(ev._oracle(start, room.id, instances, travel, connectivity, radius)):
                    continue
                episode = ev._episode_seed(seed, target, scene.rooms.index(room))
                for name, order in zip(BASELINES, ("probability", "nearest", "greedy", "optimal"), strict=True):
                    plan = plan_rooms(start, room.id, prior, travel, order=order, seed=episode)
                    out.setdefault(name, []).append(ev._score(plan, instances, radius)[0])
                if GRID == "check":
                    for name, plan in checked(start, room.id, raw, spot_sets[0.0], spot_sets[1.0], prior, travel, seed):
                        out.setdefault(name, []).append(ev._score(plan, instances, radius)[0])
                    continue
                omega = ontology_probabilities(seen, target, ontology)
                for name, (q, beta) in variants(raw, cal, omega).items():
                    plan = plan_independent(start, room.id, with_presence(spot_sets[beta], q), travel, seed=seed)
                    out.setdefault(name, []).append(ev._score(plan, instances, radius)[0])
    return out


def checked(
    start: Any, room: str, raw: np.ndarray, model: Any, even: Any, prior: Any, travel: Any, seed: int
) -> list[tuple[str, Any]]:
    """(setting name, plan) of the planner unchecked (``raw 0.0 0.0``) and checked with each Omega weight of
    ``CHECK_WEIGHTS`` (``check W``, ``hedging.choose_plan``); the candidate plans are planned once."""
    from beliefscene.navigation.hedging import CHECKED, SPLIT_CHECKED, candidate_plans, choose_plan

    plans = candidate_plans(start, room, raw, model, even, prior, travel, seed=seed)
    checks = [(f"check {w}", choose_plan(plans, raw, even, prior, w).plan) for w in CHECK_WEIGHTS]
    for share, mode in itertools.product(SPLIT_SHARES, SPLIT_RULES):
        spots = "split" if mode == "model" else f"split-{mode}"
        split = candidate_plans(start, room, raw, model, even, prior, travel, seed=seed, split=share,
                                split_mode=mode)[SPLIT_CHECKED]  # fmt: skip
        with_split = {**plans, SPLIT_CHECKED: split}
        checks.append((f"{spots} {share}", split))
        checks.extend((f"check {w} {spots} {share}", choose_plan(with_split, raw, even, prior, w).plan)
                      for w in CHECK_WEIGHTS)  # fmt: skip
    return [("raw 0.0 0.0", plans[CHECKED[0]]), *checks]


def variants(raw: np.ndarray, cal: np.ndarray, omega: np.ndarray) -> dict[str, tuple[np.ndarray, float]]:
    """The settings tried: name -> (room probabilities ``[rooms]``, spot mix). ``raw 0.0 0.0`` is the planner
    before; ``GRID`` picks the family."""
    out: dict[str, tuple[np.ndarray, float]] = {}
    if GRID == "mix":
        for kind, probability in (("raw", raw), ("cal", cal)):
            for lam, beta in itertools.product(ROOM_MIX, SPOT_MIX):
                if kind == "raw" and lam > 0:
                    continue
                out[f"{kind} {lam} {beta}"] = ((1 - lam) * probability + lam * probability.mean(), beta)
        return out
    if GRID == "short":
        for name, q, beta in (("raw 0.0 0.0", raw, 0.0), ("raw 0.0 0.5", raw, 0.5), ("raw 0.0 1.0", raw, 1.0),
                              ("cal 0.0 0.0", cal, 0.0), ("cal 0.25 0.0", 0.75 * cal + 0.25 * cal.mean(), 0.0),
                              ("cal 0.5 0.0", 0.5 * cal + 0.5 * cal.mean(), 0.0), ("temper 1.5 0.0", raw**1.5, 0.0),
                              ("prior 0.25 0.0", 0.75 * raw + 0.25 * omega, 0.0)):  # fmt: skip
            out[name] = (q, beta)
        return out
    for gamma, beta in itertools.product(TEMPER, (0.0, 0.25)):
        out[f"temper {gamma} {beta}" if gamma != 1.0 or beta else "raw 0.0 0.0"] = (raw**gamma, beta)
    for w in PRIOR_MIX:
        out[f"prior {w} 0.0"] = ((1 - w) * raw + w * omega, 0.0)
    return out


def setting_table(name: str) -> dict[str, Any] | None:
    """The ``hedging`` table entries of a setting's name, or None for one it cannot express (``prior``)."""
    if name.startswith("check "):
        words = name.split()  # check W [split[-MODE] S]
        mode = (words[2].partition("-")[2] or "model") if len(words) > 3 else "model"
        return {"calibrated": False, "temper": 1.0, "room_mix": 0.0, "spot_mix": 0.0,
                "check_omega_weight": float(words[1]),
                "check_split_share": float(words[3]) if len(words) > 3 else None, "check_split_mode": mode}  # fmt: skip
    if name.startswith("split"):
        return None
    kind, value, beta = name.split()
    if kind == "prior":
        return None
    mix, temper = (float(value), 1.0) if kind in ("raw", "cal") else (0.0, float(value))
    return {"calibrated": kind == "cal", "temper": temper, "room_mix": mix, "spot_mix": float(beta),
            "check_omega_weight": None}  # fmt: skip


def paired(a: np.ndarray, b: np.ndarray, seed: int = 0) -> list[float]:
    """95 % bootstrap interval of mean(a - b) over paired episodes."""
    d = a - b
    means = np.random.default_rng(seed).choice(d, (1000, len(d)), replace=True).mean(axis=1)
    return [round(float(np.percentile(means, 2.5)), 3), round(float(np.percentile(means, 97.5)), 3)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--starts", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "hedge_planner.json")
    parser.add_argument("--raw", type=Path, default=None, help="reuse the per-episode distances of an earlier run")
    parser.add_argument(
        "--grid", choices=("mix", "temper", "short", "check"), default="mix", help="which family of settings"
    )
    parser.add_argument("--procedural", type=int, default=0, help="run on this many procedural buildings instead")
    parser.add_argument(
        "--split",
        type=float,
        nargs="*",
        default=[],
        help="--grid check: also the planner on rooms split into likely parts of these shares",
    )
    parser.add_argument("--split-modes", nargs="*", default=list(SPLIT_MODES), help="hedging.SPLIT_MODES to try")
    parser.add_argument("--only", nargs="*", default=None, help="only these buildings (file stems; iterating)")
    parser.add_argument("--table", type=Path, default=None, help="write the setting chosen on all buildings here")
    args = parser.parse_args(argv)
    global GRID, SPLIT_SHARES, SPLIT_RULES
    GRID, SPLIT_SHARES, SPLIT_RULES = args.grid, tuple(args.split), tuple(args.split_modes)
    if args.raw is not None:
        data = json.loads(args.raw.read_text())["episodes"]
    else:
        paths: list[Path | SceneGraph] = [p for p in given_buildings() if args.only is None or p.stem in args.only]
        if args.procedural:
            from beliefscene.data.dataset import procedural_building

            paths = [procedural_building(i, PROCEDURAL_SEED) for i in range(args.procedural)]
        if not paths:
            print("real data not found")
            return 0
        from beliefscene.learning.inference import load_run
        from beliefscene.ontology import default_ontology

        ontology, predictor = default_ontology(), load_run(None)
        data = {}
        for path in paths:
            began = time.perf_counter()
            name = path.id if isinstance(path, SceneGraph) else path.stem
            data[name] = episodes(path, range(args.seeds), args.starts, ontology, predictor)
            print(f"{name}: {len(data[name]['nearest'])} episodes, {time.perf_counter() - began:.0f} s",
                  flush=True)  # fmt: skip
    names = sorted(data)
    settings = [k for k in data[names[0]] if k not in BASELINES]
    mean = {b: {k: float(np.mean(v)) for k, v in data[b].items()} for b in names if data[b]["nearest"]}
    names = sorted(mean)
    best_name = min(BASELINES, key=lambda m: np.mean([mean[b][m] for b in names]))

    def chosen(without: str | None) -> str:
        pool = [b for b in names if b != without]
        return min(settings, key=lambda s: np.mean([mean[b][s] for b in pool]))

    rows: dict[str, dict[str, Any]] = {}
    after: list[float] = []
    for b in names:
        pick = chosen(b)
        best = np.array(data[b][best_name])
        row: dict[str, Any] = {"episodes": len(best), "before": mean[b]["raw 0.0 0.0"], "setting": pick,
               "after": mean[b][pick],
               best_name: mean[b][best_name],
               "best_of_baselines": min(mean[b][m] for m in BASELINES),
               "after_minus_best": round(mean[b][pick] - mean[b][best_name], 3),
               "interval95": paired(np.array(data[b][pick]), best),
               "before_interval95": paired(np.array(data[b]["raw 0.0 0.0"]), best)}  # fmt: skip
        rows[b] = row
        after.append(row["after"])
    overall = chosen(None)
    base = float(np.mean([mean[b][best_name] for b in names]))
    summary = {
        "best_baseline": best_name,
        "best_baseline_m": round(base, 3),
        "before_m": round(float(np.mean([mean[b]["raw 0.0 0.0"] for b in names])), 3),
        "after_leave_one_out_m": round(float(np.mean(after)), 3),
        "chosen_on_all": overall,
        "chosen_on_all_m": round(float(np.mean([mean[b][overall] for b in names])), 3),
        "settings_m": {s: round(float(np.mean([mean[b][s] for b in names])), 3) for s in settings},
        "baselines_m": {m: round(float(np.mean([mean[b][m] for b in names])), 3) for m in BASELINES},
    }
    print(json.dumps(summary, indent=1))
    for b, row in rows.items():
        worse = row["interval95"][0] > 0
        print(f"{b:14s} {row['episodes']:3d}  before {row['before']:6.2f}  after {row['after']:6.2f} ({row['setting']})"
              f"  {best_name} {row[best_name]:6.2f}  diff {row['after_minus_best']:+6.2f} {row['interval95']}"
              f"{'  WORSE' if worse else ''}")  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"summary": summary, "buildings": rows, "episodes": data}, indent=1) + "\n")
    setting = setting_table(overall)
    if args.table is not None and setting is not None:
        table = json.loads(args.table.read_text())
        table.update(setting)
        args.table.write_text(json.dumps(table, indent=1) + "\n")
    elif args.table is not None:
        print(f"{overall}: not a setting of navigation.hedging; {args.table} left as it is")
    return 0


if __name__ == "__main__":
    sys.exit(main())
