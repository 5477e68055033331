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

Everything here reads only what :mod:`repro.store` wrote. The names below are imported from
their modules at first use (scipy and statsmodels take seconds to import).
"""

import importlib

_WHERE = {"ConditionStats": "conditions", "aggregate": "conditions", "ttest": "significance",
          "ttest_from_stats": "significance", "wilson": "significance",
          "ztest_larger": "significance", "write_sweep": "sweep", "write_table1": "table1"}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> object:
    """Each name from its module at first use: importing ``repro.stats`` imports no study."""
    if name not in _WHERE:
        raise AttributeError(f"module 'repro.stats' has no attribute {name!r}")
    return getattr(importlib.import_module(f"repro.stats.{_WHERE[name]}"), name)
