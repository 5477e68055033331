"""Surrogate users: deterministic stand-ins for humans, each a criterion (paper 3.4).

A user is a :class:`Criterion`, one method: :meth:`~Criterion.margin`, how far she favours the
first of a pair over the second (< 0: the second). The paper's are two :class:`Along`
instances: ``"rightmost"`` prefers the controller whose main body has the larger x at the middle
step (t = T/2), ``"leftmost"`` the smaller; their margin is in metres. Ties (a margin of 0) go
to the first of the pair. :data:`CRITERIA` holds them by name, the names a condition's users
have (:func:`repro.experiment.users`). Once shown a controller whose body reached
``y >= barrier_y`` at some step, a surrogate answers no more (:meth:`Surrogate.stops`); the
client decides what stopping means.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from repro import kinds
from repro.behavior import Behavior


class Criterion(abc.ABC):
    """What a user wants: how far she favours one controller's evaluation over another's."""

    @abc.abstractmethod
    def margin(self, a: Behavior, b: Behavior) -> float:
        """How far this user favours ``a`` over ``b`` (< 0: she favours b; 0: a tie, a's)."""

    def margins(self, behaviors: Sequence[Behavior]) -> np.ndarray:
        """(N, N) ``M[j, i]``, the margin of controller j over controller i."""
        return np.array([[self.margin(a, b) for b in behaviors] for a in behaviors])


@dataclass(frozen=True)
class Along(Criterion):
    """A user who wants the body's x at T/2 as far as it goes in ``direction`` (+1 or -1)."""

    direction: float

    def margin(self, a: Behavior, b: Behavior) -> float:  # noqa: D102
        return self.margin_x(a.x_middle, b.x_middle)

    def margins(self, behaviors: Sequence[Behavior]) -> np.ndarray:  # noqa: D102
        return self.margins_x(np.array([b.x_middle for b in behaviors]))

    def margin_x(self, x_a: float, x_b: float) -> float:
        """How far this user favours a body at x ``x_a`` at T/2 over one at ``x_b``."""
        return self.direction * (x_a - x_b)

    def margins_x(self, x_middle: np.ndarray) -> np.ndarray:
        """:meth:`margins` of bodies at ``x_middle`` at T/2."""
        x = np.asarray(x_middle, dtype=np.float64)
        return self.direction * (x[:, None] - x[None, :])


CRITERIA = kinds.CRITERIA.registry({"rightmost": Along(1.0), "leftmost": Along(-1.0)})
"""Each surrogate rule's criterion, by the name a condition's users have."""


@dataclass(frozen=True)
class Surrogate:
    """A surrogate user with one fixed strategy, a name in :data:`CRITERIA`."""

    strategy: str

    def __post_init__(self) -> None:
        CRITERIA[self.strategy]  # an unknown strategy is refused here

    @property
    def criterion(self) -> Criterion:
        """What this user wants."""
        return CRITERIA[self.strategy]

    def margin(self, a: Behavior, b: Behavior) -> float:
        """How far this user favours ``a`` over ``b`` (< 0: it favours b)."""
        return self.criterion.margin(a, b)

    @staticmethod
    def stops(shown: Behavior, barrier_y: float) -> bool:
        """Whether being shown ``shown`` ends this user's answers: it reached y >= Yb."""
        return shown.reached(barrier_y)
