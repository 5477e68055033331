"""``crowd``: a study's short table, a column per point of its axis, a row per measure.

Each cell is read from the sweep's own estimates (:func:`repro.api.sweep`, the rows of its
``sweep.csv``) and put in a reader's units: a win count with its Wilson interval, a share in
percent. Every row but the counts is a mean over the point's runs, and says so; what a run
reads as a median over its generations (u0's agreement, Spearman) says that too. With two
conditions each row names its condition (``single: ...``). ``one=yes`` adds the crowd of one
beside the first point: the base profile's single runs at its cadence. A row no point of a
condition has a value of (one user's collective share) is left out.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from repro.errors import ReproError
from repro.report.params import Params, configured

Cell = dict[str, dict]  # measure -> its estimate at one point (mean, low, high, runs)


def _count(m: dict) -> str:
    return "-" if math.isnan(m["mean"]) else f"{round(m['mean'] * m['runs'])}/{m['runs']}"


def _bound(x: float) -> str:
    return "0" if x == 0 else "1" if x == 1 else f"{x:.2f}"


def _mean(name: str, text: Callable[[float], str]) -> Callable[[Cell], str]:
    return lambda cell: "-" if math.isnan(cell[name]["mean"]) else text(cell[name]["mean"])


def _wins(cell: Cell) -> str:
    m = cell["win_final_each_generation"]
    return f"{_count(m)} [{_bound(m['low'])}, {_bound(m['high'])}]"


def _answers(cell: Cell) -> str:
    return f"{cell['answers']['mean']:.3g} ({cell['answers_per_user']['mean']:.3g})"


ROWS: dict[str, tuple[str, Callable[[Cell], str]]] = {  # a row's name: its label, its cell
    "wins": ("wins (`final_each_generation`) [95% Wilson]", _wins),
    "past": ("runs with a robot past the line at some step",
             lambda cell: _count(cell["win_any_step"])),
    "generations": ("generations per run, mean over runs",
                    _mean("generations", lambda x: f"{x:.0f}")),
    "answers": ("answers per run (per user), mean over runs", _answers),
    "training": ("share of the run's time spent training, mean over runs",
                 _mean("training_share", lambda x: f"{100 * x:.0f}%")),
    "agreement": ("u0 orders pairs as its surrogate, mean over runs of each run's median",
                  _mean("agreement", lambda x: f"{x:.2f}")),
    "spearman": ("Spearman(sigma, x at T/2), mean over runs of each run's median",
                 _mean("spearman", lambda x: f"{x:.2f}")),
    "collective": ("share of generations scored by the collective model, mean over runs",
                   _mean("collective_share", lambda x: f"{100 * x:.0f}%")),
}


def _cells(frame) -> dict[str, dict[float, Cell]]:
    """A sweep's frame as condition -> point -> measure -> its estimate."""
    column = frame.columns[0]
    found: dict[str, dict[float, Cell]] = {}
    for row in frame.to_dict("records"):
        found.setdefault(row["condition"], {}).setdefault(float(row[column]), {})[
            row["measure"]] = row
    return found


def crowd(params: Params) -> str:
    """``crowd axis=A profile=P values=V,... rows=R,... [conditions=C,...] [runs=N]``.

    Also ``set=K=V,...`` (the base profile's overrides), ``one=yes`` and ``results=DIR``;
    ``rows`` from :data:`ROWS`, a row without a value at any point left out.
    """
    from repro.api import sweep
    from repro.axes import AXES

    axis = params.text("axis")
    if axis not in AXES:
        raise ReproError(f"axis={axis} is not an axis (known: {', '.join(AXES)})")
    source, settings = params.profile(), params.text("set", None)
    config = configured(source, settings)
    rows = params.names("rows")
    if odd := [r for r in rows if r not in ROWS]:
        raise ReproError(f"rows: {odd[0]} is not a row (known: {', '.join(ROWS)})")
    line = AXES[axis]
    shown = params.names("conditions", list(line.conditions))
    values, runs, results = params.numbers("values"), params.whole("runs", 10), params.results()
    kept = {"runs": runs, "results": results, "root": results}
    cells = _cells(sweep(axis, values, profile=config, conditions=shown, **kept))
    heads = [line.text(v) for v in values]
    one = params.text("one", "no") == "yes"
    if one:
        single = _cells(sweep("cadence", [config.clients.cadence_s], profile=config,
                              conditions=["single"], **kept))["single"]
        heads.insert(0, "1 (single)")
    lines = [f"| {line.label}, profile `{config.name}` | " + " | ".join(heads) + " |",
             "|---|" + "---|" * len(heads)]
    for condition in shown:
        prefix = f"{condition}: " if len(shown) > 1 else ""
        for name in rows:
            label, made = ROWS[name]
            texts = [made(cells[condition][v]) for v in values]
            if one:
                texts.insert(0, made(next(iter(single.values()))))
            if any(t != "-" for t in texts):  # not a row the condition has none of
                lines.append(f"| {prefix}{label} | " + " | ".join(texts) + " |")
    return "\n".join(lines) + "\n"
