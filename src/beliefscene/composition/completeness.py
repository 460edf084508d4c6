"""P(an unseen instance of a class is in a room), with the room's type and its labeller's completeness inferred.

A room of type t holds class c with frequency ``F[t, c]`` (``room_frequencies``). The scene's labeller
annotated each class the room holds and can name with one unknown probability, its *completeness* k (a
fully annotated Matterport room near 1, a detector's sparse graph far lower), and each annotated object
is seen on its own with ``seen_share`` s. So a class is seen with probability
``k * nameable_c * F[t, c] * (1 - miss_c)``, where ``miss_c = (1 - s) (1 - r_c s)`` is the chance that
none of its instances is seen (one instance, or two with the share ``r_c`` of ``REPEATS``).

``joint_posterior`` weighs every (k on ``GRID``, uniform prior; room type, the caller's prior) by which
classes the room shows (``k rate``; ``UNEXPECTED + k rate`` while the type is inferred, so that one odd
object vetoes no type) and which it does not (``1 - k rate``); a room of known type has one type.
``hidden_presence`` averages, over that posterior, P(c annotated, none seen | c not seen)
``a miss / (1 - a + a miss)`` with ``a = k nameable F``. A room that shows most of what its type holds
is annotated completely, and an anchor it does not show is probably there, hidden; a room showing a
handful says little about any one absent class. Judged on the room alone: one room is all a robot may
have seen, and labellers differ from room to room. ``docs/composition.md`` has the measurements.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.errors import BeliefSceneError

FORMAT = "beliefscene.room_frequencies/1"
RESOURCE = "resources/room_frequencies.json"

GRID = (np.arange(40) + 0.5) / 40
"""Completeness values the posterior is computed on ``[G]``."""

UNEXPECTED = 0.05
"""Added to the chance of seeing a class while the room's type is inferred (the room-type posterior's
epsilon): a class a type rarely holds, seen, lowers that type's weight without ruling it out."""

NEGLIGIBLE = 1e-3
"""Room types of less posterior mass than this are left out of the claims (renormalised)."""

FREQUENCY_FLOOR = 0.01
"""With the room's type given, the classes it holds less often than this are left out of the likelihood
(seen, they say nothing about the labeller's completeness)."""


def miss_probability(repeat_shares: NDArray[np.float64], seen_share: float) -> NDArray[np.float64]:
    """P(no instance of a present, annotated class is seen) ``[C]``: one instance, or two with
    probability ``repeat_shares`` ``[C]``, each seen with ``seen_share``."""
    return np.asarray((1.0 - seen_share) * (1.0 - repeat_shares * seen_share), np.float64)


def joint_posterior(
    seen: NDArray[np.bool_], expected: NDArray[np.float64], miss: NDArray[np.float64], log_prior: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Posterior ``[G, T]`` (sums to 1) over (completeness on ``GRID``, room type) from the classes the
    room shows (``seen`` ``[C]``), P(present and nameable) ``expected`` ``[T, C]`` of each type (at most 1),
    ``miss`` ``[C]`` and the types' log prior ``log_prior`` ``[T]``. One type (``T = 1``): the type is
    given, and the classes it rarely holds (``FREQUENCY_FLOOR``) are left out; several: each seen class
    counts ``UNEXPECTED + k rate``."""
    rate = expected * (1.0 - miss)  # [T, C] P(seen | completeness 1), below 1 times GRID < 1
    if len(expected) == 1:  # the type given: the classes it rarely holds say nothing
        keep = expected[0] >= FREQUENCY_FLOOR
        rate, seen, floor = rate[:, keep], seen[keep], 0.0
    else:
        floor = UNEXPECTED
    on = GRID[:, None, None] * rate[:, seen][None]  # [G, T, seen]
    # every class as not seen (the same for every room of a scene: cached), then the seen ones swapped in
    log_likelihood = _all_unseen(rate.tobytes(), rate.shape) - np.log1p(-on).sum(axis=2)
    log_likelihood += np.log(floor + on).sum(axis=2) + log_prior
    posterior = np.exp(log_likelihood - log_likelihood.max())
    return np.asarray(posterior / posterior.sum(), np.float64)


@lru_cache(maxsize=32)
def _all_unseen(rate: bytes, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """``sum_c log(1 - k rate[t, c])`` ``[G, T]`` of a ``rate`` ``[T, C]`` (float64 bytes): no class seen."""
    values = np.frombuffer(rate, np.float64).reshape(shape)
    out = np.log1p(-GRID[:, None, None] * values[None]).sum(axis=2)
    out.flags.writeable = False  # cached: shared by every caller
    return out


def hidden_presence(
    seen: NDArray[np.bool_], expected: NDArray[np.float64], miss: NDArray[np.float64], log_prior: NDArray[np.float64]
) -> NDArray[np.float64]:
    """P(the class is annotated and none of it seen | none seen) ``[C]``, averaged over ``joint_posterior``
    (same arguments). The value of a seen class is meaningless here: the caller states its own."""
    posterior = joint_posterior(seen, expected, miss, log_prior)
    types = posterior.sum(axis=0) >= NEGLIGIBLE  # the others change no claim by more than about 1e-3
    posterior, expected = posterior[:, types], expected[types]
    annotated = GRID[:, None, None] * expected[None]  # [G, T, C]
    hidden = annotated * miss / (1.0 - annotated * (1.0 - miss))
    return np.asarray(np.tensordot(posterior, hidden, axes=([0, 1], [0, 1])) / posterior.sum(), np.float64)


# -------------------------------------------------------------------------------------- frequencies


@lru_cache(maxsize=1)
def shipped_frequencies() -> dict[str, Any]:
    """The shipped table (``resources/room_frequencies.json``), checked: ``classes`` and ``rooms``
    (room type -> share ``[C]`` of its rooms holding each class)."""
    where = f"beliefscene/{RESOURCE}"
    data = json.loads(resources.files("beliefscene").joinpath(RESOURCE).read_text("utf-8"))
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise BeliefSceneError(f"{where}: not a room frequency table (format {FORMAT!r})")
    classes, rooms = data.get("classes"), data.get("rooms")
    if not isinstance(classes, list) or not isinstance(rooms, dict):
        raise BeliefSceneError(f"{where}: 'classes' must be a list and 'rooms' an object")
    for name, row in rooms.items():
        values = np.asarray(row, np.float64)
        if values.shape != (len(classes),) or not np.all((values >= 0) & (values <= 1)):
            raise BeliefSceneError(f"{where}: room {name!r} needs {len(classes)} shares in [0, 1]")
    return data


def room_frequencies(
    room_types: Sequence[str], classes: Sequence[str], fallback: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``F`` ``[R, C]``: per room type (``room_types``, e.g. an ontology's), the share of rooms of the type
    that hold each class of ``classes``, from the shipped table; a type or class the table lacks takes
    its value from ``fallback`` ``[R, C]`` (the ontology's Omega)."""
    values, known = _table_rows(tuple(room_types), tuple(classes))
    return np.where(known, values, np.asarray(fallback, np.float64))


@lru_cache(maxsize=64)
def _table_rows(room_types: tuple[str, ...], classes: tuple[str, ...]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The shipped table's values ``[R, C]`` for these types and classes, and where it has them ``[R, C]``."""
    table = shipped_frequencies()
    column = {name: j for j, name in enumerate(table["classes"])}
    values = np.zeros((len(room_types), len(classes)), np.float64)
    known = np.zeros_like(values, dtype=bool)
    for i, room in enumerate(room_types):
        row = table["rooms"].get(room)
        for j, name in enumerate(classes):
            if row is not None and name in column:
                values[i, j], known[i, j] = row[column[name]], True
    values.flags.writeable = known.flags.writeable = False  # cached: shared by every caller
    return values, known
