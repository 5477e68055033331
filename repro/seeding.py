"""A run's random numbers: named, independent generators from its seed (:meth:`Run.seed`).

No module keeps global random state: every draw of a run comes from one of these streams, so a
run is a pure function of its config and its :class:`repro.experiment.Run`.
"""

from __future__ import annotations

import numpy as np

STREAMS = ("evolution", "models")


def streams(seed: np.random.SeedSequence) -> dict[str, np.random.Generator]:
    """Independent named Generators derived from a run's SeedSequence (calling twice: the same)."""
    return {
        name: np.random.Generator(np.random.PCG64(
            np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, i))))
        for i, name in enumerate(STREAMS)
    }
