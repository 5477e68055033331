"""Simulate a controller in a fresh world for T steps and return its :class:`Behavior`.

Each of the T steps, in the original code's order: the engine advances one time step (collision
detection on the current pose, then integration to the next); the body's pose, the hinge angles
and the robot's contacts are read (one engine call each); the 11 sensors of the new pose are
computed and recorded; the network turns them into 4 hinge targets, which are sent in one call
and hold for the next step. Targets equal to the last ones sent are not sent again: the engine's
motors keep their command, so the result is the same bit for bit (a robot standing still skips
the call). Row ``t`` of the series is the pose after ``t + 1`` steps. The motors are off during
the first step, as in the original, whose first motor command came after its first step.

The hinges use position control with gain ``position_gain`` (0.5 = 10 x dt) and velocity gain 1
at force ``motor_force``: the engine's motor then asks for the velocity
``position_gain / dt x (target - angle)``, the original's velocity servo
``10 x (target - angle)``, so no joint velocities need reading.

Determinism: every evaluation rebuilds the world (``world.build``), so the result depends only
on the weights and the config: the same in a fresh process, after any other evaluations, and
alone or inside :func:`evaluate_many`. The per-step arithmetic is compiled with numba (no
fast-math), in the same order every time.
"""

from __future__ import annotations

import numba
import numpy as np
import pybullet

from repro.behavior import Behavior
from repro.config import PhysicsConfig
from repro.physics import controller, kinematics, sensors, world

_ZEROS = (0.0,) * world.N_LEGS
_VELOCITY_GAINS = (1.0,) * world.N_LEGS
_ARRAY_2D = numba.types.Array(numba.float64, 2, "C")
_PARAMS = numba.types.Array(numba.float64, 1, "C", readonly=True)  # sensors.parameters


@numba.njit((numba.int64, _ARRAY_2D, numba.int64, _ARRAY_2D, _PARAMS,
             numba.types.UniTuple(numba.float64, 3), numba.types.UniTuple(numba.float64, 4),
             numba.float64, numba.float64, numba.float64, numba.float64), cache=True)
def sense_and_act(t: int, record: np.ndarray, touching: int, w: np.ndarray, params: np.ndarray,
                  position: tuple[float, float, float],
                  orientation: tuple[float, float, float, float],
                  a0: float, a1: float, a2: float, a3: float) -> tuple[float, float, float, float]:
    """Record step ``t`` and return the 4 hinge targets for the next step.

    ``record[t]`` receives the pose row (the engine's body position and quaternion, hinge angles
    a0..a3) in columns 0-10 and the 11 sensor readings in columns 11-21. The one explicit
    signature lets the loop call the compiled code without numba's per-call type dispatch
    (:data:`_sense_and_act`).
    """
    row = record[t]
    pose = row[:kinematics.POSE_SIZE]
    pose[0], pose[1], pose[2] = position
    pose[3], pose[4], pose[5], pose[6] = orientation
    pose[7], pose[8], pose[9], pose[10] = a0, a1, a2, a3
    readings = row[kinematics.POSE_SIZE:]
    sensors.read(pose, touching, params, readings)
    return controller.targets(w, readings, params[sensors.MOTOR_RANGE])


# The compiled entry point of the single signature: the same machine code as calling
# sense_and_act, minus the typing of 11 arguments per step (about 0.3 us of 22).
_sense_and_act = sense_and_act.overloads[sense_and_act.signatures[0]].entry_point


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
    built = world.build(physics)
    cid, robot = built.cid, built.robot
    params = sensors.parameters(physics)
    record = np.empty((physics.steps, kinematics.POSE_SIZE + sensors.N_SENSORS))
    tolerance = physics.touch_tolerance
    position_gains = (physics.position_gain,) * world.N_LEGS
    forces = (physics.motor_force,) * world.N_LEGS
    joints = world.JOINTS
    mode = pybullet.POSITION_CONTROL
    # Local names and positional arguments: this loop runs T times per evaluation.
    step_simulation = pybullet.stepSimulation
    base_pose = pybullet.getBasePositionAndOrientation
    joint_states = pybullet.getJointStates
    contact_points = pybullet.getContactPoints
    motors = pybullet.setJointMotorControlArray
    touch_mask = sensors.touch_mask
    act = _sense_and_act
    sent = None
    for t in range(physics.steps):
        step_simulation(cid)
        position, orientation = base_pose(robot, cid)
        j0, j1, j2, j3 = joint_states(robot, joints, cid)
        touching = touch_mask(contact_points(robot, -1, -2, -2, cid), tolerance)  # bodyA=robot
        hinge_targets = act(t, record, touching, w, params, position, orientation,
                            j0[0], j1[0], j2[0], j3[0])
        if hinge_targets != sent:  # the motors keep the last command (targets are never -0.0)
            # targetPositions, targetVelocities, forces, positionGains, velocityGains, client
            motors(robot, joints, mode, hinge_targets, _ZEROS, forces, position_gains,
                   _VELOCITY_GAINS, cid)
            sent = hinge_targets
    if not np.isfinite(record).all():
        raise ValueError("the simulation diverged (NaN or infinite pose); "
                         "check dt and solver_iterations")
    return record[:, :kinematics.POSE_SIZE], record[:, kinematics.POSE_SIZE:]
