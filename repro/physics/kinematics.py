"""Where the robot's five parts are, computed from the body's pose and the four hinge angles.

The engine reports the body's pose (its centre and orientation quaternion) and the hinge angles
of the current step; the centres of the legs follow by forward kinematics, without asking the
engine for every link (one call fewer per step). A leg's centre in the body frame is
``(hx, hy + drop sin q, -drop cos q)``: the hinge at the body's corner ``(hx, hy)`` in its
mid-plane, the leg's centre ``drop = leg_length / 2`` below the hinge, rotated by the hinge angle
``q`` about the body's x axis. The tests check this against the engine's own link positions.

A *pose row* holds 11 floats: the body's centre x, y, z, its quaternion qx, qy, qz, qw (the
engine's order), and the hinge angles q0..q3 of legs 0-3.
"""

from __future__ import annotations

import math

import numba
import numpy as np

POSE_SIZE = 11
N_PARTS = 5


@numba.njit(cache=True)
def rotation(qx: float, qy: float, qz: float, qw: float) -> np.ndarray:
    """The 3 x 3 rotation matrix of a unit quaternion (x, y, z, w)."""
    r = np.empty((3, 3))
    r[0, 0] = 1.0 - 2.0 * (qy * qy + qz * qz)
    r[0, 1] = 2.0 * (qx * qy - qz * qw)
    r[0, 2] = 2.0 * (qx * qz + qy * qw)
    r[1, 0] = 2.0 * (qx * qy + qz * qw)
    r[1, 1] = 1.0 - 2.0 * (qx * qx + qz * qz)
    r[1, 2] = 2.0 * (qy * qz - qx * qw)
    r[2, 0] = 2.0 * (qx * qz - qy * qw)
    r[2, 1] = 2.0 * (qy * qz + qx * qw)
    r[2, 2] = 1.0 - 2.0 * (qx * qx + qy * qy)
    return r


@numba.njit(cache=True)
def part_centres(pose: np.ndarray, hinges: np.ndarray, drop: float, out: np.ndarray) -> None:
    """Write the world positions of the 5 parts' centres into ``out`` (5 x 3).

    Args:
        pose: a pose row (11 floats, see the module docstring).
        hinges: 4 x 2, the hinges' (x, y) in the body frame.
        drop: the distance from a hinge to its leg's centre.
        out: 5 x 3, receives the body's centre then legs 0-3.
    """
    r = rotation(pose[3], pose[4], pose[5], pose[6])
    for k in range(3):
        out[0, k] = pose[k]
    for leg in range(4):
        q = pose[7 + leg]
        vx = hinges[leg, 0]
        vy = hinges[leg, 1] + drop * math.sin(q)
        vz = -drop * math.cos(q)
        for k in range(3):
            out[1 + leg, k] = pose[k] + r[k, 0] * vx + r[k, 1] * vy + r[k, 2] * vz


@numba.njit(cache=True)
def heading(pose: np.ndarray) -> float:
    """The body's heading in [-pi, pi]: its forward (local +y) axis on the ground, from world +y.

    Measured counterclockwise seen from above: 0 faces +y, pi/2 faces -x, -pi/2 faces +x.
    """
    qx, qy, qz, qw = pose[3], pose[4], pose[5], pose[6]
    forward_x = 2.0 * (qx * qy - qz * qw)
    forward_y = 1.0 - 2.0 * (qx * qx + qz * qz)
    return math.atan2(-forward_x, forward_y)
