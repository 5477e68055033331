"""Per-condition aggregates of run summaries: wins, rate with its interval, generations, sides."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from repro.experiment import CONDITIONS, order
from repro.stats.significance import wilson
from repro.store import StoreError
from repro.summary import READINGS, SIDES, check


@dataclass(frozen=True)
class ConditionStats:
    """What Table 1 reports about one condition's runs.

    Attributes:
        condition: single, allied or opposing.
        runs: number of runs.
        wins: successful runs under the profile's success rule (the summaries' ``success``).
        ci: Wilson 95% interval of the success rate (NaN without runs).
        wins_by_reading: successful runs under each reading of a win
            (:data:`repro.summary.READINGS`).
        dropped: runs the original's alliedness filter would drop (allied or single users
            who disagreed on a pair both saw; opposing users who agreed on one).
        spearman_median: median over runs of each run's median Spearman(sigma, x at T/2).
        agree_median: median over runs of each run's median agreement of model u0 with its
            surrogate on the population's pairs.
        generations: generations of each run, by run index.
        generations_collective: total generations scored by the collective model.
        sides: successful runs by the side the first controller past the barrier went.

    """

    condition: str
    runs: int
    wins: int
    ci: tuple[float, float]
    generations: tuple[int, ...]
    generations_collective: int
    sides: dict[str, int]
    wins_by_reading: dict[str, int]
    dropped: int
    spearman_median: float
    agree_median: float

    @property
    def rate(self) -> float:
        """Return the success rate (NaN without runs)."""
        return self.wins / self.runs if self.runs else math.nan

    @property
    def generations_total(self) -> int:
        """Return the total generations over all runs."""
        return sum(self.generations)

    @property
    def generations_mean(self) -> float:
        """Return the mean generations per run (NaN without runs)."""
        return float(np.mean(self.generations)) if self.runs else math.nan

    @property
    def generations_std(self) -> float:
        """Return the sample standard deviation (ddof=1) of generations per run."""
        return float(np.std(self.generations, ddof=1)) if self.runs > 1 else math.nan

    @property
    def collective_share(self) -> float:
        """Return the share of all generations scored by the collective model."""
        total = self.generations_total
        return self.generations_collective / total if total else math.nan


def aggregate(summaries: Iterable[dict]) -> dict[str, ConditionStats]:
    """Aggregate summary rows (``repro.summary.SCHEMA``) per condition, in paper order.

    Args:
        summaries: summary rows; only their condition, index, success, generations,
            generations_collective and side are used. Rows are ordered by index first, so the
            result does not depend on the order in which runs were produced.

    Returns:
        One :class:`ConditionStats` per condition of :data:`repro.experiment.CONDITIONS`.

    Raises:
        StoreError: a row does not hold values a run makes (:func:`repro.summary.check`).

    """
    summaries = list(summaries)
    for row in summaries:
        try:
            check(row)
        except ValueError as err:
            raise StoreError(f"run {row.get('index')} of {row.get('profile')!r}: {err}") from None
    rows = sorted(summaries, key=lambda r: order(r["condition"], r["index"]))
    result = {}
    for condition in CONDITIONS:
        mine = [r for r in rows if r["condition"] == condition]
        wins = [r for r in mine if r["success"]]
        against = "shared_agree" if condition == "opposing" else "shared_disagree"
        result[condition] = ConditionStats(
            condition=condition, runs=len(mine), wins=len(wins), ci=wilson(len(wins), len(mine)),
            generations=tuple(r["generations"] for r in mine),
            generations_collective=sum(r["generations_collective"] for r in mine),
            sides={side: sum(r["side"] == side for r in wins) for side in SIDES},
            wins_by_reading={k: sum(bool(r[f"success_{k}"]) for r in mine) for k in READINGS},
            dropped=sum(r[against] > 0 for r in mine),
            spearman_median=_median(r["spearman_sigma_x_median"] for r in mine),
            agree_median=_median(r["agree_u0_median"] for r in mine))
    return result


def _median(values: Iterable[float | None]) -> float:
    """The median of the values that are not None; NaN if there are none."""
    present = [v for v in values if v is not None]
    return float(np.median(present)) if present else math.nan
