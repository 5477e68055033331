"""Simulate a controller in a fresh world for T steps and return its :class:`Behavior`.

Each of the T steps, in the original code's order: the engine advances one time step (collision
detection on the current pose, then integration to the next); the body's pose, the hinge angles
and the robot's contacts are read; the 11 sensors of the new pose are computed and recorded; the
network turns them into 4 hinge targets, which are sent in one command and hold for the next
step. Targets equal to the last ones sent are not sent again: the engine's motors keep their
command, so the result is the same bit for bit (a robot standing still sends only its first).
Row ``t`` of the series is the pose after ``t + 1`` steps. The motors are off during the first
step, as in the original, whose first motor command came after its first step.

The hinges use position control with gain ``position_gain`` (0.5 = 10 x dt) and velocity gain 1
at force ``motor_force``: the engine's motor then asks for the velocity
``position_gain / dt x (target - angle)``, the original's velocity servo
``10 x (target - angle)``, so no joint velocities need reading.

The loop runs compiled, through Bullet's C API (``bullet``), in the world ``geometry`` describes;
the tests check it step by step against pybullet's Python API. With ``physics.engine = "ode"``
the same loop runs in the original's engine instead (``ode``, the reference).

Determinism: every evaluation rebuilds the world, so the result depends only on the weights and
the config: the same in a fresh process, after any other evaluations, and alone or inside
:func:`evaluate_many`. The per-step arithmetic is compiled with numba (no fast-math), in the
same order every time.
"""

from __future__ import annotations

import numpy as np

from repro import kinds
from repro.behavior import Behavior
from repro.config import PhysicsConfig
from repro.physics import bullet, controller, kinematics, sensors


def _ode(w: np.ndarray, physics: PhysicsConfig, record: np.ndarray) -> None:
    """The ODE engine's loop, imported when first asked for: only it needs libode."""
    from repro.physics import ode

    ode.simulate(w, physics, record)


ENGINES = kinds.ENGINES.registry({"pybullet": bullet.simulate, "ode": _ode})
"""The closed loop of each ``physics.engine``: (weights, physics, record) -> None."""


def evaluate(weights: np.ndarray, physics: PhysicsConfig) -> Behavior:
    """Simulate one controller for ``physics.steps`` steps.

    Args:
        weights: (44,) the controller's weights, layout in ``controller``.
        physics: the world's parameters.

    Returns:
        The T x 11 sensor series, the body's T x 2 path and ``physics.middle_step``.

    Raises:
        ValueError: if the weights are not 44 finite numbers, or the simulation produced NaN.
    """
    w = controller.as_matrix(weights)
    poses, readings = _simulate(w, physics)
    return Behavior(sensors=readings, xy=poses[:, :2], middle_step=physics.middle_step)


def evaluate_with_poses(weights: np.ndarray, physics: PhysicsConfig) -> tuple[Behavior, np.ndarray]:
    """:func:`evaluate`, and the T x 11 pose rows of the body and hinges (see ``kinematics``).

    Args:
        weights: (44,) the controller's weights.
        physics: the world's parameters.

    Returns:
        The behaviour (bitwise :func:`evaluate`'s) and the pose rows, read-only float64.
    """
    w = controller.as_matrix(weights)
    poses, readings = _simulate(w, physics)
    poses = np.array(poses)
    poses.setflags(write=False)
    return Behavior(sensors=readings, xy=poses[:, :2], middle_step=physics.middle_step), poses


def evaluate_many(weights_matrix: np.ndarray, physics: PhysicsConfig) -> list[Behavior]:
    """Simulate several controllers one after another (bitwise the same as one at a time).

    Args:
        weights_matrix: (k, 44), one controller per row.
        physics: the world's parameters.

    Returns:
        k behaviours, in row order.

    Raises:
        ValueError: if the array is not k x 44 or holds a non-finite weight.
    """
    matrix = np.asarray(weights_matrix, dtype=np.float64)
    if matrix.ndim != 2 or matrix.shape[1] != controller.N_WEIGHTS:
        raise ValueError(f"weights_matrix must be k x {controller.N_WEIGHTS}, "
                         f"got an array of shape {matrix.shape}")
    return [evaluate(row, physics) for row in matrix]


def _simulate(w: np.ndarray, physics: PhysicsConfig) -> tuple[np.ndarray, np.ndarray]:
    """The closed loop: T x 11 pose rows and T x 11 sensor readings."""
    record = np.empty((physics.steps, kinematics.POSE_SIZE + sensors.N_SENSORS))
    ENGINES[physics.engine](w, physics, record)
    if not np.isfinite(record).all():
        raise ValueError("the simulation diverged (NaN or infinite pose); "
                         "check dt and solver_iterations")
    return record[:, :kinematics.POSE_SIZE], record[:, kinematics.POSE_SIZE:]
