"""Presence: P(an unseen instance of each class is in a room | what the room shows), its settings and its check.

The one home of the presence claims. ``unseen_presence`` claims for one room, ``presence_table`` for every
room of a scene (the building search's evidence; ``ontology.presence.room_presence`` pools it with
ProcTHOR's annotations, which live a layer up). How a claim is made is a ``PresenceSettings``: which
instances count (those the scene's labeller can name, or every one), whether the labeller's completeness
is judged from the room (``completeness``) or taken as complete (the room-type posterior), whether the
judged claims go through the shipped calibration map (``calibration``), whether the room's type is used.
Three settings are named: ``STATED`` (what a proposal states), ``EXPECTED`` (what the proposal rule reads)
and ``SEARCHED`` (where a robot should look). ``presence_claims`` / ``calibration_report`` measure the
stated claims on a dataset split (``beliefscene evaluate``): in every building, for each of ``HIDINGS``
seeded hidings, a third of its objects (of a known class) is hidden; every room, holding only its visible
objects, claims for every class but the openings; the outcome is 1 when a hidden object of that class is
in the room (``docs/composition.md``, issue 20).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition.calibration import brier_score, calibrate, expected_calibration_error, max_bin_error
from beliefscene.composition.completeness import hidden_presence, miss_probability, room_frequencies
from beliefscene.core.classes import OPENINGS
from beliefscene.core.labels import (
    CLASSES,
    COCO_CLASSES,
    ROOM_TYPES,
    coco_labelled_probability,
    map_room_type,
)
from beliefscene.core.room_priors import geometry_log_likelihood, room_type_prior
from beliefscene.core.scene import Bounds, ObjectNode, Room, SceneGraph

if TYPE_CHECKING:
    from beliefscene.data.dataset import HeatmapDataset


class OntologyLike(Protocol):
    """What presence claims need of an ontology: room types, class names and the matrix ``[R, C]``."""

    @property
    def rooms(self) -> tuple[str, ...]: ...

    @property
    def classes(self) -> tuple[str, ...]: ...

    @property
    def matrix(self) -> NDArray[np.floating]: ...


ROOM_TYPE_EPSILON = 0.05
"""Added to Omega before the room-type likelihood, so one unexpected class does not veto a type."""

REPEATS: dict[str, float] = {
    "bench": 0.09, "book": 0.45, "cabinet": 0.08, "chair": 0.55, "clock": 0.04, "counter": 0.25, "curtain": 0.34,
    "cushion": 0.56, "desk": 0.22, "lamp": 0.42, "microwave": 0.08, "mirror": 0.05, "nightstand": 0.37,
    "picture": 0.45, "plant": 0.36, "shelf": 0.18, "shower": 0.03, "sink": 0.01, "stool": 0.37, "table": 0.23,
    "toilet": 0.06, "towel": 0.42, "tv": 0.04, "vase": 0.42,
}  # fmt: skip
"""Objects that come in sets: the share of rooms holding one object of the class that hold two or
more, in the domain-randomised procedural world (homes, offices, schools, hotels, wellness centres; ``beliefscene
lab derive-repeats``; no real data; curtains counted per window). A seen class is proposed
once more when ``another_probability`` of its share reaches ``min_probability``."""

SEEN_SHARE = 2 / 3
"""Share of a room's objects a plain scene graph is taken to show, each object on its own: the
proposal protocol's (a third hidden). An expected class that was not seen is then probably absent;
0 would treat every unseen class as possibly there."""


Instances = Literal["nameable", "every"]
Labeller = Literal["judged", "complete"]


@dataclass(frozen=True)
class PresenceSettings:
    """How ``unseen_presence`` claims.

    ``instances``: ``"nameable"`` counts only the instances the scene's labeller can name (a blind node it
    would report: the proposals); ``"every"`` counts every instance, named or not (where a robot should
    look: an object no label names was never going to be seen in the graph, so its absence says nothing).
    ``labeller``: ``"judged"``, its completeness judged from the room (``completeness_presence``: the
    types' frequencies and the labeller's completeness; nameable instances only); ``"complete"``, taken
    as complete (the room-type posterior times the chance that the class is there, given that it was not
    seen). ``calibrated``: judged claims go through ``calibration.calibrate`` (the monotone map fitted on
    procedural validation data for their setting, room type given or not; ``docs/composition.md``);
    complete claims are raw. ``use_room_type``: the room's ``type`` when the ontology knows it, else every
    type weighted by home frequency and the room's box. ``seen_share``: the share of the room's objects
    taken as seen, in [0, 1).
    """

    instances: Instances = "nameable"
    labeller: Labeller = "judged"
    calibrated: bool = True
    use_room_type: bool = True
    seen_share: float = SEEN_SHARE

    def __post_init__(self) -> None:
        if not 0.0 <= self.seen_share < 1.0:
            raise ValueError(f"seen_share must be in [0, 1), got {self.seen_share}")
        if self.instances not in ("nameable", "every") or self.labeller not in ("judged", "complete"):
            raise ValueError(f"instances must be nameable or every, labeller judged or complete: {self}")
        if self.labeller == "judged" and self.instances == "every":
            raise ValueError("a judged labeller counts the instances it can name (instances='nameable')")
        if self.calibrated and self.labeller == "complete":
            raise ValueError("only judged claims have a calibration map (calibrated=False)")


STATED = PresenceSettings()
"""The probability a proposal states: nameable instances, the labeller judged, calibrated."""
EXPECTED = PresenceSettings(labeller="complete", calibrated=False)
"""What the proposal rule chooses and ranks by: what the room's type leads one to expect."""
SEARCHED = PresenceSettings(instances="every", labeller="complete", calibrated=False)
"""Where a robot should look: every instance, named by the labeller or not (the building search)."""


def aligned_matrix(ontology: OntologyLike, classes: Sequence[str]) -> NDArray[np.float64]:
    """Omega ``[R, C]`` with columns in ``classes`` order (0 for classes the ontology lacks)."""
    source = {name: j for j, name in enumerate(ontology.classes)}
    matrix = np.asarray(ontology.matrix, np.float64)
    out = np.zeros((len(ontology.rooms), len(classes)), np.float64)
    known = [j for j, name in enumerate(classes) if name in source]
    out[:, known] = matrix[:, [source[classes[j]] for j in known]]
    return np.clip(out, 0.0, 1.0)


def room_type_posterior(
    observed: Sequence[str],
    ontology: OntologyLike,
    classes: Sequence[str] = CLASSES,
    room_type: str | None = None,
    epsilon: float = ROOM_TYPE_EPSILON,
    omega: NDArray[np.float64] | None = None,
    bounds: Bounds | None = None,
    seen_share: float = 0.0,
    nameable: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """P(room type | observed classes, room box) ``[R]``.

    A known ``room_type`` of the ontology gives a one-hot posterior. Otherwise the prior of how
    common each type is in homes (``room_priors.room_type_prior``) times, per distinct observed
    class c, the likelihood ``epsilon + Omega[t, c]``; with ``seen_share`` s > 0, times, per class
    not observed, ``1 - s nameable_c Omega[t, c]`` (the chance it is absent or was missed;
    ``nameable`` ``[C]``: the chance the scene's labeller can name the class, default 1); with
    ``bounds``, times the likelihood of the box's area and aspect ratio
    (``room_priors.geometry_log_likelihood``). ``omega``: ``aligned_matrix(ontology, classes)``
    when the caller has it already.
    """
    rooms = list(ontology.rooms)
    mapped = known_type(room_type, ontology)
    if mapped is not None:
        post = np.zeros(len(rooms), np.float64)
        post[rooms.index(mapped)] = 1.0
        return post
    omega = aligned_matrix(ontology, classes) if omega is None else omega
    index = {name: j for j, name in enumerate(classes)}
    cols = sorted({index[c] for c in observed if c in index})
    log_post = np.log(room_type_prior(rooms))
    if cols:
        log_post += np.log(epsilon + omega[:, cols]).sum(axis=1)
    if seen_share > 0.0:
        unseen = np.setdiff1d(np.arange(len(classes)), cols)
        reach = seen_share * (np.ones(len(classes)) if nameable is None else nameable)[unseen]
        log_post += np.log1p(-reach * omega[:, unseen]).sum(axis=1)
    if bounds is not None:
        log_post += geometry_log_likelihood(bounds, rooms)
    post = np.exp(log_post - log_post.max())
    return np.asarray(post / post.sum(), np.float64)


def unseen_presence(
    room: Room,
    ontology: OntologyLike,
    classes: Sequence[str] = CLASSES,
    settings: PresenceSettings = STATED,
    omega: NDArray[np.float64] | None = None,
    coco_probability: float | None = None,
) -> NDArray[np.float64]:
    """P(at least one instance of each class is in the room, unseen | what the room shows) ``[C]``.

    A class not seen: ``completeness_presence`` for a judged labeller (``settings.labeller``), else the
    room-type posterior (``room_type_posterior``) times the chance that the class is there (and, for
    nameable instances, nameable by the scene's labeller), given that it was not seen (``seen_share`` of
    the objects taken as seen). A seen class: ``another_probability`` of its ``REPEATS`` share. Judged
    claims are calibrated when ``settings.calibrated`` (``PresenceSettings``). ``omega``:
    ``aligned_matrix(ontology, classes)`` when the caller has it already; ``coco_probability``: P(the
    scene is labelled with COCO names), by default ``labels.coco_labelled_probability`` of the room's own
    labels.
    """
    seen_share = settings.seen_share
    seen = {c for o in room.objects if (c := o.class_name) is not None}
    if coco_probability is None:
        coco_probability = coco_labelled_probability(o.raw_label or o.label for o in room.objects)
    omega = aligned_matrix(ontology, classes) if omega is None else omega
    nameable = np.array([1.0 if name in COCO_CLASSES else 1.0 - coco_probability for name in classes])
    room_type = room.type if settings.use_room_type else None
    typed = known_type(room_type, ontology)
    judged = settings.labeller == "judged"
    if judged:
        presence = completeness_presence(seen, room, ontology, typed, classes, omega, nameable, seen_share)
    else:
        post = room_type_posterior(
            list(seen), ontology, classes, room_type, omega=omega, bounds=room.bounds, seen_share=seen_share,
            nameable=nameable,
        )  # fmt: skip
        reach = nameable * omega  # [R, C] P(present and nameable | type)
        # P(there and not seen): a nameable one missed, or (every instance) one the labeller cannot name
        nameable_only = settings.instances == "nameable"
        unseen = reach * (1.0 - seen_share) if nameable_only else omega * (1.0 - seen_share * nameable)
        presence = post @ (unseen / (1.0 - seen_share * reach))  # [C] P(there, unseen | not seen)
    for j, name in enumerate(classes):
        if name in seen:
            presence[j] = another_probability(REPEATS.get(name, 0.0), seen_share)
    if judged and settings.calibrated:
        return calibrate(presence, typed=typed is not None)
    return np.asarray(presence, np.float64)


def completeness_presence(
    seen: set[str],
    room: Room,
    ontology: OntologyLike,
    room_type: str | None,
    classes: Sequence[str],
    omega: NDArray[np.float64],
    nameable: NDArray[np.float64],
    seen_share: float,
) -> NDArray[np.float64]:
    """Raw P(a nameable instance is in the room, unseen | not seen) ``[C]``: ``completeness.hidden_presence``
    with the types' frequencies (``completeness.room_frequencies``, Omega's row where they lack one), for
    the ontology's ``room_type`` alone, or (None) every type weighted by home frequency and the room's box."""
    rooms = list(ontology.rooms)
    frequency = room_frequencies(rooms, classes, omega)  # [R, C]
    if room_type is not None:
        frequency, log_prior = frequency[[rooms.index(room_type)]], np.zeros(1)
    else:
        log_prior = np.log(room_type_prior(rooms)) + geometry_log_likelihood(room.bounds, rooms)
    repeats = np.array([REPEATS.get(name, 0.0) for name in classes])
    shown = np.array([name in seen for name in classes])
    return hidden_presence(shown, nameable * frequency, miss_probability(repeats, seen_share), log_prior)


def presence_table(
    scene: SceneGraph, ontology: OntologyLike, classes: Sequence[str] = CLASSES, unobserved: Collection[str] = ()
) -> NDArray[np.float64]:
    """P(at least one unseen instance of each class is in the room | what the room shows) ``[rooms, C]``,
    counting every instance, named by the scene's labeller or not (``unseen_presence`` with ``SEARCHED``:
    where a robot should look; the building search's room evidence). The labeller's vocabulary is judged
    from the whole building's labels. Rooms of ``unobserved`` (ids: not looked into yet, so showing nothing
    says nothing) claim with ``seen_share`` 0."""
    omega = aligned_matrix(ontology, classes)
    coco = coco_labelled_probability(o.raw_label or o.label for room in scene.rooms for o in room.objects)
    blind = replace(SEARCHED, seen_share=0.0)
    rows = [unseen_presence(room, ontology, classes, blind if room.id in unobserved else SEARCHED, omega, coco)
            for room in scene.rooms]  # fmt: skip
    return np.array(rows, np.float64).reshape(len(scene.rooms), len(classes))


def known_type(room_type: str | None, ontology: OntologyLike) -> str | None:
    """The ontology's room type for a given ``room_type`` (the posterior is then one-hot), or None when it
    is not given or the ontology does not know it (the posterior is inferred)."""
    mapped = map_room_type(room_type) if room_type else None
    return mapped if mapped is not None and mapped in ontology.rooms else None


def another_probability(repeat_share: float, seen_share: float = SEEN_SHARE) -> float:
    """P(one more object of a class is there, unseen | one seen), for a class of which a room with one
    holds two with probability ``repeat_share`` (``REPEATS``) and each is seen with ``seen_share``:
    ``2 r (1 - s) / (2 r (1 - s) + 1 - r)``."""
    more = 2.0 * repeat_share * (1.0 - seen_share)
    return more / (more + 1.0 - repeat_share) if more > 0.0 else 0.0


# -------------------------------------------------------------------------------------- the check

HIDINGS = 2
"""Seeded hidings per building."""
CLAIMED = np.array([j for j, name in enumerate(CLASSES) if name not in OPENINGS])
"""The classes claimed for (``classes.OPENINGS``, doors and windows, are structure, never proposed)."""


def _vec3(values: NDArray[np.float32]) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in values)
    return (x, y, z)


def _room(dataset: HeatmapDataset, index: int, classes: Iterable[int]) -> Room:
    """Room ``index`` of the dataset holding one object per class index in ``classes`` (at its centre: the
    claims read labels, the room type and the box, not positions)."""
    box = Bounds(_vec3(dataset.arrays["room_bounds"][index, :3]), _vec3(dataset.arrays["room_bounds"][index, 3:]))
    centre = _vec3((np.asarray(box.min) + np.asarray(box.max)) / 2)
    kind = int(dataset.arrays["room_type"][index])
    objects = tuple(ObjectNode(f"o{k}", CLASSES[int(c)], centre) for k, c in enumerate(classes))
    room_type = ROOM_TYPES[kind] if kind >= 0 else None
    return Room(str(dataset.arrays["room_ids"][index]), box, room_type, objects=objects)


def presence_claims(
    dataset: HeatmapDataset, buildings: Iterable[int], ontology: OntologyLike, hidings: int = HIDINGS
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(outcomes, claims) ``[n]`` each over every room, hiding and claimed class of ``buildings``."""
    omega = aligned_matrix(ontology, CLASSES)
    object_start, object_class = dataset.arrays["room_object_start"], dataset.arrays["object_class"]
    outcomes, claims = [], []
    for building in buildings:
        rooms = dataset.building_rooms(int(building))
        first, last = int(object_start[rooms.start]), int(object_start[rooms.stop])
        for hiding in range(hidings):
            rng = np.random.default_rng([int(building), hiding])
            hidden = np.zeros(last - first, bool)
            hidden[rng.choice(last - first, -(-(last - first) // 3), replace=False)] = True
            coco = coco_labelled_probability(CLASSES[c] for c in object_class[first:last][~hidden])
            for index in rooms:
                lo, hi = int(object_start[index]) - first, int(object_start[index + 1]) - first
                kinds, gone = object_class[first + lo : first + hi], hidden[lo:hi]
                room = _room(dataset, index, kinds[~gone])
                claims.append(unseen_presence(room, ontology, CLASSES, STATED, omega, coco)[CLAIMED])
                outcomes.append(np.isin(CLAIMED, kinds[gone]).astype(np.float64))
    if not claims:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(outcomes), np.concatenate(claims)


def calibration_report(dataset: HeatmapDataset, split: str, ontology: OntologyLike) -> dict[str, Any]:
    """The ``calibration`` entry of the evaluation report: ECE, largest bin error, Brier score and the number
    of claims (and of claims >= 0.1) on the buildings of ``split``."""
    samples = dataset.split_samples(split)
    buildings = np.unique(dataset.arrays["sample_building"][samples])
    y, p = presence_claims(dataset, buildings, ontology)
    if len(p) == 0:
        return {"claims": 0}
    return {
        "protocol": f"a third of each building's objects hidden ({HIDINGS} seeded hidings); unseen_presence claims",
        "claims": len(p),
        "claims_from_0.1": int(np.sum(p >= 0.1)),
        "ece": expected_calibration_error(y, p),
        "max_bin_error": max_bin_error(y, p),
        "brier": brier_score(y, p),
    }
