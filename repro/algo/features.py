"""What a user model sees of a controller: its feature vector, by ``models.features``.

Every feature comes from the server's own evaluation of the controller (its
:class:`~repro.behavior.Behavior`), never from a user's answer or rule:

- ``"paper"``: the five light sensors and the compass at T/2 (paper 3.3.3), 6 numbers;
- ``"pose"``: the body's x and y at T/2, what a person watching the robot sees, 2 numbers;
- ``"sensors_series"``: the paper's six at ``models.feature_steps`` (k) evenly spaced steps up
  to T/2 (step ``round(i * T/2 / k)``, i = 1..k, the last being T/2), 6k numbers;
- ``"pose_series"``: x and y at the same k steps, 2k numbers.

The series are in time order, each step's features together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from repro import kinds
from repro.behavior import FEATURES, Behavior
from repro.config import ModelConfig


@dataclass(frozen=True)
class FeatureSet:
    """What a model sees at each of its steps (the light sensors and compass, or the pose)."""

    pose: bool
    series: bool

    @property
    def per_step(self) -> int:
        """The features of one step."""
        return 2 if self.pose else len(FEATURES)

    def at(self, behavior: Behavior, steps: np.ndarray) -> np.ndarray:
        """The features of ``behavior`` at ``steps``, each step's together, in time order."""
        if self.pose:
            return behavior.xy[steps].ravel()
        return behavior.sensors[np.ix_(steps, FEATURES)].ravel()


FEATURE_SETS = kinds.FEATURE_SETS.registry({
    "paper": FeatureSet(pose=False, series=False), "pose": FeatureSet(pose=True, series=False),
    "sensors_series": FeatureSet(pose=False, series=True),
    "pose_series": FeatureSet(pose=True, series=True)})
"""Each ``models.features``' set."""


def _step_count(config: ModelConfig) -> int:
    """How many steps a model sees: k for a series, else 1 (T/2)."""
    return config.feature_steps if FEATURE_SETS[config.features].series else 1


def steps(config: ModelConfig, middle_step: int) -> np.ndarray:
    """The steps whose readings a model sees: T/2 alone, or k evenly spaced up to it."""
    k = _step_count(config)
    return np.array([round(i * middle_step / k) for i in range(1, k + 1)])


def width(config: ModelConfig) -> int:
    """F, the number of features per controller (a model's input takes two: 2F)."""
    return FEATURE_SETS[config.features].per_step * _step_count(config)


def of(behavior: Behavior, config: ModelConfig) -> np.ndarray:
    """The (F,) features of one evaluation under ``config.features``."""
    return FEATURE_SETS[config.features].at(behavior, steps(config, behavior.middle_step))
