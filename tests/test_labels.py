"""The label mapping: hand-written cases, and all 1659 Matterport3D raw categories when the data is present."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from beliefscene.core.labels import CLASSES, lookup_label, map_label, map_label_first, map_room_type, synonym_table

STRUCTURAL = {"void", "wall", "floor", "ceiling", "column", "beam", "stairs", "railing", "unlabeled"}
"""mpcat40 groups that are building structure or annotation markers: never an object class."""

EXPECTED: dict[str, set[str]] = {
    "bed": {"bed"},
    "sofa": {"sofa"},
    "chair": {"chair"},
    "toilet": {"toilet"},
    "sink": {"sink"},
    "bathtub": {"bathtub"},
    "mirror": {"mirror"},
    "towel": {"towel"},
    "curtain": {"curtain"},
    "blinds": {"curtain"},
    "cushion": {"cushion"},
    "window": {"window"},
    "door": {"door"},
    "fireplace": {"fireplace"},
    "chest_of_drawers": {"chest_of_drawers", "nightstand"},
    "stool": {"stool"},
    "counter": {"counter"},
    "tv_monitor": {"tv"},
    "plant": {"plant"},
    "picture": {"picture"},
    "cabinet": {"cabinet", "desk"},
    "table": {"table", "dining_table", "desk", "nightstand"},
    "shelving": {"shelf"},
    "shower": {"shower", "door"},
    "seating": {"bench", "chair", "stool"},
}
"""mpcat40 groups that are clearly one of our classes -> the classes their raw categories may map to."""

EXCEPTIONS: dict[str, str | None] = {
    "buffet": "cabinet",  # a sideboard, filed under counter by mpcat40
    "cabinet with desk": "cabinet",
    "whiteboard": None,  # filed under tv_monitor; not a screen
    "bulletin board": None,
    "reflection": None,  # mirror reflections annotated as pictures
    "easel": None,  # filed under shelving
    "tripod": None,
}


def _mp3d(raw: str, mpcat40: str) -> str | None:
    """How the Matterport3D loader labels an object: the raw category first, then its mpcat40 name."""
    return map_label_first(raw, mpcat40)


# ----------------------------------------------------------------------------- without the shared data


def test_label_space_is_fixed():
    assert len(CLASSES) == 35 and len(set(CLASSES)) == 35
    for name in ("plant", "window", "lamp", "table", "stove", "refrigerator"):  # the paper's examples
        assert name in CLASSES
    assert all(map_label(name) == name for name in CLASSES)
    assert set(synonym_table().values()) <= {*CLASSES, "-"}


@pytest.mark.parametrize(
    ("raw", "expected"),
    [
        # COCO household classes
        ("chair", "chair"), ("couch", "sofa"), ("potted plant", "plant"), ("bed", "bed"),
        ("dining table", "dining_table"), ("toilet", "toilet"), ("tv", "tv"), ("microwave", "microwave"),
        ("oven", "oven"), ("sink", "sink"), ("refrigerator", "refrigerator"), ("book", "book"),
        ("clock", "clock"), ("vase", "vase"), ("bench", "bench"),
        # Pascal VOC spellings and other detectors
        ("pottedplant", "plant"), ("diningtable", "dining_table"), ("tvmonitor", "tv"), ("sofa", "sofa"),
        ("Television Receiver", "tv"), ("houseplant", "plant"), ("night_stand", "nightstand"),
        ("water closet", "toilet"), ("WC", "toilet"),  # not a "closet" by the last-word rule
        # COCO classes that are not ours
        ("laptop", None), ("person", None), ("bowl", None), ("teddy bear", None),
    ],
)  # fmt: skip
def test_detector_names(raw: str, expected: str | None):
    assert map_label(raw) == expected


@pytest.mark.parametrize(
    ("raw", "expected"),
    [
        ("kitchen#cabinet", "cabinet"), ("kitchen upper cabinet", "cabinet"), ("table /w books", "table"),
        ("chair /w books", "chair"), ("box /w books", None), ("door / other room", "door"),
        ("wall / other room", None), ("window3", "window"), ("door frame 3", "door"), ("pillows", "cushion"),
        ("glass doors", "door"), ("shelves with wine", "shelf"), ("door behind", "door"), ("shelf side", "shelf"),
        ("towels (rolled)", "towel"), ("t.v", "tv"), ("toaster?", None), ("cabinet with desk", "cabinet"),
        ("mirror frame", "mirror"), ("big door frame", "door"), ("frame", None), ("light", None),
        ("ceiling lamp", None), ("table lamp", "lamp"), ("lamp table", "table"), ("tv stand", "cabinet"),
        ("bed side table", "nightstand"), ("toilet paper", None), ("shower curtain", "curtain"),
        ("range hood", None), ("", None),
    ],
)  # fmt: skip
def test_raw_phrases(raw: str, expected: str | None):
    assert map_label(raw) == expected


def test_known_but_ignored_labels_stop_the_fallback():
    assert lookup_label("light") == "-" and lookup_label("bottle") is None
    assert map_label_first("light", "lighting") is None  # ceiling lights are not lamps
    assert map_label_first("wall sconce", "lighting") == "lamp"
    assert map_label_first("sofa set", "sofa") == "sofa"  # unknown raw name -> coarse name
    assert map_label_first("bottle", "objects") is None
    assert map_label_first(None, "bed") == "bed"


@pytest.mark.parametrize(
    ("raw", "expected"),
    [("a", "bathroom"), ("k", "kitchen"), ("v", "tv_room"), ("Z", None), ("-", None), ("corridor", "hallway"),
     ("lobby", "entryway"), ("dining_room", "dining_room"), ("living room", "living_room"), ("spaceship", None)],
)  # fmt: skip
def test_room_types(raw: str, expected: str | None):
    assert map_room_type(raw) == expected


# ----------------------------------------------------------------------------- all 1659 Matterport3D categories


def _rows(shared_data: Path) -> list[dict[str, str]]:
    with (shared_data / "mp3d" / "category_mapping.tsv").open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    assert len(rows) == 1659
    return rows


def _weighted_share(rows: list[dict[str, str]]) -> float:
    total = sum(int(r["count"] or 0) for r in rows)
    mapped = sum(int(r["count"] or 0) for r in rows if _mp3d(r["raw_category"], r["mpcat40"]) is not None)
    return mapped / total


def test_every_clear_furniture_category_maps_to_its_class(shared_data: Path):
    wrong = []
    for row in _rows(shared_data):
        raw, group = row["raw_category"], row["mpcat40"]
        if group not in EXPECTED:
            continue
        got = _mp3d(raw, group)
        ok = got == EXCEPTIONS[raw] if raw in EXCEPTIONS else got in EXPECTED[group]
        if not ok:
            wrong.append(f"{raw!r} ({group}, count {row['count']}) -> {got}")
    assert not wrong, "\n".join(wrong)


def test_nothing_structural_maps_to_a_class(shared_data: Path):
    rows = [r for r in _rows(shared_data) if r["mpcat40"] in STRUCTURAL]
    assert len(rows) > 150
    mapped = [
        f"{r['raw_category']} ({r['mpcat40']}) -> {c}" for r in rows if (c := _mp3d(r["raw_category"], r["mpcat40"]))
    ]
    assert not mapped, "\n".join(mapped)


def test_count_weighted_coverage(shared_data: Path):
    rows = _rows(shared_data)
    household = [r for r in rows if r["mpcat40"] in EXPECTED or r["mpcat40"] in {"appliances", "furniture", "lighting"}]
    non_structural = [r for r in rows if r["mpcat40"] not in STRUCTURAL]
    shares = {"all": _weighted_share(rows), "non-structural": _weighted_share(non_structural),
              "household": _weighted_share(household)}  # fmt: skip
    print(
        "count-weighted share of category_mapping.tsv mapped to a class:", {k: round(v, 4) for k, v in shares.items()}
    )
    # measured: all 0.527, non-structural 0.784, household furniture/appliance groups 0.956
    assert shares["household"] > 0.94
    assert shares["non-structural"] > 0.76


def test_real_house_object_share(shared_data: Path):
    from beliefscene.core.errors import Issues
    from beliefscene.io.mp3d import parse_house

    parsed = parse_house(shared_data / "mp3d" / "17DRP5sb8fy.house", Issues())
    objects = [parsed.categories[c] for _, _, c, _, _ in parsed.objects if c >= 0]
    mapped = [_mp3d(cat.raw, cat.mpcat40) is not None for cat in objects]
    non_structural = [m for cat, m in zip(objects, mapped, strict=True) if cat.mpcat40 not in STRUCTURAL]
    share, share_ns = sum(mapped) / len(mapped), sum(non_structural) / len(non_structural)
    print(f"17DRP5sb8fy: {sum(mapped)}/{len(mapped)} objects mapped ({share:.1%}), "
          f"{sum(non_structural)}/{len(non_structural)} of the non-structural ({share_ns:.1%})")  # fmt: skip
    assert len(parsed.objects) == 187
    # measured: 101/186 (54.3%) of all objects, 101/139 (72.7%) of the non-structural ones (the rest: ceiling
    # lights, "unknown", bottles, toilet paper, baskets, ...)
    assert share > 0.5 and share_ns > 0.7


def test_nodes_carry_their_class_outside_their_fields():
    """``class_name`` is ``map_label(label)``, resolved once; equality, hashing and ``replace`` see the fields only."""
    import dataclasses

    from beliefscene.core.scene import BlindNode, ObjectNode

    node = ObjectNode("o1", "kitchen upper cabinet", (0.0, 0.0, 0.0))
    same = ObjectNode("o1", "kitchen upper cabinet", (0.0, 0.0, 0.0))
    assert node.class_name == map_label(node.label) == "cabinet" and "class_name" in vars(node)
    assert node == same and hash(node) == hash(same) and "class_name" not in vars(same)
    assert dataclasses.replace(node, label="flux capacitor").class_name is None
    assert "class_name" not in dataclasses.asdict(node)
    assert (BlindNode("light").class_name, BlindNode("armchair").class_name) == (None, "chair")
