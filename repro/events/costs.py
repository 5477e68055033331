"""The cost model: virtual time, in integer microseconds, charged for the server's work."""

from __future__ import annotations

from dataclasses import dataclass

from repro.config import CostConfig

US_PER_S = 1_000_000


def to_us(seconds: float) -> int:
    """Seconds as whole microseconds: the clock is integer, so no float drift reorders events."""
    return round(seconds * US_PER_S)


@dataclass(frozen=True)
class CostModel:
    """Virtual microseconds for each kind of work, from a profile's ``[cost]`` table."""

    config: CostConfig

    def evaluations(self, count: int) -> int:
        """The cost of ``count`` physics evaluations of T steps."""
        return to_us(count * self.config.evaluation_s)

    def training(self, updates: int) -> int:
        """The cost of ``updates`` backprop sample updates."""
        return to_us(updates * self.config.update_s)

    def scoring(self, forwards: int) -> int:
        """The cost of ``forwards`` user-model forward passes."""
        return to_us(forwards * self.config.forward_s)

    def generation(self) -> int:
        """The fixed bookkeeping cost of one generation."""
        return to_us(self.config.generation_s)
