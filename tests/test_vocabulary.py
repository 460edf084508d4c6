"""Open vocabulary (``beliefscene.ontology.vocabulary``): labels outside the synonym table mapped by meaning with
the real all-MiniLM-L6-v2 model, on free-form detector phrases and on every raw label of the real data."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from beliefscene.cli.main import main
from beliefscene.composition.compose import place_blind_nodes
from beliefscene.core.classes import OTHER_CLASSES
from beliefscene.core.labels import CLASSES, lookup_label, map_label
from beliefscene.core.scene import BlindNode, Bounds, ObjectNode, Room, SceneGraph
from beliefscene.io.scene_json import load_scene, save_scene, scene_from_dict, scene_to_dict
from beliefscene.ontology.resolve import report_lines, resolve_labels
from beliefscene.ontology.vocabulary import OTHER, OpenVocabulary, parse_label

PHRASES = Path(__file__).resolve().parent / "fixtures" / "free_form_labels.tsv"
TARGETS = {*CLASSES, OTHER}

pytestmark = pytest.mark.skipif(not OpenVocabulary().available, reason="the embedding extra is not installed")


@pytest.fixture(scope="module")
def vocabulary() -> OpenVocabulary:
    """One real model for the module, memory cache only."""
    return OpenVocabulary(cache=None)


def _phrases() -> list[tuple[str, str]]:
    rows = [line.split("\t") for line in PHRASES.read_text("utf-8").splitlines() if line and line[0] != "#"]
    return [(label, expected) for label, expected in rows]


def test_detector_phrases_map_to_a_class_or_other(vocabulary: OpenVocabulary) -> None:
    detector = ["bottle", "teddy bear", "trash can", "fire extinguisher", "laptop", "cup", "bowl", "keyboard"]
    matches = vocabulary.match_many(detector)
    assert set(matches) == set(detector)
    for label, m in matches.items():
        assert lookup_label(label) is None, "the phrases are outside the synonym table"
        assert m.target in TARGETS and m.nearest in CLASSES and -1.0 <= m.similarity <= 1.0
        assert m.line().startswith(f"{label} -> {m.target}")
    # small things no class names are 'other', not forced onto furniture
    assert {matches[x].target for x in detector} == {OTHER}
    clear = {"paperback": "book", "novel": "book", "flat screen": "tv", "gas burner": "stove"}
    assert {k: m.target for k, m in vocabulary.match_many(clear).items()} == clear


def test_a_compound_is_the_kind_its_head_names(vocabulary: OpenVocabulary) -> None:
    """Issue 21: "sofa chair" is a chair, "table lamp" a lamp; "door frame" no door, "toilet paper" no toilet."""
    heads = {"sofa chair": "chair", "table lamp": "lamp", "bath towel": "towel", "dining chair": "chair"}
    assert {k: m.target for k, m in vocabulary.match_many(heads).items()} == heads
    modifier_only = ["door frame", "toilet paper", "tv stand", "towel rack", "doormat", "toiletry", "doorframe"]
    across = ["bathrobe", "bar", "window / door", "desk and chairs", "basket of towels", "wall behind stove"]
    matches = vocabulary.match_many(modifier_only + across)
    assert {label: m.target for label, m in matches.items()} == dict.fromkeys(modifier_only + across, OTHER)
    assert "the head 'frame'" in matches["door frame"].line() or "nearer" in matches["door frame"].reason
    assert matches["window / door"].reason == "names two things"


def test_labels_are_read_as_compounds() -> None:
    lexicon = frozenset({"door", "frame", "book", "shelf", "toilet", "tv", "stand"})
    assert parse_label("table /w books").phrase == "table" and parse_label("table /w books").head is None
    assert (parse_label("basket of towels").phrase, parse_label("basket of towels").head) == ("basket", None)
    assert parse_label("set of armchairs").phrase == "armchairs"
    assert parse_label("tv stand", lexicon=lexicon).head == "stand"
    assert parse_label("doorframe", lexicon=lexicon).head == "frame"
    assert parse_label("bookshelf", lexicon=lexicon).head == "shelf"
    assert parse_label("doorframe").head is None, "no word list: no split"
    toilet, door = CLASSES.index("toilet"), CLASSES.index("door")
    assert toilet in parse_label("toiletry").refused and door in parse_label("doormat").refused
    assert not parse_label("toilets").refused and not parse_label("benches").refused, "plurals are the class"
    assert parse_label("window / door").alternatives == ("window", "door")
    assert parse_label("table /w books").alternatives == (), "/w is 'with', not an alternative"
    assert parse_label("  ").head is None and parse_label("?").texts == ("?",), "no word: one phrase"


def test_precision_on_the_raw_matterport_categories() -> None:
    """The mapper alone on the 1 659 raw Matterport3D categories (``scripts/open_vocab_precision.py``),
    scored on half B (the rule's numbers were chosen on half A): issue 21's precision >= 0.9, over labels
    and instances (measured: 0.906 of 170 mapped labels, coverage 0.54; 0.988 of instances, coverage 0.67)."""
    table = Path(__file__).resolve().parents[2] / "shared" / "data" / "mp3d" / "category_mapping.tsv"
    if not table.is_file():
        pytest.skip("../shared/data is not here")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    from open_vocab_precision import by_half, read_categories

    rows = read_categories(table)
    matches = OpenVocabulary(cache=None).match_many(label for label, _, _ in rows)
    result = by_half(rows, {label: matches[label].target for label, _, _ in rows})
    assert len(rows) > 1600
    held_out = result["B"]
    assert held_out["labels"]["precision"] >= 0.9 and held_out["instances"]["precision"] >= 0.9
    assert held_out["labels"]["coverage"] >= 0.5 and held_out["instances"]["coverage"] >= 0.6
    assert result["A"]["labels"]["precision"] >= 0.9, "the choosing half, for comparison"
    assert result["all"]["instances"]["other_kept"] >= 0.95  # walls, floors and ceilings stay 'other'


def test_accuracy_on_the_held_out_phrases(vocabulary: OpenVocabulary) -> None:
    """Precision first: of the free-form phrases mapped to a class nearly all are right (measured 10 of 10),
    at the price of recall (0.20; the v2 rule: precision 0.70, recall 0.47, accuracy 0.73)."""
    phrases = _phrases()
    assert len(phrases) >= 100 and all(lookup_label(label) is None for label, _ in phrases)
    matches = vocabulary.match_many(label for label, _ in phrases)
    accuracy = np.mean([matches[label].target == expected for label, expected in phrases])
    all_other = np.mean([expected == OTHER for _, expected in phrases])
    mapped = [matches[label].target == expected for label, expected in phrases if matches[label].mapped]
    assert len(mapped) >= 5 and np.mean(mapped) >= 0.9
    assert accuracy > all_other  # measured 0.625; all-'other' scores 0.529


def test_threshold_margin_and_prototypes_decide(vocabulary: OpenVocabulary) -> None:
    parsed = vocabulary.parse("paperback")
    sims = vocabulary.similarities(parsed.texts)
    values = sims["paperback"]
    assert parsed.texts == ("paperback",) and len(values) == len(CLASSES) + 1
    assert vocabulary.decide(parsed, sims).target == "book"
    strict = OpenVocabulary(threshold=0.99, cache=None)
    assert strict.decide(parsed, sims).target == OTHER and "below 0.99" in strict.decide(parsed, sims).reason
    unsure = OpenVocabulary(margin=0.9, cache=None)
    assert unsure.decide(parsed, sims).target == OTHER, "a lead below the margin"
    nearer_other = {"paperback": [*values[:-1], max(values) + 0.01]}  # a prototype nearer than every class
    assert vocabulary.decide(parsed, nearer_other).target == OTHER


def test_cache_file_spares_the_model(tmp_path: Path) -> None:
    cache = tmp_path / "labels.json"
    first = OpenVocabulary(cache=cache)
    made = first.match_many(["teddy bear", "paperback"])
    assert first.loads == 1 and json.loads(cache.read_text())["format"] == "beliefscene.label-cache/1"
    again = OpenVocabulary(cache=cache)
    assert again.match_many(["teddy bear", "paperback"]) == made and again.loads == 0
    cache.write_text("{not json")
    with pytest.warns(UserWarning, match="unreadable label cache"):
        redone = OpenVocabulary(cache=cache).match("paperback")
    assert redone is not None and redone.target == "book"
    assert redone.similarity == pytest.approx(made["paperback"].similarity, abs=1e-5)


def _room(objects: tuple[ObjectNode, ...] = (), blind: tuple[BlindNode, ...] = ()) -> Room:
    return Room("r0", Bounds((0.0, 0.0, 0.0), (4.0, 3.0, 2.5)), "kitchen", objects=objects, blind=blind)


def test_resolve_labels_and_scene_json_round_trip(vocabulary: OpenVocabulary) -> None:
    objects = (
        ObjectNode("o1", "chair", (1.0, 1.0, 0.4)),
        ObjectNode("o2", "paperback", (2.0, 1.0, 0.8)),
        ObjectNode("o3", "teddy bear", (3.0, 2.0, 0.5)),
    )
    blind = (BlindNode("paperback"), BlindNode("bottle", 2), BlindNode("light"), BlindNode("lamp"))
    scene = SceneGraph("b", (_room(objects, blind),))
    resolved, matches = resolve_labels(scene, vocabulary)
    assert sorted(m.label for m in matches) == ["bottle", "paperback", "teddy bear"]  # each label once
    room = resolved.rooms[0]
    assert [o.label for o in room.objects] == ["chair", "book", OTHER]
    assert [o.raw_label for o in room.objects] == [None, "paperback", "teddy bear"]
    assert [b.label for b in room.blind] == ["book", OTHER, OTHER, "lamp"]  # "light" is '-' in the table
    assert scene.rooms[0].objects[1].label == "paperback", "the input is not changed"
    data = scene_to_dict(resolved)
    obj = data["rooms"][0]["objects"][1]
    assert obj["label"] == "paperback" and obj["class"] == "book" and 0.5 <= obj["class_similarity"] <= 1
    assert "class" not in data["rooms"][0]["objects"][0], "table-mapped objects keep no class"
    assert data["rooms"][0]["blind"][2] == {"label": "light", "class": OTHER, "count": 1}
    assert scene_from_dict(data).rooms[0].objects == room.objects
    lines = report_lines(matches)
    assert "--strict-labels" in lines[0] and any("paperback -> book (" in line for line in lines)


def test_without_the_model_nothing_changes_with_one_warning() -> None:
    missing = OpenVocabulary(cache=None, model_path="/nonexistent")
    missing.model_path = None  # what default_model_path() gives without the embedding extra
    scene = SceneGraph("b", (_room((ObjectNode("o1", "teddy bear", (1.0, 1.0, 0.5)),)),))
    with pytest.warns(UserWarning, match=r"beliefscene\[embedding\]"):
        assert resolve_labels(scene, missing, source="x.json") == (scene, [])


def test_other_blind_nodes_are_placed_by_the_small_object_classes() -> None:
    index = {name: i for i, name in enumerate(CLASSES)}
    maps = np.full((len(CLASSES), 8, 8), 1e-3)
    for name in OTHER_CLASSES:
        maps[index[name], 2, 5] = 1.0  # small things stand here
    maps[index["bed"], 6, 1] = 1.0
    room = _room(blind=(BlindNode(OTHER, 2), BlindNode("bed")))
    placed = place_blind_nodes(room, maps)
    cells = [b.cell for b in placed.blind]
    assert all(b.position is not None and room.bounds.contains_xy(*b.position[:2]) for b in placed.blind)
    assert cells[0] == (2, 5) and len(placed.blind) == 3  # the bed: against a wall (composition.support)


def test_import_does_not_load_the_embedding_stack() -> None:
    code = (
        "import sys, beliefscene, beliefscene.ontology.vocabulary, beliefscene.pipeline.complete; "
        "import beliefscene.cli.main; "
        "print('sentence_transformers' in sys.modules, 'torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split()[0] == "False"


# --- real data (skipped without ../shared/data) ---


def _gibson_labels(shared_data: Path) -> list[str]:
    from beliefscene.io.gibson import read_npz

    labels: list[str] = []
    for path in sorted((shared_data / "gibson3dsg").glob("*.npz")):
        data = read_npz(path)
        data = data.get("output", data)
        labels += [str(o["class_"]) for o in data["object"].values()]
    return sorted(set(labels))


def test_every_raw_label_of_the_real_files(shared_data: Path, vocabulary: OpenVocabulary) -> None:
    gibson = _gibson_labels(shared_data)
    with open(shared_data / "mp3d" / "category_mapping.tsv", encoding="utf-8", newline="") as f:
        mp3d = [(r["raw_category"], r["mpcat40"]) for r in csv.DictReader(f, delimiter="\t")]
    assert len(gibson) >= 15 and len(mp3d) >= 1600
    unknown = sorted({x for x in gibson + [raw for raw, _ in mp3d] if lookup_label(x) is None})
    matches = vocabulary.match_many(unknown)
    assert set(matches) == set(unknown), "every label outside the table gets a class or 'other'"
    assert all(m.target in TARGETS for m in matches.values())
    assert {"bottle", "teddy bear", "bowl", "cup", "apple", "keyboard"} <= set(unknown)
    # Matterport raw categories outside the table: precision first, nearly all stay 'other' (measured 8 of
    # 845 mapped; v2 mapped 196, most of them parts and accessories: faucet -> sink, toiletry -> toilet)
    assert sum(matches[raw].mapped for raw, _ in mp3d if raw in matches) <= 0.02 * len(unknown)
    # those whose mpcat40 category is a class: mapped ones agree (measured 2 of 3; v2: 11 of 14)
    pairs = [(matches[raw], map_label(cat)) for raw, cat in mp3d if raw in matches and map_label(cat) is not None]
    agree = [m.target == ref for m, ref in pairs if m.mapped]
    assert len(agree) >= 2 and np.mean(agree) >= 0.6


def _hide_a_third(scene: SceneGraph) -> SceneGraph:
    """A third of the building's objects become blind nodes with their raw labels: every object whose
    label the synonym table does not know, then every other object in file order until a third."""
    objects = [o for room in scene.rooms for o in room.objects]
    ranked = sorted(range(len(objects)), key=lambda i: (lookup_label(objects[i].label) is not None, i % 2, i))
    hidden = {objects[i].id for i in ranked[: len(objects) // 3]}
    rooms = []
    for room in scene.rooms:
        kept = tuple(o for o in room.objects if o.id not in hidden)
        blind = tuple(BlindNode(o.raw_label or o.label) for o in room.objects if o.id in hidden)
        rooms.append(Room(room.id, room.bounds, room.type, room.level, kept, blind, room.polygon))
    return SceneGraph(scene.id, tuple(rooms), scene.source, scene.edges)


def test_predict_benevolence_places_every_blind_node(
    shared_data: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from beliefscene.io.registry import load_any

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    scene = _hide_a_third(load_any(shared_data / "gibson3dsg" / "3DSceneGraph_Benevolence.npz"))
    hidden = [b.label for room in scene.rooms for b in room.blind]
    assert len(hidden) == 41 // 3 and {"bottle", "teddy bear", "bowl"} <= set(hidden)
    path = tmp_path / "benevolence.json"
    save_scene(scene, path)
    out = tmp_path / "completed.json"
    assert main(["predict", str(path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "teddy bear -> " in text and "bottle -> " in text and "0 left unplaced" in text
    completed = load_scene(out)
    placed = [(room, b) for room in completed.rooms for b in room.blind]
    assert len(placed) == len(hidden)
    for room, b in placed:
        assert b.position is not None and room.bounds.contains_xy(b.position[0], b.position[1])
    data = json.loads(out.read_text())
    labels = {b["label"]: b.get("class") for r in data["rooms"] for b in r.get("blind", [])}
    assert labels["teddy bear"] in TARGETS and labels["bottle"] in TARGETS, "mapped labels name their class"
    assert main(["predict", str(path), "--out", str(tmp_path / "strict.json"), "--strict-labels"]) == 0
    assert "0 left unplaced" not in capsys.readouterr().out, "--strict-labels keeps the old behaviour"
