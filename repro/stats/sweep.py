"""The cadence sweep: success rate and generations per run against the clients' cadence.

Reads every ``cadence=<s>`` directory under ``<root>/<profile>/`` (or the ones asked for), and
the summaries saved under a results root if one is given, and writes ``sweep.md``,
``sweep.csv`` and ``sweep.png`` (two panels: success rate with its Wilson 95% interval, and
mean generations per run with its standard deviation, one line per condition).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path

from repro.experiment import CONDITIONS
from repro.stats.conditions import ConditionStats, aggregate
from repro.stats.plots import figure, save_png
from repro.stats.table1 import fmt
from repro.store import StoreError, cadences, format_cadence, load_summaries, write_atomic

COLUMNS = ("cadence_s", "condition", "runs", "wins", "rate", "rate_ci_low", "rate_ci_high",
           "generations_mean", "generations_std", "generations_collective", "generations_total")


def _row(cadence_s: float, s: ConditionStats) -> list[str]:
    """One CSV row of the sweep."""
    return [format_cadence(cadence_s), s.condition, fmt(s.runs), fmt(s.wins),
            fmt(s.rate, ".6g"), fmt(s.ci[0], ".6g"), fmt(s.ci[1], ".6g"),
            fmt(s.generations_mean, ".6g"), fmt(s.generations_std, ".6g"),
            fmt(s.generations_collective), fmt(s.generations_total)]


def _plot(table: dict[float, dict[str, ConditionStats]], path: Path, *, title: str) -> None:
    """Success rate and mean generations against cadence, one line per condition."""
    xs = list(table)
    with figure(width=10.0, height=4.0, ncols=2) as (fig, (rate_ax, gens_ax)):
        for k, condition in enumerate(table[xs[0]]):
            rows = [table[x][condition] for x in xs]
            dodged = [x * 2 ** (0.04 * (k - 1)) for x in xs]  # side by side on the log axis
            rates = [s.rate for s in rows]
            rate_err = [[r - s.ci[0] for r, s in zip(rates, rows, strict=True)],
                        [s.ci[1] - r for r, s in zip(rates, rows, strict=True)]]
            rate_ax.errorbar(dodged, rates, yerr=rate_err, marker="o", capsize=3, label=condition)
            gens_ax.errorbar(dodged, [s.generations_mean for s in rows],
                             yerr=[0.0 if math.isnan(s.generations_std) else s.generations_std
                                   for s in rows], marker="o", capsize=3, label=condition)
        for ax, label in ((rate_ax, "success rate (95% Wilson interval)"),
                          (gens_ax, "generations per run (mean ± std)")):
            ax.set_xscale("log")
            ax.set_xticks(xs, [format_cadence(x) for x in xs])
            ax.minorticks_off()
            ax.set_xlabel("cadence (s)")
            ax.set_ylabel(label)
            ax.legend()
        rate_ax.set_ylim(bottom=0.0)
        fig.suptitle(title)
        save_png(fig, path)


def write_sweep(root: str | Path, *, profile: str, cadence_values: Sequence[float] | None = None,
                out_dir: str | Path | None = None, results: str | Path | None = None,
                runs: int | None = None, conditions: Sequence[str] = CONDITIONS) -> str:
    """Write ``sweep.md``, ``sweep.csv`` and ``sweep.png`` for the runs of several cadences.

    Args:
        root: the runs root (e.g. ``runs``).
        profile: the profile name.
        cadence_values: the cadences to include; by default every ``cadence=<s>`` directory
            under the runs root and the results root.
        out_dir: where to write; by default ``<root>/<profile>/``.
        results: also the summaries saved under this results root (a run in both counts once).
        runs: only run indices ``0 .. runs - 1`` (all by default).
        conditions: the conditions shown, in paper order.

    Returns:
        The Markdown text of ``sweep.md``.

    Raises:
        StoreError: a cadence has no runs, or a run is corrupt, foreign or of another config.

    """
    if cadence_values is None:
        found = {*cadences(root, profile=profile)}
        found |= {*cadences(results, profile=profile)} if results is not None else set()
        values = sorted(found)
    else:
        values = sorted(cadence_values)
    shown = [c for c in CONDITIONS if c in conditions]
    table = {}
    for cadence_s in values:
        summaries = [row for row in load_summaries(root, profile=profile, cadence_s=cadence_s,
                                                   results=results, runs=runs)
                     if row["condition"] in shown]
        if not summaries:
            raise StoreError(f"no complete runs of profile {profile!r} at cadence "
                             f"{format_cadence(cadence_s)} s under {root}"
                             + (f" or {results}" if results is not None else ""))
        table[cadence_s] = {c: s for c, s in aggregate(summaries).items() if c in shown}
    if not table:
        raise StoreError(f"no cadence directories under {Path(root) / profile}")
    out = Path(out_dir) if out_dir is not None else Path(root) / profile
    out.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    lines = [f"# Cadence sweep: profile `{profile}`", "",
             "| cadence (s) | condition | wins/runs | rate [95% Wilson] "
             "| generations/run, mean ± std | collective/total generations |",
             "|---|---|---|---|---|---|"]
    for cadence_s, per_condition in table.items():
        for s in per_condition.values():
            writer.writerow(_row(cadence_s, s))
            lines.append(
                f"| {format_cadence(cadence_s)} | {s.condition} | {s.wins}/{s.runs} "
                f"| {fmt(s.rate) or '-'} [{fmt(s.ci[0])}, {fmt(s.ci[1])}] "
                f"| {fmt(s.generations_mean) or '-'} ± {fmt(s.generations_std) or '-'} "
                f"| {s.generations_collective}/{s.generations_total} |")
    text = "\n".join([*lines, ""])
    write_atomic(out / "sweep.md", text)
    write_atomic(out / "sweep.csv", buffer.getvalue())
    _plot(table, out / "sweep.png", title=f"cadence sweep, profile {profile}")
    return text
