"""Seeding in one place: one SeedSequence per run, child streams by name."""

from __future__ import annotations

import zlib

import numpy as np

CONDITIONS = ("single", "allied", "opposing")
STREAMS = ("evolution", "models")


def run_seed(*, profile: str, condition: str, cadence_s: float,
             index: int) -> np.random.SeedSequence:
    """The SeedSequence of run ``index`` of (profile, condition, cadence): rebuildable alone."""
    if condition not in CONDITIONS:
        raise ValueError(f"unknown condition {condition!r} (known: {', '.join(CONDITIONS)})")
    if index < 0:
        raise ValueError(f"run index must be >= 0, got {index}")
    words = [zlib.crc32(profile.encode()), CONDITIONS.index(condition),
             round(cadence_s * 1000), index]
    return np.random.SeedSequence(words)


def streams(seed: np.random.SeedSequence) -> dict[str, np.random.Generator]:
    """Independent named Generators derived from a run's SeedSequence (calling twice: the same)."""
    return {
        name: np.random.Generator(np.random.PCG64(
            np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, i))))
        for i, name in enumerate(STREAMS)
    }
