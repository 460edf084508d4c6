"""Realism table: how procedural rooms (plain and domain-randomised) compare with real ones.

    python scripts/realism_table.py [--buildings 200] [--shared ../shared/data] [--out docs/realism_table.md]

Statistics, per source (plain procedural, randomised procedural, each real building in the shared
data folder, skipped when absent):

- per class: the share of object centres more than 20 % of the room's extent away from every edge
  of the room's box ("mid-room"), for the classes where procedural and real rooms differ most;
- objects per room (mapped classes), classes observed per building;
- the share of hidden objects (BSG samples, as ``generate`` draws them) whose footprint overlaps a
  visible object of the same class.

Writes a Markdown table to ``--out`` and prints it.
"""

from __future__ import annotations

import argparse
import tempfile
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from beliefscene.core.errors import Issues
from beliefscene.core.scene import SceneGraph
from beliefscene.data.dataset import build_from_scenes, load_dataset
from beliefscene.io.registry import load_any
from beliefscene.learning.batch import BatchBuilder
from beliefscene.procedural import building_seed, generate_building
from beliefscene.procedural.realism import randomise

DEFAULT_SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
CLASSES = ("sofa", "bed", "table", "chair", "sink", "oven", "refrigerator", "plant", "book", "tv")
MIDDLE = 0.2


def procedural(count: int, realism: bool) -> list[SceneGraph]:
    scenes = []
    for i in range(count):
        seed = building_seed(0, i)
        scene = generate_building(seed)
        scenes.append(randomise(scene, np.random.default_rng([seed, 2])) if realism else scene)
    return scenes


def mid_room_share(scenes: Iterable[SceneGraph]) -> tuple[dict[str, tuple[float, int]], float, float]:
    """Per class (share of mid-room centres, count); mean mapped objects per room; classes per building."""
    mid: dict[str, list[bool]] = defaultdict(list)
    per_room, per_building = [], []
    for scene in scenes:
        seen = set()
        for room in scene.rooms:
            (x0, y0, _), (x1, y1, _) = room.bounds.min, room.bounds.max
            mapped = 0
            for obj in room.objects:
                label = obj.class_name
                if label is None:
                    continue
                mapped += 1
                seen.add(label)
                u = (obj.position[0] - x0) / max(x1 - x0, 1e-9)
                v = (obj.position[1] - y0) / max(y1 - y0, 1e-9)
                mid[label].append(min(u, 1 - u, v, 1 - v) > MIDDLE)
            per_room.append(mapped)
        per_building.append(len(seen))
    shares = {c: (float(np.mean(v)), len(v)) for c, v in mid.items()}
    return shares, float(np.mean(per_room)), float(np.mean(per_building))


def overlap_share(scenes: list[SceneGraph], folder: Path) -> float:
    """Share of hidden objects whose footprint overlaps a visible object of their class."""
    data = build_from_scenes(iter(scenes), folder, "check", samples=8, workers=1)
    dataset = load_dataset(data.path)
    batch = BatchBuilder(dataset).build(np.arange(dataset.num_samples))
    inputs = batch.inputs.numpy() > 0
    if len(batch.hidden_room) == 0:
        return float("nan")
    visible = inputs[batch.hidden_room, batch.hidden_class]
    return float((visible & batch.hidden_masks).any(axis=(1, 2)).mean())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--buildings", type=int, default=200, help="procedural buildings per row")
    parser.add_argument("--shared", type=Path, default=DEFAULT_SHARED)
    parser.add_argument("--out", type=Path, default=Path("docs/realism_table.md"))
    args = parser.parse_args()
    sources: dict[str, list[SceneGraph]] = {
        "procedural, plain": procedural(args.buildings, False),
        "procedural, randomised": procedural(args.buildings, True),
    }
    for path in sorted(args.shared.glob("gibson3dsg/*.npz")) + sorted(args.shared.glob("mp3d/*.house")):
        sources[path.stem.replace("3DSceneGraph_", "gibson ")] = [load_any(path, Issues())]
    head = "| source | objects / room | classes / building | hidden on same class | " + " | ".join(CLASSES) + " |"
    lines = [
        f"Share of object centres more than {MIDDLE:.0%} of the room's extent from every edge of its box, per class "
        "(count in brackets); objects per room and classes per building count mapped objects; "
        "'hidden on same class': share of hidden objects of BSG samples whose footprint overlaps a visible "
        "object of the same class.",
        "",
        head,
        "|" + "---|" * (4 + len(CLASSES)),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for k, (name, scenes) in enumerate(sources.items()):
            shares, per_room, per_building = mid_room_share(scenes)
            overlap = overlap_share(scenes, Path(tmp) / str(k))
            cells = [f"{shares[c][0]:.0%} ({shares[c][1]})" if c in shares else "-" for c in CLASSES]
            lines.append(
                f"| {name} | {per_room:.1f} | {per_building:.1f} | {overlap:.0%} | " + " | ".join(cells) + " |"
            )
    text = "\n".join(lines) + "\n"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
