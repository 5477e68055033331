"""``conditions``: Table 1 of several profiles side by side, a row per condition.

Each column is ``SOURCE:STAT``: ``published`` (the paper's own Table 1) or a profile's name,
optionally with its runs (``code_light_at_goal_graded_oracle@10``; else the block's
``runs=``), and one of :data:`STATS`. Every number is read from the profile's Table 1 as its
builder makes it (:func:`repro.api.table1`, the rows of ``table1.csv``), so a column is what
``repro table1`` prints for the same runs (the answers, which Table 1 does not count, as a
sweep's point of those runs measures them); each header names its statistic (a mean, a
median over runs of each run's median, a share pooled over all generations).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from repro.errors import ReproError
from repro.experiment import CONDITIONS
from repro.report.params import Params, profile_source

PUBLISHED = "published"  # the paper's own Table 1, as a source


@dataclass(frozen=True)
class Table:
    """One source's Table 1: (quantity, condition) -> value, and who it is in a header."""

    values: dict[tuple[str, str], float | str]
    who: str

    def get(self, quantity: str, condition: str) -> float:
        """A number of the table (NaN where it has none)."""
        value = self.values.get((quantity, condition), math.nan)
        return math.nan if value == "" else float(value)


def decimals(x: float) -> str:
    """A rate or bound at 3 decimals, no trailing zeros: ``0.033``, ``0``, ``0.5``."""
    return f"{x:.3f}".rstrip("0").rstrip(".")


def _wins(t: Table, c: str) -> str:
    return f"{t.get('wins', c):.0f}/{t.get('runs', c):.0f}"


def _rate(t: Table, c: str) -> str:
    return (f"{decimals(t.get('rate', c))} [{decimals(t.get('rate_ci_low', c))}, "
            f"{decimals(t.get('rate_ci_high', c))}]")


def _generations(t: Table, c: str) -> str:
    return f"{t.get('generations_mean', c):.3g} ± {t.get('generations_std', c):.3g}"


def _median(quantity: str) -> Callable[[Table, str], str]:
    return lambda t, c: "-" if math.isnan(v := t.get(quantity, c)) else f"{v:.2f}"


def _collective(t: Table, c: str) -> str:
    return "-" if c == "single" else f"{t.get('collective_share', c):.0%}"


def _reading(name: str) -> Callable[[Table, str], str]:
    return lambda t, c: f"{t.get(f'wins_{name}', c):.0f}/{t.get('runs', c):.0f}"


def _collective_total(t: Table, c: str) -> str:
    return (f"{t.get('generations_collective', c):.0f}/{t.get('generations_total', c):.0f} "
            f"({t.get('collective_share', c):.0%})")


STATS: dict[str, tuple[str, Callable[[Table, str], str]]] = {  # name: its header, its cell
    "wins": ("wins/runs", _wins),
    "rate": ("rate [95% Wilson]", _rate),
    "wins_rate": ("wins/runs (rate [95% Wilson])", lambda t, c: f"{_wins(t, c)} ({_rate(t, c)})"),
    "generations": ("generations/run, mean ± std", _generations),
    "generations_mean": ("generations/run, mean",
                         lambda t, c: f"{t.get('generations_mean', c):.0f}"),
    "agreement": ("u0 agreement, median over runs of each run's median",
                  _median("agree_u0_median")),
    "spearman": ("Spearman(sigma, x at T/2), median over runs of each run's median",
                 _median("spearman_sigma_x_median")),
    "collective": ("collective share of all generations", _collective),
    "any_step": ("`any_step` wins/runs", _reading("any_step")),
    "each_generation": ("`each_generation` wins/runs", _reading("each_generation")),
    "collective_total": ("collective/total generations", _collective_total),
    "answers": ("answers per run, mean over runs",
                lambda t, c: "-" if math.isnan(v := t.get("measure:answers", c)) else f"{v:.3g}"),
}
MEASURED = {"answers"}  # read from the profile's runs as a sweep's point measures them


def _measured(source: str, runs: int, params: Params, conditions: list[str]) -> dict:
    """A profile's runs at its cadence as one point of a sweep: each measure's mean over runs.

    Keyed ("measure:NAME", condition), apart from Table 1's quantities: the sweep's collective
    share is a mean over runs, Table 1's is pooled over all generations.
    """
    from repro.api import sweep
    from repro.report.params import configured

    results = params.results()
    config = configured(profile_source(source, params.top))
    frame = sweep("cadence", [config.clients.cadence_s], profile=config, runs=runs,
                  conditions=conditions, results=results, root=results)
    return {(f"measure:{m}", c): v for m, c, v in zip(frame.measure, frame.condition,
                                                      frame["mean"], strict=True)}


def source_table(source: str, runs: int, params: Params, conditions: list[str], *,
                 measured: bool = False) -> Table:
    """The Table 1 a column reads: a profile's over its first ``runs``, or the paper's.

    ``measured``: also the sweep measures of :data:`MEASURED` (the paper has none).
    """
    from repro.api import table1

    results = params.results()
    key = ("table1", source, runs, results, tuple(conditions))
    if key not in params.memo:
        params.memo[key] = table1(profile_source(
            "paper" if source == PUBLISHED else source, params.top),
            runs=1 if source == PUBLISHED else runs, results=results, root=results,
            conditions=conditions)
    frame = params.memo[key]
    if source != PUBLISHED:
        values = {(q, c): v for q, c, v in zip(frame.quantity, frame.condition, frame.ours,
                                                strict=True)}
        if measured:
            values |= _measured(source, runs, params, conditions)
        return Table(values, f"`{source}`")
    printed = {(q, c): p if p != "" else computed for q, c, p, computed in zip(
        frame.quantity, frame.condition, frame.paper, frame.paper_computed, strict=True)}
    return Table(printed, "the paper")  # as it prints them, else what its counts give


def column(token: str, runs: int) -> tuple[str, int, str]:
    """``SOURCE[@RUNS]:STAT`` as (source, runs, stat)."""
    source, colon, stat = token.rpartition(":")
    if not colon or stat not in STATS:
        raise ReproError(f"columns: {token!r} is not SOURCE:STAT (STAT one of "
                         f"{', '.join(STATS)})")
    source, at, count = source.partition("@")
    if at and not count.isdigit():
        raise ReproError(f"columns: {token!r}: the runs after @ are not a whole number")
    return source, int(count) if at else runs, stat


def conditions(params: Params) -> str:
    """``conditions columns=SOURCE[@RUNS]:STAT,... [runs=N] [conditions=C,...]``.

    Also ``results=DIR``. A row per condition, a column per token.
    """
    runs = params.whole("runs", 30)
    shown = [c for c in CONDITIONS if c in params.names("conditions", list(CONDITIONS))]
    columns = [column(token, runs) for token in params.names("columns")]
    measured = {(s, n) for s, n, stat in columns if stat in MEASURED}
    tables = {(s, n): source_table(s, n, params, shown, measured=(s, n) in measured)
              for s, n in dict.fromkeys((s, n) for s, n, _ in columns)}
    heads = [f"{tables[s, n].who}: {STATS[stat][0]}" for s, n, stat in columns]
    lines = ["| condition | " + " | ".join(heads) + " |", "|---|" + "---|" * len(heads)]
    for c in shown:
        cells = [STATS[stat][1](tables[s, n], c) for s, n, stat in columns]
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
