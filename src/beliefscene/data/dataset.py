"""Heatmap dataset builder and loader (``docs/design.md`` sections 3 and 4).

A dataset folder holds ``meta.json`` and ``arrays.npz``. Rooms are stored once (bounds, type,
counts ``O``, sparse ground truth ``L``, packed object footprints); a *sample* is a building with
some objects of each room hidden (the blind nodes), stored as the list of hidden object indices.
Inputs ``L''`` are rebuilt from the visible footprints on demand, so 100 000 room samples take a
few tens of MB. Splits are 80/10/10 by building, seeded. "Samples" in counts are room samples.
"""

from __future__ import annotations

import os
import zipfile
import zlib
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from beliefscene.core.errors import BeliefSceneError, Issues
from beliefscene.core.files import (
    atomic_savez,
    atomic_write_json,
    one_line,
    read_json,
    write_folder_atomically,
)
from beliefscene.core.grid import grid_problem
from beliefscene.core.heatmaps import DEFAULT_GRID, REMOVED_FRACTION, expected_occupancy, room_footprints
from beliefscene.core.hiding import MAX_HIDDEN_FRACTION, choose_hidden
from beliefscene.core.labels import CLASSES, ROOM_TYPES, map_room_type
from beliefscene.core.scene import SceneGraph

FORMAT = "beliefscene.dataset/1"
SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class EncodedBuilding:
    """One building's rooms, objects, ground truth and samples; indices are local to the building."""

    building_id: str
    room_ids: list[str]
    room_bounds: NDArray[np.float32]  # [R, 6] xmin ymin zmin xmax ymax zmax
    room_type: NDArray[np.int16]  # [R] index into ROOM_TYPES, -1 unknown
    room_counts: NDArray[np.int16]  # [R, C]
    object_room: NDArray[np.int32]  # [N]
    object_class: NDArray[np.int8]  # [N]
    object_footprint: NDArray[np.uint8]  # [N, ceil(S*S/8)] packed bits
    gt_room: NDArray[np.int32]  # [P]
    gt_class: NDArray[np.int8]  # [P]
    gt_values: NDArray[np.uint8]  # [P, S, S] quantised to 1/255
    edges: NDArray[np.int32]  # [E, 2]
    samples_hidden: list[NDArray[np.int32]]  # per sample: hidden object indices


def encode_building(
    scene: SceneGraph, grid: int, samples: int, seed: int, fraction: float = REMOVED_FRACTION
) -> EncodedBuilding:
    """Rasterise a building's rooms and draw ``samples`` BSG samples (blind objects per room)."""
    num_classes = len(CLASSES)
    room_index = {room.id: i for i, room in enumerate(scene.rooms)}
    bounds, types, counts = [], [], []
    obj_room, obj_class, obj_masks = [], [], []
    gt_room, gt_class, gt_values = [], [], []
    for r, room in enumerate(scene.rooms):
        bounds.append([*room.bounds.min, *room.bounds.max])
        room_type = map_room_type(room.type)
        types.append(ROOM_TYPES.index(room_type) if room_type in ROOM_TYPES else -1)
        classes, masks = room_footprints(room, grid)
        counts.append(np.bincount(classes, minlength=num_classes))
        obj_room.append(np.full(len(classes), r, np.int32))
        obj_class.append(classes)
        obj_masks.append(masks)
        truth = expected_occupancy(classes, masks, num_classes, fraction)
        present = np.flatnonzero(truth.reshape(num_classes, -1).max(axis=1) > 0)
        gt_room.append(np.full(len(present), r, np.int32))
        gt_class.append(present)
        gt_values.append(np.round(truth[present] * 255).astype(np.uint8))
    object_room = np.concatenate(obj_room) if obj_room else np.zeros(0, np.int32)
    rng = np.random.default_rng(seed)
    hidden = [draw_hidden(object_room, len(scene.rooms), rng) for _ in range(samples)]
    edges = [(room_index[a], room_index[b]) for a, b in scene.edges if a in room_index and b in room_index]
    masks_all = np.concatenate(obj_masks) if obj_masks else np.zeros((0, grid, grid), bool)
    return EncodedBuilding(
        building_id=scene.id,
        room_ids=[room.id for room in scene.rooms],
        room_bounds=np.array(bounds, np.float32).reshape(-1, 6),
        room_type=np.array(types, np.int16),
        room_counts=np.array(counts, np.int16).reshape(-1, num_classes),
        object_room=object_room,
        object_class=np.concatenate(obj_class).astype(np.int8),
        object_footprint=np.packbits(masks_all.reshape(len(masks_all), grid * grid), axis=1),
        gt_room=np.concatenate(gt_room),
        gt_class=np.concatenate(gt_class).astype(np.int8),
        gt_values=np.concatenate(gt_values).reshape(-1, grid, grid),
        edges=np.array(edges, np.int32).reshape(-1, 2),
        samples_hidden=hidden,
    )


def draw_hidden(object_room: NDArray[np.int32], num_rooms: int, rng: np.random.Generator) -> NDArray[np.int32]:
    """Indices of the objects a BSG sample hides, room by room by the hiding rule ``transforms.choose_hidden``."""
    hidden = []
    for r in range(num_rooms):
        objects = np.flatnonzero(object_room == r)
        hidden.append(objects[choose_hidden(len(objects), rng)])
    return np.concatenate(hidden).astype(np.int32) if hidden else np.zeros(0, np.int32)


# ----------------------------------------------------------------------------- the stored dataset


@dataclass(frozen=True)
class HeatmapDataset:
    """A loaded dataset: flat arrays over all buildings (global indices), see ``save_dataset``."""

    path: Path
    meta: dict[str, Any]
    arrays: dict[str, NDArray[Any]]

    @property
    def grid(self) -> int:
        return int(self.meta["grid"])

    @property
    def classes(self) -> tuple[str, ...]:
        return tuple(self.meta["classes"])

    @property
    def num_buildings(self) -> int:
        return len(self.arrays["building_split"])

    @property
    def num_samples(self) -> int:
        return len(self.arrays["sample_building"])

    def building_rooms(self, building: int) -> range:
        start = self.arrays["building_room_start"]
        return range(int(start[building]), int(start[building + 1]))

    def sample_hidden(self, sample: int) -> NDArray[np.int32]:
        start = self.arrays["sample_hidden_start"]
        return self.arrays["sample_hidden"][start[sample] : start[sample + 1]]

    def split_samples(self, split: str) -> NDArray[np.int64]:
        """Sample indices of a split (``all`` = every sample)."""
        if split == "all":
            return np.arange(self.num_samples)
        if split not in SPLITS:
            raise BeliefSceneError(f"unknown split {split!r} (use train, val, test or all)", self.path)
        building_split = self.arrays["building_split"][self.arrays["sample_building"]]
        return np.flatnonzero(building_split == SPLITS.index(split))

    def room_samples(self, samples: NDArray[np.int64]) -> int:
        """Number of room samples in the given building samples."""
        start = self.arrays["building_room_start"]
        b = self.arrays["sample_building"][samples]
        return int((start[b + 1] - start[b]).sum())


def assign_splits(num_buildings: int, seed: int) -> NDArray[np.int8]:
    """80/10/10 split by building (0 train, 1 val, 2 test), seeded; every split non-empty from 3 buildings."""
    order = np.random.default_rng(seed).permutation(num_buildings)
    split = np.zeros(num_buildings, np.int8)
    n_val = max(1, round(0.1 * num_buildings)) if num_buildings >= 3 else 0
    n_test = max(1, round(0.1 * num_buildings)) if num_buildings >= 3 else 0
    split[order[:n_test]] = 2
    split[order[n_test : n_test + n_val]] = 1
    return split


def _concat(parts: Sequence[NDArray[Any]], dtype: Any, tail: tuple[int, ...] = ()) -> NDArray[Any]:
    return np.concatenate(parts).astype(dtype) if parts else np.zeros((0, *tail), dtype)


def save_dataset(
    buildings: Sequence[EncodedBuilding], out: str | Path, grid: int, seed: int, meta_extra: dict[str, Any]
) -> HeatmapDataset:
    """Concatenate encoded buildings into global arrays and write ``out`` atomically (as a whole folder:
    ``meta.json`` and ``arrays.npz`` always of the same build)."""
    out = Path(out)
    if not buildings:
        raise BeliefSceneError("no buildings to write: every input was empty or invalid", out)
    room_offset = np.cumsum([0] + [len(b.room_ids) for b in buildings])
    object_offset = np.cumsum([0] + [len(b.object_class) for b in buildings])
    sample_building, hidden = [], []
    for i, b in enumerate(buildings):
        for h in b.samples_hidden:
            sample_building.append(i)
            hidden.append(h + object_offset[i])
    hidden_start = np.cumsum([0] + [len(h) for h in hidden])
    object_room = [b.object_room + room_offset[i] for i, b in enumerate(buildings)]
    object_room_all = _concat(object_room, np.int32)
    arrays: dict[str, NDArray[Any]] = {
        "building_ids": np.array([b.building_id for b in buildings]),
        "building_split": assign_splits(len(buildings), seed),
        "building_room_start": room_offset.astype(np.int64),
        "room_ids": np.array([r for b in buildings for r in b.room_ids]),
        "room_bounds": _concat([b.room_bounds for b in buildings], np.float32, (6,)),
        "room_type": _concat([b.room_type for b in buildings], np.int16),
        "room_counts": _concat([b.room_counts for b in buildings], np.int16, (len(CLASSES),)),
        "room_object_start": np.searchsorted(object_room_all, np.arange(room_offset[-1] + 1)).astype(np.int64),
        "object_class": _concat([b.object_class for b in buildings], np.int8),
        "object_footprint": _concat([b.object_footprint for b in buildings], np.uint8, ((grid * grid + 7) // 8,)),
        "gt_room": _concat([b.gt_room + room_offset[i] for i, b in enumerate(buildings)], np.int32),
        "gt_class": _concat([b.gt_class for b in buildings], np.int8),
        "gt_values": _concat([b.gt_values for b in buildings], np.uint8, (grid, grid)),
        "edges": _concat([b.edges + room_offset[i] for i, b in enumerate(buildings)], np.int32, (2,)),
        "sample_building": np.array(sample_building, np.int32),
        "sample_hidden_start": hidden_start.astype(np.int64),
        "sample_hidden": _concat(hidden, np.int32),
    }
    meta = {
        "format": FORMAT,
        "grid": grid,
        "classes": list(CLASSES),
        "room_types": list(ROOM_TYPES),
        "seed": seed,
        "removed_fraction": REMOVED_FRACTION,
        "max_hidden_fraction": MAX_HIDDEN_FRACTION,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        **meta_extra,
    }

    def write(folder: Path) -> None:
        atomic_savez(folder / "arrays.npz", **arrays)
        meta["summary"] = {**summarise(HeatmapDataset(folder, meta, arrays)), "path": str(out)}
        atomic_write_json(folder / "meta.json", meta)

    write_folder_atomically(out, write)
    return HeatmapDataset(out, meta, arrays)


META_TYPES: dict[str, type | tuple[type, ...]] = {"format": str, "grid": int, "classes": list, "room_types": list}
"""Keys every ``meta.json`` holds, with their types."""
ARRAYS = ("building_ids", "building_split", "building_room_start", "room_ids", "room_bounds", "room_type",
          "room_counts", "room_object_start", "object_class", "object_footprint", "gt_room", "gt_class", "gt_values",
          "edges", "sample_building", "sample_hidden_start", "sample_hidden")  # fmt: skip
"""The arrays of ``arrays.npz`` (see ``save_dataset``)."""
SUMMARY_COUNTS = {"buildings": "building_ids", "rooms": "room_ids", "objects": "object_class",
                  "graph_samples": "sample_building"}  # fmt: skip
"""``meta.json`` summary counts and the array whose length each one is (a mismatch: arrays of another build)."""


DATASET_FILES = ("meta.json", "arrays.npz")
"""What a dataset folder holds (``generate`` replaces a folder holding only these)."""


def _read_meta(path: Path) -> dict[str, Any]:
    """``meta.json``, checked for the keys and types a dataset needs."""
    file = path / "meta.json"
    meta = read_json(file, "meta.json")
    if not isinstance(meta, dict):
        raise BeliefSceneError(f"damaged dataset: meta.json must be a JSON object, not {type(meta).__name__}", file)
    if meta.get("format") != FORMAT:
        raise BeliefSceneError(f"unsupported dataset format {meta.get('format')!r} (expected {FORMAT})", file)
    for key, kind in META_TYPES.items():
        if key not in meta:
            raise BeliefSceneError(f"damaged dataset: meta.json has no {key!r}", file)
        if not isinstance(meta[key], kind) or isinstance(meta[key], bool):
            raise BeliefSceneError(f"damaged dataset: meta.json {key!r} is {type(meta[key]).__name__}", file)
    if (problem := grid_problem(meta["grid"])) is not None:
        raise BeliefSceneError(f"damaged dataset: meta.json grid {problem}", file)
    for key in ("classes", "room_types"):
        if not meta[key] or not all(isinstance(name, str) for name in meta[key]):
            raise BeliefSceneError(f"damaged dataset: meta.json {key!r} must be a non-empty list of names", file)
    return meta


def _read_arrays(path: Path) -> dict[str, NDArray[Any]]:
    """Every array of ``arrays.npz`` (no pickles); a truncated or empty file is one error."""
    file = path / "arrays.npz"
    try:
        with np.load(file, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as error:
        problem = one_line(str(error)) or type(error).__name__
        raise BeliefSceneError(f"damaged dataset: cannot read arrays.npz ({problem})", file) from None


def _shapes(meta: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> dict[str, tuple[int, ...]]:
    """The shape every array must have, from the lengths it is indexed by."""
    grid, classes = meta["grid"], len(meta["classes"])
    b, r, n = len(arrays["building_ids"]), len(arrays["room_ids"]), len(arrays["object_class"])
    p, m, h = len(arrays["gt_room"]), len(arrays["sample_building"]), len(arrays["sample_hidden"])
    return {
        "building_split": (b,), "building_room_start": (b + 1,), "room_bounds": (r, 6), "room_type": (r,),
        "room_counts": (r, classes), "room_object_start": (r + 1,), "object_footprint": (n, (grid * grid + 7) // 8),
        "gt_class": (p,), "gt_values": (p, grid, grid), "edges": (len(arrays["edges"]), 2),
        "sample_hidden_start": (m + 1,), "sample_hidden": (h,),
    }  # fmt: skip


def _check_offsets(name: str, start: NDArray[Any], end: int, file: Path) -> None:
    """An offsets array: 0 first, never decreasing, ``end`` last."""
    if start[0] != 0 or start[-1] != end or bool((np.diff(start) < 0).any()):
        raise BeliefSceneError(f"damaged dataset: {name} is not a list of offsets from 0 to {end}", file)


def _check_indices(name: str, values: NDArray[Any], end: int, file: Path) -> None:
    """An index array: integers in ``[0, end)``."""
    if not np.issubdtype(values.dtype, np.integer):
        raise BeliefSceneError(f"damaged dataset: {name} holds {values.dtype}, expected integers", file)
    if len(values) and (int(values.min()) < 0 or int(values.max()) >= end):
        raise BeliefSceneError(f"damaged dataset: {name} holds an index outside [0, {end})", file)


def check_dataset(meta: dict[str, Any], arrays: dict[str, NDArray[Any]], path: Path) -> None:
    """Raise one clear error when the arrays are missing, of the wrong shape, out of range or disagree
    with each other or with ``meta.json`` (e.g. the arrays of another build)."""
    file = path / "arrays.npz"
    missing = [key for key in ARRAYS if key not in arrays]
    if missing:
        raise BeliefSceneError(f"damaged dataset: arrays.npz lacks {', '.join(missing)}", file)
    for name, shape in _shapes(meta, arrays).items():
        if arrays[name].shape != shape:
            got = list(arrays[name].shape)
            raise BeliefSceneError(f"damaged dataset: {name} has shape {got}, the other arrays say {list(shape)}", file)
    rooms, objects = len(arrays["room_ids"]), len(arrays["object_class"])
    _check_offsets("building_room_start", arrays["building_room_start"], rooms, file)
    _check_offsets("room_object_start", arrays["room_object_start"], objects, file)
    _check_offsets("sample_hidden_start", arrays["sample_hidden_start"], len(arrays["sample_hidden"]), file)
    for name, end in (("building_split", len(SPLITS)), ("object_class", len(meta["classes"])),
                      ("gt_room", rooms), ("gt_class", len(meta["classes"])), ("edges", rooms),
                      ("sample_building", len(arrays["building_ids"])), ("sample_hidden", objects)):  # fmt: skip
        _check_indices(name, arrays[name].reshape(-1), end, file)
    if not np.isfinite(arrays["room_bounds"]).all():
        raise BeliefSceneError("damaged dataset: room_bounds holds NaN or infinite values", file)
    summary = meta.get("summary")
    for key, name in SUMMARY_COUNTS.items():
        if isinstance(summary, dict) and summary.get(key, len(arrays[name])) != len(arrays[name]):
            problem = f"meta.json counts {summary[key]} {key}, arrays.npz holds {len(arrays[name])}"
            raise BeliefSceneError(f"damaged dataset: {problem} (files of two builds?)", path)


def load_dataset(path: str | Path) -> HeatmapDataset:
    """Open a dataset folder written by ``save_dataset``, checking its format version and that its files are
    whole and agree (``check_dataset``); one clear error naming the file if not."""
    path = Path(path)
    if not (path / "meta.json").is_file() or not (path / "arrays.npz").is_file():
        raise BeliefSceneError("not a beliefscene dataset (meta.json and arrays.npz expected)", path)
    meta = _read_meta(path)
    arrays = _read_arrays(path)
    check_dataset(meta, arrays, path)
    return HeatmapDataset(path, meta, arrays)


def summarise(dataset: HeatmapDataset) -> dict[str, Any]:
    """The ``info --json`` object: buildings, rooms, samples (room samples), grid, classes, splits."""
    splits = {name: dataset.room_samples(dataset.split_samples(name)) for name in SPLITS}
    counts = dataset.arrays["room_counts"]
    return {
        "path": str(dataset.path),
        "source": dataset.meta.get("source"),
        "buildings": dataset.num_buildings,
        "rooms": len(dataset.arrays["room_ids"]),
        "objects": len(dataset.arrays["object_class"]),
        "samples": sum(splits.values()),
        "graph_samples": dataset.num_samples,
        "grid": dataset.grid,
        "classes": list(dataset.classes),
        "splits": splits,
        "buildings_per_split": {
            name: int((dataset.arrays["building_split"] == i).sum()) for i, name in enumerate(SPLITS)
        },
        "objects_per_class": {c: int(n) for c, n in zip(dataset.classes, counts.sum(axis=0), strict=True)},
        "disk_bytes": sum(f.stat().st_size for f in dataset.path.iterdir() if f.is_file()),
    }


# ----------------------------------------------------------------------------- building a dataset


def procedural_building(index: int, seed: int, realism: bool = True) -> SceneGraph:
    """Building ``index`` of the procedural dataset of master ``seed``, as it is trained on
    (domain-randomised unless ``realism`` is False)."""
    from beliefscene.procedural import building_seed, generate_building
    from beliefscene.procedural.realism import randomise

    scene = generate_building(building_seed(seed, index))
    return randomise(scene, np.random.default_rng([building_seed(seed, index), 2])) if realism else scene


def _procedural_job(job: tuple[int, int, int, int, bool]) -> EncodedBuilding:
    from beliefscene.procedural import building_seed

    index, seed, grid, samples, realism = job
    scene = procedural_building(index, seed, realism)
    return encode_building(scene, grid, samples, seed=building_seed(seed, index) + 1)


def _scene_job(job: tuple[SceneGraph, int, int, int]) -> EncodedBuilding:
    scene, seed, grid, samples = job
    return encode_building(scene, grid, samples, seed)


def _run_jobs(function: Any, jobs: Iterable[Any], total: int, workers: int, desc: str) -> list[EncodedBuilding]:
    workers = workers or os.cpu_count() or 1
    if workers == 1 or total < 8:
        return [function(job) for job in tqdm(jobs, total=total, desc=desc, unit="bldg")]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        chunk = max(1, total // (workers * 8))
        return list(tqdm(pool.map(function, jobs, chunksize=chunk), total=total, desc=desc, unit="bldg"))


def build_procedural(
    buildings: int,
    out: str | Path,
    seed: int = 0,
    grid: int = DEFAULT_GRID,
    samples: int = 4,
    workers: int = 0,
    realism: bool = True,
) -> HeatmapDataset:
    """Generate ``buildings`` procedural buildings and write their heatmap dataset to ``out``.

    ``realism``: domain-randomise every building (``sources.procedural.realism``); False gives the
    plain rule-furnished buildings (the paper's kind of synthetic data)."""
    if buildings < 1:
        raise BeliefSceneError("--buildings must be at least 1")
    jobs = ((i, seed, grid, samples, realism) for i in range(buildings))
    encoded = _run_jobs(_procedural_job, jobs, buildings, workers, "generating buildings")
    extra = {"source": "procedural", "buildings_requested": buildings, "realism": realism}
    return save_dataset(encoded, out, grid, seed, extra)


def build_from_scenes(
    scenes: Iterator[SceneGraph],
    out: str | Path,
    source: str,
    seed: int = 0,
    grid: int = DEFAULT_GRID,
    samples: int = 4,
    workers: int = 0,
    issues: Issues | None = None,
) -> HeatmapDataset:
    """Write the heatmap dataset of already loaded scene graphs (real data sources).

    Rooms whose objects all have unknown labels stay (they are rooms); a building without any object
    of a known class teaches nothing and is skipped, counted in ``issues``."""
    issues = issues if issues is not None else Issues()
    loaded = []
    for scene in scenes:
        if any(o.class_name is not None for room in scene.rooms for o in room.objects):
            loaded.append(scene)
        else:
            issues.report(
                "building without a known object",
                f"no object of building {scene.id!r} has a known class; building skipped",
                str(scene.meta.get("path", scene.id)),
            )
    jobs = [(scene, seed + i, grid, samples) for i, scene in enumerate(loaded)]
    encoded = _run_jobs(_scene_job, jobs, len(jobs), workers, "rasterising buildings")
    extra: dict[str, Any] = {
        "source": source,
        "issues": {k: int(v) for k, v in issues.counts.items()},
        "unknown_labels": dict(issues.unknown_labels.most_common(50)),
    }
    return save_dataset(encoded, out, grid, seed, extra)


# ----------------------------------------------------------------------------- command line
