"""The fitness of a controller: unscaled fitness fu from its light series, times sigma (eq. 1, 2).

Equation (2) of the paper: ``fu = 1 / (1 + raw)`` with
``raw = sum_i sum_t |s_i(t) - s_i(goal)| / (divisor * T)`` over the 5 light sensors and the T
steps of the evaluation; the paper's divisor is 5 (the code's 6). The original code truncated
``raw`` to 6 decimals before taking ``1 / (1 + raw)``; ``FitnessConfig.raw_decimals`` says how
many (``-1``: no truncation). Selection uses ``f = fu * sigma`` (equation 1).
"""

from __future__ import annotations

import math

import numpy as np

from repro.config import FitnessConfig

N_LIGHT = 5


def unscaled_fitness(light: np.ndarray, goal_light: np.ndarray, *, config: FitnessConfig) -> float:
    """Equation (2): how close the light readings stayed to those at the goal, in (0, 1].

    Args:
        light: T x 5, the light sensors' series of one evaluation.
        goal_light: (5,), the light sensors' readings at the goal pose.
        config: the divisor and the truncation of ``raw``.

    Returns:
        ``1 / (1 + raw)``; 1.0 when the readings equal the goal's at every step.

    Raises:
        ValueError: if the shapes are not T x 5 and (5,), T is 0, or a value is not finite.

    """
    light = np.asarray(light, dtype=np.float64)
    goal = np.asarray(goal_light, dtype=np.float64)
    if light.ndim != 2 or light.shape[1] != N_LIGHT or light.shape[0] == 0:
        raise ValueError(f"light must be T x {N_LIGHT} with T >= 1, got {light.shape}")
    if goal.shape != (N_LIGHT,):
        raise ValueError(f"goal_light must have shape ({N_LIGHT},), got {goal.shape}")
    if not (np.isfinite(light).all() and np.isfinite(goal).all()):
        raise ValueError("light or goal_light holds NaN or infinite values")
    raw = float(np.abs(light - goal).sum()) / (config.divisor * light.shape[0])
    if config.raw_decimals >= 0:
        scale = 10.0 ** config.raw_decimals
        raw = math.floor(raw * scale) / scale  # raw >= 0: the code's int() truncation
    return 1.0 / (1.0 + raw)


def scaled_fitness(fu: np.ndarray | float, sigma: np.ndarray | float) -> np.ndarray:
    """Equation (1): ``f = fu * sigma``, element-wise.

    Args:
        fu: unscaled fitness values.
        sigma: coordinated scores, of the same shape as ``fu`` (or a scalar).

    Returns:
        The product as a float64 array of ``fu``'s shape.

    Raises:
        ValueError: if the shapes differ or a value is not finite.

    """
    fu = np.asarray(fu, dtype=np.float64)
    sigma = np.asarray(sigma, dtype=np.float64)
    if sigma.ndim and sigma.shape != fu.shape:
        raise ValueError(f"fu {fu.shape} and sigma {sigma.shape} must have the same shape")
    if not (np.isfinite(fu).all() and np.isfinite(sigma).all()):
        raise ValueError("fu or sigma holds NaN or infinite values")
    return fu * sigma
