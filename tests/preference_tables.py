"""Preference tables for the model tests: ordered by a feature, or random."""

import numpy as np


def ordered_table(n, seed):
    """Random features and the complete table of the order given by feature 0."""
    features = np.random.default_rng(seed).uniform(size=(n, 6))
    v = features[:, 0]
    p = np.sign(v[:, None] - v[None, :]).astype(np.int8)
    return features, p


def random_table(n, rng):
    """Random features and a random complete antisymmetric table (often intransitive)."""
    upper = np.triu(rng.choice([-1, 1], size=(n, n)), 1)
    return rng.uniform(size=(n, 6)), (upper - upper.T).astype(np.int8)
