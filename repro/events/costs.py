"""The cost model: virtual time, in integer microseconds, charged for the server's work."""

from __future__ import annotations

from dataclasses import dataclass

from repro.algo import features
from repro.behavior import N_FEATURES
from repro.config import CostConfig, ModelConfig

US_PER_S = 1_000_000


def to_us(seconds: float) -> int:
    """Seconds as whole microseconds: the clock is integer, so no float drift reorders events."""
    return round(seconds * US_PER_S)


@dataclass(frozen=True)
class CostModel:
    """Virtual microseconds for each kind of work, from a profile's ``[cost]`` table.

    ``network`` is the user models' size (their weights) over that of the network the costs
    were calibrated on, the paper's features' (:func:`network_scale`): a backprop update and a
    forward pass cost in proportion to it, so wider features make training dearer.
    """

    config: CostConfig
    network: float = 1.0

    def evaluations(self, count: int) -> int:
        """The cost of ``count`` physics evaluations of T steps."""
        return to_us(count * self.config.evaluation_s)

    def training(self, updates: int) -> int:
        """The cost of ``updates`` backprop sample updates."""
        return to_us(updates * self.config.update_s * self.network)

    def scoring(self, forwards: int) -> int:
        """The cost of ``forwards`` user-model forward passes."""
        return to_us(forwards * self.config.forward_s * self.network)

    def generation(self) -> int:
        """The fixed bookkeeping cost of one generation."""
        return to_us(self.config.generation_s)


def network_scale(models: ModelConfig) -> float:
    """The weights of a model with ``models.features`` over those with the paper's (1.0 there)."""
    def weights(width: int) -> int:
        return models.hidden * (2 * width + 1) + models.hidden + 1

    return weights(features.width(models)) / weights(N_FEATURES)
