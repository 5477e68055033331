"""When a user answers: how long each pair takes her, and when she leaves; one class a kind.

- ``fixed``: every answer ``cadence_us`` after the pair is taken (the paper's users);
- ``exponential``: the times between are exponential with mean ``cadence_us``;
- ``lognormal``: lognormal with that mean and coefficient of variation ``cv`` (at cv 0, fixed;
  no draw).

``leave_us`` > 0: she answers nothing that would reach the server after it. A drawn wait comes
from the user's own ``timing`` stream (:func:`repro.seeding.user_streams`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from repro import kinds
from repro.config import ClientConfig
from repro.events.costs import to_us


@dataclass(frozen=True)
class Timing:
    """The paper's users' timing (``fixed``): every answer ``cadence_us`` after its pair."""

    cadence_us: int
    leave_us: int = 0

    @staticmethod
    def of(clients: ClientConfig) -> Timing:
        """The timing a config's clients answer with (``clients.timing``, its parameters)."""
        return TIMINGS[clients.timing].from_clients(clients)

    @classmethod
    def from_clients(cls, clients: ClientConfig) -> Timing:
        """This kind of timing with a config's parameters (those it has)."""
        return cls(to_us(clients.cadence_s), to_us(clients.leave_s))

    def wait_us(self, rng: np.random.Generator | None) -> int:
        """The time this answer takes (drawn from ``rng`` by the kinds that draw)."""
        return self.cadence_us


@dataclass(frozen=True)
class Exponential(Timing):
    """Exponential times between answers, of mean ``cadence_us``."""

    def wait_us(self, rng: np.random.Generator | None) -> int:  # noqa: D102
        return to_us(rng.exponential(self.cadence_us / 1e6))


@dataclass(frozen=True)
class Lognormal(Timing):
    """Lognormal times between answers, of mean ``cadence_us`` and coefficient of variation cv."""

    cv: float = 0.0

    @classmethod
    def from_clients(cls, clients: ClientConfig) -> Timing:  # noqa: D102
        return cls(to_us(clients.cadence_s), to_us(clients.leave_s), clients.timing_cv)

    def wait_us(self, rng: np.random.Generator | None) -> int:  # noqa: D102
        if self.cv == 0:
            return self.cadence_us
        var = math.log1p(self.cv ** 2)
        return to_us(rng.lognormal(math.log(self.cadence_us / 1e6) - var / 2, math.sqrt(var)))


TIMINGS = kinds.TIMINGS.registry({"fixed": Timing, "exponential": Exponential,
                                  "lognormal": Lognormal})
"""Each ``clients.timing``'s class."""
