"""Statistics of finished runs: the paper's tests, Table 1 and the cadence sweep.

- :mod:`significance`: one-tailed pooled Z-tests, Student's t-tests, Wilson intervals.
- :mod:`conditions`: per-condition aggregates of run summaries.
- :mod:`table1`: the paper's Table 1 and its p-values, ours beside the paper's.
- :mod:`measures`: what a run did, as numbers with intervals, and their trend over cadences.
- :mod:`sweep`: every measure against the clients' cadence (tables, trends, a figure).
- :mod:`plots`: deterministic figure helpers.
- :mod:`figure5`: the paper's Figure 5 for one run.
- :mod:`topview`: robots' paths seen from above (given behaviours).
- :mod:`persistence`: how long runs keep a controller past the barrier line.
- :mod:`paired`: two results roots compared seed by seed.

Everything here reads only what :mod:`repro.store` wrote.
"""

from repro.stats.conditions import ConditionStats, aggregate
from repro.stats.significance import ttest, ttest_from_stats, wilson, ztest_larger
from repro.stats.sweep import write_sweep
from repro.stats.table1 import write_table1

__all__ = ["ConditionStats", "aggregate", "ttest", "ttest_from_stats", "wilson",
           "write_sweep", "write_table1", "ztest_larger"]
