"""What the user models know about the population: how sigma and each model order it by x at T/2.

These numbers observe a run; the server logs them per generation and charges no virtual time
for them, so they change nothing in the run itself.

- :func:`spearman`: the rank correlation of sigma and x at T/2 over the population (a
  "rightmost" surrogate wants it near +1, a "leftmost" one near -1).
- :func:`pair_agreement`: the fraction of the population's pairs that a model orders as its
  user (a :class:`~repro.algo.surrogates.Criterion`) would. A model orders the pair (i, j) by
  the sign of ``Q[j, i] - Q[i, j]`` (both presentation orders, so the network's asymmetry does
  not decide); pairs of margin 0 (equal x for the paper's users), which a surrogate answers by
  presentation order, are left out.
"""

from __future__ import annotations

import math

import numpy as np


def _ranks(values: np.ndarray) -> np.ndarray:
    """Average ranks (ties share the mean of their positions), 0-based."""
    order = np.argsort(values, kind="stable")
    ranks = np.empty(len(values))
    ranks[order] = np.arange(len(values), dtype=np.float64)
    _, inverse, counts = np.unique(values, return_inverse=True, return_counts=True)
    sums = np.bincount(inverse, weights=ranks)
    return sums[inverse] / counts[inverse]


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's rank correlation of ``a`` and ``b``; NaN if either is constant."""
    ra, rb = _ranks(np.asarray(a, dtype=np.float64)), _ranks(np.asarray(b, dtype=np.float64))
    ra -= ra.mean()
    rb -= rb.mean()
    denominator = math.sqrt(float(ra @ ra) * float(rb @ rb))
    return float(ra @ rb) / denominator if denominator > 0 else math.nan


def pair_agreement(q: np.ndarray, margins: np.ndarray) -> float:
    """The fraction of pairs that the prediction table ``q`` orders as the user would.

    Args:
        q: (N, N), ``q[j, i]`` the predicted probability that j is preferred to i.
        margins: (N, N), ``margins[j, i]`` the user's margin of j over i
            (:meth:`repro.algo.surrogates.Criterion.margins`).

    Returns:
        The fraction in [0, 1] of pairs i < j of nonzero margin on which the model's order
        matches the user's; a model tie counts as a disagreement. NaN without such pairs.

    """
    j, i = np.triu_indices(len(margins), k=1)
    wants = np.sign(margins[j, i])
    says = np.sign(q[j, i] - q[i, j])
    asked = wants != 0
    if not asked.any():
        return math.nan
    return float(np.mean(says[asked] == wants[asked]))
