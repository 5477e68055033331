"""A run's random numbers: named, independent generators from its seed (:meth:`Run.seed_sequence`).

No module keeps global random state: every draw of a run comes from one of these streams, so a
run is a pure function of its config and its :class:`repro.experiment.Run`.
"""

from __future__ import annotations

import numpy as np

STREAMS = ("evolution", "models")
USER_STREAMS = ("teacher", "timing")  # one of each per user, after the run's own streams


def streams(seed: np.random.SeedSequence) -> dict[str, np.random.Generator]:
    """Independent named Generators derived from a run's SeedSequence (calling twice: the same)."""
    return {
        name: np.random.Generator(np.random.PCG64(
            np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, i))))
        for i, name in enumerate(STREAMS)
    }


def user_streams(seed: np.random.SeedSequence, user: int) -> dict[str, np.random.Generator]:
    """User ``user``'s own named Generators (her teacher's draws, her answers' timing).

    Keyed after :data:`STREAMS`, so adding them changed no draw of the run's own streams; each
    user's are independent of every other user's and of the other stream, so a noisier
    teacher does not move a user's timing.
    """
    return {
        name: np.random.Generator(np.random.PCG64(np.random.SeedSequence(
            seed.entropy, spawn_key=(*seed.spawn_key, len(STREAMS) + i, user))))
        for i, name in enumerate(USER_STREAMS)
    }


def clock_stream(seed: np.random.SeedSequence, second: int) -> np.random.Generator:
    """The Generator of a network made in virtual second ``second`` (``models.init_seed``).

    The original seeded C's generator from the wall clock before drawing each network's weights,
    so two networks made in the same second started alike; here the clock is virtual and the
    stream is keyed after :data:`USER_STREAMS`, apart from every other stream of the run.
    """
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(
        seed.entropy, spawn_key=(*seed.spawn_key, len(STREAMS) + len(USER_STREAMS), second))))
