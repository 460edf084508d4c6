"""Experiments that produce what the package ships: ``beliefscene lab NAME [ARGS]``.

Each command rebuilds one shipped resource (a table in ``resources/``, the shipped model) or prints the
constants a module was rounded from, with the same code and settings that made it, so an installed tool
can rebuild what it ships. ``COMMANDS`` lists them; ``beliefscene lab NAME --help`` tells each one's
arguments. Reports that only measure (AUCs, precision on the real buildings) stay in ``scripts/``.
"""

from __future__ import annotations

from typing import NamedTuple


class LabCommand(NamedTuple):
    """A ``beliefscene lab`` command: the module whose ``main(argv) -> exit code`` runs it, and what it does."""

    module: str
    summary: str


COMMANDS: dict[str, LabCommand] = {
    "calibrate-presence": LabCommand(
        "beliefscene.lab.calibrate_presence",
        "fit resources/presence_calibration[_typed].json on procedural validation buildings",
    ),
    "derive-room-frequencies": LabCommand(
        "beliefscene.lab.room_frequencies", "write resources/room_frequencies.json from the generator's rules"
    ),
    "derive-procthor-table": LabCommand(
        "beliefscene.lab.procthor_table", "write resources/procthor/{placement,objects}.tsv from ProcTHOR's annotations"
    ),
    "derive-room-stats": LabCommand(
        "beliefscene.lab.room_stats", "print the real room statistics procedural/stats.py was rounded from"
    ),
    "derive-repeats": LabCommand(
        "beliefscene.lab.repeats", "print composition's REPEATS, counted on procedural buildings"
    ),
    "choose-prior-share": LabCommand(
        "beliefscene.lab.prior_share", "choose a run's search_prior_share on procedural validation data"
    ),
    "export-model": LabCommand("beliefscene.lab.export_model", "export a run as the shipped model (resources/model)"),
}
"""``beliefscene lab`` command -> its module and one line; the shipped ontology is rebuilt by
``beliefscene ontology build --provider blend``."""
