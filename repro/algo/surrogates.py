"""Surrogate users: deterministic stand-ins for humans that prefer one side (paper 3.4).

A ``"rightmost"`` user prefers the controller whose main body has the larger x at the middle
step (t = T/2); a ``"leftmost"`` user the smaller. Ties (equal x) go to the first of the pair.
Once shown a controller whose body reached ``y >= barrier_y`` at some step, a surrogate
answers no more (:meth:`Surrogate.stops`); the client decides what stopping means.
"""

from __future__ import annotations

from dataclasses import dataclass

from repro.behavior import Behavior

STRATEGIES = {"rightmost": 1.0, "leftmost": -1.0}  # each rule's direction along x


def direction(strategy: str) -> float:
    """+1 for a user who prefers the larger x at the middle step, -1 for the smaller.

    The one statement of the surrogates' rule: the clients, the oracles and the diagnostics
    all order controllers by ``direction * x_middle``.

    Raises:
        ValueError: for an unknown strategy.
    """
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown surrogate strategy {strategy!r} "
                         f"(known: {', '.join(STRATEGIES)})")
    return STRATEGIES[strategy]


@dataclass(frozen=True)
class Surrogate:
    """A surrogate user with one fixed strategy.

    Attributes:
        strategy: ``"rightmost"`` or ``"leftmost"``.

    """

    strategy: str

    def __post_init__(self) -> None:
        direction(self.strategy)

    def margin(self, a: Behavior, b: Behavior) -> float:
        """How far, in metres, this user's rule favours ``a`` over ``b`` (< 0: it favours b)."""
        return self.margin_x(a.x_middle, b.x_middle)

    def margin_x(self, x_a: float, x_b: float) -> float:
        """How far this user's rule favours a body at x ``x_a`` at T/2 over one at ``x_b``."""
        return direction(self.strategy) * (x_a - x_b)

    def prefers_x(self, x_a: float, x_b: float) -> bool:
        """Whether this user prefers a body at x ``x_a`` at T/2 to one at ``x_b``; ties: ``a``."""
        return self.margin_x(x_a, x_b) >= 0.0

    @staticmethod
    def stops(shown: Behavior, barrier_y: float) -> bool:
        """Whether being shown ``shown`` ends this user's answers: it reached y >= Yb."""
        return shown.reached(barrier_y)
