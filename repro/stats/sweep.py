"""A sweep: what each measure of a run does along one axis (:mod:`repro.axes`).

The cadence sweep (what answering faster or slower does) reads every ``cadence=<s>``
directory under ``<root>/<profile>/`` (or the ones asked for); a sweep along another axis
reads each point's profile (``<profile>-<axis>-<value>``) at the base cadence. Both read the
summaries saved under a results root if one is given, and write:

- ``sweep.md``: per condition, each measure of :data:`repro.stats.measures.MEASURES` at each
  point (mean and 95% interval), then each measure's trend along the axis (against log2 of
  the value for the cadence, the crowd's size and beta; against the value otherwise);
- ``sweep.csv``: the same estimates, one row per point, condition and measure;
- ``trend.csv``: the trends, one row per measure and condition;
- ``sweep.png``: one panel per measure along the axis, one line per condition, the paper's
  value marked.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path

from repro.axes import AXES, Axis
from repro.config import ClientConfig, Config
from repro.experiment import CONDITIONS, USERS, Cell, format_cadence, users
from repro.files import write_atomic_all
from repro.layout import cadences
from repro.names import SWEEP_FILES
from repro.results_tree import load_summaries
from repro.stats.measures import MEASURES, Estimate, Measure, Trend, estimate, trend
from repro.stats.plots import figure, png_bytes
from repro.stats.table1 import fmt
from repro.store import StoreError

COLUMNS = ("condition", "measure", "n", "runs", "mean", "low", "high")  # after the axis'
TREND_COLUMNS = ("measure", "condition", "n", "slope_per_doubling", "low", "high", "p")

Rows = dict[float, dict[str, list[dict]]]  # summary rows by point (the axis' value), then condition
Points = dict[float, tuple[Cell, ClientConfig | None]]  # by the axis' value: each point's
# cell (profile and cadence) and clients (who its users are; None, the paper's)


def _number(value: float) -> str:
    """A table's number: 3 significant digits, at most 3 decimals."""
    return fmt(value, ".3g") if abs(value) >= 1e-3 or value == 0 else format(value, ".1e")


def _estimate_text(c: Estimate) -> str:
    if c.n == 0:
        return "-"
    text = _number(c.mean)
    if not math.isnan(c.low):
        text += f" [{_number(c.low)}, {_number(c.high)}]"
    return text + (f" (n={c.n})" if c.n < c.runs else "")


def _trend_text(t: Trend) -> str:
    if math.isnan(t.slope):
        return "-"
    if math.isnan(t.p):
        return f"{_number(t.slope)} (every run on the line: no test)"
    return f"{_number(t.slope)} [{_number(t.low)}, {_number(t.high)}], p = {t.p:.2g}"


def _plot(rows: Rows, estimates: dict, *, axis: Axis, title: str) -> bytes:
    """One panel per measure along the axis, one line per condition: a PNG."""
    xs = list(rows)
    conditions = [c for c in CONDITIONS if any(c in rows[x] for x in xs)]
    marked = axis.paper is not None and xs[0] <= axis.paper <= xs[-1]
    spread = 0.04 * (xs[-1] - xs[0] if len(xs) > 1 else 1.0)  # side by side, not on top
    ncols = 4
    nrows = math.ceil(len(MEASURES) / ncols)
    with figure(width=4.0 * ncols, height=3.2 * nrows, ncols=ncols, nrows=nrows) as (fig, axes):
        for ax, measure in zip(axes, MEASURES, strict=False):
            drawn = False
            for k, condition in enumerate(conditions):
                points = [(x * 2 ** (0.04 * (k - 1)) if axis.log else x + spread * (k - 1),
                           estimates[x, condition, measure.name])
                          for x in xs if (x, condition, measure.name) in estimates]
                points = [(x, c) for x, c in points if c.n]
                if not points:
                    continue
                drawn = True
                means = [c.mean for _, c in points]
                err = [[0.0 if math.isnan(c.low) else max(0.0, c.mean - c.low) for _, c in points],
                       [0.0 if math.isnan(c.high) else max(0.0, c.high - c.mean)
                        for _, c in points]]
                ax.errorbar([x for x, _ in points], means, yerr=err, marker="o", capsize=3,
                            label=condition, color=f"C{CONDITIONS.index(condition)}")
            if not drawn:
                ax.text(0.5, 0.5, "no run has it", transform=ax.transAxes, ha="center",
                        color="0.5")
            if marked:
                ax.axvline(axis.paper, color="0.6", linestyle=":", zorder=0)
            if axis.log:
                ax.set_xscale("log")
            ax.set_xticks(xs, [axis.text(x) for x in xs])
            ax.minorticks_off()
            ax.set_xlabel(axis.xlabel(marked=marked))
            ax.set_title(measure.label, fontsize=10)
        for ax in axes[len(MEASURES):]:
            ax.set_axis_off()
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside upper right", ncols=len(labels),
                   title="condition (95% intervals)")
        fig.suptitle(title)
        return png_bytes(fig)


def _read(root: str | Path, *, line: Axis, points: Points, results: str | Path | None,
          runs: int | None, shown: list[str]) -> Rows:
    """Each point's summary rows by condition shown: the runs of :meth:`Axis.condition_at`."""
    rows: Rows = {}
    for value, (point, clients) in points.items():
        read = line.conditions_at(value, shown)
        summaries = [{**row, "users": len(USERS[row["condition"]] if clients is None else
                                          users(row["condition"], clients))}
                     for row in load_summaries(root, point, results=results, runs=runs)
                     if row["condition"] in read]
        if not summaries:
            which = "" if read == shown else f"{' and '.join(read)} "
            raise StoreError(f"no complete {which}runs of profile {point.profile!r} at cadence "
                             f"{format_cadence(point.cadence_s)} s under {root}"
                             + (f" or {results}" if results is not None else ""))
        found = {c: [r for r in summaries if r["condition"] == line.condition_at(value, c)]
                 for c in shown}
        rows[value] = {c: per for c, per in found.items() if per}
    return rows


def _markdown(profile: str, axis: Axis, rows: Rows, estimates: dict, trends: dict) -> str:
    lines = [f"# {axis.title(profile)}", "",
             "Each cell: the mean over the runs, its 95% interval (Wilson's for a win rate, "
             "Student's t otherwise), and n where fewer runs than all have the measure.", ""]
    if any(axis.is_single(x) for x in rows):
        lines += [f"At {axis.at(axis.single_at)} a crowd of one is the single condition: each "
                  f"condition's column there holds the single runs of profile `{profile}`.", ""]
    conditions = [c for c in CONDITIONS if any(c in per for per in rows.values())]
    for condition in conditions:
        lines += [f"## {condition}", "", "| measure | "
                  + " | ".join(f"{axis.text(x)}{axis.unit}" for x in rows) + " |",
                  "|---|" + "---|" * len(rows)]
        for measure in MEASURES:
            texts = [_estimate_text(estimates[x, condition, measure.name])
                     if (x, condition, measure.name) in estimates else "-" for x in rows]
            if all(t == "-" for t in texts):
                continue
            lines.append(f"| {_label(measure)} | " + " | ".join(texts) + " |")
        lines += ["| runs | " + " | ".join(str(len(rows[x].get(condition, ()))) for x in rows)
                  + " |", ""]
    if len(rows) < 2:
        return "\n".join([*lines, f"One {axis.noun}: no trend to test.", ""])
    table = []
    for measure in MEASURES:
        texts = [_trend_text(trends[measure.name, c]) for c in conditions]
        if not all(t == "-" for t in texts):
            table.append(f"| {_label(measure)} | " + " | ".join(texts) + " |")
    if not table:
        return "\n".join([*lines, f"Too few runs for a trend: it needs two {axis.noun}s with two "
                                   "runs or more.", ""])
    per, on = ((f"doubling of the {axis.name}", f"log2({axis.name})") if axis.log
               else (f"unit of {axis.name}", axis.name))
    lines += [f"## Trend: change per {per}", "",
              f"Least squares on {on} over the runs, HC3 standard errors, Student's t "
              "(`repro.stats.measures`): slope [95% interval], two-sided p.", "",
              "| measure | " + " | ".join(conditions) + " |", "|---|" + "---|" * len(conditions),
              *table]
    return "\n".join([*lines, ""])


def _label(measure: Measure) -> str:
    return measure.label.replace("\n", " ")


def write_sweep(root: str | Path, *, profile: str, values: Sequence[float] | None = None,
                axis: str = "cadence", config: Config | None = None,
                out_dir: str | Path | None = None, results: str | Path | None = None,
                runs: int | None = None, conditions: Sequence[str] = CONDITIONS) -> str:
    """Write ``sweep.md``, ``sweep.csv``, ``trend.csv`` and ``sweep.png`` along an axis.

    Args:
        root: the runs root (e.g. ``runs``).
        profile: the (base) profile's name.
        values: the points to include; for the cadence by default every ``cadence=<s>``
            directory under the runs root and the results root.
        axis: what is swept (:data:`repro.axes.AXES`).
        config: the base profile's config: needed for any axis but the cadence, to name each
            point's profile.
        out_dir: where to write; by default the axis' place under the runs root
            (:meth:`repro.axes.Axis.sweep_dir`).
        results: also the summaries saved under this results root (a run in both counts once).
        runs: only run indices ``0 .. runs - 1`` at each point (all by default).
        conditions: the conditions shown, in paper order.

    Returns:
        The Markdown text of ``sweep.md``.

    Raises:
        StoreError: a point has no runs, or a run is corrupt, foreign or of another config.
        ValueError: an axis other than the cadence without ``config`` or ``values``.

    """
    line, rows, estimates, trends = _gathered(root, profile=profile, values=values, axis=axis,
                                              config=config, results=results, runs=runs,
                                              conditions=conditions)
    text = _markdown(profile, line, rows, estimates, trends)
    title = line.figure_title(profile)
    files = dict(zip(SWEEP_FILES, (  # all made before any is written
        text, _sweep_csv(line, estimates), _trend_csv(line, trends),
        _plot(rows, estimates, axis=line, title=title)), strict=True))
    out = Path(out_dir) if out_dir is not None else line.sweep_dir(root, profile)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic_all({out / name: data for name, data in files.items()})
    return text


def sweep_markdown(root: str | Path, *, profile: str, values: Sequence[float] | None = None,
                   axis: str = "cadence", config: Config | None = None,
                   results: str | Path | None = None, runs: int | None = None,
                   conditions: Sequence[str] = CONDITIONS) -> str:
    """The text of ``sweep.md``, unwritten (no figure made): the same :func:`write_sweep` writes.

    Args and raises as :func:`write_sweep`.
    """
    line, rows, estimates, trends = _gathered(root, profile=profile, values=values, axis=axis,
                                              config=config, results=results, runs=runs,
                                              conditions=conditions)
    return _markdown(profile, line, rows, estimates, trends)


def sweep_csv(root: str | Path, *, profile: str, values: Sequence[float] | None = None,
              axis: str = "cadence", config: Config | None = None,
              results: str | Path | None = None, runs: int | None = None,
              conditions: Sequence[str] = CONDITIONS) -> tuple[str, str]:
    """The texts of ``sweep.csv`` and ``trend.csv``, unwritten: the same :func:`write_sweep` writes.

    Args and raises as :func:`write_sweep`.
    """
    line, _, estimates, trends = _gathered(root, profile=profile, values=values, axis=axis,
                                           config=config, results=results, runs=runs,
                                           conditions=conditions)
    return _sweep_csv(line, estimates), _trend_csv(line, trends)


def _gathered(root: str | Path, *, profile: str, values: Sequence[float] | None, axis: str,
              config: Config | None, results: str | Path | None, runs: int | None,
              conditions: Sequence[str]) -> tuple[Axis, Rows, dict, dict]:
    """The axis, the summary rows of each point, and each measure's estimates and trends."""
    line = AXES[axis]
    if line.of_runs and values is None:
        found = {*cadences(root, profile=profile)}
        found |= {*cadences(results, profile=profile)} if results is not None else set()
        values = sorted(found)
        if not values:
            raise StoreError(f"no cadence directories under {Path(root) / profile}")
    if not line.of_runs and (config is None or not values):
        raise ValueError(f"a sweep of {axis} needs the base config and its values")
    values = sorted(values)
    if line.of_runs:
        clients = None if config is None else config.clients
        points = {v: (Cell(profile, v), clients) for v in values}
    else:
        made = {v: line.point(config, v) for v in values}  # each point's config, made once
        points = {v: (Cell.of(c), c.clients) for v, c in made.items()}
    shown = [c for c in CONDITIONS if c in conditions]
    rows = _read(root, line=line, points=points, results=results, runs=runs, shown=shown)
    estimates = {(x, c, m.name): estimate(m, found) for x, per in rows.items()
                 for c, found in per.items() for m in MEASURES}
    trends = {(m.name, c): trend(m, {x: per.get(c, []) for x, per in rows.items()},
                                 log=line.log)
              for m in MEASURES for c in shown}
    return line, rows, estimates, trends


def _sweep_csv(line: Axis, estimates: dict) -> str:
    """``sweep.csv``: the axis' column, then :data:`COLUMNS`, by point, condition, measure."""
    return _csv((line.column, *COLUMNS), (
        [line.text(x), c, m, fmt(v.n), fmt(v.runs), fmt(v.mean, ".6g"),
         fmt(v.low, ".6g"), fmt(v.high, ".6g")] for (x, c, m), v in estimates.items()))


def _trend_csv(line: Axis, trends: dict) -> str:
    """``trend.csv``: :data:`TREND_COLUMNS` (per unit for a linear axis), a row per trend."""
    return _csv(trend_columns(line), (
        [m, c, fmt(t.n), fmt(t.slope, ".6g"), fmt(t.low, ".6g"), fmt(t.high, ".6g"),
         fmt(t.p, ".6g")] for (m, c), t in trends.items()))


def trend_columns(line: Axis) -> tuple[str, ...]:
    """The columns of ``trend.csv`` along ``line``: the slope per doubling, or per unit."""
    return TREND_COLUMNS if line.log else (*TREND_COLUMNS[:3], "slope_per_unit",
                                           *TREND_COLUMNS[4:])


def _csv(header: Sequence[str], rows) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()
