"""Room-level calibration of the building search's P(target in room), measured on the evaluation's episodes.

The claims are those of ``evaluate-search``'s episodes (``evaluation.episode_scene``: every instance of
the target removed, a third of the other objects dropped, per hiding seed): every room of the building
claims P(it holds an instance | the building holds one, what the graph shows) and the outcome is whether
it does. ``room_claims`` collects them (raw: the evidence q_r conditioned on the target being somewhere,
``hedging.conditioned``; calibrated: ``hedging.calibrated_presence``), ``calibration_summary`` measures
them: expected calibration error over every claim (10 equal-width bins weighted by count; ``ece_from_0.1``:
over the claims of at least 0.1, ``composition.calibration``'s convention), the Brier
score, the reliability table, and the same per room type (the ontology's name, ``untyped`` for a room
whose type the ontology does not know or that has none; ``hedging.WEAK_TYPES`` named as given).
``fit_table`` fits ``hedging``'s calibration maps on claims of some buildings (procedural ones for the
shipped table), ``recalibrated`` applies a table to claims, ``leave_one_out`` calibrates each building's
claims by the maps fitted on the others (never on the building itself).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition.calibration import brier_score, expected_calibration_error, reliability
from beliefscene.core.labels import CLASSES
from beliefscene.core.scene import SceneGraph
from beliefscene.navigation.beliefs import OntologyLike, presence_probabilities
from beliefscene.navigation.evaluation import episode_scene, target_classes
from beliefscene.navigation.hedging import (
    GROUPS,
    MAPS,
    calibrate_conditioned,
    calibrated_presence,
    conditioned,
    fit_group,
    map_index,
    room_groups,
    trusted_types,
    type_name,
)

BINS = 10


@dataclass(frozen=True)
class RoomClaims:
    """One claim per (episode, room) ``[N]`` each: building id, episode index (unique per building, target
    and seed), the room's type name, its group (index into ``hedging.GROUPS``), the raw claim, the
    calibrated claim, the outcome (the room holds an instance of the target)."""

    building: NDArray[np.str_]
    episode: NDArray[np.int64]
    room_type: NDArray[np.str_]
    group: NDArray[np.int64]
    raw: NDArray[np.float64]
    calibrated: NDArray[np.float64]
    outcome: NDArray[np.bool_]

    def subset(self, keep: NDArray[np.bool_]) -> RoomClaims:
        """The claims where ``keep`` ``[N]`` holds."""
        return RoomClaims(*(getattr(self, f)[keep] for f in self.__dataclass_fields__))

    @staticmethod
    def joined(parts: Sequence[RoomClaims]) -> RoomClaims:
        """The claims of ``parts`` one after another (episode indices kept distinct)."""
        fields = RoomClaims.__dataclass_fields__
        values = {f: np.concatenate([getattr(p, f) for p in parts]) for f in fields}
        offsets = np.cumsum([0, *(p.episode.max() + 1 if len(p.episode) else 0 for p in parts[:-1])])
        values["episode"] = np.concatenate([p.episode + o for p, o in zip(parts, offsets, strict=True)])
        return RoomClaims(**values)


def untyped(scene: SceneGraph) -> SceneGraph:
    """The scene with every room's type withheld (a graph whose rooms carry no labels)."""
    return replace(scene, rooms=tuple(replace(room, type=None) for room in scene.rooms))


def room_claims(
    scene: SceneGraph, ontology: OntologyLike, seeds: Iterable[int] = (0,), table: dict[str, Any] | None = None
) -> RoomClaims:
    """Every room's claim on every (target, seed) episode of ``evaluate-search`` in ``scene``."""
    groups = room_groups(scene, ontology)
    types = np.array([type_name(room.type, ontology) for room in scene.rooms])
    parts: dict[str, list[Any]] = {f: [] for f in RoomClaims.__dataclass_fields__}
    episode = 0
    for seed in seeds:
        for target in target_classes(scene):
            seen = episode_scene(scene, target, np.random.default_rng([seed, CLASSES.index(target)]))
            presence = presence_probabilities(trusted_types(seen, ontology), target, ontology)
            holds = [any(o.class_name == target for o in room.objects) for room in scene.rooms]
            parts["building"].append(np.full(len(holds), scene.id))
            parts["episode"].append(np.full(len(holds), episode))
            parts["room_type"].append(types)
            parts["group"].append(groups)
            parts["raw"].append(conditioned(presence))
            parts["calibrated"].append(calibrated_presence(presence, groups, table))
            parts["outcome"].append(np.array(holds, bool))
            episode += 1
    if not parts["raw"]:
        empty = {f: np.zeros(0) for f in parts}
        return RoomClaims(**{**empty, "building": np.zeros(0, str), "room_type": np.zeros(0, str)})
    return RoomClaims(**{f: np.concatenate(v) for f, v in parts.items()})


def calibration_error(outcome: NDArray[np.bool_], claim: NDArray[np.float64], bins: int = BINS) -> float:
    """ECE over every claim: sum over equal-width bins of |mean claim - observed rate| times the bin's share
    (0 without claims)."""
    if len(claim) == 0:
        return 0.0
    counts, mean_p, rate = reliability(outcome, claim, bins)
    full = counts > 0
    return float(np.sum(counts[full] * np.abs(mean_p[full] - rate[full])) / counts.sum())


def _measure(outcome: NDArray[np.bool_], claim: NDArray[np.float64]) -> dict[str, Any]:
    counts, mean_p, rate = reliability(outcome, claim, BINS)
    return {
        "claims": len(claim),
        "ece": round(calibration_error(outcome, claim), 4),
        "ece_from_0.1": round(expected_calibration_error(outcome, claim), 4),
        "brier": round(brier_score(outcome, claim), 4) if len(claim) else None,
        "mean_claim": round(float(claim.mean()), 4) if len(claim) else None,
        "observed_rate": round(float(outcome.mean()), 4) if len(claim) else None,
        "reliability": {
            "claims": counts.tolist(),
            "mean_claim": [None if np.isnan(v) else round(float(v), 4) for v in mean_p],
            "observed_rate": [None if np.isnan(v) else round(float(v), 4) for v in rate],
        },
    }


def calibration_summary(claims: RoomClaims) -> dict[str, Any]:
    """Raw and calibrated claims measured over all rooms, per group (``hedging.GROUPS``) and per room type."""
    out: dict[str, Any] = {}
    for name in ("raw", "calibrated"):
        claim = getattr(claims, name)
        entry = {"all": _measure(claims.outcome, claim)}
        entry["groups"] = {
            group: _measure(claims.outcome[claims.group == g], claim[claims.group == g])
            for g, group in enumerate(GROUPS)
            if (claims.group == g).any()
        }
        entry["room_types"] = {
            kind: {k: v for k, v in _measure(claims.outcome[m], claim[m]).items() if k != "reliability"}
            for kind in sorted(set(claims.room_type.tolist()))
            if (m := claims.room_type == kind).any()
        }
        entry["buildings"] = {
            b: round(calibration_error(claims.outcome[m], claim[m]), 4)
            for b in sorted(set(claims.building.tolist()))
            if (m := claims.building == b).any()
        }
        out[name] = entry
    return out


def calibration_line(summary: dict[str, Any]) -> str:
    """One line of a ``calibration_summary``: ECE and Brier of the raw and the calibrated claims."""
    raw, cal = summary["raw"]["all"], summary["calibrated"]["all"]
    return (f"room-level P(target in room), {cal['claims']} claims: ECE {raw['ece']:.3f} raw, {cal['ece']:.3f} "
            f"calibrated (Brier {raw['brier']:.3f}, {cal['brier']:.3f})")  # fmt: skip


def fit_table(claims: RoomClaims) -> dict[str, Any]:
    """``hedging``'s calibration table fitted on ``claims``: per map (``hedging.MAPS``) a logistic map of the
    raw claim's logit (``hedging.fit_group``; a map without claims of both outcomes is the identity)."""
    fitted: dict[str, list[float]] = {}
    maps = np.array([map_index(int(g)) for g in claims.group], np.int64)
    for m, name in enumerate(MAPS):
        keep = maps == m
        ok = keep.sum() >= 2 and 0 < claims.outcome[keep].sum() < keep.sum()
        fitted[name] = fit_group(claims.raw[keep], claims.outcome[keep]) if ok else [1.0, 0.0]
    return {"groups": fitted, "claims": len(claims.raw), "buildings": sorted(set(claims.building.tolist()))}


def leave_one_out(claims: RoomClaims) -> RoomClaims:
    """The claims with each building's ``calibrated`` from the map fitted on every other building."""
    out = claims.calibrated.copy()
    for building in sorted(set(claims.building.tolist())):
        held = claims.building == building
        out[held] = recalibrated(claims.subset(held), fit_table(claims.subset(~held))).calibrated
    return replace(claims, calibrated=out)


def recalibrated(claims: RoomClaims, table: dict[str, Any]) -> RoomClaims:
    """The claims with ``calibrated`` by ``table``'s maps (``hedging.calibrate_conditioned``)."""
    out = np.empty_like(claims.raw)
    for group in np.unique(claims.group):
        m = claims.group == group
        out[m] = calibrate_conditioned(claims.raw[m], claims.group[m], table)
    return replace(claims, calibrated=out)
