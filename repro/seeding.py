"""One run as one value, its seed in one place: one SeedSequence per run, child streams by name.

A :class:`Run` is (profile, cadence, condition, run index), checked once when it is made: the
profile a safe path part, the cadence a finite number of seconds in range, the condition known
and the index in ``0 .. MAX_RUNS - 1``. Its seed (:meth:`Run.seed`), its directory under a runs
root (:meth:`Run.path`) and the config it runs with (:meth:`Run.config`) all come from it.

"The seed" of a run is one thing here: the ``SeedSequence`` of :meth:`Run.seed`, whose entropy
words (:meth:`Run.entropy`) a run records; the run index is the ``seed=NNNN`` of its directory.
The seed key holds the cadence, so runs at different cadences draw independent random numbers
(no common random numbers across a sweep): each cadence's runs are a sample of their own, and
a sweep adds cadences to a root without changing the runs already there.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from repro.config import MAX_SECONDS, ConfigError, check_name

if TYPE_CHECKING:
    from repro.config import Config

CONDITIONS = ("single", "allied", "opposing")
STREAMS = ("evolution", "models")
MAX_RUNS = 1_000_000  # run indices are 0 .. MAX_RUNS - 1
MIN_CADENCE_S = 1e-3


class RunError(ConfigError):
    """A run's key is malformed (an unknown condition, an index or cadence out of range)."""


def format_cadence(cadence_s: float) -> str:
    """Return the canonical text of a cadence in a directory name: ``60``, ``7.5``."""
    return np.format_float_positional(float(cadence_s), trim="-")


def check_cadence(cadence_s: object) -> float:
    """Return a cadence as a float if it is finite and in range, else raise :class:`RunError`."""
    if isinstance(cadence_s, bool) or not isinstance(cadence_s, int | float) \
            or not math.isfinite(cadence_s) or not MIN_CADENCE_S <= cadence_s <= MAX_SECONDS:
        raise RunError(f"a cadence is a number of seconds in [{MIN_CADENCE_S:g}, "
                       f"{MAX_SECONDS:g}], got {cadence_s!r}")
    return float(cadence_s)


@dataclass(frozen=True)
class Run:
    """One run: (profile, cadence, condition, run index), validated when made."""

    profile: str
    cadence_s: float
    condition: str
    index: int

    def __post_init__(self) -> None:  # noqa: D105
        try:
            check_name(self.profile, "a profile name")
        except ConfigError as err:
            raise RunError(str(err)) from None
        object.__setattr__(self, "cadence_s", check_cadence(self.cadence_s))
        if self.condition not in CONDITIONS:
            raise RunError(f"unknown condition {self.condition!r} "
                           f"(known: {', '.join(CONDITIONS)})")
        if isinstance(self.index, bool) or not isinstance(self.index, int | np.integer) \
                or not 0 <= self.index < MAX_RUNS:
            raise RunError(f"run index must be >= 0 and < {MAX_RUNS}, got {self.index!r}")
        object.__setattr__(self, "index", int(self.index))

    @classmethod
    def of(cls, config: Config, condition: str, index: int) -> Run:
        """Return run ``index`` of ``condition`` under ``config`` (its name and cadence)."""
        return cls(config.name, config.clients.cadence_s, condition, index)

    def config(self, config: Config) -> Config:
        """Return ``config`` at this run's cadence; its profile must be this run's."""
        if config.name != self.profile:
            raise RunError(f"run of profile {self.profile!r} given config {config.name!r}")
        if config.clients.cadence_s == self.cadence_s:
            return config
        return config.replace(**{"clients.cadence_s": self.cadence_s})

    def seed(self) -> np.random.SeedSequence:
        """Return this run's SeedSequence (rebuildable alone)."""
        words = [zlib.crc32(self.profile.encode()), CONDITIONS.index(self.condition),
                 round(self.cadence_s * 1000), self.index]
        return np.random.SeedSequence(words)

    def entropy(self) -> str:
        """Return the seed's entropy words as a run records them: ``"w1,w2,w3,w4"``."""
        return ",".join(str(w) for w in self.seed().entropy)

    def path(self, root: str | Path) -> Path:
        """Return this run's directory: ``<root>/<profile>/cadence=<s>/<condition>/seed=<NNNN>``."""
        return (Path(root) / self.profile / f"cadence={format_cadence(self.cadence_s)}"
                / self.condition / f"seed={self.index:04d}")


def run_seed(*, profile: str, condition: str, cadence_s: float,
             index: int) -> np.random.SeedSequence:
    """The SeedSequence of run ``index`` of (profile, condition, cadence): rebuildable alone."""
    return Run(profile, cadence_s, condition, index).seed()


def streams(seed: np.random.SeedSequence) -> dict[str, np.random.Generator]:
    """Independent named Generators derived from a run's SeedSequence (calling twice: the same)."""
    return {
        name: np.random.Generator(np.random.PCG64(
            np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, i))))
        for i, name in enumerate(STREAMS)
    }
