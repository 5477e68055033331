"""What a run's summary says it did, as numbers to compare across cadences, with a trend test.

Each :class:`Measure` reads one number from a run's summary row (or nothing: a summary made
before its column existed, a run without a model, a collective share of a single user). Over
the runs of one cadence and condition an :class:`Estimate` gives its mean and 95% interval: Wilson's
for a win (a proportion), Student's t for the rest. Across cadences :func:`trend` fits the
measure to log2 of the cadence by least squares with HC3 standard errors (``statsmodels``):
the slope is the change per doubling of the cadence, one scale for every measure, wins
included (a linear probability model); HC3 because the runs' spread itself changes with the
cadence (a run that answers every 15 s answers more, and more variably, than one at 240 s);
its p-value and interval from Student's t, not the normal, since a point has about 10 runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from repro.experiment import USERS
from repro.stats.significance import t_interval, wilson
from repro.summary import READINGS

Row = Mapping[str, object]


@dataclass(frozen=True)
class Measure:
    """One number per run, read from its summary row.

    Attributes:
        name: its column name in ``sweep.csv``.
        label: what a reader sees (a panel's title, a table's header).
        read: the run's value, or None where the run has none.
        binary: a win (0 or 1): its interval is Wilson's.
        bounds: the values it can take; an interval is cut to them.
    """

    name: str
    label: str
    read: Callable[[Row], float | None]
    binary: bool = False
    bounds: tuple[float, float] = (0.0, math.inf)


def _column(name: str) -> Callable[[Row], float | None]:
    return lambda row: None if row[name] is None else float(row[name])


def _win(reading: str) -> Callable[[Row], float | None]:
    return lambda row: float(row[f"success_{reading}"])


def _collective_share(row: Row) -> float | None:
    if len(USERS[row["condition"]]) < 2 or not row["generations"]:
        return None
    return row["generations_collective"] / row["generations"]


MEASURES = (
    Measure("answers", "answers per run", _column("preferences")),
    Measure("answers_per_user", "answers per user",
            lambda row: row["preferences"] / row.get("users", len(USERS[row["condition"]]))),
    Measure("generations", "generations per run", _column("generations")),
    Measure("training_share", "share of the run's time spent training", _column("training_share"),
            bounds=(0.0, 1.0)),
    Measure("agreement", "model u0 agrees with its surrogate\n(median over the run)",
            _column("agree_u0_median"), bounds=(0.0, 1.0)),
    Measure("spearman", "Spearman(sigma, x at T/2)\n(median over the run)",
            _column("spearman_sigma_x_median"), bounds=(-1.0, 1.0)),
    Measure("ended_share", "share of generations with a controller\nthat ended past the line",
            _column("ended_share"), bounds=(0.0, 1.0)),
    Measure("longest_streak", "longest streak past the line\n(generations)",
            _column("longest_streak")),
    *(Measure(f"win_{reading}", f"win rate, {reading.replace('_', ' ')}", _win(reading),
              binary=True) for reading in READINGS),
    Measure("collective_share", "share of generations scored\nby the collective model",
            _collective_share, bounds=(0.0, 1.0)),
)


@dataclass(frozen=True)
class Estimate:
    """A measure over the runs of one cadence and condition.

    Attributes:
        n: runs that have a value.
        runs: runs in all.
        mean: the mean of their values (NaN without any).
        low, high: its 95% interval, within the measure's bounds (NaN where it has none:
            fewer than two values).
    """

    n: int
    runs: int
    mean: float
    low: float
    high: float


def estimate(measure: Measure, rows: Sequence[Row]) -> Estimate:
    """``measure`` over ``rows``: its mean and 95% interval."""
    values = np.array([v for v in map(measure.read, rows) if v is not None], dtype=float)
    n = int(values.size)
    if n == 0:
        return Estimate(0, len(rows), math.nan, math.nan, math.nan)
    if measure.binary:
        low, high = wilson(int(values.sum()), n)
    elif n < 2:
        low = high = math.nan
    elif np.ptp(values) == 0:
        low = high = float(values[0])
    else:
        low, high = t_interval(values)
    low, high = max(low, measure.bounds[0]), min(high, measure.bounds[1])
    return Estimate(n, len(rows), float(values.mean()), float(low), float(high))


@dataclass(frozen=True)
class Trend:
    """A measure's least-squares slope on log2(cadence), with HC3 errors.

    Attributes:
        n: runs fitted.
        slope: change per doubling of the cadence (NaN: fewer than two cadences with two
            values or more; a cadence with one value has leverage 1, where HC3 divides by 0,
            so it is left out of the fit).
        low, high: its 95% interval.
        p: two-sided p-value of slope 0, from Student's t with n - 2 degrees of freedom (NaN
            where the values lie on a line, e.g. are all equal: nothing to test).
    """

    n: int
    slope: float
    low: float
    high: float
    p: float


def trend(measure: Measure, by_point: Mapping[float, Sequence[Row]], *,
          log: bool = True) -> Trend:
    """Fit ``measure`` over the runs of each point to log2 of its value (``log``) or the value."""
    import statsmodels.api as sm

    xs, ys = [], []
    for value, rows in by_point.items():
        values = [v for v in map(measure.read, rows) if v is not None]
        if len(values) >= 2:
            xs += [math.log2(value) if log else float(value)] * len(values)
            ys += values
    y = np.array(ys, dtype=float)
    if len(set(xs)) < 2 or y.size < 3:
        return Trend(y.size, math.nan, math.nan, math.nan, math.nan)
    fit = sm.OLS(y, sm.add_constant(np.array(xs))).fit(cov_type="HC3", use_t=True)
    scale = max(1.0, float(np.abs(y).max()))
    if np.ptp(fit.resid) < 1e-12 * scale:  # on a line: no spread
        slope = float(fit.params[1])
        slope = 0.0 if abs(slope) < 1e-12 * scale else slope  # all equal: 0, not 3.6e-16
        return Trend(y.size, slope, slope, slope, math.nan)
    low, high = fit.conf_int(alpha=0.05)[1]
    slope = float(fit.params[1])
    if abs(slope) < 1e-9 * (high - low):  # rounding's residue of no slope (1e-16): say 0
        slope = 0.0
    return Trend(y.size, slope, float(low), float(high), float(fit.pvalues[1]))
