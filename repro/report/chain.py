"""``chain``: the fidelity chain, a column per profile and a row per thing Table 1 says.

Each column is ``SOURCE[@RUNS]`` as in :mod:`repro.report.beside` (``published``: the paper's
own Table 1); each row one of its Table 1's numbers across conditions: the wins, what the
models know (medians over runs of each run's median), the collective share pooled over all
generations, and the paper's three one-tailed Z-tests (a p below 0.05 in bold; "-" where a
test has no value, e.g. no run won).
"""

from __future__ import annotations

import math

from repro.report.beside import Table, column, decimals, source_table
from repro.report.params import Params

TESTS = (("allied_gt_single", "allied > single, wins (one-tailed Z)"),
         ("single_gt_opposing", "single > opposing, wins (one-tailed Z)"),
         ("collective_allied_gt_opposing", "collective share allied > opposing (one-tailed Z)"))
KNOWN = (("agree_u0_median", "u0 agreement, median over runs of each run's median"),
         ("spearman_sigma_x_median", "Spearman(sigma, x at T/2), median over runs of each "
                                     "run's median"))


def _p(table: Table, key: str) -> str:
    """A test's p: as the paper prints it, or ours (bold below 0.05)."""
    printed = table.values.get((f"{key}_p", ""), "")
    if isinstance(printed, str) and printed.startswith("p "):
        return printed
    p = table.get(f"{key}_p", "")
    if math.isnan(p):
        return "-"
    text = "p < 1e-300" if p == 0 else f"p = {p:.2g}"
    return f"**{text}**" if p < 0.05 else text


def _medians(table: Table, quantity: str, conditions: list[str]) -> str:
    values = [table.get(quantity, c) for c in conditions]
    return "-" if all(math.isnan(v) for v in values) else " / ".join(
        "-" if math.isnan(v) else f"{v:.2f}" for v in values)


def chain(params: Params) -> str:
    """``chain columns=SOURCE[@RUNS],... [runs=N] [results=DIR]``: all three conditions."""
    runs = params.whole("runs", 30)
    columns = [column(f"{token}:wins", runs)[:2] for token in params.names("columns")]
    shown = ["single", "allied", "opposing"]
    tables = [source_table(source, n, params, shown) for source, n in columns]
    heads = [f"{t.who} ({t.get('runs', 'single'):.0f})" for t in tables]
    rows = [[f"{c} wins (rate)"] + [f"{t.get('wins', c):.0f} ({decimals(t.get('rate', c))})"
                                    for t in tables] for c in shown]
    rows += [[f"{label}: {' / '.join(shown)}"] + [_medians(t, q, shown) for t in tables]
             for q, label in KNOWN]
    rows.append(["collective share of all generations: allied / opposing"]
                + [f"{t.get('collective_share', 'allied'):.0%} / "
                   f"{t.get('collective_share', 'opposing'):.0%}" for t in tables])
    rows += [[label] + [_p(t, key) for t in tables] for key, label in TESTS]
    lines = ["| | " + " | ".join(heads) + " |", "|---|" + "---|" * len(heads)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"

