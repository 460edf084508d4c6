"""Hedged room beliefs for the building search: calibrated P(target in room) and the beliefs the planner plans on.

Applied where room beliefs are fed to the planner (``search.plan_search``, ``evaluation.evaluate_building``),
after ``beliefs.presence_probabilities`` and ``beliefs.search_maps``:

1. **Calibration.** The evidence q_r (rooms independent) is conditioned on the target being in the building,
   ``conditioned``: ``q_r / (1 - prod_j (1 - q_j))``, P(room r holds one | one is somewhere). That goes
   through a logistic map of its logit, one per ``MAPS``: ``known`` rooms (a type of the ontology's) and
   ``untyped`` ones (no type, or one the ontology does not know). Rooms of a type the ontology and the
   training world know little of (``WEAK_TYPES``) are judged as untyped rooms are (``trusted_types``: their
   type is withheld, so their presence comes from what they show and their box) and take the untyped map.
   The maps are fitted on procedural buildings (``scripts/room_calibration.py``; measured on the given real
   buildings, and against leave-one-building-out fits, in ``docs/search.md``) and shipped in
   ``resources/room_calibration.json``.
2. **The plan's beliefs.** The planner gets the calibrated claims or (``calibrated`` false) the evidence,
   raised to the power ``temper``, mixed with their mean (an uninformed distribution over rooms) by
   ``room_mix``, and in-room maps ``(1 - spot_mix) * model + spot_mix * even``. The settings are chosen by
   leave-one-building-out on the given buildings (``scripts/hedge_planner.py``); none beat the evidence
   as it is, so the shipped table plans on it unchanged.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition.compose import inside_mask
from beliefscene.composition.presence import OntologyLike, known_type
from beliefscene.core.errors import BeliefSceneError
from beliefscene.core.scene import SceneGraph

GROUPS = ("known", "weak", "untyped")
"""Room groups, measured apart (``room_calibration``)."""

MAPS = ("known", "untyped")
"""The calibration maps: a ``known`` room's own, and the ``untyped`` one (``weak`` rooms take it: their type is
not trusted, ``trusted_types``)."""

WEAK_TYPES = frozenset(
    {"spa", "sauna", "gym", "lobby", "bar", "classroom", "meeting room", "meeting_room", "office", "garage",
     "porch", "outdoor"}
)  # fmt: skip
"""Room types (as given, lower case, or as the ontology names them) that the ontology and the training world
know little of (issue 31's list): their type is withheld (``trusted_types``) and the untyped map calibrates
them; they are measured as a group of their own."""

TABLE = "resources/room_calibration.json"
FORMAT = "beliefscene.room_calibration/1"
EPS = 1e-6


def _name(raw: str | None) -> str:
    return " ".join((raw or "").strip().lower().replace("_", " ").split())


def room_group(raw_type: str | None, ontology: OntologyLike) -> int:
    """The index in ``GROUPS`` of a room of type ``raw_type`` (as the scene gives it)."""
    mapped = known_type(raw_type, ontology)
    if _name(raw_type) in WEAK_TYPES or (mapped is not None and mapped in WEAK_TYPES):
        return GROUPS.index("weak")
    return GROUPS.index("untyped" if mapped is None else "known")


def map_index(group: int) -> int:
    """The index in ``MAPS`` of the map that calibrates a room of group ``group`` (index in ``GROUPS``)."""
    return MAPS.index("known" if GROUPS[group] == "known" else "untyped")


def trusted_types(scene: SceneGraph, ontology: OntologyLike) -> SceneGraph:
    """The scene with the type of every ``weak`` room withheld: its presence is inferred from what it shows
    and its box (the untyped rooms' way), whose calibration was measured, not from an Omega row that no
    training building checked."""
    weak = GROUPS.index("weak")
    rooms = tuple(replace(r, type=None) if room_group(r.type, ontology) == weak else r for r in scene.rooms)
    return replace(scene, rooms=rooms)


def room_groups(scene: SceneGraph, ontology: OntologyLike) -> NDArray[np.int64]:
    """``room_group`` of every room ``[rooms]``."""
    return np.array([room_group(room.type, ontology) for room in scene.rooms], np.int64)


def type_name(raw_type: str | None, ontology: OntologyLike) -> str:
    """A room type's name for reports: as given (lower case), ``untyped`` when none is given."""
    return _name(raw_type) or "untyped"


def conditioned(presence: NDArray[np.floating]) -> NDArray[np.float64]:
    """P(room r holds one | the building holds one) ``[rooms]`` of independent presences q ``[rooms]``:
    ``q_r / (1 - prod (1 - q_j))`` (all 0: 0)."""
    q = np.clip(np.asarray(presence, np.float64), 0.0, 1.0)
    some = 1.0 - np.prod(1.0 - q)
    return q / some if some > 0 else np.zeros_like(q)


def _logit(p: NDArray[np.float64]) -> NDArray[np.float64]:
    p = np.clip(p, EPS, 1.0 - EPS)
    return np.log(p / (1.0 - p))


def fit_group(raw: NDArray[np.float64], outcome: NDArray[np.bool_], ridge: float = 1e-3) -> list[float]:
    """``[slope, intercept]`` of the logistic map ``sigmoid(slope * logit(raw) + intercept)`` that maximises
    the likelihood of ``outcome`` (Newton's method, a tiny ridge for separable claims)."""
    x = np.column_stack([_logit(np.asarray(raw, np.float64)), np.ones(len(raw))])
    y = np.asarray(outcome, np.float64)
    w = np.array([1.0, 0.0])
    for _ in range(50):
        p = 1.0 / (1.0 + np.exp(-(x @ w)))
        grad = x.T @ (p - y) + ridge * w
        hess = (x * (p * (1 - p))[:, None]).T @ x + ridge * np.eye(2)
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.abs(step).max() < 1e-9:
            break
    return [round(float(w[0]), 6), round(float(w[1]), 6)]


@lru_cache(maxsize=1)
def shipped_table() -> dict[str, Any]:
    """The shipped table (``TABLE``): ``groups`` {map: [slope, intercept]} (``MAPS``), ``room_mix``, ``spot_mix``."""
    data = json.loads(resources.files("beliefscene").joinpath(TABLE).read_text("utf-8"))
    if not isinstance(data, dict) or data.get("format") != FORMAT or set(data.get("groups", {})) != set(MAPS):
        raise BeliefSceneError(f"{TABLE}: not a {FORMAT} table with the maps {', '.join(MAPS)}")
    return data


def calibrate_conditioned(
    cond: NDArray[np.floating], groups: NDArray[np.int64], table: dict[str, Any] | None = None
) -> NDArray[np.float64]:
    """Calibrated P(room holds one | one in the building) ``[rooms]`` from ``conditioned`` claims ``[rooms]``
    and each room's group ``[rooms]``, by the table's per-group logistic maps (None: the shipped table)."""
    maps = (shipped_table() if table is None else table)["groups"]
    coef = np.array([maps[MAPS[map_index(g)]] for g in np.asarray(groups, np.int64)], np.float64).reshape(-1, 2)
    z = coef[:, 0] * _logit(np.asarray(cond, np.float64)) + coef[:, 1]
    return np.asarray(1.0 / (1.0 + np.exp(-z)), np.float64)


def calibrated_presence(
    presence: NDArray[np.floating], groups: NDArray[np.int64], table: dict[str, Any] | None = None
) -> NDArray[np.float64]:
    """``calibrate_conditioned`` of the ``conditioned`` evidence ``[rooms]``."""
    return calibrate_conditioned(conditioned(presence), groups, table)


@dataclass(frozen=True)
class Hedged:
    """What the planner gets, each ``[rooms]``: ``evidence`` the presence q_r as asked (rooms independent),
    ``calibrated`` the calibrated P(room holds one | one is in the building), ``planning`` the room
    probabilities it plans on; ``maps`` its in-room maps ``[rooms, S, S]``."""

    evidence: NDArray[np.float64]
    calibrated: NDArray[np.float64]
    planning: NDArray[np.float64]
    maps: NDArray[np.float64] | None


def mixed_maps(scene: SceneGraph, maps: NDArray[np.floating], spot_mix: float) -> NDArray[np.float64]:
    """``(1 - spot_mix) * maps + spot_mix * even`` ``[rooms, S, S]``, even: uniform over each room's inside cells."""
    maps = np.asarray(maps, np.float64)
    if spot_mix <= 0:
        return maps
    even = np.stack([inside_mask(room, maps.shape[-1]).astype(np.float64) for room in scene.rooms])
    even /= np.maximum(even.sum(axis=(1, 2), keepdims=True), 1.0)
    return (1.0 - spot_mix) * maps + spot_mix * even


def hedge(
    scene: SceneGraph,
    presence_of: Callable[[SceneGraph], NDArray[np.floating]],
    maps: NDArray[np.floating] | None,
    ontology: OntologyLike,
    table: dict[str, Any] | None = None,
) -> Hedged:
    """The hedged beliefs of a building search from the evidence ``presence_of(graph)`` ``[rooms]`` (the
    target's ``beliefs.presence_probabilities``; asked again with ``trusted_types`` when a room is weak) and
    the model's in-room ``maps`` ``[rooms, S, S]`` (None: even spots), by ``table`` (None: the shipped one).
    The planner plans on the calibrated claims or (``calibrated`` false) on the evidence, tempered by the power
    ``temper`` and mixed with their mean by ``room_mix``."""
    table = shipped_table() if table is None else table
    groups = room_groups(scene, ontology)
    given = np.asarray(presence_of(scene), np.float64)
    weak = groups == GROUPS.index("weak")
    trusted = np.asarray(presence_of(trusted_types(scene, ontology)), np.float64) if weak.any() else given
    c = calibrated_presence(trusted, groups, table)
    base = (c if table.get("calibrated", True) else np.clip(given, 0.0, 1.0)) ** float(table.get("temper", 1.0))
    mix = float(table.get("room_mix", 0.0))
    planning = (1.0 - mix) * base + mix * (base.mean() if len(base) else 0.0)
    spots = None if maps is None else mixed_maps(scene, maps, float(table.get("spot_mix", 0.0)))
    return Hedged(given, c, planning, spots)
