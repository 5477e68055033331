"""How a surrogate user answers a pair: exactly, as the paper's do, or as a person might.

The paper's users never err ("We do not consider users who make errors"); the preference
benchmarks after it (B-Pref, Lee et al. 2021) simulate teachers that do. Each teacher here
starts from its user's margin d of the pair's first controller over its second
(:meth:`repro.algo.surrogates.Criterion.margin`; the paper's users': ``+-(x_a - x_b)`` in
metres, the body's x at T/2):

- ``exact``: the first wins when ``d >= 0`` (the paper's users; no draw);
- ``stochastic``: the first wins with probability ``1 / (1 + exp(-beta d))`` (Bradley-Terry,
  ``beta`` the rationality per metre; large beta is exact, small beta a coin);
- ``mistake``: the exact answer, flipped with probability ``epsilon``;
- ``skip``: no answer when ``|d| < threshold_m`` (the two look alike and she passes);
- ``equal``: when ``|d| < threshold_m`` she finds them equal; the server's table holds a strict
  order, so her "equal" is a fair coin's answer (as a two-button interface forces), else exact.

Each is a small class in :data:`TEACHERS`. An answer is True (the first wins), False, or None
(skipped). Every draw comes from the user's own ``teacher`` stream
(:func:`repro.seeding.user_streams`), and an exact teacher draws nothing.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from repro import kinds
from repro.algo import arith
from repro.config import ClientConfig


class Teacher(abc.ABC):
    """How a user turns her surrogate's margin into an answer: one kind, one small class."""

    @abc.abstractmethod
    def answer(self, margin: float, rng: np.random.Generator | None) -> bool | None:
        """Whether the first of a pair wins, given the surrogate's ``margin`` d; None: skipped."""

    @classmethod
    def of(cls, clients: ClientConfig) -> Teacher:
        """The teacher a config's clients answer with (``clients.teacher``, its parameters)."""
        return TEACHERS[clients.teacher].from_clients(clients)

    @classmethod
    def from_clients(cls, clients: ClientConfig) -> Teacher:
        """This kind of teacher with a config's parameters (those it has)."""
        return cls()


@dataclass(frozen=True)
class Exact(Teacher):
    """The paper's users: the first wins when ``d >= 0``; draws nothing."""

    def answer(self, margin: float, rng: np.random.Generator | None) -> bool | None:  # noqa: D102
        return margin >= 0.0


@dataclass(frozen=True)
class Stochastic(Teacher):
    """Bradley-Terry: the first wins with probability ``1 / (1 + exp(-beta d))``."""

    beta: float = 10.0

    def answer(self, margin: float, rng: np.random.Generator | None) -> bool | None:  # noqa: D102
        p = 1.0 / (1.0 + float(arith.exp_array(np.array([-self.beta * margin]))[0]))
        return bool(rng.random() < p)

    @classmethod
    def from_clients(cls, clients: ClientConfig) -> Teacher:  # noqa: D102
        return cls(clients.teacher_beta)


@dataclass(frozen=True)
class Mistake(Teacher):
    """The exact answer, flipped with probability ``epsilon``."""

    epsilon: float = 0.0

    def answer(self, margin: float, rng: np.random.Generator | None) -> bool | None:  # noqa: D102
        return (margin >= 0.0) != bool(rng.random() < self.epsilon)

    @classmethod
    def from_clients(cls, clients: ClientConfig) -> Teacher:  # noqa: D102
        return cls(clients.teacher_epsilon)


@dataclass(frozen=True)
class Skip(Teacher):
    """No answer when ``|d| < threshold_m``, else the exact one."""

    threshold_m: float = 0.05

    def answer(self, margin: float, rng: np.random.Generator | None) -> bool | None:  # noqa: D102
        return margin >= 0.0 if abs(margin) >= self.threshold_m else None

    @classmethod
    def from_clients(cls, clients: ClientConfig) -> Teacher:  # noqa: D102
        return cls(clients.teacher_threshold_m)


@dataclass(frozen=True)
class Equal(Skip):
    """A fair coin's answer when ``|d| < threshold_m`` (she finds them equal), else exact."""

    def answer(self, margin: float, rng: np.random.Generator | None) -> bool | None:  # noqa: D102
        return margin >= 0.0 if abs(margin) >= self.threshold_m else bool(rng.random() < 0.5)


TEACHERS = kinds.TEACHERS.registry({"exact": Exact, "stochastic": Stochastic,
                                    "mistake": Mistake, "skip": Skip, "equal": Equal})
"""Each ``clients.teacher``'s class."""
