"""The robot's controller: a single-layer network from the 11 sensors to the 4 hinge motors.

A controller is 44 weights (paper 3.2), a flat (44,) array laid out sensor-major:
``w = weights.reshape(11, 4)``, ``w[i, j]`` connects sensor ``i`` (the order of ``sensors``) to
motor ``j`` (leg ``j`` of ``geometry``). No hidden layer and no bias (the original code):

    output_j = atan(sum_i w[i, j] s_i) / (pi / 2)      in (-1, 1)
    target angle_j = output_j * motor_range_deg         (45 degrees: paper 3.2, code)

with ``pi`` the config's ``physics.controller_pi`` (math.pi; the original code's 3.14159 lets
an output reach 1.0000008).

The sum runs over i = 0..10 in order, so the result is the same bits every time.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from repro.behavior import N_MOTORS, N_SENSORS, N_WEIGHTS


def as_matrix(weights: np.ndarray) -> np.ndarray:
    """Check a controller's weights and return them as the 11 x 4 matrix ``w[i, j]``.

    Args:
        weights: (44,) array-like of finite numbers.

    Returns:
        A C-contiguous float64 copy, shape (11, 4).

    Raises:
        ValueError: if the shape is not (44,) or a weight is NaN or infinite.
    """
    flat = np.asarray(weights, dtype=np.float64)
    if flat.shape != (N_WEIGHTS,):
        raise ValueError(f"a controller has {N_WEIGHTS} weights (11 sensors x 4 motors), "
                         f"got an array of shape {flat.shape}")
    if not np.isfinite(flat).all():
        raise ValueError("a controller's weights must be finite (got NaN or infinity)")
    return np.ascontiguousarray(flat.reshape(N_SENSORS, N_MOTORS))


@numba.njit(cache=True)
def targets(w: np.ndarray, s: np.ndarray, motor_range: float,
            half_pi: float) -> tuple[float, float, float, float]:
    """The 4 hinge target angles (radians) for readings ``s`` (11,), weights ``w``, pi / 2."""
    out = np.empty(N_MOTORS)
    for j in range(N_MOTORS):
        total = 0.0
        for i in range(N_SENSORS):
            total += w[i, j] * s[i]
        out[j] = math.atan(total) / half_pi * motor_range
    return (out[0], out[1], out[2], out[3])
