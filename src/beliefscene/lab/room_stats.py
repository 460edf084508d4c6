"""``beliefscene lab derive-room-stats``: the room statistics of the procedural generator, from real data
(prints them; copies nothing).

Reads, in the real data folder (``lab.common.default_data_dir``), ``hm3d-rooms/*.yaml`` (50 HM3D-Semantics
homes: rooms with label, centroid and dims, y up) and ``mp3d/17DRP5sb8fy.house`` (one Matterport3D house)
when present, and prints per room type: how many homes have it, rooms per home, floor area (m^2)
quantiles, aspect ratio (long / short side) quantiles, ceiling height, and the room-room connection
degree. The constants in ``procedural/stats.py`` were rounded from this output.

    beliefscene lab derive-room-stats [DATA_DIR]
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml

from beliefscene.core.labels import CLASSES, map_label, map_room_type
from beliefscene.lab.common import LabParser, default_data_dir

Rooms = list[tuple[str, float, float, float, bool]]


def hm3d_rooms(folder: Path) -> list[tuple[str, Rooms, int]]:
    """Per home: (name, [(type, dx, dz, height, mixed label)], distinct connections); y is up in HM3D."""
    homes = []
    for path in sorted(folder.glob("*.yaml")):
        data = yaml.safe_load(path.read_text("utf-8"))
        rooms = []
        for room in (data.get("rooms") or {}).values():
            label = str(room["label"])
            rtype = map_room_type(label.split("/")[0]) or "other_room"  # "kitchen/living room" -> kitchen
            d = room["dims"]
            rooms.append((rtype, float(d["x"]), float(d["z"]), float(d["y"]), "/" in label))
        pairs = {tuple(sorted(map(int, c))) for c in data.get("connections") or []}
        homes.append((path.stem, rooms, len(pairs)))
    return homes


def quantiles(values: list[float]) -> str:
    q = np.quantile(values, [0.1, 0.5, 0.9])
    return f"p10 {q[0]:5.1f}  p50 {q[1]:5.1f}  p90 {q[2]:5.1f}"


def print_hm3d(folder: Path) -> None:
    homes = hm3d_rooms(folder)
    print(f"# HM3D: {len(homes)} homes, {sum(len(r) for _, r, _ in homes)} rooms")
    per_type: dict[str, list[int]] = defaultdict(list)
    areas: dict[str, list[float]] = defaultdict(list)
    aspects: dict[str, list[float]] = defaultdict(list)
    heights: list[float] = []
    for _, rooms, _ in homes:
        counts = Counter(t for t, *_ in rooms)
        for rtype in {t for _, rs, _ in homes for t, *_ in rs}:
            per_type[rtype].append(counts.get(rtype, 0))
        for rtype, dx, dz, dy, mixed in rooms:
            if mixed:  # open-plan combinations would inflate the single-type areas
                continue
            areas[rtype].append(dx * dz)
            aspects[rtype].append(max(dx, dz) / max(min(dx, dz), 1e-3))
            heights.append(dy)
    print(f"{'type':14s} {'homes%':>6s} {'mean/home':>9s} {'max':>3s}  area m^2 (single-type labels)   aspect")
    for rtype, per_home in sorted(per_type.items(), key=lambda kv: (-sum(kv[1]), kv[0])):  # ties by name
        c = np.array(per_home)
        print(
            f"{rtype:14s} {100 * np.mean(c > 0):6.0f} {c.mean():9.2f} {c.max():3d}  "
            f"{quantiles(areas[rtype])}   {quantiles(aspects[rtype])}"
        )
    n_rooms = [len(r) for _, r, _ in homes]
    print(f"rooms per home: {quantiles([float(n) for n in n_rooms])}; height {quantiles(heights)}")
    total = [sum(dx * dz for _, dx, dz, *_ in r) for _, r, _ in homes]
    print(f"summed room area per home m^2: {quantiles(total)}")
    degree = [2 * e / max(len(r), 1) for _, r, e in homes]
    print(f"mean room-room connections per room: {np.mean(degree):.2f}")


def print_mp3d(path: Path) -> None:
    regions: dict[int, str] = {}
    categories: dict[int, str] = {}
    objects: dict[str, Counter[str]] = defaultdict(Counter)
    sizes: dict[str, list[list[float]]] = defaultdict(list)
    for line in path.read_text("utf-8").splitlines():
        f = line.split()
        if not f:
            continue
        if f[0] == "R":
            lo, hi = np.array(f[9:12], float), np.array(f[12:15], float)
            regions[int(f[1])] = map_room_type(f[5]) or "other_room"
            d = hi - lo
            print(f"mp3d region {f[1]} {regions[int(f[1])]:12s} {d[0]:.2f} x {d[1]:.2f} m, height {d[2]:.2f}")
        elif f[0] == "C":
            categories[int(f[1])] = f[3]
        elif f[0] == "O" and int(f[2]) >= 0 and int(f[3]) in categories:
            label = map_label(categories[int(f[3])])
            if label is None:
                continue
            objects[regions.get(int(f[2]), "other_room")][label] += 1
            sizes[label].append(sorted((2 * np.array(f[13:16], float)).tolist()))
    print("# mp3d objects per room type (mapped to the 35 classes)")
    for rtype, counter in sorted(objects.items()):
        print(f"{rtype:12s} " + ", ".join(f"{k} {v}" for k, v in counter.most_common()))
    print("# mp3d median object extents (sorted full extents, m; 2 x the OBB radii)")
    for label in CLASSES:
        if sizes.get(label):
            print(f"{label:16s} n={len(sizes[label]):2d} {np.round(np.median(sizes[label], axis=0), 2).tolist()}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = LabParser("derive-room-stats", __doc__)
    parser.add_argument("data", nargs="?", type=Path, help="real data folder ($BELIEFSCENE_DATA or ../shared/data)")
    data = parser.parse_args(argv).data or default_data_dir()
    if (data / "hm3d-rooms").is_dir():
        print_hm3d(data / "hm3d-rooms")
    else:
        print(f"{data / 'hm3d-rooms'} not found; skipping HM3D")
    house = data / "mp3d" / "17DRP5sb8fy.house"
    if house.is_file():
        print_mp3d(house)
    return 0
