"""The robot's and the arena's dimensions from a :class:`PhysicsConfig`, for every engine.

Layout (world frame, z up; the robot starts at ``start_xy`` facing +y):

- the ground is the plane z = 0;
- the barrier is a static box ``barrier_width`` wide (along x, centred on x = 0),
  ``barrier_thickness`` deep and ``barrier_height`` high, whose near face is the line
  y = ``barrier_y``;
- the light source is a static cube of side ``light_size`` centred at ``light_position`` (solid,
  as in the original code; the light sensors measure the distance to its centre);
- the robot is a multibody: its base is the body box (part 0) and its links 0-3 are the four legs
  (parts 1-4), each hinged to a corner of the body about the body's x axis. Leg order:
  front-left (-x, +y), front-right (+x, +y), back-right (+x, -y), back-left (-x, -y); motor j
  drives leg j. A leg is a capsule of radius ``leg_radius`` whose cylinder is ``leg_length``
  long, hanging straight down from its hinge at rest; the hinge (the link frame) sits at the
  top end of the cylinder, in the body's mid-plane, so its centre is ``leg_length / 2`` below
  the hinge and its lower cap just touches the ground when the robot stands at rest.

Masses follow the original code: ODE's ``dMassSetBox`` / ``dMassSetSphere`` followed by
``dMassAdjust(m, 1)`` gives every part the total mass set in the profile with the inertia of a
box (body) or of a sphere of the leg's radius (legs). Self-collision is off (the original never
collided robot parts with each other), the engine's default joint motors are disabled, and
damping is set from the profile.
"""

from __future__ import annotations

from repro.config import PhysicsConfig

N_LEGS = 4
JOINTS = (0, 1, 2, 3)
# Corner signs (x, y) of legs 0-3: front-left, front-right, back-right, back-left.
CORNERS = ((-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0))


def hinge_offsets(physics: PhysicsConfig) -> tuple[tuple[float, float], ...]:
    """The (x, y) position of each leg's hinge in the body frame (the body's corners)."""
    hx, hy = physics.body_size[0] / 2.0, physics.body_size[1] / 2.0
    return tuple((sx * hx, sy * hy) for sx, sy in CORNERS)


def body_height(physics: PhysicsConfig) -> float:
    """The body's centre height at rest: leg cylinder plus the lower cap's radius."""
    return physics.leg_length + physics.leg_radius


def boxes(physics: PhysicsConfig) -> tuple[tuple[tuple[float, ...], tuple[float, ...]], ...]:
    """The static boxes' (half extents, centre): the barrier, then the light cube."""
    half = (physics.barrier_width / 2.0, physics.barrier_thickness / 2.0,
            physics.barrier_height / 2.0)
    side = physics.light_size / 2.0
    return ((half, (0.0, physics.barrier_y + half[1], half[2])),
            ((side, side, side), tuple(physics.light_position)))


def leg_centre(physics: PhysicsConfig) -> tuple[float, float, float]:
    """A leg's centre (its capsule's and its centre of mass) in its hinge's frame."""
    return (0.0, 0.0, -physics.leg_length / 2.0)


def leg_inertia(physics: PhysicsConfig) -> float:
    """A leg's principal moment of inertia: a sphere of the leg's radius (code: dMassSetSphere)."""
    return 0.4 * physics.leg_mass * physics.leg_radius ** 2
