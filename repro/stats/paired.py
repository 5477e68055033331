"""Two samples of Table 1 on the same seeds, run by run (e.g. the two arithmetics).

Runs of the same profile, condition and seed made under two configurations (for example the
paper profile in portable and in libm arithmetic) start alike and part after a while, so they
are two samples of one experiment. This pairs the saved summaries of two results roots by
condition and seed and says, per condition: the generations of each (mean and standard
deviation), a paired t-test on them, how many pairs ran exactly as many generations, and the
wins under the loosest reading (``any_step``) of each with Fisher's exact test.

``repro paired RESULTS_A RESULTS_B`` prints the table, e.g. ``repro paired results
results/libm``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from repro import results_tree
from repro.errors import InputError
from repro.experiment import Cell, order


def pairs(a: str | Path, b: str | Path, cell: Cell) -> dict[str, tuple[list[dict], list[dict]]]:
    """The summaries of the seeds both roots hold, by condition: (rows of a, rows of b).

    Raises:
        InputError: the roots are one, or have no seed of any condition in common.
        StoreError: a result is corrupt, foreign, or one root mixes configurations.
    """
    if Path(a).resolve() == Path(b).resolve():
        raise InputError(f"{a} and {b} are the same root: pair two")
    # a results root holds no run directories, so as the runs root too it adds nothing; the
    # load checks every file and that the root holds one configuration
    rows = [{(r["condition"], r["index"]): r for r in results_tree.load_summaries(
        root, cell, results=root)} for root in (a, b)]
    common = sorted(rows[0].keys() & rows[1].keys(),
                    key=lambda k: order(*k))
    if not common:
        raise InputError(f"{a} and {b} hold no run of profile {cell.profile!r} at cadence "
                         f"{cell.cadence_s:g} with the same condition and seed")
    paired: dict[str, tuple[list[dict], list[dict]]] = {}
    for key in common:
        left, right = paired.setdefault(key[0], ([], []))
        left.append(rows[0][key])
        right.append(rows[1][key])
    return paired


def table(a: str | Path, b: str | Path, cell: Cell) -> str:
    """A Markdown table, one row per condition with seeds in both roots (errors: :func:`pairs`)."""
    from scipy import stats

    lines = ["| condition | seeds | generations/run, A | B | paired t (p) "
             "| same generation count | `any_step` A / B (Fisher p) |",
             "|---|---|---|---|---|---|---|"]
    for condition, (left, right) in pairs(a, b, cell).items():
        ga = np.array([r["generations"] for r in left], dtype=float)
        gb = np.array([r["generations"] for r in right], dtype=float)
        same = int(np.sum(ga == gb))
        wa = sum(r["success_any_step"] for r in left)
        wb = sum(r["success_any_step"] for r in right)
        n = len(left)
        fisher = stats.fisher_exact([[wa, n - wa], [wb, n - wb]]).pvalue
        lines.append(f"| {condition} | {n} | {_mean_std(ga)} | {_mean_std(gb)} "
                     f"| {_paired_t(ga, gb)} | {same}/{n} | {wa}/{n} / {wb}/{n} ({fisher:.2f}) |")
    return "\n".join(lines)


def _paired_t(ga: np.ndarray, gb: np.ndarray) -> str:
    """The paired t-test's t (p), or why there is none."""
    if len(ga) < 2:
        return "- (one pair)"
    if np.all(ga == gb):
        return "- (every pair equal)"
    from scipy import stats

    t, p = stats.ttest_rel(ga, gb)
    return f"{t:.2f} ({p:.2f})"


def _mean_std(values: np.ndarray) -> str:
    return f"{values.mean():.1f} ± {values.std(ddof=1) if values.size > 1 else 0.0:.1f}"

