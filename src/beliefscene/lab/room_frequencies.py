"""``beliefscene lab derive-room-frequencies``: per room type, the share of rooms holding each class.

Writes ``resources/room_frequencies.json``. The typed presence claims (``composition.completeness``) read
frequencies, and the ontology's Omega is a blend of rankings (an embedding model's scores among them)
whose values are compressed (a bed in a bedroom 0.74). The frequencies are the procedural generator's
own rules, counted over its plain buildings, every object annotated (``ontology.procedural.presence_table``:
``BUILDINGS`` buildings of seed ``SEED``); types it does not make take the row of their analogue
(``ANALOGUES``). No real data is read. ``tests/test_completeness.py`` checks that the shipped file matches
the generator's current rules.

    beliefscene lab derive-room-frequencies [--out FILE]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from beliefscene.composition.completeness import FORMAT
from beliefscene.core.files import atomic_write_json
from beliefscene.core.labels import CLASSES
from beliefscene.lab.common import LabParser, resource_path
from beliefscene.ontology.procedural import ANALOGUES, BUILDINGS, SEED, presence_table, rules_digest

RESOURCE = "room_frequencies.json"
COMMAND = "beliefscene lab derive-room-frequencies"


def frequency_table() -> dict[str, Any]:
    """The table's JSON: generated types and their analogues, shares rounded to 3 decimals."""
    generated = presence_table(BUILDINGS, SEED)
    rows = {room: generated[room] for room in sorted(generated)}
    rows.update({room: generated[analogue] for room, analogue in sorted(ANALOGUES.items()) if analogue in generated})
    return {
        "format": FORMAT,
        "source": f"beliefscene.procedural rules {rules_digest()}: {BUILDINGS} plain buildings, seed {SEED}",
        "command": COMMAND,
        "classes": list(CLASSES),
        "rooms": {room: [round(float(v), 3) for v in row] for room, row in sorted(rows.items())},
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = LabParser("derive-room-frequencies", __doc__)
    parser.add_argument("--out", default=str(resource_path(RESOURCE)), help=f"default: the shipped {RESOURCE}")
    args = parser.parse_args(argv)
    table = frequency_table()
    atomic_write_json(args.out, table)
    print(f"wrote {args.out}: {len(table['rooms'])} room types x {len(CLASSES)} classes ({table['source']})")
    return 0
