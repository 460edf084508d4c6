"""Hedged room beliefs (``navigation.hedging``) and their room-level calibration (``navigation.room_calibration``)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
import pytest

from beliefscene.core.labels import map_label
from beliefscene.core.scene import ObjectNode, SceneGraph
from beliefscene.navigation import hedging
from beliefscene.navigation.evaluation import target_classes
from beliefscene.navigation.hedging import (
    CHECKED,
    GROUPS,
    calibrate_conditioned,
    candidate_plans,
    check_orders,
    choose_plan,
    conditioned,
    expected_walk,
    fit_group,
    hedge,
    merged,
    mixed_maps,
    room_group,
    room_groups,
    split_rooms,
    trusted_types,
)
from beliefscene.navigation.planner import RoomBelief, Vec3, plan_order
from beliefscene.navigation.room_calibration import (
    RoomClaims,
    calibration_error,
    calibration_summary,
    fit_table,
    leave_one_out,
    room_claims,
)
from beliefscene.ontology import default_ontology

ORIGIN = (0.0, 0.0, 0.0)

IDENTITY = {
    "groups": {"known": [1.0, 0.0], "weak": [1.0, 0.0], "untyped": [1.0, 0.0]},
    "room_mix": 0.0,
    "spot_mix": 0.0,
}


def test_conditioned_is_the_chance_of_a_room_given_one_somewhere():
    q = np.array([0.5, 0.2, 0.0])
    some = 1 - 0.5 * 0.8
    assert conditioned(q) == pytest.approx([0.5 / some, 0.2 / some, 0.0])
    assert conditioned(np.array([1.0, 0.3]))[0] == pytest.approx(1.0)
    assert conditioned(np.zeros(3)).tolist() == [0.0, 0.0, 0.0]


def test_fit_group_recovers_a_logistic_map():
    rng = np.random.default_rng(0)
    raw = rng.uniform(0.02, 0.98, 20000)
    logit = np.log(raw / (1 - raw))
    outcome = rng.random(20000) < 1 / (1 + np.exp(-(0.5 * logit - 1.0)))
    slope, intercept = fit_group(raw, outcome)
    assert slope == pytest.approx(0.5, abs=0.05)
    assert intercept == pytest.approx(-1.0, abs=0.05)


def test_the_identity_table_keeps_the_claims_and_a_flat_one_hedges_them():
    cond = np.array([0.05, 0.3, 0.9])
    groups = np.array([0, 1, 2])
    assert calibrate_conditioned(cond, groups, IDENTITY) == pytest.approx(cond, abs=1e-6)
    flat = {"groups": {"known": [0.0, 0.0], "weak": [1.0, 1.0], "untyped": [1.0, 0.0]}}
    out = calibrate_conditioned(cond, groups, flat)
    assert out[0] == pytest.approx(0.5)  # a slope of 0: the claim says nothing
    assert out[1] == pytest.approx(1 / (1 + np.exp(-np.log(0.3 / 0.7) - 1.0)))  # weak rooms: a map of their own
    assert out[2] == pytest.approx(0.9, abs=1e-6)


def test_room_groups_weak_types_and_untyped_rooms():
    ontology = default_ontology()
    assert GROUPS[room_group("kitchen", ontology)] == "known"
    assert GROUPS[room_group("Living Room", ontology)] == "known"
    for weak in ("gym", "lobby", "sauna", "meeting room", "office", "garage", "porch", "bar"):
        assert GROUPS[room_group(weak, ontology)] == "weak", weak
    for untyped in (None, "", "playroom", "staircase"):
        assert GROUPS[room_group(untyped, ontology)] == "untyped", untyped


def test_trusted_types_withholds_only_weak_types(tiny: SceneGraph):
    ontology = default_ontology()
    scene = SceneGraph("t", (tiny.rooms[0], hedging.replace(tiny.rooms[1], type="gym"), tiny.rooms[2]))
    kept = trusted_types(scene, ontology)
    assert [r.type for r in kept.rooms] == ["bedroom", None, "kitchen"]
    assert room_groups(scene, ontology).tolist() == [0, 1, 0]


def test_hedge_mixes_toward_uninformed(tiny: SceneGraph):
    ontology = default_ontology()
    presence = np.linspace(0.05, 0.6, len(tiny.rooms))
    maps = np.zeros((len(tiny.rooms), 8, 8))
    maps[:, 0, 0] = 1.0
    full = hedge(tiny, lambda _: presence, maps, ontology, {**IDENTITY, "room_mix": 1.0, "spot_mix": 1.0})
    assert np.ptp(full.planning) == pytest.approx(0.0)  # every room alike
    assert full.calibrated == pytest.approx(conditioned(presence), abs=1e-6)  # reported: the calibrated claims
    assert (
        full.maps is not None and np.allclose(full.maps.sum(axis=(1, 2)), 1.0) and full.maps[0, 4, 4] > 0
    )  # even over the room
    none = hedge(tiny, lambda _: presence, maps, ontology, IDENTITY)
    assert none.maps is not None and np.array_equal(none.maps, maps)
    assert none.planning == pytest.approx(none.calibrated)
    raw = hedge(tiny, lambda _: presence, None, ontology, {**IDENTITY, "calibrated": False, "temper": 2.0})
    assert raw.planning == pytest.approx(presence**2) and raw.maps is None
    half = mixed_maps(tiny, maps, 0.5)
    assert half[0, 0, 0] == pytest.approx(0.5 + 0.5 / 64)


def test_hedge_asks_again_without_weak_types(tiny: SceneGraph):
    ontology = default_ontology()
    scene = SceneGraph("t", (hedging.replace(tiny.rooms[0], type="gym"), *tiny.rooms[1:]))
    asked: list[tuple[str | None, ...]] = []

    def presence_of(graph: SceneGraph) -> np.ndarray:
        asked.append(tuple(r.type for r in graph.rooms))
        return np.full(len(graph.rooms), 0.2 if graph.rooms[0].type is None else 0.9)

    hedged = hedge(scene, presence_of, None, ontology, IDENTITY)
    assert [a[0] for a in asked] == ["gym", None]
    assert hedged.calibrated[0] == pytest.approx(conditioned(np.full(len(scene.rooms), 0.2))[0], abs=1e-6)
    hedge(tiny, presence_of, None, ontology, IDENTITY)
    assert len(asked) == 3  # no weak room: asked once


def _claims(building: str, raw: list[float], outcome: list[bool], group: int = 0) -> RoomClaims:
    n = len(raw)
    return RoomClaims(np.full(n, building), np.arange(n), np.full(n, "kitchen"), np.full(n, group),
                      np.array(raw, float), np.array(raw, float), np.array(outcome))  # fmt: skip


def test_calibration_error_by_hand():
    assert calibration_error(np.array([True, False]), np.array([0.5, 0.5])) == pytest.approx(0.0)
    assert calibration_error(np.array([False] * 4), np.array([0.2] * 4)) == pytest.approx(0.2)
    assert calibration_error(np.zeros(0, bool), np.zeros(0)) == 0.0


def test_leave_one_out_fits_each_building_on_the_others_only():
    rng = np.random.default_rng(1)
    raw = rng.uniform(0.05, 0.95, 400).tolist()
    honest = _claims("a", raw, (rng.random(400) < np.array(raw)).tolist())
    never = _claims("b", raw, [False] * 399 + [True])
    both = RoomClaims.joined([honest, never])
    held = leave_one_out(both)
    a, b = held.building == "a", held.building == "b"
    assert held.calibrated[a].mean() < 0.1  # fitted on b, where almost nothing was there
    assert held.calibrated[b].mean() > 0.3  # fitted on a, which is calibrated as it stands
    assert fit_table(both)["groups"]["known"][0] > 0
    summary = calibration_summary(held)
    assert set(summary) == {"raw", "calibrated"} and summary["raw"]["all"]["claims"] == 800


def test_room_claims_follow_the_episodes(gibson_scene: Callable[[str], SceneGraph]):
    scene = gibson_scene("Allensville")
    claims = room_claims(scene, default_ontology(), seeds=(0,), table=IDENTITY)
    rooms = len(scene.rooms)
    assert len(claims.raw) % rooms == 0 and claims.episode.max() + 1 == len(claims.raw) // rooms
    holding = [{r.id for r in scene.rooms if any(map_label(o.label) == t for o in r.objects)}
               for t in target_classes(scene)]  # fmt: skip
    assert claims.outcome.sum() == sum(len(rooms_of) for rooms_of in holding)
    assert np.all((claims.raw >= 0) & (claims.raw <= 1)) and claims.calibrated == pytest.approx(claims.raw, abs=1e-5)


def test_an_object_somewhere_makes_its_rooms_outcomes(tiny: SceneGraph):
    sink = ObjectNode("o1", "sink", (9.0, 1.0, 0.5), size=(0.6, 0.5, 0.2))
    rooms = tuple(hedging.replace(r, objects=(sink,)) if r.id == "r3" else r for r in tiny.rooms)
    claims = room_claims(SceneGraph("s", rooms, source="gibson"), default_ontology(), seeds=(0, 1))
    assert claims.outcome.reshape(2, -1)[:, 2].all() and claims.outcome.sum() == 2
    assert claims.raw.reshape(2, -1)[0].sum() >= 1.0 - 1e-9  # conditioned on one being somewhere


# --- the order check -----------------------------------------------------------------------------------------


class _Line:
    """Straight-line travel between (point, room) pairs."""

    def distances(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> np.ndarray:
        a = np.array([p for p, _ in sources], np.float64).reshape(-1, 3)
        b = np.array([p for p, _ in targets], np.float64).reshape(-1, 3)
        return np.linalg.norm(a[:, None] - b[None], axis=2)

    def legs(self, sources: Sequence[tuple[Vec3, str]], targets: Sequence[tuple[Vec3, str]]) -> np.ndarray:
        return np.array([self.distances([s], [t])[0, 0] for s, t in zip(sources, targets, strict=True)])


def _room(room: str, x: float, probability: float, spot_mass: Sequence[float] = (0.5, 0.5)) -> RoomBelief:
    """A room of two spots at (x, 0) and (x, 4)."""
    return RoomBelief(room, probability, np.array([[x, 0.0, 0.0], [x, 4.0, 0.0]]), np.asarray(spot_mass, float))


def test_expected_walk_charges_each_spot_at_its_waypoint():
    plan = plan_order(ORIGIN, "a", [_room("a", 0.0, 0.5), _room("b", 10.0, 0.5)], _Line(), ["a", "b"])
    at = {(w.room, w.position[1]): w.distance for w in plan.waypoints}
    judge = [_room("a", 0.0, 0.25, (1.0, 0.0)), _room("b", 10.0, 0.75, (0.5, 0.5))]
    by_hand = 0.25 * at[("a", 0.0)] + 0.75 * (at[("b", 0.0)] + at[("b", 4.0)]) / 2
    assert expected_walk(plan, judge) == pytest.approx(by_hand)
    assert expected_walk(plan, [_room("c", 3.0, 1.0)]) == 0.0  # no room of the plan: nothing to charge


def test_the_check_keeps_the_planner_unless_the_judge_prefers_another():
    near, far = 2.0, 30.0  # the model puts the target in the far room; Omega in the near one
    model = [_room("s", 0.0, 0.0), _room("n", near, 0.0, (0.99, 0.01)), _room("f", far, 0.0, (0.99, 0.01))]
    even = [_room("s", 0.0, 0.0), _room("n", near, 0.0), _room("f", far, 0.0)]
    prior = [replace(b, probability=p) for b, p in zip(even, (0.0, 0.9, 0.1), strict=True)]
    q = np.array([0.0, 0.05, 0.9])
    plans = candidate_plans(ORIGIN, "s", q, model, even, prior, _Line())
    assert set(plans) == set(CHECKED) and plans["latency-ontology"].room_order[0] == "n"
    assert plans["planner"].room_order[0] == "f"
    trusted = choose_plan(plans, q, even, prior, 0.0)
    assert trusted.chosen in CHECKED[:2] and trusted.omega_weight == 0.0
    assert trusted.expected_m[trusted.chosen] == min(trusted.expected_m.values())
    assert choose_plan(plans, q, even, prior, 1.0).chosen == "latency-ontology"  # Omega alone judges
    same = {name: plans["planner"] for name in CHECKED}
    assert choose_plan(same, q, even, prior, 0.5).chosen == "planner"  # a tie goes to the planner
    checked = check_orders(ORIGIN, "s", q, model, even, prior, _Line(), omega_weight=1.0)
    assert checked.chosen == "latency-ontology" and checked.plan.room_order == plans["latency-ontology"].room_order


def test_without_a_weight_the_plan_is_unchecked(monkeypatch: pytest.MonkeyPatch):
    shipped = hedging.shipped_table()
    assert 0.0 <= shipped["check_omega_weight"] <= 1.0  # the shipped table checks
    table = {**shipped, "check_omega_weight": None}
    monkeypatch.setattr(hedging, "shipped_table", lambda: table)
    beliefs = [_room("s", 0.0, 0.0), _room("f", 9.0, 0.0)]
    checked = check_orders(ORIGIN, "s", np.array([0.1, 0.8]), beliefs, beliefs, beliefs, _Line())
    assert (checked.chosen, checked.expected_m, checked.omega_weight) == ("planner", {}, None)


def _column(room: str, x: float, ys: Sequence[float], mass: Sequence[float]) -> RoomBelief:
    return RoomBelief(room, 0.0, np.array([[x, y, 0.0] for y in ys]), np.asarray(mass, float))


def test_split_rooms_parts_a_room_into_its_likely_spots_and_the_rest():
    room = replace(_column("a", 0.0, (0, 1, 2, 3), (0.1, 0.6, 0.2, 0.1)), probability=0.5)
    likely, rest = split_rooms([room], 0.5)
    assert (likely.room, likely.probability, likely.spots[:, 1].tolist()) == ("a", pytest.approx(0.3), [1.0])
    assert rest.room == "a" + hedging.PART and rest.probability == pytest.approx(0.2)
    assert sorted(rest.spots[:, 1].tolist()) == [0.0, 2.0, 3.0] and rest.spot_probability.sum() == pytest.approx(1)
    likely, rest = split_rooms([room], 0.5, "even")  # the model's ranking, even masses
    assert (likely.probability, rest.probability) == (pytest.approx(0.125), pytest.approx(0.375))
    unlikely = replace(room, room="u", probability=0.1)
    assert [b.room for b in split_rooms([room, unlikely], 0.5, "unlikely")] == ["a", "u", "u" + hedging.PART]
    whole = _room("b", 0.0, 0.5)  # two spots: too few to split
    assert [(b.room, b.probability, len(b.spots)) for b in split_rooms([whole], 0.5)] == [("b", 0.5, 2)]


def test_the_split_plan_leaves_the_rest_of_a_room_for_later():
    # start in s; room a's likely spot is beside the start, its rest far up; room b beside the start holds the
    # target often: unsplit, a is swept whole before or after b; split, a's likely spot, then b, then a's rest
    model = [_column("s", 0.0, (0,), (1,)), _column("a", 1.0, (0, 30, 31, 32), (0.97, 0.01, 0.01, 0.01)),
             _column("b", -1.0, (0, 1, 2), (1 / 3, 1 / 3, 1 / 3))]  # fmt: skip
    q = np.array([0.0, 0.5, 0.5])
    plans = candidate_plans(ORIGIN, "s", q, model, model, model, _Line(), split=0.5)
    split = plans[hedging.SPLIT_CHECKED]
    rooms = [w.room for w in split.waypoints]
    assert set(rooms) == {"s", "a", "b"} and len(rooms) == 8  # every spot once, in its own room
    assert rooms.index("b") < rooms.index("a", rooms.index("b"))  # a's rest after b
    assert split.room_order == tuple(dict.fromkeys(rooms)) == merged(split).room_order
    assert split.expected_distance < plans[CHECKED[0]].expected_distance


def test_a_table_with_a_split_share_checks_the_split_plan_too(monkeypatch: pytest.MonkeyPatch):
    table = {**hedging.shipped_table(), "check_omega_weight": 0.0, "check_split_share": 0.5}
    monkeypatch.setattr(hedging, "shipped_table", lambda: table)
    model = [_column("s", 0.0, (0,), (1,)), _column("a", 1.0, (0, 30, 31, 32), (0.97, 0.01, 0.01, 0.01))]
    checked = check_orders(ORIGIN, "s", np.array([0.0, 0.5]), model, model, model, _Line())
    assert set(checked.expected_m) == {*CHECKED, hedging.SPLIT_CHECKED}
