"""A run's summary: the one row every run stores, made here from its logs and read back here.

The contract between a run, the store and the statistics:

- :data:`SCHEMA`, its columns; :func:`check`, that a row holds values a run makes.
- :func:`make`, the row computed from a run's logs; the measures it is made of:
  :func:`success_readings` (whether the run won, under each of :data:`READINGS`),
  :func:`shared_pairs` (what users shown one pair answered) and :func:`longest_streak`.
- Summaries made before the :data:`LATER` columns existed: :func:`current` reads them with
  those columns null, :func:`older` tells them, :func:`without_later` makes a new one look so
  (to compare it with an older one stored).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pyarrow as pa

from repro.config import Config
from repro.errors import StoreError
from repro.experiment import CONDITIONS, Run

SIDES = ("left", "right", "none")  # where the first controller past the barrier line passed
READINGS = ("any_step", "each_generation", "final_each_generation")  # of a win

SCHEMA = pa.schema([
    ("profile", pa.string()),
    ("condition", pa.string()),
    ("cadence_s", pa.float64()),
    ("index", pa.int64()),
    ("success", pa.bool_()),
    ("success_any_step", pa.bool_()),
    ("success_each_generation", pa.bool_()),
    ("success_final_each_generation", pa.bool_()),
    ("generations", pa.int64()),
    ("generations_collective", pa.int64()),
    ("side", pa.string()),
    ("evaluations", pa.int64()),
    ("preferences", pa.int64()),
    ("shared_agree", pa.int64()),
    ("shared_disagree", pa.int64()),
    ("spearman_sigma_x_median", pa.float64()),
    ("agree_u0_median", pa.float64()),
    ("training_share", pa.float64()),
    ("ended_share", pa.float64()),
    ("longest_streak", pa.int64()),
])
NULLABLE = ("spearman_sigma_x_median", "agree_u0_median")  # null: no model in the whole run
# The last columns, for the cadence study: the share of the run's virtual time spent training
# models, the share of generations with a controller that ended past the line, and the most
# consecutive such generations. Summaries made before they existed lack them (see current).
LATER = ("training_share", "ended_share", "longest_streak")
_OLDER = pa.schema([f for f in SCHEMA if f.name not in LATER])


def check(row: Mapping[str, object]) -> None:
    """Raise ValueError unless a summary row (:data:`SCHEMA`) holds values a run makes.

    Args:
        row: one summary row as a mapping of column names to Python values.

    Raises:
        ValueError: a column other than :data:`NULLABLE` or :data:`LATER` is null, or the
            condition or side is not one of :data:`~repro.experiment.CONDITIONS` or
            :data:`SIDES`.
    """
    nulls = [key for key in SCHEMA.names if key not in NULLABLE + LATER and row.get(key) is None]
    if nulls:
        raise ValueError(f"summary has nulls in {nulls}")
    if row["condition"] not in CONDITIONS or row["side"] not in SIDES:
        raise ValueError(f"summary has condition {row['condition']!r}, side {row['side']!r}")


def make(config: Config, run: Run, tables: Mapping[str, pa.Table], *, side: str,
         training_share: float) -> pa.Table:
    """The summary of a run from its logs (generations, preferences).

    Args:
        config: the run's config (at its cadence).
        run: the run.
        tables: its logs.
        side: where its first controller past the barrier line passed (:data:`SIDES`).
        training_share: the share of its virtual time the server spent training models.
    """
    generations = tables["generations"]
    readings = success_readings(generations, window=config.run.success_window)
    ended = np.asarray(generations.column("ended_above")) > 0
    agree, disagree = shared_pairs(tables["preferences"])
    row = dict(profile=config.name, condition=run.condition, cadence_s=config.clients.cadence_s,
               index=run.index, success=readings[config.run.success_rule],
               **{f"success_{name}": won for name, won in readings.items()},
               generations=generations.num_rows,
               generations_collective=generations.column("rule").to_pylist().count("coll"),
               side=side, evaluations=int(np.sum(generations.column("evaluations"))),
               preferences=tables["preferences"].num_rows,
               shared_agree=agree, shared_disagree=disagree,
               spearman_sigma_x_median=_median(generations.column("spearman_sigma_x")),
               agree_u0_median=_median(generations.column("agree_u0")),
               training_share=training_share,
               ended_share=float(np.mean(ended)) if ended.size else 0.0,
               longest_streak=longest_streak(ended))
    check(row)
    return pa.Table.from_pylist([row], schema=SCHEMA)


def longest_streak(flags: np.ndarray) -> int:
    """The most consecutive True values in ``flags`` (e.g. generations past the line)."""
    flags = np.concatenate([[False], np.asarray(flags, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(flags.astype(np.int8)))
    return int(np.max(edges[1::2] - edges[::2])) if edges.size else 0


def success_readings(generations: pa.Table, *, window: int) -> dict[str, bool]:
    """Whether the run won, under each reading of a win over its last ``window`` generations.

    - ``any_step``: some controller reached y >= Yb at some step in some of those generations
      (the paper's sentence read loosely);
    - ``each_generation``: in each of them some controller reached y >= Yb at some step;
    - ``final_each_generation``: in each of them some controller ENDED its evaluation past
      Yb, the rule that counted the paper's Table 1 (the original's ``utils/success_calc.sh``).

    A run shorter than the window wins under none of the "each" readings.
    """
    above = np.asarray(generations.column("above_barrier"))[-window:] > 0
    ended = np.asarray(generations.column("ended_above"))[-window:] > 0
    full = above.size == window
    return {"any_step": bool(above.any()),
            "each_generation": bool(full and above.all()),
            "final_each_generation": bool(full and ended.all())}


def shared_pairs(preferences: pa.Table) -> tuple[int, int]:
    """How many pairs shown to several users they answered alike, and how many differently.

    The original's ``utils/alliedness_checker.py`` counted these to drop runs whose users were
    not what their condition says (allied users who disagree, opposing users who agree).
    """
    winners: dict[tuple[int, int], dict[int, int]] = {}
    for user, a, b, winner in zip(*(preferences.column(c).to_pylist() for c in
                                    ("user", "new_id", "against_id", "winner_id")), strict=True):
        winners.setdefault((min(a, b), max(a, b)), {})[user] = winner
    both = [w for w in winners.values() if len(w) >= 2]
    agree = sum(len(set(w.values())) == 1 for w in both)
    return agree, len(both) - agree


def _median(values: pa.ChunkedArray) -> float | None:
    """The median of a column's values that are not null, None if there are none."""
    present = values.drop_null().to_numpy()
    return float(np.median(present)) if present.size else None


def current(file: Path, table: pa.Table) -> pa.Table:
    """A summary table read from ``file`` in :data:`SCHEMA`: an older one's :data:`LATER` null.

    Raises:
        StoreError: it is in neither schema, or has other than one row.
    """
    schema = table.schema.remove_metadata()
    if table.num_rows != 1 or not (schema.equals(SCHEMA) or schema.equals(_OLDER)):
        raise StoreError(f"{file} does not hold one summary row")
    for name in LATER:
        if name not in schema.names:
            field = SCHEMA.field(name)
            table = table.append_column(field, pa.nulls(1, field.type))
    return table


def without_later(summary: pa.Table) -> pa.Table:
    """A summary table as one made before its :data:`LATER` columns existed (them null)."""
    for name in LATER:
        k = summary.schema.get_field_index(name)
        summary = summary.set_column(k, summary.schema.field(k), pa.nulls(1, summary.field(k).type))
    return summary


def older(row: Mapping[str, object]) -> bool:
    """Whether a summary row was made before its :data:`LATER` columns existed."""
    return all(row[name] is None for name in LATER)
