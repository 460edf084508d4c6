"""Room-level calibration of the building search's P(target in room) on the given real buildings.

    python scripts/room_calibration.py [--seeds 3] [--procedural 300] [--out benchmarks/results/room_calibration.json]
        [--figure docs/images/room_reliability.png] [--table src/beliefscene/resources/room_calibration.json]

Buildings: the four of ``../shared/data`` with connectivity (Gibson Allensville, Benevolence, Collierville;
Matterport 17DRP5sb8fy) and the 16 door-less Gibson homes of ``gibson3dsg-buildings/``. Claims: every
room on every ``evaluate-search`` episode (``navigation.room_calibration.room_claims``), with the rooms'
types as given and with every type withheld (a graph of untyped rooms). The map is fitted on the same
claims of ``--procedural`` procedural buildings (``PROCEDURAL_SEED``, domain-randomised; no real
building). Measured on the real ones: the raw claims (the evidence conditioned on the target being in
the building), the claims calibrated by the procedural map, and, for comparison, each building's
calibrated by the map fitted on the other 19 (leave one building out). ``--table`` writes the procedural
map (the shipped one), keeping the table's planner settings. Without ``../shared/data``: says so, exits 0.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from beliefscene.core.scene import SceneGraph
from beliefscene.data.dataset import procedural_building
from beliefscene.lab.given import PROCEDURAL_SEED, given_buildings, load_given

ROOT = Path(__file__).resolve().parents[1]


def figure(summaries: dict[str, dict], path: Path, buildings: int) -> None:
    """Reliability diagram: observed rate against mean claim per bin, raw and leave-one-out calibrated."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(summaries), figsize=(5.2 * len(summaries), 4.8), squeeze=False)
    for ax, (setting, summary) in zip(axes[0], summaries.items(), strict=True):
        ax.plot([0, 1], [0, 1], color="0.6", lw=1, ls="--", label="perfect")
        curves = (("raw", "tab:red"), ("calibrated", "tab:blue"), ("leave_one_building_out", "tab:green"))
        for name, colour in curves:
            rel = summary[name]["all"]["reliability"]
            pts = [(m, r, c) for m, r, c in zip(rel["mean_claim"], rel["observed_rate"], rel["claims"], strict=True)
                   if c > 0]  # fmt: skip
            m, r, c = (np.array(v, float) for v in zip(*pts, strict=True))
            ece = summary[name]["all"]["ece"]
            label = {"calibrated": "procedural map (shipped)", "leave_one_building_out": "map of the other buildings"}
            ax.plot(m, r, "-o", color=colour, label=f"{label.get(name, name)} (ECE {ece:.3f})")
            ax.scatter(m, r, s=8 + 60 * np.sqrt(c / c.max()), color=colour, alpha=0.4)
        ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="claimed P(target in room)", ylabel="observed share of rooms",
               title=f"{setting}: {summary['raw']['all']['claims']} claims, {buildings} buildings")  # fmt: skip
        ax.legend(loc="upper left", fontsize=8)
    title = "Room-level reliability of P(target in room) on evaluate-search episodes"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "room_calibration.json")
    parser.add_argument("--figure", type=Path, default=ROOT / "docs" / "images" / "room_reliability.png")
    parser.add_argument("--procedural", type=int, default=300, help="procedural buildings the map is fitted on")
    parser.add_argument("--table", type=Path, default=None, help="write the map fitted on all buildings here")
    args = parser.parse_args(argv)
    paths = given_buildings()
    if not paths:
        print("real data not found (lab.common.default_data_dir)")
        return 0
    from beliefscene.navigation.hedging import FORMAT, shipped_table
    from beliefscene.navigation.room_calibration import (
        RoomClaims,
        calibration_summary,
        fit_table,
        leave_one_out,
        recalibrated,
        room_claims,
        untyped,
    )
    from beliefscene.ontology import default_ontology

    ontology = default_ontology()
    scenes = [load_given(p) for p in paths]
    seeds = range(args.seeds)

    def claims_of(graphs: list[SceneGraph]) -> tuple[RoomClaims, NDArray[np.bool_]]:
        """Claims of the graphs with their types and withheld, and which rows had their types."""
        typed = RoomClaims.joined([room_claims(s, ontology, seeds) for s in graphs])
        bare = RoomClaims.joined([room_claims(untyped(s), ontology, seeds) for s in graphs])
        return RoomClaims.joined([typed, bare]), np.arange(len(typed.raw) + len(bare.raw)) < len(typed.raw)

    procedural, _ = claims_of([procedural_building(i, PROCEDURAL_SEED) for i in range(args.procedural)])
    fitted = fit_table(procedural)  # the shipped map: no real building in it
    both, given = claims_of(scenes)
    shipped = recalibrated(both, fitted)
    held = leave_one_out(both)  # the alternative: each building by the map of the other 19
    summaries = {
        "types given": calibration_summary(shipped.subset(given)),
        "types withheld": calibration_summary(shipped.subset(~given)),
    }
    lobo = {
        "types given": calibration_summary(held.subset(given))["calibrated"],
        "types withheld": calibration_summary(held.subset(~given))["calibrated"],
    }
    for setting, summary in summaries.items():
        summary["leave_one_building_out"] = lobo[setting]
    result = {"seeds": args.seeds, "buildings": [s.id for s in scenes], "procedural_buildings": args.procedural,
              "procedural_seed": PROCEDURAL_SEED, "table": fitted, **summaries}  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    figure(summaries, args.figure, len(scenes))
    for setting, summary in summaries.items():
        print(f"{setting}: " + ", ".join(
            f"{n} ECE {summary[n]['all']['ece']:.4f} Brier {summary[n]['all']['brier']:.4f}"
            for n in ("raw", "calibrated", "leave_one_building_out")))  # fmt: skip
        for group, entry in summary["calibrated"]["groups"].items():
            raw = summary["raw"]["groups"][group]
            print(f"  {group:8s} {entry['claims']:6d} claims  ECE raw {raw['ece']:.4f} -> {entry['ece']:.4f}")
        for kind, entry in summary["calibrated"]["room_types"].items():
            raw = summary["raw"]["room_types"][kind]
            print(f"    {kind:14s} {entry['claims']:5d}  mean {raw['mean_claim']:.3f} -> {entry['mean_claim']:.3f}"
                  f"  rate {entry['observed_rate']:.3f}  ECE {raw['ece']:.3f} -> {entry['ece']:.3f}")  # fmt: skip
    print(f"fitted on {args.procedural} procedural buildings:", fitted["groups"])
    if args.table is not None:
        current = dict(shipped_table())
        current.update({"format": FORMAT, "groups": fitted["groups"], "fitted_on": {
            "procedural_buildings": args.procedural, "generator_seed": PROCEDURAL_SEED, "claims": fitted["claims"],
            "hiding_seeds": args.seeds, "settings": ["types given", "types withheld"]}})  # fmt: skip
        args.table.write_text(json.dumps(current, indent=1) + "\n")
    print(f"written {args.out} and {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
