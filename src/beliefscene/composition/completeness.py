"""P(an unseen instance of a class is in a room of known type), with the labeller's completeness inferred.

A room of known type t holds class c with frequency ``F[t, c]`` (``room_frequencies``). The scene's
labeller annotated each class the room holds and can name with one unknown probability, its
*completeness* k (a fully annotated Matterport room near 1, a detector's sparse graph far lower), and
each annotated object is seen on its own with ``seen_share`` s. So a class is seen with probability
``k * nameable_c * F[t, c] * (1 - miss_c)``, where ``miss_c = (1 - s) (1 - r_c s)`` is the chance that
none of its instances is seen (one instance, or two with the share ``r_c`` of ``REPEATS``).

``completeness_posterior`` weighs a grid of k (uniform prior) by which classes the room shows and
which it does not, over the classes its type holds (``F`` at least ``FREQUENCY_FLOOR``);
``typed_presence`` averages, over that posterior, P(c annotated, none seen | c not seen)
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
LOG_GRID = np.log(GRID)

FREQUENCY_FLOOR = 0.01
"""Classes a room's type holds less often than this say nothing about the labeller's completeness."""


def miss_probability(repeat_shares: NDArray[np.float64], seen_share: float) -> NDArray[np.float64]:
    """P(no instance of a present, annotated class is seen) ``[C]``: one instance, or two with
    probability ``repeat_shares`` ``[C]``, each seen with ``seen_share``."""
    return np.asarray((1.0 - seen_share) * (1.0 - repeat_shares * seen_share), np.float64)


def completeness_posterior(
    seen: NDArray[np.bool_], expected: NDArray[np.float64], miss: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Posterior over ``GRID`` ``[G]`` (sums to 1) of the labeller's completeness, from the classes the
    room shows (``seen`` ``[C]``) and P(present and nameable) ``expected`` ``[C]`` of its type."""
    used = expected >= FREQUENCY_FLOOR
    rate = expected[used] * (1.0 - miss[used])  # P(seen | completeness 1) [used], at least 1e-4
    shown = seen[used]
    # seen classes: log(k rate) summed; the others: log(1 - k rate), k < 1 and rate <= 1 keep it finite
    log_likelihood = shown.sum() * LOG_GRID + np.log1p(-GRID[:, None] * rate[None, ~shown]).sum(axis=1)
    posterior = np.exp(log_likelihood - log_likelihood.max())
    return np.asarray(posterior / posterior.sum(), np.float64)


def typed_presence(
    seen: NDArray[np.bool_], expected: NDArray[np.float64], miss: NDArray[np.float64]
) -> NDArray[np.float64]:
    """P(the class is annotated and none of it seen | none seen) ``[C]``, averaged over the completeness
    posterior (``seen``, ``expected``, ``miss``: ``[C]`` as for ``completeness_posterior``). The value of a
    seen class is meaningless here: the caller states its own."""
    posterior = completeness_posterior(seen, expected, miss)
    annotated = np.clip(GRID[:, None] * expected[None], 0.0, 1.0)  # [G, C]
    hidden = annotated * miss / (1.0 - annotated + annotated * miss)
    return np.asarray(posterior @ hidden, np.float64)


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
