"""What the user models learn: their fit to their own archives, and to the population.

Reads each run's ``models.parquet`` (one row per training: whether it reached no error on the
cells it trained on, and its error) and ``summary.parquet`` (the medians of what the models
know about the population), and says per condition: how many trainings there were, the share
that succeeded, the median error of the individual and the collective models, and the median
over runs of how often model u0 orders the population's pairs as its surrogate would.

With ``models.validation = "half"`` (the code profile) a model's error is the share of its
table's n^2 cells that it gets wrong among those held out from its training; otherwise it is
the paper's 10 / 2 / 1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from repro import results_tree, store
from repro.errors import InputError
from repro.experiment import Cell


def table(root: str | Path, cell: Cell, *, config_sha256: str | None = None) -> str:
    """A Markdown table, one row per condition with runs under ``root``.

    Raises:
        InputError: no runs of that profile and cadence there.
        StoreError: a run is corrupt.
    """
    rows = ["| condition | runs | trainings | trained to no error | error, median (u0 / "
            "collective) | u0 orders the population's pairs as its surrogate (median) |",
            "|---|---|---|---|---|---|"]
    by_condition = results_tree.runs_by_condition(root, cell, config_sha256=config_sha256)
    if not any(by_condition.values()):
        raise InputError(f"no runs of profile {cell.profile!r} at cadence {cell.cadence_s:g} "
                         f"under {root}"
                         + ("" if Path(root).is_dir() else " (it is not a directory)"))
    for condition, paths in by_condition.items():
        if not paths:
            continue
        trainings = [row for p in paths for row in store.read_table(p, "models").to_pylist()]
        errors = {m: [r["error"] for r in trainings if r["model"] == m] for m in ("u0", "coll")}
        agree = [a for p in paths if (a := store.read_summary(p)["agree_u0_median"]) is not None]
        cells = [f"{np.median(v):.3g}" if v else "-" for v in errors.values()]
        success = f"{np.mean([r['success'] for r in trainings]):.0%}" if trainings else "-"
        agreement = f"{np.median(agree):.2f}" if agree else "-"
        rows.append(f"| {condition} | {len(paths)} | {len(trainings)} | {success} "
                    f"| {' / '.join(cells)} | {agreement} |")
    return "\n".join(rows)
