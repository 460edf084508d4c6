"""What the wider procedural world (hotels, wellness centres) changes for the building search's room claims.

    python scripts/wider_world.py [--fit 300] [--test 40] [--seeds 3] [--out benchmarks/results/wider_world.json]

Claims are those of ``navigation.room_calibration.room_claims`` (every room on every ``evaluate-search`` episode,
the weak room types withheld as the search withholds them) on held-out domain-randomised procedural buildings of
``TEST_SEED``: ``--test`` hotels, ``--test`` wellness centres and ``3 --test`` buildings of the default mix.
They are calibrated by three tables: ``shipped`` (``resources/room_calibration.json``), ``shared`` and ``own``,
both fitted the way ``scripts/room_calibration.py`` fits the shipped one (``--fit`` buildings of
``lab.given.PROCEDURAL_SEED``, ``--seeds`` hiding seeds, types given and withheld) on the current generator:
``shared`` with the weak rooms (``hedging.WEAK_TYPES``) on the untyped rooms' map (the scheme before they had
one of their own), ``own`` with a map of their own (``hedging.MAPS``). For the weak types the generator now
makes (gym, spa, bar) the raw claims with their types trusted are measured too (``trusted_raw``): whether
withholding their types still helps. No real building is fitted on; ``--real`` measures the 20 given ones.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.labels import CLASSES
from beliefscene.core.scene import SceneGraph
from beliefscene.data.dataset import procedural_building
from beliefscene.lab.given import PROCEDURAL_SEED, given_buildings, load_given
from beliefscene.navigation.beliefs import presence_probabilities
from beliefscene.navigation.evaluation import episode_scene, target_classes
from beliefscene.navigation.hedging import GROUPS, conditioned, shipped_table
from beliefscene.navigation.room_calibration import (
    RoomClaims,
    calibration_error,
    calibration_summary,
    fit_table,
    recalibrated,
    room_claims,
    untyped,
)
from beliefscene.ontology import default_ontology
from beliefscene.procedural import building_seed, generate_building
from beliefscene.procedural.realism import randomise

ROOT = Path(__file__).resolve().parents[1]
TEST_SEED = 2027
"""Master seed of the held-out test buildings (not the fit's ``PROCEDURAL_SEED`` 7 nor the frequencies' 123)."""
TYPES = ("gym", "spa", "bar", "lobby", "entryway", "bedroom", "bathroom", "classroom", "office", "meeting room",
         "meeting_room", "garage", "porch", "outdoor", "untyped")  # fmt: skip


def test_building(index: int, kind: str | None) -> SceneGraph:
    """Held-out building ``index`` of ``kind`` (None: the default mix), domain-randomised as training data."""
    seed = building_seed(TEST_SEED, index + (0 if kind is None else 10_000 * (1 + ("hotel", "wellness").index(kind))))
    return randomise(generate_building(seed, kind), np.random.default_rng([seed, 2]))


def trusted_claims(scene: SceneGraph, ontology: object, seeds: range) -> tuple[NDArray, NDArray, NDArray]:
    """(room type, raw claim, outcome) ``[N]`` each with every room's type trusted (no ``trusted_types``)."""
    types, raw, outcome = [np.zeros(0, str)], [np.zeros(0)], [np.zeros(0, bool)]
    for seed in seeds:
        for target in target_classes(scene):
            seen = episode_scene(scene, target, np.random.default_rng([seed, CLASSES.index(target)]))
            raw.append(conditioned(presence_probabilities(seen, target, ontology)))  # type: ignore[arg-type]
            outcome.append(np.array([any(o.class_name == target for o in room.objects) for room in scene.rooms]))
            types.append(np.array([room.type or "untyped" for room in scene.rooms]))
    return np.concatenate(types), np.concatenate(raw), np.concatenate(outcome).astype(bool)


def shared_map_table(claims: RoomClaims) -> dict:
    """The table fitted with the weak rooms calibrated by the untyped rooms' map (the scheme before the weak
    rooms had a map of their own)."""
    pooled = replace(
        claims, group=np.where(claims.group == GROUPS.index("weak"), GROUPS.index("untyped"), claims.group)
    )
    table = fit_table(pooled)
    table["groups"]["weak"] = table["groups"]["untyped"]
    return table


def per_type(claims: RoomClaims) -> dict[str, dict[str, float]]:
    """Per room type of ``TYPES``: claims, mean raw and calibrated claim, observed rate, ECE raw and calibrated."""
    summary = calibration_summary(claims)
    raw_all, cal_all = summary["raw"]["all"], summary["calibrated"]["all"]
    out = {
        "all": {
            "ece_raw": raw_all["ece"],
            "ece": cal_all["ece"],
            "brier": cal_all["brier"],
            "claims": raw_all["claims"],
        }
    }
    for kind in TYPES:
        if kind not in summary["raw"]["room_types"]:
            continue
        raw, cal = summary["raw"]["room_types"][kind], summary["calibrated"]["room_types"][kind]
        out[kind] = {"claims": raw["claims"], "mean_raw": raw["mean_claim"], "mean_calibrated": cal["mean_claim"],
                     "observed": raw["observed_rate"], "ece_raw": raw["ece"], "ece": cal["ece"]}  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fit", type=int, default=300, help="procedural buildings the 'after' map is fitted on")
    parser.add_argument("--test", type=int, default=40, help="held-out buildings of each new kind")
    parser.add_argument("--seeds", type=int, default=3, help="hiding seeds of the fit (the test uses one)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "wider_world.json")
    parser.add_argument("--real", action="store_true", help="measure the 20 given real buildings too (no fit)")
    args = parser.parse_args(argv)
    ontology = default_ontology()
    fit_graphs = [procedural_building(i, PROCEDURAL_SEED) for i in range(args.fit)]
    seeds = range(args.seeds)
    fit = RoomClaims.joined([room_claims(g, ontology, seeds) for g in fit_graphs]
                            + [room_claims(untyped(g), ontology, seeds) for g in fit_graphs])  # fmt: skip
    tables = {"shipped": dict(shipped_table()), "shared": shared_map_table(fit), "own": fit_table(fit)}
    sets = {
        "hotel": [test_building(i, "hotel") for i in range(args.test)],
        "wellness": [test_building(i, "wellness") for i in range(args.test)],
        "mix": [test_building(i, None) for i in range(3 * args.test)],
    }
    if args.real:
        sets["real (20 given)"] = [load_given(p) for p in given_buildings()]
    result: dict = {"fit_buildings": args.fit, "fit_seeds": args.seeds, "test_seed": TEST_SEED,
                    "maps": {k: v["groups"] for k, v in tables.items()}, "sets": {}}  # fmt: skip
    for name, graphs in sets.items():
        claims = RoomClaims.joined([room_claims(g, ontology, range(1)) for g in graphs])
        entry = {m: per_type(recalibrated(claims, t)) for m, t in tables.items()}
        parts = [trusted_claims(g, ontology, range(1)) for g in graphs]
        types, raw, outcome = (np.concatenate([p[k] for p in parts]) for k in range(3))
        entry["trusted_raw"] = {
            kind: {"claims": int(m.sum()), "mean_raw": round(float(raw[m].mean()), 4),
                   "observed": round(float(outcome[m].mean()), 4),
                   "ece_raw": round(calibration_error(outcome[m], raw[m]), 4)}
            for kind in ("gym", "spa", "bar") if (m := types == kind).any()
        }  # fmt: skip
        result["sets"][name] = entry
        shipped, shared, own = (entry[m]["all"] for m in tables)
        print(f"{name}: {len(graphs)} buildings, {len(claims.raw)} claims; ECE raw {shipped['ece_raw']:.4f}, "
              f"shipped maps {shipped['ece']:.4f}, weak rooms on the untyped map {shared['ece']:.4f}, "
              f"on their own {own['ece']:.4f}")  # fmt: skip
        for kind in TYPES:
            if kind in entry["shipped"]:
                b, a, w = entry["shipped"][kind], entry["shared"][kind], entry["own"][kind]
                trust = entry["trusted_raw"].get(kind)
                extra = f"  trusted raw {trust['mean_raw']:.3f} (ECE {trust['ece_raw']:.3f})" if trust else ""
                print(f"  {kind:13s} {b['claims']:6d}  observed {b['observed']:.3f}  raw {b['mean_raw']:.3f} "
                      f"(ECE {b['ece_raw']:.3f})  shipped {b['mean_calibrated']:.3f} ({b['ece']:.3f})  "
                      f"shared {a['mean_calibrated']:.3f} ({a['ece']:.3f})  own {w['mean_calibrated']:.3f} "
                      f"({w['ece']:.3f}){extra}")  # fmt: skip
    print("maps:", json.dumps(result["maps"]))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
