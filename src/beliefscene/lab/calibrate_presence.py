"""``beliefscene lab calibrate-presence``: the calibration map of ``composition.presence.unseen_presence``,
fitted on procedural validation buildings.

    beliefscene lab calibrate-presence [--typed] [--hide-seeds 3] [--out FILE]

No real data is read. The buildings are the validation split of the shipped model's procedural
dataset (``beliefscene generate procedural --buildings 3000 --seed 1``: the same buildings, split
by ``data.dataset.assign_splits``). Protocol (``lab.protocol``, as ``scripts/proposals_real.py``): in each building,
for every seed, a third of the objects whose label maps to a class is hidden; every room, holding
only its visible objects, claims ``unseen_presence`` for every class but doors and windows (for a
class it shows: that another one is there); the outcome is 1 when a hidden object of the class is
in the room. Settings: the labeller's vocabulary (``coco_probability``) judged from the whole
building's visible labels or from the room's own, and the room type given or not.

The map is fitted on the claims of the two settings without the room type (a plain scene graph), or
with ``--typed`` of the two with it, pooled. Isotonic regression (groups of ``MIN_GROUPS`` claims) and
Platt scaling are compared by two-fold cross-validation over the validation buildings (Brier score,
then calibration error); the best, refitted on all of them, is written as the table of
``composition.calibration``. Before/after numbers are printed. ``scripts/calibration_report.py``
measures both maps on the test split and the real buildings.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition.calibration import (
    MIN_GROUP,
    Knots,
    apply_knots,
    brier_score,
    expected_calibration_error,
    fit_isotonic,
    max_bin_error,
    table_json,
)
from beliefscene.composition.presence import CLAIMED, OntologyLike, PresenceSettings, aligned_matrix, unseen_presence
from beliefscene.core.files import atomic_write_json
from beliefscene.core.labels import CLASSES, coco_labelled_probability
from beliefscene.core.scene import Room, SceneGraph
from beliefscene.data.dataset import SPLITS, assign_splits, procedural_building
from beliefscene.lab.common import LabParser, resource_path
from beliefscene.lab.protocol import hidden_split, visible_objects

TABLES = {False: "presence_calibration.json", True: "presence_calibration_typed.json"}
"""The shipped table of the claims without and with the room type (``composition.calibration``)."""
COMMAND = "beliefscene lab calibrate-presence"

DATASET_BUILDINGS = 3000
DATASET_SEED = 1
"""The shipped model's procedural dataset (``beliefscene lab export-model``): its validation and test
buildings are the ones the map is fitted and measured on."""

HIDE_SEEDS = 3
"""Hidings per procedural building."""

SETTINGS: dict[str, tuple[bool, bool]] = {
    "whole building": (True, False),
    "single room": (False, False),
    "whole building, type given": (True, True),
    "single room, type given": (False, True),
}
"""Setting -> (vocabulary judged from the whole building, room type given)."""


def fitted_on(typed: bool) -> tuple[str, ...]:
    """The settings whose validation claims a map is fitted on: the room type given (``--typed``) or not
    (a plain scene graph)."""
    return tuple(name for name, (_, given) in SETTINGS.items() if given == typed)


# ----------------------------------------------------------------------------------------- claims


def raw_presence(
    room: Room, ontology: OntologyLike, omega: NDArray[np.float64], known_type: bool, coco: float | None
) -> NDArray[np.float64]:
    """``unseen_presence`` before calibration ``[C]``."""
    settings = PresenceSettings(calibrated=False, use_room_type=known_type)
    return unseen_presence(room, ontology, CLASSES, settings, omega, coco)


def claims(
    scene: SceneGraph,
    ontology: OntologyLike,
    omega: NDArray[np.float64],
    seeds: Iterable[int],
    whole_building: bool,
    known_type: bool,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Outcomes and raw claims ``[n]`` each, of every room, hiding seed and class of ``CLAIMED``."""
    outcomes, probabilities = [], []
    for seed in seeds:
        split = hidden_split(scene, random.Random(seed))
        coco = None  # the room's own labels
        if whole_building:
            seen = (o for r, (visible, _) in zip(scene.rooms, split, strict=True) for o in visible_objects(r, visible))
            coco = coco_labelled_probability(o.raw_label or o.label for o in seen)
        for room, (visible, hidden) in zip(scene.rooms, split, strict=True):
            plain = replace(room, objects=tuple(visible_objects(room, visible)), blind=())
            probabilities.append(raw_presence(plain, ontology, omega, known_type, coco)[CLAIMED])
            outcomes.append(np.array([CLASSES[j] in hidden for j in CLAIMED], np.float64))
    if not probabilities:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(outcomes), np.concatenate(probabilities)


Claims = dict[str, tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]]
"""Setting -> (outcomes, raw claims, building of each claim) ``[n]`` each."""


def procedural_claims(
    split: str,
    ontology: OntologyLike,
    settings: Sequence[str] = tuple(SETTINGS),
    hide_seeds: int = HIDE_SEEDS,
    buildings: int = DATASET_BUILDINGS,
    seed: int = DATASET_SEED,
) -> Claims:
    """The claims of the buildings of one split of the procedural dataset, per setting."""
    omega = aligned_matrix(ontology, CLASSES)
    chosen = np.flatnonzero(assign_splits(buildings, seed) == SPLITS.index(split))
    parts: dict[str, list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]]] = {
        s: [] for s in settings
    }
    for index in chosen:
        scene = procedural_building(int(index), seed)
        seeds = range(int(index) * hide_seeds, (int(index) + 1) * hide_seeds)
        for name in settings:
            y, p = claims(scene, ontology, omega, seeds, *SETTINGS[name])
            parts[name].append((y, p, np.full(len(p), index, np.int64)))
    return {name: joined(rows) for name, rows in parts.items()}


def joined(
    rows: list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Several (outcomes, claims, buildings) as one."""
    return (
        np.concatenate([r[0] for r in rows]),
        np.concatenate([r[1] for r in rows]),
        np.concatenate([r[2] for r in rows]),
    )


def pooled(data: Claims, settings: Sequence[str]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """The claims of several settings as one set."""
    return joined([data[name] for name in settings])


def scores(y: NDArray[np.float64], p: NDArray[np.float64]) -> dict[str, float]:
    """ECE (claims >= 0.1), largest bin error (bins of >= 100 claims), Brier score and claim count."""
    return {
        "ece": round(expected_calibration_error(y, p), 4),
        "max_bin_error": round(max_bin_error(y, p), 4),
        "brier": round(brier_score(y, p), 5),
        "claims": len(p),
        "claims_from_0.1": int(np.sum(p >= 0.1)),
    }


# ---------------------------------------------------------------------------------------- fitting


def fit_platt(y_true: NDArray[np.float64], y_pred: NDArray[np.float64], steps: int = 50) -> Knots:
    """Platt scaling ``sigmoid(a logit(p) + b)`` by Newton's method, as knots on a fine grid (so it is
    stored and applied like the isotonic map)."""
    z = _logit(y_pred)
    a, b = 1.0, 0.0
    for _ in range(steps):
        q = 1.0 / (1.0 + np.exp(-(a * z + b)))
        w = q * (1.0 - q)
        gradient = np.array([np.sum((q - y_true) * z), np.sum(q - y_true)])
        hessian = np.array([[np.sum(w * z * z), np.sum(w * z)], [np.sum(w * z), np.sum(w)]]) + 1e-9 * np.eye(2)
        step = np.linalg.solve(hessian, gradient)
        a, b = a - step[0], b - step[1]
        if np.abs(step).max() < 1e-10:
            break
    if a <= 0:
        raise ValueError(f"Platt scaling came out decreasing (a = {a:.3g})")
    x = np.concatenate([[0.0], np.geomspace(1e-4, 0.5, 120), 1.0 - np.geomspace(0.5, 1e-4, 120)[1:], [1.0]])
    y = np.concatenate([[0.0], 1.0 / (1.0 + np.exp(-(a * _logit(x[1:-1]) + b))), [1.0]])
    return x, y


def _logit(p: NDArray[np.float64]) -> NDArray[np.float64]:
    q = np.clip(p, 1e-6, 1.0 - 1e-6)
    return np.asarray(np.log(q / (1.0 - q)), np.float64)


MIN_GROUPS = (500, 1000, MIN_GROUP)
"""Group sizes of the isotonic fits compared: the claims reach 1, with thousands of them above 0.5,
where groups of 2 000 would merge 0.5-0.9 into one step; the cross-validation picks."""


def fitters() -> dict[str, Callable[[NDArray[np.float64], NDArray[np.float64]], Knots]]:
    """The fits compared: isotonic regression with each group size of ``MIN_GROUPS``, and Platt scaling."""
    isotonic = {f"isotonic-{n}": (lambda y, p, n=n: fit_isotonic(y, p, n)) for n in MIN_GROUPS}
    return {**isotonic, "platt": fit_platt}


def cross_validate(
    y: NDArray[np.float64],
    p: NDArray[np.float64],
    building: NDArray[np.int64],
    fits: dict[str, Callable[[NDArray[np.float64], NDArray[np.float64]], Knots]],
    folds: int = 2,
) -> dict[str, dict[str, float]]:
    """Held-out scores of the raw claims and of each fitter, ``folds``-fold over buildings (claims of a
    building never on both sides); the scores of the held-out claims of all folds together."""
    fold = np.random.default_rng(0).permutation(np.unique(building))
    member = {int(b): i % folds for i, b in enumerate(fold)}
    which = np.array([member[int(b)] for b in building])
    out: dict[str, dict[str, float]] = {"raw": scores(y, p)}
    for name, fit in fits.items():
        mapped = np.empty_like(p)
        for k in range(folds):
            train, held = which != k, which == k
            mapped[held] = apply_knots(p[held], fit(y[train], p[train]))
        out[name] = scores(y, mapped)
    return out


def choose(results: dict[str, dict[str, float]]) -> str:
    """The fit of the lowest held-out Brier score; within 0.1 % of it, the lower ECE (``results``: the raw
    claims' scores and each fit's)."""
    names = [name for name in results if name != "raw"]
    best = min(results[name]["brier"] for name in names)
    close = [name for name in names if results[name]["brier"] <= best * 1.001]
    return min(close, key=lambda name: (results[name]["ece"], name))


def main(argv: Sequence[str] | None = None) -> int:
    parser = LabParser("calibrate-presence", __doc__)
    parser.add_argument("--hide-seeds", type=int, default=HIDE_SEEDS)
    parser.add_argument("--typed", action="store_true", help="fit the map of the claims with the room type given")
    parser.add_argument("--out", help=f"default: the shipped {TABLES[False]}, with --typed {TABLES[True]}")
    args = parser.parse_args(argv)
    from beliefscene.ontology import default_ontology

    ontology = default_ontology()
    settings = fitted_on(args.typed)
    out = args.out or str(resource_path(TABLES[args.typed]))
    started = time.perf_counter()
    data = procedural_claims("val", ontology, settings, args.hide_seeds)
    y, p, building = pooled(data, settings)
    print(f"{len(np.unique(building))} validation buildings, {len(p)} claims ({time.perf_counter() - started:.0f} s)")
    fits = fitters()
    held_out = cross_validate(y, p, building, fits)
    for name, row in held_out.items():
        print(f"  2-fold held out, {name:9s} {_line(row)}")
    chosen = choose(held_out)
    knots = fits[chosen](y, p)
    method, _, group = chosen.partition("-")
    provenance = {
        "method": method,
        "fitted_on": {
            "dataset": f"procedural, {DATASET_BUILDINGS} buildings, seed {DATASET_SEED} (the shipped model's)",
            "split": "val",
            "buildings": len(np.unique(building)),
            "hide_seeds": args.hide_seeds,
            "settings": list(settings),
            "claims": len(p),
            **({"min_group": int(group)} if group else {}),
        },
        "held_out_2_fold": held_out,
        "command": COMMAND + (" --typed" if args.typed else ""),
    }
    table = table_json(knots, provenance)
    atomic_write_json(out, table)
    print(f"chose {chosen} ({len(table['x'])} knots); wrote {out}")
    rounded: Knots = (np.array(table["x"]), np.array(table["y"]))
    for name in settings:
        ys, ps, _ = data[name]
        print(f"  validation, {name:15s} raw        {_line(scores(ys, ps))}")
        print(f"  validation, {name:15s} calibrated {_line(scores(ys, apply_knots(ps, rounded)))}")
    return 0


def _line(row: dict[str, float]) -> str:
    errors = f"ECE {row['ece']:.4f}  max bin {row['max_bin_error']:.4f}"
    return f"{errors}  Brier {row['brier']:.5f}  ({row['claims']} claims)"
