"""How well calibrated are the presence probabilities of ``unseen_presence``, raw and calibrated?

    python scripts/calibration_report.py [--seeds 20] [--out benchmarks/results/calibration.json]
        [--figure docs/images/reliability.png]

Sources: the test split of the shipped model's procedural dataset (the map of
``composition.calibration`` was fitted on its validation split, ``beliefscene lab calibrate-presence``)
and the four real buildings in ``../shared/data`` (Gibson 3D Scene Graph Allensville, Benevolence,
Collierville; Matterport3D 17DRP5sb8fy), which nothing was fitted on. Protocol and settings as
``beliefscene lab calibrate-presence`` (a third of the objects hidden, ``--seeds`` hidings per real
building; vocabulary from the whole building or the room alone; room type given or not).

Per source, setting and raw/calibrated: expected calibration error over the claims >= 0.1 (10
equal-width bins, weighted by count), the largest |mean claim - observed rate| over bins of >= 100
claims, the Brier score over all claims, the number of claims, and ``ece_floor``: the mean ECE of
a perfectly calibrated forecaster making the same (calibrated) claims, outcomes drawn independently
(200 draws): a lower bound on the ECE that so few claims can show. Writes the JSON and a
reliability diagram (every setting). Without ``../shared/data`` it says so
and exits 0.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from beliefscene.composition.calibration import (
    BINS,
    calibrate,
    expected_calibration_error,
    reliability,
    shipped_table,
)
from beliefscene.composition.presence import aligned_matrix
from beliefscene.core.files import atomic_save_figure, atomic_write_json
from beliefscene.core.labels import CLASSES
from beliefscene.lab.calibrate_presence import CLAIMED, SETTINGS, Claims, claims, joined, procedural_claims, scores
from beliefscene.lab.common import default_data_dir
from beliefscene.lab.real import load_building, validation_buildings
from beliefscene.ontology import default_ontology

DATA = default_data_dir()
BUILDINGS = validation_buildings(DATA)
ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "calibration.json"
FIGURE = ROOT / "docs" / "images" / "reliability.png"
PROCEDURAL = "procedural test"
POOLED = "real (4 buildings)"
GOALS = {PROCEDURAL: {"ece": 0.03, "max_bin_error": 0.05}, "real": {"ece": 0.04, "max_bin_error": 0.05}}
"""Issue 20's goals: on the procedural test split, and on each real building (both settings)."""
PLOTTED_FROM = 20
"""The diagram shows bins holding at least this many claims."""


def ece_floor(p: NDArray[np.float64], draws: int = 200, seed: int = 0) -> float:
    """Mean ECE of outcomes drawn from the claims themselves (a perfectly calibrated forecaster)."""
    rng = np.random.default_rng(seed)
    return float(np.mean([expected_calibration_error(rng.random(len(p)) < p, p) for _ in range(draws)]))


def measure(y: NDArray[np.float64], p: NDArray[np.float64], typed: bool) -> dict[str, Any]:
    """Raw and calibrated scores of one source and setting (room type given: ``typed``), with their
    reliability tables."""
    out: dict[str, Any] = {}
    for name, claimed in (("raw", p), ("calibrated", calibrate(p, typed))):
        counts, mean_p, rate = reliability(y, claimed)
        out[name] = {
            **scores(y, claimed),
            "ece_floor": round(ece_floor(claimed), 4),
            "bins": {
                "claims": counts.tolist(),
                "mean_claim": [None if np.isnan(v) else round(float(v), 4) for v in mean_p],
                "observed": [None if np.isnan(v) else round(float(v), 4) for v in rate],
            },
        }
    return out


def real_claims(seeds: int) -> dict[str, Claims]:
    """Per real building, the claims of every setting."""
    ontology = default_ontology()
    omega = aligned_matrix(ontology, CLASSES)
    out: dict[str, Claims] = {}
    for name, path in BUILDINGS.items():
        scene = load_building(path)
        out[name] = {}
        for setting, (whole, known_type) in SETTINGS.items():
            y, p = claims(scene, ontology, omega, range(seeds), whole, known_type)
            out[name][setting] = (y, p, np.zeros(len(p), np.int64))
    return out


def plot(results: dict[str, dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sources = list(results)
    fig = plt.figure(figsize=(3.1 * len(sources), 4.2 * len(SETTINGS)))
    grid = fig.add_gridspec(
        2 * len(SETTINGS), len(sources), height_ratios=[3, 1] * len(SETTINGS), hspace=0.12, wspace=0.28
    )  # fmt: skip
    centres = (np.arange(BINS) + 0.5) / BINS
    for row, setting in enumerate(SETTINGS):
        for col, source in enumerate(sources):
            top = fig.add_subplot(grid[2 * row, col])
            bottom = fig.add_subplot(grid[2 * row + 1, col], sharex=top)
            top.plot([0, 1], [0, 1], color="0.6", lw=1, ls=":", label="perfect")
            for kind, colour, marker in (("raw", "tab:orange", "o"), ("calibrated", "tab:blue", "s")):
                entry = results[source][setting][kind]
                bins = entry["bins"]
                counts = np.array(bins["claims"])
                shown = counts >= PLOTTED_FROM
                mean_p = np.array([np.nan if v is None else v for v in bins["mean_claim"]])
                rate = np.array([np.nan if v is None else v for v in bins["observed"]])
                label = f"{kind}: ECE {entry['ece']:.3f}, max {entry['max_bin_error']:.3f}"
                top.plot(mean_p[shown], rate[shown], marker=marker, color=colour, lw=1.6, ms=5, label=label)
                offset = -0.022 if kind == "raw" else 0.022
                bottom.bar(centres + offset, np.where(counts > 0, counts, np.nan), width=0.044, color=colour)
            top.set_xlim(0, 1.0)
            top.set_ylim(0, 1.0)
            top.set_aspect("auto")
            top.grid(alpha=0.3)
            top.legend(loc="upper left", fontsize=7.5, frameon=True)
            top.tick_params(labelbottom=False, labelsize=8)
            if row == 0:
                top.set_title(source, fontsize=10)
            if col == 0:
                top.set_ylabel(f"{setting.replace(', ', chr(10))}\nobserved rate", fontsize=9)
                bottom.set_ylabel("claims", fontsize=8)
            bottom.set_yscale("log")
            bottom.set_ylim(1, None)
            bottom.grid(alpha=0.3, axis="y")
            bottom.tick_params(labelsize=7)
            if row == len(SETTINGS) - 1:
                bottom.set_xlabel("stated probability", fontsize=9)
    fig.suptitle(
        "P(an unseen instance of the class is in the room): reliability per setting "
        f"(bins of >= {PLOTTED_FROM} claims; bars: claims per bin, raw | calibrated)",
        fontsize=11,
    )
    fig.subplots_adjust(left=0.06, right=0.99, top=0.96, bottom=0.04)
    atomic_save_figure(fig, path, dpi=110)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=20, help="hidings per real building")
    parser.add_argument("--out", default=str(OUT))
    parser.add_argument("--figure", default=str(FIGURE))
    args = parser.parse_args(argv)
    missing = [str(p) for p in BUILDINGS.values() if not p.is_file()]
    if not DATA.is_dir() or missing:
        print(f"real data not found ({', '.join(missing) or DATA}): nothing measured")
        return 0
    started = time.perf_counter()
    sources: dict[str, Claims] = {PROCEDURAL: procedural_claims("test", default_ontology())}
    sources.update(real_claims(args.seeds))
    sources[POOLED] = {setting: joined([sources[b][setting] for b in BUILDINGS]) for setting in SETTINGS}
    results = {
        source: {s: measure(y, p, SETTINGS[s][1]) for s, (y, p, _) in data.items()} for source, data in sources.items()
    }
    table = shipped_table()
    report = {
        "protocol": (
            "a third of each building's objects whose label maps to a class hidden (seeded); every room, with its "
            "visible objects only, claims unseen_presence for every class but door and window; outcome: a hidden "
            "object of the class is in the room. ECE over claims >= 0.1 (10 equal-width bins, count-weighted); "
            "max_bin_error over bins of >= 100 claims; Brier over all claims. ece_floor: mean ECE of a perfectly "
            "calibrated forecaster with the same claims (independent outcomes)."
        ),
        "procedural": "test split of the 3000-building dataset (seed 1); the map was fitted on its val split",
        "real_seeds": args.seeds,
        "classes_claimed": len(CLAIMED),
        "calibration": {"method": table["method"], "knots": len(table["x"]), "fitted_on": table["fitted_on"]},
        "goals": GOALS,
        "results": results,
    }
    atomic_write_json(args.out, report)
    plot({source: results[source] for source in (PROCEDURAL, *BUILDINGS, POOLED)}, Path(args.figure))
    print(f"{'source':20s} {'setting':28s} {'ECE raw/cal':>14s} {'max bin raw/cal':>16s} {'Brier raw/cal':>16s}"
          f" {'claims':>7s} {'floor':>6s}")  # fmt: skip
    for source, by_setting in results.items():
        for setting, entry in by_setting.items():
            raw, cal = entry["raw"], entry["calibrated"]
            print(f"{source:20s} {setting:28s} {raw['ece']:6.3f} / {cal['ece']:5.3f}  "
                  f"{raw['max_bin_error']:7.3f} / {cal['max_bin_error']:5.3f}  "
                  f"{raw['brier']:7.4f} / {cal['brier']:6.4f} {raw['claims']:7d} {cal['ece_floor']:6.3f}")  # fmt: skip
    print(f"wrote {args.out} and {args.figure} ({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
