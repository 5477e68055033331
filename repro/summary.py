"""A run's summary: the one row every run stores, made here from its logs and read back here.

The contract between a run, the store and the statistics:

- :data:`SCHEMA`, its columns; :func:`check`, that a row holds values a run makes.
- :func:`make`, the row computed from a run's logs; the measures it is made of:
  :func:`success_readings` (whether the run won, under each of :data:`READINGS`),
  :func:`shared_pairs` (what users shown one pair answered) and :func:`longest_streak`.
- :data:`COLUMNS`, declared once, each with the version it came in (:mod:`repro.versions`),
  and :data:`MIGRATIONS`, how a summary of the version before reads in each later one: a
  summary stored before a column existed is read by its migration (:func:`current`), never
  rewritten; :func:`older` tells such a row, :func:`missing` names what it lacks and
  :func:`like` takes a new summary to its version (to compare the two).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pyarrow as pa

from repro.config import Config
from repro.errors import StoreError
from repro.experiment import CONDITIONS, Run
from repro.versions import Column, Versions, unknown

SIDES = ("left", "right", "none")  # where the first controller past the barrier line passed
READINGS = ("any_step", "each_generation", "final_each_generation")  # of a win

COLUMNS = (  # in stored order; a new column: one line here, with its version, and a migration
    Column("profile", pa.string()),
    Column("condition", pa.string()),
    Column("cadence_s", pa.float64()),
    Column("index", pa.int64()),
    Column("success", pa.bool_()),
    Column("success_any_step", pa.bool_()),
    Column("success_each_generation", pa.bool_()),
    Column("success_final_each_generation", pa.bool_()),
    Column("generations", pa.int64()),
    Column("generations_collective", pa.int64()),
    Column("side", pa.string()),
    Column("evaluations", pa.int64()),
    Column("preferences", pa.int64()),
    Column("shared_agree", pa.int64()),
    Column("shared_disagree", pa.int64()),
    Column("spearman_sigma_x_median", pa.float64(), nullable=True),  # null: no model in the run
    Column("agree_u0_median", pa.float64(), nullable=True),
    # For the cadence study: the share of the run's virtual time spent training models, the
    # share of generations with a controller that ended past the line, and the most
    # consecutive such generations.
    Column("training_share", pa.float64(), since=2),
    Column("ended_share", pa.float64(), since=2),
    Column("longest_streak", pa.int64(), since=2),
)
MIGRATIONS = {2: unknown}  # each version's migration from the one before
VERSIONS = Versions(COLUMNS, MIGRATIONS)
SCHEMA = VERSIONS.schema()


def check(row: Mapping[str, object]) -> None:
    """Raise ValueError unless a summary row (:data:`SCHEMA`) holds values a run makes.

    Args:
        row: one summary row as a mapping of column names to Python values.

    Raises:
        ValueError: a column the row's version holds and a run always fills is null, or the
            condition or side is not one of :data:`~repro.experiment.CONDITIONS` or
            :data:`SIDES`.
    """
    version = VERSIONS.version_of(row)
    nulls = [c.name for c in COLUMNS
             if c.since <= version and not c.nullable and row.get(c.name) is None]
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
    """A summary table read from ``file`` in :data:`SCHEMA`, an older one through its migrations.

    Raises:
        StoreError: its columns are no version's, or it has other than one row.
    """
    version = VERSIONS.stored_version(table.schema)
    if table.num_rows != 1 or version is None:
        raise StoreError(f"{file} does not hold one summary row")
    return VERSIONS.migrate(table, version)


def older(row: Mapping[str, object]) -> bool:
    """Whether a summary row was made before the newest version's columns existed."""
    return VERSIONS.version_of(row) < VERSIONS.version


def missing(row: Mapping[str, object]) -> tuple[str, ...]:
    """The columns a summary row's version lacks (read null)."""
    return VERSIONS.added(VERSIONS.version_of(row))


def like(summary: pa.Table, row: Mapping[str, object]) -> pa.Table:
    """A new summary table as one of stored ``row``'s version reads: what to compare it with."""
    return VERSIONS.like(summary, row)
