"""How a surrogate user answers a pair: exactly, as the paper's do, or as a person might.

The paper's users never err ("We do not consider users who make errors"); the preference
benchmarks after it (B-Pref, Lee et al. 2021) simulate teachers that do. Each teacher here
starts from its surrogate's margin ``d = direction * (x_a - x_b)`` in metres, the body's x at
T/2 of the pair's first and second controller (:func:`repro.algo.surrogates.direction`):

- ``exact``: the first wins when ``d >= 0`` (the paper's users; no draw);
- ``stochastic``: the first wins with probability ``1 / (1 + exp(-beta d))`` (Bradley-Terry,
  ``beta`` the rationality per metre; large beta is exact, small beta a coin);
- ``mistake``: the exact answer, flipped with probability ``epsilon``;
- ``skip``: no answer when ``|d| < threshold_m`` (the two look alike and she passes);
- ``equal``: when ``|d| < threshold_m`` she finds them equal; the server's table holds a strict
  order, so her "equal" is a fair coin's answer (as a two-button interface forces), else exact.

An answer is True (the first wins), False, or None (skipped). Every draw comes from the user's
own ``teacher`` stream (:func:`repro.seeding.user_streams`), and an exact teacher draws nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from repro.algo import arith
from repro.config import ClientConfig


@dataclass(frozen=True)
class Teacher:
    """One kind of teacher and its parameters (``clients.teacher`` and the ``teacher_*`` keys)."""

    kind: str = "exact"
    beta: float = 10.0
    epsilon: float = 0.0
    threshold_m: float = 0.05

    @classmethod
    def of(cls, clients: ClientConfig) -> Teacher:
        """The teacher a config's clients answer with."""
        return cls(clients.teacher, clients.teacher_beta, clients.teacher_epsilon,
                   clients.teacher_threshold_m)

    def answer(self, margin: float, rng: np.random.Generator | None) -> bool | None:
        """Whether the first of a pair wins, given the surrogate's ``margin`` d; None: skipped."""
        exact = margin >= 0.0
        if self.kind == "exact":
            return exact
        if self.kind == "stochastic":
            p = 1.0 / (1.0 + float(arith.exp_array(np.array([-self.beta * margin]))[0]))
            return bool(rng.random() < p)
        if self.kind == "mistake":
            return exact != bool(rng.random() < self.epsilon)
        if abs(margin) >= self.threshold_m:
            return exact
        if self.kind == "skip":
            return None
        if self.kind == "equal":
            return bool(rng.random() < 0.5)
        raise ValueError(f"unknown teacher {self.kind!r}")
