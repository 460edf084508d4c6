"""Time ``generate_buildings(N)`` (single process) and write the numbers to ``results/procedural.json``.

python benchmarks/bench_procedural.py [N]
"""

from __future__ import annotations

import json
import platform
import sys
import time
from collections import Counter
from pathlib import Path

from beliefscene.procedural import generate_buildings

RESULTS = Path(__file__).resolve().parent / "results" / "procedural.json"


def main() -> None:
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    rooms = objects = 0
    kinds: Counter[str] = Counter()
    start = time.perf_counter()
    for scene in generate_buildings(count, seed=0):
        rooms += len(scene.rooms)
        objects += scene.num_objects
        kinds[str(scene.meta["kind"])] += 1
    seconds = time.perf_counter() - start
    result = {
        "buildings": count,
        "seconds": round(seconds, 3),
        "buildings_per_s": round(count / seconds, 1),
        "ms_per_building": round(1000 * seconds / count, 2),
        "rooms": rooms,
        "objects": objects,
        "rooms_per_building": round(rooms / count, 2),
        "objects_per_room": round(objects / max(rooms, 1), 2),
        "kinds": dict(kinds),
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
    print(json.dumps(result, indent=1))
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=1) + "\n", "utf-8")


if __name__ == "__main__":
    main()
