"""The paper's significance tests: one-tailed pooled Z-tests, Student's t-tests, Wilson intervals.

Each test returns ``(statistic, p)`` as floats; where the data cannot give one (no runs, no
spread) both are NaN rather than an exception, so a partial Table 1 can still be written.
scipy and statsmodels are imported at first use (about 3 s), as in every module of the
statistics: importing them (the command line, the test suite's collection) stays quick.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Iterator, Sequence

import numpy as np

NAN = (math.nan, math.nan)


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Silence the libraries' warnings on degenerate data; they then return NaN."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        yield


def ztest_larger(wins_a: int, n_a: int, wins_b: int, n_b: int) -> tuple[float, float]:
    """Test one-tailed that a's success rate is larger than b's (pooled two-proportion Z-test).

    Args:
        wins_a: successes of a.
        n_a: trials of a.
        wins_b: successes of b.
        n_b: trials of b.

    Returns:
        ``(z, p)`` from ``statsmodels.stats.proportion.proportions_ztest`` with
        ``alternative='larger'`` (variance from the pooled proportion).

    """
    from statsmodels.stats.proportion import proportions_ztest

    if n_a == 0 or n_b == 0:
        return NAN
    with _quiet():
        z, p = proportions_ztest([wins_a, wins_b], [n_a, n_b], alternative="larger")
    return float(z), float(p)


def ttest(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """Compare two means with the standard (Student's, equal-variance) two-tailed t-test.

    Returns:
        ``(t, p)`` from ``scipy.stats.ttest_ind(a, b, equal_var=True)``.

    """
    from scipy import stats

    with _quiet():
        result = stats.ttest_ind(a, b, equal_var=True, alternative="two-sided")
    return float(result.statistic), float(result.pvalue)


def ttest_from_stats(*, mean_a: float, std_a: float, n_a: int, mean_b: float, std_b: float,
                     n_b: int) -> tuple[float, float]:
    """Run :func:`ttest` from means, sample standard deviations and sizes (as the paper gives).

    Returns:
        ``(t, p)`` from ``scipy.stats.ttest_ind_from_stats(..., equal_var=True)``.

    """
    from scipy import stats

    with _quiet():
        result = stats.ttest_ind_from_stats(mean_a, std_a, n_a, mean_b, std_b, n_b,
                                            equal_var=True, alternative="two-sided")
    return float(result.statistic), float(result.pvalue)


def wilson(wins: int, n: int) -> tuple[float, float]:
    """Return the Wilson score 95% interval of a success rate (NaN for no trials).

    For 0 (or n) wins the lower (upper) bound is exactly 0 (1): statsmodels' floating-point
    bound lands a hair to either side of it (e.g. -1e-17 or 1e-17 for 0 of 7).
    """
    from statsmodels.stats.proportion import proportion_confint

    if n == 0:
        return NAN
    low, high = proportion_confint(wins, n, alpha=0.05, method="wilson")
    return (0.0 if wins == 0 else float(low)), (1.0 if wins == n else float(high))


def t_interval(values: Sequence[float]) -> tuple[float, float]:
    """Return Student's t 95% interval of a mean (of at least two values that differ)."""
    from statsmodels.stats.weightstats import DescrStatsW

    low, high = DescrStatsW(np.asarray(values, dtype=float)).tconfint_mean(alpha=0.05)
    return float(low), float(high)
