"""The robot's 11 sensor readings: light and touch of each of its 5 parts, and the compass.

Order (the original code's): for parts 0-4 (the body, then legs 0-3, see ``geometry``) the light
sensor then the touch sensor, so indices 0, 2, 4, 6, 8 are light and 1, 3, 5, 7, 9 touch;
index 10 is the compass.

- Light (paper 3.2): linear in the Euclidean distance ``d`` from the part's centre to the light
  cube's centre: ``1 - d / light_range``, and 0 beyond ``light_range``, so in [0, 1]
  (``light_scale = "unit"``). With ``light_scale = "signed"`` (the original code) the value is
  mapped to ``2 v - 1``, in [-1, 1], and -1 beyond the range.
- Touch (paper 3.2): +1 if the part touches anything that is not the robot (the ground, the
  barrier or the light cube), else -1. A part touches when the engine holds a contact point
  for it no more than ``touch_tolerance`` apart (the engine keeps points up to 0.02 apart that
  do not touch). As in the original (collide, step, then read the sensors), the contacts are
  those the collision detection of the step that led to the current pose found.
- Compass, chosen by ``physics.compass``:

  - ``"heading"`` (paper 3.2: "orientation relative to the Y axis, normalized to [0, 1]"):
    ``0.5 + h / (2 pi)``, where ``h`` in [-pi, pi] is the heading of the body's forward axis on
    the ground measured counterclockwise from the world +y axis (``kinematics.heading``). So
    0.5 faces +y (as at the start and at the goal), 0.75 faces -x, 0.25 faces +x, and 0 or 1
    face -y. It does not swing with the legs.
  - ``"parts_A_B_x"`` / ``"parts_A_B_y"`` (the original code, ``ROBOT::Get_Compass_Sensor_Value``):
    the angle of the vector from part A's centre to part B's centre on the ground (x, y only),
    counterclockwise from the world +x axis and taken into [0, 2 pi), divided by 2 pi. The
    original measured it from its part 0 to its part 2, two legs it calls the left and right
    "elbows" (its part 1 is the body), in an order set by a missing robot file; A and B name
    OUR parts (1-4: legs 0-3, see ``geometry``), and the suffix says where the vector points at
    the start: ``_x`` along +x (the value sits on its wrap-around, 0 or 1: a little turn to the
    left reads near 0, to the right near 1), ``_y`` along +y (0.25). The legs' swing moves it.
    (The original used 3.14159 for pi, a difference of 1e-6 in the value; we use pi.)
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from repro.behavior import N_SENSORS
from repro.config import PhysicsConfig
from repro.physics import geometry, kinematics

# Indices into the parameter vector of :func:`parameters`.
_LIGHT_X, _LIGHT_Y, _LIGHT_Z, _RANGE, _SIGNED, _DROP, MOTOR_RANGE = range(7)
_HINGES = 7
_COMPASS_FROM, _COMPASS_TO = 15, 16  # the compass's parts; -1 for the heading
HALF_PI = 17  # the controller's pi / 2 (``physics.controller_pi``)
# The compass of each ``physics.compass`` choice: None for the heading, else the (from, to) parts
# of the original's part vector (our numbering: 0 the body, 1-4 legs 0-3).
COMPASS_PARTS: dict[str, tuple[int, int] | None] = {
    "heading": None,
    "parts_1_2_x": (1, 2),  # front-left -> front-right leg: +x at the start
    "parts_4_3_x": (4, 3),  # back-left -> back-right leg: +x at the start
    "parts_4_1_y": (4, 1),  # back-left -> front-left leg: +y at the start
    "parts_3_2_y": (3, 2),  # back-right -> front-right leg: +y at the start
}


@functools.lru_cache(maxsize=16)
def parameters(physics: PhysicsConfig) -> np.ndarray:
    """The constants the per-step kernels need, packed as one read-only float64 vector.

    Layout: light x, y, z; light range; 1.0 if the light scale is signed else 0.0; the distance
    from a hinge to its leg's centre; the motors' range in radians; the 4 hinges' (x, y); the
    compass's from and to parts (-1, -1 for the heading); the controller's pi / 2.
    """
    hinges = [c for xy in geometry.hinge_offsets(physics) for c in xy]
    compass = COMPASS_PARTS[physics.compass] or (-1, -1)
    params = np.array([*physics.light_position, physics.light_range,
                       1.0 if physics.light_scale == "signed" else 0.0,
                       physics.leg_length / 2.0, math.radians(physics.motor_range_deg), *hinges,
                       *compass, physics.controller_pi / 2.0], dtype=np.float64)
    params.setflags(write=False)
    return params


@numba.njit(cache=True)
def read(pose: np.ndarray, touching: int, params: np.ndarray, out: np.ndarray) -> None:
    """Write the 11 sensor readings of a pose row into ``out``.

    Args:
        pose: the pose row of the current step (see ``kinematics``).
        touching: a bit mask, bit ``k`` set when part ``k`` touches something.
        params: the vector of :func:`parameters`.
        out: (11,), receives the readings.
    """
    centres = np.empty((kinematics.N_PARTS, 3))
    hinges = params[_HINGES:_HINGES + 8].reshape((4, 2))
    kinematics.part_centres(pose, hinges, params[_DROP], centres)
    light_range = params[_RANGE]
    for part in range(kinematics.N_PARTS):
        dx = centres[part, 0] - params[_LIGHT_X]
        dy = centres[part, 1] - params[_LIGHT_Y]
        dz = centres[part, 2] - params[_LIGHT_Z]
        distance = math.sqrt(dx * dx + dy * dy + dz * dz)
        value = 0.0 if distance > light_range else 1.0 - distance / light_range
        if params[_SIGNED] != 0.0:
            value = 2.0 * value - 1.0
        out[2 * part] = value
        out[2 * part + 1] = 1.0 if (touching >> part) & 1 else -1.0
    if params[_COMPASS_FROM] < 0.0:
        out[10] = 0.5 + kinematics.heading(pose) / (2.0 * math.pi)
    else:
        a, b = int(params[_COMPASS_FROM]), int(params[_COMPASS_TO])
        out[10] = part_angle(centres[b, 0] - centres[a, 0], centres[b, 1] - centres[a, 1])


@numba.njit(cache=True)
def part_angle(dx: float, dy: float) -> float:
    """The original's compass of a ground vector: its angle from +x in [0, 2 pi), over 2 pi."""
    angle = math.atan2(dy, dx)
    if angle < 0.0:
        angle += 2.0 * math.pi
    value = angle / (2.0 * math.pi)
    return 0.0 if value >= 1.0 else value  # -tiny + 2 pi rounds to 2 pi: that is angle 0


def touch_mask(contacts: tuple, tolerance: float) -> int:
    """The parts touching something, as a bit mask (bit ``k`` for part ``k``).

    The form for pybullet's Python API (the tests' and benchmarks' reference loops); the compiled
    loop of ``bullet`` applies the same rule to the engine's contact structs.

    Args:
        contacts: the engine's contact points of the robot (``getContactPoints(bodyA=robot)``).
        tolerance: the largest contact distance that counts as touching.

    Returns:
        The mask: bit 0 the body, bits 1-4 legs 0-3.
    """
    mask = 0
    for contact in contacts:
        if contact[8] <= tolerance:  # contactDistance
            mask |= 1 << (contact[3] + 1)  # linkIndexA: -1 is the body (part 0)
    return mask


def rest_pose(physics: PhysicsConfig, *, xy: tuple[float, float]) -> np.ndarray:
    """The pose row of the robot standing at rest (level, facing +y, legs straight) at ``xy``."""
    return np.array([xy[0], xy[1], geometry.body_height(physics), 0.0, 0.0, 0.0, 1.0,
                     0.0, 0.0, 0.0, 0.0])


def goal_light(physics: PhysicsConfig) -> np.ndarray:
    """The 5 light readings of the robot placed at rest at the goal, ``goal_xy``.

    Computed from the goal pose by the same kinematics and light formula as every step of an
    evaluation (no simulation, like the original's non-physical copy of the robot); the tests
    check it against a robot built at the goal in the engine.

    Args:
        physics: the world's parameters.

    Returns:
        (5,) float64: the light sensors of the body and legs 0-3.
    """
    out = np.empty(N_SENSORS)
    read(rest_pose(physics, xy=physics.goal_xy), 0, parameters(physics), out)
    return out[0:10:2].copy()
