"""Tiny hand-written scene graphs shared by the tests."""

from __future__ import annotations

from beliefscene.core.scene import BlindNode, Bounds, ObjectNode, Room, SceneGraph


def bedroom(room_id: str = "r0", x0: float = 0.0) -> Room:
    """A 4 m x 3 m bedroom: bed against the top wall, two nightstands, a lamp, a window."""
    return Room(
        id=room_id,
        type="bedroom",
        bounds=Bounds((x0, 0.0, 0.0), (x0 + 4.0, 3.0, 2.5)),
        objects=(
            ObjectNode("bed", "bed", (x0 + 2.0, 2.0, 0.3), (1.6, 2.0, 0.6)),
            ObjectNode("ns1", "nightstand", (x0 + 0.9, 2.7, 0.3), (0.4, 0.4, 0.6)),
            ObjectNode("ns2", "nightstand", (x0 + 3.1, 2.7, 0.3), (0.4, 0.4, 0.6)),
            ObjectNode("lamp", "lamp", (x0 + 0.9, 2.7, 0.8)),
            ObjectNode("win", "window", (x0 + 2.0, 0.05, 1.5), (1.2, 0.1, 1.2)),
            ObjectNode("odd", "spaceship", (x0 + 3.5, 0.5, 0.5), (0.2, 0.2, 0.2)),
        ),
    )


def kitchen(room_id: str = "r1", x0: float = 4.0) -> Room:
    """A 3 m x 3 m kitchen with a counter run, stove, sink and refrigerator."""
    return Room(
        id=room_id,
        type="kitchen",
        bounds=Bounds((x0, 0.0, 0.0), (x0 + 3.0, 3.0, 2.5)),
        objects=(
            ObjectNode("ctr", "counter", (x0 + 1.5, 2.7, 0.45), (2.4, 0.6, 0.9)),
            ObjectNode("stove", "stove", (x0 + 0.7, 2.7, 0.9), (0.6, 0.6, 0.1)),
            ObjectNode("sink", "sink", (x0 + 2.0, 2.7, 0.85), (0.6, 0.5, 0.2)),
            ObjectNode("fridge", "refrigerator", (x0 + 2.6, 0.4, 0.9), (0.7, 0.7, 1.8), yaw=1.5707963),
        ),
        blind=(BlindNode("plant", 1, 0.7),),
    )


def house(building_id: str = "h0") -> SceneGraph:
    return SceneGraph(id=building_id, rooms=(bedroom(), kitchen()), source="test", edges=(("r0", "r1"),))
