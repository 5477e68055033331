"""The paper's Table 1 and its tests, ours beside the paper's: Markdown, CSV and a PNG.

Inputs are the summaries of the complete runs in ``<root>/<profile>/cadence=<s>/`` (read and
checked whole by :func:`repro.results_tree.load_summaries`); outputs are ``table1.md``,
``table1.csv`` and ``table1.png``. Every number is computed from the runs sorted by condition
and index, so the files do not depend on the order or the number of workers that made the runs.

Tests, as in the paper's section 3.4.1: success rates by the one-tailed pooled two-proportion
Z-test; generations per run by the standard (Student's, equal-variance, two-tailed) t-test;
the collective model's share of all generations, allied > opposing, by the same one-tailed Z-test
on the generation counts. The "paper's counts give" column applies the same tests to the
paper's own Table 1 numbers.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from repro.experiment import CONDITIONS, Cell, format_cadence
from repro.files import write_atomic_all
from repro.names import TABLE1_FILES
from repro.results_tree import load_summaries
from repro.stats.conditions import ConditionStats, aggregate
from repro.stats.plots import figure, png_bytes
from repro.stats.significance import ttest, ttest_from_stats, wilson, ztest_larger
from repro.store import StoreError
from repro.summary import READINGS


@dataclass(frozen=True)
class PaperRow:
    """One row of the paper's Table 1 (generations as printed: mean and std)."""

    wins: int
    runs: int
    rate: float
    generations_mean: float
    generations_std: float
    generations_collective: int
    generations_total: int


PAPER = {
    "single": PaperRow(53, 300, 0.177, 312.0, 13.0, 0, 937443),
    "allied": PaperRow(86, 300, 0.287, 259.0, 28.0, 538610, 777250),
    "opposing": PaperRow(25, 300, 0.083, 248.0, 20.0, 397220, 744647),
}
PAPER_SIDES = {"right": ">=10", "left": ">=9"}  # "at least 10 ... at least 9" of 25 wins
CSV_COLUMNS = ("quantity", "condition", "paper", "paper_computed", "ours")  # table1.csv's


@dataclass(frozen=True)
class Test:
    """One significance test of section 3.4.1: what the paper says and how it is computed."""

    key: str
    label: str
    reported: str
    between: tuple[str, str]


TESTS = (
    Test("allied_gt_single", "success rate allied > single (one-tailed Z)", "p <= 7e-4",
         ("allied", "single")),
    Test("single_gt_opposing", "success rate single > opposing (one-tailed Z)", "p <= 7e-4",
         ("single", "opposing")),
    Test("gens_single_allied", "generations single vs allied (two-tailed t)", "p < 1e-4",
         ("single", "allied")),
    Test("gens_single_opposing", "generations single vs opposing (two-tailed t)", "p < 1e-4",
         ("single", "opposing")),
    Test("collective_allied_gt_opposing", "collective share allied > opposing (one-tailed Z)",
         "p < 1e-5", ("allied", "opposing")),
)


def _tests_of(conditions: Sequence[str]) -> list[Test]:
    """The tests between conditions that are all shown."""
    return [t for t in TESTS if set(t.between) <= set(conditions)]


def _paper_tests() -> dict[str, tuple[float, float]]:
    """Apply the tests to the paper's own Table 1 counts and generation statistics."""
    p = PAPER

    def t(a: str, b: str) -> tuple[float, float]:
        return ttest_from_stats(mean_a=p[a].generations_mean, std_a=p[a].generations_std,
                                n_a=p[a].runs, mean_b=p[b].generations_mean,
                                std_b=p[b].generations_std, n_b=p[b].runs)

    return {
        "allied_gt_single": ztest_larger(p["allied"].wins, 300, p["single"].wins, 300),
        "single_gt_opposing": ztest_larger(p["single"].wins, 300, p["opposing"].wins, 300),
        "gens_single_allied": t("single", "allied"),
        "gens_single_opposing": t("single", "opposing"),
        "collective_allied_gt_opposing": ztest_larger(
            p["allied"].generations_collective, p["allied"].generations_total,
            p["opposing"].generations_collective, p["opposing"].generations_total),
    }


def _our_tests(s: dict[str, ConditionStats]) -> dict[str, tuple[float, float]]:
    """Apply the tests to our runs."""
    return {
        "allied_gt_single": ztest_larger(s["allied"].wins, s["allied"].runs,
                                         s["single"].wins, s["single"].runs),
        "single_gt_opposing": ztest_larger(s["single"].wins, s["single"].runs,
                                           s["opposing"].wins, s["opposing"].runs),
        "gens_single_allied": ttest(s["single"].generations, s["allied"].generations),
        "gens_single_opposing": ttest(s["single"].generations, s["opposing"].generations),
        "collective_allied_gt_opposing": ztest_larger(
            s["allied"].generations_collective, s["allied"].generations_total,
            s["opposing"].generations_collective, s["opposing"].generations_total),
    }


def fmt(value: float | int | None, spec: str = ".3g") -> str:
    """Format a number for a table cell; NaN and None become an empty string."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, int):
        return str(value)
    return format(value, spec)


def _cell(template: str, *values: float) -> str:
    """Fill a Markdown cell's template with numbers, or a dash if any is NaN."""
    return "-" if any(math.isnan(v) for v in values) else template.format(*values)


def _stat_p(stat_p: tuple[float, float]) -> str:
    """Format a test's statistic and p-value for Markdown."""
    return _cell("{:.3g}, p = {:.2e}", *stat_p)


def _csv_rows(stats: dict[str, ConditionStats], paper_tests: dict, ours: dict,
              conditions: Sequence[str]) -> list[list]:
    """Every cell of the tables as (quantity, condition, paper, paper_computed, ours)."""
    rows: list[list] = []
    for c in conditions:
        p, s = PAPER[c], stats[c]
        paper_ci = wilson(p.wins, p.runs)
        rows += [
            ["wins", c, fmt(p.wins), "", fmt(s.wins)],
            ["runs", c, fmt(p.runs), "", fmt(s.runs)],
            ["rate", c, fmt(p.rate), fmt(p.wins / p.runs, ".6g"), fmt(s.rate, ".6g")],
            ["rate_ci_low", c, "", fmt(paper_ci[0], ".6g"), fmt(s.ci[0], ".6g")],
            ["rate_ci_high", c, "", fmt(paper_ci[1], ".6g"), fmt(s.ci[1], ".6g")],
            ["generations_mean", c, fmt(p.generations_mean), "", fmt(s.generations_mean, ".6g")],
            ["generations_std", c, fmt(p.generations_std), "", fmt(s.generations_std, ".6g")],
            ["generations_collective", c, fmt(p.generations_collective), "",
             fmt(s.generations_collective)],
            ["generations_total", c, fmt(p.generations_total), "", fmt(s.generations_total)],
            ["collective_share", c, "", fmt(p.generations_collective / p.generations_total,
                                             ".6g"), fmt(s.collective_share, ".6g")],
        ]
    for test in _tests_of(conditions):
        for i, what in enumerate(("statistic", "p")):
            rows.append([f"{test.key}_{what}", "", test.reported if what == "p" else "",
                         fmt(paper_tests[test.key][i], ".6g"), fmt(ours[test.key][i], ".6g")])
    for side in ("right", "left", "none") if "opposing" in conditions else ():
        rows.append([f"wins_{side}", "opposing", PAPER_SIDES.get(side, ""), "",
                     fmt(stats["opposing"].sides[side])])
    for c in conditions:
        s = stats[c]
        rows += [[f"wins_{k}", c, "", "", fmt(s.wins_by_reading[k])] for k in READINGS]
        rows += [["dropped_by_alliedness", c, "", "", fmt(s.dropped)],
                 ["spearman_sigma_x_median", c, "", "", fmt(s.spearman_median, ".6g")],
                 ["agree_u0_median", c, "", "", fmt(s.agree_median, ".6g")]]
    return rows


def _readings(stats: dict[str, ConditionStats], success_rule: str,
              conditions: Sequence[str]) -> list[str]:
    """Success under each reading of a win, and what the models know, per condition."""
    head = " | ".join(f"`{k}`" + (" (the rule above)" if k == success_rule else "")
                      for k in READINGS)
    lines = [
        "",
        "Success under each reading of a win (last 20 generations; `final_each_generation` "
        "is how the original counted Table 1), and what the models know (medians over runs of "
        "each run's median per generation):",
        "",
        f"| condition | paper | {head} | alliedness filter drops | Spearman(sigma, x at T/2) "
        f"| u0 orders pairs as its surrogate |",
        "|---|---|" + "---|" * len(READINGS) + "---|---|---|",
    ]
    for c in conditions:
        p, s = PAPER[c], stats[c]
        cells = " | ".join(f"{s.wins_by_reading[k]}/{s.runs}" for k in READINGS)
        lines.append(f"| {c} | {p.wins}/{p.runs} | {cells} | {s.dropped} "
                     f"| {_cell('{:.2f}', s.spearman_median)} "
                     f"| {_cell('{:.2f}', s.agree_median)} |")
    return lines


def _markdown(stats: dict[str, ConditionStats], paper_tests: dict, ours: dict, cell: Cell, *,
              success_rule: str, conditions: Sequence[str]) -> str:
    """Table 1 and its tests as Markdown, the paper's line above ours for every condition."""
    lines = [
        f"# Table 1: profile `{cell.profile}`, cadence {format_cadence(cell.cadence_s)} s",
        "",
        f"Wins by the profile's success rule, `{success_rule}`.",
        "",
        "| condition | source | wins/runs | rate [95% Wilson] | generations/run, mean ± std "
        "| collective/total generations |",
        "|---|---|---|---|---|---|",
    ]
    for c in conditions:
        p, s = PAPER[c], stats[c]
        paper_ci = wilson(p.wins, p.runs)
        lines.append(
            f"| {c} | paper | {p.wins}/{p.runs} "
            f"| {fmt(p.rate)} [{fmt(paper_ci[0])}, {fmt(paper_ci[1])}] "
            f"| {fmt(p.generations_mean)} ± {fmt(p.generations_std)} "
            f"| {p.generations_collective}/{p.generations_total} "
            f"({p.generations_collective / p.generations_total:.0%}) |")
        lines.append(
            f"| {c} | ours | {s.wins}/{s.runs} "
            f"| {_cell('{:.3g} [{:.3g}, {:.3g}]', s.rate, *s.ci)} "
            f"| {_cell('{:.3g} ± {:.3g}', s.generations_mean, s.generations_std)} "
            f"| {s.generations_collective}/{s.generations_total} "
            f"{_cell('({:.0%})', s.collective_share)} |")
    lines += _readings(stats, success_rule, conditions)
    tests = _tests_of(conditions)
    if tests or "opposing" in conditions:
        lines += ["", "| test | paper reports | paper's counts give | ours |", "|---|---|---|---|"]
    for test in tests:
        lines.append(f"| {test.label} | {test.reported} | {_stat_p(paper_tests[test.key])} "
                     f"| {_stat_p(ours[test.key])} |")
    if "opposing" in conditions:
        sides = stats["opposing"].sides
        lines.append(
            f"| opposing wins, by the side of each one's first robot past the line | "
            f"{PAPER_SIDES['right']} right, {PAPER_SIDES['left']} "
            f"left (of {PAPER['opposing'].wins}) | - | {sides['right']} right, {sides['left']} "
            f"left, {sides['none']} none (of {stats['opposing'].wins}) |")
    lines += [
        "",
        "Z: pooled two-proportion Z-test (statsmodels `proportions_ztest`); t: Student's "
        "equal-variance t-test (scipy `ttest_ind`); intervals: Wilson score, 95%. The paper "
        "states its p-values as bounds at one significant figure (7.03e-4 is its \"<= 7e-4\").",
        "",
    ]
    return "\n".join(lines)


def _plot(stats: dict[str, ConditionStats], *, title: str,
          conditions: Sequence[str]) -> bytes:
    """Success rate with its Wilson interval per condition: the paper's, ours by each reading."""
    series = [(-0.24, "paper", "tab:gray", [(PAPER[c].wins, PAPER[c].runs) for c in conditions])]
    for k, (reading, color) in enumerate(zip(READINGS, ("tab:orange", "tab:green", "tab:blue"),
                                             strict=True)):
        series.append((-0.08 + 0.16 * k, f"ours, {reading}", color,
                       [(stats[c].wins_by_reading[reading], stats[c].runs) for c in conditions]))
    with figure(width=7.0, height=4.0) as (fig, (ax,)):
        for offset, label, color, rows in series:
            xs = [i + offset for i in range(len(conditions))]
            rates = [w / n if n else math.nan for w, n in rows]
            cis = [wilson(w, n) for w, n in rows]
            errors = [[r - lo for r, (lo, _) in zip(rates, cis, strict=True)],
                      [hi - r for r, (_, hi) in zip(rates, cis, strict=True)]]
            ax.errorbar(xs, rates, yerr=errors, fmt="o", color=color, capsize=4, label=label)
        ax.set_xticks(range(len(conditions)), conditions)
        ax.set_xlim(-0.5, len(conditions) - 0.5)
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel("success rate (95% Wilson interval)")
        ax.set_title(title)
        ax.legend()
        return png_bytes(fig)


def write_table1(root: str | Path, cell: Cell, *, success_rule: str,
                 results: str | Path | None = None, runs: int | None = None,
                 out_dir: str | Path | None = None,
                 conditions: Sequence[str] = CONDITIONS) -> str:
    """Write ``table1.md``, ``table1.csv`` and ``table1.png`` from the runs of one cadence.

    Args:
        root: the runs root (e.g. ``runs``).
        cell: the profile and the clients' cadence.
        success_rule: the profile's success rule (which reading ``success`` holds).
        results: also the result files (committed summaries) under this root.
        runs: only run indices ``0 .. runs - 1`` of each condition (all by default).
        out_dir: where to write; by default ``<results or root>/<profile>/cadence=<s>/``.
        conditions: the conditions to show (in paper order), and the tests between them.

    Returns:
        The Markdown text of ``table1.md``.

    Raises:
        StoreError: there are no runs, or a run is corrupt, foreign or of another config.

    """
    stats, conditions, source = _gathered(root, cell, results=results, runs=runs,
                                          conditions=conditions)
    paper_tests, ours = _paper_tests(), _our_tests(stats)
    text = _markdown(stats, paper_tests, ours, cell, success_rule=success_rule,
                     conditions=conditions)
    png = _plot(stats, title=f"{cell.profile}, cadence {format_cadence(cell.cadence_s)} s",
                conditions=conditions)
    out = Path(out_dir) if out_dir is not None else source
    out.mkdir(parents=True, exist_ok=True)
    made = (text, _csv_text(stats, paper_tests, ours, conditions), png)
    write_atomic_all({out / name: content  # all or none replaced
                      for name, content in zip(TABLE1_FILES, made, strict=True)})
    return text


def table1_markdown(root: str | Path, cell: Cell, *, success_rule: str,
                    results: str | Path | None = None, runs: int | None = None,
                    conditions: Sequence[str] = CONDITIONS) -> str:
    """The text of ``table1.md`` from the runs of one cadence, unwritten (no figure made).

    Args and raises as :func:`write_table1`; the same runs give the same text it writes.
    """
    stats, conditions, _ = _gathered(root, cell, results=results, runs=runs,
                                     conditions=conditions)
    return _markdown(stats, _paper_tests(), _our_tests(stats), cell,
                     success_rule=success_rule, conditions=conditions)


def table1_csv(root: str | Path, cell: Cell, *, results: str | Path | None = None,
               runs: int | None = None, conditions: Sequence[str] = CONDITIONS) -> str:
    """The text of ``table1.csv`` (:data:`CSV_COLUMNS`) from the runs of one cadence, unwritten.

    Args and raises as :func:`write_table1`; the same runs give the same text it writes.
    """
    stats, conditions, _ = _gathered(root, cell, results=results, runs=runs,
                                     conditions=conditions)
    return _csv_text(stats, _paper_tests(), _our_tests(stats), conditions)


def _gathered(root: str | Path, cell: Cell, *, results: str | Path | None, runs: int | None,
              conditions: Sequence[str]) -> tuple[dict[str, ConditionStats], list[str], Path]:
    """The runs' statistics per condition, the conditions shown (in paper order), their place.

    Raises:
        StoreError: there are no runs, or a run is corrupt, foreign or of another config.
    """
    summaries = load_summaries(root, cell, results=results, runs=runs)
    source = cell.place(root if results is None else results)
    if not summaries:
        raise StoreError(f"no complete runs under {source}")
    return aggregate(summaries), [c for c in CONDITIONS if c in conditions], source


def _csv_text(stats: dict[str, ConditionStats], paper_tests: dict, ours: dict,
              conditions: Sequence[str]) -> str:
    """``table1.csv``: its header (:data:`CSV_COLUMNS`), then a row per quantity."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    writer.writerows(_csv_rows(stats, paper_tests, ours, conditions))
    return buffer.getvalue()
